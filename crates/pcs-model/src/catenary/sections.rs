//! Long lines: a moving window of anchor sections.
//!
//! A line cut into sections (support indices in [`SectionParams::ends`]) is not solved as one
//! modal model. The pantograph always runs in a **window** of consecutive sections (`behind`
//! sections behind the one it is in, that one, `ahead` sections ahead; clamped to the line, so a
//! window always has `behind + 1 + ahead` sections), and the window is one beam built by the
//! ordinary single-beam path ([`Catenary::try_new`] on the window's layout, pinned at its end
//! supports). When the pantograph enters a section whose window starts elsewhere, the window
//! shifts: the nodal displacement and velocity of the old window's modal state (the sections kept)
//! are mapped onto the new window's nodes by position, the new section starts at rest, the dropped
//! section is discarded, and the state is projected onto the new window's modes with its mass
//! matrix, `q = Φᵀ M u` (`hand_over`). Windows with the same relative layout share one model, so
//! a uniform line builds a handful of models whatever its length.
//!
//! The static sag, the support heights and the wire profile remain those of the whole line
//! (absolute positions): the window carries only the dynamic displacement.
//!
//! On a line with overlap spans ([`super::rails`]) every position is a model coordinate of the
//! unfolded line: a section is a range of its supports, an end at either support of an overlap
//! span is that overlap's break (the section before ends with the ending rail, the next begins
//! with the starting rail, across the gap between them), a window's layout keeps the overlaps
//! with both rails inside it, and the window follows the ending rail's point over a span, so it
//! holds both rails there. A window of whole rails truncates nothing: the rails are
//! structurally independent.

use super::kernel;
use super::line::{relocated, JointSpec, LineLayout, OverlapSpec, Placed, Spacing, SupportSpec};
use super::rails::{RailSolves, Rails};
use super::store::ModeStore;
use super::{Catenary, CatenaryParams, CatenaryState, Phase, WindowModes};
use crate::ModelError;
use std::sync::Arc;

/// How a line is cut into anchor sections and how many of them the moving window holds.
#[derive(Debug, Clone, PartialEq)]
pub struct SectionParams {
    /// Interior supports (indices, ascending, in `1..spans`) where one section ends and the
    /// next begins; empty: the line is one section, one beam (no window).
    pub ends: Vec<usize>,
    /// Sections the window keeps behind the pantograph's section.
    pub behind: usize,
    /// Sections the window holds ahead of the pantograph's section (at least 1).
    pub ahead: usize,
}

impl Default for SectionParams {
    fn default() -> Self {
        SectionParams {
            ends: Vec::new(),
            behind: 1,
            ahead: 1,
        }
    }
}

/// Most sections the window holds behind or ahead of the pantograph's section.
pub const MAX_WINDOW_SIDE: usize = 8;

impl SectionParams {
    /// A uniform cut: a section every `spans_per_section` spans of a line of `spans` spans (one
    /// section, no ends, when `spans_per_section >= spans`).
    pub fn every(spans: usize, spans_per_section: usize, behind: usize, ahead: usize) -> Self {
        let n = spans_per_section.max(1);
        SectionParams {
            ends: (1..).map(|i| i * n).take_while(|&k| k < spans).collect(),
            behind,
            ahead,
        }
    }

    /// Number of sections of a line of `spans` spans.
    pub fn sections(&self) -> usize {
        self.ends.len() + 1
    }

    /// Checks the cut against a line of `spans` spans.
    pub fn validate(&self, spans: usize) -> Result<(), ModelError> {
        if self.ends.is_empty() {
            return Ok(());
        }
        let mut prev = 0;
        for &k in &self.ends {
            if !(k > prev && k < spans) {
                return Err(ModelError::out_of_range(
                    "catenary.section_spans",
                    k,
                    &format!(
                        "section ends are interior supports in ascending order, in 1..{spans} (after support {prev})"
                    ),
                ));
            }
            prev = k;
        }
        if self.behind > MAX_WINDOW_SIDE {
            return Err(ModelError::out_of_range(
                "catenary.sections_behind",
                self.behind,
                &format!("must be an integer in 0..={MAX_WINDOW_SIDE}"),
            ));
        }
        if !(1..=MAX_WINDOW_SIDE).contains(&self.ahead) {
            return Err(ModelError::out_of_range(
                "catenary.sections_ahead",
                self.ahead,
                &format!(
                    "must be an integer in 1..={MAX_WINDOW_SIDE} (with none ahead the pantograph would run into the window's pinned end)"
                ),
            ));
        }
        let w = self.behind + 1 + self.ahead;
        if w > self.sections() {
            return Err(ModelError::out_of_range(
                "catenary.sections_behind",
                self.behind,
                &format!(
                    "the window (catenary.sections_behind + 1 + catenary.sections_ahead = {w} sections, each side its key's value or, when unset, the fewest sections that reach the default distance) is larger than the line's {} sections (cut by catenary.section_spans or the line file's section_ends_m): cut the line into more sections or set catenary.sections_behind and catenary.sections_ahead to a window of at most that many",
                    self.sections()
                ),
            ));
        }
        Ok(())
    }
}

/// One anchor section of a sectioned line.
#[derive(Debug, Clone, Copy)]
struct Section {
    /// Its first and last support in the model's order of supports (the line's, or on a line
    /// with overlap spans the unfolded line's, [`super::rails`]): two sections share a support
    /// at a cut inside a rail; at an overlap's break the next one starts at the support after
    /// (the starting rail's first), across the gap between the rails.
    model: (usize, usize),
    /// Its first and last support in the line (at an overlap's break the two sections overlap
    /// by the overlap span).
    line: (usize, usize),
    /// Where a pantograph enters it (its ending rail's point, the one its window follows, leaves
    /// the section before), m on the line: its first support, or after an overlap's break the
    /// end of the overlap span.
    entry_m: f64,
}

/// The window models of a sectioned line and where each window lies.
#[derive(Debug)]
pub(crate) struct Windows {
    sections: Vec<Section>,
    /// The line's length, m.
    line_end_m: f64,
    /// The model coordinates of the supports in the model's order (the line's spacing on a
    /// line without overlaps).
    spacing: Spacing,
    behind: usize,
    /// Sections per window.
    width: usize,
    /// Model coordinate of the first support of the window starting at each section (`sections
    /// − width + 1` windows), m.
    origin: Vec<f64>,
    /// The model of each window (index into `models`).
    model_of: Vec<usize>,
    /// The distinct window models.
    models: Vec<Arc<Catenary>>,
    /// For each model, the model whose layout is its mirror image and whose modes it took
    /// reflected (`None`: solved).
    mirror_of: Vec<Option<usize>>,
}

/// Positions of two window layouts closer than this are the same, m (rounding of the shift).
const SAME_POSITION_M: f64 = 1e-9;

/// Nodes of two windows closer than this are the same node, m.
const SAME_NODE_M: f64 = 1e-7;

