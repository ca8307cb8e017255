//! Lumped-mass pantographs: masses in series, index 1 = head (EN 50318 practice).
//!
//! Mass i is joined to mass i+1 by a spring k_i and a damper c_i; the last mass stands on k_n, c_n
//! to the roof. The static uplift acts on the lowest mass; the model is written in deviations from
//! the static equilibrium in which the contact force equals the uplift, so constant forces drop
//! out and only `F_up − Fc` drives the head. The chain is linear and is advanced exactly
//! ([`crate::lti`]): first-order hold for the contact force, zero-order hold for the control
//! force, which the loop holds over each sample period anyway.

use super::{Linearisation, PantographModel, MAX_DOF};
use crate::contact::{Affine, ContactLaw};
use crate::lti::{Dense, Discretised};
use crate::{check_non_negative, check_positive, ModelError};

/// Parameters of a lumped pantograph.
#[derive(Debug, Clone, PartialEq)]
pub struct LumpedParams {
    /// Masses m_1 (head) … m_n, kg.
    pub masses_kg: Vec<f64>,
    /// Stiffnesses k_1 … k_n (k_i between mass i and i+1, k_n to the roof), N/m.
    pub stiffness_n_per_m: Vec<f64>,
    /// Dampers c_1 … c_n, same topology, N s/m.
    pub damping_n_s_per_m: Vec<f64>,
    /// Total static uplift (the mean contact force it produces), N.
    pub uplift_n: f64,
    /// Index (0-based) of the mass the control force acts on.
    pub control_mass: usize,
    /// Lever that turns a hinge torque into a force on that mass, m/rad (F = τ / lever).
    pub lever_m_per_rad: f64,
}

/// The DSA250's masses from the head down, kg (the values of the scenario's `dsa250` preset).
pub const DSA250_MASSES_KG: [f64; 3] = [7.51, 5.855, 4.645];
/// The DSA250's stiffnesses below each mass (the last to the roof), N/m.
pub const DSA250_STIFFNESS_N_PER_M: [f64; 3] = [8380.0, 6200.0, 80.0];
/// The DSA250's dampers, in the places of its stiffnesses, N s/m.
pub const DSA250_DAMPING_N_S_PER_M: [f64; 3] = [0.0, 0.0, 70.0];

impl LumpedParams {
    /// The DSA250 ([`DSA250_MASSES_KG`] and its stiffnesses and dampers) with a static uplift
    /// of 108.8 N and the control force on the lowest mass through a lever of 1.5 m/rad.
    pub fn dsa250() -> LumpedParams {
        LumpedParams {
            masses_kg: DSA250_MASSES_KG.to_vec(),
            stiffness_n_per_m: DSA250_STIFFNESS_N_PER_M.to_vec(),
            damping_n_s_per_m: DSA250_DAMPING_N_S_PER_M.to_vec(),
            uplift_n: 108.8,
            control_mass: 2,
            lever_m_per_rad: 1.5,
        }
    }
}

/// A validated lumped pantograph with its exact one-step transition for a fixed dt.
#[derive(Debug, Clone)]
pub struct LumpedPantograph {
    params: LumpedParams,
    n: usize,
    dt: f64,
    phi: Vec<f64>,
    /// Response of the state to the head force at the start / end of the step (2n each).
    g0_head: Vec<f64>,
    g1_head: Vec<f64>,
    /// Response to a held control force (2n).
    g_ctrl: Vec<f64>,
    /// The car roof's vertical motion, if any.
    roof: Option<Box<Roof>>,
}

/// The roof's motion and the chain's response to the force it puts on the lowest mass.
#[derive(Debug, Clone)]
struct Roof {
    motion: RoofMotion,
    /// Response of the state to that force at the start / end of the step (2n each).
    g0: Vec<f64>,
    g1: Vec<f64>,
}

