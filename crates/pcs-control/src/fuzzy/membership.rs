//! Membership functions exactly as MATLAB's Fuzzy Logic Toolbox defines them, and the two
//! seven-term sets on the universe [−3, 3].

/// MATLAB `zmf(x, [a b])`: 1 up to `a`, a spline (two parabolas joined at `(a+b)/2`) down to 0 at
/// `b`. For `a >= b` it is a step: 1 for `x <= (a+b)/2`, else 0.
#[inline]
pub fn zmf(x: f64, a: f64, b: f64) -> f64 {
    let mid = 0.5 * (a + b);
    if a >= b {
        return if x <= mid { 1.0 } else { 0.0 };
    }
    if x <= a {
        1.0
    } else if x <= mid {
        let t = (x - a) / (b - a);
        1.0 - 2.0 * t * t
    } else if x <= b {
        let t = (x - b) / (b - a);
        2.0 * t * t
    } else {
        0.0
    }
}

/// MATLAB `smf(x, [a b])`: 0 up to `a`, a spline up to 1 at `b` (the mirror of [`zmf`]). For
/// `a >= b` it is a step: 1 for `x >= (a+b)/2`, else 0.
#[inline]
pub fn smf(x: f64, a: f64, b: f64) -> f64 {
    let mid = 0.5 * (a + b);
    if a >= b {
        return if x >= mid { 1.0 } else { 0.0 };
    }
    if x <= a {
        0.0
    } else if x <= mid {
        let t = (x - a) / (b - a);
        2.0 * t * t
    } else if x <= b {
        let t = (x - b) / (b - a);
        1.0 - 2.0 * t * t
    } else {
        1.0
    }
}

/// MATLAB `trimf(x, [a b c])` (`a <= b <= c`): 0 outside `(a, c)`, 1 at `b`, linear in between.
/// A degenerate side (`a == b` or `b == c`) is a vertical edge, as in MATLAB.
#[inline]
pub fn trimf(x: f64, a: f64, b: f64, c: f64) -> f64 {
    if x == b {
        1.0
    } else if a < x && x < b {
        (x - a) / (b - a)
    } else if b < x && x < c {
        (c - x) / (c - b)
    } else {
        0.0
    }
}

/// One membership function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mf {
    /// [`zmf`] with parameters `[a b]`.
    Z {
        /// Shoulder end (membership 1 up to here).
        a: f64,
        /// Foot (membership 0 from here).
        b: f64,
    },
    /// [`trimf`] with parameters `[a b c]`.
    Tri {
        /// Left foot.
        a: f64,
        /// Peak.
        b: f64,
        /// Right foot.
        c: f64,
    },
    /// [`smf`] with parameters `[a b]`.
    S {
        /// Foot (membership 0 up to here).
        a: f64,
        /// Shoulder start (membership 1 from here).
        b: f64,
    },
}

impl Mf {
    /// The membership degree of `x`, in [0, 1].
    #[inline]
    pub fn eval(&self, x: f64) -> f64 {
        match *self {
            Mf::Z { a, b } => zmf(x, a, b),
            Mf::Tri { a, b, c } => trimf(x, a, b, c),
            Mf::S { a, b } => smf(x, a, b),
        }
    }

    /// The points where the function changes its polynomial piece (between two consecutive
    /// ones it is a polynomial of degree <= 2). Returns them and how many are valid.
    pub fn breakpoints(&self) -> ([f64; 3], usize) {
        match *self {
            Mf::Z { a, b } | Mf::S { a, b } => ([a, 0.5 * (a + b), b], 3),
            Mf::Tri { a, b, c } => ([a, b, c], 3),
        }
    }
}

/// Which seven membership functions cover the universe [−3, 3] (used for E, EC and the outputs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum MembershipKind {
    /// Liu Jinkun's MATLAB example (the default): NB `zmf[-3,-1]`, NM `trimf[-3,-2,0]`,
    /// NS `trimf[-3,-1,1]`, ZO `trimf[-2,0,2]`, PS `trimf[-1,1,3]`, PM `trimf[0,2,3]`,
    /// PB `smf[1,3]`.
    #[default]
    #[cfg_attr(feature = "serde", serde(rename = "liu"))]
    LiuJinkun,
    /// Evenly spaced triangles: peaks at −3, −2, …, 3, feet one unit either side
    /// (`trimf[c−1, c, c+1]`), so exactly two neighbouring terms overlap and sum to 1.
    Triangles,
}

