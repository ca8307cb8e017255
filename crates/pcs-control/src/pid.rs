//! The paper's PID controller (Eq. 6) in discrete form, and the reusable [`PidCore`].
//!
//! ## Discrete form (sample period `Ts`, derivative filter time constant `Tf`)
//! ```text
//! I_k = I_{k-1} + Ts e_k                                  (backward-Euler integral)
//! D_k = (Tf D_{k-1} + e_k − e_{k-1}) / (Tf + Ts)          (backward-Euler of s/(Tf s + 1))
//! v_k = Kp e_k + Ki I_k + Kd D_k
//! u_k = −sat(v_k)                                         (crate sign convention)
//! ```
//! with `I_0 = 0`, `D_0 = 0`, `e_0 = 0` (the loop fills its delay lines with the static state,
//! where `e = 0`, so the first sample sees no spurious derivative kick beyond the real error).
//! `Tf = 0` gives the plain backward difference `(e_k − e_{k-1}) / Ts`.
//!
//! **Anti-windup** (only when an output limit `L` is set): conditional integration. If the
//! unsaturated `v_k` computed with the new integral exceeds `L` in magnitude *and* the integral
//! increment `Ki Ts e_k` has the sign of `v_k` (integrating would deepen the saturation), the
//! integral keeps its previous value `I_{k-1}`; the output is then clamped to `[−L, L]`. The
//! integral can always move in the direction that leaves saturation, so the controller recovers
//! as soon as the error changes sign.
//!
//! **Time-varying gains** ([`PidCore::update`] takes the gains per call) multiply the states:
//! this is the positional form, so a gain change acts on the whole accumulated integral at once.

use crate::{ControlError, ControlInput, Controller, Gains};

/// Parameters of [`Pid`]. Build with [`PidParams::paper`] and override fields as needed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidParams {
    /// Proportional gain Kp, N m of torque per N of contact-force error.
    /// Paper value (§3.2): 3.7. Larger values stiffen the force regulation but, with a delay,
    /// push the loop towards instability first.
    pub kp: f64,
    /// Integral gain Ki, N m per (N s) of integrated error. Paper value: 7.5. It removes the
    /// steady offset from the target force `f0`; at 1 kHz it changes the torque by 7.5 mN m per
    /// N of error per sample.
    pub ki: f64,
    /// Derivative gain Kd, N m per (N/s) of error rate (N m s per N). Paper value: 0.0049. At the
    /// contact-force rates of a 200 km/h run (up to ≈ 1000 N/s) it contributes up to ≈ 5 N m.
    pub kd: f64,
    /// Sample period Ts, s. Typical: 0.001 (1 kHz). Must be `> 0`.
    pub sample_time_s: f64,
    /// Time constant Tf of the first-order filter on the derivative, s. `0` disables the filter.
    /// Default in [`PidParams::paper`]: `3 Ts` (3 ms at 1 kHz, a corner at 1/(2π·3 ms) ≈ 53 Hz,
    /// above the 0–20 Hz band the EN 50317 statistics look at, so the filter removes sample-rate
    /// noise without touching that band much).
    pub derivative_filter_s: f64,
    /// Torque limit L, N m (`None`: unlimited). When set, the output is clamped to `[−L, L]` and
    /// the integral is frozen while integrating would deepen the saturation (see the module docs).
    pub output_limit_nm: Option<f64>,
    /// Factor applied to all three gains (dimensionless, `>= 0`; 1 = the gains as given).
    /// Scenario key `control.gain_scale`.
    pub gain_scale: f64,
}

impl PidParams {
    /// The paper's PID (Kp 3.7, Ki 7.5, Kd 0.0049) sampled every `sample_time_s`, with the
    /// derivative filtered at `Tf = 3 Ts`, no torque limit and `gain_scale = 1`.
    pub fn paper(sample_time_s: f64) -> Self {
        PidParams {
            kp: 3.7,
            ki: 7.5,
            kd: 0.0049,
            sample_time_s,
            derivative_filter_s: 3.0 * sample_time_s,
            output_limit_nm: None,
            gain_scale: 1.0,
        }
    }

    /// The gains after `gain_scale`.
    pub fn scaled_gains(&self) -> Gains {
        Gains {
            kp: self.kp * self.gain_scale,
            ki: self.ki * self.gain_scale,
            kd: self.kd * self.gain_scale,
        }
    }
}

