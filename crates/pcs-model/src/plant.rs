//! The coupled plant: rigid catenary + contact + pantograph, and its time integrator.
//!
//! One step of `dt` (s):
//! 1. the catenary predicts the wire height at the end-of-step contact point `x = x0 + v t` as an
//!    affine function of the end-of-step contact force (exact modal transition, FOH force);
//! 2. the pantograph takes its implicit step, building its own affine head response and solving
//!    the penalty contact (paper Eq. 3) exactly for the end-of-step force;
//! 3. the catenary commits that force.
//!
//! The force is never lagged by a step, and linear parts are advanced exactly, so the only
//! time-discretisation error is the linear interpolation of the force over a step (and the
//! multibody frame's own implicit scheme).

use crate::catenary::{Catenary, CatenaryIntegrator, CatenaryState};
use crate::contact::ContactLaw;
use crate::pantograph::{Pantograph, PantographState};
use crate::{check_non_negative, check_positive, ModelError};
use std::sync::Arc;

/// Run parameters of the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantParams {
    /// Train speed at the start, m/s.
    pub speed_m_s: f64,
    /// Constant acceleration of the train, m/s² (0: constant speed; negative: braking). The
    /// speed must stay positive up to the end of the line.
    pub accel_m_s2: f64,
    /// Start position of the pantograph along the beam, m.
    pub start_m: f64,
    /// Integration step, s.
    pub dt_s: f64,
    /// Contact law.
    pub contact: ContactLaw,
}

/// The immutable coupled plant.
#[derive(Debug, Clone)]
pub struct Plant {
    catenary: Arc<Catenary>,
    integrator: CatenaryIntegrator,
    pantograph: Pantograph,
    params: PlantParams,
}

/// Mutable state of a run of the plant.
#[derive(Debug, Clone)]
pub struct PlantState {
    /// Steps taken.
    pub step: u64,
    /// Time since the start, s.
    pub time_s: f64,
    /// Pantograph position along the beam, m.
    pub position_m: f64,
    /// Contact force at the current time, N.
    pub force_n: f64,
    /// Catenary modal state.
    pub catenary: CatenaryState,
    /// Pantograph state.
    pub pantograph: PantographState,
    /// Wire height at the contact point at the current time, m.
    pub wire_height_m: f64,
}

impl Plant {
    /// Validates and assembles the plant; precomputes the catenary transition for `dt`.
    pub fn try_new(
        catenary: Arc<Catenary>,
        pantograph: Pantograph,
        params: PlantParams,
    ) -> Result<Self, ModelError> {
        check_positive("train.speed_kmh", params.speed_m_s * 3.6)?;
        check_positive("solver.dt_s", params.dt_s)?;
        check_positive("contact.stiffness_n_per_m", params.contact.stiffness)?;
        if !params.accel_m_s2.is_finite() {
            return Err(ModelError::out_of_range(
                "train.end_speed_kmh",
                params.accel_m_s2,
                "a finite acceleration",
            ));
        }
        check_non_negative("contact.damping_n_s_per_m", params.contact.damping)?;
        let len = catenary.length_m();
        if !(params.start_m >= 0.0 && params.start_m < len) {
            return Err(ModelError::out_of_range(
                "train.start_m",
                params.start_m,
                &format!("must lie on the line, in [0, {len}) m"),
            ));
        }
        // The speed must stay positive until the end of the line: v² = v0² + 2 a (x − x0).
        let v_end_sq =
            params.speed_m_s * params.speed_m_s + 2.0 * params.accel_m_s2 * (len - params.start_m);
        if !(v_end_sq > 0.0) {
            return Err(ModelError::out_of_range(
                "train.end_speed_kmh",
                format!("{} m/s² of acceleration", params.accel_m_s2),
                "the train must still move at the end of the line (speed > 0)",
            ));
        }
        let v_max = params.speed_m_s.max(v_end_sq.sqrt());
        let h_min = catenary.mesh().shortest_element_m();
        check_time_step(
            params.dt_s,
            params.contact.stiffness,
            pantograph.head_mass_kg(),
            h_min,
            v_max,
        )?;
        if let Some(dt) = pantograph.fixed_dt_s() {
            if dt != params.dt_s {
                return Err(ModelError::out_of_range(
                    "solver.dt_s",
                    params.dt_s,
                    &format!("the pantograph was discretised for a step of {dt} s"),
                ));
            }
        }
        let integrator = catenary.integrator(params.dt_s);
        Ok(Plant {
            catenary,
            integrator,
            pantograph,
            params,
        })
    }

