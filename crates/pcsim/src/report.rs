//! The study report: one self-contained HTML page and a Markdown twin.
//!
//! A [`Report`] is a title and [`Section`]s of [`Block`]s (sub-heading, paragraph, preformatted
//! text, inline SVG figure, table, key–value list). [`Report::to_html`] writes one page with
//! inline CSS and inline SVG, a table of contents, no script and no external reference of any
//! kind (the only `href`s are `#…` anchors; the SVG namespace URI is dropped, HTML5 does not
//! need it). [`Report::to_markdown`] references figures by relative path
//! (`figures/ID.svg`); write them with [`Report::figures`]. The format is described in
//! `docs/report-format.md`.

use crate::svg::xml_escape;
use std::fmt::Write;

/// A table of strings with a header row.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Table {
    /// Column names (with units, e.g. `"σ (N)"`).
    pub header: Vec<String>,
    /// Rows; a row shorter than the header is padded with empty cells, extra cells are kept in
    /// CSV and dropped in Markdown/HTML.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with the given header and no rows.
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        Table {
            header: header.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row.
    pub fn push<S: Into<String>>(&mut self, row: impl IntoIterator<Item = S>) {
        self.rows.push(row.into_iter().map(Into::into).collect());
    }

    /// CSV with RFC 4180 quoting, lines ending in `\n`.
    pub fn to_csv(&self) -> String {
        let mut s = crate::io::csv_line(&self.header);
        for r in &self.rows {
            s.push_str(&crate::io::csv_line(r));
        }
        s
    }

    fn cell(row: &[String], i: usize) -> &str {
        row.get(i).map(String::as_str).unwrap_or("")
    }

    /// A GitHub-flavoured Markdown table (`|` and newlines in cells escaped).
    pub fn to_markdown(&self) -> String {
        let n = self.header.len();
        let mut s = String::new();
        if n == 0 {
            return s;
        }
        let line = |s: &mut String, cells: Vec<&str>| {
            s.push('|');
            for c in cells {
                s.push(' ');
                s.push_str(&md_cell(c));
                s.push_str(" |");
            }
            s.push('\n');
        };
        line(&mut s, self.header.iter().map(String::as_str).collect());
        s.push('|');
        for _ in 0..n {
            s.push_str(" --- |");
        }
        s.push('\n');
        for r in &self.rows {
            line(&mut s, (0..n).map(|i| Self::cell(r, i)).collect());
        }
        s
    }

    fn to_html(&self, caption: Option<&str>) -> String {
        let n = self.header.len();
        let mut s = String::from("<table>\n");
        if let Some(c) = caption {
            let _ = writeln!(s, "<caption>{}</caption>", xml_escape(c));
        }
        s.push_str("<thead><tr>");
        for h in &self.header {
            let _ = write!(s, "<th>{}</th>", xml_escape(h));
        }
        s.push_str("</tr></thead>\n<tbody>\n");
        for r in &self.rows {
            s.push_str("<tr>");
            for i in 0..n {
                let _ = write!(s, "<td>{}</td>", xml_escape(Self::cell(r, i)));
            }
            s.push_str("</tr>\n");
        }
        s.push_str("</tbody>\n</table>\n");
        s
    }
}

/// One block of a section.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// A sub-heading.
    Heading(String),
    /// A paragraph of plain text (escaped; blank lines are not special).
    Paragraph(String),
    /// Preformatted text (monospace, escaped), e.g. a command line or a log excerpt.
    Preformatted(String),
    /// An inline SVG figure.
    Figure {
        /// Identifier (`fig03`): the HTML id of the `<svg>` and the Markdown file stem.
        /// Characters other than `A–Z a–z 0–9 - _` are replaced by `_`.
        id: String,
        /// A complete `<svg …>…</svg>` document (e.g. from [`crate::svg`]).
        svg: String,
        /// Caption (plain text).
        caption: String,
    },
    /// A table with an optional caption.
    Table {
        /// The table.
        table: Table,
        /// Caption (plain text).
        caption: Option<String>,
    },
    /// A list of key–value pairs (e.g. parameters with units).
    KeyValue(Vec<(String, String)>),
}

