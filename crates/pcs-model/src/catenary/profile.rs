//! Contact-wire irregularities added to the height the pantograph meets (off by default).
//!
//! * Periodic wear `W(x) = (A_w/2)(1 − cos 2πx/λ_w)`: worn material is missing from the underside
//!   of the wire, so the contact surface rises by `W`.
//! * Support-height errors: each interior support is mounted a Gaussian error `e_k` (seeded) off
//!   its nominal height. A beam loaded only at its supports bends into a natural cubic spline
//!   through the support displacements (piecewise cubic, C², zero curvature at the pinned ends),
//!   so the wire-height error between supports is exactly that spline.

use crate::rng::SplitMix64;

/// Wire-height irregularity profile r(x), m.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WireProfile {
    wear_amplitude_m: f64,
    wear_wavenumber: f64,
    span: f64,
    /// Support errors at x = k·span, k = 0..=N (ends zero), m.
    errors: Vec<f64>,
    /// Spline second derivatives at the supports, 1/m.
    curvature: Vec<f64>,
    /// Whether any support error is non-zero. Without, the spline term is exactly +0 at every x
    /// (a zero spline added to +0), so `eval` skips it: same bits, less work per time step.
    has_errors: bool,
}

impl WireProfile {
    /// A profile with wear amplitude `a_w` (m) and wavelength `lambda` (m), and support errors of
    /// standard deviation `sigma` (m) drawn from `seed`, over `spans` spans of length `span`.
    pub fn new(a_w: f64, lambda: f64, sigma: f64, seed: u64, spans: usize, span: f64) -> Self {
        let mut errors = vec![0.0; spans + 1];
        if sigma > 0.0 {
            let mut rng = SplitMix64::new(seed);
            for e in errors.iter_mut().take(spans).skip(1) {
                *e = sigma * rng.normal();
            }
        }
        let curvature = natural_spline(&errors, span);
        let wear_wavenumber = if lambda > 0.0 {
            2.0 * std::f64::consts::PI / lambda
        } else {
            0.0
        };
        let has_errors = errors.iter().any(|&e| e != 0.0);
        WireProfile {
            wear_amplitude_m: a_w,
            wear_wavenumber,
            span,
            errors,
            curvature,
            has_errors,
        }
    }

    /// Whether the profile is identically zero.
    pub fn is_zero(&self) -> bool {
        self.wear_amplitude_m == 0.0 && self.errors.iter().all(|&e| e == 0.0)
    }

    /// Height offset r(x) (m) and slope r'(x).
    pub fn eval(&self, x: f64) -> (f64, f64) {
        self.eval_parts::<true>(x)
    }

    /// Height offset r(x) (m) alone (the same value as [`Self::eval`]).
    pub fn height(&self, x: f64) -> f64 {
        self.eval_parts::<false>(x).0
    }

    /// The offset and, with `SLOPE`, the slope (else 0), computed independently.
    #[inline(always)]
    fn eval_parts<const SLOPE: bool>(&self, x: f64) -> (f64, f64) {
        let mut r = 0.0;
        let mut s = 0.0;
        if self.wear_amplitude_m != 0.0 {
            let k = self.wear_wavenumber;
            r += 0.5 * self.wear_amplitude_m * (1.0 - (k * x).cos());
            if SLOPE {
                s += 0.5 * self.wear_amplitude_m * k * (k * x).sin();
            }
        }
        if self.has_errors && self.errors.len() > 1 {
            let n = self.errors.len() - 1;
            let h = self.span;
            // Truncation is the floor here: negative and NaN quotients clamp to 0 either way.
            let i = ((x / h).max(0.0) as usize).min(n - 1);
            let t = (x - i as f64 * h).clamp(0.0, h);
            let (y0, y1) = (self.errors[i], self.errors[i + 1]);
            let (m0, m1) = (self.curvature[i], self.curvature[i + 1]);
            let a = (h - t) / h;
            let b = t / h;
            r += a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
            if SLOPE {
                s +=
                    (y1 - y0) / h + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
            }
        }
        (r, s)
    }

    /// The support errors, m (index k at x = k·span).
    pub fn support_errors(&self) -> &[f64] {
        &self.errors
    }
}

/// Second derivatives of the natural cubic spline through equally spaced values `y`.
fn natural_spline(y: &[f64], h: f64) -> Vec<f64> {
    let n = y.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    // (h/6) m_{i−1} + (2h/3) m_i + (h/6) m_{i+1} = (y_{i+1} − 2y_i + y_{i−1})/h, m_0 = m_{n−1} = 0.
    let k = n - 2;
    let mut c = vec![0.0; k];
    let mut d = vec![0.0; k];
    for r in 0..k {
        let i = r + 1;
        let rhs = (y[i + 1] - 2.0 * y[i] + y[i - 1]) / h;
        let denom = if r == 0 {
            2.0 * h / 3.0
        } else {
            2.0 * h / 3.0 - h / 6.0 * c[r - 1]
        };
        c[r] = h / 6.0 / denom;
        d[r] = if r == 0 {
            rhs / denom
        } else {
            (rhs - h / 6.0 * d[r - 1]) / denom
        };
    }
    for r in (0..k).rev() {
        m[r + 1] = if r + 1 < k {
            d[r] - c[r] * m[r + 2]
        } else {
            d[r]
        };
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wear_profile_matches_formula() {
        let p = WireProfile::new(1e-3, 0.8, 0.0, 1, 4, 8.0);
        let (r, _) = p.eval(0.4);
        assert!((r - 1e-3).abs() < 1e-15);
        assert_eq!(p.eval(0.0).0, 0.0);
    }

    #[test]
    fn spline_interpolates_support_errors_with_continuous_slope() {
        let p = WireProfile::new(0.0, 1.0, 2e-3, 42, 6, 8.0);
        for (k, &e) in p.support_errors().iter().enumerate() {
            assert!((p.eval(k as f64 * 8.0).0 - e).abs() < 1e-15);
        }
        let (_, s1) = p.eval(16.0 - 1e-9);
        let (_, s2) = p.eval(16.0 + 1e-9);
        assert!((s1 - s2).abs() < 1e-8);
        assert_eq!(p.eval(0.0).0, 0.0);
    }
}
