//! A small canvas for block diagrams and sketches: boxes with centred lines of text, labelled
//! arrows (arrowheads are polygons, so no `<marker>` ids that could clash when many SVGs are
//! inlined in one page), summing junctions, springs, dampers and ground hatches.

use super::doc::{Anchor, Rect, Svg, Text};
use super::text::wrap;

/// Font size of labels in diagrams, px (readable at 1:1 in a report column).
pub const DIAGRAM_FONT: f64 = 12.0;

/// A drawing canvas (coordinates in px, y down) with a title line at the top.
pub struct Canvas {
    svg: Svg,
}

impl Canvas {
    /// A `w` × `h` px canvas.
    pub fn new(w: f64, h: f64) -> Self {
        Canvas {
            svg: Svg::new(w, h),
        }
    }

    /// Width, px.
    pub fn width(&self) -> f64 {
        self.svg.width()
    }

    /// Text at (x, y) with the given size and anchor.
    pub fn text(&mut self, x: f64, y: f64, size: f64, anchor: Anchor, s: &str) {
        self.svg.text(&Text::new(x, y, s).size(size).anchor(anchor));
    }

    /// Any text element.
    pub fn put(&mut self, t: &Text) {
        self.svg.text(t);
    }

    /// A start-anchored label at [`DIAGRAM_FONT`].
    pub fn label(&mut self, x: f64, y: f64, s: &str) {
        self.svg.text(&Text::new(x, y, s).size(DIAGRAM_FONT));
    }

    /// A centred label at [`DIAGRAM_FONT`].
    pub fn label_mid(&mut self, x: f64, y: f64, s: &str) {
        self.svg
            .text(&Text::new(x, y, s).size(DIAGRAM_FONT).middle());
    }

    /// An end-anchored label at [`DIAGRAM_FONT`].
    pub fn label_end(&mut self, x: f64, y: f64, s: &str) {
        self.svg.text(&Text::new(x, y, s).size(DIAGRAM_FONT).end());
    }

    /// A box centred at (cx, cy) with one or more centred text lines.
    pub fn boxed(&mut self, cx: f64, cy: f64, w: f64, h: f64, fill: &str, lines: &[&str]) {
        self.svg.raw(&format!(
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" rx=\"4\" fill=\"{fill}\" stroke=\"#000000\" stroke-width=\"1.2\"/>\n",
            super::doc::P(cx - w / 2.0),
            super::doc::P(cy - h / 2.0),
            super::doc::P(w),
            super::doc::P(h)
        ));
        let n = lines.len() as f64;
        for (i, l) in lines.iter().enumerate() {
            let y = cy + (i as f64 - (n - 1.0) / 2.0) * 15.0 + 4.5;
            self.label_mid(cx, y, l);
        }
    }

    /// A dashed frame with an italic label in its top-left corner.
    pub fn dashed_box(&mut self, x: f64, y: f64, w: f64, h: f64, label: &str) {
        self.svg.raw(&format!(
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#555555\" stroke-dasharray=\"6 4\"/>\n",
            super::doc::P(x),
            super::doc::P(y),
            super::doc::P(w),
            super::doc::P(h)
        ));
        self.svg.text(
            &Text::new(x + 8.0, y + 15.0, label)
                .size(DIAGRAM_FONT)
                .italic(),
        );
    }

    /// A filled rectangle.
    pub fn rect(&mut self, r: Rect, fill: &str, stroke: Option<&str>) {
        self.svg.rect(r, fill, stroke);
    }

    /// A polyline.
    pub fn line(&mut self, pts: &[(f64, f64)], width: f64, colour: &str) {
        self.svg.polyline(pts, colour, width, None);
    }

    fn head(&mut self, from: (f64, f64), to: (f64, f64)) {
        let (dx, dy) = (to.0 - from.0, to.1 - from.1);
        let l = (dx * dx + dy * dy).sqrt().max(1e-9);
        let (ux, uy) = (dx / l, dy / l);
        let (bx, by) = (to.0 - 9.0 * ux, to.1 - 9.0 * uy);
        self.svg.polygon(
            &[
                to,
                (bx - 4.0 * uy, by + 4.0 * ux),
                (bx + 4.0 * uy, by - 4.0 * ux),
            ],
            "#000000",
            None,
        );
    }

    /// A polyline arrow ending with an arrowhead at the last point.
    pub fn arrow(&mut self, pts: &[(f64, f64)]) {
        self.line(pts, 1.3, "#000000");
        let n = pts.len();
        if n >= 2 {
            self.head(pts[n - 2], pts[n - 1]);
        }
    }