/// Checks a `gain_scale`-like factor: finite and `>= 0`.
pub(crate) fn check_gain_scale(v: f64) -> Result<(), ControlError> {
    ControlError::check_nonneg("control.gain_scale", v)
}

/// The PID states and the discrete update, shared by [`Pid`] and the fuzzy PID (which feeds it
/// scheduled gains every sample). Allocation-free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidCore {
    /// Sample period Ts, s.
    ts: f64,
    /// Derivative filter time constant Tf, s.
    tf: f64,
    /// Torque limit, N m.
    limit: Option<f64>,
    /// Integral of the error I_k, N s.
    integral: f64,
    /// Previous error e_{k-1}, N.
    prev_e: f64,
    /// Filtered error rate D_k, N/s.
    deriv: f64,
}

impl PidCore {
    /// A core with sample period `sample_time_s` (s, `> 0`), derivative filter time constant
    /// `derivative_filter_s` (s, `>= 0`) and optional torque limit `output_limit_nm` (N m, `> 0`).
    pub fn try_new(
        sample_time_s: f64,
        derivative_filter_s: f64,
        output_limit_nm: Option<f64>,
    ) -> Result<Self, ControlError> {
        ControlError::check_sample_time(sample_time_s)?;
        ControlError::check(
            derivative_filter_s.is_finite() && derivative_filter_s >= 0.0,
            "control.derivative_filter_ms",
            derivative_filter_s * 1e3,
            "finite and >= 0",
        )?;
        if let Some(l) = output_limit_nm {
            ControlError::check(
                l.is_finite() && l > 0.0,
                "control.output_limit_nm",
                l,
                "finite and > 0 (or absent for no limit)",
            )?;
        }
        Ok(PidCore {
            ts: sample_time_s,
            tf: derivative_filter_s,
            limit: output_limit_nm,
            integral: 0.0,
            prev_e: 0.0,
            deriv: 0.0,
        })
    }

    /// The filtered error rate `D_k` (N/s) that [`PidCore::update`] would use for error `e` (N),
    /// without changing the state. The fuzzy PID schedules its gains on it before updating.
    #[inline]
    pub fn peek_derivative(&self, e: f64) -> f64 {
        (self.tf * self.deriv + (e - self.prev_e)) / (self.tf + self.ts)
    }

    /// One sample: error `e` (N, `Fc − f0`) with gains `g`; returns the torque `u` (N m,
    /// positive raises the head), `u = −sat(Kp e + Ki I + Kd D)`.
    #[inline]
    pub fn update(&mut self, e: f64, g: Gains) -> f64 {
        let d = self.peek_derivative(e);
        let mut integral = self.integral + self.ts * e;
        let mut v = g.kp * e + g.ki * integral + g.kd * d;
        if let Some(l) = self.limit {
            if v.abs() > l && g.ki * e * v > 0.0 {
                // Integrating would deepen the saturation: freeze the integral.
                integral = self.integral;
                v = g.kp * e + g.ki * integral + g.kd * d;
            }
            v = v.clamp(-l, l);
        }
        self.integral = integral;
        self.prev_e = e;
        self.deriv = d;
        // `0.0 - v` rather than `-v`: zero gains give +0.0, bit-identical to no control.
        0.0 - v
    }

    /// The filtered error rate `D_k` used at the last update, N/s.
    pub fn derivative(&self) -> f64 {
        self.deriv
    }

    /// The error integral `I_k` after the last update, N s.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Sample period Ts, s.
    pub fn sample_time_s(&self) -> f64 {
        self.ts
    }

    /// Returns the states to zero (`I = 0`, `D = 0`, previous error 0).
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.prev_e = 0.0;
        self.deriv = 0.0;
    }
}

/// The paper's PID (Eq. 6) with fixed gains: `u = −(Kp e + Ki I + Kd D)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pid {
    params: PidParams,
    gains: Gains,
    core: PidCore,
}

impl Pid {
    /// Validates `params` (errors name the scenario key `control.<field>`; times are reported
    /// in ms as `control.sample_time_ms`, `control.derivative_filter_ms`).
    pub fn try_new(params: PidParams) -> Result<Self, ControlError> {
        let core = PidCore::try_new(
            params.sample_time_s,
            params.derivative_filter_s,
            params.output_limit_nm,
        )?;
        ControlError::check_nonneg("control.kp", params.kp)?;
        ControlError::check_nonneg("control.ki", params.ki)?;
        ControlError::check_nonneg("control.kd", params.kd)?;
        check_gain_scale(params.gain_scale)?;
        Ok(Pid {
            params,
            gains: params.scaled_gains(),
            core,
        })
    }