    /// The catenary.
    pub fn catenary(&self) -> &Arc<Catenary> {
        &self.catenary
    }
    /// The pantograph.
    pub fn pantograph(&self) -> &Pantograph {
        &self.pantograph
    }
    /// The run parameters.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Number of steps until the pantograph reaches `end_m` (m).
    pub fn steps_until(&self, end_m: f64) -> u64 {
        let p = &self.params;
        let d = (end_m.min(self.catenary.length_m()) - p.start_m).max(0.0);
        if p.accel_m_s2 == 0.0 {
            return (d / (p.speed_m_s * p.dt_s)).floor() as u64;
        }
        // d = v0 t + a t² / 2 (the speed stays positive up to the line's end: `try_new`).
        let v0 = p.speed_m_s;
        let t = 2.0 * d / (v0 + (v0 * v0 + 2.0 * p.accel_m_s2 * d).max(0.0).sqrt());
        (t / p.dt_s).floor() as u64
    }

    /// Position of the pantograph at time `t_s` (s) from the start, m.
    #[inline]
    pub fn position_at(&self, t_s: f64) -> f64 {
        let p = &self.params;
        p.start_m + p.speed_m_s * t_s + 0.5 * p.accel_m_s2 * t_s * t_s
    }

    /// Speed of the train at time `t_s` (s) from the start, m/s.
    #[inline]
    pub fn speed_at(&self, t_s: f64) -> f64 {
        self.params.speed_m_s + self.params.accel_m_s2 * t_s
    }

    /// The static initial state: pantograph at `start_m`, in contact, everything at rest.
    pub fn initial_state(&self) -> Result<PlantState, ModelError> {
        let x0 = self.params.start_m;
        let (h0, _) = self.catenary.static_height(x0);
        let g = self.catenary.static_compliance(x0);
        let (pant, f0) = self.pantograph.equilibrium(h0, g, &self.params.contact)?;
        let cat = self.catenary.state_under_static_force(x0, f0);
        Ok(PlantState {
            step: 0,
            time_s: 0.0,
            position_m: x0,
            force_n: f0,
            catenary: cat,
            pantograph: pant,
            wire_height_m: h0 + g * f0,
        })
    }

    /// Advances one step with the hinge torque `control_nm` (N m, positive raises the head) held
    /// over the step.
    #[inline]
    pub fn step(&self, s: &mut PlantState, control_nm: f64) -> Result<(), ModelError> {
        let p = &self.params;
        let next = s.step + 1;
        let t = next as f64 * p.dt_s;
        let x = self.position_at(t);
        let wire = self.integrator.predict(
            &self.catenary,
            &mut s.catenary,
            x,
            self.speed_at(t),
            p.contact.damping > 0.0,
        );
        let f = self
            .pantograph
            .step(&mut s.pantograph, p.dt_s, control_nm, &p.contact, &wire)?;
        self.integrator.commit(&mut s.catenary, f);
        s.step = next;
        s.time_s = t;
        s.position_m = x;
        s.force_n = f;
        s.wire_height_m = wire.height(f);
        let gap = self.pantograph.head_height_m(&s.pantograph) - s.wire_height_m;
        if f.is_finite() && gap.is_finite() && f <= MAX_FORCE_N && gap < -MAX_GAP_M {
            return Err(ModelError::EndStop {
                time_s: t,
                what: format!(
                    "the pan-head is {:.3} m below the wire: the pantograph was driven away from \
                     the wire (a real frame would be on its lower stop)",
                    -gap
                ),
                advice: "lower the controller gains (control.gain_scale) or the delays, or bound \
                         the torque (control.torque_limit_nm)"
                    .to_string(),
            });
        }
        if !f.is_finite() || !gap.is_finite() || f > MAX_FORCE_N || gap.abs() > MAX_GAP_M {
            return Err(left_range(t, f, gap));
        }
        Ok(())
    }

