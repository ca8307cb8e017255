//! A browser-free check of written SVG: reads every `<text>` element back from the document,
//! estimates the box it covers (DejaVu Sans advance widths, [`super::text::text_width`], which
//! are never narrower than the rendered glyphs in that font or in the narrower fallbacks) and
//! reports boxes that leave the viewport of their `<svg>` element (the root or a nested one
//! placed by [`super::layout`]), or that overlap one another.
//!
//! Only what the charts write is understood: `<svg>` elements with `x`, `y`, `width`, `height`
//! and `viewBox`, `<text>` with plain content and at most a `rotate(-90 x y)` about its own
//! anchor. Anything else that would move text (a `transform` on another element, `<tspan>`) is
//! an error, so the check never passes by not understanding a figure.
//! `scripts/check-report.sh` makes the same check in Chromium with the real font.

use super::doc::{text_box, Anchor, Rect};
use super::text::text_width;

/// One text element of a document, with its estimated box and its viewport, in the root's px.
#[derive(Debug, Clone, PartialEq)]
pub struct TextBox {
    /// The text (entities decoded).
    pub text: String,
    /// Estimated box of the glyphs.
    pub bbox: Rect,
    /// Viewport of the innermost `<svg>` holding the text.
    pub viewport: Rect,
}

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let mut rest = tag;
    loop {
        let i = rest.find(name)?;
        let before = rest[..i].chars().last();
        let after = &rest[i + name.len()..];
        if matches!(before, Some(' ' | '\n' | '\t')) && after.starts_with("=\"") {
            let v = &after[2..];
            let j = v.find('"')?;
            return Some(&v[..j]);
        }
        rest = &rest[i + name.len()..];
    }
}

fn num(tag: &str, name: &str, default: f64) -> Result<f64, String> {
    match attr(tag, name) {
        None => Ok(default),
        Some(v) => v
            .trim_end_matches("px")
            .parse::<f64>()
            .map_err(|_| format!("attribute {name}=\"{v}\" is not a number")),
    }
}

