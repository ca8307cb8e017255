//! The rails of a line with overlap spans, and how the one beam model lays them out.
//!
//! A line with `R − 1` overlap spans has `R` rails (one per anchor section). Rail `r` runs from
//! its first support to its last; over overlap span `r` (supports `k_r` to `k_r + 1`) rail `r`
//! ends and rail `r + 1` starts. The finite-element model strings the rails one after the
//! other along a *model coordinate* `u`: rail `r` at line position `x` is at `u = x + shift_r`,
//! with `shift_0 = 0` and each next rail shifted by the overlap span's length plus a gap of
//! [`RAIL_GAP_M`]. The gap is one non-element (no stiffness, no mass) between the ending rail's
//! last node and the starting rail's first node, so the rails are structurally independent, the
//! nodes stay ordered and the band of the matrices keeps its half-bandwidth of 3. The modes,
//! the static correction and the static sag are those of this unfolded beam; every position the
//! catenary's modal functions take on such a line is a model coordinate.

use super::banded::SolveOptions;
use super::line::{ramp_height, relocated, LineLayout, SupportSpec};
use super::sections::{reflected, same_layout, SectionParams};
use super::store::ModeStore;
use super::{Catenary, CatenaryParams};
use crate::ModelError;

/// The model-coordinate gap between two consecutive rails, m (its value has no effect).
pub const RAIL_GAP_M: f64 = 1.0;

/// One rail of a line with overlaps.
#[derive(Debug, Clone, PartialEq)]
pub struct Rail {
    /// Line position of its first and last support, m.
    pub start_m: f64,
    /// Line position of its last support, m.
    pub end_m: f64,
    /// Model coordinate minus line position on this rail, m.
    pub shift_m: f64,
    /// Index (in the line) of its first and last support.
    pub supports: (usize, usize),
    /// Its start ramp (rise m, length m), on every rail but the first.
    pub start_ramp: Option<(f64, f64)>,
    /// Its end ramp (rise m, length m), on every rail but the last.
    pub end_ramp: Option<(f64, f64)>,
}

/// The rails of a line with overlap spans.
#[derive(Debug, Clone, PartialEq)]
pub struct Rails {
    /// The rails in line order.
    pub rails: Vec<Rail>,
}

impl Rails {
    /// The rails of `layout` (validated), `None` without overlap spans.
    pub fn of(layout: &LineLayout) -> Option<Rails> {
        if layout.overlaps.is_empty() {
            return None;
        }
        let x = |k: usize| layout.supports[k].x_m;
        let mut rails = Vec::new();
        let (mut first, mut shift, mut start_ramp) = (0usize, 0.0, None);
        for o in &layout.overlaps {
            let last = o.span + 1;
            rails.push(Rail {
                start_m: x(first),
                end_m: x(last),
                shift_m: shift,
                supports: (first, last),
                start_ramp,
                end_ramp: Some((o.ending_rise_m, o.ending_ramp_m)),
            });
            shift += x(last) - x(o.span) + RAIL_GAP_M;
            first = o.span;
            start_ramp = Some((o.starting_rise_m, o.starting_ramp_m));
        }
        let last = layout.supports.len() - 1;
        rails.push(Rail {
            start_m: x(first),
            end_m: x(last),
            shift_m: shift,
            supports: (first, last),
            start_ramp,
            end_ramp: None,
        });
        Some(Rails { rails })
    }

    /// The rails the pantograph at line position `x` (m) meets: one, or over an overlap span
    /// (from its first support up to, not including, its last) the ending rail and the starting
    /// rail.
    #[inline]
    pub fn at(&self, x: f64) -> (usize, Option<usize>) {
        let n = self.rails.len();
        for r in 0..n - 1 {
            // Overlap r runs from rail r + 1's start to rail r's end.
            if x < self.rails[r + 1].start_m {
                return (r, None);
            }
            if x < self.rails[r].end_m {
                return (r, Some(r + 1));
            }
        }
        (n - 1, None)
    }

