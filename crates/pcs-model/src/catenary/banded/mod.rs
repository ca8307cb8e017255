//! Symmetric banded matrices, their LDLᵀ factorisation, and the lowest eigenpairs of the
//! generalised problem `K φ = λ M φ` by spectrum slicing (Sylvester's law of inertia) and
//! inverse iteration.
//!
//! Why not a dense solver: the beam has ~10³ degrees of freedom but a half-bandwidth of 3, and we
//! need only its lowest few hundred modes. Counting the negative pivots of `K − σM` tells exactly
//! how many eigenvalues lie below `σ`, so bisection isolates each eigenvalue at O(n) per count,
//! and a Rayleigh-quotient inverse iteration inside its isolating interval gives the vector.

/// Defines a function (or a `&mut self` method) that runs `$body` compiled with AVX2 when the
/// CPU has it (checked at run time) and the baseline build otherwise. `$body` must be
/// `#[inline(always)]`, so that it is compiled into both. Fused multiply–add is not enabled, so
/// both builds do the same IEEE operations and give the same bits (tested:
/// `simd_and_baseline_builds_agree_bit_for_bit`).
macro_rules! dual_build {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $body:path;) => {
        $(#[$m])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $ty),*) $(-> $ret)? {
                    $body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked at run time just above).
                    return unsafe { avx2($($arg),*) };
                }
            }
            $body($($arg),*)
        }
    };
    ($(#[$m:meta])* $vis:vis method $name:ident(&mut $sty:ty $(, $arg:ident: $ty:ty)* $(,)?) -> $ret:ty = $body:ident;) => {
        $(#[$m])*
        $vis fn $name(&mut self, $($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                fn avx2(ws: &mut $sty, $($arg: $ty),*) -> $ret {
                    ws.$body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked at run time just above).
                    return unsafe { avx2(self, $($arg),*) };
                }
            }
            self.$body($($arg),*)
        }
    };
}

mod inertia;
mod lowdin;
mod parallel;
mod vectors;

use inertia::{counts, isolate, refine_all};
use lowdin::symmetric_orthogonalisation;
use parallel::parallel_pieces;
use vectors::{LaneWorkspace, Workspace};

/// Symmetric banded matrix stored by its lower band: `band[i][k] = A[i][i − k]`.
#[derive(Debug, Clone, PartialEq)]
pub struct SymBand {
    n: usize,
    bw: usize,
    data: Vec<f64>,
}

impl SymBand {
    /// Zero matrix of order `n` with half-bandwidth `bw`.
    pub fn zeros(n: usize, bw: usize) -> Self {
        SymBand {
            n,
            bw,
            data: vec![0.0; n * (bw + 1)],
        }
    }
    /// Order of the matrix.
    pub fn order(&self) -> usize {
        self.n
    }
    /// Half-bandwidth.
    pub fn bandwidth(&self) -> usize {
        self.bw
    }
    /// The stored lower band, row by row (`bandwidth() + 1` values per row: A[i][i − k] at
    /// `i · (bw + 1) + k`); entries outside the matrix are zero.
    pub fn raw(&self) -> &[f64] {
        &self.data
    }
    /// Entry (i, j); zero outside the band.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        if i - j > self.bw {
            0.0
        } else {
            self.data[i * (self.bw + 1) + (i - j)]
        }
    }
    /// Adds `v` to entries (i, j) and (j, i).
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        assert!(i - j <= self.bw, "entry outside the band");
        self.data[i * (self.bw + 1) + (i - j)] += v;
    }
    /// `y = A x`.
    #[inline(always)]
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        if self.bw == 3 && self.n >= 7 {
            self.mul_vec_bw3(x, y);
            return;
        }
        let w = self.bw + 1;
        for i in 0..self.n {
            let row = &self.data[i * w..i * w + w];
            let xi = x[i];
            let mut s = row[0] * xi;
            for kk in 1..w.min(i + 1) {
                let a = row[kk];
                s += a * x[i - kk];
                y[i - kk] += a * xi;
            }
            y[i] = s;
        }
    }
}

impl SymBand {
    /// `y = A x` for half-bandwidth 3, row by row as a gather (each `y_i` written once, so no
    /// store-to-load chains): `y_i = Σ_k A_i,i−k x_i−k + Σ_k A_i+k,i x_i+k`.
    #[inline(always)]
    fn mul_vec_bw3(&self, x: &[f64], y: &mut [f64]) {
        let (n, a) = (self.n, &self.data);
        let edge = |i: usize| {
            let mut s = a[4 * i] * x[i];
            for k in 1..4 {
                if i >= k {
                    s += a[4 * i + k] * x[i - k];
                }
                if i + k < n {
                    s += a[4 * (i + k) + k] * x[i + k];
                }
            }
            s
        };
        for i in (0..3).chain(n - 3..n) {
            y[i] = edge(i);
        }
        for i in 3..n - 3 {
            let r = &a[4 * i..4 * i + 4];
            y[i] = r[0] * x[i]
                + (r[1] * x[i - 1] + r[2] * x[i - 2] + r[3] * x[i - 3])
                + (a[4 * (i + 1) + 1] * x[i + 1]
                    + a[4 * (i + 2) + 2] * x[i + 2]
                    + a[4 * (i + 3) + 3] * x[i + 3]);
        }
    }
}

