//! `pcsim sweep` / `pcsim merge` through their argument structs: byte-identical `results.csv`
//! with 1 and 2 threads and across runs, shards merged against the whole, interrupted sweeps
//! resumed, rows that are not ok with exit 0, bad input with exit code 2.

mod common;

use clap::Parser;
use pcsim::commands::sweep::{merge, read_rows, sweep, MergeArgs, SweepArgs};
use pcsim::common::CliError;
use std::path::{Path, PathBuf};

#[derive(Parser)]
struct SweepCmd {
    #[command(flatten)]
    args: SweepArgs,
}

#[derive(Parser)]
struct MergeCmd {
    #[command(flatten)]
    args: MergeArgs,
}

const SMALL: [&str; 8] = common::TWELVE_SPANS;

fn run(spec: &Path, out: &Path, extra: &[&str]) -> Result<(), CliError> {
    let mut argv = vec!["sweep", "--spec", spec.to_str().unwrap()];
    argv.extend(SMALL);
    argv.extend(["--out", out.to_str().unwrap()]);
    argv.extend(extra);
    let cmd = SweepCmd::try_parse_from(argv).expect("arguments parse");
    sweep(&cmd.args)
}

/// `pcsim merge --out OUT SHARD...`, parsed as the command line parses it.
fn merge_into(out: &Path, shards: &[PathBuf]) -> Result<(), CliError> {
    let mut argv = vec!["merge", "--out", out.to_str().unwrap()];
    argv.extend(shards.iter().map(|p| p.to_str().unwrap()));
    let cmd = MergeCmd::try_parse_from(argv).expect("arguments parse");
    merge(&cmd.args)
}

/// Asserts that `r` is an input error (exit code 2) whose message holds `needle`.
fn is_input(r: Result<(), CliError>, needle: &str) {
    match r {
        Err(CliError::Input(m)) => assert!(m.contains(needle), "{m}"),
        Err(e) => panic!("not an input error: {e}"),
        Ok(()) => panic!("accepted"),
    }
}

fn results(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("results.csv")).expect("results.csv exists")
}

fn case_files(dir: &Path) -> Vec<String> {
    common::entries(&dir.join("cases"))
}

#[test]
fn results_identical_with_one_and_two_threads_and_across_runs() {
    let d = common::scratch("determinism");
    let spec = common::spec_file(&d, common::NONE_AND_PID);
    // A gentle PID (the paper's gains × 0.05), so that every row is `ok`.
    let gentle = ["--set", "control.gain_scale=0.05"];
    run(
        &spec,
        &d.join("a"),
        &[&["--jobs", "1"][..], &gentle].concat(),
    )
    .unwrap();
    run(
        &spec,
        &d.join("b"),
        &[&["--jobs", "2"][..], &gentle].concat(),
    )
    .unwrap();
    run(
        &spec,
        &d.join("c"),
        &[&["--jobs", "2"][..], &gentle].concat(),
    )
    .unwrap();
    let a = results(&d.join("a"));
    assert_eq!(a, results(&d.join("b")));
    assert_eq!(a, results(&d.join("c")));
    let lines: Vec<&str> = a.lines().collect();
    assert_eq!(
        lines[0],
        "case,controller,delay_mode,sensor_delay_ms,actuator_delay_ms,verdict,stable,mean_n,\
         std_n,std_raw_n,change_pct,contact_loss_pct,max_n,min_n,torque_rms_nm,growth_ratio,reason"
    );
    assert_eq!(lines.len(), 6);
    for (line, prefix) in lines[1..].iter().zip([
        "0,none,none,0,0,",
        "1,pid,none,0,0,",
        "2,pid,sensor,10,0,",
        "3,pid,actuator,0,10,",
        "4,pid,both,10,10,",
    ]) {
        assert!(line.starts_with(prefix), "{line}");
        assert!(line.contains(",ok,true,") && line.ends_with(','), "{line}");
    }
    // The baseline row's σ change is exactly 0 %.
    assert_eq!(lines[1].split(',').nth(10), Some("0"));
    assert_eq!(
        case_files(&d.join("a")),
        ["0000.csv", "0001.csv", "0002.csv", "0003.csv", "0004.csv"]
    );
    // Case files carry no change_pct (the baseline may finish later than the case).
    let one = std::fs::read_to_string(d.join("a/cases/0002.csv")).unwrap();
    assert_eq!(one.lines().nth(1).unwrap().split(',').nth(10), Some(""));
}