    /// A two-headed arrow.
    pub fn arrow2(&mut self, a: (f64, f64), b: (f64, f64)) {
        self.line(&[a, b], 1.3, "#000000");
        self.head(a, b);
        self.head(b, a);
    }

    /// A circular arrow of radius `r` about `c` from angle `a0` to `a1` (degrees, counter-
    /// clockwise from +x, y up), with the head at `a1`: a torque.
    pub fn torque(&mut self, c: (f64, f64), r: f64, a0: f64, a1: f64) {
        let n = 16;
        let pts: Vec<(f64, f64)> = (0..=n)
            .map(|i| {
                let a = (a0 + (a1 - a0) * i as f64 / n as f64).to_radians();
                (c.0 + r * a.cos(), c.1 - r * a.sin())
            })
            .collect();
        self.arrow(&pts);
    }

    /// A summing junction at (cx, cy) with radius 11 and signs placed at given offsets.
    pub fn sum(&mut self, cx: f64, cy: f64, signs: &[(&str, f64, f64)]) {
        self.svg
            .circle((cx, cy), 11.0, "#ffffff", Some(("#000000", 1.2)));
        self.line(
            &[(cx - 7.8, cy - 7.8), (cx + 7.8, cy + 7.8)],
            1.0,
            "#000000",
        );
        self.line(
            &[(cx - 7.8, cy + 7.8), (cx + 7.8, cy - 7.8)],
            1.0,
            "#000000",
        );
        for (s, dx, dy) in signs {
            self.svg
                .text(&Text::new(cx + dx, cy + dy, *s).size(13.0).middle());
        }
    }

    /// A junction dot.
    pub fn dot(&mut self, x: f64, y: f64) {
        self.svg.circle((x, y), 2.8, "#000000", None);
    }

    /// A joint (open circle).
    pub fn joint(&mut self, x: f64, y: f64) {
        self.svg
            .circle((x, y), 5.0, "#ffffff", Some(("#000000", 1.5)));
    }

    /// A zig-zag spring between two points, labelled on its right.
    pub fn spring(&mut self, a: (f64, f64), b: (f64, f64), label: &str) {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let l = (dx * dx + dy * dy).sqrt().max(1e-9);
        let (ux, uy) = (dx / l, dy / l);
        let (nx, ny) = (-uy, ux);
        let mut pts = vec![a, (a.0 + 0.2 * dx, a.1 + 0.2 * dy)];
        let zig = 6;
        for k in 0..zig {
            let t = 0.2 + 0.6 * (k as f64 + 0.5) / zig as f64;
            let s = if k % 2 == 0 { 6.0 } else { -6.0 };
            pts.push((a.0 + t * dx + s * nx, a.1 + t * dy + s * ny));
        }
        pts.push((a.0 + 0.8 * dx, a.1 + 0.8 * dy));
        pts.push(b);
        self.line(&pts, 1.2, "#000000");
        if !label.is_empty() {
            let m = ((a.0 + b.0) / 2.0 + 12.0 * nx.abs(), (a.1 + b.1) / 2.0 + 4.0);
            self.label(m.0 + 4.0, m.1, label);
        }
    }

    /// A dashpot between two points on a vertical line, labelled on its right.
    pub fn damper(&mut self, a: (f64, f64), b: (f64, f64), label: &str) {
        let my = (a.1 + b.1) / 2.0;
        let x = a.0;
        self.line(&[a, (x, my - 4.0)], 1.2, "#000000");
        self.line(&[(x - 7.0, my - 4.0), (x + 7.0, my - 4.0)], 1.2, "#000000");
        self.line(
            &[
                (x - 9.0, my - 10.0),
                (x - 9.0, my + 6.0),
                (x + 9.0, my + 6.0),
                (x + 9.0, my - 10.0),
            ],
            1.2,
            "#000000",
        );
        self.line(&[(x, my + 6.0), b], 1.2, "#000000");
        self.label(x + 13.0, my + 4.0, label);
    }

    /// Ground hatch along a horizontal line from x0 to x1 at y; hatch below (`down`) or above.
    pub fn ground(&mut self, x0: f64, x1: f64, y: f64, down: bool) {
        self.line(&[(x0, y), (x1, y)], 1.6, "#000000");
        let s = if down { 1.0 } else { -1.0 };
        let mut x = x0 + 4.0;
        while x <= x1 {
            self.line(&[(x, y), (x - 7.0, y + s * 8.0)], 0.9, "#000000");
            x += 8.0;
        }
    }

    /// The document, with `title` (bold, wrapped to the width) at the top.
    pub fn finish(mut self, title: &str) -> String {
        let w = self.svg.width();
        self.svg
            .title(&wrap(title, 15.0, true, w - 20.0), w / 2.0, 22.0);
        self.svg.finish()
    }
}
