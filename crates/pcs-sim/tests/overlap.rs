//! Overlap spans in a line file (`[[overlaps]]`, docs/lines.md): the documented example runs and
//! its trace splits the force between the rails; bad entries are refused naming the file, the
//! line, the field, the value and the valid range. `cargo test --release -p pcs-sim --test
//! overlap -- --nocapture` prints the figures and the messages.

use pcs_sim::build;
use pcs_sim::run::{self, Models, Recording};
use pcs_sim::scenario::Scenario;
use std::path::PathBuf;

fn dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("overlap-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The example of docs/lines.md reads, builds and runs `ok`; over its overlap span the trace's
/// two rail forces sum to the contact force, both rails carry force over part of it, and off
/// the span both columns are 0.
#[test]
fn the_overlap_example_runs_and_splits_the_force() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/examples/lines");
    let s = Scenario::load(root.join("overlap-scenario.toml")).unwrap();
    let layout = s.line_layout().unwrap();
    assert_eq!(layout.overlaps.len(), 1);
    let (x0, x1) = (170.0, 178.5);
    let cat = build::catenary(&s).unwrap();
    let r = run::attempt(&s, cat, Recording::Full, &Models::default()).unwrap();
    assert!(r.failure.is_none());
    assert_eq!(r.assessment.verdict.to_string(), "ok", "{:?}", r.assessment);
    let t = &r.trace;
    assert_eq!(t.pantograph.rail_forces_n.len(), t.time_s.len());
    let (mut both, mut over) = (0, 0);
    for ((&x, &f), fr) in t
        .pantograph
        .position_m
        .iter()
        .zip(&t.pantograph.contact_force_n)
        .zip(&t.pantograph.rail_forces_n)
    {
        if x >= x0 && x < x1 {
            over += 1;
            assert!(
                (fr[0] + fr[1] - f).abs() <= 1e-9 * f.abs().max(1.0),
                "{x}: {fr:?} {f}"
            );
            if fr[0] > 0.0 && fr[1] > 0.0 {
                both += 1;
            }
        } else {
            assert_eq!(fr, &[0.0, 0.0], "{x}");
        }
    }
    let span = r
        .spans
        .iter()
        .find(|sp| sp.start_m == x0)
        .expect("the overlap span's row");
    println!(
        "overlap example at 100 km/h: σ = {:.3} N, min {:.2} N; over the overlap span mean {:.2} N, σ {:.3} N, min {:.2} N, max {:.2} N; {over} rows over the span, {both} with both rails in contact",
        r.stats.std_n, r.stats.min_n, span.mean_n, span.std_n, span.min_n, span.max_n
    );
    assert!(over > 100 && both > 10, "{over} {both}");
}

/// The two-pantograph example of docs/lines.md (`overlap-train.toml`: 31 m apart at 100 km/h on
/// the example line) reads, builds and runs: each pantograph has its own statistics and
/// verdict, and its own two rail columns in the trace: over the overlap span (by its own
/// position) they sum to its contact force, both rails carry force over part of it, and off
/// the span both are 0. The trailing pantograph meets rails the leading one has set moving:
/// its σ differs from the leading one's by more than 5 %.
#[test]
fn the_overlap_train_example_runs_with_rail_forces_per_pantograph() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/examples/lines");
    let s = Scenario::load(root.join("overlap-train.toml")).unwrap();
    let (x0, x1) = (170.0, 178.5);
    let cat = build::catenary(&s).unwrap();
    let r = run::attempt(&s, cat, Recording::Full, &Models::default()).unwrap();
    assert!(r.failure.is_none(), "{:?}", r.failure);
    assert_eq!(r.pantographs.len(), 2);
    let traces = [&r.trace.pantograph, &r.pantographs[1].trace];
    let mut sigma = [0.0; 2];
    for (k, t) in traces.into_iter().enumerate() {
        assert_eq!(
            t.rail_forces_n.len(),
            r.trace.time_s.len(),
            "pantograph {}",
            k + 1
        );
        let (mut both, mut over) = (0, 0);
        for ((&x, &f), fr) in t
            .position_m
            .iter()
            .zip(&t.contact_force_n)
            .zip(&t.rail_forces_n)
        {
            if x >= x0 && x < x1 {
                over += 1;
                assert!(
                    (fr[0] + fr[1] - f).abs() <= 1e-9 * f.abs().max(1.0),
                    "pantograph {} at {x}: {fr:?} {f}",
                    k + 1
                );
                if fr[0] > 0.0 && fr[1] > 0.0 {
                    both += 1;
                }
            } else {
                assert_eq!(fr, &[0.0, 0.0], "pantograph {} at {x}", k + 1);
            }
        }
        let p = &r.pantographs[k];
        let span = p
            .spans
            .iter()
            .find(|sp| sp.start_m == x0)
            .expect("the overlap span's row");
        println!(
            "overlap train, pantograph {} ({} m behind): verdict {}, σ = {:.3} N, min {:.2} N, max {:.2} N; over the overlap span σ {:.3} N, min {:.2} N, max {:.2} N; {over} rows over the span, {both} with both rails in contact",
            k + 1,
            p.offset_m,
            p.assessment.verdict,
            p.stats.std_n,
            p.stats.min_n,
            p.stats.max_n,
            span.std_n,
            span.min_n,
            span.max_n
        );
        assert!(over > 100 && both > 10, "{over} {both}");
        sigma[k] = p.stats.std_n;
    }
    println!(
        "run verdict: {} ({})",
        r.assessment.verdict, r.assessment.detail
    );
    assert!((sigma[1] - sigma[0]).abs() > 0.05 * sigma[0], "σ {sigma:?}");
}

