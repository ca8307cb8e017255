//! Composite figures: several SVG documents placed in one, as nested `<svg>` elements (each
//! keeps its own coordinates, so no id or transform is needed).
//!
//! A report column is [`REPORT_WIDTH`] px wide; [`fit`] lays panels out in rows no wider than
//! that, so a composite is shown at full size (its text at its own size) rather than scaled
//! down until it cannot be read.

use super::doc::{root_attr, P};
use std::fmt::Write;

/// Width of the report's text column, px: figures up to this width are shown at 1:1.
pub const REPORT_WIDTH: f64 = 1000.0;
const GAP: f64 = 10.0;

fn parts(svgs: &[String]) -> Vec<(f64, f64, &str)> {
    let mut v = Vec::new();
    for svg in svgs {
        if let (Some(w), Some(h), Some(i)) = (
            root_attr(svg, "width"),
            root_attr(svg, "height"),
            svg.find("<svg"),
        ) {
            v.push((w, h, &svg[i..]));
        }
    }
    v
}

fn compose(rows: &[Vec<(f64, f64, &str)>]) -> String {
    let total_w = rows
        .iter()
        .map(|r| r.iter().map(|p| p.0).sum::<f64>() + GAP * r.len().saturating_sub(1) as f64)
        .fold(0.0, f64::max)
        .max(1.0);
    let total_h = (rows
        .iter()
        .map(|r| r.iter().map(|p| p.1).fold(0.0, f64::max))
        .sum::<f64>()
        + GAP * rows.len().saturating_sub(1) as f64)
        .max(1.0);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\">",
        P(total_w),
        P(total_h),
        P(total_w),
        P(total_h)
    );
    let _ = writeln!(
        s,
        "<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"#ffffff\"/>",
        P(total_w),
        P(total_h)
    );
    let mut y = 0.0;
    for row in rows {
        let row_w = row.iter().map(|p| p.0).sum::<f64>() + GAP * row.len().saturating_sub(1) as f64;
        let mut x = ((total_w - row_w) / 2.0).max(0.0);
        for (w, _, body) in row {
            let _ = write!(s, "<svg x=\"{}\" y=\"{}\"", P(x), P(y));
            s.push_str(body["<svg".len()..].trim_end());
            s.push('\n');
            x += w + GAP;
        }
        y += row.iter().map(|p| p.1).fold(0.0, f64::max) + GAP;
    }
    s.push_str("</svg>\n");
    s
}

/// Puts several SVG documents next to each other (left to right, top-aligned, 10 px apart) in
/// one SVG. Inputs that are not SVG (no `<svg` root with numeric width and height) are skipped.
pub fn side_by_side(svgs: &[String]) -> String {
    compose(&[parts(svgs)])
}

/// Puts several SVG documents one under the other (centred, 10 px apart).
pub fn stack(svgs: &[String]) -> String {
    let rows: Vec<Vec<(f64, f64, &str)>> = parts(svgs).into_iter().map(|p| vec![p]).collect();
    compose(&rows)
}

/// Rows of panels, each row as many as fit in `max_width` px (at least one), rows centred.
pub fn grid(svgs: &[String], max_width: f64) -> String {
    let mut rows: Vec<Vec<(f64, f64, &str)>> = Vec::new();
    let mut cur: Vec<(f64, f64, &str)> = Vec::new();
    let mut cur_w = 0.0;
    for p in parts(svgs) {
        let add = if cur.is_empty() { p.0 } else { GAP + p.0 };
        if !cur.is_empty() && cur_w + add > max_width + 1e-9 {
            rows.push(std::mem::take(&mut cur));
            cur_w = 0.0;
        }
        cur_w += if cur.is_empty() { p.0 } else { GAP + p.0 };
        cur.push(p);
    }
    if !cur.is_empty() {
        rows.push(cur);
    }
    compose(&rows)
}

/// [`grid`] at [`REPORT_WIDTH`].
pub fn fit(svgs: &[String]) -> String {
    grid(svgs, REPORT_WIDTH)
}
