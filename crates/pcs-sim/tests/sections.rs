//! Anchor sections and the moving window (`catenary.section_spans`, a line file's
//! `section_ends_m`, docs/catenary.md "Sections"): one section is today's beam to the bit, the
//! window's error on the statistics of a long line, a file's cut equals the keys' cut, bad input.

mod common;

use common::{assert_same_trace, run};
use pcs_sim::build;
use pcs_sim::run::{self, Models, Recording, RunOutput};
use pcs_sim::scenario::{Scenario, ScenarioError};
use std::path::PathBuf;

fn with(sets: &[(&str, &str)]) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml_with_overrides(None, sets)
}

/// The relative changes of σ, of the largest and of the smallest force from `a` to `b`.
fn rel_stats(a: &RunOutput, b: &RunOutput) -> (f64, f64, f64) {
    let rel = |x: f64, y: f64| (y - x) / x;
    (
        rel(a.stats.std_n, b.stats.std_n),
        rel(a.stats.max_n, b.stats.max_n),
        rel(a.stats.min_n, b.stats.min_n),
    )
}

/// The default scenario's line made four times longer (288 spans, 2.4 km), judged from span 40
/// to 8 spans before the end.
const LONG: &[(&str, &str)] = &[
    ("catenary.spans", "288"),
    ("stats.skip_start_spans", "40"),
    ("stats.skip_end_spans", "8"),
];

/// A section at least as long as the line is the line as one beam: the same bits.
#[test]
fn one_section_is_the_one_beam_to_the_bit() {
    let short = [
        ("catenary.spans", "30"),
        ("stats.skip_start_spans", "26"),
        ("stats.skip_end_spans", "2"),
    ];
    let a = run(&with(&short).unwrap(), Recording::Full);
    for n in ["30", "1000"] {
        let mut sets = short.to_vec();
        sets.push(("catenary.section_spans", n));
        let s = with(&sets).unwrap();
        assert!(!build::catenary(&s).unwrap().is_sectioned());
        let b = run(&s, Recording::Full);
        assert_same_trace(&a, &b);
        assert_eq!(a.stats.std_n.to_bits(), b.stats.std_n.to_bits());
    }
}

/// The moving window against the whole line as one beam: σ, the largest and the smallest
/// filtered force over the window, sections of 20, 30 and 40 spans with the default window
/// (the fewest sections that keep 500 m of line on each side of the pantograph), within 0.1 %.
#[test]
fn the_window_keeps_the_statistics_of_a_long_line_within_a_tenth_of_a_percent() {
    let whole = run(&with(LONG).unwrap(), Recording::Minimal);
    println!(
        "one beam: {} modes, σ {:.5} N, max {:.4} N, min {:.4} N",
        whole.modes, whole.stats.std_n, whole.stats.max_n, whole.stats.min_n
    );
    for n in ["20", "30", "40"] {
        let mut sets = LONG.to_vec();
        sets.push(("catenary.section_spans", n));
        let s = with(&sets).unwrap();
        let cat = build::catenary(&s).unwrap();
        let r = run(&s, Recording::Minimal);
        let (ds, dx, dn) = rel_stats(&whole, &r);
        println!(
            "sections of {n} spans, window {:?}, {} models of {} modes: σ {:+.4} %, max {:+.4} %, min {:+.4} %, mean {:+.5} %",
            s.section_window(),
            cat.window_models().len(),
            r.modes,
            100.0 * ds,
            100.0 * dx,
            100.0 * dn,
            100.0 * (r.stats.mean_n - whole.stats.mean_n) / whole.stats.mean_n
        );
        assert!(cat.is_sectioned());
        for d in [ds, dx, dn] {
            assert!(d.abs() < 1e-3, "sections of {n}: {d:e}");
        }
    }
}

