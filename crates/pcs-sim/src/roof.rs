//! The car roof's motion from the user's data: the displacement PSD of `train.roof.psd_file`,
//! from which [`RoofMotion::from_psd`] draws the sines, and the measured displacement of
//! `train.roof.series_file` ([`RoofMotion::from_series`]), each read and checked here.

use crate::scenario::{RoofConfig, ScenarioError};
use crate::table::{CsvTable, ReadOptions};
use pcs_model::pantograph::lumped::{psd_integral, RoofMotion};

/// The largest RMS of the roof's displacement, mm: `train.roof.rms_mm`'s range, and the bound
/// on a PSD file's √∫S df.
pub const RMS_MAX_MM: f64 = 50.0;

/// A computed value for a message: four significant digits, in exponent form when huge or tiny.
fn show(x: f64) -> String {
    let v: f64 = format!("{x:.3e}").parse().unwrap_or(x);
    if v.is_finite() && v != 0.0 && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

/// The columns of a roof PSD file.
pub const PSD_COLUMNS: [&str; 2] = ["frequency_hz", "psd_m2_per_hz"];

/// The columns of a roof series file.
pub const SERIES_COLUMNS: [&str; 2] = ["time_s", "displacement_m"];

/// Reads a two-column CSV of `key` with the header `columns` (`#` comments allowed) and at least
/// two rows: the first column finite and strictly ascending (above `first_above`, when given),
/// the second finite and at least `second_min`. Errors name the key, the file, the line, the
/// column, the value and what it must be.
fn read_two_columns(
    key: &str,
    path: &str,
    columns: [&str; 2],
    units: [&str; 2],
    first_above: Option<f64>,
    second_min: f64,
) -> Result<Vec<(f64, f64)>, ScenarioError> {
    let bad = |value: String, range: String| Err(ScenarioError::field(key, value, range));
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) => {
            return bad(
                format!("{path:?}"),
                format!("must be a readable CSV file ({e})"),
            )
        }
    };
    let table = match CsvTable::parse(
        &text,
        ReadOptions {
            comments: true,
            trim: true,
        },
    ) {
        Ok(t) => t,
        Err(e) => {
            return bad(
                format!("{path:?}"),
                format!("must be a CSV table: {}", e.message),
            )
        }
    };
    if table.header.iter().map(String::as_str).ne(columns) {
        return bad(
            format!(
                "{path:?} line {}: header {:?}",
                table.header_line,
                table.header.join(",")
            ),
            format!("must be the header {}", columns.join(",")),
        );
    }
    let mut rows: Vec<(f64, f64)> = Vec::with_capacity(table.rows.len());
    for (line, cells) in &table.rows {
        let at = |col: &str, v: &str| format!("{path:?} line {line}, column `{col}`: {v}");
        if cells.len() != 2 {
            return bad(
                format!("{path:?} line {line}: {} cells", cells.len()),
                format!("must be 2 cells: {}", columns.join(", ")),
            );
        }
        let num = |k: usize| cells[k].parse::<f64>().ok().filter(|x| x.is_finite());
        let prev = rows.last().map(|r| r.0).or(first_above);
        let x = match (num(0), prev) {
            (Some(x), Some(p)) if x > p => x,
            (Some(x), None) => x,
            _ => {
                let above = prev.map_or(String::new(), |p| format!(" above {p}"));
                return bad(
                    at(columns[0], &cells[0]),
                    format!(
                        "must be a finite value in {}{above} (strictly ascending)",
                        units[0]
                    ),
                );
            }
        };
        let y = match num(1) {
            Some(y) if y >= second_min => y,
            _ => {
                let min = if second_min > f64::MIN {
                    format!(", >= {second_min}")
                } else {
                    String::new()
                };
                return bad(
                    at(columns[1], &cells[1]),
                    format!("must be a finite value in {}{min}", units[1]),
                );
            }
        };
        rows.push((x, y));
    }
    if rows.len() < 2 {
        return bad(
            format!("{path:?}: {} rows", rows.len()),
            "must have at least 2 rows (the table is linear between them)".into(),
        );
    }
    Ok(rows)
}

/// Reads a roof displacement PSD (`train.roof.psd_file`): the header
/// `frequency_hz,psd_m2_per_hz`, at least two rows, frequencies above 0 and strictly ascending,
/// each PSD finite and `>= 0`, not all 0.
pub fn read_psd(path: &str) -> Result<Vec<(f64, f64)>, ScenarioError> {
    let key = "train.roof.psd_file";
    let rows = read_two_columns(key, path, PSD_COLUMNS, ["Hz", "m²/Hz"], Some(0.0), 0.0)?;
    let mean_square = psd_integral(&rows, 0.0, f64::INFINITY);
    if mean_square <= 0.0 {
        return Err(ScenarioError::field(
            key,
            format!("{path:?}: a PSD of 0 everywhere"),
            "must have some PSD above 0 (leave the key empty for a roof at rest)",
        ));
    }
    let rms_mm = mean_square.sqrt() * 1e3;
    if !(rms_mm <= RMS_MAX_MM) {
        return Err(ScenarioError::field(
            key,
            format!("{path:?}: an RMS of {} mm (√∫S df)", show(rms_mm)),
            format!("must be at most {RMS_MAX_MM} mm, as train.roof.rms_mm"),
        ));
    }
    Ok(rows)
}

/// Reads a measured roof displacement (`train.roof.series_file`): the header
/// `time_s,displacement_m`, at least two rows, times finite and strictly ascending, the
/// displacement finite. (That it covers the run is checked with the scenario.)
pub fn read_series(path: &str) -> Result<Vec<(f64, f64)>, ScenarioError> {
    read_two_columns(
        "train.roof.series_file",
        path,
        SERIES_COLUMNS,
        ["s", "m"],
        None,
        f64::MIN,
    )
}

/// The roof motion of `roof` with phases from `seed` (pantograph `i` uses `roof.seed + i`):
/// its series file, the sines of its PSD file, or the flat band of `rms_mm`; `None` for a roof
/// at rest.
pub fn motion(roof: &RoofConfig, seed: u64) -> Result<Option<RoofMotion>, ScenarioError> {
    if !roof.series_file.is_empty() {
        return Ok(Some(RoofMotion::from_series(read_series(
            &roof.series_file,
        )?)));
    }
    if !roof.psd_file.is_empty() {
        let psd = read_psd(&roof.psd_file)?;
        return Ok(Some(RoofMotion::from_psd(&psd, RoofConfig::SINES, seed)));
    }
    Ok((roof.rms_mm > 0.0).then(|| {
        RoofMotion::flat_band(
            roof.rms_mm * 1e-3,
            roof.f_min_hz,
            roof.f_max_hz,
            RoofConfig::SINES,
            seed,
        )
    }))
}
