//! The run verdicts: each class on a small or fast case, the growth test against the linear
//! analysis, the stopped run's output, and the end-stop event's independence of the time step.
//! The full validation table of `docs/outputs.md` is printed by
//! `cargo run --release -p pcs-sim --example growth_validation`.

mod common;

use pcs_sim::analysis::{analyze, AnalysisConfig, Position};
use pcs_sim::case::{Case, DelayMode};
use pcs_sim::run::{self, Models, Recording};
use pcs_sim::scenario::{ControllerKind as K, PantographPreset, Scenario};
use pcs_sim::sweep;
use pcs_sim::verdict::Verdict;
use pcs_sim::FailureKind;

use common::{on_default_line, twelve_spans as small};

fn attempt(s: &Scenario) -> run::RunOutput {
    run::attempt(
        s,
        pcs_sim::build::catenary(s).unwrap(),
        Recording::Full,
        &Models::default(),
    )
    .expect("the case builds")
}

/// Unstable closed-loop poles at a support, a quarter span and mid-span.
fn unstable_poles(s: &Scenario) -> Vec<i32> {
    let delay_ms = s.control.sensor_delay_ms + s.control.actuator_delay_ms;
    let cfg = AnalysisConfig::loops_only(vec![delay_ms]);
    assert_eq!(
        cfg.positions,
        [Position::Support, Position::Quarter, Position::Mid]
    );
    analyze(s, &cfg)
        .unwrap()
        .loops
        .iter()
        .map(|l| l.unstable_poles.expect("counted"))
        .collect()
}

#[test]
fn each_verdict_on_a_fast_case() {
    // ok: no control on the small line; its own reference (r / r0 = 1).
    let o = attempt(&small(&[]));
    assert_eq!(o.verdict(), Verdict::Ok, "{}", o.assessment.detail);
    assert!(o.assessment.detail.is_empty() && o.failure.is_none());
    assert_eq!(o.assessment.relative_growth(), 1.0);
    // contact-loss: the paper's PID on the lumped DSA250 (the linear analysis finds it unstable)
    // loses contact over most of the window.
    let o = attempt(&small(&[("control.controller", "pid")]));
    assert_eq!(o.verdict(), Verdict::ContactLoss, "{}", o.assessment.detail);
    assert!(o.stats.contact_loss_pct > 50.0);
    assert!(o.assessment.detail.contains("loss of contact over"));
    // ... and a limit above its loss makes the same run's loss acceptable (the growth test then
    // speaks: it grows).
    let o2 = attempt(&small(&[
        ("control.controller", "pid"),
        ("stats.contact_loss_limit_pct", "100"),
        ("stats.growth_limit", "inf"),
    ]));
    assert_eq!(o2.verdict(), Verdict::Ok);
    assert_eq!(o2.stats.std_n.to_bits(), o.stats.std_n.to_bits());
    // growing: the paper's PID without delay on the multibody plant of the study.
    let o = attempt(&on_default_line(
        PantographPreset::Multibody,
        K::Pid,
        1.0,
        0.0,
    ));
    assert_eq!(o.verdict(), Verdict::Growing, "{}", o.assessment.detail);
    assert_eq!(o.stats.contact_loss_pct, 0.0);
    assert!(o.assessment.growth_ratio > 1.6 && o.assessment.relative_growth() > 1.3);
    // diverged: a gain 10⁴ times the paper's makes the run stop at once.
    let o = attempt(&small(&[
        ("control.controller", "pid"),
        ("control.gain_scale", "1e4"),
    ]));
    assert_eq!(o.verdict(), Verdict::Diverged);
    assert!(o.stats.std_n.is_nan());
    // invalid: a case whose delay is not a whole number of samples.
    let c = Case::new(1, &small(&[]), K::Pid, DelayMode::Sensor, 1.5);
    let r = sweep::run_case(&c, &Err(String::new()));
    assert_eq!(r.verdict, Verdict::Invalid);
    assert!(r.reason.contains("control.sensor_delay_ms"), "{}", r.reason);
}