/// A line file that spells out the uniform line with `section_ends_m` every 20 spans is the
/// keys' line cut every 20 spans, to the bit.
#[test]
fn a_files_section_ends_are_the_keys_cut() {
    let base = [
        ("catenary.spans", "100"),
        ("stats.skip_start_spans", "30"),
        ("stats.skip_end_spans", "8"),
        ("catenary.sections_behind", "1"),
        ("catenary.sections_ahead", "1"),
    ];
    let mut sets = base.to_vec();
    sets.push(("catenary.section_spans", "20"));
    let keys = with(&sets).unwrap();
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("sections-file");
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let mut t = String::from("format = 1\nsection_ends_m = [170.0, 340.0, 510.0, 680.0]\n");
    for k in 0..=100 {
        t += &format!("\n[[supports]]\nx_m = {:?}\n", k as f64 * 8.5);
    }
    let mut x = 12.0;
    while x < 850.0 {
        t += &format!("\n[[joints]]\nx_m = {x:?}\n");
        x += 12.0;
    }
    let p = d.join("line.toml");
    std::fs::write(&p, &t).unwrap();
    let path = p.to_string_lossy().into_owned();
    let mut fsets = base.to_vec();
    fsets.push(("catenary.line_file", &path));
    let file = with(&fsets).unwrap();
    assert_eq!(file.section_ends(), keys.section_ends());
    let (a, b) = (run(&keys, Recording::Full), run(&file, Recording::Full));
    assert_same_trace(&a, &b);
    assert_eq!(a.stats.std_n.to_bits(), b.stats.std_n.to_bits());
    // Ends that are not supports, or not ascending, are refused at their line.
    for (ends, what) in [
        ("[170.0, 345.0]", "345"),
        ("[340.0, 170.0]", "170"),
        ("[0.0]", "= 0 "),
    ] {
        let bad = t.replacen(
            "section_ends_m = [170.0, 340.0, 510.0, 680.0]",
            &format!("section_ends_m = {ends}"),
            1,
        );
        std::fs::write(&p, &bad).unwrap();
        let e = with(&fsets).unwrap_err().to_string();
        println!("{e}");
        assert!(
            e.contains(&path)
                && e.contains("line 2")
                && e.contains("section_ends_m[")
                && e.contains(what)
                && e.contains("must be the position of an interior support"),
            "{e}"
        );
    }
}

/// Bad cuts and windows name the key, the value and the valid range.
#[test]
fn bad_sections_are_refused_naming_key_value_and_range() {
    let msg = |sets: &[(&str, &str)]| with(sets).unwrap_err().to_string();
    let e = msg(&[("catenary.section_spans", "0")]);
    assert!(
        e.contains("catenary.section_spans") && e.contains('0') && e.contains("1..="),
        "{e}"
    );
    println!("{e}");
    // 72 spans in sections of 30: three sections, the default window needs five.
    let e = msg(&[("catenary.section_spans", "30")]);
    assert!(
        e.contains("catenary.section_spans")
            && e.contains("= 30")
            && e.contains("3 sections, fewer than the moving window's 5")
            && e.contains("the line is too short for this window"),
        "{e}"
    );
    println!("{e}");
    let e = msg(&[
        ("catenary.section_spans", "40"),
        ("catenary.sections_behind", "1"),
        ("catenary.sections_ahead", "1"),
    ]);
    assert!(
        e.contains("2 sections, fewer than the moving window's 3")
            && e.contains("must be in 1..=35"),
        "{e}"
    );
    println!("{e}");
    let e = msg(&[
        ("catenary.section_spans", "24"),
        ("catenary.sections_behind", "1"),
        ("catenary.sections_ahead", "2"),
        ("catenary.spans", "72"),
    ]);
    assert!(
        e.contains("3 sections, fewer than the moving window's 4"),
        "{e}"
    );
    let e = msg(&[("catenary.sections_ahead", "0")]);
    assert!(
        e.contains("catenary.sections_ahead") && e.contains("1..=8"),
        "{e}"
    );
    let e = msg(&[("catenary.section_spans", "10"), ("solver.modes", "300")]);
    assert!(
        e.contains("solver.modes") && e.contains("leave solver.modes out"),
        "{e}"
    );
    println!("{e}");
}

