//! The catenary's per-step modal kernel: one pass over the retained modes per time step.
//!
//! A step of the modal state is, for every mode `m` (coefficients of [`CoeffBlock`]):
//! * *commit* the force of the previous step: `f₀ = φ_old F_old`, `q = qp + g1q f₀`,
//!   `q̇ = vp + g1v f₀`;
//! * *predict* at the new contact point: `φ = n·(wi, ti, wj, tj)`, the free response
//!   `qp = p11 q + p12 q̇ + g0q f₀`, `vp = p21 q + p22 q̇ + g0v f₀`, and the sums that make the
//!   wire height affine in the unknown force, `y = Σ φ qp`, `g = Σ φ² g1q` (with contact damping
//!   also `r = Σ (φ vp + c φ' qp)`, `gr = Σ (φ² g1v + c φ' φ g1q)`).
//!
//! The commit of step k needs the force of step k, which is solved only after the prediction of
//! step k, so a plain implementation makes two passes per step. Here the commit is deferred and
//! done in the same pass as the next prediction, and the committed `q`, `q̇`, `f₀` are never
//! stored: the state between steps is the last free response and shapes ([`FreeBlock`]) and the
//! force (see `super::CatenaryState`). Each step reads the coefficients (64 bytes per mode), the
//! four mode-shape rows (32 bytes) and the free state (24 bytes), and writes the free state back
//! in place.
//!
//! **Layout.** Coefficients and free state are kept in blocks of four modes, each quantity as four
//! adjacent values, so that four modes are one aligned 256-bit load per quantity.
//!
//! **Same bits.** Every mode does the same IEEE operations in the same order as the plain
//! one-mode-at-a-time two-pass loop: no fused multiply–add, no reassociation. Each of the sums
//! (`y`, `g`, and with contact damping `r`, `gr`) is four partial sums by mode index modulo 4,
//! which are exactly the four lanes of a vector accumulator, added as `(s0 + s1) + (s2 + s3)` at
//! the end; so no add waits for the previous mode's (the damped sums were serial in mode order
//! before, one add latency per mode; the partial sums differ from those in the last bits only,
//! see the tests). The last, partial block is
//! computed zero-padded; its padding lanes hold exact zeros, which leave every sum unchanged (a
//! sum that starts at +0 is never −0, so adding ±0 to it is exact). The kernel has a scalar build
//! (the reference, any CPU) and an AVX2 build written with explicit 256-bit multiplies and adds,
//! chosen at run time by `is_x86_feature_detected!`; both give the same bits (tested below), so
//! results do not depend on the machine.

/// Modes per block (one 256-bit register of `f64`).
pub(crate) const LANES: usize = 4;
pub(crate) type Lane = [f64; LANES];

/// The transition coefficients of four consecutive modes (see `Catenary::integrator`):
/// `q⁺ = p11 q + p12 q̇ + g0q f₀ + g1q f₁`, `q̇⁺ = p21 q + p22 q̇ + g0v f₀ + g1v f₁`, with the
/// modal forces `f₀`, `f₁` at the start and the end of the step (first-order hold). The padding
/// lanes of the last block are zeros.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct CoeffBlock {
    pub p11: Lane,
    pub p12: Lane,
    pub p21: Lane,
    pub p22: Lane,
    pub g0q: Lane,
    pub g0v: Lane,
    pub g1q: Lane,
    pub g1v: Lane,
}

/// The free response of four modes at the end of the last predicted step (`qp`, `vp`: the modal
/// displacement and velocity if the end-of-step force were zero) and their shapes at the contact
/// point (`phi`). The padding lanes of the last block stay zero.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct FreeBlock {
    pub qp: Lane,
    pub vp: Lane,
    pub phi: Lane,
}

/// The four rows of the mode matrix that give the mode shapes inside one element: displacement
/// and slope at its left node (`wi`, `ti`) and right node (`wj`, `tj`), one value per mode.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rows<'a> {
    pub wi: &'a [f64],
    pub ti: &'a [f64],
    pub wj: &'a [f64],
    pub tj: &'a [f64],
}

/// Where the pass reads the state at the start of the step.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Start<'a> {
    /// Given explicitly: modal displacements, velocities and forces, one value per mode.
    Explicit {
        q: &'a [f64],
        v: &'a [f64],
        fp: &'a [f64],
    },
    /// Implicit in the free blocks and the force `f` (N) of the previous step, not yet applied.
    Implicit { f: f64 },
}

