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
//! **Layout.** Coefficients and free state are kept in blocks of eight modes, each quantity as
//! eight adjacent values on a 64-byte boundary, so that eight modes are one aligned 512-bit load
//! per quantity, and four modes (half a block) one aligned 256-bit load.
//!
//! **Same bits.** Every mode does the same IEEE operations in the same order as the plain
//! one-mode-at-a-time two-pass loop: no fused multiply–add, no reassociation. Each of the sums
//! (`y`, `g`, and with contact damping `r`, `gr`) is four partial sums by mode index modulo 4,
//! which are exactly the four lanes of a 256-bit accumulator, added as `(s0 + s1) + (s2 + s3)`
//! at the end; so no add waits for the previous mode's (the damped sums were serial in mode order
//! before, one add latency per mode; the partial sums differ from those in the last bits only,
//! see the tests). The 512-bit build adds the low half of each eight-mode product (modes
//! `8b..8b+3`) and then its high half (`8b+4..8b+7`) into the same four accumulators, so each
//! partial sum adds its modes in mode order, as the 256-bit build and the scalar loop do. The
//! last, partial block is computed zero-padded; its padding lanes hold exact zeros, which leave
//! every sum unchanged (a sum that starts at +0 is never −0, so adding ±0 to it is exact). The
//! kernel has three builds ([`KernelBuild`]): the scalar reference (any CPU), and AVX2 and
//! AVX-512 builds written with explicit 256-bit and 512-bit multiplies and adds; the widest the
//! CPU has is chosen at run time by `is_x86_feature_detected!`. All give the same bits (tested
//! below and in `pcsim`'s `kernel_builds` test on whole runs), so results do not depend on the
//! machine.

use std::sync::atomic::{AtomicU8, Ordering};

/// Modes per block (one 512-bit register of `f64`, two 256-bit ones).
pub(crate) const LANES: usize = 8;
pub(crate) type Lane = [f64; LANES];

/// The transition coefficients of eight consecutive modes (see `Catenary::integrator`):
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

/// The free response of eight modes at the end of the last predicted step (`qp`, `vp`: the modal
/// displacement and velocity if the end-of-step force were zero) and their shapes at the contact
/// point (`phi`). The padding lanes of the last block stay zero (±0).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(64))]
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

/// A build of the modal pass. Every build gives the same bits; they differ in speed only.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KernelBuild {
    /// One mode at a time, plain `f64` arithmetic (any CPU; the reference).
    Scalar,
    /// Four modes per 256-bit multiply and add (x86-64 with AVX2).
    Avx2,
    /// Eight modes per 512-bit multiply and add (x86-64 with AVX-512F).
    Avx512,
}

/// The build forced by [`use_kernel_build`]: 0 none, else `1 + ` the build's index.
static FORCED: AtomicU8 = AtomicU8::new(0);

impl KernelBuild {
    /// Every build, narrowest first.
    pub const ALL: [KernelBuild; 3] = [KernelBuild::Scalar, KernelBuild::Avx2, KernelBuild::Avx512];

    /// Its name as `pcsim bench` prints it.
    pub fn name(self) -> &'static str {
        match self {
            KernelBuild::Scalar => "scalar",
            KernelBuild::Avx2 => "avx2",
            KernelBuild::Avx512 => "avx512",
        }
    }

    /// Whether this CPU can run it.
    pub fn supported(self) -> bool {
        match self {
            KernelBuild::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            KernelBuild::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            KernelBuild::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The builds this CPU can run, narrowest first.
    pub fn available() -> Vec<KernelBuild> {
        Self::ALL.into_iter().filter(|b| b.supported()).collect()
    }

    /// The build the pass runs now: the one given to [`use_kernel_build`], else the widest this
    /// CPU can run.
    #[inline]
    pub fn current() -> KernelBuild {
        match FORCED.load(Ordering::Relaxed) {
            1 => KernelBuild::Scalar,
            2 => KernelBuild::Avx2,
            3 => KernelBuild::Avx512,
            _ => Self::widest(),
        }
    }

    #[inline]
    fn widest() -> KernelBuild {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return KernelBuild::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return KernelBuild::Avx2;
            }
        }
        KernelBuild::Scalar
    }
}

