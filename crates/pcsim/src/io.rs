//! Safe file output: atomic writes, CSV with unit-carrying headers, pretty JSON.
//!
//! Every file is first written to a temporary name in the same directory
//! (`.NAME.tmp.<pid>.<n>`), flushed and synced, then renamed over the final name, so a reader
//! (or a crash) never sees a half-written file at the final name. On error the temporary is
//! removed and a file already at the final name is left untouched.
//!
//! CSV follows RFC 4180 quoting (a field containing `,`, `"`, CR or LF is quoted and its quotes
//! doubled); lines end with `\n`. Tables with text fields are written by the `csv` crate
//! ([`csv_line`], [`write_csv_records`]); tables of numbers only, which never need quoting, are
//! joined here with each float formatted in place ([`write_csv`], the trace writer). Floats are written either as Rust's shortest round-trip
//! representation (`{}` of `f64`: `0.1`, `1e-7` is written `0.0000001`) or with a fixed number
//! of decimals; non-finite values are written `NaN`, `inf`, `-inf`.

use serde::Serialize;
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// The temporary name used while writing `path`: `.NAME.tmp.<pid>.<n>` in the same directory
/// (`n` counts writes in this process, so concurrent writes never share a temporary).
fn temp_path(path: &Path) -> io::Result<PathBuf> {
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("output path {} has no file name", path.display()),
        )
    })?;
    let n = TMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = format!(
        ".{}.tmp.{}.{}",
        name.to_string_lossy(),
        std::process::id(),
        n
    );
    Ok(path.with_file_name(tmp))
}

/// Writes the file at `path` atomically with a streaming writer: `f` writes into a buffered
/// temporary file; if `f` returns an error (or flushing, syncing or renaming fails) the temporary
/// is removed and the error returned, and nothing appears (or changes) at `path`.
pub fn atomic_write_with<F>(path: &Path, f: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let tmp = temp_path(path)?;
    let result = (|| {
        let file = File::create(&tmp)?;
        let mut w = BufWriter::new(file);
        f(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        fs::rename(&tmp, path)
    })();
    match result {
        Ok(()) => {
            // Make the rename durable; not every platform can sync a directory, so ignore errors.
            if let Some(dir) = path.parent() {
                let dir = if dir.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    dir
                };
                if let Ok(d) = File::open(dir) {
                    let _ = d.sync_all();
                }
            }
            Ok(())
        }
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Writes `bytes` to `path` atomically (temporary in the same directory, sync, rename).
pub fn atomic_write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    atomic_write_with(path, |w| w.write_all(bytes))
}

/// Creates `path` and its parents if needed; an error if it or one of its parents exists and
/// is not a directory (naming that one: the system's error says only "Not a directory").
pub fn ensure_dir(path: &Path) -> io::Result<()> {
    let not_a_dir = |p: &Path| p.exists() && !p.is_dir();
    if not_a_dir(path) {
        return Err(io::Error::new(
            io::ErrorKind::AlreadyExists,
            format!("{} exists and is not a directory", path.display()),
        ));
    }
    fs::create_dir_all(path).map_err(|e| match path.ancestors().skip(1).find(|p| not_a_dir(p)) {
        Some(file) => io::Error::new(
            e.kind(),
            format!("{} exists and is not a directory", file.display()),
        ),
        None => e,
    })
}

/// A CSV writer of the `csv` crate with this program's conventions: a field is quoted only
/// when it contains `,`, `"`, CR or LF (RFC 4180, quotes doubled), records end in `\n`.
fn csv_writer<W: Write>(w: W) -> csv::Writer<W> {
    csv::WriterBuilder::new()
        .quote_style(csv::QuoteStyle::Necessary)
        .terminator(csv::Terminator::Any(b'\n'))
        .flexible(true)
        .from_writer(w)
}

/// One CSV line (fields quoted as needed, joined by commas, ending in `\n`), written by the
/// `csv` crate.
pub fn csv_line<S: AsRef<str>>(fields: &[S]) -> String {
    let mut w = csv_writer(Vec::new());
    w.write_record(fields.iter().map(|f| f.as_ref()))
        .expect("writing CSV into memory cannot fail");
    let bytes = w
        .into_inner()
        .expect("flushing CSV into memory cannot fail");
    String::from_utf8(bytes).expect("CSV of UTF-8 fields is UTF-8")
}

/// How floats are written to CSV.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FloatFormat {
    /// Shortest representation that parses back to the same `f64` (Rust's `{}`).
    #[default]
    RoundTrip,
    /// A fixed number of decimals (`{:.N}`); `-0.000` is written `0.000`.
    Fixed(usize),
}

