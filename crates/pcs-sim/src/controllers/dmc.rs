//! `controller = "dmc"`: dynamic matrix control (the paper's Eqs. 8–14, `pcs_control::dmc`),
//! and its section `[control.dmc]`, which DMC-Fuzzy-PID reads too. Its caller hands it the
//! identified step response (`crate::identify`, or `control.dmc.step_response_csv`).

use super::{ControllerEntry, ControllerKind, Handed, Needs};
use crate::scenario::schema::{closed, ints, opt_field, req, Field, Range, Ty, CTRL};
use crate::scenario::validate::{MAX_DMC_HORIZON as HMAX, MAX_IDENTIFICATION_STEPS as IDMAX};
use crate::scenario::{DmcFuzzyWiring, Scenario, ScenarioError};
use crate::SimError;
use pcs_control::dmc::{ControlWeight, Dmc, DmcParams};
use pcs_control::Controller;
use serde::{Deserialize, Serialize};

/// The table's entry of DMC.
pub struct Entry;

impl ControllerEntry for Entry {
    const NEEDS: Needs = Needs::StepResponse;
    const PREDICTS_WITH_DMC: bool = true;

    /// Its rows of the field table.
    #[rustfmt::skip]
    const FIELDS: &'static [Field] = &[
        // [control.dmc]
        opt_field!(control.dmc.model_horizon, Ty::Int, "samples", ints(1, HMAX as u64),
            "Model horizon N (step-response coefficients).", "", CTRL),
        opt_field!(control.dmc.prediction_horizon, Ty::Int, "samples", ints(1, HMAX as u64),
            "Prediction horizon P.", "<= model_horizon; > loop delay / Ts for the DMC controllers",
            CTRL),
        opt_field!(control.dmc.control_horizon, Ty::Int, "samples", ints(1, HMAX as u64),
            "Control horizon M.", "<= prediction_horizon", CTRL),
        opt_field!(control.dmc.control_weight, Ty::Float, "(N/(N m))²", closed(0.0, 1.0e12),
            "Control weight r (R = r I).", "", CTRL),
        req("control.dmc.wiring",
            Ty::Choice(&["predicted-error", "dmc-plus-correction", "literal"]), "", Range::Any,
            "How DMC and the fuzzy PID are combined.", "",
            |s| crate::scenario::enum_name(&s.control.dmc.wiring).as_str().into()),
        opt_field!(control.dmc.identification_steps, Ty::Int, "samples", ints(1, IDMAX as u64),
            "Samples of the step-response identification run.", "", CTRL),
        req("control.dmc.step_response_csv", Ty::Text, "", Range::Any,
            "Step-response model file to load instead of identifying: a step_response.csv as written \
             by `pcsim run` or `pcsim identify` (columns sample, time_s, mean_n_per_nm; sampled every \
             Ts; coefficients zero within the loop delay). Relative to this file's directory (to the \
             working directory with --set). \"\": identify the model.", "",
            |s| s.control.dmc.step_response_csv.as_str().into()),
    ];
    const SECTIONS: &'static [(&'static str, &'static str)] = &[
        (
            "control.dmc",
            "Dynamic matrix control (paper Eqs. 8–14). Absent values take the controller's defaults. \
             The paper requires M <= P <= N and P > (sensor + actuator delay) / Ts.",
        ),
    ];

    /// For a controller that predicts with the DMC (the others do not read the prediction and
    /// control horizons): the paper's M <= P <= N, and P beyond the loop delay.
    fn check(s: &Scenario) -> Result<(), ScenarioError> {
        if !s.control.controller.predicts_with_dmc() {
            return Ok(());
        }
        let d = &s.control.dmc;
        // The paper: M <= P <= N.
        if let (Some(m), Some(p)) = (d.control_horizon, d.prediction_horizon) {
            if m > p {
                return Err(ScenarioError::field(
                    "control.dmc.control_horizon",
                    m,
                    format!("must be <= control.dmc.prediction_horizon = {p} (M <= P)"),
                ));
            }
        }
        if let (Some(p), Some(n)) = (d.prediction_horizon, d.model_horizon) {
            if p > n {
                return Err(ScenarioError::field(
                    "control.dmc.prediction_horizon",
                    p,
                    format!("must be <= control.dmc.model_horizon = {n} (P <= N)"),
                ));
            }
        }
        // The paper: P > τ/T, or the prediction never sees past the delay.
        if let Some(p) = d.prediction_horizon {
            let tau = s.sensor_delay_samples() + s.actuator_delay_samples();
            if (p as usize) <= tau {
                return Err(ScenarioError::field(
                    "control.dmc.prediction_horizon",
                    p,
                    format!(
                        "must exceed the loop delay (sensor + actuator) of {tau} samples \
                         (P > τ/Ts)"
                    ),
                ));
            }
        }
        Ok(())
    }

    fn build(s: &Scenario, handed: &Handed) -> Result<Box<dyn Controller>, SimError> {
        let a = handed
            .step_response
            .ok_or_else(|| super::missing(ControllerKind::Dmc, "needs an identified step response"))?;
        Ok(Box::new(Dmc::try_new(dmc_params(s, a))?))
    }
}

/// `[control.dmc]`: paper Eqs. (8)–(14). Absent values: controller defaults.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DmcConfig {
    /// Model horizon N (number of step-response coefficients), samples.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_horizon: Option<u32>,
    /// Prediction horizon P, samples.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prediction_horizon: Option<u32>,
    /// Control horizon M, samples.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control_horizon: Option<u32>,
    /// Control weight r (R = r·I), in (N/(N m))² — the squared ratio of the error to the torque.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control_weight: Option<f64>,
    /// Wiring of DMC and fuzzy PID.
    pub wiring: DmcFuzzyWiring,
    /// Samples of the step-response identification run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub identification_steps: Option<u32>,
    /// A step-response model to load instead of identifying one (`control.dmc.step_response_csv`):
    /// a CSV in the format `pcsim run` and `pcsim identify` write (`step_response.csv`: columns
    /// `sample`, `time_s` in s, `mean_n_per_nm` in N per N m; more columns are ignored), read by
    /// [`crate::identify::load_step_response_csv`]. Empty (the default): identify the model from
    /// the simulated plant. A relative path is relative to the scenario file's directory when the
    /// key is in the file, to the working directory when it is given by `--set` (or when there
    /// is no file).
    pub step_response_csv: String,
}

/// The DMC parameters of a scenario for an identified step response (N per N m, every Ts).
pub fn dmc_params(s: &Scenario, step_response: &[f64]) -> DmcParams {
    let d = s.sensor_delay_samples() + s.actuator_delay_samples();
    let dm = &s.control.dmc;
    let mut model = step_response.to_vec();
    if let Some(n) = dm.model_horizon {
        model.truncate(n as usize);
    }
    let mut p = DmcParams::with_defaults(model, d);
    if let Some(v) = dm.prediction_horizon {
        p.prediction_horizon = v as usize;
    }
    if let Some(v) = dm.control_horizon {
        p.control_horizon = v as usize;
    }
    if let Some(r) = dm.control_weight {
        p.control_weight = ControlWeight::Uniform(r);
    }
    p.output_limit_nm = s.control.torque_limit_nm;
    p
}
