//! Hand-written, deterministic SVG charts for the paper's figures and every other figure the
//! program writes. Nothing here knows about pantographs; [`crate::figures`] builds the figures.
//!
//! | module | what it holds |
//! |---|---|
//! | [`text`] | escaping, typeset numbers, text-width estimates (DejaVu Sans advances), wrapping |
//! | [`doc`] | the SVG document writer ([`Svg`], [`Text`], [`Rect`]) |
//! | [`axis`] | linear and log axes: range, ticks that never collide, labels, data→pixel maps |
//! | [`legend`] | legends measured before placing, markers, no-value glyphs, off-scale triangles |
//! | [`line`] | [`LinePlot`] (one or two panels, reference lines, [`LineMarks`]) |
//! | [`bar`] | [`BarChart`] |
//! | [`surface`] | [`SurfacePlot`] (Fig. 9) |
//! | [`layout`] | composites ([`side_by_side`], [`stack`], [`fit`] into the report's width) |
//! | [`diagram`] | a canvas for block diagrams |
//! | [`check`] | reads the text boxes back from written SVG and reports any outside its `<svg>` |
//!
//! Guarantees (tested in `tests/svg.rs` and `tests/figures.rs`):
//! - every render returns a complete `<svg>` element with `width`, `height` and `viewBox`;
//! - the output is byte-deterministic: coordinates are written with two decimals, no ids, no
//!   hashing, no clock;
//! - text is XML-escaped and never leaves its `<svg>`: titles, axis labels and legend entries
//!   wrap, margins follow the widest tick label, and a legend that would squeeze the plot goes
//!   under it ([`check::text_overflows`] verifies the written document);
//! - no silent caps: a value beyond a fixed axis range is a triangle at the edge with its value;
//!   a point without a value (a run that did not give one) is a glyph with the reason in the
//!   legend ([`Series::from_results`], [`BarSeries::from_results`]);
//! - every axis has at least two labelled ticks whose labels do not collide;
//! - an isolated point (between gaps) gets a marker; a panel with nothing to draw says so;
//! - long series are decimated per pixel column keeping the first, minimum, maximum and last
//!   point of each column ([`decimate_min_max`]), so peaks survive;
//! - lines are clipped to the plot area by hand (Liang–Barsky), so no `clipPath` ids are needed
//!   and many plots can be inlined in one HTML page without id clashes.

pub mod axis;
pub mod bar;
pub mod check;
pub mod diagram;
pub mod doc;
pub mod layout;
pub mod legend;
pub mod line;
pub mod surface;
pub mod text;

pub use axis::{nice_step, nice_ticks, tick_label, Scale};
pub use bar::{BarChart, BarSeries};
pub use doc::{Rect, Svg, Text};
pub use layout::{fit, grid, side_by_side, stack, REPORT_WIDTH};
pub use line::{
    decimate_min_max, LegendPos, LineMarks, LinePlot, Panel, RefLine, Series, Style, PANEL_GAP,
};
pub use surface::{viridis, SurfacePlot};
pub use text::xml_escape;

/// The Okabe–Ito colour-blind-safe palette, black and yellow left out (black is kept for
/// reference curves such as a model mean, yellow is faint on white), then three darker tones.
pub const PALETTE: [&str; 8] = [
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#7F3C8D", "#8C6D31",
];

/// The image size a chart's `size(width, height)` sets, px: at least 200 × 150, and the default
/// 720 × 420 for a value that is not finite.
pub(crate) fn chart_size(width: f64, height: f64) -> (f64, f64) {
    let or = |v: f64, min: f64, default: f64| if v.is_finite() { v.max(min) } else { default };
    (or(width, 200.0, 720.0), or(height, 150.0, 420.0))
}