/// The anchor sections of the line `layout` (spacing `spacing`, rails `rails` on a line with
/// overlap spans) cut at the supports `ends` (validated: an end at either support of an overlap
/// span is that overlap's break), and the model's order of supports (see [`Section::model`]).
fn sections_of(
    ends: &[usize],
    layout: &LineLayout,
    spacing: &Spacing,
    rails: Option<&Rails>,
) -> (Vec<Section>, Spacing) {
    let spans = spacing.spans();
    let Some(rails) = rails else {
        let mut bounds = vec![0];
        bounds.extend(ends);
        bounds.push(spans);
        let sections = bounds
            .windows(2)
            .map(|b| Section {
                model: (b[0], b[1]),
                line: (b[0], b[1]),
                entry_m: spacing.start(b[0]),
            })
            .collect();
        return (sections, spacing.clone());
    };
    // The first support of each rail in the model's order.
    let mut offset = Vec::with_capacity(rails.rails.len());
    let mut n = 0;
    for r in &rails.rails {
        offset.push(n);
        n += r.supports.1 - r.supports.0 + 1;
    }
    let model_index = |r: usize, k: usize| offset[r] + k - rails.rails[r].supports.0;
    let last_rail = rails.rails.len() - 1;
    let mut sections = Vec::with_capacity(ends.len() + 1);
    let mut start = (0, 0, spacing.start(0));
    for &k in ends {
        let (line0, model0, entry_m) = start;
        match layout
            .overlaps
            .iter()
            .position(|o| k == o.span || k == o.span + 1)
        {
            // A break: this section ends with rail i, the next begins with rail i + 1.
            Some(i) => {
                let end = rails.rails[i].supports.1;
                sections.push(Section {
                    model: (model0, model_index(i, end)),
                    line: (line0, end),
                    entry_m,
                });
                let begin = rails.rails[i + 1].supports.0;
                start = (begin, model_index(i + 1, begin), spacing.start(end));
            }
            // A cut inside a rail: a shared support.
            None => {
                let r = rails.at(spacing.start(k)).0;
                let u = model_index(r, k);
                sections.push(Section {
                    model: (model0, u),
                    line: (line0, k),
                    entry_m,
                });
                start = (k, u, spacing.start(k));
            }
        }
    }
    let (line0, model0, entry_m) = start;
    sections.push(Section {
        model: (model0, model_index(last_rail, spans)),
        line: (line0, spans),
        entry_m,
    });
    (sections, rails.unfolded(layout).0.spacing())
}

impl Windows {
    /// The windows of the whole line `layout` (spacing `spacing`, rails `rails` on a line with
    /// overlap spans) cut by `params.sections`; the solved models' eigen-solutions through
    /// `store`, a window model of several rails from the rails' solves in `solves` (shared by
    /// every window: a rail held by several windows is solved once).
    pub(crate) fn build(
        params: &CatenaryParams,
        layout: &LineLayout,
        spacing: &Spacing,
        rails: Option<&Rails>,
        store: Option<&dyn ModeStore>,
        solves: &mut RailSolves,
    ) -> Result<Windows, ModelError> {
        let sec = &params.sections;
        let (sections, model_spacing) = sections_of(&sec.ends, layout, spacing, rails);
        let width = sec.behind + 1 + sec.ahead;
        let mut origin = Vec::new();
        let mut model_of = Vec::new();
        let mut models: Vec<Arc<Catenary>> = Vec::new();
        let mut layouts: Vec<LineLayout> = Vec::new();
        let mut mirror_of = Vec::new();
        for ws in 0..=sections.len() - width {
            let (first, last) = (sections[ws], sections[ws + width - 1]);
            let o = model_spacing.start(first.model.0);
            let end = model_spacing.start(last.model.1);
            let wl = window_layout(layout, spacing, rails, (first, last), (o, end));
            let found = layouts.iter().position(|l| same_layout(l, &wl));
            let m = match found {
                Some(i) => i,
                None => {
                    let mut p = params.clone();
                    p.spans = wl.spans();
                    p.line = Some(Arc::new(wl.clone()));
                    p.sections = SectionParams::default();
                    p.wear_amplitude_m = 0.0;
                    p.support_height_sigma_m = 0.0;
                    // A layout that is the mirror image of one already built takes its modes
                    // reflected; the others are solved, started from the last model's spectrum.
                    let mirror = layouts.iter().position(|l| same_layout(&reflected(l), &wl));
                    let near = models.last().map(|c| c.eigenvalues());
                    let from = match mirror {
                        Some(i) => WindowModes::Mirror(&models[i], near.as_deref()),
                        None => WindowModes::Solve(near.as_deref()),
                    };
                    let (model, reflected) = Catenary::try_new_window(p, from, store, solves)?;
                    models.push(Arc::new(model));
                    // Solved after all when the meshes are not each other's mirror image.
                    mirror_of.push(mirror.filter(|_| reflected));
                    layouts.push(wl);
                    models.len() - 1
                }
            };
            origin.push(o);
            model_of.push(m);
        }
        Ok(Windows {
            sections,
            line_end_m: spacing.start(spacing.spans()),
            spacing: model_spacing,
            behind: sec.behind,
            width,
            origin,
            model_of,
            models,
            mirror_of,
        })
    }

    /// For each window model, the model whose modes it took reflected (`None`: solved).
    pub(crate) fn mirror_of(&self) -> &[Option<usize>] {
        &self.mirror_of
    }

    /// The distinct window models.
    pub(crate) fn models(&self) -> &[Arc<Catenary>] {
        &self.models
    }

    /// The window the pantograph whose contact point is at model coordinate `u` runs in (on a
    /// line with overlap spans, over a span, the ending rail's point: its window holds the
    /// starting rail's too, the section ahead).
    #[inline]
    pub(crate) fn window_for(&self, u: f64) -> usize {
        let span = self.spacing.locate(u);
        let sec = self
            .sections
            .partition_point(|s| s.model.0 <= span)
            .saturating_sub(1);
        window_start(sec, self.sections.len(), self.behind, self.width)
    }

    /// The model and origin (m) of window `w`, and the model's index.
    #[inline]
    pub(crate) fn window(&self, w: usize) -> (&Arc<Catenary>, f64, usize) {
        let m = self.model_of[w];
        (&self.models[m], self.origin[w], m)
    }

    /// Number of windows.
    pub(crate) fn count(&self) -> usize {
        self.origin.len()
    }

    /// The support range (first, last support index of the line) of window `w`.
    pub(crate) fn supports_of(&self, w: usize) -> (usize, usize) {
        (
            self.sections[w].line.0,
            self.sections[w + self.width - 1].line.1,
        )
    }