/// LDLᵀ factorisation (no pivoting) of a symmetric banded matrix.
#[derive(Debug, Clone)]
pub struct Ldl {
    n: usize,
    bw: usize,
    /// Unit lower factor in band storage (the diagonal slot holds D).
    data: Vec<f64>,
    negatives: usize,
}

impl Ldl {
    /// Factorises `K − σ M`. Zero pivots are nudged so the inertia count stays defined.
    pub fn shifted(k: &SymBand, m: &SymBand, sigma: f64) -> Ldl {
        let mut f = Ldl {
            n: k.n,
            bw: k.bw,
            data: vec![0.0; k.data.len()],
            negatives: 0,
        };
        f.refactor(k, m, sigma);
        f
    }

    /// Refactorises in place for `K − σ M` (same order and bandwidth), reusing the storage.
    fn refactor(&mut self, k: &SymBand, m: &SymBand, sigma: f64) {
        assert_eq!(k.bw, m.bw, "K and M must share a bandwidth");
        let n = k.n;
        let bw = k.bw;
        let w = bw + 1;
        let data = &mut self.data;
        for ((d, a), b) in data.iter_mut().zip(&k.data).zip(&m.data) {
            *d = a - sigma * b;
        }
        let tiny = tiny_pivot(k);
        if bw == 3 {
            self.negatives = factor_bw3(data, n, tiny);
            return;
        }
        let mut negatives = 0;
        for i in 0..n {
            let lo = i.saturating_sub(bw);
            // Row i of L: L[i][j] = (A[i][j] − Σ_{kk<j} L[i][kk] L[j][kk] D[kk]) / D[j].
            let (head, row) = data.split_at_mut(i * w);
            let row = &mut row[..w];
            for j in lo..i {
                let mut s = row[i - j];
                let rj = &head[j * w..j * w + w];
                for kk in lo.max(j.saturating_sub(bw))..j {
                    s -= row[i - kk] * rj[j - kk] * head[kk * w];
                }
                row[i - j] = s / rj[0];
            }
            let mut d = row[0];
            for kk in lo..i {
                let l = row[i - kk];
                d -= l * l * head[kk * w];
            }
            if d.abs() < tiny {
                d = if d < 0.0 { -tiny } else { tiny };
            }
            if d < 0.0 {
                negatives += 1;
            }
            row[0] = d;
        }
        self.negatives = negatives;
    }

    /// Number of negative pivots = number of eigenvalues of `K φ = λ M φ` below σ.
    pub fn negatives(&self) -> usize {
        self.negatives
    }

    /// Solves `(K − σM) x = b` in place.
    pub fn solve(&self, x: &mut [f64]) {
        let w = self.bw + 1;
        let n = self.n;
        if self.bw == 3 {
            // Unrolled: the same operations in the same order as the general loops below.
            for i in 0..n {
                let r = &self.data[i * 4..i * 4 + 4];
                let mut s = x[i];
                if i >= 3 {
                    s -= r[3] * x[i - 3];
                }
                if i >= 2 {
                    s -= r[2] * x[i - 2];
                }
                if i >= 1 {
                    s -= r[1] * x[i - 1];
                }
                x[i] = s;
            }
            for i in 0..n {
                x[i] /= self.data[i * 4];
            }
            for i in (0..n).rev() {
                let mut s = x[i];
                if i + 1 < n {
                    s -= self.data[(i + 1) * 4 + 1] * x[i + 1];
                }
                if i + 2 < n {
                    s -= self.data[(i + 2) * 4 + 2] * x[i + 2];
                }
                if i + 3 < n {
                    s -= self.data[(i + 3) * 4 + 3] * x[i + 3];
                }
                x[i] = s;
            }
            return;
        }
        for i in 0..n {
            let lo = i.saturating_sub(self.bw);
            let mut s = x[i];
            for j in lo..i {
                s -= self.data[i * w + (i - j)] * x[j];
            }
            x[i] = s;
        }
        for i in 0..n {
            x[i] /= self.data[i * w];
        }
        for i in (0..n).rev() {
            let hi = (i + self.bw).min(n - 1);
            let mut s = x[i];
            for j in (i + 1)..=hi {
                s -= self.data[j * w + (j - i)] * x[j];
            }
            x[i] = s;
        }
    }

    /// The entries of `(K − σM)⁻¹` inside the band (selected inversion, Takahashi's
    /// recurrence `Z = D⁻¹L⁻¹ + (I − Lᵀ) Z` from the last row up), at O(n·bw²) cost: every
    /// point flexibility `bᵀ(K − σM)⁻¹b` of a load `b` spread over one element's dofs follows
    /// without a solve.
    pub fn inverse_band(&self) -> SymBand {
        let (n, bw) = (self.n, self.bw);
        let w = bw + 1;
        let mut z = SymBand::zeros(n, bw);
        for i in (0..n).rev() {
            let hi = (i + bw).min(n - 1);
            // Off-diagonal Z_ji, j > i: −Σ_k L_ki Z_kj over i < k <= i + bw.
            for j in ((i + 1)..=hi).rev() {
                let mut s = 0.0;
                for kk in (i + 1)..=hi {
                    s -= self.data[kk * w + (kk - i)] * z.get(kk, j);
                }
                z.data[j * w + (j - i)] = s;
            }
            let mut s = 1.0 / self.data[i * w];
            for kk in (i + 1)..=hi {
                s -= self.data[kk * w + (kk - i)] * z.get(kk, i);
            }
            z.data[i * w] = s;
        }
        z
    }
}

