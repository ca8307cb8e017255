//! `pcsim plot` through the binary: a sweep's σ-against-delay figure and overlaid run traces.

mod common;

const SMALL: [&str; 8] = common::TWELVE_SPANS;

fn inside(svg: &str) {
    let o = pcsim::charts::check::text_overflows(svg).unwrap();
    assert!(o.is_empty(), "{}", pcsim::charts::check::describe(&o));
}

use common::pcsim;

/// Runs `pcsim args` on the small line and asserts that it succeeds.
fn on_the_small_line(args: &[&str]) {
    let o = pcsim(&[args, &SMALL[..]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn plots_a_sweep_and_traces_and_refuses_a_missing_column() {
    let dir = common::scratch("sweep-and-traces");
    let spec = common::spec_file(&dir, common::NONE_AND_PID);
    let sw = dir.join("sweep");
    on_the_small_line(&[
        "sweep",
        "--spec",
        spec.to_str().unwrap(),
        "--out",
        sw.to_str().unwrap(),
        // A gentle PID, so that its rows are `ok` and drawn (the paper's gains lose contact on
        // this pantograph, and rows that are not ok have no σ: only their verdicts are marked).
        "--set",
        "control.gain_scale=0.05",
    ]);
    assert!(pcsim(&["plot", "--sweep", sw.to_str().unwrap()])
        .status
        .success());
    let svg = std::fs::read_to_string(sw.join("sigma_vs_delay.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("both delay (N)") && svg.contains("no control")
    );
    inside(&svg);

    let run = dir.join("run");
    on_the_small_line(&["run", "--out", run.to_str().unwrap()]);
    // summary.json carries every key of the CLI contract.
    let summary = common::read_json(&run.join("summary.json"));
    for key in [
        "mean_n",
        "std_n",
        "std_raw_n",
        "stat_max_n",
        "stat_min_n",
        "max_n",
        "min_n",
        "contact_loss_pct",
        "max_support_uplift_mm",
        "steps",
        "simulated_s",
        "wall_s",
    ] {
        assert!(summary[key].is_number(), "summary.json lacks {key}");
    }
    let trace = run.join("trace.csv");
    let out = dir.join("traces.svg");
    let ok = pcsim(&[
        "plot",
        "--trace",
        trace.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok.status.success());
    let svg = std::fs::read_to_string(&out).unwrap();
    // Words with units, not the column name; the line's supports and joints from summary.json.
    assert!(
        svg.contains(">contact force Fc, 20 Hz low-pass (N)</text>"),
        "{svg}"
    );
    assert!(svg.contains(">position x (m)</text>"));
    assert!(svg.contains(">busbar joint</text>") && svg.contains(">support (grid line)</text>"));
    inside(&svg);
    // A run of the paper's PID on this pantograph: its trace is drawn, its label says its
    // verdict when that is not ok (read from the summary.json next to the trace).
    let run_pid = dir.join("run-pid");
    on_the_small_line(&[
        "run",
        "--out",
        run_pid.to_str().unwrap(),
        "--set",
        "control.controller=pid",
    ]);
    let summary = common::read_json(&run_pid.join("summary.json"));
    let verdict = summary["verdict"].as_str().unwrap().to_string();
    let out2 = dir.join("traces2.svg");
    let ok = pcsim(&[
        "plot",
        "--trace",
        trace.to_str().unwrap(),
        "--trace",
        run_pid.join("trace.csv").to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert!(ok.status.success());
    let svg = std::fs::read_to_string(&out2).unwrap();
    if verdict == "ok" {
        assert!(svg.contains(">run-pid</text>"), "{svg}");
    } else {
        assert!(
            svg.contains(&format!(">run-pid: {verdict}</text>")),
            "{svg}"
        );
    }
    assert!(svg.contains(">run</text>"), "{svg}");
    inside(&svg);
    let bad = pcsim(&[
        "plot",
        "--trace",
        trace.to_str().unwrap(),
        "--column",
        "nope",
        "--out",
        dir.join("x.svg").to_str().unwrap(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("no column `nope`"));
    assert!(!dir.join("x.svg").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
