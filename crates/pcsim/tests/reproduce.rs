//! `pcsim reproduce` end to end on a small plant given by `--set` (the multibody pantograph on a
//! 30-span line with a coarse mesh): every listed file is written, claims.json has exactly C1–C10
//! with their keys and a boolean `holds`, report.html is self-contained and holds every figure,
//! `--jobs 1` and `--jobs 2` give byte-identical results.csv, the claims of `--quick` are those
//! of the full grid, and `--scenario FILE` with `--set` studies the file's plant. The default
//! plant's outputs are pinned by `regression_anchor.rs`.

use pcsim::commands::reproduce::{
    reproduce, split_headline, ReproduceArgs, StudyScenarioArgs, HEADLINE_END, HEADLINE_START,
};
use std::path::{Path, PathBuf};

mod common;
use common::scratch as temp_dir;

/// The small plant of these tests, as `--set` overrides.
fn small() -> Vec<String> {
    [
        "catenary.spans=30",
        "train.start_m=34",
        "stats.skip_start_spans=12",
        "stats.skip_end_spans=6",
        "solver.elements_per_span=4",
    ]
    .map(String::from)
    .to_vec()
}

fn args(out: &Path, jobs: usize, quick: bool, readme: Option<PathBuf>) -> ReproduceArgs {
    ReproduceArgs {
        out: out.to_path_buf(),
        quick,
        jobs,
        readme,
        study: StudyScenarioArgs {
            scenario: None,
            set: small(),
        },
        format: Default::default(),
        no_cache: true,
    }
}

fn run(out: &Path, jobs: usize, readme: Option<PathBuf>) {
    if let Err(e) = reproduce(&args(out, jobs, true, readme)) {
        panic!("reproduce failed: {e}");
    }
}

fn figure_ids() -> Vec<String> {
    let mut v: Vec<String> = (1..=15).map(|i| format!("fig{i:02}")).collect();
    v.push("figS1".into());
    v
}

/// Every file the study lists: the figures, the tables (CSV and Markdown), the results, the
/// claims and the report.
fn study_files() -> Vec<String> {
    let mut files: Vec<String> = figure_ids()
        .iter()
        .map(|id| format!("figures/{id}.svg"))
        .collect();
    for t in ["table1", "table2", "table3", "table4"] {
        files.push(format!("tables/{t}.csv"));
        files.push(format!("tables/{t}.md"));
    }
    files.extend(["results.csv", "claims.json", "report.html", "report.md"].map(String::from));
    files
}

