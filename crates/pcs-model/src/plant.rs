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

use crate::catenary::points::PointsAffine;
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
    /// The pantographs behind the leading one (empty: one pantograph, the one-point pass).
    trailing: Vec<Trailing>,
}

/// A pantograph behind the leading one on the same line ([`Plant::try_new_multi`]).
#[derive(Debug, Clone)]
pub struct Trailing {
    /// Distance behind the leading pantograph, m (> 0).
    pub offset_m: f64,
    /// Its model.
    pub pantograph: Pantograph,
}

/// The state of a pantograph behind the leading one.
#[derive(Debug, Clone)]
pub struct TrailingState {
    /// Its position along the line, m.
    pub position_m: f64,
    /// Its contact force at the current time, N.
    pub force_n: f64,
    /// Its pantograph state.
    pub pantograph: PantographState,
    /// Wire height at its contact point at the current time, m (over an overlap span, the
    /// lower of its two rails).
    pub wire_height_m: f64,
    /// Over an overlap span (a line with overlaps): its forces on the ending and the starting
    /// rail at the current time, N (their sum is `force_n`); `None` elsewhere.
    pub overlap_forces_n: Option<[f64; 2]>,
}

/// Most pantographs on one line ([`Plant::try_new_multi`]).
pub const MAX_PANTOGRAPHS: usize = crate::catenary::points::MAX_POINTS;

/// Most sweeps of the coupled contact solve of one step with several pantographs.
const MAX_CONTACT_SWEEPS: usize = 50;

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
    /// The pantographs behind the leading one (empty with one pantograph); the fields above are
    /// the leading one's.
    pub trailing: Vec<TrailingState>,
    /// The wire at every contact point of the last step (several pantographs, or a line with
    /// overlap spans).
    points: Option<Box<PointsScratch>>,
    /// Over an overlap span (a line with overlaps): the leading pantograph's forces on the
    /// ending and the starting rail at the current time, N (their sum is `force_n`); `None`
    /// elsewhere.
    pub overlap_forces_n: Option<[f64; 2]>,
}

/// Scratch of a step with several pantographs: the wire response, the positions and forces
/// of the contact points, and every pantograph's start-of-step state (the sweeps restart each
/// step from it). On a line with overlap spans a pantograph has one contact point or, over an
/// overlap span, two (its ending rail's, then its starting rail's): `first[i]..first[i + 1]`
/// are pantograph `i`'s points, `pan_x` the pantographs' line positions, `xs` the points' model
/// coordinates and `pair` the wire at the two points of one pantograph; without overlaps the
/// points are the pantographs and those three are empty.
#[derive(Debug, Clone)]
struct PointsScratch {
    wire: PointsAffine,
    xs: Vec<f64>,
    forces: Vec<f64>,
    start: Vec<PantographState>,
    pan_x: Vec<f64>,
    first: Vec<usize>,
    pair: PointsAffine,
}

