//! Helpers shared by several test files (each includes this module with `mod common;`) and the
//! growth test's validation example.

use pcs_model::catenary::Catenary;
use pcs_sim::run::{self, Recording, RunOutput};
use pcs_sim::scenario::{ControllerKind, PantographPreset, Scenario};
use std::sync::Arc;

/// A small, fast plant shared by the repetitive/ILC tests: the lumped dsa250 with the force on
/// its lower frame, 40 spans of 8.5 m with joints every 8.5 m too (so the pattern repeats every
/// span), a coarse mesh (4 elements per span) and a 200 N m torque limit; the train starts at
/// 17 m and the window skips 28 spans at the start and 4 at the end. `sets` are further
/// `--set` overrides.
#[allow(dead_code)]
pub fn small(sets: &[(&str, &str)]) -> Scenario {
    let mut v = vec![
        ("pantograph.preset", "dsa250"),
        ("control.acts_on", "lower-frame"),
        ("catenary.joint_spacing_m", "8.5"),
        ("catenary.spans", "40"),
        ("train.start_m", "17"),
        ("stats.skip_start_spans", "28"),
        ("stats.skip_end_spans", "4"),
        ("solver.elements_per_span", "4"),
        ("control.torque_limit_nm", "200"),
    ];
    v.extend_from_slice(sets);
    Scenario::from_toml_with_overrides(None, &v).unwrap()
}

/// A 12-span line of 1.5 s from 17 m, statistics over spans 5–10, with the default plant;
/// `sets` are further `--set` overrides.
#[allow(dead_code)]
pub fn twelve_spans(sets: &[(&str, &str)]) -> Scenario {
    let mut v = vec![
        ("catenary.spans", "12"),
        ("train.start_m", "17"),
        ("stats.skip_start_spans", "4"),
        ("stats.skip_end_spans", "2"),
    ];
    v.extend_from_slice(sets);
    Scenario::from_toml_with_overrides(None, &v).expect("valid small scenario")
}

/// The default line with a pantograph, controller, gain scale and sensor delay (the cases of
/// the growth test's validation, in its test and its example).
#[allow(dead_code)]
pub fn on_default_line(
    p: PantographPreset,
    k: ControllerKind,
    gain: f64,
    delay_ms: f64,
) -> Scenario {
    let mut s = Scenario::default();
    s.pantograph.preset = p;
    s.control.controller = k;
    s.control.gain_scale = gain;
    s.control.sensor_delay_ms = delay_ms;
    s.validate().expect("valid case");
    s
}

/// The run of `s` on `cat` without control (everything else as `s`).
#[allow(dead_code)]
pub fn uncontrolled(s: &Scenario, cat: Arc<Catenary>) -> RunOutput {
    let mut none = s.clone();
    none.control.controller = ControllerKind::None;
    run::run_on(&none, cat, Recording::Minimal).unwrap()
}

/// Prints the σ of `none` and of the learning controller's run `learned` (named `what`) on
/// [`small`] at 20 + 20 ms and asserts that it learned: σ below 85 % of no control's (a
/// controller that does not learn stays at 100 %), no contact loss, the 200 N m limit held.
#[allow(dead_code)]
pub fn assert_learns_on_small(what: &str, none: &RunOutput, learned: &RunOutput) {
    eprintln!(
        "small plant 20+20 ms: none σ {:.3} N, {what} σ {:.3} N, max torque {:.1} N m",
        none.stats.std_n, learned.stats.std_n, learned.torque_max_nm
    );
    assert_eq!(learned.stats.contact_loss_pct, 0.0);
    assert!(learned.stats.std_n < 0.85 * none.stats.std_n);
    assert!(learned.torque_max_nm <= 200.0 + 1e-9);
}

/// A fresh, empty scratch directory `<temp>/pcs-sim-<test file>-<pid>-<name>` (the test file's
/// name as its crate name, e.g. `scenario`).
#[allow(dead_code)]
pub fn scratch(name: &str) -> std::path::PathBuf {
    let test = env!("CARGO_CRATE_NAME");
    let d = std::env::temp_dir().join(format!("pcs-sim-{test}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// The run of `s` on its own catenary with the default models, recording `rec`.
#[allow(dead_code)]
pub fn run(s: &Scenario, rec: Recording) -> RunOutput {
    let cat = pcs_sim::build::catenary(s).unwrap();
    run::attempt(s, cat, rec, &run::Models::default()).unwrap()
}

/// Whether `a` and `b` hold the same values to the bit.
#[allow(dead_code)]
pub fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Asserts that the pantograph traces of `a` and `b` (contact force, position, head and wire
/// displacement) are the same to the bit; the message names the first column that differs.
#[allow(dead_code)]
pub fn assert_same_trace(a: &RunOutput, b: &RunOutput) {
    let (x, y) = (&a.trace.pantograph, &b.trace.pantograph);
    for (name, u, v) in [
        ("contact_force_n", &x.contact_force_n, &y.contact_force_n),
        ("position_m", &x.position_m, &y.position_m),
        (
            "head_displacement_m",
            &x.head_displacement_m,
            &y.head_displacement_m,
        ),
        (
            "wire_displacement_m",
            &x.wire_displacement_m,
            &y.wire_displacement_m,
        ),
    ] {
        assert!(same_bits(u, v), "trace column {name} differs");
    }
}
