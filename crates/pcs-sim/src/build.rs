//! From a validated [`Scenario`] to model and controller objects.
//!
//! This is the one place where user-facing fields (with units in their names) become SI model
//! parameters, and where the scenario's choices are mapped onto the crates below.

use crate::scenario::Scenario;
use crate::SimError;
use pcs_control::line_maps::LineMaps;
use pcs_control::repetitive::ResponsePoint;
use pcs_control::Controller;
use pcs_model::catenary::line::LineLayout;
use pcs_model::catenary::sections::SectionParams;
use pcs_model::catenary::{Catenary, CatenaryParams, ModeSelection};
use pcs_model::pantograph::multibody::{MultibodyPantograph, MultibodyParams};
use pcs_model::pantograph::Pantograph;
use pcs_model::plant::{Plant, PlantParams, Trailing};
use pcs_model::rng::SplitMix64;
use std::sync::Arc;

/// Aerodynamic uplift on the head, 0.00097 v² N with v in km/h (the paper's f0 formula less 70 N).
pub fn aero_force_n(speed_kmh: f64) -> f64 {
    0.00097 * speed_kmh * speed_kmh
}

/// The catenary parameters of a scenario (SI).
pub fn catenary_params(s: &Scenario) -> CatenaryParams {
    let v = s.catenary_values();
    let irr = &s.catenary.irregularity;
    // With a line file: its layout (the span and joint fields are then not used by the model).
    // Seeded steps or kinks at the joints spell the uniform line out as a layout too (the same
    // line, to the bit) and add the draws to its joints.
    let line = match (
        s.line_layout(),
        irr.joint_step_sigma_mm,
        irr.joint_kink_sigma_mrad,
    ) {
        (line, 0.0, 0.0) => line,
        (line, step_mm, kink_mrad) => {
            let p = &v.properties;
            let mut l = line.unwrap_or_else(|| {
                LineLayout::uniform(
                    v.spans,
                    p.span_m,
                    p.k_eq_n_per_m,
                    p.m_eq_kg,
                    p.joint_mass_kg,
                    p.joint_spacing_m,
                    v.joint_offset_m,
                )
            });
            add_joint_irregularity(&mut l, step_mm * 1e-3, kink_mrad * 1e-3, irr.seed);
            Some(l)
        }
    }
    .map(Arc::new);
    CatenaryParams {
        spans: v.spans,
        properties: v.properties,
        joint_offset_m: v.joint_offset_m,
        elements_per_span: s.solver.elements_per_span as usize,
        modes: match s.solver.modes {
            Some(n) => ModeSelection::Count(n as usize),
            None => ModeSelection::CutoffHz(s.solver.mode_cutoff_hz),
        },
        wear_amplitude_m: irr.wear_amplitude_mm * 1e-3,
        wear_wavelength_m: irr.wear_wavelength_m,
        support_height_sigma_m: irr.support_height_sigma_mm * 1e-3,
        irregularity_seed: irr.seed,
        line,
        sections: section_params(s),
    }
}

/// Seed offset of the joints' steps and kinks: a stream of its own, apart from the support-height
/// errors drawn from the seed itself ("JOINTIRR").
const JOINT_STREAM: u64 = 0x4A4F_494E_5449_5252;

/// Adds seeded Gaussian steps (standard deviation `step_m`, m) and kinks (`kink_rad`, rad) to the
/// joints of `line`: two draws per joint in line order, the step's then the kink's, whichever is
/// on, so that turning one on leaves the other's draws as they were.
pub fn add_joint_irregularity(line: &mut LineLayout, step_m: f64, kink_rad: f64, seed: u64) {
    let mut rng = SplitMix64::new(seed ^ JOINT_STREAM);
    for j in &mut line.joints {
        let (a, b) = (rng.normal(), rng.normal());
        j.step_m += step_m * a;
        j.kink_rad += kink_rad * b;
    }
}

