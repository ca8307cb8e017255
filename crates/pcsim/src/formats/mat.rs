//! MATLAB MAT-files, level 5: the container of MATLAB's `save -v6` and `-v7` files, written
//! without compression (so `load` reads them in every MATLAB since version 5, and Octave and
//! `scipy.io.loadmat` too).
//!
//! The file is a 128-byte header (descriptive text, no subsystem data, version 0x0100, the
//! endian indicator `IM` of a little-endian file) and then one `miMATRIX` data element per
//! variable, each holding its array flags, dimensions, name and values, every sub-element
//! padded to 8 bytes. Variables map to MATLAB arrays as:
//!
//! | [`Data`] | MATLAB | size |
//! |---|---|---|
//! | floats, integers | `double` | n × 1 (a column), 1 × 1 for a scalar |
//! | booleans | `logical` | n × 1, 1 × 1 |
//! | text | `char` (stored as UTF-8) | 1 × length in characters, 0 × 0 when empty |
//! | a column of texts | `cell` of `char` | n × 1 |
//!
//! Integers become doubles because MATLAB computes with doubles; every integer the program
//! writes (counts of steps, samples, modes, case numbers) is far below 2^53, where a double is
//! exact, and a larger one is an error rather than a rounded value. A variable is at most
//! 2^31 − 1 bytes, MATLAB's limit for these files; a larger one is an `InvalidInput` error that
//! names it (write fewer rows, or use `.npz`), and the writer checks this before it writes
//! anything.

use super::{Data, Dataset};
use std::io::{self, Write};

const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_DOUBLE: u32 = 9;
const MI_MATRIX: u32 = 14;
const MI_UTF8: u32 = 16;
const MX_CELL: u32 = 1;
const MX_CHAR: u32 = 4;
const MX_DOUBLE: u32 = 6;
const MX_UINT8: u32 = 9;
/// The `logical` bit of the array flags.
const LOGICAL: u32 = 0x02;
/// Largest variable MATLAB reads from a level-5 file, bytes.
pub const MAX_VARIABLE_BYTES: u64 = (1 << 31) - 1;
/// Largest integer a double holds exactly.
const EXACT_INT: i64 = 1 << 53;

/// Writes `ds` as a MAT-file to `w`; `description` goes into the header's text (truncated to
/// fit). Errors (before anything is written) for a variable over [`MAX_VARIABLE_BYTES`] or an
/// integer a double cannot hold exactly, naming the variable.
pub fn write_mat(w: &mut dyn Write, ds: &Dataset, description: &str) -> io::Result<()> {
    for (name, data) in ds.entries() {
        let bytes = element_len(name.len(), data);
        if bytes > MAX_VARIABLE_BYTES {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "variable `{name}` needs {bytes} bytes; a MAT-file holds at most \
                     {MAX_VARIABLE_BYTES} bytes per variable (write fewer rows, or use npz)"
                ),
            ));
        }
        let ints: &[i64] = match data {
            Data::Ints(v) => v,
            Data::Int(x) => std::slice::from_ref(x),
            _ => &[],
        };
        if let Some(x) = ints.iter().find(|x| x.unsigned_abs() > EXACT_INT as u64) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("variable `{name}` holds {x}, which a MATLAB double cannot hold exactly"),
            ));
        }
    }
    w.write_all(&header(description))?;
    for (name, data) in ds.entries() {
        write_variable(w, name, data)?;
    }
    Ok(())
}

/// The 128-byte file header.
pub fn header(description: &str) -> [u8; 128] {
    let mut h = [b' '; 128];
    let text = format!("MATLAB 5.0 MAT-file, {description}");
    let mut n = 0;
    for c in text.chars() {
        let mut b = [0; 4];
        let s = c.encode_utf8(&mut b);
        if n + s.len() > 116 {
            break;
        }
        h[n..n + s.len()].copy_from_slice(s.as_bytes());
        n += s.len();
    }
    h[116..124].fill(0); // no subsystem data
    h[124..126].copy_from_slice(&0x0100u16.to_le_bytes());
    h[126..128].copy_from_slice(b"IM");
    h
}

fn padded(n: u64) -> u64 {
    (n + 7) & !7
}

/// Bytes of a sub-element (tag and padded data) of `n` data bytes.
fn sub(n: u64) -> u64 {
    8 + padded(n)
}

/// Characters of a text: the length of its `char` array.
fn char_len(s: &str) -> u64 {
    s.chars().count() as u64
}

