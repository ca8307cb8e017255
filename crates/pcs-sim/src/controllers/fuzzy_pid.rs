//! `controller = "fuzzy-pid"`: the fuzzy adaptive PID with the traditional rule tables
//! (`pcs_control::fuzzy`), and its section `[control.fuzzy]` (the paper's Eq. 7), which the
//! improved fuzzy PID and DMC-Fuzzy-PID read too. Its base gains are the PID gains of
//! `[control]`.

use super::{ControllerEntry, ControllerKind, Handed};
use crate::scenario::schema::{ints, open_closed, opt, opt_field, req, req_field, Field, Range, Ty, Value, CTRL};
use crate::scenario::validate::{parse_rule_table, MAX_GAIN as G};
use crate::scenario::{Defuzz, MembershipKind, RuleTable, Scenario, ScenarioError};
use crate::SimError;
use pcs_control::fuzzy::{parse_rule_rows, FuzzyPid, FuzzyPidConfig, RuleBase};
use pcs_control::Controller;
use serde::{Deserialize, Serialize};

/// The table's entry of the fuzzy PID with the traditional rules.
pub struct Entry;

impl ControllerEntry for Entry {
    /// Its rows of the field table.
    #[rustfmt::skip]
    const FIELDS: &'static [Field] = &[
        // [control.fuzzy]
        req("control.fuzzy.rules", Ty::Choice(&["improved", "traditional", "custom"]), "", Range::Any,
            "Rule base: \"improved\" (paper Table 1), \"traditional\", or \"custom\" (the three \
             custom_* tables, all required).", "",
            |s| crate::scenario::enum_name(&s.control.fuzzy.rules).as_str().into()),
        req("control.fuzzy.membership", Ty::Choice(&["liu", "triangles"]), "", Range::Any,
            "Membership functions.", "",
            |s| crate::scenario::enum_name(&s.control.fuzzy.membership).as_str().into()),
        req("control.fuzzy.defuzz", Ty::Choice(&["discrete101", "exact"]), "", Range::Any,
            "Defuzzification.", "",
            |s| crate::scenario::enum_name(&s.control.fuzzy.defuzz).as_str().into()),
        req_field!(control.fuzzy.query_table, Ty::Bool, "", Range::Any,
            "Precompute a query table instead of inferring at every sample.", ""),
        opt_field!(control.fuzzy.query_table_n, Ty::Int, "", ints(2, 1001),
            "Grid points per axis of the query table.", "", CTRL),
        opt_field!(control.fuzzy.ke, Ty::Float, "1/N", open_closed(0.0, G),
            "Error quantisation factor Ke.", "", CTRL),
        opt_field!(control.fuzzy.kec, Ty::Float, "s/N", open_closed(0.0, G),
            "Error-rate quantisation factor Kec.", "", CTRL),
        opt_field!(control.fuzzy.k_dp, Ty::Float, "N m/N", open_closed(0.0, G),
            "Scale K_Δp of ΔKp.", "", CTRL),
        opt_field!(control.fuzzy.k_di, Ty::Float, "N m/(N s)", open_closed(0.0, G),
            "Scale K_Δi of ΔKi.", "", CTRL),
        opt_field!(control.fuzzy.k_dd, Ty::Float, "N m s/N", open_closed(0.0, G),
            "Scale K_Δd of ΔKd.", "", CTRL),
        opt("control.fuzzy.custom_dkp", Ty::Rows, "", Range::Any,
            "Custom ΔKp table: 7 strings (rows E = NB..PB), each of 7 terms (columns EC = NB..PB) \
             from NB NM NS ZO PS PM PB.", "only with rules = \"custom\"", "none",
            |s| s.control.fuzzy.custom_dkp.clone().map_or(Value::Absent, Value::Rows), None),
        opt("control.fuzzy.custom_dki", Ty::Rows, "", Range::Any,
            "Custom ΔKi table, same layout.", "only with rules = \"custom\"", "none",
            |s| s.control.fuzzy.custom_dki.clone().map_or(Value::Absent, Value::Rows), None),
        opt("control.fuzzy.custom_dkd", Ty::Rows, "", Range::Any,
            "Custom ΔKd table, same layout.", "only with rules = \"custom\"", "none",
            |s| s.control.fuzzy.custom_dkd.clone().map_or(Value::Absent, Value::Rows), None),
    ];
    const SECTIONS: &'static [(&'static str, &'static str)] = &[
        (
            "control.fuzzy",
            "Fuzzy gain scheduling (paper Eq. 7): Kp = Kp0 + K_Δp ΔKp, and likewise Ki, Kd.",
        ),
    ];

    /// Custom rule tables only with `rules = "custom"`, and then all three, each 7 rows of 7
    /// terms.
    fn check(s: &Scenario) -> Result<(), ScenarioError> {
        let f = &s.control.fuzzy;
        if f.rules == FuzzyRules::Custom {
            f.custom_tables()?;
        } else {
            for (name, t) in [
                ("custom_dkp", &f.custom_dkp),
                ("custom_dki", &f.custom_dki),
                ("custom_dkd", &f.custom_dkd),
            ] {
                if let Some(t) = t {
                    return Err(ScenarioError::field(
                        &format!("control.fuzzy.{name}"),
                        format!("{t:?}"),
                        "is used only with control.fuzzy.rules = \"custom\" (remove it or set \
                         rules = \"custom\")",
                    ));
                }
            }
        }
        Ok(())
    }

    fn build(s: &Scenario, _handed: &Handed) -> Result<Box<dyn Controller>, SimError> {
        Ok(Box::new(FuzzyPid::try_new(fuzzy_config(s)?, s.sample_time_s())?))
    }
}

