//! Regression anchor: the hashes of the default outputs, which are deterministic to the bit.
//!
//! `pcsim reproduce --quick` (results.csv, claims.json, report.md with its wall times blanked),
//! the default `pcsim sweep` (results.csv) and the default `pcsim run` (trace.csv and
//! summary.json with its wall times blanked, spans.csv). A refactor keeps every hash; a change that moves
//! results on purpose updates them in the same commit and says why and by how much. Run with
//! `PCSIM_PRINT_HASHES=1 cargo test --release -p pcsim --test regression_anchor -- --nocapture`
//! to print the current hashes.

use std::path::{Path, PathBuf};

mod common;

/// (output, expected FNV-1a 64 of its normalised bytes).
const EXPECTED: &[(&str, u64)] = &[
    ("reproduce/results.csv", 0x5c92803841f3afb7),
    ("reproduce/claims.json", 0x04563a9d01ced049),
    ("reproduce/report.md", 0x3188e4ca7b8992e1),
    ("sweep/results.csv", 0xd9f5729e0e4410b4),
    ("run/trace.csv", 0xf656b6f2125bc626),
    ("run/summary.json", 0x061441f9cda5ac6a),
    ("run/spans.csv", 0xc8c7c6a859d13c0a),
];

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Blanks the numbers of the lines that carry wall-clock times: the report's "wall time" and
/// "measured in this run" lines and summary.json's `*wall_s` and `*build_s` keys.
fn normalise(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let timed = line.contains("wall time")
            || line.contains("measured in this run")
            || line.contains("wall_s\":")
            || line.contains("build_s\":");
        if timed {
            out.push_str(&blank_numbers(line));
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    out
}

fn blank_numbers(line: &str) -> String {
    let mut s = String::with_capacity(line.len());
    let mut in_num = false;
    for c in line.chars() {
        if c.is_ascii_digit() || (in_num && (c == '.' || c == 'e' || c == '-')) {
            if !in_num {
                s.push('#');
                in_num = true;
            }
        } else {
            in_num = false;
            s.push(c);
        }
    }
    s
}

fn pcsim(args: &[&str]) {
    // The anchor is of the computation: no cache of an earlier run is read.
    let st = common::command()
        .args(args)
        .env("PCSIM_CACHE", "off")
        .output()
        .expect("pcsim starts");
    assert!(
        st.status.success(),
        "pcsim {args:?} failed: {}",
        String::from_utf8_lossy(&st.stderr)
    );
}

fn root() -> PathBuf {
    common::scratch("outputs")
}

fn hash_of(dir: &Path, rel: &str) -> u64 {
    let text = std::fs::read_to_string(dir.join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
    fnv1a(normalise(&text).as_bytes())
}

#[test]
fn default_outputs_keep_their_hashes() {
    let d = root();
    let p = |s: &str| d.join(s).to_string_lossy().into_owned();
    pcsim(&["reproduce", "--quick", "--out", &p("reproduce")]);
    pcsim(&["sweep", "--out", &p("sweep")]);
    pcsim(&["run", "--out", &p("run")]);
    let got: Vec<(&str, u64)> = EXPECTED.iter().map(|(f, _)| (*f, hash_of(&d, f))).collect();
    if std::env::var_os("PCSIM_PRINT_HASHES").is_some() {
        for (f, h) in &got {
            println!("    (\"{f}\", 0x{h:016x}),");
        }
    }
    let wrong: Vec<String> = got
        .iter()
        .zip(EXPECTED)
        .filter(|((_, g), (_, e))| g != e)
        .map(|((f, g), (_, e))| format!("{f}: 0x{g:016x}, expected 0x{e:016x}"))
        .collect();
    assert!(
        wrong.is_empty(),
        "outputs changed (update the hashes only for a change that moves results on purpose, \
         and say why in the commit):\n{}",
        wrong.join("\n")
    );
    let _ = std::fs::remove_dir_all(&d);
}
