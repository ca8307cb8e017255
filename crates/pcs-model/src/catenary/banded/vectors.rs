//! The vector phase: inverse iteration at the converged shifts, one eigenvalue at a time
//! ([`Workspace`], any bandwidth) or four interleaved lanes ([`LaneWorkspace`], half-bandwidth 3).

use super::{axpy, dot, tiny_pivot, Bw3Recurrence, Ldl, Pair, SymBand, LANES};

/// Component `i` of the start vector of eigenvalue `j`: a hashed value in [0.5, 1.5), so that
/// every mode is present whatever its shape.
pub(super) fn start_component(i: usize, j: usize) -> f64 {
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
pub(super) struct Workspace<'a> {
    k: &'a SymBand,
    m: &'a SymBand,
    ldl: Ldl,
    mx: Vec<f64>,
    kx: Vec<f64>,
}

/// Inverse-iteration solves per vector (the shift is already converged, so each solve divides
/// the unwanted components by |λ − σ|/gap < 1e-7; two leave only rounding).
pub(super) const INVERSE_SOLVES: usize = 2;

impl<'a> Workspace<'a> {
    pub(super) fn new(k: &'a SymBand, m: &'a SymBand) -> Self {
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
    pub(super) fn group_vectors(&mut self, est: &[f64], first: usize) -> Vec<Pair> {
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
pub(super) struct LaneWorkspace<'a> {
    k: &'a SymBand,
    m: &'a SymBand,
    tiny: f64,
    fac: Vec<f64>,
    x: [Vec<f64>; LANES],
    mx: [Vec<f64>; LANES],
    kx: Vec<f64>,
}

impl<'a> LaneWorkspace<'a> {
    pub(super) fn new(k: &'a SymBand, m: &'a SymBand) -> Self {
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
        let mut rec = Bw3Recurrence::new();
        let rows = self.k.data.chunks_exact(4).zip(self.m.data.chunks_exact(4));
        for ((kr, mr), f) in rows.zip(self.fac.chunks_exact_mut(4 * LANES)) {
            for l in 0..LANES {
                let row = rec.row(l, kr, mr, sig[l], tiny);
                f[4 * l] = row.r;
                f[4 * l + 1] = row.l1;
                f[4 * l + 2] = row.l2;
                f[4 * l + 3] = row.l3;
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
        pub(super) method vectors(&mut LaneWorkspace<'_>, est: &[f64], idx: &[usize], solves: usize) -> Vec<(usize, Pair)> = vectors_body;
    }

    dual_build! {
        /// Eigenpairs of the near-degenerate group `a..b` (at most [`LANES`] members), one lane
        /// each: the solves are interleaved, and after each solve the members are M-orthogonalised
        /// in order (twice, Kahan), each against the ones before as they now stand, so the last
        /// iterate of every member is orthogonal to the final vectors of the members before it.
        pub(super) method group(&mut LaneWorkspace<'_>, est: &[f64], a: usize, b: usize) -> Vec<(usize, Pair)> = group_body;
    }

    /// The body of [`Self::group`] (baseline and AVX2 builds, the same bits).
    #[inline(always)]
    pub(super) fn group_body(&mut self, est: &[f64], a: usize, b: usize) -> Vec<(usize, Pair)> {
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
    pub(super) fn vectors_body(
        &mut self,
        est: &[f64],
        idx: &[usize],
        solves: usize,
    ) -> Vec<(usize, Pair)> {
        let nb = idx.len();
        debug_assert!((1..=LANES).contains(&nb));
        debug_assert!(solves >= 1);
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
        for it in 0..solves {
            self.solve();
            for l in 0..LANES {
                // x ← A⁻¹(M x_prev) now holds the new iterate; mx still holds M x_prev (the
                // start itself before the first solve: the quotient below is exact for any
                // right-hand side b of A x = b, xᵀKx / xᵀMx = σ + xᵀb / xᵀMx).
                let cross = dot(&self.x[l], &self.mx[l]);
                self.m.mul_vec(&self.x[l], &mut self.mx[l]);
                let norm2 = dot(&self.x[l], &self.mx[l]);
                if it + 1 == solves {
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
