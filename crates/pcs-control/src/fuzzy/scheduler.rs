//! Mamdani inference (AND = min, implication = min, aggregation = max) and centroid
//! defuzzification on the universe [−3, 3].

use super::membership::{MembershipKind, Mf};
use super::rules::RuleBase;
use std::mem::MaybeUninit;

/// Half-width of the universe: every input and output lives on `[−UNIVERSE, UNIVERSE]`.
pub const UNIVERSE: f64 = 3.0;

/// Number of points of MATLAB's discrete centroid (`-3:0.06:3`).
pub const CENTROID_POINTS: usize = 101;

/// How the aggregated output membership is turned into a number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum Defuzz {
    /// MATLAB's centroid: `Σ yᵢ μ(yᵢ) / Σ μ(yᵢ)` over the 101 points `yᵢ = −3 + 0.06 i`
    /// (the default; it is what the published test vectors use).
    #[default]
    #[cfg_attr(feature = "serde", serde(rename = "discrete101"))]
    Centroid101,
    /// The exact centroid `∫ y μ(y) dy / ∫ μ(y) dy` over [−3, 3] of the aggregated membership
    /// `μ(y) = max_T min(w_T, μ_T(y))`. "Exact" here means: every membership function is
    /// piecewise polynomial of degree <= 2, so the universe is cut at the functions' breakpoints
    /// and at every root of `μ_T(y) = w_S` and `μ_T(y) = μ_S(y)` (quadratics solved in closed
    /// form); between two cuts `μ` is one polynomial of degree <= 2, `y μ` one of degree <= 3,
    /// and Simpson's rule integrates both exactly. The result is exact up to floating-point
    /// rounding (no quadrature tolerance).
    Exact,
}

/// Maximum number of static breakpoints (7 functions × 3 + 2 ends).
const MAX_BP: usize = 24;
/// Maximum cuts inside one segment: 7·7 clip roots + 21 crossings, ≤ 2 roots each, + 2 ends.
const MAX_CUTS: usize = 2 * (49 + 21) + 2;

/// The fuzzy gain scheduler: `(E, EC) → (ΔKp, ΔKi, ΔKd)`. Immutable after construction;
/// [`FuzzyScheduler::infer`] allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct FuzzyScheduler {
    rules: RuleBase,
    membership: MembershipKind,
    defuzz: Defuzz,
    mfs: [Mf; 7],
    /// `samples[T][i] = μ_T(−3 + 0.06 i)`.
    samples: [[f64; CENTROID_POINTS]; 7],
    /// The output grid `ys[i] = −3 + 0.06 i`.
    ys: [f64; CENTROID_POINTS],
    /// `support[T] = (lo, hi)`: `samples[T][i] > 0` only for `lo <= i < hi`.
    support: [(usize, usize); 7],
    /// Static breakpoints in [−3, 3], sorted, deduplicated; `bp[..nbp]` valid.
    bp: [f64; MAX_BP],
    nbp: usize,
    /// `coef[s][T] = [c0, c1, c2]`: on segment `s`, `μ_T(bp[s] + t) = c0 + c1 t + c2 t²`.
    coef: [[[f64; 3]; 7]; MAX_BP],
    /// `live[s][T]`: `μ_T` is not identically zero on segment `s`.
    live: [[bool; 7]; MAX_BP],
}