/// Vertical motion of the car roof under the pantograph, r(t) = Σ aᵢ (sin(ωᵢ t + φᵢ) − sin φᵢ):
/// a sum of sines taken relative to its value at the start (the run starts from the static
/// state on a roof at rest in position). The roof drives the lowest mass through its spring and
/// damper to the roof, k_n r + c_n ṙ; the masses' displacements stay absolute.
#[derive(Debug, Clone, PartialEq)]
pub struct RoofMotion {
    /// (amplitude m, angular frequency rad/s, phase rad) of each sine.
    components: Vec<(f64, f64, f64)>,
    /// Or a measured series: (time s, displacement m), times ascending, linear between samples
    /// (empty for sines).
    series: Vec<(f64, f64)>,
    /// The motion's value at the start, m (subtracted at every step): Σ aᵢ sin φᵢ, or the
    /// series at t = 0.
    start_m: f64,
}

impl RoofMotion {
    /// The motion of the sines `components`: (amplitude m, angular frequency rad/s, phase rad).
    pub fn new(components: Vec<(f64, f64, f64)>) -> Self {
        let start_m = components.iter().map(|&(a, _, p)| a * p.sin()).sum();
        RoofMotion {
            components,
            series: Vec::new(),
            start_m,
        }
    }

    /// A measured motion: `series` of (time s, displacement m), times strictly ascending,
    /// linear between samples (the velocity is each segment's slope), taken relative to its
    /// value at t = 0; held at its end values outside it (a run must lie within it).
    pub fn from_series(series: Vec<(f64, f64)>) -> Self {
        let mut m = RoofMotion {
            components: Vec::new(),
            series,
            start_m: 0.0,
        };
        m.start_m = m.series_at(0.0).0;
        m
    }

    /// The series' displacement (m, absolute) and slope (m/s) at `t`.
    fn series_at(&self, t: f64) -> (f64, f64) {
        let s = &self.series;
        let k = s.partition_point(|p| p.0 <= t);
        match k {
            0 => (s.first().map_or(0.0, |p| p.1), 0.0),
            k if k >= s.len() => (s.last().map_or(0.0, |p| p.1), 0.0),
            k => {
                let ((t0, r0), (t1, r1)) = (s[k - 1], s[k]);
                let v = (r1 - r0) / (t1 - t0);
                (r0 + v * (t - t0), v)
            }
        }
    }

    /// The sines: (amplitude m, angular frequency rad/s, phase rad).
    pub fn components(&self) -> &[(f64, f64, f64)] {
        &self.components
    }

    /// A flat displacement spectrum of RMS `rms_m` (m) between `f_min_hz` and `f_max_hz`:
    /// `count` sines at the centres of equal frequency bins, each of amplitude
    /// `rms_m · √(2 / count)`, with phases uniform in [0, 2π) drawn from `seed`.
    pub fn flat_band(rms_m: f64, f_min_hz: f64, f_max_hz: f64, count: usize, seed: u64) -> Self {
        let mut rng = crate::rng::SplitMix64::new(seed);
        let df = (f_max_hz - f_min_hz) / count as f64;
        let a = rms_m * (2.0 / count as f64).sqrt();
        let components = (0..count)
            .map(|i| {
                let f = f_min_hz + (i as f64 + 0.5) * df;
                (
                    a,
                    2.0 * std::f64::consts::PI * f,
                    2.0 * std::f64::consts::PI * rng.uniform(),
                )
            })
            .collect();
        RoofMotion::new(components)
    }

