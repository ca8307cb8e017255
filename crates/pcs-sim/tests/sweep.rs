//! Sweep runner on a small line (12 spans, 1.5 s of running): determinism across thread counts
//! and runs, shards merged against the whole, diverged and invalid cases as rows, verdicts, and
//! the baseline comparison.

use pcs_sim::grid::{Grid, JobObserver};
use pcs_sim::scenario::{ControllerKind, Scenario};
use pcs_sim::sweep::{
    cases, finalize, merge, parse_shard, run_cases, run_on, shard_grid, CaseResult, DelayMode,
    SweepSpec,
};
use std::sync::atomic::{AtomicUsize, Ordering};

const SMALL: [(&str, &str); 4] = [
    ("catenary.spans", "12"),
    ("train.start_m", "17"),
    ("stats.skip_start_spans", "4"),
    ("stats.skip_end_spans", "2"),
];

fn base(extra: &[(&str, &str)]) -> Scenario {
    let sets: Vec<(&str, &str)> = SMALL.iter().chain(extra).copied().collect();
    Scenario::from_toml_with_overrides(None, &sets).expect("small scenario is valid")
}

fn small_spec() -> SweepSpec {
    SweepSpec::from_toml_str("controllers = [\"none\", \"pid\"]\ndelays_ms = [0, 10]\n")
        .expect("spec is valid")
}

fn records(rows: &[CaseResult]) -> Vec<Vec<String>> {
    rows.iter().map(CaseResult::to_record).collect()
}

fn quiet(_: usize, _: usize) {}

#[test]
fn small_sweep_order_and_labels() {
    let cs = cases(&small_spec(), &base(&[]));
    let labels: Vec<(ControllerKind, DelayMode, f64, f64)> = cs
        .iter()
        .map(|c| {
            (
                c.controller,
                c.delay_mode,
                c.sensor_delay_ms,
                c.actuator_delay_ms,
            )
        })
        .collect();
    use ControllerKind::{None as Off, Pid};
    assert_eq!(
        labels,
        [
            (Off, DelayMode::None, 0.0, 0.0),
            (Pid, DelayMode::None, 0.0, 0.0),
            (Pid, DelayMode::Sensor, 10.0, 0.0),
            (Pid, DelayMode::Actuator, 0.0, 10.0),
            (Pid, DelayMode::Both, 10.0, 10.0),
        ]
    );
}

#[test]
fn rows_identical_with_one_and_two_threads_and_across_runs() {
    // A gentle PID (the paper's gains × 0.05: a loop the linear analysis calls stable on this
    // pantograph), so that every row is `ok`; the paper's gains lose contact here.
    let cs = cases(&small_spec(), &base(&[("control.gain_scale", "0.05")]));
    let calls = AtomicUsize::new(0);
    let count = |done: usize, total: usize| {
        assert!(done >= 1 && done <= total && total == 5);
        calls.fetch_add(1, Ordering::SeqCst);
    };
    let one = records(&run_cases(&cs, 1, &count));
    let two = records(&run_cases(&cs, 2, &quiet));
    let again = records(&run_cases(&cs, 2, &quiet));
    assert_eq!(calls.load(Ordering::SeqCst), 5);
    assert_eq!(one, two);
    assert_eq!(two, again);
    let rows = run_cases(&cs, 2, &quiet);
    assert!(
        rows.iter().all(|r| r.stable() && r.reason.is_empty()),
        "{one:?}"
    );
    assert_eq!(rows[0].change_pct, 0.0);
    // The delay-free PID case: σ change is 100 (σ − σ₀)/σ₀ with σ₀ from the baseline row.
    let want = 100.0 * (rows[1].std_n - rows[0].std_n) / rows[0].std_n;
    assert_eq!(rows[1].change_pct, want);
    // The window's mean force of a pantograph pressing up is positive and below its maximum.
    for r in &rows {
        assert!(
            r.min_n <= r.mean_n && r.mean_n <= r.max_n && r.mean_n > 0.0,
            "{r:?}"
        );
    }
    // The baseline applies no torque.
    assert_eq!(rows[0].torque_rms_nm, 0.0);
    assert!(rows[1].torque_rms_nm > 0.0);
}

#[test]
fn zero_gain_controller_reproduces_the_baseline_exactly() {
    // A PID with all gains scaled by 0 applies no torque whatever the delay: every row must
    // equal the uncontrolled one bit for bit, so σ changes by exactly 0 %.
    let cs = cases(&small_spec(), &base(&[("control.gain_scale", "0")]));
    let rows = run_cases(&cs, 2, &quiet);
    for r in &rows {
        assert!(r.stable(), "{r:?}");
        assert_eq!(r.std_n.to_bits(), rows[0].std_n.to_bits(), "{r:?}");
        assert_eq!(r.change_pct, 0.0);
        assert_eq!(r.torque_rms_nm, 0.0);
    }
}

#[test]
fn shards_merge_to_the_whole() {
    let cs = cases(&small_spec(), &base(&[]));
    let whole = records(&run_cases(&cs, 2, &quiet));
    let parts: Vec<Vec<CaseResult>> = ["1/2", "2/2"]
        .iter()
        .map(|s| {
            let mut rows = run_on(&cs, &shard_grid(parse_shard(s).unwrap(), 1), &());
            finalize(&mut rows);
            rows
        })
        .collect();
    assert_eq!(
        parts[0].iter().map(|r| r.case).collect::<Vec<_>>(),
        [0, 2, 4]
    );
    assert_eq!(
        parts[1].iter().map(|r| r.case).collect::<Vec<_>>(),
        [0, 1, 3]
    );
    let merged = merge(parts, cs.len()).expect("shards fit");
    assert_eq!(records(&merged), whole);
}

