//! `pcsim readings`: the paper's study over a grid of readings (hypotheses about what the
//! paper did not say), [`pcs_sim::readings`]. Writes `readings.csv`, `readings.svg`,
//! `report.md` and the best reading as `best-reading.toml`.

use crate::charts::{LinePlot, Panel, Series, Style, PALETTE};
use crate::common::CliError;
use crate::io::{self, format_float, FloatFormat};
use clap::Args;
use pcs_sim::readings::{self, Reading, ReadingResult, ReadingsGrid, Window, PAPER_CELLS};
use pcs_sim::scenario::{DelayStart, Scenario};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `pcsim readings`.
#[derive(Debug, Args)]
pub struct ReadingsArgs {
    /// Output directory.
    #[arg(long, default_value = "out/readings")]
    pub out: PathBuf,
    /// Quicker: 24 readings (multibody and DSA250, hinge and head, gains 0.01, 0.1, 1, both
    /// delay-line starts, the steady window) and a stage 2 of 8 around the 2 best, instead of
    /// the full grid and a stage 2 of 32 around the 4 best.
    #[arg(long)]
    pub quick: bool,
    /// The plant whose line and numerics every reading shares (`--scenario`, `--set`); each
    /// reading sets where the control acts, the gain factor, the pantograph, the delay-line
    /// start and the window.
    #[command(flatten)]
    pub study: crate::commands::reproduce::StudyScenarioArgs,
    /// Run only the first N readings of the grid, without stage 2 (a look before the whole
    /// search).
    #[arg(long, value_name = "N")]
    pub limit: Option<usize>,
    /// Worker threads (results are identical whatever the number).
    #[arg(long, default_value_t = std::thread::available_parallelism().map_or(1, |n| n.get()))]
    pub jobs: usize,
}

const CLAIM_IDS: [&str; 10] = ["C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8", "C9", "C10"];

fn cell_name(c: pcs_sim::scenario::ControllerKind) -> &'static str {
    use pcs_sim::scenario::ControllerKind as K;
    match c {
        K::Pid => "pid",
        K::ImprovedFuzzyPid => "improved_fuzzy_pid",
        K::DmcFuzzyPid => "dmc_fuzzy_pid",
        _ => "other",
    }
}

