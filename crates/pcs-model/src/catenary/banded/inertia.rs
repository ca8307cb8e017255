//! Spectrum slicing: inertia counts of `K − σM` at four shifts per streaming pass, the
//! breadth-first bisection that isolates each eigenvalue, and the safeguarded Newton refinement.

use super::parallel::parallel_chunks;
use super::{Bw3Recurrence, Interval, Ldl, SymBand, CLUSTER_WIDTH, LANES};

dual_build! {
    /// Inertia counts of `K − σ_l M` for [`LANES`] shifts at once, for half-bandwidth 3, without
    /// storing the factor: only the last three rows of the LDLᵀ recurrence are kept. Written with
    /// `U_ij = L_ij D_j`, so each row costs one division.
    pub(super) fn counts_bw3(k: &SymBand, m: &SymBand, sig: &[f64; LANES], tiny: f64) -> [usize; LANES] = counts_bw3_body;
}

/// The body of [`counts_bw3`], compiled twice: for the baseline target and with AVX2 (the
/// lanes then fill one 256-bit register). No fused multiply–add is enabled, so both builds do
/// the same IEEE operations and give bit-identical results.
#[inline(always)]
pub(super) fn counts_bw3_body(
    k: &SymBand,
    m: &SymBand,
    sig: &[f64; LANES],
    tiny: f64,
) -> [usize; LANES] {
    let mut neg = [0usize; LANES];
    let mut rec = Bw3Recurrence::new();
    // Rows i < 3 hold zeros outside the matrix (never written by `add`), so no special start.
    for (kr, mr) in k.data.chunks_exact(4).zip(m.data.chunks_exact(4)) {
        for l in 0..LANES {
            let row = rec.row(l, kr, mr, sig[l], tiny);
            neg[l] += usize::from(row.d < 0.0);
        }
    }
    neg
}

dual_build! {
    /// One streaming pass at [`LANES`] shifts (half-bandwidth 3): the inertia counts and the
    /// logarithmic derivatives `S = d/dσ ln|det(K − σM)| = Σ_i D_i'/D_i = −Σ_j 1/(λ_j − σ)`, by
    /// differentiating the LDLᵀ recurrence (∂A/∂σ = −M). Newton's step on the determinant is `−1/S`.
    /// Each lane's arithmetic is independent of the others'.
    pub(super) fn counts_and_slopes_bw3(
    k: &SymBand,
    m: &SymBand,
    sig: &[f64; LANES],
    tiny: f64,
    ) -> ([usize; LANES], [f64; LANES]) = counts_and_slopes_bw3_body;
}

/// The body of [`counts_and_slopes_bw3`], compiled for the baseline target and with AVX2 (see
/// [`counts_bw3_body`]).
#[inline(always)]
pub(super) fn counts_and_slopes_bw3_body(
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
pub(super) fn counts(k: &SymBand, m: &SymBand, sig: &[f64; LANES], tiny: f64) -> [usize; LANES] {
    if k.bw == 3 {
        counts_bw3(k, m, sig, tiny)
    } else {
        sig.map(|s| Ldl::shifted(k, m, s).negatives())
    }
}

/// Bisects `root` breadth-first until every interval holds one eigenvalue (or is a numerically
/// multiple one), evaluating [`LANES`] midpoints per pass. Intervals wholly above index `count`
/// are dropped.
pub(super) fn isolate(
    k: &SymBand,
    m: &SymBand,
    root: Interval,
    count: usize,
    tiny: f64,
) -> Vec<Interval> {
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

/// The single eigenvalues of the isolating intervals `all[which]`, each to about 1e-11 relative,
/// the Newton iterations of [`LANES`] eigenvalues sharing each streaming pass. Newton starts in
/// each interval `i` from `centre[i]` (its midpoint, or a warm start's estimate inside it), and
/// the neighbours' deflation reads their centres. Every eigenvalue's iterates depend on its own
/// interval and centres only, so the result does not depend on the batching.
pub(super) fn refine_all(
    k: &SymBand,
    m: &SymBand,
    all: &[Interval],
    centre: &[f64],
    which: &[usize],
    tiny: f64,
) -> Vec<f64> {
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
                    sigma: centre[which[next]],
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
                let defl = deflation(all, centre, nw.interval, nw.sigma);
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

/// `Σ_j m_j / (σ − μ_j)` over the neighbouring intervals of interval `t` (μ_j their centres:
/// the midpoints, or the estimates of a warm start; m_j the number of eigenvalues they hold): the part of `d/dσ ln|det(K − σM)|` that the
/// neighbours contribute, approximately. Subtracting it leaves Newton a function dominated by
/// the one eigenvalue in interval `t`, so it converges from the midpoint in fewer steps; near the
/// root the term is smooth, so the quadratic convergence and the safeguard are unchanged.
fn deflation(all: &[Interval], centre: &[f64], t: usize, sigma: f64) -> f64 {
    let lo = t.saturating_sub(DEFLATE_WINDOW);
    let hi = (t + DEFLATE_WINDOW + 1).min(all.len());
    (lo..hi)
        .filter(|&j| j != t)
        .map(|j| {
            let (_, _, c_lo, c_hi) = all[j];
            (c_hi - c_lo) as f64 / (sigma - centre[j])
        })
        .sum()
}