impl FuzzyScheduler {
    /// A scheduler with the given rules, membership functions (the same set for E, EC and the
    /// three outputs) and defuzzification.
    pub fn new(rules: RuleBase, membership: MembershipKind, defuzz: Defuzz) -> Self {
        let mfs = membership.terms();
        let mut samples = [[0.0; CENTROID_POINTS]; 7];
        for (t, m) in mfs.iter().enumerate() {
            for (i, s) in samples[t].iter_mut().enumerate() {
                *s = m.eval(centroid_point(i));
            }
        }
        let mut ys = [0.0; CENTROID_POINTS];
        for (i, y) in ys.iter_mut().enumerate() {
            *y = centroid_point(i);
        }
        let mut support = [(0, 0); 7];
        for (t, row) in samples.iter().enumerate() {
            let lo = row.iter().position(|&x| x > 0.0).unwrap_or(0);
            let hi = row.iter().rposition(|&x| x > 0.0).map_or(0, |i| i + 1);
            support[t] = (lo, hi.max(lo));
        }
        let mut pts = vec![-UNIVERSE, UNIVERSE];
        for m in &mfs {
            let (b, n) = m.breakpoints();
            pts.extend(b[..n].iter().copied().filter(|x| x.abs() < UNIVERSE));
        }
        pts.sort_by(f64::total_cmp);
        pts.dedup();
        let mut bp = [0.0; MAX_BP];
        bp[..pts.len()].copy_from_slice(&pts);
        let nbp = pts.len();
        let mut coef = [[[0.0; 3]; 7]; MAX_BP];
        let mut live = [[false; 7]; MAX_BP];
        for s in 0..nbp - 1 {
            let (l, r) = (bp[s], bp[s + 1]);
            let h = r - l;
            for (t, m) in mfs.iter().enumerate() {
                // Interpolate the piece through its two ends and middle (exact for degree <= 2).
                let (p0, pm, p1) = (m.eval(l), m.eval(0.5 * (l + r)), m.eval(r));
                coef[s][t] = [
                    p0,
                    (4.0 * pm - 3.0 * p0 - p1) / h,
                    2.0 * (p1 - 2.0 * pm + p0) / (h * h),
                ];
                live[s][t] = p0 != 0.0 || pm != 0.0 || p1 != 0.0;
            }
        }
        FuzzyScheduler {
            rules,
            membership,
            defuzz,
            mfs,
            samples,
            ys,
            support,
            bp,
            nbp,
            coef,
            live,
        }
    }

    /// The rule base.
    pub fn rules(&self) -> &RuleBase {
        &self.rules
    }

    /// The membership set.
    pub fn membership(&self) -> MembershipKind {
        self.membership
    }

    /// The defuzzification method.
    pub fn defuzz(&self) -> Defuzz {
        self.defuzz
    }

    /// Membership degrees of `x` (clamped to the universe) in the seven terms NB..PB.
    #[inline]
    pub fn fuzzify(&self, x: f64) -> [f64; 7] {
        let x = clamp_universe(x);
        let mut mu = [0.0; 7];
        for (m, f) in mu.iter_mut().zip(self.mfs.iter()) {
            *m = f.eval(x);
        }
        mu
    }

    /// Firing strength of each output term, per output: `w[k][T] = max` over the cells of table
    /// `k` whose consequent is `T` of `min(μ_E(row), μ_EC(column))`.
    #[inline]
    pub fn firing(&self, e: f64, ec: f64) -> [[f64; 7]; 3] {
        let me = self.fuzzify(e);
        let mec = self.fuzzify(ec);
        let tables = [&self.rules.dkp, &self.rules.dki, &self.rules.dkd];
        let mut w = [[0.0; 7]; 3];
        for (r, &mr) in me.iter().enumerate() {
            if mr == 0.0 {
                continue;
            }
            for (c, &mc) in mec.iter().enumerate() {
                let a = mr.min(mc);
                if a == 0.0 {
                    continue;
                }
                for k in 0..3 {
                    let t = tables[k][r][c].index();
                    if a > w[k][t] {
                        w[k][t] = a;
                    }
                }
            }
        }
        w
    }

    /// Full inference: `(E, EC)` (already scaled; clamped to [−3, 3] here) → `[ΔKp, ΔKi, ΔKd]`,
    /// each in [−3, 3]. Allocation-free.
    #[inline]
    pub fn infer(&self, e: f64, ec: f64) -> [f64; 3] {
        let w = self.firing(e, ec);
        match self.defuzz {
            Defuzz::Centroid101 => self.centroid_discrete3(&w),
            Defuzz::Exact => [
                self.centroid_exact(&w[0]),
                self.centroid_exact(&w[1]),
                self.centroid_exact(&w[2]),
            ],
        }
    }

