//! The paper's multibody pantograph (paper §2.1, Eq. 1): a planar single-arm frame in relative
//! coordinates with a closed four-bar loop, a pan-head on a spring, and an air-spring torque.
//!
//! # Bodies and coordinates
//! The main hinge `O` of the lower arm is the origin of the frame; it sits at the absolute height
//! `y_base = −working_height_m`, so that at the working height the contact surface of the pan-head
//! is at `y = 0` (the nominal wire height at the supports).
//! * lower arm `O → E` (length `L1`), absolute angle `θ` from the horizontal (the independent
//!   coordinate; `θ` up raises the head);
//! * upper arm `E → H` (length `L2`, apex `H`), angle `φ` relative to the lower arm, so its absolute
//!   angle is `α = θ + φ`; rigidly attached to it, a short lever `E → C` (length `c`) pointing in the
//!   direction `α + π − β` (`β` = [`MultibodyDesign::lever_bend_deg`]);
//! * push rod (lower guide rod) `B → C` (length `L3`), hinged to the base at `B`, absolute angle `ψ`;
//! * pan-head: a point mass `m_p` at height `y_p` on a spring-damper `(k_h, c_h)` standing on the
//!   apex, with natural length [`MultibodyDesign::head_offset_m`].
//!
//! The four-bar `O–E–C–B` closes the loop: `Φ(q) = L1 u(θ) − c u(α − β) − L3 u(ψ) − B = 0`
//! (two equations), `u(a) = (cos a, sin a)`. The upper guide rod that keeps a real head level is
//! left out: the head is a point mass that moves vertically on its spring, so its pitch is not
//! modelled; the rod's mass belongs in the upper arm's.
//!
//! # Equations (paper Eq. 1) and how they are solved
//! The relative-coordinate equations `[A; m_p][q̈; ÿ_p] = [B + Φ_qᵀλ; b_p]` with
//! `q = (θ, φ, ψ)` are projected onto the constraint's null space `R(θ) = ∂q/∂θ` (coordinate
//! partitioning: `θ` independent, `φ, ψ` dependent). `Rᵀ Φ_qᵀ = 0` removes the multipliers and
//! leaves `M(θ) θ̈ + ½ M′(θ) θ̇² = Q`, `M = Rᵀ A R`. The dependent coordinates are not integrated:
//! every Newton iterate evaluates the loop at its `θ` in closed form (the circle intersection),
//! their rates follow from `Φ_q q̇ = 0`, and the state stores only `θ` and its rates (the
//! dependent angles are computed when asked for), so there is no drift beyond round-off
//! (`|Φ| ~ 1e-16 m`).
//!
//! The integrator is the trapezoidal rule (Newmark β = 1/4, γ = 1/2; second order, A-stable, no
//! numerical damping) on `θ` and `y_p`. Each step solves for the end-of-step `θ` by Newton; inside
//! each iteration the head equation is linear in the contact force, so the head's end-of-step
//! height and rate are an exact [`Affine`] in `F` and [`ContactLaw::solve`] gives the consistent
//! force. Gravity acts on every body.
use super::{Linearisation, PantographModel, MAX_DOF};
use crate::contact::{Affine, ContactLaw};
use crate::{check_non_negative, check_positive, ModelError, GRAVITY};

/// Number of points returned by [`MultibodyPantograph::frame_points`].
pub const FRAME_POINTS: usize = 6;

const P: &str = "pantograph.multibody.";
/// Newton tolerance on the end-of-step angular acceleration, relative to
/// `1 + |θ̈| + (|τ0| + |u|)/M` (rad/s²).
const NEWTON_TOL_ACC: f64 = 1e-11;
const NEWTON_MAX_ITER: usize = 12;
/// Minimum sine of the transmission angle between lever and push rod accepted in the range.
const MIN_TRANSMISSION_SIN: f64 = 0.2;

/// The multibody pantograph as designed: geometry, masses, head, hinge damper, working height
/// and the lower arm's stops; `Default` is the documented DSA250-class design of
/// `docs/multibody.md`. This is the scenario's `[pantograph.multibody]` section itself (with the
/// `serde` feature, its field names are the scenario's keys). The three angles are in degrees, as
/// a design states them and as the scenario's keys name them; [`MultibodyPantograph::try_new`]
/// converts them to radians once.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields, default)
)]
pub struct MultibodyDesign {
    /// Lower-arm length L1, main hinge to elbow, m.
    pub lower_arm_length_m: f64,
    /// Upper-arm length L2, elbow to apex, m.
    pub upper_arm_length_m: f64,
    /// Length c of the upper arm's lever, elbow to push-rod joint, m.
    pub lever_length_m: f64,
    /// Bend β of the lever from the upper arm's backward direction, degrees (the lever points
    /// from the elbow along the upper arm's backward direction rotated by −β).
    pub lever_bend_deg: f64,
    /// Push-rod length L3, base hinge to lever joint, m.
    pub push_rod_length_m: f64,
    /// Horizontal position of the push rod's base hinge relative to the main hinge, m.
    pub push_rod_base_x_m: f64,
    /// Vertical position of the push rod's base hinge relative to the main hinge, m.
    pub push_rod_base_y_m: f64,
    /// Lower-arm mass, kg.
    pub lower_arm_mass_kg: f64,
    /// Distance of the lower arm's centre of mass from the main hinge, m.
    pub lower_arm_com_m: f64,
    /// Lower-arm moment of inertia about its centre of mass, kg m².
    pub lower_arm_inertia_kg_m2: f64,
    /// Upper-arm mass (lever and upper guide rod included), kg.
    pub upper_arm_mass_kg: f64,
    /// Distance of the upper arm's centre of mass from the elbow, m.
    pub upper_arm_com_m: f64,
    /// Upper-arm moment of inertia about its centre of mass, kg m².
    pub upper_arm_inertia_kg_m2: f64,
    /// Push-rod mass, kg.
    pub push_rod_mass_kg: f64,
    /// Distance of the push rod's centre of mass from its base hinge, m.
    pub push_rod_com_m: f64,
    /// Push-rod moment of inertia about its centre of mass, kg m².
    pub push_rod_inertia_kg_m2: f64,
    /// Pan-head mass m_p, kg (DSA250 m1 = 7.51 kg).
    pub head_mass_kg: f64,
    /// Pan-head suspension stiffness k_h, N/m (DSA250 k1 = 8380 N/m).
    pub head_stiffness_n_per_m: f64,
    /// Pan-head suspension damping c_h, N s/m (DSA250 c1 = 0).
    pub head_damping_n_s_per_m: f64,
    /// Unloaded height of the contact surface above the apex (head suspension length), m.
    pub head_offset_m: f64,
    /// Main-hinge damper as the equivalent vertical damping at the head, N s/m; the hinge gets
    /// `c_θ = c (∂y_head/∂θ)²` N m s/rad at the working height (DSA250 c3 = 70).
    pub hinge_damping_at_head_n_s_per_m: f64,
    /// Height of the loaded contact surface above the main hinge in static contact, m (with
    /// [`MultibodyParams::static_force_n`] and no head force). Sets the base height: the base
    /// is at `y = −working_height_m`.
    pub working_height_m: f64,
    /// Lower stop of the lower-arm angle, degrees from the horizontal.
    pub min_lower_arm_angle_deg: f64,
    /// Upper stop of the lower-arm angle, degrees from the horizontal.
    pub max_lower_arm_angle_deg: f64,
}

