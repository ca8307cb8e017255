//! One FMU instance through its safe interface (what every C function calls): parameters
//! validated at initialisation with the parameter, value and range named; steps on the sample
//! grid only; the outputs are the session's; a saved state replays the same bits; the end of
//! the line is a discarded step.

mod common;

use pcsim_fmu::instance::{Instance, Mode, Outcome};
use pcsim_fmu::model::vr;
use std::path::PathBuf;

/// A resources folder holding a short line's scenario.
fn resources(tag: &str) -> PathBuf {
    common::resources(
        tag,
        &[
            ("catenary.spans", "12"),
            ("train.start_m", "17"),
            ("stats.skip_start_spans", "4"),
            ("stats.skip_end_spans", "2"),
        ],
    )
}

fn initialised(tag: &str) -> Instance {
    let mut i = Instance::new("t", Some(resources(tag))).unwrap();
    assert_eq!(i.setup_experiment(0.0), Outcome::Ok);
    assert_eq!(i.enter_initialization(), Outcome::Ok);
    assert_eq!(i.exit_initialization(), Outcome::Ok);
    i
}

fn error_text(o: Outcome) -> String {
    match o {
        Outcome::Error(m) => m,
        o => panic!("expected an error, got {o:?}"),
    }
}

#[test]
fn a_bad_parameter_fails_initialisation_naming_it() {
    let mut i = Instance::new("t", Some(resources("bad"))).unwrap();
    assert_eq!(
        i.get_real(vr::SPEED_KMH).unwrap(),
        200.0,
        "start value from the scenario"
    );
    i.enter_initialization();
    i.set_real(vr::ACTUATOR_DELAY_MS, 2.5).unwrap();
    let m = error_text(i.exit_initialization());
    assert!(m.contains("parameter `actuator_delay_ms` = 2.5"), "{m}");
    assert!(m.contains("multiple"), "{m}");
    assert!(m.contains("control.actuator_delay_ms"), "{m}");
    assert_eq!(i.mode(), Mode::Error);
    // Reset: back to the start values, and a good run.
    assert_eq!(i.reset(), Outcome::Ok);
    assert_eq!(i.get_real(vr::ACTUATOR_DELAY_MS).unwrap(), 0.0);
    i.enter_initialization();
    assert_eq!(i.exit_initialization(), Outcome::Ok);
    // Fixed parameters are refused after initialisation; outputs cannot be set; NaN is refused.
    assert!(i
        .set_real(vr::SPEED_KMH, 100.0)
        .unwrap_err()
        .contains("fixed"));
    assert!(i.set_real(vr::CONTACT_FORCE_N, 1.0).is_err());
    assert!(i
        .set_real(vr::TORQUE_NM, f64::NAN)
        .unwrap_err()
        .contains("finite"));
    assert!(i.get_real(999).unwrap_err().contains("999"));
    assert!(i
        .get_boolean(vr::SPEED_KMH)
        .unwrap_err()
        .contains("not Boolean"));
}

#[test]
fn a_missing_scenario_file_is_named() {
    let e = Instance::new(
        "t",
        Some(std::env::temp_dir().join("pcsim-fmu-no-such-dir")),
    )
    .unwrap_err();
    assert!(
        e.contains("parameter `scenario`") && e.contains("scenario.toml"),
        "{e}"
    );
    let e = Instance::new("t", None).unwrap_err();
    assert!(e.contains("resource location"), "{e}");
}

#[test]
fn steps_follow_the_sample_grid() {
    let mut i = initialised("grid");
    let ts = i.get_real(vr::SAMPLE_TIME_S).unwrap();
    let m = error_text(i.do_step(0.0, 1.5 * ts));
    assert!(m.contains("not a whole positive number"), "{m}");
    let m = error_text(i.do_step(ts, ts));
    assert!(m.contains("the instance is at"), "{m}");
    assert_eq!(i.do_step(0.0, 3.0 * ts), Outcome::Ok);
    assert!((i.time_s() - 3.0 * ts).abs() < 1e-12);
    // The sensor's force is the error plus f0; the true force is the plant's.
    let f0 = i.get_real(vr::TARGET_FORCE_N).unwrap();
    let e = i.get_real(vr::FORCE_ERROR_N).unwrap();
    assert_eq!(i.get_real(vr::CONTACT_FORCE_N).unwrap(), e + f0);
    assert_eq!(
        e,
        i.get_real(vr::CONTACT_FORCE_TRUE_N).unwrap() - f0,
        "no delay, no noise"
    );
}

#[test]
fn a_saved_state_replays_the_same_bits() {
    let mut i = initialised("state");
    let ts = i.get_real(vr::SAMPLE_TIME_S).unwrap();
    let outs = [
        vr::CONTACT_FORCE_TRUE_N,
        vr::CONTACT_FORCE_FILTERED_N,
        vr::HEAD_DISPLACEMENT_M,
        vr::WINDOW_STD_N,
        vr::APPLIED_TORQUE_NM,
    ];
    let mut k = 0u32;
    let mut go = |i: &mut Instance, n: u32, scale: f64| {
        let mut rec = Vec::new();
        for _ in 0..n {
            let e = i.get_real(vr::FORCE_ERROR_N).unwrap();
            i.set_real(vr::TORQUE_NM, -0.2 * scale * e).unwrap();
            assert_eq!(i.do_step(i.time_s(), ts), Outcome::Ok);
            rec.push(outs.map(|v| i.get_real(v).unwrap().to_bits()));
            k += 1;
        }
        rec
    };
    go(&mut i, 300, 1.0);
    let saved = i.save().unwrap();
    let first = go(&mut i, 200, 1.0);
    i.restore(&saved).unwrap();
    let other = go(&mut i, 200, 2.0);
    i.restore(&saved).unwrap();
    let again = go(&mut i, 200, 1.0);
    assert_eq!(first, again);
    assert_ne!(first, other);
}

#[test]
fn the_end_of_the_line_is_a_discarded_step() {
    let mut i = initialised("end");
    let ts = i.get_real(vr::SAMPLE_TIME_S).unwrap();
    let mut last = Outcome::Ok;
    for _ in 0..100_000 {
        last = i.do_step(i.time_s(), 10.0 * ts);
        if last != Outcome::Ok {
            break;
        }
    }
    match last {
        Outcome::Discard(m) => assert!(m.contains("end of the line"), "{m}"),
        o => panic!("{o:?}"),
    }
    assert!(i.end_reached());
    assert!(i.get_integer(vr::WINDOW_SAMPLES).unwrap() > 0);
    assert!(!i.get_boolean(vr::IN_WINDOW).unwrap());
    let m = error_text(i.do_step(i.time_s(), ts));
    assert!(m.contains("no more steps"), "{m}");
}