    /// Moves the state `s` (of its window) onto window `to`: the nodal displacement and velocity
    /// of the sections the two windows share, mapped by position, the rest at rest, projected
    /// onto the new window's modes with its mass matrix (`q = Φᵀ M u`). The modal force of the
    /// last step is the new modes' shapes at the last contact point times its force.
    pub(crate) fn hand_over(&self, s: &mut CatenaryState, to: usize) {
        let (new, o_new, m_new) = self.window(to);
        let f = match s.phase {
            Phase::Implicit(f) => f,
            _ => s.f_last,
        };
        s.make_explicit();
        let (mut scratch, at) = self.map_state(s, to);
        let nm = new.modes();
        let (qq, phi) = scratch[at..].split_at_mut(2 * nm);
        let (q, qd) = qq.split_at(nm);
        let phi = &mut phi[..nm];
        let xl = s.x_last - o_new;
        phi.fill(0.0);
        new.mode_shapes_at(xl, phi);
        s.fprev.clear();
        s.fprev.extend(phi.iter().map(|p| p * f));
        install(s, q, qd);
        s.scratch.0 = scratch;
        s.phase = Phase::Explicit;
        s.coeffs = None;
        s.cursor = new.locate(xl, 0);
        s.window = to;
        s.model = m_new;
        s.f_last = f;
    }

    /// Moves the state `s` onto window `to`: [`Self::hand_over_points`] after a pass of several
    /// points (their forces are the last step's modal force), else [`Self::hand_over`].
    pub(crate) fn shift(&self, s: &mut CatenaryState, to: usize) {
        if s.from_points {
            self.hand_over_points(s, to);
        } else {
            self.hand_over(s, to);
        }
    }

    /// [`Self::hand_over`] of a state with several contact points (`super::points`): the state
    /// is explicit, and the modal force of the last step is the sum over the points of the new
    /// modes' shapes at each point's last position times its force.
    pub(crate) fn hand_over_points(&self, s: &mut CatenaryState, to: usize) {
        let (new, o_new, m_new) = self.window(to);
        s.make_explicit();
        let (mut scratch, at) = self.map_state(s, to);
        let nm = new.modes();
        let (qq, phi) = scratch[at..].split_at_mut(2 * nm);
        let (q, qd) = qq.split_at(nm);
        let phi = &mut phi[..nm];
        s.fprev.clear();
        s.fprev.resize(nm, 0.0);
        for (&x, &f) in s.pts_x.iter().zip(&s.pts_f) {
            phi.fill(0.0);
            new.mode_shapes_at(x - o_new, phi);
            for (a, p) in s.fprev.iter_mut().zip(phi.iter()) {
                *a += p * f;
            }
        }
        install(s, q, qd);
        let np = s.pts_x.len();
        s.pts_phi.clear();
        s.pts_phi.resize(nm * np, 0.0);
        s.scratch.0 = scratch;
        s.phase = Phase::Explicit;
        s.coeffs = None;
        s.cursor = new.locate(s.x_last - o_new, 0);
        for (c, &x) in s.pts_cursor.iter_mut().zip(&s.pts_x) {
            *c = new.locate(x - o_new, 0);
        }
        s.window = to;
        s.model = m_new;
    }

    /// The shortest distance behind a pantograph at or after `from_m` (m, on the line) that its
    /// window holds on every section it reaches (infinite when every such window starts at the
    /// line's start): a pantograph that far behind it, and on the line, always has its contact
    /// points (both rails' over an overlap span) inside its window. `model` gives the model
    /// coordinate of a line position on the rail the window follows there (the ending rail's
    /// over a span).
    pub(crate) fn reach_behind(&self, from_m: f64, model: impl Fn(f64) -> f64) -> f64 {
        let entries: Vec<f64> = self.sections.iter().map(|s| s.entry_m).collect();
        reach_behind_of(&entries, self.line_end_m, from_m, |_, x| {
            self.window_for(model(x))
        })
    }

    /// The nodal displacement and velocity of the explicit state `s` (of its window) on the
    /// nodes of window `to`, mapped by position, projected onto the new window's modes: returns
    /// the state's work space (taken out of `s`, to be put back) and the offset in it of the new
    /// modal displacements `q`, followed by the velocities `qd` and `nm` free values.
    fn map_state(&self, s: &mut CatenaryState, to: usize) -> (Vec<f64>, usize) {
        let (old, o_old, _) = self.window(s.window);
        let (new, o_new, _) = self.window(to);
        let (nd, nm) = (new.dofs.n, new.modes());
        // The work space, sized by `reserve_for_hand_over` (grown here only for a state that
        // was not made by this line's `state_under_static_force`, e.g. a clone).
        let mut scratch = std::mem::take(&mut s.scratch.0);
        if scratch.len() < 4 * nd + 3 * nm {
            scratch.resize(4 * nd + 3 * nm, 0.0);
        }
        let (u, rest) = scratch.split_at_mut(nd);
        let (v, rest) = rest.split_at_mut(nd);
        let (mu, rest) = rest.split_at_mut(nd);
        let (mv, rest) = rest.split_at_mut(nd);
        let (q, rest) = rest.split_at_mut(nm);
        let qd = &mut rest[..nm];
        let (from, onto) = ((&**old, o_old), (&**new, o_new));
        // The same operations in the same order either way (no fused multiply–add), so the
        // same bits: the AVX2 build of the two passes takes a quarter of the instructions.
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is available on this processor (checked just above).
            unsafe { map_project_avx2(from, onto, (&s.q, &s.v), u, v, mu, mv, q, qd) };
            return (scratch, 4 * nd);
        }
        map_project(from, onto, (&s.q, &s.v), u, v, mu, mv, q, qd);
        (scratch, 4 * nd)
    }

    /// Sizes the hand-over's work space and the modal vectors of `s` for the largest window
    /// model, so that no hand-over of this line allocates.
    pub(crate) fn reserve_for_hand_over(&self, s: &mut CatenaryState) {
        let nd = self.models.iter().map(|c| c.dofs.n).max().unwrap_or(0);
        let nm = self.models.iter().map(|c| c.modes()).max().unwrap_or(0);
        s.scratch.0 = vec![0.0; 4 * nd + 3 * nm];
        for x in [&mut s.q, &mut s.v, &mut s.fprev] {
            x.reserve(nm.saturating_sub(x.len()));
        }
        let nb = nm.div_ceil(kernel::LANES);
        s.free.reserve(nb.saturating_sub(s.free.len()));
    }
}

/// The modal state `q` (displacements `q.0`, velocities `q.1`) of window model `old` (origin
/// `o_old`) moved onto window model `new`: [`map_nodes`], then [`project2`] into `qn`, `qdn`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn map_project(
    old: (&Catenary, f64),
    new: (&Catenary, f64),
    q: (&[f64], &[f64]),
    u: &mut [f64],
    v: &mut [f64],
    mu: &mut [f64],
    mv: &mut [f64],
    qn: &mut [f64],
    qdn: &mut [f64],
) {
    map_nodes(old, new, q.0, q.1, u, v);
    project2(new.0, u, v, mu, mv, qn, qdn);
}

/// [`map_project`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
fn map_project_avx2(
    old: (&Catenary, f64),
    new: (&Catenary, f64),
    q: (&[f64], &[f64]),
    u: &mut [f64],
    v: &mut [f64],
    mu: &mut [f64],
    mv: &mut [f64],
    qn: &mut [f64],
    qdn: &mut [f64],
) {
    map_project(old, new, q, u, v, mu, mv, qn, qdn)
}

