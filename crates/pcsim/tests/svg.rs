//! Validation of the hand-written SVG charts: well-formed XML, pixel mapping, log axes,
//! decimation, determinism, degenerate input, and the publication rules: no text outside the
//! drawing, σ axes from 0, values beyond a fixed axis marked, points without a value marked
//! with their reason, markers on isolated points, legend colours that match the curves.

use pcsim::charts::check::{describe, text_overflows, text_overlaps};
use pcsim::charts::*;
use pcsim::figures::diagrams;

/// A small XML well-formedness check: balanced, properly nested tags, quoted attributes, only
/// the five predefined entities (or numeric ones), no raw `<` or `&` in text.
fn check_xml(s: &str) -> Result<(), String> {
    let b = s.as_bytes();
    let mut stack: Vec<String> = Vec::new();
    let mut i = 0;
    let mut roots = 0;
    while i < b.len() {
        match b[i] {
            b'<' => {
                let end = s[i..].find('>').ok_or("unterminated tag")? + i;
                let tag = &s[i + 1..end];
                if let Some(name) = tag.strip_prefix('/') {
                    let open = stack.pop().ok_or(format!("stray </{name}>"))?;
                    if open != name.trim() {
                        return Err(format!("<{open}> closed by </{name}>"));
                    }
                } else if tag.starts_with('?') || tag.starts_with('!') {
                    return Err(format!("unexpected <{tag}>"));
                } else {
                    let self_closing = tag.ends_with('/');
                    let body = tag.trim_end_matches('/');
                    let name: String = body.chars().take_while(|c| !c.is_whitespace()).collect();
                    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric()) {
                        return Err(format!("bad tag name in <{tag}>"));
                    }
                    check_attrs(&body[name.len()..])?;
                    if stack.is_empty() {
                        roots += 1;
                    }
                    if !self_closing {
                        stack.push(name);
                    }
                }
                i = end + 1;
            }
            b'&' => {
                let end = s[i..].find(';').ok_or("unterminated entity")? + i;
                let ent = &s[i + 1..end];
                let ok = matches!(ent, "amp" | "lt" | "gt" | "quot" | "apos")
                    || (ent.starts_with('#') && ent[1..].chars().all(|c| c.is_ascii_digit()));
                if !ok {
                    return Err(format!("bad entity &{ent};"));
                }
                i = end + 1;
            }
            b'>' => return Err("raw > in text".into()),
            _ => i += 1,
        }
    }
    if !stack.is_empty() {
        return Err(format!("unclosed {stack:?}"));
    }
    if roots != 1 {
        return Err(format!("{roots} root elements"));
    }
    Ok(())
}

fn check_attrs(mut a: &str) -> Result<(), String> {
    loop {
        a = a.trim_start();
        if a.is_empty() {
            return Ok(());
        }
        let eq = a.find('=').ok_or(format!("attribute without value: {a}"))?;
        let name = &a[..eq];
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == ':')
        {
            return Err(format!("bad attribute name {name:?}"));
        }
        let rest = &a[eq + 1..];
        if !rest.starts_with('"') {
            return Err(format!("unquoted attribute {name}"));
        }
        let close = rest[1..].find('"').ok_or("unterminated attribute")? + 1;
        let value = &rest[1..close];
        if value.contains('<') {
            return Err(format!("raw < in attribute {name}"));
        }
        a = &rest[close + 1..];
    }
}

/// Asserts that `s` holds each of `parts`.
fn assert_has(s: &str, parts: &[&str]) {
    for p in parts {
        assert!(s.contains(p), "{p:?} missing from {s}");
    }
}

fn assert_complete(s: &str) {
    assert!(
        s.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\""),
        "{}",
        &s[..60.min(s.len())]
    );
    assert!(s.contains(" viewBox=\"0 0 "));
    assert!(s.trim_end().ends_with("</svg>"));
    if let Err(e) = check_xml(s) {
        panic!("not well-formed: {e}");
    }
    let out = text_overflows(s).expect("readable by the text check");
    assert!(
        out.is_empty(),
        "text outside the drawing:\n{}",
        describe(&out)
    );
    let o = text_overlaps(s, 1.0).unwrap();
    assert!(o.is_empty(), "labels overlap: {o:?}");
}

