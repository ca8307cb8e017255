//! Keeping the modes of a catenary between programs: a store of eigen-solutions.
//!
//! The eigen-solve ([`banded`](super::banded)) is the costliest part of building a catenary, and
//! a pure function of its inputs: the assembled stiffness and mass bands, the number of modes,
//! the zero rows appended, and the solver options (inverse-iteration solves, the Löwdin pass, the
//! start spectrum of a warm-started window solve). A [`ModeStore`] lets the caller keep its
//! result: the key ([`solve_key`]) is those inputs themselves, bit for bit, and the beam's
//! numbering of its degrees of freedom, so no other line, mesh or solver setting can ever meet
//! another problem's modes; the value is the eigenvalues, the mode rows and the static
//! correction computed from them (the residual flexibility, which depends on the same inputs),
//! as the bits of each `f64`, so a loaded model is the computed one to the bit. This crate has no file-system policy: where and how the bytes are kept (and which
//! program build may read them) is the store's business.

use super::banded::{EigenRows, SolveOptions, SymBand};
use std::io::Read;

/// A store of bytes by key bytes, supplied by the caller of [`super::Catenary::try_new_with`].
///
/// `get` returns the value last `put` under exactly this key, or `None`; a store may forget
/// anything at any time. A store that cannot write says so its own way: `put` never fails the
/// model build.
pub trait ModeStore: Send + Sync {
    /// The value kept under `key`, if any.
    fn get(&self, key: &[u8]) -> Option<Vec<u8>>;
    /// Keeps `value` under `key`.
    fn put(&self, key: &[u8], value: &[u8]);
    /// The value kept under `key` handed to `read` as a reader of its bytes and their count,
    /// so that it can be read straight into its final storage; `true` when there was one,
    /// `read` took it (returned `true`) and the store found it intact once read (a store that
    /// checks its values after reading them returns `false` for one that fails the check, and
    /// the caller drops what `read` made of it). The default reads [`ModeStore::get`]'s bytes.
    fn get_with(&self, key: &[u8], read: &mut dyn FnMut(&mut dyn Read, u64) -> bool) -> bool {
        match self.get(key) {
            Some(v) => read(&mut v.as_slice(), v.len() as u64),
            None => false,
        }
    }
}

/// The version of the key and value layout (a change of layout misses every old entry).
const LAYOUT: &[u8] = b"pcs-model modal model 1\n";

/// The key of the eigen-problem `K φ = λ M φ` for `count` modes with `extra_rows` zero rows and
/// the options `opt` (every input of
/// [`lowest_eigenpairs_rows_with`](super::banded::lowest_eigenpairs_rows_with), as bytes: the
/// bands' order, bandwidth and every stored entry as the bits of its `f64`), followed by
/// `more`, whatever else the stored value depends on (a beam's: its degree-of-freedom
/// numbering).
pub fn solve_key(
    k: &SymBand,
    m: &SymBand,
    count: usize,
    extra_rows: usize,
    opt: &SolveOptions,
    more: &[u64],
) -> Vec<u8> {
    let (kd, md) = (k.raw(), m.raw());
    let near = opt.near.unwrap_or(&[]);
    let head = [
        count,
        extra_rows,
        opt.single_solves,
        opt.lowdin as usize,
        opt.near.is_some() as usize,
        near.len(),
        k.order(),
        k.bandwidth(),
        m.order(),
        m.bandwidth(),
    ];
    let mut key = Vec::with_capacity(
        LAYOUT.len() + 8 * (head.len() + 1 + more.len() + near.len() + kd.len() + md.len()),
    );
    key.extend_from_slice(LAYOUT);
    key.extend(head.iter().flat_map(|&v| (v as u64).to_le_bytes()));
    key.extend_from_slice(&(more.len() as u64).to_le_bytes());
    key.extend(more.iter().flat_map(|v| v.to_le_bytes()));
    for v in [near, kd, md] {
        put_bits(&mut key, v);
    }
    key
}

/// Appends the bits of `values` to `out`, little-endian.
fn put_bits(out: &mut Vec<u8>, values: &[f64]) {
    let start = out.len();
    out.resize(start + 8 * values.len(), 0);
    for (c, x) in out[start..].chunks_exact_mut(8).zip(values) {
        c.copy_from_slice(&x.to_bits().to_le_bytes());
    }
}

/// The bytes of a modal model: the mode count, the row count and the residual's length, then
/// the eigenvalues, the rows (component-major, as [`EigenRows`]) and the residual flexibility.
pub fn encode_model(values: &[f64], rows: &[f64], residual: &[f64]) -> Vec<u8> {
    let n = values.len() + rows.len() + residual.len();
    let mut v = Vec::with_capacity(8 * (3 + n));
    for len in [values.len(), rows.len(), residual.len()] {
        v.extend_from_slice(&(len as u64).to_le_bytes());
    }
    for part in [values, rows, residual] {
        put_bits(&mut v, part);
    }
    v
}

