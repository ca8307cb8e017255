//! Discrete Butterworth low-pass filters (bilinear transform with frequency pre-warping).
//!
//! Used for the EN 50317/50318 20 Hz low-pass of the contact force (6th order by default) and
//! for an optional anti-alias filter in front of a sampled controller.
//!
//! ## Design
//! The analog Butterworth prototype of order `n` has the poles
//! `s_k = exp(jπ(2k + n − 1)/(2n))`, `k = 1..n`, so it factors into second-order sections
//! `1/(s² + s/Q_k + 1)` with `1/Q_k = 2 sin((2k − 1)π/(2n))`, `k = 1..⌊n/2⌋`, plus a first-order
//! section `1/(s + 1)` when `n` is odd. Each section is mapped to the `z` plane by the bilinear
//! transform `s = (1/K)(1 − z⁻¹)/(1 + z⁻¹)` with the pre-warped `K = tan(π fc/fs)`, so the digital
//! magnitude at `fc` is exactly `1/√2` and, at any `f`, equals the analog Butterworth magnitude at
//! the pre-warped frequency: `|H(f)| = 1/√(1 + (tan(πf/fs)/K)^(2n))`. For a second-order section,
//! with `D = 1 + K/Q + K²`:
//!
//! ```text
//! b0 = K²/D,  b1 = 2 b0,  b2 = b0,  a1 = 2(K² − 1)/D,  a2 = (1 − K/Q + K²)/D
//! ```
//!
//! and for the first-order section `b0 = b1 = K/(1 + K)`, `a1 = (K − 1)/(K + 1)`.
//!
//! ## Why cascaded sections
//! At the plant rate (fs = 10 kHz, fc = 20 Hz, fc/fs = 0.002) all poles sit within about 0.01 of
//! `z = 1`. A single direct-form polynomial of order 6 would lose most of its significant digits
//! there; second-order sections in transposed direct form II keep the error near machine precision.
//! The numerator of each section is computed from its *rounded* denominator,
//! `b0 = (1 + a1 + a2)/4` (first order: `(1 + a1)/2`), which equals `K²/D` in exact arithmetic
//! and makes the DC gain of the stored filter 1 to within a few ulps.
//!
//! The filter keeps its coefficients and state in fixed-size arrays (at most six sections for
//! order 12): construction is the only place that can fail, and [`Butterworth::filter`] neither
//! allocates nor branches on user input.

use crate::ControlError;

/// Highest supported filter order.
pub const MAX_ORDER: usize = 12;
const MAX_SECTIONS: usize = MAX_ORDER / 2;

/// Coefficients of one section, `H(z) = (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²)`
/// (dimensionless). A first-order section has `b2 = a2 = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SectionCoeffs {
    /// Numerator coefficient of z⁰.
    pub b0: f64,
    /// Numerator coefficient of z⁻¹.
    pub b1: f64,
    /// Numerator coefficient of z⁻².
    pub b2: f64,
    /// Denominator coefficient of z⁻¹ (the leading coefficient is 1).
    pub a1: f64,
    /// Denominator coefficient of z⁻².
    pub a2: f64,
}

impl SectionCoeffs {
    /// DC gain of this section as stored, `(b0 + b1 + b2)/(1 + a1 + a2)`.
    fn dc_gain(&self) -> f64 {
        (self.b0 + self.b1 + self.b2) / (1.0 + self.a1 + self.a2)
    }
}

/// A Butterworth low-pass of order 1..=12 as a cascade of transposed-direct-form-II sections.
///
/// The struct holds both the design (coefficients) and the streaming state; it is `Copy`, so a
/// fresh filter for another signal is a cheap copy of a designed one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Butterworth {
    order: usize,
    /// Cut-off (−3 dB) frequency, Hz.
    cutoff_hz: f64,
    /// Sample rate, Hz.
    sample_rate_hz: f64,
    n_sections: usize,
    coeffs: [SectionCoeffs; MAX_SECTIONS],
    /// Transposed-DF-II state `[s1, s2]` of each section (units of the signal).
    state: [[f64; 2]; MAX_SECTIONS],
}

impl Butterworth {
    /// Designs a low-pass of the given order, cut-off (Hz) and sample rate (Hz). Errors name the
    /// statistics keys `stats.filter_order`, `stats.cutoff_hz` and `stats.sample_rate_hz`; use
    /// [`Butterworth::try_new_named`] for another owner (an anti-alias filter, say).
    ///
    /// The state starts at zero (the steady state for a zero input); see [`Butterworth::reset_to`].
    pub fn try_new(
        order: usize,
        cutoff_hz: f64,
        sample_rate_hz: f64,
    ) -> Result<Self, ControlError> {
        Self::try_new_named("stats", order, cutoff_hz, sample_rate_hz)
    }

