//! Validation of the linear analysis against hand-computed and analytic values: catenary
//! receptance at ω → 0, lumped receptances (1-DOF, 2-DOF), the static plant gain, the measured
//! controller response against the analytic discrete PID, delays, margins of a known loop, the
//! sign of the sensitivity and the Welch spectrum.

use pcs_control::delay::DelayLine;
use pcs_control::lag::FirstOrderLag;
use pcs_control::pid::{Pid, PidParams};
use pcs_control::{ControlInput, Controller};
use pcs_model::catenary::Catenary;
use pcs_model::contact::ContactLaw;
use pcs_model::pantograph::lumped::{LumpedPantograph, LumpedParams};
use pcs_model::pantograph::Pantograph;
use pcs_model::rng::SplitMix64;
use pcs_sim::analysis::{
    controller_response, delay, first_harmonic, log_grid, loop_gain, margins,
    nyquist_unstable_poles, pantograph_receptance, plant_response, receptance, sensitivity,
    welch_psd, Complex, PointReceptance,
};
use pcs_sim::build;
use pcs_sim::scenario::Scenario;
use std::f64::consts::PI;

mod common;
use common::twelve_spans;

fn close(a: Complex, b: Complex, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

/// A small catenary (6 spans) of the default preset.
fn small_catenary() -> Catenary {
    let mut p = build::catenary_params(&Scenario::default());
    p.spans = 6;
    Catenary::try_new(p).unwrap()
}

#[test]
fn catenary_receptance_at_zero_frequency_is_the_static_compliance() {
    let cat = small_catenary();
    let s = cat.params().properties.span_m;
    for x in [2.0 * s, 2.25 * s, 2.5 * s, 3.1 * s] {
        let r = PointReceptance::new(&cat, x);
        let r0 = r.at(1e-6);
        let c = cat.static_compliance(x);
        assert!((r0.re - c).abs() < 1e-9 * c, "x = {x}: {r0:?} vs {c}");
        assert!(r0.im.abs() < 1e-9 * c, "x = {x}: {r0:?}");
        // And against the independent direct finite-element solve (unit force).
        let direct = cat.direct_static_deflection(x, 1.0, x);
        assert!(
            (r0.re - direct).abs() < 1e-6 * direct,
            "x = {x}: {} vs {direct}",
            r0.re
        );
    }
}

#[test]
fn catenary_receptance_resonates_at_the_first_mode() {
    // At ω_1 the first modal term is φ²/(2jζω²): the imaginary part is dominated by it.
    let cat = small_catenary();
    let x = 2.5 * cat.params().properties.span_m;
    let r = PointReceptance::new(&cat, x);
    let (w1, z1, p2) = (r.omega[0], r.zeta[0], r.phi2[0]);
    let at = r.at(w1);
    let term = -p2 / (2.0 * z1 * w1 * w1);
    assert!((at.im - term).abs() < 0.05 * term.abs(), "{at:?} vs {term}");
}

fn lumped(
    masses: Vec<f64>,
    k: Vec<f64>,
    c: Vec<f64>,
    control_mass: usize,
    lever: f64,
) -> Pantograph {
    Pantograph::Lumped(
        LumpedPantograph::try_new(
            LumpedParams {
                masses_kg: masses,
                stiffness_n_per_m: k,
                damping_n_s_per_m: c,
                uplift_n: 100.0,
                control_mass,
                lever_m_per_rad: lever,
            },
            1e-3,
        )
        .unwrap(),
    )
}

#[test]
fn one_dof_receptance_and_plant_by_hand() {
    let (m, k, c, lever) = (10.0, 5000.0, 40.0, 1.5);
    let p = lumped(vec![m], vec![k], vec![c], 0, lever);
    let law = ContactLaw {
        stiffness: 50_000.0,
        damping: 0.0,
    };
    for f in [0.5, 3.0, 3.559, 11.0, 80.0] {
        let w = 2.0 * PI * f;
        let h = Complex::new(k - w * w * m, w * c).inv();
        let r = pantograph_receptance(&p, w);
        assert!(close(r.head_m_per_n, h, 1e-12), "{f} Hz");
        assert!(
            close(r.control_m_per_nm, h.scale(1.0 / lever), 1e-12),
            "{f} Hz"
        );
        // Rigid wire: P = kc / (lever (kc + k − ω²m + jωc)).
        let pw = plant_response(&r, &law, Complex::default(), w);
        let want = Complex::real(law.stiffness / lever)
            / Complex::new(law.stiffness + k - w * w * m, w * c);
        assert!(close(pw, want, 1e-12), "{f} Hz: {pw:?} vs {want:?}");
    }
}

#[test]
fn two_dof_receptances_by_hand() {
    // Head m1 on (k1, c1) over frame m2 on (k2, c2) to the roof; control force on m2.
    let (m1, m2, k1, k2, c1, c2, lever) = (7.0, 12.0, 8000.0, 120.0, 5.0, 60.0, 0.8);
    let p = lumped(vec![m1, m2], vec![k1, k2], vec![c1, c2], 1, lever);
    for f in [0.3, 1.0, 4.7, 20.0, 150.0] {
        let w = 2.0 * PI * f;
        let z1 = Complex::new(k1, w * c1);
        let z2 = Complex::new(k2, w * c2);
        let d11 = z1 - Complex::real(w * w * m1);
        let d22 = z1 + z2 - Complex::real(w * w * m2);
        let det = d11 * d22 - z1 * z1;
        // Inverse of [[d11, −z1], [−z1, d22]]: head row = [d22, z1] / det.
        let hh = d22 / det;
        let hu = (z1 / det).scale(1.0 / lever);
        let r = pantograph_receptance(&p, w);
        assert!(close(r.head_m_per_n, hh, 1e-11), "{f} Hz");
        assert!(close(r.control_m_per_nm, hu, 1e-11), "{f} Hz");
    }
}

#[test]
fn static_plant_gain_of_the_three_mass_chain() {
    // Held force F = τ/lever on the lowest mass, rigid wire: ΔFc = F / (1 + k3 (1/kc + 1/k1 +
    // 1/k2)) (the hand result of the lumped model's own test), plus the wire compliance r.
    let (k1, k2, k3, kc, lever, r) = (8380.0, 6200.0, 80.0, 82_300.0, 1.5, 2.0e-5);
    let p = lumped(
        vec![7.51, 5.855, 4.645],
        vec![k1, k2, k3],
        vec![0.0, 0.0, 70.0],
        2,
        lever,
    );
    let law = ContactLaw {
        stiffness: kc,
        damping: 0.0,
    };
    let w = 1e-7;
    let got = plant_response(&pantograph_receptance(&p, w), &law, Complex::real(r), w);
    let want = 1.0 / lever / (1.0 + k3 * (1.0 / kc + 1.0 / k1 + 1.0 / k2 + r));
    assert!((got.re - want).abs() < 1e-9 * want, "{got:?} vs {want}");
}

#[test]
fn raising_torque_raises_the_force_at_low_frequency_for_both_pantographs() {
    for preset in ["dsa250", "multibody"] {
        let s = Scenario::from_toml_with_overrides(
            None,
            &[("pantograph.preset", format!("\"{preset}\""))],
        )
        .unwrap();
        let pan = build::pantograph(&s).unwrap();
        let law = s.contact;
        let w = 2.0 * PI * 0.1;
        let p = plant_response(
            &pantograph_receptance(&pan, w),
            &law,
            Complex::real(1e-5),
            w,
        );
        assert!(p.re > 0.0 && p.im.abs() < p.re, "{preset}: {p:?}");
    }
}

/// The analytic discrete PID of `pcs_control::pid` (crate sign convention, u = −PID(e)):
/// `C(z) = −(Kp + Ki Ts / (1 − z⁻¹) + Kd (1 − z⁻¹) / ((Tf + Ts) − Tf z⁻¹))`.
fn pid_analytic(p: &PidParams, f: f64) -> Complex {
    let ts = p.sample_time_s;
    let tf = p.derivative_filter_s;
    let zi = Complex::cis(-2.0 * PI * f * ts);
    let one = Complex::real(1.0);
    let i = Complex::real(p.ki * ts) / (one - zi);
    let d = (one - zi).scale(p.kd) / (Complex::real(tf + ts) - zi.scale(tf));
    -(Complex::real(p.kp) + i + d)
}

#[test]
fn measured_pid_response_matches_the_analytic_discrete_transfer_function() {
    for ts in [1e-3, 2e-3] {
        let params = PidParams::paper(ts);
        let mut pid = Pid::try_new(params).unwrap();
        for f in [0.5, 2.0, 6.54, 17.0, 60.0, 120.0, 200.0] {
            let h = controller_response(&mut pid, ts, f, 0.1, 1000, |_| 0.0);
            let want = pid_analytic(&params, f);
            assert!(
                close(h.gain, want, 1e-6),
                "Ts {ts}, {f} Hz: {:?} vs {want:?}",
                h.gain
            );
            assert!(h.residual < 1e-8, "{}", h.residual);
        }
    }
}

#[test]
fn measured_lag_matches_its_discrete_transfer_function() {
    // y_k = y_{k−1} + α (u_k − y_{k−1}):  Y/U = α / (1 − (1 − α) z⁻¹).
    let (tau, dt) = (0.01, 5e-4);
    let mut lag = FirstOrderLag::try_new(tau, dt, 0.0).unwrap();
    let a = 1.0 - (-dt / tau).exp();
    for f in [1.0, 15.9, 100.0] {
        let h = first_harmonic(|u, _| lag.step(u), f, dt, 1.0, 4000);
        let zi = Complex::cis(-2.0 * PI * f * dt);
        let want = Complex::real(a) / (Complex::real(1.0) - zi.scale(1.0 - a));
        assert!(close(h.gain, want, 1e-9), "{f}: {:?} vs {want:?}", h.gain);
    }
}

#[test]
fn a_delay_line_rotates_the_phase_by_minus_omega_tau() {
    let ts = 1e-3;
    for d in [1usize, 5, 20] {
        let mut line = DelayLine::new(d, 0.0);
        for f in [1.0, 7.0, 30.0] {
            line.reset(0.0);
            let h = first_harmonic(|u, _| line.push(u), f, ts, 1.0, 100);
            let w = 2.0 * PI * f;
            let want = Complex::cis(-w * d as f64 * ts);
            assert!(close(h.gain, want, 1e-9), "d {d}, {f} Hz: {:?}", h.gain);
            assert!(close(delay(w, d as f64 * ts), want, 1e-14));
        }
    }
    // In the loop gain: L(τ) / L(0) = e^{−jωτ}.
    let (c, p) = (Complex::new(-3.0, 0.4), Complex::new(0.2, -0.1));
    let (w, tau) = (2.0 * PI * 9.0, 0.013);
    let ratio = loop_gain(c, p, w, 1e-3, tau) / loop_gain(c, p, w, 1e-3, 0.0);
    assert!((ratio.abs() - 1.0).abs() < 1e-14);
    let dphi = ratio.arg() - (-w * tau).rem_euclid(2.0 * PI);
    let dphi = (dphi + PI).rem_euclid(2.0 * PI) - PI;
    assert!(dphi.abs() < 1e-12, "{dphi}");
}

/// `L = K e^{−jωτ} / (jω)` at the frequencies `f_hz`.
fn integrator_with_delay(k: f64, tau: f64, f_hz: &[f64]) -> Vec<Complex> {
    f_hz.iter()
        .map(|&fh| {
            let w = 2.0 * PI * fh;
            Complex::real(k) / Complex::new(0.0, w) * delay(w, tau)
        })
        .collect()
}

#[test]
fn margins_of_an_integrator_with_delay() {
    // L = K e^{−jωτ} / (jω): |L| = 1 at ω = K, PM = 90° − Kτ; arg L = −180° at ω = π/(2τ),
    // GM = 20 log10(π / (2 K τ)).
    let (k, tau) = (2.0 * PI * 5.0, 0.02);
    let f = log_grid(0.1, 100.0, 3000);
    let l = integrator_with_delay(k, tau, &f);
    let m = margins(&f, &l);
    let pm = 90.0 - (k * tau).to_degrees();
    let gm = 20.0 * (PI / (2.0 * k * tau)).log10();
    assert!(
        (m.phase_margin_deg.unwrap() - pm).abs() < 1e-3,
        "{m:?} vs {pm}"
    );
    assert!((m.crossover_hz.unwrap() - 5.0).abs() < 1e-9, "{m:?}");
    assert!(
        (m.gain_margin_db.unwrap() - gm).abs() < 1e-3,
        "{m:?} vs {gm}"
    );
    assert!(
        (m.phase_crossover_hz.unwrap() - 1.0 / (4.0 * tau)).abs() < 1e-3,
        "{m:?}"
    );
    // A loop that never reaches |L| = 1 or −180° has no margins.
    let small: Vec<Complex> = f.iter().map(|_| Complex::real(0.5)).collect();
    let m = margins(&f, &small);
    assert!(
        m.phase_margin_deg.is_none() && m.gain_margin_db.is_none(),
        "{m:?}"
    );
}

/// A pure gain `u = −k e` (the crate's sign convention).
struct Gain(f64);
impl Controller for Gain {
    fn step(&mut self, i: &ControlInput) -> f64 {
        -self.0 * i.error_n
    }
    fn reset(&mut self) {}
}

#[test]
fn negative_feedback_with_a_pure_gain_lowers_the_sensitivity_at_low_frequency() {
    let s = Scenario::default();
    let pan = build::pantograph(&s).unwrap();
    let law = s.contact;
    let ts = s.sample_time_s();
    let k = 2.0;
    let mut g = Gain(k);
    for f in [0.5, 1.0] {
        let w = 2.0 * PI * f;
        let c = controller_response(&mut g, ts, f, 0.1, 10, |_| 0.0).gain;
        assert!(close(c, Complex::real(-k), 1e-9), "{c:?}");
        let p = plant_response(
            &pantograph_receptance(&pan, w),
            &law,
            Complex::real(1e-5),
            w,
        );
        let sm = sensitivity(loop_gain(c, p, w, ts, 0.0)).abs();
        // At low frequency P is nearly real and positive: |S| ≈ 1 / (1 + k P).
        assert!(sm < 1.0, "{f} Hz: |S| = {sm}");
        assert!(
            (sm - 1.0 / (1.0 + k * p.abs())).abs() < 0.02,
            "{sm} vs {p:?}"
        );
    }
}

#[test]
fn welch_psd_preserves_the_variance() {
    let fs = 1000.0;
    let n = 8192;
    let seg = 1024;
    // A sine centred on a bin: Σ PSD Δf = A²/2, the peak at its frequency.
    let (a, f0) = (3.0, 125.0 * fs / seg as f64);
    let x: Vec<f64> = (0..n)
        .map(|i| 5.0 + a * (2.0 * PI * f0 * i as f64 / fs).sin())
        .collect();
    let (f, p) = welch_psd(&x, fs, seg);
    let df = f[1] - f[0];
    let total: f64 = p.iter().sum::<f64>() * df;
    assert!((total - a * a / 2.0).abs() < 1e-9 * a * a, "{total}");
    let peak = p
        .iter()
        .enumerate()
        .max_by(|x, y| x.1.partial_cmp(y.1).unwrap())
        .unwrap()
        .0;
    assert!((f[peak] - f0).abs() < 1e-9);
    // Seeded white noise of variance 4: the PSD integrates to it within a few per cent.
    let mut rng = SplitMix64::new(7);
    let x: Vec<f64> = (0..65_536).map(|_| 2.0 * rng.normal()).collect();
    let (f, p) = welch_psd(&x, fs, seg);
    let total: f64 = p.iter().sum::<f64>() * (f[1] - f[0]);
    assert!((total - 4.0).abs() < 0.1, "{total}");
}

/// The linearised plant against the time-domain plant it linearises: a standing pantograph
/// (speed 1 µm/s) driven by a sinusoidal hinge torque held over each step; the first harmonic of
/// the contact force is compared with `P(jω) · ZOH_dt(jω) · e^{jω dt}` (the force is read at
/// the end of the step whose torque it pairs with). Measured: relative errors 1e-6 … 4e-4 except
/// near the mid-span antiresonance at 20 Hz (`cargo test --release -p pcs-sim --test analysis
/// linear_plant -- --nocapture` prints the table).
#[test]
fn linear_plant_matches_the_time_domain_plant() {
    use pcs_model::plant::{Plant, PlantParams};
    use pcs_sim::analysis::zoh;
    use std::sync::Arc;
    let cat = Arc::new(small_catenary());
    let span = cat.params().properties.span_m;
    for preset in ["dsa250", "multibody"] {
        let s = Scenario::from_toml_with_overrides(
            None,
            &[("pantograph.preset", format!("\"{preset}\""))],
        )
        .unwrap();
        let dt = s.dt_s();
        let law = s.contact;
        for x in [2.0 * span, 2.5 * span] {
            let pan = build::pantograph(&s).unwrap();
            let plant = Plant::try_new(
                cat.clone(),
                pan.clone(),
                PlantParams {
                    speed_m_s: 1e-6,
                    accel_m_s2: 0.0,
                    start_m: x,
                    dt_s: dt,
                    contact: law,
                },
            )
            .unwrap();
            let pr = PointReceptance::new(&cat, x);
            for f in [1.0, 4.0, 9.0, 20.0] {
                let mut st = plant.initial_state().unwrap();
                let f0 = st.force_n;
                let h = first_harmonic(
                    |u, _| {
                        plant.step(&mut st, u).unwrap();
                        st.force_n - f0
                    },
                    f,
                    dt,
                    1.0,
                    160_000,
                );
                let w = 2.0 * PI * f;
                let p = plant_response(&pantograph_receptance(&pan, w), &law, pr.at(w), w);
                let want = p * zoh(w, dt) * Complex::cis(w * dt);
                let err = (h.gain - want).abs() / want.abs();
                eprintln!(
                    "{preset} x/s={:.2} {f:>4} Hz: |P| sim {:.5} lin {:.5}, phase sim {:7.2}° lin {:7.2}°, rel err {err:.2e} resid {:.1e}",
                    x / span,
                    h.gain.abs(),
                    want.abs(),
                    h.gain.arg().to_degrees(),
                    want.arg().to_degrees(),
                    h.residual
                );
                // 1 % of |P|, or 0.005 N per N m where |P| is small (a lightly damped wire mode
                // still ringing at mid-span near 20 Hz, where |P| ≈ 0.02 against a peak ≈ 1.3).
                let tol = 0.01 * want.abs() + 0.005;
                assert!(
                    (h.gain - want).abs() < tol,
                    "{preset} at x = {x}, {f} Hz: {:?} vs {want:?}",
                    h.gain
                );
            }
        }
    }
}

#[test]
fn nyquist_count_of_an_integrator_with_delay() {
    // L = K e^{−jωτ}/(jω) is closed-loop stable iff K τ < π/2; past it one pair crosses.
    let k = 2.0 * PI * 5.0;
    let f = log_grid(0.01, 500.0, 6000);
    let count = |tau: f64| {
        let l = integrator_with_delay(k, tau, &f);
        nyquist_unstable_poles(&l)
    };
    assert_eq!(count(0.0), Some(0));
    assert_eq!(count(0.02), Some(0)); // K τ = 0.63
    assert_eq!(count(0.045), Some(0)); // K τ = 1.41
    assert_eq!(count(0.055), Some(2)); // K τ = 1.73
                                       // A pure gain: 1 + K stays on the right for K > −1; K < −1 gives one real unstable pole.
    let lag = |g: f64| -> Vec<Complex> {
        f.iter()
            .map(|&fh| Complex::real(g) / Complex::new(1.0, fh / 2.0))
            .collect()
    };
    assert_eq!(nyquist_unstable_poles(&lag(3.0)), Some(0));
    assert_eq!(nyquist_unstable_poles(&lag(-3.0)), Some(1));
}

/// One model's step against its own linearisation (`PantographModel::linearisation`): the
/// model stands in static contact (stiffness kc, damping cc) with a wire at `wire_m`, and is
/// driven either by the wire's height `a sin ωt` or by the hinge torque `a sin ωt`, the
/// amplitude faded in over 2 s (raised cosine, so the free modes are barely excited) and the
/// response fitted after 4 s over an integer number of periods (orthogonality of cos, sin and
/// the constant over whole periods). Returns the measured and the linear `ΔF / input`:
/// `−1 / (1/K̃c + H_hh)` (N/m) for the wire, `H_hu / (1/K̃c + H_hh)` (N per N m) for the torque.
fn linear_against_step(
    p: &Pantograph,
    law: &ContactLaw,
    wire_m: f64,
    dt: f64,
    f_hz: f64,
    amplitude: f64,
    drive_wire: bool,
) -> (Complex, Complex) {
    use pcs_model::contact::Affine;
    let w = 2.0 * PI * f_hz;
    let period = (1.0 / (f_hz * dt)).round() as usize;
    assert!(
        (period as f64 * f_hz * dt - 1.0).abs() < 1e-9,
        "whole steps per period"
    );
    let (fade, settle) = (2.0, (4.0 / dt) as usize);
    // Whole periods over about a second.
    let fit = period * f_hz.ceil() as usize;
    // The input and its rate at time t.
    let input = |t: f64| {
        let (env, env_rate) = if t < fade {
            let x = PI * t / fade;
            (0.5 * (1.0 - x.cos()), 0.5 * x.sin() * PI / fade)
        } else {
            (1.0, 0.0)
        };
        let (sn, cs) = (w * t).sin_cos();
        (
            amplitude * env * sn,
            amplitude * (env_rate * sn + env * w * cs),
        )
    };
    let (mut s, f0) = p.equilibrium(wire_m, 0.0, law).unwrap();
    let (mut c, mut sn) = (0.0, 0.0);
    for k in 0..settle + fit {
        let t1 = (k + 1) as f64 * dt;
        // The wire's end-of-step height and rate; the torque held over the step, sampled at its
        // middle (second order, as the steps themselves).
        let (wire, torque) = if drive_wire {
            let (h, v) = input(t1);
            let a = Affine {
                height0: wire_m + h,
                rate0: v,
                ..Affine::default()
            };
            (a, 0.0)
        } else {
            let a = Affine {
                height0: wire_m,
                ..Affine::default()
            };
            (a, input(t1 - 0.5 * dt).0)
        };
        let f = p.step(&mut s, dt, torque, law, &wire).unwrap();
        if k >= settle {
            let ph = w * t1;
            c += (f - f0) * ph.cos();
            sn += (f - f0) * ph.sin();
        }
    }
    // ΔF ≈ Re(G a e^{jωt}) rotated to a sine input: ΔF = |G| a sin(ωt + arg G).
    let scale = 2.0 / (fit as f64 * amplitude);
    let measured = Complex::new(sn * scale, c * scale);
    let r = receptance(&p.linearisation(), w);
    let kc = Complex::new(law.stiffness, w * law.damping);
    let loop_ = kc.inv() + r.head_m_per_n;
    let linear = if drive_wire {
        -(Complex::real(1.0) / loop_)
    } else {
        r.control_m_per_nm / loop_
    };
    (measured, linear)
}

/// The linearisation each model owns describes the small motions of its own step: for the first
/// preset of each model of the pantograph table (`PantographPreset::MODELS`, each model as the
/// scenario builds it, a new one without an edit here), wire-driven and torque-driven, at 2, 5, 10 and 20 Hz (across the
/// frame, middle and head-on-contact modes), about the static contact with the head at height 0
/// (the multibody frame's working point; a lumped chain is linear). The remaining error is the
/// steps' own: O((ω dt)²) ≈ 1e-5 at 20 Hz and dt = 0.1 ms, plus the multibody frame's geometric
/// nonlinearity at the chosen amplitudes. `cargo test --release -p pcs-sim --test analysis
/// linearisation_of_each_model -- --nocapture` prints the table.
#[test]
fn linearisation_of_each_model_matches_its_own_step() {
    use pcs_sim::scenario::{ActsOn, PantographPreset};
    let dt = 1e-4;
    let law = ContactLaw {
        stiffness: 82_300.0,
        damping: 50.0,
    };
    let mut worst: f64 = 0.0;
    for preset in PantographPreset::MODELS {
        let mut s = Scenario::default();
        s.pantograph.preset = preset;
        s.control.acts_on = ActsOn::Hinge;
        s.solver.dt_s = dt;
        let p = build::pantograph(&s).unwrap();
        // The wire at which the static head height is 0 (a few fixed-point steps).
        let mut wire = 0.0;
        for _ in 0..4 {
            let (st, _) = p.equilibrium(wire, 0.0, &law).unwrap();
            wire -= p.head_height_m(&st);
        }
        let name = preset.name();
        for f_hz in [2.0, 5.0, 10.0, 20.0] {
            for drive_wire in [true, false] {
                let amp = if drive_wire { 2e-5 } else { 0.5 };
                let (sim, lin) = linear_against_step(&p, &law, wire, dt, f_hz, amp, drive_wire);
                let err = (sim - lin).abs() / lin.abs();
                eprintln!(
                    "{name:>9} {:>6} {f_hz:>4} Hz: |G| step {:.6e} linear {:.6e}, phase step \
                     {:8.3}° linear {:8.3}°, rel err {err:.2e}",
                    if drive_wire { "wire" } else { "torque" },
                    sim.abs(),
                    lin.abs(),
                    sim.arg().to_degrees(),
                    lin.arg().to_degrees(),
                );
                worst = worst.max(err);
                assert!(err < 1e-3, "{name} at {f_hz} Hz: {sim:?} vs {lin:?}");
            }
        }
    }
    eprintln!("worst relative error {worst:.2e}");
}

#[test]
fn analysis_on_a_catenary_already_built_is_the_analysis_and_refuses_another_line() {
    use pcs_sim::analysis::{analyze, analyze_on, AnalysisConfig, Position};
    let s = twelve_spans(&[("control.controller", "pid")]);
    let cfg = AnalysisConfig {
        positions: vec![Position::Support, Position::Mid],
        delays_ms: vec![0.0, 10.0],
        points: 30,
        predict_sigma: false,
        simulate: false,
        ..AnalysisConfig::default()
    };
    let alone = analyze(&s, &cfg).unwrap();
    let on = analyze_on(&s, &cfg, build::catenary(&s).unwrap()).unwrap();
    // Debug prints every float to the bit (shortest round-trip form); NaN-safe, unlike ==.
    assert_eq!(format!("{alone:?}"), format!("{on:?}"));
    let mut other = s.clone();
    other.catenary.spans = 13;
    let e = analyze_on(&s, &cfg, build::catenary(&other).unwrap()).unwrap_err();
    assert!(e.to_string().contains("catenary"), "{e}");
}
