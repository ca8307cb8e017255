//! Files that users open without a parser of ours: NumPy's `.npz` ([`npz`]) and MATLAB's
//! `.mat`, level 5 ([`mat`]), both written from one description of the variables, a
//! [`Dataset`]; and what the commands put in them ([`tables`]).
//!
//! A [`Dataset`] is an ordered list of named variables: 1-D columns (floats, integers,
//! booleans, text) and scalars. The writers store every value exactly as it is in memory (a
//! float keeps its 64 bits, `-0.0` and NaN included), so a file read back with `numpy.load` or
//! `scipy.io.loadmat` holds the bits of the run. Both writers stream into any `Write` and hold
//! no second copy of a column; [`crate::io::atomic_write_with`] makes the file appear whole or
//! not at all.

pub mod mat;
pub mod npz;
pub mod tables;
pub mod zip;

use std::borrow::Cow;
use std::fmt;

/// The file format of a trace or a results table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Format {
    /// Comma-separated text, floats in Rust's shortest round-trip form.
    Csv,
    /// A NumPy `.npz` archive: one `.npy` array per variable in a zip file without compression.
    Npz,
    /// A MATLAB MAT-file, level 5 (the container of MATLAB's `-v6` and `-v7`), uncompressed.
    Mat,
}

impl Format {
    /// Every format, in the order they are written.
    pub const ALL: [Format; 3] = [Format::Csv, Format::Npz, Format::Mat];

    /// The name on the command line, which is also the file extension.
    pub fn name(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::Npz => "npz",
            Format::Mat => "mat",
        }
    }

    /// Parses a comma-separated list of format names (`csv,npz`), in any order, repeats
    /// ignored; `none` alone gives the empty list when `allow_none`. The error names the
    /// option, the value and the valid choices.
    pub fn parse_list(option: &str, text: &str, allow_none: bool) -> Result<Vec<Format>, String> {
        let names = Format::ALL.map(Format::name).join(", ");
        let choices = if allow_none {
            format!("none, or a comma-separated list of {names}")
        } else {
            format!("a comma-separated list of {names}")
        };
        let bad = || format!("{option} = {text:?} is not valid: must be {choices}");
        let t = text.trim();
        if allow_none && t == "none" {
            return Ok(Vec::new());
        }
        let mut out = Vec::new();
        for part in t.split(',') {
            let p = part.trim();
            let f = Format::ALL
                .into_iter()
                .find(|f| f.name() == p)
                .ok_or_else(bad)?;
            if !out.contains(&f) {
                out.push(f);
            }
        }
        out.sort();
        Ok(out)
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The values of one variable.
#[derive(Debug, Clone, PartialEq)]
pub enum Data<'a> {
    /// A column of floats (borrowed from the run where possible).
    Floats(Cow<'a, [f64]>),
    /// A column of integers.
    Ints(Vec<i64>),
    /// A column of booleans.
    Bools(Vec<bool>),
    /// A column of text.
    Texts(Vec<String>),
    /// One float.
    Float(f64),
    /// One integer.
    Int(i64),
    /// One boolean.
    Bool(bool),
    /// One text.
    Text(String),
}

impl Data<'_> {
    /// Number of values: the column's length, 1 for a scalar.
    pub fn len(&self) -> usize {
        match self {
            Data::Floats(v) => v.len(),
            Data::Ints(v) => v.len(),
            Data::Bools(v) => v.len(),
            Data::Texts(v) => v.len(),
            _ => 1,
        }
    }

    /// Whether a column has no values (a scalar never is empty).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether the variable is one value rather than a column.
    pub fn is_scalar(&self) -> bool {
        matches!(
            self,
            Data::Float(_) | Data::Int(_) | Data::Bool(_) | Data::Text(_)
        )
    }
}

/// An ordered list of named variables, the content of one `.npz` or `.mat` file.
///
/// Names are valid identifiers in Python and MATLAB alike (an ASCII letter, then letters,
/// digits or `_`, at most 63 characters) and unique; [`Dataset::push`] refuses others.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dataset<'a> {
    entries: Vec<(String, Data<'a>)>,
}

impl<'a> Dataset<'a> {
    /// An empty dataset.
    pub fn new() -> Self {
        Dataset::default()
    }

    /// Appends a variable. Panics on a name that is not an identifier or is already used: the
    /// names are the program's own, so that is a programming error.
    pub fn push(&mut self, name: impl Into<String>, data: Data<'a>) -> &mut Self {
        let name = name.into();
        assert!(
            valid_name(&name),
            "variable name {name:?} is not an identifier"
        );
        assert!(
            self.get(&name).is_none(),
            "variable name {name:?} is used twice"
        );
        self.entries.push((name, data));
        self
    }

    /// The variables in order.
    pub fn entries(&self) -> &[(String, Data<'a>)] {
        &self.entries
    }

    /// The variable of a name.
    pub fn get(&self, name: &str) -> Option<&Data<'a>> {
        self.entries.iter().find(|(n, _)| n == name).map(|(_, d)| d)
    }
}

/// Whether `name` is an identifier both Python and MATLAB accept as a variable name.
pub fn valid_name(name: &str) -> bool {
    let mut c = name.chars();
    matches!(c.next(), Some(f) if f.is_ascii_alphabetic())
        && c.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && name.len() <= 63
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_lists() {
        let p = |s| Format::parse_list("--trace", s, true);
        assert_eq!(p("csv").unwrap(), vec![Format::Csv]);
        assert_eq!(p("mat, npz,mat").unwrap(), vec![Format::Npz, Format::Mat]);
        assert_eq!(p("none").unwrap(), vec![]);
        let e = p("xlsx").unwrap_err();
        assert!(e.contains("--trace") && e.contains("xlsx") && e.contains("csv, npz, mat"));
        assert!(p("none,csv").is_err());
        assert!(p("").is_err());
        assert!(Format::parse_list("--format", "none", false).is_err());
    }

    #[test]
    fn names() {
        assert!(valid_name("contact_force_n"));
        assert!(!valid_name("1x"));
        assert!(!valid_name("_x"));
        assert!(!valid_name("a-b"));
        assert!(!valid_name(&"a".repeat(64)));
    }

    #[test]
    #[should_panic(expected = "used twice")]
    fn duplicate_names_are_refused() {
        let mut d = Dataset::new();
        d.push("a", Data::Float(1.0)).push("a", Data::Int(1));
    }
}