impl Default for MultibodyDesign {
    fn default() -> Self {
        MultibodyDesign {
            lower_arm_length_m: 1.7,
            upper_arm_length_m: 2.0,
            lever_length_m: 0.15,
            lever_bend_deg: 50.0,
            push_rod_length_m: 1.62,
            push_rod_base_x_m: 0.1,
            push_rod_base_y_m: -0.173,
            lower_arm_mass_kg: 18.1,
            lower_arm_com_m: 0.75,
            lower_arm_inertia_kg_m2: 4.35,
            upper_arm_mass_kg: 9.05,
            upper_arm_com_m: 0.9,
            upper_arm_inertia_kg_m2: 3.0,
            push_rod_mass_kg: 3.0,
            push_rod_com_m: 0.81,
            push_rod_inertia_kg_m2: 0.66,
            head_mass_kg: 7.51,
            head_stiffness_n_per_m: 8380.0,
            head_damping_n_s_per_m: 0.0,
            head_offset_m: 0.1,
            hinge_damping_at_head_n_s_per_m: 70.0,
            working_height_m: 1.8,
            min_lower_arm_angle_deg: 0.0,
            max_lower_arm_angle_deg: 34.0,
        }
    }
}

/// The multibody pantograph's parameters: its design and the loads the program sets from the
/// run (the air spring's static force, the aerodynamic force on the head, gravity).
#[derive(Debug, Clone, PartialEq)]
pub struct MultibodyParams {
    /// The frame, the head and the stops.
    pub design: MultibodyDesign,
    /// Static contact force produced by the constant air-spring torque at the working height, N.
    pub static_force_n: f64,
    /// Aerodynamic uplift on the head (`0.00097 v²` in the paper), N; set by the caller.
    pub head_force_n: f64,
    /// Gravitational acceleration, m/s² (default [`GRAVITY`]; 0 for verification).
    pub gravity_m_s2: f64,
}

impl Default for MultibodyParams {
    fn default() -> Self {
        MultibodyParams {
            design: MultibodyDesign::default(),
            static_force_n: 70.0,
            head_force_n: 0.0,
            gravity_m_s2: GRAVITY,
        }
    }
}

/// Mutable state of one multibody pantograph run. All fields are fixed-size.
///
/// The independent coordinate is the lower-arm angle `θ`; the dependent coordinates (`φ`, `ψ`
/// and their rates) follow from `θ` and `θ̇` in closed form and are not stored: read them with
/// [`MultibodyPantograph::dependent_coordinates`]. Build states with
/// [`MultibodyPantograph::equilibrium`] or [`MultibodyPantograph::state_at`].
#[derive(Debug, Clone, PartialEq)]
pub struct MultibodyState {
    /// Simulation time, s.
    pub time_s: f64,
    /// Lower-arm angle `θ` from the horizontal, rad.
    pub theta_rad: f64,
    /// Lower-arm angular velocity, rad/s.
    pub theta_dot_rad_s: f64,
    /// Lower-arm angular acceleration at this instant (with `control_torque_nm`), rad/s².
    pub theta_ddot_rad_s2: f64,
    /// Absolute height of the pan-head contact surface `y_p`, m.
    pub head_height_m: f64,
    /// Pan-head vertical velocity, m/s.
    pub head_velocity_m_s: f64,
    /// Pan-head vertical acceleration at this instant, m/s².
    pub head_accel_m_s2: f64,
    /// Contact force at this instant, N (≥ 0).
    pub contact_force_n: f64,
    /// Control torque the accelerations were computed with, N m.
    pub control_torque_nm: f64,
    /// Generalised inertia `M(θ)` of the frame about the main hinge, kg m².
    pub frame_inertia_kg_m2: f64,
}

/// Kinematics of the frame at one lower-arm angle, relative to the main hinge.
#[derive(Debug, Clone, Copy)]
struct Kin {
    e: [f64; 2],
    c: [f64; 2],
    h: [f64; 2],
    /// u(α) (upper arm) and u(ψ) (push rod).
    ua: [f64; 2],
    up: [f64; 2],
    /// dα/dθ, dψ/dθ.
    a1: f64,
    p1: f64,
    /// sin of the transmission angle between lever and push rod.
    trans: f64,
    /// ∂y_H/∂θ and ∂²y_H/∂θ², m/rad, m/rad².
    lam: f64,
    lam2: f64,
    /// M, M′ (kg m², kg m²/rad), G′ and G″ (N m, N m/rad) of gravity.
    m: f64,
    dm: f64,
    dg: f64,
    ddg: f64,
    /// Frame potential energy of gravity relative to the main hinge, J.
    vg: f64,
}

#[inline]
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// Geometry and inertia constants precomputed from the parameters.
#[derive(Debug, Clone, PartialEq)]
struct Frame {
    l1: f64,
    l2: f64,
    c: f64,
    l3: f64,
    inv_c: f64,
    inv_l3: f64,
    b: [f64; 2],
    /// The lever's bend β, rad.
    bend: f64,
    cos_b: f64,
    sin_b: f64,
    m1: f64,
    r1: f64,
    j1: f64,
    m2: f64,
    r2: f64,
    i2: f64,
    m3: f64,
    r3: f64,
    j3: f64,
    g: f64,
}

impl Frame {
    fn new(p: &MultibodyParams) -> Self {
        let bend = p.design.lever_bend_deg.to_radians();
        Frame {
            l1: p.design.lower_arm_length_m,
            l2: p.design.upper_arm_length_m,
            c: p.design.lever_length_m,
            l3: p.design.push_rod_length_m,
            inv_c: 1.0 / p.design.lever_length_m,
            inv_l3: 1.0 / p.design.push_rod_length_m,
            b: [p.design.push_rod_base_x_m, p.design.push_rod_base_y_m],
            bend,
            cos_b: bend.cos(),
            sin_b: bend.sin(),
            m1: p.design.lower_arm_mass_kg,
            r1: p.design.lower_arm_com_m,
            j1: p.design.lower_arm_inertia_kg_m2
                + p.design.lower_arm_mass_kg * p.design.lower_arm_com_m.powi(2),
            m2: p.design.upper_arm_mass_kg,
            r2: p.design.upper_arm_com_m,
            i2: p.design.upper_arm_inertia_kg_m2,
            m3: p.design.push_rod_mass_kg,
            r3: p.design.push_rod_com_m,
            j3: p.design.push_rod_inertia_kg_m2
                + p.design.push_rod_mass_kg * p.design.push_rod_com_m.powi(2),
            g: p.gravity_m_s2,
        }
    }

