//! Several contact points on one catenary: the modal pass of a line under several pantographs.
//!
//! With P pantographs the modal force of mode `m` is `Σ_p φ_m(x_p) F_p`, and the wire height at
//! point `p` at the end of a step is affine in all P end-of-step forces:
//! `y_p = y0_p + Σ_j G_pj F_j`, with `y0_p` the static height plus the free response
//! `Σ_m φ_m(x_p) qp_m` and `G_pj = Σ_m φ_m(x_p) φ_m(x_j) g1q_m` (plus, on the diagonal, the
//! residual flexibility of the truncated modes at `x_p`, the static correction of the one-point
//! pass). The cross terms carry the retained modes only: the truncated modes' static
//! flexibility between two points metres apart is not stored (the per-element residual gives it
//! within one element), so two pantographs closer than an element couple only through the
//! retained modes too.
//!
//! The pass is plain and explicit (two passes per step over the modes: [`CatenaryIntegrator::
//! predict_points`] then [`CatenaryIntegrator::commit_points`]); the one-point pass (`kernel`)
//! stays what a single pantograph runs, so a run with one pantograph is unchanged to the bit.
//! Its cost is proportional to `NM · P²`.
//!
//! On a sectioned line the window follows the **leading** point (the first of the positions):
//! the window model is chosen by it exactly as for one pantograph, the other points are
//! evaluated on that window's modes at their own positions, and a shift hands over the modal
//! force of every point. The plant refuses a trailing point that a window might not hold
//! ([`Catenary::reach_behind`]).

use super::{kernel, Catenary, CatenaryIntegrator, CatenaryState, Phase};
use crate::contact::Affine;

/// Most contact points of one pass (the plant's most pantographs).
pub const MAX_POINTS: usize = 8;

/// The wire at P contact points at the end of a step, affine in the P end-of-step forces.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointsAffine {
    /// Height at each point if every force were zero, m.
    pub height0: Vec<f64>,
    /// Vertical velocity at each point if every force were zero, m/s (0 without contact
    /// damping).
    pub rate0: Vec<f64>,
    /// Height at point `p` per newton at point `j`, `height_per_n[p * P + j]`, m/N.
    pub height_per_n: Vec<f64>,
    /// Velocity at point `p` per newton at point `j`, m/(N s).
    pub rate_per_n: Vec<f64>,
}

impl PointsAffine {
    /// Zeros for `p` points.
    pub fn new(p: usize) -> Self {
        PointsAffine {
            height0: vec![0.0; p],
            rate0: vec![0.0; p],
            height_per_n: vec![0.0; p * p],
            rate_per_n: vec![0.0; p * p],
        }
    }

    /// Number of points.
    pub fn points(&self) -> usize {
        self.height0.len()
    }

    /// The wire at point `p` as an affine function of its own force, the forces `forces` (N) of
    /// the other points given (`forces[p]` is not read).
    pub fn at(&self, p: usize, forces: &[f64]) -> Affine {
        let np = self.points();
        let (mut h, mut r) = (self.height0[p], self.rate0[p]);
        for (j, &f) in forces.iter().enumerate().take(np) {
            if j != p {
                h += self.height_per_n[p * np + j] * f;
                r += self.rate_per_n[p * np + j] * f;
            }
        }
        Affine {
            height0: h,
            height_per_n: self.height_per_n[p * np + p],
            rate0: r,
            rate_per_n: self.rate_per_n[p * np + p],
        }
    }

    /// Sets the number of points to `p` (the values are then to be filled, as
    /// [`CatenaryIntegrator::predict_points`] does); within the room the response was made
    /// with it does not allocate.
    pub fn resize(&mut self, p: usize) {
        self.height0.resize(p, 0.0);
        self.rate0.resize(p, 0.0);
        self.height_per_n.resize(p * p, 0.0);
        self.rate_per_n.resize(p * p, 0.0);
    }