    /// Sines drawn from a displacement PSD `psd` (rows of frequency Hz, one-sided PSD m²/Hz,
    /// frequencies ascending, linear between rows): `count` sines at the centres of equal
    /// frequency bins from the first row's frequency to the last's, the amplitude of each
    /// `√(2 ∫ S df)` over its bin (the integral of the piecewise-linear PSD, exact), so that the
    /// motion's mean square is `∫ S df` over the table; phases uniform in [0, 2π) drawn from
    /// `seed`, as [`RoofMotion::flat_band`] draws them (a flat table gives its sines).
    pub fn from_psd(psd: &[(f64, f64)], count: usize, seed: u64) -> Self {
        let mut rng = crate::rng::SplitMix64::new(seed);
        let (f0, f1) = match (psd.first(), psd.last()) {
            (Some(a), Some(b)) => (a.0, b.0),
            _ => return RoofMotion::new(Vec::new()),
        };
        let df = (f1 - f0) / count as f64;
        let components = (0..count)
            .map(|i| {
                let (lo, hi) = (f0 + i as f64 * df, f0 + (i + 1) as f64 * df);
                let f = f0 + (i as f64 + 0.5) * df;
                (
                    (2.0 * psd_integral(psd, lo, hi)).max(0.0).sqrt(),
                    2.0 * std::f64::consts::PI * f,
                    2.0 * std::f64::consts::PI * rng.uniform(),
                )
            })
            .collect();
        RoofMotion::new(components)
    }

    /// Displacement (m, relative to the start) and velocity (m/s) at time `t` (s).
    pub fn at(&self, t: f64) -> (f64, f64) {
        if !self.series.is_empty() {
            let (r, v) = self.series_at(t);
            return (r - self.start_m, v);
        }
        let (mut r, mut v) = (0.0, 0.0);
        for &(a, w, p) in &self.components {
            let (sn, cs) = (w * t + p).sin_cos();
            r += a * sn;
            v += a * w * cs;
        }
        (r - self.start_m, v)
    }
}

/// `∫ S df` from `lo` to `hi` of the piecewise-linear PSD `psd` (rows of frequency and value,
/// ascending; zero outside the table).
pub fn psd_integral(psd: &[(f64, f64)], lo: f64, hi: f64) -> f64 {
    psd.windows(2)
        .map(|w| {
            let ((fa, sa), (fb, sb)) = (w[0], w[1]);
            let (a, b) = (fa.max(lo), fb.min(hi));
            if b <= a || fb <= fa {
                return 0.0;
            }
            let at = |f: f64| sa + (sb - sa) * (f - fa) / (fb - fa);
            0.5 * (at(a) + at(b)) * (b - a)
        })
        .sum()
}

/// State: deviations from the static equilibrium (positions then velocities), plus the head force
/// input of the last step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LumpedState {
    /// Positions (m) and velocities (m/s) of the masses about static equilibrium; `x[..n]`, `x[n..]`.
    pub x: [f64; 6],
    /// Absolute static height of the head, m.
    pub head_static_m: f64,
    /// Net head force input `F_up − Fc` at the start of the step, N.
    pub head_input_n: f64,
    /// Steps taken (the roof motion's clock).
    pub steps: u64,
    /// The roof's force on the lowest mass at the start of the step, k_n r + c_n ṙ, N (0 without
    /// roof motion).
    pub roof_input_n: f64,
}

