//! What the commands put in their files: the columns of a run's trace (one list for the CSV,
//! the `.npz` and the `.mat`, so they cannot drift apart), a run's trace file with its
//! statistics and scenario, and the results table of a sweep or the study.

use super::{Data, Dataset, Format};
use crate::common::Summary;
use crate::io;
use pcs_sim::case::{CaseResult, HEADER};
use pcs_sim::run::{PantographTrace, RunOutput};
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// The trace columns of each pantograph of a train (`docs/pantographs.md`), in the order of
/// [`PantographTrace::columns`]: the leading pantograph's (first) keep the names of a run with one
/// pantograph; pantograph k = 2 to 8 adds its number to each.
pub const PANTOGRAPH_COLUMNS: [[&str; 6]; 8] = [
    [
        "position_m",
        "contact_force_n",
        "contact_force_filtered_n",
        "head_displacement_m",
        "wire_displacement_m",
        "control_torque_nm",
    ],
    [
        "position_2_m",
        "contact_force_2_n",
        "contact_force_filtered_2_n",
        "head_displacement_2_m",
        "wire_displacement_2_m",
        "control_torque_2_nm",
    ],
    [
        "position_3_m",
        "contact_force_3_n",
        "contact_force_filtered_3_n",
        "head_displacement_3_m",
        "wire_displacement_3_m",
        "control_torque_3_nm",
    ],
    [
        "position_4_m",
        "contact_force_4_n",
        "contact_force_filtered_4_n",
        "head_displacement_4_m",
        "wire_displacement_4_m",
        "control_torque_4_nm",
    ],
    [
        "position_5_m",
        "contact_force_5_n",
        "contact_force_filtered_5_n",
        "head_displacement_5_m",
        "wire_displacement_5_m",
        "control_torque_5_nm",
    ],
    [
        "position_6_m",
        "contact_force_6_n",
        "contact_force_filtered_6_n",
        "head_displacement_6_m",
        "wire_displacement_6_m",
        "control_torque_6_nm",
    ],
    [
        "position_7_m",
        "contact_force_7_n",
        "contact_force_filtered_7_n",
        "head_displacement_7_m",
        "wire_displacement_7_m",
        "control_torque_7_nm",
    ],
    [
        "position_8_m",
        "contact_force_8_n",
        "contact_force_filtered_8_n",
        "head_displacement_8_m",
        "wire_displacement_8_m",
        "control_torque_8_nm",
    ],
];

/// The trace columns of each pantograph's forces on the two rails of an overlap span (a line
/// with overlap spans, `docs/lines.md`), the ending rail's first: the leading pantograph's keep
/// the names of a run with one pantograph; pantograph k = 2 to 8 adds its number to each.
pub const RAIL_COLUMNS: [[&str; 2]; 8] = [
    [
        "contact_force_ending_rail_n",
        "contact_force_starting_rail_n",
    ],
    [
        "contact_force_ending_rail_2_n",
        "contact_force_starting_rail_2_n",
    ],
    [
        "contact_force_ending_rail_3_n",
        "contact_force_starting_rail_3_n",
    ],
    [
        "contact_force_ending_rail_4_n",
        "contact_force_starting_rail_4_n",
    ],
    [
        "contact_force_ending_rail_5_n",
        "contact_force_starting_rail_5_n",
    ],
    [
        "contact_force_ending_rail_6_n",
        "contact_force_starting_rail_6_n",
    ],
    [
        "contact_force_ending_rail_7_n",
        "contact_force_starting_rail_7_n",
    ],
    [
        "contact_force_ending_rail_8_n",
        "contact_force_starting_rail_8_n",
    ],
];

