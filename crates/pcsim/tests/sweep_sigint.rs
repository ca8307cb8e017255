//! With the real binary: a sweep interrupted by SIGINT leaves only complete files,
//! and `--resume` finishes the missing cases to the same `results.csv` as an uninterrupted run.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SMALL: [&str; 8] = common::TWELVE_SPANS;

fn sweep(spec: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = common::command();
    c.arg("sweep")
        .arg("--spec")
        .arg(spec)
        .args(SMALL)
        .arg("--out")
        .arg(out)
        .args(extra);
    c.stdout(Stdio::null()).stderr(Stdio::null());
    c
}

fn case_files(dir: &Path) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(dir.join("cases")) else {
        return Vec::new();
    };
    let mut v: Vec<PathBuf> = rd.map(|e| e.unwrap().path()).collect();
    v.sort();
    v
}

#[test]
fn sigint_then_resume_gives_the_uninterrupted_result() {
    if !common::has_kill() {
        return;
    }
    let dir = common::scratch("run");
    let spec = common::spec_file(
        &dir,
        "controllers = [\"none\", \"pid\", \"fuzzy-pid\"]\ndelays_ms = [0, 5, 10, 15]\n",
    );
    let whole = dir.join("whole");
    assert!(sweep(&spec, &whole, &["--jobs", "1"])
        .status()
        .unwrap()
        .success());
    let expected = std::fs::read_to_string(whole.join("results.csv")).unwrap();

    let part = dir.join("part");
    let mut child = sweep(&spec, &part, &["--jobs", "1"]).spawn().unwrap();
    // Wait for the first finished case, then interrupt.
    let t0 = Instant::now();
    while case_files(&part).is_empty() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    let pid = child.id().to_string();
    let _ = Command::new("kill").args(["-s", "INT", &pid]).status();
    let status = child.wait().unwrap();
    let files = case_files(&part);
    if status.success() && part.join("results.csv").exists() {
        // The sweep finished before the signal landed: nothing to resume, still consistent.
        assert_eq!(
            std::fs::read_to_string(part.join("results.csv")).unwrap(),
            expected
        );
        return;
    }
    assert_eq!(status.code(), Some(130), "exit status after SIGINT");
    assert!(
        !part.join("results.csv").exists(),
        "an interrupted sweep wrote results.csv"
    );
    // Only complete case files, no temporaries.
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        assert!(!name.contains(".tmp"), "temporary left behind: {name}");
        let text = std::fs::read_to_string(f).unwrap();
        assert!(
            text.ends_with('\n') && text.lines().count() == 2,
            "incomplete case file {name}"
        );
    }
    assert!(sweep(&spec, &part, &["--jobs", "1", "--resume"])
        .status()
        .unwrap()
        .success());
    assert_eq!(
        std::fs::read_to_string(part.join("results.csv")).unwrap(),
        expected
    );
    let _ = std::fs::remove_dir_all(&dir);
}