impl Block {
    /// A figure block (the id is made safe for HTML ids and file names).
    pub fn figure(id: &str, svg: String, caption: impl Into<String>) -> Self {
        Block::Figure {
            id: safe_id(id),
            svg,
            caption: caption.into(),
        }
    }
    /// A table block.
    pub fn table(table: Table, caption: Option<&str>) -> Self {
        Block::Table {
            table,
            caption: caption.map(str::to_string),
        }
    }
}

/// A section: a heading and its blocks.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Section {
    /// Section heading (plain text).
    pub heading: String,
    /// Content.
    pub blocks: Vec<Block>,
}

impl Section {
    /// An empty section.
    pub fn new(heading: impl Into<String>) -> Self {
        Section {
            heading: heading.into(),
            blocks: Vec::new(),
        }
    }
    /// Appends a block.
    pub fn push(&mut self, b: Block) -> &mut Self {
        self.blocks.push(b);
        self
    }
    /// Appends a paragraph.
    pub fn paragraph(&mut self, text: impl Into<String>) -> &mut Self {
        self.push(Block::Paragraph(text.into()))
    }
}

/// A report: a title and sections.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Report {
    /// Page title.
    pub title: String,
    /// Sections in order.
    pub sections: Vec<Section>,
}

fn safe_id(id: &str) -> String {
    let s: String = id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() {
        "figure".into()
    } else {
        s
    }
}

fn md_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for (i, c) in s.chars().enumerate() {
        match c {
            '\\' | '`' | '*' | '_' | '[' | ']' | '<' | '>' | '|' => {
                out.push('\\');
                out.push(c);
            }
            '#' if i == 0 => out.push_str("\\#"),
            c => out.push(c),
        }
    }
    out
}

fn md_cell(s: &str) -> String {
    md_escape(s).replace("\r\n", "<br>").replace('\n', "<br>")
}

const CSS: &str = "body{font-family:DejaVu Sans,Arial,Helvetica,sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#111;line-height:1.45}\
h1{font-size:1.7em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.8em}\
nav.toc{background:#f6f6f6;border:1px solid #ddd;padding:.5em 1.2em}nav.toc ol{margin:.3em 0}\
figure{margin:1.2em 0;text-align:center}figure svg{max-width:100%;height:auto}\
figcaption{font-size:.92em;color:#333;margin-top:.3em}\
table{border-collapse:collapse;margin:1em 0;font-size:.92em}th,td{border:1px solid #bbb;padding:.25em .6em;text-align:right}\
th{background:#eee}td:first-child,th:first-child{text-align:left}caption{caption-side:top;font-weight:bold;padding:.3em}\
pre{background:#f6f6f6;border:1px solid #ddd;padding:.6em;overflow-x:auto}\
dl.kv{display:grid;grid-template-columns:max-content auto;gap:.2em 1em}dl.kv dt{font-weight:bold}dl.kv dd{margin:0}";

/// Prepares an SVG document for inlining: drops an XML declaration, a DOCTYPE and the SVG
/// namespace URI (so the page holds no `http:` at all), and sets the root's `id`.
fn inline_svg(svg: &str, id: &str) -> String {
    let start = svg.find("<svg").unwrap_or(svg.len());
    let body = &svg[start..];
    if body.is_empty() {
        return format!("<svg id=\"{id}\" width=\"10\" height=\"10\" viewBox=\"0 0 10 10\"></svg>");
    }
    let body = body
        .replace(" xmlns=\"http://www.w3.org/2000/svg\"", "")
        .replace(" xmlns:xlink=\"http://www.w3.org/1999/xlink\"", "");
    // Replace the root id if present, else insert one.
    let tag_end = body.find('>').unwrap_or(body.len());
    let (tag, rest) = body.split_at(tag_end);
    let tag = match tag.find(" id=\"") {
        Some(i) => {
            let j = tag[i + 5..]
                .find('"')
                .map(|j| i + 5 + j + 1)
                .unwrap_or(tag.len());
            format!("{} id=\"{id}\"{}", &tag[..i], &tag[j..])
        }
        None => format!("<svg id=\"{id}\"{}", &tag["<svg".len()..]),
    };
    format!("{tag}{}", rest.trim_end())
}

impl Report {
    /// An empty report.
    pub fn new(title: impl Into<String>) -> Self {
        Report {
            title: title.into(),
            sections: Vec::new(),
        }
    }

