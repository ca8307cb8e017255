//! Validation of DMC (paper Eqs. 8–14) and DMC-Fuzzy-PID (Fig. 12) on a known
//! first-order-plus-dead-time (FOPDT) discrete plant `y(k+1) = a y(k) + b u(k − d)`, whose exact
//! step response is `a_i = 0` for `i ≤ d` and `a_i = b (1 − a^{i−d}) / (1 − a)` for `i > d`.

use pcs_control::dmc::{ControlWeight, Dmc, DmcParams};
use pcs_control::{ControlError, ControlInput, Controller};

mod common;
use common::allocations;
#[path = "../src/test_rng.rs"]
mod test_rng;

const A: f64 = 0.9;
const B: f64 = 0.5;
const D: usize = 5;
/// Model horizon: `a^{N−d}` ≈ 1e-18, so truncating the model at `N` is exact to round-off.
const N: usize = 400;

/// Exact step response of the FOPDT plant with delay `d`.
fn fopdt_step(a: f64, b: f64, d: usize, n: usize) -> Vec<f64> {
    (1..=n)
        .map(|i| {
            if i <= d {
                0.0
            } else {
                b * (1.0 - a.powi((i - d) as i32)) / (1.0 - a)
            }
        })
        .collect()
}

/// `y(k+1) = a y(k) + b u(k − d)`, at rest at zero.
struct Fopdt {
    a: f64,
    b: f64,
    y: f64,
    /// Past inputs `u(k−1) … u(k−d)` as a queue; `u(k−d)` is at the front.
    past: std::collections::VecDeque<f64>,
}

impl Fopdt {
    fn new(a: f64, b: f64, d: usize) -> Self {
        Fopdt {
            a,
            b,
            y: 0.0,
            past: {
                // Room for the push before the pop in `advance`: no reallocation later.
                let mut q = std::collections::VecDeque::with_capacity(d + 1);
                q.resize(d, 0.0);
                q
            },
        }
    }
    /// Applies `u(k)` and advances to `k + 1`; returns `y(k+1)`.
    fn advance(&mut self, u: f64) -> f64 {
        self.past.push_back(u);
        let delayed = self.past.pop_front().unwrap();
        self.y = self.a * self.y + self.b * delayed;
        self.y
    }
}

fn exact_dmc() -> Dmc {
    Dmc::try_new(DmcParams::with_defaults(fopdt_step(A, B, D, N), D)).unwrap()
}

/// Closed loop: reference `w(k)`, output disturbance `dist(k)` added to the measurement.
/// Returns the errors `e(k) = y(k) + dist(k) − w(k)` and the outputs `u(k)`.
fn run(
    c: &mut dyn Controller,
    steps: usize,
    w: impl Fn(usize) -> f64,
    dist: impl Fn(usize) -> f64,
) -> (Vec<f64>, Vec<f64>) {
    let mut plant = Fopdt::new(A, B, D);
    let (mut es, mut us) = (Vec::new(), Vec::new());
    for k in 0..steps {
        let e = plant.y + dist(k) - w(k);
        let u = c.step(&ControlInput::error(e));
        es.push(e);
        us.push(u);
        plant.advance(u);
    }
    (es, us)
}

#[test]
fn dmc_tracks_set_point_step_without_offset() {
    let mut dmc = exact_dmc();
    // A unit set-point step at k = 0 is a step of −1 in the error the controller sees.
    let (es, _) = run(&mut dmc, 300, |_| 1.0, |_| 0.0);
    assert_eq!(es[0], -1.0);
    let tail = es[250..].iter().fold(0.0_f64, |m, e| m.max(e.abs()));
    assert!(tail < 1e-9, "steady-state error {tail:e}");
    // The delay is respected: nothing can move before k = d + 1.
    assert!(es[..=D].iter().all(|&e| e == -1.0));
}

#[test]
fn one_step_prediction_equals_plant_output_with_exact_model() {
    // Open loop with a deterministic, non-trivial input sequence and no disturbance: the
    // one-step prediction ỹ(k+1|k) must be the plant's y(k+1) and the prediction error zero.
    let mut dmc = exact_dmc();
    let mut plant = Fopdt::new(A, B, D);
    for k in 0..600 {
        dmc.correct(plant.y);
        assert!(dmc.prediction_error().abs() < 1e-12, "k = {k}");
        let u = ((k as f64) * 0.37).sin() + if k % 50 < 25 { 1.0 } else { -0.5 };
        dmc.notify_applied(u);
        let predicted = dmc.predicted(1);
        // The d-step-ahead prediction cannot depend on u(k): check it against the plant too.
        let y_next = plant.advance(u);
        assert!(
            (predicted - y_next).abs() < 1e-12,
            "k = {k}: {predicted} vs {y_next}"
        );
    }
}

