//! The exact static sag of the conductor rail under its weight and the busbar-joint weights.
//!
//! The supports are adjusted so that their static displacement is zero, so statically the rail is
//! a continuous beam on rigid point supports, pinned at both ends. The support moments follow
//! from the three-moment (Clapeyron) equation, a tridiagonal, diagonally dominant system; inside a
//! span the deflection is then the closed-form simply-supported solution for the end moments, the
//! uniform load and the joint point loads. No mode truncation is involved (the modal basis carries
//! only the dynamic displacement about this state).

use super::line::Spacing;

/// Exact static deflection of the continuous beam (heights positive upward, m).
#[derive(Debug, Clone, PartialEq)]
pub struct StaticSag {
    spacing: Spacing,
    ei: f64,
    /// Uniform upward load p (negative: weight), N/m.
    p: f64,
    /// Bending moment EI w'' at each support (N + 1 values), N m.
    moments: Vec<f64>,
    /// Joint point loads per span: (position within the span, upward force), m and N.
    joints: Vec<Vec<(f64, f64)>>,
    /// Instead of the three-moment solution: nodal displacements and slopes of a
    /// finite-element solution (node positions, w, θ), interpolated exactly.
    nodal: Option<Box<Nodal>>,
}

#[derive(Debug, Clone, PartialEq)]
struct Nodal {
    x: Vec<f64>,
    w: Vec<f64>,
    th: Vec<f64>,
}

/// Simply supported span [0, l] with an upward point load `pf` at `c`: (I0_a, I0_b), the
/// moment integrals ∫M0 (l − x) dx and ∫M0 x dx used by the three-moment equation.
fn point_integrals(l: f64, c: f64, pf: f64) -> (f64, f64) {
    let d = l - c;
    let ia = -pf * d / l * (l * c * c / 2.0 - c * c * c / 3.0) - pf * c / l * d * d * d / 3.0;
    let ib = -pf * d / l * c * c * c / 3.0
        + pf * c / l * (-l * l * l / 6.0 - c * c * c / 3.0 + l * c * c / 2.0);
    (ia, ib)
}

impl StaticSag {
    /// Solves the sag of `spans` equal spans of length `span` (m) with bending stiffness `ei`
    /// (N m²), uniform weight `weight_per_m` (N/m, positive down) and joint weights
    /// `joints` = (position along the beam in m, weight in N, positive down).
    pub fn new(spans: usize, span: f64, ei: f64, weight_per_m: f64, joints: &[(f64, f64)]) -> Self {
        Self::on(&Spacing::Uniform { spans, span }, ei, weight_per_m, joints)
    }

    /// The same over spans of any lengths: supports at the positions of `spacing`.
    ///
    /// The three-moment equation of interior support i between spans i−1 (length l₁) and i
    /// (length l₂) is M_{i−1} l₁/6 + M_i (l₁ + l₂)/3 + M_{i+1} l₂/6 = −(I_b/l₁ + I_a/l₂), with
    /// I_b = ∫M₀ x dx over the left span and I_a = ∫M₀ (l − x) dx over the right one (M₀ the
    /// free moment of each span simply supported). For equal spans it is the classic form with
    /// the right-hand side −(I_b + I_a)/l, which is how it is evaluated then.
    pub fn on(spacing: &Spacing, ei: f64, weight_per_m: f64, joints: &[(f64, f64)]) -> Self {
        let spans = spacing.spans();
        let p = -weight_per_m;
        let mut per_span: Vec<Vec<(f64, f64)>> = vec![Vec::new(); spans];
        for &(x, w) in joints {
            let i = spacing.locate(x);
            let c = x - spacing.start(i);
            per_span[i].push((c, -w));
        }
        // Free-moment integrals for each span.
        let mut ia: Vec<f64> = (0..spans)
            .map(|i| -p * spacing.len(i).powi(4) / 24.0)
            .collect();
        let mut ib = ia.clone();
        for (i, js) in per_span.iter().enumerate() {
            for &(c, pf) in js {
                let (a, b) = point_integrals(spacing.len(i), c, pf);
                ia[i] += a;
                ib[i] += b;
            }
        }
        // Three-moment equations for the interior supports 1..spans−1 (M_0 = M_N = 0), a
        // symmetric tridiagonal system solved by the Thomas algorithm.
        let n = spans.saturating_sub(1);
        let mut moments = vec![0.0; spans + 1];
        if n > 0 {
            let uniform = matches!(spacing, Spacing::Uniform { .. });
            let sol = solve_tridiagonal(n, |r| {
                let (l1, l2) = (spacing.len(r), spacing.len(r + 1));
                let (sub, sup) = (l1 / 6.0, l2 / 6.0);
                let diag = if uniform {
                    2.0 * l1 / 3.0
                } else {
                    (l1 + l2) / 3.0
                };
                let rhs = if uniform {
                    -(ib[r] + ia[r + 1]) / l1
                } else {
                    -(ib[r] / l1 + ia[r + 1] / l2)
                };
                (sub, diag, sup, rhs)
            });
            moments[1..=n].copy_from_slice(&sol);
        }
        StaticSag {
            spacing: spacing.clone(),
            ei,
            p,
            moments,
            joints: per_span,
            nodal: None,
        }
    }