/// A line file with an expansion joint in the first span of every section (sections of 30
/// spans, `section_ends_m` at the supports before the joints, 400 spans): the joints' double
/// nodes are carried over at every shift. With the default window for such a line (1000 m on
/// each side: 5 of the mean section, 243 m) σ, max and min stay within 0.1 % of the same file as one beam; with
/// 2 sections (510 m) the smallest force moves by more (printed).
#[test]
fn a_line_files_sections_with_expansion_joints_keep_the_statistics() {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("sections-expansion");
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let n = 400;
    let ends: Vec<String> = (1..=13)
        .map(|k| format!("{:?}", 30.0 * k as f64 * 8.5))
        .collect();
    let body = {
        let mut t = String::new();
        for k in 0..=n {
            t += &format!("\n[[supports]]\nx_m = {:?}\n", k as f64 * 8.5);
        }
        let mut x = 12.0;
        while x < n as f64 * 8.5 {
            t += &format!("\n[[joints]]\nx_m = {x:?}\n");
            x += 12.0;
        }
        for k in 1..=13 {
            t += &format!(
                "\n[[expansion_joints]]\nx_m = {:?}\n",
                30.0 * k as f64 * 8.5 + 4.25
            );
        }
        t
    };
    let whole_path = d.join("whole.toml");
    std::fs::write(&whole_path, format!("format = 1\n{body}")).unwrap();
    let cut_path = d.join("cut.toml");
    std::fs::write(
        &cut_path,
        format!("format = 1\nsection_ends_m = [{}]\n{body}", ends.join(", ")),
    )
    .unwrap();
    let scen = |p: &std::path::Path, more: &[(&str, &str)]| {
        let path = p.to_string_lossy().into_owned();
        let mut sets: Vec<(&str, &str)> = vec![
            ("stats.skip_start_spans", "40"),
            ("stats.skip_end_spans", "8"),
        ];
        sets.extend_from_slice(more);
        sets.push(("catenary.line_file", &path));
        with(&sets).unwrap()
    };
    let a = run(&scen(&whole_path, &[]), Recording::Minimal);
    for (more, check) in [
        (&[][..], true),
        (
            &[
                ("catenary.sections_behind", "2"),
                ("catenary.sections_ahead", "2"),
            ][..],
            false,
        ),
    ] {
        let sc = scen(&cut_path, more);
        let cat = build::catenary(&sc).unwrap();
        assert!(cat.is_sectioned());
        let b = run(&sc, Recording::Minimal);
        let (ds, dx, dn) = rel_stats(&a, &b);
        println!(
            "expansion joints, window {:?}, {} windows: σ {:+.4} %, max {:+.4} %, min {:+.4} % (one beam σ {:.5} N)",
            sc.section_window(),
            cat.window_count(),
            100.0 * ds,
            100.0 * dx,
            100.0 * dn,
            a.stats.std_n
        );
        if check {
            assert_eq!(sc.section_window(), (5, 5));
            for r in [ds, dx, dn] {
                assert!(r.abs() < 1e-3, "{r:e}");
            }
        }
    }
}

/// Why a section can be dropped at all, and why 500 m: the waves the pantograph leaves on the
/// rail (one beam of 288 spans, the pantograph between 1 000 and 1 600 m) by distance behind and
/// ahead of it, the RMS dynamic displacement of the supports there relative to the support 50 m
/// away. Printed for docs/catenary.md; the check is only that the waves do decay with distance.
#[test]
fn the_waves_decay_with_distance_from_the_pantograph() {
    let s = with(LONG).unwrap();
    let cat = build::catenary(&s).unwrap();
    let plant = build::plant(&s, cat.clone()).unwrap();
    let mut st = plant.initial_state().unwrap();
    let span = s.catenary_values().properties.span_m;
    let dists = [50.0, 100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 800.0];
    let (mut behind, mut ahead, mut n) = (vec![0.0; dists.len()], vec![0.0; dists.len()], 0);
    let nodes = &cat.mesh().support_nodes;
    while st.position_m < 1600.0 {
        plant.step(&mut st, 0.0).unwrap();
        if st.position_m >= 1000.0 && st.step.is_multiple_of(20) {
            for (i, d) in dists.iter().enumerate() {
                let kb = ((st.position_m - d) / span).round() as usize;
                let ka = ((st.position_m + d) / span).round() as usize;
                behind[i] += cat.node_displacement(&st.catenary, nodes[kb]).powi(2);
                ahead[i] += cat.node_displacement(&st.catenary, nodes[ka]).powi(2);
            }
            n += 1;
        }
    }
    let rms = |v: &[f64]| {
        v.iter()
            .map(|x| (x / n as f64).sqrt())
            .collect::<Vec<f64>>()
    };
    let (b, a) = (rms(&behind), rms(&ahead));
    for (i, d) in dists.iter().enumerate() {
        println!(
            "{d:>5} m: behind {:.3e} m ({:.3}), ahead {:.3e} m ({:.3})",
            b[i],
            b[i] / b[0],
            a[i],
            a[i] / a[0]
        );
    }
    assert!(b[7] < 0.5 * b[0] && a[7] < 0.5 * a[0], "{b:?} {a:?}");
}