/// Formats one float for CSV (deterministic; `NaN`, `inf`, `-inf` for non-finite values).
pub fn format_float(v: f64, fmt: FloatFormat) -> String {
    let mut s = String::new();
    push_float(&mut s, v, fmt);
    s
}

/// Appends one float formatted as [`format_float`] does to `out`, without an allocation of its
/// own (the trace and table writers format millions of values).
pub fn push_float(out: &mut String, v: f64, fmt: FloatFormat) {
    use std::fmt::Write as _;
    if v.is_nan() {
        out.push_str("NaN");
        return;
    }
    if v.is_infinite() {
        out.push_str(if v > 0.0 { "inf" } else { "-inf" });
        return;
    }
    match fmt {
        FloatFormat::RoundTrip => {
            if v == 0.0 {
                out.push('0');
            } else {
                let _ = write!(out, "{v}");
            }
        }
        FloatFormat::Fixed(d) => {
            let start = out.len();
            let _ = write!(out, "{v:.d$}");
            let s = &out[start..];
            if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
                out.remove(start);
            }
        }
    }
}

/// Writes a numeric CSV atomically: a header line (names should carry units, e.g. `time_s`,
/// `contact_force_n`) and one line per row. A row whose length differs from the header's is an
/// `InvalidInput` error naming the row; the file is then not created. Returns the number of rows.
pub fn write_csv<I>(path: &Path, header: &[&str], rows: I, fmt: FloatFormat) -> io::Result<usize>
where
    I: IntoIterator<Item = Vec<f64>>,
{
    let mut n = 0usize;
    atomic_write_with(path, |w| {
        w.write_all(csv_line(header).as_bytes())?;
        let mut line = String::new();
        for (i, row) in rows.into_iter().enumerate() {
            if row.len() != header.len() {
                return Err(row_len_error(i, row.len(), header.len()));
            }
            line.clear();
            for (k, v) in row.iter().enumerate() {
                if k > 0 {
                    line.push(',');
                }
                push_float(&mut line, *v, fmt);
            }
            line.push('\n');
            w.write_all(line.as_bytes())?;
            n += 1;
        }
        Ok(())
    })?;
    Ok(n)
}

/// Writes a CSV of text fields atomically (RFC 4180 quoting), for tables that mix names and
/// numbers (format the numbers with [`format_float`]). Row-length rules as in [`write_csv`].
pub fn write_csv_records<I, R, S>(path: &Path, header: &[&str], rows: I) -> io::Result<usize>
where
    I: IntoIterator<Item = R>,
    R: AsRef<[S]>,
    S: AsRef<str>,
{
    let mut n = 0usize;
    atomic_write_with(path, |w| {
        let mut w = csv_writer(w);
        w.write_record(header)?;
        for (i, row) in rows.into_iter().enumerate() {
            let row = row.as_ref();
            if row.len() != header.len() {
                return Err(row_len_error(i, row.len(), header.len()));
            }
            w.write_record(row.iter().map(|f| f.as_ref()))?;
            n += 1;
        }
        w.flush()
    })?;
    Ok(n)
}

fn row_len_error(i: usize, got: usize, want: usize) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("CSV row {i} has {got} fields, the header has {want}"),
    )
}

/// Writes `value` as pretty-printed JSON (with a final newline), atomically.
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> io::Result<()> {
    let mut bytes = serde_json::to_vec_pretty(value).map_err(io::Error::other)?;
    bytes.push(b'\n');
    atomic_write(path, &bytes)
}

/// An output directory that writes files atomically below its root and remembers what it wrote.
///
/// Relative names only: an absolute name or one containing `..` is an `InvalidInput` error, so
/// a scenario can never make the program write outside its output directory. Safe to share
/// between threads.
#[derive(Debug)]
pub struct OutputDir {
    root: PathBuf,
    written: Mutex<Vec<PathBuf>>,
}

impl OutputDir {
    /// Creates the directory (and parents) if needed.
    pub fn new(root: impl Into<PathBuf>) -> io::Result<Self> {
        let root = root.into();
        ensure_dir(&root)?;
        Ok(OutputDir {
            root,
            written: Mutex::new(Vec::new()),
        })
    }