    /// Model coordinate of line position `x` on rail `r`, m.
    #[inline]
    pub fn model_position(&self, x: f64, r: usize) -> f64 {
        x + self.rails[r].shift_m
    }

    /// The rail holding model coordinate `u` and the line position there, m (a coordinate in a
    /// gap between two rails counts to the rail before it).
    #[inline]
    pub fn line_position(&self, u: f64) -> (usize, f64) {
        let n = self.rails.len();
        let mut r = 0;
        while r + 1 < n && u >= self.rails[r + 1].start_m + self.rails[r + 1].shift_m {
            r += 1;
        }
        (r, u - self.rails[r].shift_m)
    }

    /// Height (m) and slope of rail `r`'s end ramps at line position `x` (zero off them).
    #[inline]
    pub fn ramp(&self, r: usize, x: f64) -> (f64, f64) {
        let rail = &self.rails[r];
        let (mut h, mut s) = (0.0, 0.0);
        if let Some((rise, len)) = rail.end_ramp {
            let (a, b) = ramp_height(x - (rail.end_m - len), len, rise);
            h += a;
            s += b;
        }
        if let Some((rise, len)) = rail.start_ramp {
            let (a, b) = ramp_height(rail.start_m + len - x, len, rise);
            h += a;
            s -= b;
        }
        (h, s)
    }

    /// The unfolded layout the finite-element beam is built on (positions in model coordinates,
    /// no measured profile: the wire heights stay on the line) and the spans of it that are the
    /// gaps between rails.
    pub fn unfolded(&self, layout: &LineLayout) -> (LineLayout, Vec<usize>) {
        let mut supports: Vec<SupportSpec> = Vec::new();
        let mut gaps = Vec::new();
        for (r, rail) in self.rails.iter().enumerate() {
            if r > 0 {
                gaps.push(supports.len() - 1);
            }
            let (a, b) = rail.supports;
            supports.extend(layout.supports[a..=b].iter().map(|s| SupportSpec {
                x_m: s.x_m + rail.shift_m,
                ..s.clone()
            }));
        }
        let moved = |x: f64| x + self.rails[self.at(x).0].shift_m;
        let joints = relocated(&layout.joints, |_| true, moved);
        let expansion_joints = relocated(&layout.expansion_joints, |_| true, moved);
        (
            LineLayout {
                supports,
                joints,
                profile: Vec::new(),
                expansion_joints,
                overlaps: Vec::new(),
            },
            gaps,
        )
    }
}

impl Rails {
    /// Rail `r` of `layout` (validated) as a line of its own, positions from its first support:
    /// its supports (values kept, height offsets dropped: they shape the static wire only), the
    /// busbar joints (masses only) and the expansion joints on it (a joint is on the rail
    /// [`Rails::at`] gives at its position, as in [`Rails::unfolded`]); no overlap, no profile.
    /// Its beam, pinned at both ends, is the rail's block of the unfolded beam.
    pub fn rail_layout(&self, layout: &LineLayout, r: usize) -> LineLayout {
        let rail = &self.rails[r];
        let (a, b) = rail.supports;
        let x0 = rail.start_m;
        let supports = layout.supports[a..=b]
            .iter()
            .map(|s| SupportSpec {
                x_m: s.x_m - x0,
                height_offset_m: 0.0,
                ..s.clone()
            })
            .collect();
        let on = |x: f64| self.at(x).0 == r;
        let joints = relocated(&layout.joints, on, |x| x - x0)
            .into_iter()
            .map(|j| super::line::JointSpec {
                step_m: 0.0,
                kink_rad: 0.0,
                ..j
            })
            .collect();
        LineLayout {
            supports,
            joints,
            profile: Vec::new(),
            expansion_joints: relocated(&layout.expansion_joints, on, |x| x - x0),
            overlaps: Vec::new(),
        }
    }