    /// The wire at the `out.points()` consecutive points from `j` (the contact points of one
    /// pantograph over an overlap span) as an affine function of their own forces, the forces
    /// `forces` (N) of the other points given (those of the block are not read).
    pub fn block_into(&self, j: usize, forces: &[f64], out: &mut PointsAffine) {
        let (np, k) = (self.points(), out.points());
        for a in 0..k {
            let p = j + a;
            let (mut h, mut r) = (self.height0[p], self.rate0[p]);
            for (l, &f) in forces.iter().enumerate().take(np) {
                if l < j || l >= j + k {
                    h += self.height_per_n[p * np + l] * f;
                    r += self.rate_per_n[p * np + l] * f;
                }
            }
            out.height0[a] = h;
            out.rate0[a] = r;
            for b in 0..k {
                out.height_per_n[a * k + b] = self.height_per_n[p * np + j + b];
                out.rate_per_n[a * k + b] = self.rate_per_n[p * np + j + b];
            }
        }
    }

    /// Height at point `p` under the forces `forces` (N), m.
    pub fn height(&self, p: usize, forces: &[f64]) -> f64 {
        self.at(p, forces).height(forces[p])
    }
}

impl Catenary {
    /// The beam whose modes carry the points whose leading (first) point is at `x_lead`, and its
    /// origin on the line (m): the catenary itself for one beam, the leading point's window.
    fn points_model(&self, x_lead: f64) -> (&Catenary, f64) {
        self.window_at(x_lead)
    }

    /// The static compliance matrix of the points `xs` (m, the first the leading one), m/N:
    /// `c[p * P + j]`, the retained modes' `Σ φ(x_p) φ(x_j) / ω²` plus, on the diagonal, the
    /// residual flexibility of the truncated modes.
    pub fn static_compliances(&self, xs: &[f64]) -> Vec<f64> {
        let np = xs.len();
        let (m, o) = self.points_model(xs[0]);
        let nm = m.modes();
        let mut phi = vec![0.0; nm * np];
        for (p, &x) in xs.iter().enumerate() {
            m.mode_shapes_at(x - o, &mut phi[p * nm..(p + 1) * nm]);
        }
        let mut c = vec![0.0; np * np];
        for p in 0..np {
            for j in 0..np {
                let mut s = 0.0;
                for n in 0..nm {
                    s += phi[p * nm + n] * phi[j * nm + n] / (m.omega[n] * m.omega[n]);
                }
                c[p * np + j] = s;
            }
            let xl = xs[p] - o;
            c[p * np + p] += m.residual_at(m.locate(xl, 0), xl);
        }
        c
    }

    /// A state at rest in the static equilibrium under upward forces `fs` (N) at the points `xs`
    /// (m, the first the leading one): `q_n = Σ_p φ_n(x_p) F_p / ω_n²`, ready for the passes of
    /// [`CatenaryIntegrator::predict_points`].
    pub fn state_under_static_forces(&self, xs: &[f64], fs: &[f64]) -> CatenaryState {
        assert_eq!(xs.len(), fs.len(), "one force per point");
        let mut s = self.state_under_static_force(xs[0], fs[0]);
        let (m, o) = self.points_model(xs[0]);
        let nm = m.modes();
        let np = xs.len();
        let mut phi = vec![0.0; nm];
        let (mut q, mut fm) = (vec![0.0; nm], vec![0.0; nm]);
        for (&x, &f) in xs.iter().zip(fs) {
            m.mode_shapes_at(x - o, &mut phi);
            for n in 0..nm {
                q[n] += phi[n] * f / (m.omega[n] * m.omega[n]);
                fm[n] += phi[n] * f;
            }
        }
        s.q = q;
        s.fprev = fm;
        s.v = vec![0.0; nm];
        s.phase = Phase::Explicit;
        s.coeffs = None;
        s.pts_phi = vec![0.0; nm * np];
        s.pts_x = xs.to_vec();
        s.pts_f = fs.to_vec();
        s.pts_cursor = xs.iter().map(|&x| m.locate(x - o, 0)).collect();
        s.from_points = true;
        s
    }

