//! Run verdicts through the binary, as a user meets them: `pcsim run` warns about a completed run
//! whose verdict is not `ok` (exit 0) and writes the verdict to summary.json; a run that stops
//! early writes its trace up to the failure and a flagged summary.json, and exits 4 when the loop
//! drove the pantograph onto its stop (a physical event) or 3 on a numerical failure.

mod common;

use std::path::Path;

/// A 6-span line (statistics over the middle 4).
const SMALL: [&str; 8] = common::SIX_SPANS;

struct Run {
    code: i32,
    stdout: String,
    stderr: String,
    summary: serde_json::Value,
    trace: String,
    files: Vec<String>,
}

fn run(name: &str, sets: &[&str]) -> Run {
    let dir = common::scratch(name);
    let out = dir.join("out");
    let o = common::command()
        .arg("run")
        .args(sets)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("pcsim starts");
    let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap_or_default();
    let summary = serde_json::from_str(&read("summary.json")).unwrap_or(serde_json::Value::Null);
    let mut files: Vec<String> = std::fs::read_dir(&out)
        .map(|rd| {
            rd.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    let r = Run {
        code: o.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        trace: read("trace.csv"),
        summary,
        files,
    };
    let _ = std::fs::remove_dir_all(&dir);
    r
}

fn small(extra: &[&'static str]) -> Vec<&'static str> {
    let mut v = SMALL.to_vec();
    v.extend_from_slice(extra);
    v
}

/// Every row of a trace has as many finite fields as the header; returns (rows, last time).
fn check_trace(trace: &str) -> (usize, f64) {
    let mut lines = trace.lines();
    let n = lines.next().expect("header").split(',').count();
    let mut rows = 0;
    let mut last = f64::NAN;
    for l in lines {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), n, "{l}");
        assert!(v.iter().all(|x| x.is_finite()), "{l}");
        last = v[0];
        rows += 1;
    }
    (rows, last)
}

fn no_temporaries(files: &[String]) {
    assert_eq!(
        files,
        ["spans.csv", "spans.svg", "summary.json", "trace.csv"],
        "{files:?}"
    );
}

#[test]
fn an_ok_run_says_so_and_does_not_warn() {
    let r = run("ok", &small(&[]));
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("verdict: ok"), "{}", r.stdout);
    assert!(!r.stderr.contains("warning"), "{}", r.stderr);
    assert_eq!(r.summary["verdict"], "ok");
    assert_eq!(r.summary["stable"], true);
    assert_eq!(r.summary["completed"], true);
    assert!(r.summary["failure"].is_null());
    assert_eq!(r.summary["contact_loss_limit_pct"], 0.0);
    assert_eq!(r.summary["growth_limit"], 1.2);
    assert!(r.summary["growth_ratio"].as_f64().unwrap() > 0.0);
}

#[test]
fn a_run_that_loses_contact_warns_and_exits_0() {
    // The paper's PID on the lumped DSA250: most of the window without contact.
    let r = run("loss", &small(&["--set", "control.controller=pid"]));
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stderr.contains("warning: verdict `contact-loss`"),
        "{}",
        r.stderr
    );
    assert!(r.stderr.contains("not a valid measurement"), "{}", r.stderr);
    assert!(r.stdout.contains("[contact-loss]"), "{}", r.stdout);
    assert_eq!(r.summary["verdict"], "contact-loss");
    assert_eq!(r.summary["stable"], false);
    assert!(r.summary["contact_loss_pct"].as_f64().unwrap() > 0.0);
    assert!(r.summary["verdict_detail"]
        .as_str()
        .unwrap()
        .contains("loss of contact"));
    // With a limit above its loss (and the growth test off) the same run is ok.
    let r = run(
        "loss-limit",
        &small(&[
            "--set",
            "control.controller=pid",
            "--set",
            "stats.contact_loss_limit_pct=100",
            "--set",
            "stats.growth_limit=inf",
        ]),
    );
    assert_eq!(r.summary["verdict"], "ok", "{}", r.stderr);
}

