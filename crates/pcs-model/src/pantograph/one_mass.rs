//! A one-mass pantograph: the head, of mass m, on a spring k and a damper c to the car roof,
//! with the static uplift, the contact force and the control force (the torque over a lever) on
//! it:
//!
//! `m ÿ + c ẏ + k y = (F_up − F) + τ / lever + (k r + c ṙ)`,
//!
//! `y` the head's height about its static contact (where `F = F_up`), `r` the car roof's
//! vertical motion (optional, [`OneMassPantograph::with_roof`]: it moves the foot of the spring
//! and the damper, so it drives the head by `k r + c ṙ`; `y` stays absolute). The step is exact
//! for a contact force and a roof force linear over the step and a torque held over it (the
//! transition of the underdamped oscillator in closed form), so the free and forced responses
//! are those of the textbook oscillator to rounding; the model is discretised for one step, like
//! the lumped chain, which takes the roof's force in the same first-order hold.

use super::lumped::RoofMotion;
use super::{Linearisation, PantographModel, MAX_DOF};
use crate::contact::{Affine, ContactLaw};
use crate::ModelError;

/// The one-mass pantograph as designed: the scenario's `[pantograph.one_mass]` section itself
/// (with the `serde` feature, its field names are the scenario's keys). `Default`: the dsa250
/// preset's head mass on its head spring, with a light damper.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields, default)
)]
pub struct OneMassDesign {
    /// Head mass m, kg.
    pub mass_kg: f64,
    /// Stiffness k of the spring to the roof, N/m.
    pub stiffness_n_per_m: f64,
    /// Damping c of the damper to the roof, N s/m (below critical, 2 √(k m)).
    pub damping_n_s_per_m: f64,
}

impl Default for OneMassDesign {
    fn default() -> Self {
        OneMassDesign {
            mass_kg: super::lumped::DSA250_MASSES_KG[0],
            stiffness_n_per_m: super::lumped::DSA250_STIFFNESS_N_PER_M[0],
            damping_n_s_per_m: 20.0,
        }
    }
}

/// Everything the model needs: the design, the static uplift and the lever of the torque.
#[derive(Debug, Clone, PartialEq)]
pub struct OneMassParams {
    /// Mass, spring and damper.
    pub design: OneMassDesign,
    /// Static uplift F_up on the head, N (the static contact force).
    pub uplift_n: f64,
    /// Lever converting the control torque to a force on the head, m (force = τ / lever).
    pub lever_m_per_rad: f64,
}

/// A validated one-mass pantograph with its exact transition for one step `dt`.
#[derive(Debug, Clone)]
pub struct OneMassPantograph {
    p: OneMassParams,
    dt: f64,
    /// Transition of `(y, ẏ)` over the step.
    phi: [[f64; 2]; 2],
    /// Response of `(y, ẏ)` to a unit force held over the step.
    held: [f64; 2],
    /// Response of `(y, ẏ)` to a unit force rising linearly from 0 to 1 over the step.
    ramp: [f64; 2],
    /// The car roof's vertical motion, if any.
    roof: Option<Box<RoofMotion>>,
}

/// The state of a one-mass pantograph (plain data).
#[derive(Debug, Clone, PartialEq)]
pub struct OneMassState {
    /// Height about the static contact, m.
    pub y_m: f64,
    /// Velocity, m/s.
    pub v_m_s: f64,
    /// Absolute static height of the head, m.
    pub head_static_m: f64,
    /// Net force `F_up − F` at the start of the step, N.
    pub head_input_n: f64,
    /// Steps taken (the roof motion's clock).
    pub steps: u64,
    /// The roof's force on the head at the start of the step, `k r + c ṙ`, N (0 without roof
    /// motion).
    pub roof_input_n: f64,
}

