//! The roof motion from a measured PSD (`train.roof.psd_file`, docs/lines.md): a flat table runs
//! as the flat band of the same RMS, a relative path is the scenario file's, and every bad file
//! is refused naming the key, the file, the line, the column, the value and the range.
//!
//! Figures: `cargo test --release -p pcs-sim --test roof -- --nocapture`.

mod common;

use common::{run, scratch};
use pcs_sim::run::Recording;
use pcs_sim::scenario::Scenario;
use std::path::PathBuf;

const LINE: &[(&str, &str)] = &[
    ("catenary.spans", "30"),
    ("stats.skip_start_spans", "10"),
    ("stats.skip_end_spans", "4"),
    ("train.start_m", "30"),
];

/// The scenario of the overrides `sets` is refused with a message that holds every one of
/// `words`.
fn refused(sets: &[(&str, &str)], words: &[&str]) {
    let e = Scenario::from_toml_with_overrides(None, sets)
        .unwrap_err()
        .to_string();
    println!("{e}");
    for w in words {
        assert!(e.contains(w), "`{w}` not in {e}");
    }
}

/// A flat PSD table over 0.5–10 Hz of the mean square of a 2 mm RMS band gives the run of
/// `train.roof.rms_mm = 2` (the same sines, amplitudes to rounding): σ, max and min within 1e-9
/// relative, and the roof moved (σ differs from the run on a roof at rest by more than 1 %).
/// The table is given by a relative path in a scenario file and found beside it.
#[test]
fn a_flat_psd_runs_as_the_flat_band() {
    let d = scratch("flat");
    let (f0, f1, rms) = (0.5, 10.0, 2e-3);
    let s0 = rms * rms / (f1 - f0);
    std::fs::write(
        d.join("psd.csv"),
        format!(
            "# a flat band\nfrequency_hz,psd_m2_per_hz\n{f0},{s0:e}\n3.0,{s0:e}\n{f1},{s0:e}\n"
        ),
    )
    .unwrap();
    std::fs::write(d.join("s.toml"), "[train.roof]\npsd_file = \"psd.csv\"\n").unwrap();
    let from_psd = Scenario::load_with_overrides(Some(&d.join("s.toml")), LINE).unwrap();
    assert!(from_psd.train.roof.psd_file.ends_with("psd.csv"));
    let mut sets = LINE.to_vec();
    sets.push(("train.roof.rms_mm", "2"));
    let band = Scenario::from_toml_with_overrides(None, &sets).unwrap();
    let rest = Scenario::from_toml_with_overrides(None, LINE).unwrap();
    let (a, b, c) = (
        run(&from_psd, Recording::Minimal),
        run(&band, Recording::Minimal),
        run(&rest, Recording::Minimal),
    );
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
    println!(
        "flat PSD: σ {:.6} N, flat band {:.6} N, roof at rest {:.6} N",
        a.stats.std_n, b.stats.std_n, c.stats.std_n
    );
    for (x, y) in [
        (a.stats.std_n, b.stats.std_n),
        (a.stats.max_n, b.stats.max_n),
        (a.stats.min_n, b.stats.min_n),
    ] {
        assert!(rel(x, y) < 1e-9, "{x} {y}");
    }
    assert!(rel(b.stats.std_n, c.stats.std_n) > 0.01);
}

/// Bad tables and bad combinations are refused with the key, the file, the line and column, the
/// value and what it must be.
#[test]
fn bad_psd_files_are_refused_naming_file_line_and_column() {
    let d = scratch("bad");
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "header.csv",
            "f,psd\n1,1e-7\n2,1e-7\n",
            &["line 1", "frequency_hz,psd_m2_per_hz"],
        ),
        (
            "order.csv",
            "frequency_hz,psd_m2_per_hz\n1,1e-7\n3,1e-7\n2,1e-7\n",
            &["line 4", "`frequency_hz`", ": 2", "above 3"],
        ),
        (
            "negative.csv",
            "frequency_hz,psd_m2_per_hz\n1,1e-7\n2,-1e-7\n",
            &["line 3", "`psd_m2_per_hz`", "-1e-7", ">= 0"],
        ),
        (
            "text.csv",
            "frequency_hz,psd_m2_per_hz\n1,1e-7\n2,lots\n",
            &["line 3", "`psd_m2_per_hz`", "lots"],
        ),
        (
            "cells.csv",
            "frequency_hz,psd_m2_per_hz\n1,1e-7,3\n2,1e-7\n",
            &["line 2", "3 cells"],
        ),
        (
            "one.csv",
            "frequency_hz,psd_m2_per_hz\n1,1e-7\n",
            &["1 rows", "at least 2"],
        ),
        (
            "zero.csv",
            "frequency_hz,psd_m2_per_hz\n1,0\n2,0\n",
            &["0 everywhere"],
        ),
        (
            "high.csv",
            "frequency_hz,psd_m2_per_hz\n1,1e-7\n200,1e-7\n",
            &["200 Hz", "at most 100 Hz"],
        ),
        // √∫S = √(1 Hz · 1e300 m²/Hz) = 1e150 m: beyond the 50 mm of train.roof.rms_mm (the
        // run would blow up and blame the controller).
        (
            "huge.csv",
            "frequency_hz,psd_m2_per_hz\n1,1e300\n2,1e300\n",
            &["an RMS of 1e153 mm", "at most 50 mm"],
        ),
        // 50.1 mm RMS: ∫S = 0.0501² m² over 1 Hz.
        (
            "over.csv",
            "frequency_hz,psd_m2_per_hz\n1,2.51001e-3\n2,2.51001e-3\n",
            &["an RMS of 50.1 mm", "at most 50 mm"],
        ),
    ];
    for (name, text, words) in cases {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        let path = p.to_string_lossy().into_owned();
        let named = ["train.roof.psd_file", name];
        let words: Vec<&str> = named.iter().chain(words.iter()).copied().collect();
        refused(&[("train.roof.psd_file", path.as_str())], &words);
    }
    let ok = d.join("ok.csv");
    std::fs::write(&ok, "frequency_hz,psd_m2_per_hz\n1,1e-7\n2,1e-7\n").unwrap();
    let ok = ok.to_string_lossy().into_owned();
    let missing = d.join("missing.csv").to_string_lossy().into_owned();
    for (sets, words) in [
        (
            vec![("train.roof.psd_file", missing.as_str())],
            vec!["train.roof.psd_file", "missing.csv", "readable"],
        ),
        (
            vec![
                ("train.roof.psd_file", ok.as_str()),
                ("train.roof.rms_mm", "1"),
            ],
            vec!["train.roof.rms_mm", "must be 0 with train.roof.psd_file"],
        ),
        (
            vec![
                ("train.roof.psd_file", ok.as_str()),
                ("pantograph.preset", "multibody"),
            ],
            vec!["train.roof.psd_file", "lumped"],
        ),
    ] {
        refused(&sets, &words);
    }
}

