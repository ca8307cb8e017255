//! Command-line interface. Exit codes: 0 success (a run that completed with a verdict other
//! than `ok` included: it is warned about and written), 1 I/O or internal failure, 2 bad input
//! (a malformed or inconsistent scenario, a bad option), 3 a run stopped by a numerical failure,
//! 4 a run stopped because the loop drove the pantograph onto its stop (a physical event), 130
//! stopped by Ctrl-C (a sweep keeps every finished case; `--resume` completes it).

use crate::io::{self, FloatFormat};
use anyhow::Context;
use clap::{Parser, Subcommand};
use pcs_sim::run::{self, Recording, RunOutput};
use pcs_sim::scenario::Scenario;
use pcs_sim::verdict::Verdict;
use pcs_sim::{FailureKind, SimError};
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

/// Scenario options shared by the commands that run a scenario.
#[derive(Debug, Clone, clap::Args)]
pub struct ScenarioArgs {
    /// Scenario file (TOML); the built-in default when absent (see `pcsim scenario`).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Override a scenario key, e.g. `--set train.speed_kmh=250` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl ScenarioArgs {
    /// Loads and validates the scenario with the overrides.
    pub fn load(&self) -> Result<Scenario, CliError> {
        let pairs = self
            .set
            .iter()
            .map(|a| pcs_sim::scenario::parse_set(a))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| CliError::Input(e.to_string()))?;
        Scenario::load_with_overrides(self.scenario.as_deref(), &pairs)
            .map_err(|e| CliError::Input(e.to_string()))
    }
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one scenario: print a summary and write summary.json and trace.csv.
    Run {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Output directory.
        #[arg(long, default_value = "out/run")]
        out: PathBuf,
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
    /// Linear analysis: plant FRF, |S| per delay, margins, stability, predicted σ.
    Analyze(crate::commands::analyze::AnalyzeArgs),
    /// Beyond the paper: tuned-PID baselines, the repetitive controller, robustness
    /// (docs/beyond.md).
    Beyond(crate::commands::beyond::BeyondArgs),
    /// Figures from a sweep's results.csv (σ against delay) or from run traces.
    Plot(crate::commands::plot::PlotArgs),
    /// Run a sweep: controllers × delay modes × delays in parallel (docs/sweeps.md).
    Sweep(crate::commands::sweep::SweepArgs),
    /// Merge sweep shard directories into one results.csv.
    Merge(crate::commands::sweep::MergeArgs),
    /// Measure the speed figures (time loop, modes, controller updates) in one process.
    Bench(crate::commands::bench::BenchArgs),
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

/// A failure with its exit code.
#[derive(Debug)]
pub enum CliError {
    /// Bad input (exit code 2).
    Input(String),
    /// Numerical failure of a run (exit code 3).
    Numerical(String),
    /// A run stopped because the loop drove the pantograph onto its stop, a physical event
    /// (exit code 4).
    EndStop(String),
    /// Stopped by Ctrl-C after finishing what was running (exit code 130).
    Interrupted(String),
    /// Anything else (exit code 1).
    Other(anyhow::Error),
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CliError::Input(m) => write!(f, "{m}"),
            CliError::Numerical(m) | CliError::EndStop(m) | CliError::Interrupted(m) => {
                write!(f, "{m}")
            }
            CliError::Other(e) => write!(f, "{e:#}"),
        }
    }
}

impl From<SimError> for CliError {
    fn from(e: SimError) -> Self {
        match e.failure_kind() {
            Some(FailureKind::EndStop) => CliError::EndStop(pcs_sim::verdict::failure_message(&e)),
            Some(FailureKind::Numerical) => CliError::Numerical(e.to_string()),
            None => CliError::Input(e.to_string()),
        }
    }
}

impl From<anyhow::Error> for CliError {
    fn from(e: anyhow::Error) -> Self {
        CliError::Other(e)
    }
}

impl From<std::io::Error> for CliError {
    fn from(e: std::io::Error) -> Self {
        CliError::Other(e.into())
    }
}

impl std::error::Error for CliError {}

impl CliError {
    fn code(&self) -> i32 {
        match self {
            CliError::Input(_) => 2,
            CliError::Numerical(_) => 3,
            CliError::EndStop(_) => 4,
            CliError::Interrupted(_) => 130,
            CliError::Other(_) => 1,
        }
    }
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
    match dispatch(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.code()
        }
    }
}