/// Eigenpairs of `K φ = λ M φ`, ascending, with `φᵀ M φ = 1`.
#[derive(Debug, Clone)]
pub struct EigenPairs {
    /// Eigenvalues λ = ω², (rad/s)².
    pub values: Vec<f64>,
    /// Eigenvectors, one `Vec` of length n each.
    pub vectors: Vec<Vec<f64>>,
}

/// In-place LDLᵀ of a half-bandwidth-3 band (the Hermite beam): row i holds
/// `[A_ii, A_i,i−1, A_i,i−2, A_i,i−3]` on entry and `[D_i, L_i,i−1, L_i,i−2, L_i,i−3]` on exit.
/// Returns the number of negative pivots.
fn factor_bw3(data: &mut [f64], n: usize, tiny: f64) -> usize {
    let mut negatives = 0;
    // Rolling copies of the last three rows: d[k], and L entries of row i−1 and i−2.
    let (mut d1, mut d2, mut d3) = (1.0f64, 1.0f64, 1.0f64); // D_{i−1}, D_{i−2}, D_{i−3}
    let (mut l1_1, mut l1_2) = (0.0f64, 0.0f64); // L_{i−1,i−2}, L_{i−1,i−3}
    let mut l2_1 = 0.0f64; // L_{i−2,i−3}
    for i in 0..n {
        let row = &mut data[i * 4..i * 4 + 4];
        let a0 = row[0];
        let a1 = if i >= 1 { row[1] } else { 0.0 };
        let a2 = if i >= 2 { row[2] } else { 0.0 };
        let a3 = if i >= 3 { row[3] } else { 0.0 };
        let l3 = if i >= 3 { a3 / d3 } else { 0.0 };
        let l2 = if i >= 2 {
            (a2 - l3 * l2_1 * d3) / d2
        } else {
            0.0
        };
        let l1 = if i >= 1 {
            (a1 - l3 * l1_2 * d3 - l2 * l1_1 * d2) / d1
        } else {
            0.0
        };
        let mut d = a0 - l3 * l3 * d3 - l2 * l2 * d2 - l1 * l1 * d1;
        if d.abs() < tiny {
            d = if d < 0.0 { -tiny } else { tiny };
        }
        if d < 0.0 {
            negatives += 1;
        }
        row[0] = d;
        row[1] = l1;
        row[2] = l2;
        row[3] = l3;
        // Roll: row i becomes i−1.
        l2_1 = l1_1;
        l1_1 = l1;
        l1_2 = l2;
        d3 = d2;
        d2 = d1;
        d1 = d;
    }
    negatives
}

/// Shifts evaluated together in one streaming inertia pass: independent recurrences interleaved,
/// so the latency of one row's division overlaps the others'.
const LANES: usize = 4;

/// The LDLᵀ recurrence of `K − σ_l M` for half-bandwidth 3 at [`LANES`] shifts, row by row,
/// keeping only the last three rows (written with `U_ij = L_ij D_j`, so each row costs one
/// division). The inertia counts read the sign of each pivot, the interleaved factorisation
/// of the vector phase stores `1/D` and `L`; both run this one recurrence, so a count and a
/// factor at the same shift see the same pivots to the bit.
pub(super) struct Bw3Recurrence {
    // 1/D of rows i−1, i−2, i−3; U_{i−1,i−2}, U_{i−1,i−3}, U_{i−2,i−3}, per lane.
    r1: [f64; LANES],
    r2: [f64; LANES],
    r3: [f64; LANES],
    u11: [f64; LANES],
    u12: [f64; LANES],
    u21: [f64; LANES],
}

/// One row of [`Bw3Recurrence`] at one lane: the pivot `D_i` (nudged off zero), `1/D_i` and
/// `L_i,i−1`, `L_i,i−2`, `L_i,i−3`.
pub(super) struct Bw3Row {
    pub d: f64,
    pub r: f64,
    pub l1: f64,
    pub l2: f64,
    pub l3: f64,
}

impl Bw3Recurrence {
    /// The state before row 0 (rows above the matrix act as unit pivots with zero coupling).
    #[inline(always)]
    pub(super) fn new() -> Self {
        Bw3Recurrence {
            r1: [1.0; LANES],
            r2: [1.0; LANES],
            r3: [1.0; LANES],
            u11: [0.0; LANES],
            u12: [0.0; LANES],
            u21: [0.0; LANES],
        }
    }