/// The nodal displacement `u` and velocity `v` (dofs of `new`, zero elsewhere) of the modal
/// state `q`, `qv` of `old` at the nodes of `new` (window origins `o_old`, `o_new`) that are
/// also nodes of `old`, mapped by position: one pass over the rows of those nodes.
#[inline(always)]
fn map_nodes(
    (old, o_old): (&Catenary, f64),
    (new, o_new): (&Catenary, f64),
    q: &[f64],
    qv: &[f64],
    u: &mut [f64],
    v: &mut [f64],
) {
    u.fill(0.0);
    v.fill(0.0);
    let nm_old = old.modes();
    let row = |i: usize| &old.phi[i * nm_old..(i + 1) * nm_old];
    let xo = &old.mesh.x;
    let mut prev: Option<(usize, usize)> = None;
    for (k, &xk) in new.mesh.x.iter().enumerate() {
        let xa = xk + o_new;
        // The old node at the same position; the second node of an expansion joint takes
        // the second old node there.
        let j = match prev {
            Some((pk, pj)) if new.mesh.x[pk] == xk => pj + 1,
            _ => xo.partition_point(|&x| x + o_old < xa - SAME_NODE_M),
        };
        if j >= xo.len() || (xo[j] + o_old - xa).abs() > SAME_NODE_M {
            prev = None;
            continue;
        }
        prev = Some((k, j));
        if let (Some(i), Some(io)) = (new.dofs.w[k], old.dofs.w[j]) {
            [u[i], v[i]] = dot2(row(io), q, qv);
        }
        let (i, io) = (new.dofs.th[k], old.dofs.th[j]);
        [u[i], v[i]] = dot2(row(io), q, qv);
    }
}

/// Puts the new window's modal state `q`, `qd` into `s` (within the capacity
/// `Windows::reserve_for_hand_over` gave it) with a cleared free response.
fn install(s: &mut CatenaryState, q: &[f64], qd: &[f64]) {
    s.q.clear();
    s.q.extend_from_slice(q);
    s.v.clear();
    s.v.extend_from_slice(qd);
    s.free.clear();
    s.free.resize(
        q.len().div_ceil(kernel::LANES),
        kernel::FreeBlock::default(),
    );
}

/// `[row · q, row · v]`: one dof's displacement and velocity from the modal state, in four
/// partial sums by mode index modulo 4 (a fixed order).
#[inline(always)]
fn dot2(row: &[f64], q: &[f64], v: &[f64]) -> [f64; 2] {
    let (mut a, mut b) = ([0.0f64; 4], [0.0f64; 4]);
    let n4 = row.len() / 4 * 4;
    for ((r, x), y) in row[..n4]
        .chunks_exact(4)
        .zip(q[..n4].chunks_exact(4))
        .zip(v[..n4].chunks_exact(4))
    {
        for l in 0..4 {
            a[l] += r[l] * x[l];
            b[l] += r[l] * y[l];
        }
    }
    for m in n4..row.len() {
        a[m - n4] += row[m] * q[m];
        b[m - n4] += row[m] * v[m];
    }
    [(a[0] + a[1]) + (a[2] + a[3]), (b[0] + b[1]) + (b[2] + b[3])]
}

/// `(q, qd) = (Φᵀ M u, Φᵀ M v)`: the modal coordinates of nodal vectors `u` and `v`
/// (M-orthonormal modes), in one pass over the mode matrix (the pass is bound by reading it);
/// `mu`, `mv` are work space of the dofs' length.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn project2(
    c: &Catenary,
    u: &[f64],
    v: &[f64],
    mu: &mut [f64],
    mv: &mut [f64],
    q: &mut [f64],
    qd: &mut [f64],
) {
    let nm = c.modes();
    mu.fill(0.0);
    mv.fill(0.0);
    c.m.mul_vec(u, mu);
    c.m.mul_vec(v, mv);
    q.fill(0.0);
    qd.fill(0.0);
    for (i, (&x, &y)) in mu.iter().zip(mv.iter()).enumerate() {
        if x != 0.0 || y != 0.0 {
            let row = &c.phi[i * nm..(i + 1) * nm];
            for ((qm, vm), r) in q.iter_mut().zip(qd.iter_mut()).zip(row) {
                *qm += r * x;
                *vm += r * y;
            }
        }
    }
}

/// The layout of the window of the sections `first` to `last` of the whole line (model
/// coordinates `o` to `end`), relative to its first support: its supports (values kept, height
/// offsets dropped: they shape the static wire, not the dynamics), the busbar joints strictly
/// inside (masses only), the expansion joints and the overlap spans with both rails inside
/// (their rises and ramps kept: they shape the static wire alone, which the window takes from
/// the whole line). A joint is inside by its model coordinate (on the rail it is on).
fn window_layout(
    layout: &LineLayout,
    spacing: &Spacing,
    rails: Option<&Rails>,
    (first, last): (Section, Section),
    (o, end): (f64, f64),
) -> LineLayout {
    let (s0, s1) = (first.line.0, last.line.1);
    let o_line = spacing.start(s0);
    let supports = (s0..=s1)
        .map(|k| SupportSpec {
            x_m: match spacing {
                Spacing::Uniform { span, .. } => (k - s0) as f64 * span,
                Spacing::Positions(_) => spacing.start(k) - o_line,
            },
            k_n_per_m: layout.supports[k].k_n_per_m,
            m_kg: layout.supports[k].m_kg,
            height_offset_m: 0.0,
        })
        .collect();
    let model = |x: f64| rails.map_or(x, |r| r.model_position(x, r.at(x).0));
    let inside = |x: f64| {
        let u = model(x);
        u > o && u < end
    };
    let to = |x: f64| x - o_line;
    // The joints' steps and kinks shape the static wire alone.
    let joints = relocated(&layout.joints, inside, to)
        .into_iter()
        .map(|j| JointSpec {
            step_m: 0.0,
            kink_rad: 0.0,
            ..j
        })
        .collect();
    let expansion_joints = relocated(&layout.expansion_joints, inside, to);
    // Overlap i is inside when its ending rail's end and its starting rail's start both are:
    // the gap between them lies in the window's model range.
    let overlaps = match rails {
        None => Vec::new(),
        Some(r) => layout
            .overlaps
            .iter()
            .enumerate()
            .filter(|&(i, _)| {
                // A window starts or ends at a section's end, never at a rail's end inside the
                // window, so these are exact.
                let (a, b) = (&r.rails[i], &r.rails[i + 1]);
                a.end_m + a.shift_m > o && b.start_m + b.shift_m < end
            })
            .map(|(_, ov)| OverlapSpec {
                span: ov.span - s0,
                ..ov.clone()
            })
            .collect(),
    };
    LineLayout {
        supports,
        joints,
        profile: Vec::new(),
        expansion_joints,
        overlaps,
    }
}

