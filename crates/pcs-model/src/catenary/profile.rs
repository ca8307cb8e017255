//! Contact-wire irregularities added to the height the pantograph meets (off by default).
//!
//! * Periodic wear `W(x) = (A_w/2)(1 − cos 2πx/λ_w)`: worn material is missing from the underside
//!   of the wire, so the contact surface rises by `W`.
//! * Support-height errors: each interior support is mounted a Gaussian error `e_k` (seeded) off
//!   its nominal height. A beam loaded only at its supports bends into a natural cubic spline
//!   through the support displacements (piecewise cubic, C², zero curvature at the pinned ends),
//!   so the wire-height error between supports is exactly that spline.

//! * Support height offsets (from a line file) join the support errors: the spline goes through
//!   their sum, the offsets at the two ends included.
//! * Busbar-joint steps and kinks (from a line file): piecewise-linear shapes confined to the
//!   span of the joint (the supports on either side hold the wire at their height). A step d:
//!   from 0 at the support before the joint the wire falls linearly to −d/2 just before the
//!   joint, jumps to +d/2 and returns linearly to 0 at the next support. A kink κ: a tent from
//!   0 at both supports to a peak p = κ a b / (a + b) at the joint (a, b its distances to the
//!   supports), so the wire's slope turns down by κ there.
//! * A measured profile (from a line file): linear between its points, zero outside its range.

use super::line::{LineLayout, Spacing};
use super::sag::solve_tridiagonal;
use crate::rng::SplitMix64;

/// A step or kink at a busbar joint, within the span [a, b].
#[derive(Debug, Clone, PartialEq)]
struct JointShape {
    a: f64,
    xj: f64,
    b: f64,
    step: f64,
    peak: f64,
}

/// Wire-height irregularity profile r(x), m.
#[derive(Debug, Clone, PartialEq)]
pub struct WireProfile {
    wear_amplitude_m: f64,
    wear_wavenumber: f64,
    spacing: Spacing,
    /// Support errors (plus offsets) at the supports k = 0..=N, m.
    errors: Vec<f64>,
    /// Spline second derivatives at the supports, 1/m.
    curvature: Vec<f64>,
    /// Whether any support error is non-zero. Without, the spline term is exactly +0 at every x
    /// (a zero spline added to +0), so `eval` skips it: same bits, less work per time step.
    has_errors: bool,
    /// Steps and kinks at joints, in ascending order.
    joints: Vec<JointShape>,
    /// Measured profile (x, height), m.
    measured: Vec<(f64, f64)>,
}

impl Default for WireProfile {
    fn default() -> Self {
        WireProfile::new(0.0, 0.0, 0.0, 0, 1, 1.0)
    }
}

impl WireProfile {
    /// A profile with wear amplitude `a_w` (m) and wavelength `lambda` (m), and support errors of
    /// standard deviation `sigma` (m) drawn from `seed`, over `spans` spans of length `span`.
    pub fn new(a_w: f64, lambda: f64, sigma: f64, seed: u64, spans: usize, span: f64) -> Self {
        let layout = LineLayout::uniform(spans, span, 0.0, 0.0, 0.0, 0.0, 0.0);
        Self::on(&layout, a_w, lambda, sigma, seed)
    }