    /// Advances lane `l` by the row `kr`, `mr` (`[A_ii, A_i,i−1, A_i,i−2, A_i,i−3]` of K and M)
    /// at shift `s`.
    #[inline(always)]
    pub(super) fn row(&mut self, l: usize, kr: &[f64], mr: &[f64], s: f64, tiny: f64) -> Bw3Row {
        let a0 = kr[0] - s * mr[0];
        let a1 = kr[1] - s * mr[1];
        let a2 = kr[2] - s * mr[2];
        let a3 = kr[3] - s * mr[3];
        let l3 = a3 * self.r3[l];
        let u2 = a2 - l3 * self.u21[l];
        let l2 = u2 * self.r2[l];
        let u1 = a1 - l3 * self.u12[l] - l2 * self.u11[l];
        let l1 = u1 * self.r1[l];
        let mut d = a0 - l3 * a3 - l2 * u2 - l1 * u1;
        if d.abs() < tiny {
            d = if d < 0.0 { -tiny } else { tiny };
        }
        let r = 1.0 / d;
        self.u21[l] = self.u11[l];
        self.u12[l] = u2;
        self.u11[l] = u1;
        self.r3[l] = self.r2[l];
        self.r2[l] = self.r1[l];
        self.r1[l] = r;
        Bw3Row { d, r, l1, l2, l3 }
    }
}

/// Pivots below this fraction of the largest stiffness diagonal are nudged (as in [`Ldl`]).
fn tiny_pivot(k: &SymBand) -> f64 {
    let w = k.bw + 1;
    1e-14
        * (0..k.n)
            .map(|i| k.data[i * w].abs())
            .fold(0.0, f64::max)
            .max(1e-300)
}

/// `aᵀb` with independent partial sums (a single running sum is a chain of dependent
/// additions, many times slower, and the eigen-solver spends much of its vector phase here).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    // Sixteen partial sums: four 256-bit accumulators, so the additions of one do not wait
    // for the others' (fixed order: deterministic).
    let mut acc = [0.0f64; 16];
    let len = a.len().min(b.len());
    let n16 = len / 16 * 16;
    for (x, y) in a[..n16].chunks_exact(16).zip(b[..n16].chunks_exact(16)) {
        let x: &[f64; 16] = x.try_into().expect("chunks of 16");
        let y: &[f64; 16] = y.try_into().expect("chunks of 16");
        for l in 0..16 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut tail = 0.0;
    for i in n16..len {
        tail += a[i] * b[i];
    }
    let mut s4 = [0.0f64; 4];
    for l in 0..4 {
        s4[l] = (acc[l] + acc[l + 4]) + (acc[l + 8] + acc[l + 12]);
    }
    (s4[0] + s4[1]) + (s4[2] + s4[3]) + tail
}

/// `y ← y + a x`.
#[inline(always)]
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

/// An isolating interval: (lo, hi, count below lo, count below hi).
type Interval = (f64, f64, usize, usize);

/// Intervals narrower than this (relative) that still hold several eigenvalues are kept as one
/// numerically multiple eigenvalue.
const CLUSTER_WIDTH: f64 = 1e-12;

/// Consecutive eigenvalues closer than this (relative) get their vectors computed together, each
/// M-orthogonalised against the ones before: independent inverse iterations cannot resolve
/// vectors of such near-degenerate pairs (the pinned ends make mirror-image end modes whose
/// splitting is far below rounding of the pencil).
const ORTHO_GAP: f64 = 1e-4;

/// The lowest `count` eigenpairs of the symmetric-definite banded pencil `(K, M)`.
///
/// `K` must be positive definite (the beam is pinned at both ends) and `M` positive definite.
///
/// 1. **Isolation**: bisection on the inertia count (Sylvester), breadth-first, with the
///    midpoints of four intervals evaluated in one streaming pass.
/// 2. **Refinement**: safeguarded Newton on det(K − σM) inside each isolating interval (the
///    logarithmic derivative comes from the same streaming pass; a step that leaves the interval
///    is replaced by bisection, and every iterate's count shrinks the interval).
/// 3. **Vectors**: inverse iteration at the converged shift, two solves from a deterministic
///    start (one for a single eigenvalue with [`SolveOptions::single_solves`] = 1); eigenvalues
///    closer than 1e-4 (relative) are grouped and M-orthogonalised within the group; the
///    eigenvalue is the Rayleigh quotient of the vector.
///
/// Steps 2 and 3 run on the rayon pool over contiguous chunks of intervals/groups (inside a
/// rayon worker, on that worker's pool: no threads of its own); the arithmetic of a chunk does
/// not depend on the split, so the result is bit-identical whatever the thread count.
pub fn lowest_eigenpairs(k: &SymBand, m: &SymBand, count: usize) -> EigenPairs {
    let em = lowest_eigenpairs_rows(k, m, count, 0);
    let nm = em.values.len();
    let vectors = (0..nm)
        .map(|j| (0..k.order()).map(|i| em.rows[i * nm + j]).collect())
        .collect();
    EigenPairs {
        values: em.values,
        vectors,
    }
}

/// Eigenpairs as one row-major matrix: row i holds component i of every mode.
#[derive(Debug, Clone)]
pub struct EigenRows {
    /// Eigenvalues λ = ω², ascending, (rad/s)².
    pub values: Vec<f64>,
    /// `rows[i · NM + j]` = component i of mode j (M-normalised), for i < n; then the requested
    /// number of extra rows of zeros.
    pub rows: Vec<f64>,
}