    /// The validated parameters.
    pub fn params(&self) -> &PidParams {
        &self.params
    }

    /// The PID states.
    pub fn core(&self) -> &PidCore {
        &self.core
    }
}

impl Controller for Pid {
    #[inline]
    fn step(&mut self, input: &ControlInput) -> f64 {
        self.core.update(input.error_n, self.gains)
    }

    fn reset(&mut self) {
        self.core.reset();
    }

    /// The fixed gains after `gain_scale`.
    fn gains(&self) -> Option<Gains> {
        Some(self.gains)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gains `kp`, `ki`, `kd` sampled every `ts` (s), with no derivative filter, no limit and
    /// `gain_scale = 1`.
    fn unfiltered(kp: f64, ki: f64, kd: f64, ts: f64) -> PidParams {
        PidParams {
            kp,
            ki,
            kd,
            derivative_filter_s: 0.0,
            ..PidParams::paper(ts)
        }
    }

    #[test]
    fn pure_integral_accumulates_backward_euler() {
        // Ki = 2, Ts = 0.5: I = 0.5, 1.0, 1.5 for e = 1; u = −Ki I = −1, −2, −3.
        let mut pid = Pid::try_new(unfiltered(0.0, 2.0, 0.0, 0.5)).unwrap();
        assert_eq!(pid.step(&ControlInput::error(1.0)), -1.0);
        assert_eq!(pid.step(&ControlInput::error(1.0)), -2.0);
        assert_eq!(pid.step(&ControlInput::error(1.0)), -3.0);
        pid.reset();
        assert_eq!(pid.step(&ControlInput::error(1.0)), -1.0);
    }

    #[test]
    fn unfiltered_derivative_is_backward_difference() {
        // Kd = 1, Ts = 0.25, Tf = 0: D = (e_k − e_{k−1}) / Ts = 4, 8, −12 for e = 1, 3, 0.
        let mut pid = Pid::try_new(unfiltered(0.0, 0.0, 1.0, 0.25)).unwrap();
        assert_eq!(pid.step(&ControlInput::error(1.0)), -4.0);
        assert_eq!(pid.step(&ControlInput::error(3.0)), -8.0);
        assert_eq!(pid.step(&ControlInput::error(0.0)), 12.0);
        assert_eq!(pid.core().derivative(), -12.0);
    }

    #[test]
    fn peek_does_not_change_state() {
        let mut c = PidCore::try_new(0.001, 0.003, None).unwrap();
        let g = Gains {
            kp: 1.0,
            ki: 1.0,
            kd: 1.0,
        };
        c.update(2.0, g);
        let before = c;
        let d = c.peek_derivative(5.0);
        assert_eq!(c, before);
        c.update(5.0, g);
        assert_eq!(c.derivative(), d);
    }

    #[test]
    fn invalid_parameters_are_named() {
        let base = PidParams::paper(0.001);
        let cases: [(PidParams, &str); 7] = [
            (
                PidParams {
                    sample_time_s: 0.0,
                    ..base
                },
                "control.sample_time_ms",
            ),
            (PidParams { kp: -1.0, ..base }, "control.kp"),
            (
                PidParams {
                    ki: f64::NAN,
                    ..base
                },
                "control.ki",
            ),
            (
                PidParams {
                    kd: f64::INFINITY,
                    ..base
                },
                "control.kd",
            ),
            (
                PidParams {
                    derivative_filter_s: -1e-3,
                    ..base
                },
                "control.derivative_filter_ms",
            ),
            (
                PidParams {
                    output_limit_nm: Some(0.0),
                    ..base
                },
                "control.output_limit_nm",
            ),
            (
                PidParams {
                    gain_scale: -0.5,
                    ..base
                },
                "control.gain_scale",
            ),
        ];
        for (p, name) in cases {
            let msg = Pid::try_new(p).unwrap_err().to_string();
            assert!(msg.starts_with(name), "{msg}");
            assert!(msg.contains("out of range"), "{msg}");
        }
    }
}