#[test]
fn a_growing_run_warns_and_exits_0() {
    // The paper's PID without delay on the multibody plant (the study's PID at 0 ms).
    let r = run(
        "growing",
        &[
            "--set",
            "pantograph.preset=multibody",
            "--set",
            "control.controller=pid",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stderr.contains("warning: verdict `growing`"),
        "{}",
        r.stderr
    );
    assert_eq!(r.summary["verdict"], "growing");
    assert_eq!(r.summary["stable"], false);
    assert!(r.summary["growth_ratio"].as_f64().unwrap() > 1.2);
    assert!(r.summary["reference_growth_ratio"].as_f64().unwrap() > 0.0);
}

#[test]
fn a_loop_that_drives_the_pantograph_onto_its_stop_exits_4_and_keeps_its_trace() {
    for (name, preset, stop) in [
        (
            "stop-multibody",
            "pantograph.preset=multibody",
            "lower stop",
        ),
        ("stop-lumped", "pantograph.preset=dsa250", "below the wire"),
    ] {
        let r = run(
            name,
            &small(&[
                "--set",
                preset,
                "--set",
                "control.controller=pid",
                "--set",
                "control.gain_scale=1e4",
            ]),
        );
        assert_eq!(r.code, 4, "{name}: {}", r.stderr);
        for needle in [
            "reached its stop",
            stop,
            "physical event",
            "not a time-step problem",
            "pcsim analyze",
            "control.gain_scale",
        ] {
            assert!(
                r.stderr.contains(needle),
                "{name}: no {needle:?} in {}",
                r.stderr
            );
        }
        assert!(!r.stderr.contains("panicked"));
        // The message is prose: no run of spaces left by a broken string continuation.
        assert!(!r.stderr.contains("   "), "{name}: {}", r.stderr);
        no_temporaries(&r.files);
        let s = &r.summary;
        assert_eq!(s["verdict"], "diverged", "{name}");
        assert_eq!(s["stable"], false);
        assert_eq!(s["completed"], false);
        assert_eq!(s["failure"]["kind"], "end-stop");
        assert!(s["std_n"].is_null(), "{name}: a stopped run has no σ");
        let t_fail = s["failure"]["time_s"].as_f64().unwrap();
        let dt = s["scenario"]["solver"]["dt_s"].as_f64().unwrap();
        // The trace is complete up to the step before the failure.
        let (rows, last) = check_trace(&r.trace);
        assert_eq!(rows as u64, s["steps"].as_u64().unwrap() + 1, "{name}");
        assert!(
            (last + dt - t_fail).abs() < 1e-9,
            "{name}: {last} vs {t_fail}"
        );
        assert!(r.stdout.contains("(up to the failure)"), "{}", r.stdout);
    }
}

#[test]
fn a_numerical_failure_exits_3_and_keeps_its_trace() {
    // A derivative gain of 1e6 N m s/N with a 1 µs filter drives the head more than 1 m into the
    // wire within a few ms (an uplift of 200 kN, the old trigger, is now refused by validation).
    let r = run(
        "numerical",
        &small(&[
            "--set",
            "control.controller=pid",
            "--set",
            "control.kp=0",
            "--set",
            "control.ki=0",
            "--set",
            "control.kd=1e6",
            "--set",
            "control.derivative_filter_ms=0.001",
        ]),
    );
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert!(r.stderr.contains("numerical failure"), "{}", r.stderr);
    assert!(!r.stderr.contains("physical event"), "{}", r.stderr);
    no_temporaries(&r.files);
    assert_eq!(r.summary["verdict"], "diverged");
    assert_eq!(r.summary["failure"]["kind"], "numerical");
    let (rows, _) = check_trace(&r.trace);
    assert!(rows >= 1, "at least the initial state");
    assert!(r.stderr.contains("into the wire"), "{}", r.stderr);
}

#[test]
fn a_stopped_run_replaces_the_files_of_an_earlier_run() {
    let dir = common::scratch("replace");
    let out = dir.join("out");
    let pcsim = |sets: &[&str]| {
        common::command()
            .arg("run")
            .args(SMALL)
            .args(sets)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap()
    };
    assert_eq!(pcsim(&[]).status.code(), Some(0));
    let o = pcsim(&[
        "--set",
        "pantograph.preset=multibody",
        "--set",
        "control.controller=pid",
        "--set",
        "control.gain_scale=1e4",
    ]);
    assert_eq!(o.status.code(), Some(4));
    let s = common::read_json(&out.join("summary.json"));
    assert_eq!(s["verdict"], "diverged");
    let _ = check_trace(&std::fs::read_to_string(out.join("trace.csv")).unwrap());
    let _ = std::fs::remove_dir_all(Path::new(&dir));
}

/// With several pantographs the printed statistics are the leading one's: when only a trailing
/// pantograph loses contact, they are not marked, and the warning says which figures hold.
#[test]
fn a_trailing_pantographs_contact_loss_leaves_the_leaders_figures_valid() {
    let r = run(
        "trailing-loss",
        &[
            "--scenario",
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../docs/examples/pantographs/two-pantographs.toml"
            ),
            "--set",
            "train.speed_kmh=301",
            "--trace",
            "none",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.summary["verdict"], "contact-loss");
    assert_eq!(r.summary["pantographs"][0]["verdict"], "ok");
    assert!(
        r.stderr.contains("pantograph 2")
            && r.stderr
                .contains("the leading pantograph's statistics above are valid"),
        "{}",
        r.stderr
    );
    let sigma = r.stdout.lines().find(|l| l.contains("σ (20 Hz)")).unwrap();
    assert!(!sigma.contains('['), "{sigma}");
    // The trailing pantograph's force span by span, beside the leading one's.
    for f in ["spans.csv", "spans.svg", "spans_2.csv", "spans_2.svg"] {
        assert!(r.files.iter().any(|x| x == f), "{f} in {:?}", r.files);
    }
    assert!(!r.files.iter().any(|x| x == "spans_3.csv"));
}