#[test]
fn bad_overlap_entries_are_refused_naming_file_line_field_value_and_range() {
    let d = dir("errors");
    let file = d.join("line.toml").to_string_lossy().into_owned();
    // 12 spans of 8.5 m, a busbar joint at 40 m (in the span 34 to 42.5 m).
    let mut base = String::from("format = 1\n");
    for k in 0..=12 {
        base += &format!("[[supports]]\nx_m = {:?}\n", k as f64 * 8.5);
    }
    base += "[[joints]]\nx_m = 40.0\n";
    let error_of = |extra: &str, sets: &[(&str, &str)]| -> String {
        std::fs::write(&file, format!("{base}{extra}")).unwrap();
        let mut all = vec![
            ("catenary.line_file", file.as_str()),
            ("catenary.spans", "12"),
            ("stats.skip_start_spans", "2"),
            ("stats.skip_end_spans", "2"),
            ("train.start_m", "10"),
        ];
        all.extend_from_slice(sets);
        Scenario::from_toml_with_overrides(None, &all)
            .unwrap_err()
            .to_string()
    };
    let check = |msg: String, parts: &[&str]| {
        for p in parts {
            assert!(msg.contains(p), "{msg:?} lacks {p:?}");
        }
        println!("{msg}");
    };
    // The entry starts on line 29 of the file (28 lines of the format, the supports and the joint before it).
    let at = "line 30";
    check(
        error_of("[[overlaps]]\nstart_m = 60.0\n", &[]),
        &[
            &file,
            at,
            "`overlaps[0].start_m` = 60",
            "the position of the support where the overlap span starts",
            "between the supports at 59.5 m and 68 m",
        ],
    );
    check(
        error_of("[[overlaps]]\nstart_m = 200.0\n", &[]),
        &[
            &file,
            at,
            "`overlaps[0].start_m` = 200",
            "run from 0 to 102 m",
        ],
    );
    check(
        error_of("[[overlaps]]\nstart_m = 93.5\n", &[]),
        &[
            &file,
            at,
            "`overlaps[0].start_m` = 93.5",
            "interior support with a span after the overlap span",
            "supports 1 to 10",
            "at 8.5 to 85 m",
        ],
    );
    check(
        error_of("[[overlaps]]\nstart_m = 0.0\n", &[]),
        &[&file, at, "`overlaps[0].start_m` = 0", "interior support"],
    );
    check(
        error_of(
            "[[overlaps]]\nstart_m = 51.0\n[[overlaps]]\nstart_m = 59.5\n",
            &[],
        ),
        &[
            &file,
            "line 32",
            "`overlaps[1].start_m` = 59.5",
            "at least one span between them",
            "68 m at the earliest",
        ],
    );
    check(
        error_of("[[overlaps]]\nstart_m = 34.0\n", &[]),
        &[
            &file,
            at,
            "`overlaps[0].start_m` = 34",
            "no busbar joint",
            "the joint at 40 m",
        ],
    );
    check(
        error_of("[[overlaps]]\nstart_m = 51.0\nending_rise_mm = 0.0\n", &[]),
        &[
            &file,
            at,
            "`overlaps[0].ending_rise_mm` = 0",
            "must be in (0, 1000] mm",
        ],
    );
    check(
        error_of(
            "[[overlaps]]\nstart_m = 51.0\nstarting_ramp_length_m = 9.0\n",
            &[],
        ),
        &[
            &file,
            at,
            "`overlaps[0].starting_ramp_length_m` = 9",
            "must be in (0, 8.5] m",
        ],
    );
    check(
        error_of("[[overlaps]]\nstart_m = 51.0\nrise_mm = 5.0\n", &[]),
        &[&file, "unknown field `rise_mm`", "ending_rise_mm"],
    );
    check(
        error_of(
            "[[overlaps]]\nstart_m = 51.0\n",
            &[("train.start_m", "55.0")],
        ),
        &[
            "train.start_m",
            "55",
            "not over the overlap span from 51 to 59.5 m",
        ],
    );
    check(
        error_of(
            "[[overlaps]]\nstart_m = 51.0\n",
            &[
                ("train.start_m", "60.0"),
                ("train.pantographs", "[{offset_m = 0}, {offset_m = 5}]"),
            ],
        ),
        &[
            "train.pantographs[1].offset_m",
            "= 5",
            "every pantograph must start on one rail",
            "(55 m)",
            "from 51 to 59.5 m",
        ],
    );
    check(
        error_of(
            "[[overlaps]]\nstart_m = 51.0\n",
            &[(
                "train.pantographs",
                "[{offset_m = 0}, {offset_m = 1}, {offset_m = 2}, {offset_m = 3}, {offset_m = 4}]",
            )],
        ),
        &[
            "train.pantographs",
            "5 entries",
            "at most 4 pantographs on a line with overlap spans",
        ],
    );
    // Section ends at both supports of one overlap span (51 and 59.5 m): an end at either is
    // the overlap's break, one end per span.
    let with_sections = format!(
        "section_ends_m = [25.5, 51.0, 59.5]\n{}",
        &base["format = 1\n".len()..]
    );
    std::fs::write(
        &file,
        format!("{with_sections}[[overlaps]]\nstart_m = 51.0\n"),
    )
    .unwrap();
    let e = Scenario::from_toml_with_overrides(
        None,
        &[
            ("catenary.line_file", file.as_str()),
            ("catenary.spans", "12"),
            ("stats.skip_start_spans", "2"),
            ("stats.skip_end_spans", "2"),
        ],
    )
    .unwrap_err()
    .to_string();
    check(
        e,
        &[
            &file,
            "line 1",
            "`section_ends_m[1]` = 51 and `section_ends_m[2]` = 59.5",
            "overlap span from 51 to 59.5 m",
            "give one of the two",
        ],
    );
}