#[test]
fn closed_loop_prediction_is_exact_after_the_set_point_step() {
    let mut dmc = exact_dmc();
    let mut plant = Fopdt::new(A, B, D);
    for k in 0..300 {
        let e = plant.y - 1.0;
        dmc.step(&ControlInput::error(e));
        let eps = dmc.prediction_error();
        if k == 0 {
            assert_eq!(eps, -1.0);
        } else {
            assert!(eps.abs() < 1e-12, "k = {k}: {eps:e}");
        }
        let predicted = dmc.predicted(1);
        let e_next = plant.advance(dmc.output()) - 1.0;
        assert!((predicted - e_next).abs() < 1e-12, "k = {k}");
    }
}

#[test]
fn dmc_rejects_constant_output_disturbance() {
    let mut dmc = exact_dmc();
    let (es, _) = run(&mut dmc, 400, |_| 0.0, |k| if k >= 50 { 2.0 } else { 0.0 });
    assert!(es[..50].iter().all(|&e| e == 0.0));
    assert_eq!(es[50], 2.0);
    let tail = es[350..].iter().fold(0.0_f64, |m, e| m.max(e.abs()));
    assert!(tail < 1e-9, "residual {tail:e}");
}

#[test]
fn positive_error_gives_negative_first_move() {
    let mut dmc = exact_dmc();
    let u = dmc.step(&ControlInput::error(3.0));
    assert!(u < 0.0, "u = {u}");
    let mut dmc = exact_dmc();
    assert!(dmc.step(&ControlInput::error(-3.0)) > 0.0);
}

fn base() -> DmcParams {
    DmcParams {
        step_response: fopdt_step(A, B, D, 50),
        prediction_horizon: 20,
        control_horizon: 3,
        control_weight: ControlWeight::Uniform(0.1),
        delay_samples: D,
        error_weights: None,
        output_limit_nm: None,
    }
}

fn err_name(p: DmcParams) -> String {
    match Dmc::try_new(p) {
        Err(ControlError::OutOfRange { name, value, range }) => {
            assert!(!value.is_empty() && !range.is_empty());
            name
        }
        Ok(_) => panic!("accepted invalid parameters"),
    }
}

#[test]
fn invalid_parameters_are_named_errors() {
    assert!(Dmc::try_new(base()).is_ok());
    type Edit = Box<dyn Fn(&mut DmcParams)>;
    let cases: Vec<(&str, Edit)> = vec![
        (
            "control.dmc.prediction_horizon",
            Box::new(|p| p.prediction_horizon = D),
        ),
        (
            "control.dmc.prediction_horizon",
            Box::new(|p| p.prediction_horizon = 51),
        ),
        (
            "control.dmc.control_horizon",
            Box::new(|p| p.control_horizon = 21),
        ),
        (
            "control.dmc.control_horizon",
            Box::new(|p| p.control_horizon = 0),
        ),
        (
            "control.dmc.step_response",
            Box::new(|p| p.step_response.clear()),
        ),
        (
            "control.dmc.step_response[7]",
            Box::new(|p| p.step_response[7] = f64::NAN),
        ),
        (
            "control.dmc.step_response",
            Box::new(|p| p.step_response.fill(0.0)),
        ),
        (
            "control.dmc.error_weights",
            Box::new(|p| p.error_weights = Some(vec![1.0; 49])),
        ),
        (
            "control.dmc.error_weights[3]",
            Box::new(|p| {
                let mut h = vec![1.0; 50];
                h[3] = f64::INFINITY;
                p.error_weights = Some(h)
            }),
        ),
        (
            "control.dmc.control_weight",
            Box::new(|p| p.control_weight = ControlWeight::Uniform(-1.0)),
        ),
        (
            "control.dmc.control_weight",
            Box::new(|p| p.control_weight = ControlWeight::Relative(f64::NAN)),
        ),
        (
            "control.dmc.control_weight",
            Box::new(|p| p.control_weight = ControlWeight::PerMove(vec![1.0; 2])),
        ),
        (
            "control.dmc.control_weight[1]",
            Box::new(|p| p.control_weight = ControlWeight::PerMove(vec![1.0, -0.5, 1.0])),
        ),
        (
            "control.dmc.output_limit_nm",
            Box::new(|p| p.output_limit_nm = Some(0.0)),
        ),
        // Singular AᵀQA + R: r = 0 and M > P − delay leaves the last move without any weighted
        // effect on the horizon.
        (
            "control.dmc.control_weight",
            Box::new(|p| {
                p.control_weight = ControlWeight::Uniform(0.0);
                p.prediction_horizon = 7;
                p.control_horizon = 3;
            }),
        ),
    ];
    for (want, edit) in cases {
        let mut p = base();
        edit(&mut p);
        assert_eq!(err_name(p), want);
    }
    // M = P − delay with r = 0 is regular (square, triangular QA block).
    let mut p = base();
    p.control_weight = ControlWeight::Uniform(0.0);
    p.prediction_horizon = 8;
    p.control_horizon = 3;
    assert!(Dmc::try_new(p).is_ok());
}

