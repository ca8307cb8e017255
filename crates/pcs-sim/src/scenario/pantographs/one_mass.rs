//! The one-mass pantograph's scenario face (`pcs_model::pantograph::one_mass`): the head on a
//! spring and a damper to the roof, its preset `one-mass` with its source, the keys of
//! `[pantograph.one_mass]` (the model's own design type, `OneMassDesign`, behind `pcs-model`'s
//! `serde` feature), its check (damping below critical) and the builder (with the car roof's
//! motion, `train.roof`, which drives the head through the spring and the damper).

use super::{ModelEntry, PantographPreset};
use crate::scenario::schema::{closed, open_closed, req_field, Field, Ty};
use crate::scenario::validate::model_error;
use crate::scenario::{ActsOn, Scenario, ScenarioError};
use crate::SimError;
use pcs_model::pantograph::one_mass::{OneMassPantograph, OneMassParams};
use pcs_model::pantograph::Pantograph;

/// The one-mass model's entry of the pantograph table.
pub struct Entry;

/// The model of a scenario (validated or not: the model checks its own parameters).
fn model(s: &Scenario) -> Result<OneMassPantograph, pcs_model::ModelError> {
    let lever = match s.control.lever_m {
        Some(l) => l,
        None => crate::build::default_lever_m_per_rad().unwrap_or(f64::NAN),
    };
    let p = OneMassParams {
        design: s.pantograph.one_mass.clone(),
        uplift_n: s.uplift_n(),
        lever_m_per_rad: lever,
    };
    OneMassPantograph::try_new(p, s.dt_s())
}

