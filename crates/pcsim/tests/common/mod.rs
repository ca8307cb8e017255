//! Helpers shared by the binary's integration tests (each test file is its own crate, so each
//! uses only some of them).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// A 6-span line, statistics over the middle 4 (`--set` arguments).
pub const SIX_SPANS: [&str; 8] = [
    "--set",
    "catenary.spans=6",
    "--set",
    "train.start_m=0",
    "--set",
    "stats.skip_start_spans=1",
    "--set",
    "stats.skip_end_spans=1",
];

/// A 12-span line from 17 m, statistics over spans 5–10 (`--set` arguments).
pub const TWELVE_SPANS: [&str; 8] = [
    "--set",
    "catenary.spans=12",
    "--set",
    "train.start_m=17",
    "--set",
    "stats.skip_start_spans=4",
    "--set",
    "stats.skip_end_spans=2",
];

/// A fresh, empty scratch directory `<temp>/pcsim-<test file>-<pid>-<name>` (the test file's
/// name as its crate name, e.g. `bad_input`).
pub fn scratch(name: &str) -> PathBuf {
    let test = env!("CARGO_CRATE_NAME");
    let d = std::env::temp_dir().join(format!("pcsim-{test}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes `text` to the file `name` in `dir` and returns its path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Writes the sweep spec `text` to `dir/spec.toml` and returns its path.
pub fn spec_file(dir: &Path, text: &str) -> PathBuf {
    write(dir, "spec.toml", text)
}

/// A sweep spec of no control and PID at 0 and 10 ms.
pub const NONE_AND_PID: &str = "controllers = [\"none\", \"pid\"]\ndelays_ms = [0, 10]\n";

/// The JSON document in the file `path`.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap();
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The names of the entries of `dir`, sorted.
pub fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// What a finished `pcsim` printed: its stdout, then its stderr.
pub fn printed(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The `pcsim` binary as a command, its cache of catenary modes and study models in the test
/// run's own directory (`PCSIM_CACHE_DIR` under the target's test scratch, shared by the tests:
/// entries are written atomically) rather than the user's cache, unless the environment names
/// one. A test that sets `PCSIM_CACHE_DIR` or `PCSIM_CACHE` itself overrides this.
pub fn command() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_pcsim"));
    if std::env::var_os("PCSIM_CACHE_DIR").is_none() {
        c.env(
            "PCSIM_CACHE_DIR",
            Path::new(env!("CARGO_TARGET_TMPDIR")).join("pcsim-cache"),
        );
    }
    c
}

/// Runs the `pcsim` binary ([`command`]) with `args` and waits for it.
pub fn pcsim(args: &[&str]) -> Output {
    command().args(args).output().expect("pcsim starts")
}

/// Whether a `kill` command is there to send SIGINT with; without one, says that the test is
/// skipped (the tests that need one return at once).
pub fn has_kill() -> bool {
    let there = Command::new("kill")
        .arg("-l")
        .stdout(Stdio::null())
        .status()
        .is_ok();
    if !there {
        eprintln!("skipped: no `kill` command");
    }
    there
}

/// Runs `scripts/check-report.sh DIR` (with `CHECK_REPORT_DUMP` when `dump` is given):
/// `Some(exit code, stdout + stderr)`, or `None` when it skipped (no Chromium) and a browser is
/// not required.
pub fn check_report(dir: &Path, dump: Option<&Path>) -> Option<(i32, String)> {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scripts/check-report.sh");
    let mut cmd = Command::new("bash");
    cmd.arg(&script).arg(dir);
    if let Some(d) = dump {
        cmd.env("CHECK_REPORT_DUMP", d);
    }
    let out = cmd.output().expect("bash runs");
    let text = printed(&out);
    match out.status.code() {
        Some(77) => {
            assert!(
                std::env::var_os("PCSIM_REQUIRE_CHROMIUM").is_none(),
                "PCSIM_REQUIRE_CHROMIUM is set but Chromium is missing:\n{text}"
            );
            eprintln!("skipped the browser check (install Debian's chromium to run it): {text}");
            None
        }
        Some(c) => Some((c, text)),
        None => panic!("check-report.sh killed:\n{text}"),
    }
}
