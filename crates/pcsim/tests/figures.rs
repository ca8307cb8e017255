//! Every figure type the program writes (`analyze`, `beyond`, `plot`, `identify`, `surface`, `run` and
//! the diagrams; `reproduce`'s own figures are checked on a real study in `tests/reproduce.rs`),
//! built by the functions the commands call, on small real or synthetic inputs that include the
//! hard cases (runs without a value, values far beyond the rest, long names):
//!
//! - without a browser: every text element's estimated box lies inside its `<svg>`
//!   (`charts::check`), no two labels overlap, and every figure fits the report's 1000 px
//!   column;
//! - in headless Chromium (`scripts/check-report.sh`), with the real font: the same for the
//!   rendered boxes. Skipped with a message when Chromium is absent, unless
//!   `PCSIM_REQUIRE_CHROMIUM=1` (as `.ci/run` sets it), which makes a missing browser a failure;
//! - both checks fail on figures with text outside their box (a label past the right edge, and
//!   one inside a composite that leaves its own panel), so neither passes by not looking.

use pcs_control::fuzzy::RuleBase;
use pcs_sim::analysis::{analyze, AnalysisConfig, Position};
use pcs_sim::identify::StepResponse;
use pcs_sim::scenario::{ControllerKind, Scenario};
use pcs_sim::sweep::{CaseResult, DelayMode};
use pcs_sim::verdict::Verdict;
use pcsim::charts::check::{describe, text_overflows, text_overlaps};
use pcsim::charts::doc::{root_attr, Svg, Text};
use pcsim::charts::text::text_width;
use pcsim::charts::{side_by_side, REPORT_WIDTH};
use pcsim::figures::{self, beyond, diagrams, fuzzy, sweep};

mod common;
use common::scratch;

/// The default line, shortened (12 spans) as in the CLI tests.
fn small_scenario() -> Scenario {
    let mut s = Scenario::default();
    s.catenary.spans = 12;
    s.train.start_m = 17.0;
    s.stats.skip_start_spans = 4;
    s.stats.skip_end_spans = 2;
    s
}

/// A sweep row: `Ok(σ)` for a run whose verdict is `ok`, `Err(verdict)` otherwise (a run that
/// completed keeps its σ in the row, as a sweep writes it, but the figure must not show it).
fn sweep_row(c: ControllerKind, mode: DelayMode, d: f64, v: Result<f64, Verdict>) -> CaseResult {
    let (verdict, std_n) = match v {
        Ok(x) => (Verdict::Ok, x),
        Err(v @ (Verdict::Diverged | Verdict::Invalid)) => (v, f64::NAN),
        Err(v) => (v, 308.8),
    };
    let (sensor_delay_ms, actuator_delay_ms) = mode.delays_ms(d);
    CaseResult {
        case: 0,
        controller: c,
        delay_mode: mode,
        sensor_delay_ms,
        actuator_delay_ms,
        verdict,
        mean_n: 108.8,
        std_n,
        std_raw_n: std_n,
        change_pct: f64::NAN,
        contact_loss_pct: if verdict == Verdict::ContactLoss {
            84.4
        } else {
            0.0
        },
        max_n: 150.0,
        min_n: 70.0,
        torque_rms_nm: 10.0,
        growth_ratio: 1.0,
        reason: if verdict.is_ok() {
            String::new()
        } else {
            verdict.meaning().to_string()
        },
        wall_s: 0.0,
        pantographs: Vec::new(),
        run: None,
        learning_best_std_n: None,
    }
}