#[test]
fn quick_study_writes_everything_and_is_thread_count_independent() {
    let root = temp_dir("quick");
    let (a, b) = (root.join("jobs1"), root.join("jobs2"));
    let readme = common::write(
        &root,
        "README.md",
        &format!("# title\n\nbefore\n{HEADLINE_START}\nold\n{HEADLINE_END}\nafter\n"),
    );
    run(&a, 1, None);
    run(&b, 2, Some(readme.clone()));

    // Every listed file.
    for f in &study_files() {
        let p = b.join(f);
        let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
        assert!(len > 0, "{} missing or empty", p.display());
    }
    for id in figure_ids() {
        let svg = std::fs::read_to_string(b.join(format!("figures/{id}.svg"))).unwrap();
        assert!(
            svg.contains("<svg") && svg.trim_end().ends_with("</svg>"),
            "{id} is not an SVG"
        );
        // Fit to publish: no text outside its box, within the report's column.
        let o = pcsim::charts::check::text_overflows(&svg).unwrap();
        assert!(o.is_empty(), "{id}: {}", pcsim::charts::check::describe(&o));
        let o = pcsim::charts::check::text_overlaps(&svg, 1.0).unwrap();
        assert!(o.is_empty(), "{id}: labels overlap: {o:?}");
        let w = pcsim::charts::doc::root_attr(&svg, "width").unwrap();
        assert!(w <= pcsim::charts::REPORT_WIDTH, "{id} is {w} px wide");
    }
    // The same in Chromium with the real font, over report.html and every figure file
    // (skipped without Chromium unless PCSIM_REQUIRE_CHROMIUM is set, as in CI).
    if let Some((code, text)) = common::check_report(&b, None) {
        assert_eq!(code, 0, "check-report.sh on the study failed:\n{text}");
        assert!(text.contains("text element(s) inside their SVG"), "{text}");
    }

    // results.csv: byte-identical whatever the thread count; one row per grid case.
    let ra = std::fs::read(a.join("results.csv")).unwrap();
    let rb = std::fs::read(b.join("results.csv")).unwrap();
    assert!(
        ra == rb,
        "results.csv differs between --jobs 1 and --jobs 2"
    );
    let text = String::from_utf8(ra).unwrap();
    let mut lines = text.lines();
    // The one layout of every results.csv.
    assert_eq!(lines.next().unwrap(), pcs_sim::case::HEADER.join(","));
    // none once; 4 paper controllers × (0 ms + 3 modes × 6 delays) on the full grid, the
    // repetitive controller × (0 ms + 3 modes × 3 delays) on the quick one.
    assert_eq!(lines.count(), 1 + 4 * 19 + 10);
    let rows = pcsim::commands::sweep::read_rows(&a.join("results.csv")).unwrap();
    assert!(rows.iter().enumerate().all(|(i, r)| r.case == i));
    assert!(text.contains("\n0,none,none,0,0,"));
    assert!(text.contains(",pid,both,20,20,"));
    assert!(text.contains(",pid,sensor,15,0,"));
    assert!(text.contains(",repetitive,none,0,0,"));
    assert!(text.contains(",repetitive,both,20,20,"));
    assert!(!text.contains(",repetitive,both,15,15,"));
    assert_eq!(
        rows.iter()
            .filter(|r| r.controller == pcs_sim::scenario::ControllerKind::Repetitive)
            .count(),
        10
    );
    // Every row has a verdict; `stable` only for ok.
    for r in &rows {
        assert_eq!(r.stable(), r.verdict.is_ok());
        assert_eq!(r.reason.is_empty(), r.verdict.is_ok(), "{:?}", r.reason);
    }

    // Tables 2–4: the repetitive controller is the last pair of columns, with a value per row.
    for t in ["table2", "table3", "table4"] {
        let csv = std::fs::read_to_string(b.join(format!("tables/{t}.csv"))).unwrap();
        let mut rows = csv.lines();
        let header: Vec<&str> = rows.next().unwrap().split(',').collect();
        let n = header.len();
        assert!(n >= 4, "{t}: {header:?}");
        assert!(
            header[n - 2].contains("repetitive") && header[n - 2].contains("σ"),
            "{t}: {header:?}"
        );
        assert!(header[n - 1].contains("repetitive") && header[n - 1].contains("change"));
        let body: Vec<&str> = rows.collect();
        assert_eq!(body.len(), 7, "{t}: one row per delay 0, 5, …, 30 ms");
        for r in body {
            let cells: Vec<&str> = r.split(',').collect();
            assert!(
                !cells[n - 2].is_empty(),
                "{t}: empty repetitive cell in {r}"
            );
            // Off the quick grid the repetitive cell says so.
            if ["5", "15", "25"].contains(&cells[0]) {
                assert_eq!(cells[n - 2], "not run", "{t}: {r}");
            }
            // A σ cell is a number or a verdict.
            for c in &cells[1..] {
                assert!(
                    c.parse::<f64>().is_ok()
                        || pcs_sim::verdict::Verdict::parse(c).is_some()
                        || *c == "not run"
                        || *c == "–",
                    "{t}: cell {c:?} in {r}"
                );
            }
        }
        let md = std::fs::read_to_string(b.join(format!("tables/{t}.md"))).unwrap();
        assert!(md.contains("repetitive σ (N)"), "{t}.md");
    }

    // claims.json: exactly C1..C10 with the five keys and a boolean holds.
    let claims = common::read_json(&b.join("claims.json"));
    let arr = claims.as_array().expect("claims.json is a list");
    let ids: Vec<&str> = arr.iter().map(|c| c["id"].as_str().unwrap()).collect();
    assert_eq!(
        ids,
        ["C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8", "C9", "C10"]
    );
    for c in arr {
        let o = c.as_object().unwrap();
        let mut keys: Vec<&str> = o.keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            ["claim", "grid", "holds", "id", "measured", "paper", "why"]
        );
        assert_eq!(o["grid"], "full", "{}", o["id"]);
        assert!(o["holds"].is_boolean());
        for k in ["claim", "paper", "measured", "why"] {
            assert!(
                !o[k].as_str().unwrap().is_empty(),
                "{k} empty in {}",
                o["id"]
            );
        }
    }

    // report.html: self-contained, every figure inline.
    let html = std::fs::read_to_string(b.join("report.html")).unwrap();
    let ext = pcsim::report::external_references(&html);
    assert!(ext.is_empty(), "external references: {ext:?}");
    for id in figure_ids() {
        assert!(
            html.contains(&format!("<svg id=\"{id}\"")),
            "report.html lacks figure {id}"
        );
    }
    let md = std::fs::read_to_string(b.join("report.md")).unwrap();
    assert!(md.contains("](figures/fig08.svg)"));
    // Its own section, with the long-line table; the figures carry its curve and bar.
    assert!(md.contains("Beyond the paper: repetitive control"));
    assert!(md.contains("| repetitive |"));
    assert!(html.contains("Beyond the paper: repetitive control"));
    for id in ["fig08", "fig13", "fig14"] {
        let svg = std::fs::read_to_string(b.join(format!("figures/{id}.svg"))).unwrap();
        assert!(svg.contains("repetitive"), "{id} has no repetitive entry");
    }
    // The claims stay about the paper's controllers.
    assert!(!std::fs::read_to_string(b.join("claims.json"))
        .unwrap()
        .contains("repetitive"));

    // README block rewritten in place, the rest kept, the headline figure written beside it.
    let new = std::fs::read_to_string(&readme).unwrap();
    assert!(
        new.starts_with("# title\n\nbefore\n") && new.ends_with("\nafter\n"),
        "{new}"
    );
    assert!(!new.contains("\nold\n"));
    let (_, _) = split_headline(&new).expect("markers kept");
    assert!(new.contains("| claim | paper | measured | holds |"));
    assert!(new.contains("docs/figures/headline.svg"));
    assert!(root.join("docs/figures/headline.svg").exists());

    // The claims are judged on the paper's full grid with or without --quick: the full study
    // gives the same claims.json, byte for byte.
    let c = root.join("full");
    if let Err(e) = reproduce(&args(&c, 2, false, None)) {
        panic!("reproduce failed: {e}");
    }
    assert_eq!(
        std::fs::read_to_string(b.join("claims.json")).unwrap(),
        std::fs::read_to_string(c.join("claims.json")).unwrap(),
        "the claims depend on --quick"
    );
    let full_rows = pcsim::commands::sweep::read_rows(&c.join("results.csv")).unwrap();
    assert_eq!(full_rows.len(), 1 + 5 * 19);
    let _ = std::fs::remove_dir_all(&root);
}