    /// The sag from a finite-element solution on rigid supports: nodal displacements `w` (m)
    /// and slopes `th` at node positions `x` (ascending; two nodes at one position are the two
    /// ends of an expansion joint, the right one used from there on), uniform weight
    /// `weight_per_m` (N/m, down), point loads only at nodes. Inside an element of length h the
    /// exact deflection is the Hermite interpolation of its nodal values plus the clamped
    /// element's own load term p u² (h − u)² / (24 EI).
    pub fn nodal(
        spacing: Spacing,
        x: Vec<f64>,
        w: Vec<f64>,
        th: Vec<f64>,
        ei: f64,
        weight_per_m: f64,
    ) -> Self {
        StaticSag {
            moments: vec![0.0; spacing.spans() + 1],
            joints: vec![Vec::new(); spacing.spans()],
            spacing,
            ei,
            p: -weight_per_m,
            nodal: Some(Box::new(Nodal { x, w, th })),
        }
    }

    fn eval_nodal<const SLOPE: bool>(&self, nd: &Nodal, x: f64) -> (f64, f64) {
        let n = nd.x.len();
        let e = nd.x.partition_point(|&xn| xn <= x).clamp(1, n - 1) - 1;
        let (x0, x1) = (nd.x[e], nd.x[e + 1]);
        let h = x1 - x0;
        if h <= 0.0 {
            return (nd.w[e + 1], if SLOPE { nd.th[e + 1] } else { 0.0 });
        }
        let u = (x - x0).clamp(0.0, h);
        let t = u / h;
        let (t2, t3) = (t * t, t * t * t);
        let ei = self.ei;
        let mut w = (1.0 - 3.0 * t2 + 2.0 * t3) * nd.w[e]
            + h * (t - 2.0 * t2 + t3) * nd.th[e]
            + (3.0 * t2 - 2.0 * t3) * nd.w[e + 1]
            + h * (t3 - t2) * nd.th[e + 1];
        w += self.p * u * u * (h - u) * (h - u) / (24.0 * ei);
        let mut s = 0.0;
        if SLOPE {
            s = (-6.0 * t + 6.0 * t2) / h * nd.w[e]
                + (1.0 - 4.0 * t + 3.0 * t2) * nd.th[e]
                + (6.0 * t - 6.0 * t2) / h * nd.w[e + 1]
                + (3.0 * t2 - 2.0 * t) * nd.th[e + 1];
            s += self.p * u * (h - u) * (h - 2.0 * u) / (12.0 * ei);
        }
        (w, s)
    }

    /// The bending moment EI w'' at each support (N + 1 values, zero at the ends), N m.
    pub fn support_moments(&self) -> &[f64] {
        &self.moments
    }

    /// Static height w(x) (m) and slope w'(x) at position `x` (m) along the beam.
    pub fn eval(&self, x: f64) -> (f64, f64) {
        self.eval_parts::<true>(x)
    }

    /// Static height w(x) (m) alone (the same value as [`Self::eval`], without the slope's work).
    pub fn height(&self, x: f64) -> f64 {
        self.eval_parts::<false>(x).0
    }

    /// The height and, with `SLOPE`, the slope (else 0): the two are computed independently,
    /// so the height is the same either way.
    #[inline(always)]
    fn eval_parts<const SLOPE: bool>(&self, x: f64) -> (f64, f64) {
        if let Some(nd) = &self.nodal {
            return self.eval_nodal::<SLOPE>(nd, x);
        }
        let i = self.spacing.locate(x);
        let l = self.spacing.len(i);
        let u = (x - self.spacing.start(i)).clamp(0.0, l);
        let (ma, mb) = (self.moments[i], self.moments[i + 1]);
        let ei = self.ei;
        // End moments.
        let c = -(ma * l / 3.0 + mb * l / 6.0);
        let mut w =
            (ma * (u * u / 2.0 - u * u * u / (6.0 * l)) + mb * u * u * u / (6.0 * l) + c * u) / ei;
        let mut s = 0.0;
        if SLOPE {
            s = (ma * (u - u * u / (2.0 * l)) + mb * u * u / (2.0 * l) + c) / ei;
        }
        // Uniform load.
        w += self.p * u * (u * u * u - 2.0 * l * u * u + l * l * l) / (24.0 * ei);
        if SLOPE {
            s += self.p * (4.0 * u * u * u - 6.0 * l * u * u + l * l * l) / (24.0 * ei);
        }
        // Joint point loads.
        for &(cj, pf) in &self.joints[i] {
            let dj = l - cj;
            if u <= cj {
                w += pf * dj * u * (l * l - dj * dj - u * u) / (6.0 * ei * l);
                if SLOPE {
                    s += pf * dj * (l * l - dj * dj - 3.0 * u * u) / (6.0 * ei * l);
                }
            } else {
                let v = l - u;
                w += pf * cj * v * (l * l - cj * cj - v * v) / (6.0 * ei * l);
                if SLOPE {
                    s -= pf * cj * (l * l - cj * cj - 3.0 * v * v) / (6.0 * ei * l);
                }
            }
        }
        (w, s)
    }