/// The content of every `<text>` element, in order.
fn texts(s: &str) -> Vec<String> {
    s.lines()
        .filter(|l| l.starts_with("<text"))
        .filter_map(|l| {
            let a = l.find('>')? + 1;
            let b = l.rfind("</text>")?;
            Some(l[a..b].to_string())
        })
        .collect()
}

/// The `cx`/`cy` of every circle drawn with `fill`.
fn circles(s: &str, fill: &str) -> Vec<(f64, f64)> {
    s.lines()
        .filter(|l| l.starts_with("<circle") && l.contains(&format!("fill=\"{fill}\"")))
        .map(|l| {
            let num = |k: &str| -> f64 {
                let i = l.find(&format!(" {k}=\"")).unwrap() + k.len() + 3;
                l[i..i + l[i..].find('"').unwrap()].parse().unwrap()
            };
            (num("cx"), num("cy"))
        })
        .collect()
}

#[test]
fn the_checker_itself_catches_errors() {
    assert!(check_xml("<svg><g></svg>").is_err());
    assert!(check_xml("<svg>a < b</svg>").is_err());
    assert!(check_xml("<svg>a & b</svg>").is_err());
    assert!(check_xml("<svg x=1/>").is_err());
    assert!(check_xml("<svg x=\"1\"><g/></svg>").is_ok());
}

#[test]
fn a_known_point_lands_on_its_pixel() {
    // (2.5, 25) on x ∈ [0, 10], y ∈ [0, 100] is a quarter of the way along both axes of the
    // plot area, whatever the margins.
    let p = LinePlot::new("t", "x (m)", "y (N)")
        .size(800.0, 500.0)
        .x_range(0.0, 10.0)
        .y_range(0.0, 100.0)
        .legend(LegendPos::None)
        .series(Series::new("a", vec![(2.5, 25.0)]).style(Style::Markers));
    let a = p.plot_area();
    // Margins: room for the rotated y label and the widest tick label ("100"), the x labels.
    assert!(a.x0 > 50.0 && a.x0 < 75.0, "{a:?}");
    assert!(a.x1 > 770.0 && a.x1 <= 784.0, "{a:?}");
    assert!(a.y0 >= 40.0 && a.y1 <= 445.0 && a.y1 > 430.0, "{a:?}");
    let s = p.render();
    assert_complete(&s);
    let c = circles(&s, PALETTE[0]);
    assert_eq!(c.len(), 1, "{s}");
    assert!(
        (c[0].0 - (a.x0 + 0.25 * a.w())).abs() < 0.006,
        "{c:?} {a:?}"
    );
    assert!(
        (c[0].1 - (a.y1 - 0.25 * a.h())).abs() < 0.006,
        "{c:?} {a:?}"
    );
    // With a legend beside it the plot area is narrower, and the point moves with it.
    let q = p.clone().legend(LegendPos::Right);
    let b = q.plot_area();
    assert!(b.x1 < a.x1 - 40.0);
    let c = circles(&q.render(), PALETTE[0]);
    assert!((c[0].0 - (b.x0 + 0.25 * b.w())).abs() < 0.006);
    // Ticks at 0, 2, …, 10 (1-2-5 steps) with labels.
    let s = q.render();
    for t in [">0<", ">2<", ">4<", ">10<", ">100<"] {
        assert!(s.contains(&format!("{t}/text>")), "missing tick {t}");
    }
}