/// As [`lowest_eigenpairs`], but the vectors come as rows (component-major), the layout in which
/// a modal model reads them (all modes at one degree of freedom), with `extra_rows` rows of
/// zeros appended (for constrained degrees of freedom). The Löwdin correction writes this
/// matrix directly, so no per-mode vectors are copied or transposed afterwards.
pub fn lowest_eigenpairs_rows(
    k: &SymBand,
    m: &SymBand,
    count: usize,
    extra_rows: usize,
) -> EigenRows {
    lowest_eigenpairs_rows_with(k, m, count, extra_rows, &SolveOptions::default())
}

/// How the eigen-solver starts and how far it iterates the vectors ([`lowest_eigenpairs_rows_with`]).
#[derive(Debug, Clone, Copy)]
pub struct SolveOptions<'a> {
    /// Inverse-iteration solves per single (well separated) eigenvalue, at least 1. The default,
    /// 2, leaves only rounding; 1 leaves each unwanted component at most |λ − σ|/gap of the
    /// mode's (σ the Newton-converged shift, gap the relative distance to the next eigenvalue,
    /// at least 1e-4 outside a near-degenerate group, which always takes 2).
    pub single_solves: usize,
    /// Eigenvalues of a nearby pencil (ascending, (rad/s)²), e.g. a window of the same line with
    /// its joints shifted: the midpoints between them are tried as isolating points (one
    /// inertia count each instead of a bisection; an interval whose count is not one is bisected
    /// as usual), and each one is Newton's start inside its interval. The pencil's eigenvalues
    /// are found whatever these are (the counts decide); they only change how fast.
    pub near: Option<&'a [f64]>,
    /// The symmetric (Löwdin) orthogonalisation of each vector against its 12 neighbours on
    /// each side. Without it the vectors are M-normalised, M-orthogonalised within each
    /// near-degenerate group, and between the others orthogonal to |λ − σ|/gap (the
    /// inverse iteration's leftover), which the caller checks.
    pub lowdin: bool,
}

impl Default for SolveOptions<'_> {
    fn default() -> Self {
        SolveOptions {
            single_solves: vectors::INVERSE_SOLVES,
            near: None,
            lowdin: true,
        }
    }
}

/// [`lowest_eigenpairs_rows`] with the start and the vector iterations of `opt` (the default
/// options give the same bits as [`lowest_eigenpairs_rows`]).
pub fn lowest_eigenpairs_rows_with(
    k: &SymBand,
    m: &SymBand,
    count: usize,
    extra_rows: usize,
    opt: &SolveOptions,
) -> EigenRows {
    assert_eq!(k.bw, m.bw, "K and M must share a bandwidth");
    let n = k.order();
    let count = count.min(n);
    if count == 0 {
        return EigenRows {
            values: Vec::new(),
            rows: Vec::new(),
        };
    }
    let tiny = tiny_pivot(k);
    let (intervals, centre) = match opt.near.and_then(|e| warm_intervals(k, m, e, count, tiny)) {
        Some(warm) => warm,
        None => {
            let iv = cold_intervals(k, m, count, tiny);
            let centre = iv.iter().map(|iv| 0.5 * (iv.0 + iv.1)).collect();
            (iv, centre)
        }
    };
    eigenpairs_in(k, m, count, extra_rows, opt, &intervals, &centre, tiny)
}

/// The isolating intervals of the lowest `count` eigenvalues by bisection from a bracket.
fn cold_intervals(k: &SymBand, m: &SymBand, count: usize, tiny: f64) -> Vec<Interval> {
    // Bracket: the upper bound grows by 4⁴ per pass until it holds `count` eigenvalues.
    let (mut lo_b, mut c_lo_b) = (0.0, 0usize);
    let mut hi = 1.0;
    let mut passes = 0;
    let c_hi = loop {
        passes += 1;
        let sig = [hi, 4.0 * hi, 16.0 * hi, 64.0 * hi];
        let c = counts(k, m, &sig, tiny);
        if let Some(l) = (0..LANES).find(|&l| c[l] >= count) {
            if l > 0 {
                (lo_b, c_lo_b) = (sig[l - 1], c[l - 1]);
            }
            hi = sig[l];
            break c[l];
        }
        (lo_b, c_lo_b) = (sig[LANES - 1], c[LANES - 1]);
        if passes >= 64 || !(hi * 256.0).is_finite() {
            // No finite shift holds `count` eigenvalues (a degenerate pencil): return what the
            // last bracket holds; the caller checks the count.
            hi = sig[LANES - 1];
            break c[LANES - 1];
        }
        hi *= 256.0;
    };
    let mut intervals = isolate(k, m, (0.0, lo_b, 0, c_lo_b), count, tiny);
    intervals.extend(isolate(k, m, (lo_b, hi, c_lo_b, c_hi), count, tiny));
    intervals.sort_by_key(|iv| iv.2);
    intervals
}