/// A line file of `spans` spans of 8.5 m with busbar joints every 12 m (none inside an overlap
/// span), an overlap span starting every `every` spans when `overlaps`, and `section_ends_m`
/// at those supports when `cut` (its path, in the directory `name`).
fn overlap_line(name: &str, spans: usize, every: usize, overlaps: bool, cut: bool) -> String {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::create_dir_all(&d).unwrap();
    let starts: Vec<usize> = (1..)
        .map(|i| i * every)
        .take_while(|&k| k + 2 < spans)
        .collect();
    let mut t = String::from("format = 1\n");
    if cut {
        let ends: Vec<String> = starts
            .iter()
            .map(|&k| format!("{:?}", k as f64 * 8.5))
            .collect();
        t += &format!("section_ends_m = [{}]\n", ends.join(", "));
    }
    for k in 0..=spans {
        t += &format!("\n[[supports]]\nx_m = {:?}\n", k as f64 * 8.5);
    }
    let in_overlap = |x: f64| {
        overlaps
            && starts
                .iter()
                .any(|&k| x >= k as f64 * 8.5 && x <= (k + 1) as f64 * 8.5)
    };
    let mut x = 12.0;
    while x < spans as f64 * 8.5 {
        if !in_overlap(x) {
            t += &format!("\n[[joints]]\nx_m = {x:?}\n");
        }
        x += 12.0;
    }
    if overlaps {
        for &k in &starts {
            t += &format!("\n[[overlaps]]\nstart_m = {:?}\n", k as f64 * 8.5);
        }
    }
    let p = d.join(format!(
        "line-{}-{}.toml",
        u8::from(overlaps),
        u8::from(cut)
    ));
    std::fs::write(&p, &t).unwrap();
    p.to_string_lossy().into_owned()
}