/// The example line with and without its overlap span at several speeds (the figures of
/// docs/lines.md): the overlap is the worst span of the line; at 100 km/h the run keeps contact,
/// at 200 km/h it loses contact over the overlap span, while the same line with one continuous
/// rail keeps contact at every speed here.
#[test]
fn the_overlap_against_one_rail_by_speed() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/examples/lines");
    let d = dir("speeds");
    // The example line without its [[overlaps]] table: one rail through the span.
    let text = std::fs::read_to_string(root.join("overlap.toml")).unwrap();
    let cut = text.find("[[overlaps]]").unwrap();
    for f in ["overlap-supports.csv", "overlap-joints.csv"] {
        std::fs::copy(root.join(f), d.join(f)).unwrap();
    }
    std::fs::write(d.join("one-rail.toml"), &text[..cut]).unwrap();
    let one_rail = d.join("one-rail.toml").to_string_lossy().into_owned();
    let scen = root.join("overlap-scenario.toml");
    println!(
        "| speed | line | verdict | σ (N) | min (N) | max (N) | overlap span: σ, min, max (N) |"
    );
    for kmh in ["100", "140", "160", "200"] {
        for (name, file) in [("overlap", None), ("one rail", Some(one_rail.as_str()))] {
            let mut sets = vec![("train.speed_kmh", kmh)];
            if let Some(f) = file {
                sets.push(("catenary.line_file", f));
            }
            let s = Scenario::load_with_overrides(Some(&scen), &sets).unwrap();
            let cat = build::catenary(&s).unwrap();
            let r = run::attempt(&s, cat, Recording::Minimal, &Models::default()).unwrap();
            let sp = r.spans.iter().find(|sp| sp.start_m == 170.0).unwrap();
            let v = r.assessment.verdict.to_string();
            println!(
                "| {kmh} km/h | {name} | {v} | {:.3} | {:.2} | {:.2} | {:.3}, {:.2}, {:.2} |",
                r.stats.std_n, r.stats.min_n, r.stats.max_n, sp.std_n, sp.min_n, sp.max_n
            );
            match (name, kmh) {
                ("one rail", _) | ("overlap", "100") => assert_eq!(v, "ok"),
                ("overlap", "200") => assert_eq!(v, "contact-loss"),
                _ => {}
            }
        }
    }
}

