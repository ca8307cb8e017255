//! The line file (`catenary.line_file`, docs/lines.md): the uniform line spelled out equals the
//! scenario keys to the bit; an unequal span, a measured profile and bad files.

mod common;

use common::{assert_same_trace, run};
use pcs_sim::build;
use pcs_sim::run::Recording;
use pcs_sim::scenario::{Scenario, ScenarioError};
use std::path::PathBuf;

/// A fresh directory for one test's files.
fn dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("line_file-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(d: &std::path::Path, name: &str, text: &str) -> String {
    let p = d.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// A short line: 20 spans, window from span 4 to span 18, start at support 2.
const SHORT: &[(&str, &str)] = &[
    ("catenary.spans", "20"),
    ("stats.skip_start_spans", "4"),
    ("stats.skip_end_spans", "2"),
    ("train.start_m", "17"),
];

fn with(sets: &[(&str, &str)], more: &[(&str, &str)]) -> Result<Scenario, ScenarioError> {
    let all: Vec<(&str, &str)> = sets.iter().chain(more).copied().collect();
    Scenario::from_toml_with_overrides(None, &all)
}

/// The line of the scenario keys, every value spelled out: supports at k·span with the
/// scenario's stiffness and mass, joints every joint spacing with their mass.
fn spelled_out(s: &Scenario) -> String {
    let v = s.catenary_values();
    let mut t = String::from("format = 1\n");
    for k in 0..=v.spans {
        t += &format!(
            "\n[[supports]]\nx_m = {:?}\nk_eq_n_per_m = {:?}\nm_eq_kg = {:?}\nheight_offset_mm = 0.0\n",
            k as f64 * v.properties.span_m,
            v.properties.k_eq_n_per_m,
            v.properties.m_eq_kg
        );
    }
    let len = v.length_m();
    let mut x = v.joint_offset_m.rem_euclid(v.properties.joint_spacing_m);
    while x < len {
        if x > 0.0 {
            t += &format!(
                "\n[[joints]]\nx_m = {x:?}\nmass_kg = {:?}\nstep_mm = 0.0\nkink_mrad = 0.0\n",
                v.properties.joint_mass_kg
            );
        }
        x += v.properties.joint_spacing_m;
    }
    t
}

#[test]
fn a_file_spelling_out_the_uniform_line_gives_the_same_bits() {
    let d = dir("uniform");
    let keys = with(SHORT, &[]).unwrap();
    let path = write(&d, "uniform.toml", &spelled_out(&keys));
    let file = with(SHORT, &[("catenary.line_file", &path)]).unwrap();
    assert_eq!(file.catenary_values().spans, 20);
    assert_eq!(file.stats_window_m(), keys.stats_window_m());
    let (a, b) = (run(&keys, Recording::Full), run(&file, Recording::Full));
    assert_eq!(a.stats.std_n.to_bits(), b.stats.std_n.to_bits());
    assert_eq!(a.stats.mean_n.to_bits(), b.stats.mean_n.to_bits());
    assert_eq!(
        a.max_support_uplift_mm.to_bits(),
        b.max_support_uplift_mm.to_bits()
    );
    assert_same_trace(&a, &b);
    // The same with the values left to the scenario and the supports from a CSV table.
    let mut csv = String::from("# the default line\nx_m\n");
    for k in 0..=20 {
        csv += &format!("{:?}\n", k as f64 * 8.5);
    }
    write(&d, "supports.csv", &csv);
    let mut t = String::from("supports_csv = \"supports.csv\"\n");
    let mut x = 12.0;
    while x < 170.0 {
        t += &format!("\n[[joints]]\nx_m = {x:?}\n");
        x += 12.0;
    }
    let path = write(&d, "short.toml", &t);
    let c = run(
        &with(SHORT, &[("catenary.line_file", &path)]).unwrap(),
        Recording::Full,
    );
    assert_eq!(a.stats.std_n.to_bits(), c.stats.std_n.to_bits());
    assert_same_trace(&a, &c);
}

/// A line file named in a scenario file is relative to that file's directory.
#[test]
fn a_line_file_is_relative_to_the_scenario_file() {
    let d = dir("relative");
    let keys = with(SHORT, &[]).unwrap();
    write(&d, "line.toml", &spelled_out(&keys));
    let scen = write(
        &d,
        "scenario.toml",
        "[catenary]\nline_file = \"line.toml\"\n[stats]\nskip_start_spans = 4\nskip_end_spans = 2\n[train]\nstart_m = 17\n",
    );
    let s = Scenario::load(&scen).unwrap();
    assert_eq!(s.catenary.spans, 20);
    assert!(s.catenary.line_file.ends_with("line.toml"));
    assert!(s.line_file().is_some());
}

/// Support positions with one span 0.5 m longer: the static sag is the three-moment solution of
/// the unequal spans (against the independent finite-element solve with rigid supports), and it
/// differs from the uniform line's near the changed span only.
#[test]
fn one_longer_span_changes_the_sag_near_it_only() {
    let d = dir("onespan");
    let keys = with(SHORT, &[]).unwrap();
    let mut t = String::from("format = 1\n");
    for k in 0..=20 {
        let x = k as f64 * 8.5 + if k > 10 { 0.5 } else { 0.0 };
        t += &format!("\n[[supports]]\nx_m = {x:?}\n");
    }
    let path = write(&d, "onespan.toml", &t);
    let s = with(SHORT, &[("catenary.line_file", &path)]).unwrap();
    let cat = build::catenary(&s).unwrap();
    let uniform =
        build::catenary(&with(SHORT, &[("catenary.joint_mass_kg", "0")]).unwrap()).unwrap();
    let fe = cat.fe_gravity_sag();
    let max = fe.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
    let worst = fe
        .iter()
        .map(|&(x, w)| (cat.sag().eval(x).0 - w).abs())
        .fold(0.0, f64::max);
    println!("unequal spans: three-moment vs FE sag {worst:.3e} m of max {max:.3e} m");
    assert!(worst < 1e-9 * max, "{worst} of {max}");
    // Far from the longer span (span 10, from 85 m) the sag is the uniform line's: the support
    // moments of a continuous beam decay by a factor of about 2 + √3 per span away from a
    // disturbance.
    let ends = |k: usize| cat.sag().support_moments()[k] / uniform.sag().support_moments()[k];
    println!(
        "support moment ratio (longer span / uniform) at supports 2, 10, 11, 18: {:.6} {:.6} {:.6} {:.6}",
        ends(2),
        ends(10),
        ends(11),
        ends(18)
    );
    assert!((ends(10) - 1.0).abs() > 0.05 && (ends(11) - 1.0).abs() > 0.05);
    assert!((ends(2) - 1.0).abs() < 1e-3 && (ends(18) - 1.0).abs() < 1e-3);
    // The run goes through and the window follows the support positions.
    assert_eq!(s.stats_window_m(), (4.0 * 8.5, 18.0 * 8.5 + 0.5));
    let r = run(&s, Recording::Full);
    let k = run(&keys, Recording::Full);
    println!(
        "σ with the longer span {:.4} N, uniform {:.4} N",
        r.stats.std_n, k.stats.std_n
    );
    assert!(r.stats.std_n.is_finite() && r.stats.std_n != k.stats.std_n);
}

/// A measured profile that is the wear key's sine, sampled every 1 cm and interpolated
/// linearly, gives the wear key's run: its height is within the linear-interpolation bound
/// (A/2)(2π/λ)² Δx²/8 of the sine everywhere, and σ within 0.5 %.
#[test]
fn a_measured_sine_profile_equals_the_wear_key() {
    let d = dir("sine");
    let (a_mm, lambda, dx): (f64, f64, f64) = (1.0, 0.8, 0.01);
    let wear = with(
        SHORT,
        &[
            ("catenary.irregularity.wear_amplitude_mm", "1.0"),
            ("catenary.irregularity.wear_wavelength_m", "0.8"),
        ],
    )
    .unwrap();
    let keys = with(SHORT, &[]).unwrap();
    let mut t = spelled_out(&keys);
    t = t.replacen(
        "format = 1\n",
        "format = 1\nprofile_csv = \"profile.csv\"\n",
        1,
    );
    let mut csv = String::from("x_m,height_mm\n");
    let n = (170.0 / dx).round() as usize;
    for i in 0..=n {
        let x = i as f64 * dx;
        let h = 0.5 * a_mm * (1.0 - (2.0 * std::f64::consts::PI * x / lambda).cos());
        csv += &format!("{x:?},{h:?}\n");
    }
    write(&d, "profile.csv", &csv);
    let path = write(&d, "sine.toml", &t);
    let measured = with(SHORT, &[("catenary.line_file", &path)]).unwrap();
    let (cw, cm) = (
        build::catenary(&wear).unwrap(),
        build::catenary(&measured).unwrap(),
    );
    let k = 2.0 * std::f64::consts::PI / lambda;
    let bound = 0.5 * a_mm * 1e-3 * k * k * dx * dx / 8.0;
    let mut worst = 0.0f64;
    for i in 0..=170_000 {
        let x = i as f64 * 0.001;
        worst = worst.max((cw.profile().height(x) - cm.profile().height(x)).abs());
    }
    println!("profile vs wear: worst height difference {worst:.3e} m, bound {bound:.3e} m");
    assert!(worst <= bound * (1.0 + 1e-6) + 1e-15, "{worst} > {bound}");
    let (rw, rm) = (run(&wear, Recording::Full), run(&measured, Recording::Full));
    let rel = (rm.stats.std_n - rw.stats.std_n).abs() / rw.stats.std_n;
    println!(
        "σ wear key {:.5} N, measured profile {:.5} N, relative difference {rel:.2e}",
        rw.stats.std_n, rm.stats.std_n
    );
    assert!(rel < 5e-3, "{rel}");
}

/// The error of a scenario with the line file `text` (written as `line.toml` in `d`).
fn error_of(d: &std::path::Path, text: &str) -> String {
    let path = write(d, "line.toml", text);
    with(&SHORT[1..], &[("catenary.line_file", &path)])
        .unwrap_err()
        .to_string()
}

fn supports(xs: &[f64]) -> String {
    xs.iter()
        .map(|x| format!("[[supports]]\nx_m = {x:?}\n\n"))
        .collect()
}

#[test]
fn bad_line_files_are_refused_naming_the_file_line_field_value_and_range() {
    let d = dir("errors");
    let file = d.join("line.toml").to_string_lossy().into_owned();
    let check = |msg: &str, parts: &[&str]| {
        for p in parts {
            assert!(msg.contains(p), "{msg:?} lacks {p:?}");
        }
        println!("{msg}");
    };
    // Missing file.
    let missing = d.join("none.toml").to_string_lossy().into_owned();
    let e = with(&SHORT[1..], &[("catenary.line_file", &missing)])
        .unwrap_err()
        .to_string();
    check(&e, &[&missing, "catenary.line_file", "cannot read it"]);
    // TOML syntax.
    let e = error_of(&d, "format = 1\n[[supports]]\nx_m = = 0\n");
    check(&e, &[&file, "line 3"]);
    // Unknown key.
    let e = error_of(&d, "[[supports]]\nx_m = 0\nk_eq = 5\n");
    check(
        &e,
        &[&file, "line 3", "unknown field `k_eq`", "k_eq_n_per_m"],
    );
    // Unsorted supports.
    let e = error_of(&d, &supports(&[0.0, 8.5, 17.0, 12.0, 25.5]));
    check(
        &e,
        &[
            &file,
            "line 10",
            "`supports[3].x_m` = 12",
            "ascending order",
            "0.5 to 1000 m",
        ],
    );
    // Too close.
    let e = error_of(&d, &supports(&[0.0, 8.5, 8.7, 17.0]));
    check(
        &e,
        &[&file, "line 7", "`supports[2].x_m` = 8.7", "span 0.200"],
    );
    // The first support not at 0.
    let e = error_of(&d, &supports(&[1.0, 8.5, 17.0]));
    check(&e, &[&file, "line 1", "`supports[0].x_m` = 1", "at 0 m"]);
    // Negative stiffness.
    let mut t = supports(&[0.0, 8.5]);
    t += "[[supports]]\nx_m = 17.0\nk_eq_n_per_m = -5e5\n\n";
    t += &supports(&[25.5]);
    let e = error_of(&d, &t);
    check(
        &e,
        &[
            &file,
            "line 7",
            "`supports[2].k_eq_n_per_m` = -500000",
            "[0, 10000000000000]",
        ],
    );
    // A profile point outside the line.
    let mut t = supports(&[0.0, 8.5, 17.0]);
    t += "[[profile]]\nx_m = 0.0\nheight_mm = 0.0\n\n[[profile]]\nx_m = 20.0\nheight_mm = 0.1\n";
    let e = error_of(&d, &t);
    check(
        &e,
        &[&file, "line 14", "`profile[1].x_m` = 20", "[0, 17] m"],
    );
    // A profile that does not cover the travel.
    let mut t = supports(&[0.0, 8.5, 17.0, 25.5, 34.0]);
    t += "[[profile]]\nx_m = 0.0\nheight_mm = 0.0\n\n[[profile]]\nx_m = 30.0\nheight_mm = 0.1\n";
    let path = write(&d, "line.toml", &t);
    let e = Scenario::from_toml_with_overrides(
        None,
        &[
            ("catenary.line_file", path.as_str()),
            ("stats.skip_start_spans", "1"),
            ("stats.skip_end_spans", "1"),
            ("train.start_m", "1"),
        ],
    )
    .unwrap_err()
    .to_string();
    check(
        &e,
        &[&file, "covers [0, 30] m", "to the end of the line at 34 m"],
    );
    // A joint outside the line, a step out of range.
    let mut t = supports(&[0.0, 8.5, 17.0]);
    t += "[[joints]]\nx_m = 4.0\nstep_mm = 500\n";
    let e = error_of(&d, &t);
    check(
        &e,
        &[&file, "line 10", "`joints[0].step_mm` = 500", "[-100, 100]"],
    );
    // A bad CSV cell and an unknown CSV column, at their lines of the table.
    write(&d, "s.csv", "x_m,m_eq_kg\n0,7\n8.5,seven\n17,7\n");
    let e = error_of(&d, "supports_csv = \"s.csv\"\n");
    let csv = d.join("s.csv").to_string_lossy().into_owned();
    check(
        &e,
        &[&csv, "line 3", "`m_eq_kg` = \"seven\" is not a number"],
    );
    write(&d, "s.csv", "x_m,mass\n0,7\n");
    let e = error_of(&d, "supports_csv = \"s.csv\"\n");
    check(
        &e,
        &[&csv, "line 1", "unknown column `mass`", "x_m, k_eq_n_per_m"],
    );
    // Unsorted supports from a CSV table: the table's line.
    write(&d, "s.csv", "x_m\n0\n8.5\n# a comment\n7\n");
    let e = error_of(&d, "supports_csv = \"s.csv\"\n");
    check(&e, &[&csv, "line 5", "`supports[2].x_m` = 7"]);
    // Both forms, and a format this program does not read.
    let e = error_of(
        &d,
        &format!("supports_csv = \"s.csv\"\n{}", supports(&[0.0, 8.5])),
    );
    check(
        &e,
        &[&file, "either as [[supports]] entries or as `supports_csv`"],
    );
    let e = error_of(&d, &format!("format = 2\n{}", supports(&[0.0, 8.5])));
    check(&e, &[&file, "line 1", "`format` = 2", "reads format 1"]);
    // A key the file replaces.
    let path = write(
        &d,
        "line.toml",
        &supports(&[0.0, 8.5, 17.0, 25.5, 34.0, 42.5]),
    );
    let e = Scenario::from_toml_with_overrides(
        None,
        &[
            ("catenary.line_file", path.as_str()),
            ("catenary.span_m", "9"),
            ("stats.skip_start_spans", "1"),
            ("stats.skip_end_spans", "1"),
            ("train.start_m", "1"),
        ],
    )
    .unwrap_err();
    assert_eq!(e.key(), Some("catenary.span_m"));
    check(
        &e.to_string(),
        &["catenary.span_m", "is not used with catenary.line_file"],
    );
    let e = Scenario::from_toml_with_overrides(
        None,
        &[
            ("catenary.line_file", path.as_str()),
            ("catenary.spans", "30"),
        ],
    )
    .unwrap_err();
    assert_eq!(e.key(), Some("catenary.spans"));
    check(&e.to_string(), &["has 5 spans", "leave catenary.spans out"]);
}

/// The example of docs/lines.md reads, builds and runs.
#[test]
fn the_documented_example_runs() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/examples/lines");
    let scen = root.join("scenario.toml");
    let s = Scenario::load(&scen).unwrap();
    let f = s.line_file().unwrap();
    assert!(f.supports.len() > 20 && !f.joints.is_empty() && !f.profile.is_empty());
    assert_eq!(f.expansion_joints.len(), 1);
    let layout = s.line_layout().unwrap();
    let sp = layout.spacing();
    let lens: Vec<f64> = (0..sp.spans()).map(|k| sp.len(k)).collect();
    assert!(
        lens.iter().any(|&l| (l - lens[0]).abs() > 0.1),
        "spans differ"
    );
    let r = run(&s, Recording::Full);
    assert!(r.failure.is_none() && r.stats.std_n.is_finite());
    println!(
        "example line: σ = {:.3} N over {} spans",
        r.stats.std_n,
        sp.spans()
    );
}