/// The study's figures and captions say what happened to every run: every verdict of a point
/// without σ is named in its figure, the caption of a force figure says which drawn traces go
/// below 0 N (checked against the traces themselves), and curves with the same values are
/// named as such.
#[test]
fn figures_name_every_verdict_and_every_trace_below_zero() {
    use pcs_sim::scenario::ControllerKind as K;
    use pcs_sim::study::{DelayMode as M, Sigma, StudyGrid, FIGURE_DELAYS_MS, HEADLINE_DELAY_MS};
    let base = pcsim::commands::reproduce::study_base(None, &small()).unwrap();
    let st = pcs_sim::study::run_study(&base, &StudyGrid::quick(), 2, &|_, _| {}).unwrap();
    let figs = pcsim::figures::study::all(&st, None);
    let fig = |id: &str| -> (&str, &str) {
        let f = figs.iter().find(|f| f.0 == id).unwrap();
        (f.1.as_str(), f.2.as_str())
    };
    let verdict_of = |k, m, d| match st.sigma(k, m, d) {
        Sigma::NotOk(v) => Some(v.name()),
        _ => None,
    };
    // Fig. 8: a glyph entry for every verdict of a PID or repetitive point without σ, and no
    // other; the caption says what happened at every delay.
    let (svg, cap) = fig("fig08");
    let mut seen = Vec::new();
    for k in [K::Pid, K::Repetitive] {
        let delays = if k == K::Repetitive {
            &st.repetitive_delays_ms
        } else {
            &st.delays_ms
        };
        for m in M::MODES {
            for &d in std::iter::once(&0.0).chain(delays.iter()) {
                if let Some(v) = verdict_of(k, m, d) {
                    assert!(svg.contains(&format!(">no value: {v}</text>")), "{v}");
                    seen.push(v);
                }
            }
        }
    }
    assert_eq!(svg.matches(">no value: ").count(), {
        seen.sort_unstable();
        seen.dedup();
        seen.len()
    });
    for k in [K::Pid, K::Repetitive] {
        let words = pcsim::figures::study::verdicts_by_delay(&st, k);
        assert!(cap.contains(&words), "{cap}\n{words}");
    }
    // PID with sensor and with actuator delay are the same runs (claim C10): named as such.
    let same = st
        .delays_ms
        .iter()
        .all(|&d| st.sigma(K::Pid, M::Sensor, d) == st.sigma(K::Pid, M::Actuator, d));
    assert!(same, "sensor and actuator delay differ for PID");
    assert!(svg.contains("(same as"), "fig08 legend lacks the note");
    assert!(cap.contains("PID with actuator delay has exactly the values of PID with sensor delay"));
    // Figs. 11 and 14: the verdict of every controller without σ is written in its slot.
    for (id, pts) in [
        (
            "fig11",
            vec![
                (K::Pid, M::None, 0.0),
                (K::FuzzyPid, M::None, 0.0),
                (K::ImprovedFuzzyPid, M::None, 0.0),
            ],
        ),
        (
            "fig14",
            [K::Pid, K::ImprovedFuzzyPid, K::DmcFuzzyPid, K::Repetitive]
                .map(|k| (k, M::Both, HEADLINE_DELAY_MS))
                .to_vec(),
        ),
    ] {
        let (svg, _) = fig(id);
        for (k, m, d) in pts {
            if let Some(v) = verdict_of(k, m, d) {
                assert!(svg.contains(&format!(">{v}</text>")), "{id}: {k:?} {v}");
            }
        }
    }
    // Figs. 5–7: the caption names exactly the drawn traces whose 20 Hz force goes below 0 N.
    let x = pcsim::figures::study::trace_window(&st);
    let lowest = |r| pcsim::figures::study::lowest_force(r, x);
    let mut any_below = false;
    for (id, m) in [
        ("fig05", M::Sensor),
        ("fig06", M::Actuator),
        ("fig07", M::Both),
    ] {
        let (_, cap) = fig(id);
        let mut below = Vec::new();
        if lowest(st.uncontrolled()).is_some_and(|v| v < 0.0) {
            below.push("no control".to_string());
        }
        if lowest(st.get(K::Pid, M::None, 0.0)).is_some_and(|v| v < 0.0) {
            below.push("PID 0 ms".to_string());
        }
        for d in FIGURE_DELAYS_MS {
            if lowest(st.get(K::Pid, m, d)).is_some_and(|v| v < 0.0) {
                below.push(format!("PID {d} ms"));
            }
        }
        assert_eq!(cap.contains("Below 0 N:"), !below.is_empty(), "{id}: {cap}");
        for b in &below {
            assert!(cap.contains(&format!("{b} (lowest ")), "{id}: {b}: {cap}");
        }
        any_below |= !below.is_empty();
    }
    // On this plant the paper's PID loses contact with a delay, so the note is exercised.
    assert!(
        any_below,
        "no PID trace below 0 N: the test no longer checks the note"
    );
}

