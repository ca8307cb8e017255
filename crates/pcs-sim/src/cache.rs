//! The on-disk cache of the catenary modes and of the study's identified models and learned
//! maps: work that is the same from one command to the next, kept between commands so that a
//! repeated run or study does not redo it.
//!
//! ## What is kept, and under which key
//! * the plant's identified models ([`Models::identify`]: the DMC step response and the trip
//!   learner's torque → force response; or the step response alone), keyed by the full TOML
//!   text of the scenario they are identified on;
//! * the maps and learning trips of a trip-learning case ([`crate::learn::learn_for_run`]),
//!   keyed by the case's full scenario TOML and the exact bits of the frequency response the
//!   learning used;
//! * the modal model of every catenary built by [`crate::build::catenary_of`] (a beam's, or each
//!   solved window model's of a sectioned line): binary entries of kind [`MODES_KIND`], keyed by
//!   the eigen-problem's own bytes ([`pcs_model::catenary::store`]), so a line file's line is
//!   kept too (the key is the assembled problem, not the file). Used by every command of a
//!   process that sets the store ([`set_mode_store`]).
//!
//! Every entry also records the *build id* of the program that wrote it (`pcsim` gives its
//! version and a hash of its own executable, so any rebuild invalidates every entry). An entry
//! is used only when its build id and its whole key text equal the lookup's, character for
//! character (the file name is only a hash of the key), and its payload's checksum matches; the
//! numbers are stored as the bits of each `f64`, so a hit returns the same values the
//! computation would, to the bit. A scenario that reads a file (a line file, a roof PSD or
//! series, a DMC model, line maps) is never cached: its key would not hold the file's content.
//!
//! A file that cannot be read as an entry (truncated, corrupt, not an entry) is ignored with a
//! warning and computed again and overwritten; one written by another build is replaced
//! (counted, not warned about one by one). Writes are atomic (a temporary file in the same
//! directory, synced, renamed); entries that cannot be written (a directory that cannot be made
//! or written) are one warning, never an error of the command.
//!
//! ## Where
//! [`DiskCache::from_env`]: `PCSIM_CACHE=off` (or `0`, `no`, `false`) disables it;
//! `PCSIM_CACHE_DIR` names the directory; else the platform's cache directory
//! (`$XDG_CACHE_HOME/pcsim`, else `$HOME/.cache/pcsim`; `$LOCALAPPDATA\pcsim\cache` on Windows;
//! `$HOME/Library/Caches/pcsim` on macOS). The cache is not beside the outputs: a study written
//! to a new directory finds it, and the output directory holds only outputs.
//!
//! ## How large
//! [`DiskCache::trim`] keeps the directory's entries within a size ([`DEFAULT_MAX_BYTES`], or
//! `PCSIM_CACHE_MAX_MB`): the entries used least recently (a hit refreshes an entry's
//! modification time) are removed first, the command's own (read or written by this cache) last,
//! and temporary files left by a killed command once they are an hour old. A catenary's modes
//! that do not fit beside the command's own entries are not written: a long line's windows,
//! solved in the same order by every run, would otherwise each push out the next one needed. Files that are not the cache's own are never touched.

use crate::learn::{LearnedMaps, LearningTrip};
use crate::run::{MeasuredStats, Models};
use crate::scenario::Scenario;
use crate::SimError;
use pcs_control::ilc::{SafeguardAction, TripReport};
use pcs_control::line_maps::LineMaps;
use pcs_control::repetitive::ResponsePoint;
use pcs_model::catenary::store::ModeStore;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// The first line of every cache file.
const MAGIC: &str = "pcsim cache 1";

/// The size the entries are trimmed to when `PCSIM_CACHE_MAX_MB` does not say: 256 MiB (a
/// `pcsim reproduce` of one plant writes about 3 MB).
pub const DEFAULT_MAX_BYTES: u64 = 256 << 20;

/// A 64-bit hash of bytes (word-wise multiply–rotate, then a final mix): names the cache files
/// and identifies a build ([`build_id_of`]); payloads are checked by their CRC-32. Not
/// cryptographic; a hit is decided by comparing the whole key text.
pub fn hash64(bytes: &[u8]) -> u64 {
    let mut h = Hash64::new(bytes.len() as u64);
    let rest = h.words(bytes);
    h.finish(rest)
}

/// [`hash64`] of bytes given a piece at a time, the total length known first: every piece but
/// the last a whole number of 8-byte words.
struct Hash64(u64);

impl Hash64 {
    const K: u64 = 0x9E37_79B9_7F4A_7C15;

    fn new(len: u64) -> Self {
        Hash64(0xCBF2_9CE4_8422_2325 ^ len.wrapping_mul(Self::K))
    }

    /// Takes the whole words of `bytes`; returns the bytes after the last one.
    fn words<'a>(&mut self, bytes: &'a [u8]) -> &'a [u8] {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let w = u64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]);
            self.0 = (self.0.rotate_left(23) ^ w).wrapping_mul(Self::K);
        }
        chunks.remainder()
    }

    /// The hash, with `rest` (fewer than 8 bytes) the last bytes.
    fn finish(self, rest: &[u8]) -> u64 {
        let mut tail = [0u8; 8];
        tail[..rest.len()].copy_from_slice(rest);
        let mut h = (self.0.rotate_left(23) ^ u64::from_le_bytes(tail)).wrapping_mul(Self::K);
        h ^= h >> 33;
        h = h.wrapping_mul(0xFF51_AFD7_ED55_8CCD);
        h ^ (h >> 33)
    }
}

/// The on-disk cache (module docs). Shared by reference between the worker threads.
#[derive(Debug)]
pub struct DiskCache {
    dir: PathBuf,
    build: String,
    hits: AtomicUsize,
    misses: AtomicUsize,
    replaced: AtomicUsize,
    warnings: Mutex<Vec<String>>,
    /// Entries not written, and the first failure's error (one warning for them all).
    unwritten: Mutex<(usize, String)>,
    max_bytes: u64,
    /// The entry files this cache has read or written, and their sizes: the command's own
    /// working set, trimmed last (shared with the caches of [`DiskCache::sharing_own_entries_with`]).
    used: Arc<Mutex<std::collections::HashMap<PathBuf, u64>>>,
}

/// Why an entry was not used.
enum Miss {
    /// No file.
    Absent,
    /// Written by another build.
    Foreign,
    /// Not readable as an entry.
    Corrupt(String),
}

impl DiskCache {
    /// A cache in `dir` for the program whose build id is `build` (any text; entries of another
    /// build id are never used).
    pub fn new(dir: impl Into<PathBuf>, build: impl Into<String>) -> Self {
        DiskCache {
            dir: dir.into(),
            build: build.into().replace('\n', " "),
            hits: AtomicUsize::new(0),
            misses: AtomicUsize::new(0),
            replaced: AtomicUsize::new(0),
            warnings: Mutex::new(Vec::new()),
            unwritten: Mutex::new((0, String::new())),
            max_bytes: DEFAULT_MAX_BYTES,
            used: Arc::new(Mutex::new(std::collections::HashMap::new())),
        }
    }

    /// The same cache with `other`'s own entries (read or written) as its own, and its own as
    /// `other`'s, from now on: one command's working set for two instances on one directory
    /// (`pcsim reproduce`'s study entries and the store of catenary modes), so that neither's
    /// trim removes the other's entries first. Its own entries so far are no longer its own.
    pub fn sharing_own_entries_with(mut self, other: &DiskCache) -> Self {
        self.used = Arc::clone(&other.used);
        self
    }

    /// The same cache trimmed to `max_bytes` by [`DiskCache::trim`].
    pub fn with_max_bytes(mut self, max_bytes: u64) -> Self {
        self.max_bytes = max_bytes;
        self
    }