fn dispatch(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Run { scenario, out } => cmd_run(&scenario, &out),
        Command::Identify { scenario, out } => cmd_identify(&scenario, &out),
        Command::Reproduce(a) => crate::commands::reproduce::reproduce(&a),
        Command::Analyze(a) => crate::commands::analyze::analyze(&a),
        Command::Beyond(a) => crate::commands::beyond::beyond(&a),
        Command::Plot(a) => crate::commands::plot::plot(&a),
        Command::Sweep(a) => crate::commands::sweep::sweep(&a),
        Command::Merge(a) => crate::commands::sweep::merge(&a),
        Command::Bench(args) => crate::commands::bench::bench(&args),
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

/// The `summary.json` document of a run: its verdict, the window's statistics (every field of
/// [`pcs_sim::metrics::ContactStats`] at the top level: `mean_n`, `std_n` (20 Hz, the headline),
/// `std_raw_n`, `stat_max_n`, `stat_min_n`, `max_n`, `min_n`, `contact_loss_pct`, …; `null` for
/// a run that stopped early) and the run's own figures. Every key is in `docs/outputs.md`.
#[derive(Debug, serde::Serialize)]
pub struct Summary<'a> {
    /// The run's verdict: `ok`, `contact-loss`, `growing` or `diverged`.
    pub verdict: Verdict,
    /// Whether σ and the other statistics stand (the verdict is `ok`).
    pub stable: bool,
    /// Why the verdict is not `ok` (empty for `ok`).
    pub verdict_detail: &'a str,
    /// Whether the run reached the end of the line.
    pub completed: bool,
    /// What stopped the run early (`null` when it completed).
    pub failure: Option<FailureSummary>,
    /// Contact-force statistics over the window.
    #[serde(flatten)]
    pub stats: &'a pcs_sim::metrics::ContactStats,
    /// Growth ratio r: σ of the window's last third over σ of its first third (20 Hz force).
    pub growth_ratio: f64,
    /// The same ratio of the same line without control.
    pub reference_growth_ratio: f64,
    /// Loss-of-contact limit of the verdict, %.
    pub contact_loss_limit_pct: f64,
    /// Growth limit of the verdict (factor).
    pub growth_limit: f64,
    /// Largest uplift of the wire at a support as the pantograph passes it, mm.
    pub max_support_uplift_mm: f64,
    /// Target force f0, N.
    pub target_n: f64,
    /// RMS of the applied torque over the window, N m.
    pub torque_rms_nm: f64,
    /// Largest applied |torque| over the window, N m.
    pub torque_max_nm: f64,
    /// Plant steps taken.
    pub steps: u64,
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Wall time of the time loop, s.
    pub wall_s: f64,
    /// Catenary modes used.
    pub modes: usize,
    /// Controller name.
    pub controller: &'a str,
    /// The complete scenario that was run.
    pub scenario: &'a Scenario,
}

/// What stopped a run early, in `summary.json`.
#[derive(Debug, serde::Serialize)]
pub struct FailureSummary {
    /// `end-stop` (the loop drove the pantograph onto its stop, a physical event) or
    /// `numerical`.
    pub kind: &'static str,
    /// Time of the failing step, s.
    pub time_s: f64,
    /// Pantograph position at the failing step, m.
    pub position_m: f64,
    /// The message, with the likely cause.
    pub message: String,
}

/// Builds the summary document of a run.
pub fn summary<'a>(s: &'a Scenario, r: &'a RunOutput) -> Summary<'a> {
    let a = &r.assessment;
    Summary {
        verdict: a.verdict,
        stable: a.verdict.is_ok(),
        verdict_detail: &a.detail,
        completed: r.failure.is_none(),
        failure: r.failure.as_ref().map(|f| FailureSummary {
            kind: f.kind.name(),
            time_s: f.time_s,
            position_m: f.position_m,
            message: f.message(),
        }),
        stats: &r.stats,
        growth_ratio: a.growth_ratio,
        reference_growth_ratio: a.reference_growth_ratio,
        contact_loss_limit_pct: a.limits.contact_loss_pct,
        growth_limit: a.limits.growth,
        max_support_uplift_mm: r.max_support_uplift_mm,
        target_n: s.target_force_n(),
        torque_rms_nm: r.torque_rms_nm,
        torque_max_nm: r.torque_max_nm,
        steps: r.steps,
        simulated_s: r.simulated_s,
        wall_s: r.wall_s,
        modes: r.modes,
        controller: s.control.controller.name(),
        scenario: s,
    }
}

