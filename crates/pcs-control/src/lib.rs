//! # pcs-control: contact-force controllers that know nothing of pantographs
//!
//! This crate holds everything on the right-hand side of the paper's Fig. 1 that could run on the
//! pantograph's embedded computer: the [`Controller`] trait and its implementations (PID, paper
//! Eq. 6; fuzzy adaptive PID, Eq. 7 and Table 1; DMC, Eqs. 8–14; DMC-Fuzzy-PID, Fig. 12), the
//! sensor/actuator [`delay::DelayLine`] and discrete filters. It depends on no other pcsim crate.
//!
//! ## Sign convention (used by every controller here)
//! * The error is the paper's `e = Fc − f0` (Eq. 4), in newtons: positive when the contact force
//!   is above target.
//! * The controller output `u` is a torque in N m on the pantograph's lower-arm hinge, **positive
//!   in the sense that raises the head** (it adds to the air-spring uplift torque).
//! * Negative feedback therefore reads `u = −(Kp e + Ki ∫e dt + Kd ė)`: the paper's Eq. (6) with
//!   positive gains, applied against the error. A force above target makes `u < 0`, which lowers
//!   the head.
#![warn(missing_docs)]

/// What the loop hands a controller at each sample instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlInput {
    /// Contact-force error `e = Fc − f0` as the controller sees it (after the sensor delay), N.
    pub error_n: f64,
    /// Time of this sample since the start of the run, s.
    pub time_s: f64,
    /// Position of the pantograph along the line at this sample instant, m (the train knows it).
    pub position_m: f64,
}

impl ControlInput {
    /// The input that carries the error `error_n` (N) alone, at time 0 and position 0 (a
    /// controller that reads neither, or a test of one).
    pub fn error(error_n: f64) -> ControlInput {
        ControlInput {
            error_n,
            ..ControlInput::default()
        }
    }
}

/// PID gains in force: Kp in N m/N, Ki in N m/(N s), Kd in N m s/N.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gains {
    /// Proportional gain, N m per N of error.
    pub kp: f64,
    /// Integral gain, N m per (N s) of integrated error.
    pub ki: f64,
    /// Derivative gain, N m per (N/s) of error rate.
    pub kd: f64,
}

/// A sampled controller: called once every sample period with the delayed measurement.
///
/// Implementations must not allocate in [`Controller::step`]; it runs inside the time-step loop.
pub trait Controller: Send {
    /// Consumes one sample and returns the control torque `u` in N m (positive raises the head).
    fn step(&mut self, input: &ControlInput) -> f64;
    /// Returns the controller to its initial state (as at construction).
    fn reset(&mut self);
    /// The PID gains in force at the last step, for controllers that schedule them.
    fn gains(&self) -> Option<Gains> {
        None
    }
}

/// Errors of controller construction: each names the parameter, its value and the valid range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// A parameter is outside its valid range.
    #[error("{name} = {value} is out of range: {range}")]
    OutOfRange {
        /// Parameter name as the user writes it (e.g. `control.dmc.prediction_horizon`).
        name: String,
        /// The offending value, formatted.
        value: String,
        /// The valid range in words.
        range: String,
    },
}

impl ControlError {
    /// Shorthand for [`ControlError::OutOfRange`].
    pub fn out_of_range(name: &str, value: impl std::fmt::Display, range: &str) -> Self {
        ControlError::OutOfRange {
            name: name.to_string(),
            value: value.to_string(),
            range: range.to_string(),
        }
    }

    /// The range check every parameter goes through: `Ok` when `ok` holds, else the error naming
    /// the parameter `name`, its `value` and the valid `range` in words. Nothing is formatted
    /// unless the check fails (pass `format_args!` for a name or range built from values).
    pub fn check(
        ok: bool,
        name: impl std::fmt::Display,
        value: impl std::fmt::Display,
        range: impl std::fmt::Display,
    ) -> Result<(), Self> {
        if ok {
            Ok(())
        } else {
            Err(Self::out_of_range(
                &name.to_string(),
                value,
                &range.to_string(),
            ))
        }
    }

    /// `Ok` when `v` is finite, `> 0` and `<= max`; else the error for `name`.
    pub(crate) fn check_positive(name: &str, v: f64, max: f64) -> Result<(), Self> {
        let ok = v.is_finite() && v > 0.0 && v <= max;
        Self::check(ok, name, v, format_args!("> 0 and <= {max}"))
    }

