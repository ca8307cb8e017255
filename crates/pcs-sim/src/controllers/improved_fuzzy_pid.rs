//! `controller = "improved-fuzzy-pid"`: the fuzzy adaptive PID with the paper's improved ΔKp
//! rules (Table 1), set by `[control.fuzzy]` (the section of [`super::fuzzy_pid`]) and the PID
//! gains of `[control]`.

use super::{ControllerEntry, Handed};
use crate::scenario::Scenario;
use crate::SimError;
use pcs_control::fuzzy::FuzzyPid;
use pcs_control::Controller;

/// The table's entry of the improved fuzzy PID.
pub struct Entry;

impl ControllerEntry for Entry {
    fn build(s: &Scenario, _handed: &Handed) -> Result<Box<dyn Controller>, SimError> {
        let cfg = super::fuzzy_pid::fuzzy_config(s)?;
        Ok(Box::new(FuzzyPid::try_new(cfg, s.sample_time_s())?))
    }
}
