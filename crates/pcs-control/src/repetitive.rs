//! Position-indexed repetitive (iterative-learning) feedforward: a controller that acts *ahead*
//! of the loop delay by learning, pass after pass, the torque that cancels a disturbance that is
//! periodic in the train's position (support spacing, busbar joints).
//!
//! ## Idea
//! A rigid catenary excites the pantograph with a force pattern that repeats every span
//! (supports) and every joint spacing. The train knows its position `x`, so a torque pattern
//! `T(x mod L)` over one period `L` can be played back ahead of time and corrected every time the
//! same point of the period comes round again. The delay is no obstacle for the periodic part:
//! what is learned from the error seen now is applied at the right place, shifted by the known
//! delays.
//!
//! ## Law: a table of harmonics per period
//! The pattern of each period is held as the complex amplitudes `c_k` (N m) of its first
//! harmonics, `T(x) = Σ_k Re(c_k e^{i κ_k x})` with `κ_k = 2πk/L` (rad/m), i.e. a table of
//! torque over position modulo `L` whose bins are the Fourier coefficients: it is zero-mean and
//! holds no wavelength the plant should not see (this is the position-domain Q-filter, sharper
//! than any smoothing kernel). At each sample, with the position `x` (m), the speed
//! `v = (x − x_prev)/Ts` (m/s) and the delayed error `e = Fc − f0` (N):
//! ```text
//! output:  u = Σ_periods Σ_k Re(c_k e^{i κ_k (x + v τ_out)}) − Kfb e                (N m)
//! update:  c_k ← (1 − λ ρ) c_k − γ ρ · 2 e e^{−i κ_k (x − v τ_learn)} / P(f_k)
//!          with ρ = v Ts / L (passes per sample) and f_k = k v / L (Hz)
//! ```
//! * `P(f)` is the plant's force response to the hinge torque (N per N m, complex), given as a
//!   curve of points (frequency, gain, phase) measured once on the nominal plant and linearly
//!   interpolated; dividing by it makes the learning converge at the same rate at every
//!   harmonic and corrects the phase (the hinge torque is non-collocated: above the frame
//!   resonance the force responds in antiphase). A phase error below 90° still converges.
//! * `γ` (dimensionless, per pass) is the fraction of the harmonic error removed per pass:
//!   averaged over a pass, `2 e e^{−iκx}` is the error's harmonic amplitude `E_k`, so one pass
//!   gives `E_k ← (1 − γ) E_k` on the nominal plant. `λ` (per pass) is a forgetting factor.
//! * `τ_out` (s) is the actuator delay (the torque is evaluated where it will act); `τ_learn`
//!   (s) is the sensor delay (the error seen now was measured that long ago).
//! * Only harmonics with `f_k ≤ max_freq_hz` learn and play; the others decay by `λ`.
//! * `Kfb ≥ 0` is an optional proportional feedback for what is not periodic (0: off).
//!
//! Sign convention of the crate: the output is a hinge torque, positive raises the head.
//!
//! [`Repetitive::step`] allocates nothing: coefficients and the response curve are allocated at
//! construction.

use crate::{ControlError, ControlInput, Controller};
use std::f64::consts::PI;

/// Most harmonics per period.
pub const MAX_HARMONICS: usize = 4096;
/// Most points of the plant response curve.
pub const MAX_RESPONSE_POINTS: usize = 256;

/// One point of the plant's torque → contact-force response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResponsePoint {
    /// Frequency, Hz (`≥ 0`, strictly increasing along the curve).
    pub freq_hz: f64,
    /// Gain, N of contact force per N m of torque (`> 0`).
    pub gain_n_per_nm: f64,
    /// Phase of the force relative to the torque, degrees (finite; unwrap it along the curve).
    pub phase_deg: f64,
}

/// Parameters of [`Repetitive`]. Start from [`RepetitiveParams::default_for`] and override.
#[derive(Debug, Clone, PartialEq)]
pub struct RepetitiveParams {
    /// Sample period Ts, s (`> 0`, ≤ 10).
    pub sample_time_s: f64,
    /// Period of the first table, m (the span, 8.5 m, by default; `> 0`, ≤ 10 000).
    pub period_m: f64,
    /// Period of the optional second table, m (the busbar-joint spacing, 12 m, by default;
    /// `None`: one table only).
    pub second_period_m: Option<f64>,
    /// Harmonics per period (`1..=4096`). Default 8.
    pub harmonics: usize,
    /// Highest harmonic frequency that learns, Hz (`> 0`). Default 20 Hz (the statistic's band).
    pub max_freq_hz: f64,
    /// Learning gain γ per pass, dimensionless (`0 < γ ≤ 2`). Default 0.2 (0.3 diverged at 10–30 ms total delay on the paper plant: `docs/beyond.md`).
    pub learning_gain: f64,
    /// Forgetting factor λ per pass, dimensionless (`0 ≤ λ < 1`). Default 0.01.
    pub forgetting: f64,
    /// Learning lead τ_learn, s: the sensor delay (`0..=10`).
    pub learning_lead_s: f64,
    /// Output lead τ_out, s: the actuator delay (`0..=10`).
    pub output_lead_s: f64,
    /// The plant's response curve (`1..=256` points, frequencies strictly increasing). Default:
    /// one point, gain 1 N/N m, phase 0 (no plant knowledge).
    pub response: Vec<ResponsePoint>,
    /// Proportional feedback gain Kfb, N m per N (`≥ 0`, finite; 0: off). Default 0.
    pub feedback_gain: f64,
    /// Torque limit, N m (`None`: unlimited); the output is clamped to `[−L, L]` (`L > 0`).
    pub output_limit_nm: Option<f64>,
}

