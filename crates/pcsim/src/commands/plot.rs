//! `pcsim plot`: figures from files that `run` and `sweep` wrote.
//!
//! * `--sweep DIR`: σ of the 20 Hz force against the delay, one panel per delay mode (the
//!   paper's Fig. 8 for any sweep), with the uncontrolled σ as a reference line, from
//!   `DIR/results.csv`; a row whose verdict is not `ok` has no σ: it is marked at the top edge
//!   with its verdict and listed.
//! * `--trace FILE` (repeatable): a column of several `trace.csv` files against position or time
//!   (the paper's Figs. 3–7, 10, 13 for any runs), labelled by their directory names (and the
//!   run's verdict when it is not `ok`); against position with the line's supports, joints and
//!   statistics window, both read from the `summary.json` next to each trace.

use crate::charts::LineMarks;
use crate::common::CliError;
use crate::io;
use anyhow::Context;
use pcs_sim::scenario::Scenario;
use std::path::{Path, PathBuf};

/// Arguments of `pcsim plot`.
#[derive(Debug, Clone, clap::Args)]
pub struct PlotArgs {
    /// A sweep directory (with results.csv): writes sigma_vs_delay.svg into it.
    #[arg(long, value_name = "DIR")]
    pub sweep: Option<PathBuf>,
    /// A trace.csv of `pcsim run` (repeatable): overlays them in one figure.
    #[arg(long, value_name = "FILE")]
    pub trace: Vec<PathBuf>,
    /// Trace column to plot.
    #[arg(long, default_value = "contact_force_filtered_n")]
    pub column: String,
    /// Trace x axis: position_m or time_s.
    #[arg(long, default_value = "position_m")]
    pub x: String,
    /// Output SVG for --trace.
    #[arg(long, default_value = "out/plot/traces.svg")]
    pub out: PathBuf,
}

/// Runs `pcsim plot`.
pub fn plot(a: &PlotArgs) -> Result<(), CliError> {
    if a.sweep.is_none() && a.trace.is_empty() {
        return Err(CliError::Input(
            "pcsim plot needs --sweep DIR or at least one --trace FILE".into(),
        ));
    }
    if let Some(dir) = &a.sweep {
        let path = dir.join("results.csv");
        let rows = super::sweep::read_rows(&path).map_err(CliError::Input)?;
        let out = dir.join("sigma_vs_delay.svg");
        io::atomic_write(
            &out,
            crate::figures::sweep::sigma_vs_delay(&rows).as_bytes(),
        )?;
        println!("wrote {}", out.display());
        let skipped: Vec<String> = rows
            .iter()
            .filter_map(|r| {
                crate::figures::sweep::row_reason(r).map(|why| {
                    format!(
                        "{} {} {} ms ({why})",
                        r.controller.name(),
                        r.delay_mode.name(),
                        r.sensor_delay_ms.max(r.actuator_delay_ms)
                    )
                })
            })
            .collect();
        if !skipped.is_empty() {
            println!(
                "marked without σ (verdict not ok) at the top edge: {}",
                skipped.join(", ")
            );
        }
    }
    if !a.trace.is_empty() {
        if a.x != "position_m" && a.x != "time_s" {
            return Err(CliError::Input(format!(
                "--x = {} is out of range: position_m or time_s",
                a.x
            )));
        }
        let mut series = Vec::new();
        let mut marks: Vec<Option<LineMarks>> = Vec::new();
        for f in &a.trace {
            let (xs, ys) = read_columns(f, &a.x, &a.column)?;
            let name = f.parent().and_then(|d| d.file_name()).map_or_else(
                || f.display().to_string(),
                |n| n.to_string_lossy().to_string(),
            );
            let summary = summary_of(f);
            // A run whose verdict is not ok is drawn as evidence, its verdict in the label.
            let label = match summary
                .as_ref()
                .and_then(|v| v.get("verdict")?.as_str().map(str::to_string))
            {
                Some(v) if v != "ok" => format!("{name}: {v}"),
                _ => name,
            };
            series.push((label, xs, ys));
            marks.push(summary.as_ref().and_then(line_marks_of));
        }
        // The line's supports, joints and window, when every trace ran on the same line.
        let marks = if a.x == "position_m" && marks.windows(2).all(|w| w[0] == w[1]) {
            marks.into_iter().next().flatten()
        } else {
            None
        };
        if a.x == "position_m" && marks.is_none() {
            eprintln!("note: no supports drawn (no readable summary.json next to the traces, or the traces ran on different lines)");
        }
        if let Some(dir) = a.out.parent() {
            io::ensure_dir(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let svg = crate::figures::sweep::traces(&a.x, &a.column, series, marks);
        io::atomic_write(&a.out, svg.as_bytes())?;
        println!("wrote {}", a.out.display());
    }
    Ok(())
}

/// The `summary.json` next to a trace (`None` if there is none or it cannot be read).
fn summary_of(trace: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(trace.parent()?.join("summary.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// The supports, joints and statistics window of the line a trace ran on, from the scenario
/// in its summary (`None` if it cannot be read).
fn line_marks_of(summary: &serde_json::Value) -> Option<LineMarks> {
    let s: Scenario = serde_json::from_value(summary.get("scenario")?.clone()).ok()?;
    Some(crate::figures::line_marks_from_scenario(&s))
}

fn read_columns(path: &Path, xcol: &str, ycol: &str) -> Result<(Vec<f64>, Vec<f64>), CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::Input(format!("cannot read {}: {e}", path.display())))?;
    let table = pcs_sim::table::CsvTable::parse(&text, pcs_sim::table::ReadOptions::default())
        .map_err(|e| CliError::Input(format!("{}: {e}", path.display())))?;
    let find = |c: &str| {
        table.column(c).ok_or_else(|| {
            CliError::Input(format!(
                "{}: no column `{c}` (columns: {})",
                path.display(),
                table.header.join(", ")
            ))
        })
    };
    let (ix, iy) = (find(xcol)?, find(ycol)?);
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for (line, f) in &table.rows {
        let parse = |i: usize| -> Result<f64, CliError> {
            let v = f.get(i).map_or("", String::as_str);
            v.parse::<f64>().map_err(|_| {
                CliError::Input(format!(
                    "{}: line {line}: column `{}` = {v:?} is not a number",
                    path.display(),
                    table.header[i]
                ))
            })
        };
        xs.push(parse(ix)?);
        ys.push(parse(iy)?);
    }
    Ok((xs, ys))
}
