//! Bad input through the binary.
//!
//! Every case runs `pcsim` as a user would, with `--out` pointing at a directory that does not
//! exist yet, and checks: the exit code (2 bad input), that stderr names the
//! field (and, for a range or limit, its valid range or maximum), that nothing was written to the
//! out directory, and that the process ends within a time limit (never a hang). A small valid run
//! checks that the same harness does see files when a run succeeds, so the "nothing written"
//! assertions can fail. The table in `docs/reliability.md` is copied from this test's output
//! (`cargo test --release -p pcsim --test bad_input -- --nocapture`).

mod common;

use std::io::Read;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

/// Longest any case may take before it counts as a hang, s (the slowest case, the diverging PID
/// on a 6-span line, takes well under a second in release).
const HANG_S: u64 = 120;

/// A small line (6 spans, statistics over the middle 4) so that the cases that build a model
/// stay fast; the failure under test is set after these.
const SMALL: [&str; 8] = common::SIX_SPANS;

struct Outcome {
    code: i32,
    stdout: String,
    stderr: String,
    out_files: Vec<String>,
}

/// Runs `pcsim ARGS` (with `--out DIR/out` appended when `with_out`) and collects the outcome;
/// panics if the process runs longer than [`HANG_S`].
fn pcsim(name: &str, args: &[&str], with_out: bool) -> Outcome {
    let dir = common::scratch(name);
    let out = dir.join("out");
    let mut cmd = common::command();
    cmd.args(args).current_dir(&dir);
    if with_out {
        cmd.arg("--out").arg(&out);
    }
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("pcsim starts");
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if t0.elapsed() > Duration::from_secs(HANG_S) {
            let _ = child.kill();
            panic!("pcsim {args:?} hangs (> {HANG_S} s)");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stdout = read_all(child.stdout.take());
    let stderr = read_all(child.stderr.take());
    let out_files = files_in(&out);
    // Nothing may appear in the working directory either (e.g. the default `out/run`).
    let mut stray = files_in(&dir);
    stray.retain(|f| f != "out");
    assert!(
        stray.is_empty(),
        "pcsim {args:?} wrote {stray:?} in its working directory"
    );
    let _ = std::fs::remove_dir_all(&dir);
    Outcome {
        code: status.code().unwrap_or(-1),
        stdout,
        stderr,
        out_files,
    }
}

/// Everything a child's pipe gives until it closes.
fn read_all(pipe: Option<impl Read>) -> String {
    let mut s = String::new();
    pipe.expect("a piped stream")
        .read_to_string(&mut s)
        .unwrap();
    s
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect(),
        Err(_) => Vec::new(),
    };
    v.sort();
    v
}

/// Asserts a failed run: exit `code`, stderr containing every one of `needles`, nothing written.
fn fails(name: &str, args: &[&str], code: i32, needles: &[&str]) -> String {
    let o = pcsim(name, args, true);
    let shown = format!(
        "pcsim {}\nexit {}\nstderr: {}",
        args.join(" "),
        o.code,
        o.stderr
    );
    assert_eq!(o.code, code, "{shown}");
    for n in needles {
        assert!(o.stderr.contains(n), "stderr lacks {n:?}\n{shown}");
    }
    assert!(o.out_files.is_empty(), "wrote {:?}\n{shown}", o.out_files);
    assert!(!o.stderr.contains("panicked"), "{shown}");
    println!(
        "| `{}` | {} | `{}` |",
        args.join(" "),
        o.code,
        o.stderr.trim_end()
    );
    o.stderr
}