    /// The cache the environment asks for (module docs): `None` when `PCSIM_CACHE` disables it
    /// or no cache directory is known.
    pub fn from_env(build: impl Into<String>) -> Option<Self> {
        let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty());
        if Self::disabled_by_env() {
            return None;
        }
        let dir = match var("PCSIM_CACHE_DIR") {
            Some(d) => PathBuf::from(d),
            None => default_dir()?,
        };
        let mut cache = DiskCache::new(dir, build);
        if let Some(v) = var("PCSIM_CACHE_MAX_MB") {
            match v.to_string_lossy().trim().parse::<u64>() {
                Ok(mb) => cache.max_bytes = mb.saturating_mul(1 << 20),
                Err(_) => cache.warn(format!(
                    "PCSIM_CACHE_MAX_MB = {:?} is not a whole number of MiB (0 or more); \
                     the cache is kept within the default {} MiB",
                    v.to_string_lossy(),
                    DEFAULT_MAX_BYTES >> 20
                )),
            }
        }
        Some(cache)
    }

    /// Removes the entries used least recently until the cache's entries take at most its size
    /// (module docs), and temporary files of killed commands older than an hour; returns the
    /// number of files removed. Files whose names are not the cache's are left alone; a file
    /// that cannot be removed is a warning.
    pub fn trim(&self) -> usize {
        let Ok(dir) = std::fs::read_dir(&self.dir) else {
            return 0;
        };
        let now = std::time::SystemTime::now();
        let mut entries = Vec::new();
        let mut removed = 0;
        for e in dir.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let Ok(meta) = e.metadata() else { continue };
            if !meta.is_file() {
                continue;
            }
            let modified = meta.modified().unwrap_or(now);
            if is_tmp_name(&name) {
                let age = now.duration_since(modified).unwrap_or_default();
                if age.as_secs() >= 3600 && std::fs::remove_file(e.path()).is_ok() {
                    removed += 1;
                }
            } else if is_entry(&e.path(), &name) {
                let path = e.path();
                entries.push((self.was_used(&path), modified, meta.len(), path));
            }
        }
        let mut total: u64 = entries.iter().map(|e| e.2).sum();
        // The entries this cache has not used first (a command's own entries are what its
        // next run asks for in the same order: removing the oldest of them first would remove
        // each one just before it is read again); then oldest first; ties by name, so that
        // the choice does not depend on the directory order.
        entries.sort();
        for (_, _, len, path) in entries {
            if total <= self.max_bytes {
                break;
            }
            match remove_entry(&path) {
                Ok(true) => {
                    total -= len;
                    removed += 1;
                }
                // Removed meanwhile by another command trimming the same cache.
                Ok(false) => total -= len,
                Err(err) => self.warn(format!(
                    "cache file {} not removed when trimming the cache: {err}",
                    path.display()
                )),
            }
        }
        removed
    }

    /// What the directory holds: per kind of entry (sorted by kind), the number of entries, of
    /// these the ones written by this build, and their bytes; then the temporary files of
    /// unfinished writes as `(count, bytes)`. An absent directory holds nothing.
    pub fn usage(&self) -> std::io::Result<(Vec<KindUsage>, (usize, u64))> {
        let dir = match std::fs::read_dir(&self.dir) {
            Ok(d) => d,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), (0, 0))),
            Err(e) => return Err(e),
        };
        let mut kinds: Vec<KindUsage> = Vec::new();
        let mut tmp = (0, 0);
        for e in dir.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let Ok(meta) = e.metadata() else { continue };
            if !meta.is_file() {
                continue;
            }
            if is_tmp_name(&name) {
                tmp = (tmp.0 + 1, tmp.1 + meta.len());
                continue;
            }
            let Some(kind) = entry_kind(&name).filter(|_| is_entry(&e.path(), &name)) else {
                continue;
            };
            let ours = self.is_this_builds(&e.path());
            let k = match kinds.iter().position(|k| k.kind == kind) {
                Some(i) => &mut kinds[i],
                None => {
                    kinds.push(KindUsage {
                        kind: kind.to_string(),
                        ..KindUsage::default()
                    });
                    kinds.last_mut().expect("just pushed")
                }
            };
            k.entries += 1;
            k.of_this_build += ours as usize;
            k.bytes += meta.len();
        }
        kinds.sort_by(|a, b| a.kind.cmp(&b.kind));
        Ok((kinds, tmp))
    }

    /// Whether the entry file `path` names this build in its header (read: its first lines).
    fn is_this_builds(&self, path: &Path) -> bool {
        use std::io::Read;
        let want = format!("{MAGIC}\nbuild {}\n", self.build);
        let mut head = vec![0; want.len()];
        std::fs::File::open(path)
            .and_then(|mut f| f.read_exact(&mut head))
            .is_ok()
            && head == want.as_bytes()
    }

    /// Removes the cache's own files from its directory (its entries and the temporary files
    /// of unfinished writes; nothing else) and returns how many and their bytes. A file another
    /// command removed first is not counted; one that cannot be removed is an error.
    pub fn clear(&self) -> std::io::Result<(usize, u64)> {
        let dir = match std::fs::read_dir(&self.dir) {
            Ok(d) => d,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((0, 0)),
            Err(e) => return Err(e),
        };
        let (mut n, mut bytes) = (0, 0);
        for e in dir.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let Ok(meta) = e.metadata() else { continue };
            if meta.is_file() && (is_tmp_name(&name) || is_entry(&e.path(), &name)) {
                let path = e.path();
                if remove_entry(&path).map_err(|err| {
                    std::io::Error::new(err.kind(), format!("{}: {err}", path.display()))
                })? {
                    n += 1;
                    bytes += meta.len();
                }
            }
        }
        Ok((n, bytes))
    }

    /// Whether `PCSIM_CACHE` turns the cache off (`off`, `0`, `no` or `false`, any case).
    pub fn disabled_by_env() -> bool {
        std::env::var_os("PCSIM_CACHE").is_some_and(|v| {
            matches!(
                v.to_string_lossy().to_ascii_lowercase().as_str(),
                "off" | "0" | "no" | "false"
            )
        })
    }

    /// The directory of the entries.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Entries used, entries computed (absent, foreign or corrupt), and of these the entries of
    /// another build that were replaced.
    pub fn counts(&self) -> (usize, usize, usize) {
        (
            self.hits.load(Ordering::Relaxed),
            self.misses.load(Ordering::Relaxed),
            self.replaced.load(Ordering::Relaxed),
        )
    }

    /// The entries that could not be written since the last [`DiskCache::take_warnings`].
    pub fn unwritten(&self) -> usize {
        self.unwritten.lock().map(|u| u.0).unwrap_or(0)
    }

    /// The warnings so far (corrupt files, failed writes: one for them all), emptied.
    pub fn take_warnings(&self) -> Vec<String> {
        let mut w: Vec<String> = self
            .warnings
            .lock()
            .map(|mut w| std::mem::take(&mut *w))
            .unwrap_or_default();
        if let Ok(mut u) = self.unwritten.lock() {
            let (n, first) = std::mem::take(&mut *u);
            if n > 0 {
                w.push(format!(
                    "cache directory {}: {n} {} not written ({first}); the results are \
                     those computed without a cache",
                    self.dir.display(),
                    if n == 1 { "entry" } else { "entries" }
                ));
            }
        }
        w
    }

    fn warn(&self, w: String) {
        if let Ok(mut v) = self.warnings.lock() {
            v.push(w);
        }
    }

    fn path(&self, kind: &str, key: &str) -> PathBuf {
        self.path_of(kind, key.as_bytes(), "txt")
    }

    /// The file of entry `(kind, key)`: a text entry's ends in `.txt`, a binary one's in `.bin`.
    fn path_of(&self, kind: &str, key: &[u8], ext: &str) -> PathBuf {
        self.dir.join(format!("{kind}-{:016x}.{ext}", hash64(key)))
    }

    /// The entry file `path` opened past its header and key, if it is the entry `(kind, key)`
    /// of this build: the reader at its payload, and the payload's length and checksum.
    fn open(&self, path: &Path, kind: &str, key: &[u8]) -> Result<Opened, Miss> {
        let unreadable = |e: std::io::Error| Miss::Corrupt(format!("cannot be read ({e})"));
        let file = match std::fs::File::open(path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(Miss::Absent),
            // No such file where the directory cannot be reached: absent (a write says why).
            Err(_) if !path.is_file() => return Err(Miss::Absent),
            Err(e) => return Err(unreadable(e)),
        };
        let file_len = file.metadata().map_err(unreadable)?.len();
        let corrupt = |w: &str| Miss::Corrupt(w.to_string());
        let mut r = BufReader::with_capacity(64 << 10, file);
        if read_line(&mut r)? != MAGIC {
            return Err(corrupt("not a pcsim cache entry"));
        }
        let build = read_line(&mut r)?;
        let build = build
            .strip_prefix("build ")
            .ok_or_else(|| corrupt("no build id"))?;
        let file_kind = read_line(&mut r)?;
        let file_kind = file_kind
            .strip_prefix("kind ")
            .ok_or_else(|| corrupt("no kind"))?;
        let key_len: u64 = read_line(&mut r)?
            .strip_prefix("key ")
            .and_then(|n| n.parse().ok())
            .ok_or_else(|| corrupt("no key length"))?;
        if build != self.build {
            return Err(Miss::Foreign);
        }
        // The file is named by its kind and its key's hash: another kind or key in it is a
        // changed file (or, never seen, a collision of the 64-bit hash), not another build's.
        let not_its_key = || corrupt("its kind or key is not the one its name is made from");
        if file_kind != kind || key_len != key.len() as u64 {
            return Err(not_its_key());
        }
        // The key compared as it is read, a buffer at a time.
        let mut buf = [0u8; 8 << 10];
        for want in key.chunks(buf.len()) {
            let got = &mut buf[..want.len()];
            r.read_exact(got).map_err(|_| corrupt("truncated key"))?;
            if got != want {
                return Err(not_its_key());
            }
        }
        let mut end = [0u8];
        if r.read_exact(&mut end).is_err() || end != *b"\n" {
            return Err(corrupt("no end of key"));
        }
        let head = read_line(&mut r)?;
        let mut h = head.split(' ');
        let (Some("payload"), Some(len), Some(sum), None) =
            (h.next(), h.next(), h.next(), h.next())
        else {
            return Err(corrupt("no payload header"));
        };
        let len: u64 = len.parse().map_err(|_| corrupt("bad payload length"))?;
        if len > file_len {
            return Err(corrupt("truncated payload"));
        }
        Ok(Opened {
            checked: Checked {
                r,
                left: len,
                crc: crc32fast::Hasher::new(),
            },
            len,
            sum: sum.to_string(),
            file_len,
        })
    }

    /// The payload of the entry file `path`, if it is the entry `(kind, key)` of this build,
    /// handed to `read` ([`ModeStore::get_with`]) as it is read and checked: whether `read`
    /// took it and it was intact (its checksum, its length). A hit refreshes the file's
    /// modification time; a corrupt file, or a payload `read` cannot use, is a warning.
    fn read_with(
        &self,
        path: &Path,
        kind: &str,
        key: &[u8],
        read: &mut dyn FnMut(&mut dyn Read, u64) -> bool,
    ) -> bool {
        let took = self.open(path, kind, key).and_then(|mut o| {
            let took = read(&mut o.checked, o.len);
            let c = &mut o.checked;
            // Whatever `read` left of the payload goes through the check too.
            let rest = std::io::copy(c, &mut std::io::sink());
            let corrupt = |w: &str| Miss::Corrupt(w.to_string());
            let mut more = [0u8];
            if rest.is_err() || c.left > 0 {
                return Err(corrupt("truncated payload"));
            }
            if !matches!(c.r.read(&mut more), Ok(0)) {
                return Err(corrupt("longer than its payload"));
            }
            if format!("{:08x}", c.crc.clone().finalize()) != o.sum {
                return Err(corrupt("checksum mismatch"));
            }
            Ok((took, o.file_len))
        });
        match took {
            Ok((true, len)) => {
                self.hits.fetch_add(1, Ordering::Relaxed);
                self.note_used(path, len);
                // Used now: the last to go when the cache is trimmed (best effort).
                if let Ok(f) = std::fs::File::options().append(true).open(path) {
                    let _ = f.set_modified(std::time::SystemTime::now());
                }
                true
            }
            Ok((false, _)) => {
                self.misses.fetch_add(1, Ordering::Relaxed);
                self.warn(format!(
                    "cache file {} ignored and rebuilt: its values cannot be read",
                    path.display()
                ));
                false
            }
            Err(m) => {
                self.misses.fetch_add(1, Ordering::Relaxed);
                match m {
                    Miss::Absent => {}
                    Miss::Foreign => {
                        self.replaced.fetch_add(1, Ordering::Relaxed);
                    }
                    Miss::Corrupt(why) => self.warn(format!(
                        "cache file {} ignored and rebuilt: {why}",
                        path.display()
                    )),
                }
                false
            }
        }
    }

    /// The payload of the entry `(kind, key)`, or `None` (absent, of another build, corrupt: a
    /// corrupt file is warned about).
    pub fn get(&self, kind: &str, key: &str) -> Option<String> {
        let path = self.path(kind, key);
        let p = self.get_at(&path, kind, key.as_bytes())?;
        match String::from_utf8(p) {
            Ok(p) => Some(p),
            Err(_) => {
                self.unhit(&path, "not UTF-8 text");
                None
            }
        }
    }

    /// The payload of the binary entry `(kind, key)` ([`DiskCache::put_bytes`]), as
    /// [`DiskCache::get`].
    pub fn get_bytes(&self, kind: &str, key: &[u8]) -> Option<Vec<u8>> {
        self.get_at(&self.path_of(kind, key, "bin"), kind, key)
    }

    /// A hit that turned out unusable: counted as computed, with a warning.
    fn unhit(&self, path: &Path, why: &str) {
        self.hits.fetch_sub(1, Ordering::Relaxed);
        self.misses.fetch_add(1, Ordering::Relaxed);
        self.warn(format!(
            "cache file {} ignored and rebuilt: {why}",
            path.display()
        ));
    }

    fn get_at(&self, path: &Path, kind: &str, key: &[u8]) -> Option<Vec<u8>> {
        let mut payload = None;
        // `len` is at most the file's length (`open`).
        let took = self.read_with(path, kind, key, &mut |r, len| {
            let mut v = Vec::with_capacity(len as usize);
            payload = r.read_to_end(&mut v).ok().map(|_| v);
            payload.is_some()
        });
        payload.filter(|_| took)
    }

    /// Writes the entry `(kind, key)` atomically (a failure is a warning).
    pub fn put(&self, kind: &str, key: &str, payload: &str) {
        let path = self.path(kind, key);
        self.put_at(&path, kind, key.as_bytes(), payload.as_bytes());
    }

    /// Writes the binary entry `(kind, key)` atomically (a failure is a warning): the header
    /// of a text entry, then the key's and the payload's bytes as they are.
    pub fn put_bytes(&self, kind: &str, key: &[u8], payload: &[u8]) {
        self.put_at(&self.path_of(kind, key, "bin"), kind, key, payload);
    }

    /// The size of the file of an entry of `kind` with a key and a payload of these lengths.
    fn entry_file_len(&self, kind: &str, key_len: usize, payload_len: usize) -> u64 {
        let head = format!(
            "{MAGIC}\nbuild {}\nkind {kind}\nkey {key_len}\n\npayload {payload_len} {:08x}\n",
            self.build, 0
        );
        (head.len() + key_len + payload_len) as u64
    }

    fn put_at(&self, path: &Path, kind: &str, key: &[u8], payload: &[u8]) {
        let mut bytes = format!(
            "{MAGIC}\nbuild {}\nkind {kind}\nkey {}\n",
            self.build,
            key.len()
        )
        .into_bytes();
        bytes.extend_from_slice(key);
        bytes.extend_from_slice(
            format!("\npayload {} {:08x}\n", payload.len(), crc32(payload)).as_bytes(),
        );
        bytes.extend_from_slice(payload);
        match write_atomic(&self.dir, path, &bytes) {
            Ok(()) => self.note_used(path, bytes.len() as u64),
            Err(e) => {
                if let Ok(mut u) = self.unwritten.lock() {
                    if u.0 == 0 {
                        u.1 = e.to_string();
                    }
                    u.0 += 1;
                }
            }
        }
    }

    /// Records that the entry file `path` (of `len` bytes) was read or written by this cache.
    fn note_used(&self, path: &Path, len: u64) {
        if let Ok(mut u) = self.used.lock() {
            u.insert(path.to_path_buf(), len);
        }
    }

    fn was_used(&self, path: &Path) -> bool {
        self.used.lock().is_ok_and(|u| u.contains_key(path))
    }

    /// The bytes of the entries this cache has read or written, but the file `path`'s.
    fn used_bytes_but(&self, path: &Path) -> u64 {
        self.used.lock().map_or(0, |u| {
            u.iter().filter(|(p, _)| *p != path).map(|(_, l)| l).sum()
        })
    }

    /// `compute()` through the cache: the entry's value when there is one that `decode` reads,
    /// else the computed value, stored with `encode` when it is `Ok`.
    fn through<T>(
        &self,
        kind: &str,
        key: &str,
        decode: impl Fn(&str) -> Option<T>,
        encode: impl Fn(&T) -> String,
        compute: impl FnOnce() -> Result<T, SimError>,
    ) -> Result<T, SimError> {
        if let Some(p) = self.get(kind, key) {
            match decode(&p) {
                Some(v) => return Ok(v),
                None => self.unhit(&self.path(kind, key), "its values cannot be read"),
            }
        }
        let v = compute()?;
        self.put(kind, key, &encode(&v));
        Ok(v)
    }

    /// [`Models::identify`] (`frequency_response`) or [`Models::identify_step_response`] of `s`
    /// through the cache; `compute` makes them.
    pub fn models(
        &self,
        s: &Scenario,
        frequency_response: bool,
        compute: impl FnOnce() -> Result<Models, SimError>,
    ) -> Result<Models, SimError> {
        let Some(key) = scenario_key(s) else {
            return compute();
        };
        let kind = if frequency_response {
            "models"
        } else {
            "step-response"
        };
        self.through(kind, &key, decode_models, encode_models, compute)
    }

    /// The learned maps of a trip-learning run of `s` on the frequency response `response`,
    /// if the cache holds them.
    pub fn learned_maps(&self, s: &Scenario, response: &[ResponsePoint]) -> Option<LearnedMaps> {
        let key = learned_key(s, response)?;
        let p = self.get("learned", &key)?;
        let v = decode_learned(&p);
        if v.is_none() {
            self.unhit(&self.path("learned", &key), "its values cannot be read");
        }
        v
    }

    /// Keeps the learned maps of a trip-learning run of `s` on `response` (maps with ramp
    /// bands are not kept).
    pub fn put_learned_maps(&self, s: &Scenario, response: &[ResponsePoint], l: &LearnedMaps) {
        if let (Some(key), Some(p)) = (learned_key(s, response), encode_learned(l)) {
            self.put("learned", &key, &p);
        }
    }
}

