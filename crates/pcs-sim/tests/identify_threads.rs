//! The DMC step-response identification runs its stepped copies on the rayon pool: the model must
//! not depend on the number of threads (bit for bit), and must be a real response, not empty.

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