#[test]
fn a_stopped_run_keeps_its_output_up_to_the_failure() {
    // A gain 10⁴ times the paper's folds the multibody frame onto its lower stop at once.
    let s = small(&[
        ("pantograph.preset", "multibody"),
        ("control.controller", "pid"),
        ("control.gain_scale", "1e4"),
    ]);
    let o = attempt(&s);
    let f = o.failure.as_ref().expect("stopped");
    assert_eq!(f.kind, FailureKind::EndStop);
    assert!(f.time_s > 0.0);
    // No window statistics, the torque and uplift figures included.
    assert!(o.stats.std_n.is_nan() && o.stats.contact_loss_pct.is_nan());
    assert!(o.torque_rms_nm.is_nan() && o.torque_max_nm.is_nan());
    assert!(o.max_support_uplift_mm.is_nan());
    // The trace ends at the last step before the failure, every column as long as the others
    // and finite.
    let t = &o.trace;
    let n = t.time_s.len();
    assert_eq!(o.steps as usize + 1, n);
    assert!((t.time_s[n - 1] + s.dt_s() - f.time_s).abs() < 1e-12);
    for col in [
        &t.pantograph.position_m,
        &t.pantograph.contact_force_n,
        &t.pantograph.contact_force_filtered_n,
        &t.pantograph.head_displacement_m,
        &t.pantograph.wire_displacement_m,
        &t.pantograph.control_torque_nm,
        &t.controller_input_n,
    ] {
        assert_eq!(col.len(), n);
        assert!(col.iter().all(|v| v.is_finite()));
    }
    // The message names the cause and where to look, not the time step.
    let m = f.message();
    assert!(
        m.contains("physical event") && m.contains("pcsim analyze"),
        "{m}"
    );
    assert!(m.contains("control.gain_scale"), "{m}");
    assert_eq!(o.assessment.detail, m);
    // The Result-returning runner reports it as the error.
    let e = run::run(&s, Recording::Minimal).unwrap_err();
    assert_eq!(e.failure_kind(), Some(FailureKind::EndStop));
    // A numerical failure is the other kind: a derivative gain of 1e6 N m s/N with a 1 µs filter
    // on a soft contact drives the head more than 1 m into the wire within 21 ms (an uplift of 200 kN, which
    // ran away at the first step, is now refused by validation).
    let o = attempt(&small(&[
        ("control.controller", "pid"),
        ("control.kp", "0"),
        ("control.ki", "0"),
        ("control.kd", "1e6"),
        ("control.derivative_filter_ms", "0.001"),
        ("contact.stiffness_n_per_m", "2000"),
    ]));
    let f = o.failure.as_ref().expect("stopped");
    assert_eq!(f.kind, FailureKind::Numerical);
    assert_eq!(o.verdict(), Verdict::Diverged);
    assert!(!o.trace.time_s.is_empty());
}

#[test]
fn the_end_stop_is_a_physical_event_a_smaller_time_step_repeats() {
    // The paper's PID with 20 ms of sensor delay folds the multibody frame onto its lower stop;
    // halving the time step moves the event by less than 10 ms.
    let mut times = Vec::new();
    for dt in [5e-4, 2.5e-4] {
        let mut s = on_default_line(PantographPreset::Multibody, K::Pid, 1.0, 20.0);
        s.solver.dt_s = dt;
        let o = run::attempt(
            &s,
            pcs_sim::build::catenary(&s).unwrap(),
            Recording::Minimal,
            &Models::default(),
        )
        .unwrap();
        let f = o.failure.expect("stopped");
        assert_eq!(f.kind, FailureKind::EndStop);
        assert!(f.message().contains("lower stop"), "{}", f.message());
        times.push(f.time_s);
    }
    assert!(
        (times[0] - times[1]).abs() < 0.01,
        "the event moved with the time step: {times:?}"
    );
}

#[test]
fn the_growth_test_against_the_linear_analysis() {
    use PantographPreset::{Dsa250, Multibody};
    // Loops the analysis calls stable at every position: never `growing`, whatever else.
    let stable = [
        (Multibody, K::Pid, 0.1, 0.0),
        (Multibody, K::Pid, 0.2, 0.0),
        (Multibody, K::Pid, 0.2, 10.0),
        (Multibody, K::Pid, 0.2, 20.0),
        (Multibody, K::ImprovedFuzzyPid, 0.25, 0.0),
        (Multibody, K::DmcFuzzyPid, 0.5, 10.0),
        (Dsa250, K::Pid, 0.05, 0.0),
        (Dsa250, K::Pid, 0.2, 0.0),
        (Dsa250, K::Pid, 0.3, 10.0),
    ];
    for (p, k, g, d) in stable {
        let s = on_default_line(p, k, g, d);
        assert_eq!(unstable_poles(&s), [0, 0, 0], "{p:?} {k:?} {g} {d}");
        let o = attempt(&s);
        assert_eq!(
            o.verdict(),
            Verdict::Ok,
            "{p:?} {k:?} {g} {d}: {}",
            o.assessment.detail
        );
        assert!(o.assessment.relative_growth() < 1.12, "{p:?} {k:?} {g} {d}");
    }
    // The paper's PID without delay on the multibody plant: two unstable poles at every
    // position, and its σ grows over the window.
    let s = on_default_line(Multibody, K::Pid, 1.0, 0.0);
    assert_eq!(unstable_poles(&s), [2, 2, 2]);
    assert_eq!(attempt(&s).verdict(), Verdict::Growing);
    // A marginal case where the test errs on the side of `ok`: the analysis finds two unstable
    // poles at gain scale 0.85, whose σ grows by a few per cent per 204 m period only (visible
    // over a 216-span line, docs/outputs.md), too slowly for one 24-span window.
    let s = on_default_line(Multibody, K::Pid, 0.85, 0.0);
    assert_eq!(unstable_poles(&s), [2, 2, 2]);
    let o = attempt(&s);
    assert_eq!(o.verdict(), Verdict::Ok);
    assert!(o.assessment.relative_growth() < 1.2 && o.assessment.relative_growth() > 0.95);
}