/// The modal model in `bytes` (eigen-solution, residual) if it has the shape a beam of order
/// `n` with `extra_rows` zero rows and a residual of `residual_len` values has; `None`
/// otherwise.
pub fn decode_model(
    bytes: &[u8],
    n: usize,
    extra_rows: usize,
    residual_len: usize,
) -> Option<(EigenRows, Vec<f64>)> {
    read_model(
        &mut &bytes[..],
        bytes.len() as u64,
        n,
        extra_rows,
        residual_len,
    )
}

/// The modal model kept in `store` under `key` ([`decode_model`]'s shape check), read straight
/// into its vectors ([`ModeStore::get_with`]); `None` when the store has none of this shape or
/// the value it had failed the store's check.
pub fn get_model(
    store: &dyn ModeStore,
    key: &[u8],
    n: usize,
    extra_rows: usize,
    residual_len: usize,
) -> Option<(EigenRows, Vec<f64>)> {
    let mut model = None;
    let ok = store.get_with(key, &mut |r, len| {
        model = read_model(r, len, n, extra_rows, residual_len);
        model.is_some()
    });
    model.filter(|_| ok)
}

/// [`decode_model`] of the `len` bytes `r` gives: the three lengths, then each part read
/// straight into its vector (no buffer of the bytes, no pass converting them).
fn read_model(
    r: &mut dyn Read,
    len: u64,
    n: usize,
    extra_rows: usize,
    residual_len: usize,
) -> Option<(EigenRows, Vec<f64>)> {
    let head = read_f64s(r, 3)?;
    let mut lens = head.iter().map(|x| usize::try_from(x.to_bits()).ok());
    let (nm, nr, nres) = (lens.next()??, lens.next()??, lens.next()??);
    let words = 3usize.checked_add(nm)?.checked_add(nr)?.checked_add(nres)?;
    if nr != (n + extra_rows).checked_mul(nm)?
        || nres != residual_len
        || len != (words as u64).checked_mul(8)?
    {
        return None;
    }
    let values = read_f64s(r, nm)?;
    let rows = read_f64s(r, nr)?;
    let residual = read_f64s(r, nres)?;
    Some((EigenRows { values, rows }, residual))
}

