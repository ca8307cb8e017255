//! [`LinePlot`]: x–y series on linear or log axes, in one panel or two stacked panels that share
//! the x axis, with reference lines, the line's supports, busbar joints and statistics window
//! ([`LineMarks`]), and two kinds of honest markers:
//!
//! - a point without a value ([`Series::missing`], e.g. a run whose verdict is not `ok`) is a
//!   glyph in the series colour at the top edge of the plot area, one glyph per distinct
//!   reason, explained in the legend;
//! - a value beyond a fixed axis range is a filled triangle at that edge with the value written
//!   next to it (never a silent cap).
//!
//! A series with exactly the values of an earlier series of its panel (the same points, gaps and
//! no-value reasons, e.g. two delay modes that give the same run) would hide under it. It is
//! drawn over it in equal dashes and gaps ([`OVERLAY_DASH`]), so that both colours alternate
//! along the shared line, its markers as dots inside the earlier ones, and its legend entry says
//! "(same as …)" with a swatch drawn the same way.
//!
//! Layout is measured, not guessed: the title and axis labels wrap, margins follow the widest
//! tick label, the legend goes beside the plot or, when that would make the plot too narrow, in
//! columns under it, and the figure grows to hold it.

use super::axis::{make_ticks, valid_for, AxisSpec, Map, Scale, Tick, Ticks};
use super::doc::{Rect, Svg, Text, TITLE_FONT};
use super::legend::{
    draw_glyph, draw_marker, draw_off_scale, draw_overlay_marker, Glyph, Legend, LegendEntry,
    Swatch, OVERLAY_DASH,
};
use super::text::{text_width, trim_num, wrap_balanced};
use super::{chart_size, PALETTE};
use std::fmt::Write;

/// Vertical gap between the two panels of a stacked [`LinePlot`], px.
pub const PANEL_GAP: f64 = 18.0;
const TICK_FONT: f64 = 11.0;
const LABEL_FONT: f64 = 13.0;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Style {
    /// A polyline through the points (an isolated point gets a marker).
    #[default]
    Line,
    /// A marker at each point.
    Markers,
    /// Both.
    LineMarkers,
}

/// One data series of a [`LinePlot`].
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry (empty: not listed in the legend).
    pub name: String,
    /// Data points (x, y) in the axes' units.
    pub points: Vec<(f64, f64)>,
    /// Colour (any SVG colour); `None`: the panel's next [`PALETTE`] colour.
    pub color: Option<String>,
    /// Line, markers or both.
    pub style: Style,
    /// Draw the line dashed.
    pub dashed: bool,
    /// Line width, px.
    pub width: f64,
    /// x positions that have no value, with the reason (e.g. a run's verdict).
    pub missing: Vec<(f64, String)>,
    /// The whole series has no curve, for this reason (listed in the legend as such).
    pub absent: Option<String>,
}

impl Series {
    /// A solid line series with a palette colour.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points,
            color: None,
            style: Style::Line,
            dashed: false,
            width: 1.5,
            missing: Vec::new(),
            absent: None,
        }
    }
    /// Builds a series from separate x and y slices (the shorter length wins).
    pub fn from_xy(name: impl Into<String>, x: &[f64], y: &[f64]) -> Self {
        Self::new(name, x.iter().copied().zip(y.iter().copied()).collect())
    }
    /// A line-and-markers series from (x, value or reason) pairs: `Ok(y)` is a point,
    /// `Err(reason)` a no-value glyph at x (the verdict API: e.g. `Err("diverged")`).
    pub fn from_results<S: Into<String>>(
        name: impl Into<String>,
        values: impl IntoIterator<Item = (f64, Result<f64, S>)>,
    ) -> Self {
        let mut s = Self::new(name, Vec::new()).style(Style::LineMarkers);
        for (x, v) in values {
            match v {
                Ok(y) => s.points.push((x, y)),
                Err(r) => {
                    // A gap in the line: no segment is drawn across a point without a value.
                    s.points.push((x, f64::NAN));
                    s.missing.push((x, r.into()));
                }
            }
        }
        s
    }
    /// A named series that has no curve at all, for `reason` (e.g. the run diverged): listed in
    /// the legend as "NAME: no curve (REASON)".
    pub fn absent(name: impl Into<String>, reason: impl Into<String>) -> Self {
        let mut s = Self::new(name, Vec::new());
        s.absent = Some(reason.into());
        s
    }
    /// Marks x as having no value, for `reason`.
    pub fn missing(mut self, x: f64, reason: impl Into<String>) -> Self {
        self.missing.push((x, reason.into()));
        self
    }
    /// Sets the colour.
    pub fn color(mut self, c: impl Into<String>) -> Self {
        self.color = Some(c.into());
        self
    }
    /// Sets the style.
    pub fn style(mut self, s: Style) -> Self {
        self.style = s;
        self
    }
    /// Draws the line dashed.
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
    /// Sets the line width in px.
    pub fn line_width(mut self, w: f64) -> Self {
        self.width = w;
        self
    }
}

impl Series {
    /// Whether `self` draws exactly what `other` draws: the same points (x and y to the bit,
    /// gaps in the same places), the same no-value points and reasons, and something to draw.
    pub fn same_values(&self, other: &Series) -> bool {
        let same_bits = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        self.absent.is_none()
            && other.absent.is_none()
            && (!self.points.is_empty() || !self.missing.is_empty())
            && self.points.len() == other.points.len()
            && self
                .points
                .iter()
                .zip(&other.points)
                .all(|(a, b)| same_bits(a.0, b.0) && same_bits(a.1, b.1))
            && self.missing.len() == other.missing.len()
            && self
                .missing
                .iter()
                .zip(&other.missing)
                .all(|(a, b)| same_bits(a.0, b.0) && a.1 == b.1)
    }
}