/// The mirror image of the window layout `l` (positions measured from its other end).
pub(super) fn reflected(l: &LineLayout) -> LineLayout {
    let len = l.supports.last().map_or(0.0, |s| s.x_m);
    LineLayout {
        supports: mirrored(&l.supports, len),
        joints: mirrored(&l.joints, len),
        profile: Vec::new(),
        expansion_joints: mirrored(&l.expansion_joints, len),
        // Span k is span n − 1 − k of the mirror image, whose ending rail is the starting one.
        overlaps: l
            .overlaps
            .iter()
            .rev()
            .map(|o| OverlapSpec {
                span: l.spans() - 1 - o.span,
                ending_rise_m: o.starting_rise_m,
                ending_ramp_m: o.starting_ramp_m,
                starting_rise_m: o.ending_rise_m,
                starting_ramp_m: o.ending_ramp_m,
            })
            .collect(),
    }
}

/// The entries of a layout in reverse order, each at `len − x`.
fn mirrored<T: Placed>(items: &[T], len: f64) -> Vec<T> {
    items.iter().rev().map(|i| i.at(len - i.x_m())).collect()
}

/// Whether two window layouts are the same beam (positions to [`SAME_POSITION_M`], values to the
/// bit, the overlap spans at the same supports: their rises and ramps shape the static wire
/// alone, which a window never reads).
pub(super) fn same_layout(a: &LineLayout, b: &LineLayout) -> bool {
    let near = |x: f64, y: f64| (x - y).abs() <= SAME_POSITION_M;
    a.overlaps.len() == b.overlaps.len()
        && a.overlaps
            .iter()
            .zip(&b.overlaps)
            .all(|(s, t)| s.span == t.span)
        && a.supports.len() == b.supports.len()
        && a.joints.len() == b.joints.len()
        && a.expansion_joints.len() == b.expansion_joints.len()
        && a.supports
            .iter()
            .zip(&b.supports)
            .all(|(s, t)| near(s.x_m, t.x_m) && s.k_n_per_m == t.k_n_per_m && s.m_kg == t.m_kg)
        && a.joints
            .iter()
            .zip(&b.joints)
            .all(|(s, t)| near(s.x_m, t.x_m) && s.mass_kg == t.mass_kg)
        && a.expansion_joints
            .iter()
            .zip(&b.expansion_joints)
            .all(|(s, t)| {
                near(s.x_m, t.x_m)
                    && s.vertical_n_per_m == t.vertical_n_per_m
                    && s.rotational_n_m_per_rad == t.rotational_n_m_per_rad
                    && s.mass_kg == t.mass_kg
            })
}

/// The first section of the moving window of a pantograph in section `sec` of a line of `n`
/// sections: `behind` sections behind it, clamped so that the window's `width` sections lie on
/// the line.
pub fn window_start(sec: usize, n: usize, behind: usize, width: usize) -> usize {
    sec.saturating_sub(behind).min(n.saturating_sub(width))
}