    /// Appends a section and returns it for filling.
    pub fn section(&mut self, heading: impl Into<String>) -> &mut Section {
        self.sections.push(Section::new(heading));
        let n = self.sections.len();
        &mut self.sections[n - 1]
    }

    /// All figures as `(id, svg)` in order, for writing `figures/ID.svg` next to the Markdown.
    pub fn figures(&self) -> Vec<(&str, &str)> {
        self.sections
            .iter()
            .flat_map(|s| s.blocks.iter())
            .filter_map(|b| match b {
                Block::Figure { id, svg, .. } => Some((id.as_str(), svg.as_str())),
                _ => None,
            })
            .collect()
    }

    /// One self-contained HTML page (inline CSS and SVG, table of contents, no script, no
    /// external reference).
    pub fn to_html(&self) -> String {
        let mut s = String::new();
        let title = xml_escape(&self.title);
        let _ = write!(
            s,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{title}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<h1>{title}</h1>\n"
        );
        if !self.sections.is_empty() {
            s.push_str("<nav class=\"toc\"><strong>Contents</strong>\n<ol>\n");
            for (i, sec) in self.sections.iter().enumerate() {
                let _ = writeln!(
                    s,
                    "<li><a href=\"#sec-{}\">{}</a></li>",
                    i + 1,
                    xml_escape(&sec.heading)
                );
            }
            s.push_str("</ol>\n</nav>\n");
        }
        for (i, sec) in self.sections.iter().enumerate() {
            let _ = writeln!(
                s,
                "<section>\n<h2 id=\"sec-{}\">{}. {}</h2>",
                i + 1,
                i + 1,
                xml_escape(&sec.heading)
            );
            for b in &sec.blocks {
                match b {
                    Block::Heading(h) => {
                        let _ = writeln!(s, "<h3>{}</h3>", xml_escape(h));
                    }
                    Block::Paragraph(p) => {
                        let _ = writeln!(s, "<p>{}</p>", xml_escape(p));
                    }
                    Block::Preformatted(p) => {
                        let _ = writeln!(s, "<pre>{}</pre>", xml_escape(p));
                    }
                    Block::Figure { id, svg, caption } => {
                        let id = safe_id(id);
                        let _ = writeln!(
                            s,
                            "<figure id=\"figure-{id}\">\n{}\n<figcaption>{}</figcaption>\n</figure>",
                            inline_svg(svg, &id),
                            xml_escape(caption)
                        );
                    }
                    Block::Table { table, caption } => {
                        s.push_str(&table.to_html(caption.as_deref()));
                    }
                    Block::KeyValue(kv) => {
                        s.push_str("<dl class=\"kv\">\n");
                        for (k, v) in kv {
                            let _ =
                                writeln!(s, "<dt>{}</dt><dd>{}</dd>", xml_escape(k), xml_escape(v));
                        }
                        s.push_str("</dl>\n");
                    }
                }
            }
            s.push_str("</section>\n");
        }
        s.push_str("</body>\n</html>\n");
        s
    }

    /// Markdown; each figure is an image link `![caption](FIGURE_DIR/ID.svg)` (relative, e.g.
    /// `figure_dir = "figures"` gives `figures/fig03.svg`).
    pub fn to_markdown(&self, figure_dir: &str) -> String {
        let dir = figure_dir.trim_end_matches('/');
        let mut s = format!("# {}\n\n", md_escape(&self.title));
        if !self.sections.is_empty() {
            s.push_str("Contents:\n\n");
            for (i, sec) in self.sections.iter().enumerate() {
                let _ = writeln!(s, "{}. {}", i + 1, md_escape(&sec.heading));
            }
            s.push('\n');
        }
        for (i, sec) in self.sections.iter().enumerate() {
            let _ = write!(s, "## {}. {}\n\n", i + 1, md_escape(&sec.heading));
            for b in &sec.blocks {
                match b {
                    Block::Heading(h) => {
                        let _ = write!(s, "### {}\n\n", md_escape(h));
                    }
                    Block::Paragraph(p) => {
                        let _ = write!(s, "{}\n\n", md_escape(p));
                    }
                    Block::Preformatted(p) => {
                        // A fence longer than any backtick run inside.
                        let mut fence = String::from("```");
                        while p.contains(&fence) {
                            fence.push('`');
                        }
                        let _ = write!(s, "{fence}\n{}\n{fence}\n\n", p.trim_end_matches('\n'));
                    }
                    Block::Figure { id, caption, .. } => {
                        let path = if dir.is_empty() {
                            format!("{}.svg", safe_id(id))
                        } else {
                            format!("{dir}/{}.svg", safe_id(id))
                        };
                        let _ = write!(
                            s,
                            "![{}]({path})\n\n*{}*\n\n",
                            md_escape(caption),
                            md_escape(caption)
                        );
                    }
                    Block::Table { table, caption } => {
                        if let Some(c) = caption {
                            let _ = write!(s, "**{}**\n\n", md_escape(c));
                        }
                        s.push_str(&table.to_markdown());
                        s.push('\n');
                    }
                    Block::KeyValue(kv) => {
                        for (k, v) in kv {
                            let _ = writeln!(s, "- **{}**: {}", md_escape(k), md_escape(v));
                        }
                        s.push('\n');
                    }
                }
            }
        }
        s
    }
}