/// `count` values read from `r` as the little-endian bits of each `f64`, into a vector of
/// their own (its memory, fresh from the allocator, is not written twice: the bytes are read
/// into it as they come).
fn read_f64s(r: &mut dyn Read, count: usize) -> Option<Vec<f64>> {
    let mut v = vec![0.0f64; count];
    // SAFETY: the bytes of `v`'s initialised `f64`s, as long as `v` lives, borrowed mutably
    // once; every bit pattern is a valid `f64` and `u8` has no alignment requirement.
    let bytes = unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr().cast::<u8>(), 8 * v.len()) };
    r.read_exact(bytes).ok()?;
    if cfg!(target_endian = "big") {
        for x in &mut v {
            *x = f64::from_bits(u64::from_le(x.to_bits()));
        }
    }
    Some(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catenary::banded::lowest_eigenpairs_rows_with;
    use std::collections::HashMap;
    use std::sync::Mutex;

    #[derive(Default)]
    struct Memory(Mutex<HashMap<Vec<u8>, Vec<u8>>>, Mutex<(usize, usize)>);

    impl ModeStore for Memory {
        fn get(&self, key: &[u8]) -> Option<Vec<u8>> {
            let v = self.0.lock().unwrap().get(key).cloned();
            let mut c = self.1.lock().unwrap();
            if v.is_some() {
                c.0 += 1;
            }
            v
        }
        fn put(&self, key: &[u8], value: &[u8]) {
            self.1.lock().unwrap().1 += 1;
            self.0.lock().unwrap().insert(key.to_vec(), value.to_vec());
        }
    }

    /// A spring–mass chain: K tridiagonal (2, −1) times `stiff`, M the identity.
    fn chain(n: usize, stiff: f64) -> (SymBand, SymBand) {
        let (mut k, mut m) = (SymBand::zeros(n, 1), SymBand::zeros(n, 1));
        for i in 0..n {
            k.add(i, i, 2.0 * stiff);
            m.add(i, i, 1.0);
            if i > 0 {
                k.add(i, i - 1, -stiff);
            }
        }
        (k, m)
    }

    fn bits(e: &EigenRows) -> Vec<u64> {
        e.values
            .iter()
            .chain(&e.rows)
            .map(|x| x.to_bits())
            .collect()
    }

    #[test]
    fn a_model_round_trips_to_the_bit_and_each_input_is_in_the_key() {
        let (k, m) = chain(40, 3.0);
        let opt = SolveOptions::default();
        let e = lowest_eigenpairs_rows_with(&k, &m, 6, 1, &opt);
        // The chain's eigenvalues are 2·3·(1 − cos(jπ/41)): the solve is the real one.
        for (j, l) in e.values.iter().enumerate() {
            let exact = 6.0 * (1.0 - (std::f64::consts::PI * (j + 1) as f64 / 41.0).cos());
            assert!((l - exact).abs() < 1e-9 * exact, "{l} {exact}");
        }
        let residual = [-0.0, 5e-324, f64::NAN, 1.5];
        let b = encode_model(&e.values, &e.rows, &residual);
        let (d, r) = decode_model(&b, 40, 1, 4).unwrap();
        assert_eq!(bits(&d), bits(&e));
        assert_eq!(
            r.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            residual.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        // Any other input is another key: one stiffness bit, the count, the zero rows, the
        // options, the start spectrum, the numbering, K and M swapped.
        let (k2, _) = chain(40, f64::from_bits(3.0f64.to_bits() + 1));
        let near = [1.0, 2.0];
        let key = solve_key(&k, &m, 6, 1, &opt, &[1, 2]);
        let mut others = vec![
            solve_key(&k2, &m, 6, 1, &opt, &[1, 2]),
            solve_key(&k, &m, 7, 1, &opt, &[1, 2]),
            solve_key(&k, &m, 6, 0, &opt, &[1, 2]),
            solve_key(&k, &m, 6, 1, &opt, &[1, 3]),
            solve_key(&k, &m, 6, 1, &opt, &[1]),
            solve_key(&m, &k, 6, 1, &opt, &[1, 2]),
        ];
        let options = [
            SolveOptions {
                lowdin: false,
                ..opt
            },
            SolveOptions {
                single_solves: 1,
                ..opt
            },
            SolveOptions {
                near: Some(&near),
                ..opt
            },
        ];
        others.extend(options.iter().map(|o| solve_key(&k, &m, 6, 1, o, &[1, 2])));
        for (i, o) in others.iter().enumerate() {
            assert_ne!(*o, key, "key {i}");
        }
    }

    #[test]
    fn a_value_of_the_wrong_shape_is_not_used() {
        let (k, m) = chain(20, 1.0);
        let e = lowest_eigenpairs_rows_with(&k, &m, 4, 1, &SolveOptions::default());
        let b = encode_model(&e.values, &e.rows, &[1.0; 16]);
        assert!(decode_model(&b, 20, 1, 16).is_some());
        assert!(decode_model(&b, 21, 1, 16).is_none());
        assert!(decode_model(&b, 20, 0, 16).is_none());
        assert!(decode_model(&b, 20, 1, 15).is_none());
        assert!(decode_model(&b[..b.len() - 8], 20, 1, 16).is_none());
        assert!(decode_model(&b[..b.len() - 1], 20, 1, 16).is_none());
        assert!(decode_model(b"garbage!", 20, 1, 16).is_none());
    }

    /// A catenary built through a store is the one built without, to the bit, cold and warm:
    /// one beam, and a sectioned line whose window models are solved (warm-started) or
    /// reflected.
    #[test]
    fn a_catenary_through_a_store_is_the_computed_one() {
        use crate::catenary::sections::SectionParams;
        use crate::catenary::{test_params, Catenary, ModeSelection};
        let one = test_params(6, 8, ModeSelection::CutoffHz(80.0));
        let sectioned = crate::catenary::CatenaryParams {
            sections: SectionParams::every(30, 6, 1, 1),
            ..test_params(30, 6, ModeSelection::CutoffHz(60.0))
        };
        let shapes = |c: &Catenary| -> Vec<u64> {
            let models = if c.is_sectioned() {
                c.window_models().iter().map(|m| &**m).collect()
            } else {
                vec![c]
            };
            // The model as the loop evaluates it: every mode's shape and the static
            // correction at points along each model, and the frequencies.
            let mut v: Vec<u64> = Vec::new();
            for m in models {
                let mut phi = vec![0.0; m.modes()];
                for i in 0..25 {
                    let x = m.length_m() * i as f64 / 24.0;
                    m.mode_shapes_at(x, &mut phi);
                    v.extend(phi.iter().map(|p| p.to_bits()));
                    v.push(m.static_compliance(x).to_bits());
                }
                v.extend(m.frequencies_hz().iter().map(|f| f.to_bits()));
            }
            v
        };
        for p in [one, sectioned] {
            let store = Memory::default();
            let plain = shapes(&Catenary::try_new(p.clone()).unwrap());
            let cold = shapes(&Catenary::try_new_with(p.clone(), Some(&store)).unwrap());
            let puts = store.1.lock().unwrap().1;
            assert!(puts >= 1);
            let warm = shapes(&Catenary::try_new_with(p.clone(), Some(&store)).unwrap());
            assert_eq!(cold, plain);
            assert_eq!(warm, plain);
            // Warm: every solve read from the store, none computed again.
            assert_eq!(*store.1.lock().unwrap(), (puts, puts));
        }
    }
}
