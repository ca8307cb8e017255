//! The contact force span by span along the line (`spans.svg` of `pcsim run`): σ, the mean and
//! the extremes of the low-passed force over each span, and the wire's uplift at each support
//! as the pantograph passes it, over the line's supports, joints and statistics window.

use crate::charts::{LineMarks, LinePlot, Panel, Series, Style, PALETTE};
use pcs_sim::metrics::SpanStats;

/// The per-span figure. `verdict` is the run's verdict: a run whose verdict is not `ok` is
/// drawn as evidence, its verdict in every series label. `no_uplift`: why there is no uplift to
/// draw (no full trace, a trailing pantograph), which the panel then says; `None` draws it.
pub fn spans(
    rows: &[SpanStats],
    marks: LineMarks,
    verdict: &str,
    no_uplift: Option<&str>,
) -> String {
    let covered: Vec<&SpanStats> = rows.iter().filter(|r| r.samples > 0).collect();
    let mid = |r: &SpanStats| r.start_m + 0.5 * r.length_m;
    let tag = |name: &str| {
        if verdict == "ok" {
            name.to_string()
        } else {
            format!("{name} (run {verdict})")
        }
    };
    let series = |name: &str, colour: usize, f: fn(&SpanStats) -> f64| {
        let pts: Vec<(f64, f64)> = covered
            .iter()
            .map(|r| (mid(r), f(r)))
            .filter(|p| p.1.is_finite())
            .collect();
        Series::new(tag(name), pts)
            .style(Style::LineMarkers)
            .color(PALETTE[colour])
    };
    let end = rows.last().map_or(1.0, |r| r.start_m + r.length_m);
    let mut plot = LinePlot::new(
        "Contact force span by span along the line",
        "position x (m)",
        "σ of Fc over the span, 20 Hz low-pass (N)",
    )
    .size(900.0, 620.0)
    .x_range(0.0, end)
    .y_from_zero()
    .series(series("σ", 0, |r| r.std_n));
    plot = plot.lower_panel(
        Panel::new("Fc over the span, 20 Hz low-pass (N)")
            .series(series("max", 1, |r| r.max_n))
            .series(series("mean", 4, |r| r.mean_n))
            .series(series("min", 2, |r| r.min_n)),
    );
    let uplift: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.uplift_mm.is_finite())
        .map(|r| (r.start_m, r.uplift_mm))
        .collect();
    let up = match no_uplift {
        None => Series::new(tag("uplift as the pantograph passes"), uplift)
            .style(Style::Markers)
            .color(PALETTE[6]),
        Some(why) => Series::absent("uplift", why),
    };
    plot = plot.lower_panel(Panel::new("uplift at the support (mm)").series(up));
    plot.main_fraction = 0.4;
    plot.line_marks(marks).render()
}
