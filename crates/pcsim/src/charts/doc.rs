//! The SVG document every chart and diagram is written into: deterministic number formatting,
//! the root element, and one writer per element kind (text, line, path, rectangle, circle,
//! polygon). Text is always written through [`Svg::text`], so every label has the font family,
//! size and anchor that [`crate::charts::check`] reads back.

use super::text::{text_width, xml_escape, ASCENT_EM, DESCENT_EM, FONT_FAMILY};
use std::fmt::{self, Write};

/// Font size of a chart's title, px.
pub const TITLE_FONT: f64 = 15.0;

/// A coordinate written with two decimals; `-0.00` and non-finite values are written `0.00`.
#[derive(Clone, Copy)]
pub struct P(pub f64);

impl fmt::Display for P {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = if self.0.abs() < 0.005 || !self.0.is_finite() {
            0.0
        } else {
            self.0
        };
        write!(f, "{v:.2}")
    }
}

/// An axis-aligned rectangle in px (y down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Left edge, px.
    pub x0: f64,
    /// Top edge, px.
    pub y0: f64,
    /// Right edge, px.
    pub x1: f64,
    /// Bottom edge, px.
    pub y1: f64,
}

impl Rect {
    /// Width, px.
    pub fn w(&self) -> f64 {
        self.x1 - self.x0
    }
    /// Height, px.
    pub fn h(&self) -> f64 {
        self.y1 - self.y0
    }
    /// Whether (x, y) lies inside or on the edge (1e-9 px tolerance).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x0 - 1e-9 && x <= self.x1 + 1e-9 && y >= self.y0 - 1e-9 && y <= self.y1 + 1e-9
    }
    /// Whether `o` lies inside this rectangle, with `tol` px of slack.
    pub fn encloses(&self, o: &Rect, tol: f64) -> bool {
        o.x0 >= self.x0 - tol
            && o.x1 <= self.x1 + tol
            && o.y0 >= self.y0 - tol
            && o.y1 <= self.y1 + tol
    }
    /// Whether the two rectangles overlap by more than `tol` px in both directions.
    pub fn overlaps(&self, o: &Rect, tol: f64) -> bool {
        self.x0.max(o.x0) + tol < self.x1.min(o.x1) && self.y0.max(o.y0) + tol < self.y1.min(o.y1)
    }
}

/// Horizontal anchor of a text element.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Anchor {
    /// `x` is the left end of the text.
    #[default]
    Start,
    /// `x` is the middle.
    Middle,
    /// `x` is the right end.
    End,
}

impl Anchor {
    fn attr(self) -> &'static str {
        match self {
            Anchor::Start => "start",
            Anchor::Middle => "middle",
            Anchor::End => "end",
        }
    }
}

/// One text element: position, string and style.
#[derive(Debug, Clone)]
pub struct Text {
    /// Anchor point x, px.
    pub x: f64,
    /// Baseline y, px.
    pub y: f64,
    /// The string (plain text; escaped when written).
    pub s: String,
    /// Font size, px.
    pub size: f64,
    /// Horizontal anchor.
    pub anchor: Anchor,
    /// Bold face.
    pub bold: bool,
    /// Italic face.
    pub italic: bool,
    /// Fill colour (`None`: black).
    pub fill: Option<String>,
    /// Rotated by −90° about (x, y): reads bottom to top.
    pub vertical: bool,
    /// A white outline under the glyphs, so the text stays readable over lines.
    pub halo: bool,
}

impl Text {
    /// A 11 px, start-anchored, upright, black text at (x, y).
    pub fn new(x: f64, y: f64, s: impl Into<String>) -> Self {
        Text {
            x,
            y,
            s: s.into(),
            size: 11.0,
            anchor: Anchor::Start,
            bold: false,
            italic: false,
            fill: None,
            vertical: false,
            halo: false,
        }
    }
    /// Sets the font size, px.
    pub fn size(mut self, size: f64) -> Self {
        self.size = size;
        self
    }
    /// Sets the anchor.
    pub fn anchor(mut self, a: Anchor) -> Self {
        self.anchor = a;
        self
    }
    /// Middle anchor.
    pub fn middle(self) -> Self {
        self.anchor(Anchor::Middle)
    }
    /// End anchor.
    pub fn end(self) -> Self {
        self.anchor(Anchor::End)
    }
    /// Bold face.
    pub fn bold(mut self) -> Self {
        self.bold = true;
        self
    }
    /// Italic face.
    pub fn italic(mut self) -> Self {
        self.italic = true;
        self
    }
    /// Sets the fill colour.
    pub fn fill(mut self, c: impl Into<String>) -> Self {
        self.fill = Some(c.into());
        self
    }
    /// Rotates by −90° about the anchor point (reads bottom to top).
    pub fn vertical(mut self) -> Self {
        self.vertical = true;
        self
    }
    /// White outline under the glyphs.
    pub fn halo(mut self) -> Self {
        self.halo = true;
        self
    }
    /// Estimated width along the baseline, px.
    pub fn width(&self) -> f64 {
        text_width(&self.s, self.size, self.bold)
    }
    /// The estimated box the text covers, px (what [`crate::charts::check`] computes from the
    /// written element).
    pub fn bbox(&self) -> Rect {
        text_box(
            self.x,
            self.y,
            self.width(),
            self.size,
            self.anchor,
            self.vertical,
        )
    }
}

