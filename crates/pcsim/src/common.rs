//! What the commands and the command line share: the error with its exit code
//! ([`CliError`]), the scenario options ([`ScenarioArgs`]), and a run's `summary.json` document
//! ([`Summary`]) with its trace and span files. The dependencies point one way: [`crate::cli`]
//! (parsing and dispatch, `pcsim run`, `identify`, `surface`) uses [`crate::commands`], and both
//! use this module, which uses neither.

use crate::formats::{tables, Format};
use crate::io::{self, FloatFormat};
use pcs_sim::run::RunOutput;
use pcs_sim::scenario::Scenario;
use pcs_sim::verdict::Verdict;
use pcs_sim::{FailureKind, SimError};
use std::path::{Path, PathBuf};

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
    /// The process exit code of this failure.
    pub fn code(&self) -> i32 {
        match self {
            CliError::Input(_) => 2,
            CliError::Numerical(_) => 3,
            CliError::EndStop(_) => 4,
            CliError::Interrupted(_) => 130,
            CliError::Other(_) => 1,
        }
    }
}

/// How many of `verdicts` have each verdict, in the order of [`Verdict::ALL`], naming only the
/// verdicts that occur: `"14 ok, 2 contact-loss"` (empty for none).
pub fn verdict_counts(verdicts: impl IntoIterator<Item = Verdict>) -> String {
    let all: Vec<Verdict> = verdicts.into_iter().collect();
    Verdict::ALL
        .iter()
        .filter_map(|&v| {
            let n = all.iter().filter(|&&r| r == v).count();
            (n > 0).then(|| format!("{n} {v}"))
        })
        .collect::<Vec<_>>()
        .join(", ")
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
    /// The trace files written beside the summary.
    pub trace: TraceSummary,
    /// The complete scenario that was run.
    pub scenario: &'a Scenario,
    /// With several pantographs: each one's figures, the leading one first (absent with one
    /// pantograph; the figures above are then the leading one's and the verdict the run's).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub pantographs: Vec<PantographSummary<'a>>,
}

/// One pantograph of a run with several, in `summary.json`'s `pantographs`.
#[derive(Debug, serde::Serialize)]
pub struct PantographSummary<'a> {
    /// Its number along the train, 1 for the leading one.
    pub pantograph: usize,
    /// Distance behind the leading pantograph, m.
    pub offset_m: f64,
    /// Its pantograph preset.
    pub preset: &'static str,
    /// Its controller.
    pub controller: &'static str,
    /// Its sensor delay, ms (its entry's own, else `control.sensor_delay_ms`).
    pub sensor_delay_ms: f64,
    /// Its actuator delay, ms (its entry's own, else `control.actuator_delay_ms`).
    pub actuator_delay_ms: f64,
    /// Its verdict.
    pub verdict: Verdict,
    /// Whether its statistics stand (its verdict is `ok`).
    pub stable: bool,
    /// Why its verdict is not `ok` (empty for `ok`).
    pub verdict_detail: &'a str,
    /// Its contact-force statistics over the window (by its own position).
    #[serde(flatten)]
    pub stats: &'a pcs_sim::metrics::ContactStats,
    /// Its growth ratio.
    pub growth_ratio: f64,
    /// Its growth ratio on the same train without control.
    pub reference_growth_ratio: f64,
    /// RMS of the torque applied on it over the window, N m.
    pub torque_rms_nm: f64,
    /// Largest |torque| applied on it over the window, N m.
    pub torque_max_nm: f64,
}

/// The trace files of a run, in `summary.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TraceSummary {
    /// The trace files written (`trace.csv`, `trace.npz`, `trace.mat`; none for `--trace none`).
    pub files: Vec<String>,
    /// Rows in each trace file (0 when none is written).
    pub rows: usize,
    /// Plant steps per row (`output.trace_every`).
    pub every: u32,
}