impl ModelEntry for Entry {
    #[rustfmt::skip]
    const FIELDS: &'static [Field] = &[
        req_field!(pantograph.one_mass.mass_kg, Ty::Float, "kg", closed(0.01, 1.0e4),
            "Head mass.", ""),
        req_field!(pantograph.one_mass.stiffness_n_per_m, Ty::Float, "N/m", open_closed(0.0, 1.0e9),
            "Stiffness of the spring to the roof.", ""),
        req_field!(pantograph.one_mass.damping_n_s_per_m, Ty::Float, "N s/m", closed(0.0, 1.0e6),
            "Damping of the damper to the roof.", "below critical, 2 √(stiffness × mass)"),
    ];

    const SECTIONS: &'static [(&'static str, &'static str)] = &[(
        "pantograph.one_mass",
        "A one-mass pantograph, with pantograph.preset = \"one-mass\" only (the leading \
         pantograph's or a train.pantographs entry's): the head on a spring and a damper to the \
         roof, the static uplift and the control force (torque / lever_m) on it; a moving roof \
         (train.roof) drives it through the spring and the damper. \
         Defaults: the dsa250 head on its head spring with a light damper.",
    )];

    fn source(_: PantographPreset) -> &'static str {
        "source not established: a one-mass model (the dsa250 preset's head mass and head \
         spring, a damper chosen for it) for teaching and tests; no published pantograph has \
         these values"
    }

    fn describe(_: PantographPreset, out: &mut String) {
        out.push_str(
            "      head on a spring and a damper to the roof; its values are the keys under \
             [pantograph.one_mass] (`pcsim scenario` lists them)\n",
        );
    }

    fn check_unset(s: &Scenario) -> Result<(), ScenarioError> {
        super::section_unset(s, "pantograph.one_mass", "one-mass", &s.pantograph.one_mass)
    }

    /// The model's own checks (damping below critical).
    fn check(s: &Scenario) -> Result<(), ScenarioError> {
        model(s).map(|_| ()).map_err(model_error)
    }

    /// Every `control.acts_on` but the upper frame, which it has not, acts on the head.
    fn check_plant(s: &Scenario) -> Result<f64, ScenarioError> {
        if s.control.acts_on == ActsOn::UpperFrame {
            return Err(ScenarioError::field(
                "control.acts_on",
                "\"upper-frame\"",
                "pantograph.preset = \"one-mass\" has one mass and no upper frame; use \"head\", \
                 \"lower-frame\" or \"hinge\"",
            ));
        }
        Ok(s.pantograph.one_mass.mass_kg)
    }

    fn build(s: &Scenario) -> Result<Pantograph, SimError> {
        if s.control.lever_m.is_none() {
            crate::build::default_lever_m_per_rad()?;
        }
        let mut p = model(s)?;
        let r = &s.train.roof;
        if let Some(m) = crate::roof::motion(r, r.seed)? {
            p = p.with_roof(m);
        }
        Ok(Pantograph::OneMass(p))
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::Scenario;

    fn with(sets: &[(&str, &str)]) -> Result<Scenario, crate::scenario::ScenarioError> {
        let mut all = vec![("pantograph.preset", "\"one-mass\"")];
        all.extend_from_slice(sets);
        Scenario::from_toml_with_overrides(None, &all)
    }

    /// Its keys reach the model; damping at critical is refused naming the key; its keys are
    /// refused under another preset; the upper frame is refused.
    #[test]
    fn keys_reach_the_model_and_are_checked() {
        let s = with(&[("pantograph.one_mass.mass_kg", "9")]).unwrap();
        let p = crate::build::pantograph(&s).unwrap();
        assert_eq!(p.head_mass_kg(), 9.0);
        assert_eq!(p.linearisation().dof, 1);
        // 2 √(8380 × 7.51) = 501.7 N s/m.
        let e = with(&[("pantograph.one_mass.damping_n_s_per_m", "502")]).unwrap_err();
        assert_eq!(e.key(), Some("pantograph.one_mass.damping_n_s_per_m"), "{e}");
        with(&[("pantograph.one_mass.damping_n_s_per_m", "501")]).unwrap();
        let e = Scenario::from_toml_with_overrides(
            None,
            &[("pantograph.one_mass.mass_kg", "9")],
        )
        .unwrap_err();
        assert_eq!(e.key(), Some("pantograph.one_mass.mass_kg"), "{e}");
        // The error shows the value set, not a placeholder.
        assert!(e.to_string().contains("`pantograph.one_mass.mass_kg` = 9 "), "{e}");
        let e = with(&[("control.acts_on", "\"upper-frame\"")]).unwrap_err();
        assert_eq!(e.key(), Some("control.acts_on"), "{e}");
    }

    /// `[pantograph.one_mass]` applies to every pantograph: a trailing one-mass pantograph
    /// behind a lumped one takes its keys and their checks (an error naming the key and the
    /// entry), while a train without a one-mass pantograph still refuses them, as the lumped
    /// arrays stay the leading pantograph's.
    #[test]
    fn a_trailing_one_mass_pantograph_takes_its_section() {
        let train = (
            "train.pantographs",
            "[{offset_m = 0}, {offset_m = 31, preset = \"one-mass\"}]",
        );
        let s = Scenario::from_toml_with_overrides(
            None,
            &[train, ("pantograph.one_mass.mass_kg", "9")],
        )
        .unwrap();
        let p = crate::build::pantograph(&s.for_pantograph(1)).unwrap();
        assert_eq!(p.head_mass_kg(), 9.0);
        let e = Scenario::from_toml_with_overrides(
            None,
            &[train, ("pantograph.one_mass.damping_n_s_per_m", "600")],
        )
        .unwrap_err();
        assert_eq!(e.key(), Some("pantograph.one_mass.damping_n_s_per_m"), "{e}");
        assert!(e.to_string().contains("train.pantographs[1]"), "{e}");
        // Behind a lumped one under a moving roof, it takes the roof's motion (the multibody
        // frame, whose base motion is not modelled, is refused).
        let s = Scenario::from_toml_with_overrides(None, &[train, ("train.roof.rms_mm", "1")])
            .unwrap();
        let moving = crate::build::pantograph(&s.for_pantograph(1)).unwrap();
        let still = crate::build::pantograph(
            &Scenario::from_toml_with_overrides(None, &[train])
                .unwrap()
                .for_pantograph(1),
        )
        .unwrap();
        assert_ne!(format!("{moving:?}"), format!("{still:?}"));
        let frame = (
            "train.pantographs",
            "[{offset_m = 0}, {offset_m = 31, preset = \"multibody\"}]",
        );
        let e = Scenario::from_toml_with_overrides(None, &[frame, ("train.roof.rms_mm", "1")])
            .unwrap_err();
        assert_eq!(e.key(), Some("train.pantographs[1].preset"), "{e}");
        let other = (
            "train.pantographs",
            "[{offset_m = 0}, {offset_m = 31, preset = \"dsa380\"}]",
        );
        let e = Scenario::from_toml_with_overrides(
            None,
            &[other, ("pantograph.one_mass.mass_kg", "9")],
        )
        .unwrap_err();
        assert_eq!(e.key(), Some("pantograph.one_mass.mass_kg"), "{e}");
        let lumped_behind = (
            "train.pantographs",
            "[{offset_m = 0}, {offset_m = 31, preset = \"dsa250\"}]",
        );
        let e = with(&[lumped_behind, ("pantograph.masses_kg", "[1, 2, 3]")]).unwrap_err();
        assert_eq!(e.key(), Some("pantograph.masses_kg"), "{e}");
    }
}