impl RepetitiveParams {
    /// Defaults for a sample time (s) and known sensor and actuator delays (s): periods 8.5 m
    /// and 12 m, 8 harmonics each up to 20 Hz, γ = 0.2, λ = 0.01, a flat unit response, no
    /// feedback, `learning_lead_s = sensor_delay_s`, `output_lead_s = actuator_delay_s`.
    pub fn default_for(sample_time_s: f64, sensor_delay_s: f64, actuator_delay_s: f64) -> Self {
        RepetitiveParams {
            sample_time_s,
            period_m: 8.5,
            second_period_m: Some(12.0),
            harmonics: 8,
            max_freq_hz: 20.0,
            learning_gain: 0.2,
            forgetting: 0.01,
            learning_lead_s: sensor_delay_s,
            output_lead_s: actuator_delay_s,
            response: vec![ResponsePoint {
                freq_hz: 0.0,
                gain_n_per_nm: 1.0,
                phase_deg: 0.0,
            }],
            feedback_gain: 0.0,
            output_limit_nm: None,
        }
    }

    /// Checks every field; the errors name `control.repetitive.<field>`.
    pub fn validate(&self) -> Result<(), ControlError> {
        let f = |name: &str| format!("control.repetitive.{name}");
        let pos = |name: &str, v: f64, max: f64| ControlError::check_positive(&f(name), v, max);
        pos("sample_time_s", self.sample_time_s, 10.0)?;
        pos("period_m", self.period_m, 10_000.0)?;
        if let Some(p) = self.second_period_m {
            pos("second_period_m", p, 10_000.0)?;
        }
        ControlError::check(
            (1..=MAX_HARMONICS).contains(&self.harmonics),
            f("harmonics"),
            self.harmonics,
            "1..=4096",
        )?;
        pos("max_freq_hz", self.max_freq_hz, 1.0e4)?;
        pos("learning_gain", self.learning_gain, 2.0)?;
        ControlError::check(
            self.forgetting.is_finite() && (0.0..1.0).contains(&self.forgetting),
            f("forgetting"),
            self.forgetting,
            "0 <= λ < 1",
        )?;
        ControlError::check_lead_s(&f("learning_lead_s"), self.learning_lead_s)?;
        ControlError::check_lead_s(&f("output_lead_s"), self.output_lead_s)?;
        let n = self.response.len();
        ControlError::check(
            (1..=MAX_RESPONSE_POINTS).contains(&n),
            f("response"),
            format_args!("{n} points"),
            "1..=256 points",
        )?;
        for (i, p) in self.response.iter().enumerate() {
            let ok_f = p.freq_hz.is_finite()
                && p.freq_hz >= 0.0
                && (i == 0 || p.freq_hz > self.response[i - 1].freq_hz);
            ControlError::check(
                ok_f,
                format_args!("control.repetitive.response[{i}].freq_hz"),
                p.freq_hz,
                ">= 0 and strictly increasing",
            )?;
            ControlError::check(
                p.gain_n_per_nm.is_finite() && p.gain_n_per_nm > 0.0,
                format_args!("control.repetitive.response[{i}].gain_n_per_nm"),
                p.gain_n_per_nm,
                "finite and > 0",
            )?;
            ControlError::check(
                p.phase_deg.is_finite(),
                format_args!("control.repetitive.response[{i}].phase_deg"),
                p.phase_deg,
                "finite",
            )?;
        }
        ControlError::check_nonneg(&f("feedback_gain"), self.feedback_gain)?;
        ControlError::check_torque_limit(self.output_limit_nm)?;
        Ok(())
    }

    /// The inverse of the response curve at `freq_hz` (Hz), as (re, im) in N m per N: linear
    /// interpolation of gain and phase, held constant beyond the ends.
    pub fn inverse_response(&self, freq_hz: f64) -> (f64, f64) {
        inverse_response(&self.response, freq_hz)
    }
}

