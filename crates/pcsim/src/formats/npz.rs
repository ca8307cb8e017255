//! NumPy `.npz`: a zip archive of `.npy` arrays, one per variable, stored without compression
//! (what `numpy.savez` writes), read by `numpy.load`.
//!
//! Each variable `name` is the member `name.npy`: NPY format version 1.0 (the magic
//! `\x93NUMPY`, the version, a little-endian header length, and a Python dict literal giving
//! `descr`, `fortran_order` and `shape`, padded with spaces to a multiple of 64 bytes and ended
//! by a newline), then the raw little-endian values. Floats are `<f8`, integers `<i8`, booleans
//! `|b1`, text `<Un` (UTF-32, `n` the longest text's length in characters, shorter texts padded
//! with NUL, which NumPy strips). A column has the shape `(n,)`, a scalar `()`.
//!
//! The zip container is [`super::zip`]'s (members stored, Zip64 from 4 GiB, the date
//! 1980-01-01 00:00, so the same run gives the same bytes).

use super::zip::StoredZip;
use super::{Data, Dataset};
use std::io::{self, Write};

/// Bytes converted per chunk while streaming a column.
const CHUNK: usize = 1 << 16;

/// Writes `ds` as an `.npz` archive to `w`.
pub fn write_npz(w: &mut dyn Write, ds: &Dataset) -> io::Result<()> {
    write_zip(w, ds, false)
}

/// As [`write_npz`], with the Zip64 structures written for every member and the archive even
/// where they are not needed (readers must accept them; tests use this to check the path that
/// archives of 4 GiB and more take).
pub fn write_npz_forcing_zip64(w: &mut dyn Write, ds: &Dataset) -> io::Result<()> {
    write_zip(w, ds, true)
}

/// The NPY type string of a variable (`<f8`, `<i8`, `|b1`, `<Un`).
pub fn descr(data: &Data) -> String {
    match data {
        Data::Floats(_) | Data::Float(_) => "<f8".into(),
        Data::Ints(_) | Data::Int(_) => "<i8".into(),
        Data::Bools(_) | Data::Bool(_) => "|b1".into(),
        Data::Texts(_) | Data::Text(_) => format!("<U{}", text_width(data)),
    }
}

/// Characters per text of a text variable: the longest text's, at least 1 (NumPy's `<U0` is
/// not a type every version reads).
fn text_width(data: &Data) -> usize {
    let w = match data {
        Data::Texts(v) => v.iter().map(|s| s.chars().count()).max().unwrap_or(0),
        Data::Text(s) => s.chars().count(),
        _ => 0,
    };
    w.max(1)
}

/// The NPY 1.0 header of an array: magic, version, header length, the dict literal padded with
/// spaces and a newline to a multiple of 64 bytes. `shape` is `None` for a scalar.
pub fn npy_header(descr: &str, shape: Option<usize>) -> Vec<u8> {
    let shape = match shape {
        Some(n) => format!("({n},)"),
        None => "()".to_string(),
    };
    let dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    let total = (10 + dict.len() + 1).div_ceil(64) * 64;
    let hlen = u16::try_from(total - 10).expect("an NPY header of a few dozen bytes");
    let mut h = Vec::with_capacity(total);
    h.extend_from_slice(b"\x93NUMPY\x01\x00");
    h.extend_from_slice(&hlen.to_le_bytes());
    h.extend_from_slice(dict.as_bytes());
    h.resize(total - 1, b' ');
    h.push(b'\n');
    h
}

/// Bytes of a variable's values.
fn payload_len(data: &Data) -> u64 {
    let n = data.len() as u64;
    match data {
        Data::Floats(_) | Data::Float(_) | Data::Ints(_) | Data::Int(_) => 8 * n,
        Data::Bools(_) | Data::Bool(_) => n,
        Data::Texts(_) | Data::Text(_) => 4 * n * text_width(data) as u64,
    }
}

/// Streams a variable's values as little-endian bytes to `sink`, in chunks.
fn emit(data: &Data, sink: &mut dyn FnMut(&[u8]) -> io::Result<()>) -> io::Result<()> {
    let mut buf: Vec<u8> = Vec::with_capacity(CHUNK + 1024);
    let mut put = |bytes: &[u8], buf: &mut Vec<u8>| -> io::Result<()> {
        buf.extend_from_slice(bytes);
        if buf.len() >= CHUNK {
            sink(buf)?;
            buf.clear();
        }
        Ok(())
    };
    let width = text_width(data);
    let mut text = |s: &str, buf: &mut Vec<u8>| -> io::Result<()> {
        let mut n = 0;
        for c in s.chars() {
            put(&(c as u32).to_le_bytes(), buf)?;
            n += 1;
        }
        for _ in n..width {
            put(&[0; 4], buf)?;
        }
        Ok(())
    };
    match data {
        Data::Floats(v) => {
            for x in v.iter() {
                put(&x.to_le_bytes(), &mut buf)?;
            }
        }
        Data::Float(x) => put(&x.to_le_bytes(), &mut buf)?,
        Data::Ints(v) => {
            for x in v {
                put(&x.to_le_bytes(), &mut buf)?;
            }
        }
        Data::Int(x) => put(&x.to_le_bytes(), &mut buf)?,
        Data::Bools(v) => {
            for &b in v {
                put(&[b as u8], &mut buf)?;
            }
        }
        Data::Bool(b) => put(&[*b as u8], &mut buf)?,
        Data::Texts(v) => {
            for s in v {
                text(s, &mut buf)?;
            }
        }
        Data::Text(s) => text(s, &mut buf)?,
    }
    if !buf.is_empty() {
        sink(&buf)?;
    }
    Ok(())
}

