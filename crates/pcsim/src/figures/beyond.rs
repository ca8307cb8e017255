//! `pcsim beyond`: σ against the delay per mode, the traces at 20 + 20 ms and the ILC learning
//! curve.

use crate::charts::{nice_step, LineMarks, LinePlot, Series, Style};

/// Points of one curve: (x, the value or the reason there is none).
pub type Points = Vec<(f64, Result<f64, String>)>;

/// σ against the delay, one curve per controller. The axis starts at 0; when some σ exceed
/// four times the uncontrolled σ the axis stops there and those values are marked at the top
/// edge with their value (the controllers that help stay readable); a point without a value
/// (`Err(reason)`) is a no-value glyph.
pub fn sigma_vs_delay(
    title: &str,
    x_label: &str,
    curves: Vec<(String, Points)>,
    none_sigma_n: Option<f64>,
) -> String {
    let max = curves
        .iter()
        .flat_map(|(_, p)| p.iter())
        .filter_map(|(_, v)| v.as_ref().ok().copied())
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let mut plot = LinePlot::new(title, x_label, "σ of Fc, 20 Hz low-pass (N)")
        .size(760.0, 440.0)
        .y_from_zero();
    if let Some(s0) = none_sigma_n.filter(|s| s.is_finite() && *s > 0.0) {
        let cap = 4.0 * s0;
        if max > cap {
            let step = nice_step(0.0, cap, 5);
            plot = plot.y_range(0.0, (cap / step).ceil() * step);
        }
    }
    for (name, pts) in curves {
        plot = plot.series(Series::from_results(name, pts));
    }
    if let Some(s0) = none_sigma_n {
        plot = plot.hline(s0, format!("no control {s0:.2} N"));
    }
    plot.render()
}

/// A trace's points, or the reason there is none (the verdict of a run that did not complete).
pub type TraceCurve = Result<Vec<(f64, f64)>, String>;

/// Contact-force traces against position with the line's supports, joints and window; a run
/// without a trace is a legend entry with its reason.
pub fn traces(title: &str, curves: Vec<(String, TraceCurve)>, marks: Option<LineMarks>) -> String {
    let mut plot = LinePlot::new(
        title,
        "position x (m)",
        "contact force Fc, 20 Hz low-pass (N)",
    )
    .size(900.0, 440.0);
    for (name, pts) in curves {
        plot = plot.series(match pts {
            Ok(pts) => Series::new(name, pts),
            Err(reason) => Series::absent(name, reason),
        });
    }
    if let Some(m) = marks {
        plot = plot.line_marks(m);
    }
    plot.render()
}

/// The ILC learning curve: σ of the window per trip, with the uncontrolled σ and half of it.
pub fn learning_curve(
    title: &str,
    trips: Vec<(f64, Result<f64, String>)>,
    none_sigma_n: f64,
) -> String {
    let mut plot = LinePlot::new(
        title,
        "learning trip (0: first trip, empty map)",
        "σ of Fc, 20 Hz low-pass (N)",
    )
    .y_from_zero()
    .x_step(1.0)
    .series(Series::from_results("ILC", trips).style(Style::LineMarkers));
    if none_sigma_n.is_finite() {
        plot = plot
            .hline(none_sigma_n, format!("no control {none_sigma_n:.2} N"))
            .hline(0.5 * none_sigma_n, "−50 %");
    }
    plot.render()
}