/// What the pass computes besides the free state: the shape-function weights at the contact
/// point, and with contact damping their slopes and the train speed.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Contact {
    pub n: [f64; 4],
    /// `(d, speed)`: slope weights (1/m) and speed (m/s); `None` without contact damping.
    pub rate: Option<([f64; 4], f64)>,
}

/// Checks the lengths the pass relies on; returns the number of modes.
fn check(c: &[CoeffBlock], rows: &Rows<'_>, start: &Start<'_>, free: &[FreeBlock]) -> usize {
    let nm = rows.wi.len();
    let nb = nm.div_ceil(LANES);
    assert!(
        c.len() == nb && free.len() == nb,
        "modal kernel: block count"
    );
    assert!(
        rows.ti.len() == nm && rows.wj.len() == nm && rows.tj.len() == nm,
        "modal kernel: mode-shape rows"
    );
    if let Start::Explicit { q, v, fp } = start {
        assert!(
            q.len() == nm && v.len() == nm && fp.len() == nm,
            "modal kernel: state length"
        );
    }
    nm
}

/// The step's pass over the modes (see the module documentation): applies the start state,
/// writes the new free state and shapes into `free`, and returns `[y, g, r, gr]` (`r = gr = 0`
/// without contact damping).
#[inline]
pub(crate) fn predict(
    c: &[CoeffBlock],
    rows: &Rows<'_>,
    at: &Contact,
    start: Start<'_>,
    free: &mut [FreeBlock],
) -> [f64; 4] {
    let nm = check(c, rows, &start, free);
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above) and `check` has verified every
            // length the AVX2 pass indexes by.
            return unsafe { avx2::predict(c, rows, at, start, free, nm) };
        }
    }
    scalar::predict(c, rows, at, start, free, nm)
}

/// `Σ_m w_m q_m` for the modal displacements `q` of the state at the start of the step (a mode
/// shape row `w` gives the displacement at a node), in four partial sums by mode index modulo 4,
/// added as `(s0 + s1) + (s2 + s3)`. `c` are the coefficients the implicit state was committed
/// with.
#[inline]
pub(crate) fn node_sum(w: &[f64], c: &[CoeffBlock], start: Start<'_>, free: &[FreeBlock]) -> f64 {
    let nm = w.len();
    let nb = nm.div_ceil(LANES);
    match start {
        Start::Explicit { q, .. } => assert_eq!(q.len(), nm, "node sum: state length"),
        Start::Implicit { .. } => {
            assert!(c.len() == nb && free.len() == nb, "node sum: block count")
        }
    }
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above), lengths checked above.
            return unsafe { avx2::node_sum(w, c, start, free, nm) };
        }
    }
    scalar::node_sum(w, c, start, free, nm)
}

/// The start-of-step state of mode `m`: `(q, q̇, f₀)`, from the free block and force `f` of an
/// implicit state. The operations are those of the commit pass.
#[inline(always)]
pub(crate) fn committed(c: &[CoeffBlock], free: &[FreeBlock], f: f64, m: usize) -> [f64; 3] {
    let (b, l) = (m / LANES, m % LANES);
    let (cb, fb) = (&c[b], &free[b]);
    let fm = fb.phi[l] * f;
    [fb.qp[l] + cb.g1q[l] * fm, fb.vp[l] + cb.g1v[l] * fm, fm]
}

/// The reference build: one mode at a time, the operations of the original two-pass loop.
pub(crate) mod scalar {
    use super::*;