    /// Closed-form kinematics at `θ` (assembly mode: `C` to the right of the line `B → E`);
    /// `None` if the loop cannot close. No trigonometry beyond `sin θ, cos θ`.
    #[inline(always)]
    fn kin(&self, theta: f64) -> Option<Kin> {
        let (st, ct) = theta.sin_cos();
        let ut = [ct, st];
        let nt = [-st, ct];
        let e = [self.l1 * ct, self.l1 * st];
        let dx = e[0] - self.b[0];
        let dy = e[1] - self.b[1];
        let d2 = dx * dx + dy * dy;
        let inv_d = 1.0 / d2.sqrt();
        let a = 0.5 * (self.l3 * self.l3 - self.c * self.c + d2) * inv_d;
        let h2 = self.l3 * self.l3 - a * a;
        if !(h2 > 0.0) || !inv_d.is_finite() {
            return None;
        }
        let h = h2.sqrt();
        let (ex, ey) = (dx * inv_d, dy * inv_d);
        let c = [self.b[0] + a * ex + h * ey, self.b[1] + a * ey - h * ex];
        let uc = [(e[0] - c[0]) * self.inv_c, (e[1] - c[1]) * self.inv_c];
        let ua = [
            uc[0] * self.cos_b - uc[1] * self.sin_b,
            uc[0] * self.sin_b + uc[1] * self.cos_b,
        ];
        let up = [
            (c[0] - self.b[0]) * self.inv_l3,
            (c[1] - self.b[1]) * self.inv_l3,
        ];
        let nc = [-uc[1], uc[0]];
        let np = [-up[1], up[0]];
        let na = [-ua[1], ua[0]];
        // c n_c A + L3 n_p P = r (velocity level), then the same matrix for the second derivatives.
        let inv_det = 1.0 / cross(nc, np);
        let solve = |r: [f64; 2]| -> (f64, f64) {
            (
                cross(r, np) * inv_det * self.inv_c,
                cross(nc, r) * inv_det * self.inv_l3,
            )
        };
        let (a1, p1) = solve([self.l1 * nt[0], self.l1 * nt[1]]);
        let r2 = [
            -self.l1 * ut[0] + self.c * uc[0] * a1 * a1 + self.l3 * up[0] * p1 * p1,
            -self.l1 * ut[1] + self.c * uc[1] * a1 * a1 + self.l3 * up[1] * p1 * p1,
        ];
        let (a2, p2) = solve(r2);
        let hpt = [e[0] + self.l2 * ua[0], e[1] + self.l2 * ua[1]];
        let lam = self.l1 * ct + self.l2 * ua[0] * a1;
        let lam2 = -self.l1 * st + self.l2 * (ua[0] * a2 - ua[1] * a1 * a1);
        // Upper-arm centre of mass velocity and its derivative per unit θ̇.
        let dg2 = [
            self.l1 * nt[0] + self.r2 * na[0] * a1,
            self.l1 * nt[1] + self.r2 * na[1] * a1,
        ];
        let ddg2 = [
            -self.l1 * ut[0] + self.r2 * (na[0] * a2 - ua[0] * a1 * a1),
            -self.l1 * ut[1] + self.r2 * (na[1] * a2 - ua[1] * a1 * a1),
        ];
        let m = self.j1
            + self.m2 * (dg2[0] * dg2[0] + dg2[1] * dg2[1])
            + self.i2 * a1 * a1
            + self.j3 * p1 * p1;
        let dm = 2.0 * self.m2 * (dg2[0] * ddg2[0] + dg2[1] * ddg2[1])
            + 2.0 * self.i2 * a1 * a2
            + 2.0 * self.j3 * p1 * p2;
        let dg =
            self.g * (self.m1 * self.r1 * ct + self.m2 * dg2[1] + self.m3 * self.r3 * up[0] * p1);
        let ddg = self.g
            * (-self.m1 * self.r1 * st
                + self.m2 * ddg2[1]
                + self.m3 * self.r3 * (-up[1] * p1 * p1 + up[0] * p2));
        let vg = self.g
            * (self.m1 * self.r1 * st
                + self.m2 * (e[1] + self.r2 * ua[1])
                + self.m3 * (self.b[1] + self.r3 * up[1]));
        Some(Kin {
            e,
            c,
            h: hpt,
            ua,
            up,
            a1,
            p1,
            trans: cross(uc, up).abs(),
            lam,
            lam2,
            m,
            dm,
            dg,
            ddg,
            vg,
        })
    }
}

/// Linearised undamped model about the working configuration in the coordinates
/// `(θ, y_p)`: `mass · ẍ + stiffness · x = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linearised {
    /// Mass matrix `diag(M(θ_w), m_p)`; units kg m² (θ row), kg (head row).
    pub mass: [[f64; 2]; 2],
    /// Stiffness matrix; units N m/rad, N/rad, N/m.
    pub stiffness: [[f64; 2]; 2],
}

impl Linearised {
    /// Squared angular frequencies `ω²` (rad²/s², ascending) and mode shapes `(δθ rad, δy_p m)`
    /// normalised to unit `δθ` (or unit `δy_p` when `δθ` vanishes).
    pub fn modes(&self) -> [(f64, [f64; 2]); 2] {
        let (m1, m2) = (self.mass[0][0], self.mass[1][1]);
        let k = self.stiffness;
        // det(K − w M) = 0: m1 m2 w² − (k11 m2 + k22 m1) w + (k11 k22 − k12 k21) = 0.
        let a = m1 * m2;
        let b = -(k[0][0] * m2 + k[1][1] * m1);
        let c = k[0][0] * k[1][1] - k[0][1] * k[1][0];
        let disc = (b * b - 4.0 * a * c).max(0.0).sqrt();
        let q = -0.5 * (b - disc); // b < 0: q > 0, no cancellation
        let w_hi = q / a;
        let w_lo = if q != 0.0 { c / q } else { 0.0 };
        let shape = |w: f64| -> [f64; 2] {
            // (k21) δθ + (k22 − w m2) δy = 0.
            let d = k[1][1] - w * m2;
            if d.abs() > 1e-12 * k[1][1].abs().max(1.0) {
                [1.0, -k[1][0] / d]
            } else {
                [0.0, 1.0]
            }
        };
        [(w_lo, shape(w_lo)), (w_hi, shape(w_hi))]
    }