/// A measured series (`train.roof.series_file`) sampled every 0.25 ms from the flat band's
/// motion runs as the flat band (σ, max and min within 1e-3 relative: the series is linear
/// between samples); a series shorter than the run, or not ascending, or beside another roof
/// motion, is refused naming the file and what it must be.
#[test]
fn a_measured_series_runs_as_the_motion_it_samples() {
    use pcs_model::pantograph::lumped::RoofMotion;
    let d = scratch("series");
    let mut sets = LINE.to_vec();
    sets.push(("train.roof.rms_mm", "2"));
    let band = Scenario::from_toml_with_overrides(None, &sets).unwrap();
    let r = &band.train.roof;
    let m = RoofMotion::flat_band(r.rms_mm * 1e-3, r.f_min_hz, r.f_max_hz, 64, r.seed);
    let mut text = String::from("time_s,displacement_m\n");
    for i in 0..=20_000 {
        let t = i as f64 * 2.5e-4;
        // The motion relative to its start is what the flat band applies; the series is taken
        // relative to its value at 0 s, so an offset does not matter: add one.
        text.push_str(&format!("{t:?},{:?}\n", m.at(t).0 + 0.01));
    }
    let p = d.join("series.csv");
    std::fs::write(&p, &text).unwrap();
    let path = p.to_string_lossy().into_owned();
    let mut sets = LINE.to_vec();
    sets.push(("train.roof.series_file", path.as_str()));
    let series = Scenario::from_toml_with_overrides(None, &sets).unwrap();
    let (a, b) = (
        run(&series, Recording::Minimal),
        run(&band, Recording::Minimal),
    );
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
    println!(
        "roof series of the flat band: σ {:.6} N against {:.6} N ({:.1e}), max {:.3} / {:.3} N, min {:.3} / {:.3} N",
        a.stats.std_n,
        b.stats.std_n,
        rel(a.stats.std_n, b.stats.std_n),
        a.stats.max_n,
        b.stats.max_n,
        a.stats.min_n,
        b.stats.min_n
    );
    for (x, y) in [
        (a.stats.std_n, b.stats.std_n),
        (a.stats.max_n, b.stats.max_n),
        (a.stats.min_n, b.stats.min_n),
    ] {
        assert!(rel(x, y) < 1e-3, "{x} {y}");
    }
    // Refusals.
    let short = d.join("short.csv");
    std::fs::write(&short, "time_s,displacement_m\n0,0\n1.5,1e-3\n").unwrap();
    let back = d.join("back.csv");
    std::fs::write(&back, "time_s,displacement_m\n0,0\n2,1e-3\n1,0\n").unwrap();
    let psd = d.join("psd.csv");
    std::fs::write(&psd, "frequency_hz,psd_m2_per_hz\n1,1e-7\n2,1e-7\n").unwrap();
    let s = |p: &PathBuf| p.to_string_lossy().into_owned();
    let (short, back, psd) = (s(&short), s(&back), s(&psd));
    for (extra, words) in [
        (
            vec![("train.roof.series_file", short.as_str())],
            vec![
                "train.roof.series_file",
                "short.csv",
                "0 s to 1.5 s",
                "shorter than the run",
            ],
        ),
        (
            vec![("train.roof.series_file", back.as_str())],
            vec!["back.csv", "line 4", "`time_s`", "above 2"],
        ),
        (
            vec![
                ("train.roof.series_file", path.as_str()),
                ("train.roof.psd_file", psd.as_str()),
            ],
            vec!["train.roof.series_file", "only motion"],
        ),
    ] {
        let mut sets = LINE.to_vec();
        sets.extend(extra);
        refused(&sets, &words);
    }
}