/// A build id for [`DiskCache::new`] of the program whose code is the file `path` (an
/// executable, a shared library): `name`, then the file's length and a hash of its bytes, so
/// that every rebuild is another build. `None` when the file cannot be read (then no cache).
pub fn build_id_of(name: &str, path: &Path) -> Option<String> {
    // Read through one buffer (the executable is not held in memory): `hash64` of its bytes.
    let mut f = std::fs::File::open(path).ok()?;
    let len = f.metadata().ok()?.len();
    let (mut h, mut buf, mut seen) = (Hash64::new(len), vec![0u8; 64 << 10], 0u64);
    loop {
        let mut fill = 0;
        while fill < buf.len() {
            match f.read(&mut buf[fill..]) {
                Ok(0) => break,
                Ok(n) => fill += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(_) => return None,
            }
        }
        seen += fill as u64;
        let rest = h.words(&buf[..fill]);
        if fill < buf.len() {
            // The file changed while it was read: no id.
            return (seen == len)
                .then(|| format!("{name} {len} bytes hash {:016x}", h.finish(rest)));
        }
    }
}

/// The kind of the catenary modes' entries ([`pcs_model::catenary::store`]).
pub const MODES_KIND: &str = "modes";

/// The cache as the store of the catenary modes: binary entries of kind [`MODES_KIND`], keyed
/// by the eigen-problem's own bytes (so a line file's line is kept too: the key is the assembled
/// problem, not the file). Writing an entry trims the cache to its size.
impl ModeStore for DiskCache {
    fn get(&self, key: &[u8]) -> Option<Vec<u8>> {
        self.get_bytes(MODES_KIND, key)
    }

