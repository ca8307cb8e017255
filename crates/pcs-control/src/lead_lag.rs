//! A lead–lag compensator: a first-order phase-lead (or phase-lag) network around a gain,
//! discretised by the Tustin transform prewarped at its design frequency.
//!
//! ## Continuous design
//! ```text
//! C(s) = K (1 + s/ωz) / (1 + s/ωp),   ωz = ωc/√α,  ωp = ωc √α,  α = (1 + sin φ)/(1 − sin φ)
//! ```
//! `C(0) = K` (the DC gain), and the phase of `C(jω)` is largest (lead, `φ > 0`) or smallest
//! (lag, `φ < 0`) at the design frequency `ωc = √(ωz ωp)`, where it is exactly `φ`; the gain
//! there is `K √α`. `φ = 0` is the plain gain `K`.
//!
//! ## Discrete form (sample period `Ts`)
//! Tustin with prewarping, `s ← c (z − 1)/(z + 1)` with `c = ωc / tan(ωc Ts / 2)`, maps `jωc`
//! onto `e^{jωc Ts}`, so the discrete compensator has the continuous one's gain and phase at the
//! design frequency exactly, and its DC gain is `K` exactly:
//! ```text
//! v_k = b0 e_k + b1 e_{k-1} − a1 v_{k-1}
//! b0 = K (ωp/ωz) (c + ωz)/(c + ωp),  b1 = K (ωp/ωz) (ωz − c)/(c + ωp),  a1 = (ωp − c)/(c + ωp)
//! u_k = −sat(gain_scale · v_k)                                         (crate sign convention)
//! ```
//! with `e_0 = v_0 = 0` (the loop starts in its static state, where `e = 0`). The pole
//! `z = −a1` lies inside the unit circle for every valid parameter set (`c, ωp > 0`).
//! With an output limit `L`, the state `v` is clamped to `[−L/gain_scale, L/gain_scale]` before it
//! is stored, so the stored state is always the applied one.

use crate::pid::check_gain_scale;
use crate::{ControlError, ControlInput, Controller};

/// Parameters of [`LeadLag`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeadLagParams {
    /// DC gain K, N m of torque per N of contact-force error (`>= 0`).
    pub gain: f64,
    /// Design frequency fc = ωc/2π, Hz: where the phase lead (or lag) is largest. Must be above
    /// 0 and below the Nyquist frequency 1/(2 Ts).
    pub design_freq_hz: f64,
    /// Phase lead φ at the design frequency, degrees, in (−90, 90); negative is a phase lag.
    pub phase_deg: f64,
    /// Sample period Ts, s (`> 0`).
    pub sample_time_s: f64,
    /// Torque limit L, N m (`None`: unlimited).
    pub output_limit_nm: Option<f64>,
    /// Factor applied to the output (dimensionless, `>= 0`).
    pub gain_scale: f64,
}

/// The discrete lead–lag compensator (see the module docs). Allocation-free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeadLag {
    b0: f64,
    b1: f64,
    a1: f64,
    scale: f64,
    limit: Option<f64>,
    prev_e: f64,
    prev_v: f64,
}

impl LeadLag {
    /// Checks the parameters and computes the discrete coefficients.
    pub fn try_new(p: LeadLagParams) -> Result<Self, ControlError> {
        let ts = p.sample_time_s;
        ControlError::check_sample_time(ts)?;
        ControlError::check_nonneg("control.lead_lag.gain", p.gain)?;
        let nyquist = 0.5 / ts;
        ControlError::check_below_nyquist(
            "control.lead_lag.design_freq_hz",
            p.design_freq_hz,
            nyquist,
        )?;
        ControlError::check(
            p.phase_deg.is_finite() && p.phase_deg.abs() < 90.0,
            "control.lead_lag.phase_deg",
            p.phase_deg,
            "-90 < phase < 90",
        )?;
        check_gain_scale(p.gain_scale)?;
        ControlError::check_torque_limit(p.output_limit_nm)?;
        let wc = 2.0 * std::f64::consts::PI * p.design_freq_hz;
        let sin = p.phase_deg.to_radians().sin();
        let sqrt_alpha = ((1.0 + sin) / (1.0 - sin)).sqrt();
        let (wz, wp) = (wc / sqrt_alpha, wc * sqrt_alpha);
        let c = wc / (0.5 * wc * ts).tan();
        let k = p.gain * (wp / wz);
        Ok(LeadLag {
            b0: k * (c + wz) / (c + wp),
            b1: k * (wz - c) / (c + wp),
            a1: (wp - c) / (c + wp),
            scale: p.gain_scale,
            limit: p.output_limit_nm,
            prev_e: 0.0,
            prev_v: 0.0,
        })
    }