/// `items` joined by ", " between `before` and `after`, for a sentence or clause that lists
/// them; empty when there are none.
pub fn listed(before: &str, items: &[String], after: &str) -> String {
    if items.is_empty() {
        String::new()
    } else {
        format!("{before}{}{after}", items.join(", "))
    }
}

/// Finds references to external resources in an HTML page: any `http:`, `https:`, `ftp:`,
/// `file:` or `//` URL, any `src=`, any `href=` / `xlink:href=` not starting with `#`, any
/// `url(` not starting with `#`, `@import` and `<script`. Returns the offending snippets (empty:
/// the page is self-contained).
pub fn external_references(html: &str) -> Vec<String> {
    let lower = html.to_ascii_lowercase();
    let mut found = Vec::new();
    let snippet = |i: usize| {
        let j = (i + 60).min(html.len());
        let mut j2 = j;
        while !html.is_char_boundary(j2) {
            j2 -= 1;
        }
        html[i..j2].to_string()
    };
    for pat in [
        "http:", "https:", "ftp:", "file:", "@import", "<script", "src=",
    ] {
        let mut k = 0;
        while let Some(i) = lower[k..].find(pat) {
            // A URL scheme starts a word: "π-profile:" in a label is not a "file:" URL.
            let prev = lower[..k + i].chars().next_back();
            let starts_word = !prev.is_some_and(|c| c.is_alphanumeric() || c == '-' || c == '_');
            if starts_word || !pat.ends_with(':') {
                found.push(snippet(k + i));
            }
            k += i + pat.len();
        }
    }
    for pat in ["href=", "url("] {
        let mut k = 0;
        while let Some(i) = lower[k..].find(pat) {
            let after = lower[k + i + pat.len()..].trim_start_matches(['"', '\'', ' ']);
            if !after.starts_with('#') {
                found.push(snippet(k + i));
            }
            k += i + pat.len();
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn listed_joins_between_its_words_or_is_empty() {
        let v = ["a".to_string(), "b c".to_string()];
        assert_eq!(listed("Not ok: ", &v, "."), "Not ok: a, b c.");
        assert_eq!(listed("Not ok: ", &v[..1], "."), "Not ok: a.");
        assert_eq!(listed("Not ok: ", &[], "."), "");
    }

    #[test]
    fn ids_are_sanitised() {
        assert_eq!(safe_id("fig 03/a"), "fig_03_a");
        assert_eq!(safe_id(""), "figure");
    }

    #[test]
    fn inline_svg_sets_id_and_drops_namespace() {
        let s = inline_svg(
            "<?xml version=\"1.0\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"1\"></svg>\n",
            "fig01",
        );
        assert_eq!(s, "<svg id=\"fig01\" width=\"1\"></svg>");
        let s = inline_svg("<svg id=\"old\" width=\"1\"></svg>", "new");
        assert_eq!(s, "<svg id=\"new\" width=\"1\"></svg>");
    }

    #[test]
    fn markdown_escapes() {
        assert_eq!(md_escape("a_b|c"), "a\\_b\\|c");
        assert_eq!(md_escape("#1 #2"), "\\#1 #2");
    }
}