impl LumpedPantograph {
    /// Validates the parameters and discretises the chain for step `dt` (s).
    pub fn try_new(params: LumpedParams, dt: f64) -> Result<Self, ModelError> {
        let n = params.masses_kg.len();
        if !(1..=3).contains(&n) {
            return Err(ModelError::out_of_range(
                "pantograph.masses_kg",
                n,
                "a lumped pantograph has 1 to 3 masses",
            ));
        }
        if params.stiffness_n_per_m.len() != n || params.damping_n_s_per_m.len() != n {
            return Err(ModelError::out_of_range(
                "pantograph.stiffness_n_per_m",
                format!(
                    "{} stiffnesses and {} dampers",
                    params.stiffness_n_per_m.len(),
                    params.damping_n_s_per_m.len()
                ),
                &format!("need exactly {n} of each, one per mass"),
            ));
        }
        for &m in &params.masses_kg {
            check_positive("pantograph.masses_kg", m)?;
        }
        for &k in &params.stiffness_n_per_m {
            check_positive("pantograph.stiffness_n_per_m", k)?;
        }
        for &c in &params.damping_n_s_per_m {
            check_non_negative("pantograph.damping_n_s_per_m", c)?;
        }
        check_positive("pantograph.uplift_n", params.uplift_n)?;
        check_positive("control.lever_m", params.lever_m_per_rad)?;
        check_positive("solver.dt_s", dt)?;
        if params.control_mass >= n {
            return Err(ModelError::out_of_range(
                "control.acts_on",
                params.control_mass + 1,
                &format!("this pantograph has {n} masses"),
            ));
        }
        let size = 2 * n;
        let a = chain_matrix(&params);
        let m = &params.masses_kg;
        let mut b = Dense::zeros(size, 2);
        b.set(n, 0, 1.0 / m[0]);
        b.set(n + params.control_mass, 1, 1.0 / m[params.control_mass]);
        let d = Discretised::new(&a, &b, dt);
        let phi = d.phi.data.clone();
        let g0_head = (0..size).map(|i| d.gamma0.get(i, 0)).collect();
        let g1_head = (0..size).map(|i| d.gamma1.get(i, 0)).collect();
        let g_ctrl = (0..size)
            .map(|i| d.gamma0.get(i, 1) + d.gamma1.get(i, 1))
            .collect();
        Ok(LumpedPantograph {
            params,
            n,
            dt,
            phi,
            g0_head,
            g1_head,
            g_ctrl,
            roof: None,
        })
    }

    /// The same pantograph on a roof that moves by `motion` (its own first-order-hold response,
    /// discretised apart so that the chain's other responses keep their values).
    pub fn with_roof(mut self, motion: RoofMotion) -> Self {
        let (n, size) = (self.n, 2 * self.n);
        let m = &self.params.masses_kg;
        let a = chain_matrix(&self.params);
        let mut b = Dense::zeros(size, 1);
        b.set(n + n - 1, 0, 1.0 / m[n - 1]);
        let d = Discretised::new(&a, &b, self.dt);
        let g0 = (0..size).map(|i| d.gamma0.get(i, 0)).collect();
        let g1 = (0..size).map(|i| d.gamma1.get(i, 0)).collect();
        self.roof = Some(Box::new(Roof { motion, g0, g1 }));
        self
    }

    /// The roof's force on the lowest mass at time `t`, N.
    fn roof_force_n(&self, roof: &Roof, t: f64) -> f64 {
        let (r, v) = roof.motion.at(t);
        let last = self.n - 1;
        self.params.stiffness_n_per_m[last] * r + self.params.damping_n_s_per_m[last] * v
    }

    /// The parameters.
    pub fn params(&self) -> &LumpedParams {
        &self.params
    }

    /// The step the transition was built for, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }
}

/// The chain's state matrix (positions then velocities): spring and damper i join mass i to
/// mass i + 1, the last to the roof.
fn chain_matrix(params: &LumpedParams) -> Dense {
    let n = params.masses_kg.len();
    let size = 2 * n;
    let mut a = Dense::zeros(size, size);
    let (m, k, c) = (
        &params.masses_kg,
        &params.stiffness_n_per_m,
        &params.damping_n_s_per_m,
    );
    for i in 0..n {
        a.set(i, n + i, 1.0);
        // Spring/damper i joins mass i to mass i+1 (or the roof for the last).
        let mut add = |row: usize, col: usize, kv: f64, cv: f64| {
            a.set(n + row, col, a.get(n + row, col) + kv / m[row]);
            a.set(n + row, n + col, a.get(n + row, n + col) + cv / m[row]);
        };
        add(i, i, -k[i], -c[i]);
        if i + 1 < n {
            add(i, i + 1, k[i], c[i]);
            add(i + 1, i + 1, -k[i], -c[i]);
            add(i + 1, i, k[i], c[i]);
        }
    }
    a
}

impl PantographModel for LumpedPantograph {
    type State = LumpedState;