    /// The largest downward sag over the whole beam, sampled every `step` m (m, positive).
    pub fn max_sag(&self, step: f64) -> f64 {
        let len = self.spacing.end();
        let n = (len / step).ceil() as usize;
        (0..=n)
            .map(|k| -self.eval((k as f64 * step).min(len)).0)
            .fold(0.0, f64::max)
    }
}

/// Solves the tridiagonal system of `n` rows by the Thomas algorithm (no pivoting: the
/// callers' systems are diagonally dominant). `row(r)` gives row `r`'s sub-diagonal, diagonal,
/// super-diagonal and right-hand side (the first row's sub-diagonal and the last row's
/// super-diagonal are not used).
pub(super) fn solve_tridiagonal(n: usize, row: impl Fn(usize) -> (f64, f64, f64, f64)) -> Vec<f64> {
    let mut c_prime = vec![0.0; n];
    let mut d_prime = vec![0.0; n];
    for r in 0..n {
        let (sub, diag, sup, rhs) = row(r);
        let denom = if r == 0 {
            diag
        } else {
            diag - sub * c_prime[r - 1]
        };
        c_prime[r] = sup / denom;
        d_prime[r] = if r == 0 {
            rhs / denom
        } else {
            (rhs - sub * d_prime[r - 1]) / denom
        };
    }
    let mut sol = vec![0.0; n];
    for r in (0..n).rev() {
        sol[r] = if r + 1 < n {
            d_prime[r] - c_prime[r] * sol[r + 1]
        } else {
            d_prime[r]
        };
    }
    sol
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [[2, 1, 0], [1, 2, 1], [0, 1, 2]] x = [4, 8, 8] has the solution (1, 2, 3); one row is
    /// its own solution.
    #[test]
    fn tridiagonal_solve_of_a_hand_computed_system() {
        let rhs = [4.0, 8.0, 8.0];
        let x = solve_tridiagonal(3, |r| (1.0, 2.0, 1.0, rhs[r]));
        for (got, want) in x.iter().zip([1.0, 2.0, 3.0]) {
            assert!((got - want).abs() < 1e-14, "{x:?}");
        }
        assert_eq!(solve_tridiagonal(1, |_| (9.0, 4.0, 9.0, 2.0)), vec![0.5]);
        assert!(solve_tridiagonal(0, |_| unreachable!()).is_empty());
    }

    #[test]
    fn single_span_uniform_load_is_classic() {
        let (l, ei, q) = (8.0, 2.0e5, 70.0);
        let sag = StaticSag::new(1, l, ei, q, &[]);
        let (w, s) = sag.eval(l / 2.0);
        assert!((w + 5.0 * q * l.powi(4) / (384.0 * ei)).abs() < 1e-15);
        assert!(s.abs() < 1e-15);
    }

    #[test]
    fn two_equal_spans_have_the_classic_support_moment() {
        // Continuous beam of two equal spans under uniform load: M_B = −q l²/8 (hogging).
        let (l, ei, q) = (8.5, 2.7e5, 69.651);
        let sag = StaticSag::new(2, l, ei, q, &[]);
        assert!((sag.moments[1] + q * l * l / 8.0).abs() < 1e-9 * q * l * l);
        // zero deflection and continuous slope at the interior support
        let (w_l, s_l) = sag.eval(l - 1e-9);
        let (w_r, s_r) = sag.eval(l + 1e-9);
        assert!(w_l.abs() < 1e-12 && w_r.abs() < 1e-12);
        assert!((s_l - s_r).abs() < 1e-9);
    }

    #[test]
    fn two_unequal_spans_have_the_three_moment_support_moment() {
        // Two spans l1, l2 under uniform load q: M_B = −q (l1³ + l2³) / (8 (l1 + l2)).
        let (l1, l2, ei, q) = (6.0, 10.5, 2.7e5, 69.651);
        let sp = Spacing::Positions(vec![0.0, l1, l1 + l2]);
        let sag = StaticSag::on(&sp, ei, q, &[]);
        let mb = -q * (l1.powi(3) + l2.powi(3)) / (8.0 * (l1 + l2));
        assert!(
            (sag.moments[1] - mb).abs() < 1e-12 * mb.abs(),
            "{} {mb}",
            sag.moments[1]
        );
        let (w_l, s_l) = sag.eval(l1 - 1e-9);
        let (w_r, s_r) = sag.eval(l1 + 1e-9);
        assert!(w_l.abs() < 1e-10 && w_r.abs() < 1e-10, "{w_l} {w_r}");
        assert!((s_l - s_r).abs() < 1e-9);
    }

    #[test]
    fn point_load_integrals_are_symmetric() {
        let (a, b) = point_integrals(6.0, 2.0, 1.0);
        let (a2, b2) = point_integrals(6.0, 4.0, 1.0);
        assert!((a - b2).abs() < 1e-12 && (b - a2).abs() < 1e-12);
    }
}
