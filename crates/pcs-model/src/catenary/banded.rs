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
    ($(#[$m:meta])* fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $body:path;) => {
        $(#[$m])*
        fn $name($($arg: $ty),*) $(-> $ret)? {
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
    ($(#[$m:meta])* method $name:ident(&mut $sty:ty $(, $arg:ident: $ty:ty)* $(,)?) -> $ret:ty = $body:ident;) => {
        $(#[$m])*
        fn $name(&mut self, $($arg: $ty),*) -> $ret {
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

/// Pivots below this fraction of the largest stiffness diagonal are nudged (as in [`Ldl`]).
fn tiny_pivot(k: &SymBand) -> f64 {
    let w = k.bw + 1;
    1e-14
        * (0..k.n)
            .map(|i| k.data[i * w].abs())
            .fold(0.0, f64::max)
            .max(1e-300)
}

dual_build! {
    /// Inertia counts of `K − σ_l M` for [`LANES`] shifts at once, for half-bandwidth 3, without
    /// storing the factor: only the last three rows of the LDLᵀ recurrence are kept. Written with
    /// `U_ij = L_ij D_j`, so each row costs one division.
    fn counts_bw3(k: &SymBand, m: &SymBand, sig: &[f64; LANES], tiny: f64) -> [usize; LANES] = counts_bw3_body;
}

/// The body of [`counts_bw3`], compiled twice: for the baseline target and with AVX2 (the
/// lanes then fill one 256-bit register). No fused multiply–add is enabled, so both builds do
/// the same IEEE operations and give bit-identical results.
#[inline(always)]
fn counts_bw3_body(k: &SymBand, m: &SymBand, sig: &[f64; LANES], tiny: f64) -> [usize; LANES] {
    let mut neg = [0usize; LANES];
    // 1/D of rows i−1, i−2, i−3; U_{i−1,i−2}, U_{i−1,i−3}, U_{i−2,i−3}.
    let (mut r1, mut r2, mut r3) = ([1.0f64; LANES], [1.0f64; LANES], [1.0f64; LANES]);
    let (mut u11, mut u12, mut u21) = ([0.0f64; LANES], [0.0f64; LANES], [0.0f64; LANES]);
    // Rows i < 3 hold zeros outside the matrix (never written by `add`), so no special start.
    for (kr, mr) in k.data.chunks_exact(4).zip(m.data.chunks_exact(4)) {
        for l in 0..LANES {
            let s = sig[l];
            let a0 = kr[0] - s * mr[0];
            let a1 = kr[1] - s * mr[1];
            let a2 = kr[2] - s * mr[2];
            let a3 = kr[3] - s * mr[3];
            let l3 = a3 * r3[l];
            let u2 = a2 - l3 * u21[l];
            let l2 = u2 * r2[l];
            let u1 = a1 - l3 * u12[l] - l2 * u11[l];
            let l1 = u1 * r1[l];
            let mut d = a0 - l3 * a3 - l2 * u2 - l1 * u1;
            if d.abs() < tiny {
                d = if d < 0.0 { -tiny } else { tiny };
            }
            neg[l] += usize::from(d < 0.0);
            u21[l] = u11[l];
            u12[l] = u2;
            u11[l] = u1;
            r3[l] = r2[l];
            r2[l] = r1[l];
            r1[l] = 1.0 / d;
        }
    }
    neg
}

dual_build! {
    /// One streaming pass at [`LANES`] shifts (half-bandwidth 3): the inertia counts and the
    /// logarithmic derivatives `S = d/dσ ln|det(K − σM)| = Σ_i D_i'/D_i = −Σ_j 1/(λ_j − σ)`, by
    /// differentiating the LDLᵀ recurrence (∂A/∂σ = −M). Newton's step on the determinant is `−1/S`.
    /// Each lane's arithmetic is independent of the others'.
    fn counts_and_slopes_bw3(
    k: &SymBand,
    m: &SymBand,
    sig: &[f64; LANES],
    tiny: f64,
    ) -> ([usize; LANES], [f64; LANES]) = counts_and_slopes_bw3_body;
}

/// The body of [`counts_and_slopes_bw3`], compiled for the baseline target and with AVX2 (see
/// [`counts_bw3_body`]).
#[inline(always)]
fn counts_and_slopes_bw3_body(
    k: &SymBand,
    m: &SymBand,
    sig: &[f64; LANES],
    tiny: f64,
) -> ([usize; LANES], [f64; LANES]) {
    const Z: [f64; LANES] = [0.0; LANES];
    let mut neg = [0usize; LANES];
    let mut sum = Z;
    let (mut r1, mut r2, mut r3) = ([1.0; LANES], [1.0; LANES], [1.0; LANES]);
    let (mut e1, mut e2, mut e3) = (Z, Z, Z); // D' of rows i−1, i−2, i−3
    let (mut u11, mut u12, mut u21) = (Z, Z, Z);
    let (mut v11, mut v12, mut v21) = (Z, Z, Z); // their derivatives
    for (kr, mr) in k.data.chunks_exact(4).zip(m.data.chunks_exact(4)) {
        let (b0, b1, b2, b3) = (-mr[0], -mr[1], -mr[2], -mr[3]);
        for l in 0..LANES {
            let s = sig[l];
            let a0 = kr[0] - s * mr[0];
            let a1 = kr[1] - s * mr[1];
            let a2 = kr[2] - s * mr[2];
            let a3 = kr[3] - s * mr[3];
            let l3 = a3 * r3[l];
            let m3 = (b3 - l3 * e3[l]) * r3[l];
            let u2 = a2 - l3 * u21[l];
            let v2 = b2 - m3 * u21[l] - l3 * v21[l];
            let l2 = u2 * r2[l];
            let m2 = (v2 - l2 * e2[l]) * r2[l];
            let u1 = a1 - l3 * u12[l] - l2 * u11[l];
            let v1 = b1 - m3 * u12[l] - l3 * v12[l] - m2 * u11[l] - l2 * v11[l];
            let l1 = u1 * r1[l];
            let m1 = (v1 - l1 * e1[l]) * r1[l];
            let mut d = a0 - l3 * a3 - l2 * u2 - l1 * u1;
            let e = b0 - m3 * a3 - l3 * b3 - m2 * u2 - l2 * v2 - m1 * u1 - l1 * v1;
            if d.abs() < tiny {
                d = if d < 0.0 { -tiny } else { tiny };
            }
            neg[l] += usize::from(d < 0.0);
            let r = 1.0 / d;
            sum[l] += e * r;
            u21[l] = u11[l];
            u12[l] = u2;
            u11[l] = u1;
            v21[l] = v11[l];
            v12[l] = v2;
            v11[l] = v1;
            r3[l] = r2[l];
            r2[l] = r1[l];
            r1[l] = r;
            e3[l] = e2[l];
            e2[l] = e1[l];
            e1[l] = e;
        }
    }
    (neg, sum)
}

/// Inertia counts at [`LANES`] shifts (any bandwidth; streaming for half-bandwidth 3).
fn counts(k: &SymBand, m: &SymBand, sig: &[f64; LANES], tiny: f64) -> [usize; LANES] {
    if k.bw == 3 {
        counts_bw3(k, m, sig, tiny)
    } else {
        sig.map(|s| Ldl::shifted(k, m, s).negatives())
    }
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
/// 3. **Vectors**: inverse iteration at the converged shift, three solves from a deterministic
///    start; eigenvalues closer than 1e-4 (relative) are grouped and M-orthogonalised within the
///    group; the eigenvalue is the Rayleigh quotient of the vector.
///
/// Steps 2 and 3 run on threads over contiguous chunks of intervals/groups; the arithmetic of a
/// chunk does not depend on the split, so the result is bit-identical whatever the thread count.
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
            let mut refined = refine_all(k, m, &intervals, &single, tiny).into_iter();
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
                    out.extend(lanes.vectors(&estimates, &batch));
                    batch.clear();
                }
            } else if b - a <= LANES {
                out.extend(lanes.group(&estimates, a, b));
            } else {
                out.extend((a..b).zip(ws.group_vectors(&estimates[a..b], a)));
            }
        }
        if !batch.is_empty() {
            out.extend(lanes.vectors(&estimates, &batch));
        }
        out.sort_by_key(|(j, _)| *j);
        out.into_iter().map(|(_, p)| p).collect()
    });
    // Rayleigh quotients inside a near-degenerate group may come out of order by rounding.
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let rows = symmetric_orthogonalisation(m, &pairs, extra_rows);
    let values = pairs.into_iter().map(|p| p.0).collect();
    EigenRows { values, rows }
}

/// (eigenvalue, φ).
type Pair = (f64, Vec<f64>);

/// Neighbours (by index, each side) whose M-inner products are corrected after inverse iteration.
const ORTHO_WINDOW: usize = 12;

/// First-order symmetric (Löwdin) orthogonalisation over a window of neighbours:
/// `φ_j ← φ_j − ½ Σ_k (φ_kᵀ M φ_j) φ_k`, 0 < |k − j| ≤ [`ORTHO_WINDOW`].
///
/// Inverse iteration with an unpivoted indefinite LDLᵀ leaves an error of order
/// ε·(pivot growth)·λ_max/|λ_j − λ_k| along each neighbour: about 3e-7 between the default
/// line's modes 100 and 101 (Δλ = 4.5 rad²/s²). The correction uses the uncorrected vectors only,
/// so it is parallel and deterministic, and leaves second-order residuals (≈ 1e-13). Mixing
/// two modes by 1e-7 is harmless: their K-coupling is (λ_j − λ_k)·1e-7.
///
/// Done in two parallel passes: the coefficients `c_jk = −½ φ_kᵀ M φ_j` per mode, then the
/// corrected matrix row by row (`row_i[j] = φ_j[i] + Σ_k c_jk φ_k[i]`), which writes the
/// component-major result in place with each thread on its own block of rows.
fn symmetric_orthogonalisation(m: &SymBand, pairs: &[Pair], extra_rows: usize) -> Vec<f64> {
    let nm = pairs.len();
    let n = m.order();
    let idx: Vec<usize> = (0..nm).collect();
    let mut coef = parallel_chunks(&idx, |part| lowdin_coefficients_dual(m, pairs, part));
    mirror_coefficients(&mut coef);
    let mut rows = vec![0.0; (n + extra_rows) * nm];
    let threads = worker_threads().clamp(1, n.max(1));
    let per = n.div_ceil(threads);
    let (pairs, coef) = (pairs, &coef[..]);
    std::thread::scope(|scope| {
        for (t, block) in rows[..n * nm].chunks_mut(per * nm).enumerate() {
            scope.spawn(move || lowdin_rows_dual(pairs, coef, t * per, block));
        }
    });
    rows
}

/// Löwdin window coefficients: one window per mode.
type Window = [f64; 2 * ORTHO_WINDOW + 1];

dual_build! {
    /// [`lowdin_coefficients`], baseline or AVX2 build.
    fn lowdin_coefficients_dual(m: &SymBand, pairs: &[Pair], part: &[usize]) -> Vec<Window> = lowdin_coefficients;
}

dual_build! {
    /// [`lowdin_rows`], baseline or AVX2 build.
    fn lowdin_rows_dual(pairs: &[Pair], coef: &[Window], i0: usize, block: &mut [f64]) = lowdin_rows;
}

/// `c[j][k − j + W] = −½ (Mφ_j)ᵀ φ_k` for the neighbours k of each mode j in `part` (zero
/// for k = j and outside the spectrum). Plain loops, so the AVX2 build inlines them.
#[inline(always)]
fn lowdin_coefficients(m: &SymBand, pairs: &[Pair], part: &[usize]) -> Vec<Window> {
    let nm = pairs.len();
    let mut mphi = vec![0.0; m.order()];
    let mut out = Vec::with_capacity(part.len());
    for &j in part {
        // φ_kᵀ M φ_j = (M φ_j)ᵀ φ_k: one product per vector instead of storing M φ_k.
        m.mul_vec(&pairs[j].1, &mut mphi);
        let mut c = [0.0; 2 * ORTHO_WINDOW + 1];
        // Only the neighbours above j: the matrix is symmetric (φ_kᵀMφ_j = φ_jᵀMφ_k), and the
        // entries below come from the rows of the modes before (see `mirror_coefficients`).
        let hi = (j + ORTHO_WINDOW).min(nm - 1);
        for kk in j + 1..=hi {
            c[kk + ORTHO_WINDOW - j] = -0.5 * dot(&mphi, &pairs[kk].1);
        }
        out.push(c);
    }
    out
}

/// Fills the lower half of each window from the upper halves: `c[j][k] = c[k][j]` for k < j,
/// so the correction is exactly symmetric.
fn mirror_coefficients(coef: &mut [Window]) {
    for j in 0..coef.len() {
        for d in 1..=ORTHO_WINDOW.min(j) {
            coef[j][ORTHO_WINDOW - d] = coef[j - d][ORTHO_WINDOW + d];
        }
    }
}

/// Rows `i0 ..` of the corrected, component-major matrix into `block` (whole rows of NM).
#[inline(always)]
fn lowdin_rows(pairs: &[Pair], coef: &[Window], i0: usize, block: &mut [f64]) {
    let nm = pairs.len();
    const T: usize = 2 * ORTHO_WINDOW + 1;
    // Coefficients by offset: ct[t·NM + j] = c_j,(j + t − W), so each offset is one contiguous
    // multiply-add over the row.
    let mut ct = vec![0.0; T * nm];
    for (j, c) in coef.iter().enumerate() {
        for t in 0..T {
            ct[t * nm + j] = c[t];
        }
    }
    // Tiles of TILE rows: g holds, per row of the tile, [0; W] ++ (φ_0[i] … φ_{NM−1}[i]) ++
    // [0; W] (the neighbours of every j without bounds tests; coefficients outside the spectrum
    // are zero anyway). It is filled vector by vector, so each mode is read as one contiguous
    // run (a row-by-row gather from NM vectors defeats the hardware prefetcher).
    const TILE: usize = 32;
    let gw = nm + 2 * ORTHO_WINDOW;
    let mut g = vec![0.0; TILE * gw];
    for (tile, rows) in block.chunks_mut(TILE * nm).enumerate() {
        let r0 = i0 + tile * TILE;
        let nr = rows.len() / nm;
        for (j, p) in pairs.iter().enumerate() {
            for (r, &v) in p.1[r0..r0 + nr].iter().enumerate() {
                g[r * gw + j + ORTHO_WINDOW] = v;
            }
        }
        for (r, row) in rows.chunks_exact_mut(nm).enumerate() {
            let gr = &g[r * gw..(r + 1) * gw];
            row.copy_from_slice(&gr[ORTHO_WINDOW..ORTHO_WINDOW + nm]);
            for t in 0..T {
                let (c, w) = (&ct[t * nm..(t + 1) * nm], &gr[t..t + nm]);
                for j in 0..nm {
                    row[j] += c[j] * w[j];
                }
            }
        }
    }
}

/// `y ← y + a x`.
#[inline(always)]
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

thread_local! {
    /// Test hook: a thread count to use instead of the machine's (see [`worker_threads`]).
    static THREADS: std::cell::Cell<Option<usize>> = const { std::cell::Cell::new(None) };
}

/// Threads for the parallel phases: the machine's available parallelism, unless a test set
/// [`THREADS`] on the calling thread.
fn worker_threads() -> usize {
    THREADS
        .with(|t| t.get())
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}

/// Maps `f` over small contiguous pieces of `items` on scoped threads, each thread taking the
/// next piece when it is free (so uneven pieces do not leave a thread idle), with one workspace
/// from `init` per thread; the results are concatenated in item order. `f` must give each item
/// a result that depends on the item alone (not on the piece it came in), which makes the
/// output independent of the thread count and of the scheduling.
fn parallel_pieces<T: Sync, R: Send, W>(
    items: &[T],
    init: impl Fn() -> W + Sync,
    f: impl Fn(&mut W, &[T]) -> Vec<R> + Sync,
) -> Vec<R> {
    let threads = worker_threads().min(items.len().max(1));
    if threads <= 1 {
        return f(&mut init(), items);
    }
    let size = items.len().div_ceil(threads * PIECES_PER_THREAD).max(1);
    let pieces: Vec<&[T]> = items.chunks(size).collect();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let (f, init, pieces, next) = (&f, &init, &pieces, &next);
    let mut done: Vec<(usize, Vec<R>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(move || {
                    let mut w = init();
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(piece) = pieces.get(i) else { break };
                        mine.push((i, f(&mut w, piece)));
                    }
                    mine
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("eigen-solver thread panicked"))
            .collect()
    });
    done.sort_by_key(|(i, _)| *i);
    done.into_iter().flat_map(|(_, r)| r).collect()
}

/// Pieces per thread in [`parallel_pieces`].
const PIECES_PER_THREAD: usize = 6;

/// Maps `f` over contiguous chunks of `items` on scoped threads and concatenates in order.
fn parallel_chunks<T: Sync, R: Send>(items: &[T], f: impl Fn(&[T]) -> Vec<R> + Sync) -> Vec<R> {
    let threads = worker_threads().min(items.len().max(1));
    if threads <= 1 {
        return f(items);
    }
    let chunk = items.len().div_ceil(threads).max(1);
    let f = &f;
    std::thread::scope(|scope| {
        let handles: Vec<_> = items
            .chunks(chunk)
            .map(|part| scope.spawn(move || f(part)))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("eigen-solver thread panicked"))
            .collect()
    })
}

/// Bisects `root` breadth-first until every interval holds one eigenvalue (or is a numerically
/// multiple one), evaluating [`LANES`] midpoints per pass. Intervals wholly above index `count`
/// are dropped.
fn isolate(k: &SymBand, m: &SymBand, root: Interval, count: usize, tiny: f64) -> Vec<Interval> {
    let mut done = Vec::new();
    let mut pending = Vec::new();
    let mut classify = |iv: Interval, pending: &mut Vec<Interval>| {
        let (lo, hi, c_lo, c_hi) = iv;
        if c_lo >= count || c_hi <= c_lo {
        } else if c_hi - c_lo == 1 || hi - lo <= CLUSTER_WIDTH * hi {
            done.push(iv);
        } else {
            pending.push(iv);
        }
    };
    classify(root, &mut pending);
    // The counts at the midpoints of a list of intervals, [`LANES`] per streaming pass.
    let midpoint_counts = |part: &[Interval]| -> Vec<(f64, usize)> {
        let mut out = Vec::with_capacity(part.len());
        for batch in part.chunks(LANES) {
            let sig: [f64; LANES] = std::array::from_fn(|l| {
                let iv = batch[l.min(batch.len() - 1)];
                0.5 * (iv.0 + iv.1)
            });
            let c = counts(k, m, &sig, tiny);
            out.extend((0..batch.len()).map(|l| (sig[l], c[l])));
        }
        out
    };
    while !pending.is_empty() {
        // Wide levels of the tree are split over threads; each count is its own lane's
        // arithmetic, so the tree does not depend on the split.
        let mids = if pending.len() >= PARALLEL_LEVEL {
            parallel_chunks(&pending, midpoint_counts)
        } else {
            midpoint_counts(&pending)
        };
        let mut next = Vec::with_capacity(2 * pending.len());
        for (&(lo, hi, c_lo, c_hi), &(mid, c)) in pending.iter().zip(&mids) {
            // Inertia counts are monotone in exact arithmetic; a rounding-perturbed count
            // outside its parent's bracket is clamped so the tree stays consistent.
            let cm = c.clamp(c_lo, c_hi);
            classify((lo, mid, c_lo, cm), &mut next);
            classify((mid, hi, cm, c_hi), &mut next);
        }
        pending = next;
    }
    done
}

/// Levels of the bisection tree with at least this many intervals are evaluated on threads
/// (below it, starting threads costs more than the counts).
const PARALLEL_LEVEL: usize = 32;

/// Newton steps shorter than this (relative) end the refinement: Newton on the determinant is
/// quadratic, but its rounding floor is near 1e-11 (the logarithmic derivative loses accuracy as
/// a pivot vanishes), and inverse iteration needs far less.
const NEWTON_TOL: f64 = 1e-9;

/// One eigenvalue's safeguarded Newton iteration (the state of a lane).
#[derive(Clone, Copy)]
struct Newton {
    slot: usize,
    interval: usize,
    lo: f64,
    hi: f64,
    c_lo: usize,
    sigma: f64,
    iterations: usize,
}

impl Newton {
    /// Takes the count and slope at `sigma`; returns the eigenvalue once converged.
    fn update(&mut self, c: usize, slope: f64) -> Option<f64> {
        self.iterations += 1;
        if c > self.c_lo {
            self.hi = self.sigma;
        } else {
            self.lo = self.sigma;
        }
        let newton = self.sigma - 1.0 / slope;
        if newton > self.lo && newton < self.hi {
            if (newton - self.sigma).abs() <= NEWTON_TOL * self.sigma.abs() {
                return Some(newton);
            }
            self.sigma = newton;
        } else {
            self.sigma = 0.5 * (self.lo + self.hi);
            if self.hi - self.lo <= 4.0 * f64::EPSILON * self.hi || self.iterations >= 200 {
                return Some(self.sigma);
            }
        }
        None
    }
}

/// The single eigenvalues of the isolating intervals `ivs`, each to about 1e-11 relative, the
/// Newton iterations of [`LANES`] eigenvalues sharing each streaming pass. Every eigenvalue's
/// iterates depend on its own interval only, so the result does not depend on the batching.
fn refine_all(k: &SymBand, m: &SymBand, all: &[Interval], which: &[usize], tiny: f64) -> Vec<f64> {
    let mut out = vec![0.0; which.len()];
    if k.bw != 3 {
        for (o, &(lo0, hi0, c_lo, _)) in out.iter_mut().zip(which.iter().map(|&i| &all[i])) {
            let (mut lo, mut hi) = (lo0, hi0);
            while hi - lo > 4.0 * f64::EPSILON * hi {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if Ldl::shifted(k, m, mid).negatives() > c_lo {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            *o = 0.5 * (lo + hi);
        }
        return out;
    }
    let mut lanes: [Option<Newton>; LANES] = [None; LANES];
    let mut next = 0;
    loop {
        for lane in lanes.iter_mut().filter(|l| l.is_none()) {
            if next < which.len() {
                let (lo, hi, c_lo, _) = all[which[next]];
                *lane = Some(Newton {
                    slot: next,
                    interval: which[next],
                    lo,
                    hi,
                    c_lo,
                    sigma: 0.5 * (lo + hi),
                    iterations: 0,
                });
                next += 1;
            }
        }
        let Some(pad) = lanes.iter().flatten().next().map(|n| n.sigma) else {
            break;
        };
        let sig = lanes.map(|l| l.map_or(pad, |n| n.sigma));
        let (c, slope) = counts_and_slopes_bw3(k, m, &sig, tiny);
        for (l, lane) in lanes.iter_mut().enumerate() {
            if let Some(nw) = lane {
                let defl = deflation(all, nw.interval, nw.sigma);
                if let Some(v) = nw.update(c[l], slope[l] - defl) {
                    out[nw.slot] = v;
                    *lane = None;
                }
            }
        }
    }
    out
}

/// Intervals on each side whose eigenvalues are deflated from Newton's logarithmic derivative.
const DEFLATE_WINDOW: usize = 16;

/// `Σ_j m_j / (σ − μ_j)` over the neighbouring intervals of interval `t` (μ_j their midpoints,
/// m_j the number of eigenvalues they hold): the part of `d/dσ ln|det(K − σM)|` that the
/// neighbours contribute, approximately. Subtracting it leaves Newton a function dominated by
/// the one eigenvalue in interval `t`, so it converges from the midpoint in fewer steps; near the
/// root the term is smooth, so the quadratic convergence and the safeguard are unchanged.
fn deflation(all: &[Interval], t: usize, sigma: f64) -> f64 {
    let lo = t.saturating_sub(DEFLATE_WINDOW);
    let hi = (t + DEFLATE_WINDOW + 1).min(all.len());
    (lo..hi)
        .filter(|&j| j != t)
        .map(|j| {
            let (a, b, c_lo, c_hi) = all[j];
            (c_hi - c_lo) as f64 / (sigma - 0.5 * (a + b))
        })
        .sum()
}

/// Component `i` of the start vector of eigenvalue `j`: a hashed value in [0.5, 1.5), so that
/// every mode is present whatever its shape.
fn start_component(i: usize, j: usize) -> f64 {
    let mut z = (i as u64) ^ ((j as u64) << 32);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    0.5 + (z >> 11) as f64 / (1u64 << 53) as f64
}

/// The sign convention of the mode shapes, for reproducible output: flips `x` so that its
/// largest component (the first, on ties) is positive; returns whether it flipped.
#[inline(always)]
fn make_largest_positive(x: &mut [f64]) -> bool {
    let mut imax = 0;
    for i in 1..x.len() {
        if x[i].abs() > x[imax].abs() {
            imax = i;
        }
    }
    let flip = x.get(imax).is_some_and(|&v| v < 0.0);
    if flip {
        for v in x.iter_mut() {
            *v = -*v;
        }
    }
    flip
}

/// Per-thread scratch of the vector phase.
struct Workspace<'a> {
    k: &'a SymBand,
    m: &'a SymBand,
    ldl: Ldl,
    mx: Vec<f64>,
    kx: Vec<f64>,
}

/// Inverse-iteration solves per vector (the shift is already converged, so each solve divides
/// the unwanted components by |λ − σ|/gap < 1e-7; two leave only rounding).
const INVERSE_SOLVES: usize = 2;

impl<'a> Workspace<'a> {
    fn new(k: &'a SymBand, m: &'a SymBand) -> Self {
        let n = k.n;
        Workspace {
            k,
            m,
            ldl: Ldl {
                n,
                bw: k.bw,
                data: vec![0.0; n * (k.bw + 1)],
                negatives: 0,
            },
            mx: vec![0.0; n],
            kx: vec![0.0; n],
        }
    }

    /// Eigenpairs of a group of consecutive eigenvalues with estimates `est`, the first having
    /// index `first` (which seeds the start vectors).
    fn group_vectors(&mut self, est: &[f64], first: usize) -> Vec<Pair> {
        let n = self.k.n;
        // (eigenvalue, φ, Mφ) of the members found so far.
        let mut found: Vec<(f64, Vec<f64>, Vec<f64>)> = Vec::with_capacity(est.len());
        let mut last_shift = f64::NAN;
        for (c, &sigma) in est.iter().enumerate() {
            if sigma != last_shift {
                self.ldl.refactor(self.k, self.m, sigma);
                last_shift = sigma;
            }
            let j = first + c;
            // Deterministic start vector with components along every mode.
            let mut x: Vec<f64> = (0..n).map(|i| start_component(i, j)).collect();
            self.m.mul_vec(&x, &mut self.mx);
            for _ in 0..INVERSE_SOLVES {
                x.copy_from_slice(&self.mx);
                self.ldl.solve(&mut x);
                // Twice is enough (Kahan): two Gram–Schmidt sweeps in the M inner product.
                for _ in 0..2 {
                    for (_, v, mv) in &found {
                        let cf = dot(&x, mv);
                        x.iter_mut().zip(v).for_each(|(xi, vi)| *xi -= cf * vi);
                    }
                }
                self.m.mul_vec(&x, &mut self.mx);
                let norm = dot(&x, &self.mx).sqrt();
                x.iter_mut().for_each(|v| *v /= norm);
                self.mx.iter_mut().for_each(|v| *v /= norm);
            }
            if make_largest_positive(&mut x) {
                self.mx.iter_mut().for_each(|v| *v = -*v);
            }
            self.k.mul_vec(&x, &mut self.kx);
            let rq = dot(&x, &self.kx);
            found.push((rq, x, self.mx.clone()));
        }
        found.into_iter().map(|(rq, x, _)| (rq, x)).collect()
    }
}

/// Scratch of the interleaved vector phase (half-bandwidth 3): [`LANES`] factorisations of
/// `K − σ_l M` stored row-interleaved, `fac[(i·LANES + l)·4 ..]` = `[1/D_i, L_i,i−1, L_i,i−2,
/// L_i,i−3]` of lane l, and one iterate per lane.
struct LaneWorkspace<'a> {
    k: &'a SymBand,
    m: &'a SymBand,
    tiny: f64,
    fac: Vec<f64>,
    x: [Vec<f64>; LANES],
    mx: [Vec<f64>; LANES],
    kx: Vec<f64>,
}

impl<'a> LaneWorkspace<'a> {
    fn new(k: &'a SymBand, m: &'a SymBand) -> Self {
        let n = k.n;
        LaneWorkspace {
            k,
            m,
            tiny: tiny_pivot(k),
            fac: vec![0.0; n * LANES * 4],
            x: std::array::from_fn(|_| vec![0.0; n]),
            mx: std::array::from_fn(|_| vec![0.0; n]),
            kx: vec![0.0; n],
        }
    }

    /// LDLᵀ of `K − σ_l M` for every lane in one pass, written with `U_ij = L_ij D_j` so that
    /// each row costs one division (the same recurrence as [`counts_bw3`]).
    #[inline(always)]
    fn factor(&mut self, sig: &[f64; LANES]) {
        let tiny = self.tiny;
        let (mut r1, mut r2, mut r3) = ([1.0f64; LANES], [1.0f64; LANES], [1.0f64; LANES]);
        let (mut u11, mut u12, mut u21) = ([0.0f64; LANES], [0.0f64; LANES], [0.0f64; LANES]);
        let rows = self.k.data.chunks_exact(4).zip(self.m.data.chunks_exact(4));
        for ((kr, mr), f) in rows.zip(self.fac.chunks_exact_mut(4 * LANES)) {
            for l in 0..LANES {
                let s = sig[l];
                let a0 = kr[0] - s * mr[0];
                let a1 = kr[1] - s * mr[1];
                let a2 = kr[2] - s * mr[2];
                let a3 = kr[3] - s * mr[3];
                let l3 = a3 * r3[l];
                let u2 = a2 - l3 * u21[l];
                let l2 = u2 * r2[l];
                let u1 = a1 - l3 * u12[l] - l2 * u11[l];
                let l1 = u1 * r1[l];
                let mut d = a0 - l3 * a3 - l2 * u2 - l1 * u1;
                if d.abs() < tiny {
                    d = if d < 0.0 { -tiny } else { tiny };
                }
                let r = 1.0 / d;
                f[4 * l] = r;
                f[4 * l + 1] = l1;
                f[4 * l + 2] = l2;
                f[4 * l + 3] = l3;
                u21[l] = u11[l];
                u12[l] = u2;
                u11[l] = u1;
                r3[l] = r2[l];
                r2[l] = r1[l];
                r1[l] = r;
            }
        }
    }

    /// `x_l ← (K − σ_l M)⁻¹ mx_l` for every lane, the lanes' recurrences interleaved.
    #[inline(always)]
    fn solve(&mut self) {
        let n = self.k.n;
        let f = &self.fac;
        // Forward (unit L) and diagonal: y_i = (b_i − Σ L_ij y_j) / D_i is split so that the
        // recurrence carries the undivided values.
        let (mut y1, mut y2, mut y3) = ([0.0f64; LANES], [0.0f64; LANES], [0.0f64; LANES]);
        for i in 0..n {
            let row = &f[i * 4 * LANES..(i + 1) * 4 * LANES];
            for l in 0..LANES {
                let r = &row[4 * l..4 * l + 4];
                let y = self.mx[l][i] - r[3] * y3[l] - r[2] * y2[l] - r[1] * y1[l];
                y3[l] = y2[l];
                y2[l] = y1[l];
                y1[l] = y;
                self.x[l][i] = y * r[0];
            }
        }
        // Backward (unit Lᵀ).
        let (mut x1, mut x2, mut x3) = ([0.0f64; LANES], [0.0f64; LANES], [0.0f64; LANES]);
        for i in (0..n).rev() {
            // L_{i+1,i}, L_{i+2,i}, L_{i+3,i} (zero beyond the last row).
            let lij = |d: usize, l: usize| {
                if i + d < n {
                    f[((i + d) * LANES + l) * 4 + d]
                } else {
                    0.0
                }
            };
            for l in 0..LANES {
                let v = self.x[l][i] - lij(1, l) * x1[l] - lij(2, l) * x2[l] - lij(3, l) * x3[l];
                x3[l] = x2[l];
                x2[l] = x1[l];
                x1[l] = v;
                self.x[l][i] = v;
            }
        }
    }

    dual_build! {
        /// Eigenpairs of the single eigenvalues `idx` (at most [`LANES`]), from their estimates.
        ///
        /// Inverse iteration from a hashed right-hand side `b`: `x₁ = A⁻¹b`, `x₂ = A⁻¹Mx₁` (each
        /// M-normalised), `A = K − σM`. The Rayleigh quotient of `x₂` needs no product with K:
        /// `Kx₂ = σMx₂ + Mx₁`, so `x₂ᵀKx₂ / x₂ᵀMx₂ = σ + x₂ᵀMx₁ / x₂ᵀMx₂`.
        method vectors(&mut LaneWorkspace<'_>, est: &[f64], idx: &[usize]) -> Vec<(usize, Pair)> = vectors_body;
    }

    dual_build! {
        /// Eigenpairs of the near-degenerate group `a..b` (at most [`LANES`] members), one lane
        /// each: the solves are interleaved, and after each solve the members are M-orthogonalised
        /// in order (twice, Kahan), each against the ones before as they now stand, so the last
        /// iterate of every member is orthogonal to the final vectors of the members before it.
        method group(&mut LaneWorkspace<'_>, est: &[f64], a: usize, b: usize) -> Vec<(usize, Pair)> = group_body;
    }

    /// The body of [`Self::group`] (baseline and AVX2 builds, the same bits).
    #[inline(always)]
    fn group_body(&mut self, est: &[f64], a: usize, b: usize) -> Vec<(usize, Pair)> {
        let g = b - a;
        debug_assert!((2..=LANES).contains(&g));
        let sig: [f64; LANES] = std::array::from_fn(|l| est[a + l.min(g - 1)]);
        self.factor(&sig);
        for l in 0..LANES {
            let j = a + l.min(g - 1);
            for (i, v) in self.mx[l].iter_mut().enumerate() {
                *v = start_component(i, j);
            }
        }
        for _ in 0..INVERSE_SOLVES {
            self.solve();
            for l in 0..g {
                let (done, rest) = self.x.split_at_mut(l);
                let (mdone, mrest) = self.mx.split_at_mut(l);
                let (x, mx) = (&mut rest[0], &mut mrest[0]);
                for _ in 0..2 {
                    for (v, mv) in done.iter().zip(mdone.iter()) {
                        axpy(-dot(x, mv), v, x);
                    }
                }
                self.m.mul_vec(x, mx);
                let inv = 1.0 / dot(x, mx).sqrt();
                for v in x.iter_mut() {
                    *v *= inv;
                }
                for v in mx.iter_mut() {
                    *v *= inv;
                }
            }
        }
        let mut out = Vec::with_capacity(g);
        for l in 0..g {
            let x = &mut self.x[l];
            make_largest_positive(x);
            self.k.mul_vec(x, &mut self.kx);
            out.push((a + l, (dot(x, &self.kx), x.clone())));
        }
        out
    }

    /// The body of [`Self::vectors`], compiled for the baseline target and with AVX2 (no fused
    /// multiply–add, so both give the same bits).
    #[inline(always)]
    fn vectors_body(&mut self, est: &[f64], idx: &[usize]) -> Vec<(usize, Pair)> {
        let nb = idx.len();
        debug_assert!((1..=LANES).contains(&nb));
        let sig: [f64; LANES] = std::array::from_fn(|l| est[idx[l.min(nb - 1)]]);
        self.factor(&sig);
        for l in 0..LANES {
            let j = idx[l.min(nb - 1)];
            self.mx[l]
                .iter_mut()
                .enumerate()
                .for_each(|(i, v)| *v = start_component(i, j));
        }
        let mut rq = sig;
        for it in 0..INVERSE_SOLVES {
            self.solve();
            for l in 0..LANES {
                // x ← A⁻¹(M x_prev) now holds the new iterate; mx still holds M x_prev.
                let cross = dot(&self.x[l], &self.mx[l]);
                self.m.mul_vec(&self.x[l], &mut self.mx[l]);
                let norm2 = dot(&self.x[l], &self.mx[l]);
                if it + 1 == INVERSE_SOLVES {
                    rq[l] = sig[l] + cross / norm2;
                }
                let inv = 1.0 / norm2.sqrt();
                self.x[l].iter_mut().for_each(|v| *v *= inv);
                self.mx[l].iter_mut().for_each(|v| *v *= inv);
            }
        }
        (0..nb)
            .map(|l| {
                let x = &mut self.x[l];
                make_largest_positive(x);
                (idx[l], (rq[l], x.clone()))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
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
        for (j, &l) in e.values.iter().enumerate() {
            let exact = chain_exact(j, n);
            assert!(
                (l - exact).abs() < 1e-12 * exact,
                "mode {j}: {l} vs {exact}"
            );
        }
        // M-orthonormal
        let mut mx = vec![0.0; n];
        m.mul_vec(&e.vectors[3], &mut mx);
        assert!((dot(&e.vectors[3], &mx) - 1.0).abs() < 1e-12);
        assert!(dot(&e.vectors[2], &mx).abs() < 1e-10);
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
            bits(a.vectors(&est, &[0, 2, 3])),
            bits(b.vectors_body(&est, &[0, 2, 3]))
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

    /// The lane and group paths against the closed form on a pencil with known spectrum: the
    /// chain of the test above embedded in half-bandwidth 3 (its extra diagonals zero).
    #[test]
    fn lane_paths_match_the_chain_closed_form() {
        let n = 60;
        let (k, m) = chain(n, 3);
        let e = lowest_eigenpairs(&k, &m, 20);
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

    /// The spectrum is the same bits whatever the number of threads (1, 2, 3, 5): every
    /// phase's result depends on its own items only, not on how they were split or scheduled.
    #[test]
    fn result_is_independent_of_the_thread_count() {
        let (k, m) = band3_pencil(400);
        let run = |t: usize| {
            THREADS.with(|c| c.set(Some(t)));
            let e = lowest_eigenpairs_rows(&k, &m, 60, 1);
            THREADS.with(|c| c.set(None));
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
