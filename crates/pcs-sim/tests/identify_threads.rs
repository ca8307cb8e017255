//! The DMC step-response identification: it runs its stepped copies on the rayon pool, so the
//! model must not depend on the number of threads (bit for bit) and must be a real response; and
//! what the identified multibody model says about DMC's horizons (docs/control-dmc.md, "DMC on
//! the multibody pantograph").

use pcs_control::dmc::{ControlWeight, DmcParams};
use pcs_sim::identify::{step_response, StepResponse, INSTANTS};
use pcs_sim::scenario::Scenario;

fn identify_on(threads: usize, s: &Scenario) -> StepResponse {
    let plant =
        pcs_sim::build::plant(s, pcs_sim::build::catenary(s).expect("catenary")).expect("plant");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| step_response(s, &plant))
        .expect("identified")
}

/// The default scenario with the multibody pantograph and `dmc`, and its plant.
fn multibody_dmc() -> (Scenario, pcs_model::plant::Plant) {
    let s = Scenario::from_toml_with_overrides(
        None,
        &[
            ("pantograph.preset", "multibody"),
            ("control.controller", "dmc"),
        ],
    )
    .expect("scenario");
    let plant =
        pcs_sim::build::plant(&s, pcs_sim::build::catenary(&s).expect("catenary")).expect("plant");
    (s, plant)
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn one_thread_and_several_threads_identify_the_same_bits() {
    for lag_ms in ["0", "5"] {
        let s = Scenario::from_toml_with_overrides(
            None,
            &[
                ("pantograph.preset", "multibody"),
                ("control.controller", "dmc-fuzzy-pid"),
                ("control.sensor_delay_ms", "2"),
                ("control.actuator_delay_ms", "1"),
                ("control.actuator_time_constant_ms", lag_ms),
                ("control.dmc.identification_steps", "120"),
            ],
        )
        .expect("scenario");
        let one = identify_on(1, &s);
        assert_eq!(one.individual.len(), INSTANTS);
        assert_eq!(one.mean.len(), 120);
        assert!(one.mean[..3].iter().all(|&a| a == 0.0), "delay samples");
        // More torque, more force, once the delay has passed.
        assert!(one.mean[119] > 0.0, "{}", one.mean[119]);
        for threads in [2, 3, 8] {
            let many = identify_on(threads, &s);
            assert_eq!(
                bits(&many.mean),
                bits(&one.mean),
                "{threads} threads, lag {lag_ms}"
            );
            for (a, b) in many.individual.iter().zip(&one.individual) {
                assert_eq!(bits(a), bits(b), "{threads} threads, lag {lag_ms}");
            }
            assert_eq!(bits(&many.instants_m), bits(&one.instants_m));
            assert_eq!(many.delay_samples, 3);
        }
    }
}

/// The divergence of `dmc` on the multibody plant is DMC's, not the plant's: with the identified
/// model as the plant itself (no mismatch, no time variation, no delay error), the default
/// `P = d + 20` diverges for ρ = 0.1 and 1, and `P = d + 150` (beyond the response's peak at
/// 118 samples) is stable and removes the disturbance.
#[test]
fn default_horizon_diverges_on_the_identified_multibody_model_itself() {
    let (s, plant) = multibody_dmc();
    let model = step_response(&s, &plant).expect("identified");
    let peak = (0..model.mean.len())
        .max_by(|&i, &j| model.mean[i].total_cmp(&model.mean[j]))
        .unwrap_or(0);
    assert!(peak > 60, "the response peaks late: sample {}", peak + 1);
    for d in [0, 40] {
        let a = model.with_delay(d).mean;
        for rho in [0.1, 1.0] {
            let mut p = DmcParams::with_defaults(a.clone(), d);
            p.control_weight = ControlWeight::Relative(rho);
            let (u_max, _) = pcs_control::dmc::exact_model_disturbance(p.clone(), 3000).unwrap();
            assert!(
                u_max > 1e5,
                "d {d}, ρ {rho}, P = d + 20: max |u| {u_max:.3e}"
            );
            p.prediction_horizon = d + 150;
            let (u_max, e_end) = pcs_control::dmc::exact_model_disturbance(p, 3000).unwrap();
            // Steady state: −1/a_N ≈ −2.2 N m.
            assert!(
                u_max < 3.0,
                "d {d}, ρ {rho}, P = d + 150: max |u| {u_max:.3e}"
            );
            assert!(
                e_end < 1e-3,
                "d {d}, ρ {rho}, P = d + 150: final |e| {e_end:.3e}"
            );
        }
    }
}

/// Measurement (docs/control-dmc.md): how well the identified mean model predicts the real,
/// time-varying plant open loop. From the steady running at the start of the window, a ±1 N m
/// torque switching sign every 50 ms (seeded) is applied for 3 s; the force change against the
/// unstepped run is compared with the model's prediction `Σ a_{k−j+1} Δu(j)`.
/// `cargo test -p pcs-sim --release --test identify_threads -- --ignored --nocapture`
#[test]
#[ignore]
fn measure_open_loop_prediction_error() {
    let (s, plant) = multibody_dmc();
    let a = step_response(&s, &plant).expect("identified").mean;
    let sps = s.steps_per_sample();
    let mut st = plant.initial_state().expect("state");
    while st.position_m < s.stats_window_m().0 {
        plant.step(&mut st, 0.0).expect("step");
    }
    let mut base = st.clone();
    let mut rng = pcs_model::rng::SplitMix64::new(7);
    let (mut u, mut us) = (0.0, Vec::new());
    let (mut err2, mut resp2) = (0.0, 0.0);
    for k in 0..3000 {
        if k % 50 == 0 {
            u = if rng.normal() > 0.0 { 1.0 } else { -1.0 };
        }
        us.push(u);
        for _ in 0..sps {
            plant.step(&mut st, u).expect("step");
            plant.step(&mut base, 0.0).expect("step");
        }
        let (mut pred, mut prev) = (0.0, 0.0);
        for (j, &uj) in us.iter().enumerate() {
            pred += a[(k - j).min(a.len() - 1)] * (uj - prev);
            prev = uj;
        }
        let resp = st.force_n - base.force_n;
        if k >= 200 {
            err2 += (resp - pred) * (resp - pred);
            resp2 += resp * resp;
        }
    }
    let n = 2800.0;
    println!(
        "rms response {:.3} N, rms model error {:.3} N ({:.0} %)",
        (resp2 / n).sqrt(),
        (err2 / n).sqrt(),
        (err2 / resp2).sqrt() * 100.0
    );
}