    /// As [`Butterworth::try_new`], with errors naming `{prefix}.filter_order`,
    /// `{prefix}.cutoff_hz` and `{prefix}.sample_rate_hz`.
    pub fn try_new_named(
        prefix: &str,
        order: usize,
        cutoff_hz: f64,
        sample_rate_hz: f64,
    ) -> Result<Self, ControlError> {
        ControlError::check(
            (1..=MAX_ORDER).contains(&order),
            format_args!("{prefix}.filter_order"),
            order,
            "must be an integer in 1..=12",
        )?;
        ControlError::check(
            sample_rate_hz.is_finite() && sample_rate_hz > 0.0,
            format_args!("{prefix}.sample_rate_hz"),
            sample_rate_hz,
            "must be finite and > 0 Hz",
        )?;
        let nyquist = 0.5 * sample_rate_hz;
        ControlError::check_below_nyquist(format_args!("{prefix}.cutoff_hz"), cutoff_hz, nyquist)?;

        let k = (std::f64::consts::PI * cutoff_hz / sample_rate_hz).tan();
        let k2 = k * k;
        let mut coeffs = [SectionCoeffs::default(); MAX_SECTIONS];
        let n_pairs = order / 2;
        for (i, c) in coeffs.iter_mut().take(n_pairs).enumerate() {
            let theta = (2 * i + 1) as f64 * std::f64::consts::PI / (2 * order) as f64;
            let inv_q = 2.0 * theta.sin();
            let d = 1.0 + k * inv_q + k2;
            let a1 = 2.0 * (k2 - 1.0) / d;
            let a2 = (1.0 - k * inv_q + k2) / d;
            // 1 + a1 + a2 = 4K²/D exactly; taking it from the rounded a's keeps DC gain at 1.
            let b0 = (1.0 + a1 + a2) / 4.0;
            *c = SectionCoeffs {
                b0,
                b1: 2.0 * b0,
                b2: b0,
                a1,
                a2,
            };
        }
        let mut n_sections = n_pairs;
        if order % 2 == 1 {
            let a1 = (k - 1.0) / (k + 1.0);
            let b0 = (1.0 + a1) / 2.0;
            coeffs[n_pairs] = SectionCoeffs {
                b0,
                b1: b0,
                b2: 0.0,
                a1,
                a2: 0.0,
            };
            n_sections += 1;
        }
        Ok(Self {
            order,
            cutoff_hz,
            sample_rate_hz,
            n_sections,
            coeffs,
            state: [[0.0; 2]; MAX_SECTIONS],
        })
    }

    /// Filter order (number of poles).
    pub fn order(&self) -> usize {
        self.order
    }

    /// Cut-off (−3 dB) frequency, Hz.
    pub fn cutoff_hz(&self) -> f64 {
        self.cutoff_hz
    }

    /// Sample rate, Hz.
    pub fn sample_rate_hz(&self) -> f64 {
        self.sample_rate_hz
    }

    /// The sections in cascade order: second-order sections by increasing `1/Q` (pole angle
    /// `(2k − 1)π/(2n)` from the imaginary axis), then the first-order section for odd orders.
    pub fn sections(&self) -> &[SectionCoeffs] {
        &self.coeffs[..self.n_sections]
    }

    /// Filters one sample and returns the output (allocation-free; for the time-step loop).
    #[inline]
    pub fn filter(&mut self, x: f64) -> f64 {
        let mut v = x;
        for (c, s) in self.coeffs[..self.n_sections]
            .iter()
            .zip(self.state[..self.n_sections].iter_mut())
        {
            let y = c.b0 * v + s[0];
            s[0] = c.b1 * v - c.a1 * y + s[1];
            s[1] = c.b2 * v - c.a2 * y;
            v = y;
        }
        v
    }

    /// Sets the state to the steady state for the constant input `x`, so that a signal starting
    /// at its static value `x` produces no start transient (every output is then `x` to within
    /// rounding, since the DC gain is 1).
    pub fn reset_to(&mut self, x: f64) {
        let mut v = x;
        for (c, s) in self.coeffs[..self.n_sections]
            .iter()
            .zip(self.state[..self.n_sections].iter_mut())
        {
            let y = c.dc_gain() * v;
            s[0] = y - c.b0 * v;
            s[1] = c.b2 * v - c.a2 * y;
            v = y;
        }
    }

    /// Filters a whole record in one causal pass, starting from the steady state of `xs[0]`
    /// (the state of `self` is not used or changed).
    pub fn apply(&self, xs: &[f64]) -> Vec<f64> {
        let mut f = *self;
        if let Some(&x0) = xs.first() {
            f.reset_to(x0);
        }
        xs.iter().map(|&x| f.filter(x)).collect()
    }

    /// Number of samples of odd reflection that [`Butterworth::apply_zero_phase`] adds at each end
    /// of a record of `len` samples: `max(3·order, ⌈10 τ fs⌉)`, at most `len − 1`. Here
    /// `τ = 1/(2π fc sin(π/(2n)))` is the time constant of the slowest-decaying pole, so a start
    /// transient caused by the padding has decayed by `e⁻¹⁰ ≈ 5e-5` before the data begin
    /// (3075 samples for 6th order, 20 Hz, 10 kHz; MATLAB's fixed `3·order` is far too short at
    /// fc/fs = 0.002).
    pub fn zero_phase_padding(&self, len: usize) -> usize {
        let sin = (std::f64::consts::PI / (2 * self.order) as f64).sin();
        let tau_s = 1.0 / (2.0 * std::f64::consts::PI * self.cutoff_hz * sin);
        let settle = (10.0 * tau_s * self.sample_rate_hz).ceil() as usize;
        (3 * self.order).max(settle).min(len.saturating_sub(1))
    }

