//! `controller = "dmc-fuzzy-pid"`: DMC feeding the improved fuzzy PID (the paper's Fig. 12,
//! `pcs_control::dmc_fuzzy`), set by `[control.dmc]` (its wiring among them) and
//! `[control.fuzzy]`, the sections of [`super::dmc`] and [`super::fuzzy_pid`]. Its caller hands
//! it the identified step response.

use super::{ControllerEntry, ControllerKind, Handed, Needs};
use crate::scenario::Scenario;
use crate::SimError;
use pcs_control::dmc_fuzzy::DmcFuzzyPid;
use pcs_control::Controller;

/// The table's entry of DMC-Fuzzy-PID.
pub struct Entry;

impl ControllerEntry for Entry {
    const NEEDS: Needs = Needs::StepResponse;
    const PREDICTS_WITH_DMC: bool = true;

    fn build(s: &Scenario, handed: &Handed) -> Result<Box<dyn Controller>, SimError> {
        let a = handed.step_response.ok_or_else(|| {
            super::missing(ControllerKind::DmcFuzzyPid, "needs an identified step response")
        })?;
        let params = super::dmc::dmc_params(s, a);
        let cfg = super::fuzzy_pid::fuzzy_config(s)?;
        let wiring = s.control.dmc.wiring;
        Ok(Box::new(DmcFuzzyPid::try_new(
            params,
            cfg,
            wiring,
            s.sample_time_s(),
        )?))
    }
}
