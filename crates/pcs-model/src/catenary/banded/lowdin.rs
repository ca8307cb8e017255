//! The first-order symmetric (Löwdin) orthogonalisation of the computed modes, written into
//! the component-major matrix the modal model reads.

use super::parallel::{parallel_chunks, parallel_row_blocks};
use super::{dot, Pair, SymBand};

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
/// component-major result in place with each pool thread on its own block of rows.
pub(super) fn symmetric_orthogonalisation(
    m: &SymBand,
    pairs: &[Pair],
    extra_rows: usize,
) -> Vec<f64> {
    let nm = pairs.len();
    let n = m.order();
    let idx: Vec<usize> = (0..nm).collect();
    let mut coef = parallel_chunks(&idx, |part| lowdin_coefficients_dual(m, pairs, part));
    mirror_coefficients(&mut coef);
    let mut rows = vec![0.0; (n + extra_rows) * nm];
    let coef = &coef[..];
    parallel_row_blocks(&mut rows[..n * nm], nm, |i0, block| {
        lowdin_rows_dual(pairs, coef, i0, block)
    });
    rows
}

/// Löwdin window coefficients: one window per mode.
pub(super) type Window = [f64; 2 * ORTHO_WINDOW + 1];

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
pub(super) fn lowdin_coefficients(m: &SymBand, pairs: &[Pair], part: &[usize]) -> Vec<Window> {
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
pub(super) fn mirror_coefficients(coef: &mut [Window]) {
    for j in 0..coef.len() {
        for d in 1..=ORTHO_WINDOW.min(j) {
            coef[j][ORTHO_WINDOW - d] = coef[j - d][ORTHO_WINDOW + d];
        }
    }
}

/// Rows `i0 ..` of the corrected, component-major matrix into `block` (whole rows of NM).
#[inline(always)]
pub(super) fn lowdin_rows(pairs: &[Pair], coef: &[Window], i0: usize, block: &mut [f64]) {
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