    /// Natural frequencies in Hz, ascending; a negative entry `−f` marks a statically unstable
    /// mode (`ω² < 0`) whose growth rate is `2π f` 1/s.
    pub fn frequencies_hz(&self) -> [f64; 2] {
        let m = self.modes();
        let f = |w: f64| w.signum() * w.abs().sqrt() / (2.0 * std::f64::consts::PI);
        [f(m[0].0), f(m[1].0)]
    }
}

/// The validated multibody pantograph model (immutable; one per scenario).
#[derive(Debug, Clone, PartialEq)]
pub struct MultibodyPantograph {
    p: MultibodyParams,
    f: Frame,
    /// Absolute height of the main hinge, m.
    y_base: f64,
    /// Working-height lower-arm angle, rad.
    theta_w: f64,
    /// Air-spring torque, N m.
    tau0: f64,
    /// Hinge damping, N m s/rad.
    c_theta: f64,
    lam_w: f64,
    m_w: f64,
    /// The lower arm's stops, rad.
    range_rad: (f64, f64),
}

impl MultibodyPantograph {
    /// Validates `p`, solves the working configuration and sizes the air-spring torque by virtual
    /// work: `τ0 = G′(θ_w) + (m_p g + F_static) ∂y_H/∂θ`.
    pub fn try_new(p: MultibodyParams) -> Result<Self, ModelError> {
        let d = &p.design;
        let pos = [
            ("lower_arm_length_m", d.lower_arm_length_m),
            ("upper_arm_length_m", d.upper_arm_length_m),
            ("lever_length_m", d.lever_length_m),
            ("push_rod_length_m", d.push_rod_length_m),
            ("lower_arm_mass_kg", d.lower_arm_mass_kg),
            ("upper_arm_mass_kg", d.upper_arm_mass_kg),
            ("push_rod_mass_kg", d.push_rod_mass_kg),
            ("head_mass_kg", d.head_mass_kg),
            ("head_stiffness_n_per_m", d.head_stiffness_n_per_m),
            ("working_height_m", d.working_height_m),
        ];
        for (n, v) in pos {
            check_positive(&format!("{P}{n}"), v)?;
        }
        let nonneg = [
            ("lower_arm_com_m", d.lower_arm_com_m),
            ("lower_arm_inertia_kg_m2", d.lower_arm_inertia_kg_m2),
            ("upper_arm_com_m", d.upper_arm_com_m),
            ("upper_arm_inertia_kg_m2", d.upper_arm_inertia_kg_m2),
            ("push_rod_com_m", d.push_rod_com_m),
            ("push_rod_inertia_kg_m2", d.push_rod_inertia_kg_m2),
            ("head_damping_n_s_per_m", d.head_damping_n_s_per_m),
            ("head_offset_m", d.head_offset_m),
            (
                "hinge_damping_at_head_n_s_per_m",
                d.hinge_damping_at_head_n_s_per_m,
            ),
            ("static_force_n", p.static_force_n),
            ("gravity_m_s2", p.gravity_m_s2),
        ];
        for (n, v) in nonneg {
            check_non_negative(&format!("{P}{n}"), v)?;
        }
        let finite = [
            ("lever_bend_deg", d.lever_bend_deg),
            ("push_rod_base_x_m", d.push_rod_base_x_m),
            ("push_rod_base_y_m", d.push_rod_base_y_m),
            ("head_force_n", p.head_force_n),
            ("min_lower_arm_angle_deg", d.min_lower_arm_angle_deg),
            ("max_lower_arm_angle_deg", d.max_lower_arm_angle_deg),
        ];
        for (n, v) in finite {
            if !v.is_finite() {
                return Err(ModelError::out_of_range(
                    &format!("{P}{n}"),
                    v,
                    "must be finite",
                ));
            }
        }
        let half_pi = std::f64::consts::FRAC_PI_2;
        let (lo, hi) = (
            d.min_lower_arm_angle_deg.to_radians(),
            d.max_lower_arm_angle_deg.to_radians(),
        );
        if !(lo > -half_pi) {
            return Err(ModelError::out_of_range(
                &format!("{P}min_lower_arm_angle_deg"),
                d.min_lower_arm_angle_deg,
                "must be in (-90, max_lower_arm_angle_deg) degrees",
            ));
        }
        if !(hi > lo && hi < half_pi) {
            return Err(ModelError::out_of_range(
                &format!("{P}max_lower_arm_angle_deg"),
                d.max_lower_arm_angle_deg,
                &format!(
                    "must be in ({}, 90) degrees (above min_lower_arm_angle_deg)",
                    d.min_lower_arm_angle_deg
                ),
            ));
        }
        for (n, len, limit) in [
            ("lower_arm_com_m", d.lower_arm_com_m, d.lower_arm_length_m),
            ("upper_arm_com_m", d.upper_arm_com_m, d.upper_arm_length_m),
            ("push_rod_com_m", d.push_rod_com_m, d.push_rod_length_m),
        ] {
            if len > limit {
                return Err(ModelError::out_of_range(
                    &format!("{P}{n}"),
                    len,
                    &format!("must be in [0, {limit}] m (on the body)"),
                ));
            }
        }
        let f = Frame::new(&p);
        // The loop must close, transmit force and lift the head over the whole range.
        const N: usize = 200;
        for i in 0..=N {
            let th = lo + (hi - lo) * i as f64 / N as f64;
            let ok = f
                .kin(th)
                .is_some_and(|k| k.trans >= MIN_TRANSMISSION_SIN && k.lam > 0.0);
            if !ok {
                return Err(ModelError::out_of_range(
                    &format!("{P}max_lower_arm_angle_deg"),
                    d.max_lower_arm_angle_deg,
                    &format!(
                        "must bound a range in which the four-bar closes with a transmission \
                         angle of at least {:.1}° and the head rises with the lower arm; fails at \
                         {:.2}° (check lever_length_m, lever_bend_deg, push_rod_length_m, \
                         push_rod_base_x_m, push_rod_base_y_m and the arm lengths)",
                        MIN_TRANSMISSION_SIN.asin().to_degrees(),
                        th.to_degrees()
                    ),
                ));
            }
        }
        // Working angle: loaded contact-surface height above the main hinge = working height.
        let load = d.head_mass_kg * p.gravity_m_s2 + p.static_force_n;
        let defl = load / d.head_stiffness_n_per_m;
        let surf = |th: f64| {
            f.kin(th)
                .map(|k| k.h[1] + d.head_offset_m - defl)
                .unwrap_or(f64::NAN)
        };
        let (lo_m, hi_m) = (surf(lo), surf(hi));
        if !(d.working_height_m > lo_m && d.working_height_m < hi_m) {
            return Err(ModelError::out_of_range(
                &format!("{P}working_height_m"),
                d.working_height_m,
                &format!(
                    "must be in ({lo_m:.4}, {hi_m:.4}) m, the reach of the frame over its angle range \
                     (min_lower_arm_angle_deg to max_lower_arm_angle_deg)"
                ),
            ));
        }
        let theta_w = bisect(lo, hi, |th| surf(th) - d.working_height_m);
        let kw = f.kin(theta_w).expect("inside the validated range");
        let tau0 = kw.dg + load * kw.lam;
        let c_theta = d.hinge_damping_at_head_n_s_per_m * kw.lam * kw.lam;
        Ok(MultibodyPantograph {
            y_base: -d.working_height_m,
            theta_w,
            tau0,
            c_theta,
            lam_w: kw.lam,
            m_w: kw.m,
            range_rad: (lo, hi),
            f,
            p,
        })
    }