#[test]
fn log_axes_place_decades_evenly() {
    // x ∈ [1, 1000] on a log axis: x = 10 is a third of the way; y ∈ [0.01, 1]: 0.1 is half.
    let p = LinePlot::new("", "f (Hz)", "|S|")
        .size(800.0, 500.0)
        .x_log()
        .y_log()
        .x_range(1.0, 1000.0)
        .y_range(0.01, 1.0)
        .legend(LegendPos::None)
        .series(Series::new("s", vec![(10.0, 0.1), (-1.0, 0.5), (5.0, 0.0)]).style(Style::Markers));
    let a = p.plot_area();
    let s = p.render();
    assert_complete(&s);
    // Non-positive values are not drawable on a log axis: exactly one marker.
    let c = circles(&s, PALETTE[0]);
    assert_eq!(c.len(), 1);
    assert!((c[0].0 - (a.x0 + a.w() / 3.0)).abs() < 0.006);
    assert!((c[0].1 - (a.y1 - a.h() / 2.0)).abs() < 0.006);
    for t in [
        ">1</text>",
        ">10</text>",
        ">100</text>",
        ">1000</text>",
        ">0.01</text>",
        ">0.1</text>",
    ] {
        assert!(s.contains(t), "missing {t}");
    }
    // A wide log axis labels decades as powers of ten.
    let s = LinePlot::new("", "f (Hz)", "|P| (N per N m)")
        .x_log()
        .y_log()
        .series(Series::new("", vec![(1.0, 1e-9), (100.0, 10.0)]))
        .render();
    assert_complete(&s);
    assert_has(&s, &[">10⁻⁹</text>", ">10¹</text>"]);
}

#[test]
fn decimation_keeps_the_extremes() {
    let n = 100_000;
    let mut pts: Vec<(f64, f64)> = (0..n)
        .map(|i| (i as f64, (i as f64 * 0.01).sin()))
        .collect();
    pts[31_337].1 = 7.5;
    pts[77_777].1 = -4.25;
    let d = decimate_min_max(&pts, 0.0, n as f64, 500);
    assert!(d.len() <= 4 * 500, "{}", d.len());
    assert!(d.contains(&(31_337.0, 7.5)));
    assert!(d.contains(&(77_777.0, -4.25)));
    assert_eq!(d.first(), pts.first());
    assert_eq!(d.last(), pts.last());
    // In a rendered plot the spike reaches its pixel: 7.5 on y ∈ [−5, 10] is 12.5/15 up.
    let p = LinePlot::new("", "t (s)", "F (N)")
        .size(800.0, 500.0)
        .y_range(-5.0, 10.0)
        .legend(LegendPos::None)
        .series(Series::new("", pts));
    let a = p.plot_area();
    let s = p.render();
    assert_complete(&s);
    assert!(s.len() < 200_000, "not decimated: {} bytes", s.len());
    let y = format!(" {:.2}", a.y1 - 12.5 / 15.0 * a.h());
    assert!(
        s.contains(&format!("{y}L")) || s.contains(&format!("{y}\"")),
        "spike lost"
    );
}

#[test]
fn output_is_deterministic() {
    let mk = || {
        LinePlot::new("σ against delay", "delay τ (ms)", "σ (N)")
            .series(Series::new(
                "PID",
                vec![(0.0, 10.1), (10.0, 12.2), (20.0, 15.3)],
            ))
            .series(Series::new("fuzzy", vec![(0.0, 9.0), (10.0, 11.0), (20.0, f64::NAN)]).dashed())
            .series(Series::from_results(
                "DMC",
                [(0.0, Ok(8.0)), (10.0, Err("diverged"))],
            ))
            .hline(13.0, "no control")
            .vline(10.0, "v/s")
            .render()
    };
    let a = mk();
    assert_eq!(a, mk());
    assert_complete(&a);
    let g = vec![-3.0, 0.0, 3.0];
    let z = vec![
        vec![1.0, 2.0, 3.0],
        vec![0.0, 1.0, 2.0],
        vec![-1.0, 0.0, 1.0],
    ];
    let s1 = SurfacePlot::new("s", g.clone(), g.clone(), z.clone()).render();
    assert_eq!(s1, SurfacePlot::new("s", g.clone(), g.clone(), z).render());
    assert_complete(&s1);
    // Four quads (2 × 2 cells).
    assert_eq!(s1.matches("stroke-opacity=\"0.6\"").count(), 4);
}

