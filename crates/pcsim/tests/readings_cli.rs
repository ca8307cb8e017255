//! `pcsim readings` through the binary on a short line: the files it writes, the best reading
//! as a scenario that loads back, and bad arguments. (A reading the plant cannot take, a row
//! with its reason, is a unit test of `pcs_sim::readings`.)

mod common;

use common::pcsim;
use pcs_sim::scenario::Scenario;

/// A 10-span line (statistics over spans 3 to 8).
const SMALL: [&str; 8] = [
    "--set",
    "catenary.spans=10",
    "--set",
    "train.start_m=0",
    "--set",
    "stats.skip_start_spans=3",
    "--set",
    "stats.skip_end_spans=2",
];

#[test]
fn two_readings_write_the_table_the_figure_the_report_and_the_best_scenario() {
    let dir = common::scratch("two");
    let out = dir.join("out");
    let mut args = vec!["readings", "--quick", "--limit", "2", "--jobs", "2"];
    args.extend_from_slice(&SMALL);
    args.extend_from_slice(&["--out", out.to_str().unwrap()]);
    let o = pcsim(&args);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("2 readings (2 runnable)"), "{stdout}");
    assert!(stdout.contains("the paper's central result"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("readings.csv")).unwrap();
    let mut lines = csv.lines();
    let first = lines.next().unwrap();
    // The reading, its status, the claims one by one and the table's fit lead, in this order.
    let lead = "reading,pantograph,acts_on,gain_scale,delay_start,window,status,claims_held,\
                C1,C2,C3,C4,C5,C6,C7,C8,C9,C10,table_rms_pct,";
    assert!(first.starts_with(lead), "{first}");
    let header: Vec<&str> = first.split(',').collect();
    assert!(header.contains(&"central_result"), "{header:?}");
    // The columns of the settings from the paper's text come last, after `runs`.
    let tail = [
        "runs",
        "stage",
        "sample_time_ms",
        "head_damping_n_s_per_m",
        "contact_damping_n_s_per_m",
        "mode_cutoff_hz",
    ];
    assert_eq!(&header[header.len() - tail.len()..], &tail);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    // With --limit there is no stage 2; the grid's readings run at the base scenario's values.
    for r in &rows {
        assert_eq!(&r[r.len() - 5..], &["1", "1", "0", "0", "60"]);
    }
    // The quick grid's first two readings: multibody, hinge, gain 0.01, static then zero start.
    for (r, start) in rows.iter().zip(["static", "zero"]) {
        assert_eq!(r.len(), header.len());
        assert_eq!(&r[1..6], &["multibody", "hinge", "0.01", start, "steady"]);
        let held: usize = r[7].parse().unwrap();
        let n_holds = r[8..18].iter().filter(|v| **v == "holds").count();
        assert_eq!(held, n_holds);
        assert!(r[8..18].iter().all(|v| *v == "holds" || *v == "fails"));
    }
    let svg = std::fs::read_to_string(out.join("readings.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("claims held"));
    // Every text of the figure inside its SVG, in headless Chromium (skipped without it unless
    // PCSIM_REQUIRE_CHROMIUM is set, as in CI).
    if let Some((code, text)) = common::check_report(&out, None) {
        assert_eq!(code, 0, "check-report failed:\n{text}");
        assert!(text.contains("text element(s) inside their SVG"), "{text}");
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("hypothesis"));
    assert!(report.contains("## The paper's central result"));
    // The best reading loads back as a complete scenario of the same plant and line.
    let best = std::fs::read_to_string(out.join("best-reading.toml")).unwrap();
    let s = Scenario::from_toml_str(&best).unwrap();
    s.validate().unwrap();
    assert_eq!(s.catenary_values().spans, 10);
    assert_eq!(s.control.gain_scale, 0.01);
}

#[test]
fn bad_arguments_are_named_errors() {
    let o = pcsim(&["readings", "--limit", "0", "--out", "unused"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("--limit 0") && e.contains("1 or more"), "{e}");
    let o = pcsim(&["readings", "--set", "train.speed_kmh=-5", "--out", "unused"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("train.speed_kmh"), "{e}");
}