#[test]
fn the_study_on_a_scenario_file_with_overrides() {
    let root = temp_dir("scenario");
    // A lumped plant from a file, one key changed by --set.
    let file = common::write(
        &root,
        "plant.toml",
        "[pantograph]\npreset = \"dsa250\"\n\n[train]\nspeed_kmh = 160.0\nstart_m = 34.0\n\n\
         [catenary]\nspans = 30\n\n[stats]\nskip_start_spans = 12\nskip_end_spans = 6\n\n\
         [solver]\nelements_per_span = 4\n",
    );
    let out = root.join("out");
    let a = ReproduceArgs {
        out: out.clone(),
        quick: true,
        jobs: 2,
        readme: None,
        study: StudyScenarioArgs {
            scenario: Some(file.clone()),
            set: vec!["control.gain_scale=0.2".into()],
        },
        format: Default::default(),
        no_cache: true,
    };
    if let Err(e) = reproduce(&a) {
        panic!("reproduce failed: {e}");
    }
    // The study's base is the file with the override: its uncontrolled row is, bit for bit, the
    // run of that scenario, and its PID row the run with the PID at gain scale 0.2.
    let s = pcs_sim::scenario::Scenario::load_with_overrides(
        Some(file.as_path()),
        &[("control.gain_scale", "0.2")],
    )
    .unwrap();
    let rows = pcsim::commands::sweep::read_rows(&out.join("results.csv")).unwrap();
    let none = pcs_sim::run::run(&s, pcs_sim::run::Recording::Minimal).unwrap();
    assert_eq!(rows[0].std_n.to_bits(), none.stats.std_n.to_bits());
    let mut pid = s.clone();
    pid.control.controller = pcs_sim::scenario::ControllerKind::Pid;
    let p = pcs_sim::run::run(&pid, pcs_sim::run::Recording::Minimal).unwrap();
    assert_eq!(rows[1].controller, pcs_sim::scenario::ControllerKind::Pid);
    assert_eq!(rows[1].std_n.to_bits(), p.stats.std_n.to_bits());
    assert_eq!(rows[1].verdict, p.verdict());
    // The report describes that plant and says how to rerun it.
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("160 km/h"), "speed not in the report");
    assert!(
        md.contains("dsa250 lumped model"),
        "pantograph not in the report"
    );
    assert!(
        md.contains("--scenario") && md.contains("--set control.gain_scale=0.2"),
        "rerun command not in the report"
    );
    // A bad override names the key and runs nothing.
    let bad = ReproduceArgs {
        out: root.join("bad"),
        study: StudyScenarioArgs {
            set: vec!["train.speed_kmh=-5".into()],
            ..a.study
        },
        ..a
    };
    let e = reproduce(&bad).expect_err("must refuse").to_string();
    assert!(e.contains("train.speed_kmh"), "{e}");
    assert!(!root.join("bad").exists());
    let _ = std::fs::remove_dir_all(&root);
}