    /// The mesh nodes of each rail in the unfolded beam's mesh whose gaps between rails are the
    /// elements `breaks` ([`super::Mesh::breaks`], one per gap, ascending): first and last
    /// node of each.
    pub fn node_ranges(&self, breaks: &[usize], nodes: usize) -> Vec<(usize, usize)> {
        (0..self.rails.len())
            .map(|r| {
                let first = if r == 0 { 0 } else { breaks[r - 1] + 1 };
                let last = breaks.get(r).copied().unwrap_or(nodes - 1);
                (first, last)
            })
            .collect()
    }
}

/// Nodes of a rail's own mesh and of its block of the unfolded mesh closer than this are the
/// same node, m.
const SAME_NODE_M: f64 = 1e-7;

/// The modes of a model of several rails from its rails' own solves ([`RailSolves::modes_of`]):
/// the circular frequencies (rad/s), damping ratios, the mode rows in the catenary's layout
/// (one row per dof of the unfolded beam, all modes in it, a final zero row) and the residual
/// flexibility per element.
pub(super) struct RailModes {
    pub omega: Vec<f64>,
    pub zeta: Vec<f64>,
    pub phi: Vec<f64>,
    pub residual: Vec<f64>,
}

/// The rails solved for the models of one line (every window of a sectioned line shares it):
/// each distinct rail layout is solved once, a layout that is the mirror image of one already
/// built takes its modes reflected.
#[derive(Debug)]
pub(crate) struct RailSolves {
    /// Whether a model of several rails takes its modes from its rails' solves; `false`: one
    /// eigen-problem holding all its rails (kept for verification).
    pub(crate) split: bool,
    layouts: Vec<LineLayout>,
    models: Vec<std::sync::Arc<Catenary>>,
    /// For each rail model, the model whose modes it took reflected (`None`: solved).
    mirror_of: Vec<Option<usize>>,
}

impl Default for RailSolves {
    fn default() -> Self {
        RailSolves::new(true)
    }
}

impl RailSolves {
    /// No rail solved yet; `split`: see [`RailSolves::split`].
    pub(crate) fn new(split: bool) -> Self {
        RailSolves {
            split,
            layouts: Vec::new(),
            models: Vec::new(),
            mirror_of: Vec::new(),
        }
    }

    /// The model of the rail whose layout is `rl` (a line of one rail) for `params`, built if no
    /// rail of this layout was built before: from the modes of a model built before whose
    /// layout is its mirror image (reflected), else solved by the one beam's solver options
    /// (two inverse-iteration solves, the Löwdin pass, in a window too: a rail is small, and
    /// its modes are then the same in a window and in the one model), started from the
    /// spectrum of the rail solved last. A solve goes through `store`.
    fn model(
        &mut self,
        params: &CatenaryParams,
        rl: LineLayout,
        store: Option<&dyn ModeStore>,
    ) -> Result<std::sync::Arc<Catenary>, ModelError> {
        if let Some(i) = self.layouts.iter().position(|l| same_layout(l, &rl)) {
            return Ok(self.models[i].clone());
        }
        let mut p = params.clone();
        p.spans = rl.spans();
        p.line = Some(std::sync::Arc::new(rl.clone()));
        p.sections = SectionParams::default();
        p.wear_amplitude_m = 0.0;
        p.support_height_sigma_m = 0.0;
        let mirror = self
            .layouts
            .iter()
            .position(|l| same_layout(&reflected(l), &rl));
        let last = self
            .mirror_of
            .iter()
            .rposition(|m| m.is_none())
            .map(|i| self.models[i].eigenvalues());
        let opt = SolveOptions {
            near: last.as_deref(),
            ..SolveOptions::default()
        };
        let from = mirror.map(|i| self.models[i].clone());
        // A rail has no rails of its own.
        let (model, was_reflected) =
            Catenary::try_new_beam(p, &opt, from.as_deref(), store, &mut RailSolves::new(false))?;
        self.models.push(std::sync::Arc::new(model));
        self.mirror_of.push(mirror.filter(|_| was_reflected));
        self.layouts.push(rl);
        Ok(self.models.last().expect("pushed").clone())
    }