    /// The validated parameters.
    pub fn params(&self) -> &MultibodyParams {
        &self.p
    }

    /// The lower arm's stops (`min_lower_arm_angle_deg`, `max_lower_arm_angle_deg`), rad.
    pub fn angle_range_rad(&self) -> (f64, f64) {
        self.range_rad
    }

    /// Lower-arm angle at the working height, rad.
    pub fn working_angle_rad(&self) -> f64 {
        self.theta_w
    }

    /// The constant air-spring torque on the main hinge, N m.
    pub fn static_torque_nm(&self) -> f64 {
        self.tau0
    }

    /// Hinge damping `c_θ` on the main hinge, N m s/rad.
    pub fn hinge_damping_nms_per_rad(&self) -> f64 {
        self.c_theta
    }

    /// Absolute height of the main hinge, m.
    pub fn base_height_m(&self) -> f64 {
        self.y_base
    }

    /// `∂y_head/∂θ` at the working height, m/rad: the lever that turns a hinge torque into a head
    /// force (`F = τ / lever`).
    pub fn lever_m_per_rad(&self) -> f64 {
        self.lam_w
    }

    /// Linearised equivalent frame mass seen at the head at the working height,
    /// `M(θ_w) / (∂y_H/∂θ)²`, kg.
    pub fn equivalent_frame_mass_kg(&self) -> f64 {
        self.m_w / (self.lam_w * self.lam_w)
    }

    /// Linearised undamped model about the working configuration, loaded as in static contact
    /// (head-suspension load `m_p g + static_force_n`), with the contact replaced by a spring of
    /// `contact_stiffness_n_per_m` to a fixed wire (0: the contact force held constant).
    pub fn linearised(&self, contact_stiffness_n_per_m: f64) -> Linearised {
        let k = self.f.kin(self.theta_w).expect("validated working angle");
        let load = self.p.design.head_mass_kg * self.p.gravity_m_s2 + self.p.static_force_n;
        let kh = self.p.design.head_stiffness_n_per_m;
        Linearised {
            mass: [[k.m, 0.0], [0.0, self.p.design.head_mass_kg]],
            stiffness: [
                [k.ddg + load * k.lam2 + kh * k.lam * k.lam, -kh * k.lam],
                [-kh * k.lam, kh + contact_stiffness_n_per_m],
            ],
        }
    }

    /// Natural frequencies (Hz) of [`Self::linearised`] with the contact force held constant:
    /// `[frame mode, head mode]`; see [`Linearised::frequencies_hz`] for the sign convention.
    pub fn linearised_frequencies_hz(&self) -> [f64; 2] {
        self.linearised(0.0).frequencies_hz()
    }

    #[inline(always)]
    fn kin_or_err(&self, theta: f64, time_s: f64) -> Result<Kin, ModelError> {
        let (lo, hi) = self.range_rad;
        if !(theta >= lo && theta <= hi) {
            let stop = if theta < lo {
                "folded down onto its lower stop"
            } else {
                "raised onto its upper stop"
            };
            return Err(ModelError::EndStop {
                time_s,
                what: format!(
                    "the lower-arm angle {theta:.6} rad left the mechanism's range [{:.6}, {:.6}] rad (the frame is {stop})",
                    lo, hi
                ),
                advice: "the control torque or the wire drove it there: lower the controller gains \
                         (control.gain_scale) or the delays, bound the torque \
                         (control.torque_limit_nm), or check that the wire stays within the \
                         pantograph's reach"
                    .into(),
            });
        }
        self.f.kin(theta).ok_or_else(|| ModelError::Numerical {
            time_s,
            what: format!("the four-bar loop cannot close at θ = {theta:.6} rad"),
            advice: "check the frame geometry (pantograph.multibody.*)".into(),
        })
    }

    /// Frame generalised force without the inertia terms, N m.
    #[inline]
    fn frame_force(&self, k: &Kin, omega: f64, y: f64, v: f64, u: f64) -> f64 {
        let s = y - (self.y_base + k.h[1] + self.p.design.head_offset_m);
        let spring = self.p.design.head_stiffness_n_per_m * s
            + self.p.design.head_damping_n_s_per_m * (v - k.lam * omega);
        self.tau0 + u - k.dg - self.c_theta * omega + k.lam * spring - 0.5 * k.dm * omega * omega
    }

    /// Head acceleration, m/s².
    #[inline]
    fn head_accel(&self, k: &Kin, omega: f64, y: f64, v: f64, force: f64) -> f64 {
        let s = y - (self.y_base + k.h[1] + self.p.design.head_offset_m);
        let spring = self.p.design.head_stiffness_n_per_m * s
            + self.p.design.head_damping_n_s_per_m * (v - k.lam * omega);
        (-spring - self.p.design.head_mass_kg * self.p.gravity_m_s2 + self.p.head_force_n - force)
            / self.p.design.head_mass_kg
    }

    /// A state at lower-arm angle `theta_rad` (rate `theta_dot_rad_s`) with the head at
    /// `head_height_m` (velocity `head_velocity_m_s`) carrying `contact_force_n`; the dependent
    /// coordinates are assembled and the accelerations computed with zero control torque.
    pub fn state_at(
        &self,
        theta_rad: f64,
        theta_dot_rad_s: f64,
        head_height_m: f64,
        head_velocity_m_s: f64,
        contact_force_n: f64,
    ) -> Result<MultibodyState, ModelError> {
        let k = self.kin_or_err(theta_rad, 0.0)?;
        let mut s = MultibodyState {
            time_s: 0.0,
            theta_rad,
            theta_dot_rad_s,
            theta_ddot_rad_s2: 0.0,
            head_height_m,
            head_velocity_m_s,
            head_accel_m_s2: 0.0,
            contact_force_n,
            control_torque_nm: 0.0,
            frame_inertia_kg_m2: k.m,
        };
        s.theta_ddot_rad_s2 =
            self.frame_force(&k, theta_dot_rad_s, head_height_m, head_velocity_m_s, 0.0) / k.m;
        s.head_accel_m_s2 = self.head_accel(
            &k,
            theta_dot_rad_s,
            head_height_m,
            head_velocity_m_s,
            contact_force_n,
        );
        if !Self::finite(&s) {
            return Err(ModelError::out_of_range(
                "multibody state",
                "non-finite",
                "finite values",
            ));
        }
        Ok(s)
    }