/// The isolating intervals of the lowest `count` eigenvalues from the eigenvalues `near` of a
/// nearby pencil, and the centre of each (the near eigenvalue it holds, or its midpoint): the
/// inertia counts at the midpoints between consecutive near values (and one past the last)
/// split the axis; a piece holding one eigenvalue is an isolating interval as it is, one holding
/// several is bisected. `None` when the near values do not reach `count` eigenvalues.
fn warm_intervals(
    k: &SymBand,
    m: &SymBand,
    near: &[f64],
    count: usize,
    tiny: f64,
) -> Option<(Vec<Interval>, Vec<f64>)> {
    let nn = near.len();
    if nn < 2 || near.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return None;
    }
    let mut cuts: Vec<f64> = near.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    cuts.push(near[nn - 1] + 0.5 * (near[nn - 1] - near[nn - 2]));
    if cuts.windows(2).any(|w| !(w[1] > w[0])) {
        return None;
    }
    let mut c = Vec::with_capacity(cuts.len());
    for batch in cuts.chunks(LANES) {
        let sig: [f64; LANES] = std::array::from_fn(|l| batch[l.min(batch.len() - 1)]);
        let cs = counts(k, m, &sig, tiny);
        c.extend_from_slice(&cs[..batch.len()]);
    }
    if *c.last()? < count {
        return None;
    }
    let mut intervals = Vec::new();
    let (mut lo, mut c_lo) = (0.0, 0usize);
    for (&hi, &c_hi) in cuts.iter().zip(&c) {
        let c_hi = c_hi.max(c_lo);
        if c_lo >= count {
            break;
        }
        match c_hi - c_lo {
            0 => {}
            1 => intervals.push((lo, hi, c_lo, c_hi)),
            _ => intervals.extend(isolate(k, m, (lo, hi, c_lo, c_hi), count, tiny)),
        }
        (lo, c_lo) = (hi, c_hi);
    }
    intervals.sort_by_key(|iv| iv.2);
    let centre = intervals
        .iter()
        .map(|&(lo, hi, c_lo, _)| match near.get(c_lo) {
            Some(&e) if e > lo && e < hi => e,
            _ => 0.5 * (lo + hi),
        })
        .collect();
    Some((intervals, centre))
}

/// Refinement and vectors of the eigenvalues in the isolating `intervals` (ascending by count,
/// with their Newton starts `centre`), M-orthonormalised into rows.
#[allow(clippy::too_many_arguments)]
fn eigenpairs_in(
    k: &SymBand,
    m: &SymBand,
    count: usize,
    extra_rows: usize,
    opt: &SolveOptions,
    intervals: &[Interval],
    centre: &[f64],
    tiny: f64,
) -> EigenRows {
    // Refinement: one estimate per eigenvalue index (a multiple interval gives its midpoint).
    let ix: Vec<usize> = (0..intervals.len()).collect();
    let estimates: Vec<f64> = parallel_pieces(
        &ix,
        || (),
        |_, part| {
            let single: Vec<usize> = part
                .iter()
                .copied()
                .filter(|&i| intervals[i].3 - intervals[i].2 == 1)
                .collect();
            let mut refined = refine_all(k, m, intervals, centre, &single, tiny).into_iter();
            part.iter()
                .map(|&i| intervals[i])
                .flat_map(|iv| {
                    let copies = iv.3.min(count).saturating_sub(iv.2);
                    let v = if iv.3 - iv.2 == 1 {
                        refined.next().expect("one value per single interval")
                    } else {
                        0.5 * (iv.0 + iv.1)
                    };
                    (0..copies).map(move |_| v)
                })
                .collect()
        },
    );
    // Groups of near-degenerate eigenvalues: [first, end) index ranges.
    let mut groups: Vec<(usize, usize)> = Vec::new();
    for (j, &v) in estimates.iter().enumerate() {
        match groups.last_mut() {
            Some(g) if v - estimates[j - 1] <= ORTHO_GAP * v.abs() => g.1 = j + 1,
            _ => groups.push((j, j + 1)),
        }
    }
    let workspaces = || (Workspace::new(k, m), LaneWorkspace::new(k, m));
    let solves = opt.single_solves.max(1);
    let mut pairs: Vec<Pair> = parallel_pieces(&groups, workspaces, |(ws, lanes), part| {
        if k.bw != 3 {
            return part
                .iter()
                .flat_map(|&(a, b)| ws.group_vectors(&estimates[a..b], a))
                .collect();
        }
        // Single eigenvalues go through the interleaved lanes, [`LANES`] at a time; a
        // near-degenerate group needs its members in sequence (each orthogonalised against the
        // ones before inside the iteration), so it takes the one-at-a-time path. Every lane's
        // arithmetic is its own, so the result does not depend on how singles are batched.
        let mut out: Vec<(usize, Pair)> = Vec::new();
        let mut batch: Vec<usize> = Vec::with_capacity(LANES);
        for &(a, b) in part {
            if b - a == 1 {
                batch.push(a);
                if batch.len() == LANES {
                    out.extend(lanes.vectors(&estimates, &batch, solves));
                    batch.clear();
                }
            } else if b - a <= LANES {
                out.extend(lanes.group(&estimates, a, b));
            } else {
                out.extend((a..b).zip(ws.group_vectors(&estimates[a..b], a)));
            }
        }
        if !batch.is_empty() {
            out.extend(lanes.vectors(&estimates, &batch, solves));
        }
        out.sort_by_key(|(j, _)| *j);
        out.into_iter().map(|(_, p)| p).collect()
    });
    // Rayleigh quotients inside a near-degenerate group may come out of order by rounding.
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let rows = if opt.lowdin {
        symmetric_orthogonalisation(m, &pairs, extra_rows)
    } else {
        transpose_rows(&pairs, k.order(), extra_rows)
    };
    let values = pairs.into_iter().map(|p| p.0).collect();
    EigenRows { values, rows }
}