/// The box of a text of width `w` and font size `size` anchored at (x, y), px.
pub fn text_box(x: f64, y: f64, w: f64, size: f64, anchor: Anchor, vertical: bool) -> Rect {
    let (a0, a1) = match anchor {
        Anchor::Start => (0.0, w),
        Anchor::Middle => (-w / 2.0, w / 2.0),
        Anchor::End => (-w, 0.0),
    };
    let (up, down) = (ASCENT_EM * size, DESCENT_EM * size);
    if vertical {
        // rotate(−90 x y): a point (x + u, y + v) goes to (x + v, y − u).
        Rect {
            x0: x - up,
            y0: y - a1,
            x1: x + down,
            y1: y - a0,
        }
    } else {
        Rect {
            x0: x + a0,
            y0: y - up,
            x1: x + a1,
            y1: y + down,
        }
    }
}

/// An SVG document under construction.
pub struct Svg {
    w: f64,
    h: f64,
    body: String,
}

impl Svg {
    /// A `w` × `h` px document with a white background.
    pub fn new(w: f64, h: f64) -> Self {
        let mut s = Svg {
            w,
            h,
            body: String::new(),
        };
        s.rect(
            Rect {
                x0: 0.0,
                y0: 0.0,
                x1: w,
                y1: h,
            },
            "#ffffff",
            None,
        );
        s
    }
    /// Width, px.
    pub fn width(&self) -> f64 {
        self.w
    }
    /// Height, px.
    pub fn height(&self) -> f64 {
        self.h
    }
    /// Appends raw SVG markup (the caller escapes).
    pub fn raw(&mut self, s: &str) {
        self.body.push_str(s);
    }
    /// A chart's title: `lines` bold at [`TITLE_FONT`], centred on `cx`, the first baseline at
    /// `y` and the others 19 px apart.
    pub fn title(&mut self, lines: &[String], cx: f64, y: f64) {
        for (i, l) in lines.iter().enumerate() {
            self.text(
                &Text::new(cx, y + 19.0 * i as f64, l.clone())
                    .size(TITLE_FONT)
                    .bold()
                    .middle(),
            );
        }
    }
    /// A text element.
    pub fn text(&mut self, t: &Text) {
        let b = &mut self.body;
        let _ = write!(
            b,
            "<text x=\"{}\" y=\"{}\" font-size=\"{}\" font-family=\"{FONT_FAMILY}\"",
            P(t.x),
            P(t.y),
            P(t.size)
        );
        if t.anchor != Anchor::Start {
            let _ = write!(b, " text-anchor=\"{}\"", t.anchor.attr());
        }
        if t.bold {
            b.push_str(" font-weight=\"bold\"");
        }
        if t.italic {
            b.push_str(" font-style=\"italic\"");
        }
        if let Some(f) = &t.fill {
            let _ = write!(b, " fill=\"{}\"", xml_escape(f));
        }
        if t.halo {
            b.push_str(" stroke=\"#ffffff\" stroke-width=\"3\" stroke-linejoin=\"round\" paint-order=\"stroke\"");
        }
        if t.vertical {
            let _ = write!(b, " transform=\"rotate(-90 {} {})\"", P(t.x), P(t.y));
        }
        let _ = writeln!(b, ">{}</text>", xml_escape(&t.s));
    }
    /// A straight line; `dash` is a `stroke-dasharray` value.
    pub fn line(
        &mut self,
        a: (f64, f64),
        b: (f64, f64),
        stroke: &str,
        width: f64,
        dash: Option<&str>,
    ) {
        let _ = write!(
            self.body,
            "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{}\"",
            P(a.0),
            P(a.1),
            P(b.0),
            P(b.1),
            xml_escape(stroke)
        );
        if width != 1.0 {
            let _ = write!(self.body, " stroke-width=\"{}\"", P(width));
        }
        if let Some(d) = dash {
            let _ = write!(self.body, " stroke-dasharray=\"{d}\"");
        }
        self.body.push_str("/>\n");
    }
    /// A filled rectangle, optionally outlined (`stroke` colour).
    pub fn rect(&mut self, r: Rect, fill: &str, stroke: Option<&str>) {
        let _ = write!(
            self.body,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\"",
            P(r.x0),
            P(r.y0),
            P(r.w()),
            P(r.h()),
            xml_escape(fill)
        );
        if let Some(s) = stroke {
            let _ = write!(self.body, " stroke=\"{}\"", xml_escape(s));
        }
        self.body.push_str("/>\n");
    }
    /// A circle, filled with `fill`, optionally outlined.
    pub fn circle(&mut self, c: (f64, f64), r: f64, fill: &str, stroke: Option<(&str, f64)>) {
        let _ = write!(
            self.body,
            "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"{}\"",
            P(c.0),
            P(c.1),
            P(r),
            xml_escape(fill)
        );
        self.outlined_end(stroke, "");
    }
    /// A closed polygon.
    pub fn polygon(&mut self, pts: &[(f64, f64)], fill: &str, stroke: Option<(&str, f64)>) {
        self.body.push_str("<polygon points=\"");
        self.push_points(pts);
        let _ = write!(self.body, "\" fill=\"{}\"", xml_escape(fill));
        self.outlined_end(stroke, " stroke-linejoin=\"round\"");
    }
    /// The end of a filled element: its outline when it has one (colour, width, then the
    /// attributes `outline`), and `/>`.
    fn outlined_end(&mut self, stroke: Option<(&str, f64)>, outline: &str) {
        if let Some((s, w)) = stroke {
            let _ = write!(
                self.body,
                " stroke=\"{}\" stroke-width=\"{}\"{outline}",
                xml_escape(s),
                P(w)
            );
        }
        self.body.push_str("/>\n");
    }
    /// An open polyline.
    pub fn polyline(&mut self, pts: &[(f64, f64)], stroke: &str, width: f64, dash: Option<&str>) {
        self.body.push_str("<polyline points=\"");
        self.push_points(pts);
        self.body.push('"');
        self.unfilled_stroke_end(stroke, width, dash);
    }
    /// A path with the given `d` (already formatted), stroked, not filled.
    pub fn path(&mut self, d: &str, stroke: &str, width: f64, dash: Option<&str>) {
        let _ = write!(self.body, "<path d=\"{d}\"");
        self.unfilled_stroke_end(stroke, width, dash);
    }
    /// The points of a polygon or polyline, `x y` separated by spaces.
    fn push_points(&mut self, pts: &[(f64, f64)]) {
        for (i, p) in pts.iter().enumerate() {
            if i > 0 {
                self.body.push(' ');
            }
            let _ = write!(self.body, "{} {}", P(p.0), P(p.1));
        }
    }
    /// The end of an element stroked and not filled (round joins, `dash` a `stroke-dasharray`).
    fn unfilled_stroke_end(&mut self, stroke: &str, width: f64, dash: Option<&str>) {
        let _ = write!(
            self.body,
            " fill=\"none\" stroke=\"{}\" stroke-width=\"{}\" stroke-linejoin=\"round\"",
            xml_escape(stroke),
            P(width)
        );
        if let Some(d) = dash {
            let _ = write!(self.body, " stroke-dasharray=\"{d}\"");
        }
        self.body.push_str("/>\n");
    }
    /// The complete document.
    pub fn finish(self) -> String {
        let mut s = String::with_capacity(self.body.len() + 160);
        let _ = writeln!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\">",
            P(self.w),
            P(self.h),
            P(self.w),
            P(self.h)
        );
        s.push_str(&self.body);
        s.push_str("</svg>\n");
        s
    }
}

/// Reads a numeric attribute (`width="…"`) of the root `<svg>` element.
pub fn root_attr(svg: &str, name: &str) -> Option<f64> {
    let start = svg.find("<svg")?;
    let end = start + svg[start..].find('>')?;
    let tag = &svg[start..end];
    let key = format!(" {name}=\"");
    let i = tag.find(&key)? + key.len();
    let j = i + tag[i..].find('"')?;
    tag[i..j].trim_end_matches("px").parse().ok()
}