/// Every figure type, as (file name, SVG).
fn all_figures() -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = Vec::new();
    let mut add = |n: &str, s: String| v.push((format!("{n}.svg"), s));

    // Diagrams (reproduce's Figs. 1, 2, 12).
    add("diagram_fig01", diagrams::fig01_delay_loop());
    add("diagram_fig02", diagrams::fig02_model_sketch());
    add("diagram_fig12a", diagrams::fig12_predicted_error());
    add("diagram_fig12b", diagrams::fig12_dmc_plus_correction());
    // surface and reproduce's Fig. 9.
    for k in 0..3 {
        add(
            &format!("surface_improved_{k}"),
            fuzzy::rule_surface(RuleBase::improved(), k, 21, "improved rule base"),
        );
    }
    add(
        "surface_fig09",
        fuzzy::fig09(
            21,
            [
                "(a) traditional ΔKp rule base",
                "(b) improved ΔKp rule base",
            ],
        ),
    );

    // identify: a step response with eight instants.
    let n = 240;
    let resp = |phase: f64| -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64 * 0.005;
                if i < 8 {
                    0.0
                } else {
                    0.45 * (1.0 - (-t / 0.05).exp() * (25.0 * t + phase).cos())
                }
            })
            .collect()
    };
    let individual: Vec<Vec<f64>> = (0..8).map(|j| resp(j as f64 * 0.4)).collect();
    let sr = StepResponse {
        mean: resp(1.4),
        individual,
        instants_m: (0..8).map(|j| 340.0 + 1.0625 * j as f64).collect(),
        delay_samples: 8,
        sample_time_s: 0.005,
    };
    add(
        "identify_step_response",
        fuzzy::step_response(
            &sr,
            "Identified DMC step response: contact force per unit hinge-torque step",
        ),
    );

    // analyze on a small line (plant FRF with its phase panel; |S| in three panels).
    let mut s = small_scenario();
    s.control.controller = ControllerKind::Pid;
    let cfg = AnalysisConfig {
        positions: vec![Position::Support, Position::Quarter, Position::Mid],
        delays_ms: vec![0.0, 10.0, 20.0],
        points: 60,
        predict_sigma: false,
        simulate: false,
        ..AnalysisConfig::default()
    };
    let a = analyze(&s, &cfg).expect("analysis of the small line");
    add("analyze_plant_frf", figures::analysis::plant(&a));
    add(
        "analyze_sensitivity",
        figures::analysis::sensitivity(
            &a,
            "Sensitivity |S| = |1/(1 + L)| of pid for total delays τ = τs + τa",
        ),
    );

    // beyond: σ against delay with values far above the rest and runs without a value.
    let ctrl = [
        "none",
        "pid",
        "fuzzy-pid",
        "improved-fuzzy-pid",
        "dmc-fuzzy-pid",
        "tuned-pid",
        "repetitive",
        "ilc",
    ];
    let curves: Vec<(String, beyond::Points)> = ctrl
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let pts = [0.0, 10.0, 20.0, 30.0]
                .iter()
                .map(|&d| {
                    let v = match (i, d as i32) {
                        (0, _) => Ok(8.96),
                        (1..=3, 20 | 30) => Err("diverged".to_string()),
                        (1..=3, 10) => Ok(308.8),
                        (4, 30) => Err("contact-loss".to_string()),
                        (7, _) => Ok(2.1),
                        _ => Ok(10.0 + i as f64 + d / 10.0),
                    };
                    (d, v)
                })
                .collect();
            (c.to_string(), pts)
        })
        .collect();
    add(
        "beyond_sigma_both",
        beyond::sigma_vs_delay(
            "σ of the 20 Hz contact force against the both delay (torque limit 200 N m)",
            "delay of the sensor and of the actuator, each (ms)",
            curves,
            Some(8.96),
        ),
    );
    let marks = figures::line_marks_from_scenario(&small_scenario());
    let (w0, _) = small_scenario().stats_window_m();
    // A run that lost contact (its 20 Hz force dips below 0 N), and one that did not complete.
    let mut traces: Vec<(String, beyond::TraceCurve)> = ctrl[..5]
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let pts = (0..2000)
                .map(|k| {
                    let x = w0 - 8.5 + k as f64 * 0.02;
                    (
                        x,
                        108.8 + (5.0 + 30.0 * i as f64) * (x * 0.74 + i as f64).sin(),
                    )
                })
                .collect();
            let name = if i == 4 {
                format!("{c}: contact-loss")
            } else {
                c.to_string()
            };
            (name, Ok(pts))
        })
        .collect();
    traces.push(("ilc".into(), Err("diverged".into())));
    add(
        "beyond_traces_20_20",
        beyond::traces(
            "Contact force (20 Hz) at 20 ms sensor + 20 ms actuator delay",
            traces,
            Some(marks.clone()),
        ),
    );
    let trips: Vec<(f64, Result<f64, String>)> = (0..21)
        .map(|t| {
            (
                t as f64,
                if t == 7 {
                    Err("diverged".to_string())
                } else {
                    Ok(2.0 + 7.0 * (-(t as f64) / 2.0).exp())
                },
            )
        })
        .collect();
    add(
        "beyond_learning_curve",
        beyond::learning_curve(
            "ILC learning curve at 20 ms + 20 ms delay: σ of the statistics window per trip",
            trips,
            8.96,
        ),
    );

    // plot --sweep: a sweep where most controlled runs have no σ.
    let mut rows = vec![sweep_row(
        ControllerKind::None,
        DelayMode::None,
        0.0,
        Ok(13.09),
    )];
    for c in [
        ControllerKind::Pid,
        ControllerKind::FuzzyPid,
        ControllerKind::DmcFuzzyPid,
    ] {
        rows.push(sweep_row(
            c,
            DelayMode::None,
            0.0,
            if c == ControllerKind::Pid {
                Ok(434.0)
            } else {
                Err(Verdict::Growing)
            },
        ));
        for m in DelayMode::MODES {
            for d in [5.0, 10.0, 15.0, 20.0] {
                let v = if c == ControllerKind::Pid && d < 12.0 {
                    Ok(400.0 - d)
                } else if d < 12.0 {
                    Err(Verdict::ContactLoss)
                } else if c == ControllerKind::DmcFuzzyPid && d > 18.0 {
                    Err(Verdict::Invalid)
                } else {
                    Err(Verdict::Diverged)
                };
                rows.push(sweep_row(c, m, d, v));
            }
        }
    }
    add("plot_sigma_vs_delay", sweep::sigma_vs_delay(&rows));
    // plot --trace, against position (with the line) and against time.
    let x: Vec<f64> = (0..3000).map(|k| 17.0 + k as f64 * 0.03).collect();
    let f1: Vec<f64> = x.iter().map(|x| 108.8 + 12.0 * (x * 0.7).sin()).collect();
    let f2: Vec<f64> = x
        .iter()
        .map(|x| 108.8 + 900.0 * (x * 0.2).sin().powi(9))
        .collect();
    add(
        "plot_traces_position",
        sweep::traces(
            "position_m",
            "contact_force_filtered_n",
            vec![
                ("run1".into(), x.clone(), f1.clone()),
                ("a-run-with-a-long-directory-name".into(), x.clone(), f2),
            ],
            Some(marks.clone()),
        ),
    );
    // pcsim run's force span by span: uncovered spans before the start, a span with a far
    // larger σ, uplift at the supports (traced) or none (--trace none), a run not `ok`.
    let rows: Vec<pcs_sim::metrics::SpanStats> = (0..12)
        .map(|k| {
            let covered = k >= 2;
            let nan = f64::NAN;
            pcs_sim::metrics::SpanStats {
                span: k,
                start_m: k as f64 * 8.5,
                length_m: 8.5,
                in_window: (4..10).contains(&k),
                samples: if covered { 306 } else { 0 },
                mean_n: if covered { 108.0 + k as f64 } else { nan },
                std_n: if covered {
                    12.0 + if k == 7 { 80.0 } else { k as f64 }
                } else {
                    nan
                },
                max_n: if covered {
                    150.0 + 10.0 * k as f64
                } else {
                    nan
                },
                min_n: if covered { 70.0 - 5.0 * k as f64 } else { nan },
                uplift_mm: if k >= 3 { 0.1 * (k as f64).sin() } else { nan },
            }
        })
        .collect();
    add(
        "run_spans",
        figures::line::spans(&rows, marks.clone(), "ok", None),
    );
    add(
        "run_spans_untraced_contact_loss",
        figures::line::spans(
            &rows,
            marks,
            "contact-loss",
            Some("no trace recorded (--trace none)"),
        ),
    );
    let t: Vec<f64> = x.iter().map(|x| (x - 17.0) / 55.6).collect();
    add(
        "plot_traces_time",
        sweep::traces(
            "time_s",
            "control_torque_nm",
            vec![("run1".into(), t, f1)],
            None,
        ),
    );
    v
}