    /// The profile of a line layout: wear, seeded support errors at its interior supports plus
    /// its support offsets, its joints' steps and kinks and its measured profile.
    pub fn on(layout: &LineLayout, a_w: f64, lambda: f64, sigma: f64, seed: u64) -> Self {
        let spacing = layout.spacing();
        let spans = spacing.spans();
        let mut errors = vec![0.0; spans + 1];
        if sigma > 0.0 {
            let mut rng = SplitMix64::new(seed);
            for e in errors.iter_mut().take(spans).skip(1) {
                *e = sigma * rng.normal();
            }
        }
        for (e, s) in errors.iter_mut().zip(&layout.supports) {
            if s.height_offset_m != 0.0 {
                *e += s.height_offset_m;
            }
        }
        let curvature = match &spacing {
            Spacing::Uniform { span, .. } => natural_spline(&errors, *span),
            Spacing::Positions(x) => natural_spline_at(x, &errors),
        };
        let wear_wavenumber = if lambda > 0.0 {
            2.0 * std::f64::consts::PI / lambda
        } else {
            0.0
        };
        let has_errors = errors.iter().any(|&e| e != 0.0);
        let joints = layout
            .joints
            .iter()
            .filter(|j| j.step_m != 0.0 || j.kink_rad != 0.0)
            .map(|j| {
                let i = spacing.locate(j.x_m);
                let (a, b) = (spacing.start(i), spacing.start(i + 1));
                let (da, db) = (j.x_m - a, b - j.x_m);
                JointShape {
                    a,
                    xj: j.x_m,
                    b,
                    step: j.step_m,
                    peak: j.kink_rad * da * db / (da + db),
                }
            })
            .collect();
        WireProfile {
            wear_amplitude_m: a_w,
            wear_wavenumber,
            spacing,
            errors,
            curvature,
            has_errors,
            joints,
            measured: layout.profile.clone(),
        }
    }

    /// Whether the profile is identically zero.
    pub fn is_zero(&self) -> bool {
        self.wear_amplitude_m == 0.0
            && self.errors.iter().all(|&e| e == 0.0)
            && self.joints.is_empty()
            && self.measured.iter().all(|&(_, h)| h == 0.0)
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
            let i = self.spacing.locate(x);
            let h = self.spacing.len(i);
            let t = (x - self.spacing.start(i)).clamp(0.0, h);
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
        if !self.joints.is_empty() {
            // The joint shapes do not overlap more than two spans' worth: scan the few whose
            // span holds x (joints are sorted by position).
            let first = self.joints.partition_point(|j| j.b < x);
            for j in &self.joints[first..] {
                if j.a > x {
                    break;
                }
                if x < j.a || x > j.b {
                    continue;
                }
                let (dr, ds) = if x < j.xj {
                    let da = j.xj - j.a;
                    let k = (j.peak - 0.5 * j.step) / da;
                    (k * (x - j.a), k)
                } else {
                    let db = j.b - j.xj;
                    let k = (j.peak + 0.5 * j.step) / db;
                    (k * (j.b - x), -k)
                };
                r += dr;
                if SLOPE {
                    s += ds;
                }
            }
        }
        if self.measured.len() > 1 {
            let p = &self.measured;
            let (x0, x1) = (p[0].0, p[p.len() - 1].0);
            if x >= x0 && x <= x1 {
                let i = p.partition_point(|q| q.0 <= x).clamp(1, p.len() - 1);
                let ((xa, ha), (xb, hb)) = (p[i - 1], p[i]);
                let k = (hb - ha) / (xb - xa);
                r += ha + k * (x - xa);
                if SLOPE {
                    s += k;
                }
            }
        }
        (r, s)
    }

    /// The support errors, m (index k at x = k·span).
    pub fn support_errors(&self) -> &[f64] {
        &self.errors
    }
}

/// Second derivatives of the natural cubic spline through values `y` at positions `x`
/// (ascending, any spacing).
fn natural_spline_at(x: &[f64], y: &[f64]) -> Vec<f64> {
    // (h₁/6) m_{i−1} + ((h₁ + h₂)/3) m_i + (h₂/6) m_{i+1} = (y_{i+1} − y_i)/h₂ − (y_i − y_{i−1})/h₁.
    natural_spline_moments(y.len(), |i| {
        let (h1, h2) = (x[i] - x[i - 1], x[i + 1] - x[i]);
        let rhs = (y[i + 1] - y[i]) / h2 - (y[i] - y[i - 1]) / h1;
        (h1 / 6.0, (h1 + h2) / 3.0, h2 / 6.0, rhs)
    })
}

/// Second derivatives of the natural cubic spline through equally spaced values `y`.
fn natural_spline(y: &[f64], h: f64) -> Vec<f64> {
    // (h/6) m_{i−1} + (2h/3) m_i + (h/6) m_{i+1} = (y_{i+1} − 2y_i + y_{i−1})/h, m_0 = m_{n−1} = 0.
    natural_spline_moments(y.len(), |i| {
        let rhs = (y[i + 1] - 2.0 * y[i] + y[i - 1]) / h;
        (h / 6.0, 2.0 * h / 3.0, h / 6.0, rhs)
    })
}