/// The shortest distance behind a pantograph at or after `from_m` that its window holds on
/// every section it reaches (m; infinite when every such window starts at the line's start),
/// for sections entered at `entries` (ascending, m on the line) on a line ending at
/// `line_end_m`: `window_of(sec, x)` is the first section of the window of a pantograph
/// entering section `sec` at `x`. Shared by the windows of a built line and by the scenario's
/// check before any catenary is built, so that both walk the line alike.
pub fn reach_behind_of(
    entries: &[f64],
    line_end_m: f64,
    from_m: f64,
    window_of: impl Fn(usize, f64) -> usize,
) -> f64 {
    let mut reach = f64::INFINITY;
    for (sec, &entry) in entries.iter().enumerate() {
        let end = entries.get(sec + 1).copied().unwrap_or(line_end_m);
        if end <= from_m {
            continue;
        }
        let x = entry.max(from_m);
        let ws = window_of(sec, x);
        if ws > 0 {
            reach = reach.min(x - entries[ws]);
        }
    }
    reach
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catenary::line::ExpansionJointSpec;
    use crate::catenary::ModeSelection;

    fn params(
        spans: usize,
        per_section: usize,
        eps: usize,
        modes: ModeSelection,
    ) -> CatenaryParams {
        CatenaryParams {
            sections: SectionParams::every(spans, per_section, 1, 1),
            ..crate::catenary::test_params(spans, eps, modes)
        }
    }

    /// Every node of the whole line inside `supports` (a support range), but the first.
    fn nodes_between(cat: &Catenary, (a, b): (usize, usize)) -> Vec<usize> {
        let m = cat.mesh();
        (m.support_nodes[a] + 1..m.support_nodes[b]).collect()
    }

    /// With every mode of the window kept, the modes span the window's whole space, so a state
    /// restricted to the kept sections is carried over exactly: the static deflection under a
    /// point force in the kept sections reads the same at every kept node after the shift.
    #[test]
    fn a_state_in_both_windows_spaces_is_carried_over_exactly() {
        // 12 spans, sections of 2, windows of 3 sections (6 spans, 4 elements each, no joint
        // nodes: 48 dofs, all of them modes).
        let mut p = params(12, 2, 4, ModeSelection::Count(48));
        p.properties.joint_mass_kg = 0.0;
        let cat = Catenary::try_new(p).unwrap();
        assert_eq!(cat.window_models()[0].matrices().0.order(), 48);
        assert_eq!(cat.window_count(), 4);
        let xf = 3.0 * 8.5 + 2.0; // inside section 1, kept by the shift from window 0 to 1
        let mut s = cat.state_under_static_force(xf, 150.0);
        assert_eq!(cat.state_window(&s).unwrap().0, 0);
        let kept = nodes_between(&cat, (2, 6));
        let before: Vec<f64> = kept.iter().map(|&n| cat.node_displacement(&s, n)).collect();
        let peak = before.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(peak > 1e-5, "{peak}");
        cat.hand_over(&mut s, 1);
        assert_eq!(cat.state_window(&s).unwrap(), (1, (2, 8)));
        let mut worst = 0.0f64;
        for (&n, &b) in kept.iter().zip(&before) {
            worst = worst.max((cat.node_displacement(&s, n) - b).abs());
        }
        assert!(worst < 1e-10 * peak, "{worst} of {peak}");
        // The new section starts at rest, the dropped one is gone.
        for n in nodes_between(&cat, (6, 8)) {
            assert!(cat.node_displacement(&s, n).abs() < 1e-10 * peak);
        }
        for n in nodes_between(&cat, (0, 2)) {
            assert_eq!(cat.node_displacement(&s, n), 0.0);
        }
    }

    /// The same across an expansion joint in the kept sections: its two rail ends (a double
    /// node) are carried over each to its own.
    #[test]
    fn an_expansion_joint_is_carried_over_exactly() {
        // 8 spans, sections of 2, two windows of 6 spans; two expansion joints in both.
        let mut p = params(8, 2, 4, ModeSelection::Count(52));
        p.properties.joint_mass_kg = 0.0;
        let mut layout = (*p.layout()).clone();
        for x_m in [3.0 * 8.5 + 4.25, 5.0 * 8.5 + 4.25] {
            layout.expansion_joints.push(ExpansionJointSpec {
                x_m,
                vertical_n_per_m: 1.0e6,
                rotational_n_m_per_rad: 1.0e3,
                mass_kg: 2.84,
            });
        }
        p.line = Some(Arc::new(layout));
        let cat = Catenary::try_new(p).unwrap();
        assert_eq!(cat.window_count(), 2);
        assert_eq!(cat.window_models()[0].matrices().0.order(), 52);
        let xf = 3.0 * 8.5 + 2.0;
        let mut s = cat.state_under_static_force(xf, 150.0);
        let kept = nodes_between(&cat, (2, 6));
        let before: Vec<f64> = kept.iter().map(|&n| cat.node_displacement(&s, n)).collect();
        let peak = before.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        cat.hand_over(&mut s, 1);
        let mut worst = 0.0f64;
        for (&n, &b) in kept.iter().zip(&before) {
            worst = worst.max((cat.node_displacement(&s, n) - b).abs());
        }
        // Between the nodes too (the Hermite interpolation reads the slopes), on both sides of
        // each rail end; from the second element after the new pinned end (the first element's
        // end displacement is set to zero there).
        let between: Vec<f64> = (0..370)
            .map(|i| 2.0 * 8.5 + 2.2 + i as f64 * 0.085)
            .collect();
        let mut t = cat.state_under_static_force(xf, 150.0);
        let old: Vec<f64> = between
            .iter()
            .map(|&x| cat.displacement_at(&t, x))
            .collect();
        cat.hand_over(&mut t, 1);
        for (&x, &o) in between.iter().zip(&old) {
            worst = worst.max((cat.displacement_at(&t, x) - o).abs());
        }
        let (a, b) = cat.mesh().expansion_nodes[0];
        println!(
            "expansion joint rail ends {:.6e} / {:.6e} m before; worst kept node {worst:.3e} of {peak:.3e}",
            before[a - kept[0]],
            before[b - kept[0]]
        );
        assert!(worst < 1e-10 * peak, "{worst} of {peak}");
    }

    /// The same across an overlap's break: 12 spans cut at supports 2, 4, 6 (the break of the
    /// overlap span from support 5 to 6), 8 and 10, every mode kept. A static force on the
    /// ending rail in the section before the break, handed over from the window of sections 1
    /// to 3 to that of sections 2 to 4: every node of the kept sections (the ending rail's last
    /// two spans, the starting rail's first three) reads the same to 1e-10 of the peak
    /// (measured 1e-16 m of 2.4e-3 m), the starting rail at rest before and after (to 1e-10 of
    /// the peak: its modes are orthogonal to the ending rail's to the solver's precision), the
    /// dropped section gone.
    #[test]
    fn a_state_is_carried_over_exactly_across_an_overlap_break() {
        let mut p = params(12, 2, 4, ModeSelection::CutoffHz(1e7));
        p.properties.joint_mass_kg = 0.0;
        p.sections.ends = vec![2, 4, 6, 8, 10];
        let mut layout = (*p.layout()).clone();
        layout.overlaps = vec![OverlapSpec {
            span: 5,
            ending_rise_m: 0.02,
            ending_ramp_m: 5.95,
            starting_rise_m: 0.02,
            starting_ramp_m: 5.95,
        }];
        p.line = Some(Arc::new(layout));
        let cat = Catenary::try_new(p).unwrap();
        assert_eq!(cat.window_count(), 4);
        let xf = 4.0 * 8.5 + 2.0; // the ending rail, section 2
        let mut s = cat.state_under_static_force(xf, 150.0);
        assert_eq!(cat.state_window(&s).unwrap(), (1, (2, 8)));
        // Unfolded supports: the ending rail's 0 to 6 are 0 to 6, the starting rail's 5 to 12
        // are 7 to 14.
        let (ending, starting) = (nodes_between(&cat, (4, 6)), nodes_between(&cat, (7, 10)));
        let read = |s: &CatenaryState, n: &[usize]| -> Vec<f64> {
            n.iter().map(|&k| cat.node_displacement(s, k)).collect()
        };
        let before = read(&s, &ending);
        let peak = before.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(peak > 1e-5, "{peak}");
        let on_starting = |s: &CatenaryState| {
            read(s, &starting)
                .iter()
                .fold(0.0f64, |a, b| a.max(b.abs()))
        };
        let rest_before = on_starting(&s);
        cat.hand_over(&mut s, 2);
        assert_eq!(cat.state_window(&s).unwrap(), (2, (4, 10)));
        let after = read(&s, &ending);
        let worst = before
            .iter()
            .zip(&after)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f64, f64::max);
        let rest_after = on_starting(&s);
        println!(
            "across an overlap's break: worst kept node {worst:.3e} of {peak:.3e} m; the starting rail {rest_before:.3e} m before, {rest_after:.3e} m after"
        );
        assert!(worst < 1e-10 * peak, "{worst} of {peak}");
        assert!(rest_before < 1e-10 * peak && rest_after < 1e-10 * peak);
        for v in read(&s, &nodes_between(&cat, (2, 4))) {
            assert_eq!(v, 0.0);
        }
    }

    /// With the modes below 60 Hz only, the static deflection under a point force three spans
    /// inside the kept sections is carried over to 1e-3 of its peak (the part of it outside the
    /// new window's modes is what the projection loses).
    #[test]
    fn a_static_deflection_well_inside_is_carried_over_with_the_cutoff_modes() {
        let cat = Catenary::try_new(params(30, 6, 10, ModeSelection::CutoffHz(60.0))).unwrap();
        let xf = 9.0 * 8.5 + 3.1; // mid section 1
        let mut s = cat.state_under_static_force(xf, 150.0);
        let at = |s: &CatenaryState| cat.displacement_at(s, xf);
        let (before, nodes) = (at(&s), nodes_between(&cat, (6, 18)));
        let old: Vec<f64> = nodes
            .iter()
            .map(|&n| cat.node_displacement(&s, n))
            .collect();
        cat.hand_over(&mut s, 1);
        let after = at(&s);
        let worst = nodes
            .iter()
            .zip(&old)
            .map(|(&n, &o)| (cat.node_displacement(&s, n) - o).abs())
            .fold(0.0f64, f64::max);
        println!(
            "static deflection at the force {before:.6e} m, carried over {after:.6e} m; worst node {worst:.3e} m"
        );
        assert!((after - before).abs() < 1e-3 * before.abs());
        assert!(worst < 1e-3 * before.abs());
    }

    /// A moving force along a sectioned line: at every shift the modal energy after the
    /// hand-over is at most the energy before (the dropped section's share is lost, the
    /// projection onto the new modes cannot add any).
    #[test]
    fn a_shift_creates_no_energy() {
        let cat = Catenary::try_new(params(36, 6, 10, ModeSelection::CutoffHz(60.0))).unwrap();
        let (dt, v, f) = (5e-4, 55.6, 120.0);
        let integ = cat.integrator(dt);
        let x0 = 2.0;
        let mut s = cat.state_under_static_force(x0, f);
        let mut shifts = 0;
        let mut step = 0u64;
        loop {
            step += 1;
            let x = x0 + v * dt * step as f64;
            if x >= cat.length_m() - 1.0 {
                break;
            }
            let to = cat.windows.as_ref().unwrap().window_for(x);
            if to != cat.state_window(&s).unwrap().0 {
                let mut t = s.clone();
                let e0 = cat.modal_energy(&t);
                cat.hand_over(&mut t, to);
                let e1 = cat.modal_energy(&t);
                println!("shift to window {to} at x = {x:.2} m: energy {e0:.6e} J → {e1:.6e} J");
                assert!(e1 <= e0, "{e1} > {e0}");
                assert!(e1 > 0.5 * e0, "{e1} of {e0}");
                shifts += 1;
            }
            integ.predict(&cat, &mut s, x, v, false);
            integ.commit(&mut s, f);
        }
        assert_eq!(shifts, cat.window_count() - 1);
    }

    /// The hand-over's AVX2 build gives the plain build's bits: every shift of a run along a
    /// line with odd mode counts (tails of the four-lane sums), from a state that moved.
    #[test]
    fn the_avx2_hand_over_is_the_plain_one_to_the_bit() {
        #[cfg(target_arch = "x86_64")]
        {
            if !std::arch::is_x86_feature_detected!("avx2") {
                return;
            }
            let cat = Catenary::try_new(params(36, 6, 10, ModeSelection::CutoffHz(61.0))).unwrap();
            let w = cat.windows.as_ref().unwrap();
            let (dt, v, f) = (5e-4, 55.6, 120.0);
            let integ = cat.integrator(dt);
            let mut s = cat.state_under_static_force(2.0, f);
            let (mut shifts, mut step) = (0, 0u64);
            loop {
                step += 1;
                let x = 2.0 + v * dt * step as f64;
                if x >= cat.length_m() - 1.0 {
                    break;
                }
                let to = w.window_for(x);
                if to != s.window {
                    let (old, o_old, _) = w.window(s.window);
                    let (new, o_new, _) = w.window(to);
                    let (nd, nm) = (new.dofs.n, new.modes());
                    let run = |avx2: bool| {
                        let mut b = vec![f64::NAN; 4 * nd + 2 * nm];
                        let (u, r) = b.split_at_mut(nd);
                        let (vv, r) = r.split_at_mut(nd);
                        let (mu, r) = r.split_at_mut(nd);
                        let (mv, r) = r.split_at_mut(nd);
                        let (q, qd) = r.split_at_mut(nm);
                        let a = ((&**old, o_old), (&**new, o_new), (&s.q[..], &s.v[..]));
                        if avx2 {
                            // SAFETY: AVX2 was detected above.
                            unsafe { map_project_avx2(a.0, a.1, a.2, u, vv, mu, mv, q, qd) };
                        } else {
                            map_project(a.0, a.1, a.2, u, vv, mu, mv, q, qd);
                        }
                        b.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
                    };
                    let plain = run(false);
                    assert!(plain.iter().any(|&b| b != 0 && b != f64::NAN.to_bits()));
                    assert_eq!(run(true), plain, "shift {shifts}");
                    shifts += 1;
                    w.hand_over(&mut s, to);
                }
                integ.predict(&cat, &mut s, x, v, false);
                integ.commit(&mut s, f);
            }
            assert_eq!(shifts, cat.window_count() - 1);
            assert!(w.models().iter().any(|m| m.modes() % 4 != 0));
        }
    }

    /// Windows of the same relative layout share one model: a line without joints builds one
    /// interior model whatever its length; with the 12 m joints over 51 m sections (three spans
    /// of 8.5 m: 51 = 4 · 12 + 3), the pattern repeats every four sections.
    #[test]
    fn windows_of_one_layout_share_a_model() {
        let mut p = params(60, 6, 4, ModeSelection::CutoffHz(30.0));
        p.properties.joint_mass_kg = 0.0;
        let cat = Catenary::try_new(p.clone()).unwrap();
        assert_eq!(cat.window_models().len(), 1);
        assert_eq!(cat.window_count(), 8);
        let p = params(60, 6, 4, ModeSelection::CutoffHz(30.0));
        let cat = Catenary::try_new(p).unwrap();
        // 6 spans = 51 m; 51 mod 12 = 3 m: four relative joint patterns.
        assert_eq!(cat.window_models().len(), 4);
        let long = Catenary::try_new(params(120, 6, 4, ModeSelection::CutoffHz(30.0))).unwrap();
        assert_eq!(long.window_models().len(), 4);
    }

    /// The window models' cheaper solve (a warm start from the model built before, one inverse
    /// iteration per single eigenvalue, no Löwdin pass) against the one-beam solve of the same
    /// window (windows of 5 sections of 6 spans, 10 elements per span, modes below 60 Hz):
    /// every eigenvalue to 1e-9 relative, the modes M-orthonormal to 5e-6 and each one the
    /// one-beam mode to 5e-6 of its largest component (a sign flip allowed; members of
    /// near-degenerate groups compared by their eigenvalues only: their basis is arbitrary).
    #[test]
    fn window_models_match_the_one_beam_solve_of_their_layout() {
        let mut p = params(60, 6, 10, ModeSelection::CutoffHz(60.0));
        (p.sections.behind, p.sections.ahead) = (2, 2);
        let cat = Catenary::try_new(p).unwrap();
        assert_eq!(cat.window_models().len(), 4);
        // Windows of 255 m with joints every 12 m: four joint phases φ, and the mirror image of
        // phase φ is phase 3 − φ (mod 12; 255 = 21 · 12 + 3): two solved, two reflected.
        let mirrors = cat.window_mirrors();
        assert_eq!(mirrors, [None, None, Some(1), Some(0)]);
        let worst = against_the_one_beam_solve(&cat);
        println!(
            "window models against the one-beam solve: eigenvalues {:.1e}, M-orthonormality {:.1e}, modes {:.1e}",
            worst[0], worst[1], worst[2]
        );
        assert!(
            worst[0] < 1e-9 && worst[1] < 5e-6 && worst[2] < 5e-6,
            "{worst:?}"
        );
    }

    /// The same with overlap spans inside the sections: 24 spans without joints cut every 4,
    /// windows of 3 sections, overlap spans at supports 5 and 18. The last window's layout is
    /// the first's mirror image (its overlap at span 6 of 12, the first's at span 5) and the
    /// third's the second's (spans 10 and 1): two solved, two taken reflected, each against
    /// the one-beam solve of its layout (its rails unfolded) to the same bounds.
    #[test]
    fn window_models_with_overlaps_match_the_one_beam_solve_and_reflect() {
        let mut p = params(24, 4, 10, ModeSelection::CutoffHz(60.0));
        p.properties.joint_mass_kg = 0.0;
        let mut layout = (*p.layout()).clone();
        layout.overlaps = [5, 18]
            .iter()
            .map(|&span| OverlapSpec {
                span,
                ending_rise_m: 0.02,
                ending_ramp_m: 5.95,
                starting_rise_m: 0.02,
                starting_ramp_m: 5.95,
            })
            .collect();
        p.line = Some(Arc::new(layout));
        let cat = Catenary::try_new(p).unwrap();
        assert_eq!(cat.window_count(), 4);
        assert_eq!(cat.window_mirrors(), [None, None, Some(1), Some(0)]);
        for w in cat.window_models() {
            assert_eq!(w.rails().map(|r| r.rails.len()), Some(2));
        }
        let worst = against_the_one_beam_solve(&cat);
        println!(
            "window models with overlaps against the one-beam solve: eigenvalues {:.1e}, M-orthonormality {:.1e}, modes {:.1e}",
            worst[0], worst[1], worst[2]
        );
        assert!(
            worst[0] < 1e-9 && worst[1] < 5e-6 && worst[2] < 5e-6,
            "{worst:?}"
        );
    }

    /// Every window model of `cat` against the one-beam solve of its layout (with overlap spans,
    /// one eigen-problem holding all its rails, the solve before rail solves): the largest
    /// relative eigenvalue error, departure from M-orthonormality, and mode error (of its
    /// largest component, a sign flip allowed; members of near-degenerate groups compared by
    /// their eigenvalues only: their basis is arbitrary).
    fn against_the_one_beam_solve(cat: &Catenary) -> [f64; 3] {
        let mut worst = [0.0f64; 3];
        for w in cat.window_models() {
            let mut p = w.params().clone();
            p.sections = SectionParams::default();
            // With overlaps: the one eigen-problem holding all the window's rails.
            let one = Catenary::try_new_split(p, None, false).unwrap();
            let (n, nm) = (w.dofs.n, w.modes());
            assert_eq!(nm, one.modes());
            let lw = w.eigenvalues();
            let lo = one.eigenvalues();
            for (a, b) in lw.iter().zip(&lo) {
                worst[0] = worst[0].max((a - b).abs() / b);
            }
            let col = |c: &Catenary, j: usize| -> Vec<f64> {
                (0..n).map(|i| c.phi[i * nm + j]).collect()
            };
            let cols: Vec<Vec<f64>> = (0..nm).map(|j| col(w, j)).collect();
            let mut mx = vec![0.0; n];
            for (j, x) in cols.iter().enumerate() {
                mx.fill(0.0);
                w.m.mul_vec(x, &mut mx);
                for (i, y) in cols.iter().enumerate() {
                    let d: f64 = y.iter().zip(&mx).map(|(a, b)| a * b).sum::<f64>()
                        - if i == j { 1.0 } else { 0.0 };
                    worst[1] = worst[1].max(d.abs());
                }
                let isolated = |k: usize| (lo[k] - lo[j]).abs() > 1e-4 * lo[j];
                if (j == 0 || isolated(j - 1)) && (j + 1 == nm || isolated(j + 1)) {
                    let y = col(&one, j);
                    let peak = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                    let (dp, dm) = x.iter().zip(&y).fold((0.0f64, 0.0f64), |(p, m), (a, b)| {
                        (p.max((a - b).abs()), m.max((a + b).abs()))
                    });
                    worst[2] = worst[2].max(dp.min(dm) / peak);
                }
            }
        }
        worst
    }

    /// Bad cuts and windows are refused, naming the key, the value and the range.
    #[test]
    fn bad_sections_are_refused() {
        let mut p = params(12, 2, 4, ModeSelection::CutoffHz(60.0));
        p.sections.behind = 3;
        p.sections.ahead = 3;
        let e = Catenary::try_new(p.clone()).unwrap_err().to_string();
        assert!(
            e.contains("catenary.sections_behind")
                && e.contains("larger than the line's 6 sections"),
            "{e}"
        );
        p.sections.behind = 1;
        p.sections.ahead = 0;
        let e = Catenary::try_new(p.clone()).unwrap_err().to_string();
        assert!(
            e.contains("catenary.sections_ahead") && e.contains("1..=8"),
            "{e}"
        );
        p.sections.ahead = 1;
        p.sections.ends = vec![4, 2];
        let e = Catenary::try_new(p).unwrap_err().to_string();
        assert!(e.contains("catenary.section_spans"), "{e}");
    }

    /// A window is reported as reflected (`Catenary::window_mirrors`) only when its modes were
    /// taken reflected. Two windows (6 spans of 8.5 m, sections of 2, windows of 2 sections,
    /// 4 elements per span: h = 2.125 m) each with one busbar joint: the second window's joint
    /// the mirror image of the first's. Exactly mirrored, the second model takes the first's
    /// modes reflected (each w row the mirrored node's, each slope row negated, the same
    /// eigenvalues). Mirrored to 5e-10 m (the same layout to the layouts' 1e-9 m), but with the
    /// first joint 2e-10 m inside the snapping distance h/20 of a node and the second 3e-10 m
    /// outside it, the meshes differ by a node: the second window is solved, and reported so.
    #[test]
    fn a_window_is_reported_reflected_only_when_its_modes_were_reflected() {
        let build = |off: f64| {
            let mut p = params(6, 2, 4, ModeSelection::Count(20));
            (p.sections.behind, p.sections.ahead) = (0, 1);
            let mut layout = (*p.layout()).clone();
            let a = 2.125 + 2.125 / 20.0 - 2e-10;
            let joint = |x_m: f64| JointSpec {
                x_m,
                mass_kg: 1.0,
                step_m: 0.0,
                kink_rad: 0.0,
            };
            layout.joints = vec![joint(a), joint(51.0 - a - off)];
            p.line = Some(Arc::new(layout));
            Catenary::try_new(p).unwrap()
        };
        let exact = build(0.0);
        assert_eq!(exact.window_models().len(), 2);
        assert_eq!(exact.window_mirrors(), [None, Some(0)]);
        let (a, b) = (&exact.window_models()[0], &exact.window_models()[1]);
        assert_eq!(a.mesh.x.len(), b.mesh.x.len());
        assert_eq!(a.eigenvalues(), b.eigenvalues());
        let (nodes, nm) = (a.mesh.x.len(), a.modes());
        for k in 0..nodes {
            let r = nodes - 1 - k;
            let row = |c: &Catenary, i: usize| c.phi[i * nm..(i + 1) * nm].to_vec();
            if let (Some(i), Some(j)) = (b.dofs.w[k], a.dofs.w[r]) {
                assert_eq!(row(b, i), row(a, j), "w at node {k}");
            }
            let neg: Vec<f64> = row(a, a.dofs.th[r]).iter().map(|v| -v).collect();
            assert_eq!(row(b, b.dofs.th[k]), neg, "slope at node {k}");
        }
        // The reflected model has its mirror's frequencies and damping, to the bit: its
        // integrator is that one's coefficients, shared, and equal to its own discretisation.
        let dt = 5e-4;
        let integ = exact.integrator(dt);
        let w = integ.windows.as_ref().unwrap();
        assert!(w[1].shares_coefficients(&w[0]));
        assert_eq!(w[1], b.integrator(dt));
        assert!(!w[1].shares_coefficients(&b.integrator(dt)));
        let near = build(5e-10);
        assert_eq!(near.window_models().len(), 2);
        let (a, b) = (&near.window_models()[0], &near.window_models()[1]);
        assert_eq!(
            b.mesh.x.len(),
            a.mesh.x.len() + 1,
            "the second joint is a node of its own"
        );
        assert_eq!(near.window_mirrors(), [None, None]);
    }
}