fn decode(s: &str) -> Result<String, String> {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        let j = rest[i..].find(';').ok_or("unterminated entity")? + i;
        let ent = &rest[i + 1..j];
        let c = match ent {
            "amp" => '&',
            "lt" => '<',
            "gt" => '>',
            "quot" => '"',
            "apos" => '\'',
            _ => {
                let code = if let Some(h) = ent.strip_prefix("#x") {
                    u32::from_str_radix(h, 16).ok()
                } else if let Some(d) = ent.strip_prefix('#') {
                    d.parse().ok()
                } else {
                    None
                };
                code.and_then(char::from_u32)
                    .ok_or_else(|| format!("unknown entity &{ent};"))?
            }
        };
        out.push(c);
        rest = &rest[j + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

#[derive(Clone, Copy)]
struct Frame {
    ox: f64,
    oy: f64,
    scale: f64,
    viewport: Rect,
}

/// Every text element of `svg` with its estimated box, in document order.
pub fn text_boxes(svg: &str) -> Result<Vec<TextBox>, String> {
    let mut out = Vec::new();
    let mut stack: Vec<Frame> = Vec::new();
    let mut i = 0;
    while let Some(k) = svg[i..].find('<') {
        let start = i + k;
        let end = start + svg[start..].find('>').ok_or("unterminated tag")?;
        let tag = &svg[start + 1..end];
        i = end + 1;
        let name: String = tag
            .trim_start_matches('/')
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric())
            .collect();
        if tag.starts_with('/') {
            if name == "svg" {
                stack.pop().ok_or("stray </svg>")?;
            }
            continue;
        }
        match name.as_str() {
            "svg" => {
                let w = num(tag, "width", f64::NAN)?;
                let h = num(tag, "height", f64::NAN)?;
                if !(w.is_finite() && h.is_finite()) {
                    return Err("an <svg> element without numeric width and height".into());
                }
                let vb_w = match attr(tag, "viewBox") {
                    Some(vb) => {
                        let v: Vec<f64> = vb
                            .split_whitespace()
                            .map(|x| x.parse::<f64>())
                            .collect::<Result<_, _>>()
                            .map_err(|_| format!("viewBox=\"{vb}\" is not four numbers"))?;
                        if v.len() != 4 || v[0] != 0.0 || v[1] != 0.0 || v[2] <= 0.0 {
                            return Err(format!("unsupported viewBox=\"{vb}\""));
                        }
                        if ((v[3] / v[2]) - (h / w)).abs() > 1e-3 * (h / w) {
                            return Err(format!("viewBox=\"{vb}\" has another aspect ratio"));
                        }
                        v[2]
                    }
                    None => w,
                };
                let (px, py, ps) = stack
                    .last()
                    .map_or((0.0, 0.0, 1.0), |f| (f.ox, f.oy, f.scale));
                let ox = px + ps * num(tag, "x", 0.0)?;
                let oy = py + ps * num(tag, "y", 0.0)?;
                let viewport = Rect {
                    x0: ox,
                    y0: oy,
                    x1: ox + ps * w,
                    y1: oy + ps * h,
                };
                let f = Frame {
                    ox,
                    oy,
                    scale: ps * w / vb_w,
                    viewport,
                };
                if !tag.ends_with('/') {
                    stack.push(f);
                }
            }
            "text" => {
                let f = *stack.last().ok_or("<text> outside <svg>")?;
                let close = svg[i..].find("</text>").ok_or("unterminated <text>")? + i;
                let content = &svg[i..close];
                if content.contains('<') {
                    return Err("markup inside <text> is not understood".into());
                }
                i = close + "</text>".len();
                let s = decode(content)?;
                let x = num(tag, "x", 0.0)?;
                let y = num(tag, "y", 0.0)?;
                let size = num(tag, "font-size", f64::NAN)?;
                if !size.is_finite() {
                    return Err(format!("text {s:?} has no font-size"));
                }
                let anchor = match attr(tag, "text-anchor") {
                    None | Some("start") => Anchor::Start,
                    Some("middle") => Anchor::Middle,
                    Some("end") => Anchor::End,
                    Some(a) => return Err(format!("text-anchor=\"{a}\" not understood")),
                };
                let bold = attr(tag, "font-weight") == Some("bold");
                let vertical = match attr(tag, "transform") {
                    None => false,
                    Some(t) => {
                        let args: Vec<f64> = t
                            .strip_prefix("rotate(-90 ")
                            .and_then(|r| r.strip_suffix(')'))
                            .map(|r| {
                                r.split_whitespace()
                                    .filter_map(|v| v.parse().ok())
                                    .collect()
                            })
                            .unwrap_or_default();
                        if args.len() != 2
                            || (args[0] - x).abs() > 1e-6
                            || (args[1] - y).abs() > 1e-6
                        {
                            return Err(format!("transform=\"{t}\" on text {s:?} not understood"));
                        }
                        true
                    }
                };
                let b = text_box(x, y, text_width(&s, size, bold), size, anchor, vertical);
                let map = |u: f64, v: f64| (f.ox + f.scale * u, f.oy + f.scale * v);
                let (x0, y0) = map(b.x0, b.y0);
                let (x1, y1) = map(b.x1, b.y1);
                out.push(TextBox {
                    text: s,
                    bbox: Rect { x0, y0, x1, y1 },
                    viewport: f.viewport,
                });
            }
            "tspan" | "textPath" => return Err(format!("<{name}> is not understood")),
            _ => {
                if attr(tag, "transform").is_some() {
                    return Err(format!("transform on <{name}> is not understood"));
                }
            }
        }
    }
    if !stack.is_empty() {
        return Err("unclosed <svg>".into());
    }
    Ok(out)
}

/// The text elements whose estimated box leaves their viewport by more than 0.5 px.
pub fn text_overflows(svg: &str) -> Result<Vec<TextBox>, String> {
    Ok(text_boxes(svg)?
        .into_iter()
        .filter(|t| !t.text.trim().is_empty() && !t.viewport.encloses(&t.bbox, 0.5))
        .collect())
}

/// Pairs of text elements whose estimated boxes overlap by more than `tol` px each way.
pub fn text_overlaps(svg: &str, tol: f64) -> Result<Vec<(TextBox, TextBox)>, String> {
    let b: Vec<TextBox> = text_boxes(svg)?
        .into_iter()
        .filter(|t| !t.text.trim().is_empty())
        .collect();
    let mut out = Vec::new();
    for i in 0..b.len() {
        for j in i + 1..b.len() {
            if b[i].bbox.overlaps(&b[j].bbox, tol) {
                out.push((b[i].clone(), b[j].clone()));
            }
        }
    }
    Ok(out)
}

/// A readable list of overflowing texts (empty when there is none), for test messages.
pub fn describe(boxes: &[TextBox]) -> String {
    boxes
        .iter()
        .map(|t| {
            format!(
                "{:?}: box x {:.1}–{:.1}, y {:.1}–{:.1} outside x {:.1}–{:.1}, y {:.1}–{:.1}",
                t.text,
                t.bbox.x0,
                t.bbox.x1,
                t.bbox.y0,
                t.bbox.y1,
                t.viewport.x0,
                t.viewport.x1,
                t.viewport.y0,
                t.viewport.y1
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_follow_anchor_rotation_and_nesting() {
        let s = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"200\" height=\"100\" viewBox=\"0 0 200 100\">\
<text x=\"10\" y=\"50\" font-size=\"10\">ii</text>\
<svg x=\"100\" y=\"0\" width=\"100\" height=\"100\" viewBox=\"0 0 100 100\">\
<text x=\"50\" y=\"50\" font-size=\"10\" text-anchor=\"end\" transform=\"rotate(-90 50 50)\">ii</text>\
</svg></svg>";
        let b = text_boxes(s).unwrap();
        assert_eq!(b.len(), 2);
        let w = 5.56 * crate::charts::text::WIDTH_MARGIN;
        assert!((b[0].bbox.x1 - (10.0 + w)).abs() < 1e-9);
        assert!((b[0].bbox.y0 - 40.7).abs() < 1e-9);
        // Rotated, end-anchored: runs downward from y = 50, x within [150 − 9.3, 150 + 2.4].
        assert!((b[1].bbox.y0 - 50.0).abs() < 1e-9 && (b[1].bbox.y1 - (50.0 + w)).abs() < 1e-9);
        assert!((b[1].bbox.x0 - 140.7).abs() < 1e-9);
        assert_eq!(b[1].viewport.x0, 100.0);
        assert!(text_overflows(s).unwrap().is_empty());
    }

    #[test]
    fn text_past_the_edge_or_of_a_nested_svg_is_found() {
        let s = "<svg width=\"100\" height=\"50\" viewBox=\"0 0 100 50\"><text x=\"95\" y=\"20\" font-size=\"10\">x</text></svg>";
        assert_eq!(text_overflows(s).unwrap().len(), 1);
        let s = "<svg width=\"300\" height=\"50\" viewBox=\"0 0 300 50\"><svg x=\"0\" y=\"0\" width=\"100\" height=\"50\" viewBox=\"0 0 100 50\"><text x=\"95\" y=\"20\" font-size=\"10\">xx</text></svg></svg>";
        assert_eq!(
            text_overflows(s).unwrap().len(),
            1,
            "clipped by the inner svg"
        );
        let s = "<svg width=\"100\" height=\"50\"><text x=\"50\" y=\"5\" font-size=\"10\" text-anchor=\"middle\">x</text></svg>";
        assert_eq!(text_overflows(s).unwrap().len(), 1, "above the top");
    }

    #[test]
    fn what_it_cannot_read_is_an_error() {
        let bad = [
            "<svg width=\"10\" height=\"10\"><g transform=\"translate(5 0)\"><text x=\"0\" y=\"5\" font-size=\"5\">a</text></g></svg>",
            "<svg width=\"10\" height=\"10\"><text x=\"0\" y=\"5\" font-size=\"5\"><tspan>a</tspan></text></svg>",
            "<svg width=\"10\" height=\"10\"><text x=\"0\" y=\"5\">a</text></svg>",
            "<svg width=\"10\" height=\"10\"><text x=\"0\" y=\"5\" font-size=\"5\" transform=\"rotate(45)\">a</text></svg>",
            "<svg><text x=\"0\" y=\"5\" font-size=\"5\">a</text></svg>",
        ];
        for s in bad {
            assert!(text_boxes(s).is_err(), "{s}");
        }
        assert_eq!(decode("a&#58;b&amp;&#x3c3;").unwrap(), "a:b&σ");
    }

    #[test]
    fn overlaps_are_pairs() {
        let s = "<svg width=\"100\" height=\"50\"><text x=\"10\" y=\"20\" font-size=\"10\">abc</text><text x=\"12\" y=\"22\" font-size=\"10\">abc</text><text x=\"60\" y=\"20\" font-size=\"10\">z</text></svg>";
        assert_eq!(text_overlaps(s, 0.5).unwrap().len(), 1);
    }
}