    /// Zero-phase (forward-backward) filtering, like MATLAB's `filtfilt`: the magnitude response
    /// is `|H(f)|²` (so the −3 dB point of one pass becomes −6 dB) and the phase is zero.
    ///
    /// Edge handling: the record is extended at each end by an odd reflection about its end
    /// sample, `x[−i] = 2x[0] − x[i]` and `x[N−1+i] = 2x[N−1] − x[N−1−i]`, over
    /// [`Butterworth::zero_phase_padding`] samples (at least 3×order, as MATLAB's `filtfilt`, and at
    /// least ten time constants of the slowest pole); each pass starts from the steady state of its first padded
    /// sample; the padding is removed from the result. A record of 0 or 1 samples is returned
    /// unchanged. (The state of `self` is not used or changed.)
    pub fn apply_zero_phase(&self, xs: &[f64]) -> Vec<f64> {
        let n = xs.len();
        if n < 2 {
            return xs.to_vec();
        }
        let pad = self.zero_phase_padding(n);
        let (first, last) = (xs[0], xs[n - 1]);
        let mut ext = Vec::with_capacity(n + 2 * pad);
        ext.extend((1..=pad).rev().map(|i| 2.0 * first - xs[i]));
        ext.extend_from_slice(xs);
        ext.extend((1..=pad).map(|i| 2.0 * last - xs[n - 1 - i]));

        let mut f = *self;
        f.reset_to(ext[0]);
        for v in ext.iter_mut() {
            *v = f.filter(*v);
        }
        f.reset_to(ext[ext.len() - 1]);
        for v in ext.iter_mut().rev() {
            *v = f.filter(*v);
        }
        ext[pad..pad + n].to_vec()
    }

    /// Magnitude `|H(e^{jωT})|` of the designed digital filter at `f_hz` (Hz), evaluated from the
    /// stored coefficients (ω = 2πf, T = 1/fs). Dimensionless.
    pub fn gain_at(&self, f_hz: f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI * f_hz / self.sample_rate_hz;
        let (c1, s1) = (w.cos(), -w.sin());
        let (c2, s2) = ((2.0 * w).cos(), -(2.0 * w).sin());
        let mut g = 1.0;
        for c in self.sections() {
            let num_re = c.b0 + c.b1 * c1 + c.b2 * c2;
            let num_im = c.b1 * s1 + c.b2 * s2;
            let den_re = 1.0 + c.a1 * c1 + c.a2 * c2;
            let den_im = c.a1 * s1 + c.a2 * s2;
            g *= num_re.hypot(num_im) / den_re.hypot(den_im);
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_parameters_with_named_fields() {
        let e = Butterworth::try_new(0, 20.0, 1e4).unwrap_err().to_string();
        assert!(
            e.contains("stats.filter_order") && e.contains("1..=12"),
            "{e}"
        );
        let e = Butterworth::try_new(13, 20.0, 1e4).unwrap_err().to_string();
        assert!(e.contains("stats.filter_order") && e.contains("13"), "{e}");
        let e = Butterworth::try_new(6, 5000.0, 1e4)
            .unwrap_err()
            .to_string();
        assert!(e.contains("stats.cutoff_hz") && e.contains("5000"), "{e}");
        let e = Butterworth::try_new(6, -1.0, 1e4).unwrap_err().to_string();
        assert!(e.contains("stats.cutoff_hz"), "{e}");
        let e = Butterworth::try_new(6, f64::NAN, 1e4)
            .unwrap_err()
            .to_string();
        assert!(e.contains("stats.cutoff_hz"), "{e}");
        let e = Butterworth::try_new(6, 20.0, 0.0).unwrap_err().to_string();
        assert!(e.contains("stats.sample_rate_hz"), "{e}");
        let e = Butterworth::try_new_named("control.anti_alias", 2, 600.0, 1000.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("control.anti_alias.cutoff_hz"), "{e}");
    }

    #[test]
    fn section_layout() {
        for order in 1..=MAX_ORDER {
            let f = Butterworth::try_new(order, 20.0, 1e4).unwrap();
            assert_eq!(f.sections().len(), order.div_ceil(2));
            let first_order = f.sections().iter().filter(|c| c.a2 == 0.0).count();
            assert_eq!(first_order, order % 2);
        }
    }

    #[test]
    fn first_order_closed_form() {
        // fc = fs/4: K = tan(π/4) = 1, so H(z) = (1 + z⁻¹)/2 exactly.
        let f = Butterworth::try_new(1, 250.0, 1000.0).unwrap();
        let c = f.sections()[0];
        assert!((c.b0 - 0.5).abs() < 1e-15 && (c.b1 - 0.5).abs() < 1e-15);
        assert!(c.a1.abs() < 1e-15);
    }
}