    fn get_with(&self, key: &[u8], read: &mut dyn FnMut(&mut dyn Read, u64) -> bool) -> bool {
        self.read_with(&self.path_of(MODES_KIND, key, "bin"), MODES_KIND, key, read)
    }

    fn put(&self, key: &[u8], value: &[u8]) {
        // An entry that does not fit beside the entries this command has used (and so will
        // use again in the same order next time) is not written: it would push them out of
        // the cache, each one just before it is needed again. One larger than the whole cache
        // is not written either (it would be trimmed away at once).
        let path = self.path_of(MODES_KIND, key, "bin");
        let size = self.entry_file_len(MODES_KIND, key.len(), value.len());
        if self.used_bytes_but(&path).saturating_add(size) > self.max_bytes {
            return;
        }
        self.put_bytes(MODES_KIND, key, value);
        self.trim();
    }
}

/// The process's store of catenary modes ([`set_mode_store`]).
enum Slot {
    /// None set: no store.
    Unset,
    /// Made on first use.
    Lazy(Box<dyn FnOnce() -> Option<DiskCache> + Send>),
    /// Made (or set): the store, or none.
    Ready(Option<Arc<DiskCache>>),
}

static MODE_STORE: Mutex<Slot> = Mutex::new(Slot::Unset);

fn mode_slot() -> std::sync::MutexGuard<'static, Slot> {
    MODE_STORE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Sets the cache that [`crate::build::catenary`] (and so every command that builds a catenary)
/// keeps the catenary modes in, for the rest of the process; `None`: none (the modes are always
/// computed). A library user that sets none gets none.
pub fn set_mode_store(cache: Option<DiskCache>) {
    *mode_slot() = Slot::Ready(cache.map(Arc::new));
}

/// [`set_mode_store`] with the cache `make` gives, made when a catenary is first built (a
/// command that builds none pays nothing).
pub fn set_mode_store_with(make: impl FnOnce() -> Option<DiskCache> + Send + 'static) {
    *mode_slot() = Slot::Lazy(Box::new(make));
}