    /// The root directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Full path of a relative name, creating its parent directories.
    pub fn path(&self, rel: impl AsRef<Path>) -> io::Result<PathBuf> {
        let rel = rel.as_ref();
        let ok = !rel.as_os_str().is_empty()
            && rel.components().all(|c| matches!(c, Component::Normal(_)));
        if !ok {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "output name {} must be relative, without `..`",
                    rel.display()
                ),
            ));
        }
        let full = self.root.join(rel);
        if let Some(p) = full.parent() {
            ensure_dir(p)?;
        }
        Ok(full)
    }

    fn record(&self, rel: &Path) {
        let mut w = self.written.lock().unwrap_or_else(|e| e.into_inner());
        if !w.iter().any(|p| p == rel) {
            w.push(rel.to_path_buf());
        }
    }

    /// Writes bytes to `rel` atomically.
    pub fn write(&self, rel: impl AsRef<Path>, bytes: &[u8]) -> io::Result<PathBuf> {
        let full = self.path(rel.as_ref())?;
        atomic_write(&full, bytes)?;
        self.record(rel.as_ref());
        Ok(full)
    }

    /// Writes a numeric CSV to `rel` (see [`write_csv`]).
    pub fn write_csv<I>(
        &self,
        rel: impl AsRef<Path>,
        header: &[&str],
        rows: I,
        fmt: FloatFormat,
    ) -> io::Result<PathBuf>
    where
        I: IntoIterator<Item = Vec<f64>>,
    {
        let full = self.path(rel.as_ref())?;
        write_csv(&full, header, rows, fmt)?;
        self.record(rel.as_ref());
        Ok(full)
    }

    /// Writes pretty JSON to `rel` (see [`write_json`]).
    pub fn write_json<T: Serialize + ?Sized>(
        &self,
        rel: impl AsRef<Path>,
        value: &T,
    ) -> io::Result<PathBuf> {
        let full = self.path(rel.as_ref())?;
        write_json(&full, value)?;
        self.record(rel.as_ref());
        Ok(full)
    }

    /// The relative names written so far, sorted (deterministic whatever the thread order).
    pub fn written(&self) -> Vec<PathBuf> {
        let mut v = self
            .written
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone();
        v.sort();
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quoting() {
        // Quoted only where RFC 4180 needs it: a comma, a quote (doubled), CR or LF.
        assert_eq!(csv_line(&["plain", "", "1.5", " sp "]), "plain,,1.5, sp \n");
        assert_eq!(csv_line(&["x", "y,z"]), "x,\"y,z\"\n");
        assert_eq!(csv_line(&["say \"hi\"", "a"]), "\"say \"\"hi\"\"\",a\n");
        assert_eq!(
            csv_line(&["two\nlines", "cr\r"]),
            "\"two\nlines\",\"cr\r\"\n"
        );
    }

    #[test]
    fn floats() {
        assert_eq!(format_float(0.1, FloatFormat::RoundTrip), "0.1");
        assert_eq!(format_float(-0.0, FloatFormat::RoundTrip), "0");
        assert_eq!(format_float(1.0 / 3.0, FloatFormat::Fixed(3)), "0.333");
        assert_eq!(format_float(-0.0001, FloatFormat::Fixed(2)), "0.00");
        assert_eq!(format_float(f64::NAN, FloatFormat::Fixed(2)), "NaN");
        assert_eq!(
            format_float(f64::NEG_INFINITY, FloatFormat::RoundTrip),
            "-inf"
        );
        let v = 0.1 + 0.2;
        let s = format_float(v, FloatFormat::RoundTrip);
        assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits());
    }

    #[test]
    fn temp_name_is_hidden_and_in_same_dir() {
        let p = Path::new("out").join("results.csv");
        let t = temp_path(&p).unwrap();
        assert_eq!(t.parent(), p.parent());
        let name = t.file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with(".results.csv.tmp."), "{name}");
        assert!(temp_path(Path::new("/")).is_err());
    }

    #[test]
    fn csv_reader_inverts_csv_line() {
        let fields = ["plain", "with,comma", "with \"quote\"", "", "cr\r\nlf"];
        // Written as a row under a header, read back through the csv crate.
        let text = csv_line(&["a", "b", "c", "d", "e"]) + &csv_line(&fields);
        let back = pcs_sim::table::CsvTable::parse(&text, Default::default()).unwrap();
        assert_eq!(back.rows, [(2, fields.map(String::from).to_vec())]);
    }
}
