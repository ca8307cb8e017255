//! Command-line interface. Exit codes: 0 success (a run that completed with a verdict other
//! than `ok` included: it is warned about and written), 1 I/O or internal failure, 2 bad input
//! (a malformed or inconsistent scenario, a bad option), 3 a run stopped by a numerical failure,
//! 4 a run stopped because the loop drove the pantograph onto its stop (a physical event), 130
//! stopped by Ctrl-C (a sweep keeps every finished case; `--resume` completes it).

//!
//! This module parses the command line and dispatches to [`crate::commands`]; it holds the
//! short commands (`run`, `identify`, `surface`) itself. What both sides use (the error, the
//! scenario options, a run's summary and its files) is in [`crate::common`].

use crate::common::{
    summary, write_spans_csv, write_trace_as, CliError, ScenarioArgs, TraceSummary,
};
use crate::formats::Format;
use crate::io::{self, FloatFormat};
use anyhow::Context;
use clap::{Parser, Subcommand};
use pcs_sim::run::{self, Recording};
use pcs_sim::scenario::Scenario;
use pcs_sim::verdict::Verdict;
use pcs_sim::FailureKind;
use std::path::{Path, PathBuf};

/// pcsim: pantograph–rigid-catenary simulator and contact-force control workbench.
#[derive(Debug, Parser)]
#[command(
    name = "pcsim",
    version,
    about,
    long_about = None,
    after_help = "Exit codes: 0 success (a completed run whose verdict is not ok is warned about); \
                  1 I/O or internal failure; 2 bad input; 3 a run stopped by a numerical failure; \
                  4 a run stopped because the loop drove the pantograph onto its stop (a physical \
                  event); 130 stopped by Ctrl-C. Outputs and verdicts: docs/outputs.md."
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// How `pcsim run` writes its trace.
#[derive(Debug, Clone, clap::Args)]
pub struct TraceArgs {
    /// Trace file formats: `none` (summary.json only; the run records only what its statistics
    /// need), or a comma-separated list of `csv` (trace.csv), `npz` (trace.npz, NumPy) and
    /// `mat` (trace.mat, MATLAB). summary.json is always written.
    #[arg(long = "trace", value_name = "FORMATS", default_value = "csv")]
    pub formats: String,
    /// Record every N-th plant step in the trace (the same as `--set output.trace_every=N`).
    #[arg(long = "trace-every", value_name = "N")]
    pub every: Option<u32>,
}

impl TraceArgs {
    /// The formats to write (empty for `none`).
    pub fn formats(&self) -> Result<Vec<Format>, CliError> {
        Format::parse_list("--trace", &self.formats, true).map_err(CliError::Input)
    }