/// The largest difference between two force traces of one run's steps, N.
fn worst_difference(a: &RunOutput, b: &RunOutput) -> f64 {
    let (fa, fb) = (
        &a.trace.pantograph.contact_force_n,
        &b.trace.pantograph.contact_force_n,
    );
    assert_eq!(fa.len(), fb.len());
    fa.iter()
        .zip(fb)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// A line of 288 spans (2.4 km) with an overlap span every 36 spans (306 m: eight rails,
/// busbar joints every 12 m outside the spans), cut at every overlap (`section_ends_m`, the
/// default window: two sections behind and two ahead), against the same file solved as one
/// model: σ, max and min within 1e-9 (measured 6.0e-13), every step's force within 1e-6 N
/// (measured 4.1e-9 N; 7.3e-5 N when each model was solved as one eigen-problem holding all
/// its rails) and the largest support uplift within 1e-6. A window holds whole rails, which
/// are structurally independent, so it truncates nothing, and its modes are its rails' own
/// solves, the one model's: what is left is rounding. The same line
/// with one rail throughout cut at the same supports keeps its statistics within the window's
/// 0.1 % (measured σ +0.015 %) with force differences of 2.4 N: there the window truncates one
/// continuous beam.
#[test]
fn a_sectioned_line_with_overlaps_is_its_one_model_line() {
    for overlaps in [true, false] {
        let scen = |cut: bool| {
            let path = overlap_line("sections-overlaps", 288, 36, overlaps, cut);
            with(&[
                ("catenary.line_file", &path),
                ("catenary.spans", "288"),
                ("stats.skip_start_spans", "40"),
                ("stats.skip_end_spans", "8"),
            ])
            .unwrap()
        };
        let (s1, s2) = (scen(false), scen(true));
        let a = run(&s1, Recording::Full);
        let cat = build::catenary(&s2).unwrap();
        let b = run(&s2, Recording::Full);
        let (ds, dx, dn) = rel_stats(&a, &b);
        let d = worst_difference(&a, &b);
        println!(
            "{}: window {:?}, {} windows, {} models; one model σ {:.5} N; sectioned σ {ds:+.2e}, max {dx:+.2e}, min {dn:+.2e} relative; worst force difference {d:.3e} N",
            if overlaps { "overlaps every 306 m" } else { "one rail" },
            s2.section_window(),
            cat.window_count(),
            cat.window_models().len(),
            a.stats.std_n,
        );
        assert_eq!(cat.window_count(), 4);
        let bound = if overlaps { 1e-9 } else { 1e-3 };
        for r in [ds, dx, dn] {
            assert!(r.abs() < bound, "{r:e}");
        }
        if overlaps {
            assert!(d < 1e-6, "{d} N");
            // The support uplift, read on the rail running at each support of the line.
            let (ua, ub) = (a.max_support_uplift_mm, b.max_support_uplift_mm);
            println!("largest support uplift {ua:.6} mm one model, {ub:.6} mm sectioned");
            assert!(ua > 0.0 && (ua - ub).abs() < 1e-6 * ua, "{ua} {ub}");
        }
    }
}

/// A seeded fuzz of line files with overlap spans and section ends (12 to 30 spans of 8.5 m,
/// up to three overlaps, ends at an overlap's supports, at both, at other supports, between
/// supports, out of order; random windows): every file either builds and runs to the end of
/// the line or is refused with a message naming the key (or the file's entry), never a panic.
#[test]
fn fuzzed_line_files_with_overlaps_and_sections_run_or_are_refused() {
    use pcs_model::rng::SplitMix64;
    use std::panic::{catch_unwind, AssertUnwindSafe};
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("sections-overlaps-fuzz");
    std::fs::create_dir_all(&d).unwrap();
    let file = d.join("line.toml");
    let path = file.to_string_lossy().into_owned();
    let mut rng = SplitMix64::new(0x5ec7_0e1a);
    let mut pick = |n: u64| (rng.next_u64() % n) as usize;
    let (mut ran, mut refused, mut sectioned_overlaps) = (0, 0, 0);
    for _ in 0..40 {
        let spans = 12 + pick(19);
        let mut starts: Vec<usize> = Vec::new();
        for _ in 0..pick(4) {
            let k = 1 + pick(spans as u64 - 2);
            if starts.iter().all(|&s| s.abs_diff(k) > 1 + pick(2)) {
                starts.push(k);
            }
        }
        starts.sort();
        let mut ends: Vec<f64> = Vec::new();
        for &k in &starts {
            match pick(4) {
                0 => ends.push(k as f64 * 8.5),
                1 => ends.push((k + 1) as f64 * 8.5),
                2 => ends.extend([k as f64 * 8.5, (k + 1) as f64 * 8.5]),
                _ => {}
            }
        }
        for _ in 0..pick(3) {
            let k = 1 + pick(spans as u64 - 1);
            ends.push(k as f64 * 8.5 + if pick(6) == 0 { 3.0 } else { 0.0 });
        }
        if pick(5) != 0 {
            ends.sort_by(f64::total_cmp);
        }
        let mut t = String::from("format = 1\n");
        if !ends.is_empty() {
            let e: Vec<String> = ends.iter().map(|x| format!("{x:?}")).collect();
            t += &format!("section_ends_m = [{}]\n", e.join(", "));
        }
        for k in 0..=spans {
            t += &format!("[[supports]]\nx_m = {:?}\n", k as f64 * 8.5);
        }
        for &k in &starts {
            t += &format!("[[overlaps]]\nstart_m = {:?}\n", k as f64 * 8.5);
        }
        std::fs::write(&file, &t).unwrap();
        let spans_s = spans.to_string();
        // Mostly windows a short line can hold (0 or 1 behind, 1 ahead), some that it cannot.
        let (behind, ahead) = match pick(4) {
            0 => (pick(4).to_string(), pick(3).to_string()),
            _ => (pick(2).to_string(), "1".to_string()),
        };
        let start = format!("{:?}", 1.0 + pick(40) as f64 / 2.0);
        let mut sets = vec![
            ("catenary.line_file", path.as_str()),
            ("catenary.spans", spans_s.as_str()),
            ("stats.skip_start_spans", "2"),
            ("stats.skip_end_spans", "2"),
            ("train.speed_kmh", "250"),
            ("train.start_m", start.as_str()),
        ];
        if pick(6) != 0 {
            sets.push(("catenary.sections_behind", behind.as_str()));
            sets.push(("catenary.sections_ahead", ahead.as_str()));
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            let s = with(&sets).map_err(|e| e.to_string())?;
            let cat = build::catenary(&s).map_err(|e| e.to_string())?;
            let both = cat.is_sectioned() && cat.rails().is_some();
            run::attempt(&s, cat, Recording::Minimal, &Models::default())
                .map_err(|e| e.to_string())?;
            Ok::<bool, String>(both)
        }));
        match outcome {
            Ok(Ok(both)) => {
                ran += 1;
                sectioned_overlaps += usize::from(both);
            }
            Ok(Err(m)) => {
                refused += 1;
                println!("{m}");
                assert!(
                    [
                        "section_ends_m",
                        "overlaps[",
                        "catenary.",
                        "train.",
                        "stats.",
                        "solver."
                    ]
                    .iter()
                    .any(|k| m.contains(k)),
                    "{t}\n{sets:?}\n→ {m}"
                );
            }
            Err(_) => panic!("panicked on\n{t}\n{sets:?}"),
        }
    }
    println!(
        "fuzzed line files: {ran} ran ({sectioned_overlaps} sectioned with overlaps), {refused} refused"
    );
    assert!(
        ran > 5 && sectioned_overlaps > 3 && refused > 5,
        "{ran} {sectioned_overlaps} {refused}"
    );
}