    /// Absolute head height, m.
    pub fn head_height_m(&self, s: &PlantState) -> f64 {
        self.pantograph.head_height_m(&s.pantograph)
    }
}

/// Largest contact force the run accepts before it stops, N (about a thousand times the static
/// force).
pub const MAX_FORCE_N: f64 = 1.0e5;

/// Largest head-to-wire gap (either way) the run accepts before it stops, m.
pub const MAX_GAP_M: f64 = 1.0;

/// The error of a run whose physics left the model's range (other than the head driven below the
/// wire, [`ModelError::EndStop`]): which quantity did, by how much, and the keys that govern it.
fn left_range(t: f64, f: f64, gap: f64) -> ModelError {
    let (what, advice) = if !f.is_finite() || !gap.is_finite() {
        (
            format!("the contact force ({f:e} N) or the head-to-wire gap ({gap:e} m) is no longer a finite number"),
            "the integration blew up: reduce solver.dt_s; with a controller, lower its gains \
             (control.gain_scale, control.kp, control.ki, control.kd) or bound its torque \
             (control.torque_limit_nm)",
        )
    } else if f > MAX_FORCE_N {
        (
            format!("the contact force reached {f:.4e} N, beyond the {MAX_FORCE_N:e} N the model accepts (gap {gap:.4e} m)"),
            "the head is driven into the wire: a controller pushing up (lower control.gain_scale \
             or the gains, or set control.torque_limit_nm), or a contact too stiff for the time \
             step (contact.stiffness_n_per_m, solver.dt_s)",
        )
    } else {
        (
            format!("the head sank {gap:.4} m into the wire, beyond the {MAX_GAP_M} m the penalty contact represents"),
            "the contact is too soft for the force on it (raise contact.stiffness_n_per_m) or a \
             controller pushes the head up too hard (lower control.gain_scale or the gains, add \
             control.torque_limit_nm)",
        )
    };
    ModelError::Numerical {
        time_s: t,
        what,
        advice: advice.to_string(),
    }
}

/// The largest time step the integrator accepts, s, and the head-on-contact frequency, Hz: 20
/// steps per period of the head mass `head_mass_kg` on the contact spring `contact_stiffness`
/// (N/m), and no more than the shortest beam element `h_min_m` per step at `speed_m_s`.
pub fn max_time_step(
    contact_stiffness: f64,
    head_mass_kg: f64,
    h_min_m: f64,
    speed_m_s: f64,
) -> (f64, f64) {
    let f_contact = (contact_stiffness / head_mass_kg).sqrt() / (2.0 * std::f64::consts::PI);
    (
        (1.0 / (20.0 * f_contact)).min(h_min_m / speed_m_s),
        f_contact,
    )
}

/// Checks `dt_s` against [`max_time_step`], naming `solver.dt_s` and the keys that set the limit.
pub fn check_time_step(
    dt_s: f64,
    contact_stiffness: f64,
    head_mass_kg: f64,
    h_min_m: f64,
    speed_m_s: f64,
) -> Result<(), ModelError> {
    let (dt_max, f_contact) = max_time_step(contact_stiffness, head_mass_kg, h_min_m, speed_m_s);
    if dt_s > dt_max {
        return Err(ModelError::out_of_range(
            "solver.dt_s",
            dt_s,
            &format!(
                "too large for the integrator: must be <= {dt_max:.3e} s (20 steps per period of the {f_contact:.1} Hz head-on-contact mode set by contact.stiffness_n_per_m, and no more than the shortest beam element, {h_min_m:.3} m, per step at {:.1} km/h); reduce solver.dt_s, or contact.stiffness_n_per_m if it is unphysically high",
                speed_m_s * 3.6
            ),
        ));
    }
    Ok(())
}