#[test]
fn degenerate_input_gives_a_note_not_a_panic() {
    for p in [
        LinePlot::new("e", "x", "y"),
        LinePlot::new("e", "x", "y").series(Series::new(
            "n",
            vec![(f64::NAN, 1.0), (1.0, f64::INFINITY)],
        )),
        LinePlot::new("e", "x", "y")
            .x_range(5.0, 1.0)
            .series(Series::new("n", vec![])),
        LinePlot::new("e", "x", "y")
            .x_log()
            .series(Series::new("n", vec![(-1.0, 1.0)])),
    ] {
        let s = p.render();
        assert_complete(&s);
        assert!(s.contains(">no data</text>"));
    }
    // A constant series still gets a non-empty y range.
    let s = LinePlot::new("c", "x", "y")
        .series(Series::new("c", vec![(0.0, 5.0), (1.0, 5.0)]))
        .render();
    assert_complete(&s);
    assert!(!s.contains("no data"));
    let s = SurfacePlot::new("bad", vec![0.0, 1.0], vec![0.0], vec![vec![1.0]]).render();
    assert_complete(&s);
    assert!(s.contains("no data"));
    let s = BarChart::new("b", "σ (N)", vec![]).render();
    assert_complete(&s);
    assert!(s.contains("no data"));
}

#[test]
fn text_is_escaped() {
    let s = LinePlot::new("a < b & \"c\"", "x <m>", "y & z")
        .series(Series::new("<script>", vec![(0.0, 1.0), (1.0, 2.0)]))
        .render();
    assert_complete(&s);
    assert!(s.contains("a &lt; b &amp; &quot;c&quot;"));
    assert!(s.contains("&lt;script&gt;"));
    assert!(!s.contains("<script"));
}

#[test]
fn bars_sit_on_zero_and_carry_labels_or_their_reason() {
    let b = BarChart::new("σ", "σ (N)", vec!["PID".into(), "fuzzy PID".into()])
        .size(800.0, 500.0)
        .decimals(1)
        .series(BarSeries::from_results(
            "20 + 20 ms",
            [Ok(10.0), Err("diverged")],
        ))
        .hline(12.0, "no control");
    let s = b.render();
    assert_complete(&s);
    assert!(s.contains(">10.0</text>"));
    assert!(s.contains(">no control</text>"));
    assert!(s.contains(">PID</text>"));
    // No bar for the second category, its reason written in its place; one series: no legend.
    assert_eq!(s.matches("fill=\"#0072B2\"/>").count(), 1, "{s}");
    assert!(s.contains(">diverged</text>"));
    assert!(!s.contains(">20 + 20 ms</text>"));
    // A bar above a fixed range is cut at the edge, marked and labelled with its value.
    let s = BarChart::new("σ", "σ (N)", vec!["PID".into()])
        .y_range(0.0, 20.0)
        .series(BarSeries::new("", vec![308.8]))
        .render();
    assert_complete(&s);
    assert_has(&s, &[">308.80</text>", "<polygon"]);
}

#[test]
fn stacked_panels_share_the_x_axis_and_the_colours() {
    let s = LinePlot::new("Fig. 15", "t (s)", "Kp (N m/N)")
        .size(720.0, 640.0)
        .series(Series::new("a", vec![(0.0, 3.7), (1.0, 3.9)]))
        .series(Series::new("b", vec![(0.0, 3.0), (1.0, 3.1)]))
        .lower_panel(
            Panel::new("Ki (N m/(N s))")
                .series(Series::new("", vec![(0.0, 7.5), (1.0, 7.4)]))
                .series(Series::new("", vec![(0.0, 7.0), (1.0, 7.1)])),
        )
        .lower_panel(
            Panel::new("Kd (N m s/N)").series(Series::new("", vec![(0.0, 0.0049), (1.0, 0.0051)])),
        )
        .render();
    assert_complete(&s);
    // The x label appears once, every y label appears.
    assert_eq!(s.matches(">t (s)</text>").count(), 1);
    for l in ["Kp (N m/N)", "Ki (N m/(N s))", "Kd (N m s/N)"] {
        assert!(s.contains(&format!(">{l}</text>")), "{l}");
    }
    // The i-th curve of every panel has the colour of the i-th legend entry.
    let strokes: Vec<&str> = s
        .lines()
        .filter(|l| l.starts_with("<path"))
        .map(|l| {
            let i = l.find("stroke=\"").unwrap() + 8;
            &l[i..i + 7]
        })
        .collect();
    assert_eq!(
        strokes,
        vec![PALETTE[0], PALETTE[1], PALETTE[0], PALETTE[1], PALETTE[0]]
    );
    // A narrow range (the Kd panel) still has at least two labelled ticks.
    let kd = s.matches(">0.00").count();
    assert!(kd >= 2, "{kd} labels on the Kd axis");
}