/// The anchor sections of a scenario's line and its moving window ([`Scenario::section_ends`],
/// [`Scenario::section_window`]); no ends (one beam) without sections.
pub fn section_params(s: &Scenario) -> SectionParams {
    let (behind, ahead) = s.section_window();
    SectionParams {
        ends: s.section_ends(),
        behind: behind as usize,
        ahead: ahead as usize,
    }
}

/// Builds (and computes the modes of) the catenary of a scenario.
pub fn catenary(s: &Scenario) -> Result<Arc<Catenary>, SimError> {
    if !s.catenary.line_file.is_empty() && s.line_file().is_none() {
        return Err(SimError::field(
            "catenary.line_file",
            format!("{:?}", s.catenary.line_file),
            "was not read: a scenario with a line file is read with Scenario::load_line",
        ));
    }
    Ok(Arc::new(catenary_of(catenary_params(s))?))
}

/// Builds the catenary of `p`, its modes through the process's store of modes
/// ([`crate::cache::mode_store`]; computed when there is none): the same model to the bit
/// either way.
pub fn catenary_of(p: CatenaryParams) -> Result<Catenary, pcs_model::ModelError> {
    let store = crate::cache::mode_store();
    Catenary::try_new_with(
        p,
        store
            .as_deref()
            .map(|c| c as &dyn pcs_model::catenary::store::ModeStore),
    )
}

/// The catenary of `s`, from `nominal` (the catenary of `base`) without a new eigen-solve when
/// the two lines differ at most in their irregularities (`Catenary::with_irregularity`), else
/// built anew.
pub fn catenary_like(
    s: &Scenario,
    base: &Scenario,
    nominal: &Arc<Catenary>,
) -> Result<Arc<Catenary>, SimError> {
    let (a, b) = (&s.catenary, &base.catenary);
    let mut a_plain = a.clone();
    a_plain.irregularity = b.irregularity.clone();
    if a_plain != *b || s.solver != base.solver {
        return catenary(s);
    }
    if a.irregularity == b.irregularity {
        return Ok(nominal.clone());
    }
    // The joints' steps and kinks are part of the line's layout, which the irregularities of
    // `with_irregularity` leave as they are.
    let joints = |i: &crate::scenario::IrregularityConfig| {
        (i.joint_step_sigma_mm, i.joint_kink_sigma_mrad, i.seed)
    };
    let has_joints = |i: &crate::scenario::IrregularityConfig| {
        i.joint_step_sigma_mm != 0.0 || i.joint_kink_sigma_mrad != 0.0
    };
    if (has_joints(&a.irregularity) || has_joints(&b.irregularity))
        && joints(&a.irregularity) != joints(&b.irregularity)
    {
        return catenary(s);
    }
    let p = catenary_params(s);
    Ok(Arc::new(nominal.with_irregularity(
        p.wear_amplitude_m,
        p.wear_wavelength_m,
        p.support_height_sigma_m,
        p.irregularity_seed,
    )?))
}

/// The multibody parameters of a scenario (`[pantograph.multibody]`, the scenario's speed and
/// uplift: the air spring makes the uplift less the aerodynamic force on the head, taken at the
/// run's mean speed).
pub fn multibody_params(s: &Scenario) -> MultibodyParams {
    let aero = aero_force_n(s.mean_speed_kmh());
    multibody_params_with(s, aero, s.uplift_n() - aero)
}

/// The multibody parameters of a scenario's design with the given loads: the aerodynamic force
/// on the head and the air spring's static force, N.
pub fn multibody_params_with(
    s: &Scenario,
    head_force_n: f64,
    static_force_n: f64,
) -> MultibodyParams {
    MultibodyParams {
        design: s.pantograph.multibody.clone(),
        head_force_n,
        static_force_n,
        ..MultibodyParams::default()
    }
}

/// The multibody pantograph of a scenario.
pub fn multibody(s: &Scenario) -> Result<MultibodyPantograph, SimError> {
    Ok(MultibodyPantograph::try_new(multibody_params(s))?)
}

