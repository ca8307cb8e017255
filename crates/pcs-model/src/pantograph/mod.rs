//! Pantograph models: lumped mass chains and the paper's multibody frame (paper §2.1, Eq. 1).
//!
//! Every model implements [`PantographModel`], the one contract the plant, the runs and the
//! linear analysis use: a static `equilibrium` against a wire of given static height and
//! compliance, an implicit `step` in which the head's end-of-step height is affine in the contact
//! force (so [`crate::contact::ContactLaw::solve`] gives the consistent force inside the step),
//! the head's height, velocity and mass, and the model's own [`Linearisation`] about its working
//! point, from which the analysis builds the receptances without knowing the model.
//!
//! [`Pantograph`] and [`PantographState`] are enums of the models and of their states, generated
//! with one line per model by the `models!` table at the end of this file; each of their methods
//! is one generic call through the trait per model. The state stays plain data (`Clone`, no
//! allocation, no indirect call in the step): the plant state is copied by the Python and FMU
//! snapshots, and the lumped step stays inlined into [`crate::plant::Plant::step`].

pub mod lumped;
pub mod multibody;
pub mod one_mass;

use crate::contact::{Affine, ContactLaw};
use crate::ModelError;
use lumped::{LumpedPantograph, LumpedState};
use multibody::{MultibodyPantograph, MultibodyState};
use one_mass::{OneMassPantograph, OneMassState};

/// Largest number of coordinates of a [`Linearisation`].
pub const MAX_DOF: usize = 3;

/// A square matrix of at most [`MAX_DOF`] coordinates (rows and columns past `dof` are zero).
pub type Matrix = [[f64; MAX_DOF]; MAX_DOF];

/// The linear model of a pantograph about its working point, in its own coordinates `q`
/// (deviations from the working point):
///
/// `mass · q̈ + damping · q̇ + stiffness · q = e_head · F_head + control · τ`,
///
/// where `F_head` is an upward force on the head (N; the contact force enters as `−F`), `τ` the
/// control torque (N m, positive raises the head) and `e_head` the unit vector of the coordinate
/// [`Linearisation::head`], which is the head's height (m). The contact is not included: the
/// analysis adds the contact law and the wire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linearisation {
    /// Number of coordinates, `1 ..= MAX_DOF`.
    pub dof: usize,
    /// Mass matrix (kg for heights, kg m² for angles, kg m for their couplings).
    pub mass: Matrix,
    /// Damping matrix, in the units of `mass` per second.
    pub damping: Matrix,
    /// Stiffness matrix, in the units of `mass` per second squared.
    pub stiffness: Matrix,
    /// Index of the coordinate that is the head height, m.
    pub head: usize,
    /// Generalised force of each coordinate per N m of control torque.
    pub control: [f64; MAX_DOF],
}

/// The head's static height against a wire of static height `h0 + compliance·F` under the
/// static contact force `f` (N): the wire's height under `f` plus the contact's penetration
/// `f / kc`, m (the equilibrium of a model whose static contact force is its uplift).
pub fn static_head_height_m(
    wire_height0_m: f64,
    compliance_m_per_n: f64,
    f: f64,
    contact: &ContactLaw,
) -> f64 {
    wire_height0_m + compliance_m_per_n * f + f / contact.stiffness
}

/// What the plant, the runs and the analysis need of a pantograph model.
///
/// A new model implements this in its own file of this module and gets one line in the
/// `models!` table below; `equilibrium` and `step` must not allocate on success (they run in the
/// time loop), and `linearisation` must describe the small motions of `step` about the
/// equilibrium (tested for every model by `pcs-sim`'s `tests/analysis.rs`).
pub trait PantographModel {
    /// The mutable state of one run (plain data: it is copied by snapshots).
    type State: std::fmt::Debug + Clone + PartialEq;

    /// Static state in contact with a wire of static height `h0 + compliance·F` (m, m/N);
    /// returns the state and the static contact force (N).
    fn equilibrium(
        &self,
        wire_height0_m: f64,
        compliance_m_per_n: f64,
        contact: &ContactLaw,
    ) -> Result<(Self::State, f64), ModelError>;

    /// One implicit step of `dt` (s) with the hinge torque `control_nm` (N m) held over it;
    /// `wire` is the wire's end-of-step height and rate, affine in the end-of-step contact force.
    /// Returns that force, N. It is [`Self::step_with`] with the contact law solved against the
    /// wire, for every model.
    #[inline]
    fn step(
        &self,
        s: &mut Self::State,
        dt: f64,
        control_nm: f64,
        contact: &ContactLaw,
        wire: &Affine,
    ) -> Result<f64, ModelError> {
        self.step_with(s, dt, control_nm, |head| contact.solve(head, wire))
    }

    /// [`Self::step`] with the contact given as a function: `solve` takes the head's end-of-step
    /// height and rate, affine in the end-of-step contact force, and returns that force (N). It
    /// may be called more than once in a step (an iterating model calls it per iteration); the
    /// last call's force is the step's.
    fn step_with<S: FnMut(&Affine) -> f64>(
        &self,
        s: &mut Self::State,
        dt: f64,
        control_nm: f64,
        solve: S,
    ) -> Result<f64, ModelError>;

    /// Absolute head height, m.
    fn head_height_m(&self, s: &Self::State) -> f64;

    /// Head velocity, m/s.
    fn head_velocity_m_s(&self, s: &Self::State) -> f64;