/// The inverse of a measured response curve `r` (ascending frequencies, not empty) at
/// `freq_hz` (Hz), as (re, im) in N m per N: linear interpolation of gain and phase, held
/// constant beyond the ends. Shared by [`RepetitiveParams`] and [`crate::ilc`].
pub fn inverse_response(r: &[ResponsePoint], freq_hz: f64) -> (f64, f64) {
    let (g, ph) = if freq_hz <= r[0].freq_hz {
        (r[0].gain_n_per_nm, r[0].phase_deg)
    } else if freq_hz >= r[r.len() - 1].freq_hz {
        let l = r[r.len() - 1];
        (l.gain_n_per_nm, l.phase_deg)
    } else {
        let i = r.partition_point(|p| p.freq_hz <= freq_hz);
        let (a, b) = (r[i - 1], r[i]);
        let t = (freq_hz - a.freq_hz) / (b.freq_hz - a.freq_hz);
        (
            a.gain_n_per_nm + t * (b.gain_n_per_nm - a.gain_n_per_nm),
            a.phase_deg + t * (b.phase_deg - a.phase_deg),
        )
    };
    let ph = -ph.to_radians();
    (ph.cos() / g, ph.sin() / g)
}

/// A measured response curve `r` (ascending frequencies, not empty) itself at `freq_hz` (Hz), as
/// (re, im): the inverse of [`inverse_response`] (gain and phase interpolated linearly, held
/// constant beyond the ends).
pub fn response_at(r: &[ResponsePoint], freq_hz: f64) -> (f64, f64) {
    let (lr, li) = inverse_response(r, freq_hz);
    let g = lr * lr + li * li;
    (lr / g, -li / g)
}

/// The harmonic table of one period: `T(x) = Σ_k Re(c_k e^{i 2πk x / L})`.
#[derive(Debug, Clone, PartialEq)]
pub struct HarmonicTable {
    /// Period L, m.
    period_m: f64,
    /// Coefficients c_k = (re, im), N m, k = 1..=n.
    coeffs: Vec<(f64, f64)>,
}

impl HarmonicTable {
    /// A zero table of `harmonics` harmonics over `period_m` (m).
    pub fn new(period_m: f64, harmonics: usize) -> Self {
        HarmonicTable {
            period_m,
            coeffs: vec![(0.0, 0.0); harmonics],
        }
    }

    /// The period, m.
    pub fn period_m(&self) -> f64 {
        self.period_m
    }

    /// The coefficients `c_k` as (re, im), N m, for k = 1, 2, ….
    pub fn coeffs(&self) -> &[(f64, f64)] {
        &self.coeffs
    }

    /// The torque at position `x_m` (m), N m.
    #[inline]
    pub fn value_at(&self, x_m: f64) -> f64 {
        let th = 2.0 * PI * x_m.rem_euclid(self.period_m) / self.period_m;
        let mut u = 0.0;
        for (k, &(re, im)) in self.coeffs.iter().enumerate() {
            let (s, c) = (th * (k + 1) as f64).sin_cos();
            u += re * c - im * s;
        }
        u
    }

    /// The table as `n` samples at `x = (i + ½) L / n` (for plots), N m.
    pub fn sampled(&self, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| self.value_at((i as f64 + 0.5) * self.period_m / n as f64))
            .collect()
    }

    fn clear(&mut self) {
        self.coeffs.iter_mut().for_each(|c| *c = (0.0, 0.0));
    }
}

/// The position-indexed repetitive controller (see the module docs).
#[derive(Debug, Clone)]
pub struct Repetitive {
    params: RepetitiveParams,
    tables: Vec<HarmonicTable>,
    prev_x: Option<f64>,
}