/// The default lever of the paper's torque gains on a lumped pantograph: ∂y_head/∂θ of the
/// multibody model at its working height, m/rad.
pub fn default_lever_m_per_rad() -> Result<f64, SimError> {
    Ok(MultibodyPantograph::try_new(MultibodyParams::default())?.lever_m_per_rad())
}

/// The pantograph of a scenario: its preset's model's builder in the pantograph table
/// (`crate::scenario::pantographs`).
pub fn pantograph(s: &Scenario) -> Result<Pantograph, SimError> {
    crate::scenario::pantographs::build(s)
}

/// The coupled plant of a scenario on a given (shared) catenary.
pub fn plant(s: &Scenario, catenary: Arc<Catenary>) -> Result<Plant, SimError> {
    let params = PlantParams {
        speed_m_s: s.speed_m_per_s(),
        accel_m_s2: s.acceleration_m_s2(),
        start_m: s.train.start_m,
        dt_s: s.dt_s(),
        contact: s.contact,
    };
    if s.train.pantographs.len() < 2 {
        return Ok(Plant::try_new(catenary, pantograph(s)?, params)?);
    }
    let trailing = (1..s.train.pantographs.len())
        .map(|i| {
            Ok(Trailing {
                offset_m: s.train.pantographs[i].offset_m,
                pantograph: pantograph(&s.for_pantograph(i))?,
            })
        })
        .collect::<Result<Vec<_>, SimError>>()?;
    Ok(Plant::try_new_multi(
        catenary,
        pantograph(s)?,
        trailing,
        params,
    )?)
}

/// The controllers of the pantographs behind the leading one (empty with one pantograph): each
/// built from its own scenario ([`Scenario::for_pantograph`]); validation has kept them to the
/// controllers that need no model of the plant.
pub fn trailing_controllers(s: &Scenario) -> Result<Vec<Box<dyn Controller>>, SimError> {
    (1..s.pantograph_count())
        .map(|i| controller(&s.for_pantograph(i), None))
        .collect()
}

// Each controller's builder and its parameters from the scenario are in its file of the
// controller table (`crate::controllers`); these are the ones other modules use.
pub use crate::controllers::dmc::dmc_params;
pub use crate::controllers::fuzzy_pid::fuzzy_config;
pub use crate::controllers::repetitive::{
    ilc_settings, narrowband_bank, narrowband_params, repetitive_params, repetitive_response,
    repetitive_settings, response_freqs_hz, scheduled_maps_params, second_narrowband_params,
    MAX_RESPONSE_FREQS, RESPONSE_AMPLITUDE_NM, RESPONSE_STEP_HZ, TRIP_RESPONSE_STEP_HZ,
};

/// Builds the controller of a scenario. `step_response` is required by the DMC controllers;
/// the repetitive controller needs [`controller_with`].
pub fn controller(
    s: &Scenario,
    step_response: Option<&[f64]>,
) -> Result<Box<dyn Controller>, SimError> {
    controller_with(s, step_response, None, None)
}

/// Builds the controller of a scenario; nothing is simulated here. `step_response` (N per N m,
/// every Ts) is required by the DMC controllers; `response` (from [`repetitive_response`]) by
/// the repetitive controller's online learning, and `maps` (learned beforehand by
/// [`crate::learn::learn_line_maps`] or read from `control.ilc.maps_csv`) by its trip learning.
/// Each controller's builder is in its file of the controller table (`crate::controllers`).
pub fn controller_with(
    s: &Scenario,
    step_response: Option<&[f64]>,
    response: Option<&[ResponsePoint]>,
    maps: Option<&Arc<LineMaps>>,
) -> Result<Box<dyn Controller>, SimError> {
    crate::controllers::build(
        s,
        &crate::controllers::Handed {
            step_response,
            response,
            maps,
        },
    )
}