    pub(crate) fn predict(
        c: &[CoeffBlock],
        rows: &Rows<'_>,
        at: &Contact,
        start: Start<'_>,
        free: &mut [FreeBlock],
        nm: usize,
    ) -> [f64; 4] {
        let n = at.n;
        // Four partial sums of each quantity, by mode index modulo 4 (the AVX2 build's lanes).
        let mut sums = [[0.0f64; LANES]; 4];
        for m in 0..nm {
            let (b, l) = (m / LANES, m % LANES);
            let [q, v, fm] = match start {
                Start::Explicit { q, v, fp } => [q[m], v[m], fp[m]],
                Start::Implicit { f } => committed(c, free, f, m),
            };
            let cb = &c[b];
            let (wi, ti, wj, tj) = (rows.wi[m], rows.ti[m], rows.wj[m], rows.tj[m]);
            let phi = n[0] * wi + n[1] * ti + n[2] * wj + n[3] * tj;
            let qp = cb.p11[l] * q + cb.p12[l] * v + cb.g0q[l] * fm;
            let vp = cb.p21[l] * q + cb.p22[l] * v + cb.g0v[l] * fm;
            let fb = &mut free[b];
            fb.phi[l] = phi;
            fb.qp[l] = qp;
            fb.vp[l] = vp;
            let j = m & 3;
            sums[0][j] += phi * qp;
            sums[1][j] += phi * phi * cb.g1q[l];
            if let Some((d, speed)) = at.rate {
                let dphi = d[0] * wi + d[1] * ti + d[2] * wj + d[3] * tj;
                sums[2][j] += phi * vp + speed * dphi * qp;
                sums[3][j] += phi * phi * cb.g1v[l] + speed * dphi * phi * cb.g1q[l];
            }
        }
        sums.map(|s| (s[0] + s[1]) + (s[2] + s[3]))
    }

    pub(crate) fn node_sum(
        w: &[f64],
        c: &[CoeffBlock],
        start: Start<'_>,
        free: &[FreeBlock],
        nm: usize,
    ) -> f64 {
        let mut acc = [0.0f64; 4];
        for m in 0..nm {
            let q = match start {
                Start::Explicit { q, .. } => q[m],
                Start::Implicit { f } => committed(c, free, f, m)[0],
            };
            acc[m & 3] += w[m] * q;
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3])
    }
}