    /// Readies a state of the one-point pass for the passes of several points at `xs` (m):
    /// the modal state is kept (made explicit), the points' shapes and forces start at zero.
    /// What a pantograph entering an overlap span does (two points: its two rails), and what a
    /// train does when the number of its contact points changes (a pantograph entering or
    /// leaving an overlap span); the one-point pass continues from the points' state as it is.
    /// Within the room of [`Self::reserve_points`] it does not allocate.
    pub fn enter_points(&self, s: &mut CatenaryState, xs: &[f64]) {
        // On a sectioned line, a shift of the window in this step is made first, while the
        // state still holds the last step's points and forces.
        if let Some(w) = &self.windows {
            let to = w.window_for(xs[0]);
            if to != s.window {
                w.shift(s, to);
            }
        }
        s.make_explicit();
        s.from_points = false;
        let (m, o) = self.points_model(xs[0]);
        let np = xs.len();
        s.pts_phi.clear();
        s.pts_phi.resize(m.modes() * np, 0.0);
        s.pts_x.clear();
        s.pts_x.extend_from_slice(xs);
        s.pts_f.clear();
        s.pts_f.resize(np, 0.0);
        s.pts_cursor.clear();
        s.pts_cursor.extend(xs.iter().map(|&x| m.locate(x - o, 0)));
    }

    /// Makes room in a state for the passes of up to `n` points, so that
    /// [`Self::enter_points`] does not allocate in the time loop.
    pub fn reserve_points(&self, s: &mut CatenaryState, n: usize) {
        let nm = s.q.len().max(self.modes());
        let more = |len: usize, want: usize| want.saturating_sub(len);
        s.pts_phi.reserve_exact(more(s.pts_phi.len(), nm * n));
        s.pts_x.reserve_exact(more(s.pts_x.len(), n));
        s.pts_f.reserve_exact(more(s.pts_f.len(), n));
        s.pts_cursor.reserve_exact(more(s.pts_cursor.len(), n));
    }

    /// The shortest distance behind a pantograph running from `from_m` (m) to the end of the
    /// line that the moving window always holds behind it (infinite for one beam, or where every
    /// window it meets starts at the line's start): a trailing point at most this far behind the
    /// leading one, and on the line, is always inside the leading point's window.
    pub fn reach_behind(&self, from_m: f64) -> f64 {
        match &self.windows {
            None => f64::INFINITY,
            Some(w) => w.reach_behind(from_m, |x| self.model_position(x)),
        }
    }
}

/// The modal pass of a step with several points: what it reads besides the state.
struct Pass<'a> {
    blocks: &'a [kernel::CoeffBlock],
    rows: &'a [[&'a [f64]; 4]; MAX_POINTS],
    ns: &'a [[f64; 4]; MAX_POINTS],
    ds: &'a [[f64; 4]; MAX_POINTS],
    speed: f64,
}

/// The sums of a pass: `y`, `r` per point and `G`, `GR` (row-major `N × N` in the first
/// `N²` values).
type Sums = (
    [f64; MAX_POINTS],
    [f64; MAX_POINTS],
    [f64; MAX_POINTS * MAX_POINTS],
    [f64; MAX_POINTS * MAX_POINTS],
);