/// For each series of `p`, the first earlier series of the panel with the same values
/// ([`Series::same_values`]), if any.
fn coincident(p: &Panel) -> Vec<Option<usize>> {
    (0..p.series.len())
        .map(|j| (0..j).find(|&i| p.series[j].same_values(&p.series[i])))
        .collect()
}

/// The colour series `i` of a panel is drawn in.
fn series_colour(p: &Panel, i: usize) -> String {
    p.series[i]
        .color
        .clone()
        .unwrap_or_else(|| PALETTE[i % PALETTE.len()].to_string())
}

/// A labelled reference line at a fixed data value.
#[derive(Debug, Clone)]
pub struct RefLine {
    /// Position in data units of the axis it crosses.
    pub value: f64,
    /// Label drawn next to the line (may be empty).
    pub label: String,
}

impl RefLine {
    /// A reference line at `value` with its label.
    pub fn new(value: f64, label: impl Into<String>) -> Self {
        RefLine {
            value,
            label: label.into(),
        }
    }

    /// Draws the label of the line drawn horizontally at `py` (px) across the plot area `r`: at
    /// its right end, above the line where there is room under the area's top, else below it.
    pub(crate) fn label_horizontal(&self, s: &mut Svg, r: &Rect, py: f64) {
        let above = py - 4.0 > r.y0 + 12.0;
        s.text(
            &Text::new(
                r.x1 - 4.0,
                if above { py - 4.0 } else { py + 13.0 },
                self.label.clone(),
            )
            .end()
            .fill("#333333")
            .halo(),
        );
    }
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendPos {
    /// Beside the plot area on the right, or under it when beside would leave the plot less
    /// than about 60 % of the width.
    #[default]
    Right,
    /// In columns under the x-axis label.
    Below,
    /// Boxed in the top-right corner of the plot area.
    TopRight,
    /// Boxed in the top-left corner of the plot area.
    TopLeft,
    /// Boxed in the bottom-right corner of the plot area.
    BottomRight,
    /// Boxed in the bottom-left corner of the plot area.
    BottomLeft,
    /// No legend.
    None,
}

/// The line drawn under force-against-position plots: supports (drawn as the x grid, so the
/// span is the grid), busbar joints (triangles on the x axis) and the statistics window (the
/// stretch outside it shaded). Positions in m.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LineMarks {
    /// Support positions, m.
    pub supports: Vec<f64>,
    /// Busbar-joint positions, m.
    pub joints: Vec<f64>,
    /// Statistics window (start, end), m.
    pub window: Option<(f64, f64)>,
}

/// One panel (y axis, series, horizontal reference lines) of a [`LinePlot`].
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// y-axis label, with unit, e.g. `"contact force Fc (N)"`.
    pub y_label: String,
    /// Fixed y range (data units); `None`: from the data. Values beyond it are marked.
    pub y_range: Option<(f64, f64)>,
    /// y scale.
    pub y_scale: Scale,
    /// Start the (linear) y axis at 0 (σ, magnitudes).
    pub from_zero: bool,
    /// Fixed y tick step (e.g. 90 for a phase in degrees).
    pub y_step: Option<f64>,
    /// Series drawn in this panel.
    pub series: Vec<Series>,
    /// Horizontal reference lines (e.g. the target force f0).
    pub hlines: Vec<RefLine>,
}

impl Panel {
    /// An empty panel with a y label.
    pub fn new(y_label: impl Into<String>) -> Self {
        Panel {
            y_label: y_label.into(),
            ..Default::default()
        }
    }
    /// Adds a series.
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
    /// Fixes the y range.
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }
    /// Uses a log10 y axis.
    pub fn y_log(mut self) -> Self {
        self.y_scale = Scale::Log10;
        self
    }
    /// Starts the y axis at 0.
    pub fn from_zero(mut self) -> Self {
        self.from_zero = true;
        self
    }
    /// Fixes the y tick step.
    pub fn y_step(mut self, step: f64) -> Self {
        self.y_step = Some(step);
        self
    }
    /// Adds a horizontal reference line.
    pub fn hline(mut self, y: f64, label: impl Into<String>) -> Self {
        self.hlines.push(RefLine::new(y, label));
        self
    }
}

/// An x–y line plot, optionally with a second panel stacked below sharing the x axis.
#[derive(Debug, Clone)]
pub struct LinePlot {
    /// Title drawn above the plot (wrapped to the width).
    pub title: String,
    /// x-axis label, with unit, e.g. `"time t (s)"`.
    pub x_label: String,
    /// Fixed x range (data units); `None`: from the data.
    pub x_range: Option<(f64, f64)>,
    /// x scale.
    pub x_scale: Scale,
    /// Fixed x tick step.
    pub x_step: Option<f64>,
    /// The main (top) panel.
    pub main: Panel,
    /// Further panels below the main one, sharing its x axis.
    pub lower: Vec<Panel>,
    /// Fraction of the panels' height given to the main panel when there are lower panels
    /// (the others share the rest equally).
    pub main_fraction: f64,
    /// Vertical reference lines (e.g. span-passing frequency v/s and harmonics).
    pub vlines: Vec<RefLine>,
    /// Supports, joints and statistics window (force-against-position plots).
    pub marks: Option<LineMarks>,
    /// Legend placement.
    pub legend: LegendPos,
    /// Image width, px.
    pub width: f64,
    /// Image height, px, without a legend placed below (which adds its own height).
    pub height: f64,
}