#[test]
fn sigma_axes_start_at_zero_and_points_without_value_are_marked() {
    let p = LinePlot::new("σ", "delay (ms)", "σ (N)")
        .y_from_zero()
        .series(Series::from_results(
            "PID",
            [
                (0.0, Ok(23.0)),
                (10.0, Ok(25.0)),
                (20.0, Err("diverged")),
                (30.0, Ok(26.0)),
                (40.0, Err("contact-loss")),
            ],
        ));
    let s = p.render();
    assert_complete(&s);
    assert!(s.contains(">0</text>"), "σ axis from 0");
    assert!(!s.contains(">\u{2212}"), "no negative σ tick");
    // Two reasons, two glyphs in the legend, each named.
    assert!(
        s.contains(">no value: diverged</text>") && s.contains(">no value: contact-loss</text>")
    );
    assert!(s.contains(">no value</text>"), "the strip is labelled");
    // No segment across the gap: the line from 0 to 10 stops; markers at 0, 10 and 30 and
    // the legend's sample.
    let c = circles(&s, PALETTE[0]);
    assert_eq!(c.len(), 4, "{c:?}");
    let d = s.lines().find(|l| l.starts_with("<path")).unwrap();
    assert_eq!(d.matches('M').count(), 1, "{d}");
    assert_eq!(d.matches('L').count(), 1, "{d}");
}

#[test]
fn values_beyond_a_fixed_axis_are_marked_with_their_value() {
    let s = LinePlot::new("σ", "delay (ms)", "σ (N)")
        .y_range(0.0, 40.0)
        .series(
            Series::new("PID", vec![(0.0, 23.0), (10.0, 308.8), (20.0, 25.0)])
                .style(Style::LineMarkers),
        )
        .render();
    assert_complete(&s);
    assert!(s.contains(">309</text>"), "{s}");
    assert!(s.contains(">beyond the axis (value written)</text>"));
    // A continuous curve beyond the axis: its extreme is marked once.
    let pts: Vec<(f64, f64)> = (0..1000)
        .map(|i| {
            (
                i as f64,
                if (400..450).contains(&i) {
                    100.0 + i as f64
                } else {
                    1.0
                },
            )
        })
        .collect();
    let s = LinePlot::new("", "x (m)", "F (N)")
        .y_range(0.0, 10.0)
        .series(Series::new("", pts))
        .render();
    assert_complete(&s);
    assert_eq!(s.matches(">549</text>").count(), 1, "{s}");
}

#[test]
fn isolated_points_get_markers() {
    let s = LinePlot::new("", "x", "y (N)")
        .series(Series::new(
            "a",
            vec![
                (0.0, 1.0),
                (1.0, f64::NAN),
                (2.0, 2.0),
                (3.0, f64::NAN),
                (4.0, 3.0),
                (5.0, 3.5),
            ],
        ))
        .render();
    assert_complete(&s);
    // The points at 0 and 2 stand alone; 4–5 is a segment.
    assert_eq!(circles(&s, PALETTE[0]).len(), 2);
}