/// The process's store of catenary modes ([`set_mode_store`]), made now if it is to be made.
pub fn mode_store() -> Option<Arc<DiskCache>> {
    let mut slot = mode_slot();
    if let Slot::Lazy(_) = &*slot {
        let Slot::Lazy(make) = std::mem::replace(&mut *slot, Slot::Unset) else {
            unreachable!("matched just above")
        };
        *slot = Slot::Ready(make().map(Arc::new));
    }
    match &*slot {
        Slot::Ready(c) => c.clone(),
        _ => None,
    }
}

/// The process's store of catenary modes if it has been made (without making it).
pub fn mode_store_if_made() -> Option<Arc<DiskCache>> {
    match &*mode_slot() {
        Slot::Ready(c) => c.clone(),
        _ => None,
    }
}

/// The next header line of `r` (as text, at most 4 KiB), `r` moved past it.
fn read_line(r: &mut impl BufRead) -> Result<String, Miss> {
    let corrupt = |w: &str| Miss::Corrupt(w.to_string());
    let mut line = Vec::new();
    r.take(4 << 10)
        .read_until(b'\n', &mut line)
        .map_err(|e| Miss::Corrupt(format!("cannot be read ({e})")))?;
    if line.pop() != Some(b'\n') {
        return Err(corrupt("truncated"));
    }
    String::from_utf8(line).map_err(|_| corrupt("not UTF-8 text"))
}

/// The CRC-32 of `bytes`: the checksum of every entry's payload, which any change of one byte
/// (indeed of any 32 consecutive bits) always changes.
fn crc32(bytes: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(bytes);
    h.finalize()
}

/// An entry file opened at its payload ([`DiskCache::open`]).
struct Opened {
    checked: Checked,
    /// The payload's length, bytes.
    len: u64,
    /// The payload's checksum as the header gives it.
    sum: String,
    /// The file's length, bytes.
    file_len: u64,
}

/// The payload of an opened entry as a reader: at most its length, each piece read added to
/// its CRC-32 while it is still in the cache (pieces of at most 128 KiB).
struct Checked {
    r: BufReader<std::fs::File>,
    left: u64,
    crc: crc32fast::Hasher,
}

impl Read for Checked {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = buf.len().min(128 << 10);
        let n = usize::try_from(self.left).map_or(n, |l| n.min(l));
        if n == 0 {
            return Ok(0);
        }
        let got = self.r.read(&mut buf[..n])?;
        self.crc.update(&buf[..got]);
        self.left -= got as u64;
        Ok(got)
    }
}

/// Removes the entry file `path`: `Ok(false)` when it is already gone (another command
/// trimming the same cache removed it first: not a failure).
fn remove_entry(path: &Path) -> std::io::Result<bool> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(e),
    }
}

/// One kind of entry in the cache directory ([`DiskCache::usage`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct KindUsage {
    /// The kind (`models`, `step-response`, `learned`, `modes`).
    pub kind: String,
    /// Entries of this kind.
    pub entries: usize,
    /// Of these, the entries written by this build (the others are never read by it).
    pub of_this_build: usize,
    /// Their size, bytes.
    pub bytes: u64,
}

/// The kind of an entry's file name, `None` when the name is not an entry's.
fn entry_kind(name: &str) -> Option<&str> {
    is_entry_name(name).then(|| name.rsplit_once('-').map_or("", |(k, _)| k))
}

/// Whether a file name is one of the cache's temporary files (`.tmp-{process}-{serial}`,
/// [`write_atomic`]).
fn is_tmp_name(name: &str) -> bool {
    let digits = |t: &str| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit());
    name.strip_prefix(".tmp-")
        .and_then(|r| r.split_once('-'))
        .is_some_and(|(p, n)| digits(p) && digits(n))
}

/// Whether the file `path` named `name` is an entry of the cache: an entry's name, and the
/// file begins as the cache's files do (a user's file of such a name is left alone).
fn is_entry(path: &Path, name: &str) -> bool {
    use std::io::Read;
    const START: &[u8] = b"pcsim cache ";
    let mut head = [0; START.len()];
    is_entry_name(name)
        && std::fs::File::open(path)
            .and_then(|mut f| f.read_exact(&mut head))
            .is_ok()
        && head == START
}

/// Whether a file name is one the cache writes for an entry (`{kind}-{16 hex digits}.txt`, or
/// `.bin` for a binary one).
fn is_entry_name(name: &str) -> bool {
    let Some(stem) = name
        .strip_suffix(".txt")
        .or_else(|| name.strip_suffix(".bin"))
    else {
        return false;
    };
    match stem.rsplit_once('-') {
        Some((kind, hash)) => {
            !kind.is_empty()
                && kind
                    .bytes()
                    .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
                && hash.len() == 16
                && hash.bytes().all(|b| b.is_ascii_hexdigit())
        }
        None => false,
    }
}

/// The platform's cache directory for pcsim (module docs), if the environment names one.
pub fn default_dir() -> Option<PathBuf> {
    let var = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    if cfg!(windows) {
        return var("LOCALAPPDATA").map(|d| d.join("pcsim").join("cache"));
    }
    if cfg!(target_os = "macos") {
        return var("HOME").map(|d| d.join("Library").join("Caches").join("pcsim"));
    }
    var("XDG_CACHE_HOME")
        .map(|d| d.join("pcsim"))
        .or_else(|| var("HOME").map(|d| d.join(".cache").join("pcsim")))
}

/// Writes `bytes` to `path` in `dir` atomically: a temporary file beside it, synced, renamed.
fn write_atomic(dir: &Path, path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    static SERIAL: AtomicUsize = AtomicUsize::new(0);
    std::fs::create_dir_all(dir)?;
    let tmp = dir.join(format!(
        ".tmp-{}-{}",
        std::process::id(),
        SERIAL.fetch_add(1, Ordering::Relaxed)
    ));
    let r = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}

/// Whether `s` (whose TOML text is `toml`) reads a file whose content would shape the cached
/// values: one of the file keys is set, or any key named `…_file` or `…_csv` has a value.
fn reads_files(s: &Scenario, toml: &str) -> bool {
    let named = toml.lines().any(|l| {
        l.split_once(" = ").is_some_and(|(k, v)| {
            (k.trim().ends_with("_file") || k.trim().ends_with("_csv")) && v.trim() != "\"\""
        })
    });
    named
        || !(s.catenary.line_file.is_empty()
            && s.train.roof.psd_file.is_empty()
            && s.train.roof.series_file.is_empty()
            && s.control.dmc.step_response_csv.is_empty()
            && s.control.ilc.maps_csv.is_empty())
}

/// The key of what is computed from `s` alone: its full TOML text (`None`: not cacheable).
fn scenario_key(s: &Scenario) -> Option<String> {
    let t = toml::to_string(s).ok()?;
    (!reads_files(s, &t)).then_some(t)
}

fn learned_key(s: &Scenario, response: &[ResponsePoint]) -> Option<String> {
    let mut k = scenario_key(s)?;
    let mut w = Writer::default();
    for p in response {
        w.f(p.freq_hz).f(p.gain_n_per_nm).f(p.phase_deg);
    }
    k.push_str("\n# frequency response\n");
    k.push_str(&w.0);
    Some(k)
}

/// A payload: whitespace-separated tokens; `f64` as the hex of its bits, text as the hex of its
/// UTF-8 bytes.
#[derive(Default)]
struct Writer(String);

impl Writer {
    fn tok(&mut self, t: &str) -> &mut Self {
        if !self.0.is_empty() {
            self.0.push(' ');
        }
        self.0.push_str(t);
        self
    }
    fn u(&mut self, v: u64) -> &mut Self {
        self.tok(&v.to_string())
    }
    fn f(&mut self, v: f64) -> &mut Self {
        self.tok(&format!("{:x}", v.to_bits()))
    }
    fn fs(&mut self, v: &[f64]) -> &mut Self {
        self.u(v.len() as u64);
        for &x in v {
            self.f(x);
        }
        self
    }
    fn text(&mut self, t: &str) -> &mut Self {
        let hex: String = t.bytes().map(|b| format!("{b:02x}")).collect();
        self.tok(&format!("s{hex}"))
    }
}

