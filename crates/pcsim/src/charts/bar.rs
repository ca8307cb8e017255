//! [`BarChart`]: grouped bars from 0, value labels on the bars, reference lines, and for a
//! category without a value the reason written upright in its slot (e.g. `diverged`).

use super::axis::{make_ticks, AxisSpec, Map, Scale};
use super::chart_size;
use super::doc::{Rect, Svg, Text};
use super::legend::{draw_off_scale, Legend, LegendEntry, Swatch};
use super::line::{Extent, RefLine};
use super::text::{minus, text_width, wrap, wrap_balanced};
use super::PALETTE;

/// One group member of a [`BarChart`]: a value per category.
#[derive(Debug, Clone)]
pub struct BarSeries {
    /// Legend entry.
    pub name: String,
    /// One value per category (non-finite: no bar; the reason from `notes` is written).
    pub values: Vec<f64>,
    /// Why a category has no value (same order as `values`; `None` or absent: "no value").
    pub notes: Vec<Option<String>>,
    /// Colour; `None` picks the next [`PALETTE`] colour.
    pub color: Option<String>,
}

impl BarSeries {
    /// A bar series with a palette colour.
    pub fn new(name: impl Into<String>, values: Vec<f64>) -> Self {
        BarSeries {
            name: name.into(),
            values,
            notes: Vec::new(),
            color: None,
        }
    }
    /// A series from per-category results: `Ok(value)` is a bar, `Err(reason)` a written
    /// reason (the verdict API, as [`super::Series::from_results`]).
    pub fn from_results<S: Into<String>>(
        name: impl Into<String>,
        values: impl IntoIterator<Item = Result<f64, S>>,
    ) -> Self {
        let mut s = Self::new(name, Vec::new());
        for v in values {
            match v {
                Ok(x) => {
                    s.values.push(x);
                    s.notes.push(None);
                }
                Err(r) => {
                    s.values.push(f64::NAN);
                    s.notes.push(Some(r.into()));
                }
            }
        }
        s
    }
    /// Sets the colour.
    pub fn color(mut self, c: impl Into<String>) -> Self {
        self.color = Some(c.into());
        self
    }
}

/// Grouped bar chart: for each category, one bar per [`BarSeries`].
#[derive(Debug, Clone)]
pub struct BarChart {
    /// Title.
    pub title: String,
    /// Category labels along the x axis (wrapped to the slot).
    pub categories: Vec<String>,
    /// y-axis label with unit, e.g. `"σ of Fc (N)"`.
    pub y_label: String,
    /// Series (the bars of each group).
    pub series: Vec<BarSeries>,
    /// Horizontal reference lines (e.g. the uncontrolled σ).
    pub hlines: Vec<RefLine>,
    /// Decimals of the value labels on the bars.
    pub decimals: usize,
    /// Fixed y range; `None`: from 0 and the data. Bars beyond it are marked.
    pub y_range: Option<(f64, f64)>,
    /// Image width, px.
    pub width: f64,
    /// Image height, px.
    pub height: f64,
}