    /// The dependent coordinates of the state, from the closed-form loop closure at its
    /// lower-arm angle: `[φ, φ̇, ψ, ψ̇]` (upper-arm angle relative to the lower arm, push-rod
    /// absolute angle, rad, and their rates, rad/s). NaN if the loop cannot close at that angle
    /// (a state outside the mechanism's range).
    pub fn dependent_coordinates(&self, s: &MultibodyState) -> [f64; 4] {
        let Some(k) = self.f.kin(s.theta_rad) else {
            return [f64::NAN; 4];
        };
        let alpha = k.ua[1].atan2(k.ua[0]);
        [
            alpha - s.theta_rad,
            (k.a1 - 1.0) * s.theta_dot_rad_s,
            k.up[1].atan2(k.up[0]),
            k.p1 * s.theta_dot_rad_s,
        ]
    }

    #[inline]
    fn finite(s: &MultibodyState) -> bool {
        (s.theta_rad + s.theta_dot_rad_s + s.theta_ddot_rad_s2).is_finite()
            && (s.head_height_m + s.head_velocity_m_s + s.head_accel_m_s2 + s.contact_force_n)
                .is_finite()
    }

    fn numerical(&self, s: &MultibodyState, what: &str) -> ModelError {
        ModelError::Numerical {
            time_s: s.time_s,
            what: format!("multibody pantograph: {what}"),
            advice: "reduce solver.dt_s, or check the contact stiffness and the control torque"
                .into(),
        }
    }

    /// Norm of the loop-closure residual `|Φ(θ, φ, ψ)|` of the state's coordinates, m.
    pub fn constraint_residual_m(&self, s: &MultibodyState) -> f64 {
        let f = &self.f;
        let [phi, _, psi, _] = self.dependent_coordinates(s);
        let al = s.theta_rad + phi - self.f.bend;
        let (st, ct) = s.theta_rad.sin_cos();
        let (sa, ca) = al.sin_cos();
        let (sp, cp) = psi.sin_cos();
        let rx = f.l1 * ct - f.c * ca - f.l3 * cp - f.b[0];
        let ry = f.l1 * st - f.c * sa - f.l3 * sp - f.b[1];
        rx.hypot(ry)
    }

    /// Total mechanical energy, J: kinetic energy of the three frame bodies and the head, gravity
    /// potential of all bodies at their absolute heights (zero at `y = 0`), and the head-spring
    /// energy. Not included: the work of the hinge torques (air spring and control; for a constant
    /// torque `τ` add `−τ θ`), of the aerodynamic head force, the contact penalty energy and
    /// damping losses.
    pub fn energy_j(&self, s: &MultibodyState) -> f64 {
        let Some(k) = self.f.kin(s.theta_rad) else {
            return f64::NAN;
        };
        let p = &self.p;
        let f = &self.f;
        let m_frame = f.m1 + f.m2 + f.m3;
        let kinetic = 0.5 * k.m * s.theta_dot_rad_s.powi(2)
            + 0.5 * p.design.head_mass_kg * s.head_velocity_m_s.powi(2);
        let gravity = k.vg
            + m_frame * p.gravity_m_s2 * self.y_base
            + p.design.head_mass_kg * p.gravity_m_s2 * s.head_height_m;
        let ext = s.head_height_m - (self.y_base + k.h[1] + p.design.head_offset_m);
        kinetic + gravity + 0.5 * p.design.head_stiffness_n_per_m * ext * ext
    }

    /// Absolute points of the frame for drawing, m: `[main hinge O, elbow E, apex H, lever joint C,
    /// push-rod base hinge B, head contact point]` (the head point is above the apex at the head's
    /// height).
    pub fn frame_points(&self, s: &MultibodyState) -> [(f64, f64); FRAME_POINTS] {
        let yb = self.y_base;
        let Some(k) = self.f.kin(s.theta_rad) else {
            return [(f64::NAN, f64::NAN); FRAME_POINTS];
        };
        [
            (0.0, yb),
            (k.e[0], yb + k.e[1]),
            (k.h[0], yb + k.h[1]),
            (k.c[0], yb + k.c[1]),
            (self.f.b[0], yb + self.f.b[1]),
            (k.h[0], s.head_height_m),
        ]
    }
}

impl PantographModel for MultibodyPantograph {
    type State = MultibodyState;