fn width(svg: &str) -> f64 {
    root_attr(svg, "width").expect("a width")
}

#[test]
fn every_figure_type_keeps_its_text_inside_and_fits_the_report() {
    let figs = all_figures();
    assert_eq!(figs.len(), 19);
    let mut bad = Vec::new();
    for (name, svg) in &figs {
        match text_overflows(svg) {
            Ok(o) if o.is_empty() => {}
            Ok(o) => bad.push(format!("{name}:\n{}", describe(&o))),
            Err(e) => bad.push(format!("{name}: not readable by the check: {e}")),
        }
        // Nor do two labels run into each other.
        for (a, b) in text_overlaps(svg, 1.0).unwrap() {
            bad.push(format!("{name}: {:?} overlaps {:?}", a.text, b.text));
        }
        assert!(
            width(svg) <= REPORT_WIDTH,
            "{name} is {} px wide",
            width(svg)
        );
    }
    assert!(
        bad.is_empty(),
        "text outside the drawing:\n{}",
        bad.join("\n")
    );
    // Points without a value are marked, with their reasons in the legend.
    let get = |n: &str| &figs.iter().find(|f| f.0 == n).unwrap().1;
    assert!(get("beyond_sigma_both.svg").contains(">no value: diverged</text>"));
    assert!(get("beyond_sigma_both.svg").contains(">no value: contact-loss</text>"));
    assert!(get("plot_sigma_vs_delay.svg").contains(">no value: diverged</text>"));
    // The capped σ axis writes the values beyond it.
    assert!(get("beyond_sigma_both.svg").contains(">309</text>"));
    // Axis labels are words with units, not column names.
    assert!(
        get("plot_traces_position.svg").contains(">contact force Fc, 20 Hz low-pass (N)</text>")
    );
    assert!(!get("plot_traces_time.svg").contains(">control_torque_nm<"));
    // The phase panel has readable ticks every 90°.
    for t in ["\u{2212}180", "\u{2212}90", ">0<", ">90<", ">180<"] {
        assert!(get("analyze_plant_frf.svg").contains(t), "phase tick {t}");
    }
    // The force span by span: a run not `ok` says so, no trace says there is no uplift.
    assert!(get("run_spans_untraced_contact_loss.svg").contains("σ (run contact-loss)"));
    assert!(get("run_spans_untraced_contact_loss.svg").contains("no trace recorded"));
    assert!(get("run_spans.svg").contains(">uplift as the pantograph passes</text>"));
    // Force against position: supports, joints, window.
    assert!(get("plot_traces_position.svg").contains(">busbar joint</text>"));
    assert!(get("beyond_traces_20_20.svg").contains(">outside the statistics window</text>"));
}