/// Bytes of the body of a matrix element (everything after its tag) for one array.
fn array_body_len(name_len: usize, kind: &Array) -> u64 {
    let head = sub(8) + sub(8) + sub(name_len as u64);
    head + match kind {
        Array::Double(n) => sub(8 * n),
        Array::Logical(n) => sub(*n),
        Array::Char(s) => sub(s.len() as u64),
        Array::Cell(texts) => texts
            .iter()
            .map(|s| 8 + array_body_len(0, &Array::Char(s)))
            .sum(),
    }
}

/// Bytes of a variable's whole element (tag and body).
fn element_len(name_len: usize, data: &Data) -> u64 {
    8 + array_body_len(name_len, &Array::of(data))
}

/// The MATLAB array a variable becomes (with what sizes it needs).
enum Array<'d> {
    /// n doubles.
    Double(u64),
    /// n logicals.
    Logical(u64),
    /// One char array.
    Char(&'d str),
    /// A column of char arrays.
    Cell(&'d [String]),
}

impl<'d> Array<'d> {
    fn of(data: &'d Data) -> Array<'d> {
        match data {
            Data::Floats(_) | Data::Ints(_) | Data::Float(_) | Data::Int(_) => {
                Array::Double(data.len() as u64)
            }
            Data::Bools(_) | Data::Bool(_) => Array::Logical(data.len() as u64),
            Data::Text(s) => Array::Char(s),
            Data::Texts(v) => Array::Cell(v),
        }
    }
}

fn tag(w: &mut dyn Write, ty: u32, n: u64) -> io::Result<()> {
    w.write_all(&ty.to_le_bytes())?;
    w.write_all(&(n as u32).to_le_bytes())
}

fn pad(w: &mut dyn Write, n: u64) -> io::Result<()> {
    w.write_all(&[0u8; 8][..(padded(n) - n) as usize])
}

/// Array flags, dimensions and name of a matrix element.
fn matrix_head(
    w: &mut dyn Write,
    class: u32,
    flags: u32,
    dims: [u64; 2],
    name: &str,
) -> io::Result<()> {
    tag(w, MI_UINT32, 8)?;
    w.write_all(&(class | (flags << 8)).to_le_bytes())?;
    w.write_all(&0u32.to_le_bytes())?;
    tag(w, MI_INT32, 8)?;
    for d in dims {
        w.write_all(&(d as i32).to_le_bytes())?;
    }
    tag(w, MI_INT8, name.len() as u64)?;
    w.write_all(name.as_bytes())?;
    pad(w, name.len() as u64)
}

fn write_doubles(w: &mut dyn Write, values: impl Iterator<Item = f64>, n: u64) -> io::Result<()> {
    tag(w, MI_DOUBLE, 8 * n)?;
    let mut buf = Vec::with_capacity(1 << 16);
    for x in values {
        buf.extend_from_slice(&x.to_le_bytes());
        if buf.len() >= 1 << 16 {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    w.write_all(&buf)
}

fn write_char(w: &mut dyn Write, name: &str, s: &str) -> io::Result<()> {
    let n = char_len(s);
    tag(w, MI_MATRIX, array_body_len(name.len(), &Array::Char(s)))?;
    let dims = if n == 0 { [0, 0] } else { [1, n] };
    matrix_head(w, MX_CHAR, 0, dims, name)?;
    tag(w, MI_UTF8, s.len() as u64)?;
    w.write_all(s.as_bytes())?;
    pad(w, s.len() as u64)
}

fn write_variable(w: &mut dyn Write, name: &str, data: &Data) -> io::Result<()> {
    let kind = Array::of(data);
    let n = data.len() as u64;
    let dims = if data.is_scalar() { [1, 1] } else { [n, 1] };
    match data {
        Data::Text(s) => return write_char(w, name, s),
        Data::Texts(v) => {
            tag(w, MI_MATRIX, array_body_len(name.len(), &kind))?;
            matrix_head(w, MX_CELL, 0, dims, name)?;
            for s in v {
                write_char(w, "", s)?;
            }
            return Ok(());
        }
        _ => {}
    }
    tag(w, MI_MATRIX, array_body_len(name.len(), &kind))?;
    match data {
        Data::Floats(v) => {
            matrix_head(w, MX_DOUBLE, 0, dims, name)?;
            write_doubles(w, v.iter().copied(), n)
        }
        Data::Float(x) => {
            matrix_head(w, MX_DOUBLE, 0, dims, name)?;
            write_doubles(w, std::iter::once(*x), 1)
        }
        Data::Ints(v) => {
            matrix_head(w, MX_DOUBLE, 0, dims, name)?;
            write_doubles(w, v.iter().map(|&x| x as f64), n)
        }
        Data::Int(x) => {
            matrix_head(w, MX_DOUBLE, 0, dims, name)?;
            write_doubles(w, std::iter::once(*x as f64), 1)
        }
        Data::Bools(v) => {
            matrix_head(w, MX_UINT8, LOGICAL, dims, name)?;
            tag(w, MI_UINT8, n)?;
            let bytes: Vec<u8> = v.iter().map(|&b| b as u8).collect();
            w.write_all(&bytes)?;
            pad(w, n)
        }
        Data::Bool(b) => {
            matrix_head(w, MX_UINT8, LOGICAL, dims, name)?;
            tag(w, MI_UINT8, 1)?;
            w.write_all(&[*b as u8])?;
            pad(w, 1)
        }
        Data::Text(_) | Data::Texts(_) => unreachable!("written above"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::borrow::Cow;

    /// Walks the elements of a file, checking every declared size against what follows;
    /// returns (name, class, dims, element bytes).
    fn walk(bytes: &[u8]) -> Vec<(String, u32, [i32; 2], usize)> {
        let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap());
        assert_eq!(&bytes[124..128], &[0x00, 0x01, b'I', b'M']);
        let mut p = 128;
        let mut out = Vec::new();
        while p < bytes.len() {
            assert_eq!(u32_at(p), MI_MATRIX);
            let size = u32_at(p + 4) as usize;
            assert_eq!(size % 8, 0);
            let body = p + 8;
            assert_eq!(u32_at(body), MI_UINT32);
            let class = u32_at(body + 8) & 0xFF;
            assert_eq!(u32_at(body + 16), MI_INT32);
            let dims = [u32_at(body + 24) as i32, u32_at(body + 28) as i32];
            let nl = u32_at(body + 36) as usize;
            let name = String::from_utf8(bytes[body + 40..body + 40 + nl].to_vec()).unwrap();
            out.push((name, class, dims, 8 + size));
            p = body + size;
        }
        assert_eq!(p, bytes.len());
        out
    }

    #[test]
    fn elements_have_the_sizes_they_declare() {
        let col = [1.0, -0.0, f64::NAN];
        let mut ds = Dataset::new();
        ds.push("x", Data::Floats(Cow::Borrowed(&col)))
            .push("samples", Data::Int(7344))
            .push("stable", Data::Bool(true))
            .push("ok", Data::Bools(vec![true, false, true]))
            .push("verdict", Data::Text("contact-loss".into()))
            .push("empty", Data::Text(String::new()))
            .push(
                "reason",
                Data::Texts(vec!["".into(), "σ grows ×1.57".into()]),
            );
        let mut bytes = Vec::new();
        write_mat(&mut bytes, &ds, "test").unwrap();
        let els = walk(&bytes);
        let got: Vec<(&str, u32, [i32; 2])> = els
            .iter()
            .map(|(n, c, d, _)| (n.as_str(), *c, *d))
            .collect();
        assert_eq!(
            got,
            [
                ("x", MX_DOUBLE, [3, 1]),
                ("samples", MX_DOUBLE, [1, 1]),
                ("stable", MX_UINT8, [1, 1]),
                ("ok", MX_UINT8, [3, 1]),
                ("verdict", MX_CHAR, [1, 12]),
                ("empty", MX_CHAR, [0, 0]),
                ("reason", MX_CELL, [2, 1]),
            ]
        );
        for ((name, data), (_, _, _, len)) in ds.entries().iter().zip(&els) {
            assert_eq!(element_len(name.len(), data), *len as u64, "{name}");
        }
        // The doubles are the bits of the column.
        let x0 = 128 + 8 + 16 + 16 + 16 + 8;
        let back: Vec<u64> = bytes[x0..x0 + 24]
            .chunks(8)
            .map(|c| u64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(back, col.map(f64::to_bits));
        assert!(bytes.starts_with(b"MATLAB 5.0 MAT-file, test"));
    }

    #[test]
    fn oversized_and_inexact_variables_are_refused_before_writing() {
        let mut ds = Dataset::new();
        ds.push("steps", Data::Int(EXACT_INT + 1));
        let mut bytes = Vec::new();
        let e = write_mat(&mut bytes, &ds, "").unwrap_err();
        assert!(e.to_string().contains("`steps`"), "{e}");
        assert!(bytes.is_empty());
        // A column of 2^28 doubles is 2 GiB: its size is refused without building it.
        let n = 1u64 << 28;
        assert!(8 + array_body_len(5, &Array::Double(n)) > MAX_VARIABLE_BYTES);
        assert!(8 + array_body_len(5, &Array::Double(n / 2)) < MAX_VARIABLE_BYTES);
    }

    #[test]
    fn header_text_is_cut_to_fit() {
        let h = header(&"é".repeat(100));
        assert_eq!(h.len(), 128);
        assert!(std::str::from_utf8(&h[..116]).is_ok());
    }
}