    /// The static state in contact with a wire whose static height is
    /// `wire_height0_m + wire_compliance_m_per_n · F`; returns the state and `F` (N).
    ///
    /// Errors if the wire is out of reach or the contact would need a pulling force.
    fn equilibrium(
        &self,
        wire_height0_m: f64,
        wire_compliance_m_per_n: f64,
        contact: &ContactLaw,
    ) -> Result<(MultibodyState, f64), ModelError> {
        check_positive("contact.stiffness_n_per_m", contact.stiffness)?;
        // The wire's static height and compliance come from the catenary: a non-finite one is a
        // catenary the model cannot represent, named by the keys that govern it.
        if !(wire_compliance_m_per_n.is_finite() && wire_compliance_m_per_n >= 0.0) {
            return Err(ModelError::out_of_range(
                "catenary.k_eq_n_per_m",
                "(see below)",
                &format!(
                    "the rail's static compliance under the pantograph is {wire_compliance_m_per_n} \
                     m/N, not a finite number >= 0: the supports (catenary.k_eq_n_per_m, \
                     catenary.m_eq_kg) or the rail (catenary.ei_n_m2, catenary.rho_a_kg_per_m, \
                     catenary.span_m) are beyond what the model represents"
                ),
            ));
        }
        if !wire_height0_m.is_finite() {
            return Err(ModelError::out_of_range(
                "catenary.irregularity",
                "(see below)",
                &format!(
                    "the static wire height at the pantograph's start is {wire_height0_m} m, not \
                     finite: check catenary.irregularity.wear_wavelength_m, wear_amplitude_mm, \
                     support_height_sigma_mm and the rail (catenary.ei_n_m2)"
                ),
            ));
        }
        let p = &self.p;
        let w_head = p.design.head_mass_kg * p.gravity_m_s2 - p.head_force_n;
        // Force the frame delivers at θ, then the head height it implies, minus the wire height.
        let force = |k: &Kin| (self.tau0 - k.dg) / k.lam - w_head;
        let head = |k: &Kin, fc: f64| {
            self.y_base + k.h[1] + p.design.head_offset_m
                - (w_head + fc) / p.design.head_stiffness_n_per_m
        };
        // Where the head would meet the wire: the wire's static height lifted by the force, plus
        // the static penetration of the penalty contact.
        let target =
            |fc: f64| wire_height0_m + wire_compliance_m_per_n * fc + fc / contact.stiffness;
        let gap = |th: f64| {
            let k = self.f.kin(th).expect("validated range");
            let fc = force(&k);
            head(&k, fc) - target(fc)
        };
        let (lo, hi) = self.range_rad;
        let (glo, ghi) = (gap(lo), gap(hi));
        if !(glo < 0.0 && ghi > 0.0) {
            let klo = self.f.kin(lo).expect("validated range");
            let khi = self.f.kin(hi).expect("validated range");
            let (flo, fhi) = (force(&klo), force(&khi));
            return Err(ModelError::out_of_range(
                &format!("{P}working_height_m"),
                p.design.working_height_m,
                &format!(
                    "the frame cannot reach static contact with the wire: over its angle range \
                     (pantograph.multibody.min_lower_arm_angle_deg to max_lower_arm_angle_deg) \
                     the head rests at {:.4} to {:.4} m, where it would meet the wire at {:.4} to \
                     {:.4} m (the wire's static height {wire_height0_m:.4} m at train.start_m, \
                     lifted by the rail's compliance and sunk by the contact penetration F / \
                     contact.stiffness_n_per_m); the working height sets where the head is at \
                     the nominal wire height; the static force comes from pantograph.uplift_n",
                    head(&klo, flo),
                    head(&khi, fhi),
                    target(flo),
                    target(fhi),
                ),
            ));
        }
        let th = bisect(lo, hi, gap);
        let k = self.f.kin(th).expect("validated range");
        let fc = force(&k);
        if !(fc > 0.0) {
            return Err(ModelError::out_of_range(
                "pantograph.uplift_n",
                fc,
                "the static contact force would not be > 0: the frame cannot hold the head \
                 against gravity at this height (raise pantograph.uplift_n)",
            ));
        }
        let s = self.state_at(th, 0.0, head(&k, fc), 0.0, fc)?;
        Ok((s, fc))
    }

    /// Advances `s` by `dt` with the control torque `control_torque_nm` (N m, held over the step;
    /// positive raises the head); `solve` gives the contact force of the head's end-of-step height
    /// and rate ([`PantographModel::step_with`]). Returns that force, N. Allocation-free on
    /// success.
    fn step_with<S: FnMut(&Affine) -> f64>(
        &self,
        s: &mut MultibodyState,
        dt: f64,
        control_torque_nm: f64,
        mut solve: S,
    ) -> Result<f64, ModelError> {
        if !(dt > 0.0 && dt.is_finite() && control_torque_nm.is_finite()) {
            return Err(self.numerical(s, "non-finite or non-positive step or torque"));
        }
        let p = &self.p;
        let u = control_torque_nm;
        let (th0, w0, y0, v0, b0) = (
            s.theta_rad,
            s.theta_dot_rad_s,
            s.head_height_m,
            s.head_velocity_m_s,
            s.head_accel_m_s2,
        );
        // Right-limit of the start acceleration under the new (held) torque: EOM is linear in u.
        let a0 = s.theta_ddot_rad_s2 + (u - s.control_torque_nm) / s.frame_inertia_kg_m2;
        let hh = 0.25 * dt * dt;
        let hg = 0.5 * dt;
        let y_pred = y0 + dt * v0 + hh * b0;
        let v_pred = v0 + hg * b0;
        let (kh, ch, mp) = (
            p.design.head_stiffness_n_per_m,
            p.design.head_damping_n_s_per_m,
            p.design.head_mass_kg,
        );
        let dh = mp + kh * hh + ch * hg;
        let ext = -mp * p.gravity_m_s2 + p.head_force_n;
        // Unknown: the end-of-step acceleration a1 (not θ1, whose rounding would otherwise enter
        // the velocity as ulp/dt and the acceleration as ulp/dt²).
        let mut a1 = a0;
        let mut converged = false;
        let mut out = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut kin = None;
        for _ in 0..NEWTON_MAX_ITER {
            let th1 = th0 + dt * w0 + hh * (a0 + a1);
            let w1 = w0 + hg * (a0 + a1);
            let k = self.kin_or_err(th1, s.time_s + dt)?;
            // Head: m_p b1 = −k_h (y1 − y_H1 − ℓ0) − c_h (v1 − λ ω1) + ext − F, y1, v1 affine in b1.
            let yh = self.y_base + k.h[1] + p.design.head_offset_m;
            let r = -kh * (y_pred - yh) - ch * (v_pred - k.lam * w1) + ext;
            let head = Affine {
                height0: y_pred + hh * r / dh,
                height_per_n: -hh / dh,
                rate0: v_pred + hg * r / dh,
                rate_per_n: -hg / dh,
            };
            let fc = solve(&head);
            let b1 = (r - fc) / dh;
            let y1 = y_pred + hh * b1;
            let v1 = v_pred + hg * b1;
            let res = k.m * a1 - self.frame_force(&k, w1, y1, v1, u);
            // d res / d a1 (dθ1 = hh da1, dω1 = hg da1), the head followed through its
            // suspension; only the contact's share of the head response is left out.
            let spring = kh * (y1 - yh) + ch * (v1 - k.lam * w1);
            let db = (kh * hh + ch * hg) * k.lam / dh;
            let ds = hh * (db - k.lam);
            let dvrel = hg * (db - k.lam) - hh * k.lam2 * w1;
            let jac =
                k.m + hh * (k.dm * a1 + k.ddg - k.lam2 * spring) + hg * (self.c_theta + k.dm * w1)
                    - k.lam * (kh * ds + ch * dvrel);
            let delta = -res / jac;
            out = (th1, w1, a1, y1, v1, b1, fc);
            kin = Some(k);
            // Round-off floor: the generalised forces (~τ0) are summed with ~1e-12 relative error.
            let scale = 1.0 + a1.abs() + (self.tau0.abs() + u.abs()) / k.m;
            if delta.abs() <= NEWTON_TOL_ACC * scale {
                converged = true;
                break;
            }
            a1 += delta;
        }
        let Some(k) = kin else {
            return Err(self.numerical(s, "no Newton iterate"));
        };
        if !converged {
            return Err(self.numerical(s, "the implicit step did not converge"));
        }
        let (th1, w1, a1, y1, v1, b1, fc) = out;
        s.time_s += dt;
        s.theta_rad = th1;
        s.theta_dot_rad_s = w1;
        s.theta_ddot_rad_s2 = a1;
        s.head_height_m = y1;
        s.head_velocity_m_s = v1;
        s.head_accel_m_s2 = b1;
        s.contact_force_n = fc;
        s.control_torque_nm = u;
        s.frame_inertia_kg_m2 = k.m;
        if !Self::finite(s) {
            return Err(self.numerical(s, "the state became non-finite"));
        }
        Ok(fc)
    }

