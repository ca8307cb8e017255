//! `pcsim beyond` interrupted by SIGINT in its delay sweep (the grid's observer asks the cases
//! not yet started to stay unrun): it exits 130 naming the step, keeps the files of the steps
//! that finished (the held-out study's), writes no table of the unfinished sweep and no
//! summary, and leaves no temporary file.

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn sigint_in_the_delay_sweep_stops_after_the_running_cases() {
    if !common::has_kill() {
        return;
    }
    let dir = common::scratch("quick");
    let out = dir.join("out");
    let mut child = common::command()
        .args(["beyond", "--quick", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("pcsim starts");
    // The held-out study is the first step; its files are written before the delay sweep starts.
    let t0 = Instant::now();
    while !out.join("line_maps.csv").exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(900),
            "the held-out study did not finish"
        );
        if let Some(status) = child.try_wait().unwrap() {
            panic!("pcsim beyond ended before the delay sweep: {status}");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    assert!(
        stderr.contains("stopped by Ctrl-C in the delay sweep after"),
        "{stderr}"
    );
    assert_eq!(
        common::entries(&out),
        [
            "heldout.csv",
            "heldout_learning_trips.csv",
            "line_maps.csv",
            "response.csv"
        ],
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
