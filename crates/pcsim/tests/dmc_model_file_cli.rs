//! `pcsim run` with DMC writes `step_response.csv`, and `control.dmc.step_response_csv` reads
//! it back: the same trace bit for bit; a bad model file exits with 2 and writes nothing.

mod common;

use std::path::Path;

/// A DMC-Fuzzy-PID loop with 2 + 3 ms of delay on the 6-span line (`common::SIX_SPANS`), so
/// each run is quick.
const CASE: [&str; 10] = [
    "--set",
    "control.controller=dmc-fuzzy-pid",
    "--set",
    "control.gain_scale=0.1",
    "--set",
    "control.sensor_delay_ms=2",
    "--set",
    "control.actuator_delay_ms=3",
    "--set",
    "control.dmc.identification_steps=200",
];

fn pcsim_run(out: &Path, extra: &[String]) -> std::process::Output {
    common::command()
        .arg("run")
        .args(common::SIX_SPANS)
        .args(CASE)
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .expect("pcsim runs")
}

#[test]
fn run_writes_the_model_and_a_run_on_it_gives_the_same_trace() {
    let dir = common::scratch("roundtrip");
    let (a, b) = (dir.join("identified"), dir.join("loaded"));
    let o = pcsim_run(&a, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let model = a.join("step_response.csv");
    let text = std::fs::read_to_string(&model).expect("step_response.csv written");
    assert!(
        text.starts_with("sample,time_s,mean_n_per_nm,instant1_at_"),
        "{text:.80}"
    );
    // 200 samples, the first 5 (the delay) exactly zero.
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(rows.len(), 200);
    assert!(rows[..5].iter().all(|r| r.split(',').nth(2) == Some("0")));
    assert_ne!(rows[5].split(',').nth(2), Some("0"));
    let o = pcsim_run(
        &b,
        &[
            "--set".into(),
            format!("control.dmc.step_response_csv={}", model.display()),
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ta = std::fs::read(a.join("trace.csv")).unwrap();
    let tb = std::fs::read(b.join("trace.csv")).unwrap();
    assert!(ta == tb, "trace.csv differs");
    assert_eq!(
        std::fs::read_to_string(b.join("step_response.csv")).unwrap(),
        text
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_model_file_exits_with_2_and_writes_nothing() {
    let dir = common::scratch("bad");
    let bad = common::write(
        &dir,
        "bad.csv",
        "sample,time_s,mean_n_per_nm\n1,0.001,0\n2,0.002,oops\n",
    );
    for (file, says) in [
        (bad.clone(), "`oops`"),
        (dir.join("missing.csv"), "readable"),
    ] {
        let out = dir.join("out");
        let o = pcsim_run(
            &out,
            &[
                "--set".into(),
                format!("control.dmc.step_response_csv={}", file.display()),
            ],
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("control.dmc.step_response_csv"), "{err}");
        assert!(err.contains(says), "{err}");
        assert!(!out.exists(), "nothing may be written on error");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
