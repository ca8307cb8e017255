//! CSV tables read through the `csv` crate: every CSV file the program reads (the line file's
//! tables, the DMC step response, the learned line maps, sweep results, traces) goes through
//! [`CsvTable::parse`], which keeps the line of each row so that errors can name the file, the
//! line, the column and the value. The readers keep their own checks and error types; this
//! module only splits the text (RFC 4180 quoting, CRLF or LF line ends).

/// How a table is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReadOptions {
    /// Lines starting with `#` are comments.
    pub comments: bool,
    /// Spaces around cells (and names in the header) are removed.
    pub trim: bool,
}

/// A CSV table: the header and the rows, each with the line it starts on (from 1). Blank lines
/// are skipped; rows may have any number of cells (the readers check the count and word the
/// error themselves).
#[derive(Debug, Clone)]
pub struct CsvTable {
    /// The column names.
    pub header: Vec<String>,
    /// The header's line.
    pub header_line: usize,
    /// The rows: (line, cells).
    pub rows: Vec<(usize, Vec<String>)>,
}

/// A table without a header (or a read error of the csv crate). (A quote inside an unquoted field is read
/// as text, as the csv crate reads it, and an unterminated quoted field runs to the end of the
/// file: the readers then refuse the cell or the row's number of cells.)
#[derive(Debug, Clone, PartialEq)]
pub struct TableError {
    /// The line (from 1), when the error is at one.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl std::fmt::Display for TableError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(l) => write!(f, "line {l}: {}", self.message),
            None => write!(f, "{}", self.message),
        }
    }
}

impl CsvTable {
    /// Splits `text` into its header (the first line that is neither blank nor a comment) and
    /// rows.
    pub fn parse(text: &str, options: ReadOptions) -> Result<CsvTable, TableError> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .comment(options.comments.then_some(b'#'))
            .trim(if options.trim {
                csv::Trim::All
            } else {
                csv::Trim::None
            })
            .from_reader(text.as_bytes());
        let mut header: Option<(usize, Vec<String>)> = None;
        let mut rows = Vec::new();
        let mut record = csv::StringRecord::new();
        let (mut line, mut counted) = (1usize, 0usize);
        loop {
            let more = reader.read_record(&mut record).map_err(|e| TableError {
                line: e.position().map(|p| {
                    let b = (p.byte() as usize).min(text.len());
                    1 + text.as_bytes()[..b].iter().filter(|&&c| c == b'\n').count()
                }),
                message: e.to_string(),
            })?;
            if !more {
                break;
            }
            // The line from the record's byte offset. The csv crate's position is where the
            // reading of the record began, before the empty and comment lines it skipped (and
            // its own line count leaves those out), so they are skipped here too.
            let mut byte = record
                .position()
                .map_or(0, |p| p.byte() as usize)
                .min(text.len());
            loop {
                let rest = &text.as_bytes()[byte..];
                let skip = match rest.first() {
                    Some(b'\n') => 1,
                    Some(b'\r') => 1,
                    Some(b'#') if options.comments => rest
                        .iter()
                        .position(|&b| b == b'\n')
                        .map_or(rest.len(), |i| i + 1),
                    _ => break,
                };
                byte += skip;
            }
            line += text.as_bytes()[counted..byte]
                .iter()
                .filter(|&&b| b == b'\n')
                .count();
            counted = byte;
            // A line of spaces (or, without trimming, an empty single cell) is blank.
            if record.len() == 1 && record[0].trim().is_empty() {
                continue;
            }
            let cells: Vec<String> = record.iter().map(str::to_string).collect();
            if header.is_none() {
                header = Some((line, cells));
            } else {
                rows.push((line, cells));
            }
        }
        let (header_line, header) = header.ok_or_else(|| TableError {
            line: None,
            message: "the table is empty: it needs a header line".into(),
        })?;
        Ok(CsvTable {
            header,
            header_line,
            rows,
        })
    }

    /// The index of the column `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain(text: &str) -> Result<CsvTable, TableError> {
        CsvTable::parse(text, ReadOptions::default())
    }

    #[test]
    fn quotes_commas_newlines_and_lines() {
        let t = plain("a,b,c\n1,\"x, \"\"y\"\"\",\n\n2,\"multi\nline\",z\n").unwrap();
        assert_eq!(t.header, ["a", "b", "c"]);
        assert_eq!(t.header_line, 1);
        assert_eq!(t.rows.len(), 2);
        assert_eq!(
            t.rows[0],
            (2, vec!["1".into(), "x, \"y\"".into(), String::new()])
        );
        // The blank line 3 is skipped; the quoted newline keeps the row on its first line.
        assert_eq!(t.rows[1].0, 4);
        assert_eq!(t.rows[1].1, ["2", "multi\nline", "z"]);
        assert_eq!(t.column("c"), Some(2));
        assert_eq!(t.column("d"), None);
    }

    #[test]
    fn comments_trimming_and_crlf() {
        let o = ReadOptions {
            comments: true,
            trim: true,
        };
        let t = CsvTable::parse(
            "# a comment\r\n x_m , y \r\n   \r\n1, 2\r\n# more\r\n3,4\r\n",
            o,
        )
        .unwrap();
        assert_eq!(
            (t.header_line, t.header.clone()),
            (2, vec!["x_m".into(), "y".into()])
        );
        assert_eq!(
            t.rows,
            [
                (4, vec!["1".into(), "2".into()]),
                (6, vec!["3".into(), "4".into()])
            ]
        );
        // Without the options the comment is the header and the spaces stay.
        let t = plain("# c\n a \n").unwrap();
        assert_eq!(t.header, ["# c"]);
        assert_eq!(t.rows, [(2, vec![" a ".into()])]);
    }

    #[test]
    fn malformed_text_is_read_as_the_csv_crate_reads_it() {
        // An unterminated quote runs to the end: one row of two cells instead of two rows.
        let t = plain("a,b\n1,\"open\n2,3\n").unwrap();
        assert_eq!(t.rows, [(2, vec!["1".into(), "open\n2,3\n".into()])]);
        let t = plain("a,b\n1,b\"c\n").unwrap();
        assert_eq!(t.rows[0].1, ["1", "b\"c"]);
        let e = plain("\n \n").unwrap_err();
        assert_eq!(e.line, None);
        assert!(e.message.contains("empty"), "{e}");
    }
}
