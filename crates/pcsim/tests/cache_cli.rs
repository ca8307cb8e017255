//! `pcsim cache` and the catenary modes every command keeps in the cache: a run reads the modes
//! an earlier run computed and writes the same files; the listing, the clearing (the cache's
//! own files only) and the errors.

mod common;

use common::{scratch, SIX_SPANS};
use std::path::Path;
use std::process::{Command, Output};

/// `pcsim args` with the cache in `cache` (`None`: `PCSIM_CACHE=off`).
fn pcsim_with(cache: Option<&Path>, args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_pcsim"));
    c.args(args).env_remove("PCSIM_CACHE_MAX_MB");
    match cache {
        Some(d) => c.env("PCSIM_CACHE_DIR", d).env_remove("PCSIM_CACHE"),
        None => c.env("PCSIM_CACHE", "off"),
    };
    c.output().expect("pcsim starts")
}

fn stdout(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout.clone()).unwrap()
}

/// A run's files with the wall times (the only lines that differ between two runs) dropped.
fn run_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let mut b = std::fs::read(e.path()).unwrap();
            if name == "summary.json" {
                b = String::from_utf8(b)
                    .unwrap()
                    .lines()
                    .filter(|l| !l.contains("wall_s\"") && !l.contains("mode_build_s\""))
                    .collect::<Vec<_>>()
                    .join("\n")
                    .into_bytes();
            }
            (name, b)
        })
        .collect();
    v.sort();
    v
}

/// The `modes` row of the listing: its entry count.
fn mode_entries(listing: &str) -> usize {
    listing
        .lines()
        .find(|l| l.trim_start().starts_with("modes "))
        .map_or(0, |l| l.split_whitespace().nth(1).unwrap().parse().unwrap())
}

#[test]
fn a_run_reads_the_modes_an_earlier_run_computed_and_writes_the_same_files() {
    let d = scratch("runs");
    let cache = d.join("cache");
    let run = |c: Option<&Path>, out: &str| {
        let out = d.join(out);
        let mut a = vec!["run", "--out", out.to_str().unwrap()];
        a.extend(SIX_SPANS);
        stdout(&pcsim_with(c, &a));
        run_files(&out)
    };
    let listing = || stdout(&pcsim_with(Some(&cache), &["cache"]));
    assert!(listing().contains("no entries"), "{}", listing());
    let off = run(None, "off");
    assert!(
        listing().contains("no entries"),
        "PCSIM_CACHE=off writes nothing"
    );
    let cold = run(Some(&cache), "cold");
    let l = listing();
    assert_eq!(mode_entries(&l), 1, "{l}");
    assert!(
        l.contains(&cache.display().to_string()) && l.contains("total"),
        "{l}"
    );
    let entry = || {
        let f: Vec<_> = std::fs::read_dir(&cache).unwrap().flatten().collect();
        assert_eq!(f.len(), 1);
        f[0].path()
    };
    #[cfg(unix)]
    let ino = || std::os::unix::fs::MetadataExt::ino(&std::fs::metadata(entry()).unwrap());
    #[cfg(unix)]
    let before = ino();
    let warm = run(Some(&cache), "warm");
    assert_eq!(mode_entries(&listing()), 1, "the warm run adds no entry");
    // The warm run read the entry and did not write it again (a write renames a new file).
    #[cfg(unix)]
    assert_eq!(ino(), before);
    assert!(
        cold == off && warm == off,
        "the same files cold, warm and without the cache"
    );
    // Another line is another entry.
    let other = d.join("other");
    let mut a = vec!["run", "--out", other.to_str().unwrap()];
    a.extend(SIX_SPANS);
    a.extend(["--set", "catenary.ei_n_m2=2.8e5"]);
    stdout(&pcsim_with(Some(&cache), &a));
    assert_eq!(mode_entries(&listing()), 2);
    // Clearing removes the cache's files and leaves a user's file alone.
    std::fs::write(cache.join("notes.txt"), "mine").unwrap();
    let c = stdout(&pcsim_with(Some(&cache), &["cache", "clear"]));
    assert!(c.contains("2 files removed"), "{c}");
    assert!(cache.join("notes.txt").exists());
    assert!(listing().contains("no entries"), "{}", listing());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_cache_command_says_what_is_wrong_with_its_directory() {
    let d = scratch("errors");
    // A directory that is a file: an I/O error naming it (exit code 1).
    let file = d.join("a-file");
    std::fs::write(&file, "not a directory").unwrap();
    for a in [&["cache"][..], &["cache", "clear"]] {
        let o = pcsim_with(Some(&file), a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains(&file.display().to_string()), "{err}");
    }
    // No directory known: a bad-input error saying what to set (exit code 2).
    let o = Command::new(env!("CARGO_BIN_EXE_pcsim"))
        .arg("cache")
        .env_remove("PCSIM_CACHE_DIR")
        .env_remove("HOME")
        .env_remove("XDG_CACHE_HOME")
        .env_remove("LOCALAPPDATA")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("set PCSIM_CACHE_DIR"), "{err}");
    // The help names the variables.
    let h = stdout(&pcsim_with(None, &["cache", "--help"]));
    for w in ["PCSIM_CACHE_DIR", "PCSIM_CACHE=off", "clear", "show"] {
        assert!(h.contains(w), "{w} in {h}");
    }
    let _ = std::fs::remove_dir_all(&d);
}