impl PointsScratch {
    /// The scratch of `n` contact points (the pantographs, without overlaps).
    fn of_points(n: usize) -> Box<Self> {
        Box::new(PointsScratch {
            wire: PointsAffine::new(n),
            xs: vec![0.0; n],
            forces: vec![0.0; n],
            start: Vec::with_capacity(n),
            pan_x: Vec::new(),
            first: Vec::new(),
            pair: PointsAffine::default(),
        })
    }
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
        if let Some(r) = catenary.rails() {
            if let (a, Some(b)) = r.at(params.start_m) {
                return Err(ModelError::out_of_range(
                    "train.start_m",
                    params.start_m,
                    &format!(
                        "the pantograph must start on one rail, not over the overlap span from {} to {} m (start before or after it)",
                        r.rails[b].start_m, r.rails[a].end_m
                    ),
                ));
            }
        }
        let integrator = catenary.integrator(params.dt_s);
        Ok(Plant {
            catenary,
            integrator,
            pantograph,
            params,
            trailing: Vec::new(),
        })
    }

    /// A plant with several pantographs on the line: `pantograph` leads (at `params.start_m` at
    /// the start), each of `trailing` follows at its offset behind it (strictly ascending
    /// offsets, every pantograph on the line at the start, at most [`MAX_PANTOGRAPHS`] in all).
    /// Each pantograph's contact is solved against the wire at its own position, which the
    /// forces of all of them move (`catenary::points`). With no trailing pantograph this is
    /// [`Self::try_new`]. On a sectioned line the moving window follows the leading pantograph
    /// and must hold every trailing one: an offset beyond what the window keeps behind is
    /// refused, naming `catenary.sections_behind`. On a line with overlap spans each
    /// pantograph meets both rails over a span (two contact points), so at most
    /// `MAX_PANTOGRAPHS / 2` pantographs, each starting on one rail.
    pub fn try_new_multi(
        catenary: Arc<Catenary>,
        pantograph: Pantograph,
        trailing: Vec<Trailing>,
        params: PlantParams,
    ) -> Result<Self, ModelError> {
        let mut plant = Plant::try_new(catenary, pantograph, params)?;
        // Over overlap spans a pantograph has two contact points: the pass holds at most
        // MAX_POINTS, so a line with overlaps takes half as many pantographs.
        let (most, why) = match plant.catenary.rails() {
            None => (MAX_PANTOGRAPHS, ""),
            Some(_) => (
                MAX_PANTOGRAPHS / 2,
                " with overlap spans (each pantograph meets two rails over an overlap span)",
            ),
        };
        if trailing.len() + 1 > most {
            return Err(ModelError::out_of_range(
                "train.pantographs",
                format!("{} pantographs", trailing.len() + 1),
                &format!("at most {most} pantographs on one line{why}"),
            ));
        }
        let len = plant.catenary.length_m();
        let v_end_sq =
            params.speed_m_s * params.speed_m_s + 2.0 * params.accel_m_s2 * (len - params.start_m);
        let v_max = params.speed_m_s.max(v_end_sq.max(0.0).sqrt());
        let h_min = plant.catenary.mesh().shortest_element_m();
        let reach = plant.catenary.reach_behind(params.start_m);
        let mut prev = 0.0;
        for (i, t) in trailing.iter().enumerate() {
            let key = format!("train.pantographs[{}].offset_m", i + 1);
            if !(t.offset_m.is_finite() && t.offset_m > prev) {
                return Err(ModelError::out_of_range(
                    &key,
                    t.offset_m,
                    &format!("offsets must ascend: more than the pantograph before it ({prev} m)"),
                ));
            }
            if t.offset_m > params.start_m {
                return Err(ModelError::out_of_range(
                    &key,
                    t.offset_m,
                    &format!(
                        "every pantograph must be on the line at the start: at most train.start_m = {} m",
                        params.start_m
                    ),
                ));
            }
            if let Some(r) = plant.catenary.rails() {
                if let (a, Some(b)) = r.at(params.start_m - t.offset_m) {
                    return Err(ModelError::out_of_range(
                        &key,
                        t.offset_m,
                        &format!(
                            "every pantograph must start on one rail: at {} m it would start over the overlap span from {} to {} m (change the offset or train.start_m)",
                            params.start_m - t.offset_m,
                            r.rails[b].start_m,
                            r.rails[a].end_m
                        ),
                    ));
                }
            }
            if t.offset_m > reach {
                return Err(ModelError::out_of_range(
                    &key,
                    t.offset_m,
                    &format!(
                        "must be at most {reach:.1} m on this line: the moving window of sections follows the leading pantograph and holds only that much behind it where it enters a section; raise catenary.sections_behind (or use longer sections) so that the window holds every pantograph"
                    ),
                ));
            }
            check_time_step(
                params.dt_s,
                params.contact.stiffness,
                t.pantograph.head_mass_kg(),
                h_min,
                v_max,
            )?;
            if let Some(dt) = t.pantograph.fixed_dt_s() {
                if dt != params.dt_s {
                    return Err(ModelError::out_of_range(
                        "solver.dt_s",
                        params.dt_s,
                        &format!("the pantograph was discretised for a step of {dt} s"),
                    ));
                }
            }
            prev = t.offset_m;
        }
        plant.trailing = trailing;
        Ok(plant)
    }

    /// The pantographs behind the leading one (empty with one pantograph).
    pub fn trailing(&self) -> &[Trailing] {
        &self.trailing
    }

    /// Number of pantographs on the line (1 + the trailing ones).
    pub fn pantographs(&self) -> usize {
        1 + self.trailing.len()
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
        if !self.trailing.is_empty() {
            return self.initial_state_multi();
        }
        let x0 = self.params.start_m;
        // On a line with overlaps the start is on one rail (checked by `try_new`), at its
        // model coordinate; elsewhere the coordinate is the position itself.
        let u0 = self.catenary.model_position(x0);
        let (h0, _) = self.catenary.static_height(u0);
        let g = self.catenary.static_compliance(u0);
        let (pant, f0) = self.pantograph.equilibrium(h0, g, &self.params.contact)?;
        let mut cat = self.catenary.state_under_static_force(u0, f0);
        // On a line with overlaps, the room of the two-rail steps is made here, so the time
        // loop never allocates.
        let points = self.catenary.rails().map(|_| {
            self.catenary.enter_points(&mut cat, &[u0, u0]);
            PointsScratch::of_points(2)
        });
        Ok(PlantState {
            step: 0,
            time_s: 0.0,
            position_m: x0,
            force_n: f0,
            catenary: cat,
            pantograph: pant,
            wire_height_m: h0 + g * f0,
            trailing: Vec::new(),
            points,
            overlap_forces_n: None,
        })
    }

    /// The positions of every pantograph when the leading one is at `x` (m).
    fn positions(&self, x: f64, xs: &mut [f64]) {
        xs[0] = x;
        for (i, t) in self.trailing.iter().enumerate() {
            xs[i + 1] = x - t.offset_m;
        }
    }

    /// The pantograph `i` (0: the leading one).
    fn pantograph_i(&self, i: usize) -> &Pantograph {
        if i == 0 {
            &self.pantograph
        } else {
            &self.trailing[i - 1].pantograph
        }
    }

    /// The static initial state of several pantographs: each in equilibrium with the wire at its
    /// position, which every static force moves (solved by sweeps over the pantographs until
    /// the forces repeat to 1e-12 relative).
    ///
    /// On a line with overlap spans every pantograph starts on one rail ([`Self::try_new_multi`])
    /// and its contact point is at its rail's model coordinate; the state and the scratch get
    /// the room of two points per pantograph, so the time loop does not allocate.
    fn initial_state_multi(&self) -> Result<PlantState, ModelError> {
        let np = self.pantographs();
        let mut line_xs = vec![0.0; np];
        self.positions(self.params.start_m, &mut line_xs);
        let rails = self.catenary.rails();
        // The contact points' coordinates on the beam (the positions themselves without
        // overlaps).
        let xs: Vec<f64> = match rails {
            None => line_xs.clone(),
            Some(_) => line_xs
                .iter()
                .map(|&x| self.catenary.model_position(x))
                .collect(),
        };
        let c = self.catenary.static_compliances(&xs);
        let h0: Vec<f64> = xs
            .iter()
            .map(|&x| self.catenary.static_height(x).0)
            .collect();
        let mut forces = vec![0.0; np];
        let mut states = Vec::with_capacity(np);
        for p in 0..np {
            let (st, f) =
                self.pantograph_i(p)
                    .equilibrium(h0[p], c[p * np + p], &self.params.contact)?;
            states.push(st);
            forces[p] = f;
        }
        for _ in 0..MAX_CONTACT_SWEEPS {
            let mut change: f64 = 0.0;
            for p in 0..np {
                let other: f64 = (0..np)
                    .filter(|&j| j != p)
                    .map(|j| c[p * np + j] * forces[j])
                    .sum();
                let (st, f) = self.pantograph_i(p).equilibrium(
                    h0[p] + other,
                    c[p * np + p],
                    &self.params.contact,
                )?;
                change = change.max((f - forces[p]).abs() / forces[p].abs().max(1.0));
                states[p] = st;
                forces[p] = f;
            }
            if change <= 1e-12 {
                break;
            }
        }
        let wire: Vec<f64> = (0..np)
            .map(|p| h0[p] + (0..np).map(|j| c[p * np + j] * forces[j]).sum::<f64>())
            .collect();
        let mut cat = self.catenary.state_under_static_forces(&xs, &forces);
        let mut states = states.into_iter();
        let lead = states.next().expect("the leading pantograph");
        let trailing = states
            .enumerate()
            .map(|(i, st)| TrailingState {
                position_m: line_xs[i + 1],
                force_n: forces[i + 1],
                pantograph: st,
                wire_height_m: wire[i + 1],
                overlap_forces_n: None,
            })
            .collect();
        let mut sc = PointsScratch::of_points(np);
        if rails.is_some() {
            // Room for two points per pantograph (each over an overlap span at once).
            let most = 2 * np;
            self.catenary.reserve_points(&mut cat, most);
            sc.wire = PointsAffine::new(most);
            sc.wire.resize(np);
            sc.xs.reserve_exact(most - np);
            sc.forces.reserve_exact(most - np);
            sc.pan_x = vec![0.0; np];
            sc.first = Vec::with_capacity(np + 1);
            sc.pair = PointsAffine::new(2);
        }
        sc.xs.copy_from_slice(&xs);
        sc.forces.copy_from_slice(&forces);
        Ok(PlantState {
            step: 0,
            time_s: 0.0,
            position_m: line_xs[0],
            force_n: forces[0],
            catenary: cat,
            pantograph: lead,
            wire_height_m: wire[0],
            trailing,
            points: Some(sc),
            overlap_forces_n: None,
        })
    }

    /// Advances one step with the hinge torque `control_nm` (N m, positive raises the head) held
    /// over the step.
    ///
    /// With several pantographs the trailing ones take no torque here (see
    /// [`Self::step_multi`]).
    #[inline]
    pub fn step(&self, s: &mut PlantState, control_nm: f64) -> Result<(), ModelError> {
        if !self.trailing.is_empty() {
            return self.step_multi(s, control_nm, &[]);
        }
        if self.catenary.rails().is_some() {
            return self.step_rails(s, control_nm);
        }
        let t = (s.step + 1) as f64 * self.params.dt_s;
        let x = self.position_at(t);
        self.step_one_point(s, control_nm, t, x, x)
    }

    /// The step of one contact point: the pantograph at line position `x` meets the catenary's
    /// beam at model coordinate `u` (the same on a line without overlap spans) at time `t`, the
    /// end of the step after `s.step`.
    #[inline(always)]
    fn step_one_point(
        &self,
        s: &mut PlantState,
        control_nm: f64,
        t: f64,
        x: f64,
        u: f64,
    ) -> Result<(), ModelError> {
        let p = &self.params;
        let wire = self.integrator.predict(
            &self.catenary,
            &mut s.catenary,
            u,
            self.speed_at(t),
            p.contact.damping > 0.0,
        );
        let f = self
            .pantograph
            .step(&mut s.pantograph, p.dt_s, control_nm, &p.contact, &wire)?;
        self.integrator.commit(&mut s.catenary, f);
        s.step += 1;
        s.time_s = t;
        s.position_m = x;
        s.force_n = f;
        s.wire_height_m = wire.height(f);
        let gap = self.pantograph.head_height_m(&s.pantograph) - s.wire_height_m;
        check_step(t, f, gap, 0)
    }

    /// A step of one pantograph on a line with overlap spans: on one rail the step of
    /// [`Self::step`] at the rail's model coordinate; over an overlap span the head meets both
    /// rails, two contact points of the modal pass (`catenary::points`) with the penalty law on
    /// each one's own gap, the forces summed on the head and solved exactly with the head's step
    /// ([`ContactLaw::solve_pair`]).
    fn step_rails(&self, s: &mut PlantState, control_nm: f64) -> Result<(), ModelError> {
        let p = &self.params;
        let next = s.step + 1;
        let t = next as f64 * p.dt_s;
        let x = self.position_at(t);
        let rails = self.catenary.rails().expect("a line with overlaps");
        let (a, b) = rails.at(x);
        let with_rate = p.contact.damping > 0.0;
        let Some(b) = b else {
            // On one rail: the step of one point, at the rail's model coordinate.
            s.overlap_forces_n = None;
            return self.step_one_point(s, control_nm, t, x, rails.model_position(x, a));
        };
        let us = [rails.model_position(x, a), rails.model_position(x, b)];
        if s.overlap_forces_n.is_none() || s.catenary.points() != 2 {
            // Entering the overlap span: the two points' pass from the state as it is.
            self.catenary.enter_points(&mut s.catenary, &us);
        }
        let mut sc = s
            .points
            .take()
            .unwrap_or_else(|| PointsScratch::of_points(2));
        self.integrator.predict_points(
            &self.catenary,
            &mut s.catenary,
            &us,
            self.speed_at(t),
            with_rate,
            &mut sc.wire,
        );
        let (f, split, settled) = step_on_two_rails(
            &self.pantograph,
            &mut s.pantograph,
            p.dt_s,
            control_nm,
            &p.contact,
            &sc.wire,
        )?;
        sc.forces.copy_from_slice(&split);
        self.integrator.commit_points(&mut s.catenary, &split);
        s.step = next;
        s.time_s = t;
        s.position_m = x;
        s.force_n = f;
        // The wire the head meets: the lower of the two rails.
        s.wire_height_m = sc.wire.height(0, &split).min(sc.wire.height(1, &split));
        s.overlap_forces_n = Some(split);
        s.points = Some(sc);
        if !settled {
            return Err(ModelError::Numerical {
                time_s: t,
                what: format!(
                    "the contact forces on the two rails of the overlap span at {x:.3} m have no solution of the penalty law (the contact damping separates the head while it still penetrates)"
                ),
                advice: "reduce contact.damping_n_s_per_m or solver.dt_s".to_string(),
            });
        }
        let gap = self.pantograph.head_height_m(&s.pantograph) - s.wire_height_m;
        check_step(t, f, gap, 0)
    }

    /// [`check_step`] on each of the `np` pantographs of a step's end state, the leading one first.
    fn check_pantographs(&self, s: &PlantState, t: f64, np: usize) -> Result<(), ModelError> {
        (0..np).try_for_each(|i| {
            let (f, head, wire) = if i == 0 {
                (s.force_n, self.head_height_m(s), s.wire_height_m)
            } else {
                let ts = &s.trailing[i - 1];
                (
                    ts.force_n,
                    self.trailing_head_height_m(s, i - 1),
                    ts.wire_height_m,
                )
            };
            check_step(t, f, head - wire, i)
        })
    }

    /// Absolute head height, m.
    pub fn head_height_m(&self, s: &PlantState) -> f64 {
        self.pantograph.head_height_m(&s.pantograph)
    }

    /// Absolute head height of the trailing pantograph `i` (0: the first behind the leading
    /// one), m.
    pub fn trailing_head_height_m(&self, s: &PlantState, i: usize) -> f64 {
        self.trailing[i]
            .pantograph
            .head_height_m(&s.trailing[i].pantograph)
    }

    /// A step with several pantographs: `control_nm` on the leading one, `trailing_nm[i]` on
    /// the trailing pantograph `i` (absent: 0). The catenary predicts the wire at every
    /// contact point as affine in all the forces; the contacts are solved by sweeps over the
    /// pantographs, each against the wire at its own position with the others' latest forces
    /// (each pantograph's step from its start-of-step state), until no force changes by more
    /// than 1e-12 relative; the catenary then commits every force. On a line with overlap spans
    /// a pantograph over a span meets both its rails (`step_multi_rails`). With one
    /// pantograph this is [`Self::step`].
    pub fn step_multi(
        &self,
        s: &mut PlantState,
        control_nm: f64,
        trailing_nm: &[f64],
    ) -> Result<(), ModelError> {
        if self.trailing.is_empty() {
            return self.step(s, control_nm);
        }
        if self.catenary.rails().is_some() {
            return self.step_multi_rails(s, control_nm, trailing_nm);
        }
        let p = &self.params;
        let np = self.pantographs();
        let next = s.step + 1;
        let t = next as f64 * p.dt_s;
        let x = self.position_at(t);
        let mut sc = s
            .points
            .take()
            .expect("a state of several pantographs (Plant::initial_state)");
        self.positions(x, &mut sc.xs);
        self.integrator.predict_points(
            &self.catenary,
            &mut s.catenary,
            &sc.xs,
            self.speed_at(t),
            p.contact.damping > 0.0,
            &mut sc.wire,
        );
        let torque = |i: usize| {
            if i == 0 {
                control_nm
            } else {
                trailing_nm.get(i - 1).copied().unwrap_or(0.0)
            }
        };
        // Every pantograph's start-of-step state, in the scratch's room for them (no
        // allocation once the first step has filled it).
        sc.start.clear();
        sc.start.push(s.pantograph.clone());
        sc.start
            .extend(s.trailing.iter().map(|t| t.pantograph.clone()));
        // The forces of the last step start the sweeps.
        let mut converged = false;
        for _ in 0..MAX_CONTACT_SWEEPS {
            let mut change: f64 = 0.0;
            for i in 0..np {
                let wire = sc.wire.at(i, &sc.forces);
                let st = if i == 0 {
                    &mut s.pantograph
                } else {
                    &mut s.trailing[i - 1].pantograph
                };
                st.clone_from(&sc.start[i]);
                let f = self
                    .pantograph_i(i)
                    .step(st, p.dt_s, torque(i), &p.contact, &wire)?;
                change = change.max((f - sc.forces[i]).abs() / sc.forces[i].abs().max(1.0));
                sc.forces[i] = f;
            }
            if change <= 1e-12 || !change.is_finite() {
                converged = change.is_finite();
                break;
            }
        }
        self.integrator.commit_points(&mut s.catenary, &sc.forces);
        s.step = next;
        s.time_s = t;
        s.position_m = x;
        s.force_n = sc.forces[0];
        s.wire_height_m = sc.wire.height(0, &sc.forces);
        for i in 1..np {
            let ts = &mut s.trailing[i - 1];
            ts.position_m = sc.xs[i];
            ts.force_n = sc.forces[i];
            ts.wire_height_m = sc.wire.height(i, &sc.forces);
        }
        let checked = self.check_pantographs(s, t, np);
        s.points = Some(sc);
        checked?;
        if !converged {
            return Err(unsettled_sweeps(t, np));
        }
        Ok(())
    }

    /// [`Self::step_multi`] on a line with overlap spans: each pantograph meets its rail at the
    /// rail's model coordinate, or over an overlap span both rails (two contact points, the
    /// ending rail's first). The catenary predicts the wire at every contact point of every
    /// pantograph as affine in all their forces; the sweeps solve each pantograph against the
    /// wire at its own points with the other points' latest forces: on one rail the one-point
    /// contact of [`Self::step_multi`], over an overlap span the exact two-rail solve
    /// ([`ContactLaw::solve_pair`], the penalty law on each rail's own gap) with the head's
    /// step. When a pantograph enters or leaves an overlap span the points are laid out anew
    /// ([`Catenary::enter_points`]: the modal state is kept).
    fn step_multi_rails(
        &self,
        s: &mut PlantState,
        control_nm: f64,
        trailing_nm: &[f64],
    ) -> Result<(), ModelError> {
        let p = &self.params;
        let np = self.pantographs();
        let next = s.step + 1;
        let t = next as f64 * p.dt_s;
        let x = self.position_at(t);
        let rails = self.catenary.rails().expect("a line with overlaps");
        let mut sc = s
            .points
            .take()
            .expect("a state of several pantographs (Plant::initial_state)");
        let PointsScratch {
            wire,
            xs,
            forces,
            start,
            pan_x,
            first,
            pair,
        } = &mut *sc;
        // The contact points and the last step's forces on them (a pantograph entering an
        // overlap span starts with all of its force on the ending rail).
        self.positions(x, pan_x);
        xs.clear();
        forces.clear();
        first.clear();
        for (i, &xi) in pan_x.iter().enumerate() {
            first.push(xs.len());
            let (f_last, split) = if i == 0 {
                (s.force_n, s.overlap_forces_n)
            } else {
                let ts = &s.trailing[i - 1];
                (ts.force_n, ts.overlap_forces_n)
            };
            let (a, b) = rails.at(xi);
            xs.push(rails.model_position(xi, a));
            match b {
                None => forces.push(f_last),
                Some(b) => {
                    xs.push(rails.model_position(xi, b));
                    forces.extend_from_slice(&split.unwrap_or([f_last, 0.0]));
                }
            }
        }
        first.push(xs.len());
        let n = xs.len();
        if n != s.catenary.points() {
            self.catenary.enter_points(&mut s.catenary, xs);
        }
        wire.resize(n);
        self.integrator.predict_points(
            &self.catenary,
            &mut s.catenary,
            xs,
            self.speed_at(t),
            p.contact.damping > 0.0,
            wire,
        );
        let torque = |i: usize| {
            if i == 0 {
                control_nm
            } else {
                trailing_nm.get(i - 1).copied().unwrap_or(0.0)
            }
        };
        start.clear();
        start.push(s.pantograph.clone());
        start.extend(s.trailing.iter().map(|t| t.pantograph.clone()));
        let mut converged = false;
        // The first pantograph whose two-rail solve found no set of rails in contact.
        let mut unsettled = None;
        'sweeps: for _ in 0..MAX_CONTACT_SWEEPS {
            let mut change: f64 = 0.0;
            for i in 0..np {
                let j = first[i];
                let st = if i == 0 {
                    &mut s.pantograph
                } else {
                    &mut s.trailing[i - 1].pantograph
                };
                st.clone_from(&start[i]);
                let pan = self.pantograph_i(i);
                if first[i + 1] - j == 1 {
                    let w = wire.at(j, forces);
                    let f = pan.step(st, p.dt_s, torque(i), &p.contact, &w)?;
                    change = change.max((f - forces[j]).abs() / forces[j].abs().max(1.0));
                    forces[j] = f;
                } else {
                    wire.block_into(j, forces, pair);
                    let (_, split, settled) =
                        step_on_two_rails(pan, st, p.dt_s, torque(i), &p.contact, pair)?;
                    for (k, &f) in split.iter().enumerate() {
                        let old = forces[j + k];
                        change = change.max((f - old).abs() / old.abs().max(1.0));
                        forces[j + k] = f;
                    }
                    if !settled {
                        unsettled = Some((i, pan_x[i]));
                        break 'sweeps;
                    }
                }
            }
            if change <= 1e-12 || !change.is_finite() {
                converged = change.is_finite();
                break;
            }
        }
        self.integrator.commit_points(&mut s.catenary, forces);
        s.step = next;
        s.time_s = t;
        for i in 0..np {
            let (j, k) = (first[i], first[i + 1]);
            let (f, split, w) = if k - j == 1 {
                (forces[j], None, wire.height(j, forces))
            } else {
                // The wire the head meets: the lower of the two rails.
                let w = wire.height(j, forces).min(wire.height(j + 1, forces));
                (
                    forces[j] + forces[j + 1],
                    Some([forces[j], forces[j + 1]]),
                    w,
                )
            };
            if i == 0 {
                s.position_m = pan_x[0];
                s.force_n = f;
                s.wire_height_m = w;
                s.overlap_forces_n = split;
            } else {
                let ts = &mut s.trailing[i - 1];
                ts.position_m = pan_x[i];
                ts.force_n = f;
                ts.wire_height_m = w;
                ts.overlap_forces_n = split;
            }
        }
        s.points = Some(sc);
        if let Some((i, xi)) = unsettled {
            let who = if i == 0 {
                String::new()
            } else {
                format!("pantograph {} (train.pantographs[{i}]): ", i + 1)
            };
            return Err(ModelError::Numerical {
                time_s: t,
                what: format!(
                    "{who}the contact forces on the two rails of the overlap span at {xi:.3} m have no solution of the penalty law (the contact damping separates the head while it still penetrates)"
                ),
                advice: "reduce contact.damping_n_s_per_m or solver.dt_s".to_string(),
            });
        }
        self.check_pantographs(s, t, np)?;
        if !converged {
            return Err(unsettled_sweeps(t, np));
        }
        Ok(())
    }
}

