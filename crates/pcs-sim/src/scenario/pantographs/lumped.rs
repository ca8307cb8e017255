//! The lumped pantographs' scenario face: masses in series (`pcs_model::pantograph::lumped`),
//! the presets `dsa250`, `dsa380`, `tsg18f` and `en50318` with their values and sources, the
//! keys `pantograph.masses_kg`, `pantograph.stiffness_n_per_m` and
//! `pantograph.damping_n_s_per_m` (each overriding the preset's array), their checks and the
//! builder.

use super::{ModelEntry, PantographPreset};
use crate::scenario::schema::{closed, open_closed, opt, Field, Ty, Value};
use crate::scenario::validate::fmt_list;
use crate::scenario::{ActsOn, Scenario, ScenarioError};
use crate::SimError;
use pcs_model::pantograph::lumped::{self, LumpedPantograph, LumpedParams};
use pcs_model::pantograph::Pantograph;

/// A lumped pantograph preset: masses in series, index 0 = head (the paper's index 1); the last
/// mass sits on a spring and damper to the roof.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LumpedPreset {
    /// Masses from head down, kg.
    pub masses_kg: &'static [f64],
    /// Stiffness below each mass (k1 between m1 and m2, …, the last to the roof), N/m.
    pub stiffness_n_per_m: &'static [f64],
    /// Damping below each mass, in the same places as the stiffnesses, N s/m.
    pub damping_n_s_per_m: &'static [f64],
}

/// The resolved lumped pantograph: preset arrays merged with the overrides (index 0 = head).
#[derive(Debug, Clone, PartialEq)]
pub struct LumpedValues {
    /// Masses from head down, kg.
    pub masses_kg: Vec<f64>,
    /// Stiffnesses below each mass (the last to the roof), N/m.
    pub stiffness_n_per_m: Vec<f64>,
    /// Dampings below each mass, N s/m.
    pub damping_n_s_per_m: Vec<f64>,
}

impl PantographPreset {
    /// The lumped parameters, or `None` for a preset of another model.
    pub fn lumped(self) -> Option<LumpedPreset> {
        let p = match self {
            PantographPreset::Dsa250 => LumpedPreset {
                masses_kg: &lumped::DSA250_MASSES_KG,
                stiffness_n_per_m: &lumped::DSA250_STIFFNESS_N_PER_M,
                damping_n_s_per_m: &lumped::DSA250_DAMPING_N_S_PER_M,
            },
            PantographPreset::Dsa380 => LumpedPreset {
                masses_kg: &[7.12, 6.0, 5.8],
                stiffness_n_per_m: &[9430.0, 14100.0, 0.1],
                damping_n_s_per_m: &[0.0, 0.0, 70.0],
            },
            PantographPreset::Tsg18f => LumpedPreset {
                masses_kg: &[10.31, 6.15, 15.30],
                stiffness_n_per_m: &[53415.8, 6754.2, 40687.0],
                damping_n_s_per_m: &[29.60, 0.20, 1.14],
            },
            PantographPreset::En50318 => LumpedPreset {
                masses_kg: &[7.2, 15.0],
                stiffness_n_per_m: &[4200.0, 50.0],
                damping_n_s_per_m: &[10.0, 90.0],
            },
            _ => return None,
        };
        Some(p)
    }
}

impl Scenario {
    /// The lumped pantograph merged with the overrides, or `None` for a preset of another model.
    pub fn lumped_values(&self) -> Option<LumpedValues> {
        let l = self.pantograph.preset.lumped()?;
        let pick = |o: &Option<Vec<f64>>, d: &[f64]| o.clone().unwrap_or_else(|| d.to_vec());
        Some(LumpedValues {
            masses_kg: pick(&self.pantograph.masses_kg, l.masses_kg),
            stiffness_n_per_m: pick(&self.pantograph.stiffness_n_per_m, l.stiffness_n_per_m),
            damping_n_s_per_m: pick(&self.pantograph.damping_n_s_per_m, l.damping_n_s_per_m),
        })
    }
}

/// What applies when an override is absent.
const PRESET: &str = "the preset's value";

/// The resolved array `f` of a lumped scenario (empty for another model).
fn resolved(s: &Scenario, f: fn(&LumpedValues) -> &Vec<f64>) -> Value {
    s.lumped_values()
        .map_or(Value::Floats(Vec::new()), |l| Value::Floats(f(&l).clone()))
}

/// An override as the table reads it.
fn set(o: &Option<Vec<f64>>) -> Value {
    o.clone().map_or(Value::Absent, Value::Floats)
}

