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
//! The zip container is written by hand (local headers, central directory, end record; CRC-32
//! by `crc32fast`); members whose size or offset reach 4 GiB get Zip64 extra fields, and the
//! archive a Zip64 end record, as Python's `zipfile` reads them. Every member has the date
//! 1980-01-01 00:00, so the same run gives the same bytes.

use super::{Data, Dataset};
use std::io::{self, Write};

/// Bytes converted per chunk while streaming a column.
const CHUNK: usize = 1 << 16;
/// A 32-bit field that overflowed into its Zip64 extra field.
const FULL32: u64 = 0xFFFF_FFFF;
/// DOS date of 1980-01-01 (day 1, month 1, year 0), the earliest a zip can state.
const DOS_DATE: u16 = (1 << 5) | 1;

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

/// A writer that counts the bytes through it (the zip needs every member's offset).
struct Counting<'w> {
    w: &'w mut dyn Write,
    n: u64,
}

impl Write for Counting<'_> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let k = self.w.write(buf)?;
        self.n += k as u64;
        Ok(k)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.w.flush()
    }
}

struct Member {
    name: String,
    crc: u32,
    size: u64,
    offset: u64,
}

fn u16le(w: &mut dyn Write, v: u16) -> io::Result<()> {
    w.write_all(&v.to_le_bytes())
}
fn u32le(w: &mut dyn Write, v: u32) -> io::Result<()> {
    w.write_all(&v.to_le_bytes())
}
fn u64le(w: &mut dyn Write, v: u64) -> io::Result<()> {
    w.write_all(&v.to_le_bytes())
}
/// A 32-bit size or offset field: the value, or 0xFFFFFFFF when it moves to the Zip64 field.
fn field32(v: u64, zip64: bool) -> u32 {
    if zip64 {
        FULL32 as u32
    } else {
        v as u32
    }
}

/// Writes the archive; `force_zip64` writes every Zip64 structure even for small members (the
/// tests use it to check the 4 GiB path on small data).
fn write_zip(w: &mut dyn Write, ds: &Dataset, force_zip64: bool) -> io::Result<()> {
    let mut out = Counting { w, n: 0 };
    let mut members = Vec::with_capacity(ds.entries().len());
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
        let offset = out.n;
        let fname = format!("{name}.npy");
        let big = force_zip64 || size >= FULL32;
        // Local file header.
        u32le(&mut out, 0x0403_4b50)?;
        u16le(&mut out, if big { 45 } else { 20 })?; // version needed
        u16le(&mut out, 0)?; // flags
        u16le(&mut out, 0)?; // stored
        u16le(&mut out, 0)?; // time 00:00
        u16le(&mut out, DOS_DATE)?;
        u32le(&mut out, crc)?;
        u32le(&mut out, field32(size, big))?; // compressed size
        u32le(&mut out, field32(size, big))?; // uncompressed size
        u16le(&mut out, fname.len() as u16)?;
        u16le(&mut out, if big { 20 } else { 0 })?;
        out.write_all(fname.as_bytes())?;
        if big {
            u16le(&mut out, 0x0001)?;
            u16le(&mut out, 16)?;
            u64le(&mut out, size)?;
            u64le(&mut out, size)?;
        }
        out.write_all(&header)?;
        emit(data, &mut |b| out.write_all(b))?;
        if out.n != offset + 30 + fname.len() as u64 + if big { 20 } else { 0 } + size {
            return Err(io::Error::other(
                "npz: a member's size does not match its data",
            ));
        }
        members.push(Member {
            name: fname,
            crc,
            size,
            offset,
        });
    }
    let cd_start = out.n;
    for m in &members {
        let big_size = force_zip64 || m.size >= FULL32;
        let big_off = force_zip64 || m.offset >= FULL32;
        let extra = 8 * (2 * big_size as u16 + big_off as u16);
        let any = big_size || big_off;
        u32le(&mut out, 0x0201_4b50)?;
        u16le(&mut out, if any { 45 } else { 20 })?; // made by (MS-DOS attributes)
        u16le(&mut out, if any { 45 } else { 20 })?; // needed
        u16le(&mut out, 0)?;
        u16le(&mut out, 0)?;
        u16le(&mut out, 0)?;
        u16le(&mut out, DOS_DATE)?;
        u32le(&mut out, m.crc)?;
        u32le(&mut out, field32(m.size, big_size))?;
        u32le(&mut out, field32(m.size, big_size))?;
        u16le(&mut out, m.name.len() as u16)?;
        u16le(&mut out, if any { 4 + extra } else { 0 })?;
        u16le(&mut out, 0)?; // comment
        u16le(&mut out, 0)?; // disk
        u16le(&mut out, 0)?; // internal attributes
        u32le(&mut out, 0)?; // external attributes
        u32le(&mut out, field32(m.offset, big_off))?;
        out.write_all(m.name.as_bytes())?;
        if any {
            u16le(&mut out, 0x0001)?;
            u16le(&mut out, extra)?;
            if big_size {
                u64le(&mut out, m.size)?;
                u64le(&mut out, m.size)?;
            }
            if big_off {
                u64le(&mut out, m.offset)?;
            }
        }
    }
    let cd_size = out.n - cd_start;
    let n = members.len() as u64;
    let big_end = force_zip64 || n >= 0xFFFF || cd_start >= FULL32 || cd_size >= FULL32;
    if big_end {
        let record = out.n;
        u32le(&mut out, 0x0606_4b50)?;
        u64le(&mut out, 44)?; // size of the rest of the record
        u16le(&mut out, 45)?;
        u16le(&mut out, 45)?;
        u32le(&mut out, 0)?;
        u32le(&mut out, 0)?;
        u64le(&mut out, n)?;
        u64le(&mut out, n)?;
        u64le(&mut out, cd_size)?;
        u64le(&mut out, cd_start)?;
        // Zip64 end-of-central-directory locator.
        u32le(&mut out, 0x0706_4b50)?;
        u32le(&mut out, 0)?;
        u64le(&mut out, record)?;
        u32le(&mut out, 1)?;
    }
    u32le(&mut out, 0x0605_4b50)?;
    u16le(&mut out, 0)?;
    u16le(&mut out, 0)?;
    u16le(&mut out, if big_end { 0xFFFF } else { n as u16 })?;
    u16le(&mut out, if big_end { 0xFFFF } else { n as u16 })?;
    u32le(&mut out, field32(cd_size, big_end))?;
    u32le(&mut out, field32(cd_start, big_end))?;
    u16le(&mut out, 0)?;
    Ok(())
}