#[test]
fn defaults_follow_the_documented_rule() {
    let p = DmcParams::with_defaults(fopdt_step(A, B, D, N), D);
    assert_eq!((p.prediction_horizon, p.control_horizon), (D + 20, 5));
    assert_eq!(p.control_weight, ControlWeight::Relative(0.1));
    assert_eq!(p.error_weights, None);
    // A short model caps P at N and M at P − delay.
    let p = DmcParams::with_defaults(fopdt_step(A, B, D, 8), D);
    assert_eq!((p.prediction_horizon, p.control_horizon), (8, 3));
    assert!(Dmc::try_new(p).is_ok());
}

/// Step-response quality of the FOPDT loop for several relative control weights ρ, printed for
/// the docs. Run: `cargo test -p pcs-control --release --test dmc -- --ignored --nocapture`.
#[test]
#[ignore]
fn measure_relative_weight() {
    println!("rho | plant gain / model gain | plant delay | overshoot | 2% settling (samples) | max |du|");
    for rho in [0.0, 0.01, 0.1, 1.0] {
        for (gain_factor, delay) in [(1.0, D), (1.5, D), (0.5, D), (1.0, D + 1), (1.0, D - 1)] {
            let mut p = DmcParams::with_defaults(fopdt_step(A, B, D, N), D);
            p.control_weight = ControlWeight::Relative(rho);
            let mut dmc = Dmc::try_new(p).unwrap();
            let mut plant = Fopdt::new(A, B * gain_factor, delay);
            let mut ys = Vec::new();
            let mut u_prev = 0.0_f64;
            let mut max_du = 0.0_f64;
            for _ in 0..400 {
                let u = dmc.step(&ControlInput::error(plant.y - 1.0));
                max_du = max_du.max((u - u_prev).abs());
                u_prev = u;
                ys.push(plant.advance(u));
            }
            let over = ys.iter().fold(0.0_f64, |m, &y| m.max(y - 1.0));
            let settle = ys
                .iter()
                .rposition(|y| (y - 1.0).abs() > 0.02)
                .map_or(0, |i| i + 2);
            println!("{rho} | {gain_factor} | {delay} | {over:.3} | {settle} | {max_du:.3}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// DMC-Fuzzy-PID
// ---------------------------------------------------------------------------------------------

mod dmc_fuzzy {
    use super::*;
    use pcs_control::dmc_fuzzy::{DmcFuzzyPid, DmcFuzzyWiring};
    use pcs_control::fuzzy::{FuzzyPid, FuzzyPidConfig};

    /// 1 kHz sampling.
    const TS: f64 = 1e-3;
    /// Plant time constant ≈ 100 ms, steady-state gain 1 N per N m.
    const FA: f64 = 0.99;
    const FB: f64 = 0.01;
    /// 20 ms of loop delay, as in the paper's §4.3.
    const FD: usize = 20;
    /// `0.99^(3000−20)` ≈ 1e-13: the truncated model is exact to round-off.
    const FN: usize = 3000;

    fn params(d: usize) -> DmcParams {
        DmcParams::with_defaults(fopdt_step(FA, FB, d, FN), d)
    }

    /// Closed loop on `y(k+1) = FA y(k) + FB u(k − d)`; returns `(e, u)` per sample.
    fn run_loop(
        c: &mut dyn Controller,
        d: usize,
        steps: usize,
        w: f64,
        dist: impl Fn(usize) -> f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let mut plant = Fopdt::new(FA, FB, d);
        let (mut es, mut us) = (Vec::with_capacity(steps), Vec::with_capacity(steps));
        for k in 0..steps {
            let e = plant.y + dist(k) - w;
            let u = c.step(&ControlInput {
                error_n: e,
                time_s: k as f64 * TS,
                position_m: 0.0,
            });
            es.push(e);
            us.push(u);
            plant.advance(u);
        }
        (es, us)
    }

    fn max_abs(x: &[f64]) -> f64 {
        x.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
    }

    #[test]
    fn predicted_error_wiring_is_the_delay_free_loop_shifted() {
        // Smith-predictor property: with an exact model and h = 1, wiring (a) on the delayed
        // plant applies the same torque sequence as the fuzzy PID on the delay-free plant, and
        // its error is the delay-free error `d` samples later. A set-point step at k = 0 and an
        // output disturbance from k0 on, both seen by both loops at the same instant.
        let k0 = 1500;
        let dist = |k: usize| if k >= k0 { 2.0 } else { 0.0 };
        let mut a = DmcFuzzyPid::try_new(
            params(FD),
            FuzzyPidConfig::improved(),
            DmcFuzzyWiring::PredictedError,
            TS,
        )
        .unwrap();
        let mut free = FuzzyPid::try_new(FuzzyPidConfig::improved(), TS).unwrap();
        let steps = 3000;
        let (e_a, u_a) = run_loop(&mut a, FD, steps + FD, 1.0, dist);
        let (e_f, u_f) = run_loop(&mut free, 0, steps, 1.0, dist);
        let u_scale = max_abs(&u_f);
        assert!(u_scale > 0.1, "the test must excite the loop");
        for k in 0..steps {
            assert!(
                (u_a[k] - u_f[k]).abs() <= 1e-9 * u_scale,
                "u at k = {k}: {} vs {}",
                u_a[k],
                u_f[k]
            );
            // The disturbance reaches the delayed measurement at k0, d samples "early" on the
            // shifted time axis: skip that window.
            if !(k0 - FD..k0).contains(&k) {
                assert!(
                    (e_a[k + FD] - e_f[k]).abs() <= 1e-9,
                    "e at k = {k}: {} vs {}",
                    e_a[k + FD],
                    e_f[k]
                );
            }
        }
    }

    /// Runs `wiring` on the delayed plant with an output disturbance of 2 N from k = 500 and
    /// checks that it stays bounded and removes the disturbance.
    fn removes_disturbance(wiring: DmcFuzzyWiring, cfg: FuzzyPidConfig) {
        let mut c = DmcFuzzyPid::try_new(params(FD), cfg, wiring, TS).unwrap();
        let (es, us) = run_loop(&mut c, FD, 8000, 0.0, |k| if k >= 500 { 2.0 } else { 0.0 });
        assert!(es.iter().chain(&us).all(|v| v.is_finite()), "{wiring:?}");
        let peak = max_abs(&es);
        assert!(peak <= 2.0 + 1e-12, "{wiring:?}: peak error {peak}");
        let tail = max_abs(&es[7000..]);
        assert!(tail < 1e-3, "{wiring:?}: residual error {tail:e}");
        // The disturbance pushes the force up: the torque must settle at −2 N m (steady-state
        // plant gain 1 N per N m).
        assert!(
            (us[7999] + 2.0).abs() < 1e-2,
            "{wiring:?}: u = {}",
            us[7999]
        );
        assert!(c.gains().is_some());
        c.reset();
        assert_eq!(c.dmc().output(), 0.0);
        assert_eq!(c.fuzzy_input(), 0.0);
    }

    #[test]
    fn predicted_error_wiring_removes_a_step_disturbance() {
        removes_disturbance(DmcFuzzyWiring::PredictedError, FuzzyPidConfig::improved());
    }

    #[test]
    fn dmc_plus_correction_wiring_removes_a_step_disturbance() {
        removes_disturbance(
            DmcFuzzyWiring::DmcPlusCorrection,
            FuzzyPidConfig::improved(),
        );
    }

    #[test]
    fn literal_wiring_removes_a_step_disturbance_with_small_gains() {
        // The fuzzy PID turns DMC's incremental move into an absolute torque, so the loop needs
        // Kp·a_N well below 1 (here Kp ≤ 1.3·3.7·0.1 ≈ 0.48 N m/N, a_N = 1 N/(N m)).
        let cfg = FuzzyPidConfig {
            gain_scale: 0.1,
            ..FuzzyPidConfig::improved()
        };
        removes_disturbance(DmcFuzzyWiring::Literal, cfg);
    }

    #[test]
    fn literal_wiring_with_paper_gains_diverges_on_unit_gain_plant() {
        // Pins the limitation stated in the docs: Kp·a_N ≈ 3.7 makes the literal reading unstable.
        let mut c = DmcFuzzyPid::try_new(
            params(FD),
            FuzzyPidConfig::improved(),
            DmcFuzzyWiring::Literal,
            TS,
        )
        .unwrap();
        let (es, _) = run_loop(&mut c, FD, 2000, 0.0, |k| if k >= 500 { 2.0 } else { 0.0 });
        assert!(es.iter().any(|e| e.is_nan() || e.abs() >= 1e3));
    }

    #[test]
    fn predicted_error_wiring_survives_a_delay_that_destabilises_the_fuzzy_pid() {
        // Plant gain 5 N/(N m): the fuzzy PID on the measured error with 20 ms of delay
        // oscillates with growing amplitude, the Smith-predictor wiring does not.
        let b = 5.0 * FB;
        let dmc = DmcParams::with_defaults(fopdt_step(FA, b, FD, FN), FD);
        let cfg = FuzzyPidConfig::improved();
        let dist = |k: usize| if k >= 100 { 2.0 } else { 0.0 };
        let run = |c: &mut dyn Controller| {
            let mut plant = Fopdt::new(FA, b, FD);
            let mut es = Vec::new();
            for k in 0..4000 {
                let e = plant.y + dist(k);
                let u = c.step(&ControlInput::error(e));
                es.push(e);
                plant.advance(u);
            }
            es
        };
        let e_fuzzy = run(&mut FuzzyPid::try_new(cfg, TS).unwrap());
        let e_a =
            run(&mut DmcFuzzyPid::try_new(dmc, cfg, DmcFuzzyWiring::PredictedError, TS).unwrap());
        assert!(
            max_abs(&e_fuzzy[3000..]) > 2.0,
            "fuzzy PID alone should not settle"
        );
        assert!(max_abs(&e_a[3000..]) < 1e-3);
    }

    #[test]
    fn updates_allocate_nothing() {
        let mut ctrls: Vec<Box<dyn Controller>> = vec![Box::new(Dmc::try_new(params(FD)).unwrap())];
        for wiring in [
            DmcFuzzyWiring::PredictedError,
            DmcFuzzyWiring::DmcPlusCorrection,
            DmcFuzzyWiring::Literal,
        ] {
            let cfg = FuzzyPidConfig {
                gain_scale: 0.1,
                ..FuzzyPidConfig::improved()
            };
            ctrls.push(Box::new(
                DmcFuzzyPid::try_new(params(FD), cfg, wiring, TS).unwrap(),
            ));
        }
        for c in &mut ctrls {
            let (mut plant, mut acc) = (Fopdt::new(FA, FB, FD), 0.0);
            let before = allocations();
            for k in 0..500 {
                let u = c.step(&ControlInput::error(
                    plant.y + if k > 10 { 2.0 } else { 0.0 },
                ));
                acc += u;
                plant.advance(u);
            }
            assert_eq!(allocations(), before, "allocated in step");
            assert!(acc.is_finite());
        }
    }

    /// Cost of one update, printed for the docs. Run:
    /// `cargo test -p pcs-control --release --test dmc -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn measure_update_cost() {
        for n in [200, 1000, 3000] {
            let dmc = || DmcParams::with_defaults(fopdt_step(FA, FB, FD, n), FD);
            let mut ctrls: Vec<(&str, Box<dyn Controller>)> = vec![
                ("Dmc", Box::new(Dmc::try_new(dmc()).unwrap())),
                (
                    "DmcFuzzyPid(PredictedError)",
                    Box::new(
                        DmcFuzzyPid::try_new(
                            dmc(),
                            FuzzyPidConfig::improved(),
                            DmcFuzzyWiring::PredictedError,
                            TS,
                        )
                        .unwrap(),
                    ),
                ),
                (
                    "FuzzyPid alone",
                    Box::new(FuzzyPid::try_new(FuzzyPidConfig::improved(), TS).unwrap()),
                ),
            ];
            for (name, c) in &mut ctrls {
                let steps = 200_000;
                let t = std::time::Instant::now();
                let mut acc = 0.0;
                for k in 0..steps {
                    acc += c.step(&ControlInput::error(((k % 97) as f64 - 48.0) * 0.1));
                }
                let ns = t.elapsed().as_nanos() as f64 / steps as f64;
                println!("N = {n}: {name}: {ns:.0} ns/update (checksum {acc:.3e})");
            }
        }
    }

    #[test]
    fn wiring_default_is_predicted_error() {
        assert_eq!(DmcFuzzyWiring::default(), DmcFuzzyWiring::PredictedError);
    }
}

/// The textbook form of Eqs. (8), (13) and (14), written out with a plain vector: correction of
/// every element, physical shift, then the move's effect, three passes. Used to check the ring
/// buffer with the fused pass of [`Dmc`] bit for bit.
mod textbook {
    pub struct Predictor {
        pub a: Vec<f64>,
        pub h: Vec<f64>,
        pub gain: Vec<f64>,
        pub pred: Vec<f64>,
        pub current: f64,
        pub u: f64,
    }

    impl Predictor {
        pub fn correct(&mut self, y: f64) -> f64 {
            let n = self.pred.len();
            let eps = y - self.pred[0];
            self.current = self.pred[0] + self.h[0] * eps;
            let cor: Vec<f64> = (0..n).map(|i| self.pred[i] + self.h[i] * eps).collect();
            // S: shift by one, the last element repeated.
            for i in 0..n {
                self.pred[i] = cor[(i + 1).min(n - 1)];
            }
            eps
        }
        pub fn optimal_move(&self) -> f64 {
            -self
                .gain
                .iter()
                .zip(&self.pred)
                .map(|(d, y)| d * y)
                .sum::<f64>()
        }
        pub fn commit(&mut self, du: f64) {
            self.u += du;
            for (y, a) in self.pred.iter_mut().zip(&self.a) {
                *y += a * du;
            }
        }
        pub fn predicted(&self, i: usize) -> f64 {
            if i == 0 {
                self.current
            } else {
                self.pred[i.min(self.pred.len()) - 1]
            }
        }
    }
}

#[test]
fn ring_buffer_with_fused_pass_equals_the_textbook_form_bit_for_bit() {
    let mut rnd = test_rng::uniform(0x2545_f491_4f6c_dd1d);
    let (n, d) = (97, 6);
    let a = fopdt_step(0.97, 0.05, d, n);
    let h_random: Vec<f64> = (0..n).map(|_| 0.5 + rnd()).collect();
    for h in [
        None,
        Some(pcs_control::dmc::error_weights_alpha(n, 0.6)),
        Some(h_random),
    ] {
        let mut p = DmcParams::with_defaults(a.clone(), d);
        p.error_weights = h.clone();
        let mut dmc = Dmc::try_new(p).unwrap();
        let mut tb = textbook::Predictor {
            a: a.clone(),
            h: h.clone().unwrap_or(vec![1.0; n]),
            gain: dmc.gain_row().to_vec(),
            pred: vec![0.0; n],
            current: 0.0,
            u: 0.0,
        };
        let same = |x: f64, y: f64, what: &str, k: usize| {
            assert_eq!(x.to_bits(), y.to_bits(), "{what} at sample {k}: {x} vs {y}");
        };
        for k in 0..3 * n {
            let y = 40.0 * (rnd() - 0.5);
            same(dmc.correct(y), tb.correct(y), "prediction error", k);
            // A second correction without a move in between (the pending one is applied first).
            if k % 37 == 5 {
                same(
                    dmc.correct(y + 1.0),
                    tb.correct(y + 1.0),
                    "2nd correction",
                    k,
                );
            }
            for i in [0, 1, 2, d, d + 1, n / 2, n - 1, n, n + 5] {
                same(dmc.predicted(i), tb.predicted(i), "free prediction", k);
            }
            let mv = dmc.optimal_move();
            same(mv, tb.optimal_move(), "optimal move", k);
            let applied = mv * (0.5 + rnd());
            dmc.commit(applied);
            tb.commit(applied);
            if k % 11 == 3 {
                // A second move in the same sample (notify_applied after commit).
                let u = dmc.output() + rnd() - 0.5;
                dmc.notify_applied(u);
                tb.commit(u - tb.u);
            }
            for i in [1, d + 1, n - 1, n] {
                same(dmc.predicted(i), tb.predicted(i), "prediction", k);
            }
            same(dmc.output(), tb.u, "output", k);
        }
    }
}

/// Unit-gain step response `a_1 … a_n` of a discrete plant that rises slowly and rings, like the
/// multibody pantograph's (docs/control-dmc.md): `lags` first-order lags `(1 − p)/(z − p)` with
/// `p = e^{−1/τ}` (τ in samples) in series with a second-order resonance of `f` cycles per
/// sample and damping ratio `zeta` (poles `r e^{±jθ}`, `r = e^{−ζω}`, `θ = ω√(1 − ζ²)`,
/// `ω = 2πf`, unit DC gain), after `d` samples of delay; computed by running the recursion on a
/// unit step.
fn slow_ringing_step(tau: f64, lags: usize, f: f64, zeta: f64, d: usize, n: usize) -> Vec<f64> {
    let p = (-1.0 / tau).exp();
    let w = 2.0 * std::f64::consts::PI * f;
    let r = (-zeta * w).exp();
    let th = w * (1.0 - zeta * zeta).sqrt();
    let (a1, a2) = (2.0 * r * th.cos(), -r * r);
    let g = 1.0 - a1 - a2;
    let mut x = vec![0.0; lags];
    let (mut q1, mut q2) = (0.0, 0.0);
    let mut out = vec![0.0; n];
    for o in out.iter_mut().skip(d) {
        let mut inp = 1.0;
        for xi in x.iter_mut() {
            // y(k+1) = p y(k) + (1 − p) u(k): the output after this sample.
            *xi = p * *xi + (1.0 - p) * inp;
            inp = *xi;
        }
        let q = a1 * q1 + a2 * q2 + g * inp;
        q2 = q1;
        q1 = q;
        *o = q;
    }
    out
}

/// Why the default horizon `P = d + 20` diverges on the multibody pantograph
/// (docs/control-dmc.md, "DMC on the multibody pantograph"): its step response starts like a
/// high-order lag (`a_20` is 4 % of `a_N`) and peaks only after 118 samples. On a plant of that
/// shape (three lags of 15 samples and a 4.3 Hz resonance at 1 kHz: `a_20` is 0.3 % of the final
/// value, the peak at 163 samples), with the *exact* model, so with no mismatch, no time
/// variation and no delay error, DMC diverges with `P = d + 20` for every R from ρ = 0.1 to 100,
/// and is stable once the prediction horizon covers the rise (`P = d + 150`), for the same R.
#[test]
fn short_prediction_horizon_diverges_on_a_slowly_rising_plant_even_with_the_exact_model() {
    for d in [0, 10] {
        let model = slow_ringing_step(15.0, 3, 4.3e-3, 0.15, d, 1200);
        assert!(model[d + 19] < 0.01 && model[d] > 0.0);
        for rho in [0.1, 1.0, 10.0, 100.0] {
            let mut p = DmcParams::with_defaults(model.clone(), d);
            assert_eq!(p.prediction_horizon, d + 20);
            p.control_weight = ControlWeight::Relative(rho);
            let (u_max, _) = pcs_control::dmc::exact_model_disturbance(p.clone(), 3000).unwrap();
            assert!(
                u_max > 1e5,
                "d {d}, ρ {rho}: max |u| {u_max:.3e} should diverge"
            );
            p.prediction_horizon = d + 150;
            let (u_max, e_end) = pcs_control::dmc::exact_model_disturbance(p, 3000).unwrap();
            // The steady-state torque is −1 N m (unit gain); a bounded overshoot is allowed.
            assert!(
                u_max < 1.5,
                "d {d}, ρ {rho}, P = d + 150: max |u| {u_max:.3e}"
            );
            assert!(
                e_end < 1e-4,
                "d {d}, ρ {rho}, P = d + 150: final |e| {e_end:.3e}"
            );
        }
    }
}