/// The vectors of `pairs` as rows (`rows[i · NM + j]` = component i of vector j), with
/// `extra_rows` rows of zeros appended; in tiles of rows so that each vector's slice is read
/// once.
fn transpose_rows(pairs: &[Pair], n: usize, extra_rows: usize) -> Vec<f64> {
    const TILE: usize = 64;
    let nm = pairs.len();
    let mut rows = vec![0.0; (n + extra_rows) * nm];
    for i0 in (0..n).step_by(TILE) {
        let i1 = (i0 + TILE).min(n);
        for (j, p) in pairs.iter().enumerate() {
            for (i, &v) in p.1[i0..i1].iter().enumerate() {
                rows[(i0 + i) * nm + j] = v;
            }
        }
    }
    rows
}

/// (eigenvalue, φ).
type Pair = (f64, Vec<f64>);

#[cfg(test)]
mod tests {
    use super::inertia::{
        counts_and_slopes_bw3, counts_and_slopes_bw3_body, counts_bw3, counts_bw3_body,
    };
    use super::lowdin::{lowdin_coefficients, lowdin_rows, mirror_coefficients};
    use super::vectors::start_component;
    use super::*;

    /// Fixed–fixed spring–mass chain of `n` unit masses and springs, stored with half-bandwidth
    /// `bw` (≥ 1; the extra diagonals stay zero).
    fn chain(n: usize, bw: usize) -> (SymBand, SymBand) {
        let mut k = SymBand::zeros(n, bw);
        let mut m = SymBand::zeros(n, bw);
        for i in 0..n {
            k.add(i, i, 2.0);
            m.add(i, i, 1.0);
            if i + 1 < n {
                k.add(i + 1, i, -1.0);
            }
        }
        (k, m)
    }

    /// The chain's eigenvalue j (from 0): λ_j = 2 (1 − cos((j + 1)π/(n + 1))).
    fn chain_exact(j: usize, n: usize) -> f64 {
        2.0 * (1.0 - ((j + 1) as f64 * std::f64::consts::PI / (n as f64 + 1.0)).cos())
    }

    /// Fixed–fixed spring–mass chain: λ_j = 2k/m (1 − cos(jπ/(n+1))).
    #[test]
    fn chain_eigenvalues_match_closed_form() {
        let n = 40;
        let (k, m) = chain(n, 1);
        let e = lowest_eigenpairs(&k, &m, 10);
        assert_chain_modes(&e, &m, n);
        let mut mx = vec![0.0; n];
        m.mul_vec(&e.vectors[3], &mut mx);
        assert!((dot(&e.vectors[3], &mx) - 1.0).abs() < 1e-12);
    }

    /// `e` holds the lowest eigenvalues of the `n`-mass chain (closed form, to 1e-12 relative)
    /// and M-orthonormal vectors (to 1e-10).
    fn assert_chain_modes(e: &EigenPairs, m: &SymBand, n: usize) {
        for (j, &l) in e.values.iter().enumerate() {
            let exact = chain_exact(j, n);
            assert!(
                (l - exact).abs() < 1e-12 * exact,
                "mode {j}: {l} vs {exact}"
            );
            let mut mx = vec![0.0; n];
            m.mul_vec(&e.vectors[j], &mut mx);
            for (i, v) in e.vectors.iter().enumerate() {
                let d = dot(v, &mx) - if i == j { 1.0 } else { 0.0 };
                assert!(d.abs() < 1e-10, "modes {i}, {j}: {d:e}");
            }
        }
    }

    /// A symmetric positive-definite pencil of half-bandwidth 3 (diagonally dominant, entries
    /// from a fixed hash), like the beam's but with no structure to hide behind.
    fn band3_pencil(n: usize) -> (SymBand, SymBand) {
        let mut k = SymBand::zeros(n, 3);
        let mut m = SymBand::zeros(n, 3);
        for i in 0..n {
            k.add(i, i, 10.0 + start_component(i, 1));
            m.add(i, i, 4.0 + start_component(i, 2));
            for d in 1..=3 {
                if i >= d {
                    k.add(i, i - d, -start_component(i, 10 + d));
                    m.add(i, i - d, 0.3 * start_component(i, 20 + d));
                }
            }
        }
        (k, m)
    }