#[test]
fn long_titles_labels_and_legends_stay_inside() {
    let names: Vec<String> = (0..14)
        .map(|i| format!("a long legend entry number {i} with words"))
        .collect();
    let mut p = LinePlot::new(
        "A very long title that would never fit on one line of a figure of this width, so it wraps onto a second line",
        "a long x-axis label that says what the axis is and in which unit it is given (m)",
        "a long y-axis label with a unit that needs two lines (N)",
    )
    .size(520.0, 360.0);
    for (i, n) in names.iter().enumerate() {
        p = p.series(Series::new(
            n.clone(),
            vec![(0.0, i as f64), (1.0, 123456.0 + i as f64)],
        ));
    }
    let s = p.render();
    assert_complete(&s);
    // The legend went below the plot: the figure grew.
    let h: f64 = s[s.find("height=\"").unwrap() + 8..]
        .split('"')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(h > 360.0, "{h}");
    let s = BarChart::new(
        "Bars with a title long enough to need wrapping at this small size",
        "σ of the contact force, 20 Hz low-pass (N)",
        vec![
            "improved fuzzy PID".into(),
            "DMC-Fuzzy-PID with a long name".into(),
        ],
    )
    .size(300.0, 260.0)
    .series(BarSeries::new("a", vec![1.0, 2.0]))
    .series(BarSeries::new("b", vec![1.5, f64::NAN]))
    .render();
    assert_complete(&s);
}

#[test]
fn line_marks_draw_supports_joints_and_the_window() {
    let pts: Vec<(f64, f64)> = (0..=400)
        .map(|i| (i as f64 * 0.1, 100.0 + (i as f64 * 0.3).sin()))
        .collect();
    let marks = LineMarks {
        supports: (0..=6).map(|k| k as f64 * 8.5).collect(),
        joints: vec![12.0, 24.0, 36.0],
        window: Some((8.5, 34.0)),
    };
    let s = LinePlot::new("", "position x (m)", "Fc (N)")
        .series(Series::new("Fc", pts))
        .line_marks(marks)
        .render();
    assert_complete(&s);
    for l in [
        "support (grid line)",
        "busbar joint",
        "outside the statistics window",
    ] {
        assert!(s.contains(&format!(">{l}</text>")), "{l}");
    }
    // Supports at 0, 8.5, …, 34 within the data (0–40 m) are the grid and the tick labels.
    for t in [
        ">0</text>",
        ">8.5</text>",
        ">17</text>",
        ">25.5</text>",
        ">34</text>",
    ] {
        assert!(s.contains(t), "{t}");
    }
    // Five supports in range, and the legend's sample.
    assert_eq!(
        s.matches("stroke=\"#9a9a9a\" stroke-width=\"1.20\"")
            .count(),
        6
    );
    assert_eq!(
        s.matches("fill=\"#555555\"/>").count(),
        4,
        "three joints and the legend's"
    );
    assert_eq!(
        s.matches("fill=\"#ececec\"/>").count(),
        2,
        "shaded before and after the window"
    );
}

#[test]
fn composites_fit_the_report_column() {
    let a = SurfacePlot::new(
        "a",
        vec![0.0, 1.0],
        vec![0.0, 1.0],
        vec![vec![0.0, 1.0], vec![1.0, 2.0]],
    )
    .render();
    let s = side_by_side(&[a.clone(), a.clone(), "not svg".into()]);
    assert_complete(&s);
    // 490 + 10 + 490 = 990 wide; the second starts at x = 500.
    assert!(
        s.contains("width=\"990.00\" height=\"420.00\""),
        "{}",
        &s[..200]
    );
    assert!(s.contains("<svg x=\"500.00\" y=\"0.00\""));
    // Three do not fit in 1000 px: fit() starts a second row.
    let s = fit(&[a.clone(), a.clone(), a.clone()]);
    assert_complete(&s);
    assert!(
        s.contains("width=\"990.00\" height=\"850.00\""),
        "{}",
        &s[..200]
    );
    let s = stack(&[a.clone(), a]);
    assert!(s.contains("width=\"490.00\" height=\"850.00\""));
}

#[test]
fn diagrams_are_well_formed_and_fit_the_report_column() {
    for s in [
        diagrams::fig01_delay_loop(),
        diagrams::fig02_model_sketch(),
        diagrams::fig12_predicted_error(),
        diagrams::fig12_dmc_plus_correction(),
        diagrams::frame_drawing(
            &[(0.0, 0.0), (0.5, 1.0), (f64::NAN, 0.0)],
            &[(0, 1, "arm & rod"), (1, 2, "x")],
            &[(1, "<head>")],
        ),
    ] {
        assert_complete(&s);
        let w: f64 = s[s.find("width=\"").unwrap() + 7..]
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(w <= REPORT_WIDTH, "{w}");
    }
}