impl OneMassPantograph {
    /// Validates the parameters (positive mass and stiffness, damping below critical, a finite
    /// uplift, a positive lever) and discretises the oscillator for step `dt` (s).
    pub fn try_new(p: OneMassParams, dt: f64) -> Result<Self, ModelError> {
        let d = &p.design;
        let positive = |name: &str, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(ModelError::out_of_range(name, x, "must be finite and > 0"))
            }
        };
        positive("pantograph.one_mass.mass_kg", d.mass_kg)?;
        positive("pantograph.one_mass.stiffness_n_per_m", d.stiffness_n_per_m)?;
        positive("control.lever_m", p.lever_m_per_rad)?;
        positive("solver.dt_s", dt)?;
        let critical = 2.0 * (d.stiffness_n_per_m * d.mass_kg).sqrt();
        if !(d.damping_n_s_per_m >= 0.0 && d.damping_n_s_per_m < critical) {
            return Err(ModelError::out_of_range(
                "pantograph.one_mass.damping_n_s_per_m",
                d.damping_n_s_per_m,
                &format!(
                    "must be in [0, {critical}) N s/m: below the critical damping 2 √(k m) (the \
                     model is an underdamped oscillator)"
                ),
            ));
        }
        if !p.uplift_n.is_finite() {
            return Err(ModelError::out_of_range(
                "pantograph.uplift_n",
                p.uplift_n,
                "must be finite",
            ));
        }
        let (w0, sigma, wd) = Self::rates(d);
        let (e, (s, c)) = ((-sigma * dt).exp(), (wd * dt).sin_cos());
        let phi = [
            [e * (c + sigma / wd * s), e * s / wd],
            [-w0 * w0 * e * s / wd, e * (c - sigma / wd * s)],
        ];
        let k = d.stiffness_n_per_m;
        // A held unit force: the step response (1/k)(1 − Φ₁₁), its rate −Φ₂₁/k. A unit ramp:
        // its integral over the step, divided by dt, with ∫Φ₁₁ = (2σ(1 − Φ₁₁) − Φ₂₁) / ω0².
        let held = [(1.0 - phi[0][0]) / k, -phi[1][0] / k];
        let ramp = [
            (dt - (2.0 * sigma * (1.0 - phi[0][0]) - phi[1][0]) / (w0 * w0)) / (k * dt),
            (1.0 - phi[0][0]) / (k * dt),
        ];
        Ok(OneMassPantograph {
            p,
            dt,
            phi,
            held,
            ramp,
            roof: None,
        })
    }

    /// The same pantograph on a roof that moves by `motion`: the roof's force on the head,
    /// `k r + c ṙ`, enters the step as the contact force does, linear over the step (its value
    /// at the start and at the end of each step, through the same closed-form responses).
    pub fn with_roof(mut self, motion: RoofMotion) -> Self {
        self.roof = Some(Box::new(motion));
        self
    }

    /// The roof's force on the head at time `t` (s), N.
    fn roof_force_n(&self, roof: &RoofMotion, t: f64) -> f64 {
        let (r, v) = roof.at(t);
        let d = &self.p.design;
        d.stiffness_n_per_m * r + d.damping_n_s_per_m * v
    }

    /// The natural angular frequency ω0, the decay rate σ = c / 2m and the damped angular
    /// frequency ωd = √(ω0² − σ²), rad/s and 1/s.
    fn rates(d: &OneMassDesign) -> (f64, f64, f64) {
        let w0 = (d.stiffness_n_per_m / d.mass_kg).sqrt();
        let sigma = d.damping_n_s_per_m / (2.0 * d.mass_kg);
        (w0, sigma, (w0 * w0 - sigma * sigma).sqrt())
    }

    /// The parameters it was built from.
    pub fn params(&self) -> &OneMassParams {
        &self.p
    }
}

impl PantographModel for OneMassPantograph {
    type State = OneMassState;