fn header() -> Vec<String> {
    let mut h: Vec<String> = [
        "reading",
        "pantograph",
        "acts_on",
        "gain_scale",
        "delay_start",
        "window",
        "status",
        "claims_held",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    h.extend(CLAIM_IDS.iter().map(|s| s.to_string()));
    h.push("table_rms_pct".into());
    h.push("table_cells".into());
    for (c, _) in PAPER_CELLS {
        h.push(format!("{}_change_20_20_pct", cell_name(c)));
    }
    h.push("central_result".into());
    h.push("sigma_none_n".into());
    h.push("ok_runs".into());
    h.push("runs".into());
    for c in [
        "stage",
        "sample_time_ms",
        "head_damping_n_s_per_m",
        "contact_damping_n_s_per_m",
        "mode_cutoff_hz",
    ] {
        h.push(c.into());
    }
    h
}

fn g(v: f64) -> String {
    format_float(v, FloatFormat::RoundTrip)
}

fn row(i: usize, r: &ReadingResult, base: &Scenario) -> Vec<String> {
    let rd = &r.reading;
    let s = rd.apply(base);
    let mut v = vec![
        i.to_string(),
        pcs_sim::scenario::enum_name(&rd.pantograph),
        rd.acts_on.name().to_string(),
        g(rd.gain_scale),
        rd.delay_start.name().to_string(),
        rd.window.name().to_string(),
    ];
    match &r.invalid {
        Some(e) => {
            v.push(format!("invalid: {e}"));
            v.push(String::new());
            v.extend(CLAIM_IDS.iter().map(|_| String::new()));
            v.extend(["", ""].iter().map(|s| s.to_string()));
            v.extend(PAPER_CELLS.iter().map(|_| String::new()));
            v.extend(["", "", "", ""].iter().map(|s| s.to_string()));
        }
        None => {
            v.push("ok".into());
            v.push(r.claims_held().to_string());
            for id in CLAIM_IDS {
                let c = r.claims.iter().find(|c| c.id == id);
                v.push(match c {
                    Some(c) if c.holds => "holds".into(),
                    Some(_) => "fails".into(),
                    None => String::new(),
                });
            }
            let (rms, n) = r.table_rms_pct();
            v.push(if n > 0 { g(rms) } else { String::new() });
            v.push(n.to_string());
            for (val, verdict) in &r.cells {
                v.push(if val.is_finite() {
                    g(*val)
                } else {
                    verdict.clone()
                });
            }
            v.push(r.central_result().to_string());
            v.push(g(r.sigma_none_n));
            v.push(r.ok_runs.0.to_string());
            v.push(r.ok_runs.1.to_string());
        }
    }
    // The text-derived settings the reading ran with (the base scenario's unless stage 2 set
    // them).
    v.push(rd.stage.to_string());
    v.push(g(s.control.sample_time_ms));
    v.push(g(Reading::head_damping_of(&s)));
    v.push(g(s.contact.damping));
    v.push(g(s.solver.mode_cutoff_hz));
    v
}

/// The figure: claims held against the gain factor (log axis), one panel per pantograph, one
/// curve per point of action (colour) and delay-line start (solid: static, dashed: zero), in
/// the steady window (the whole-run window is in the table).
fn figure(results: &[ReadingResult]) -> String {
    let steady: Vec<&ReadingResult> = results
        .iter()
        .filter(|r| r.reading.window == Window::Steady && r.reading.stage == 1)
        .collect();
    let mut pantographs = Vec::new();
    for r in &steady {
        if !pantographs.contains(&r.reading.pantograph) {
            pantographs.push(r.reading.pantograph);
        }
    }
    let panel = |p: pcs_sim::scenario::PantographPreset| {
        let mut panel = Panel::new(format!("{}: claims held", pcs_sim::scenario::enum_name(&p)))
            .y_range(0.0, 10.0)
            .y_step(2.0);
        for (k, acts_on) in pcs_sim::scenario::ActsOn::ALL.iter().enumerate() {
            for start in DelayStart::ALL {
                let rs: Vec<&&ReadingResult> = steady
                    .iter()
                    .filter(|r| {
                        r.reading.pantograph == p
                            && r.reading.acts_on == *acts_on
                            && r.reading.delay_start == start
                    })
                    .collect();
                if rs.is_empty() || rs.iter().all(|r| r.invalid.is_some()) {
                    continue;
                }
                let mut s = Series::new(
                    format!("{}, {} start", acts_on.name(), start.name()),
                    rs.iter()
                        .filter(|r| r.invalid.is_none())
                        .map(|r| (r.reading.gain_scale, r.claims_held() as f64))
                        .collect(),
                )
                .style(Style::LineMarkers)
                .color(PALETTE[k % PALETTE.len()]);
                if start == DelayStart::Zero {
                    s = s.dashed();
                }
                panel = panel.series(s);
            }
        }
        panel
    };
    let n = pantographs.len().max(1);
    let mut plot = LinePlot::new(
        "Claims of the paper that hold, per reading (steady window)",
        "gain factor on the paper's controller outputs (log scale)",
        "",
    )
    .x_log()
    .size(860.0, 120.0 + 150.0 * n as f64);
    plot.main_fraction = 1.0 / n as f64;
    if let Some((first, rest)) = pantographs.split_first() {
        plot.main = panel(*first);
        for p in rest {
            plot = plot.lower_panel(panel(*p));
        }
    }
    plot.render()
}

/// A reading's distance from the paper's tables: the RMS of the σ change against the paper's
/// over the cells whose run is ok (pp) and their number, or that none is.
fn distance_text(r: &ReadingResult) -> String {
    let (rms, n) = r.table_rms_pct();
    if n > 0 {
        format!("{rms:.2} ({n})")
    } else {
        "no ok cell".into()
    }
}

fn claims_text(r: &ReadingResult) -> String {
    let held: Vec<&str> = r
        .claims
        .iter()
        .filter(|c| c.holds)
        .map(|c| c.id.as_str())
        .collect();
    if held.is_empty() {
        "none".into()
    } else {
        held.join(", ")
    }
}

fn cells_text(r: &ReadingResult) -> String {
    r.cells
        .iter()
        .zip(PAPER_CELLS.iter())
        .map(|((v, verdict), (c, p))| {
            let name = match c {
                pcs_sim::scenario::ControllerKind::Pid => "PID",
                pcs_sim::scenario::ControllerKind::ImprovedFuzzyPid => "improved fuzzy PID",
                _ => "DMC-Fuzzy-PID",
            };
            if v.is_finite() {
                format!("{name} {v:+.2} % (paper {p:+.2} %)")
            } else {
                format!("{name} {verdict} (paper {p:+.2} %)")
            }
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn report(
    results: &[ReadingResult],
    order: &[usize],
    quick: bool,
    command: &str,
    wall_s: f64,
) -> String {
    let mut m = String::new();
    let valid: Vec<&ReadingResult> = results.iter().filter(|r| r.invalid.is_none()).collect();
    let _ = writeln!(
        m,
        "# Readings of the paper: which plant would make its claims hold\n"
    );
    let _ = writeln!(
        m,
        "Written by `{command}`. Every reading is a hypothesis about what the paper did not say, \
         not a finding about the paper: where the control acts, the units of its gains (a factor \
         on every controller output), the pantograph, how the delay lines start (the static \
         state, or zero signals as a Simulink Transport Delay starts) and the statistics window \
         (steady running, or the whole run from the pantograph's start). Under each, the paper's \
         study runs with its controllers, gains and full delay grid, through the same code as \
         `pcsim reproduce`, and the ten claims are judged by the same criteria. Nothing is tuned \
         per claim. The default study stays the documented plant.\n"
    );
    let _ = writeln!(
        m,
        "{} readings{}, {} of them runnable ({} the plant cannot take, e.g. a point of action a \
         pantograph does not have); {:.1} s wall.\n",
        results.len(),
        if quick { " (quick grid)" } else { "" },
        valid.len(),
        results.len() - valid.len(),
        wall_s
    );
    let _ = writeln!(
        m,
        "Distance to the paper: the RMS of (measured − paper) σ change at 20 ms sensor + 20 ms \
         actuator delay over the cells the paper's text quotes (PID +18.42 %, improved fuzzy PID \
         +1.84 %, DMC-Fuzzy-PID −29.49 %; its Tables 2–4 are images without text), over the cells \
         whose run is ok.\n"
    );
    let _ = writeln!(m, "## The best readings\n");
    let _ = writeln!(
        m,
        "| rank | reading | claims held | which | distance (pp, cells) | at 20 + 20 ms |\n| --- | --- | --- | --- | --- | --- |"
    );
    for (k, &i) in order.iter().take(10).enumerate() {
        let r = &results[i];
        if r.invalid.is_some() {
            continue;
        }
        let d = distance_text(r);
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} |",
            k + 1,
            r.reading.label(),
            r.claims_held(),
            claims_text(r),
            d,
            cells_text(r)
        );
    }
    let _ = writeln!(m);
    let second: Vec<&ReadingResult> = results.iter().filter(|r| r.reading.stage == 2).collect();
    if !second.is_empty() {
        let _ = writeln!(
            m,
            "## Stage 2: settings the paper's text leaves open
"
        );
        let _ = writeln!(
            m,
            "The controller's sample time, the pan-head damping, the contact damping c_c of Eq. 3 \
             and the modal truncation NM of Eq. 2, each changed alone around the best readings of \
             stage 1 (a rule fixed before any result, not tuned per claim).\n\n\
             | reading | claims held | which | distance (pp, cells) | at 20 + 20 ms |\n\
             | --- | --- | --- | --- | --- |"
        );
        for r in &second {
            match &r.invalid {
                Some(e) => {
                    let _ = writeln!(
                        m,
                        "| {} | — | not runnable: {} | — | — |",
                        r.reading.label(),
                        e.replace('|', "/")
                    );
                }
                None => {
                    let d = distance_text(r);
                    let _ = writeln!(
                        m,
                        "| {} | {} | {} | {} | {} |",
                        r.reading.label(),
                        r.claims_held(),
                        claims_text(r),
                        d,
                        cells_text(r)
                    );
                }
            }
        }
        let _ = writeln!(m);
    }
    // What no reading reproduces.
    let never: Vec<&str> = CLAIM_IDS
        .iter()
        .copied()
        .filter(|id| {
            !valid
                .iter()
                .any(|r| r.claims.iter().any(|c| c.id == *id && c.holds))
        })
        .collect();
    let _ = writeln!(m, "## What no reading reproduces\n");
    if never.is_empty() {
        let _ = writeln!(m, "Every claim holds in at least one reading.\n");
    } else {
        let _ = writeln!(m, "Claims that hold in no reading: {}.\n", never.join(", "));
    }
    let central: Vec<&&ReadingResult> = valid.iter().filter(|r| r.central_result()).collect();
    let _ = writeln!(m, "## The paper's central result\n");
    if central.is_empty() {
        let closest = valid
            .iter()
            .filter(|r| r.cells.get(2).is_some_and(|c| c.0.is_finite()))
            .min_by(|a, b| a.cells[2].0.total_cmp(&b.cells[2].0));
        let _ = writeln!(
            m,
            "No reading reproduces it (DMC-Fuzzy-PID lowering σ by at least 20 % at 20 + 20 ms \
             while PID raises it, both runs ok; the paper: −29.49 % and +18.42 %)."
        );
        match closest {
            Some(r) => {
                let _ = writeln!(
                    m,
                    "Closest, by the largest reduction DMC-Fuzzy-PID reaches at 20 + 20 ms: {} — {}.\n",
                    r.reading.label(),
                    cells_text(r)
                );
            }
            None => {
                let _ = writeln!(
                    m,
                    "In no reading does DMC-Fuzzy-PID complete an ok run at 20 + 20 ms.\n"
                );
            }
        }
    } else {
        let _ = writeln!(
            m,
            "{} reading(s) reproduce it (DMC-Fuzzy-PID lowering σ by at least 20 % at 20 + 20 ms \
             while PID raises it, both runs ok):\n",
            central.len()
        );
        for r in central.iter().take(10) {
            let _ = writeln!(m, "* {}: {}", r.reading.label(), cells_text(r));
        }
        let _ = writeln!(m);
    }
    let _ = writeln!(
        m,
        "## Files\n\n* `readings.csv`: one row per reading (its settings, `status`, \
         `claims_held`, the ten verdicts, `table_rms_pct` and `table_cells`, the three σ \
         changes at 20 + 20 ms or the run's verdict, `central_result`, the uncontrolled σ, how \
         many of the reading's runs are ok, then the stage and the sample time, pan-head \
         damping, contact damping and mode cutoff the reading ran with).\n* `readings.svg`: claims held against the gain \
         factor.\n* `best-reading.toml`: the best reading as a complete scenario; \
         `pcsim reproduce --scenario best-reading.toml` redoes the whole study, report and \
         figures included, under it."
    );
    m
}

fn fail(e: impl std::fmt::Display) -> CliError {
    CliError::Other(anyhow::anyhow!("{e}"))
}

/// `pcsim readings`.
pub fn readings(args: &ReadingsArgs) -> Result<(), CliError> {
    let t0 = Instant::now();
    let base: Scenario = args.study.load()?;
    let grid = if args.quick {
        ReadingsGrid::quick()
    } else {
        ReadingsGrid::full()
    };
    let mut list: Vec<Reading> = grid.readings();
    if let Some(n) = args.limit {
        if n == 0 {
            return Err(CliError::Input(format!(
                "--limit {n}: must be 1 or more (the grid has {} readings)",
                list.len()
            )));
        }
        list.truncate(n);
    }
    // The output directory first: an --out that cannot be made is said before the runs.
    let out =
        io::OutputDir::new(&args.out).map_err(|e| fail(format!("{}: {e}", args.out.display())))?;
    let total = list.len();
    eprintln!(
        "pcsim readings: {total} readings × the paper's study (77 runs each) on {} threads",
        args.jobs
    );
    let progress = |done: usize, total: usize| {
        if done.is_multiple_of(10) || done == total {
            eprintln!("  {done}/{total} readings");
        }
    };
    let mut results =
        readings::run_readings(&base, &list, args.jobs, &progress).map_err(CliError::from)?;
    // Stage 2: the settings the paper's text implies but does not give, one at a time around
    // the best readings of stage 1 (a rule fixed in advance; not with --limit).
    if args.limit.is_none() {
        let axes = if args.quick {
            readings::TextAxes::quick()
        } else {
            readings::TextAxes::full()
        };
        let second = readings::stage_two(&results, &axes);
        eprintln!(
            "pcsim readings: stage 2, {} readings around the {} best of stage 1",
            second.len(),
            axes.from_best
        );
        results.extend(
            readings::run_readings(&base, &second, args.jobs, &progress).map_err(CliError::from)?,
        );
    }
    let total = results.len();
    let mut order: Vec<usize> = (0..results.len())
        .filter(|&i| results[i].invalid.is_none())
        .collect();
    order.sort_by_key(|&i| (results[i].rank_key(), i));
    let wall_s = t0.elapsed().as_secs_f64();

    let h = header();
    let hr: Vec<&str> = h.iter().map(|s| s.as_str()).collect();
    let rows: Vec<Vec<String>> = results
        .iter()
        .enumerate()
        .map(|(i, r)| row(i, r, &base))
        .collect();
    let csv = out.path("readings.csv").map_err(fail)?;
    io::write_csv_records(&csv, &hr, &rows).map_err(fail)?;
    out.write("readings.svg", figure(&results).as_bytes())
        .map_err(fail)?;
    let mut command = String::from("pcsim readings");
    if args.quick {
        command.push_str(" --quick");
    }
    if let Some(n) = args.limit {
        command.push_str(&format!(" --limit {n}"));
    }
    command.push_str(&args.study.command_line());
    out.write(
        "report.md",
        report(&results, &order, args.quick, &command, wall_s).as_bytes(),
    )
    .map_err(fail)?;
    if let Some(&best) = order.first() {
        let s = results[best].reading.apply(&base);
        let mut text = format!(
            "# The best reading of `{command}`: {}.\n# A hypothesis about the paper, not a \
             documented plant. Redo the study: pcsim reproduce --scenario best-reading.toml\n\n",
            results[best].reading.label()
        );
        text.push_str(&toml::to_string(&s).map_err(|e| fail(format!("best-reading.toml: {e}")))?);
        // What is written must load back as the same scenario.
        let back = Scenario::from_toml_str(&text)
            .map_err(|e| fail(format!("best-reading.toml does not load back: {e}")))?;
        if back != s {
            return Err(fail(
                "best-reading.toml does not load back as the same scenario",
            ));
        }
        out.write("best-reading.toml", text.as_bytes())
            .map_err(fail)?;
    }

    let valid = results.iter().filter(|r| r.invalid.is_none()).count();
    println!(
        "pcsim readings: {total} readings ({valid} runnable) in {wall_s:.1} s; claims held by \
         the best: {}",
        order
            .first()
            .map_or("none runnable".to_string(), |&i| results[i]
                .claims_held()
                .to_string())
    );
    for &i in order.iter().take(5) {
        let r = &results[i];
        let (rms, n) = r.table_rms_pct();
        println!(
            "  {} claims ({}), distance {} — {}",
            r.claims_held(),
            claims_text(r),
            if n > 0 {
                format!("{rms:.2} pp over {n} cells")
            } else {
                "no ok cell".into()
            },
            r.reading.label()
        );
    }
    let central = results.iter().filter(|r| r.central_result()).count();
    println!(
        "  the paper's central result (DMC-Fuzzy-PID ≤ −20 % while PID > 0 at 20 + 20 ms): {}",
        if central == 0 {
            "reproduced by no reading".to_string()
        } else {
            format!("reproduced by {central} reading(s)")
        }
    );
    println!("  wrote {}", args.out.display());
    Ok(())
}