/// The trace columns of a run, in file order, each cut to the common length (`trace.csv`'s
/// columns: the time, position, forces, heights, torque and controller input; the lower-arm
/// angle for a multibody pantograph; the scheduled gains for a controller that has them).
/// Empty for a run that recorded no trace.
pub fn trace_columns<'a>(r: &'a RunOutput) -> Vec<(&'static str, Cow<'a, [f64]>)> {
    let t = &r.trace;
    let n = t.time_s.len().min(t.pantograph.contact_force_n.len());
    fn s(v: &[f64], n: usize) -> Cow<'_, [f64]> {
        Cow::Borrowed(&v[..n.min(v.len())])
    }
    // A pantograph's columns, each where it has a value on every row (a run with the full
    // recording has them all; one without has no rows).
    let pantograph =
        |cols: &mut Vec<(&'static str, Cow<'a, [f64]>)>, k: usize, tp: &'a PantographTrace| {
            for (name, c) in PANTOGRAPH_COLUMNS[k].iter().zip(tp.columns()) {
                if c.len() >= n {
                    cols.push((*name, s(c, n)));
                }
            }
        };
    let mut cols = vec![("time_s", s(&t.time_s, n))];
    pantograph(&mut cols, 0, &t.pantograph);
    cols.push(("controller_input_n", s(&t.controller_input_n, n)));
    if !t.lower_arm_angle_rad.is_empty() {
        cols.push(("lower_arm_angle_rad", s(&t.lower_arm_angle_rad, n)));
    }
    // Pantographs 2, 3, … of a train: their position, forces, heights and torque.
    for (k, p) in r.pantographs.iter().enumerate().skip(1) {
        pantograph(&mut cols, k, &p.trace);
    }
    // On a line with overlap spans, every pantograph's forces on the two rails of a span.
    let traces =
        std::iter::once(&t.pantograph).chain(r.pantographs.iter().skip(1).map(|p| &p.trace));
    for (names, tp) in RAIL_COLUMNS.iter().zip(traces) {
        if tp.rail_forces_n.len() >= n && !tp.rail_forces_n.is_empty() {
            for (k, name) in names.iter().enumerate() {
                cols.push((
                    *name,
                    Cow::Owned(tp.rail_forces_n.iter().take(n).map(|f| f[k]).collect()),
                ));
            }
        }
    }
    if !t.gains.is_empty() {
        for (k, name) in ["kp_nm_per_n", "ki_nm_per_n_s", "kd_nm_s_per_n"]
            .into_iter()
            .enumerate()
        {
            cols.push((
                name,
                Cow::Owned(t.gains.iter().take(n).map(|g| g[k]).collect()),
            ));
        }
    }
    cols
}

/// The variables of a run's `trace.npz` / `trace.mat`: the trace columns (named as in
/// `trace.csv`), `columns` (their names in order), the run's verdict and statistics (named as
/// in `summary.json`; a stopped run's `failure` as `failure_kind`, `failure_time_s`,
/// `failure_position_m`, `failure_message`, empty text and NaN when the run completed),
/// `trace_every` and `scenario` (the scenario as TOML text, which `pcsim run --scenario` reads
/// back). The wall-clock times stay in `summary.json`, so the same run gives the same file.
pub fn trace_dataset<'a>(sum: &Summary<'_>, r: &'a RunOutput) -> Dataset<'a> {
    let mut ds = Dataset::new();
    let cols = trace_columns(r);
    let names: Vec<String> = cols.iter().map(|(n, _)| n.to_string()).collect();
    for (name, c) in cols {
        ds.push(name, Data::Floats(c));
    }
    ds.push("columns", Data::Texts(names));
    let st = sum.stats;
    let f = |x: f64| Data::Float(x);
    let text = |s: &str| Data::Text(s.to_string());
    let fail = sum.failure.as_ref();
    ds.push("verdict", text(sum.verdict.name()))
        .push("stable", Data::Bool(sum.stable))
        .push("verdict_detail", text(sum.verdict_detail))
        .push("completed", Data::Bool(sum.completed))
        .push("failure_kind", text(fail.map_or("", |f| f.kind)))
        .push("failure_time_s", f(fail.map_or(f64::NAN, |f| f.time_s)))
        .push(
            "failure_position_m",
            f(fail.map_or(f64::NAN, |f| f.position_m)),
        )
        .push(
            "failure_message",
            text(fail.map_or("", |f| f.message.as_str())),
        )
        .push("mean_n", f(st.mean_n))
        .push("mean_raw_n", f(st.mean_raw_n))
        .push("std_n", f(st.std_n))
        .push("std_raw_n", f(st.std_raw_n))
        .push("stat_max_n", f(st.stat_max_n))
        .push("stat_min_n", f(st.stat_min_n))
        .push("max_n", f(st.max_n))
        .push("min_n", f(st.min_n))
        .push("max_raw_n", f(st.max_raw_n))
        .push("min_raw_n", f(st.min_raw_n))
        .push("contact_loss_pct", f(st.contact_loss_pct))
        .push("samples", Data::Int(st.samples as i64))
        .push("window_start_m", f(st.window_start_m))
        .push("window_end_m", f(st.window_end_m))
        .push("growth_ratio", f(sum.growth_ratio))
        .push("reference_growth_ratio", f(sum.reference_growth_ratio))
        .push("contact_loss_limit_pct", f(sum.contact_loss_limit_pct))
        .push("growth_limit", f(sum.growth_limit))
        .push("max_support_uplift_mm", f(sum.max_support_uplift_mm))
        .push("target_n", f(sum.target_n))
        .push("torque_rms_nm", f(sum.torque_rms_nm))
        .push("torque_max_nm", f(sum.torque_max_nm))
        .push("steps", Data::Int(sum.steps as i64))
        .push("simulated_s", f(sum.simulated_s))
        .push("modes", Data::Int(sum.modes as i64))
        .push("controller", text(sum.controller))
        .push("trace_every", Data::Int(sum.trace.every as i64))
        .push("scenario", Data::Text(scenario_toml(sum.scenario)));
    ds
}