/// The AVX2 build: four modes per 256-bit register, explicit multiplies and adds in the order of
/// the reference build (never fused).
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::*;
    use std::arch::x86_64::*;

    /// Four values of `s` from `i` on; in the last, partial block (`TAIL`) the values past the
    /// end of `s` are zeros. Without `TAIL` the caller guarantees `i + 4 <= s.len()`.
    #[inline(always)]
    unsafe fn load<const TAIL: bool>(s: &[f64], i: usize) -> __m256d {
        if TAIL {
            let mut t = [0.0; LANES];
            for (k, x) in s[i..].iter().enumerate() {
                t[k] = *x;
            }
            _mm256_loadu_pd(t.as_ptr())
        } else {
            debug_assert!(i + LANES <= s.len());
            _mm256_loadu_pd(s.as_ptr().add(i))
        }
    }

    #[inline(always)]
    unsafe fn lane(x: &Lane) -> __m256d {
        _mm256_load_pd(x.as_ptr())
    }

    #[inline(always)]
    unsafe fn to_lane(x: __m256d) -> Lane {
        let mut t = [0.0; LANES];
        _mm256_storeu_pd(t.as_mut_ptr(), x);
        t
    }

    #[inline(always)]
    unsafe fn add(a: __m256d, b: __m256d) -> __m256d {
        _mm256_add_pd(a, b)
    }

    #[inline(always)]
    unsafe fn mul(a: __m256d, b: __m256d) -> __m256d {
        _mm256_mul_pd(a, b)
    }

    /// `((a0 x0 + a1 x1) + a2 x2) + a3 x3`.
    #[inline(always)]
    unsafe fn dot4(a: [__m256d; 4], x: [__m256d; 4]) -> __m256d {
        add(
            add(add(mul(a[0], x[0]), mul(a[1], x[1])), mul(a[2], x[2])),
            mul(a[3], x[3]),
        )
    }

    /// One block: adds its terms to the four partial sums of `y` and `g`, and with `RATE` of `r`
    /// and `gr`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    unsafe fn block<const IMPLICIT: bool, const RATE: bool, const TAIL: bool>(
        cb: &CoeffBlock,
        fb: &mut FreeBlock,
        rows: &Rows<'_>,
        start: &Start<'_>,
        i: usize,
        n: &[__m256d; 4],
        d: &[__m256d; 4],
        fv: __m256d,
        speed: __m256d,
        sums: &mut [__m256d; 4],
    ) {
        // The shape rows first: they die as soon as the shape (and slope) is formed, which
        // keeps the register file free for the rest of the block.
        let x = [
            load::<TAIL>(rows.wi, i),
            load::<TAIL>(rows.ti, i),
            load::<TAIL>(rows.wj, i),
            load::<TAIL>(rows.tj, i),
        ];
        let phi_new = dot4(*n, x);
        let sd = if RATE {
            mul(speed, dot4(*d, x))
        } else {
            _mm256_setzero_pd()
        };
        let (q, v, fm) = if IMPLICIT {
            let fm = mul(lane(&fb.phi), fv);
            (
                add(lane(&fb.qp), mul(lane(&cb.g1q), fm)),
                add(lane(&fb.vp), mul(lane(&cb.g1v), fm)),
                fm,
            )
        } else {
            match start {
                Start::Explicit { q, v, fp } => {
                    (load::<TAIL>(q, i), load::<TAIL>(v, i), load::<TAIL>(fp, i))
                }
                Start::Implicit { .. } => unreachable!("IMPLICIT is false"),
            }
        };
        let phi = phi_new;
        let qp = add(
            add(mul(lane(&cb.p11), q), mul(lane(&cb.p12), v)),
            mul(lane(&cb.g0q), fm),
        );
        let vp = add(
            add(mul(lane(&cb.p21), q), mul(lane(&cb.p22), v)),
            mul(lane(&cb.g0v), fm),
        );
        _mm256_store_pd(fb.phi.as_mut_ptr(), phi);
        _mm256_store_pd(fb.qp.as_mut_ptr(), qp);
        _mm256_store_pd(fb.vp.as_mut_ptr(), vp);
        let g1q = lane(&cb.g1q);
        if !RATE {
            sums[0] = add(sums[0], mul(phi, qp));
            sums[1] = add(sums[1], mul(mul(phi, phi), g1q));
        } else {
            let pp = mul(phi, phi);
            sums[0] = add(sums[0], mul(phi, qp));
            sums[1] = add(sums[1], mul(pp, g1q));
            let tr = add(mul(phi, vp), mul(sd, qp));
            let tgr = add(mul(pp, lane(&cb.g1v)), mul(mul(sd, phi), g1q));
            sums[2] = add(sums[2], tr);
            sums[3] = add(sums[3], tgr);
        }
    }

    /// The pass for one start form and contact path. Each instantiation is a function of its
    /// own, so that its loop's registers are allocated for that loop alone (inlined into one
    /// function, the four passes' invariants crowd each other's loops and spill). The step's
    /// invariants (shape and slope weights, force, speed) come broadcast, by reference: where
    /// the damped loop runs out of registers it reads them as memory operands instead of moving
    /// registers around.
    #[inline(never)]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn pass<const IMPLICIT: bool, const RATE: bool>(
        c: &[CoeffBlock],
        rows: &Rows<'_>,
        start: &Start<'_>,
        free: &mut [FreeBlock],
        n: &[__m256d; 4],
        d: &[__m256d; 4],
        fv: __m256d,
        speed: __m256d,
    ) -> [f64; 4] {
        let z = _mm256_setzero_pd();
        let mut sums = [z; 4];
        let nm = rows.wi.len();
        let full = nm / LANES;
        let (c_full, c_tail) = c.split_at(full);
        let (f_full, f_tail) = free.split_at_mut(full);
        for (b, (cb, fb)) in c_full.iter().zip(f_full.iter_mut()).enumerate() {
            let i = b * LANES;
            block::<IMPLICIT, RATE, false>(cb, fb, rows, start, i, n, d, fv, speed, &mut sums);
        }
        if let (Some(cb), Some(fb)) = (c_tail.first(), f_tail.first_mut()) {
            let i = full * LANES;
            block::<IMPLICIT, RATE, true>(cb, fb, rows, start, i, n, d, fv, speed, &mut sums);
        }
        let total = |v: __m256d| {
            let s = to_lane(v);
            (s[0] + s[1]) + (s[2] + s[3])
        };
        if RATE {
            sums.map(total)
        } else {
            [total(sums[0]), total(sums[1]), 0.0, 0.0]
        }
    }

    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn predict(
        c: &[CoeffBlock],
        rows: &Rows<'_>,
        at: &Contact,
        start: Start<'_>,
        free: &mut [FreeBlock],
        _nm: usize,
    ) -> [f64; 4] {
        let n = at.n.map(|x| _mm256_set1_pd(x));
        let z = _mm256_setzero_pd();
        let fv = match start {
            Start::Implicit { f } => _mm256_set1_pd(f),
            Start::Explicit { .. } => z,
        };
        let s = &start;
        match (start, at.rate) {
            (Start::Implicit { .. }, None) => {
                pass::<true, false>(c, rows, s, free, &n, &[z; 4], fv, z)
            }
            (Start::Explicit { .. }, None) => {
                pass::<false, false>(c, rows, s, free, &n, &[z; 4], fv, z)
            }
            (_, Some((d, speed))) => {
                let (d, speed) = (d.map(|x| _mm256_set1_pd(x)), _mm256_set1_pd(speed));
                match start {
                    Start::Implicit { .. } => {
                        pass::<true, true>(c, rows, s, free, &n, &d, fv, speed)
                    }
                    Start::Explicit { .. } => {
                        pass::<false, true>(c, rows, s, free, &n, &d, fv, speed)
                    }
                }
            }
        }
    }

    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn node_sum(
        w: &[f64],
        c: &[CoeffBlock],
        start: Start<'_>,
        free: &[FreeBlock],
        nm: usize,
    ) -> f64 {
        let mut acc = _mm256_setzero_pd();
        match start {
            Start::Explicit { q, .. } => {
                let full = nm - nm % LANES;
                for i in (0..full).step_by(LANES) {
                    acc = add(acc, mul(load::<false>(w, i), load::<false>(q, i)));
                }
                if full < nm {
                    acc = add(acc, mul(load::<true>(w, full), load::<true>(q, full)));
                }
            }
            Start::Implicit { f } => {
                let fv = _mm256_set1_pd(f);
                let full = nm / LANES;
                for (b, (cb, fb)) in c.iter().zip(free).enumerate() {
                    let fm = mul(lane(&fb.phi), fv);
                    let q = add(lane(&fb.qp), mul(lane(&cb.g1q), fm));
                    let x = if b < full {
                        load::<false>(w, b * LANES)
                    } else {
                        load::<true>(w, b * LANES)
                    };
                    acc = add(acc, mul(x, q));
                }
            }
        }
        let s = to_lane(acc);
        (s[0] + s[1]) + (s[2] + s[3])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic pseudo-random value in [-1, 1) (no dependency on the crate's generator).
    fn val(k: u64) -> f64 {
        let mut x = k.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
        x ^= x >> 31;
        x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x ^= x >> 27;
        (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    fn blocks(nm: usize, seed: u64) -> Vec<CoeffBlock> {
        let mut c = vec![CoeffBlock::default(); nm.div_ceil(LANES)];
        for m in 0..nm {
            let (b, l) = (m / LANES, m % LANES);
            let k = seed + 16 * m as u64;
            c[b].p11[l] = 0.9 + 0.1 * val(k);
            c[b].p12[l] = 1e-3 * val(k + 1);
            c[b].p21[l] = -50.0 * val(k + 2);
            c[b].p22[l] = 0.9 + 0.1 * val(k + 3);
            c[b].g0q[l] = 1e-7 * val(k + 4);
            c[b].g0v[l] = 1e-4 * val(k + 5);
            c[b].g1q[l] = 1e-7 * val(k + 6);
            c[b].g1v[l] = 1e-4 * val(k + 7);
        }
        c
    }

    fn bits(x: &[f64]) -> Vec<u64> {
        x.iter().map(|v| v.to_bits()).collect()
    }

    /// `scale` times `nm` values of [`val`] from `seed` on.
    fn values(nm: usize, scale: f64, seed: u64) -> Vec<f64> {
        (0..nm).map(|m| scale * val(seed + m as u64)).collect()
    }

    /// `n` rows of `nm` values of [`val`], row `r` from `seed + stride r` on.
    fn matrix(n: u64, nm: usize, seed: u64, stride: u64) -> Vec<Vec<f64>> {
        (0..n)
            .map(|r| (0..nm).map(|m| val(seed + stride * r + m as u64)).collect())
            .collect()
    }

    /// The rows `e`, `e + 1`, `e + 2`, `e + 3` of `mat` (cyclically) as the element's `wi`,
    /// `ti`, `wj`, `tj`.
    fn rows_of(mat: &[Vec<f64>], e: usize) -> Rows<'_> {
        let row = |k: usize| &mat[(e + k) % mat.len()][..];
        Rows {
            wi: row(0),
            ti: row(1),
            wj: row(2),
            tj: row(3),
        }
    }

    /// Runs `steps` steps of the pass (the first from an explicit state, the rest implicit) with
    /// either build and returns every sum and the final free state, as bits.
    fn run(nm: usize, rate: bool, use_avx2: bool) -> (Vec<u64>, Vec<u64>) {
        let c = blocks(nm, 7);
        let mat = matrix(6, nm, 1000, 97);
        let (q, v, fp) = (
            values(nm, 1e-3, 5000),
            values(nm, 1e-1, 6000),
            values(nm, 10.0, 7000),
        );
        let mut free = vec![FreeBlock::default(); nm.div_ceil(LANES)];
        let mut sums = Vec::new();
        let mut f = 0.0;
        for k in 0..40u64 {
            let e = (k / 10) as usize; // the element changes every 10 steps
            let rows = rows_of(&mat, e);
            let t = (k % 10) as f64 / 10.0;
            let at = Contact {
                n: [1.0 - t, 0.3 * t, t, -0.2 * t],
                rate: rate.then_some(([-1.5 + t, 0.7, 1.5 - t, -0.4], 55.6)),
            };
            let start = if k == 0 {
                Start::Explicit {
                    q: &q,
                    v: &v,
                    fp: &fp,
                }
            } else {
                Start::Implicit { f }
            };
            check(&c, &rows, &start, &free);
            let out = if use_avx2 {
                #[cfg(target_arch = "x86_64")]
                {
                    // SAFETY: only called when the CPU has AVX2; lengths checked above.
                    unsafe { avx2::predict(&c, &rows, &at, start, &mut free, nm) }
                }
                #[cfg(not(target_arch = "x86_64"))]
                unreachable!()
            } else {
                scalar::predict(&c, &rows, &at, start, &mut free, nm)
            };
            let w = &mat[(e + 4) % 6];
            let node = if use_avx2 {
                #[cfg(target_arch = "x86_64")]
                {
                    // SAFETY: as above.
                    unsafe { avx2::node_sum(w, &c, Start::Implicit { f }, &free, nm) }
                }
                #[cfg(not(target_arch = "x86_64"))]
                unreachable!()
            } else {
                scalar::node_sum(w, &c, Start::Implicit { f }, &free, nm)
            };
            sums.extend(bits(&out));
            sums.push(node.to_bits());
            f = 100.0 + 1e4 * out[0] + 10.0 * val(9000 + k);
        }
        let state: Vec<f64> = free
            .iter()
            .flat_map(|b| b.qp.iter().chain(&b.vp).chain(&b.phi).copied())
            .collect();
        (sums, bits(&state))
    }

    #[test]
    fn simd_and_baseline_builds_agree_bit_for_bit() {
        #[cfg(target_arch = "x86_64")]
        {
            if !std::arch::is_x86_feature_detected!("avx2") {
                eprintln!("no AVX2 on this CPU: only the scalar build runs here");
                return;
            }
            for nm in [1, 2, 3, 4, 5, 7, 8, 13, 64, 275] {
                for rate in [false, true] {
                    let (s1, f1) = run(nm, rate, false);
                    let (s2, f2) = run(nm, rate, true);
                    assert_eq!(s1, s2, "sums differ: {nm} modes, contact damping {rate}");
                    // The padding lanes of the last block must stay zero in the AVX2 build.
                    let real = |f: &[u64]| -> Vec<u64> {
                        f.chunks(3 * LANES)
                            .enumerate()
                            .flat_map(|(b, ch)| {
                                ch.chunks(LANES).flat_map(move |q| {
                                    q.iter()
                                        .enumerate()
                                        .filter(move |(l, _)| b * LANES + l < nm)
                                        .map(|(_, x)| *x)
                                })
                            })
                            .collect()
                    };
                    assert_eq!(real(&f1), real(&f2), "state differs: {nm} modes");
                    assert!(f2.iter().all(|&x| f64::from_bits(x).is_finite()));
                }
            }
        }
    }

    /// With contact damping the sums `y`, `g` are those of the frictionless pass to the bit (the
    /// same terms in the same partial sums), the free state is the same, and `r`, `gr` are the
    /// serial sums in mode order of the same terms (how they were summed before) to within
    /// rounding: a few units of the last place of the sum of the terms' magnitudes.
    #[test]
    fn damped_sums_are_the_frictionless_ones_and_the_serial_ones_to_rounding() {
        for nm in [1, 5, 64, 275] {
            let c = blocks(nm, 11);
            let mat = matrix(4, nm, 2000, 131);
            let rows = rows_of(&mat, 0);
            let (q, v, fp) = (
                values(nm, 1e-3, 5100),
                values(nm, 1e-1, 6100),
                values(nm, 10.0, 7100),
            );
            let start = Start::Explicit {
                q: &q,
                v: &v,
                fp: &fp,
            };
            let (n, d, speed) = ([0.3, 0.05, 0.7, -0.02], [-0.9, 0.4, 0.9, -0.3], 69.4);
            let mut f_plain = vec![FreeBlock::default(); nm.div_ceil(LANES)];
            let plain = predict(&c, &rows, &Contact { n, rate: None }, start, &mut f_plain);
            let mut f_rate = f_plain.clone();
            let at = Contact {
                n,
                rate: Some((d, speed)),
            };
            let damped = predict(&c, &rows, &at, start, &mut f_rate);
            assert_eq!(bits(&plain[..2]), bits(&damped[..2]), "{nm} modes");
            assert_eq!(plain[2..], [0.0, 0.0]);
            assert_eq!(f_plain, f_rate);
            // The serial reference: the same terms, added one mode after the other.
            let (mut r, mut gr, mut mag_r, mut mag_gr) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for m in 0..nm {
                let (b, l) = (m / LANES, m % LANES);
                let (phi, qp, vp) = (f_rate[b].phi[l], f_rate[b].qp[l], f_rate[b].vp[l]);
                let dphi =
                    d[0] * mat[0][m] + d[1] * mat[1][m] + d[2] * mat[2][m] + d[3] * mat[3][m];
                let tr = phi * vp + speed * dphi * qp;
                let tgr = phi * phi * c[b].g1v[l] + speed * dphi * phi * c[b].g1q[l];
                r += tr;
                gr += tgr;
                mag_r += tr.abs();
                mag_gr += tgr.abs();
            }
            let tol = |mag: f64| 4.0 * nm as f64 * f64::EPSILON * mag;
            assert!(
                (damped[2] - r).abs() <= tol(mag_r),
                "{nm}: r {} vs {r}",
                damped[2]
            );
            assert!(
                (damped[3] - gr).abs() <= tol(mag_gr),
                "{nm}: gr {} vs {gr}",
                damped[3]
            );
            assert!(r != 0.0 && gr != 0.0);
        }
    }

    /// The explicit start and an implicit start that encodes the same state give the same pass.
    #[test]
    fn implicit_start_is_the_committed_state() {
        let nm = 11;
        let c = blocks(nm, 3);
        let rows_v = matrix(4, nm, 300, 31);
        let rows = rows_of(&rows_v, 0);
        let at = Contact {
            n: [0.4, 0.1, 0.6, -0.05],
            rate: None,
        };
        let mut free = vec![FreeBlock::default(); nm.div_ceil(LANES)];
        for m in 0..nm {
            let (b, l) = (m / LANES, m % LANES);
            free[b].qp[l] = 1e-3 * val(40 + m as u64);
            free[b].vp[l] = 1e-2 * val(80 + m as u64);
            free[b].phi[l] = val(120 + m as u64);
        }
        let f = 123.4;
        let explicit: Vec<[f64; 3]> = (0..nm).map(|m| committed(&c, &free, f, m)).collect();
        let (q, v, fp): (Vec<f64>, Vec<f64>, Vec<f64>) = (
            explicit.iter().map(|x| x[0]).collect(),
            explicit.iter().map(|x| x[1]).collect(),
            explicit.iter().map(|x| x[2]).collect(),
        );
        let start = Start::Explicit {
            q: &q,
            v: &v,
            fp: &fp,
        };
        let mut f1 = free.clone();
        let a = predict(&c, &rows, &at, start, &mut f1);
        let mut f2 = free.clone();
        let b = predict(&c, &rows, &at, Start::Implicit { f }, &mut f2);
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(f1, f2);
        let w = &rows_v[2];
        assert_eq!(
            node_sum(w, &c, start, &free).to_bits(),
            node_sum(w, &c, Start::Implicit { f }, &free).to_bits()
        );
    }
}