fn small(extra: &[&'static str]) -> Vec<&'static str> {
    let mut v = vec!["run"];
    v.extend_from_slice(&SMALL);
    v.extend_from_slice(extra);
    v
}

#[test]
fn a_valid_small_run_writes_its_files_without_nan() {
    // The control case: the harness sees files when there are some.
    let dir = common::scratch("valid");
    let out = dir.join("out");
    let args = small(&["--set", "train.speed_kmh=120"]);
    let status = common::command()
        .args(&args)
        .arg("--out")
        .arg(&out)
        .current_dir(&dir)
        .output()
        .expect("pcsim runs");
    assert_eq!(status.status.code(), Some(0), "{status:?}");
    assert_eq!(
        files_in(&out),
        vec!["spans.csv", "spans.svg", "summary.json", "trace.csv"]
    );
    // spans.csv has NaN only where the pantograph did not run (before train.start_m): no
    // samples.
    let spans = std::fs::read_to_string(out.join("spans.csv")).unwrap();
    for l in spans.lines().skip(1) {
        let c: Vec<&str> = l.split(',').collect();
        assert_eq!(c[4] == "0", l.contains("NaN"), "{l}");
    }
    for f in ["summary.json", "trace.csv"] {
        let text = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(
            !text.contains("NaN") && !text.contains("inf"),
            "{f} has a non-finite value"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// ---- Time step and contact stiffness out of the integrator's range --------------------------

#[test]
fn time_step_too_large_is_a_validation_error_naming_dt() {
    // Ts = 1 ms by default: dt = 10 ms cannot divide it.
    fails(
        "dt-default-ts",
        &small(&["--set", "solver.dt_s=0.01"]),
        2,
        &["solver.dt_s", "0.01", "control.sample_time_ms"],
    );
    // With Ts = 10 ms the divisibility holds and the integrator's own limit speaks, with its
    // maximum: 20 steps per period of the 16.7 Hz head-on-contact mode of DSA250
    // (√(82300/7.51)/2π), or one element per step.
    fails(
        "dt-ts10",
        &small(&[
            "--set",
            "solver.dt_s=0.01",
            "--set",
            "control.sample_time_ms=10",
        ]),
        2,
        &[
            "solver.dt_s",
            "0.01",
            "must be <=",
            "16.7 Hz head-on-contact",
        ],
    );
}

#[test]
fn time_step_too_large_names_its_maximum_with_the_default_sample_time() {
    fails(
        "dt-max",
        &small(&["--set", "solver.dt_s=0.01"]),
        2,
        &["solver.dt_s", "must be <="],
    );
}

#[test]
fn contact_stiffness_far_too_high_is_refused_before_the_run() {
    // kc = 1e9 N/m on the 7.51 kg DSA250 head: a 1.8 kHz contact mode; dt = 5e-4 s cannot
    // resolve it, and validation refuses the step with the maximum the plant would accept.
    let e = fails(
        "kc",
        &small(&["--set", "contact.stiffness_n_per_m=1e9"]),
        2,
        &["solver.dt_s", "must be <=", "head-on-contact mode"],
    );
    // f = √(1e9/7.51)/2π = 1836.5 Hz; 1/(20 f) = 2.723e-5 s.
    assert!(e.contains("2.723e-5"), "{e}");
    // Beyond any physical contact: refused with its range.
    fails(
        "kc-range",
        &small(&["--set", "contact.stiffness_n_per_m=1e12"]),
        2,
        &["contact.stiffness_n_per_m", "[1000, 1e10] N/m"],
    );
}

#[test]
fn contact_stiffness_error_names_the_contact_key() {
    fails(
        "kc-key",
        &small(&["--set", "contact.stiffness_n_per_m=1e12"]),
        2,
        &["contact.stiffness_n_per_m"],
    );
}

// A run that starts and then stops (a destabilising gain, a force that runs away) is not bad
// input: it writes its trace up to the failure and exits 3 or 4 (`tests/verdicts_cli.rs`).

// ---- Bad input -------------------------------------------------------------------------------

#[test]
fn scenario_errors_exit_2_name_the_field_and_write_nothing() {
    type BadInput = (&'static str, Vec<&'static str>, &'static [&'static str]);
    let cases: Vec<BadInput> = vec![
        (
            "unknown key",
            vec!["run", "--set", "catenary.spams=3"],
            &["`catenary.spams`", "unknown key"],
        ),
        (
            "unknown section",
            vec!["run", "--set", "catenery.spans=3"],
            &["`catenery`", "unknown key"],
        ),
        (
            "wrong type",
            vec!["run", "--set", "catenary.spans=abc"],
            &["`catenary.spans`", "expected an integer"],
        ),
        (
            "float for an integer",
            vec!["run", "--set", "catenary.spans=1e3"],
            &["`catenary.spans`", "expected an integer"],
        ),
        (
            "bool for a number",
            vec!["run", "--set", "train.speed_kmh=true"],
            &["`train.speed_kmh`", "expected a number"],
        ),
        (
            "bad enum",
            vec!["run", "--set", "control.controller=PID"],
            &["`control.controller`", "unknown variant"],
        ),
        (
            "non-positive mass",
            vec!["run", "--set", "pantograph.masses_kg=[7.5, 0, 4]"],
            &["pantograph.masses_kg[1]", "[0.01, 10000] kg"],
        ),
        (
            "negative roof stiffness",
            vec![
                "run",
                "--set",
                "pantograph.stiffness_n_per_m=[8380, 6200, -80]",
            ],
            &["pantograph.stiffness_n_per_m[2]", "(0, 1e9] N/m"],
        ),
        (
            "wrong array length",
            vec!["run", "--set", "pantograph.masses_kg=[7.5, 5.8]"],
            &["pantograph.masses_kg", "must have 3 values"],
        ),
        (
            "non-positive stiffness",
            vec!["run", "--set", "catenary.ei_n_m2=-1"],
            &["catenary.ei_n_m2", "[1, 1e12] N m²"],
        ),
        (
            "zero contact stiffness",
            vec!["run", "--set", "contact.stiffness_n_per_m=0"],
            &["contact.stiffness_n_per_m", "[1000, 1e10] N/m"],
        ),
        (
            "too few spans",
            vec!["run", "--set", "catenary.spans=1"],
            &["catenary.spans", "2..=10000"],
        ),
        (
            "negative spans",
            vec!["run", "--set", "catenary.spans=-3"],
            &["catenary.spans", "expected an integer >= 0"],
        ),
        (
            "too many spans",
            vec!["run", "--set", "catenary.spans=20000"],
            &["catenary.spans", "2..=10000"],
        ),
        (
            "zero dt",
            vec!["run", "--set", "solver.dt_s=0"],
            &["solver.dt_s", "(0, 0.01] s"],
        ),
        (
            "NaN dt",
            vec!["run", "--set", "solver.dt_s=nan"],
            &["solver.dt_s", "NaN"],
        ),
        (
            "zero speed",
            vec!["run", "--set", "train.speed_kmh=0"],
            &["train.speed_kmh", "[1, 600] km/h"],
        ),
        (
            "infinite speed",
            vec!["run", "--set", "train.speed_kmh=inf"],
            &["train.speed_kmh", "[1, 600] km/h"],
        ),
        (
            "window leaves nothing",
            vec![
                "run",
                "--set",
                "stats.skip_start_spans=36",
                "--set",
                "stats.skip_end_spans=36",
            ],
            &["stats.skip_start_spans", "leaves nothing"],
        ),
        (
            "too few modes",
            vec!["run", "--set", "solver.modes=10"],
            &["solver.modes", "at least 72"],
        ),
        (
            "bad rule token",
            vec![
                "run",
                "--set",
                "control.fuzzy.rules=custom",
                "--set",
                "control.fuzzy.custom_dkp=[\"PB PB XX PM PS ZO ZO\",\"ZO ZO ZO ZO ZO ZO ZO\",\
                 \"ZO ZO ZO ZO ZO ZO ZO\",\"ZO ZO ZO ZO ZO ZO ZO\",\"ZO ZO ZO ZO ZO ZO ZO\",\
                 \"ZO ZO ZO ZO ZO ZO ZO\",\"ZO ZO ZO ZO ZO ZO ZO\"]",
            ],
            &["control.fuzzy.custom_dkp[0]", "NB NM NS ZO PS PM PB"],
        ),
        (
            "--set without =",
            vec!["run", "--set", "catenary.spans"],
            &["`--set catenary.spans`", "expected KEY=VALUE"],
        ),
        (
            "--set with an empty key",
            vec!["run", "--set", "=3"],
            &["`--set =3`", "dotted path"],
        ),
        (
            "missing scenario file",
            vec!["run", "--scenario", "no-such-file.toml"],
            &["cannot read scenario file `no-such-file.toml`"],
        ),
    ];
    for (i, (what, args, needles)) in cases.iter().enumerate() {
        let name = format!("case{i}");
        let o = pcsim(&name, args, true);
        let shown = format!(
            "{what}: pcsim {}\nexit {}\nstderr: {}",
            args.join(" "),
            o.code,
            o.stderr
        );
        assert_eq!(o.code, 2, "{shown}");
        for n in *needles {
            assert!(o.stderr.contains(n), "stderr lacks {n:?}\n{shown}");
        }
        assert!(o.out_files.is_empty(), "wrote {:?}\n{shown}", o.out_files);
        assert!(o.stdout.is_empty(), "printed a result\n{shown}");
        println!(
            "| {what} | `{}` | {} | `{}` |",
            args[1..].join(" "),
            o.code,
            o.stderr.trim_end()
        );
    }
}

#[test]
fn model_errors_found_at_build_time_exit_2_and_name_the_field() {
    // Ranges the scenario validator leaves to the model: the cut-off keeps too few modes, and
    // elements_per_span = 1 (the validator accepts 1..=64, the model 2..=64).
    fails(
        "cutoff",
        &small(&["--set", "solver.mode_cutoff_hz=1"]),
        2,
        &["solver.mode_cutoff_hz", "keeps only"],
    );
    fails(
        "elements",
        &small(&["--set", "solver.elements_per_span=1"]),
        2,
        &["solver.elements_per_span", "2..=64"],
    );
}

#[test]
fn malformed_scenario_files_exit_2_with_line_and_column() {
    let dir = common::scratch("files");
    let cases: [(&str, &str, &[&str]); 5] = [
        (
            "syntax.toml",
            "[train]\nspeed_kmh = = 3\n",
            &["line 2, column 13"],
        ),
        (
            "duplicate.toml",
            "[catenary]\nspans = 6\nspans = 7\n",
            &["line 3", "duplicate key"],
        ),
        (
            "truncated.toml",
            "[catenary]\nspans = 6\n[train\n",
            &["line 3"],
        ),
        (
            "wrong_type.toml",
            "[solver]\ndt_s = \"small\"\n",
            &["`solver.dt_s`", "line 2, column 1"],
        ),
        (
            "unknown_key.toml",
            "[catenary]\nspams = 6\n",
            &["`catenary.spams`", "line 2, column 1"],
        ),
    ];
    for (file, text, needles) in cases {
        let p = common::write(&dir, file, text)
            .to_string_lossy()
            .into_owned();
        let o = pcsim(file, &["run", "--scenario", &p], true);
        let shown = format!("{file}: exit {}\nstderr: {}", o.code, o.stderr);
        assert_eq!(o.code, 2, "{shown}");
        for n in needles {
            assert!(o.stderr.contains(n), "stderr lacks {n:?}\n{shown}");
        }
        assert!(o.out_files.is_empty(), "{shown}");
        let shown_err = o.stderr.replace(&*p, file);
        println!(
            "| file `{file}` | {:?} | {} | `{}` |",
            text,
            o.code,
            shown_err.trim_end()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn command_line_argument_errors_exit_2() {
    let cases: [(&str, &[&str], &str); 4] = [
        (
            "unknown subcommand",
            &["frobnicate"],
            "unrecognized subcommand 'frobnicate'",
        ),
        (
            "missing --set value",
            &["run", "--set"],
            "a value is required for '--set <KEY=VALUE>'",
        ),
        (
            "unknown option",
            &["run", "--sett", "x=1"],
            "unexpected argument '--sett'",
        ),
        ("no subcommand", &[], "Usage: pcsim <COMMAND>"),
    ];
    for (what, args, needle) in cases {
        let o = pcsim(what, args, false);
        let shown = format!("{what}: exit {}\nstderr: {}", o.code, o.stderr);
        assert_eq!(o.code, 2, "{shown}");
        assert!(o.stderr.contains(needle), "{shown}");
        println!(
            "| {what} | `{}` | {} | `{}` |",
            args.join(" "),
            o.code,
            o.stderr.trim_end()
        );
    }
}

/// A reader that closes the pipe before the program prints (`pcsim run | head -0`) ends the
/// program quietly, never with a panic; the run's files, written atomically, are whole or
/// absent.
#[cfg(unix)]
#[test]
fn a_closed_stdout_is_not_a_panic() {
    let dir = common::scratch("closed-stdout");
    let out = dir.join("out");
    let mut child = common::command()
        .arg("run")
        .args(SMALL)
        .args(["--trace", "none", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Close the read end at once: every print of the program meets a broken pipe.
    drop(child.stdout.take());
    let stderr = read_all(child.stderr.take());
    let status = child.wait().unwrap();
    assert!(!stderr.contains("panicked"), "stderr: {stderr}");
    assert_ne!(
        status.code(),
        Some(101),
        "a panic's exit code; stderr: {stderr}"
    );
    // The summary, if written, is whole JSON.
    if let Ok(text) = std::fs::read_to_string(out.join("summary.json")) {
        assert!(
            serde_json::from_str::<serde_json::Value>(&text).is_ok(),
            "summary.json: {text}"
        );
    }
}