    /// Absolute height of the pan-head contact surface, m.
    fn head_height_m(&self, s: &MultibodyState) -> f64 {
        s.head_height_m
    }

    /// Vertical velocity of the pan-head, m/s.
    fn head_velocity_m_s(&self, s: &MultibodyState) -> f64 {
        s.head_velocity_m_s
    }

    /// Lower-arm angle from the horizontal, rad.
    fn lower_arm_angle_rad(&self, s: &MultibodyState) -> Option<f64> {
        Some(s.theta_rad)
    }

    fn head_mass_kg(&self) -> f64 {
        self.p.design.head_mass_kg
    }

    /// The `(θ, y_p)` model of [`MultibodyPantograph::linearised`] with the contact force held
    /// constant, plus the hinge damper `c_θ` and the head damper `c_h` (which acts on the head's
    /// motion relative to the apex, `y_p − λ θ`); the torque acts on θ.
    fn linearisation(&self) -> Linearisation {
        let lin = self.linearised(0.0);
        let lam = self.lam_w;
        let ch = self.p.design.head_damping_n_s_per_m;
        let mut out = Linearisation {
            dof: 2,
            mass: [[0.0; MAX_DOF]; MAX_DOF],
            damping: [[0.0; MAX_DOF]; MAX_DOF],
            stiffness: [[0.0; MAX_DOF]; MAX_DOF],
            head: 1,
            control: [1.0, 0.0, 0.0],
        };
        let c = [[self.c_theta + ch * lam * lam, -ch * lam], [-ch * lam, ch]];
        for i in 0..2 {
            for j in 0..2 {
                out.mass[i][j] = lin.mass[i][j];
                out.damping[i][j] = c[i][j];
                out.stiffness[i][j] = lin.stiffness[i][j];
            }
        }
        out
    }
}

/// Root of a continuous `g` with `g(lo) < 0 < g(hi)` by bisection to round-off (≤ 200 halvings).
fn bisect(mut lo: f64, mut hi: f64, g: impl Fn(f64) -> f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if g(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> MultibodyPantograph {
        MultibodyPantograph::try_new(MultibodyParams::default()).unwrap()
    }

    #[test]
    fn kinematic_derivatives_match_finite_differences() {
        let m = model();
        let th = m.theta_w;
        let h = 1e-5;
        let (k0, kp, km) = (
            m.f.kin(th).unwrap(),
            m.f.kin(th + h).unwrap(),
            m.f.kin(th - h).unwrap(),
        );
        let fd = |a: f64, b: f64| (a - b) / (2.0 * h);
        let ang = |k: &Kin| k.ua[1].atan2(k.ua[0]);
        let psi = |k: &Kin| k.up[1].atan2(k.up[0]);
        assert!((fd(ang(&kp), ang(&km)) - k0.a1).abs() < 1e-8);
        assert!((fd(psi(&kp), psi(&km)) - k0.p1).abs() < 1e-8);
        assert!((fd(kp.h[1], km.h[1]) - k0.lam).abs() < 1e-8);
        assert!((fd(kp.lam, km.lam) - k0.lam2).abs() < 1e-7);
        assert!((fd(kp.m, km.m) - k0.dm).abs() < 1e-6 * k0.m);
        assert!((fd(kp.vg, km.vg) - k0.dg).abs() < 1e-6 * k0.dg.abs());
        assert!((fd(kp.dg, km.dg) - k0.ddg).abs() < 1e-5 * k0.dg.abs());
    }

    #[test]
    fn generalised_inertia_matches_body_velocities() {
        // M = Σ m |v_G|² + I ω² per unit θ̇, from finite-difference body positions.
        let m = model();
        let (th, h) = (0.2, 1e-6);
        let f = &m.f;
        let pts = |th: f64| {
            let k = f.kin(th).unwrap();
            let g1 = [f.r1 * th.cos(), f.r1 * th.sin()];
            let g2 = [k.e[0] + f.r2 * k.ua[0], k.e[1] + f.r2 * k.ua[1]];
            (g1, g2, k.ua[1].atan2(k.ua[0]), k.up[1].atan2(k.up[0]))
        };
        let (a, b) = (pts(th + h), pts(th - h));
        let v = |p: [f64; 2], q: [f64; 2]| {
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)) / (4.0 * h * h)
        };
        let mm = f.m1 * v(a.0, b.0)
            + m.p.design.lower_arm_inertia_kg_m2
            + f.m2 * v(a.1, b.1)
            + f.i2 * ((a.2 - b.2) / (2.0 * h)).powi(2)
            + f.j3 * ((a.3 - b.3) / (2.0 * h)).powi(2);
        let k = f.kin(th).unwrap();
        assert!((mm - k.m).abs() < 1e-6 * k.m, "{mm} vs {}", k.m);
    }

    #[test]
    fn linearised_stiffness_matches_the_equations_of_motion() {
        let p = MultibodyParams {
            static_force_n: 0.0,
            ..MultibodyParams::default()
        };
        let m = MultibodyPantograph::try_new(p).unwrap();
        let lin = m.linearised(0.0);
        let (th, y, h) = (m.theta_w, 0.0, 1e-6);
        let q = |th: f64, y: f64| {
            let k = m.f.kin(th).unwrap();
            (
                m.frame_force(&k, 0.0, y, 0.0, 0.0),
                m.p.design.head_mass_kg * m.head_accel(&k, 0.0, y, 0.0, 0.0),
            )
        };
        let (a, b) = (q(th + h, y), q(th - h, y));
        let (c, d) = (q(th, y + h), q(th, y - h));
        let k11 = -(a.0 - b.0) / (2.0 * h);
        let k21 = -(a.1 - b.1) / (2.0 * h);
        let k12 = -(c.0 - d.0) / (2.0 * h);
        let k22 = -(c.1 - d.1) / (2.0 * h);
        println!("fd {k11} {k12} {k21} {k22} lin {:?}", lin.stiffness);
        assert!((k11 - lin.stiffness[0][0]).abs() < 1e-6 * k11.abs());
        assert!((k12 - lin.stiffness[0][1]).abs() < 1e-6 * k12.abs());
        assert!((k21 - lin.stiffness[1][0]).abs() < 1e-6 * k21.abs());
        assert!((k22 - lin.stiffness[1][1]).abs() < 1e-6 * k22.abs());
    }
}