impl Pass<'_> {
    /// The pass over the modes for `N` points (`RATE`: with contact damping): advances the
    /// free response in place (`q`, `v` from `q`, `v`, `fp`), writes the points' shapes and
    /// returns the sums. The same operations in the same order for every `N`.
    #[inline(always)]
    fn run<const N: usize, const RATE: bool>(
        &self,
        q_all: &mut [f64],
        v_all: &mut [f64],
        f_all: &[f64],
        shapes: &mut [f64],
    ) -> Sums {
        let nm = q_all.len();
        let (mut y, mut r) = ([0.0; MAX_POINTS], [0.0; MAX_POINTS]);
        let mut g = [0.0; MAX_POINTS * MAX_POINTS];
        let mut gr = [0.0; MAX_POINTS * MAX_POINTS];
        let mut phi = [0.0; N];
        let mut dphi = [0.0; N];
        let rows: [[&[f64]; 4]; N] = std::array::from_fn(|p| {
            let rw = self.rows[p];
            [&rw[0][..nm], &rw[1][..nm], &rw[2][..nm], &rw[3][..nm]]
        });
        let shapes = &mut shapes[..nm * N];
        let (v_all, f_all) = (&mut v_all[..nm], &f_all[..nm]);
        for m in 0..nm {
            let (b, l) = (m / kernel::LANES, m % kernel::LANES);
            let cb = &self.blocks[b];
            let (q, v, fm) = (q_all[m], v_all[m], f_all[m]);
            let qp = cb.p11[l] * q + cb.p12[l] * v + cb.g0q[l] * fm;
            let vp = cb.p21[l] * q + cb.p22[l] * v + cb.g0v[l] * fm;
            q_all[m] = qp;
            v_all[m] = vp;
            let (g1q, g1v) = (cb.g1q[l], cb.g1v[l]);
            for p in 0..N {
                let (n, rw) = (&self.ns[p], &rows[p]);
                let (wi, ti, wj, tj) = (rw[0][m], rw[1][m], rw[2][m], rw[3][m]);
                phi[p] = n[0] * wi + n[1] * ti + n[2] * wj + n[3] * tj;
                if RATE {
                    let d = &self.ds[p];
                    dphi[p] = d[0] * wi + d[1] * ti + d[2] * wj + d[3] * tj;
                }
            }
            shapes[m * N..(m + 1) * N].copy_from_slice(&phi);
            for p in 0..N {
                y[p] += phi[p] * qp;
                for j in 0..N {
                    g[p * N + j] += phi[p] * phi[j] * g1q;
                }
                if RATE {
                    r[p] += phi[p] * vp + self.speed * dphi[p] * qp;
                    for j in 0..N {
                        gr[p * N + j] +=
                            phi[p] * phi[j] * g1v + self.speed * dphi[p] * phi[j] * g1q;
                    }
                }
            }
        }
        (y, r, g, gr)
    }
}

impl CatenaryIntegrator {
    /// First half of a step with several contact points at `xs` (m, at the end of the step, the
    /// first the leading one): fills `out` with the wire at every point, affine in the forces.
    /// `speed` (m/s) adds the convective rate, needed only with contact damping (`with_rate`).
    /// The state must come from [`Catenary::state_under_static_forces`] with as many points.
    ///
    /// # Panics
    /// On a state of another number of points, or called twice without
    /// [`Self::commit_points`].
    pub fn predict_points(
        &self,
        cat: &Catenary,
        s: &mut CatenaryState,
        xs: &[f64],
        speed: f64,
        with_rate: bool,
        out: &mut PointsAffine,
    ) {
        assert!(
            xs.len() == s.pts_x.len() && out.points() == xs.len(),
            "a state and a response of as many points as positions"
        );
        for (p, &x) in xs.iter().enumerate() {
            let (h, slope) = if with_rate {
                cat.static_height(x)
            } else {
                (cat.static_height_only(x), 0.0)
            };
            out.height0[p] = h;
            out.rate0[p] = speed * slope;
        }
        match &cat.windows {
            None => self.predict_points_on(cat, s, xs, 0.0, speed, with_rate, out),
            Some(w) => {
                let to = w.window_for(xs[0]);
                if to != s.window {
                    w.hand_over_points(s, to);
                }
                let (model, o, mi) = w.window(s.window);
                s.x_last = xs[0];
                let integ = &self
                    .windows
                    .as_ref()
                    .expect("the integrator of a sectioned line has the windows' integrators")[mi];
                integ.predict_points_on(model, s, xs, o, speed, with_rate, out);
            }
        }
    }