    /// The AVX2 builds must give the same bits as the baseline build (no fused multiply–add is
    /// enabled, lanes are independent): checked on every kernel that has both.
    #[test]
    fn simd_and_baseline_builds_agree_bit_for_bit() {
        let (k, m) = band3_pencil(97);
        let tiny = tiny_pivot(&k);
        let sig = [0.7, 1.3, 2.9, 5.1];
        assert_eq!(
            counts_bw3(&k, &m, &sig, tiny),
            counts_bw3_body(&k, &m, &sig, tiny)
        );
        let (c1, s1) = counts_and_slopes_bw3(&k, &m, &sig, tiny);
        let (c2, s2) = counts_and_slopes_bw3_body(&k, &m, &sig, tiny);
        assert_eq!(c1, c2);
        assert_eq!(s1.map(f64::to_bits), s2.map(f64::to_bits));
        let est = [0.81, 0.83, 1.7, 2.2, 2.3];
        let (mut a, mut b) = (LaneWorkspace::new(&k, &m), LaneWorkspace::new(&k, &m));
        let bits = |v: Vec<(usize, Pair)>| -> Vec<(usize, u64, Vec<u64>)> {
            v.into_iter()
                .map(|(j, (l, x))| (j, l.to_bits(), x.into_iter().map(f64::to_bits).collect()))
                .collect()
        };
        assert_eq!(
            bits(a.vectors(&est, &[0, 2, 3], 2)),
            bits(b.vectors_body(&est, &[0, 2, 3], 2))
        );
        assert_eq!(bits(a.group(&est, 0, 2)), bits(b.group_body(&est, 0, 2)));
        let e = lowest_eigenpairs(&k, &m, 12);
        let pairs: Vec<Pair> = e.values.iter().copied().zip(e.vectors).collect();
        let part: Vec<usize> = (0..pairs.len()).collect();
        let mut plain = lowdin_coefficients(&m, &pairs, &part);
        mirror_coefficients(&mut plain);
        let dispatched = symmetric_orthogonalisation(&m, &pairs, 0);
        let mut rows = vec![0.0; 97 * pairs.len()];
        lowdin_rows(&pairs, &plain, 0, &mut rows);
        assert_eq!(
            rows.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            dispatched.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }

    /// A warm start (the eigenvalues of a nearby pencil, good or poor) and one solve per single
    /// eigenvalue find the same spectrum as the cold default: every eigenvalue to 1e-12
    /// relative, the vectors M-orthonormal to 1e-9 and with residual ‖Kφ − λMφ‖ / ‖λMφ‖ below
    /// 1e-9. The near values come from the pencil with one diagonal entry changed (most pieces
    /// hold one eigenvalue), from the chain (a poor start: bisected), and are the pencil's own.
    #[test]
    fn a_warm_start_and_one_solve_find_the_cold_spectrum() {
        let n = 300;
        let (k, m) = band3_pencil(n);
        let cold = lowest_eigenpairs_rows(&k, &m, 80, 0);
        let mut k2 = k.clone();
        k2.add(150, 150, 0.05);
        let shifted = lowest_eigenpairs_rows(&k2, &m, 90, 0).values;
        let chain = lowest_eigenpairs(&chain(n, 3).0, &chain(n, 3).1, 90).values;
        for near in [&shifted, &chain, &cold.values] {
            let opt = SolveOptions {
                single_solves: 1,
                near: Some(near),
                lowdin: true,
            };
            let warm = lowest_eigenpairs_rows_with(&k, &m, 80, 0, &opt);
            assert_eq!(warm.values.len(), 80);
            for (a, b) in warm.values.iter().zip(&cold.values) {
                assert!((a - b).abs() < 1e-12 * b, "{a} vs {b}");
            }
            let nm = warm.values.len();
            let col = |j: usize| -> Vec<f64> { (0..n).map(|i| warm.rows[i * nm + j]).collect() };
            let cols: Vec<Vec<f64>> = (0..nm).map(col).collect();
            let mut worst = (0.0f64, 0.0f64);
            for (j, x) in cols.iter().enumerate() {
                let (mut kx, mut mx) = (vec![0.0; n], vec![0.0; n]);
                k.mul_vec(x, &mut kx);
                m.mul_vec(x, &mut mx);
                let l = warm.values[j];
                let r: f64 = kx.iter().zip(&mx).map(|(a, b)| (a - l * b).powi(2)).sum();
                let s: f64 = mx.iter().map(|b| (l * b).powi(2)).sum();
                worst.0 = worst.0.max((r / s).sqrt());
                for (i, y) in cols.iter().enumerate() {
                    let d = dot(y, &mx) - if i == j { 1.0 } else { 0.0 };
                    worst.1 = worst.1.max(d.abs());
                }
            }
            assert!(worst.0 < 1e-9 && worst.1 < 1e-9, "{worst:?}");
        }
        // Near values that do not reach the count fall back to the cold bracket.
        let few = &cold.values[..10];
        let opt = SolveOptions {
            single_solves: 2,
            near: Some(few),
            lowdin: true,
        };
        let e = lowest_eigenpairs_rows_with(&k, &m, 80, 0, &opt);
        assert_eq!(
            e.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            cold.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }

    /// The lane and group paths against the closed form on a pencil with known spectrum: the
    /// chain of the test above embedded in half-bandwidth 3 (its extra diagonals zero).
    #[test]
    fn lane_paths_match_the_chain_closed_form() {
        let n = 60;
        let (k, m) = chain(n, 3);
        let e = lowest_eigenpairs(&k, &m, 20);
        assert_chain_modes(&e, &m, n);
    }

    /// The spectrum is the same bits whatever the size of the rayon pool (1, 2, 3, 5 threads): every
    /// phase's result depends on its own items only, not on how they were split or scheduled.
    #[test]
    fn result_is_independent_of_the_thread_count() {
        let (k, m) = band3_pencil(400);
        let run = |t: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap();
            let e = pool.install(|| lowest_eigenpairs_rows(&k, &m, 60, 1));
            (
                e.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                e.rows.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            )
        };
        let one = run(1);
        assert_eq!(one.0.len(), 60);
        for t in [2, 3, 5] {
            assert!(run(t) == one, "{t} threads differ from 1");
        }
    }
}