/// Every file under `dir`, as paths relative to it with `/` between names.
fn files_under(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap();
                out.push(rel.to_string_lossy().replace('\\', "/"));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_file_that_cannot_be_written_is_named_and_the_others_are_whole() {
    // figures/fig05.svg cannot be written: a directory (not empty) is in its place. The other
    // files are written beside it on other threads; each is a temporary renamed into place.
    let root = temp_dir("blocked");
    let out = root.join("out");
    std::fs::create_dir_all(out.join("figures/fig05.svg/in")).unwrap();
    std::fs::write(out.join("figures/fig05.svg/in/x"), "x").unwrap();
    let e = reproduce(&args(&out, 2, true, None)).expect_err("must fail");
    let text = e.to_string();
    assert_eq!(e.code(), 1, "an I/O failure: {text}");
    assert!(text.contains("writing figures/fig05.svg"), "{text}");
    // Every other file is there and whole; no temporary is left, nothing else is written.
    let mut want = study_files();
    want.retain(|f| f != "figures/fig05.svg");
    want.push("figures/fig05.svg/in/x".into());
    let mut got = files_under(&out);
    // The sensitivity figure is kept only when a claim fails.
    got.retain(|f| f != "figures/figS2.svg");
    want.sort();
    assert_eq!(got, want);
    for id in figure_ids().iter().filter(|id| id.as_str() != "fig05") {
        let svg = std::fs::read_to_string(out.join(format!("figures/{id}.svg"))).unwrap();
        assert!(svg.trim_end().ends_with("</svg>"), "{id} is cut short");
    }
    let claims = common::read_json(&out.join("claims.json"));
    assert!(claims.is_array() || claims.is_object());
    let rows = pcsim::commands::sweep::read_rows(&out.join("results.csv")).unwrap();
    assert_eq!(rows.len(), 1 + 4 * 19 + 10);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.trim_end().ends_with("</html>"),
        "report.html is cut short"
    );
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn the_timeline_is_on_stderr_only_and_only_with_its_variable() {
    let root = temp_dir("timeline");
    let run = |on: bool, out: &str| {
        let mut c = common::command();
        c.args(["reproduce", "--quick", "--jobs", "1", "--out"])
            .arg(root.join(out));
        for s in small() {
            c.args(["--set", &s]);
        }
        c.env_remove("PCSIM_TIMELINE").env("PCSIM_CACHE", "off");
        if on {
            c.env("PCSIM_TIMELINE", "1");
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        (
            String::from_utf8(o.stdout).unwrap(),
            String::from_utf8(o.stderr).unwrap(),
        )
    };
    let (stdout, stderr_on) = run(true, "on");
    assert!(!stdout.contains("timeline\t"), "{stdout}");
    let lines: Vec<&str> = stderr_on
        .lines()
        .filter(|l| l.starts_with("timeline\t"))
        .collect();
    for name in ["catenary", "identify", "case none 0", "beside", "files"] {
        assert!(
            lines.iter().any(|l| l.split('\t').nth(1) == Some(name)),
            "no {name} job in {lines:?}"
        );
    }
    assert!(
        lines.iter().all(|l| l.split('\t').count() == 8),
        "{lines:?}"
    );
    let (stdout, stderr) = run(false, "off");
    assert!(
        !stdout.contains("timeline\t") && !stderr.contains("timeline\t"),
        "{stderr}"
    );
    // Both runs wrote the same results.
    assert_eq!(
        std::fs::read(root.join("on/results.csv")).unwrap(),
        std::fs::read(root.join("off/results.csv")).unwrap()
    );

    // The schedule script on these lines, on a hand-made timeline and on an empty file.
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scripts/timeline_schedule.py");
    let py = |args: &[&Path]| {
        std::process::Command::new("python3")
            .arg(&script)
            .args(args)
            .output()
    };
    let Ok(o) = py(&[]) else {
        eprintln!("skipped the schedule script: no python3");
        let _ = std::fs::remove_dir_all(&root);
        return;
    };
    assert_eq!(o.status.code(), Some(2), "no arguments");
    let timeline = root.join("timeline.txt");
    std::fs::write(&timeline, &stderr_on).unwrap();
    let o = py(&[&timeline]).unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("2 cores: CPU "));
    // By hand: the catenary (1 s), then on 2 cores the identification's base run (1 s, plus
    // 0.5 s of its own) and its step response (2 s) side by side, PID's case (3 s) once the base
    // run ends at 2.5 s, the sine run (1 s) from 3 s, the DMC case (1 s) once the
    // identification is done at 4 s; the files (0.5 s) after PID's case ends at 5.5 s: 6 s.
    // The longest chain: catenary, base run, sine run, DMC case, files = 5 s.
    let hand = root.join("hand.txt");
    let row = |path: &str, cpu: f64, own: f64, process: f64| {
        format!("timeline\t{path}\t0\t1\t{cpu}\t{own}\t{process}\t0\n")
    };
    let text: String = [
        row("catenary", 0.1, 0.1, 1.0),
        row("identify/base run", 1.0, 1.0, 1.0),
        row("identify/step response", 2.0, 2.0, 2.0),
        row("identify/sine run", 1.0, 1.0, 1.0),
        row("identify", 4.5, 0.5, 4.5),
        row("case pid 1", 3.0, 3.0, 3.0),
        row("case dmc-fuzzy-pid 2", 1.0, 1.0, 1.0),
        row("files", 0.5, 0.5, 0.5),
        "another line of stderr\n".to_string(),
    ]
    .concat();
    std::fs::write(&hand, text).unwrap();
    let o = std::process::Command::new("python3")
        .arg(&script)
        .arg(&hand)
        .args(["1", "2"])
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        "1 cores: CPU 10.000 s in 10 jobs, longest chain 5.000 s, predicted wall 10.000 s \
         (CPU / cores 10.000 s)\n2 cores: CPU 10.000 s in 10 jobs, longest chain 5.000 s, \
         predicted wall 6.000 s (CPU / cores 5.000 s)\n"
    );
    // An empty file (a run without the variable) is refused, not predicted as 0 s.
    let empty = root.join("empty.txt");
    std::fs::write(&empty, "").unwrap();
    let o = py(&[&empty]).unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("holds no timeline lines"), "{err}");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn a_warm_cache_gives_the_cold_outputs_and_a_changed_plant_misses_it() {
    let root = temp_dir("cache");
    let cache = root.join("cache");
    let run = |out: &str, extra: &[&str], env_off: bool| {
        let mut c = common::command();
        c.args(["reproduce", "--quick", "--jobs", "2", "--out"])
            .arg(root.join(out))
            .args(extra)
            .env("PCSIM_CACHE_DIR", &cache)
            .env_remove("PCSIM_CACHE");
        if env_off {
            c.env("PCSIM_CACHE", "off");
        }
        for s in small() {
            c.args(["--set", &s]);
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stderr = String::from_utf8(o.stderr).unwrap();
        assert!(!stderr.contains("warning"), "{stderr}");
        String::from_utf8(o.stdout).unwrap()
    };
    let cache_line = |stdout: &str| {
        stdout
            .lines()
            .find(|l| l.trim_start().starts_with("cache"))
            .unwrap_or_else(|| panic!("no cache line in {stdout}"))
            .trim()
            .to_string()
    };
    let cold = run("cold", &[], false);
    assert!(
        cache_line(&cold).ends_with(": 0 entries read, 12 computed and written"),
        "{cold}"
    );
    let warm = run("warm", &[], false);
    assert!(
        cache_line(&warm).ends_with(": 12 entries read, 0 computed and written"),
        "{warm}"
    );
    // Off: neither read nor written, by the flag or the variable.
    assert_eq!(
        cache_line(&run("off", &["--no-cache"], false)),
        "cache off (--no-cache)"
    );
    assert_eq!(
        cache_line(&run("off2", &[], true)),
        "cache off (PCSIM_CACHE turns it off)"
    );
    // The same files, byte for byte, but for the reports' two wall times.
    let same = |a: &str, b: &str| {
        let (fa, fb) = (files_under(&root.join(a)), files_under(&root.join(b)));
        assert_eq!(fa, fb);
        for f in &fa {
            let read = |d: &str| {
                let t = std::fs::read(root.join(d).join(f)).unwrap();
                if f.starts_with("report.") {
                    String::from_utf8(t)
                        .unwrap()
                        .lines()
                        .filter(|l| {
                            !l.contains("total wall time") && !l.contains("measured in this run (")
                        })
                        .collect::<Vec<_>>()
                        .join("\n")
                        .into_bytes()
                } else {
                    t
                }
            };
            assert!(read(a) == read(b), "{f} differs between {a} and {b}");
        }
    };
    same("cold", "warm");
    same("cold", "off");
    // A changed plant misses every entry (its models and its learned maps).
    let changed = run("changed", &["--set", "pantograph.uplift_n=125"], false);
    assert!(
        cache_line(&changed).ends_with(": 0 entries read, 12 computed and written"),
        "{changed}"
    );
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn the_default_study_base_is_the_papers_plant() {
    let b = pcsim::commands::reproduce::study_base(None, &[]).unwrap();
    assert_eq!(b, pcs_sim::study::base_scenario());
    let b = pcsim::commands::reproduce::study_base(None, &["train.speed_kmh=250".into()]).unwrap();
    let mut want = pcs_sim::study::base_scenario();
    want.train.speed_kmh = 250.0;
    assert_eq!(b, want);
}

#[test]
fn a_readme_without_markers_is_refused_before_any_run() {
    let root = temp_dir("nomarkers");
    let readme = root.join("README.md");
    std::fs::write(&readme, "# no block here\n").unwrap();
    let args = args(&root.join("out"), 1, true, Some(readme.clone()));
    let t0 = std::time::Instant::now();
    let e = reproduce(&args).expect_err("must refuse");
    assert!(e.to_string().contains("headline:start"), "{e}");
    assert!(t0.elapsed().as_secs_f64() < 1.0, "it ran the study first");
    assert!(!root.join("out").exists());
    assert_eq!(
        std::fs::read_to_string(&readme).unwrap(),
        "# no block here\n"
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// The full study (not run by default): `cargo test --release -p pcsim --test reproduce --
/// --ignored --nocapture`, output in `$PCSIM_REPRODUCE_OUT` (default: a temporary directory):
/// the full grid through the library, as `pcsim reproduce` runs it.
#[test]
#[ignore]
fn full_study() {
    let out = std::env::var_os("PCSIM_REPRODUCE_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|| temp_dir("full"));
    let jobs = std::env::var("PCSIM_REPRODUCE_JOBS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2);
    let t0 = std::time::Instant::now();
    let args = ReproduceArgs {
        out: out.clone(),
        quick: false,
        jobs,
        readme: None,
        study: StudyScenarioArgs::default(),
        format: Default::default(),
        no_cache: true,
    };
    if let Err(e) = reproduce(&args) {
        panic!("reproduce failed: {e}");
    }
    eprintln!(
        "full study into {}: {:.2} s",
        out.display(),
        t0.elapsed().as_secs_f64()
    );
}