    /// The scenario options with `--trace-every` added as the last override. Refused when the
    /// same key is also given with `--set` (at another value), or when no trace is written.
    pub fn scenario_args(
        &self,
        args: &ScenarioArgs,
        formats: &[Format],
    ) -> Result<ScenarioArgs, CliError> {
        let Some(n) = self.every else {
            return Ok(args.clone());
        };
        if formats.is_empty() {
            return Err(CliError::Input(format!(
                "--trace-every {n} has no effect with --trace none: no trace is written; drop one of them"
            )));
        }
        for a in &args.set {
            if let Ok((k, v)) = pcs_sim::scenario::parse_set(a) {
                if k == "output.trace_every" && v.trim() != n.to_string() {
                    return Err(CliError::Input(format!(
                        "--trace-every {n} contradicts --set output.trace_every={}; give one of them",
                        v.trim()
                    )));
                }
            }
        }
        let mut out = args.clone();
        out.set.push(format!("output.trace_every={n}"));
        Ok(out)
    }
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one scenario: print a summary and write summary.json and the trace (trace.csv by
    /// default; see --trace).
    Run {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Output directory.
        #[arg(long, default_value = "out/run")]
        out: PathBuf,
        #[command(flatten)]
        trace: TraceArgs,
    },
    /// Identify the DMC step-response model of a scenario's plant; write the responses as CSV
    /// and SVG.
    Identify {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Output directory.
        #[arg(long, default_value = "out/identify")]
        out: PathBuf,
    },
    /// The paper's whole study: figures, tables, claims and the report (docs/reproduce.md).
    Reproduce(crate::commands::reproduce::ReproduceArgs),
    /// Which plant would make the paper's claims hold: the study over a grid of readings
    /// (hypotheses about what the paper did not say).
    Readings(crate::commands::readings::ReadingsArgs),
    /// Linear analysis: plant FRF, |S| per delay, margins, stability, predicted σ.
    Analyze(crate::commands::analyze::AnalyzeArgs),
    /// Beyond the paper: tuned-PID baselines, the online repetitive controller, the
    /// trip-learning repetitive controller held out, robustness (docs/beyond.md).
    Beyond(crate::commands::beyond::BeyondArgs),
    /// Figures from a sweep's results.csv (σ against delay) or from run traces.
    Plot(crate::commands::plot::PlotArgs),
    /// Run a sweep: controllers × delay modes × delays in parallel (docs/sweeps.md).
    Sweep(crate::commands::sweep::SweepArgs),
    /// Merge sweep shard directories into one results.csv.
    Merge(crate::commands::sweep::MergeArgs),
    /// Write the plant (with its sensor and actuator delays) as an FMI 2.0 Co-Simulation FMU
    /// for an external controller (docs/fmu.md).
    Fmu(crate::commands::fmu::FmuArgs),
    /// Measure the speed figures (time loop, modes, controller updates) in one process.
    Bench(crate::commands::bench::BenchArgs),
    /// Show or clear the cache of earlier commands' work (catenary modes, identified models,
    /// learned maps).
    Cache(crate::commands::cache::CacheArgs),
    /// Write the fuzzy rule surfaces (ΔKp, ΔKi, ΔKd over E × EC) of the traditional and the
    /// improved rule bases as CSV grids and SVG surfaces (the paper's Fig. 9).
    Surface {
        /// Grid points per axis over [−3, 3].
        #[arg(long, default_value_t = 61)]
        n: usize,
        /// Output directory.
        #[arg(long, default_value = "out/surface")]
        out: PathBuf,
    },
    /// Print the complete default scenario as commented TOML.
    Scenario,
    /// List the catenary and pantograph presets with their values and sources.
    Presets,
}

/// Entry point; returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    // Every command keeps the catenary modes it computes in the cache, and reads them there;
    // but the bench, whose own figures of the mode build are the eigen-solve's (its child
    // commands use the cache as the environment says).
    if !matches!(cli.command, Command::Bench(_)) {
        crate::commands::cache::use_for_modes();
    }
    let code = match dispatch(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.code()
        }
    };
    crate::commands::cache::print_mode_warnings();
    code
}

fn dispatch(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Run {
            scenario,
            out,
            trace,
        } => cmd_run(&scenario, &out, &trace),
        Command::Identify { scenario, out } => cmd_identify(&scenario, &out),
        Command::Reproduce(a) => crate::commands::reproduce::reproduce(&a),
        Command::Readings(a) => crate::commands::readings::readings(&a),
        Command::Analyze(a) => crate::commands::analyze::analyze(&a),
        Command::Beyond(a) => crate::commands::beyond::beyond(&a),
        Command::Plot(a) => crate::commands::plot::plot(&a),
        Command::Sweep(a) => crate::commands::sweep::sweep(&a),
        Command::Merge(a) => crate::commands::sweep::merge(&a),
        Command::Fmu(a) => crate::commands::fmu::fmu(&a),
        Command::Bench(args) => crate::commands::bench::bench(&args),
        Command::Cache(a) => crate::commands::cache::cache(&a),
        Command::Surface { n, out } => cmd_surface(n, &out),
        Command::Scenario => {
            print!("{}", Scenario::default().to_commented_toml());
            Ok(())
        }
        Command::Presets => {
            print!("{}", pcs_sim::scenario::presets_table());
            Ok(())
        }
    }
}