    /// Static state in contact with a wire of static height `h0 + compliance·F` (m): the force
    /// is the uplift and the head sits `F/kc` above the wire (the static penetration).
    fn equilibrium(
        &self,
        wire_height0_m: f64,
        wire_compliance_m_per_n: f64,
        contact: &ContactLaw,
    ) -> Result<(LumpedState, f64), ModelError> {
        let f = self.params.uplift_n;
        let head = super::static_head_height_m(wire_height0_m, wire_compliance_m_per_n, f, contact);
        Ok((
            LumpedState {
                x: [0.0; 6],
                head_static_m: head,
                head_input_n: 0.0,
                steps: 0,
                roof_input_n: match &self.roof {
                    Some(r) => self.roof_force_n(r, 0.0),
                    None => 0.0,
                },
            },
            f,
        ))
    }

    /// Advances one step of the fixed dt the transition was built for (`dt` is not read: the
    /// plant checks at construction that its step is that one, [`PantographModel::fixed_dt_s`]);
    /// returns the end-of-step contact force, N.
    ///
    /// `control_torque_nm` is the hinge torque of the loop; it acts as a force τ/lever on the
    /// chosen mass.
    #[inline]
    fn step_with<S: FnMut(&Affine) -> f64>(
        &self,
        s: &mut LumpedState,
        _dt: f64,
        control_torque_nm: f64,
        mut solve: S,
    ) -> Result<f64, ModelError> {
        let size = 2 * self.n;
        let u = control_torque_nm / self.params.lever_m_per_rad;
        let mut pred = [0.0; 6];
        for (i, p) in pred.iter_mut().enumerate().take(size) {
            let row = &self.phi[i * size..(i + 1) * size];
            let mut acc = self.g0_head[i] * s.head_input_n + self.g_ctrl[i] * u;
            for j in 0..size {
                acc += row[j] * s.x[j];
            }
            *p = acc;
        }
        if let Some(roof) = &self.roof {
            let next = self.roof_force_n(roof, (s.steps + 1) as f64 * self.dt);
            for (i, p) in pred.iter_mut().enumerate().take(size) {
                *p += roof.g0[i] * s.roof_input_n + roof.g1[i] * next;
            }
            s.roof_input_n = next;
        }
        s.steps += 1;
        // Head input at the end of the step is F_up − F: affine in F with slope −1.
        let up = self.params.uplift_n;
        let h = self.n;
        let head = Affine {
            height0: s.head_static_m + pred[0] + self.g1_head[0] * up,
            height_per_n: -self.g1_head[0],
            rate0: pred[h] + self.g1_head[h] * up,
            rate_per_n: -self.g1_head[h],
        };
        let f = solve(&head);
        let input = up - f;
        for i in 0..size {
            s.x[i] = pred[i] + self.g1_head[i] * input;
        }
        s.head_input_n = input;
        Ok(f)
    }

    fn head_height_m(&self, s: &LumpedState) -> f64 {
        s.head_static_m + s.x[0]
    }

    fn head_velocity_m_s(&self, s: &LumpedState) -> f64 {
        s.x[self.n]
    }

    fn head_mass_kg(&self) -> f64 {
        self.params.masses_kg[0]
    }

    /// The chain in the masses' displacements (index 0 = head): spring and damper `i` join
    /// mass `i` to mass `i + 1` (the last to the roof); the torque acts as the force `τ / lever`
    /// on the control mass.
    fn linearisation(&self) -> Linearisation {
        let p = &self.params;
        let n = self.n;
        let mut lin = Linearisation {
            dof: n,
            mass: [[0.0; MAX_DOF]; MAX_DOF],
            damping: [[0.0; MAX_DOF]; MAX_DOF],
            stiffness: [[0.0; MAX_DOF]; MAX_DOF],
            head: 0,
            control: [0.0; MAX_DOF],
        };
        for i in 0..n {
            lin.mass[i][i] = p.masses_kg[i];
            for (m, v) in [
                (&mut lin.stiffness, p.stiffness_n_per_m[i]),
                (&mut lin.damping, p.damping_n_s_per_m[i]),
            ] {
                m[i][i] += v;
                if i + 1 < n {
                    m[i + 1][i + 1] += v;
                    m[i][i + 1] -= v;
                    m[i + 1][i] -= v;
                }
            }
        }
        lin.control[p.control_mass] = 1.0 / p.lever_m_per_rad;
        lin
    }