    /// Centroid of `μ(y) = max_T min(w[T], μ_T(y))` by the configured method; 0 when no rule
    /// fires (cannot happen with the built-in sets, which cover the universe).
    #[inline]
    pub fn defuzzify(&self, w: &[f64; 7]) -> f64 {
        match self.defuzz {
            Defuzz::Centroid101 => self.centroid_discrete(w),
            Defuzz::Exact => self.centroid_exact(w),
        }
    }

    fn centroid_discrete(&self, w: &[f64; 7]) -> f64 {
        // Aggregate term by term over each term's support only (typically 2–4 terms fire).
        let mut mu = [0.0f64; CENTROID_POINTS];
        for ((&wt, &(lo, hi)), samples) in w.iter().zip(&self.support).zip(&self.samples) {
            if wt <= 0.0 {
                continue;
            }
            for (m, &x) in mu[lo..hi].iter_mut().zip(&samples[lo..hi]) {
                let v = wt.min(x);
                if v > *m {
                    *m = v;
                }
            }
        }
        let (mut num, mut den) = (0.0, 0.0);
        for (&y, &m) in self.ys.iter().zip(mu.iter()) {
            num += y * m;
            den += m;
        }
        if den > 0.0 {
            num / den
        } else {
            0.0
        }
    }

    /// [`Defuzz::Centroid101`] of the three outputs at once, bit-identical to three calls of
    /// `centroid_discrete`: each output's sums run over the grid in the same order, but the six
    /// running sums are interleaved in one loop, so the adds of the three outputs overlap
    /// instead of waiting on one another. Grid points where no output's aggregate is nonzero
    /// are skipped (adding `±0` to a sum changes it only in the sign of an exact zero), and the
    /// aggregates are only ever written and read on the union of the firing terms' supports:
    /// the first firing term of an output writes its clipped samples over all of it (zero
    /// outside its own support, as the zeroed buffer of `centroid_discrete` holds there), so no
    /// buffer of the whole grid is cleared.
    fn centroid_discrete3(&self, w: &[[f64; 7]; 3]) -> [f64; 3] {
        let (mut lo_all, mut hi_all) = (CENTROID_POINTS, 0);
        for wk in w {
            for (&wt, &(lo, hi)) in wk.iter().zip(&self.support) {
                if wt > 0.0 && lo < hi {
                    lo_all = lo_all.min(lo);
                    hi_all = hi_all.max(hi);
                }
            }
        }
        let mut num = [0.0f64; 3];
        let mut den = [0.0f64; 3];
        if lo_all < hi_all {
            let mut buf = [[MaybeUninit::<f64>::uninit(); CENTROID_POINTS]; 3];
            let [b0, b1, b2] = &mut buf;
            let r = lo_all..hi_all;
            let (sup, smp) = (&self.support, &self.samples);
            let m0 = aggregate(&mut b0[r.clone()], lo_all, &w[0], sup, smp);
            let m1 = aggregate(&mut b1[r.clone()], lo_all, &w[1], sup, smp);
            let m2 = aggregate(&mut b2[r.clone()], lo_all, &w[2], sup, smp);
            for (((&y, &a), &b), &c) in self.ys[r].iter().zip(&*m0).zip(&*m1).zip(&*m2) {
                num[0] += y * a;
                den[0] += a;
                num[1] += y * b;
                den[1] += b;
                num[2] += y * c;
                den[2] += c;
            }
        }
        let mut out = [0.0; 3];
        for k in 0..3 {
            if den[k] > 0.0 {
                out[k] = num[k] / den[k];
            }
        }
        out
    }