/// An expansion joint with stiff springs is the continuous line (σ within 1e-4); with the
/// default springs the run goes through and differs; one next to a support is refused.
#[test]
fn expansion_joints_run_and_stiff_ones_are_the_continuous_line() {
    let d = dir("expansion");
    let keys = with(SHORT, &[]).unwrap();
    let base = spelled_out(&keys);
    let stiff = format!(
        "{base}\n[[expansion_joints]]\nx_m = 90.0\nvertical_stiffness_n_per_m = 1e12\nrotational_stiffness_n_m_per_rad = 1e12\nmass_kg = 0.0\n"
    );
    let p = write(&d, "stiff.toml", &stiff);
    let a = run(
        &with(SHORT, &[("catenary.line_file", &p)]).unwrap(),
        Recording::Full,
    );
    let k = run(&keys, Recording::Full);
    let rel = (a.stats.std_n - k.stats.std_n).abs() / k.stats.std_n;
    println!(
        "stiff expansion joint: σ {:.5} N, continuous {:.5} N, relative {rel:.2e}",
        a.stats.std_n, k.stats.std_n
    );
    assert!(rel < 1e-4, "{rel}");
    let p = write(
        &d,
        "default.toml",
        &format!("{base}\n[[expansion_joints]]\nx_m = 90.0\n"),
    );
    let s = with(SHORT, &[("catenary.line_file", &p)]).unwrap();
    let e = &s.line_layout().unwrap().expansion_joints[0];
    assert_eq!(e.vertical_n_per_m, 1.0e9);
    assert_eq!(e.rotational_n_m_per_rad, 2.7e5);
    assert_eq!(e.mass_kg, 2.84);
    let b = run(&s, Recording::Full);
    println!(
        "default expansion joint at 90 m: σ {:.5} N (continuous {:.5} N)",
        b.stats.std_n, k.stats.std_n
    );
    assert!(b.failure.is_none() && b.stats.std_n != k.stats.std_n);
    let p = write(
        &d,
        "bad.toml",
        &format!("{base}\n[[expansion_joints]]\nx_m = 85.3\n"),
    );
    let e = with(SHORT, &[("catenary.line_file", &p)])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`expansion_joints[0].x_m` = 85.3") && e.contains("from the supports"),
        "{e}"
    );
}