/// The three overrides with their keys, in table order.
fn overrides(s: &Scenario) -> [(&'static str, &Option<Vec<f64>>); 3] {
    let p = &s.pantograph;
    [
        ("pantograph.masses_kg", &p.masses_kg),
        ("pantograph.stiffness_n_per_m", &p.stiffness_n_per_m),
        ("pantograph.damping_n_s_per_m", &p.damping_n_s_per_m),
    ]
}

/// The lumped model's entry of the pantograph table.
pub struct Entry;

impl ModelEntry for Entry {
    #[rustfmt::skip]
    const FIELDS: &'static [Field] = &[
        opt("pantograph.masses_kg", Ty::Floats, "kg", closed(0.01, 1.0e4),
            "Masses from head down.", "lumped presets only; one value per mass of the preset", PRESET,
            |s| set(&s.pantograph.masses_kg), Some(|s| resolved(s, |l| &l.masses_kg))),
        opt("pantograph.stiffness_n_per_m", Ty::Floats, "N/m", open_closed(0.0, 1.0e9),
            "Stiffness below each mass (the last to the roof).", "lumped presets only; same length",
            PRESET,
            |s| set(&s.pantograph.stiffness_n_per_m), Some(|s| resolved(s, |l| &l.stiffness_n_per_m))),
        opt("pantograph.damping_n_s_per_m", Ty::Floats, "N s/m", closed(0.0, 1.0e6),
            "Damping below each mass.", "lumped presets only; same length", PRESET,
            |s| set(&s.pantograph.damping_n_s_per_m), Some(|s| resolved(s, |l| &l.damping_n_s_per_m))),
    ];

    fn source(p: PantographPreset) -> &'static str {
        match p {
            PantographPreset::En50318 => {
                "standard: EN 50318:2002 (superseded by EN 50318:2018), two-mass reference \
                 pantograph; values as commonly reproduced from it, not checked against the \
                 standard's text here"
            }
            _ => {
                "source not established: values of a three-mass model as used in the \
                 pantograph-catenary literature; no primary (journal, thesis or manufacturer) \
                 source for these exact values is known to pcsim"
            }
        }
    }

    fn describe(p: PantographPreset, out: &mut String) {
        use std::fmt::Write;
        let Some(l) = p.lumped() else { return };
        let list = |xs: &[f64]| {
            xs.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(" / ")
        };
        let _ = writeln!(out, "      masses_kg          {}", list(l.masses_kg));
        let _ = writeln!(out, "      stiffness_n_per_m  {}", list(l.stiffness_n_per_m));
        let _ = writeln!(out, "      damping_n_s_per_m  {}", list(l.damping_n_s_per_m));
    }

    fn check_unset(s: &Scenario) -> Result<(), ScenarioError> {
        let Some((field, Some(a))) = overrides(s).into_iter().find(|(_, a)| a.is_some()) else {
            return Ok(());
        };
        let names: Vec<&str> = PantographPreset::ALL
            .iter()
            .filter(|p| p.lumped().is_some())
            .map(|p| p.name())
            .collect();
        Err(ScenarioError::field(
            field,
            fmt_list(a),
            format!(
                "only for lumped presets ({}), not for pantograph.preset = \"{}\"",
                names.join(", "),
                s.pantograph.preset.name()
            ),
        ))
    }

    fn check(s: &Scenario) -> Result<(), ScenarioError> {
        let Some(lumped) = s.pantograph.preset.lumped() else {
            return Ok(());
        };
        let n = lumped.masses_kg.len();
        for (field, a) in overrides(s) {
            if let Some(a) = a {
                if a.len() != n {
                    return Err(ScenarioError::field(
                        field,
                        fmt_list(a),
                        format!(
                            "must have {n} values, one per mass of pantograph.preset = \"{}\" \
                             (got {})",
                            s.pantograph.preset.name(),
                            a.len()
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    fn check_plant(s: &Scenario) -> Result<f64, ScenarioError> {
        let Some(l) = s.lumped_values() else {
            return Ok(0.0);
        };
        if s.control.acts_on == ActsOn::UpperFrame && l.masses_kg.len() < 3 {
            return Err(ScenarioError::field(
                "control.acts_on",
                "\"upper-frame\"",
                format!(
                    "pantograph.preset = \"{}\" has {} masses and no upper frame; use \
                     \"head\", \"lower-frame\" or \"hinge\"",
                    s.pantograph.preset.name(),
                    l.masses_kg.len()
                ),
            ));
        }
        Ok(l.masses_kg[0])
    }

    fn build(s: &Scenario) -> Result<Pantograph, SimError> {
        let v = s.lumped_values().ok_or_else(|| {
            SimError::field(
                "pantograph.preset",
                s.pantograph.preset.name(),
                "is not a lumped preset",
            )
        })?;
        let n = v.masses_kg.len();
        let control_mass = match s.control.acts_on {
            ActsOn::Head => 0,
            ActsOn::UpperFrame if n >= 3 => 1,
            ActsOn::UpperFrame => {
                return Err(SimError::field(
                    "control.acts_on",
                    "upper-frame",
                    &format!("this pantograph has {n} masses; use head or lower-frame"),
                ))
            }
            // The hinge of a lumped pantograph is taken to be its lowest (frame) mass.
            ActsOn::LowerFrame | ActsOn::Hinge => n - 1,
        };
        let lever = match s.control.lever_m {
            Some(l) => l,
            None => crate::build::default_lever_m_per_rad()?,
        };
        let params = LumpedParams {
            masses_kg: v.masses_kg,
            stiffness_n_per_m: v.stiffness_n_per_m,
            damping_n_s_per_m: v.damping_n_s_per_m,
            uplift_n: s.uplift_n(),
            control_mass,
            lever_m_per_rad: lever,
        };
        let mut p = LumpedPantograph::try_new(params, s.dt_s())?;
        let r = &s.train.roof;
        if let Some(m) = crate::roof::motion(r, r.seed)? {
            p = p.with_roof(m);
        }
        Ok(Pantograph::Lumped(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lumped_arrays_have_consistent_lengths() {
        for p in PantographPreset::ALL {
            if let Some(l) = p.lumped() {
                assert_eq!(l.masses_kg.len(), l.stiffness_n_per_m.len(), "{}", p.name());
                assert_eq!(l.masses_kg.len(), l.damping_n_s_per_m.len(), "{}", p.name());
            }
        }
        assert!(PantographPreset::Multibody.lumped().is_none());
    }
}