/// Writes the archive; `force_zip64` writes every Zip64 structure even for small members (the
/// tests use it to check the 4 GiB path on small data).
fn write_zip(w: &mut dyn Write, ds: &Dataset, force_zip64: bool) -> io::Result<()> {
    let mut zip = StoredZip::new(w, force_zip64);
    for (name, data) in ds.entries() {
        let shape = (!data.is_scalar()).then(|| data.len());
        let header = npy_header(&descr(data), shape);
        let size = header.len() as u64 + payload_len(data);
        let mut h = crc32fast::Hasher::new();
        h.update(&header);
        emit(data, &mut |b| {
            h.update(b);
            Ok(())
        })?;
        let crc = h.finalize();
        zip.add(&format!("{name}.npy"), size, crc, &mut |out| {
            out.write_all(&header)?;
            emit(data, &mut |b| out.write_all(b))
        })?;
    }
    zip.finish()
}

#[cfg(test)]
mod tests {
    use super::super::zip::unzip;
    use super::*;
    use std::borrow::Cow;

    #[test]
    fn header_is_aligned_and_parsable() {
        for (d, s) in [("<f8", Some(14688)), ("<U12", None), ("|b1", Some(0))] {
            let h = npy_header(d, s);
            assert_eq!(h.len() % 64, 0);
            assert_eq!(&h[..8], b"\x93NUMPY\x01\x00");
            let hlen = u16::from_le_bytes([h[8], h[9]]) as usize;
            assert_eq!(hlen + 10, h.len());
            assert_eq!(*h.last().unwrap(), b'\n');
            let text = std::str::from_utf8(&h[10..]).unwrap();
            assert!(text.starts_with(&format!("{{'descr': '{d}', 'fortran_order': False")));
        }
        assert!(String::from_utf8_lossy(&npy_header("<f8", Some(3))).contains("'shape': (3,), }"));
        assert!(String::from_utf8_lossy(&npy_header("<f8", None)).contains("'shape': (), }"));
    }

    #[test]
    fn text_is_utf32_padded_to_the_longest() {
        let d = Data::Texts(vec!["σ".into(), "abc".into(), String::new()]);
        assert_eq!(descr(&d), "<U3");
        let mut bytes = Vec::new();
        emit(&d, &mut |b| {
            bytes.extend_from_slice(b);
            Ok(())
        })
        .unwrap();
        assert_eq!(bytes.len() as u64, payload_len(&d));
        assert_eq!(&bytes[..4], &0x03C3u32.to_le_bytes());
        assert_eq!(&bytes[4..12], &[0; 8]);
        assert_eq!(descr(&Data::Text(String::new())), "<U1");
    }

    #[test]
    fn the_archive_reads_back_with_and_without_zip64() {
        let col = [1.5, -0.0, f64::NAN, f64::INFINITY];
        let mut ds = Dataset::new();
        ds.push("x", Data::Floats(Cow::Borrowed(&col)))
            .push("n", Data::Int(-7))
            .push("ok", Data::Bools(vec![true, false]))
            .push("s", Data::Text("ok".into()));
        for force in [false, true] {
            let mut z = Vec::new();
            write_zip(&mut z, &ds, force).unwrap();
            let m = unzip(&z);
            let names: Vec<&str> = m.iter().map(|(n, _)| n.as_str()).collect();
            assert_eq!(names, ["x.npy", "n.npy", "ok.npy", "s.npy"]);
            let x = &m[0].1;
            let h = npy_header("<f8", Some(4)).len();
            let back: Vec<u64> = x[h..]
                .chunks(8)
                .map(|c| u64::from_le_bytes(c.try_into().unwrap()))
                .collect();
            assert_eq!(back, col.map(f64::to_bits));
            let hi = npy_header("<i8", None).len();
            assert_eq!(&m[1].1[hi..], &(-7i64).to_le_bytes());
            let hb = npy_header("|b1", Some(2)).len();
            assert_eq!(&m[2].1[hb..], &[1, 0]);
        }
    }
}