#[test]
fn coincident_series_stay_visible_and_are_named() {
    // Two delay modes that give the same run: the second has the first's values to the bit
    // (points, gap and no-value reason); a third differs by a hair.
    let pts = |eps: f64| {
        vec![
            (0.0, Ok(23.0)),
            (10.0, Ok(25.0 + eps)),
            (20.0, Err("contact-loss")),
            (30.0, Ok(26.0)),
        ]
    };
    let s = LinePlot::new("σ", "delay (ms)", "σ (N)")
        .y_from_zero()
        .series(Series::from_results("PID, sensor delay", pts(0.0)))
        .series(Series::from_results("PID, actuator delay", pts(0.0)))
        .series(Series::from_results("PID, both delay", pts(1e-9)))
        .render();
    assert_complete(&s);
    // The legend (wrapped lines joined).
    let words = texts(&s).join(" ");
    assert!(
        words.contains("PID, actuator delay (same as PID, sensor delay)"),
        "{words}"
    );
    assert!(
        s.contains(">PID, both delay</text>"),
        "not the same: no note"
    );
    assert!(!words.contains("both delay (same as"));
    // The second curve is drawn over the first in equal dashes, so both colours show; the
    // others are solid.
    let paths: Vec<&str> = s.lines().filter(|l| l.starts_with("<path")).collect();
    assert_eq!(paths.len(), 3, "{paths:?}");
    assert!(paths[1].contains(PALETTE[1]) && paths[1].contains("stroke-dasharray=\"5 5\""));
    assert!(!paths[0].contains("dasharray") && !paths[2].contains("dasharray"));
    // Its markers are dots inside the first series' markers, at the same points (three data
    // points each, plus the legend samples: the second's sample is drawn over the first's
    // colour).
    let big = circles(&s, PALETTE[0]);
    let dots = circles(&s, PALETTE[1]);
    assert_eq!(big.len(), 3 + 2, "{big:?}");
    assert_eq!(dots.len(), 3 + 1, "{dots:?}");
    for d in &dots[..3] {
        assert!(
            big.contains(d),
            "dot {d:?} not on a marker of the first series"
        );
    }
    // Each no-value point keeps its own glyph row, one per series.
    assert!(s.contains(">no value: contact-loss</text>"));

    // In a stacked plot the note is given only when the series coincide in every panel.
    let stacked = |same_below: bool| {
        LinePlot::new("σ", "delay (ms)", "σ, sensor (N)")
            .series(Series::from_results("a", pts(0.0)))
            .series(Series::from_results("b", pts(0.0)))
            .lower_panel(
                Panel::new("σ, actuator (N)")
                    .series(Series::from_results("", pts(0.0)))
                    .series(Series::from_results(
                        "",
                        pts(if same_below { 0.0 } else { 1.0 }),
                    )),
            )
            .render()
    };
    assert!(stacked(true).contains(">b (same as a)</text>"));
    let s = stacked(false);
    assert!(s.contains(">b</text>") && !s.contains("same as"), "{s}");
    // ...but the upper panel still draws it visibly over the first.
    assert!(s.contains("stroke-dasharray=\"5 5\""));
}

#[test]
fn a_bar_chart_without_any_value_keeps_its_scale_from_zero() {
    let s = BarChart::new("σ", "σ (N)", vec!["PID".into(), "fuzzy PID".into()])
        .series(BarSeries::from_results(
            "σ",
            [Err("growing"), Err("contact-loss")],
        ))
        .hline(8.96, "no control 8.96 N")
        .render();
    assert_complete(&s);
    assert!(s.contains(">growing</text>") && s.contains(">contact-loss</text>"));
    assert!(s.contains(">no control 8.96 N</text>"), "{s}");
    assert!(s.contains(">0</text>"), "σ axis from 0");
    assert!(!s.contains(">\u{2212}"), "no negative σ tick: {s}");
}