impl TraceSummary {
    /// The trace files of `formats` for a run of `rows` rows, one every `every` steps.
    pub fn new(formats: &[Format], rows: usize, every: u32) -> TraceSummary {
        TraceSummary {
            files: formats.iter().map(|f| format!("trace.{f}")).collect(),
            rows: if formats.is_empty() { 0 } else { rows },
            every,
        }
    }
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

/// Builds the summary document of a run that wrote the trace files `trace`.
pub fn summary<'a>(s: &'a Scenario, r: &'a RunOutput, trace: TraceSummary) -> Summary<'a> {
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
        trace,
        scenario: s,
        pantographs: r
            .pantographs
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let one = s.for_pantograph(i);
                PantographSummary {
                    pantograph: i + 1,
                    offset_m: p.offset_m,
                    preset: one.pantograph.preset.name(),
                    controller: one.control.controller.name(),
                    sensor_delay_ms: one.control.sensor_delay_ms,
                    actuator_delay_ms: one.control.actuator_delay_ms,
                    verdict: p.assessment.verdict,
                    stable: p.assessment.verdict.is_ok(),
                    verdict_detail: &p.assessment.detail,
                    stats: &p.stats,
                    growth_ratio: p.assessment.growth_ratio,
                    reference_growth_ratio: p.assessment.reference_growth_ratio,
                    torque_rms_nm: p.torque_rms_nm,
                    torque_max_nm: p.torque_max_nm,
                }
            })
            .collect(),
    }
}

/// Writes `trace.csv` of a full-recording run (the columns of [`tables::trace_columns`], floats
/// in Rust's shortest round-trip form); returns the number of rows.
pub fn write_trace(path: &Path, r: &RunOutput) -> std::io::Result<usize> {
    let cols = tables::trace_columns(r);
    let header: Vec<&str> = cols.iter().map(|(n, _)| *n).collect();
    let n = cols.first().map_or(0, |(_, c)| c.len());
    io::atomic_write_with(path, |w| {
        w.write_all(io::csv_line(&header).as_bytes())?;
        // One reused line buffer, floats formatted in place: the bytes of `io::write_csv`.
        let mut line = String::with_capacity(32 * cols.len());
        for i in 0..n {
            line.clear();
            for (k, (_, c)) in cols.iter().enumerate() {
                if k > 0 {
                    line.push(',');
                }
                io::push_float(&mut line, c[i], FloatFormat::RoundTrip);
            }
            line.push('\n');
            w.write_all(line.as_bytes())?;
        }
        Ok(())
    })?;
    Ok(n)
}

/// Writes the trace of a run in one format to `DIR/trace.<format>` (the `.npz` and `.mat` with
/// the statistics and the scenario of `sum`).
pub fn write_trace_as(
    dir: &Path,
    format: Format,
    sum: &Summary<'_>,
    r: &RunOutput,
) -> std::io::Result<PathBuf> {
    let path = dir.join(format!("trace.{format}"));
    match format {
        Format::Csv => {
            write_trace(&path, r)?;
        }
        _ => {
            tables::write_dataset(&path, &tables::trace_dataset(sum, r), format)?;
        }
    }
    Ok(path)
}

/// The columns of `spans.csv` (docs/outputs.md).
pub const SPANS_COLUMNS: [&str; 10] = [
    "support",
    "position_m",
    "span_m",
    "in_window",
    "samples",
    "mean_n",
    "std_n",
    "max_n",
    "min_n",
    "support_uplift_mm",
];

/// Writes `spans.csv`: one row per span of the line, from its first support (NaN where the
/// pantograph did not run, and the uplift without a trace).
pub fn write_spans_csv(
    path: &Path,
    spans: &[pcs_sim::metrics::SpanStats],
) -> std::io::Result<usize> {
    io::write_csv(
        path,
        &SPANS_COLUMNS,
        spans.iter().map(|r| {
            vec![
                r.span as f64,
                r.start_m,
                r.length_m,
                if r.in_window { 1.0 } else { 0.0 },
                r.samples as f64,
                r.mean_n,
                r.std_n,
                r.max_n,
                r.min_n,
                r.uplift_mm,
            ]
        }),
        io::FloatFormat::RoundTrip,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdict_counts_name_the_verdicts_that_occur_in_documentation_order() {
        use Verdict::*;
        assert_eq!(
            verdict_counts([Growing, Ok, ContactLoss, Ok, Growing, Ok]),
            "3 ok, 1 contact-loss, 2 growing"
        );
        assert_eq!(verdict_counts([Invalid]), "1 invalid");
        assert_eq!(verdict_counts([]), "");
    }
}