/// A seeded fuzz of trains on a short line with an overlap span (12 spans of 8.5 m, the span
/// 51 to 59.5 m): random starts (some over the span), 0 to 5 entries, offsets that start a
/// pantograph over the span or not, presets and speeds. Every scenario either runs to the end of
/// the line (or stops with a run failure, never a panic), each pantograph over the span on two
/// rails whose forces sum to its force, or is refused with a message naming a key.
#[test]
fn fuzzed_trains_on_an_overlap_line_run_or_are_refused_and_never_panic() {
    use pcs_model::rng::SplitMix64;
    use std::panic::{catch_unwind, AssertUnwindSafe};
    let d = dir("fuzz");
    let file = d.join("line.toml");
    let mut text = String::from("format = 1\n");
    for k in 0..=12 {
        text += &format!("[[supports]]\nx_m = {:?}\n", k as f64 * 8.5);
    }
    text += "[[overlaps]]\nstart_m = 51.0\n";
    std::fs::write(&file, text).unwrap();
    let file = file.to_string_lossy().into_owned();
    let presets = ["dsa250", "dsa380", "en50318", "multibody"];
    let mut rng = SplitMix64::new(0x0e7a_2026);
    let (mut ran, mut refused, mut over) = (0, 0, 0);
    for _ in 0..80 {
        let start = (rng.next_u64() % 1000) as f64 / 10.0;
        let n = (rng.next_u64() % 6) as usize;
        let mut offsets = vec!["0.0".to_string()];
        let mut prev = 0.0;
        for _ in 1..n {
            prev += 1.0 + (rng.next_u64() % 170) as f64 / 10.0;
            offsets.push(format!("{prev:?}"));
        }
        let table = offsets
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let p = presets[(rng.next_u64() % presets.len() as u64) as usize];
                match i {
                    0 => format!("{{offset_m = {o}}}"),
                    _ => format!("{{offset_m = {o}, preset = \"{p}\"}}"),
                }
            })
            .collect::<Vec<_>>()
            .join(", ");
        let table = format!("[{table}]");
        let kmh = format!("{}", 60 + rng.next_u64() % 140);
        let start_s = format!("{start:?}");
        let mut sets = vec![
            ("catenary.line_file", file.as_str()),
            ("catenary.spans", "12"),
            ("stats.skip_start_spans", "2"),
            ("stats.skip_end_spans", "2"),
            ("train.start_m", start_s.as_str()),
            ("train.speed_kmh", kmh.as_str()),
        ];
        if n > 0 {
            sets.push(("train.pantographs", table.as_str()));
        }
        let outcome = catch_unwind(AssertUnwindSafe(
            || match Scenario::from_toml_with_overrides(None, &sets) {
                Ok(s) => {
                    let cat = build::catenary(&s).map_err(|e| e.to_string())?;
                    let o = run::attempt(&s, cat, Recording::Full, &Models::default())
                        .map_err(|e| e.to_string())?;
                    let mut traces = vec![&o.trace.pantograph];
                    traces.extend(o.pantographs.iter().skip(1).map(|p| &p.trace));
                    let mut on_two = 0;
                    for t in traces {
                        for (&f, r) in t.contact_force_n.iter().zip(&t.rail_forces_n) {
                            if r[0] != 0.0 || r[1] != 0.0 {
                                assert!((r[0] + r[1] - f).abs() <= 1e-9 * f.abs().max(1.0));
                                on_two += 1;
                            }
                        }
                    }
                    Ok(on_two)
                }
                Err(e) => Err(e.to_string()),
            },
        ));
        match outcome {
            Ok(Ok(k)) => {
                ran += 1;
                over += usize::from(k > 0);
            }
            Ok(Err(m)) => {
                refused += 1;
                assert!(
                    m.contains("train.")
                        || m.contains("solver.")
                        || m.contains("stats.")
                        || m.contains("pantograph")
                        || m.contains("contact"),
                    "{sets:?}\n→ {m}"
                );
            }
            Err(_) => panic!("panicked on {sets:?}"),
        }
    }
    println!("fuzzed trains on an overlap line: {ran} ran ({over} over the span on two rails), {refused} refused");
    assert!(
        ran > 10 && refused > 10 && over > 5,
        "{ran} ran, {refused} refused, {over} over"
    );
}