    /// The difference equation's coefficients `(b0, b1, a1)` (module docs).
    pub fn coefficients(&self) -> (f64, f64, f64) {
        (self.b0, self.b1, self.a1)
    }
}

impl Controller for LeadLag {
    fn step(&mut self, input: &ControlInput) -> f64 {
        let e = input.error_n;
        let mut v = self.b0 * e + self.b1 * self.prev_e - self.a1 * self.prev_v;
        if let Some(l) = self.limit {
            if self.scale > 0.0 {
                let bound = l / self.scale;
                v = v.clamp(-bound, bound);
            }
        }
        self.prev_e = e;
        self.prev_v = v;
        -(self.scale * v)
    }

    fn reset(&mut self) {
        self.prev_e = 0.0;
        self.prev_v = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ts = 1 ms, fc = 250 Hz: ωc Ts/2 = π/4, so c = ωc; φ = asin 0.8 gives α = 9, √α = 3,
    /// ωz = ωc/3, ωp = 3 ωc, and by hand b0 = 9K (4/3)/4 = 3K, b1 = 9K (−2/3)/4 = −1.5K,
    /// a1 = (3 − 1)/4 = 0.5.
    fn hand_case(gain: f64) -> LeadLagParams {
        LeadLagParams {
            gain,
            design_freq_hz: 250.0,
            phase_deg: 0.8f64.asin().to_degrees(),
            sample_time_s: 1e-3,
            output_limit_nm: None,
            gain_scale: 1.0,
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * (1.0 + b.abs())
    }

    #[test]
    fn coefficients_match_the_hand_computed_case() {
        let (b0, b1, a1) = LeadLag::try_new(hand_case(2.0)).unwrap().coefficients();
        assert!(close(b0, 6.0), "b0 = {b0}");
        assert!(close(b1, -3.0), "b1 = {b1}");
        assert!(close(a1, 0.5), "a1 = {a1}");
    }

    /// Unit step of error with K = 1: v = 3, 3 − 1.5 − 1.5 = 0, 1.5 − 0 = 1.5, 1.5 − 0.75 = 0.75,
    /// 1.5 − 0.375 = 1.125, … → K = 1 (u = −v).
    #[test]
    fn step_response_samples_by_hand() {
        let mut c = LeadLag::try_new(hand_case(1.0)).unwrap();
        for want in [3.0, 0.0, 1.5, 0.75, 1.125, 0.9375] {
            let u = c.step(&ControlInput::error(1.0));
            assert!(close(-u, want), "got {} want {want}", -u);
        }
        let mut last = 0.0;
        for _ in 0..200 {
            last = c.step(&ControlInput::error(1.0));
        }
        assert!(close(-last, 1.0), "final value {}", -last);
    }

    /// DC gain: the step response settles at −K for any design (K = 3.7, fc = 1.2 Hz, φ = 40°,
    /// Ts = 1 ms), and (b0 + b1)/(1 + a1) = K.
    #[test]
    fn dc_gain_is_k() {
        let p = LeadLagParams {
            gain: 3.7,
            design_freq_hz: 1.2,
            phase_deg: 40.0,
            ..hand_case(1.0)
        };
        let mut c = LeadLag::try_new(p).unwrap();
        let (b0, b1, a1) = c.coefficients();
        assert!(close((b0 + b1) / (1.0 + a1), 3.7));
        let mut u = 0.0;
        for _ in 0..20_000 {
            u = c.step(&ControlInput::error(1.0));
        }
        assert!((u + 3.7).abs() < 1e-9, "u = {u}");
    }

    /// Phase and gain of C(e^{jωc Ts}) from the coefficients: φ and K √α at the design frequency
    /// (prewarping), for leads and a lag; the hand case gives arg((3j − 1.5)/(j + 0.5)) =
    /// atan2(1, −0.5) − atan2(1, 0.5) = 53.13° = asin 0.8.
    #[test]
    fn phase_at_the_design_frequency() {
        for (fc, phi, ts) in [
            (250.0, 0.8f64.asin().to_degrees(), 1e-3),
            (1.2, 40.0, 1e-3),
            (5.0, -30.0, 2e-3),
        ] {
            let p = LeadLagParams {
                gain: 2.5,
                design_freq_hz: fc,
                phase_deg: phi,
                sample_time_s: ts,
                output_limit_nm: None,
                gain_scale: 1.0,
            };
            let (b0, b1, a1) = LeadLag::try_new(p).unwrap().coefficients();
            let w = 2.0 * std::f64::consts::PI * fc * ts;
            let (cr, ci) = (w.cos(), w.sin());
            // (b0 z + b1)/(z + a1) at z = e^{jw}
            let (nr, ni) = (b0 * cr + b1, b0 * ci);
            let (dr, di) = (cr + a1, ci);
            let phase = (ni.atan2(nr) - di.atan2(dr)).to_degrees();
            let gain = (nr.hypot(ni)) / (dr.hypot(di));
            let s = phi.to_radians().sin();
            let sqrt_alpha = ((1.0 + s) / (1.0 - s)).sqrt();
            assert!(
                (phase - phi).abs() < 1e-9,
                "fc {fc}: phase {phase} want {phi}"
            );
            assert!(close(gain, 2.5 * sqrt_alpha), "fc {fc}: gain {gain}");
        }
    }

    #[test]
    fn zero_phase_is_a_plain_gain() {
        let mut c = LeadLag::try_new(LeadLagParams {
            phase_deg: 0.0,
            ..hand_case(2.0)
        })
        .unwrap();
        for e in [1.0, -3.0, 0.5] {
            assert!(close(c.step(&ControlInput::error(e)), -2.0 * e));
        }
    }

    #[test]
    fn limit_clamps_without_windup_and_reset_restores() {
        let mut c = LeadLag::try_new(LeadLagParams {
            output_limit_nm: Some(2.0),
            gain_scale: 2.0,
            ..hand_case(1.0)
        })
        .unwrap();
        for _ in 0..50 {
            let u = c.step(&ControlInput::error(10.0));
            assert!(u.abs() <= 2.0 + 1e-12, "u = {u}");
        }
        // The stored state is the clamped one (|v| <= L/gain_scale = 1): with zero error the
        // output decays from the bound, v_k = -a1 v_{k-1} after the first sample.
        let u1 = c.step(&ControlInput::error(0.0));
        let u2 = c.step(&ControlInput::error(0.0));
        assert!(close(u2, -0.5 * u1), "u1 {u1} u2 {u2}");
        c.reset();
        // After reset the first sample is b0 e alone: 3 · 0.1 · gain_scale 2.
        assert!(close(-c.step(&ControlInput::error(0.1)), 0.6));
    }

    #[test]
    fn bad_parameters_name_the_field_and_range() {
        let cases: [(LeadLagParams, &str); 5] = [
            (
                LeadLagParams {
                    gain: -1.0,
                    ..hand_case(1.0)
                },
                "control.lead_lag.gain",
            ),
            (
                LeadLagParams {
                    design_freq_hz: 500.0,
                    ..hand_case(1.0)
                },
                "control.lead_lag.design_freq_hz",
            ),
            (
                LeadLagParams {
                    design_freq_hz: 0.0,
                    ..hand_case(1.0)
                },
                "control.lead_lag.design_freq_hz",
            ),
            (
                LeadLagParams {
                    phase_deg: 90.0,
                    ..hand_case(1.0)
                },
                "control.lead_lag.phase_deg",
            ),
            (
                LeadLagParams {
                    output_limit_nm: Some(0.0),
                    ..hand_case(1.0)
                },
                "control.torque_limit_nm",
            ),
        ];
        for (p, field) in cases {
            let err = LeadLag::try_new(p).unwrap_err().to_string();
            assert!(err.starts_with(field), "{err}");
            assert!(err.contains("range"), "{err}");
        }
    }
}
