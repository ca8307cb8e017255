//! `controller = "pid"`: the PID of the paper's Eq. (6) (`pcs_control::pid`). Its gains are the
//! `[control]` keys `kp`, `ki`, `kd` and `derivative_filter_ms`, which the fuzzy PIDs share; it
//! has no section of its own.

use super::{ControllerEntry, Handed};
use crate::scenario::Scenario;
use crate::SimError;
use pcs_control::pid::{Pid, PidParams};
use pcs_control::Controller;

/// The table's entry of the PID.
pub struct Entry;

impl ControllerEntry for Entry {
    fn build(s: &Scenario, _handed: &Handed) -> Result<Box<dyn Controller>, SimError> {
        Ok(Box::new(Pid::try_new(pid_params(s))?))
    }
}

/// The PID parameters of a scenario (SI: the derivative filter in s).
pub fn pid_params(s: &Scenario) -> PidParams {
    let ts = s.sample_time_s();
    let mut p = PidParams::paper(ts);
    p.kp = s.control.kp;
    p.ki = s.control.ki;
    p.kd = s.control.kd;
    if let Some(ms) = s.control.derivative_filter_ms {
        p.derivative_filter_s = ms * 1e-3;
    }
    p.output_limit_nm = s.control.torque_limit_nm;
    p.gain_scale = s.control.gain_scale;
    p
}