impl LinePlot {
    /// A 720 × 420 px plot with the given title and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        LinePlot {
            title: title.into(),
            x_label: x_label.into(),
            x_range: None,
            x_scale: Scale::Linear,
            x_step: None,
            main: Panel::new(y_label),
            lower: Vec::new(),
            main_fraction: 0.62,
            vlines: Vec::new(),
            marks: None,
            legend: LegendPos::Right,
            width: 720.0,
            height: 420.0,
        }
    }
    /// Sets the image size in px (clamped to at least 200 × 150).
    pub fn size(mut self, width: f64, height: f64) -> Self {
        (self.width, self.height) = chart_size(width, height);
        self
    }
    /// Adds a series to the main panel.
    pub fn series(mut self, s: Series) -> Self {
        self.main.series.push(s);
        self
    }
    /// Fixes the x range.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }
    /// Fixes the main panel's y range (values beyond it are marked).
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.main.y_range = Some((lo, hi));
        self
    }
    /// Starts the main panel's y axis at 0.
    pub fn y_from_zero(mut self) -> Self {
        self.main.from_zero = true;
        self
    }
    /// Uses a log10 x axis.
    pub fn x_log(mut self) -> Self {
        self.x_scale = Scale::Log10;
        self
    }
    /// Fixes the x tick step.
    pub fn x_step(mut self, step: f64) -> Self {
        self.x_step = Some(step);
        self
    }
    /// Uses a log10 y axis on the main panel.
    pub fn y_log(mut self) -> Self {
        self.main.y_scale = Scale::Log10;
        self
    }
    /// Adds a vertical reference line (drawn in every panel, labelled in the main one).
    pub fn vline(mut self, x: f64, label: impl Into<String>) -> Self {
        self.vlines.push(RefLine::new(x, label));
        self
    }
    /// Adds a horizontal reference line to the main panel.
    pub fn hline(mut self, y: f64, label: impl Into<String>) -> Self {
        self.main.hlines.push(RefLine::new(y, label));
        self
    }
    /// Sets the legend placement.
    pub fn legend(mut self, pos: LegendPos) -> Self {
        self.legend = pos;
        self
    }
    /// Adds a panel below the main one (and any added before), sharing the x axis.
    pub fn lower_panel(mut self, p: Panel) -> Self {
        self.lower.push(p);
        self
    }
    /// Draws the line's supports (as the x grid), joints and statistics window.
    pub fn line_marks(mut self, m: LineMarks) -> Self {
        self.marks = Some(m);
        self
    }

    fn panels(&self) -> Vec<&Panel> {
        std::iter::once(&self.main)
            .chain(self.lower.iter())
            .collect()
    }

    fn in_x(&self, x: f64) -> bool {
        valid_for(self.x_scale, x)
            && match self.x_range {
                Some((a, b)) if b > a => x >= a && x <= b,
                _ => true,
            }
    }

    /// The distinct no-value reasons in order of first appearance.
    fn reasons(&self) -> Vec<String> {
        let mut v: Vec<String> = Vec::new();
        for p in self.panels() {
            for s in &p.series {
                for (x, r) in &s.missing {
                    if self.in_x(*x) && !v.contains(r) {
                        v.push(r.clone());
                    }
                }
            }
        }
        v
    }

    fn any_off_scale(&self) -> bool {
        self.panels().iter().any(|p| {
            p.y_range.is_some_and(|(lo, hi)| {
                p.series.iter().any(|s| {
                    s.points.iter().any(|&(x, y)| {
                        self.in_x(x) && valid_for(p.y_scale, y) && (y > hi || y < lo)
                    })
                })
            })
        })
    }

    fn visible_x_range(&self) -> Option<(f64, f64)> {
        let mut e = Extent::default();
        for p in self.panels() {
            for s in &p.series {
                for &(x, y) in &s.points {
                    if valid_for(self.x_scale, x) && valid_for(p.y_scale, y) {
                        e.add(x);
                    }
                }
                for (x, _) in &s.missing {
                    if valid_for(self.x_scale, *x) {
                        e.add(*x);
                    }
                }
            }
        }
        if e.get().is_some() {
            for v in &self.vlines {
                if valid_for(self.x_scale, v.value) {
                    e.add(v.value);
                }
            }
        }
        match self.x_range {
            Some((a, b)) if valid_for(self.x_scale, a) && valid_for(self.x_scale, b) && b > a => {
                Some((a, b))
            }
            _ => e.get(),
        }
    }

    fn legend_entries(&self) -> Vec<LegendEntry> {
        let mut v: Vec<LegendEntry> = Vec::new();
        let panels = self.panels();
        for p in &panels {
            let same = coincident(p);
            for (i, s) in p.series.iter().enumerate() {
                if s.name.is_empty() {
                    continue;
                }
                let colour = series_colour(p, i);
                // "(same as …)" only when it holds in every panel that has this series (the
                // lower panels of a stacked plot repeat the series of the first, unnamed).
                let under = same[i].filter(|&k| {
                    !p.series[k].name.is_empty()
                        && panels
                            .iter()
                            .all(|q| q.series.len() <= i || coincident(q)[i] == Some(k))
                });
                let e = match &s.absent {
                    Some(r) if s.points.is_empty() => LegendEntry {
                        swatch: Swatch::Line {
                            colour,
                            dashed: true,
                            marker: false,
                            under: None,
                        },
                        text: format!("{}: no curve ({r})", s.name),
                    },
                    _ => LegendEntry {
                        swatch: Swatch::Line {
                            colour,
                            dashed: s.dashed,
                            marker: s.style != Style::Line,
                            under: under.map(|k| series_colour(p, k)),
                        },
                        text: match under {
                            Some(k) => format!("{} (same as {})", s.name, p.series[k].name),
                            None => s.name.clone(),
                        },
                    },
                };
                if !v.contains(&e) {
                    v.push(e);
                }
            }
        }
        if let (Some(m), Some((lo, hi))) = (&self.marks, self.visible_x_range()) {
            let inside = |x: &f64| *x >= lo && *x <= hi;
            if m.supports.iter().any(inside) {
                v.push(LegendEntry {
                    swatch: Swatch::Grid,
                    text: "support (grid line)".into(),
                });
            }
            if m.joints.iter().any(inside) {
                v.push(LegendEntry {
                    swatch: Swatch::Tick,
                    text: "busbar joint".into(),
                });
            }
            if let Some((a, b)) = m.window {
                if lo < a || hi > b {
                    v.push(LegendEntry {
                        swatch: Swatch::Band(OUTSIDE_FILL.into()),
                        text: "outside the statistics window".into(),
                    });
                }
            }
        }
        if self.any_off_scale() {
            v.push(LegendEntry {
                swatch: Swatch::OffScale,
                text: "beyond the axis (value written)".into(),
            });
        }
        for (i, r) in self.reasons().iter().enumerate() {
            v.push(LegendEntry {
                swatch: Swatch::Glyph(Glyph::nth(i)),
                text: format!("no value: {r}"),
            });
        }
        v
    }

    /// The pixel rectangle of the whole plotting region (both panels when stacked), as
    /// [`LinePlot::render`] lays it out.
    pub fn plot_area(&self) -> Rect {
        self.layout().area
    }

    fn layout(&self) -> Layout {
        let w = self.width;
        let title = if self.title.is_empty() {
            Vec::new()
        } else {
            wrap_balanced(&self.title, TITLE_FONT, true, w - 24.0)
        };
        let top = if title.is_empty() {
            16.0
        } else {
            14.0 + 19.0 * title.len() as f64 + 8.0
        };
        let entries = if self.legend == LegendPos::None {
            Vec::new()
        } else {
            self.legend_entries()
        };
        let mut pos = self.legend;
        let mut legend = Legend::column(&entries, (0.28 * w).max(110.0));
        let x_label_lines = wrap_balanced(&self.x_label, LABEL_FONT, false, w - 40.0).len();
        let panels_h = self.height - (44.0 + 16.0 * x_label_lines as f64 - 4.0) - top;
        if pos == LegendPos::Right && (legend.w > 0.4 * w || legend.h > panels_h) {
            pos = LegendPos::Below;
        }
        if pos == LegendPos::Below {
            legend = Legend::rows(&entries, w - 24.0);
        }
        let x_label = wrap_balanced(&self.x_label, LABEL_FONT, false, w - 40.0);
        let below_h = if pos == LegendPos::Below && !legend.is_empty() {
            legend.h + 6.0
        } else {
            0.0
        };
        let bottom = 44.0 + 16.0 * x_label.len() as f64 - 4.0;
        let height = self.height + below_h;
        let y1 = (self.height - bottom).max(top + 40.0);
        let right_legend = if pos == LegendPos::Right && !legend.is_empty() {
            legend.w + 14.0
        } else {
            0.0
        };

        // Vertical layout of the panels.
        let panels = self.panels();
        let rects_y: Vec<(f64, f64)> = if panels.len() == 1 {
            vec![(top, y1)]
        } else {
            let f = if self.main_fraction.is_finite() {
                self.main_fraction.clamp(0.2, 0.8)
            } else {
                0.62
            };
            let n = panels.len();
            let avail = y1 - top - PANEL_GAP * (n - 1) as f64;
            let h1 = avail * f;
            let hk = avail * (1.0 - f) / (n - 1) as f64;
            let mut v = vec![(top, top + h1)];
            for k in 0..n - 1 {
                let a = top + h1 + PANEL_GAP + k as f64 * (hk + PANEL_GAP);
                v.push((a, a + hk));
            }
            v
        };
        // y ticks (they depend on the heights only).
        let mut yticks = Vec::new();
        let mut ylabels = Vec::new();
        for (p, &(a, b)) in panels.iter().zip(&rects_y) {
            let data = self.y_extent(p);
            let spec = AxisSpec {
                range: p.y_range,
                scale: p.y_scale,
                from_zero: p.from_zero,
                step: p.y_step,
                pad: true,
            };
            yticks.push(make_ticks(&spec, data, b - a, 40.0, &|_| TICK_FONT + 4.0));
            ylabels.push(wrap_balanced(
                &p.y_label,
                LABEL_FONT,
                false,
                (b - a - 4.0).max(40.0),
            ));
        }
        let strip_label = if panels.iter().any(|p| self.strip_rows(p) > 0) {
            text_width("no value", 10.0, false)
        } else {
            0.0
        };
        let tick_w = yticks
            .iter()
            .map(|t| t.max_label_width(TICK_FONT))
            .fold(strip_label, f64::max);
        let ylab_lines = ylabels.iter().map(|l| l.len()).max().unwrap_or(1);
        let x0 = (8.0 + 16.0 * ylab_lines as f64 + 8.0 + tick_w + 8.0).max(48.0);

        // x ticks, with room on the right for half the last label.
        // The x axis spans the data exactly (a trace ends where it ends), unless fixed.
        let xdata = self.visible_x_range();
        let xspec = AxisSpec {
            range: self.x_range.or(xdata.filter(|(a, b)| b > a)),
            scale: self.x_scale,
            step: self.x_step,
            ..Default::default()
        };
        let xlab = |s: &str| text_width(s, TICK_FONT, false);
        let mut right = 16.0;
        let mut x1 = (w - right - right_legend).max(x0 + 40.0);
        let mut xt = self.x_ticks(&xspec, xdata, x1 - x0, &xlab);
        for _ in 0..2 {
            let last = xt
                .ticks
                .iter()
                .rev()
                .find(|t| t.major && !t.label.is_empty())
                .map_or(0.0, |t| {
                    let m = Map::new(&xt, self.x_scale, x0, x1);
                    xlab(&t.label) / 2.0 - (x1 - m.map(t.v)) + 4.0
                });
            if last <= right - 0.01 {
                break;
            }
            right = last.max(16.0);
            x1 = (w - right - right_legend).max(x0 + 40.0);
            xt = self.x_ticks(&xspec, xdata, x1 - x0, &xlab);
        }
        let area = Rect {
            x0,
            y0: top,
            x1,
            y1,
        };
        // Each panel with points that have no value gets a strip above its data area for the
        // glyphs, so they never read as data.
        let mut strips = Vec::new();
        let rects = rects_y
            .iter()
            .zip(&panels)
            .map(|(&(a, b), p)| {
                let rows = self.strip_rows(p);
                // Glyph rows of 11 px, and 8 px below the strip so that its label stays clear
                // of the panel's top tick label.
                let h = if rows == 0 {
                    0.0
                } else {
                    12.0 + 11.0 * rows as f64
                };
                let h = h.min((b - a) * 0.4);
                strips.push(if rows == 0 {
                    None
                } else {
                    Some(Rect {
                        x0,
                        y0: a,
                        x1,
                        y1: a + h - 8.0,
                    })
                });
                Rect {
                    x0,
                    y0: a + h,
                    x1,
                    y1: b,
                }
            })
            .collect();
        Layout {
            strips,
            title,
            x_label,
            ylabels,
            area,
            rects,
            xt,
            yticks,
            legend,
            pos,
            height,
        }
    }

    fn x_ticks(
        &self,
        spec: &AxisSpec,
        data: Option<(f64, f64)>,
        length: f64,
        lab: &dyn Fn(&str) -> f64,
    ) -> Ticks {
        let t = make_ticks(spec, data, length, 80.0, lab);
        let Some(m) = &self.marks else {
            return t;
        };
        // Supports as the grid: every support in range is a tick, labelled every k-th so the
        // labels do not collide.
        let sup: Vec<f64> = m
            .supports
            .iter()
            .copied()
            .filter(|&s| s >= t.lo - 1e-9 && s <= t.hi + 1e-9)
            .collect();
        if sup.len() < 2 || self.x_scale != Scale::Linear {
            return t;
        }
        let spacing = length * (sup[1] - sup[0]) / (t.hi - t.lo);
        let labels: Vec<String> = sup.iter().map(|&s| trim_num(s, 2)).collect();
        let widest = labels.iter().map(|l| lab(l)).fold(0.0, f64::max);
        let mut k = 1;
        while spacing * (k as f64) < widest + 8.0 && k < sup.len() {
            k += 1;
        }
        let ticks = sup
            .iter()
            .zip(labels)
            .enumerate()
            .map(|(i, (&v, l))| Tick {
                v,
                label: if i % k == 0 { l } else { String::new() },
                major: true,
            })
            .collect();
        Ticks {
            lo: t.lo,
            hi: t.hi,
            ticks,
        }
    }

    /// The row of each series in a panel's no-value strip (`None`: it has no such point).
    fn strip_row(&self, p: &Panel) -> Vec<Option<usize>> {
        let mut n = 0;
        p.series
            .iter()
            .map(|s| {
                if s.missing.iter().any(|m| self.in_x(m.0)) {
                    n += 1;
                    Some(n - 1)
                } else {
                    None
                }
            })
            .collect()
    }

    /// Rows of no-value glyphs a panel needs: one per series that has such a point.
    fn strip_rows(&self, p: &Panel) -> usize {
        self.strip_row(p).iter().flatten().count()
    }

    fn y_extent(&self, p: &Panel) -> Option<(f64, f64)> {
        let mut ys = Extent::default();
        for sr in &p.series {
            for &(x, y) in &sr.points {
                if self.in_x(x) && valid_for(p.y_scale, y) {
                    ys.add(y);
                }
            }
        }
        // Reference lines are in range even without data (a plot whose every point has no
        // value still shows, e.g., the uncontrolled σ).
        for h in &p.hlines {
            if valid_for(p.y_scale, h.value) {
                ys.add(h.value);
            }
        }
        ys.get()
    }

    /// Renders the plot as a complete SVG document.
    pub fn render(&self) -> String {
        let l = self.layout();
        let mut s = Svg::new(self.width, l.height);
        // The title centred over the plot area, moved in as far as it needs to stay inside.
        let half = l
            .title
            .iter()
            .map(|t| text_width(t, TITLE_FONT, true) / 2.0)
            .fold(0.0, f64::max);
        let cx = ((l.area.x0 + l.area.x1) / 2.0)
            .min(self.width - 10.0 - half)
            .max(10.0 + half);
        s.title(&l.title, cx, 14.0 + 15.0);
        let xm = Map::new(&l.xt, self.x_scale, l.area.x0, l.area.x1);
        let panels = self.panels();
        let reasons = self.reasons();
        for (pi, p) in panels.iter().enumerate() {
            let r = l.rects[pi];
            let yt = &l.yticks[pi];
            let ym = Map::new(yt, p.y_scale, r.y1, r.y0);
            let last = pi + 1 == panels.len();
            self.draw_background(&mut s, &r, &xm, &l.xt, &ym, yt);
            if let Some(st) = l.strips[pi] {
                s.rect(st, "#f6f6f6", Some("#bbbbbb"));
                s.text(
                    &Text::new(st.x0 - 6.0, (st.y0 + st.y1) / 2.0 + 3.5, "no value")
                        .size(10.0)
                        .end()
                        .fill("#555555"),
                );
            }
            // Reference lines under the data.
            for v in &self.vlines {
                let Some(px) = reference_px(self.x_scale, &xm, v.value, (r.x0, r.x1)) else {
                    continue;
                };
                s.line((px, r.y0), (px, r.y1), "#555555", 1.0, Some("4 3"));
                if pi == 0 && !v.label.is_empty() {
                    s.text(
                        &Text::new(px - 3.0, r.y0 + 4.0, v.label.clone())
                            .end()
                            .vertical()
                            .fill("#333333")
                            .halo(),
                    );
                }
            }
            for h in &p.hlines {
                let Some(py) = reference_px(p.y_scale, &ym, h.value, (r.y0, r.y1)) else {
                    continue;
                };
                s.line((r.x0, py), (r.x1, py), "#555555", 1.0, Some("6 3"));
                if !h.label.is_empty() {
                    h.label_horizontal(&mut s, &r, py);
                }
            }
            // Data.
            let mut drawn = false;
            let rows = self.strip_row(p);
            let same = coincident(p);
            let mut off_marks: Vec<(f64, bool)> = Vec::new();
            for (si, sr) in p.series.iter().enumerate() {
                let colour = series_colour(p, si);
                let overlay = same[si].is_some();
                drawn |= draw_series(
                    &mut s,
                    sr,
                    &colour,
                    overlay,
                    &xm,
                    &ym,
                    &r,
                    self,
                    p,
                    &mut off_marks,
                );
                for (x, reason) in &sr.missing {
                    if !self.in_x(*x) {
                        continue;
                    }
                    let px = xm.map(*x);
                    let k = rows[si].unwrap_or(0);
                    let g = Glyph::nth(reasons.iter().position(|q| q == reason).unwrap_or(0));
                    if let Some(st) = l.strips[pi] {
                        draw_glyph(&mut s, g, (px, st.y0 + 7.5 + 11.0 * k as f64), &colour);
                    }
                    drawn = true;
                }
            }
            if !drawn {
                s.text(
                    &Text::new((r.x0 + r.x1) / 2.0, (r.y0 + r.y1) / 2.0, "no data")
                        .size(14.0)
                        .middle()
                        .fill("#888888"),
                );
            }
            if let Some(m) = &self.marks {
                for &j in &m.joints {
                    let px = xm.map(j);
                    if px >= r.x0 - 0.01 && px <= r.x1 + 0.01 {
                        s.polygon(
                            &[(px - 4.0, r.y1), (px + 4.0, r.y1), (px, r.y1 - 7.0)],
                            "#555555",
                            None,
                        );
                    }
                }
            }
            // Frame, ticks, labels.
            s.rect(r, "none", Some("#000000"));
            for t in &yt.ticks {
                let py = ym.map(t.v);
                if !t.major || py < r.y0 - 0.01 || py > r.y1 + 0.01 {
                    continue;
                }
                s.line((r.x0 - 4.0, py), (r.x0, py), "#000000", 1.0, None);
                if !t.label.is_empty() {
                    s.text(&Text::new(r.x0 - 6.0, py + 4.0, t.label.clone()).end());
                }
            }
            for t in &l.xt.ticks {
                let px = xm.map(t.v);
                if !t.major || px < r.x0 - 0.01 || px > r.x1 + 0.01 {
                    continue;
                }
                s.line((px, r.y1), (px, r.y1 + 4.0), "#000000", 1.0, None);
                if last && !t.label.is_empty() {
                    s.text(&Text::new(px, r.y1 + 17.0, t.label.clone()).middle());
                }
            }
            for (i, line) in l.ylabels[pi].iter().enumerate() {
                // Rotated 13 px text spans [x − 12.1, x + 3.2] px across its baseline.
                let x = 8.0 + 12.1 + 16.0 * i as f64;
                let cy = (r.y0 + r.y1) / 2.0;
                s.text(
                    &Text::new(x, cy, line.clone())
                        .size(LABEL_FONT)
                        .middle()
                        .vertical(),
                );
            }
            if last {
                for (i, line) in l.x_label.iter().enumerate() {
                    s.text(
                        &Text::new(
                            (r.x0 + r.x1) / 2.0,
                            r.y1 + 38.0 + 16.0 * i as f64,
                            line.clone(),
                        )
                        .size(LABEL_FONT)
                        .middle(),
                    );
                }
            }
        }
        let a = l.area;
        match l.pos {
            LegendPos::None => {}
            LegendPos::Right => l.legend.draw(&mut s, a.x1 + 14.0, a.y0, false),
            LegendPos::Below => {
                let y = a.y1 + 44.0 + 16.0 * l.x_label.len() as f64 - 4.0;
                let x = ((self.width - l.legend.w) / 2.0).max(4.0);
                l.legend.draw(&mut s, x, y, false)
            }
            LegendPos::TopRight => l
                .legend
                .draw(&mut s, a.x1 - l.legend.w - 8.0, a.y0 + 8.0, true),
            LegendPos::TopLeft => l.legend.draw(&mut s, a.x0 + 8.0, a.y0 + 8.0, true),
            LegendPos::BottomRight => l.legend.draw(
                &mut s,
                a.x1 - l.legend.w - 8.0,
                l.rects[l.rects.len() - 1].y1 - l.legend.h - 8.0,
                true,
            ),
            LegendPos::BottomLeft => l.legend.draw(
                &mut s,
                a.x0 + 8.0,
                l.rects[l.rects.len() - 1].y1 - l.legend.h - 8.0,
                true,
            ),
        }
        s.finish()
    }

    fn draw_background(&self, s: &mut Svg, r: &Rect, xm: &Map, xt: &Ticks, ym: &Map, yt: &Ticks) {
        s.rect(*r, "#ffffff", None);
        if let Some((a, b)) = self.marks.as_ref().and_then(|m| m.window) {
            let pa = xm.map(a).clamp(r.x0, r.x1);
            let pb = xm.map(b).clamp(r.x0, r.x1);
            if pa > r.x0 + 0.01 {
                s.rect(Rect { x1: pa, ..*r }, OUTSIDE_FILL, None);
            }
            if pb < r.x1 - 0.01 {
                s.rect(Rect { x0: pb, ..*r }, OUTSIDE_FILL, None);
            }
        }
        let supports = self.marks.is_some() && xt.ticks.len() >= 2;
        // Dense supports (a long line) get a lighter grid.
        let dense = supports && (xm.map(xt.ticks[1].v) - xm.map(xt.ticks[0].v)).abs() < 16.0;
        for t in &xt.ticks {
            let px = xm.map(t.v);
            if px < r.x0 - 0.01 || px > r.x1 + 0.01 {
                continue;
            }
            let (col, w) = if supports {
                if dense {
                    ("#c4c4c4", 1.0)
                } else {
                    ("#9a9a9a", 1.2)
                }
            } else if t.major {
                ("#dddddd", 1.0)
            } else {
                ("#eeeeee", 1.0)
            };
            s.line((px, r.y0), (px, r.y1), col, w, None);
        }
        for t in &yt.ticks {
            let py = ym.map(t.v);
            if py < r.y0 - 0.01 || py > r.y1 + 0.01 {
                continue;
            }
            let col = if t.major { "#dddddd" } else { "#eeeeee" };
            s.line((r.x0, py), (r.x1, py), col, 1.0, None);
        }
    }
}