    /// [`Self::predict_points`] on the modes of `cat`, whose origin is at `o` (m) on the line;
    /// `out` holds the static heights and convective rates on entry.
    #[allow(clippy::too_many_arguments)]
    fn predict_points_on(
        &self,
        cat: &Catenary,
        s: &mut CatenaryState,
        xs: &[f64],
        o: f64,
        speed: f64,
        with_rate: bool,
        out: &mut PointsAffine,
    ) {
        assert!(
            s.phase != Phase::Predicted,
            "CatenaryIntegrator::predict_points called twice without commit_points"
        );
        s.make_explicit();
        let np = xs.len();
        let nm = cat.modes();
        assert!(
            s.q.len() == nm && s.pts_phi.len() == nm * np,
            "modal state of the window's modes"
        );
        assert!(np <= MAX_POINTS, "at most {MAX_POINTS} contact points");
        // Per point: its element's four mode-shape rows and its shape weights, in fixed arrays
        // (no allocation, no bounds check in the pass).
        let empty: &[f64] = &[];
        let mut rows = [[empty; 4]; MAX_POINTS];
        let mut ns = [[0.0; 4]; MAX_POINTS];
        let mut ds = [[0.0; 4]; MAX_POINTS];
        for p in 0..np {
            let xl = xs[p] - o;
            let e = cat.locate(xl, s.pts_cursor[p]);
            s.pts_cursor[p] = e;
            rows[p] = [
                &cat.w_at(e)[..nm],
                &cat.th_at(e)[..nm],
                &cat.w_at(e + 1)[..nm],
                &cat.th_at(e + 1)[..nm],
            ];
            (ns[p], ds[p]) = cat.shape(e, xl);
        }
        s.cursor = s.pts_cursor[0];
        let (q_all, v_all, f_all) = (&mut s.q[..nm], &mut s.v[..nm], &s.fprev[..nm]);
        let shapes = &mut s.pts_phi[..nm * np];
        let pass = Pass {
            blocks: &self.blocks,
            rows: &rows,
            ns: &ns,
            ds: &ds,
            speed,
        };
        macro_rules! dispatch {
            ($($n:literal)+) => {
                match (np, with_rate) {
                    $(($n, false) => pass.run::<$n, false>(q_all, v_all, f_all, shapes),
                      ($n, true) => pass.run::<$n, true>(q_all, v_all, f_all, shapes),)+
                    _ => unreachable!("1 to {MAX_POINTS} points"),
                }
            };
        }
        let (y, r, g, gr) = dispatch!(1 2 3 4 5 6 7 8);
        out.height_per_n.copy_from_slice(&g[..np * np]);
        out.rate_per_n.copy_from_slice(&gr[..np * np]);
        for p in 0..np {
            out.height0[p] += y[p];
            out.rate0[p] += r[p];
            let xl = xs[p] - o;
            out.height_per_n[p * np + p] += cat.residual_at(s.pts_cursor[p], xl);
        }
        s.pts_x.copy_from_slice(xs);
        s.phase = Phase::Predicted;
    }

    /// Second half of a step with several contact points: applies the solved end-of-step forces
    /// `forces` (N, one per point of [`Self::predict_points`]).
    ///
    /// # Panics
    /// Without a [`Self::predict_points`] of the step before it, or with another number of
    /// forces.
    pub fn commit_points(&self, s: &mut CatenaryState, forces: &[f64]) {
        assert!(
            s.phase == Phase::Predicted,
            "CatenaryIntegrator::commit_points without predict_points"
        );
        let np = s.pts_x.len();
        assert_eq!(forces.len(), np, "one force per point");
        let blocks = match &self.windows {
            None => &self.blocks,
            Some(w) => &w[s.model].blocks,
        };
        /// `f₁ = Σ_p φ_p F_p` per mode (in point order), then `q += g1q f₁`, `q̇ += g1v f₁`.
        #[inline(always)]
        fn apply<const N: usize>(
            blocks: &[kernel::CoeffBlock],
            s: &mut CatenaryState,
            forces: &[f64],
        ) {
            let nm = s.q.len();
            let forces: [f64; N] = std::array::from_fn(|p| forces[p]);
            let shapes = &s.pts_phi[..nm * N];
            let (q, v, fp) = (&mut s.q[..nm], &mut s.v[..nm], &mut s.fprev[..nm]);
            for (m, phi) in shapes.chunks_exact(N).enumerate() {
                let (b, l) = (m / kernel::LANES, m % kernel::LANES);
                let cb = &blocks[b];
                let mut f1 = 0.0;
                for p in 0..N {
                    f1 += phi[p] * forces[p];
                }
                q[m] += cb.g1q[l] * f1;
                v[m] += cb.g1v[l] * f1;
                fp[m] = f1;
            }
        }
        match np {
            1 => apply::<1>(blocks, s, forces),
            2 => apply::<2>(blocks, s, forces),
            3 => apply::<3>(blocks, s, forces),
            4 => apply::<4>(blocks, s, forces),
            5 => apply::<5>(blocks, s, forces),
            6 => apply::<6>(blocks, s, forces),
            7 => apply::<7>(blocks, s, forces),
            8 => apply::<8>(blocks, s, forces),
            _ => unreachable!("1 to {MAX_POINTS} points"),
        }
        s.pts_f.copy_from_slice(forces);
        s.f_last = forces[0];
        s.phase = Phase::Explicit;
        s.from_points = true;
    }
}