#[test]
fn every_figure_type_keeps_its_text_inside_in_chromium() {
    let dir = scratch("all");
    let figs = dir.join("figs");
    std::fs::create_dir_all(&figs).unwrap();
    for (name, svg) in all_figures() {
        std::fs::write(figs.join(name), svg).unwrap();
    }
    let dump = dir.join("dump.tsv");
    if let Some((code, text)) = common::check_report(&figs, Some(&dump)) {
        assert_eq!(code, 0, "check-report failed:\n{text}");
        assert!(text.contains("text element(s) inside their SVG"), "{text}");
        // The width estimate the layout and the browser-free check use is never below the
        // length Chromium renders, for any text of any figure.
        let rows = std::fs::read_to_string(&dump).unwrap();
        let mut n = 0;
        let mut lowest = f64::INFINITY;
        for line in rows.lines() {
            let f: Vec<&str> = line.split('\t').collect();
            assert_eq!(f.len(), 6, "{line}");
            let t = f[1]
                .replace("&lt;", "<")
                .replace("&gt;", ">")
                .replace("&quot;", "\"")
                .replace("&amp;", "&");
            let rendered: f64 = f[2].parse().unwrap();
            let size: f64 = f[4].trim_end_matches("px").parse().unwrap();
            let est = text_width(&t, size, f[5] == "700" || f[5] == "bold");
            assert!(
                est >= rendered,
                "{}: {t:?} rendered {rendered} px, estimated {est}",
                f[0]
            );
            if rendered > 0.0 {
                lowest = lowest.min(est / rendered);
            }
            n += 1;
        }
        assert!(n > 300, "{n} text elements");
        eprintln!("{n} text elements: estimate / rendered length ≥ {lowest:.4}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two figures with text outside: a label past the right edge of a plain SVG, and a label that
/// leaves its own panel inside a composite (where the outer SVG would still hold it, but the
/// panel clips it).
fn broken_figures() -> Vec<(String, String)> {
    let mut a = Svg::new(300.0, 120.0);
    a.text(&Text::new(20.0, 40.0, "inside"));
    a.text(&Text::new(250.0, 80.0, "a legend entry past the edge").size(12.0));
    let mut p = Svg::new(200.0, 120.0);
    p.text(&Text::new(150.0, 60.0, "leaves its panel").size(12.0));
    let q = Svg::new(200.0, 120.0).finish();
    vec![
        ("past_the_edge.svg".into(), a.finish()),
        (
            "out_of_its_panel.svg".into(),
            side_by_side(&[p.finish(), q]),
        ),
    ]
}

#[test]
fn both_checks_fail_on_text_outside_its_box() {
    let broken = broken_figures();
    for (name, svg) in &broken {
        let o = text_overflows(svg).unwrap();
        assert_eq!(o.len(), 1, "{name}: {}", describe(&o));
    }
    let dir = scratch("broken");
    for (name, svg) in &broken {
        std::fs::write(dir.join(name), svg).unwrap();
    }
    if let Some((code, text)) = common::check_report(&dir, None) {
        assert_eq!(code, 1, "check-report passed a broken figure:\n{text}");
        assert!(
            text.contains("OUTSIDE past_the_edge.svg: \"a legend entry past the edge\""),
            "{text}"
        );
        assert!(
            text.contains("OUTSIDE out_of_its_panel.svg: \"leaves its panel\""),
            "{text}"
        );
        assert!(!text.contains("\"inside\""), "{text}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