    fn centroid_exact(&self, w: &[f64; 7]) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        let mut cuts = [0.0; MAX_CUTS];
        for s in 0..self.nbp - 1 {
            let l = self.bp[s];
            let h = self.bp[s + 1] - l;
            let q = &self.coef[s];
            let mut n = 0;
            cuts[n] = 0.0;
            n += 1;
            cuts[n] = h;
            n += 1;
            let live = &self.live[s];
            for t in 0..7 {
                if w[t] <= 0.0 || !live[t] {
                    continue;
                }
                for (u, &wu) in w.iter().enumerate() {
                    if wu > 0.0 {
                        // μ_T(y) = w_U.
                        n = push_roots(q[t][2], q[t][1], q[t][0] - wu, h, &mut cuts, n);
                    }
                    if u > t && wu > 0.0 && live[u] {
                        // μ_T(y) = μ_U(y).
                        n = push_roots(
                            q[t][2] - q[u][2],
                            q[t][1] - q[u][1],
                            q[t][0] - q[u][0],
                            h,
                            &mut cuts,
                            n,
                        );
                    }
                }
            }
            let cuts = &mut cuts[..n];
            insertion_sort(cuts);
            let agg = |t: f64| {
                let mut mu: f64 = 0.0;
                for k in 0..7 {
                    if w[k] > 0.0 && live[k] {
                        let c = &q[k];
                        let m = c[0] + t * (c[1] + t * c[2]);
                        mu = mu.max(w[k].min(m.max(0.0)));
                    }
                }
                mu
            };
            for j in 0..n - 1 {
                let (a, b) = (cuts[j], cuts[j + 1]);
                let len = b - a;
                if len <= 0.0 {
                    continue;
                }
                let m = 0.5 * (a + b);
                let (fa, fm, fb) = (agg(a), agg(m), agg(b));
                den += len / 6.0 * (fa + 4.0 * fm + fb);
                num += len / 6.0 * ((l + a) * fa + 4.0 * (l + m) * fm + (l + b) * fb);
            }
        }
        if den > 0.0 {
            num / den
        } else {
            0.0
        }
    }

    /// Samples output `output` (0 = ΔKp, 1 = ΔKi, 2 = ΔKd) of [`FuzzyScheduler::infer`] on an
    /// `n × n` grid of E and EC spanning [−3, 3] (the rule surface of the paper's Fig. 9).
    /// Rows are `(E, EC, value)`, E-major (E outer, EC inner). Empty if `output > 2` or `n < 2`.
    pub fn surface(&self, output: usize, n: usize) -> Vec<(f64, f64, f64)> {
        if output > 2 || n < 2 {
            return Vec::new();
        }
        let mut v = Vec::with_capacity(n * n);
        for i in 0..n {
            let e = grid_point(i, n);
            for j in 0..n {
                let ec = grid_point(j, n);
                v.push((e, ec, self.infer(e, ec)[output]));
            }
        }
        v
    }
}

/// Aggregation of one output on grid points `lo0..lo0 + seg.len()`: `seg[i] = max_T min(w[T],
/// μ_T)` at point `lo0 + i`, the maximum starting from 0 as in a zeroed buffer. The first firing
/// term writes every element (its samples are 0 outside its support); the others update their
/// supports only, which lie in the segment (the caller's union of the supports). The min and
/// max are comparisons rather than `f64::min`/`max` (no NaN can occur: samples and strengths
/// are finite), so they compile to plain vector min/max instructions. Returns the segment, all
/// of it written.
#[inline]
fn aggregate<'a>(
    seg: &'a mut [MaybeUninit<f64>],
    lo0: usize,
    w: &[f64; 7],
    support: &[(usize, usize); 7],
    samples: &[[f64; CENTROID_POINTS]; 7],
) -> &'a mut [f64] {
    assert!(lo0 + seg.len() <= CENTROID_POINTS);
    let firing = |t: usize| w[t] > 0.0 && support[t].0 < support[t].1;
    let first = (0..7).find(|&t| firing(t));
    match first {
        Some(t) => {
            let wt = w[t];
            for (m, &x) in seg.iter_mut().zip(&samples[t][lo0..]) {
                let v = if wt < x { wt } else { x };
                m.write(if v > 0.0 { v } else { 0.0 });
            }
        }
        None => {
            for m in seg.iter_mut() {
                m.write(0.0);
            }
        }
    }
    // SAFETY: every element of `seg` was written just above (`samples[t][lo0..]` has at least
    // `seg.len()` elements: the segment ends at most at the grid's end), and `MaybeUninit<f64>`
    // has the layout of `f64`.
    let seg = unsafe { &mut *(seg as *mut [MaybeUninit<f64>] as *mut [f64]) };
    for t in first.map_or(7, |t| t + 1)..7 {
        if !firing(t) {
            continue;
        }
        let (wt, (lo, hi)) = (w[t], support[t]);
        for (m, &x) in seg[lo - lo0..hi - lo0].iter_mut().zip(&samples[t][lo..hi]) {
            let v = if wt < x { wt } else { x };
            *m = if v > *m { v } else { *m };
        }
    }
    seg
}