/// The long example of docs/lines.md (`sectioned-overlaps-scenario.toml`: 2040 m, seven rails
/// cut into sections at their six overlaps, 160 km/h) reads, builds sectioned on its rails
/// (3 windows of 5 sections, 3 models) and runs `ok`, with σ, max and min within 1e-9 of the
/// same file solved as one model (without `section_ends_m`; measured 4.5e-13, 0 and 5.9e-14:
/// the windows' modes are their rails' own solves, the one model's; 9.1e-9, 1.1e-9 and 2.2e-8
/// when each model was solved as one eigen-problem holding all its rails). Each window model's
/// eigenvalues against that one eigen-problem of its five rails: within 1e-9 relative.
#[test]
fn the_sectioned_overlap_example_is_its_one_model_line() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/examples/lines");
    let s = Scenario::load(root.join("sectioned-overlaps-scenario.toml")).unwrap();
    let cat = build::catenary(&s).unwrap();
    assert!(cat.is_sectioned() && cat.rails().is_some());
    assert_eq!((cat.window_count(), cat.window_models().len()), (3, 3));
    let together =
        pcs_model::catenary::Catenary::try_new_split(cat.params().clone(), None, false).unwrap();
    let mut worst = 0.0f64;
    for (w, t) in cat.window_models().iter().zip(together.window_models()) {
        let (fw, ft) = (w.frequencies_hz(), t.frequencies_hz());
        assert_eq!(fw.len(), ft.len());
        for (a, b) in fw.iter().zip(&ft) {
            // λ = ω²: twice the frequency's relative difference.
            worst = worst.max(2.0 * ((a - b) / b).abs());
        }
    }
    println!("sectioned example: window models' eigenvalues against one solve of their rails {worst:.1e} relative");
    assert!(worst < 1e-9, "{worst:e}");
    let a = run::attempt(&s, cat, Recording::Minimal, &Models::default()).unwrap();
    assert_eq!(a.assessment.verdict.to_string(), "ok", "{:?}", a.assessment);
    let d = dir("sectioned-example");
    for f in [
        "sectioned-overlaps-supports.csv",
        "sectioned-overlaps-joints.csv",
    ] {
        std::fs::copy(root.join(f), d.join(f)).unwrap();
    }
    let text = std::fs::read_to_string(root.join("sectioned-overlaps.toml")).unwrap();
    let one: String = text
        .lines()
        .filter(|l| !l.starts_with("section_ends_m"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(d.join("one-model.toml"), one).unwrap();
    let path = d.join("one-model.toml").to_string_lossy().into_owned();
    let scen = root.join("sectioned-overlaps-scenario.toml");
    let s1 = Scenario::load_with_overrides(Some(&scen), &[("catenary.line_file", &path)]).unwrap();
    let c1 = build::catenary(&s1).unwrap();
    assert!(!c1.is_sectioned());
    let b = run::attempt(&s1, c1, Recording::Minimal, &Models::default()).unwrap();
    let rel = |x: f64, y: f64| ((x - y) / y).abs();
    let (ds, dx, dn) = (
        rel(a.stats.std_n, b.stats.std_n),
        rel(a.stats.max_n, b.stats.max_n),
        rel(a.stats.min_n, b.stats.min_n),
    );
    println!(
        "sectioned example: σ {:.3} N, min {:.3} N, max {:.3} N; one model σ {:.3} N; relative differences {ds:.1e}, {dx:.1e}, {dn:.1e}",
        a.stats.std_n, a.stats.min_n, a.stats.max_n, b.stats.std_n
    );
    assert!(ds < 1e-9 && dx < 1e-9 && dn < 1e-9);
}