impl BarChart {
    /// A 720 × 420 px bar chart.
    pub fn new(
        title: impl Into<String>,
        y_label: impl Into<String>,
        categories: Vec<String>,
    ) -> Self {
        BarChart {
            title: title.into(),
            categories,
            y_label: y_label.into(),
            series: Vec::new(),
            hlines: Vec::new(),
            decimals: 2,
            y_range: None,
            width: 720.0,
            height: 420.0,
        }
    }
    /// Adds a series.
    pub fn series(mut self, s: BarSeries) -> Self {
        self.series.push(s);
        self
    }
    /// Adds a horizontal reference line.
    pub fn hline(mut self, y: f64, label: impl Into<String>) -> Self {
        self.hlines.push(RefLine::new(y, label));
        self
    }
    /// Sets the number of decimals of the value labels.
    pub fn decimals(mut self, d: usize) -> Self {
        self.decimals = d.min(9);
        self
    }
    /// Fixes the y range (bars beyond it are cut at the edge and marked with their value).
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }
    /// Sets the image size in px.
    pub fn size(mut self, width: f64, height: f64) -> Self {
        (self.width, self.height) = chart_size(width, height);
        self
    }

    /// Renders the chart as a complete SVG document.
    pub fn render(&self) -> String {
        let w = self.width;
        let nc = self.categories.len();
        let ns = self.series.len().max(1);
        let title = if self.title.is_empty() {
            Vec::new()
        } else {
            wrap(&self.title, 15.0, true, w - 24.0)
        };
        let top = if title.is_empty() {
            16.0
        } else {
            22.0 + 19.0 * title.len() as f64
        };
        let named = self.series.iter().filter(|s| !s.name.is_empty()).count();
        let entries: Vec<LegendEntry> = if named > 1 {
            self.series
                .iter()
                .enumerate()
                .filter(|(_, s)| !s.name.is_empty())
                .map(|(i, s)| LegendEntry {
                    swatch: Swatch::Bar(colour(s, i)),
                    text: s.name.clone(),
                })
                .collect()
        } else {
            Vec::new()
        };
        let legend = Legend::column(&entries, 0.28 * w);
        let right = 16.0
            + if legend.is_empty() {
                0.0
            } else {
                legend.w + 14.0
            };

        let mut ext = Extent::default();
        let mut any = false;
        for sr in &self.series {
            for &v in sr.values.iter().take(nc) {
                if v.is_finite() {
                    ext.add(v);
                    any = true;
                }
            }
        }
        ext.add(0.0);
        // Reference lines are always in range: with no bar at all (every category without a
        // value) the uncontrolled σ still gives the scale the reasons are read against.
        for h in &self.hlines {
            if h.value.is_finite() {
                ext.add(h.value);
            }
        }
        let ext = ext.get().map(|(a, b)| {
            let d = 0.1 * (b - a);
            (
                if a < 0.0 { a - d } else { a },
                if b > 0.0 { b + d } else { b },
            )
        });
        // Bars grow from 0, so the axis holds 0 (and starts there for values ≥ 0, even when
        // there is none).
        let spec = AxisSpec {
            range: self.y_range,
            scale: Scale::Linear,
            from_zero: true,
            ..Default::default()
        };
        // Category labels wrap to their slot (and shrink to 9 px if a word is wider than it);
        // the bottom margin follows. Two passes: the slot depends on the left margin, which
        // depends on the tick labels, which depend on the height left.
        let mut y1 = self.height - 37.0;
        let mut layout = None;
        for _ in 0..3 {
            let yt = make_ticks(&spec, ext, y1 - top, 40.0, &|_| 15.0);
            let ylab = wrap_balanced(&self.y_label, 13.0, false, (y1 - top - 4.0).max(40.0));
            let x0 =
                (8.0 + 16.0 * ylab.len() as f64 + 8.0 + yt.max_label_width(11.0) + 8.0).max(48.0);
            let x1 = (w - right).max(x0 + 40.0);
            let slot = (x1 - x0) / nc.max(1) as f64 - 6.0;
            let widest_word = self
                .categories
                .iter()
                .flat_map(|c| c.split(' '))
                .map(|wd| text_width(wd, 11.0, false))
                .fold(0.0, f64::max);
            let cat_size = if widest_word > slot {
                (11.0 * slot / widest_word).max(9.0)
            } else {
                11.0
            };
            let cats: Vec<Vec<String>> = self
                .categories
                .iter()
                .map(|c| wrap(c, cat_size, false, slot))
                .collect();
            let lines = cats.iter().map(|c| c.len()).max().unwrap_or(1);
            let new_y1 = self.height - 24.0 - (cat_size + 2.0) * lines as f64;
            let done = (new_y1 - y1).abs() < 0.01;
            y1 = new_y1;
            layout = Some((cats, cat_size));
            if done {
                break;
            }
        }
        let (cats, cat_size) = layout.unwrap_or_default();
        let yt = make_ticks(&spec, ext, y1 - top, 40.0, &|_| 15.0);
        let ylab = wrap_balanced(&self.y_label, 13.0, false, (y1 - top - 4.0).max(40.0));
        let x0 = (8.0 + 16.0 * ylab.len() as f64 + 8.0 + yt.max_label_width(11.0) + 8.0).max(48.0);
        let r = Rect {
            x0,
            y0: top,
            x1: (w - right).max(x0 + 40.0),
            y1,
        };
        let ym = Map::new(&yt, Scale::Linear, r.y1, r.y0);
        let mut s = Svg::new(w, self.height);
        s.title(&title, w / 2.0, 29.0);
        for t in &yt.ticks {
            let py = ym.map(t.v);
            s.line((r.x0, py), (r.x1, py), "#dddddd", 1.0, None);
        }
        if nc > 0 {
            let cw = r.w() / nc as f64;
            let bw = cw * 0.8 / ns as f64;
            let base = ym.map(0.0f64.clamp(yt.lo, yt.hi));
            for (si, sr) in self.series.iter().enumerate() {
                let col = colour(sr, si);
                for (ci, &v) in sr.values.iter().enumerate().take(nc) {
                    let x = r.x0 + ci as f64 * cw + 0.1 * cw + si as f64 * bw;
                    if !v.is_finite() {
                        let note = sr
                            .notes
                            .get(ci)
                            .cloned()
                            .flatten()
                            .unwrap_or_else(|| "no value".into());
                        let avail = base - r.y0 - 8.0;
                        let lines = wrap(&note, 11.0, false, avail.max(30.0));
                        let n = lines.len() as f64;
                        for (li, l) in lines.iter().enumerate() {
                            let bx = x + bw / 2.0 + 4.0 + 13.0 * (li as f64 - (n - 1.0) / 2.0);
                            s.text(
                                &Text::new(bx, base - 6.0, l.clone())
                                    .vertical()
                                    .italic()
                                    .fill("#555555"),
                            );
                        }
                        continue;
                    }
                    let cut_hi = v > yt.hi;
                    let cut_lo = v < yt.lo;
                    let py = ym.map(v.clamp(yt.lo, yt.hi));
                    let (top_y, h) = if py < base {
                        (py, base - py)
                    } else {
                        (base, py - base)
                    };
                    s.rect(
                        Rect {
                            x0: x + 1.0,
                            y0: top_y,
                            x1: x + 1.0 + (bw - 2.0).max(1.0),
                            y1: top_y + h,
                        },
                        &col,
                        None,
                    );
                    let d = self.decimals;
                    let label = minus(format!("{v:.d$}"));
                    if cut_hi || cut_lo {
                        let ey = if cut_hi { r.y0 + 6.0 } else { r.y1 - 6.0 };
                        draw_off_scale(&mut s, (x + bw / 2.0, ey), cut_hi, "#222222");
                        s.text(
                            &Text::new(
                                x + bw / 2.0,
                                if cut_hi { r.y0 + 22.0 } else { r.y1 - 16.0 },
                                label,
                            )
                            .size(10.0)
                            .middle()
                            .halo(),
                        );
                    } else {
                        let ly = if v >= 0.0 { py - 4.0 } else { py + 12.0 };
                        s.text(
                            &Text::new(x + bw / 2.0, ly, label)
                                .size(10.0)
                                .middle()
                                .halo(),
                        );
                    }
                }
            }
            for (ci, lines) in cats.iter().enumerate() {
                for (li, l) in lines.iter().enumerate() {
                    s.text(
                        &Text::new(
                            r.x0 + (ci as f64 + 0.5) * cw,
                            r.y1 + 17.0 + (cat_size + 2.0) * li as f64,
                            l.clone(),
                        )
                        .size(cat_size)
                        .middle(),
                    );
                }
            }
        }
        for h in &self.hlines {
            if !h.value.is_finite() {
                continue;
            }
            let py = ym.map(h.value);
            if py < r.y0 - 0.01 || py > r.y1 + 0.01 {
                continue;
            }
            s.line((r.x0, py), (r.x1, py), "#333333", 1.5, Some("6 3"));
            h.label_horizontal(&mut s, &r, py);
        }
        if !any && self.series.iter().all(|sr| sr.values.is_empty()) {
            s.text(
                &Text::new((r.x0 + r.x1) / 2.0, (r.y0 + r.y1) / 2.0, "no data")
                    .size(14.0)
                    .middle()
                    .fill("#888888"),
            );
        }
        s.rect(r, "none", Some("#000000"));
        for t in &yt.ticks {
            let py = ym.map(t.v);
            s.line((r.x0 - 4.0, py), (r.x0, py), "#000000", 1.0, None);
            s.text(&Text::new(r.x0 - 6.0, py + 4.0, t.label.clone()).end());
        }
        let cy = (r.y0 + r.y1) / 2.0;
        for (i, l) in ylab.iter().enumerate() {
            s.text(
                &Text::new(20.1 + 16.0 * i as f64, cy, l.clone())
                    .size(13.0)
                    .middle()
                    .vertical(),
            );
        }
        legend.draw(&mut s, r.x1 + 14.0, r.y0, false);
        s.finish()
    }
}

fn colour(s: &BarSeries, i: usize) -> String {
    s.color
        .clone()
        .unwrap_or_else(|| PALETTE[i % PALETTE.len()].to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_labels_keep_their_decimals() {
        let svg = BarChart::new("", "σ (N)", vec!["a".into()])
            .series(BarSeries::new("", vec![2.5]))
            .render();
        assert!(svg.contains(">2.50</text>"), "{svg}");
    }
}