#[cfg(test)]
mod tests {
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

    /// Reads the archive back with the structures a zip reader uses (end record, central
    /// directory, local headers, CRC) and returns (member name, member bytes).
    fn unzip(z: &[u8]) -> Vec<(String, Vec<u8>)> {
        let u16_at = |i: usize| u16::from_le_bytes([z[i], z[i + 1]]) as u64;
        let u32_at = |i: usize| u32::from_le_bytes(z[i..i + 4].try_into().unwrap()) as u64;
        let u64_at = |i: usize| u64::from_le_bytes(z[i..i + 8].try_into().unwrap());
        let e = z.len() - 22;
        assert_eq!(u32_at(e), 0x0605_4b50);
        let (mut n, mut cd_size, mut cd) = (u16_at(e + 10), u32_at(e + 12), u32_at(e + 16));
        if cd == FULL32 {
            let loc = e - 20;
            assert_eq!(u32_at(loc), 0x0706_4b50);
            let r = u64_at(loc + 8) as usize;
            assert_eq!(u32_at(r), 0x0606_4b50);
            n = u64_at(r + 32);
            cd_size = u64_at(r + 40);
            cd = u64_at(r + 48);
        }
        let mut out = Vec::new();
        let mut p = cd as usize;
        for _ in 0..n {
            assert_eq!(u32_at(p), 0x0201_4b50);
            let crc = u32_at(p + 16) as u32;
            let mut size = u32_at(p + 24);
            let name_len = u16_at(p + 28) as usize;
            let extra_len = u16_at(p + 30) as usize;
            let mut off = u32_at(p + 42);
            let name = String::from_utf8(z[p + 46..p + 46 + name_len].to_vec()).unwrap();
            let mut x = p + 46 + name_len;
            if extra_len > 0 {
                assert_eq!(u16_at(x), 1);
                x += 4;
                if size == FULL32 {
                    size = u64_at(x);
                    x += 16;
                }
                if off == FULL32 {
                    off = u64_at(x);
                }
            }
            let l = off as usize;
            assert_eq!(u32_at(l), 0x0403_4b50);
            let data = l + 30 + u16_at(l + 26) as usize + u16_at(l + 28) as usize;
            let bytes = z[data..data + size as usize].to_vec();
            assert_eq!(crc32fast::hash(&bytes), crc, "{name}");
            out.push((name, bytes));
            p += 46 + name_len + extra_len;
        }
        assert_eq!(p as u64, cd + cd_size);
        out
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