struct Reader<'a>(std::str::SplitAsciiWhitespace<'a>);

impl<'a> Reader<'a> {
    fn new(p: &'a str) -> Self {
        Reader(p.split_ascii_whitespace())
    }
    fn tok(&mut self) -> Option<&'a str> {
        self.0.next()
    }
    fn expect(&mut self, t: &str) -> Option<()> {
        (self.tok()? == t).then_some(())
    }
    fn u(&mut self) -> Option<u64> {
        self.tok()?.parse().ok()
    }
    fn n(&mut self) -> Option<usize> {
        usize::try_from(self.u()?).ok()
    }
    fn f(&mut self) -> Option<f64> {
        u64::from_str_radix(self.tok()?, 16)
            .ok()
            .map(f64::from_bits)
    }
    fn fs(&mut self) -> Option<Vec<f64>> {
        let n = self.n()?;
        // A length beyond what the payload can hold is corruption, not an allocation.
        let mut v = Vec::with_capacity(n.min(1 << 20));
        for _ in 0..n {
            v.push(self.f()?);
        }
        Some(v)
    }
    fn text(&mut self) -> Option<String> {
        let h = self.tok()?.strip_prefix('s')?;
        if h.len() % 2 != 0 {
            return None;
        }
        let bytes: Option<Vec<u8>> = (0..h.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(h.get(i..i + 2)?, 16).ok())
            .collect();
        String::from_utf8(bytes?).ok()
    }
    fn end(&mut self) -> Option<()> {
        self.tok().is_none().then_some(())
    }
}

fn encode_models(m: &Models) -> String {
    let mut w = Writer::default();
    match &m.step_response {
        None => {
            w.tok("none");
        }
        Some(sr) => {
            w.tok("step").fs(&sr.mean).u(sr.individual.len() as u64);
            for r in &sr.individual {
                w.fs(r);
            }
            w.fs(&sr.instants_m)
                .u(sr.delay_samples as u64)
                .f(sr.sample_time_s);
        }
    }
    match &m.frequency_response {
        None => {
            w.tok("none");
        }
        Some(r) => {
            w.tok("response").u(r.len() as u64);
            for p in r {
                w.f(p.freq_hz).f(p.gain_n_per_nm).f(p.phase_deg);
            }
        }
    }
    w.0
}

fn decode_models(p: &str) -> Option<Models> {
    let mut r = Reader::new(p);
    let step_response = match r.tok()? {
        "none" => None,
        "step" => {
            let mean = r.fs()?;
            let n = r.n()?;
            let mut individual = Vec::with_capacity(n.min(1 << 10));
            for _ in 0..n {
                individual.push(r.fs()?);
            }
            Some(crate::identify::StepResponse {
                mean,
                individual,
                instants_m: r.fs()?,
                delay_samples: r.n()?,
                sample_time_s: r.f()?,
            })
        }
        _ => return None,
    };
    let frequency_response = match r.tok()? {
        "none" => None,
        "response" => {
            let n = r.n()?;
            let mut v = Vec::with_capacity(n.min(1 << 16));
            for _ in 0..n {
                v.push(ResponsePoint {
                    freq_hz: r.f()?,
                    gain_n_per_nm: r.f()?,
                    phase_deg: r.f()?,
                });
            }
            Some(v)
        }
        _ => return None,
    };
    r.end()?;
    Some(Models {
        step_response,
        frequency_response,
        line_maps: None,
    })
}

const ACTIONS: [SafeguardAction; 5] = [
    SafeguardAction::Off,
    SafeguardAction::Best,
    SafeguardAction::Accepted,
    SafeguardAction::Rejected,
    SafeguardAction::Frozen,
];

fn encode_report(w: &mut Writer, u: &TripReport) {
    w.tok("report")
        .u(u.trip as u64)
        .u(u.samples as u64)
        .f(u.speed_m_s)
        .f(u.error_rms_n)
        .fs(&u.band_error_rms_n)
        .fs(&u.growing_bands)
        .fs(&u.guarded_bands)
        .f(u.map_rms_nm)
        .f(u.map_max_nm)
        .f(u.measure)
        .tok(crate::learn::action_name(u.safeguard));
    match u.best_trip {
        Some(b) => w.tok("some").u(b as u64),
        None => w.tok("none"),
    };
    w.f(u.learning_gain);
    match u.guard_fell_back_at_m {
        Some(x) => w.tok("some").f(x),
        None => w.tok("none"),
    };
}

fn decode_report(r: &mut Reader<'_>) -> Option<TripReport> {
    r.expect("report")?;
    let (trip, samples) = (r.n()?, r.n()?);
    let (speed_m_s, error_rms_n) = (r.f()?, r.f()?);
    let (band_error_rms_n, growing_bands, guarded_bands) = (r.fs()?, r.fs()?, r.fs()?);
    let (map_rms_nm, map_max_nm, measure) = (r.f()?, r.f()?, r.f()?);
    let a = r.tok()?;
    let safeguard = *ACTIONS
        .iter()
        .find(|&&x| crate::learn::action_name(x) == a)?;
    let best_trip = match r.tok()? {
        "some" => Some(r.n()?),
        "none" => None,
        _ => return None,
    };
    let learning_gain = r.f()?;
    let guard_fell_back_at_m = match r.tok()? {
        "some" => Some(r.f()?),
        "none" => None,
        _ => return None,
    };
    Some(TripReport {
        trip,
        samples,
        speed_m_s,
        error_rms_n,
        band_error_rms_n,
        growing_bands,
        guarded_bands,
        map_rms_nm,
        map_max_nm,
        measure,
        safeguard,
        best_trip,
        learning_gain,
        guard_fell_back_at_m,
    })
}

/// The payload of learned maps; `None` for maps with ramp bands (not kept).
fn encode_learned(l: &LearnedMaps) -> Option<String> {
    let m = &l.maps;
    if m.ramps().is_some() {
        return None;
    }
    let mut w = Writer::default();
    w.tok("maps")
        .f(m.start_m())
        .f(m.grid_m())
        .fs(m.speeds_kmh());
    for k in 0..m.speeds_kmh().len() {
        w.fs(m.map(k));
    }
    w.tok("trips").u(l.trips.len() as u64);
    for t in &l.trips {
        w.u(t.band as u64)
            .f(t.speed_kmh)
            .u(t.trip as u64)
            .u(t.noise_seed)
            .f(t.sigma_n)
            .f(t.contact_loss_pct)
            .f(t.measured.std_n)
            .f(t.measured.contact_loss_pct)
            .u(t.measured.samples as u64)
            .f(t.torque_max_nm);
        match &t.update {
            Some(u) => encode_report(&mut w, u),
            None => {
                w.tok("none");
            }
        }
        match &t.error {
            Some(e) => w.tok("some").text(e),
            None => w.tok("none"),
        };
    }
    Some(w.0)
}

