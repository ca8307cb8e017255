//! The loop of Fig. 1 on a small, fast plant: bit-identities that the mathematics requires.

mod common;

use pcs_sim::build;
use pcs_sim::run::{run_on, Recording, RunOutput};

use common::twelve_spans as small;

/// A PID with zero gains is the uncontrolled plant, bit for bit.
#[test]
fn zero_gain_pid_is_bit_identical_to_no_control() {
    let none = small(&[]);
    let cat = build::catenary(&none).unwrap();
    let a = run_on(&none, cat.clone(), Recording::Minimal).unwrap();
    let pid0 = small(&[("control.controller", "pid"), ("control.gain_scale", "0")]);
    let b = run_on(&pid0, cat, Recording::Minimal).unwrap();
    assert_eq!(
        a.trace.pantograph.contact_force_n,
        b.trace.pantograph.contact_force_n
    );
    assert_eq!(a.stats.std_n.to_bits(), b.stats.std_n.to_bits());
}

/// For a time-invariant controller and delay lines filled with the static state, a delay in the
/// sensor and the same delay in the actuator give the plant the same input sequence: the plant
/// trajectories are identical (docs/analysis.md).
#[test]
fn sensor_and_actuator_delay_of_same_size_are_identical() {
    for controller in ["pid", "improved-fuzzy-pid"] {
        let s = small(&[
            ("control.controller", controller),
            ("control.gain_scale", "0.3"),
            ("control.sensor_delay_ms", "10"),
        ]);
        let cat = build::catenary(&s).unwrap();
        let a = run_on(&s, cat.clone(), Recording::Minimal).unwrap();
        let t = small(&[
            ("control.controller", controller),
            ("control.gain_scale", "0.3"),
            ("control.actuator_delay_ms", "10"),
        ]);
        let b = run_on(&t, cat.clone(), Recording::Minimal).unwrap();
        assert_eq!(
            a.trace.pantograph.contact_force_n, b.trace.pantograph.contact_force_n,
            "{controller}"
        );
        // ... and different from the undelayed loop (the test can fail).
        let u = small(&[
            ("control.controller", controller),
            ("control.gain_scale", "0.3"),
        ]);
        let c = run_on(&u, cat, Recording::Minimal).unwrap();
        assert_ne!(
            a.trace.pantograph.contact_force_n, c.trace.pantograph.contact_force_n,
            "{controller}"
        );
    }
}

/// Sign: with an uplift below the target, the integral action must raise the mean force towards
/// f0 (a force below target makes the controller raise the head).
#[test]
fn pid_pulls_the_mean_force_towards_the_target() {
    let open = small(&[("pantograph.uplift_n", "90")]);
    let cat = build::catenary(&open).unwrap();
    let a = run_on(&open, cat.clone(), Recording::Full).unwrap();
    let closed = small(&[
        ("pantograph.uplift_n", "90"),
        ("control.controller", "pid"),
        ("control.gain_scale", "0.2"),
    ]);
    let b = run_on(&closed, cat, Recording::Full).unwrap();
    let f0 = open.target_force_n();
    assert!(
        (a.stats.mean_n - 90.0).abs() < 1.0,
        "open-loop mean {}",
        a.stats.mean_n
    );
    assert!(
        b.stats.mean_n > a.stats.mean_n + 5.0 && b.stats.mean_n < f0 + 1.0,
        "closed-loop mean {}",
        b.stats.mean_n
    );
    // The torque it applies is positive (raises the head) on average.
    let mean_torque: f64 = b.trace.pantograph.control_torque_nm.iter().sum::<f64>()
        / b.trace.pantograph.control_torque_nm.len() as f64;
    assert!(mean_torque > 0.0, "{mean_torque}");
}

/// The sensor delay shifts what the controller sees by exactly τs/Ts samples.
#[test]
fn controller_sees_the_force_delayed_by_the_sensor() {
    let s = small(&[
        ("control.controller", "pid"),
        ("control.gain_scale", "0"),
        ("control.sensor_delay_ms", "5"),
    ]);
    let cat = build::catenary(&s).unwrap();
    let r = run_on(&s, cat, Recording::Full).unwrap();
    let f0 = s.target_force_n();
    let sps = s.steps_per_sample();
    // trace row i is the state after step i; the controller input recorded there was sampled at
    // the start of the sample period containing step i, from the force 5 samples earlier.
    let t = &r.trace;
    for k in 10..200 {
        let i = k * sps + 1; // first step after sample k
        let sampled_force = t.pantograph.contact_force_n[(k - 5) * sps];
        assert_eq!(t.controller_input_n[i], sampled_force - f0, "sample {k}");
    }
}

