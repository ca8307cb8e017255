//! `pcsim analyze`: the linear analysis of `pcs_sim::analysis` as files, plots and a table.
//!
//! Writes `frf.csv` (plant P = ΔFc/Δu per position), `sensitivity.csv` (|S| per delay and
//! position), `margins.csv` (gain and phase margins, predicted and simulated σ), and the plots
//! `plant_frf.svg` and `sensitivity.svg` (one curve per delay, log–log, the span-passing
//! frequency v/s and its harmonics and |S| = 1 marked). See `docs/analysis.md`.

use crate::common::{CliError, ScenarioArgs};
use crate::io::{self, format_float, FloatFormat};
use anyhow::Context;
use pcs_sim::analysis::{self, Analysis, AnalysisConfig, Position};
use std::path::{Path, PathBuf};

/// Options of `pcsim analyze`.
#[derive(Debug, Clone, clap::Args)]
pub struct AnalyzeArgs {
    /// Scenario (the controller analysed is its `control.controller`; `none` analyses its PID).
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Positions along the span: `support`, `quarter`, `mid` or a span fraction in [0, 1).
    #[arg(long, value_delimiter = ',', default_value = "support,quarter,mid")]
    pub positions: Vec<String>,
    /// Total loop delays τ = τs + τa, ms (multiples of control.sample_time_ms).
    #[arg(
        long = "delays-ms",
        value_delimiter = ',',
        default_value = "0,5,10,20,30"
    )]
    pub delays_ms: Vec<f64>,
    /// Lowest frequency of the grid, Hz.
    #[arg(long = "f-min-hz", default_value_t = 0.5)]
    pub f_min_hz: f64,
    /// Highest frequency of the grid, Hz (below 1/(2Ts)).
    #[arg(long = "f-max-hz", default_value_t = 200.0)]
    pub f_max_hz: f64,
    /// Number of log-spaced frequencies.
    #[arg(long, default_value_t = 240)]
    pub points: usize,
    /// Amplitude of the error sine that measures the controller's response, N.
    #[arg(long = "amplitude-n", default_value_t = 0.1)]
    pub amplitude_n: f64,
    /// Skip the closed-loop runs (no simulated σ column).
    #[arg(long = "no-simulate")]
    pub no_simulate: bool,
    /// Output directory.
    #[arg(long, default_value = "out/analyze")]
    pub out: PathBuf,
}

impl AnalyzeArgs {
    /// The analysis settings these options describe.
    pub fn config(&self) -> Result<AnalysisConfig, CliError> {
        let positions = self
            .positions
            .iter()
            .map(|p| Position::parse(p))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(AnalysisConfig {
            positions,
            delays_ms: self.delays_ms.clone(),
            f_min_hz: self.f_min_hz,
            f_max_hz: self.f_max_hz,
            points: self.points,
            amplitude_n: self.amplitude_n,
            simulate: !self.no_simulate,
            ..AnalysisConfig::default()
        })
    }
}