#[test]
fn unstable_gain_is_a_row_with_a_reason() {
    let cs = cases(&small_spec(), &base(&[("control.gain_scale", "1e4")]));
    let rows = run_cases(&cs, 2, &quiet);
    assert!(rows[0].stable(), "the uncontrolled baseline is unaffected");
    for r in &rows[1..] {
        assert!(!r.stable(), "{r:?}");
        assert_eq!(r.verdict, pcs_sim::verdict::Verdict::Diverged);
        assert!(
            r.reason.contains("numerical failure") || r.reason.contains("reached its stop"),
            "{}",
            r.reason
        );
        assert!(r.std_n.is_nan() && r.change_pct.is_nan());
        let rec = r.to_record();
        assert_eq!(rec[5], "diverged");
        assert_eq!(rec[6], "false");
        assert_eq!(rec[8], "NaN");
    }
}

#[test]
fn a_delay_off_the_sample_grid_is_an_error_row() {
    let spec = SweepSpec::from_toml_str(
        "controllers = [\"pid\"]\nmodes = [\"actuator\"]\ndelays_ms = [0, 1.5]\n",
    )
    .unwrap();
    let rows = run_cases(
        &cases(&spec, &base(&[("control.gain_scale", "0.05")])),
        2,
        &quiet,
    );
    assert_eq!(rows.len(), 3);
    assert!(rows[0].stable() && rows[1].stable());
    assert!(!rows[2].stable());
    assert_eq!(rows[2].verdict, pcs_sim::verdict::Verdict::Invalid);
    assert!(
        rows[2]
            .reason
            .starts_with("scenario field `control.actuator_delay_ms` = 1.5"),
        "{}",
        rows[2].reason
    );
}

struct StopAfter(usize, AtomicUsize);

impl JobObserver<CaseResult> for StopAfter {
    fn finished(&self, _case: usize, r: &CaseResult, _done: usize, _total: usize) {
        assert!(
            r.change_pct.is_nan(),
            "change_pct is filled only on the whole set"
        );
        self.1.fetch_add(1, Ordering::SeqCst);
    }
    fn stop_requested(&self) -> bool {
        self.1.load(Ordering::SeqCst) >= self.0
    }
}

#[test]
fn a_stopped_sweep_resumes_to_the_same_rows() {
    let cs = cases(&small_spec(), &base(&[]));
    let whole = records(&run_cases(&cs, 1, &quiet));
    let first = run_on(&cs, &Grid::threads(1), &StopAfter(2, AtomicUsize::new(0)));
    assert_eq!(first.iter().map(|r| r.case).collect::<Vec<_>>(), [0, 1]);
    // Resumed: the cases with a row are skipped.
    let done = |i: usize| first.iter().any(|r| r.case == i);
    let rest = run_on(
        &cs,
        &Grid::threads(2).resume(&done),
        &StopAfter(99, AtomicUsize::new(0)),
    );
    assert_eq!(rest.iter().map(|r| r.case).collect::<Vec<_>>(), [2, 3, 4]);
    let mut all = first.clone();
    all.extend(rest);
    finalize(&mut all);
    assert_eq!(records(&all), whole);
}

/// The statistics columns of a row (everything but its labels).
fn stats(r: &CaseResult) -> Vec<String> {
    r.to_record()[5..].to_vec()
}

#[test]
fn default_spec_on_the_small_line() {
    let cs = cases(&SweepSpec::default(), &base(&[]));
    let t = std::time::Instant::now();
    let rows = run_cases(&cs, 0, &quiet);
    let unstable = rows.iter().filter(|r| !r.stable()).count();
    eprintln!(
        "default spec on the 12-span line: {} cases in {:.2} s on {} threads, {unstable} not ok ({})",
        rows.len(),
        t.elapsed().as_secs_f64(),
        rayon::current_num_threads(),
        pcs_sim::verdict::Verdict::ALL
            .iter()
            .map(|&v| format!("{} {v}", rows.iter().filter(|r| r.verdict == v).count()))
            .collect::<Vec<_>>()
            .join(", ")
    );
    assert_eq!(rows.len(), 77);
    assert!(rows.iter().enumerate().all(|(i, r)| r.case == i));
    assert!(rows[0].stable() && rows[0].change_pct == 0.0);
    for r in &rows {
        assert_eq!(r.stable(), r.reason.is_empty(), "{r:?}");
        // A run that completed has statistics whatever its verdict; one that stopped has none.
        use pcs_sim::verdict::Verdict;
        assert_eq!(
            r.std_n.is_finite(),
            !matches!(r.verdict, Verdict::Diverged | Verdict::Invalid),
            "{r:?}"
        );
    }
    // PID is linear and time-invariant and the delay lines start in the static state, so a pure
    // delay commutes with it: sensor-only d, actuator-only d and (for d = 2e) both-sides e give
    // the same torque sequence and the same row statistics (rows 2..=7 sensor 5..30 ms,
    // 8..=13 actuator, 14..=19 both).
    for k in 0..6 {
        assert_eq!(
            stats(&rows[2 + k]),
            stats(&rows[8 + k]),
            "pid, {} ms",
            5 * (k + 1)
        );
    }
    assert_eq!(
        stats(&rows[14]),
        stats(&rows[3]),
        "both 5 ms = sensor 10 ms"
    );
    assert_eq!(
        stats(&rows[15]),
        stats(&rows[5]),
        "both 10 ms = sensor 20 ms"
    );
    assert_eq!(
        stats(&rows[16]),
        stats(&rows[7]),
        "both 15 ms = sensor 30 ms"
    );
}