    fn fixed_dt_s(&self) -> Option<f64> {
        Some(self.dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dsa250(dt: f64) -> LumpedPantograph {
        LumpedPantograph::try_new(LumpedParams::dsa250(), dt).unwrap()
    }

    /// On a rigid wire at rest the static state stays put and the force stays the uplift.
    #[test]
    fn equilibrium_is_steady_on_rigid_wire() {
        let p = dsa250(1e-4);
        let law = ContactLaw {
            stiffness: 82_300.0,
            damping: 0.0,
        };
        let (mut s, f0) = p.equilibrium(0.0, 0.0, &law).unwrap();
        s.head_input_n = p.params.uplift_n - f0;
        let wire = Affine {
            height0: 0.0,
            ..Default::default()
        };
        for _ in 0..1000 {
            let f = p.step(&mut s, 1e-4, 0.0, &law, &wire).unwrap();
            assert!((f - 108.8).abs() < 1e-9, "{f}");
        }
    }

    /// Sines from a PSD: a flat table gives the flat band's sines (amplitudes to 1e-14 relative,
    /// the same frequencies and phases); a sloped one gives a mean square equal to the
    /// trapezoidal integral of the table, and its realised RMS over 97.3 s of the motion equals
    /// `√∫S df` within 3 %.
    #[test]
    fn sines_from_a_psd_carry_its_mean_square() {
        let (f0, f1, rms) = (0.5, 10.0, 2e-3);
        let s0 = rms * rms / (f1 - f0);
        let flat = RoofMotion::from_psd(&[(f0, s0), (4.0, s0), (f1, s0)], 64, 7);
        let band = RoofMotion::flat_band(rms, f0, f1, 64, 7);
        for (a, b) in flat.components().iter().zip(band.components()) {
            assert!((a.0 - b.0).abs() <= 1e-14 * b.0, "{a:?} {b:?}");
            assert!((a.1 - b.1).abs() <= 1e-12 * b.1);
            assert_eq!(a.2, b.2);
        }
        // S rising from 0 at 1 Hz to 2e-7 m²/Hz at 3 Hz, then falling to 0 at 9 Hz.
        let psd = [(1.0, 0.0), (3.0, 2e-7), (9.0, 0.0)];
        let total = psd_integral(&psd, 0.0, 100.0);
        assert!((total - (0.5 * 2.0 * 2e-7 + 0.5 * 6.0 * 2e-7)).abs() < 1e-20);
        let m = RoofMotion::from_psd(&psd, 64, 3);
        let ms: f64 = m.components().iter().map(|c| 0.5 * c.0 * c.0).sum();
        assert!((ms - total).abs() < 1e-12 * total, "{ms} {total}");
        // 97.3 s: not a whole number of the sines' common period (16 s), so the cross terms do not
        // cancel exactly.
        let (n, dt) = (19_460, 5e-3);
        let xs: Vec<f64> = (0..n).map(|k| m.at(k as f64 * dt).0).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64;
        let (got, want) = (var.sqrt(), total.sqrt());
        println!(
            "roof from a PSD: RMS {got:.6e} m over 97.3 s against √∫S = {want:.6e} m ({:+.2} %)",
            100.0 * (got / want - 1.0)
        );
        assert!(
            (got - want).abs() < 0.03 * want,
            "RMS {got} against √∫S = {want}"
        );
    }

    /// The one-mass pantograph of the roof tests (m on k, c to the roof) against a rigid wire
    /// through the penalty contact kc, stepped every `dt`.
    struct OneMass {
        p: LumpedPantograph,
        law: ContactLaw,
        wire: Affine,
        dt: f64,
    }

    impl OneMass {
        const M: f64 = 10.0;
        const K: f64 = 2.0e4;
        const C: f64 = 40.0;
        const KC: f64 = 5.0e4;

        fn new() -> OneMass {
            let dt = 1e-4;
            let p = LumpedPantograph::try_new(
                LumpedParams {
                    masses_kg: vec![Self::M],
                    stiffness_n_per_m: vec![Self::K],
                    damping_n_s_per_m: vec![Self::C],
                    uplift_n: 100.0,
                    control_mass: 0,
                    lever_m_per_rad: 1.0,
                },
                dt,
            )
            .unwrap();
            let law = ContactLaw {
                stiffness: Self::KC,
                damping: 0.0,
            };
            let wire = Affine {
                height0: 0.0,
                ..Default::default()
            };
            OneMass { p, law, wire, dt }
        }

        /// The steady contact force amplitude on a roof moving as a sin ωt:
        /// kc·a·|k + icω| / |k + kc − mω² + icω|.
        fn amplitude_n(a: f64, w: f64) -> f64 {
            let (m, k, c, kc) = (Self::M, Self::K, Self::C, Self::KC);
            kc * a * (k * k + (c * w).powi(2)).sqrt()
                / ((k + kc - m * w * w).powi(2) + (c * w).powi(2)).sqrt()
        }
    }

    /// A one-mass pantograph (m on k, c to the roof) against a rigid wire through the penalty
    /// contact kc, on a roof moving as one sine r = a sin ωt: in the steady state the contact
    /// force oscillates with amplitude kc·a·|k + icω| / |k + kc − mω² + icω| (the harmonic
    /// solution of m ÿ + c (ẏ − ṙ) + k (y − r) + kc y = 0); the exact step must give it.
    #[test]
    fn a_sine_roof_motion_gives_the_harmonic_contact_force() {
        let OneMass { p, law, wire, dt } = OneMass::new();
        for f_hz in [2.0, 9.0, 25.0] {
            let (a, w) = (1e-3, 2.0 * std::f64::consts::PI * f_hz);
            let p = p.clone().with_roof(RoofMotion::new(vec![(a, w, 0.0)]));
            let (mut s, f0) = p.equilibrium(0.0, 0.0, &law).unwrap();
            // Damping c/(2√(m(k+kc))) = 0.03: settled after 4 s; then 2 s of steady state.
            let (mut lo, mut hi) = (f64::MAX, f64::MIN);
            for i in 0..60_000 {
                let f = p.step(&mut s, dt, 0.0, &law, &wire).unwrap();
                if i >= 40_000 {
                    lo = lo.min(f - f0);
                    hi = hi.max(f - f0);
                }
            }
            let expected = OneMass::amplitude_n(a, w);
            let got = (hi - lo) / 2.0;
            assert!(
                (got - expected).abs() < 2e-3 * expected,
                "{f_hz} Hz: amplitude {got} N against {expected} N"
            );
        }
    }

    /// A measured series of one sine, sampled every 25 µs, gives the one-sine case above: the
    /// same contact force amplitude within 2e-3 of the harmonic solution at 2, 9 and 25 Hz, and
    /// the force at every step within 3e-3 of the amplitude of the run on the sine (the series'
    /// velocity is each segment's slope).
    #[test]
    fn a_series_of_one_sine_is_the_sine() {
        let OneMass { p, law, wire, dt } = OneMass::new();
        for f_hz in [2.0, 9.0, 25.0] {
            let (a, w) = (1e-3, 2.0 * std::f64::consts::PI * f_hz);
            let series: Vec<(f64, f64)> = (0..=250_000)
                .map(|i| {
                    let t = i as f64 * 2.5e-5;
                    (t, a * (w * t).sin())
                })
                .collect();
            let sine = p.clone().with_roof(RoofMotion::new(vec![(a, w, 0.0)]));
            let measured = p.clone().with_roof(RoofMotion::from_series(series));
            let (mut s1, f0) = sine.equilibrium(0.0, 0.0, &law).unwrap();
            let (mut s2, _) = measured.equilibrium(0.0, 0.0, &law).unwrap();
            let (mut lo, mut hi, mut worst) = (f64::MAX, f64::MIN, 0.0f64);
            let expected = OneMass::amplitude_n(a, w);
            for i in 0..60_000 {
                let f1 = sine.step(&mut s1, dt, 0.0, &law, &wire).unwrap();
                let f2 = measured.step(&mut s2, dt, 0.0, &law, &wire).unwrap();
                worst = worst.max((f2 - f1).abs());
                if i >= 40_000 {
                    lo = lo.min(f2 - f0);
                    hi = hi.max(f2 - f0);
                }
            }
            let got = (hi - lo) / 2.0;
            println!(
                "roof series of one sine, {f_hz} Hz: amplitude {got:.5} N (harmonic {expected:.5} N), \
                 largest difference from the sine's run {:.2e} of its amplitude",
                worst / expected
            );
            assert!(
                (got - expected).abs() < 2e-3 * expected,
                "{f_hz} Hz: {got} {expected}"
            );
            assert!(worst < 3e-3 * expected, "{f_hz} Hz: {worst}");
        }
    }

    /// A flat band's sines: their RMS is the set one, their frequencies fill the band.
    #[test]
    fn a_flat_band_has_its_rms_and_band() {
        let r = RoofMotion::flat_band(2e-3, 0.5, 20.0, 64, 3);
        let ms: f64 = r.components().iter().map(|&(a, _, _)| a * a / 2.0).sum();
        assert!((ms.sqrt() - 2e-3).abs() < 1e-15);
        let f: Vec<f64> = r
            .components()
            .iter()
            .map(|&(_, w, _)| w / (2.0 * std::f64::consts::PI))
            .collect();
        assert!(f[0] > 0.5 && f[63] < 20.0 && f.windows(2).all(|p| p[1] > p[0]));
        assert_eq!(r.at(0.0).0, 0.0);
    }

    /// A held control force F on the lowest mass raises the static contact force on a rigid wire
    /// by F less what the roof spring k3 takes as the chain compresses:
    /// ΔF = F / (1 + k3 (1/kc + 1/k1 + 1/k2)).
    #[test]
    fn held_control_force_adds_to_contact_force() {
        // DSA250 with some damping on the upper stages so the static value is reached quickly.
        let mut params = dsa250(1e-3).params.clone();
        params.damping_n_s_per_m = vec![20.0, 20.0, 70.0];
        let p = LumpedPantograph::try_new(params, 1e-3).unwrap();
        let law = ContactLaw {
            stiffness: 82_300.0,
            damping: 0.0,
        };
        let (mut s, _) = p.equilibrium(0.0, 0.0, &law).unwrap();
        let wire = Affine::default();
        let mut f = 0.0;
        for _ in 0..200_000 {
            f = p.step(&mut s, 1e-3, 1.5 * 10.0, &law, &wire).unwrap();
        }
        let expected = 108.8 + 10.0 / (1.0 + 80.0 * (1.0 / 82_300.0 + 1.0 / 8380.0 + 1.0 / 6200.0));
        assert!((f - expected).abs() < 1e-6, "{f} vs {expected}");
    }

    #[test]
    fn wrong_lengths_are_named() {
        let err = LumpedPantograph::try_new(
            LumpedParams {
                masses_kg: vec![7.0, 5.0],
                stiffness_n_per_m: vec![1.0],
                damping_n_s_per_m: vec![0.0, 0.0],
                uplift_n: 100.0,
                control_mass: 0,
                lever_m_per_rad: 1.0,
            },
            1e-4,
        )
        .unwrap_err();
        assert!(
            err.to_string().contains("pantograph.stiffness_n_per_m"),
            "{err}"
        );
    }
}