/// `yes`, `no (Z poles)` or `unknown` from the Nyquist count.
fn stability(z: Option<i32>) -> String {
    match z {
        Some(0) => "yes".into(),
        Some(n) => format!("no ({n} poles)"),
        None => "unknown".into(),
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(
        || "none".to_string(),
        |x| format_float(x, FloatFormat::Fixed(3)),
    )
}

/// Runs `pcsim analyze`.
pub fn analyze(args: &AnalyzeArgs) -> Result<(), CliError> {
    let s = args.scenario.load()?;
    let cfg = args.config()?;
    let a = analysis::analyze(&s, &cfg)?;
    let out = &args.out;
    io::ensure_dir(out).with_context(|| format!("creating {}", out.display()))?;
    write_files(&a, out)?;
    print_table(&a, out);
    Ok(())
}

/// Writes the three CSV files and the two SVG plots of an analysis into `out`.
pub fn write_files(a: &Analysis, out: &Path) -> Result<(), CliError> {
    let rt = |v: f64| format_float(v, FloatFormat::RoundTrip);
    let labels: Vec<String> = a.positions.iter().map(|(p, _)| p.label()).collect();
    let mut frf = Vec::new();
    for (pi, p) in a.plant.iter().enumerate() {
        for (k, z) in p.iter().enumerate() {
            frf.push(vec![
                rt(a.freq_hz[k]),
                labels[pi].clone(),
                rt(z.abs()),
                rt(z.arg().to_degrees()),
            ]);
        }
    }
    let frf_header = ["frequency_hz", "position", "abs_p_n_per_nm", "phase_deg"];
    write_table(out, "frf.csv", &frf_header, frf)?;
    let mut sens = Vec::new();
    for l in &a.loops {
        for (k, m) in l.s_mag.iter().enumerate() {
            sens.push(vec![
                rt(a.freq_hz[k]),
                rt(l.delay_ms),
                labels[l.position].clone(),
                rt(*m),
            ]);
        }
    }
    let sens_header = ["frequency_hz", "delay_ms", "position", "abs_s"];
    write_table(out, "sensitivity.csv", &sens_header, sens)?;
    let mut rows = Vec::new();
    for l in &a.loops {
        let di = a.delays_ms.iter().position(|&d| d == l.delay_ms);
        let sim =
            di.and_then(|i| a.simulated_sigma_n.get(i))
                .map_or("none".to_string(), |r| match r {
                    Ok(v) => format_float(*v, FloatFormat::Fixed(3)),
                    Err(v) => verdict_cell(v),
                });
        rows.push(vec![
            rt(l.delay_ms),
            labels[l.position].clone(),
            opt(l.margins.gain_margin_db),
            opt(l.margins.phase_margin_deg),
            opt(l.margins.crossover_hz),
            opt(l.margins.phase_crossover_hz),
            stability(l.unstable_poles),
            opt(l.predicted_sigma_n),
            opt(a.uncontrolled_sigma_n),
            sim,
        ]);
    }
    let margins_header = [
        "delay_ms",
        "position",
        "gain_margin_db",
        "phase_margin_deg",
        "crossover_hz",
        "phase_crossover_hz",
        "stable",
        "predicted_std_n",
        "uncontrolled_std_n",
        "simulated_std_n",
    ];
    write_table(out, "margins.csv", &margins_header, rows)?;
    let plant = crate::figures::analysis::plant(a);
    write_file(out, "plant_frf.svg", |p| {
        io::atomic_write(p, plant.as_bytes())
    })?;
    let title = format!(
        "Sensitivity |S| = |1/(1 + L)| of {} for total delays τ = τs + τa",
        a.controller
    );
    let sensitivity = crate::figures::analysis::sensitivity(a, &title);
    write_file(out, "sensitivity.svg", |p| {
        io::atomic_write(p, sensitivity.as_bytes())
    })?;
    Ok(())
}

/// Writes the CSV table `out/name` of `header` and `rows`; the error names the file.
fn write_table(
    out: &Path,
    name: &str,
    header: &[&str],
    rows: Vec<Vec<String>>,
) -> Result<(), CliError> {
    write_file(out, name, |p| io::write_csv_records(p, header, rows))
}

/// Writes `out/name` with `write`; the error names the file.
fn write_file<T>(
    out: &Path,
    name: &str,
    write: impl FnOnce(&Path) -> std::io::Result<T>,
) -> Result<(), CliError> {
    let path = out.join(name);
    write(&path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn print_table(a: &Analysis, out: &Path) {
    println!(
        "pcsim analyze: controller {}, v/s = {:.3} Hz, {} frequencies {:.2}–{:.1} Hz",
        a.controller,
        a.span_passing_hz,
        a.freq_hz.len(),
        a.freq_hz[0],
        a.freq_hz.last().copied().unwrap_or(f64::NAN)
    );
    if let (Some(u), Some(up)) = (a.uncontrolled_sigma_n, a.uncontrolled_sigma_psd_n) {
        println!("  uncontrolled σ (20 Hz) = {u:.3} N (from its PSD: {up:.3} N)");
    }
    if a.controller_fit_residual > 1e-6 {
        println!(
            "  controller response is small-signal (largest fit residual {:.1e}: not linear)",
            a.controller_fit_residual
        );
    }
    println!(
        "  {:>8} {:>9} {:>12} {:>9} {:>9} {:>9} {:>10} {:>10}",
        "τ (ms)", "position", "stable", "GM (dB)", "PM (°)", "fc (Hz)", "σ pred (N)", "σ sim (N)"
    );
    for l in &a.loops {
        let di = a.delays_ms.iter().position(|&d| d == l.delay_ms);
        let sim =
            di.and_then(|i| a.simulated_sigma_n.get(i))
                .map_or("-".to_string(), |r| match r {
                    Ok(v) => format!("{v:.3}"),
                    Err(v) => verdict_cell(v),
                });
        let f = |v: Option<f64>, d: usize| v.map_or("none".to_string(), |x| format!("{x:.d$}"));
        println!(
            "  {:>8} {:>9} {:>12} {:>9} {:>9} {:>9} {:>10} {:>10}",
            l.delay_ms,
            a.positions[l.position].0.label(),
            stability(l.unstable_poles),
            f(l.margins.gain_margin_db, 2),
            f(l.margins.phase_margin_deg, 1),
            f(l.margins.crossover_hz, 2),
            f(l.predicted_sigma_n, 3),
            if l.position == 0 { sim } else { String::new() }
        );
    }
    println!(
        "  wrote frf.csv, sensitivity.csv, margins.csv, plant_frf.svg, sensitivity.svg in {}",
        out.display()
    );
}

/// The simulated-σ cell of a run whose verdict is not `ok`: the verdict's name (an error text
/// becomes `invalid`).
fn verdict_cell(v: &str) -> String {
    match pcs_sim::verdict::Verdict::parse(v) {
        Some(v) => v.name().to_string(),
        None => "invalid".to_string(),
    }
}