/// Writes `trace.csv` of a full-recording run.
pub fn write_trace(path: &Path, r: &RunOutput) -> std::io::Result<usize> {
    let t = &r.trace;
    let mut header = vec![
        "time_s",
        "position_m",
        "contact_force_n",
        "contact_force_filtered_n",
        "head_displacement_m",
        "wire_displacement_m",
        "control_torque_nm",
        "controller_input_n",
    ];
    let mb = !t.lower_arm_angle_rad.is_empty();
    let gains = !t.gains.is_empty();
    if mb {
        header.push("lower_arm_angle_rad");
    }
    if gains {
        header.extend(["kp_nm_per_n", "ki_nm_per_n_s", "kd_nm_s_per_n"]);
    }
    let n = t.time_s.len().min(t.contact_force_n.len());
    let rows = (0..n).map(|i| {
        let mut row = vec![
            t.time_s[i],
            t.position_m[i],
            t.contact_force_n[i],
            t.contact_force_filtered_n[i],
            t.head_displacement_m[i],
            t.wire_displacement_m[i],
            t.control_torque_nm[i],
            t.controller_input_n[i],
        ];
        if mb {
            row.push(t.lower_arm_angle_rad[i]);
        }
        if gains {
            row.extend(t.gains[i]);
        }
        row
    });
    io::write_csv(path, &header, rows, FloatFormat::RoundTrip)
}

fn cmd_run(args: &ScenarioArgs, out: &Path) -> Result<(), CliError> {
    let s = args.load()?;
    let t0 = std::time::Instant::now();
    let cat = pcs_sim::build::catenary(&s)?;
    let build_s = t0.elapsed().as_secs_f64();
    // A run that stops early keeps its output up to the failure (written below, then the exit
    // code says what stopped it).
    let r = run::attempt(&s, cat, Recording::Full, &run::Models::default())?;
    let total = t0.elapsed().as_secs_f64();
    io::ensure_dir(out).with_context(|| format!("creating {}", out.display()))?;
    let mut sum = serde_json::to_value(summary(&s, &r)).context("serialising the summary")?;
    sum["total_wall_s"] = serde_json::json!(total);
    sum["mode_build_s"] = serde_json::json!(build_s);
    write_trace(&out.join("trace.csv"), &r)
        .with_context(|| format!("writing {}", out.join("trace.csv").display()))?;
    io::write_json(&out.join("summary.json"), &sum)
        .with_context(|| format!("writing {}", out.join("summary.json").display()))?;
    // The DMC model the run used, reusable as `control.dmc.step_response_csv`.
    if let Some(sr) = &r.step_response {
        let p = out.join("step_response.csv");
        io::atomic_write(&p, sr.to_csv().as_bytes())
            .with_context(|| format!("writing {}", p.display()))?;
    }
    let st = &r.stats;
    let a = &r.assessment;
    println!(
        "pcsim run: {} on {} at {} km/h, controller {}",
        s.pantograph.preset.name(),
        s.catenary.preset.name(),
        s.train.speed_kmh,
        s.control.controller.name()
    );
    println!("  window {:.1}–{:.1} m, {} modes, {} steps, {:.2} s simulated in {:.3} s (mode build {:.3} s, time loop {:.3} s)", st.window_start_m, st.window_end_m, r.modes, r.steps, r.simulated_s, total, build_s, r.wall_s);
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
        // Numbers of a run whose verdict is not `ok` are printed, but marked.
        let mark = if a.verdict.is_ok() {
            String::new()
        } else {
            format!("   [{}]", a.verdict)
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
    println!(
        "  wrote {} and {}{}",
        out.join("summary.json").display(),
        out.join("trace.csv").display(),
        if r.failure.is_some() {
            " (up to the failure)"
        } else {
            ""
        }
    );
    if r.step_response.is_some() {
        println!(
            "  wrote {} (the DMC model; reuse it with --set control.dmc.step_response_csv=PATH)",
            out.join("step_response.csv").display()
        );
    }
    match &r.failure {
        Some(f) => Err(match f.kind {
            FailureKind::EndStop => CliError::EndStop(f.message()),
            FailureKind::Numerical => CliError::Numerical(f.message()),
        }),
        None => {
            if a.verdict != Verdict::Ok {
                eprintln!(
                    "warning: verdict `{}`: {}. {}; the statistics above are not a valid measurement of this configuration.",
                    a.verdict,
                    a.detail,
                    capitalise(a.verdict.meaning())
                );
            }
            Ok(())
        }
    }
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
    io::ensure_dir(out)?;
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
    io::ensure_dir(out)?;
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