#[cfg(test)]
mod tests {
    use super::super::{test_params, ModeSelection};
    use super::*;

    /// One point through the P-point pass is the one-point pass up to rounding, over many
    /// steps of a force that varies.
    #[test]
    fn one_point_equals_the_one_point_pass() {
        let cat = Catenary::try_new(test_params(12, 8, ModeSelection::CutoffHz(60.0))).unwrap();
        let integ = cat.integrator(5e-4);
        let x0 = 20.0;
        let mut a = cat.state_under_static_force(x0, 100.0);
        let mut b = cat.state_under_static_forces(&[x0], &[100.0]);
        let mut out = PointsAffine::new(1);
        let mut worst: f64 = 0.0;
        for k in 1..2000 {
            let x = x0 + k as f64 * 5e-4 * 55.0;
            let f = 100.0 + 20.0 * (k as f64 * 0.01).sin();
            let wa = integ.predict(&cat, &mut a, x, 55.0, true);
            integ.predict_points(&cat, &mut b, &[x], 55.0, true, &mut out);
            let wb = out.at(0, &[f]);
            for (u, v) in [
                (wa.height0, wb.height0),
                (wa.height_per_n, wb.height_per_n),
                (wa.rate0, wb.rate0),
                (wa.rate_per_n, wb.rate_per_n),
            ] {
                worst = worst.max((u - v).abs() / u.abs().max(1e-12));
            }
            integ.commit(&mut a, f);
            integ.commit_points(&mut b, &[f]);
        }
        assert!(worst < 1e-9, "relative difference {worst:e}");
        for n in 0..cat.modes() {
            let (qa, qb) = (a.modal_displacement(n), b.modal_displacement(n));
            assert!((qa - qb).abs() <= 1e-9 * qa.abs().max(1e-9), "mode {n}");
        }
    }

    /// The static compliance matrix is symmetric, its diagonal the one-point static compliance,
    /// and the static state under two forces is the superposition of the two one-force states.
    #[test]
    fn two_points_superpose_statically() {
        let cat = Catenary::try_new(test_params(12, 8, ModeSelection::CutoffHz(60.0))).unwrap();
        let xs = [60.0, 29.0];
        let c = cat.static_compliances(&xs);
        assert!((c[1] - c[2]).abs() <= 1e-15 * c[0]);
        for (p, &x) in xs.iter().enumerate() {
            let g = cat.static_compliance(x);
            assert!((c[p * 2 + p] - g).abs() <= 1e-12 * g, "{p}");
        }
        // The cross terms carry the retained modes only: against the direct solve, what the
        // truncated modes add between two points 31 m apart is small.
        let exact = cat.direct_static_deflection(xs[1], 1.0, xs[0]);
        let own = cat.direct_static_deflection(xs[0], 1.0, xs[0]);
        println!(
            "cross compliance 31 m apart: modal {:.6e} m/N, direct {exact:.6e} m/N ({:+.3e} of \
             the point's own compliance {own:.6e} m/N)",
            c[1],
            (c[1] - exact) / own
        );
        assert!((c[1] - exact).abs() < 2e-3 * own);
        let s = cat.state_under_static_forces(&xs, &[100.0, 80.0]);
        let a = cat.state_under_static_force(xs[0], 100.0);
        let b = cat.state_under_static_force(xs[1], 80.0);
        for n in 0..cat.modes() {
            let sum = a.modal_displacement(n) + b.modal_displacement(n);
            let q = s.modal_displacement(n);
            assert!((q - sum).abs() <= 1e-12 * sum.abs().max(1e-12), "mode {n}");
        }
    }
}