impl Repetitive {
    /// Builds the controller; every parameter is checked ([`RepetitiveParams::validate`]).
    pub fn try_new(params: RepetitiveParams) -> Result<Self, ControlError> {
        params.validate()?;
        let mut tables = vec![HarmonicTable::new(params.period_m, params.harmonics)];
        if let Some(p) = params.second_period_m {
            tables.push(HarmonicTable::new(p, params.harmonics));
        }
        Ok(Repetitive {
            params,
            tables,
            prev_x: None,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &RepetitiveParams {
        &self.params
    }

    /// The learned tables (the first period first).
    pub fn tables(&self) -> &[HarmonicTable] {
        &self.tables
    }

    /// The feedforward torque of the tables at position `x_m` (m), N m (no feedback, no limit).
    pub fn feedforward_at(&self, x_m: f64) -> f64 {
        self.tables.iter().map(|t| t.value_at(x_m)).sum()
    }

    /// One learning update with error `e_n` (N) measured at position `x_m` (m) at speed
    /// `v_m_s` (m/s): the update line of the module docs. Allocation-free.
    pub fn learn(&mut self, e_n: f64, x_m: f64, v_m_s: f64) {
        let p = &self.params;
        for t in self.tables.iter_mut() {
            let l = t.period_m;
            let rho = v_m_s * p.sample_time_s / l;
            let th = 2.0 * PI * x_m.rem_euclid(l) / l;
            let keep = 1.0 - p.forgetting * rho;
            for (k, c) in t.coeffs.iter_mut().enumerate() {
                let kk = (k + 1) as f64;
                let fk = kk * v_m_s / l;
                c.0 *= keep;
                c.1 *= keep;
                if fk > p.max_freq_hz {
                    continue;
                }
                // 2 e e^{−iκx} / P(f_k)
                let (s, co) = (th * kk).sin_cos();
                let (dr, di) = (2.0 * e_n * co, -2.0 * e_n * s);
                let (pr, pi) = p.inverse_response(fk);
                let g = p.learning_gain * rho;
                c.0 -= g * (dr * pr - di * pi);
                c.1 -= g * (dr * pi + di * pr);
            }
        }
    }
}

impl Controller for Repetitive {
    fn step(&mut self, input: &ControlInput) -> f64 {
        let x = input.position_m;
        let e = input.error_n;
        let ts = self.params.sample_time_s;
        let v = match self.prev_x {
            Some(px) => ((x - px) / ts).max(0.0),
            None => 0.0,
        };
        self.prev_x = Some(x);
        if v > 0.0 && e.is_finite() {
            self.learn(e, x - v * self.params.learning_lead_s, v);
        }
        let p = &self.params;
        let xo = x + v * p.output_lead_s;
        let mut u: f64 = 0.0;
        for t in &self.tables {
            // Harmonics above the band do not play either.
            let kmax =
                ((p.max_freq_hz * t.period_m / v.max(1e-9)).floor() as usize).min(t.coeffs.len());
            let th = 2.0 * PI * xo.rem_euclid(t.period_m) / t.period_m;
            for (k, &(re, im)) in t.coeffs[..kmax].iter().enumerate() {
                let (s, c) = (th * (k + 1) as f64).sin_cos();
                u += re * c - im * s;
            }
        }
        if e.is_finite() {
            u -= p.feedback_gain * e;
        }
        match p.output_limit_nm {
            Some(l) => u.clamp(-l, l),
            None => u,
        }
    }

    fn reset(&mut self) {
        self.tables.iter_mut().for_each(HarmonicTable::clear);
        self.prev_x = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_response_interpolates_and_inverts() {
        let mut p = RepetitiveParams::default_for(1e-3, 0.0, 0.0);
        p.response = vec![
            ResponsePoint {
                freq_hz: 0.0,
                gain_n_per_nm: 1.0,
                phase_deg: 0.0,
            },
            ResponsePoint {
                freq_hz: 10.0,
                gain_n_per_nm: 3.0,
                phase_deg: -180.0,
            },
        ];
        // At 5 Hz: gain 2, phase −90° → inverse 0.5 e^{+i90°} = (0, 0.5).
        let (re, im) = p.inverse_response(5.0);
        assert!(re.abs() < 1e-12 && (im - 0.5).abs() < 1e-12, "{re} {im}");
        // Beyond the end: gain 3, phase −180° → (−1/3, 0).
        let (re, im) = p.inverse_response(50.0);
        assert!((re + 1.0 / 3.0).abs() < 1e-12 && im.abs() < 1e-12);
    }

    #[test]
    fn table_value_is_the_harmonic_sum() {
        let mut t = HarmonicTable::new(2.0, 2);
        t.coeffs = vec![(1.0, 0.0), (0.0, 1.0)];
        // x = 0.25: θ = π/4; Re(e^{iπ/4}) + Re(i e^{iπ/2}) = cos(π/4) − sin(π/2).
        let expect = (PI / 4.0).cos() - 1.0;
        assert!((t.value_at(0.25) - expect).abs() < 1e-12);
        assert!((t.value_at(2.25) - expect).abs() < 1e-12);
        assert!((t.value_at(-1.75) - expect).abs() < 1e-12);
    }

    #[test]
    fn bad_parameters_name_their_field() {
        let mut p = RepetitiveParams::default_for(1e-3, 0.02, 0.02);
        p.forgetting = 1.0;
        let e = Repetitive::try_new(p).unwrap_err().to_string();
        assert!(e.contains("control.repetitive.forgetting"), "{e}");
        let mut p = RepetitiveParams::default_for(1e-3, 0.02, 0.02);
        p.harmonics = 0;
        let e = Repetitive::try_new(p).unwrap_err().to_string();
        assert!(
            e.contains("control.repetitive.harmonics") && e.contains("1..=4096"),
            "{e}"
        );
        let mut p = RepetitiveParams::default_for(1e-3, 0.02, 0.02);
        p.learning_gain = f64::NAN;
        assert!(Repetitive::try_new(p).is_err());
    }
}
