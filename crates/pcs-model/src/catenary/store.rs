//! Keeping the modes of a catenary between programs: a store of eigen-solutions.
//!
//! The eigen-solve ([`banded`](super::banded)) is the costliest part of building a catenary, and
//! a pure function of its inputs: the assembled stiffness and mass bands, the number of modes,
//! the zero rows appended, and the solver options (inverse-iteration solves, the Löwdin pass, the
//! start spectrum of a warm-started window solve). A [`ModeStore`] lets the caller keep its
//! result: the key ([`solve_key`]) is those inputs themselves, bit for bit, so no other line,
//! mesh or solver setting can ever meet another problem's modes; the value is the eigenvalues
//! and the mode rows as the bits of each `f64`, so a loaded model is the computed one to the
//! bit. This crate has no file-system policy: where and how the bytes are kept (and which
//! program build may read them) is the store's business.

use super::banded::{lowest_eigenpairs_rows_with, EigenRows, SolveOptions, SymBand};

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
}

/// The version of the key and value layout (a change of layout misses every old entry).
const LAYOUT: &[u8] = b"pcs-model eigen-solution 1\n";

/// The key of the eigen-problem `K φ = λ M φ` for `count` modes with `extra_rows` zero rows and
/// the options `opt`: every input of [`lowest_eigenpairs_rows_with`], as bytes (the bands'
/// order, bandwidth and every stored entry as the bits of its `f64`).
pub fn solve_key(
    k: &SymBand,
    m: &SymBand,
    count: usize,
    extra_rows: usize,
    opt: &SolveOptions,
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
    let mut key =
        Vec::with_capacity(LAYOUT.len() + 8 * (head.len() + near.len() + kd.len() + md.len()));
    key.extend_from_slice(LAYOUT);
    key.extend(head.iter().flat_map(|&v| (v as u64).to_le_bytes()));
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

/// The bytes of a solution: the mode count, the row count, then the eigenvalues and the rows.
pub fn encode_solution(e: &EigenRows) -> Vec<u8> {
    let mut v = Vec::with_capacity(16 + 8 * (e.values.len() + e.rows.len()));
    v.extend_from_slice(&(e.values.len() as u64).to_le_bytes());
    v.extend_from_slice(&(e.rows.len() as u64).to_le_bytes());
    put_bits(&mut v, &e.values);
    put_bits(&mut v, &e.rows);
    v
}

/// The solution in `bytes` if it has the shape a problem of order `n` with `extra_rows` zero rows
/// has (`n + extra_rows` rows of one value per mode); `None` otherwise.
pub fn decode_solution(bytes: &[u8], n: usize, extra_rows: usize) -> Option<EigenRows> {
    let mut words = bytes
        .chunks_exact(8)
        .map(|c| u64::from_le_bytes(c.try_into().expect("chunks of 8 bytes")));
    if bytes.len() % 8 != 0 {
        return None;
    }
    let nm = usize::try_from(words.next()?).ok()?;
    let nr = usize::try_from(words.next()?).ok()?;
    if nr != (n + extra_rows).checked_mul(nm)? || bytes.len() != 8 * (2 + nm + nr) {
        return None;
    }
    let values: Vec<f64> = words.by_ref().take(nm).map(f64::from_bits).collect();
    let rows: Vec<f64> = words.map(f64::from_bits).collect();
    Some(EigenRows { values, rows })
}

/// [`lowest_eigenpairs_rows_with`] through `store`: the kept solution of this very problem when
/// the store has one that reads, else the solve, then kept. The same bits either way.
pub fn lowest_eigenpairs_rows_stored(
    store: Option<&dyn ModeStore>,
    k: &SymBand,
    m: &SymBand,
    count: usize,
    extra_rows: usize,
    opt: &SolveOptions,
) -> EigenRows {
    let Some(store) = store else {
        return lowest_eigenpairs_rows_with(k, m, count, extra_rows, opt);
    };
    let key = solve_key(k, m, count, extra_rows, opt);
    if let Some(e) = store
        .get(&key)
        .and_then(|b| decode_solution(&b, k.order(), extra_rows))
    {
        return e;
    }
    let e = lowest_eigenpairs_rows_with(k, m, count, extra_rows, opt);
    store.put(&key, &encode_solution(&e));
    e
}

#[cfg(test)]
mod tests {
    use super::*;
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
    fn a_stored_solution_is_the_solve_to_the_bit_and_only_for_its_problem() {
        let store = Memory::default();
        let (k, m) = chain(40, 3.0);
        let opt = SolveOptions::default();
        let solved = lowest_eigenpairs_rows_with(&k, &m, 6, 1, &opt);
        // The chain's eigenvalues are 2·3·(1 − cos(jπ/41)): the solve is the real one.
        for (j, l) in solved.values.iter().enumerate() {
            let exact = 6.0 * (1.0 - (std::f64::consts::PI * (j + 1) as f64 / 41.0).cos());
            assert!((l - exact).abs() < 1e-9 * exact, "{l} {exact}");
        }
        let s: Option<&dyn ModeStore> = Some(&store);
        let cold = lowest_eigenpairs_rows_stored(s, &k, &m, 6, 1, &opt);
        let warm = lowest_eigenpairs_rows_stored(s, &k, &m, 6, 1, &opt);
        assert_eq!(bits(&cold), bits(&solved));
        assert_eq!(bits(&warm), bits(&solved));
        assert_eq!(*store.1.lock().unwrap(), (1, 1));
        // Any other input is another key: one stiffness bit, the count, the options, the start.
        let (k2, _) = chain(40, f64::from_bits(3.0f64.to_bits() + 1));
        let near = [1.0, 2.0];
        let others = [
            solve_key(&k2, &m, 6, 1, &opt),
            solve_key(&k, &m, 7, 1, &opt),
            solve_key(&k, &m, 6, 0, &opt),
            solve_key(
                &k,
                &m,
                6,
                1,
                &SolveOptions {
                    lowdin: false,
                    ..opt
                },
            ),
            solve_key(
                &k,
                &m,
                6,
                1,
                &SolveOptions {
                    single_solves: 1,
                    ..opt
                },
            ),
            solve_key(
                &k,
                &m,
                6,
                1,
                &SolveOptions {
                    near: Some(&near),
                    ..opt
                },
            ),
            solve_key(&m, &k, 6, 1, &opt),
        ];
        let key = solve_key(&k, &m, 6, 1, &opt);
        for (i, o) in others.iter().enumerate() {
            assert_ne!(*o, key, "key {i}");
        }
    }

    #[test]
    fn a_value_of_the_wrong_shape_is_not_used() {
        let (k, m) = chain(20, 1.0);
        let e = lowest_eigenpairs_rows_with(&k, &m, 4, 1, &SolveOptions::default());
        let b = encode_solution(&e);
        assert!(decode_solution(&b, 20, 1).is_some());
        assert!(decode_solution(&b, 21, 1).is_none());
        assert!(decode_solution(&b, 20, 0).is_none());
        assert!(decode_solution(&b[..b.len() - 8], 20, 1).is_none());
        assert!(decode_solution(&b[..b.len() - 1], 20, 1).is_none());
        // A store holding garbage under the key: the solve, the same bits.
        let store = Memory::default();
        let opt = SolveOptions::default();
        store.put(&solve_key(&k, &m, 4, 1, &opt), b"garbage!");
        let got = lowest_eigenpairs_rows_stored(Some(&store), &k, &m, 4, 1, &opt);
        assert_eq!(bits(&got), bits(&e));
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
            let mut v = Vec::new();
            for m in models {
                v.extend(m.frequencies_hz().iter().map(|x| x.to_bits()));
                v.extend(m.damping_ratios().iter().map(|x| x.to_bits()));
                for n in 0..m.modes() {
                    v.extend(m.mode_vector(n).iter().map(|x| x.to_bits()));
                }
                v.push(m.static_compliance(3.3).to_bits());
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