impl MembershipKind {
    /// The seven functions NB..PB.
    pub fn terms(self) -> [Mf; 7] {
        match self {
            MembershipKind::LiuJinkun => [
                Mf::Z { a: -3.0, b: -1.0 },
                Mf::Tri {
                    a: -3.0,
                    b: -2.0,
                    c: 0.0,
                },
                Mf::Tri {
                    a: -3.0,
                    b: -1.0,
                    c: 1.0,
                },
                Mf::Tri {
                    a: -2.0,
                    b: 0.0,
                    c: 2.0,
                },
                Mf::Tri {
                    a: -1.0,
                    b: 1.0,
                    c: 3.0,
                },
                Mf::Tri {
                    a: 0.0,
                    b: 2.0,
                    c: 3.0,
                },
                Mf::S { a: 1.0, b: 3.0 },
            ],
            MembershipKind::Triangles => {
                let mut t = [Mf::Tri {
                    a: 0.0,
                    b: 0.0,
                    c: 0.0,
                }; 7];
                for (i, m) in t.iter_mut().enumerate() {
                    let c = i as f64 - 3.0;
                    *m = Mf::Tri {
                        a: c - 1.0,
                        b: c,
                        c: c + 1.0,
                    };
                }
                t
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zmf_hand_values() {
        // zmf[-3,-1]: mid −2; at −2.5, t = 0.25 → 1 − 2·0.0625 = 0.875; at −1.5, t = −0.25 →
        // 2·0.0625 = 0.125.
        assert_eq!(zmf(-4.0, -3.0, -1.0), 1.0);
        assert_eq!(zmf(-3.0, -3.0, -1.0), 1.0);
        assert_eq!(zmf(-2.5, -3.0, -1.0), 0.875);
        assert_eq!(zmf(-2.0, -3.0, -1.0), 0.5);
        assert_eq!(zmf(-1.5, -3.0, -1.0), 0.125);
        assert_eq!(zmf(-1.0, -3.0, -1.0), 0.0);
        assert_eq!(zmf(0.0, -3.0, -1.0), 0.0);
    }

    #[test]
    fn smf_hand_values() {
        assert_eq!(smf(1.0, 1.0, 3.0), 0.0);
        assert_eq!(smf(1.5, 1.0, 3.0), 0.125);
        assert_eq!(smf(2.0, 1.0, 3.0), 0.5);
        assert_eq!(smf(2.5, 1.0, 3.0), 0.875);
        assert_eq!(smf(3.0, 1.0, 3.0), 1.0);
        assert_eq!(smf(9.0, 1.0, 3.0), 1.0);
    }

    #[test]
    fn trimf_hand_values() {
        // NM trimf[-3,-2,0]: rises over one unit, falls over two.
        assert_eq!(trimf(-3.0, -3.0, -2.0, 0.0), 0.0);
        assert_eq!(trimf(-2.5, -3.0, -2.0, 0.0), 0.5);
        assert_eq!(trimf(-2.0, -3.0, -2.0, 0.0), 1.0);
        assert_eq!(trimf(-1.0, -3.0, -2.0, 0.0), 0.5);
        assert_eq!(trimf(-0.5, -3.0, -2.0, 0.0), 0.25);
        assert_eq!(trimf(0.0, -3.0, -2.0, 0.0), 0.0);
        // Degenerate left side: vertical edge at a == b.
        assert_eq!(trimf(1.0, 1.0, 1.0, 2.0), 1.0);
        assert_eq!(trimf(0.999, 1.0, 1.0, 2.0), 0.0);
    }

    #[test]
    fn triangles_are_a_partition_of_unity() {
        let t = MembershipKind::Triangles.terms();
        for k in 0..=60 {
            let x = -3.0 + 0.1 * k as f64;
            let s: f64 = t.iter().map(|m| m.eval(x)).sum();
            assert!((s - 1.0).abs() < 1e-12, "x = {x}: {s}");
        }
    }

    #[test]
    fn liu_jinkun_set_at_zero() {
        // At x = 0: NS and PS are half-way down their sides, ZO at its peak.
        let v: Vec<f64> = MembershipKind::LiuJinkun
            .terms()
            .iter()
            .map(|m| m.eval(0.0))
            .collect();
        assert_eq!(v, vec![0.0, 0.0, 0.5, 1.0, 0.5, 0.0, 0.0]);
    }
}