fn cmd_run(args: &ScenarioArgs, out: &Path, trace: &TraceArgs) -> Result<(), CliError> {
    let formats = trace.formats()?;
    let s = trace.scenario_args(args, &formats)?.load()?;
    // Without a trace file the run records only the force and position its statistics need.
    let recording = if formats.is_empty() {
        Recording::Minimal
    } else {
        Recording::Full
    };
    let t0 = std::time::Instant::now();
    let cat = pcs_sim::build::catenary(&s)?;
    let build_s = t0.elapsed().as_secs_f64();
    // A run that stops early keeps its output up to the failure (written below, then the exit
    // code says what stopped it).
    let r = run::attempt(&s, cat.clone(), recording, &run::Models::default())?;
    let total = t0.elapsed().as_secs_f64();
    io::ensure_dir(out).with_context(|| format!("creating {}", out.display()))?;
    let rows = r
        .trace
        .time_s
        .len()
        .min(r.trace.pantograph.contact_force_n.len());
    let ts = TraceSummary::new(&formats, rows, s.output.trace_every);
    let doc = summary(&s, &r, ts);
    // The trace files first, each atomically; summary.json last, so a summary always describes
    // trace files that are complete.
    let mut written = Vec::new();
    for &f in &formats {
        let p = write_trace_as(out, f, &doc, &r)
            .with_context(|| format!("writing {}", out.join(format!("trace.{f}")).display()))?;
        written.push(p);
    }
    // The force span by span along the line, and its figure.
    let p = out.join("spans.csv");
    write_spans_csv(&p, &r.spans).with_context(|| format!("writing {}", p.display()))?;
    let p = out.join("spans.svg");
    let svg = crate::figures::line::spans(
        &r.spans,
        crate::figures::line_marks(&cat, (r.stats.window_start_m, r.stats.window_end_m)),
        &r.assessment.verdict.to_string(),
        (recording != Recording::Full).then_some("no trace recorded (--trace none)"),
    );
    io::atomic_write(&p, svg.as_bytes()).with_context(|| format!("writing {}", p.display()))?;
    // Each trailing pantograph's force span by span: spans_2.csv, spans_3.csv, …
    for (i, pant) in r.pantographs.iter().enumerate().skip(1) {
        let p = out.join(format!("spans_{}.csv", i + 1));
        write_spans_csv(&p, &pant.spans).with_context(|| format!("writing {}", p.display()))?;
        let p = out.join(format!("spans_{}.svg", i + 1));
        let svg = crate::figures::line::spans(
            &pant.spans,
            crate::figures::line_marks(&cat, (r.stats.window_start_m, r.stats.window_end_m)),
            &pant.assessment.verdict.to_string(),
            Some("the uplift is the leading pantograph's (spans.svg)"),
        );
        io::atomic_write(&p, svg.as_bytes()).with_context(|| format!("writing {}", p.display()))?;
    }
    let mut sum = serde_json::to_value(&doc).context("serialising the summary")?;
    sum["total_wall_s"] = serde_json::json!(total);
    sum["mode_build_s"] = serde_json::json!(build_s);
    if cat.is_sectioned() {
        // Only for a line cut into sections (a one-section summary is unchanged).
        let (behind, ahead) = s.section_window();
        sum["sections"] = serde_json::json!({
            "sections": s.section_ends().len() + 1,
            "behind": behind,
            "ahead": ahead,
            "windows": cat.window_count(),
            "window_models": cat.window_models().len(),
        });
    }
    io::write_json(&out.join("summary.json"), &sum)
        .with_context(|| format!("writing {}", out.join("summary.json").display()))?;
    // A trace of an earlier run in another format would pass for this run's: remove it.
    for f in Format::ALL.into_iter().filter(|f| !formats.contains(f)) {
        let p = out.join(format!("trace.{f}"));
        if p.is_file() {
            std::fs::remove_file(&p)
                .with_context(|| format!("removing {} of an earlier run", p.display()))?;
            eprintln!(
                "note: removed {} of an earlier run (this run wrote {})",
                p.display(),
                if formats.is_empty() {
                    "no trace".to_string()
                } else {
                    doc.trace.files.join(", ")
                }
            );
        }
    }
    // The DMC model the run used, reusable as `control.dmc.step_response_csv`.
    if let Some(sr) = &r.step_response {
        let p = out.join("step_response.csv");
        io::atomic_write(&p, sr.to_csv().as_bytes())
            .with_context(|| format!("writing {}", p.display()))?;
    }
    // Learned line maps, reusable as `control.ilc.maps_csv`, and the trips that learned them.
    if let Some(l) = &r.learned {
        let p = out.join("line_maps.csv");
        io::atomic_write(&p, l.maps.to_csv().as_bytes())
            .with_context(|| format!("writing {}", p.display()))?;
        if !l.trips.is_empty() {
            let p = out.join("learning_trips.csv");
            io::atomic_write(&p, l.trips_csv().as_bytes())
                .with_context(|| format!("writing {}", p.display()))?;
        }
    }
    let st = &r.stats;
    let a = &r.assessment;
    println!(
        "pcsim run: {} on {}{} at {} km/h, controller {}",
        s.pantograph.preset.name(),
        s.catenary.preset.name(),
        if s.catenary.line_file.is_empty() {
            String::new()
        } else {
            format!(
                " (line file {}, {} spans, {} m)",
                s.catenary.line_file,
                s.catenary_values().spans,
                s.catenary_values().length_m()
            )
        },
        s.train.speed_kmh,
        s.control.controller.name()
    );
    let modes = if cat.is_sectioned() {
        format!(
            "{} modes per window ({} windows of {} sections, {} distinct models)",
            r.modes,
            cat.window_count(),
            s.section_window().0 + 1 + s.section_window().1,
            cat.window_models().len()
        )
    } else {
        format!("{} modes", r.modes)
    };
    println!("  window {:.1}–{:.1} m, {modes}, {} steps, {:.2} s simulated in {:.3} s (mode build {:.3} s, time loop {:.3} s)", st.window_start_m, st.window_end_m, r.steps, r.simulated_s, total, build_s, r.wall_s);
    println!("  verdict: {}", a.verdict);
    if let Some(f) = &r.failure {
        println!(
            "  the run stopped at t = {:.4} s, x = {:.2} m ({}); no statistics",
            f.time_s,
            f.position_m,
            match f.kind {
                FailureKind::EndStop => "the pantograph reached its stop",
                FailureKind::Numerical => "numerical failure",
            }
        );
    } else {
        // Numbers of a run whose verdict is not `ok` are printed, but marked. They are the
        // leading pantograph's, so they carry its own verdict (with several pantographs the
        // run's may be a trailing one's).
        let lead = leading_verdict(&r);
        let mark = if lead.is_ok() {
            String::new()
        } else {
            format!("   [{lead}]")
        };
        println!("  {:<28}{:>10}", "statistic", "value");
        for (name, v, unit) in [
            ("mean Fm", st.mean_n, "N"),
            ("σ (20 Hz)", st.std_n, "N"),
            ("σ (raw)", st.std_raw_n, "N"),
            ("statistical max Fm+3σ", st.stat_max_n, "N"),
            ("statistical min Fm−3σ", st.stat_min_n, "N"),
            ("actual max (20 Hz)", st.max_n, "N"),
            ("actual min (20 Hz)", st.min_n, "N"),
            ("loss of contact", st.contact_loss_pct, "%"),
            ("max uplift at a support", r.max_support_uplift_mm, "mm"),
        ] {
            println!("  {name:<28}{v:>10.3} {unit}{mark}");
        }
        println!(
            "  {:<28}{:>10.3}   (line without control {:.3}; limit {})",
            "growth ratio (last/first ⅓)",
            a.growth_ratio,
            a.reference_growth_ratio,
            a.limits.growth
        );
    }
    if !r.pantographs.is_empty() {
        println!(
            "  {} pantographs (the figures above are the leading one's, the verdict the run's):",
            r.pantographs.len()
        );
        println!(
            "  {:<4}{:>10}  {:<10}{:<20}{:>10}{:>10}{:>10}{:>9}  verdict",
            "#", "offset m", "preset", "controller", "mean N", "σ N", "min N", "loss %"
        );
        for (i, p) in r.pantographs.iter().enumerate() {
            let one = s.for_pantograph(i);
            println!(
                "  {:<4}{:>10.1}  {:<10}{:<20}{:>10.3}{:>10.3}{:>10.3}{:>9.3}  {}",
                i + 1,
                p.offset_m,
                one.pantograph.preset.name(),
                one.control.controller.name(),
                p.stats.mean_n,
                p.stats.std_n,
                p.stats.min_n,
                p.stats.contact_loss_pct,
                p.assessment.verdict
            );
        }
    }
    let traces: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    println!(
        "  wrote {}{}{}",
        out.join("summary.json").display(),
        if traces.is_empty() {
            " (no trace: --trace none)".to_string()
        } else {
            format!(" and {}", traces.join(", "))
        },
        if r.failure.is_some() && !traces.is_empty() {
            " (up to the failure)"
        } else {
            ""
        }
    );
    println!(
        "  wrote {} and {} (the contact force span by span along the line{})",
        out.join("spans.csv").display(),
        out.join("spans.svg").display(),
        if recording == Recording::Full {
            ""
        } else {
            "; no uplift without a trace"
        }
    );
    for k in 2..=r.pantographs.len() {
        println!(
            "  wrote {} and {} (pantograph {k}'s contact force span by span, by its own position)",
            out.join(format!("spans_{k}.csv")).display(),
            out.join(format!("spans_{k}.svg")).display(),
        );
    }
    if r.step_response.is_some() {
        println!(
            "  wrote {} (the DMC model; reuse it with --set control.dmc.step_response_csv=PATH)",
            out.join("step_response.csv").display()
        );
    }
    if let Some(l) = &r.learned {
        let bands: Vec<String> = l.maps.speeds_kmh().iter().map(|v| format!("{v}")).collect();
        if l.trips.is_empty() {
            println!(
                "  played the maps of {} (bands {} km/h)",
                s.control.ilc.maps_csv,
                bands.join(", ")
            );
        } else {
            let best: Vec<String> = l
                .best_per_band()
                .iter()
                .map(|(v, b, n)| format!("{v} km/h {b:.3} N (first trip, no map: {n:.3} N)"))
                .collect();
            let ramps = match l.maps.ramps() {
                Some(r) => {
                    let (name, m) = match (r.rising(), r.falling()) {
                        (Some(m), _) => ("rising", m),
                        (None, Some(m)) => ("falling", m),
                        (None, None) => ("", l.maps.as_ref()),
                    };
                    let starts: Vec<String> =
                        m.speeds_kmh().iter().map(|v| format!("{v}")).collect();
                    format!(
                        " and {} bands on {name} speed ramps at {} m/s² (start speeds {} km/h), played while the run's acceleration is at least half of it",
                        starts.len(),
                        r.accel_m_s2(),
                        starts.join(", ")
                    )
                }
                None => String::new(),
            };
            println!(
                "  learned {} trips in {} speed bands ({} km/h){ramps}, none at the run's speed; best learning trip per constant-speed band: {}",
                l.trips.len(),
                bands.len(),
                bands.join(", "),
                best.join("; ")
            );
            println!("  wrote {}", out.join("learning_trips.csv").display());
        }
        println!(
            "  wrote {} (the learned maps; reuse them with --set control.ilc.maps_csv=PATH){}",
            out.join("line_maps.csv").display(),
            if l.maps.ramps().is_some() {
                "; it holds the constant-speed bands only, not the ramp bands"
            } else {
                ""
            }
        );
    }
    match &r.failure {
        Some(f) => Err(match f.kind {
            FailureKind::EndStop => CliError::EndStop(f.message()),
            FailureKind::Numerical => CliError::Numerical(f.message()),
        }),
        None => {
            if a.verdict != Verdict::Ok {
                let which = if leading_verdict(&r).is_ok() {
                    "the leading pantograph's statistics above are valid, the statistics of the pantograph named are not a valid measurement of this configuration"
                } else {
                    "the statistics above are not a valid measurement of this configuration"
                };
                eprintln!(
                    "warning: verdict `{}`: {}. {}; {which}.",
                    a.verdict,
                    a.detail,
                    capitalise(a.verdict.meaning())
                );
            }
            Ok(())
        }
    }
}