/// Seeded steps and kinks at the busbar joints (`catenary.irregularity.joint_step_sigma_mm`,
/// `joint_kink_sigma_mrad`) are the line file's joint shapes: a run with them equals
/// (to 1e-9 N: the file's millimetres round the metres) the run of a line file that spells out
/// the uniform line with the drawn values; turning the
/// kinks on leaves the steps' draws as they were; the draws have the set standard deviation.
#[test]
fn seeded_joint_steps_and_kinks_are_the_line_files_joint_shapes() {
    let d = dir("joint-irregularity");
    let sets = [
        ("catenary.irregularity.joint_step_sigma_mm", "0.5"),
        ("catenary.irregularity.joint_kink_sigma_mrad", "0.3"),
        ("catenary.irregularity.seed", "7"),
    ];
    let keys = with(SHORT, &sets).unwrap();
    let line = build::catenary_params(&keys).line.expect("a layout");
    assert!(line
        .joints
        .iter()
        .all(|j| j.step_m != 0.0 && j.kink_rad != 0.0));
    // The same line in a file: the uniform line's supports, its joints with the drawn values.
    let plain_line = spelled_out(&with(SHORT, &[]).unwrap());
    let mut t = plain_line[..plain_line.find("\n[[joints]]").unwrap()].to_string();
    for j in &line.joints {
        t += &format!(
            "\n[[joints]]\nx_m = {:?}\nmass_kg = {:?}\nstep_mm = {:?}\nkink_mrad = {:?}\n",
            j.x_m,
            j.mass_kg,
            j.step_m * 1e3,
            j.kink_rad * 1e3
        );
    }
    let path = write(&d, "drawn.toml", &t);
    let file = with(SHORT, &[("catenary.line_file", &path)]).unwrap();
    let (a, b) = (run(&keys, Recording::Full), run(&file, Recording::Full));
    let plain = run(&with(SHORT, &[]).unwrap(), Recording::Full);
    assert!(
        (a.stats.std_n - plain.stats.std_n).abs() > 0.1,
        "the joints change the force: {} against {}",
        a.stats.std_n,
        plain.stats.std_n
    );
    // The file's millimetres round the drawn metres by an ulp or so: equal to 1e-9 N.
    let worst = a
        .trace
        .pantograph
        .contact_force_n
        .iter()
        .zip(&b.trace.pantograph.contact_force_n)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert_eq!(
        a.trace.pantograph.contact_force_n.len(),
        b.trace.pantograph.contact_force_n.len()
    );
    assert!(worst < 1e-9, "the file's run differs by {worst} N");
    // Steps alone: the same step draws.
    let steps = with(SHORT, &sets[..1]).unwrap();
    let ls = build::catenary_params(&with(&[], &[sets[0], sets[2]]).unwrap())
        .line
        .unwrap();
    let lk = build::catenary_params(&with(&[], &sets).unwrap())
        .line
        .unwrap();
    assert!(ls
        .joints
        .iter()
        .zip(&lk.joints)
        .all(|(a, b)| a.step_m == b.step_m && a.kink_rad == 0.0));
    assert!(build::catenary_params(&steps).line.is_some());
    // Their spread over a long line's joints (2 000 spans of 8.5 m, a joint every 12 m).
    let long = with(
        &[
            ("catenary.spans", "2000"),
            ("catenary.irregularity.joint_step_sigma_mm", "1"),
        ],
        &[],
    )
    .unwrap();
    let long_line = build::catenary_params(&long).line.unwrap();
    let j = &long_line.joints;
    let n = j.len() as f64;
    let mean = j.iter().map(|j| j.step_m).sum::<f64>() / n;
    let sd = (j.iter().map(|j| (j.step_m - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(
        n > 1000.0 && mean.abs() < 1e-4 && (sd - 1e-3).abs() < 0.05e-3,
        "{n} {mean} {sd}"
    );
}