/// Point `i` of MATLAB's 101-point output grid.
#[inline]
fn centroid_point(i: usize) -> f64 {
    -UNIVERSE + 2.0 * UNIVERSE * i as f64 / (CENTROID_POINTS - 1) as f64
}

/// Point `i` of an `n`-point grid spanning the universe, ends included.
#[inline]
pub(crate) fn grid_point(i: usize, n: usize) -> f64 {
    -UNIVERSE + 2.0 * UNIVERSE * i as f64 / (n - 1) as f64
}

/// Clamps to [−3, 3]; NaN becomes 0 (the neutral input) so that inference stays finite.
#[inline]
pub fn clamp_universe(x: f64) -> f64 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(-UNIVERSE, UNIVERSE)
    }
}

/// Appends the roots in (0, h) of `a t² + b t + c` to `cuts[n..]`; returns the new length.
#[inline]
fn push_roots(a: f64, b: f64, c: f64, h: f64, cuts: &mut [f64], mut n: usize) -> usize {
    let mut add = |t: f64, n: &mut usize| {
        if t > 0.0 && t < h && *n < cuts.len() {
            cuts[*n] = t;
            *n += 1;
        }
    };
    let scale = a.abs() * h * h + b.abs() * h + c.abs();
    if scale == 0.0 {
        return n;
    }
    if a.abs() * h * h <= 1e-12 * scale {
        if b.abs() * h > 1e-12 * scale {
            add(-c / b, &mut n);
        }
        return n;
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return n;
    }
    let sq = disc.sqrt();
    // Numerically stable pair of roots.
    let qq = -0.5 * (b + b.signum() * sq);
    if qq != 0.0 {
        add(qq / a, &mut n);
        add(c / qq, &mut n);
    } else {
        add(0.0, &mut n);
    }
    n
}

