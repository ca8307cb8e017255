//! The report writer: self-contained HTML, Markdown with relative figure links, tables, and a
//! real-browser check of a small report with `scripts/check-report.sh` (skipped when Chromium
//! is not installed).

use pcsim::report::*;
use pcsim::svg::{LinePlot, Series};

mod common;

fn small_report() -> Report {
    let mut r = Report::new("pcsim <test> & report");
    let s = r.section("Model");
    s.paragraph("Contact force e = Fc − f0 < 5 N & \"stable\".");
    s.push(Block::KeyValue(vec![
        ("speed v".into(), "200 km/h".into()),
        ("target f0".into(), "108.8 N".into()),
    ]));
    s.push(Block::Preformatted(
        "cargo run --release -- reproduce\n".into(),
    ));
    let s = r.section("Figures");
    let plot = LinePlot::new("Fig. 3", "time t (s)", "Fc (N)")
        .series(Series::new("PID", vec![(0.0, 100.0), (1.0, 110.0)]))
        .render();
    s.push(Block::figure("fig03", plot, "Fig. 3. Contact force."));
    s.push(Block::figure(
        "fig01",
        pcsim::figures::diagrams::fig01_delay_loop(),
        "Fig. 1. The loop.",
    ));
    s.push(Block::Heading("Table".into()));
    let mut t = Table::new(["controller", "σ (N)", "change (%)"]);
    t.push(["PID", "12.30", "+18.42"]);
    t.push(["a|b", "1,5", "x"]);
    s.push(Block::table(t, Some("Table 4. Both delays.")));
    r
}

#[test]
fn html_is_self_contained_with_toc_and_escaping() {
    let h = small_report().to_html();
    assert!(h.starts_with("<!DOCTYPE html>"));
    assert_eq!(external_references(&h), Vec::<String>::new());
    // The hand scan: no URL scheme, no src, no script, every href an anchor.
    let l = h.to_ascii_lowercase();
    for bad in ["http:", "https:", "src=", "<script", "@import", "<link"] {
        assert!(!l.contains(bad), "found {bad}");
    }
    for (i, _) in l.match_indices("href=\"") {
        assert_eq!(&l[i + 6..i + 7], "#");
    }
    assert!(h.contains("<a href=\"#sec-1\">Model</a>"));
    assert!(h.contains("<h2 id=\"sec-2\">2. Figures</h2>"));
    assert!(h.contains("<title>pcsim &lt;test&gt; &amp; report</title>"));
    assert!(h.contains("e = Fc − f0 &lt; 5 N &amp; &quot;stable&quot;."));
    assert!(h.contains("<figure id=\"figure-fig03\">\n<svg id=\"fig03\" width="));
    assert!(h.contains("<svg id=\"fig01\" width="));
    assert!(h.contains("<caption>Table 4. Both delays.</caption>"));
    assert!(h.contains("<td>a|b</td><td>1,5</td>"));
    assert!(h.contains("<dt>speed v</dt><dd>200 km/h</dd>"));
    assert_eq!(h, small_report().to_html(), "not deterministic");
}

#[test]
fn external_references_are_found() {
    for bad in [
        "<img src=\"a.png\">",
        "<a href=\"http://x\">",
        "<a href='page.html'>",
        "<style>@import 'x.css';</style>",
        "<script>1</script>",
        "<rect fill=\"url(img.png)\"/>",
    ] {
        assert!(!external_references(bad).is_empty(), "{bad}");
    }
    assert!(external_references("<a href=\"#sec-1\">x</a><rect fill=\"url(#g)\"/>").is_empty());
}

#[test]
fn markdown_links_figures_by_relative_path() {
    let r = small_report();
    let m = r.to_markdown("figures");
    assert!(m.starts_with("# pcsim \\<test\\> & report\n"));
    assert!(m.contains("![Fig. 3. Contact force.](figures/fig03.svg)"));
    assert!(m.contains("![Fig. 1. The loop.](figures/fig01.svg)"));
    assert!(m.contains("| controller | σ (N) | change (%) |\n| --- | --- | --- |\n| PID | 12.30 | +18.42 |\n| a\\|b | 1,5 | x |\n"));
    assert!(m.contains("```\ncargo run --release -- reproduce\n```"));
    assert!(m.contains("- **speed v**: 200 km/h"));
    let figs = r.figures();
    assert_eq!(figs.len(), 2);
    assert_eq!(figs[0].0, "fig03");
    assert!(figs[1].1.starts_with("<svg xmlns="));
}

#[test]
fn table_csv_follows_rfc_4180() {
    let mut t = Table::new(["a", "b"]);
    t.push(["1,5", "say \"x\""]);
    t.push(["line\nbreak", ""]);
    assert_eq!(
        t.to_csv(),
        "a,b\n\"1,5\",\"say \"\"x\"\"\"\n\"line\nbreak\",\n"
    );
    let mut short = Table::new(["a", "b"]);
    short.push(["only"]);
    assert_eq!(
        short.to_markdown(),
        "| a | b |\n| --- | --- |\n| only |  |\n"
    );
}

/// Renders the small report in headless Chromium (the project's real-browser check).
#[test]
fn renders_in_headless_chromium() {
    let dir = common::scratch("chromium");
    pcsim::io::atomic_write(
        &dir.join("report.html"),
        small_report().to_html().as_bytes(),
    )
    .unwrap();
    if let Some((code, text)) = common::check_report(&dir, None) {
        assert_eq!(code, 0, "check-report failed:\n{text}");
        assert!(text.contains("OK: 2 figure(s) rendered"), "{text}");
        assert!(dir.join("report.png").metadata().unwrap().len() > 1000);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scheme_inside_a_word_is_not_a_reference() {
    use pcsim::report::external_references;
    assert!(external_references("<svg><text>π-profile: rail</text></svg>").is_empty());
    assert_eq!(
        external_references("<a href=\"file:///etc/passwd\">x</a>").len(),
        2
    );
    assert_eq!(
        external_references("<p>see http://example.org</p>").len(),
        1
    );
}
