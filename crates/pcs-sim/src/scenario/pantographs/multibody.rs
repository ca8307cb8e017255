//! The multibody pantograph's scenario face: the paper's frame (`pcs_model::pantograph::multibody`,
//! §2.1, Eq. 1), its preset `multibody` with its source, the keys of `[pantograph.multibody]`
//! (the model's own design type, `MultibodyDesign`, behind `pcs-model`'s `serde` feature), its
//! checks (the model's own geometry checks run at validation) and the builder.

use super::{ModelEntry, PantographPreset};
use crate::scenario::schema::{closed, open_closed, req_field, Field, Range, Ty};
use crate::scenario::validate::{in_range, model_error, show};
use crate::scenario::{ActsOn, Scenario, ScenarioError};
use crate::SimError;
use pcs_model::pantograph::multibody::MultibodyPantograph;
use pcs_model::pantograph::Pantograph;

/// Both stops of the lower-arm angle: open (−90, 90) degrees.
const ANGLE: Range = Range::Float {
    lo: -90.0,
    lo_open: true,
    hi: 90.0,
    hi_open: true,
};

/// The multibody model's entry of the pantograph table.
pub struct Entry;

impl ModelEntry for Entry {
    #[rustfmt::skip]
    const FIELDS: &'static [Field] = &[
        req_field!(pantograph.multibody.lower_arm_length_m, Ty::Float, "m", closed(0.01, 10.0),
            "Lower-arm length L1, main hinge to elbow.", ""),
        req_field!(pantograph.multibody.upper_arm_length_m, Ty::Float, "m", closed(0.01, 10.0),
            "Upper-arm length L2, elbow to apex.", ""),
        req_field!(pantograph.multibody.lever_length_m, Ty::Float, "m", closed(0.01, 10.0),
            "Length of the upper arm's lever, elbow to push-rod joint.", ""),
        req_field!(pantograph.multibody.lever_bend_deg, Ty::Float, "degrees", closed(-180.0, 180.0),
            "Bend of the lever from the upper arm's backward direction.", ""),
        req_field!(pantograph.multibody.push_rod_length_m, Ty::Float, "m", closed(0.01, 10.0),
            "Push-rod length L3, base hinge to lever joint.", ""),
        req_field!(pantograph.multibody.push_rod_base_x_m, Ty::Float, "m", closed(-10.0, 10.0),
            "Push-rod base hinge, horizontal position from the main hinge.", ""),
        req_field!(pantograph.multibody.push_rod_base_y_m, Ty::Float, "m", closed(-10.0, 10.0),
            "Push-rod base hinge, vertical position from the main hinge.", ""),
        req_field!(pantograph.multibody.lower_arm_mass_kg, Ty::Float, "kg", closed(0.01, 1000.0),
            "Lower-arm mass.", ""),
        req_field!(pantograph.multibody.lower_arm_com_m, Ty::Float, "m", closed(0.0, 10.0),
            "Lower arm's centre of mass, from the main hinge.", "at most lower_arm_length_m"),
        req_field!(pantograph.multibody.lower_arm_inertia_kg_m2, Ty::Float, "kg m²", closed(0.0, 1000.0),
            "Lower-arm moment of inertia about its centre of mass.", ""),
        req_field!(pantograph.multibody.upper_arm_mass_kg, Ty::Float, "kg", closed(0.01, 1000.0),
            "Upper-arm mass (lever and upper guide rod included).", ""),
        req_field!(pantograph.multibody.upper_arm_com_m, Ty::Float, "m", closed(0.0, 10.0),
            "Upper arm's centre of mass, from the elbow.", "at most upper_arm_length_m"),
        req_field!(pantograph.multibody.upper_arm_inertia_kg_m2, Ty::Float, "kg m²", closed(0.0, 1000.0),
            "Upper-arm moment of inertia about its centre of mass.", ""),
        req_field!(pantograph.multibody.push_rod_mass_kg, Ty::Float, "kg", closed(0.01, 1000.0),
            "Push-rod mass.", ""),
        req_field!(pantograph.multibody.push_rod_com_m, Ty::Float, "m", closed(0.0, 10.0),
            "Push rod's centre of mass, from its base hinge.", "at most push_rod_length_m"),
        req_field!(pantograph.multibody.push_rod_inertia_kg_m2, Ty::Float, "kg m²", closed(0.0, 1000.0),
            "Push-rod moment of inertia about its centre of mass.", ""),
        req_field!(pantograph.multibody.head_mass_kg, Ty::Float, "kg", closed(0.01, 1000.0),
            "Pan-head mass.", ""),
        req_field!(pantograph.multibody.head_stiffness_n_per_m, Ty::Float, "N/m", open_closed(0.0, 1.0e8),
            "Pan-head suspension stiffness.", ""),
        req_field!(pantograph.multibody.head_damping_n_s_per_m, Ty::Float, "N s/m", closed(0.0, 1.0e5),
            "Pan-head suspension damping.", ""),
        req_field!(pantograph.multibody.head_offset_m, Ty::Float, "m", closed(0.0, 1.0),
            "Unloaded height of the contact surface above the apex.", ""),
        req_field!(pantograph.multibody.hinge_damping_at_head_n_s_per_m, Ty::Float, "N s/m", closed(0.0, 1.0e5),
            "Main-hinge damper, as the equivalent vertical damping at the head.", ""),
        req_field!(pantograph.multibody.working_height_m, Ty::Float, "m", closed(0.01, 10.0),
            "Height of the loaded contact surface above the main hinge in static contact.", "within the frame's reach over its angle range"),
        req_field!(pantograph.multibody.min_lower_arm_angle_deg, Ty::Float, "degrees", ANGLE,
            "Lower stop of the lower-arm angle, from the horizontal.", ""),
        req_field!(pantograph.multibody.max_lower_arm_angle_deg, Ty::Float, "degrees", ANGLE,
            "Upper stop of the lower-arm angle.", "above min_lower_arm_angle_deg; the four-bar must close and lift the head over the range"),
    ];

    const SECTIONS: &'static [(&'static str, &'static str)] = &[(
        "pantograph.multibody",
        "The multibody frame (paper §2.1, Eq. 1), with pantograph.preset = \"multibody\" only (the \
         leading pantograph's or a train.pantographs entry's): lower arm, upper arm with its \
         lever, push rod closing the four-bar, pan-head on a spring. \
         Defaults: a DSA250-class design. The air-spring uplift is pantograph.uplift_n less the \
         aerodynamic force; the geometry must close the four-bar and lift the head over the whole \
         angle range (checked when the scenario is read).",
    )];

    fn source(_: PantographPreset) -> &'static str {
        "structure: Qi et al., IAVSD 2021, Lecture Notes in Mechanical Engineering, pp. \
         144-157 (2022), §2.1 (the paper gives no values); values: a DSA250-class design \
         documented with pcsim (docs/multibody.md), the head from the dsa250 preset; no \
         published source for the frame values"
    }

    fn describe(_: PantographPreset, out: &mut String) {
        out.push_str(
            "      multibody frame (lower arm, upper arm and lever, push rod, head); every \
             value is a key under [pantograph.multibody] (`pcsim scenario` lists them)\n",
        );
    }

    fn check_unset(s: &Scenario) -> Result<(), ScenarioError> {
        super::section_unset(s, "pantograph.multibody", "multibody", &s.pantograph.multibody)
    }

    /// The centres of mass on their bodies, the angle stops in order, then the model's own
    /// checks of the geometry (the four-bar closes and lifts the head over the angle range, the
    /// working height is within reach), which are cheap and so run at validation.
    fn check(s: &Scenario) -> Result<(), ScenarioError> {
        let m = &s.pantograph.multibody;
        let k = |n: &str| format!("pantograph.multibody.{n}");
        for (n, v, len) in [
            ("lower_arm_com_m", m.lower_arm_com_m, m.lower_arm_length_m),
            ("upper_arm_com_m", m.upper_arm_com_m, m.upper_arm_length_m),
            ("push_rod_com_m", m.push_rod_com_m, m.push_rod_length_m),
        ] {
            in_range(&k(n), v, 0.0, len, " m (on the body: 0 to its length)")?;
        }
        if !(m.max_lower_arm_angle_deg.is_finite()
            && m.max_lower_arm_angle_deg > m.min_lower_arm_angle_deg
            && m.max_lower_arm_angle_deg < 90.0)
        {
            return Err(ScenarioError::field(
                &k("max_lower_arm_angle_deg"),
                show(m.max_lower_arm_angle_deg),
                format!(
                    "must be in (min_lower_arm_angle_deg = {}, 90) degrees",
                    m.min_lower_arm_angle_deg
                ),
            ));
        }
        let aero = crate::build::aero_force_n(s.mean_speed_kmh());
        let static_force = (s.uplift_n() - aero).max(0.0);
        let p = crate::build::multibody_params_with(s, aero, static_force);
        MultibodyPantograph::try_new(p)
            .map(|_| ())
            .map_err(model_error)
    }

    /// Driven at its lower-arm hinge only, with an uplift the air spring can make.
    fn check_plant(s: &Scenario) -> Result<f64, ScenarioError> {
        let acts_on = s.control.acts_on;
        if acts_on != ActsOn::Hinge {
            return Err(ScenarioError::field(
                "control.acts_on",
                format!("\"{}\"", acts_on.name()),
                "the multibody pantograph is driven at its lower-arm hinge: use \"hinge\"",
            ));
        }
        let aero = crate::build::aero_force_n(s.train.speed_kmh);
        if s.uplift_n() < aero {
            return Err(ScenarioError::field(
                "pantograph.uplift_n",
                show(s.uplift_n()),
                format!(
                    "must be at least the aerodynamic uplift 0.00097 v² = {} N at \
                     train.speed_kmh = {}: the multibody air spring cannot pull the head \
                     down",
                    show(aero),
                    s.train.speed_kmh
                ),
            ));
        }
        Ok(s.pantograph.multibody.head_mass_kg)
    }

    fn build(s: &Scenario) -> Result<Pantograph, SimError> {
        if s.control.acts_on != ActsOn::Hinge {
            return Err(SimError::field(
                "control.acts_on",
                s.control.acts_on.name(),
                "the multibody pantograph is driven at its lower-arm hinge: use \"hinge\"",
            ));
        }
        Ok(Pantograph::Multibody(Box::new(crate::build::multibody(s)?)))
    }
}