fn insertion_sort(v: &mut [f64]) {
    for i in 1..v.len() {
        let x = v[i];
        let mut j = i;
        while j > 0 && v[j - 1] > x {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = x;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_full_term_centroids() {
        // Only ZO fires with strength 1: the output is ZO itself, symmetric about 0.
        let s = FuzzyScheduler::new(
            RuleBase::traditional(),
            MembershipKind::LiuJinkun,
            Defuzz::Exact,
        );
        let mut w = [0.0; 7];
        w[3] = 1.0;
        assert!(s.defuzzify(&w).abs() < 1e-15);
        // Only NM = trimf[-3,-2,0] fires fully: triangle centroid (a+b+c)/3 = −5/3.
        let mut w = [0.0; 7];
        w[1] = 1.0;
        assert!((s.defuzzify(&w) + 5.0 / 3.0).abs() < 1e-13);
        // NM clipped at 0.5: trapezoid from −3 to 0 with top [−2.5, −1]; by hand:
        // area = 0.5·(3 + 1.5)/2 = 1.125; moment = ∫ y μ dy =
        //   ∫_{-3}^{-2.5} y (y+3) dy + ∫_{-2.5}^{-1} 0.5 y dy + ∫_{-1}^{0} y (−y/2) dy,
        // each antiderivative written out below.
        let m1 = {
            let f = |y: f64| y * y * y / 3.0 + 1.5 * y * y;
            f(-2.5) - f(-3.0)
        };
        let m2 = 0.25 * (1.0 - 6.25);
        let m3 = {
            let f = |y: f64| -y * y * y / 6.0;
            f(0.0) - f(-1.0)
        };
        let mut w = [0.0; 7];
        w[1] = 0.5;
        let want = (m1 + m2 + m3) / 1.125;
        assert!((s.defuzzify(&w) - want).abs() < 1e-13, "{want}");
    }

    #[test]
    fn discrete_centroid_of_pb() {
        // Only PB = smf[1,3] fires fully. Grid points 1 + 0.06 j, j = 0..33 (y = 1 .. 2.98) plus
        // y = 3. Sum by hand-coded formula of MATLAB's smf at those points.
        let s = FuzzyScheduler::new(
            RuleBase::traditional(),
            MembershipKind::LiuJinkun,
            Defuzz::Centroid101,
        );
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..=100 {
            let y = -3.0 + 0.06 * i as f64;
            let mu = if y <= 1.0 {
                0.0
            } else if y <= 2.0 {
                2.0 * ((y - 1.0) / 2.0).powi(2)
            } else if y < 3.0 {
                1.0 - 2.0 * ((y - 3.0) / 2.0).powi(2)
            } else {
                1.0
            };
            num += y * mu;
            den += mu;
        }
        let mut w = [0.0; 7];
        w[6] = 1.0;
        assert!((s.defuzzify(&w) - num / den).abs() < 1e-12);
        // The published vector (3, 3) → ΔKi = 2.4340 is this value.
        assert!((num / den - 2.4340).abs() < 1e-3);
    }

    #[test]
    fn three_outputs_at_once_give_the_bits_of_one_at_a_time() {
        // Firing strengths of real inferences over a grid of inputs (2–4 firing terms, the
        // supports' union varying), and arbitrary ones (any subset of terms, gaps between the
        // firing supports, none at all for one output).
        let mut next = crate::test_rng::uniform(0x2545_F491_4F6C_DD1D);
        for kind in [MembershipKind::LiuJinkun, MembershipKind::Triangles] {
            let s = FuzzyScheduler::new(RuleBase::improved(), kind, Defuzz::Centroid101);
            let mut cases = Vec::new();
            for i in 0..=40 {
                for j in 0..=40 {
                    cases.push(s.firing(-3.3 + 0.165 * i as f64, -3.3 + 0.165 * j as f64));
                }
            }
            for _ in 0..2000 {
                let mut w = [[0.0; 7]; 3];
                for wk in w.iter_mut() {
                    for x in wk.iter_mut() {
                        let r = next();
                        *x = if r < 0.6 { 0.0 } else { next() };
                    }
                }
                cases.push(w);
            }
            let mut seen = std::collections::BTreeSet::new();
            for w in &cases {
                let got = s.centroid_discrete3(w);
                for k in 0..3 {
                    let want = s.centroid_discrete(&w[k]);
                    assert_eq!(
                        got[k].to_bits(),
                        want.to_bits(),
                        "{kind:?} {w:?} output {k}"
                    );
                    seen.insert(got[k].to_bits());
                }
            }
            // The cases are not all alike.
            assert!(seen.len() > 1000, "{}", seen.len());
        }
    }

    #[test]
    fn roots_found_in_open_interval() {
        let mut cuts = [0.0; 8];
        // (t − 0.25)(t − 0.75) = t² − t + 0.1875.
        let n = push_roots(1.0, -1.0, 0.1875, 1.0, &mut cuts, 0);
        let mut r = cuts[..n].to_vec();
        r.sort_by(f64::total_cmp);
        assert_eq!(r, vec![0.25, 0.75]);
        // Linear 2t − 1 = 0 → 0.5; root outside (0, 1) is dropped.
        assert_eq!(push_roots(0.0, 2.0, -1.0, 1.0, &mut cuts, 0), 1);
        assert_eq!(cuts[0], 0.5);
        assert_eq!(push_roots(0.0, 2.0, -4.0, 1.0, &mut cuts, 0), 0);
    }
}
