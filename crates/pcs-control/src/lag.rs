//! Actuator bandwidth and torque limit (both optional and off by default in the loop).
//!
//! [`FirstOrderLag`] is the exact zero-order-hold discretisation of `τ ẏ + y = u`:
//! `y[n+1] = y[n] + (1 − exp(−dt/τ)) (u[n] − y[n])`, exact when `u` is held constant over each
//! step `dt`. [`saturate`] clamps a torque to a symmetric limit.

use crate::ControlError;

/// A first-order lag `1 / (τ s + 1)`, discretised exactly for a held input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrderLag {
    /// Time constant τ, s (`0` makes the lag a pass-through).
    tau_s: f64,
    /// Step dt, s.
    dt_s: f64,
    /// Blend factor `1 − exp(−dt/τ)`, dimensionless, in (0, 1].
    alpha: f64,
    /// Output `y[n]`, in the unit of the input (N m for the actuator).
    y: f64,
}

impl FirstOrderLag {
    /// A lag of time constant `tau_s` (s, finite, `>= 0`; `0` = no lag) stepped every `dt_s`
    /// (s, finite, `> 0`), starting at output `y0`.
    ///
    /// Errors name the scenario keys `control.actuator_tau_ms` and `control.actuator_dt_ms`
    /// (values reported in ms).
    pub fn try_new(tau_s: f64, dt_s: f64, y0: f64) -> Result<Self, ControlError> {
        ControlError::check(
            tau_s.is_finite() && tau_s >= 0.0,
            "control.actuator_tau_ms",
            tau_s * 1e3,
            "finite and >= 0",
        )?;
        ControlError::check(
            dt_s.is_finite() && dt_s > 0.0,
            "control.actuator_dt_ms",
            dt_s * 1e3,
            "finite and > 0",
        )?;
        let alpha = if tau_s == 0.0 {
            1.0
        } else {
            -(-dt_s / tau_s).exp_m1()
        };
        Ok(FirstOrderLag {
            tau_s,
            dt_s,
            alpha,
            y: y0,
        })
    }

    /// Advances one step with input `u` (held over the step) and returns the new output.
    #[inline]
    pub fn step(&mut self, u: f64) -> f64 {
        self.y += self.alpha * (u - self.y);
        self.y
    }

    /// The current output.
    pub fn output(&self) -> f64 {
        self.y
    }

    /// Sets the output (state) to `y0`.
    pub fn reset(&mut self, y0: f64) {
        self.y = y0;
    }

    /// Time constant τ, s.
    pub fn tau_s(&self) -> f64 {
        self.tau_s
    }

    /// Step dt, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The per-step blend factor `1 − exp(−dt/τ)` (dimensionless).
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
}

/// Clamps `u` to `[−limit, limit]`; `None` leaves it unchanged.
///
/// The limit is expected positive (validated where it is configured); a NaN `u` stays NaN so that
/// the loop's blow-up detection sees it.
#[inline]
pub fn saturate(u: f64, limit: Option<f64>) -> f64 {
    match limit {
        Some(l) if u > l => l,
        Some(l) if u < -l => -l,
        _ => u,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_response_matches_exponential() {
        // y(t) = 1 − exp(−t/τ) for a unit step; exact at the sample instants.
        let (tau, dt) = (0.02, 0.001);
        let mut lag = FirstOrderLag::try_new(tau, dt, 0.0).unwrap();
        for n in 1..=100 {
            let y = lag.step(1.0);
            let t = n as f64 * dt;
            assert!((y - (1.0 - (-t / tau).exp())).abs() < 1e-13, "n = {n}");
        }
    }

    #[test]
    fn decay_from_initial_state() {
        // Zero input: y(t) = y0 exp(−t/τ).
        let mut lag = FirstOrderLag::try_new(0.005, 0.0005, 3.0).unwrap();
        let mut y = 0.0;
        for _ in 0..10 {
            y = lag.step(0.0);
        }
        assert!((y - 3.0 * (-1.0f64).exp()).abs() < 1e-13);
    }

    #[test]
    fn zero_tau_is_pass_through() {
        let mut lag = FirstOrderLag::try_new(0.0, 0.001, 0.0).unwrap();
        assert_eq!(lag.alpha(), 1.0);
        assert_eq!(lag.step(4.25), 4.25);
    }

    #[test]
    fn invalid_parameters_are_named() {
        let e = FirstOrderLag::try_new(-1.0, 0.001, 0.0).unwrap_err();
        assert!(e.to_string().contains("control.actuator_tau_ms"));
        let e = FirstOrderLag::try_new(0.01, 0.0, 0.0).unwrap_err();
        assert!(e.to_string().contains("control.actuator_dt_ms"));
        assert!(FirstOrderLag::try_new(f64::NAN, 0.001, 0.0).is_err());
    }

    #[test]
    fn saturate_clamps_symmetrically() {
        assert_eq!(saturate(5.0, Some(2.0)), 2.0);
        assert_eq!(saturate(-5.0, Some(2.0)), -2.0);
        assert_eq!(saturate(1.5, Some(2.0)), 1.5);
        assert_eq!(saturate(-1e9, None), -1e9);
        assert!(saturate(f64::NAN, Some(1.0)).is_nan());
    }
}