/// The `n` second derivatives of a natural cubic spline (zero at both ends; all zero for fewer
/// than 3 values): `row(i)` gives interior node `i`'s equation (sub-diagonal, diagonal,
/// super-diagonal, right-hand side), `i` in `1..n − 1`.
fn natural_spline_moments(n: usize, row: impl Fn(usize) -> (f64, f64, f64, f64)) -> Vec<f64> {
    let mut m = vec![0.0; n];
    if n >= 3 {
        let sol = solve_tridiagonal(n - 2, |r| row(r + 1));
        m[1..n - 1].copy_from_slice(&sol);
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
    fn unequal_spline_equals_the_uniform_one_on_equal_spacing_and_interpolates() {
        let y = [0.0, 1.0e-3, -2.0e-3, 0.5e-3, 0.0];
        let x: Vec<f64> = (0..5).map(|k| k as f64 * 8.0).collect();
        let a = natural_spline(&y, 8.0);
        let b = natural_spline_at(&x, &y);
        for (p, q) in a.iter().zip(&b) {
            assert!((p - q).abs() < 1e-15, "{p} {q}");
        }
        // Unequal spacing: the spline is C¹ at an interior knot.
        let mut layout = LineLayout::uniform(4, 8.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        layout.supports[1].x_m = 5.0;
        layout.supports[2].height_offset_m = 2e-3;
        let p = WireProfile::on(&layout, 0.0, 1.0, 0.0, 1);
        assert!((p.eval(16.0).0 - 2e-3).abs() < 1e-15);
        assert_eq!(p.eval(5.0).0, 0.0);
        let (_, s1) = p.eval(5.0 - 1e-9);
        let (_, s2) = p.eval(5.0 + 1e-9);
        assert!((s1 - s2).abs() < 1e-8);
    }

    #[test]
    fn joint_step_and_kink_have_their_documented_shapes() {
        let mut layout = LineLayout::uniform(3, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        layout.joints.push(super::super::line::JointSpec {
            x_m: 14.0,
            mass_kg: 0.0,
            step_m: 2e-3,
            kink_rad: 0.0,
        });
        let p = WireProfile::on(&layout, 0.0, 1.0, 0.0, 1);
        assert_eq!(p.height(10.0), 0.0);
        assert!((p.height(14.0 - 1e-12) + 1e-3).abs() < 1e-12);
        assert!((p.height(14.0) - 1e-3).abs() < 1e-15);
        assert!(p.height(20.0).abs() < 1e-18);
        assert_eq!(p.height(5.0), 0.0);
        layout.joints[0].step_m = 0.0;
        layout.joints[0].kink_rad = 1e-3;
        let p = WireProfile::on(&layout, 0.0, 1.0, 0.0, 1);
        let peak = 1e-3 * 4.0 * 6.0 / 10.0;
        assert!((p.height(14.0) - peak).abs() < 1e-15);
        let (_, sl) = p.eval(13.0);
        let (_, sr) = p.eval(15.0);
        assert!((sl - sr - 1e-3).abs() < 1e-15, "slope change {}", sl - sr);
    }

    #[test]
    fn measured_profile_is_linear_and_zero_outside() {
        let mut layout = LineLayout::uniform(3, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        layout.profile = vec![(2.0, 1e-3), (4.0, 3e-3), (30.0, 0.0)];
        let p = WireProfile::on(&layout, 0.0, 1.0, 0.0, 1);
        assert_eq!(p.height(1.0), 0.0);
        assert!((p.height(3.0) - 2e-3).abs() < 1e-15);
        assert!((p.eval(3.0).1 - 1e-3).abs() < 1e-15);
        assert!((p.height(4.0) - 3e-3).abs() < 1e-15);
        assert!(p.height(30.0).abs() < 1e-18);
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