fn decode_learned(p: &str) -> Option<LearnedMaps> {
    let mut r = Reader::new(p);
    r.expect("maps")?;
    let (start, grid, speeds) = (r.f()?, r.f()?, r.fs()?);
    let mut maps = Vec::with_capacity(speeds.len());
    for _ in 0..speeds.len() {
        maps.push(r.fs()?);
    }
    let maps = LineMaps::try_new(start, grid, speeds, maps).ok()?;
    r.expect("trips")?;
    let n = r.n()?;
    let mut trips = Vec::with_capacity(n.min(1 << 12));
    for _ in 0..n {
        let band = r.n()?;
        let speed_kmh = r.f()?;
        let trip = u32::try_from(r.u()?).ok()?;
        let noise_seed = r.u()?;
        let (sigma_n, contact_loss_pct) = (r.f()?, r.f()?);
        let measured = MeasuredStats {
            std_n: r.f()?,
            contact_loss_pct: r.f()?,
            samples: r.n()?,
        };
        let torque_max_nm = r.f()?;
        let update = match r.0.clone().next()? {
            "none" => {
                r.tok()?;
                None
            }
            _ => Some(decode_report(&mut r)?),
        };
        let error = match r.tok()? {
            "some" => Some(r.text()?),
            "none" => None,
            _ => return None,
        };
        trips.push(LearningTrip {
            band,
            speed_kmh,
            trip,
            noise_seed,
            sigma_n,
            contact_loss_pct,
            measured,
            torque_max_nm,
            update,
            error,
        });
    }
    r.end()?;
    Some(LearnedMaps {
        maps: Arc::new(maps),
        trips,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("pcsim-cache-test-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn an_entry_round_trips_and_only_for_its_key_and_build() {
        let d = temp_dir("keys");
        let c = DiskCache::new(&d, "build A");
        assert_eq!(c.get("k", "key 1"), None);
        c.put("k", "key 1", "payload ü 1");
        assert_eq!(c.get("k", "key 1").as_deref(), Some("payload ü 1"));
        assert_eq!(c.get("k", "key 2"), None);
        assert_eq!(c.get("other", "key 1"), None);
        let b = DiskCache::new(&d, "build B");
        assert_eq!(b.get("k", "key 1"), None);
        assert_eq!(b.counts(), (0, 1, 1));
        assert!(b.take_warnings().is_empty());
        assert_eq!(c.counts(), (1, 3, 0));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_corrupt_entry_is_ignored_with_a_warning() {
        let d = temp_dir("corrupt");
        let c = DiskCache::new(&d, "b");
        c.put("k", "key", "0123456789");
        let path = c.path("k", "key");
        let full = std::fs::read_to_string(&path).unwrap();
        // Truncated, one payload character changed, garbage: each a miss with a warning.
        for bad in [
            full[..full.len() - 3].to_string(),
            full.replace("0123456789", "0123456780"),
            "garbage".to_string(),
        ] {
            std::fs::write(&path, bad).unwrap();
            assert_eq!(c.get("k", "key"), None);
            let w = c.take_warnings();
            assert_eq!(w.len(), 1, "{w:?}");
            assert!(w[0].contains("ignored and rebuilt"), "{w:?}");
        }
        let _ = std::fs::remove_dir_all(&d);
    }

    /// A binary entry read by `get_with` straight into its final storage: one byte changed
    /// anywhere in the file (header, key, payload), or the file cut short or made longer, is
    /// never a hit; a change anywhere but in the build id is a warning.
    #[test]
    fn a_byte_changed_anywhere_in_a_modes_entry_is_never_a_hit() {
        let d = temp_dir("flip");
        let c = DiskCache::new(&d, "b");
        let key: Vec<u8> = (0..300u32).map(|i| (i * 7) as u8).collect();
        let payload: Vec<u8> = (0..1000u32).map(|i| (i * 13 + 5) as u8).collect();
        c.put_bytes(MODES_KIND, &key, &payload);
        let path = c.path_of(MODES_KIND, &key, "bin");
        let full = std::fs::read(&path).unwrap();
        let payload_at = full.len() - payload.len();
        // The build id's bytes and the end of its line.
        let build_at = format!("{MAGIC}\nbuild ").len();
        let build_id = build_at..=build_at + 1;
        assert_eq!(&full[build_at..build_at + 2], b"b\n");
        let read = |c: &DiskCache| {
            let mut got = Vec::new();
            let took = ModeStore::get_with(c, &key, &mut |r, _len| {
                // Read in odd pieces, as a decoder of its own layout would.
                let mut piece = [0u8; 37];
                while let Ok(n @ 1..) = r.read(&mut piece) {
                    got.extend_from_slice(&piece[..n]);
                }
                true
            });
            took.then_some(got)
        };
        assert_eq!(read(&c).as_deref(), Some(&payload[..]));
        assert_eq!(ModeStore::get(&c, &key).as_deref(), Some(&payload[..]));
        assert!(ModeStore::get_with(&c, &key, &mut |_, len| len == 1000));
        assert!(c.take_warnings().is_empty());
        for at in 0..full.len() {
            for flip in [0x01u8, 0x80, 0xff] {
                let mut bad = full.clone();
                bad[at] ^= flip;
                std::fs::write(&path, &bad).unwrap();
                assert_eq!(read(&c), None, "byte {at} ^ {flip:#x}");
                assert_eq!(ModeStore::get(&c, &key), None, "byte {at} ^ {flip:#x}");
                let w = c.take_warnings();
                if at >= payload_at {
                    assert_eq!(w.len(), 2, "byte {at}: {w:?}");
                    assert!(w[0].contains("checksum mismatch"), "{w:?}");
                } else if !build_id.contains(&at) {
                    // Only a changed build id reads as another build's entry (replaced
                    // without a warning); any other change is a corrupt file.
                    assert_eq!(w.len(), 2, "byte {at} ^ {flip:#x}: {w:?}");
                }
            }
        }
        for bad in [&full[..full.len() - 1], &[&full[..], b"x"].concat()[..]] {
            std::fs::write(&path, bad).unwrap();
            assert_eq!(read(&c), None);
            assert_eq!(c.take_warnings().len(), 1);
        }
        std::fs::write(&path, &full).unwrap();
        assert_eq!(read(&c).as_deref(), Some(&payload[..]));
        let _ = std::fs::remove_dir_all(&d);
    }

    /// Two caches on one directory sharing their own entries (`pcsim reproduce`'s study cache
    /// and its store of catenary modes): a modes entry written with room for two entries trims
    /// another command's newer entry, not the study's older one; and the study's trim keeps
    /// the modes entry. Without the sharing the study's entry, the oldest and not the modes
    /// store's own, is the one removed.
    #[test]
    fn caches_sharing_their_own_entries_trim_neither_ones_first() {
        use std::time::{Duration, SystemTime};
        for share in [true, false] {
            let d = temp_dir(if share { "share" } else { "apart" });
            let payload = "x".repeat(1000);
            let other = DiskCache::new(&d, "b");
            other.put("k", "other", &payload);
            let modes = DiskCache::new(&d, "b");
            let study = DiskCache::new(&d, "b");
            let study = if share {
                study.sharing_own_entries_with(&modes)
            } else {
                study
            };
            study.put("k", "mine", &payload);
            let age = |path: &Path, s: u64| {
                let f = std::fs::File::options().append(true).open(path).unwrap();
                f.set_modified(SystemTime::now() - Duration::from_secs(s))
                    .unwrap();
            };
            // The study's entry the oldest, the other command's newer.
            age(&study.path("k", "mine"), 2000);
            age(&other.path("k", "other"), 1000);
            let len = |p: PathBuf| std::fs::metadata(p).unwrap().len();
            let (mine, theirs) = (len(study.path("k", "mine")), len(other.path("k", "other")));
            let key = b"a line's eigen-problem";
            let value = vec![7u8; 900];
            let mode_len = modes.entry_file_len(MODES_KIND, key.len(), value.len());
            // Room for the study's entry and the modes entry, not for the third.
            let max = mine + mode_len + theirs / 2;
            let modes = modes.with_max_bytes(max);
            ModeStore::put(&modes, key, &value);
            let mode_path = modes.path_of(MODES_KIND, key, "bin");
            assert!(mode_path.exists());
            let (kept, gone) = (study.path("k", "mine"), other.path("k", "other"));
            if share {
                assert!(
                    kept.exists() && !gone.exists(),
                    "the study's entry was trimmed"
                );
                // The study's trim keeps the modes entry (its own too).
                let study = study.with_max_bytes(max);
                assert_eq!(study.trim(), 0);
                assert!(kept.exists() && mode_path.exists());
            } else {
                assert!(!kept.exists() && gone.exists());
            }
            let _ = std::fs::remove_dir_all(&d);
        }
    }

    #[test]
    fn trimming_removes_the_least_recently_used_entries_and_nothing_else() {
        use std::time::{Duration, SystemTime};
        let d = temp_dir("trim");
        let c = DiskCache::new(&d, "b");
        let payload = "x".repeat(1000);
        for k in ["a", "b", "c", "d"] {
            c.put("k", k, &payload);
        }
        let size = std::fs::metadata(c.path("k", "a")).unwrap().len();
        // Ages: a oldest, then b, c, d; then a is read, so it becomes the newest.
        let t0 = SystemTime::now() - Duration::from_secs(1000);
        for (i, k) in ["a", "b", "c", "d"].iter().enumerate() {
            let f = std::fs::File::options()
                .append(true)
                .open(c.path("k", k))
                .unwrap();
            f.set_modified(t0 + Duration::from_secs(10 * i as u64))
                .unwrap();
        }
        assert!(c.get("k", "a").is_some());
        // A user's file and a fresh and an old temporary file in the directory.
        std::fs::write(d.join("notes.txt"), "mine").unwrap();
        std::fs::write(d.join(".tmp-1-1"), "fresh").unwrap();
        let old = d.join(".tmp-1-2");
        std::fs::write(&old, "old").unwrap();
        let f = std::fs::File::options().append(true).open(&old).unwrap();
        f.set_modified(SystemTime::now() - Duration::from_secs(7200))
            .unwrap();
        // Room for two entries: b and c (the least recently used) go, and the old temporary.
        let small = DiskCache::new(&d, "b").with_max_bytes(2 * size + size / 2);
        assert_eq!(small.trim(), 3);
        let left = |k: &str| c.path("k", k).exists();
        assert!(left("a") && left("d") && !left("b") && !left("c"));
        assert!(d.join("notes.txt").exists() && d.join(".tmp-1-1").exists() && !old.exists());
        // Within its size, nothing more goes.
        assert_eq!(small.trim(), 0);
        // A size of 0 empties the cache of its entries only.
        assert_eq!(DiskCache::new(&d, "b").with_max_bytes(0).trim(), 2);
        assert!(d.join("notes.txt").exists());
        assert!(!is_entry_name("notes.txt") && !is_entry_name("k-0123.txt"));
        assert!(is_entry_name("learned-maps-0123456789abcdef.txt"));
        let _ = std::fs::remove_dir_all(&d);
    }

    /// A user's files whose names look like the cache's (an entry's name, a name beginning
    /// `.tmp-`) are neither trimmed, nor cleared, nor listed; the cache's own files are.
    #[test]
    fn files_named_like_the_caches_are_left_alone() {
        use std::time::{Duration, SystemTime};
        let d = temp_dir("lookalike");
        std::fs::create_dir_all(&d).unwrap();
        let two_hours_old = |p: &std::path::Path, text: &str| {
            std::fs::write(p, text).unwrap();
            let f = std::fs::File::options().append(true).open(p).unwrap();
            f.set_modified(SystemTime::now() - Duration::from_secs(7200))
                .unwrap();
        };
        let mine = [
            d.join("notes-0123456789abcdef.txt"),
            d.join("photo-0123456789abcdef.bin"),
            d.join(".tmp-notes"),
        ];
        for p in &mine {
            two_hours_old(p, "mine");
        }
        let killed = d.join(".tmp-12-3");
        let c = DiskCache::new(&d, "b");
        for round in 0..2 {
            two_hours_old(&killed, "pcsim cache 1\nbuild b\n");
            c.put("k", "key", "payload");
            let (kinds, tmp) = c.usage().unwrap();
            assert_eq!(kinds.len(), 1, "{kinds:?}");
            assert_eq!((kinds[0].kind.as_str(), kinds[0].entries), ("k", 1));
            assert_eq!(tmp.0, 1);
            if round == 0 {
                assert_eq!(c.clear().unwrap().0, 2);
            } else {
                assert_eq!(DiskCache::new(&d, "b").with_max_bytes(0).trim(), 2);
            }
            assert!(!killed.exists() && !c.path("k", "key").exists());
            for p in &mine {
                assert_eq!(std::fs::read_to_string(p).unwrap(), "mine", "{p:?}");
            }
        }
        let _ = std::fs::remove_dir_all(&d);
    }

    /// A cache directory that cannot be made (its parent is a file): every entry is computed,
    /// and the command hears of it once, not once per entry read and once per entry written.
    #[test]
    fn an_unusable_directory_is_one_warning() {
        let d = temp_dir("unusable");
        std::fs::create_dir_all(&d).unwrap();
        let file = d.join("a-file");
        std::fs::write(&file, "not a directory").unwrap();
        let c = DiskCache::new(file.join("cache"), "b");
        for k in ["1", "2", "3"] {
            assert_eq!(c.get("k", k), None);
            c.put("k", k, "payload");
        }
        assert_eq!((c.counts(), c.unwritten()), ((0, 3, 0), 3));
        let w = c.take_warnings();
        assert_eq!(w.len(), 1, "{w:?}");
        // Said of any command (a run, a sweep), not of a study only.
        assert!(
            w[0].contains("not written")
                && w[0].contains("3 entries")
                && w[0].contains("the results are those computed without a cache")
                && !w[0].contains("study"),
            "{w:?}"
        );
        assert_eq!(c.trim(), 0);
        assert!(c.take_warnings().is_empty());
        let _ = std::fs::remove_dir_all(&d);
    }

    /// Two commands trimming one cache at once: the entry the other removed first is no
    /// failure (no warning), one that cannot be removed is.
    #[test]
    fn an_entry_removed_meanwhile_is_no_failure() {
        let d = temp_dir("removed");
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("k-0123456789abcdef.txt");
        std::fs::write(&p, "x").unwrap();
        assert!(remove_entry(&p).unwrap());
        assert!(!remove_entry(&p).unwrap());
        std::fs::create_dir_all(&p).unwrap();
        assert!(remove_entry(&p).is_err());
        let _ = std::fs::remove_dir_all(&d);
    }

    /// A modes entry larger than the cache's size is not written; one within it is.
    #[test]
    fn a_modes_entry_larger_than_the_cache_is_not_written() {
        let d = temp_dir("large");
        let c = DiskCache::new(&d, "b").with_max_bytes(1000);
        let store: &dyn ModeStore = &c;
        store.put(b"big", &[7; 1000]);
        assert_eq!(store.get(b"big"), None);
        store.put(b"small", &[7; 100]);
        assert_eq!(store.get(b"small").as_deref(), Some(&[7u8; 100][..]));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn the_hash_separates_near_texts() {
        // The build id is hash64 of the file, read a buffer at a time.
        let d = temp_dir("build-id");
        std::fs::create_dir_all(&d).unwrap();
        for len in [0usize, 7, 8, 65535, 65536, 65537, 200_003] {
            let bytes: Vec<u8> = (0..len).map(|i| (i * 31 + len) as u8).collect();
            let f = d.join("exe");
            std::fs::write(&f, &bytes).unwrap();
            assert_eq!(
                build_id_of("p", &f).unwrap(),
                format!("p {len} bytes hash {:016x}", hash64(&bytes))
            );
        }
        let _ = std::fs::remove_dir_all(&d);
        let a = hash64(b"abcdefgh");
        assert_ne!(a, hash64(b"abcdefgi"));
        assert_ne!(a, hash64(b"abcdefgh\0"));
        assert_ne!(hash64(b""), hash64(b"\0"));
    }
}