/// The leading pantograph's own verdict: the run's with one pantograph.
fn leading_verdict(r: &pcs_sim::run::RunOutput) -> Verdict {
    r.pantographs
        .first()
        .map_or(r.assessment.verdict, |p| p.assessment.verdict)
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}

fn cmd_identify(args: &ScenarioArgs, out: &Path) -> Result<(), CliError> {
    let s = args.load()?;
    let cat = pcs_sim::build::catenary(&s)?;
    let plant = pcs_sim::build::plant(&s, cat)?;
    let sr = pcs_sim::identify::step_response(&s, &plant)?;
    io::ensure_dir(out).with_context(|| format!("creating {}", out.display()))?;
    let svg = crate::figures::fuzzy::step_response(
        &sr,
        "Identified DMC step response: contact force per unit hinge-torque step",
    );
    // The format `control.dmc.step_response_csv` reads (`pcs_sim::identify`).
    io::atomic_write(&out.join("step_response.csv"), sr.to_csv().as_bytes())?;
    io::atomic_write(&out.join("step_response.svg"), svg.as_bytes())?;
    let last = *sr.mean.last().unwrap_or(&0.0);
    println!(
        "identified {} samples (delay {} samples) from {} step instants; a_N = {:.4} N per N m; wrote {}",
        sr.mean.len(),
        sr.delay_samples,
        sr.instants_m.len(),
        last,
        out.display()
    );
    Ok(())
}