    /// Mass of the pan-head, kg (sets the contact frequency that limits the step).
    fn head_mass_kg(&self) -> f64;

    /// Lower-arm angle, rad, for models that have a lower arm.
    fn lower_arm_angle_rad(&self, _s: &Self::State) -> Option<f64> {
        None
    }

    /// The linear model about the working point, without the contact.
    fn linearisation(&self) -> Linearisation;

    /// The step (s) the model was discretised for, if it can only take that one (the plant
    /// checks it against its own).
    fn fixed_dt_s(&self) -> Option<f64> {
        None
    }
}

/// Generates [`Pantograph`], [`PantographState`] and their dispatch from one line per model:
/// `Variant(model type) => state type`.
macro_rules! models {
    ($($(#[$doc:meta])* $variant:ident($model:ty) => $state:ty,)+) => {
        /// A pantograph model (immutable, shared by runs).
        // The lumped model (about 220 bytes) is held by value: a plant holds one pantograph and
        // steps it every time step, and the multibody model is boxed because it is much larger.
        #[allow(clippy::large_enum_variant)]
        #[derive(Debug, Clone)]
        pub enum Pantograph {
            $($(#[$doc])* $variant($model),)+
        }

        /// The mutable state of a pantograph during a run (one variant per model).
        #[derive(Debug, Clone, PartialEq)]
        pub enum PantographState {
            $(#[doc = concat!("State of the `", stringify!($variant), "` model.")] $variant($state),)+
        }

        #[allow(unreachable_patterns)]
        impl Pantograph {
            /// Static state in contact with a wire of static height `h0 + compliance·F`;
            /// returns the state and the static contact force (N).
            pub fn equilibrium(
                &self,
                wire_height0_m: f64,
                compliance_m_per_n: f64,
                contact: &ContactLaw,
            ) -> Result<(PantographState, f64), ModelError> {
                match self {
                    $(Pantograph::$variant(p) => {
                        let (s, f) = p.equilibrium(wire_height0_m, compliance_m_per_n, contact)?;
                        Ok((PantographState::$variant(s), f))
                    })+
                }
            }

            /// One implicit step of `dt` (s) with hinge torque `control_nm`; returns the
            /// end-of-step contact force, N.
            #[inline]
            pub fn step(
                &self,
                s: &mut PantographState,
                dt: f64,
                control_nm: f64,
                contact: &ContactLaw,
                wire: &Affine,
            ) -> Result<f64, ModelError> {
                match (self, s) {
                    $((Pantograph::$variant(p), PantographState::$variant(s)) => {
                        p.step(s, dt, control_nm, contact, wire)
                    })+
                    _ => unreachable!("pantograph state of another model kind"),
                }
            }

            /// One implicit step with the contact given as a function of the head's affine
            /// response (see [`PantographModel::step_with`]); returns the end-of-step contact
            /// force, N.
            #[inline]
            pub fn step_with<S: FnMut(&Affine) -> f64>(
                &self,
                s: &mut PantographState,
                dt: f64,
                control_nm: f64,
                solve: S,
            ) -> Result<f64, ModelError> {
                match (self, s) {
                    $((Pantograph::$variant(p), PantographState::$variant(s)) => {
                        p.step_with(s, dt, control_nm, solve)
                    })+
                    _ => unreachable!("pantograph state of another model kind"),
                }
            }

            /// Absolute head height, m.
            pub fn head_height_m(&self, s: &PantographState) -> f64 {
                match (self, s) {
                    $((Pantograph::$variant(p), PantographState::$variant(s)) => {
                        p.head_height_m(s)
                    })+
                    _ => unreachable!("pantograph state of another model kind"),
                }
            }

            /// Head velocity, m/s.
            pub fn head_velocity_m_s(&self, s: &PantographState) -> f64 {
                match (self, s) {
                    $((Pantograph::$variant(p), PantographState::$variant(s)) => {
                        p.head_velocity_m_s(s)
                    })+
                    _ => unreachable!("pantograph state of another model kind"),
                }
            }

            /// Lower-arm angle, rad (models with a lower arm).
            pub fn lower_arm_angle_rad(&self, s: &PantographState) -> Option<f64> {
                match (self, s) {
                    $((Pantograph::$variant(p), PantographState::$variant(s)) => {
                        p.lower_arm_angle_rad(s)
                    })+
                    _ => None,
                }
            }

            /// Mass of the pan-head, kg (sets the contact frequency that limits the step).
            pub fn head_mass_kg(&self) -> f64 {
                match self {
                    $(Pantograph::$variant(p) => p.head_mass_kg(),)+
                }
            }

            /// The model's linearisation about its working point (see [`Linearisation`]).
            pub fn linearisation(&self) -> Linearisation {
                match self {
                    $(Pantograph::$variant(p) => p.linearisation(),)+
                }
            }

            /// The step (s) the model was discretised for, if it takes only that one.
            pub fn fixed_dt_s(&self) -> Option<f64> {
                match self {
                    $(Pantograph::$variant(p) => p.fixed_dt_s(),)+
                }
            }
        }
    };
}

models! {
    /// Masses in series (EN 50318 style).
    Lumped(LumpedPantograph) => LumpedState,
    /// The paper's multibody frame (boxed: it is much larger than the lumped model).
    Multibody(Box<MultibodyPantograph>) => MultibodyState,
    /// One mass on a spring and a damper to the roof.
    OneMass(OneMassPantograph) => OneMassState,
}
