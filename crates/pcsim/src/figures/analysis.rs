//! Figures of the linear analysis (`pcs_sim::analysis`): the plant's frequency response and the
//! sensitivity |S(jω)| per delay, one panel per position along the span.

use crate::charts::{LinePlot, Panel, Series, PALETTE};
use pcs_sim::analysis::Analysis;

/// Marks v/s and its harmonics inside the frequency grid (at most 6 lines, labelled `v/s`,
/// `2v/s`, …) and fixes the x range to the grid.
fn mark_harmonics(mut plot: LinePlot, a: &Analysis) -> LinePlot {
    let (lo, hi) = (a.freq_hz[0], *a.freq_hz.last().unwrap_or(&a.freq_hz[0]));
    plot = plot.x_range(lo, hi);
    for n in 1..=6 {
        let f = n as f64 * a.span_passing_hz;
        if f >= lo && f <= hi {
            let label = if n == 1 {
                format!("v/s = {:.2} Hz", a.span_passing_hz)
            } else {
                format!("{n}v/s")
            };
            plot = plot.vline(f, label);
        }
    }
    plot
}

/// A wrapped phase in degrees with a gap (NaN) where it jumps by more than 180° between
/// neighbouring frequencies, so a wrap is not drawn as a vertical stroke across the panel.
fn phase_with_gaps(freq: &[f64], deg: &[f64]) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(deg.len() + 8);
    for (i, (&f, &p)) in freq.iter().zip(deg).enumerate() {
        if i > 0 && (p - deg[i - 1]).abs() > 180.0 {
            out.push((f, f64::NAN));
        }
        out.push((f, p));
    }
    out
}

/// The plant's frequency response: |P| (log–log) over the wrapped phase (ticks every 90°),
/// one curve per position, the same colour in both panels.
pub fn plant(a: &Analysis) -> String {
    let mut plot = LinePlot::new(
        "Plant P = ΔFc/Δu: contact force per hinge torque, linearised standing pantograph",
        "frequency f (Hz)",
        "gain |P| (N per N m)",
    )
    .size(760.0, 460.0)
    .x_log()
    .y_log();
    let mut lower = Panel::new("phase of P (°)")
        .y_range(-180.0, 180.0)
        .y_step(90.0);
    for (pi, p) in a.plant.iter().enumerate() {
        let (pos, x) = a.positions[pi];
        let name = format!("{} (x = {:.2} m)", pos.label(), x);
        let mag: Vec<f64> = p.iter().map(|z| z.abs()).collect();
        let ph: Vec<f64> = p.iter().map(|z| z.arg().to_degrees()).collect();
        plot = plot.series(Series::from_xy(name, &a.freq_hz, &mag));
        lower = lower.series(Series::new("", phase_with_gaps(&a.freq_hz, &ph)));
    }
    plot = mark_harmonics(plot, a);
    plot.lower_panel(lower).render()
}

/// |S| against frequency: one panel per position, one curve per total delay (the same colour
/// in every panel), |S| = 1 marked (above it feedback amplifies the force fluctuation).
pub fn sensitivity(a: &Analysis, title: &str) -> String {
    let npos = a.positions.len().max(1);
    let height = 150.0 + 180.0 * npos as f64;
    let label = |pi: usize| {
        a.positions
            .get(pi)
            .map_or_else(String::new, |(p, _)| match p.label().as_str() {
                "support" => "|S| at a support".to_string(),
                "mid" => "|S| at mid-span".to_string(),
                "quarter" => "|S| at a quarter span".to_string(),
                f => format!("|S| at span fraction {f}"),
            })
    };
    let mut plot = LinePlot::new(title, "frequency f (Hz)", label(0))
        .size(760.0, height)
        .x_log()
        .y_log()
        .hline(1.0, "|S| = 1");
    plot.main_fraction = 1.0 / npos as f64;
    let mut lower: Vec<Panel> = (1..npos)
        .map(|pi| Panel::new(label(pi)).y_log().hline(1.0, ""))
        .collect();
    for l in &a.loops {
        let di = a
            .delays_ms
            .iter()
            .position(|&d| d == l.delay_ms)
            .unwrap_or(0);
        let colour = PALETTE[di % PALETTE.len()];
        let name = match l.unstable_poles {
            Some(n) if n > 0 => format!("τ = {} ms (unstable loop)", l.delay_ms),
            _ => format!("τ = {} ms", l.delay_ms),
        };
        if l.position == 0 {
            plot = plot.series(Series::from_xy(name, &a.freq_hz, &l.s_mag).color(colour));
        } else if let Some(p) = lower.get_mut(l.position - 1) {
            p.series
                .push(Series::from_xy("", &a.freq_hz, &l.s_mag).color(colour));
        }
    }
    for p in lower {
        plot = plot.lower_panel(p);
    }
    mark_harmonics(plot, a).render()
}