/// Fill of the stretch outside the statistics window.
const OUTSIDE_FILL: &str = "#ececec";

/// Where a reference line at `value` is drawn on an axis of `scale` mapped by `m`, px: `None`
/// when the value cannot be on that axis or the line falls outside `(lo, hi)` px (by more than
/// 0.01 px).
fn reference_px(scale: Scale, m: &Map, value: f64, (lo, hi): (f64, f64)) -> Option<f64> {
    if !valid_for(scale, value) {
        return None;
    }
    let px = m.map(value);
    if px < lo - 0.01 || px > hi + 0.01 {
        None
    } else {
        Some(px)
    }
}

struct Layout {
    strips: Vec<Option<Rect>>,
    title: Vec<String>,
    x_label: Vec<String>,
    ylabels: Vec<Vec<String>>,
    area: Rect,
    rects: Vec<Rect>,
    xt: Ticks,
    yticks: Vec<Ticks>,
    legend: Legend,
    pos: LegendPos,
    height: f64,
}

#[derive(Default)]
pub(crate) struct Extent(Option<(f64, f64)>);

impl Extent {
    pub(crate) fn add(&mut self, v: f64) {
        self.0 = Some(match self.0 {
            None => (v, v),
            Some((a, b)) => (a.min(v), b.max(v)),
        });
    }
    pub(crate) fn get(&self) -> Option<(f64, f64)> {
        self.0
    }
}