/// Fuzzy rule base (`control.fuzzy.rules`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FuzzyRules {
    /// The paper's improved rules (Table 1).
    #[default]
    Improved,
    /// The traditional fuzzy-PID rules.
    Traditional,
    /// User tables `custom_dkp`, `custom_dki`, `custom_dkd`.
    Custom,
}

/// `[control.fuzzy]`: gain scheduling of the fuzzy PID (paper Eq. 7).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FuzzyConfig {
    /// Rule base.
    pub rules: FuzzyRules,
    /// Membership functions.
    pub membership: MembershipKind,
    /// Defuzzification.
    pub defuzz: Defuzz,
    /// Precompute a query table instead of inferring at every sample.
    pub query_table: bool,
    /// Grid points per axis of the query table (absent: controller default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub query_table_n: Option<u32>,
    /// Error quantisation factor Ke, 1/N (absent: controller default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ke: Option<f64>,
    /// Error-rate quantisation factor Kec, s/N (absent: controller default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kec: Option<f64>,
    /// Scale K_Δp of ΔKp, N m/N (absent: controller default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k_dp: Option<f64>,
    /// Scale K_Δi of ΔKi, N m/(N s) (absent: controller default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k_di: Option<f64>,
    /// Scale K_Δd of ΔKd, N m s/N (absent: controller default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k_dd: Option<f64>,
    /// Custom ΔKp table: 7 rows (E = NB..PB) of 7 terms (EC = NB..PB).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub custom_dkp: Option<Vec<String>>,
    /// Custom ΔKi table, same layout.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub custom_dki: Option<Vec<String>>,
    /// Custom ΔKd table, same layout.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub custom_dkd: Option<Vec<String>>,
}

impl FuzzyConfig {
    /// The custom tables (ΔKp, ΔKi, ΔKd) when `rules = "custom"`, parsed; `None` otherwise.
    pub fn custom_tables(&self) -> Result<Option<[RuleTable; 3]>, ScenarioError> {
        if self.rules != FuzzyRules::Custom {
            return Ok(None);
        }
        let get = |name: &str, t: &Option<Vec<String>>| {
            let field = format!("control.fuzzy.{name}");
            match t {
                Some(rows) => parse_rule_table(&field, rows),
                None => Err(ScenarioError::field(
                    &field,
                    "(absent)",
                    "required when control.fuzzy.rules = \"custom\": 7 rows of 7 terms",
                )),
            }
        };
        Ok(Some([
            get("custom_dkp", &self.custom_dkp)?,
            get("custom_dki", &self.custom_dki)?,
            get("custom_dkd", &self.custom_dkd)?,
        ]))
    }
}

/// The fuzzy PID configuration of a scenario: `fuzzy-pid` uses the traditional tables,
/// `improved-fuzzy-pid` and `dmc-fuzzy-pid` the paper's Table 1, unless
/// `control.fuzzy.rules = "custom"` supplies tables. The base gains are the scenario's PID gains.
pub fn fuzzy_config(s: &Scenario) -> Result<FuzzyPidConfig, SimError> {
    let f = &s.control.fuzzy;
    // The controller name fixes the tables of the two fuzzy PIDs; `control.fuzzy.rules` chooses
    // them for the fuzzy part of DMC-Fuzzy-PID; "custom" replaces them in every case.
    let mut cfg = match (s.control.controller, f.rules) {
        (ControllerKind::FuzzyPid, _) | (ControllerKind::DmcFuzzyPid, FuzzyRules::Traditional) => {
            FuzzyPidConfig::traditional()
        }
        _ => FuzzyPidConfig::improved(),
    };
    if f.rules == FuzzyRules::Custom {
        let table = |name: &str, rows: &Option<Vec<String>>| -> Result<_, SimError> {
            let rows = rows.as_ref().ok_or_else(|| {
                SimError::field(
                    &format!("control.fuzzy.{name}"),
                    "(missing)",
                    "seven rows of seven terms",
                )
            })?;
            Ok(parse_rule_rows(&format!("control.fuzzy.{name}"), rows)?)
        };
        cfg.rules = RuleBase {
            dkp: table("custom_dkp", &f.custom_dkp)?,
            dki: table("custom_dki", &f.custom_dki)?,
            dkd: table("custom_dkd", &f.custom_dkd)?,
        };
    }
    cfg.kp0 = s.control.kp;
    cfg.ki0 = s.control.ki;
    cfg.kd0 = s.control.kd;
    if let Some(v) = f.ke {
        cfg.ke = v;
    }
    if let Some(v) = f.kec {
        cfg.kec = v;
    }
    if let Some(v) = f.k_dp {
        cfg.k_dp = v;
    }
    if let Some(v) = f.k_di {
        cfg.k_di = v;
    }
    if let Some(v) = f.k_dd {
        cfg.k_dd = v;
    }
    cfg.membership = f.membership;
    cfg.defuzz = f.defuzz;
    cfg.use_query_table = f.query_table;
    if let Some(n) = f.query_table_n {
        cfg.query_table_n = n as usize;
    }
    if let Some(ms) = s.control.derivative_filter_ms {
        cfg.derivative_filter_s = ms * 1e-3;
    }
    cfg.output_limit_nm = s.control.torque_limit_nm;
    cfg.gain_scale = s.control.gain_scale;
    Ok(cfg)
}
