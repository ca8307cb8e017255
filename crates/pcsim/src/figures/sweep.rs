//! `pcsim plot`: σ against the delay from a sweep's results, and run traces overlaid.

use super::column_label;
use crate::charts::{LineMarks, LinePlot, Panel, Series};
use pcs_sim::sweep::{CaseResult, DelayMode};

/// "contact force Fc, raw (N)" → "contact force Fc, raw".
fn without_unit(label: &str) -> &str {
    match label.rfind(" (") {
        Some(i) if label.ends_with(')') => &label[..i],
        _ => label,
    }
}

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map_or_else(String::new, |f| f.to_uppercase().chain(c).collect())
}

/// The reason a sweep row has no σ, for the figure: its verdict when that is not `ok` (`None`:
/// the row has a σ).
pub fn row_reason(r: &CaseResult) -> Option<String> {
    match r.ok_std_n() {
        Some(v) if v.is_finite() => None,
        Some(_) => Some("no σ".to_string()),
        None => Some(r.verdict.name().to_string()),
    }
}

/// σ of the 20 Hz force against the delay, one panel per delay mode present in `rows` (sharing
/// the delay axis), one curve per controller; a row without σ is a no-value glyph with its
/// reason; the uncontrolled σ is a reference line.
pub fn sigma_vs_delay(rows: &[CaseResult]) -> String {
    let modes: Vec<DelayMode> = DelayMode::MODES
        .into_iter()
        .filter(|m| rows.iter().any(|r| r.delay_mode == *m))
        .collect();
    let mut names: Vec<&str> = Vec::new();
    for r in rows {
        let n = r.controller.name();
        if n != "none" && !names.contains(&n) {
            names.push(n);
        }
    }
    // The reference line: the uncontrolled row, only when its verdict is `ok`.
    let base = rows.iter().find(|r| {
        r.delay_mode == DelayMode::None
            && r.controller.name() == "none"
            && r.ok_std_n().is_some_and(f64::is_finite)
    });
    let panel_for = |mode: DelayMode, first: bool| -> Panel {
        let mut p = Panel::new(format!("σ of Fc, {} delay (N)", mode.name())).from_zero();
        for name in &names {
            let mut pts: Vec<(f64, Result<f64, String>)> = rows
                .iter()
                .filter(|r| {
                    r.controller.name() == *name
                        && (r.delay_mode == DelayMode::None || r.delay_mode == mode)
                })
                .map(|r| {
                    let d = r.sensor_delay_ms.max(r.actuator_delay_ms);
                    (d, row_reason(r).map_or(Ok(r.std_n), Err))
                })
                .collect();
            pts.sort_by(|x, y| x.0.total_cmp(&y.0));
            let s = Series::from_results(if first { *name } else { "" }, pts);
            p = p.series(s);
        }
        if let Some(b) = base {
            p = p.hline(
                b.std_n,
                if first {
                    format!("no control {:.2} N", b.std_n)
                } else {
                    String::new()
                },
            );
        }
        p
    };
    let n = modes.len().max(1);
    let mut plot = LinePlot::new(
        "σ of the 20 Hz contact force against the delay, per delay mode",
        "delay of the sensor, the actuator or each, d (ms)",
        "",
    )
    .size(760.0, 150.0 + 180.0 * n as f64);
    plot.main_fraction = 1.0 / n as f64;
    match modes.split_first() {
        None => {
            plot.main = panel_for(DelayMode::Both, true);
        }
        Some((first, rest)) => {
            plot.main = panel_for(*first, true);
            for m in rest {
                plot = plot.lower_panel(panel_for(*m, false));
            }
        }
    }
    plot.render()
}

/// Several traces of one column against position or time, labelled by `labels`; with `marks`
/// (position only) the supports, joints and statistics window of the line.
pub fn traces(
    x_col: &str,
    y_col: &str,
    series: Vec<(String, Vec<f64>, Vec<f64>)>,
    marks: Option<LineMarks>,
) -> String {
    let xl = column_label(x_col);
    let yl = column_label(y_col);
    let mut plot = LinePlot::new(
        capitalised(&format!(
            "{} against {}",
            without_unit(&yl),
            without_unit(&xl)
        )),
        xl,
        yl,
    )
    .size(900.0, 440.0);
    for (label, xs, ys) in series {
        plot = plot.series(Series::from_xy(label, &xs, &ys));
    }
    if let Some(m) = marks {
        plot = plot.line_marks(m);
    }
    plot.render()
}