    /// At rest in contact: the contact force is the uplift.
    fn equilibrium(
        &self,
        wire_height0_m: f64,
        wire_compliance_m_per_n: f64,
        contact: &ContactLaw,
    ) -> Result<(OneMassState, f64), ModelError> {
        let f = self.p.uplift_n;
        let head = super::static_head_height_m(wire_height0_m, wire_compliance_m_per_n, f, contact);
        Ok((
            OneMassState {
                y_m: 0.0,
                v_m_s: 0.0,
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

    /// One step of the fixed dt it was built for (`dt` is not read; the plant checks it,
    /// [`PantographModel::fixed_dt_s`]): the net force linear from its start value to
    /// `F_up − F` at the end, the control force held.
    #[inline]
    fn step_with<S: FnMut(&Affine) -> f64>(
        &self,
        s: &mut OneMassState,
        _dt: f64,
        control_nm: f64,
        mut solve: S,
    ) -> Result<f64, ModelError> {
        let u = control_nm / self.p.lever_m_per_rad;
        let h0 = s.head_input_n;
        // All but the end-of-step net force h1: its weight is the ramp's, the start value's the
        // held force's less the ramp's.
        let mut pred = [0, 1].map(|i| {
            self.phi[i][0] * s.y_m
                + self.phi[i][1] * s.v_m_s
                + (self.held[i] - self.ramp[i]) * h0
                + self.held[i] * u
        });
        if let Some(roof) = &self.roof {
            // The roof's force linear from its start value g0 to g1 over the step, as h is.
            let (g0, g1) = (
                s.roof_input_n,
                self.roof_force_n(roof, (s.steps + 1) as f64 * self.dt),
            );
            for (i, p) in pred.iter_mut().enumerate() {
                *p += (self.held[i] - self.ramp[i]) * g0 + self.ramp[i] * g1;
            }
            s.roof_input_n = g1;
        }
        s.steps += 1;
        let up = self.p.uplift_n;
        let head = Affine {
            height0: s.head_static_m + pred[0] + self.ramp[0] * up,
            height_per_n: -self.ramp[0],
            rate0: pred[1] + self.ramp[1] * up,
            rate_per_n: -self.ramp[1],
        };
        let f = solve(&head);
        let h1 = up - f;
        s.y_m = pred[0] + self.ramp[0] * h1;
        s.v_m_s = pred[1] + self.ramp[1] * h1;
        s.head_input_n = h1;
        Ok(f)
    }

    fn head_height_m(&self, s: &OneMassState) -> f64 {
        s.head_static_m + s.y_m
    }

    fn head_velocity_m_s(&self, s: &OneMassState) -> f64 {
        s.v_m_s
    }

    fn head_mass_kg(&self) -> f64 {
        self.p.design.mass_kg
    }

    /// One coordinate, the head's height: `m`, `c`, `k`, the torque as the force τ / lever.
    fn linearisation(&self) -> Linearisation {
        let d = &self.p.design;
        let mut m = [[0.0; MAX_DOF]; MAX_DOF];
        let (mut c, mut k) = (m, m);
        m[0][0] = d.mass_kg;
        c[0][0] = d.damping_n_s_per_m;
        k[0][0] = d.stiffness_n_per_m;
        let mut control = [0.0; MAX_DOF];
        control[0] = 1.0 / self.p.lever_m_per_rad;
        Linearisation {
            dof: 1,
            mass: m,
            damping: c,
            stiffness: k,
            head: 0,
            control,
        }
    }

    fn fixed_dt_s(&self) -> Option<f64> {
        Some(self.dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 1e-4;

    fn model(uplift_n: f64) -> OneMassPantograph {
        let p = OneMassParams {
            design: OneMassDesign::default(),
            uplift_n,
            lever_m_per_rad: 1.5,
        };
        OneMassPantograph::try_new(p, DT).unwrap()
    }

    /// Steps with the end-of-step contact force `force(t)` (N, at the step's end time t),
    /// calling `check(t, state)` after each.
    fn drive(
        p: &OneMassPantograph,
        s: &mut OneMassState,
        steps: usize,
        torque_nm: f64,
        force: impl Fn(f64) -> f64,
        mut check: impl FnMut(f64, &OneMassState),
    ) {
        for k in 1..=steps {
            let t = k as f64 * DT;
            let f = p.step_with(s, DT, torque_nm, |_| force(t)).unwrap();
            assert_eq!(f, force(t));
            check(t, s);
        }
    }

    /// Released from 1 mm up at rest with the contact force equal to the uplift (no net
    /// force): y(t) = e^{−σt} (y0 cos ωd t + σ y0 / ωd sin ωd t), the textbook free response.
    #[test]
    fn free_response_is_the_damped_oscillators() {
        let p = model(100.0);
        let d = OneMassDesign::default();
        let (m, k, c) = (d.mass_kg, d.stiffness_n_per_m, d.damping_n_s_per_m);
        let w0 = (k / m).sqrt();
        let sigma = c / (2.0 * m);
        let wd = (w0 * w0 - sigma * sigma).sqrt();
        let y0 = 1e-3;
        let (mut s, f0) = p.equilibrium(0.0, 0.0, &ContactLaw::default()).unwrap();
        assert_eq!(f0, 100.0);
        s.y_m = y0;
        let mut worst: f64 = 0.0;
        drive(
            &p,
            &mut s,
            20_000,
            0.0,
            |_| 100.0,
            |t, s| {
                let e = (-sigma * t).exp();
                let y = e * y0 * ((wd * t).cos() + sigma / wd * (wd * t).sin());
                let v = -e * y0 * (w0 * w0 / wd) * (wd * t).sin();
                worst = worst.max((s.y_m - y).abs()).max((s.v_m_s - v).abs() / w0);
            },
        );
        eprintln!("worst error {worst:e} m");
        assert!(worst < 1e-12, "{worst:e}");
    }

    /// From rest, a net force rising as a·t (the contact force falling below the uplift) and a
    /// held torque τ: y(t) = (a/k)(t − 2σ/ω0²) + e^{−σt}(A cos ωd t + B sin ωd t) with
    /// A = 2σa/(kω0²), B = (a/k)(2σ²/ω0² − 1)/ωd, plus the step response of τ/lever.
    #[test]
    fn ramp_and_held_torque_responses_are_the_oscillators() {
        let up = 100.0;
        let p = model(up);
        let d = OneMassDesign::default();
        let (m, k, c) = (d.mass_kg, d.stiffness_n_per_m, d.damping_n_s_per_m);
        let w0 = (k / m).sqrt();
        let sigma = c / (2.0 * m);
        let wd = (w0 * w0 - sigma * sigma).sqrt();
        let (a, tau) = (50.0, 3.0);
        let u = tau / 1.5;
        let (mut s, _) = p.equilibrium(0.0, 0.0, &ContactLaw::default()).unwrap();
        let mut worst: f64 = 0.0;
        drive(
            &p,
            &mut s,
            10_000,
            tau,
            |t| up - a * t,
            |t, s| {
                let e = (-sigma * t).exp();
                let (sn, cs) = (wd * t).sin_cos();
                let ramp = a / k * (t - 2.0 * sigma / (w0 * w0))
                    + e * (2.0 * sigma * a / (k * w0 * w0) * cs
                        + a / k * (2.0 * sigma * sigma / (w0 * w0) - 1.0) / wd * sn);
                let held = u / k * (1.0 - e * (cs + sigma / wd * sn));
                worst = worst.max((s.y_m - ramp - held).abs());
            },
        );
        eprintln!("worst error {worst:e} m");
        assert!(worst < 1e-12, "{worst:e}");
    }

    /// On a roof moving as r = a sin ωt with the contact force held at the uplift (no net
    /// force on the head), the steady response is the textbook base-excited oscillator's:
    /// y = a |H| sin(ωt + arg H) with H = (k + icω) / (k − mω² + icω). Below, at and above the
    /// natural frequency (5.3 Hz), a damper that lets the start's transient die within 3 s.
    /// What is left is the first-order hold of the roof's force (linear within each step): a
    /// sine's chord falls short of its arc by (ω dt)² / 12 of the amplitude on average, so the
    /// error must be below twice that (4.7e-6 at 12 Hz; 1e-13 with a force linear in time, the
    /// tests above).
    #[test]
    fn a_sine_roof_gives_the_base_excited_oscillators_steady_response() {
        let design = OneMassDesign {
            damping_n_s_per_m: 300.0,
            ..OneMassDesign::default()
        };
        let (m, k, c) = (
            design.mass_kg,
            design.stiffness_n_per_m,
            design.damping_n_s_per_m,
        );
        let up = 100.0;
        let a = 2e-3;
        for f_hz in [2.0, (k / m).sqrt() / std::f64::consts::TAU, 12.0] {
            let mut worst: f64 = 0.0;
            let w = std::f64::consts::TAU * f_hz;
            let p = OneMassPantograph::try_new(
                OneMassParams {
                    design: design.clone(),
                    uplift_n: up,
                    lever_m_per_rad: 1.5,
                },
                DT,
            )
            .unwrap()
            .with_roof(RoofMotion::new(vec![(a, w, 0.0)]));
            let (mut s, _) = p.equilibrium(0.0, 0.0, &ContactLaw::default()).unwrap();
            // H = (k + icω) / (k − mω² + icω) as magnitude and phase.
            let (nr, ni, dr, di) = (k, c * w, k - m * w * w, c * w);
            let gain = ((nr * nr + ni * ni) / (dr * dr + di * di)).sqrt();
            let phase = ni.atan2(nr) - di.atan2(dr);
            let mut amplitude: f64 = 0.0;
            drive(
                &p,
                &mut s,
                40_000,
                0.0,
                |_| up,
                |t, s| {
                    if t > 3.0 {
                        let y = a * gain * (w * t + phase).sin();
                        let v = a * gain * w * (w * t + phase).cos();
                        worst = worst
                            .max((s.y_m - y).abs() / (a * gain))
                            .max((s.v_m_s - v).abs() / (a * gain * w));
                        amplitude = amplitude.max(s.y_m.abs());
                    }
                },
            );
            let hold = (w * DT).powi(2) / 12.0;
            eprintln!(
                "roof sine {f_hz:.3} Hz: amplitude {amplitude:.6e} m, textbook {:.6e} m, \
                 worst relative error {worst:.3e} (the hold's (ω dt)²/12 = {hold:.3e})",
                a * gain
            );
            assert!(worst < 2.0 * hold, "{f_hz} Hz: {worst:e}");
        }
    }

    /// The roof's force takes the same first-order hold as the lumped chain's: a one-mass
    /// pantograph and a lumped chain of one mass with the same spring and damper, on the same
    /// roof, move alike to rounding (two discretisations, closed form against the matrix
    /// exponential).
    #[test]
    fn on_a_moving_roof_it_is_the_lumped_chain_of_one_mass() {
        use super::super::lumped::{LumpedPantograph, LumpedParams};
        let d = OneMassDesign::default();
        let motion = RoofMotion::flat_band(2e-3, 0.5, 20.0, 16, 3);
        let p = model(100.0).with_roof(motion.clone());
        let l = LumpedPantograph::try_new(
            LumpedParams {
                masses_kg: vec![d.mass_kg],
                stiffness_n_per_m: vec![d.stiffness_n_per_m],
                damping_n_s_per_m: vec![d.damping_n_s_per_m],
                uplift_n: 100.0,
                control_mass: 0,
                lever_m_per_rad: 1.5,
            },
            DT,
        )
        .unwrap()
        .with_roof(motion);
        let law = ContactLaw::default();
        let (mut s, _) = p.equilibrium(0.0, 0.0, &law).unwrap();
        let (mut ls, _) = l.equilibrium(0.0, 0.0, &law).unwrap();
        let mut worst: f64 = 0.0;
        let mut largest: f64 = 0.0;
        for n in 1..=20_000 {
            let f = 100.0 + 20.0 * (n as f64 * DT * 9.0).sin();
            p.step_with(&mut s, DT, 2.0, |_| f).unwrap();
            l.step_with(&mut ls, DT, 2.0, |_| f).unwrap();
            worst = worst.max((s.y_m - ls.x[0]).abs());
            largest = largest.max(s.y_m.abs());
        }
        eprintln!("largest {largest:e} m, worst difference {worst:e} m");
        assert!(largest > 1e-4 && worst < 1e-12, "{largest:e} {worst:e}");
    }

    /// `exp(a t)` of a small matrix by its Taylor series after halving `t` until `|a t| < 1/8`,
    /// then squaring back: independent of the closed form the model uses.
    fn expm<const N: usize>(a: [[f64; N]; N], t: f64) -> [[f64; N]; N] {
        let norm = a.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs())) * N as f64 * t;
        let halvings = (norm * 8.0).log2().ceil().max(0.0) as i32;
        let h = t / 2f64.powi(halvings);
        let mul = |x: &[[f64; N]; N], y: &[[f64; N]; N]| {
            let mut z = [[0.0; N]; N];
            for i in 0..N {
                for j in 0..N {
                    z[i][j] = (0..N).map(|k| x[i][k] * y[k][j]).sum();
                }
            }
            z
        };
        let ah = a.map(|r| r.map(|x| x * h));
        let (mut sum, mut term) = ([[0.0; N]; N], [[0.0; N]; N]);
        for i in 0..N {
            (sum[i][i], term[i][i]) = (1.0, 1.0);
        }
        for n in 1..30 {
            term = mul(&term, &ah).map(|r| r.map(|x| x / n as f64));
            for i in 0..N {
                for j in 0..N {
                    sum[i][j] += term[i][j];
                }
            }
        }
        for _ in 0..halvings {
            sum = mul(&sum, &sum);
        }
        sum
    }

    /// One step against the exact flow of the augmented linear system `(y, ẏ, h, ḣ, u)` (the
    /// net force h linear over the step, the control force u held) by a matrix exponential:
    /// mass, spring and damper of the default design and of a stiff, light, heavily damped one,
    /// from arbitrary states, forces and torques; upward y and force, a positive torque lifting.
    #[test]
    fn step_is_the_exact_flow_of_the_linear_system() {
        let designs = [
            OneMassDesign::default(),
            OneMassDesign {
                mass_kg: 0.8,
                stiffness_n_per_m: 2.0e5,
                damping_n_s_per_m: 600.0,
            },
        ];
        let mut worst: f64 = 0.0;
        for design in designs {
            let (m, k, c) = (
                design.mass_kg,
                design.stiffness_n_per_m,
                design.damping_n_s_per_m,
            );
            let (up, lever) = (120.0, 0.7);
            let p = OneMassPantograph::try_new(
                OneMassParams {
                    design,
                    uplift_n: up,
                    lever_m_per_rad: lever,
                },
                DT,
            )
            .unwrap();
            let a = [
                [0.0, 1.0, 0.0, 0.0, 0.0],
                [-k / m, -c / m, 1.0 / m, 0.0, 1.0 / m],
                [0.0, 0.0, 0.0, 1.0, 0.0],
                [0.0; 5],
                [0.0; 5],
            ];
            let e = expm(a, DT);
            for (y, v, h0, f1, tau) in [
                (1e-3, -0.02, 5.0, 90.0, 4.0),
                (-2e-3, 0.1, -30.0, 160.0, -12.0),
                (0.0, 0.0, 0.0, 120.0, 1.0),
            ] {
                let mut s = OneMassState {
                    y_m: y,
                    v_m_s: v,
                    head_static_m: 5.3,
                    head_input_n: h0,
                    steps: 0,
                    roof_input_n: 0.0,
                };
                let f = p.step_with(&mut s, DT, tau, |_| f1).unwrap();
                assert_eq!(f, f1);
                let h1 = up - f1;
                let z = [y, v, h0, (h1 - h0) / DT, tau / lever];
                let exact = [0, 1].map(|i| (0..5).map(|j| e[i][j] * z[j]).sum::<f64>());
                worst = worst
                    .max((s.y_m - exact[0]).abs() / 1e-3)
                    .max((s.v_m_s - exact[1]).abs() / 1e-1);
                assert_eq!(s.head_input_n, h1);
            }
        }
        eprintln!("worst relative error {worst:e}");
        assert!(worst < 1e-10, "{worst:e}");
    }

    /// Damping at or above critical, or a non-positive mass, is refused naming the key.
    #[test]
    fn overdamped_or_massless_is_refused() {
        let critical = 2.0 * (8380.0f64 * 7.51).sqrt();
        for (design, key) in [
            (
                OneMassDesign {
                    damping_n_s_per_m: critical,
                    ..OneMassDesign::default()
                },
                "pantograph.one_mass.damping_n_s_per_m",
            ),
            (
                OneMassDesign {
                    mass_kg: 0.0,
                    ..OneMassDesign::default()
                },
                "pantograph.one_mass.mass_kg",
            ),
        ] {
            let p = OneMassParams {
                design,
                uplift_n: 100.0,
                lever_m_per_rad: 1.5,
            };
            let e = OneMassPantograph::try_new(p, DT).unwrap_err();
            assert!(e.to_string().starts_with(key), "{e}");
        }
    }
}