/// The scenario as TOML text (every key; `pcsim run --scenario` reads it back to the same
/// scenario).
pub fn scenario_toml(s: &pcs_sim::scenario::Scenario) -> String {
    toml::to_string(s).unwrap_or_else(|e| format!("# the scenario could not be written: {e}\n"))
}

/// The name of a results column in a file of `format`: `case` is a MATLAB keyword, so the
/// `.mat` calls it `case_index`; every other name is the CSV's.
pub fn results_column_name(column: &'static str, format: Format) -> &'static str {
    match (column, format) {
        ("case", Format::Mat) => "case_index",
        _ => column,
    }
}

/// The results table (`results.csv`'s columns, [`HEADER`], one value per row) as variables:
/// `case` integers, the names and `reason` text, `stable` booleans, the rest floats (the same
/// bits as the CSV's, which writes ±0 as `0`).
pub fn results_dataset<'r>(
    rows: impl IntoIterator<Item = &'r CaseResult>,
    format: Format,
) -> Dataset<'static> {
    let rows: Vec<&CaseResult> = rows.into_iter().collect();
    let mut ds = Dataset::new();
    let floats = |g: fn(&CaseResult) -> f64| Data::Floats(rows.iter().map(|r| g(r)).collect());
    let texts = |g: fn(&CaseResult) -> String| Data::Texts(rows.iter().map(|r| g(r)).collect());
    for col in HEADER {
        let data = match col {
            "case" => Data::Ints(rows.iter().map(|r| r.case as i64).collect()),
            "controller" => texts(|r| r.controller.name().to_string()),
            "delay_mode" => texts(|r| r.delay_mode.name().to_string()),
            "sensor_delay_ms" => floats(|r| r.sensor_delay_ms),
            "actuator_delay_ms" => floats(|r| r.actuator_delay_ms),
            "verdict" => texts(|r| r.verdict.name().to_string()),
            "stable" => Data::Bools(rows.iter().map(|r| r.stable()).collect()),
            "mean_n" => floats(|r| r.mean_n),
            "std_n" => floats(|r| r.std_n),
            "std_raw_n" => floats(|r| r.std_raw_n),
            "change_pct" => floats(|r| r.change_pct),
            "contact_loss_pct" => floats(|r| r.contact_loss_pct),
            "max_n" => floats(|r| r.max_n),
            "min_n" => floats(|r| r.min_n),
            "torque_rms_nm" => floats(|r| r.torque_rms_nm),
            "growth_ratio" => floats(|r| r.growth_ratio),
            "reason" => texts(|r| r.reason.clone()),
            other => panic!("results column `{other}` has no binary form"),
        };
        ds.push(results_column_name(col, format), data);
    }
    ds
}

/// The header text of the program's MAT-files.
fn mat_description() -> String {
    format!(
        "Platform: {}-{}, Created by: pcsim {}",
        std::env::consts::OS,
        std::env::consts::ARCH,
        env!("CARGO_PKG_VERSION")
    )
}

/// Writes `ds` to `path` as `.npz` or `.mat`, atomically (a temporary name, synced, renamed).
pub fn write_dataset(path: &Path, ds: &Dataset, format: Format) -> std::io::Result<()> {
    match format {
        Format::Npz => io::atomic_write_with(path, |w| super::npz::write_npz(w, ds)),
        Format::Mat => {
            // An oversized variable is refused before a byte is written; the temporary goes.
            let desc = mat_description();
            io::atomic_write_with(path, |w| super::mat::write_mat(w, ds, &desc))
        }
        Format::Csv => Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "write_dataset writes npz and mat; CSV has its own writers",
        )),
    }
}

/// Writes the results table as `DIR/results.npz` and/or `DIR/results.mat` for each binary
/// format in `formats` (the CSV is written by its own code); returns the paths written.
pub fn write_results_binary(
    dir: &Path,
    rows: &[&CaseResult],
    formats: &[Format],
) -> std::io::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for &f in formats.iter().filter(|&&f| f != Format::Csv) {
        let path = dir.join(format!("results.{f}"));
        let ds = results_dataset(rows.iter().copied(), f);
        write_dataset(&path, &ds, f)?;
        written.push(path);
    }
    Ok(written)
}
