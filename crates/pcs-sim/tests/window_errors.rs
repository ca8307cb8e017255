//! The moving window's refusals name what the user wrote: a line file whose `section_ends_m`
//! gives fewer sections than the window (the file, its line, the key, the count, how the
//! window's size comes about, what fits), and a trailing pantograph beyond what the window
//! keeps behind the leading one, refused at validation before any catenary is built, at the
//! same offset as the plant refuses it.

use pcs_sim::build;
use pcs_sim::scenario::{Scenario, ScenarioError};
use std::path::PathBuf;

fn with(sets: &[(&str, &str)]) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml_with_overrides(None, sets)
}

/// A line file of 100 spans of 8.5 m (850 m) cut at `ends`, in the directory `name`.
fn line_file(name: &str, ends: &str) -> String {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let mut t = format!("format = 1\nsection_ends_m = {ends}\n");
    for k in 0..=100 {
        t += &format!("\n[[supports]]\nx_m = {:?}\n", k as f64 * 8.5);
    }
    let p = d.join("line.toml");
    std::fs::write(&p, &t).unwrap();
    p.to_string_lossy().into_owned()
}

/// Two sections of 425 m: the default window holds 500 m on each side, 2 sections each, so
/// 5 sections, which no cut of this 850 m line can hold (more sections are shorter, and the
/// default takes more of them). The error is the file's, at the line of `section_ends_m`; it
/// says how many sections the file gives, that both sides are unset and what they default
/// to, and the settings that fit, which then load.
#[test]
fn a_line_file_too_short_for_the_default_window_names_its_section_ends() {
    let path = line_file("window-short", "[425.0]");
    let base = [("catenary.spans", "100"), ("catenary.line_file", &path)];
    let e = with(&base).unwrap_err();
    let m = e.to_string();
    println!("{m}");
    assert!(
        matches!(&e, ScenarioError::LineFile { line: Some(2), .. }),
        "not the file's error at its line 2: {e:?}"
    );
    assert_eq!(e.key(), None, "{m}");
    for part in [
        path.as_str(),
        "`section_ends_m` = [425]",
        "into 2 sections",
        "window of 5 sections",
        "catenary.sections_behind = 2 (unset: the fewest sections of the file's mean section, 425 m, that reach 500 m)",
        "catenary.sections_ahead = 2 (unset",
        "catenary.sections_behind = 0 and catenary.sections_ahead = 1",
        "leave section_ends_m out",
    ] {
        assert!(m.contains(part), "{part:?} not in: {m}");
    }
    // No cut of this line holds the default window: the error does not offer one.
    assert!(!m.contains("cut the line into at least"), "{m}");
    let mut fit = base.to_vec();
    fit.extend([
        ("catenary.sections_behind", "0"),
        ("catenary.sections_ahead", "1"),
    ]);
    with(&fit).unwrap();
    // A side set by the user is said to be set; a cut that holds the window is offered: with
    // one section ahead and behind, 3 sections (2 ends).
    let mut one = base.to_vec();
    one.extend([
        ("catenary.sections_behind", "1"),
        ("catenary.sections_ahead", "1"),
    ]);
    let m = with(&one).unwrap_err().to_string();
    println!("{m}");
    assert!(
        m.contains("catenary.sections_behind = 1 (set)")
            && m.contains("cut the line into at least 3 sections (2 ends in section_ends_m"),
        "{m}"
    );
    let path3 = line_file("window-three", "[280.5, 569.5]");
    let mut three = one.clone();
    three[1] = ("catenary.line_file", &path3);
    with(&three).unwrap();
}

/// A trailing pantograph beyond the window's reach behind the leading one is refused when the
/// scenario is read, naming its offset, the most the window holds and the setting that holds
/// it; the largest offset validation accepts is the one the plant accepts (the catenary's
/// `reach_behind`), on sections of several lengths, with and without a default window.
#[test]
fn a_trailing_pantograph_beyond_the_window_is_refused_at_validation() {
    // 2040 m; every pantograph passes the window (to 1445 m) before the leading one reaches
    // the end, so offsets up to 595 m are allowed.
    let line = [
        ("catenary.spans", "240"),
        ("stats.skip_start_spans", "80"),
        ("stats.skip_end_spans", "70"),
        ("train.start_m", "600"),
    ];
    let train = |d: f64| format!("[{{offset_m = 0}}, {{offset_m = {d:?}}}]");
    let mut sets = line.to_vec();
    sets.extend([
        ("catenary.section_spans", "30"),
        ("catenary.sections_behind", "0"),
        ("catenary.sections_ahead", "2"),
    ]);
    let t = train(31.0);
    sets.push(("train.pantographs", &t));
    let e = with(&sets).unwrap_err();
    let m = e.to_string();
    println!("{m}");
    assert_eq!(e.key(), Some("train.pantographs[1].offset_m"), "{m}");
    assert!(
        m.contains("= 31 ")
            && m.contains("must be at most 0 m")
            && m.contains("(catenary.sections_behind = 0, set)")
            && m.contains("set catenary.sections_behind = 1 or more"),
        "{m}"
    );
    for (spans, behind) in [("30", Some("1")), ("20", Some("2")), ("30", None)] {
        let mut sets = line.to_vec();
        sets.push(("catenary.section_spans", spans));
        if let Some(b) = behind {
            sets.push(("catenary.sections_behind", b));
        }
        let alone = with(&sets).unwrap();
        let reach = build::catenary(&alone)
            .unwrap()
            .reach_behind(alone.train.start_m);
        println!("sections of {spans} spans, behind {behind:?}: the window holds {reach} m");
        assert!(reach.is_finite() && reach > 1.0, "{reach}");
        let (inside, beyond) = (train(reach - 0.05), train(reach + 0.05));
        let mut ok = sets.clone();
        ok.push(("train.pantographs", &inside));
        let s = with(&ok).unwrap();
        build::plant(&s, build::catenary(&s).unwrap()).unwrap();
        let mut bad = sets.clone();
        bad.push(("train.pantographs", &beyond));
        let e = with(&bad).unwrap_err();
        assert_eq!(e.key(), Some("train.pantographs[1].offset_m"), "{e}");
        let want = match behind {
            Some(b) => format!("(catenary.sections_behind = {b}, set)"),
            None => "(catenary.sections_behind = 2, unset: the default".to_string(),
        };
        assert!(e.to_string().contains(&want), "{want:?} not in: {e}");
        let kept = if behind == Some("1") {
            "keeps 1 section behind"
        } else {
            "keeps 2 sections behind"
        };
        assert!(e.to_string().contains(kept), "{kept:?} not in: {e}");
    }
}