/// The error of a coupled contact solve of `np` pantographs whose forces did not settle.
fn unsettled_sweeps(t: f64, np: usize) -> ModelError {
    ModelError::Numerical {
        time_s: t,
        what: format!(
            "the contact forces of the {np} pantographs did not settle within {MAX_CONTACT_SWEEPS} sweeps of the coupled contact solve"
        ),
        advice: "reduce solver.dt_s, or move the pantographs farther apart".to_string(),
    }
}

/// The checks of a step's end on pantograph `i` (0: the leading one): the head driven away from
/// the wire ([`ModelError::EndStop`]) or the physics out of the model's range. Inlined: the
/// passing case is a few comparisons a step; the message naming the pantograph is built only on
/// an error.
#[inline]
fn check_step(t: f64, f: f64, gap: f64, i: usize) -> Result<(), ModelError> {
    let who = || {
        if i == 0 {
            String::new()
        } else {
            format!("pantograph {} (train.pantographs[{i}]): ", i + 1)
        }
    };
    if f.is_finite() && gap.is_finite() && f <= MAX_FORCE_N && gap < -MAX_GAP_M {
        return Err(ModelError::EndStop {
            time_s: t,
            what: format!(
                "{}the pan-head is {:.3} m below the wire: the pantograph was driven away from \
                 the wire (a real frame would be on its lower stop)",
                who(),
                -gap
            ),
            advice: "lower the controller gains (control.gain_scale) or the delays, or bound \
                     the torque (control.torque_limit_nm)"
                .to_string(),
        });
    }
    if !f.is_finite() || !gap.is_finite() || f > MAX_FORCE_N || gap.abs() > MAX_GAP_M {
        let mut e = left_range(t, f, gap);
        if let ModelError::Numerical { what, .. } = &mut e {
            *what = format!("{}{what}", who());
        }
        return Err(e);
    }
    Ok(())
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
            match (f.is_finite(), gap.is_finite()) {
                (false, false) => format!(
                    "the contact force ({f:e} N) and the head-to-wire gap ({gap:e} m) are no \
                     longer finite numbers"
                ),
                (false, true) => format!(
                    "the contact force is no longer a finite number ({f:e} N; the head-to-wire \
                     gap {gap:e} m)"
                ),
                _ => format!(
                    "the head-to-wire gap is no longer a finite number ({gap:e} m; the contact \
                     force {f:e} N)"
                ),
            },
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

/// One pantograph's step against two rails (an overlap span): the step with the penalty law
/// solved on both rails' affine responses at every evaluation (`ContactLaw::solve_pair`).
/// Returns the step's force (NaN when the last evaluation found no solution), the two rails'
/// forces of the last evaluation that had one, and whether the last evaluation had one.
fn step_on_two_rails(
    pantograph: &Pantograph,
    state: &mut PantographState,
    dt_s: f64,
    control_nm: f64,
    law: &ContactLaw,
    wire: &PointsAffine,
) -> Result<(f64, [f64; 2], bool), ModelError> {
    let mut split = [0.0; 2];
    let mut settled = true;
    let f = pantograph.step_with(state, dt_s, control_nm, |head| {
        match law.solve_pair(head, wire) {
            Some(fs) => {
                split = fs;
                settled = true;
                fs[0] + fs[1]
            }
            None => {
                settled = false;
                f64::NAN
            }
        }
    })?;
    Ok((f, split, settled))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The error of a step that left the finite numbers names the quantity that did, not a
    /// finite one beside it.
    #[test]
    fn a_non_finite_step_names_what_is_not_finite() {
        let what = |f: f64, gap: f64| match left_range(1.0, f, gap) {
            ModelError::Numerical { what, .. } => what,
            e => panic!("{e}"),
        };
        let w = what(0.0, f64::NAN);
        assert!(
            w.starts_with("the head-to-wire gap is no longer a finite number (NaN m"),
            "{w}"
        );
        let w = what(f64::INFINITY, 1e-3);
        assert!(
            w.starts_with("the contact force is no longer a finite number (inf N"),
            "{w}"
        );
        let w = what(f64::NAN, f64::NAN);
        assert!(w.contains("are no longer finite numbers"), "{w}");
    }
}