/// Keeps, for each run of consecutive points falling in the same pixel column, the first, the
/// minimum-y, the maximum-y and the last point, in their original order. `col` maps an x value
/// to its column. Peaks and troughs therefore survive any amount of decimation.
fn decimate_by(points: &[(f64, f64)], col: impl Fn(f64) -> i64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < points.len() {
        let c = col(points[i].0);
        let mut j = i;
        let (mut imin, mut imax) = (i, i);
        while j < points.len() && col(points[j].0) == c {
            if points[j].1 < points[imin].1 {
                imin = j;
            }
            if points[j].1 > points[imax].1 {
                imax = j;
            }
            j += 1;
        }
        let mut keep = [i, imin, imax, j - 1];
        keep.sort_unstable();
        let mut prev = usize::MAX;
        for k in keep {
            if k != prev {
                out.push(points[k]);
                prev = k;
            }
        }
        i = j;
    }
    out
}

/// Min/max decimation of finite points for drawing at `columns` pixel columns over
/// `[x_lo, x_hi]` (linear x): per column keeps the first, lowest, highest and last point.
/// The output never has more than `4 × (number of column runs)` points and always contains the
/// global minimum and maximum of y.
pub fn decimate_min_max(
    points: &[(f64, f64)],
    x_lo: f64,
    x_hi: f64,
    columns: usize,
) -> Vec<(f64, f64)> {
    let span = x_hi - x_lo;
    let n = columns.max(1) as f64;
    decimate_by(points, |x| {
        if span > 0.0 && span.is_finite() {
            ((x - x_lo) / span * n).floor() as i64
        } else {
            0
        }
    })
}