    /// `Ok` when `v` is finite and `>= 0`; else the error for `name`.
    pub(crate) fn check_nonneg(name: &str, v: f64) -> Result<(), Self> {
        Self::check(v.is_finite() && v >= 0.0, name, v, "finite and >= 0")
    }

    /// `Ok` when the time `v` (s) is finite and in `0..=10`; else the error for `name`.
    pub(crate) fn check_lead_s(name: &str, v: f64) -> Result<(), Self> {
        Self::check(
            v.is_finite() && (0.0..=10.0).contains(&v),
            name,
            v,
            "0..=10 s",
        )
    }

    /// `Ok` when the sample time `ts` (s) is finite, `> 0` and at most 10 s; else the error
    /// naming `control.sample_time_ms` (in ms, as the scenario writes it).
    pub(crate) fn check_sample_time(ts: f64) -> Result<(), Self> {
        let ok = ts.is_finite() && ts > 0.0 && ts <= 10.0;
        Self::check(
            ok,
            "control.sample_time_ms",
            ts * 1e3,
            "> 0 and <= 10000 ms",
        )
    }

    /// `Ok` when the frequency `f` (Hz) is finite, `> 0` and below `nyquist` (Hz); else the
    /// error for `name`.
    pub(crate) fn check_below_nyquist(
        name: impl std::fmt::Display,
        f: f64,
        nyquist: f64,
    ) -> Result<(), Self> {
        let ok = f.is_finite() && f > 0.0 && f < nyquist;
        let range =
            format_args!("> 0 and below the Nyquist frequency (half the sample rate) {nyquist} Hz");
        Self::check(ok, name, f, range)
    }

    /// `Ok` when the torque limit `limit` (N m) is absent, or finite and `> 0`; else the error
    /// naming `control.torque_limit_nm`.
    pub(crate) fn check_torque_limit(limit: Option<f64>) -> Result<(), Self> {
        match limit {
            Some(l) => Self::check(
                l.is_finite() && l > 0.0,
                "control.torque_limit_nm",
                l,
                "finite and > 0",
            ),
            None => Ok(()),
        }
    }
}

/// A controller that always returns zero (the uncontrolled pantograph).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoControl;

impl Controller for NoControl {
    fn step(&mut self, _input: &ControlInput) -> f64 {
        0.0
    }
    fn reset(&mut self) {}
}

pub mod delay;
pub mod dmc;
pub mod dmc_fuzzy;
pub mod filter;
pub mod fuzzy;
pub mod ilc;
pub mod lag;
pub mod lead_lag;
pub mod line_maps;
pub mod narrowband;
pub mod pid;
pub mod repetitive;
#[cfg(test)]
mod test_rng;

#[cfg(test)]
mod tests {
    use super::ControlError;

    #[test]
    fn a_failed_check_names_field_value_and_range() {
        assert_eq!(ControlError::check(true, "x", 1, "never shown"), Ok(()));
        let err = ControlError::check(false, format_args!("a[{}]", 2), 1.5, "> 2").unwrap_err();
        assert_eq!(err.to_string(), "a[2] = 1.5 is out of range: > 2");
        let err = ControlError::check_positive("b", 0.0, 3.0).unwrap_err();
        assert_eq!(err.to_string(), "b = 0 is out of range: > 0 and <= 3");
        assert!(ControlError::check_positive("b", 3.0, 3.0).is_ok());
        assert!(ControlError::check_nonneg("c", 0.0).is_ok());
        assert!(ControlError::check_nonneg("c", f64::INFINITY).is_err());
        let err = ControlError::check_below_nyquist("f", 250.0, 250.0).unwrap_err();
        assert_eq!(
            err.to_string(),
            "f = 250 is out of range: > 0 and below the Nyquist frequency (half the sample rate) \
             250 Hz"
        );
        assert!(ControlError::check_below_nyquist("f", 249.9, 250.0).is_ok());
        let err = ControlError::check_sample_time(10.5).unwrap_err();
        assert_eq!(
            err.to_string(),
            "control.sample_time_ms = 10500 is out of range: > 0 and <= 10000 ms"
        );
        assert!(ControlError::check_torque_limit(None).is_ok());
        for bad in [0.0, -1.0, f64::NAN] {
            let err = ControlError::check_torque_limit(Some(bad)).unwrap_err();
            assert_eq!(
                err.to_string(),
                format!("control.torque_limit_nm = {bad} is out of range: finite and > 0")
            );
        }
    }
}
