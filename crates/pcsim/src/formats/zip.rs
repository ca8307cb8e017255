//! A zip archive of stored (uncompressed) members, the container of NumPy's `.npz` ([`super::npz`])
//! and of an FMU (`pcsim fmu`).
//!
//! Written by hand: a local header before each member, the central directory and the end record
//! (CRC-32 by `crc32fast`). Members whose size or offset reach 4 GiB get Zip64 extra fields,
//! and the archive a Zip64 end record, as Python's `zipfile` reads them. Every member has the
//! date 1980-01-01 00:00, so the same content gives the same bytes.

use std::io::{self, Write};

/// A 32-bit field that overflowed into its Zip64 extra field.
const FULL32: u64 = 0xFFFF_FFFF;
/// DOS date of 1980-01-01 (day 1, month 1, year 0), the earliest a zip can state.
const DOS_DATE: u16 = (1 << 5) | 1;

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

/// A zip archive being written: [`StoredZip::add`] or [`StoredZip::add_bytes`] per member, then
/// [`StoredZip::finish`].
pub struct StoredZip<'w> {
    out: Counting<'w>,
    members: Vec<Member>,
    force_zip64: bool,
}

impl<'w> StoredZip<'w> {
    /// An archive written to `w`. `force_zip64` writes every Zip64 structure even for small
    /// members (readers must accept them; tests use it to check the path that archives of 4 GiB
    /// and more take).
    pub fn new(w: &'w mut dyn Write, force_zip64: bool) -> StoredZip<'w> {
        StoredZip {
            out: Counting { w, n: 0 },
            members: Vec::new(),
            force_zip64,
        }
    }

    /// A member `name` (a relative path with `/` separators) of `size` bytes whose CRC-32 is
    /// `crc`; `body` writes exactly those bytes (checked).
    pub fn add(
        &mut self,
        name: &str,
        size: u64,
        crc: u32,
        body: &mut dyn FnMut(&mut dyn Write) -> io::Result<()>,
    ) -> io::Result<()> {
        let name_len = u16::try_from(name.len())
            .map_err(|_| io::Error::other(format!("zip: member name `{name}` is too long")))?;
        let out = &mut self.out;
        let offset = out.n;
        let big = self.force_zip64 || size >= FULL32;
        // Local file header.
        u32le(out, 0x0403_4b50)?;
        u16le(out, if big { 45 } else { 20 })?; // version needed
        u16le(out, 0)?; // flags
        u16le(out, 0)?; // stored
        u16le(out, 0)?; // time 00:00
        u16le(out, DOS_DATE)?;
        u32le(out, crc)?;
        u32le(out, field32(size, big))?; // compressed size
        u32le(out, field32(size, big))?; // uncompressed size
        u16le(out, name_len)?;
        u16le(out, if big { 20 } else { 0 })?;
        out.write_all(name.as_bytes())?;
        if big {
            u16le(out, 0x0001)?;
            u16le(out, 16)?;
            u64le(out, size)?;
            u64le(out, size)?;
        }
        body(out)?;
        if out.n != offset + 30 + name.len() as u64 + if big { 20 } else { 0 } + size {
            return Err(io::Error::other(format!(
                "zip: member `{name}`'s size does not match its data"
            )));
        }
        self.members.push(Member {
            name: name.to_string(),
            crc,
            size,
            offset,
        });
        Ok(())
    }

    /// A member `name` holding `bytes`.
    pub fn add_bytes(&mut self, name: &str, bytes: &[u8]) -> io::Result<()> {
        let crc = crc32fast::hash(bytes);
        self.add(name, bytes.len() as u64, crc, &mut |w| w.write_all(bytes))
    }

    /// Writes the central directory and the end record.
    pub fn finish(self) -> io::Result<()> {
        let StoredZip {
            mut out,
            members,
            force_zip64,
        } = self;
        let out = &mut out;
        let cd_start = out.n;
        for m in &members {
            let big_size = force_zip64 || m.size >= FULL32;
            let big_off = force_zip64 || m.offset >= FULL32;
            let extra = 8 * (2 * big_size as u16 + big_off as u16);
            let any = big_size || big_off;
            u32le(out, 0x0201_4b50)?;
            u16le(out, if any { 45 } else { 20 })?; // made by (MS-DOS attributes)
            u16le(out, if any { 45 } else { 20 })?; // needed
            u16le(out, 0)?;
            u16le(out, 0)?;
            u16le(out, 0)?;
            u16le(out, DOS_DATE)?;
            u32le(out, m.crc)?;
            u32le(out, field32(m.size, big_size))?;
            u32le(out, field32(m.size, big_size))?;
            u16le(out, m.name.len() as u16)?;
            u16le(out, if any { 4 + extra } else { 0 })?;
            u16le(out, 0)?; // comment
            u16le(out, 0)?; // disk
            u16le(out, 0)?; // internal attributes
            u32le(out, 0)?; // external attributes
            u32le(out, field32(m.offset, big_off))?;
            out.write_all(m.name.as_bytes())?;
            if any {
                u16le(out, 0x0001)?;
                u16le(out, extra)?;
                if big_size {
                    u64le(out, m.size)?;
                    u64le(out, m.size)?;
                }
                if big_off {
                    u64le(out, m.offset)?;
                }
            }
        }
        let cd_size = out.n - cd_start;
        let n = members.len() as u64;
        let big_end = force_zip64 || n >= 0xFFFF || cd_start >= FULL32 || cd_size >= FULL32;
        if big_end {
            let record = out.n;
            u32le(out, 0x0606_4b50)?;
            u64le(out, 44)?; // size of the rest of the record
            u16le(out, 45)?;
            u16le(out, 45)?;
            u32le(out, 0)?;
            u32le(out, 0)?;
            u64le(out, n)?;
            u64le(out, n)?;
            u64le(out, cd_size)?;
            u64le(out, cd_start)?;
            // Zip64 end-of-central-directory locator.
            u32le(out, 0x0706_4b50)?;
            u32le(out, 0)?;
            u64le(out, record)?;
            u32le(out, 1)?;
        }
        u32le(out, 0x0605_4b50)?;
        u16le(out, 0)?;
        u16le(out, 0)?;
        u16le(out, if big_end { 0xFFFF } else { n as u16 })?;
        u16le(out, if big_end { 0xFFFF } else { n as u16 })?;
        u32le(out, field32(cd_size, big_end))?;
        u32le(out, field32(cd_start, big_end))?;
        u16le(out, 0)?;
        Ok(())
    }
}

/// Reads an archive back with the structures a zip reader uses (end record, central
/// directory, local headers, CRC) and returns (member name, member bytes). For tests.
#[cfg(test)]
pub(crate) fn unzip(z: &[u8]) -> Vec<(String, Vec<u8>)> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn members_read_back_with_and_without_zip64() {
        for force in [false, true] {
            let mut z = Vec::new();
            let mut zip = StoredZip::new(&mut z, force);
            zip.add_bytes("modelDescription.xml", b"<x/>").unwrap();
            zip.add_bytes("binaries/linux64/a.so", &[0, 1, 2, 255])
                .unwrap();
            zip.add_bytes("resources/empty", b"").unwrap();
            zip.finish().unwrap();
            let m = unzip(&z);
            assert_eq!(m[0], ("modelDescription.xml".to_string(), b"<x/>".to_vec()));
            assert_eq!(m[1].1, [0, 1, 2, 255]);
            assert_eq!(m[2], ("resources/empty".to_string(), Vec::new()));
        }
    }

    #[test]
    fn a_body_of_the_wrong_size_is_an_error() {
        let mut z = Vec::new();
        let mut zip = StoredZip::new(&mut z, false);
        let e = zip.add("x", 3, 0, &mut |w| w.write_all(b"ab")).unwrap_err();
        assert!(e.to_string().contains("does not match"), "{e}");
    }
}