/// Liang–Barsky clipping of the segment a–b to `r`.
pub(crate) fn clip(a: (f64, f64), b: (f64, f64), r: &Rect) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (p, q) in [
        (-dx, a.0 - r.x0),
        (dx, r.x1 - a.0),
        (-dy, a.1 - r.y0),
        (dy, r.y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                if t > t1 {
                    return None;
                }
                t0 = t0.max(t);
            } else {
                if t < t0 {
                    return None;
                }
                t1 = t1.min(t);
            }
        }
    }
    let pa = if t0 > 0.0 {
        (a.0 + t0 * dx, a.1 + t0 * dy)
    } else {
        a
    };
    let pb = if t1 < 1.0 {
        (a.0 + t1 * dx, a.1 + t1 * dy)
    } else {
        b
    };
    Some((pa, pb))
}

/// Draws one series (`overlay`: over an earlier series with the same values, in
/// [`OVERLAY_DASH`] with dot markers); returns whether anything of it is visible.
#[allow(clippy::too_many_arguments)]
fn draw_series(
    s: &mut Svg,
    sr: &Series,
    colour: &str,
    overlay: bool,
    xm: &Map,
    ym: &Map,
    r: &Rect,
    plot: &LinePlot,
    p: &Panel,
    off_marks: &mut Vec<(f64, bool)>,
) -> bool {
    let (xs, ys) = (plot.x_scale, p.y_scale);
    // Pixel runs between gaps (non-finite or not drawable on a log axis).
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for &(x, y) in &sr.points {
        if valid_for(xs, x) && valid_for(ys, y) {
            let q = (xm.map(x), ym.map(y));
            if q.0.is_finite() && q.1.is_finite() {
                cur.push(q);
                continue;
            }
        }
        if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    let columns = r.w().max(1.0);
    let runs: Vec<Vec<(f64, f64)>> = runs
        .into_iter()
        .map(|run| {
            if run.len() as f64 > 2.0 * columns {
                decimate_by(&run, |px| px.floor() as i64)
            } else {
                run
            }
        })
        .collect();
    let mut visible = false;
    if sr.style != Style::Markers {
        let mut d = String::new();
        for run in &runs {
            let mut pen: Option<(f64, f64)> = None;
            for seg in run.windows(2) {
                if let Some((c0, c1)) = clip(seg[0], seg[1], r) {
                    if pen != Some(c0) {
                        let _ = write!(d, "M{} {}", super::doc::P(c0.0), super::doc::P(c0.1));
                    }
                    let _ = write!(d, "L{} {}", super::doc::P(c1.0), super::doc::P(c1.1));
                    pen = if c1 == seg[1] { Some(c1) } else { None };
                } else {
                    pen = None;
                }
            }
        }
        if !d.is_empty() {
            visible = true;
            let wd = if sr.width.is_finite() && sr.width > 0.0 {
                sr.width
            } else {
                1.5
            };
            let dash = if overlay {
                Some(OVERLAY_DASH)
            } else if sr.dashed {
                Some("6 4")
            } else {
                None
            };
            s.path(&d, colour, wd, dash);
        }
    }
    for run in &runs {
        for &(x, y) in run {
            if (sr.style != Style::Line || run.len() == 1) && r.contains(x, y) {
                if overlay {
                    draw_overlay_marker(s, (x, y), colour);
                } else {
                    draw_marker(s, (x, y), colour);
                }
                visible = true;
            }
        }
    }
    // Values beyond a fixed y range: a triangle at the edge and the value.
    if let Some((lo, hi)) = p.y_range {
        let off: Vec<(f64, f64)> = sr
            .points
            .iter()
            .copied()
            .filter(|&(x, y)| plot.in_x(x) && valid_for(ys, y) && (y > hi || y < lo))
            .collect();
        let discrete = sr.style != Style::Line || sr.points.len() <= 2;
        let mark: Vec<(f64, f64)> = if discrete {
            off
        } else {
            // A continuous curve: its extreme beyond each edge.
            let above = off
                .iter()
                .copied()
                .filter(|p| p.1 > hi)
                .max_by(|a, b| a.1.total_cmp(&b.1));
            let below = off
                .iter()
                .copied()
                .filter(|p| p.1 < lo)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            above.into_iter().chain(below).collect()
        };
        for (x, y) in mark {
            let up = y > hi;
            let px = xm.map(x).clamp(r.x0 + 5.0, r.x1 - 5.0);
            // Marks of other series near the same x stack away from the edge.
            let k = off_marks
                .iter()
                .filter(|(q, u)| *u == up && (q - px).abs() < 40.0)
                .count();
            off_marks.push((px, up));
            let d = 12.0 * k as f64;
            let py = if up { r.y0 + 6.0 + d } else { r.y1 - 6.0 - d };
            draw_off_scale(s, (px, py), up, colour);
            let label = trim_num(y, if y.abs() >= 100.0 { 0 } else { 2 });
            let lw = text_width(&label, 10.0, false);
            let t = Text::new(0.0, py + 3.5, label)
                .size(10.0)
                .fill(colour)
                .halo();
            let t = if px + 7.0 + lw <= r.x1 - 2.0 {
                Text { x: px + 7.0, ..t }
            } else {
                Text { x: px - 7.0, ..t }.end()
            };
            s.text(&t);
            visible = true;
        }
    }
    visible
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_cuts_at_the_edge() {
        let r = Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 10.0,
            y1: 10.0,
        };
        let (a, b) = clip((-10.0, 5.0), (5.0, 5.0), &r).unwrap();
        assert_eq!(a, (0.0, 5.0));
        assert_eq!(b, (5.0, 5.0));
        assert!(clip((-10.0, -1.0), (20.0, -1.0), &r).is_none());
    }
}