fn cmd_surface(n: usize, out: &Path) -> Result<(), CliError> {
    use pcs_control::fuzzy::{Defuzz, FuzzyScheduler, MembershipKind, RuleBase};
    if !(2..=401).contains(&n) {
        return Err(CliError::Input(format!(
            "--n = {n} is out of range: must be an integer in 2..=401"
        )));
    }
    io::ensure_dir(out).with_context(|| format!("creating {}", out.display()))?;
    for (name, rules) in [
        ("traditional", RuleBase::traditional()),
        ("improved", RuleBase::improved()),
    ] {
        let sched = FuzzyScheduler::new(rules, MembershipKind::LiuJinkun, Defuzz::Centroid101);
        let grids: Vec<Vec<(f64, f64, f64)>> = (0..3).map(|k| sched.surface(k, n)).collect();
        let rows = (0..n * n).map(|i| {
            vec![
                grids[0][i].0,
                grids[0][i].1,
                grids[0][i].2,
                grids[1][i].2,
                grids[2][i].2,
            ]
        });
        io::write_csv(
            &out.join(format!("surface_{name}.csv")),
            &["e", "ec", "dkp", "dki", "dkd"],
            rows,
            FloatFormat::Fixed(6),
        )?;
        for (k, g) in ["dkp", "dki", "dkd"].iter().enumerate() {
            let svg = crate::figures::fuzzy::rule_surface(
                rules,
                k,
                n.min(41),
                &format!("{name} rule base: {}", ["ΔKp", "ΔKi", "ΔKd"][k]),
            );
            io::atomic_write(&out.join(format!("surface_{name}_{g}.svg")), svg.as_bytes())?;
        }
    }
    let fig9 = crate::figures::fuzzy::fig09(
        n.min(41),
        [
            "(a) traditional ΔKp rule base",
            "(b) improved ΔKp rule base",
        ],
    );
    io::atomic_write(&out.join("fig09.svg"), fig9.as_bytes())?;
    println!(
        "wrote the rule surfaces ({n}×{n} grid, Liu Jinkun memberships, 101-point centroid) to {}",
        out.display()
    );
    Ok(())
}