    /// The modes of the unfolded beam of `layout`'s rails `rails` (mesh `mesh`, numbered by
    /// `dofs`) from the eigen-solves of its rails, each rail a beam of its own pinned at both
    /// ends ([`Rails::rail_layout`]; identical layouts share one model, [`Self::model`]): the
    /// beam's matrices are block-diagonal, one block per rail, so its eigenpairs are the union of
    /// the rails', each mode zero on the other rails. The union is ordered by eigenvalue, equal
    /// eigenvalues (identical rails) by rail in line order, then by the mode's order in its
    /// rail; the residual flexibility of each rail's elements is the rail model's, that of the
    /// gap element between two rails the end slopes' own. `None` when a rail's mesh is not its
    /// block of `mesh` node for node (to 1e-7 m): the caller then solves the beam as one.
    pub(super) fn modes_of(
        &mut self,
        params: &CatenaryParams,
        layout: &LineLayout,
        rails: &Rails,
        mesh: &super::Mesh,
        dofs: &super::Dofs,
        store: Option<&dyn ModeStore>,
    ) -> Result<Option<RailModes>, ModelError> {
        let nodes = mesh.x.len();
        let ranges = rails.node_ranges(&mesh.breaks, nodes);
        let mut models = Vec::with_capacity(ranges.len());
        for (r, &(first, last)) in ranges.iter().enumerate() {
            let c = self.model(params, rails.rail_layout(layout, r), store)?;
            let same = c.mesh.x.len() == last - first + 1
                && (0..=last - first).all(|k| {
                    let i = first + k;
                    (c.mesh.x[k] + mesh.x[first] - mesh.x[i]).abs() <= SAME_NODE_M
                        && c.dofs.w[k].is_some() == dofs.w[i].is_some()
                });
            if !same {
                return Ok(None);
            }
            models.push(c);
        }
        // The union by eigenvalue (ω ascending is λ ascending), ties by rail, then in the rail.
        let mut order: Vec<(f64, usize, usize)> = models
            .iter()
            .enumerate()
            .flat_map(|(r, c)| c.omega.iter().enumerate().map(move |(j, &w)| (w, r, j)))
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let nm = order.len();
        let mut column: Vec<Vec<usize>> = models.iter().map(|c| vec![0; c.modes()]).collect();
        for (p, &(_, r, j)) in order.iter().enumerate() {
            column[r][j] = p;
        }
        let omega = order.iter().map(|&(w, _, _)| w).collect();
        let zeta = order.iter().map(|&(_, r, j)| models[r].zeta[j]).collect();
        let mut phi = vec![0.0; (dofs.n + 1) * nm];
        let mut residual = vec![0.0; 16 * (nodes - 1)];
        for (r, (c, &(first, last))) in models.iter().zip(&ranges).enumerate() {
            let nr = c.modes();
            let mut copy = |to: usize, from: usize| {
                let row = &c.phi[from * nr..(from + 1) * nr];
                let out = &mut phi[to * nm..(to + 1) * nm];
                for (&v, &p) in row.iter().zip(&column[r]) {
                    out[p] = v;
                }
            };
            for k in 0..=last - first {
                if let (Some(i), Some(j)) = (dofs.w[first + k], c.dofs.w[k]) {
                    copy(i, j);
                }
                copy(dofs.th[first + k], c.dofs.th[k]);
            }
            residual[16 * first..16 * last].copy_from_slice(&c.residual);
        }
        // The gap element after rail r: its only dofs are the two rails' end slopes (their
        // displacements are pinned), uncoupled; each one's residual is its rail's.
        for (r, &e) in mesh.breaks.iter().enumerate() {
            let (a, b) = (&models[r].residual, &models[r + 1].residual);
            residual[16 * e + 5] = a[a.len() - 1];
            residual[16 * e + 15] = b[5];
        }
        Ok(Some(RailModes {
            omega,
            zeta,
            phi,
            residual,
        }))
    }
}