/// Makes every modal pass of this process (every thread) run `build`, or with `None` the widest
/// build the CPU can run (the default), for tests and benchmarks that compare the builds; the
/// results are the same bits whichever runs. An error names a build this CPU cannot run.
pub fn use_kernel_build(build: Option<KernelBuild>) -> Result<(), crate::ModelError> {
    let code = match build {
        None => 0,
        Some(b) if b.supported() => 1 + KernelBuild::ALL.iter().position(|&x| x == b).unwrap_or(0),
        Some(b) => {
            return Err(crate::ModelError::out_of_range(
                "kernel build",
                b.name(),
                &format!(
                    "a build this CPU can run: {}",
                    KernelBuild::available()
                        .iter()
                        .map(|b| b.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ))
        }
    };
    FORCED.store(code as u8, Ordering::Relaxed);
    Ok(())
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
    predict_with(KernelBuild::current(), c, rows, at, start, free, nm)
}

/// [`predict`] with the given build, lengths checked (`nm` modes).
#[inline(always)]
fn predict_with(
    build: KernelBuild,
    c: &[CoeffBlock],
    rows: &Rows<'_>,
    at: &Contact,
    start: Start<'_>,
    free: &mut [FreeBlock],
    nm: usize,
) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    match build {
        // SAFETY: `KernelBuild::current` only gives a build the CPU supports (the widest
        // detected, or one `use_kernel_build` checked), and `check` has verified every length
        // the pass indexes by.
        KernelBuild::Avx512 => return unsafe { avx512::predict(c, rows, at, start, free) },
        // SAFETY: as above.
        KernelBuild::Avx2 => return unsafe { avx2::predict(c, rows, at, start, free) },
        KernelBuild::Scalar => {}
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = build;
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
    node_sum_with(KernelBuild::current(), w, c, start, free)
}

/// [`node_sum`] with the given build, lengths checked.
#[inline(always)]
fn node_sum_with(
    build: KernelBuild,
    w: &[f64],
    c: &[CoeffBlock],
    start: Start<'_>,
    free: &[FreeBlock],
) -> f64 {
    #[cfg(target_arch = "x86_64")]
    match build {
        // SAFETY: the CPU supports the build (see `predict_with`), lengths checked by the caller.
        KernelBuild::Avx512 => return unsafe { avx512::node_sum(w, c, start, free) },
        // SAFETY: as above.
        KernelBuild::Avx2 => return unsafe { avx2::node_sum(w, c, start, free) },
        KernelBuild::Scalar => {}
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = build;
    scalar::node_sum(w, c, start, free, w.len())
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
        // Four partial sums of each quantity, by mode index modulo 4 (the lanes of the vector
        // builds' accumulators).
        let mut sums = [[0.0f64; 4]; 4];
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

/// The vector builds' pass, written once for a vector of `W` modes ([`simd::Vector`]: 256-bit
/// for AVX2, 512-bit for AVX-512) and compiled for each instruction set by the functions of
/// `avx2` and `avx512` (the bodies here are inlined into them).
#[cfg(target_arch = "x86_64")]
mod simd {
    use super::*;
    use std::arch::x86_64::*;

    /// A vector of `W` modes' values and the operations the pass does on it, elementwise IEEE
    /// multiplies and adds (never fused). Every method must be inlined into a function compiled
    /// with the instruction set of its type.
    pub(super) trait Vector: Copy {
        /// Modes per vector (4 or 8; a divisor of [`LANES`]).
        const W: usize;
        unsafe fn splat(x: f64) -> Self;
        unsafe fn zero() -> Self;
        unsafe fn add(self, b: Self) -> Self;
        unsafe fn mul(self, b: Self) -> Self;
        /// `x[h..h + W]`, an aligned load (`h` a multiple of `W`).
        unsafe fn lane(x: &Lane, h: usize) -> Self;
        /// Stores into `x[h..h + W]` (aligned).
        unsafe fn store(self, x: &mut Lane, h: usize);
        /// `W` values of `s` from `i` on; with `TAIL` those past the end of `s` are zeros, without
        /// it the caller guarantees `i + W <= s.len()`.
        unsafe fn load<const TAIL: bool>(s: &[f64], i: usize) -> Self;
        /// Adds the vector's modes into the four partial sums by mode index modulo 4, in mode
        /// order (for eight modes: the low half, then the high half).
        unsafe fn add_into(self, acc: __m256d) -> __m256d;
    }

    impl Vector for __m256d {
        const W: usize = 4;
        #[inline(always)]
        unsafe fn splat(x: f64) -> Self {
            _mm256_set1_pd(x)
        }
        #[inline(always)]
        unsafe fn zero() -> Self {
            _mm256_setzero_pd()
        }
        #[inline(always)]
        unsafe fn add(self, b: Self) -> Self {
            _mm256_add_pd(self, b)
        }
        #[inline(always)]
        unsafe fn mul(self, b: Self) -> Self {
            _mm256_mul_pd(self, b)
        }
        #[inline(always)]
        unsafe fn lane(x: &Lane, h: usize) -> Self {
            debug_assert!(h + 4 <= LANES);
            _mm256_load_pd(x.as_ptr().add(h))
        }
        #[inline(always)]
        unsafe fn store(self, x: &mut Lane, h: usize) {
            debug_assert!(h + 4 <= LANES);
            _mm256_store_pd(x.as_mut_ptr().add(h), self)
        }
        #[inline(always)]
        unsafe fn load<const TAIL: bool>(s: &[f64], i: usize) -> Self {
            if TAIL {
                let mut t = [0.0; 4];
                for (k, x) in s[i..].iter().take(4).enumerate() {
                    t[k] = *x;
                }
                _mm256_loadu_pd(t.as_ptr())
            } else {
                debug_assert!(i + 4 <= s.len());
                _mm256_loadu_pd(s.as_ptr().add(i))
            }
        }
        #[inline(always)]
        unsafe fn add_into(self, acc: __m256d) -> __m256d {
            _mm256_add_pd(acc, self)
        }
    }

    impl Vector for __m512d {
        const W: usize = 8;
        #[inline(always)]
        unsafe fn splat(x: f64) -> Self {
            _mm512_set1_pd(x)
        }
        #[inline(always)]
        unsafe fn zero() -> Self {
            _mm512_setzero_pd()
        }
        #[inline(always)]
        unsafe fn add(self, b: Self) -> Self {
            _mm512_add_pd(self, b)
        }
        #[inline(always)]
        unsafe fn mul(self, b: Self) -> Self {
            _mm512_mul_pd(self, b)
        }
        #[inline(always)]
        unsafe fn lane(x: &Lane, h: usize) -> Self {
            debug_assert!(h == 0);
            _mm512_load_pd(x.as_ptr())
        }
        #[inline(always)]
        unsafe fn store(self, x: &mut Lane, h: usize) {
            debug_assert!(h == 0);
            _mm512_store_pd(x.as_mut_ptr(), self)
        }
        #[inline(always)]
        unsafe fn load<const TAIL: bool>(s: &[f64], i: usize) -> Self {
            if TAIL {
                // Only the lanes of the mask are read (masked loads do not touch the others).
                let k = s.len().saturating_sub(i).min(8);
                _mm512_maskz_loadu_pd(((1u32 << k) - 1) as __mmask8, s.as_ptr().add(i))
            } else {
                debug_assert!(i + 8 <= s.len());
                _mm512_loadu_pd(s.as_ptr().add(i))
            }
        }
        #[inline(always)]
        unsafe fn add_into(self, acc: __m256d) -> __m256d {
            let lo = _mm512_castpd512_pd256(self);
            let hi = _mm512_extractf64x4_pd::<1>(self);
            _mm256_add_pd(_mm256_add_pd(acc, lo), hi)
        }
    }

    /// `((a0 x0 + a1 x1) + a2 x2) + a3 x3`.
    #[inline(always)]
    unsafe fn dot4<V: Vector>(a: &[V; 4], x: &[V; 4]) -> V {
        a[0].mul(x[0])
            .add(a[1].mul(x[1]))
            .add(a[2].mul(x[2]))
            .add(a[3].mul(x[3]))
    }

    /// The step's invariants, broadcast: shape and slope weights, force, speed.
    pub(super) struct Inv<V> {
        pub n: [V; 4],
        pub d: [V; 4],
        pub fv: V,
        pub speed: V,
    }

    impl<V: Vector> Inv<V> {
        #[inline(always)]
        pub(super) unsafe fn new(at: &Contact, start: &Start<'_>) -> Self {
            let (d, speed) = at.rate.unwrap_or(([0.0; 4], 0.0));
            let f = match start {
                Start::Implicit { f } => *f,
                Start::Explicit { .. } => 0.0,
            };
            Inv {
                n: at.n.map(|x| V::splat(x)),
                d: d.map(|x| V::splat(x)),
                fv: V::splat(f),
                speed: V::splat(speed),
            }
        }
    }

    /// The modes `h..h + W` of one block, `i` the index of the first: writes their free state
    /// and adds their terms to the four partial sums of `y` and `g`, and with `RATE` of `r` and
    /// `gr`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    unsafe fn block<V: Vector, const IMPLICIT: bool, const RATE: bool, const TAIL: bool>(
        cb: &CoeffBlock,
        fb: &mut FreeBlock,
        h: usize,
        rows: &Rows<'_>,
        start: &Start<'_>,
        i: usize,
        inv: &Inv<V>,
        sums: &mut [__m256d; 4],
    ) {
        // The shape rows first: they die as soon as the shape (and slope) is formed, which
        // keeps the register file free for the rest of the block.
        let x = [
            V::load::<TAIL>(rows.wi, i),
            V::load::<TAIL>(rows.ti, i),
            V::load::<TAIL>(rows.wj, i),
            V::load::<TAIL>(rows.tj, i),
        ];
        let phi = dot4(&inv.n, &x);
        let sd = if RATE {
            inv.speed.mul(dot4(&inv.d, &x))
        } else {
            V::zero()
        };
        let (q, v, fm) = if IMPLICIT {
            let fm = V::lane(&fb.phi, h).mul(inv.fv);
            (
                V::lane(&fb.qp, h).add(V::lane(&cb.g1q, h).mul(fm)),
                V::lane(&fb.vp, h).add(V::lane(&cb.g1v, h).mul(fm)),
                fm,
            )
        } else {
            match start {
                Start::Explicit { q, v, fp } => (
                    V::load::<TAIL>(q, i),
                    V::load::<TAIL>(v, i),
                    V::load::<TAIL>(fp, i),
                ),
                Start::Implicit { .. } => unreachable!("IMPLICIT is false"),
            }
        };
        let qp = V::lane(&cb.p11, h)
            .mul(q)
            .add(V::lane(&cb.p12, h).mul(v))
            .add(V::lane(&cb.g0q, h).mul(fm));
        let vp = V::lane(&cb.p21, h)
            .mul(q)
            .add(V::lane(&cb.p22, h).mul(v))
            .add(V::lane(&cb.g0v, h).mul(fm));
        phi.store(&mut fb.phi, h);
        qp.store(&mut fb.qp, h);
        vp.store(&mut fb.vp, h);
        let g1q = V::lane(&cb.g1q, h);
        let pp = phi.mul(phi);
        sums[0] = phi.mul(qp).add_into(sums[0]);
        sums[1] = pp.mul(g1q).add_into(sums[1]);
        if RATE {
            let tr = phi.mul(vp).add(sd.mul(qp));
            let tgr = pp.mul(V::lane(&cb.g1v, h)).add(sd.mul(phi).mul(g1q));
            sums[2] = tr.add_into(sums[2]);
            sums[3] = tgr.add_into(sums[3]);
        }
    }

    /// `(s0 + s1) + (s2 + s3)` of a 256-bit accumulator.
    #[inline(always)]
    pub(super) unsafe fn total(v: __m256d) -> f64 {
        let mut s = [0.0; 4];
        _mm256_storeu_pd(s.as_mut_ptr(), v);
        (s[0] + s[1]) + (s[2] + s[3])
    }

    /// The pass for one start form and contact path, `W` modes at a time: the blocks in order,
    /// each in its `LANES / W` parts in order; in the last block only the parts that hold modes.
    #[inline(always)]
    pub(super) unsafe fn pass<V: Vector, const IMPLICIT: bool, const RATE: bool>(
        c: &[CoeffBlock],
        rows: &Rows<'_>,
        start: &Start<'_>,
        free: &mut [FreeBlock],
        inv: &Inv<V>,
    ) -> [f64; 4] {
        let mut sums = [_mm256_setzero_pd(); 4];
        let nm = rows.wi.len();
        let full = nm / LANES;
        let (c_full, c_tail) = c.split_at(full);
        let (f_full, f_tail) = free.split_at_mut(full);
        for (b, (cb, fb)) in c_full.iter().zip(f_full.iter_mut()).enumerate() {
            for h in (0..LANES).step_by(V::W) {
                let i = b * LANES + h;
                block::<V, IMPLICIT, RATE, false>(cb, fb, h, rows, start, i, inv, &mut sums);
            }
        }
        if let (Some(cb), Some(fb)) = (c_tail.first(), f_tail.first_mut()) {
            for h in (0..LANES).step_by(V::W) {
                let i = full * LANES + h;
                if i + V::W <= nm {
                    block::<V, IMPLICIT, RATE, false>(cb, fb, h, rows, start, i, inv, &mut sums);
                } else if i < nm {
                    block::<V, IMPLICIT, RATE, true>(cb, fb, h, rows, start, i, inv, &mut sums);
                }
            }
        }
        if RATE {
            sums.map(|s| total(s))
        } else {
            [total(sums[0]), total(sums[1]), 0.0, 0.0]
        }
    }

    /// [`super::node_sum`], `W` modes at a time.
    #[inline(always)]
    pub(super) unsafe fn node_sum<V: Vector>(
        w: &[f64],
        c: &[CoeffBlock],
        start: Start<'_>,
        free: &[FreeBlock],
    ) -> f64 {
        let nm = w.len();
        let mut acc = _mm256_setzero_pd();
        match start {
            Start::Explicit { q, .. } => {
                let full = nm - nm % V::W;
                for i in (0..full).step_by(V::W) {
                    let x = V::load::<false>(w, i).mul(V::load::<false>(q, i));
                    acc = x.add_into(acc);
                }
                if full < nm {
                    let x = V::load::<true>(w, full).mul(V::load::<true>(q, full));
                    acc = x.add_into(acc);
                }
            }
            Start::Implicit { f } => {
                let fv = V::splat(f);
                for (b, (cb, fb)) in c.iter().zip(free).enumerate() {
                    for h in (0..LANES).step_by(V::W) {
                        let i = b * LANES + h;
                        if i >= nm {
                            break;
                        }
                        let fm = V::lane(&fb.phi, h).mul(fv);
                        let q = V::lane(&fb.qp, h).add(V::lane(&cb.g1q, h).mul(fm));
                        let x = if i + V::W <= nm {
                            V::load::<false>(w, i)
                        } else {
                            V::load::<true>(w, i)
                        };
                        acc = x.mul(q).add_into(acc);
                    }
                }
            }
        }
        total(acc)
    }
}

/// Defines the module of one vector build: its passes, each a function of its own compiled for
/// `$feature` with `$v` vectors, so that each loop's registers are allocated for that loop alone
/// (inlined into one function, the four passes' invariants crowd each other's loops and spill).
/// The step's invariants (shape and slope weights, force, speed) come broadcast, by reference:
/// where a loop runs out of registers it reads them as memory operands instead of moving
/// registers around.
#[cfg(target_arch = "x86_64")]
macro_rules! vector_build {
    ($module:ident, $feature:literal, $v:ty) => {
        mod $module {
            use super::simd::{self, Inv};
            use super::*;
            use std::arch::x86_64::*;

            #[inline(never)]
            #[target_feature(enable = $feature)]
            unsafe fn pass<const IMPLICIT: bool, const RATE: bool>(
                c: &[CoeffBlock],
                rows: &Rows<'_>,
                start: &Start<'_>,
                free: &mut [FreeBlock],
                inv: &Inv<$v>,
            ) -> [f64; 4] {
                simd::pass::<$v, IMPLICIT, RATE>(c, rows, start, free, inv)
            }

            #[target_feature(enable = $feature)]
            pub(super) unsafe fn predict(
                c: &[CoeffBlock],
                rows: &Rows<'_>,
                at: &Contact,
                start: Start<'_>,
                free: &mut [FreeBlock],
            ) -> [f64; 4] {
                let inv = Inv::<$v>::new(at, &start);
                let s = &start;
                match (start, at.rate.is_some()) {
                    (Start::Implicit { .. }, false) => pass::<true, false>(c, rows, s, free, &inv),
                    (Start::Explicit { .. }, false) => pass::<false, false>(c, rows, s, free, &inv),
                    (Start::Implicit { .. }, true) => pass::<true, true>(c, rows, s, free, &inv),
                    (Start::Explicit { .. }, true) => pass::<false, true>(c, rows, s, free, &inv),
                }
            }

            #[target_feature(enable = $feature)]
            pub(super) unsafe fn node_sum(
                w: &[f64],
                c: &[CoeffBlock],
                start: Start<'_>,
                free: &[FreeBlock],
            ) -> f64 {
                simd::node_sum::<$v>(w, c, start, free)
            }
        }
    };
}

#[cfg(target_arch = "x86_64")]
vector_build!(avx2, "avx2", __m256d);
#[cfg(target_arch = "x86_64")]
vector_build!(avx512, "avx512f", __m512d);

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
    /// the given build and returns every sum and node sum, and the final free state, as bits.
    fn run(nm: usize, rate: bool, build: KernelBuild) -> (Vec<u64>, Vec<u64>) {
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
            // The node sum of the start state (explicit or implicit) before the pass, and of the
            // implicit state after it.
            let w = &mat[(e + 4) % 6];
            sums.push(node_sum_with(build, w, &c, start, &free).to_bits());
            check(&c, &rows, &start, &free);
            let out = predict_with(build, &c, &rows, &at, start, &mut free, nm);
            sums.push(node_sum_with(build, w, &c, Start::Implicit { f }, &free).to_bits());
            sums.extend(bits(&out));
            f = 100.0 + 1e4 * out[0] + 10.0 * val(9000 + k);
        }
        let state: Vec<f64> = free
            .iter()
            .flat_map(|b| b.qp.iter().chain(&b.vp).chain(&b.phi).copied())
            .collect();
        (sums, bits(&state))
    }

    /// The scalar, AVX2 and AVX-512 builds (those this CPU has) give the same bits: every sum,
    /// node sum and the free state, over 40 steps, for mode counts with every remainder modulo 8.
    /// The free state's padding lanes stay zero (of either sign) in every build.
    #[test]
    fn every_build_agrees_bit_for_bit() {
        let builds = KernelBuild::available();
        if builds.len() < KernelBuild::ALL.len() {
            eprintln!("only {builds:?} run on this CPU");
        }
        // The free state's values are per block `qp`, `vp`, `phi`, `LANES` each.
        let is_real = |nm: usize, k: usize| (k / (3 * LANES)) * LANES + k % LANES < nm;
        for nm in [1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 15, 16, 17, 64, 275] {
            for rate in [false, true] {
                let (s1, f1) = run(nm, rate, KernelBuild::Scalar);
                assert!(f1.iter().all(|&x| f64::from_bits(x).is_finite()));
                assert!(f1
                    .iter()
                    .enumerate()
                    .any(|(k, &x)| is_real(nm, k) && x != 0));
                for &b in &builds[1..] {
                    let (s2, f2) = run(nm, rate, b);
                    assert_eq!(s1, s2, "sums differ: {nm} modes, damping {rate}, {b:?}");
                    for (k, (&x, &y)) in f1.iter().zip(&f2).enumerate() {
                        if is_real(nm, k) {
                            assert_eq!(x, y, "state differs: {nm} modes, {b:?}, value {k}");
                        } else {
                            assert_eq!(f64::from_bits(x), 0.0, "padding: {nm} modes, scalar");
                            assert_eq!(f64::from_bits(y), 0.0, "padding: {nm} modes, {b:?}");
                        }
                    }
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

/// The pass's cost per mode-step with each build on synthetic data (275 modes, the element
/// changing every 38 steps), thread CPU time, fastest of 7:
/// `cargo test --release -p pcs-model --lib kernel::cost -- --ignored --nocapture`.
#[cfg(all(test, unix))]
mod cost {
    use super::*;

    fn cpu_s() -> f64 {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `t` is a valid, writable timespec for the duration of the call.
        unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
        t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
    }

    #[test]
    #[ignore]
    fn pass_cost() {
        let nm: usize = 275;
        let c: Vec<CoeffBlock> = (0..nm.div_ceil(LANES))
            .map(|_| CoeffBlock {
                p11: [0.999; LANES],
                p12: [1e-4; LANES],
                p21: [-0.5; LANES],
                p22: [0.998; LANES],
                g0q: [1e-8; LANES],
                g0v: [1e-5; LANES],
                g1q: [1e-8; LANES],
                g1v: [1e-5; LANES],
            })
            .collect();
        let mat: Vec<Vec<f64>> = (0..40)
            .map(|r| (0..nm).map(|m| ((r * 7 + m) % 13) as f64 * 0.01).collect())
            .collect();
        let steps = 20_000;
        for b in KernelBuild::available() {
            for rate in [false, true] {
                let mut best = f64::INFINITY;
                for _ in 0..7 {
                    let mut free = vec![FreeBlock::default(); nm.div_ceil(LANES)];
                    let (mut f, mut acc) = (100.0, 0.0);
                    let t0 = cpu_s();
                    for k in 0..steps {
                        let e = (k / 38) % 36;
                        let rows = Rows {
                            wi: &mat[e],
                            ti: &mat[e + 1],
                            wj: &mat[e + 2],
                            tj: &mat[e + 3],
                        };
                        let t = (k % 38) as f64 / 38.0;
                        let at = Contact {
                            n: [1.0 - t, 0.3 * t, t, -0.2 * t],
                            rate: rate.then_some(([-1.5, 0.7, 1.5, -0.4], 55.6)),
                        };
                        let start = Start::Implicit { f };
                        let nm = check(&c, &rows, &start, &free);
                        let out = predict_with(b, &c, &rows, &at, start, &mut free, nm);
                        f = 100.0 + 1e-3 * out[0].clamp(-1.0, 1.0);
                        acc += out[1] + out[3];
                    }
                    best = best.min(cpu_s() - t0);
                    std::hint::black_box(acc);
                }
                let ns = best / (steps * nm) as f64 * 1e9;
                println!(
                    "{:>7} damping {rate:<5}: {ns:.3} ns per mode-step",
                    b.name()
                );
            }
        }
    }
}