/// `Recording::Trip` (learning trips) makes no reference run for the verdict: the reference
/// ratio is NaN and the growth ratio alone is tested; everything else is the run without the
/// uplift, to the bit.
#[test]
fn a_learning_trip_recording_is_the_same_run_without_a_reference() {
    let (a, b) = one_run_two_recordings(Recording::NoUplift, Recording::Trip);
    assert!(b.max_support_uplift_mm.is_nan());
    assert_eq!(
        a.assessment.growth_ratio.to_bits(),
        b.assessment.growth_ratio.to_bits()
    );
    assert!(a.assessment.reference_growth_ratio.is_finite());
    assert!(b.assessment.reference_growth_ratio.is_nan());
}

/// The small plant's PID run with a sensor delay and noise, recorded in two ways on one
/// catenary, with what every recording of one run shares checked to the bit: the trace, the
/// statistics, the measured statistics and the torque figures.
fn one_run_two_recordings(a: Recording, b: Recording) -> (RunOutput, RunOutput) {
    let s = small(&[
        ("control.controller", "pid"),
        ("control.gain_scale", "0.3"),
        ("control.sensor_delay_ms", "10"),
        ("control.sensor_noise_n", "0.5"),
    ]);
    let cat = build::catenary(&s).unwrap();
    let a = run_on(&s, cat.clone(), a).unwrap();
    let b = run_on(&s, cat, b).unwrap();
    assert_eq!(a.trace, b.trace);
    assert_eq!(format!("{:?}", a.stats), format!("{:?}", b.stats));
    assert_eq!(a.measured, b.measured);
    assert_eq!(
        (a.torque_rms_nm.to_bits(), a.torque_max_nm.to_bits()),
        (b.torque_rms_nm.to_bits(), b.torque_max_nm.to_bits())
    );
    (a, b)
}

/// A completed run whose torque stayed zero is its plant's uncontrolled run: the reference
/// ratio it leaves for the verdicts of later runs on the plant is the one the reference run
/// gives, to the bit (here a PID with zero gains, sensor noise and delays, whose torque is
/// +0.0 throughout, against the reference computed for another scenario of the same plant and
/// window before any such offer).
#[test]
fn a_run_without_torque_leaves_the_reference_its_plant_would_compute() {
    // A speed no other test uses, so that this plant's reference is not cached yet.
    let speed = ("train.speed_kmh", "187.25");
    let controlled = small(&[
        speed,
        ("control.controller", "pid"),
        ("control.gain_scale", "0.3"),
        ("control.sensor_noise_n", "0.5"),
    ]);
    let cat = build::catenary(&controlled).unwrap();
    // The reference computed by a run with torque (nothing offered before it).
    let with_torque = run_on(&controlled, cat.clone(), Recording::Minimal).unwrap();
    assert!(with_torque.torque_max_nm > 0.0);
    let computed = with_torque.assessment.reference_growth_ratio;
    // A zero-torque run of the same plant on another speed's key offers its own ratio; on this
    // plant it equals the computed reference.
    let zero = small(&[
        speed,
        ("control.controller", "pid"),
        ("control.kp", "0"),
        ("control.ki", "0"),
        ("control.kd", "0"),
        ("control.sensor_noise_n", "0.5"),
        ("control.sensor_delay_ms", "10"),
        ("control.actuator_delay_ms", "5"),
    ]);
    let z = run_on(&zero, cat.clone(), Recording::Minimal).unwrap();
    assert_eq!(z.torque_max_nm, 0.0);
    assert_eq!(z.assessment.growth_ratio.to_bits(), computed.to_bits());
    // On a plant not seen before, the offer is what the next run with torque uses.
    let other = ("train.speed_kmh", "187.75");
    let z2 = run_on(
        &small(&[other, ("control.controller", "none")]),
        cat.clone(),
        Recording::Minimal,
    )
    .unwrap();
    let c2 = run_on(
        &small(&[
            other,
            ("control.controller", "pid"),
            ("control.gain_scale", "0.3"),
        ]),
        cat,
        Recording::Minimal,
    )
    .unwrap();
    assert_eq!(
        c2.assessment.reference_growth_ratio.to_bits(),
        z2.assessment.growth_ratio.to_bits()
    );
}

/// `Recording::NoUplift` leaves the support uplift out (NaN) and changes nothing else: the same
/// force, statistics, measured statistics, torque figures and verdict, to the bit.
#[test]
fn a_run_without_the_uplift_is_the_same_run() {
    let (a, b) = one_run_two_recordings(Recording::Minimal, Recording::NoUplift);
    assert!(a.max_support_uplift_mm > 0.0 && b.max_support_uplift_mm.is_nan());
    assert_eq!(a.assessment, b.assessment);
    assert!(a.torque_max_nm > 0.0);
}
