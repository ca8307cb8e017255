//! `controller = "lead-lag"`: the lead–lag compensator (`pcs_control::lead_lag`) and its section
//! `[control.lead_lag]`.

use super::{ControllerEntry, Handed};
use crate::scenario::schema::{closed, open_closed, req_field, Field, Range, Ty};
use crate::scenario::validate::{show, MAX_GAIN as G};
use crate::scenario::{Scenario, ScenarioError};
use crate::SimError;
use pcs_control::lead_lag::{LeadLag, LeadLagParams};
use pcs_control::Controller;
use serde::{Deserialize, Serialize};

/// The table's entry of the lead–lag compensator.
pub struct Entry;

impl ControllerEntry for Entry {
    /// Its rows of the field table.
    #[rustfmt::skip]
    const FIELDS: &'static [Field] = &[
        // [control.lead_lag]
        req_field!(control.lead_lag.gain, Ty::Float, "N m per N", closed(0.0, G),
            "DC gain K.", ""),
        req_field!(control.lead_lag.design_freq_hz, Ty::Float, "Hz", open_closed(0.0, 1.0e4),
            "Design frequency fc, where the phase lead (or lag) is largest.",
            "below the Nyquist frequency 1/(2 Ts)"),
        req_field!(control.lead_lag.phase_deg, Ty::Float, "degrees",
            Range::Float { lo: -90.0, lo_open: true, hi: 90.0, hi_open: true },
            "Phase lead φ at fc (negative: a lag; 0: the plain gain K).", ""),
    ];
    const SECTIONS: &'static [(&'static str, &'static str)] = &[
        (
            "control.lead_lag",
            "Lead–lag compensator (controller = \"lead-lag\"): u = −K (1 + s/ωz)/(1 + s/ωp) e with \
             ωz = ωc/√α, ωp = ωc √α, α = (1 + sin φ)/(1 − sin φ), so its phase at the design \
             frequency fc = ωc/2π is φ (a lead, or a lag when φ < 0) and its DC gain is K; \
             discretised by the Tustin transform prewarped at fc. The torque limit and gain scale of \
             [control] apply.",
        ),
    ];

    /// The design frequency must lie below the controller's Nyquist frequency.
    fn check(s: &Scenario) -> Result<(), ScenarioError> {
        let nyquist = 0.5e3 / s.control.sample_time_ms;
        let fc = s.control.lead_lag.design_freq_hz;
        if fc >= nyquist {
            return Err(ScenarioError::field(
                "control.lead_lag.design_freq_hz",
                fc,
                format!(
                    "must be below the Nyquist frequency 1/(2 Ts) = {} Hz",
                    show(nyquist)
                ),
            ));
        }
        Ok(())
    }

    fn build(s: &Scenario, _handed: &Handed) -> Result<Box<dyn Controller>, SimError> {
        Ok(Box::new(LeadLag::try_new(lead_lag_params(s))?))
    }
}

/// `[control.lead_lag]`: the lead–lag compensator (`pcs_control::lead_lag`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LeadLagConfig {
    /// DC gain K, N m per N.
    pub gain: f64,
    /// Design frequency (largest phase lead or lag), Hz.
    pub design_freq_hz: f64,
    /// Phase lead at the design frequency, degrees (negative: lag).
    pub phase_deg: f64,
}

impl Default for LeadLagConfig {
    fn default() -> Self {
        LeadLagConfig {
            gain: 0.2,
            design_freq_hz: 1.1,
            phase_deg: 30.0,
        }
    }
}

/// The lead–lag parameters of a scenario (SI: the sample time in s).
pub fn lead_lag_params(s: &Scenario) -> LeadLagParams {
    let l = &s.control.lead_lag;
    LeadLagParams {
        gain: l.gain,
        design_freq_hz: l.design_freq_hz,
        phase_deg: l.phase_deg,
        sample_time_s: s.sample_time_s(),
        output_limit_nm: s.control.torque_limit_nm,
        gain_scale: s.control.gain_scale,
    }
}