#[test]
fn shards_merged_equal_the_unsharded_sweep() {
    let d = common::scratch("shards");
    let spec = common::spec_file(&d, common::NONE_AND_PID);
    run(&spec, &d.join("whole"), &[]).unwrap();
    run(&spec, &d.join("s1"), &["--shard", "1/2"]).unwrap();
    run(&spec, &d.join("s2"), &["--shard", "2/2", "--jobs", "1"]).unwrap();
    let cases = |p: &str| -> Vec<usize> {
        read_rows(&d.join(p).join("results.csv"))
            .unwrap()
            .iter()
            .map(|r| r.case)
            .collect()
    };
    assert_eq!(cases("s1"), [0, 2, 4]);
    assert_eq!(cases("s2"), [0, 1, 3]);
    merge_into(&d.join("merged"), &[d.join("s2"), d.join("s1")]).unwrap();
    assert_eq!(results(&d.join("merged")), results(&d.join("whole")));
    // One shard alone is not the whole sweep.
    is_input(merge_into(&d.join("bad"), &[d.join("s1")]), "cases 1, 3");
}

#[test]
fn interrupted_sweeps_resume_to_the_same_results() {
    let d = common::scratch("resume");
    let spec = common::spec_file(&d, common::NONE_AND_PID);
    run(&spec, &d.join("whole"), &[]).unwrap();
    let whole = results(&d.join("whole"));

    // Stopped after two cases (as a killed job would be): no results.csv, two case files.
    let r = d.join("limited");
    run(&spec, &r, &["--limit", "2"]).unwrap();
    assert!(!r.join("results.csv").exists());
    assert_eq!(case_files(&r), ["0000.csv", "0001.csv"]);
    // A half-written temporary left by a kill is never taken for a result.
    std::fs::write(r.join("cases/.0002.csv.tmp.999.0"), "case,contr").unwrap();
    run(&spec, &r, &["--resume"]).unwrap();
    assert_eq!(results(&r), whole);
    assert_eq!(case_files(&r).len(), 5);

    // A lost case file (and results.csv): --resume reruns only that case.
    std::fs::remove_file(r.join("cases/0003.csv")).unwrap();
    std::fs::remove_file(r.join("results.csv")).unwrap();
    let before = std::fs::metadata(r.join("cases/0001.csv"))
        .unwrap()
        .modified()
        .unwrap();
    run(&spec, &r, &["--resume", "--jobs", "2"]).unwrap();
    assert_eq!(results(&r), whole);
    let after = std::fs::metadata(r.join("cases/0001.csv"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(before, after, "a finished case is not rerun");

    // Resuming with another sweep is refused (exit code 2).
    let other = common::spec_file(&d, "controllers = [\"pid\"]\ndelays_ms = [0, 5]\n");
    is_input(run(&other, &r, &["--resume"]), "different sweep");
}

#[test]
fn an_unstable_case_is_a_row_and_the_sweep_succeeds() {
    let d = common::scratch("unstable");
    let spec = common::spec_file(&d, common::NONE_AND_PID);
    let out = d.join("out");
    run(&spec, &out, &["--set", "control.gain_scale=1e4"]).expect("exit 0");
    let rows = read_rows(&out.join("results.csv")).unwrap();
    assert!(rows[0].stable());
    for r in &rows[1..] {
        assert!(
            !r.stable() && r.std_n.is_nan() && r.change_pct.is_nan(),
            "{r:?}"
        );
        assert_eq!(r.verdict, pcs_sim::verdict::Verdict::Diverged);
        assert!(
            r.reason.contains("numerical failure") || r.reason.contains("reached its stop"),
            "{}",
            r.reason
        );
    }
    let text = results(&out);
    assert!(text.lines().nth(2).unwrap().contains(",NaN,"), "{text}");
}

#[test]
fn bad_input_is_exit_code_2() {
    let d = common::scratch("bad");
    let out = d.join("out");
    let bad_key = common::spec_file(&d, "controllers = [\"pid\"]\ndelay_ms = [0, 10]\n");
    is_input(run(&bad_key, &out, &[]), "delay_ms");
    let spec = common::spec_file(&d, "controllers = [\"pid\"]\ndelays_ms = [0, -1]\n");
    is_input(run(&spec, &out, &[]), "delays_ms[1]");
    let spec = common::spec_file(&d, common::NONE_AND_PID);
    is_input(run(&spec, &out, &["--shard", "3/2"]), "--shard");
    is_input(
        run(&spec, &out, &["--set", "catenary.spans=0"]),
        "catenary.spans",
    );
    is_input(run(&spec, &out, &["--set", "nosuch.key=1"]), "nosuch");
    is_input(run(&d.join("missing.toml"), &out, &[]), "missing.toml");
    assert!(!out.join("results.csv").exists());
}

/// A sweep of a train with two pantographs writes `pantographs.csv`: one row per pantograph of
/// each case, the leading one's figures those of the case's row in `results.csv`; a resumed
/// sweep and merged shards give the same file; a sweep with one pantograph writes none.
#[test]
fn a_train_sweep_has_a_row_per_pantograph() {
    use pcsim::commands::sweep::read_pantograph_rows;
    let d = common::scratch("pantographs");
    let spec = common::spec_file(&d, common::NONE_AND_PID);
    let train = [
        "--set",
        "train.pantographs=[{offset_m = 0}, {offset_m = 10, sensor_delay_ms = 4}]",
    ];
    run(&spec, &d.join("whole"), &train).unwrap();
    let rows = read_rows(&d.join("whole").join("results.csv")).unwrap();
    let pants = read_pantograph_rows(&d.join("whole").join("pantographs.csv")).unwrap();
    assert_eq!(pants.len(), 2 * rows.len());
    for (r, p) in rows.iter().zip(pants.chunks(2)) {
        assert_eq!((p[0].case, p[0].pantograph), (r.case, 1));
        assert_eq!(
            (p[1].case, p[1].pantograph, p[1].offset_m),
            (r.case, 2, 10.0)
        );
        assert_eq!(p[0].std_n.to_bits(), r.std_n.to_bits());
        assert_eq!(p[0].verdict, r.verdict);
        assert_ne!(p[1].std_n.to_bits(), p[0].std_n.to_bits());
    }
    let text = |p: &Path| std::fs::read_to_string(p.join("pantographs.csv")).unwrap();
    let mut args = train.to_vec();
    args.extend(["--limit", "2"]);
    run(&spec, &d.join("resumed"), &args).unwrap();
    assert!(!d.join("resumed").join("pantographs.csv").exists());
    let mut args = train.to_vec();
    args.push("--resume");
    run(&spec, &d.join("resumed"), &args).unwrap();
    assert_eq!(text(&d.join("resumed")), text(&d.join("whole")));
    for (k, s) in ["1/2", "2/2"].into_iter().enumerate() {
        let mut args = train.to_vec();
        args.extend(["--shard", s]);
        run(&spec, &d.join(format!("s{k}")), &args).unwrap();
    }
    merge_into(&d.join("merged"), &[d.join("s1"), d.join("s0")]).unwrap();
    assert_eq!(text(&d.join("merged")), text(&d.join("whole")));
    run(&spec, &d.join("one"), &[]).unwrap();
    assert!(!d.join("one").join("pantographs.csv").exists());
    assert!(!case_files(&d.join("one"))
        .iter()
        .any(|f| f.contains("pantographs")));
}

/// A sweep started afresh in a directory that holds a case's pantographs file without its case
/// file (a two-pantograph sweep stopped between the two writes) removes it: a one-pantograph
/// sweep then writes no `pantographs.csv` from the old sweep's rows.
#[test]
fn a_fresh_sweep_leaves_no_stale_pantograph_rows() {
    let d = common::scratch("stale_pantographs");
    let spec = common::spec_file(&d, common::NONE_AND_PID);
    let out = d.join("out");
    let train = [
        "--set",
        "train.pantographs=[{offset_m = 0}, {offset_m = 10}]",
    ];
    run(&spec, &out, &train).unwrap();
    let last = case_files(&out)
        .into_iter()
        .rfind(|f| !f.contains("pantographs"))
        .unwrap();
    std::fs::remove_file(out.join("cases").join(&last)).unwrap();
    run(&spec, &out, &[]).unwrap();
    assert!(
        !out.join("pantographs.csv").exists(),
        "pantographs.csv from a stale case file"
    );
    assert!(!case_files(&out).iter().any(|f| f.contains("pantographs")));
}

/// `--resume` reruns a case whose pantographs file is not whole (here cut to its header), as it
/// reruns a case whose case file is not: the resumed pantographs.csv is the whole sweep's.
#[test]
fn resume_reruns_a_case_with_a_broken_pantographs_file() {
    let d = common::scratch("broken_pantographs");
    let spec = common::spec_file(&d, common::NONE_AND_PID);
    let train = [
        "--set",
        "train.pantographs=[{offset_m = 0}, {offset_m = 10}]",
    ];
    run(&spec, &d.join("whole"), &train).unwrap();
    let out = d.join("resumed");
    run(&spec, &out, &train).unwrap();
    let broken = out.join("cases").join("0001.pantographs.csv");
    let text = std::fs::read_to_string(&broken).unwrap();
    std::fs::write(&broken, text.lines().next().unwrap()).unwrap();
    let mut args = train.to_vec();
    args.push("--resume");
    run(&spec, &out, &args).unwrap();
    let read = |p: &Path| std::fs::read_to_string(p.join("pantographs.csv")).unwrap();
    assert_eq!(read(&out), read(&d.join("whole")));
}

/// `merge` refuses a shard of a two-pantograph sweep that has `results.csv` but no
/// `pantographs.csv` (a shard stopped between its last two writes would have looked so), naming
/// it and `--resume`, instead of merging without its pantographs' rows; resumed, it merges.
#[test]
fn merge_refuses_a_shard_without_its_pantographs_file() {
    let d = common::scratch("merge_pantographs");
    let spec = common::spec_file(&d, common::NONE_AND_PID);
    let train = [
        "--set",
        "train.pantographs=[{offset_m = 0}, {offset_m = 10}]",
    ];
    for (k, s) in ["1/2", "2/2"].into_iter().enumerate() {
        let mut args = train.to_vec();
        args.extend(["--shard", s]);
        run(&spec, &d.join(format!("s{k}")), &args).unwrap();
    }
    std::fs::remove_file(d.join("s1").join("pantographs.csv")).unwrap();
    let merge_all = || merge_into(&d.join("merged"), &[d.join("s0"), d.join("s1")]);
    let e = merge_all().unwrap_err().to_string();
    assert!(
        e.contains("s1") && e.contains("pantographs.csv") && e.contains("--resume"),
        "{e}"
    );
    let mut args = train.to_vec();
    args.extend(["--shard", "2/2", "--resume"]);
    run(&spec, &d.join("s1"), &args).unwrap();
    merge_all().unwrap();
    assert!(d.join("merged").join("pantographs.csv").exists());
}
