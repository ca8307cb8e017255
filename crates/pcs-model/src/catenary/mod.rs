//! The rigid catenary (paper §2.2, Fig. 2, Eq. 2).
//!
//! The conductor rail with its contact wire is one Euler–Bernoulli beam from x = 0 to x = N·s,
//! pinned at both ends, over N − 1 interior supports at x = s, 2s, …, (N − 1)s. Each support is
//! an equivalent mass `m_eq` attached to the beam on a spring `k_eq` to ground (the π-type
//! suspension reduced by energy equivalence, paper ref. \[4\]); busbar joints are point masses at a
//! fixed spacing; damping is Rayleigh, C = αM + βK.
//!
//! **Basis.** The beam is discretised by cubic Hermite finite elements with nodes at every
//! support, every joint and `elements_per_span` uniform subdivisions of each span; the support
//! masses and springs and the joint masses sit exactly on nodes. Its lowest NM modes (mass
//! normalised, found by spectrum slicing, see [`banded`]) give the decoupled form of the paper's
//! Eq. (2): `q̈_n + 2ζ_n ω_n q̇_n + ω_n² q_n = φ_n(x_c) F_c`. A mode shape is evaluated at the
//! contact point from the four nodal values of the element under the pantograph, so the cost of
//! a step is proportional to NM.
//!
//! **Static state.** The modes carry only the dynamic displacement about the static equilibrium;
//! the static sag under gravity, with every support at nominal height, is computed exactly and
//! separately ([`sag`]). The height the pantograph meets is sag + dynamic displacement + optional
//! irregularities ([`profile`]).
//!
//! **Static correction.** The flexibility of the truncated modes is added at the contact point
//! exactly (a per-element residual matrix from the band of K⁻¹), so the static response to the
//! contact force does not depend on NM. See `docs/catenary.md` for the solver and the figures.
//!
//! **Time integration.** Each mode is advanced by its exact transition matrix for a contact force
//! varying linearly over the step ([`crate::lti`]), so no mode, however stiff, limits the step.

pub mod banded;
pub mod floor;
mod kernel;
pub use kernel::{use_kernel_build, KernelBuild};
pub mod line;
pub mod points;
pub mod profile;
pub mod rails;
pub mod sag;
pub mod sections;
pub mod store;

use crate::contact::Affine;
use crate::lti::{Dense, Discretised};
use crate::{check_non_negative, check_positive, ModelError, GRAVITY};
use banded::lowest_eigenpairs_rows_with;
use banded::{SolveOptions, SymBand};
use line::{LineLayout, Spacing};
use profile::WireProfile;
use rails::{RailSolves, Rails};
use sag::StaticSag;
use sections::{SectionParams, Windows};
use std::sync::Arc;
use store::ModeStore;

/// How many modes to keep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModeSelection {
    /// Exactly this many modes.
    Count(usize),
    /// Every mode below this frequency, Hz.
    CutoffHz(f64),
}

/// The physical values of a uniform rigid catenary (SI): what a catenary preset gives and the
/// scenario's `catenary.*` keys override. `Default` is the default line (the `hu2025-case2`
/// preset: 8.5 m spans, ρA 7.1 kg/m, EI 2.7e5 N m², k_eq 6e5 N/m, m_eq 7 kg, 2.84 kg joints
/// every 12 m, Rayleigh α 0.0125 1/s, β 1e-4 s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CatenaryProperties {
    /// Span length s between supports, m.
    pub span_m: f64,
    /// Mass per unit length of rail + wire, ρA, kg/m.
    pub rho_a_kg_per_m: f64,
    /// Bending stiffness EI, N m².
    pub ei_n_m2: f64,
    /// Equivalent suspension stiffness k_eq at each interior support, N/m.
    pub k_eq_n_per_m: f64,
    /// Equivalent suspension mass m_eq at each interior support, attached to the beam, kg.
    pub m_eq_kg: f64,
    /// Busbar-joint point mass, kg (0 = no joints).
    pub joint_mass_kg: f64,
    /// Spacing of the busbar joints, m.
    pub joint_spacing_m: f64,
    /// Rayleigh mass coefficient α (C = αM + βK), 1/s.
    pub rayleigh_alpha_per_s: f64,
    /// Rayleigh stiffness coefficient β, s.
    pub rayleigh_beta_s: f64,
}

impl Default for CatenaryProperties {
    fn default() -> Self {
        CatenaryProperties {
            span_m: 8.5,
            rho_a_kg_per_m: 7.1,
            ei_n_m2: 2.7e5,
            k_eq_n_per_m: 6.0e5,
            m_eq_kg: 7.0,
            joint_mass_kg: 2.84,
            joint_spacing_m: 12.0,
            rayleigh_alpha_per_s: 0.0125,
            rayleigh_beta_s: 1.0e-4,
        }
    }
}

/// Physical and numerical parameters of the rigid catenary.
#[derive(Debug, Clone, PartialEq)]
pub struct CatenaryParams {
    /// Number of spans N (>= 1).
    pub spans: usize,
    /// The line's physical values (span, mass, stiffness, suspension, joints, damping).
    pub properties: CatenaryProperties,
    /// Position of the first joint, m (joints at offset + k·spacing inside the beam).
    pub joint_offset_m: f64,
    /// Hermite beam elements per span (>= 2).
    pub elements_per_span: usize,
    /// Which modes to keep.
    pub modes: ModeSelection,
    /// Periodic wear amplitude A_w, m (0 = off).
    pub wear_amplitude_m: f64,
    /// Wear wavelength λ_w, m.
    pub wear_wavelength_m: f64,
    /// Standard deviation of the support-height errors, m (0 = off).
    pub support_height_sigma_m: f64,
    /// Seed of the support-height errors.
    pub irregularity_seed: u64,
    /// A general line (supports at their own positions with their own values, joints with
    /// their own masses, steps and kinks, a measured profile); `None` for the uniform line of
    /// `spans`, `span_m`, `k_eq_n_per_m`, `m_eq_kg` and the joint fields. With a line, `spans`
    /// must be its span count, and those fields are not used.
    pub line: Option<Arc<LineLayout>>,
    /// The anchor sections and the moving window ([`sections`]); no section ends: one beam.
    pub sections: SectionParams,
}

impl CatenaryParams {
    /// The uniform line of `spans` spans of `properties` as one beam: the first joint at x = 0,
    /// no wear (wavelength 0.8 m), no support-height errors (seed 1), no line layout, no
    /// section ends.
    pub fn uniform(
        spans: usize,
        properties: CatenaryProperties,
        elements_per_span: usize,
        modes: ModeSelection,
    ) -> Self {
        CatenaryParams {
            spans,
            properties,
            joint_offset_m: 0.0,
            elements_per_span,
            modes,
            wear_amplitude_m: 0.0,
            wear_wavelength_m: 0.8,
            support_height_sigma_m: 0.0,
            irregularity_seed: 1,
            line: None,
            sections: SectionParams::default(),
        }
    }

    /// Total length N·s, m.
    pub fn length_m(&self) -> f64 {
        match &self.line {
            Some(l) => l.length_m(),
            None => self.spans as f64 * self.properties.span_m,
        }
    }

    /// The layout the beam is built from: the general line, or the uniform one of the span and
    /// joint fields ([`LineLayout::uniform`]). Call on validated parameters (a zero joint
    /// spacing with a joint mass would not end).
    pub fn layout(&self) -> Arc<LineLayout> {
        match &self.line {
            Some(l) => Arc::clone(l),
            None => Arc::new(LineLayout::uniform(
                self.spans,
                self.properties.span_m,
                self.properties.k_eq_n_per_m,
                self.properties.m_eq_kg,
                self.properties.joint_mass_kg,
                self.properties.joint_spacing_m,
                self.joint_offset_m,
            )),
        }
    }

    fn validate(&self) -> Result<(), ModelError> {
        if let Some(l) = &self.line {
            if self.elements_per_span < 2 || self.elements_per_span > 64 {
                return Err(ModelError::out_of_range(
                    "solver.elements_per_span",
                    self.elements_per_span,
                    "must be an integer in 2..=64",
                ));
            }
            l.validate(self.elements_per_span)?;
            if self.spans != l.spans() {
                return Err(ModelError::out_of_range(
                    "catenary.spans",
                    self.spans,
                    &format!("the line has {} spans", l.spans()),
                ));
            }
        }
        self.sections.validate(self.spans)?;
        if let Some(l) = &self.line {
            // An end at either support of an overlap span is that overlap's break (the section
            // before ends with the ending rail, the next begins with the starting rail): one
            // end per overlap span.
            let ends = &self.sections.ends;
            for o in &l.overlaps {
                if ends.contains(&o.span) && ends.contains(&(o.span + 1)) {
                    let (x0, x1) = (l.supports[o.span].x_m, l.supports[o.span + 1].x_m);
                    return Err(ModelError::out_of_range(
                        "catenary.line_file: section_ends_m",
                        format!("[{x0}, {x1}]"),
                        &format!(
                            "an end at either support of the overlap span from {x0} to {x1} m is the overlap's break (the section before ends with the ending rail, the next begins with the starting rail): give one of the two"
                        ),
                    ));
                }
            }
        }
        self.validate_fields()
    }

    /// Whether the line is cut into sections (solved by a moving window).
    pub fn is_sectioned(&self) -> bool {
        !self.sections.ends.is_empty()
    }

    fn validate_fields(&self) -> Result<(), ModelError> {
        if self.spans < 1 {
            return Err(ModelError::out_of_range(
                "catenary.spans",
                self.spans,
                "must be an integer >= 1",
            ));
        }
        // Physical ranges, wide enough for any overhead conductor rail and narrow enough that
        // the mesh, the eigen-solver and the sag stay well inside double precision.
        in_range("catenary.span_m", self.properties.span_m, 0.5, 1000.0)?;
        in_range(
            "catenary.rho_a_kg_per_m",
            self.properties.rho_a_kg_per_m,
            0.01,
            1.0e4,
        )?;
        in_range("catenary.ei_n_m2", self.properties.ei_n_m2, 1.0, 1.0e12)?;
        in_range(
            "catenary.k_eq_n_per_m",
            self.properties.k_eq_n_per_m,
            0.0,
            1.0e13,
        )?;
        in_range("catenary.m_eq_kg", self.properties.m_eq_kg, 0.0, 1.0e5)?;
        in_range(
            "catenary.joint_mass_kg",
            self.properties.joint_mass_kg,
            0.0,
            1.0e4,
        )?;
        if self.spans > 100_000 / self.elements_per_span.max(1) {
            return Err(ModelError::out_of_range(
                "catenary.spans",
                self.spans,
                &format!(
                    "with solver.elements_per_span = {} the beam may have at most 100000 elements (spans <= {})",
                    self.elements_per_span,
                    100_000 / self.elements_per_span.max(1)
                ),
            ));
        }
        if self.properties.joint_mass_kg > 0.0 && self.line.is_none() {
            let h = self.properties.span_m / self.elements_per_span.max(1) as f64;
            if !(self.properties.joint_spacing_m.is_finite()
                && self.properties.joint_spacing_m >= h)
            {
                return Err(ModelError::out_of_range(
                    "catenary.joint_spacing_m",
                    self.properties.joint_spacing_m,
                    &format!(
                        "must be at least one beam element long ({h:.4} m = catenary.span_m / solver.elements_per_span), or set catenary.joint_mass_kg = 0"
                    ),
                ));
            }
        }
        if !self.joint_offset_m.is_finite() {
            return Err(ModelError::out_of_range(
                "catenary.joint_offset_m",
                self.joint_offset_m,
                "must be finite",
            ));
        }
        in_range(
            "catenary.rayleigh_alpha_per_s",
            self.properties.rayleigh_alpha_per_s,
            0.0,
            1.0e3,
        )?;
        in_range(
            "catenary.rayleigh_beta_s",
            self.properties.rayleigh_beta_s,
            0.0,
            1.0,
        )?;
        if self.elements_per_span < 2 || self.elements_per_span > 64 {
            return Err(ModelError::out_of_range(
                "solver.elements_per_span",
                self.elements_per_span,
                "must be an integer in 2..=64",
            ));
        }
        match self.modes {
            // With sections the count is per window (checked when each window is built).
            ModeSelection::Count(n) if n < self.spans && !self.is_sectioned() => {
                return Err(ModelError::out_of_range(
                    "solver.modes",
                    n,
                    &format!(
                        "too few modes for the span count: catenary.spans = {} needs at least {} (one per span)",
                        self.spans, self.spans
                    ),
                ))
            }
            ModeSelection::CutoffHz(f) => check_positive("solver.mode_cutoff_hz", f)?,
            _ => {}
        }
        check_non_negative(
            "catenary.irregularity.wear_amplitude_mm",
            self.wear_amplitude_m * 1e3,
        )?;
        if self.wear_amplitude_m > 0.0 {
            check_positive(
                "catenary.irregularity.wear_wavelength_m",
                self.wear_wavelength_m,
            )?;
        }
        check_non_negative(
            "catenary.irregularity.support_height_sigma_mm",
            self.support_height_sigma_m * 1e3,
        )?;
        Ok(())
    }
}

/// Checks `lo <= value <= hi` (finite), naming the field and the range.
fn in_range(name: &str, value: f64, lo: f64, hi: f64) -> Result<(), ModelError> {
    if value.is_finite() && value >= lo && value <= hi {
        return Ok(());
    }
    Err(ModelError::out_of_range(
        name,
        value,
        &format!("must be in [{lo:e}, {hi:e}]"),
    ))
}

/// The finite-element mesh of the beam.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Node positions, ascending, m.
    pub x: Vec<f64>,
    /// Node index of each support k = 0..=N (the ends are k = 0 and k = N).
    pub support_nodes: Vec<usize>,
    /// Node index of each busbar joint.
    pub joint_nodes: Vec<usize>,
    /// The two nodes (left rail end, right rail end; at the same position) of each expansion
    /// joint. No beam element joins them: the zero-length element between them is skipped.
    pub expansion_nodes: Vec<(usize, usize)>,
    /// On a line with overlap spans ([`rails`]): the elements that are the gaps between two
    /// rails (element `e` from node `e` to `e + 1`), no beam element; empty otherwise.
    pub breaks: Vec<usize>,
}

/// The contact wire's height offsets of `p` on `layout`: the periodic wear and the support
/// errors of `p`, and the layout's joints and measured profile.
fn wire_profile(p: &CatenaryParams, layout: &LineLayout) -> WireProfile {
    WireProfile::on(
        layout,
        p.wear_amplitude_m,
        p.wear_wavelength_m,
        p.support_height_sigma_m,
        p.irregularity_seed,
    )
}

/// Degree-of-freedom numbering: per node (w, θ); w is removed at the pinned ends.
#[derive(Debug, Clone, PartialEq)]
struct Dofs {
    w: Vec<Option<usize>>,
    th: Vec<usize>,
    n: usize,
}

impl Dofs {
    /// The numbering as words, for a store's key: per node its displacement's dof + 1 (0:
    /// none) and its slope's dof, then the count.
    fn key_words(&self) -> Vec<u64> {
        let w = self.w.iter().map(|w| w.map_or(0, |i| i as u64 + 1));
        let th = self.th.iter().map(|&i| i as u64);
        w.chain(th).chain([self.n as u64]).collect()
    }

    /// The unknowns of element `e` (nodes `e` and `e + 1`) in the Hermite element's order
    /// (w₁, θ₁, w₂, θ₂); `None` for a removed displacement.
    fn element(&self, e: usize) -> [Option<usize>; 4] {
        [
            self.w[e],
            Some(self.th[e]),
            self.w[e + 1],
            Some(self.th[e + 1]),
        ]
    }
}

impl Mesh {
    /// The mesh the catenary of `params` is built on (cheap: no matrices, no modes). The
    /// parameters are not validated here.
    pub fn of(params: &CatenaryParams) -> Mesh {
        build_mesh(params, &params.layout())
    }

    /// Length of the shortest element, m (the zero length between the two rail ends of an
    /// expansion joint is not an element, nor the gap between two rails of an overlap).
    pub fn shortest_element_m(&self) -> f64 {
        self.x
            .windows(2)
            .enumerate()
            .filter(|(e, _)| !self.breaks.contains(e))
            .map(|(_, w)| w[1] - w[0])
            .filter(|&h| h > 0.0)
            .fold(f64::INFINITY, f64::min)
    }
}

fn build_mesh(p: &CatenaryParams, layout: &LineLayout) -> Mesh {
    build_mesh_gaps(p, layout, &[])
}

/// [`build_mesh`] with the spans `gaps` of `layout` left without elements: one non-element
/// each, between the two rails it separates (an unfolded line with overlaps, [`rails`]).
fn build_mesh_gaps(p: &CatenaryParams, layout: &LineLayout, gaps: &[usize]) -> Mesh {
    let sp = layout.spacing();
    let eps = p.elements_per_span;
    let mut x: Vec<f64> = Vec::new();
    for k in 0..sp.spans() {
        let (x0, h) = (sp.start(k), sp.len(k) / eps as f64);
        if gaps.contains(&k) {
            x.push(x0);
            continue;
        }
        for j in 0..eps {
            x.push(x0 + j as f64 * h);
        }
    }
    x.push(sp.end());
    // Joints: snap to an existing node closer than h/20 (h: the element length of the joint's
    // span; documented), else insert a node.
    // The nearest node is a grid node: joints are at least one element apart (validated), so an
    // earlier joint's node is never within h/20 of a later joint.
    let joints: Vec<f64> = layout.joints.iter().map(|j| j.x_m).collect();
    let grid = x.len();
    for &xj in &joints {
        let h = sp.len(sp.locate(xj)) / eps as f64;
        let i = x[..grid].partition_point(|&xn| xn < xj);
        let nearest = [i.saturating_sub(1), i.min(grid - 1)]
            .iter()
            .map(|&k| (x[k] - xj).abs())
            .fold(f64::INFINITY, f64::min);
        if nearest > h / 20.0 {
            x.push(xj);
        }
    }
    // Expansion joints: a second node at the joint's position (the grid node if one is closer
    // than h/20, else two new nodes there).
    let mut expansion_x = Vec::new();
    for e in &layout.expansion_joints {
        let h = sp.len(sp.locate(e.x_m)) / eps as f64;
        let nearest = x
            .iter()
            .copied()
            .min_by(|a, b| {
                (a - e.x_m)
                    .abs()
                    .partial_cmp(&(b - e.x_m).abs())
                    .expect("finite")
            })
            .unwrap_or(e.x_m);
        let at = if (nearest - e.x_m).abs() <= h / 20.0 {
            nearest
        } else {
            x.push(e.x_m);
            e.x_m
        };
        x.push(at);
        expansion_x.push(at);
    }
    x.sort_by(|a, b| a.partial_cmp(b).expect("finite node positions"));
    let expansion_nodes = expansion_x
        .iter()
        .map(|&xe| {
            let i = x.partition_point(|&xn| xn < xe);
            (i, i + 1)
        })
        .collect();
    let nearest_node = |xq: f64| -> usize {
        let i = x.partition_point(|&xn| xn < xq);
        let cands = [i.saturating_sub(1), i.min(x.len() - 1)];
        *cands
            .iter()
            .min_by(|&&a, &&b| {
                (x[a] - xq)
                    .abs()
                    .partial_cmp(&(x[b] - xq).abs())
                    .expect("finite")
            })
            .expect("two candidates")
    };
    let support_nodes = (0..=sp.spans())
        .map(|k| nearest_node(sp.start(k)))
        .collect();
    let joint_nodes = joints.iter().map(|&xj| nearest_node(xj)).collect();
    let breaks = gaps.iter().map(|&k| nearest_node(sp.start(k))).collect();
    Mesh {
        x,
        support_nodes,
        joint_nodes,
        expansion_nodes,
        breaks,
    }
}

fn number_dofs(nodes: usize) -> Dofs {
    number_dofs_pinned(nodes, &[])
}

/// [`number_dofs`] with the rail ends on both sides of each break of a line with overlaps
/// pinned too (element `e` of `breaks` pins nodes `e` and `e + 1`).
fn number_dofs_pinned(nodes: usize, breaks: &[usize]) -> Dofs {
    let mut w = vec![None; nodes];
    let mut th = vec![0; nodes];
    let mut n = 0;
    for i in 0..nodes {
        let rail_end = breaks.iter().any(|&e| i == e || i == e + 1);
        if i != 0 && i != nodes - 1 && !rail_end {
            w[i] = Some(n);
            n += 1;
        }
        th[i] = n;
        n += 1;
    }
    Dofs { w, th, n }
}

/// Assembles the banded stiffness and mass matrices (springs and masses at the nodes).
fn assemble(
    p: &CatenaryParams,
    layout: &LineLayout,
    mesh: &Mesh,
    dofs: &Dofs,
) -> (SymBand, SymBand) {
    let mut k = SymBand::zeros(dofs.n, 3);
    let mut m = SymBand::zeros(dofs.n, 3);
    let (ei, ra) = (p.properties.ei_n_m2, p.properties.rho_a_kg_per_m);
    for e in 0..mesh.x.len() - 1 {
        let h = mesh.x[e + 1] - mesh.x[e];
        if h == 0.0 || mesh.breaks.contains(&e) {
            // The two rail ends of an expansion joint: joined by its springs below; or the gap
            // between two rails of an overlap: nothing joins them.
            continue;
        }
        let idx = dofs.element(e);
        let ke = [
            [12.0, 6.0 * h, -12.0, 6.0 * h],
            [6.0 * h, 4.0 * h * h, -6.0 * h, 2.0 * h * h],
            [-12.0, -6.0 * h, 12.0, -6.0 * h],
            [6.0 * h, 2.0 * h * h, -6.0 * h, 4.0 * h * h],
        ];
        let me = [
            [156.0, 22.0 * h, 54.0, -13.0 * h],
            [22.0 * h, 4.0 * h * h, 13.0 * h, -3.0 * h * h],
            [54.0, 13.0 * h, 156.0, -22.0 * h],
            [-13.0 * h, -3.0 * h * h, -22.0 * h, 4.0 * h * h],
        ];
        let kf = ei / (h * h * h);
        let mf = ra * h / 420.0;
        for a in 0..4 {
            for b in 0..=a {
                if let (Some(i), Some(j)) = (idx[a], idx[b]) {
                    k.add(i, j, kf * ke[a][b]);
                    m.add(i, j, mf * me[a][b]);
                }
            }
        }
    }
    let n = mesh.support_nodes.len();
    for (&node, sup) in mesh.support_nodes[1..n - 1]
        .iter()
        .zip(&layout.supports[1..n - 1])
    {
        if let Some(i) = dofs.w[node] {
            k.add(i, i, sup.k_n_per_m);
            m.add(i, i, sup.m_kg);
        }
    }
    for (&node, j) in mesh.joint_nodes.iter().zip(&layout.joints) {
        if let Some(i) = dofs.w[node] {
            m.add(i, i, j.mass_kg);
        }
    }
    for (&(a, b), e) in mesh.expansion_nodes.iter().zip(&layout.expansion_joints) {
        let spring = |k: &mut SymBand, i: Option<usize>, j: Option<usize>, c: f64| {
            if let Some(i) = i {
                k.add(i, i, c);
            }
            if let Some(j) = j {
                k.add(j, j, c);
            }
            if let (Some(i), Some(j)) = (i, j) {
                k.add(j.max(i), j.min(i), -c);
            }
        };
        spring(&mut k, dofs.w[a], dofs.w[b], e.vertical_n_per_m);
        spring(
            &mut k,
            Some(dofs.th[a]),
            Some(dofs.th[b]),
            e.rotational_n_m_per_rad,
        );
        for node in [a, b] {
            if let Some(i) = dofs.w[node] {
                m.add(i, i, 0.5 * e.mass_kg);
            }
        }
    }
    (k, m)
}

/// The static sag at every mesh node (displacement m, slope rad) from a finite-element solve
/// of the beam on rigid supports (their displacements removed as unknowns) under consistent
/// element loads for the weight and point loads for the joints; the springs of the expansion
/// joints are in it. Hermite elements are nodally exact for this load case.
fn fe_static_sag(p: &CatenaryParams, layout: &LineLayout, mesh: &Mesh) -> (Vec<f64>, Vec<f64>) {
    let nodes = mesh.x.len();
    let mut is_support = vec![false; nodes];
    for &n in &mesh.support_nodes {
        is_support[n] = true;
    }
    let mut w = vec![None; nodes];
    let mut th = vec![0; nodes];
    let mut n = 0;
    for i in 0..nodes {
        if !is_support[i] {
            w[i] = Some(n);
            n += 1;
        }
        th[i] = n;
        n += 1;
    }
    let dofs = Dofs { w, th, n };
    // The supports' displacements are not unknowns here, so their springs do not enter.
    let (k, m) = assemble(p, layout, mesh, &dofs);
    let q = -p.properties.rho_a_kg_per_m * GRAVITY;
    let mut f = vec![0.0; n];
    for e in 0..nodes - 1 {
        if mesh.breaks.contains(&e) {
            continue;
        }
        let h = mesh.x[e + 1] - mesh.x[e];
        let idx = dofs.element(e);
        let fe = [
            q * h / 2.0,
            q * h * h / 12.0,
            q * h / 2.0,
            -q * h * h / 12.0,
        ];
        for a in 0..4 {
            if let Some(i) = idx[a] {
                f[i] += fe[a];
            }
        }
    }
    for (&node, j) in mesh.joint_nodes.iter().zip(&layout.joints) {
        if let Some(i) = dofs.w[node] {
            f[i] -= j.mass_kg * GRAVITY;
        }
    }
    for (&(a, b), e) in mesh.expansion_nodes.iter().zip(&layout.expansion_joints) {
        for node in [a, b] {
            if let Some(i) = dofs.w[node] {
                f[i] -= 0.5 * e.mass_kg * GRAVITY;
            }
        }
    }
    banded::Ldl::shifted(&k, &m, 0.0).solve(&mut f);
    (
        (0..nodes)
            .map(|i| dofs.w[i].map_or(0.0, |d| f[d]))
            .collect(),
        (0..nodes).map(|i| f[dofs.th[i]]).collect(),
    )
}

/// The exact static sag of the line of `params` (validated), without modes: what
/// [`Catenary::sag`] of the built catenary is.
///
/// On a line with overlap spans it is the sag of the unfolded beam, in model coordinates
/// ([`rails`]).
pub fn static_sag(params: &CatenaryParams) -> StaticSag {
    let layout = params.layout();
    if let Some(r) = Rails::of(&layout) {
        let (unfolded, gaps) = r.unfolded(&layout);
        let mesh = build_mesh_gaps(params, &unfolded, &gaps);
        return static_sag_on(params, &unfolded, &unfolded.spacing(), &mesh);
    }
    let spacing = layout.spacing();
    let mesh = build_mesh(params, &layout);
    static_sag_on(params, &layout, &spacing, &mesh)
}

fn static_sag_on(
    params: &CatenaryParams,
    layout: &LineLayout,
    spacing: &Spacing,
    mesh: &Mesh,
) -> StaticSag {
    let joints: Vec<(f64, f64)> = mesh
        .joint_nodes
        .iter()
        .zip(&layout.joints)
        .map(|(&n, j)| (mesh.x[n], j.mass_kg * GRAVITY))
        .collect();
    // The continuous beam by the three-moment equations; with expansion joints (springs
    // inside the beam) from the nodal finite-element solution, exact within each element
    // for the uniform load (Hermite interpolation plus the element's own load term).
    if layout.expansion_joints.is_empty() && mesh.breaks.is_empty() {
        StaticSag::on(
            spacing,
            params.properties.ei_n_m2,
            params.properties.rho_a_kg_per_m * GRAVITY,
            &joints,
        )
    } else {
        let (w, th) = fe_static_sag(params, layout, mesh);
        StaticSag::nodal(
            spacing.clone(),
            mesh.x.clone(),
            w,
            th,
            params.properties.ei_n_m2,
            params.properties.rho_a_kg_per_m * GRAVITY,
        )
    }
}

/// The immutable catenary model: mesh, modes, static sag and irregularities.
///
/// Built once per parameter set and shared (by reference or `Arc`) by every run on it.
#[derive(Debug, Clone)]
pub struct Catenary {
    params: CatenaryParams,
    /// The line the beam was built from (the uniform one of the parameters, or theirs).
    layout: Arc<LineLayout>,
    /// Its support positions.
    spacing: Spacing,
    mesh: Mesh,
    /// Circular frequencies ω_n, rad/s.
    omega: Vec<f64>,
    /// Modal damping ratios ζ_n.
    zeta: Vec<f64>,
    /// Mode shapes, one row per degree of freedom (all modes at that dof: `phi[i * nm + n]`),
    /// displacements in m/√kg and slopes in 1/√kg, plus one final row of zeros that stands
    /// for the displacement at the pinned ends (which has no dof).
    phi: Vec<f64>,
    /// Offset into `phi` of each node's displacement row (the zero row at the pinned ends).
    w_row: Vec<usize>,
    /// Offset into `phi` of each node's slope row.
    th_row: Vec<usize>,
    /// Residual (static-correction) flexibility of the truncated modes: per element the 4×4
    /// matrix R_e (row-major, 16 values) on its dofs (w, θ, w, θ) such that the residual point
    /// flexibility is N(x)ᵀ R_e N(x) in m/N (N(x) holds the weights N1, h·N2, N3, h·N4).
    residual: Vec<f64>,
    sag: StaticSag,
    profile: WireProfile,
    // Assembled matrices kept for static checks.
    k: SymBand,
    m: SymBand,
    dofs: Dofs,
    /// The integrators already computed ([`Catenary::integrator`]), by step.
    integrators: IntegratorMemo,
    /// A sectioned line: its window models (`None`: one beam, the modes above). A sectioned
    /// catenary has no modes of its own (`omega`, `phi` and `residual` are empty); its mesh,
    /// matrices, sag and profile are the whole line's.
    windows: Option<Arc<Windows>>,
    /// A line with overlap spans: its rails (`None`: one rail). The mesh, the modes and the
    /// sag are then those of the unfolded beam, in model coordinates ([`rails`]).
    rails: Option<Arc<Rails>>,
    /// The mesh node of each support of the line on the rail running there (on a line without
    /// overlaps, the mesh's support nodes).
    line_supports: Vec<usize>,
}

/// Where the modes of a window model come from ([`Catenary::try_new_window`]).
#[derive(Debug, Clone, Copy)]
pub(crate) enum WindowModes<'a> {
    /// An eigen-solve, started from these eigenvalues of a window model built before.
    Solve(Option<&'a [f64]>),
    /// The reflection of this model's modes (its layout is the window's mirror image), or,
    /// when the two meshes are not each other's mirror image, an eigen-solve started from
    /// these eigenvalues.
    Mirror(&'a Catenary, Option<&'a [f64]>),
}

/// Inverse-iteration solves per single eigenvalue of a window model (one beam keeps the
/// solver's default, 2: its modes, and the regression hashes, are unchanged).
const WINDOW_INVERSE_SOLVES: usize = 1;

/// Most steps whose integrator a catenary keeps.
const INTEGRATOR_MEMO_LEN: usize = 8;

/// A memo of [`Catenary::integrator`] by the bits of the step: the integrator is a pure function
/// of the modes (ω, ζ) and the step, so every plant of one catenary and step shares one set of
/// coefficients instead of discretising every mode again; sharing it never changes a result.
#[derive(Debug, Default)]
struct IntegratorMemo(std::sync::Mutex<Vec<(u64, CatenaryIntegrator)>>);

impl Clone for IntegratorMemo {
    fn clone(&self) -> Self {
        let v = match self.0.lock() {
            Ok(v) => v.clone(),
            Err(e) => e.into_inner().clone(),
        };
        IntegratorMemo(std::sync::Mutex::new(v))
    }
}

/// The finite-element line a catenary is built on: on a line with overlap spans the rails
/// strung along the model coordinate ([`rails`]), a gap without elements between each two and
/// the rail ends on both sides of a gap pinned; the mesh, matrices and static sag of that line,
/// and the mesh node of each of the line's supports on the rail running there.
struct LineModel {
    rails: Option<Arc<Rails>>,
    mesh: Mesh,
    dofs: Dofs,
    k: SymBand,
    m: SymBand,
    sag: StaticSag,
    line_supports: Vec<usize>,
}

impl LineModel {
    fn of(params: &CatenaryParams, layout: &LineLayout, spacing: &Spacing) -> LineModel {
        let rails = Rails::of(layout);
        let (mesh, dofs, (k, m), sag) = match &rails {
            None => {
                let mesh = build_mesh(params, layout);
                let dofs = number_dofs(mesh.x.len());
                let km = assemble(params, layout, &mesh, &dofs);
                let sag = static_sag_on(params, layout, spacing, &mesh);
                (mesh, dofs, km, sag)
            }
            Some(r) => {
                let (unfolded, gaps) = r.unfolded(layout);
                let mesh = build_mesh_gaps(params, &unfolded, &gaps);
                let dofs = number_dofs_pinned(mesh.x.len(), &mesh.breaks);
                let km = assemble(params, &unfolded, &mesh, &dofs);
                let sag = static_sag_on(params, &unfolded, &unfolded.spacing(), &mesh);
                (mesh, dofs, km, sag)
            }
        };
        let line_supports = match &rails {
            None => mesh.support_nodes.clone(),
            Some(r) => (0..=spacing.spans())
                .map(|k| {
                    let x = spacing.start(k);
                    let u = r.model_position(x, r.at(x).0);
                    let i = mesh.x.partition_point(|&xn| xn < u);
                    i.min(mesh.x.len() - 1)
                })
                .collect(),
        };
        LineModel {
            rails: rails.map(Arc::new),
            mesh,
            dofs,
            k,
            m,
            sag,
            line_supports,
        }
    }
}

impl Catenary {
    /// Builds and validates the catenary, computing its modes.
    pub fn try_new(params: CatenaryParams) -> Result<Self, ModelError> {
        Self::try_new_with(params, None)
    }

    /// [`Catenary::try_new`], the eigen-solutions (of the beam, or of each solved window model
    /// of a sectioned line) taken from `store` when it holds them and kept in it when computed
    /// ([`store`]): the same model to the bit either way.
    pub fn try_new_with(
        params: CatenaryParams,
        store: Option<&dyn ModeStore>,
    ) -> Result<Self, ModelError> {
        Self::try_new_split(params, store, true)
    }

    /// [`Catenary::try_new_with`], with `split` false a model of several rails solved as one
    /// eigen-problem holding all of them instead of from each distinct rail's own solve (the
    /// solve before; for verification only).
    #[doc(hidden)]
    pub fn try_new_split(
        params: CatenaryParams,
        store: Option<&dyn ModeStore>,
        split: bool,
    ) -> Result<Self, ModelError> {
        params.validate()?;
        let mut solves = RailSolves::new(split);
        if params.is_sectioned() {
            return Self::try_new_sectioned(params, store, &mut solves);
        }
        Self::try_new_beam(params, &SolveOptions::default(), None, store, &mut solves)
            .map(|(c, _)| c)
    }

    /// A window model of a sectioned line ([`sections`]): one beam, its modes by `from`.
    /// Solved: started from the eigenvalues of a window model built before (none for the
    /// first), with one inverse-iteration solve per single eigenvalue and without the Löwdin
    /// pass (the modes M-orthonormal to about 1e-6 instead of 1e-10: docs/catenary.md,
    /// "Sections"). Mirrored: the modes of the model whose layout is this one's mirror image,
    /// reflected (node k takes the mirrored node's rows, the slopes negated; no eigen-solve),
    /// or solved when the two meshes are not each other's mirror image. A window of several
    /// rails takes its modes from its rails' solves in `solves` instead of a solve of its own
    /// (each rail with the one beam's options, [`rails::RailSolves`]). Also returns whether
    /// the modes were taken reflected. A solve goes through `store` ([`store`]).
    pub(crate) fn try_new_window(
        params: CatenaryParams,
        from: WindowModes,
        store: Option<&dyn ModeStore>,
        solves: &mut RailSolves,
    ) -> Result<(Self, bool), ModelError> {
        params.validate()?;
        let (near, mirror) = match from {
            WindowModes::Solve(near) => (near, None),
            WindowModes::Mirror(c, near) => (near, Some(c)),
        };
        let opt = SolveOptions {
            single_solves: WINDOW_INVERSE_SOLVES,
            near,
            lowdin: false,
        };
        Self::try_new_beam(params, &opt, mirror, store, solves)
    }

    /// This beam's `count` modes reflected onto `mesh` (numbered by `dofs`), the mirror image of
    /// this beam's mesh (node k at the position of node `nodes − 1 − k` measured from the other
    /// end, to 1e-7 m; the rows in the solver's layout with one zero row appended); `None` when
    /// the meshes, the dofs or the count do not match.
    fn mirrored_modes(&self, mesh: &Mesh, dofs: &Dofs, count: usize) -> Option<banded::EigenRows> {
        let (nm, nodes) = (self.modes(), mesh.x.len());
        if nm != count || nodes != self.mesh.x.len() || dofs.n != self.dofs.n || nodes < 2 {
            return None;
        }
        let len = self.mesh.x[nodes - 1];
        let mut rows = vec![0.0; (dofs.n + 1) * nm];
        for k in 0..nodes {
            let r = nodes - 1 - k;
            if (mesh.x[k] - (len - self.mesh.x[r])).abs() > 1e-7 {
                return None;
            }
            let from = |i: usize| &self.phi[i * nm..(i + 1) * nm];
            match (dofs.w[k], self.dofs.w[r]) {
                (Some(i), Some(j)) => rows[i * nm..(i + 1) * nm].copy_from_slice(from(j)),
                (None, None) => {}
                _ => return None,
            }
            let (i, j) = (dofs.th[k], self.dofs.th[r]);
            for (a, b) in rows[i * nm..(i + 1) * nm].iter_mut().zip(from(j)) {
                *a = -b;
            }
        }
        let values = self.omega.iter().map(|w| w * w).collect();
        Some(banded::EigenRows { values, rows })
    }

    /// The eigenvalues λ = ω² of the modes, (rad/s)².
    pub(crate) fn eigenvalues(&self) -> Vec<f64> {
        self.omega.iter().map(|w| w * w).collect()
    }

    /// One beam (validated parameters, not sectioned), its modes reflected from `mirror` when
    /// given and its mesh is this one's mirror image, else, on a line of several rails with
    /// modes below a cut-off, from its rails' solves in `solves`, else by the solver options
    /// `opt`; and whether they were reflected. A solve goes through
    /// `store`.
    fn try_new_beam(
        params: CatenaryParams,
        opt: &SolveOptions,
        mirror: Option<&Catenary>,
        store: Option<&dyn ModeStore>,
        solves: &mut RailSolves,
    ) -> Result<(Self, bool), ModelError> {
        let layout = params.layout();
        let spacing = layout.spacing();
        let LineModel {
            rails,
            mesh,
            dofs,
            k,
            m,
            sag,
            line_supports,
        } = LineModel::of(&params, &layout, &spacing);
        let count = match params.modes {
            ModeSelection::Count(n) => {
                if n > dofs.n {
                    return Err(ModelError::out_of_range(
                        "solver.modes",
                        n,
                        &format!(
                            "the mesh has {} degrees of freedom; use at most that many modes or raise solver.elements_per_span",
                            dofs.n
                        ),
                    ));
                }
                n
            }
            ModeSelection::CutoffHz(f) => {
                let lam = (2.0 * std::f64::consts::PI * f).powi(2);
                let c = banded::Ldl::shifted(&k, &m, lam).negatives();
                if c < params.spans {
                    return Err(ModelError::out_of_range(
                        "solver.mode_cutoff_hz",
                        f,
                        &format!(
                            "keeps only {c} modes; at least catenary.spans = {} are needed (raise the cut-off or set solver.modes)",
                            params.spans
                        ),
                    ));
                }
                c
            }
        };
        let reflected = mirror.and_then(|c| c.mirrored_modes(&mesh, &dofs, count));
        let was_reflected = reflected.is_some();
        // A model of several rails (modes below a cut-off) takes its modes from its rails' own
        // solves, which go through the store ([`rails::RailSolves::modes_of`]).
        let from_rails = match (&rails, &reflected, params.modes) {
            (Some(r), None, ModeSelection::CutoffHz(_)) if solves.split => {
                solves.modes_of(&params, &layout, r, &mesh, &dofs, store)?
            }
            _ => None,
        };
        let (omega, zeta, phi, residual, to_store) = match from_rails {
            Some(r) => (r.omega, r.zeta, r.phi, Some(r.residual), None),
            None => Self::beam_modes(&params, &k, &m, &dofs, &mesh, count, opt, reflected, store)?,
        };
        let nm = omega.len();
        let nodes = mesh.x.len();
        // The solver returns the shapes component-major (all modes at one dof in a row), the
        // layout the hot loop reads; the extra last row is the zero displacement at the pinned
        // ends.
        let w_row = (0..nodes)
            .map(|node| dofs.w[node].unwrap_or(dofs.n) * nm)
            .collect();
        let th_row = (0..nodes).map(|node| dofs.th[node] * nm).collect();
        let profile = wire_profile(&params, &layout);
        let mut cat = Catenary {
            params,
            layout,
            spacing,
            mesh,
            omega,
            zeta,
            phi,
            w_row,
            th_row,
            residual: Vec::new(),
            sag,
            profile,
            k,
            m,
            dofs,
            integrators: IntegratorMemo::default(),
            windows: None,
            rails,
            line_supports,
        };
        match residual {
            Some(r) => cat.residual = r,
            None => {
                cat.residual = cat.residual_flexibility();
                if let Some((s, key, values)) = to_store {
                    s.put(&key, &store::encode_model(&values, &cat.phi, &cat.residual));
                }
            }
        }
        Ok((cat, was_reflected))
    }

    /// The modes of one beam (matrices `k`, `m`, numbered by `dofs` on `mesh`): `reflected`
    /// when given, else from `store` or solved by `opt` (`count` modes): ω (rad/s), ζ, the mode
    /// rows with one zero row appended, the residual flexibility when the store held it, and
    /// when it did not, the store, key and eigenvalues to keep with the residual once computed.
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn beam_modes<'s>(
        params: &CatenaryParams,
        k: &SymBand,
        m: &SymBand,
        dofs: &Dofs,
        mesh: &Mesh,
        count: usize,
        opt: &SolveOptions,
        reflected: Option<banded::EigenRows>,
        store: Option<&'s dyn ModeStore>,
    ) -> Result<
        (
            Vec<f64>,
            Vec<f64>,
            Vec<f64>,
            Option<Vec<f64>>,
            Option<(&'s dyn ModeStore, Vec<u8>, Vec<f64>)>,
        ),
        ModelError,
    > {
        let was_reflected = reflected.is_some();
        // A solved model goes through the store: its modes and their static correction, keyed
        // by the eigen-problem and the dof numbering ([`store`]).
        let store = store.filter(|_| !was_reflected);
        let key = store.map(|_| store::solve_key(k, m, count, 1, opt, &dofs.key_words()));
        let residual_len = 16 * (mesh.x.len() - 1);
        let stored = match (store, &key) {
            (Some(s), Some(key)) => store::get_model(s, key, dofs.n, 1, residual_len),
            _ => None,
        };
        let (eig, stored_residual) = match (reflected, stored) {
            (Some(eig), _) => (eig, None),
            (None, Some((eig, r))) => (eig, Some(r)),
            (None, None) => (lowest_eigenpairs_rows_with(k, m, count, 1, opt), None),
        };
        if eig.values.len() < count || eig.values.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            return Err(ModelError::Numerical {
                time_s: 0.0,
                what: format!(
                    "the eigen-solver found {} of {count} modes (or a non-positive one)",
                    eig.values.len()
                ),
                advice: "check catenary.ei_n_m2, catenary.rho_a_kg_per_m and catenary.k_eq_n_per_m for extreme values".to_string(),
            });
        }
        // The eigenvalues as solved, to be kept (ω² does not give them back to the bit).
        let to_store = match (store, key) {
            (Some(s), Some(key)) if stored_residual.is_none() => Some((s, key, eig.values.clone())),
            _ => None,
        };
        let omega: Vec<f64> = eig.values.iter().map(|&l| l.max(0.0).sqrt()).collect();
        let zeta = omega
            .iter()
            .map(|&om| {
                0.5 * (params.properties.rayleigh_alpha_per_s / om
                    + params.properties.rayleigh_beta_s * om)
            })
            .collect();
        Ok((omega, zeta, eig.rows, stored_residual, to_store))
    }

    /// A sectioned line (validated parameters): the whole line's mesh, matrices, sag and profile,
    /// and the window models ([`sections`]) instead of modes.
    fn try_new_sectioned(
        params: CatenaryParams,
        store: Option<&dyn ModeStore>,
        solves: &mut RailSolves,
    ) -> Result<Self, ModelError> {
        let layout = params.layout();
        let spacing = layout.spacing();
        let LineModel {
            rails,
            mesh,
            dofs,
            k,
            m,
            sag,
            line_supports,
        } = LineModel::of(&params, &layout, &spacing);
        let windows = Windows::build(&params, &layout, &spacing, rails.as_deref(), store, solves)?;
        let profile = wire_profile(&params, &layout);
        Ok(Catenary {
            params,
            layout,
            spacing,
            mesh,
            omega: Vec::new(),
            zeta: Vec::new(),
            phi: Vec::new(),
            w_row: Vec::new(),
            th_row: Vec::new(),
            residual: Vec::new(),
            sag,
            profile,
            k,
            m,
            dofs,
            integrators: IntegratorMemo::default(),
            windows: Some(Arc::new(windows)),
            rails,
            line_supports,
        })
    }

    /// Whether the line is solved by a moving window of sections ([`sections`]).
    pub fn is_sectioned(&self) -> bool {
        self.windows.is_some()
    }

    /// The distinct window models of a sectioned line (empty for one beam).
    pub fn window_models(&self) -> &[Arc<Catenary>] {
        self.windows.as_deref().map_or(&[], |w| w.models())
    }

    /// The number of windows of a sectioned line (0 for one beam).
    pub fn window_count(&self) -> usize {
        self.windows.as_deref().map_or(0, |w| w.count())
    }

    /// For each window model of a sectioned line ([`Self::window_models`]), the model whose
    /// layout is its mirror image and whose modes it took reflected instead of an eigen-solve
    /// (`None`: solved; empty for one beam).
    pub fn window_mirrors(&self) -> Vec<Option<usize>> {
        self.windows
            .as_deref()
            .map_or(Vec::new(), |w| w.mirror_of().to_vec())
    }

    /// The beam that carries the dynamics at `x` (m) and the position of its origin on the line
    /// (m): the catenary itself and 0 for one beam; for a sectioned line, the model of the
    /// window the pantograph at `x` runs in, and where that window starts.
    pub fn window_at(&self, x: f64) -> (&Catenary, f64) {
        match &self.windows {
            None => (self, 0.0),
            Some(w) => {
                let (m, o, _) = w.window(w.window_for(x));
                (m, o)
            }
        }
    }

    /// The window a state is in and its support range (first and last support index of the
    /// whole line); `None` for one beam.
    pub fn state_window(&self, state: &CatenaryState) -> Option<(usize, (usize, usize))> {
        self.windows
            .as_deref()
            .map(|w| (state.window, w.supports_of(state.window)))
    }

    /// Moves a state of a sectioned line onto window `to` (what a step does when the pantograph
    /// enters a section whose window starts elsewhere); no effect on one beam. Exposed for the
    /// checks of the hand-over.
    pub fn hand_over(&self, state: &mut CatenaryState, to: usize) {
        if let Some(w) = &self.windows {
            if to != state.window && to < w.count() {
                w.hand_over(state, to);
            }
        }
    }

    /// The modal energy of a state, ½ Σ (q̇² + ω² q²), J (of its window on a sectioned line).
    pub fn modal_energy(&self, state: &CatenaryState) -> f64 {
        let model = match &self.windows {
            None => self,
            Some(w) => w.window(state.window).0,
        };
        (0..model.modes())
            .map(|n| {
                let (q, v) = (state.modal_displacement(n), state.modal_velocity(n));
                0.5 * (v * v + model.omega[n] * model.omega[n] * q * q)
            })
            .sum()
    }

    /// The parameters this model was built from.
    pub fn params(&self) -> &CatenaryParams {
        &self.params
    }
    /// The line the beam was built from.
    pub fn layout(&self) -> &LineLayout {
        &self.layout
    }
    /// The support positions of the line.
    pub fn spacing(&self) -> &Spacing {
        &self.spacing
    }
    /// The finite-element mesh.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }
    /// The assembled stiffness K (N/m, N, N m per unit dof) and mass M (kg, kg m, kg m²) band
    /// matrices of the finite-element beam, in the solver's dof numbering.
    pub fn matrices(&self) -> (&SymBand, &SymBand) {
        (&self.k, &self.m)
    }
    /// Mode `n` as a full finite-element vector in the dof numbering of [`Self::matrices`]
    /// (M-normalised: φᵀ M φ = 1; displacements in m/√kg, slopes in 1/√kg).
    ///
    /// # Panics
    /// On a sectioned line, which has no modes of its own (ask its window models,
    /// [`Self::window_models`]); and for `n` not below [`Self::modes`].
    pub fn mode_vector(&self, n: usize) -> Vec<f64> {
        let mut v = vec![0.0; self.dofs.n];
        for node in 0..self.mesh.x.len() {
            if let Some(i) = self.dofs.w[node] {
                v[i] = self.w_at(node)[n];
            }
            v[self.dofs.th[node]] = self.th_at(node)[n];
        }
        v
    }
    /// Number of retained modes NM (of a sectioned line: the most of any window model).
    pub fn modes(&self) -> usize {
        match &self.windows {
            None => self.omega.len(),
            Some(w) => w.models().iter().map(|m| m.modes()).max().unwrap_or(0),
        }
    }
    /// Displacements of every mode at mesh node `node` (m/√kg; zeros at the pinned ends).
    #[inline]
    fn w_at(&self, node: usize) -> &[f64] {
        let o = self.w_row[node];
        &self.phi[o..o + self.omega.len()]
    }
    /// Slopes of every mode at mesh node `node` (1/√kg).
    #[inline]
    fn th_at(&self, node: usize) -> &[f64] {
        let o = self.th_row[node];
        &self.phi[o..o + self.omega.len()]
    }
    /// Natural frequencies, Hz (of a sectioned line: those of its first window, see
    /// [`Self::window_at`]).
    pub fn frequencies_hz(&self) -> Vec<f64> {
        if let Some(w) = &self.windows {
            return w.window(0).0.frequencies_hz();
        }
        self.omega
            .iter()
            .map(|w| w / (2.0 * std::f64::consts::PI))
            .collect()
    }
    /// Modal damping ratios (of a sectioned line: those of its first window).
    pub fn damping_ratios(&self) -> &[f64] {
        match &self.windows {
            None => &self.zeta,
            Some(w) => w.window(0).0.damping_ratios(),
        }
    }
    /// Total length, m.
    pub fn length_m(&self) -> f64 {
        self.params.length_m()
    }
    /// The exact static sag.
    pub fn sag(&self) -> &StaticSag {
        &self.sag
    }
    /// The same line with other contact-wire irregularities (wear amplitude and wavelength in
    /// m, support-height σ in m, seed): the irregularities change only the height the
    /// pantograph meets, not the beam, so the modes are kept (no eigen-solve). Checked as in
    /// [`Catenary::try_new`].
    pub fn with_irregularity(
        &self,
        wear_amplitude_m: f64,
        wear_wavelength_m: f64,
        support_height_sigma_m: f64,
        seed: u64,
    ) -> Result<Catenary, ModelError> {
        let mut params = self.params.clone();
        params.wear_amplitude_m = wear_amplitude_m;
        params.wear_wavelength_m = wear_wavelength_m;
        params.support_height_sigma_m = support_height_sigma_m;
        params.irregularity_seed = seed;
        params.validate()?;
        let mut c = self.clone();
        c.profile = wire_profile(&params, &self.layout);
        c.params = params;
        Ok(c)
    }

    /// The irregularity profile.
    pub fn profile(&self) -> &WireProfile {
        &self.profile
    }

    /// Static wire height at x (sag + irregularities), m, without its slope (the same value as
    /// the first of [`Self::static_height`]). On a line with overlaps x is a model coordinate
    /// ([`rails`]) and the height that of the rail there, its end ramps included.
    #[inline]
    pub fn static_height_only(&self, x: f64) -> f64 {
        match &self.rails {
            None => self.sag.height(x) + self.profile.height(x),
            Some(r) => {
                let (rail, xl) = r.line_position(x);
                self.sag.height(x) + self.profile.height(xl) + r.ramp(rail, xl).0
            }
        }
    }

    /// Static wire height at x (sag + irregularities), m, and its slope. On a line with
    /// overlaps x is a model coordinate, as in [`Self::static_height_only`].
    #[inline]
    pub fn static_height(&self, x: f64) -> (f64, f64) {
        let (w, s) = self.sag.eval(x);
        match &self.rails {
            None => {
                let (r, rs) = self.profile.eval(x);
                (w + r, s + rs)
            }
            Some(rails) => {
                let (rail, xl) = rails.line_position(x);
                let (r, rs) = self.profile.eval(xl);
                let (a, as_) = rails.ramp(rail, xl);
                (w + r + a, s + rs + as_)
            }
        }
    }

    /// The rails of a line with overlap spans (`None`: one rail, model coordinates are line
    /// positions).
    pub fn rails(&self) -> Option<&Rails> {
        self.rails.as_deref()
    }

    /// The model coordinate of line position `x` (m) on the rail running there (the ending
    /// rail over an overlap span): `x` itself on a line without overlaps.
    pub fn model_position(&self, x: f64) -> f64 {
        match &self.rails {
            None => x,
            Some(r) => r.model_position(x, r.at(x).0),
        }
    }

    /// The line position of mesh node `node`, m (its model coordinate on a line with overlaps).
    pub fn node_line_position(&self, node: usize) -> f64 {
        let u = self.mesh.x[node];
        match &self.rails {
            None => u,
            Some(r) => r.line_position(u).1,
        }
    }

    /// The mesh node of each support of the line (k = 0..=N) on the rail running there.
    pub fn line_support_nodes(&self) -> &[usize] {
        &self.line_supports
    }

    /// Static wire height at line position `x` (m): on a line with overlaps, over an overlap
    /// span the lower of the two rails' (the one the pantograph meets), elsewhere the running
    /// rail's; else [`Self::static_height`].
    pub fn line_static_height(&self, x: f64) -> (f64, f64) {
        match &self.rails {
            None => self.static_height(x),
            Some(r) => {
                let (a, b) = r.at(x);
                let ha = self.static_height(r.model_position(x, a));
                match b {
                    None => ha,
                    Some(b) => {
                        let hb = self.static_height(r.model_position(x, b));
                        if hb.0 < ha.0 {
                            hb
                        } else {
                            ha
                        }
                    }
                }
            }
        }
    }

    /// Element index containing x, found from a cursor hint (the pantograph moves forward).
    #[inline]
    fn locate(&self, x: f64, hint: usize) -> usize {
        let xs = &self.mesh.x;
        let last = xs.len() - 2;
        let mut e = hint.min(last);
        if x < xs[e] {
            e = xs
                .partition_point(|&xn| xn <= x)
                .saturating_sub(1)
                .min(last);
        }
        while e < last && x >= xs[e + 1] {
            e += 1;
        }
        e
    }

    /// Hermite shape-function weights at x in element e: values (N1, h·N2, N3, h·N4) and slopes.
    #[inline]
    fn shape(&self, e: usize, x: f64) -> ([f64; 4], [f64; 4]) {
        let x0 = self.mesh.x[e];
        let h = self.mesh.x[e + 1] - x0;
        let t = ((x - x0) / h).clamp(0.0, 1.0);
        let t2 = t * t;
        let t3 = t2 * t;
        let n = [
            1.0 - 3.0 * t2 + 2.0 * t3,
            h * (t - 2.0 * t2 + t3),
            3.0 * t2 - 2.0 * t3,
            h * (t3 - t2),
        ];
        let d = [
            (-6.0 * t + 6.0 * t2) / h,
            1.0 - 4.0 * t + 3.0 * t2,
            (6.0 * t - 6.0 * t2) / h,
            3.0 * t2 - 2.0 * t,
        ];
        (n, d)
    }

    /// Mode shapes φ_n(x) for all modes into `out` (length NM). On a sectioned line, the modes
    /// of the window at x ([`Self::window_at`]), zeros after its last mode.
    pub fn mode_shapes_at(&self, x: f64, out: &mut [f64]) {
        if self.windows.is_some() {
            let (m, o) = self.window_at(x);
            let n = m.modes();
            m.mode_shapes_at(x - o, &mut out[..n]);
            out[n..].fill(0.0);
            return;
        }
        let e = self.locate(x, 0);
        let (n, _) = self.shape(e, x);
        let nm = self.modes();
        let (wi, ti) = (self.w_at(e), self.th_at(e));
        let (wj, tj) = (self.w_at(e + 1), self.th_at(e + 1));
        for m in 0..nm {
            out[m] = n[0] * wi[m] + n[1] * ti[m] + n[2] * wj[m] + n[3] * tj[m];
        }
    }

    /// Exact (direct-solve) and modal point flexibilities at the nodes and element midpoints;
    /// their difference is the flexibility of the truncated modes, added quasi-statically at the
    /// contact point (the static correction, or mode-acceleration method). It makes the static
    /// response to the contact force exact whatever NM, so NM only has to carry the dynamics.
    fn residual_flexibility(&self) -> Vec<f64> {
        // Per element, with a = the element's four dofs (w_e, θ_e, w_e+1, θ_e+1) and N(x) its
        // Hermite weights, the exact point flexibility is N(x)ᵀ Z_e N(x) (Z = K⁻¹, whose band
        // holds every element block: selected inversion, no solve per point) and the modal one
        // N(x)ᵀ (Σ_n a_n a_nᵀ / ω_n²) N(x). Their difference R_e is stored, so the correction is
        // exact at every x, not only at sampled points.
        let z = banded::Ldl::shifted(&self.k, &self.m, 0.0).inverse_band();
        let nodes = self.mesh.x.len();
        let nm = self.modes();
        let inv_w2: Vec<f64> = self.omega.iter().map(|w| 1.0 / (w * w)).collect();
        let mut out = Vec::with_capacity(16 * (nodes - 1));
        for e in 0..nodes - 1 {
            let idx = self.dofs.element(e);
            let cols = [
                self.w_at(e),
                self.th_at(e),
                self.w_at(e + 1),
                self.th_at(e + 1),
            ];
            // The ten distinct entries of the symmetric 4×4 modal sum, accumulated together in
            // one pass over the modes (ten independent sums instead of sixteen serial ones).
            let mut modal = [0.0f64; 10];
            for n in 0..nm {
                let c = [cols[0][n], cols[1][n], cols[2][n], cols[3][n]];
                let cs = [
                    c[0] * inv_w2[n],
                    c[1] * inv_w2[n],
                    c[2] * inv_w2[n],
                    c[3] * inv_w2[n],
                ];
                let mut t = 0;
                for a in 0..4 {
                    for b in a..4 {
                        modal[t] += cs[a] * c[b];
                        t += 1;
                    }
                }
            }
            let tri = |a: usize, b: usize| {
                let (a, b) = if a <= b { (a, b) } else { (b, a) };
                a * 4 - a * (a + 1) / 2 + b
            };
            for a in 0..4 {
                for b in 0..4 {
                    let exact = match (idx[a], idx[b]) {
                        (Some(i), Some(j)) => z.get(i, j),
                        _ => 0.0,
                    };
                    out.push(exact - modal[tri(a, b)]);
                }
            }
        }
        out
    }

    /// Residual flexibility at x in element e, N(x)ᵀ R_e N(x), m/N.
    #[inline]
    fn residual_at(&self, e: usize, x: f64) -> f64 {
        if self.residual.is_empty() {
            return 0.0;
        }
        self.residual_with(e, &self.shape(e, x).0)
    }

    /// [`Self::residual_at`] from the shape-function weights `n` of [`Self::shape`] at x (the
    /// step has them already: one division and the weights not computed twice).
    #[inline]
    fn residual_with(&self, e: usize, n: &[f64; 4]) -> f64 {
        if self.residual.is_empty() {
            return 0.0;
        }
        let r = &self.residual[16 * e..16 * e + 16];
        let mut s = 0.0;
        for a in 0..4 {
            s += n[a]
                * (r[4 * a] * n[0]
                    + r[4 * a + 1] * n[1]
                    + r[4 * a + 2] * n[2]
                    + r[4 * a + 3] * n[3]);
        }
        s.max(0.0)
    }

    /// Static compliance at x including the static correction of the truncated modes, m/N.
    pub fn static_compliance(&self, x: f64) -> f64 {
        if self.windows.is_some() {
            let (m, o) = self.window_at(x);
            return m.static_compliance(x - o);
        }
        let e = self.locate(x, 0);
        self.modal_compliance(x) + self.residual_at(e, x)
    }

    /// Static compliance at x of the retained modes, Σ φ_n(x)² / ω_n², m/N.
    pub fn modal_compliance(&self, x: f64) -> f64 {
        if self.windows.is_some() {
            let (m, o) = self.window_at(x);
            return m.modal_compliance(x - o);
        }
        let mut phi = vec![0.0; self.modes()];
        self.mode_shapes_at(x, &mut phi);
        phi.iter()
            .zip(&self.omega)
            .map(|(p, w)| p * p / (w * w))
            .sum()
    }

    /// Static deflection under an upward point force `f` (N) at `xf`, evaluated at `x`, from a
    /// direct finite-element solve (no modes): the independent reference of the modal solution.
    pub fn direct_static_deflection(&self, xf: f64, f: f64, x: f64) -> f64 {
        let mut load = vec![0.0; self.dofs.n];
        let e = self.locate(xf, 0);
        let (n, _) = self.shape(e, xf);
        let idx = self.dofs.element(e);
        for a in 0..4 {
            if let Some(i) = idx[a] {
                load[i] += n[a] * f;
            }
        }
        banded::Ldl::shifted(&self.k, &self.m, 0.0).solve(&mut load);
        let e = self.locate(x, 0);
        let (n, _) = self.shape(e, x);
        let idx = self.dofs.element(e);
        (0..4).map(|a| idx[a].map_or(0.0, |i| n[a] * load[i])).sum()
    }

    /// The static sag at every mesh node from an independent finite-element solve: the beam with
    /// the support displacements removed as unknowns (rigid supports), consistent element loads
    /// for the weight and point loads for the joints. Hermite elements are nodally exact for this
    /// load case, so it must agree with [`StaticSag`] to rounding. Returns (x, w) pairs, m.
    pub fn fe_gravity_sag(&self) -> Vec<(f64, f64)> {
        let (w, _) = fe_static_sag(&self.params, &self.layout, &self.mesh);
        self.mesh.x.iter().copied().zip(w).collect()
    }

    /// Independent check of the computed spectrum: how many modes have an inertia count (number
    /// of eigenvalues of `K − λM` below `λ(1 ∓ rel)`) that disagrees with their index, and the
    /// largest `|φᵢᵀMφⱼ − δᵢⱼ|` with its pair. Costs two factorisations per mode and O(NM²·n).
    pub fn spectrum_check(&self, rel: f64) -> SpectrumCheck {
        let (k, m) = (&self.k, &self.m);
        let mut out_of_place = 0;
        for (j, om) in self.omega.iter().enumerate() {
            let l = om * om;
            let below = banded::Ldl::shifted(k, m, l * (1.0 - rel)).negatives();
            let upto = banded::Ldl::shifted(k, m, l * (1.0 + rel)).negatives();
            if below > j || upto < j + 1 {
                out_of_place += 1;
            }
        }
        let vecs: Vec<Vec<f64>> = (0..self.modes()).map(|n| self.mode_vector(n)).collect();
        let mvecs: Vec<Vec<f64>> = vecs
            .iter()
            .map(|v| {
                let mut y = vec![0.0; v.len()];
                m.mul_vec(v, &mut y);
                y
            })
            .collect();
        let mut worst = (0.0f64, (0, 0));
        for i in 0..vecs.len() {
            for j in 0..=i {
                let d: f64 = vecs[i].iter().zip(&mvecs[j]).map(|(a, b)| a * b).sum();
                let e = (d - if i == j { 1.0 } else { 0.0 }).abs();
                if e > worst.0 {
                    worst = (e, (i, j));
                }
            }
        }
        SpectrumCheck {
            out_of_place,
            worst_orthogonality: worst.0,
            worst_pair: worst.1,
        }
    }

    /// Dynamic displacement (about the static state) at mesh node `node`, m.
    ///
    /// # Panics
    /// Between `predict` and `commit` of a step.
    pub fn node_displacement(&self, state: &CatenaryState, node: usize) -> f64 {
        if let Some(w) = &self.windows {
            // The window's node at the same position (outside the window: at rest).
            let (m, o, _) = w.window(state.window);
            let xl = self.mesh.x[node] - o;
            let xs = &m.mesh.x;
            let i = xs.partition_point(|&xn| xn < xl - 1e-7);
            if i < xs.len() && (xs[i] - xl).abs() <= 1e-7 {
                return m.node_displacement(state, i);
            }
            return 0.0;
        }
        // Four partial sums (by mode index modulo 4, a fixed order): called in the time loop
        // for the supports next to the pantograph.
        let w = self.w_at(node);
        match state.phase {
            Phase::Explicit => kernel::node_sum(
                w,
                &[],
                kernel::Start::Explicit {
                    q: &state.q,
                    v: &state.v,
                    fp: &state.fprev,
                },
                &[],
            ),
            Phase::Implicit(f) => kernel::node_sum(
                w,
                state
                    .coeffs
                    .as_deref()
                    .expect("an implicit state has coefficients"),
                kernel::Start::Implicit { f },
                &state.free,
            ),
            Phase::Predicted => panic!("the catenary state was read between predict and commit"),
        }
    }

    /// Dynamic displacement at x, m. Panics between `predict` and `commit` of a step.
    pub fn displacement_at(&self, state: &CatenaryState, x: f64) -> f64 {
        if let Some(w) = &self.windows {
            let (m, o, _) = w.window(state.window);
            let xl = x - o;
            if xl < 0.0 || xl > m.length_m() {
                return 0.0;
            }
            return m.displacement_at(state, xl);
        }
        let e = self.locate(x, 0);
        let (n, _) = self.shape(e, x);
        let nm = self.modes();
        let mut s = 0.0;
        let (wi, ti, wj, tj) = (
            self.w_at(e),
            self.th_at(e),
            self.w_at(e + 1),
            self.th_at(e + 1),
        );
        for m in 0..nm {
            let phi = n[0] * wi[m] + n[1] * ti[m] + n[2] * wj[m] + n[3] * tj[m];
            s += phi * state.modal_displacement(m);
        }
        s
    }

    /// The per-step transition coefficients for step `dt` (s): computed on the first call for a
    /// step and kept, so later calls (every plant built on this catenary with the same step)
    /// share them.
    pub fn integrator(&self, dt: f64) -> CatenaryIntegrator {
        let key = dt.to_bits();
        if let Ok(memo) = self.integrators.0.lock() {
            if let Some((_, i)) = memo.iter().find(|(k, _)| *k == key) {
                return i.clone();
            }
        }
        let i = self.compute_integrator(dt);
        if let Ok(mut memo) = self.integrators.0.lock() {
            match memo.iter().find(|(k, _)| *k == key) {
                // Another thread computed it meanwhile: share that one.
                Some((_, first)) => return first.clone(),
                None => {
                    if memo.len() >= INTEGRATOR_MEMO_LEN {
                        memo.remove(0);
                    }
                    memo.push((key, i.clone()));
                }
            }
        }
        i
    }

    /// The per-step transition coefficients for step `dt` (s), computed.
    fn compute_integrator(&self, dt: f64) -> CatenaryIntegrator {
        if let Some(w) = &self.windows {
            // A window model with the same frequencies and damping, to the bit, as one before
            // it (a reflected one: the eigenvalues of its mirror) shares that one's
            // coefficients, a pure function of them and the step, instead of discretising
            // every mode again.
            let models = w.models();
            let bits = |m: &Catenary| -> Vec<u64> {
                m.omega.iter().chain(&m.zeta).map(|x| x.to_bits()).collect()
            };
            let keys: Vec<Vec<u64>> = models.iter().map(|m| bits(m)).collect();
            let mut each: Vec<CatenaryIntegrator> = Vec::with_capacity(models.len());
            for (i, m) in models.iter().enumerate() {
                let integ = match keys[..i].iter().position(|k| *k == keys[i]) {
                    Some(j) => each[j].clone(),
                    None => m.integrator(dt),
                };
                each.push(integ);
            }
            return CatenaryIntegrator {
                blocks: Vec::new().into(),
                dt,
                windows: Some(each.into()),
            };
        }
        let nm = self.modes();
        let mut blocks = vec![kernel::CoeffBlock::default(); nm.div_ceil(kernel::LANES)];
        for (m, (&om, &z)) in self.omega.iter().zip(&self.zeta).enumerate() {
            let mut a = Dense::zeros(2, 2);
            a.set(0, 1, 1.0);
            a.set(1, 0, -om * om);
            a.set(1, 1, -2.0 * z * om);
            let mut b = Dense::zeros(2, 1);
            b.set(1, 0, 1.0);
            let d = Discretised::new(&a, &b, dt);
            let (blk, l) = (&mut blocks[m / kernel::LANES], m % kernel::LANES);
            blk.p11[l] = d.phi.get(0, 0);
            blk.p12[l] = d.phi.get(0, 1);
            blk.p21[l] = d.phi.get(1, 0);
            blk.p22[l] = d.phi.get(1, 1);
            blk.g0q[l] = d.gamma0.get(0, 0);
            blk.g0v[l] = d.gamma0.get(1, 0);
            blk.g1q[l] = d.gamma1.get(0, 0);
            blk.g1v[l] = d.gamma1.get(1, 0);
        }
        CatenaryIntegrator {
            blocks: blocks.into(),
            dt,
            windows: None,
        }
    }

    /// A state at rest in the static equilibrium under an upward force `f` (N) at `x` (m):
    /// the modal static deflection `q_n = φ_n(x) f / ω_n²`.
    pub fn state_under_static_force(&self, x: f64, f: f64) -> CatenaryState {
        if let Some(w) = &self.windows {
            let ws = w.window_for(x);
            let (m, o, mi) = w.window(ws);
            let mut s = m.state_under_static_force(x - o, f);
            s.window = ws;
            s.model = mi;
            s.x_last = x;
            w.reserve_for_hand_over(&mut s);
            return s;
        }
        let nm = self.modes();
        let mut phi = vec![0.0; nm];
        self.mode_shapes_at(x, &mut phi);
        let q = phi
            .iter()
            .zip(&self.omega)
            .map(|(p, w)| p * f / (w * w))
            .collect();
        let fprev = phi.iter().map(|p| p * f).collect();
        CatenaryState {
            q,
            v: vec![0.0; nm],
            fprev,
            free: vec![kernel::FreeBlock::default(); nm.div_ceil(kernel::LANES)],
            phase: Phase::Explicit,
            coeffs: None,
            cursor: self.locate(x, 0),
            window: 0,
            model: 0,
            x_last: x,
            f_last: f,
            scratch: Scratch::default(),
            pts_phi: Vec::new(),
            pts_x: Vec::new(),
            pts_f: Vec::new(),
            pts_cursor: Vec::new(),
            from_points: false,
        }
    }
}

/// Work space of a sectioned line's hand-over, sized when the state is made for the largest
/// window, so that a hand-over inside the time loop allocates nothing. It is not part of the
/// state: two states compare equal whatever their work spaces hold.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch(pub(crate) Vec<f64>);

impl PartialEq for Scratch {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Result of [`Catenary::spectrum_check`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectrumCheck {
    /// Modes whose inertia count disagrees with their index (missing, duplicated or misplaced).
    pub out_of_place: usize,
    /// Largest `|φᵢᵀMφⱼ − δᵢⱼ|`.
    pub worst_orthogonality: f64,
    /// The pair `(i, j)` where it occurs.
    pub worst_pair: (usize, usize),
}

/// Mutable modal state of a catenary run.
///
/// Between steps the state is held in one of two forms. At construction it is *explicit*: the
/// modal displacements, velocities and forces. After a step it is *implicit*: the free response
/// of the last step and its force, which the next step commits in the same pass as its prediction
/// (so a step makes one pass over the modes instead of two, see `kernel`). Both forms give the
/// same modal state to the bit; [`CatenaryState::modal_displacement`] and
/// [`CatenaryState::modal_velocity`] read it in either form.
#[derive(Debug, Clone, PartialEq)]
pub struct CatenaryState {
    /// Explicit start state (valid in [`Phase::Explicit`]): modal displacements q_n (m √kg),
    /// velocities (m √kg / s) and forces φ_n(x) F (N/√kg).
    q: Vec<f64>,
    v: Vec<f64>,
    fprev: Vec<f64>,
    /// Free response and mode shapes of the last predicted step, in blocks of four modes.
    free: Vec<kernel::FreeBlock>,
    phase: Phase,
    /// The coefficients the implicit state was committed with (shared with its integrator).
    coeffs: Option<Arc<[kernel::CoeffBlock]>>,
    cursor: usize,
    /// On a sectioned line: the window the state is in and its model's index (0 for one beam).
    window: usize,
    model: usize,
    /// The last contact point (m, on the whole line) and the force of the state's last
    /// explicit start (N), for the hand-over of a sectioned line.
    x_last: f64,
    f_last: f64,
    /// The hand-over's work space (empty on one beam).
    scratch: Scratch,
    /// With several contact points (`points`; empty with one): the shapes of every mode at each
    /// point of the last predicted step (`pts_phi[m * P + p]`), each point's last position (m,
    /// on the whole line), force (N) and element cursor.
    pts_phi: Vec<f64>,
    pts_x: Vec<f64>,
    pts_f: Vec<f64>,
    pts_cursor: Vec<usize>,
    /// Whether the last step was a pass of several points (`pts_x`, `pts_f` hold its points and
    /// forces, whose modal force a hand-over carries over), not of one.
    from_points: bool,
}

/// Which form a [`CatenaryState`] is in.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// q, v, fprev hold the state.
    Explicit,
    /// The state is the free response in `free` plus the committed force (N), not yet applied.
    Implicit(f64),
    /// Between `predict` and `commit`: the step's start state has been consumed.
    Predicted,
}

impl CatenaryState {
    /// Number of modes.
    pub fn modes(&self) -> usize {
        self.q.len()
    }

    /// The state of mode `n` as `(q, q̇, modal force)`.
    ///
    /// # Panics
    /// Between [`CatenaryIntegrator::predict`] and [`CatenaryIntegrator::commit`] (the state of
    /// a half-made step is not defined).
    fn mode(&self, n: usize) -> [f64; 3] {
        match self.phase {
            Phase::Explicit => [self.q[n], self.v[n], self.fprev[n]],
            Phase::Implicit(f) => {
                let c = self
                    .coeffs
                    .as_deref()
                    .expect("an implicit state has coefficients");
                kernel::committed(c, &self.free, f, n)
            }
            Phase::Predicted => {
                panic!("the catenary state was read between predict and commit")
            }
        }
    }

    /// Number of contact points of the several-point passes this state is ready for (0: the
    /// one-point pass only).
    pub fn points(&self) -> usize {
        self.pts_x.len()
    }

    /// Modal displacement q_n, m √kg. Panics between `predict` and `commit`.
    pub fn modal_displacement(&self, n: usize) -> f64 {
        self.mode(n)[0]
    }

    /// Modal velocity q̇_n, m √kg / s. Panics between `predict` and `commit`.
    pub fn modal_velocity(&self, n: usize) -> f64 {
        self.mode(n)[1]
    }

    /// The modal displacements and velocities, for setting an initial state by hand (the modal
    /// forces are kept). Makes the state explicit first. Panics between `predict` and `commit`.
    pub fn modal_state_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        self.make_explicit();
        (&mut self.q, &mut self.v)
    }

    /// Applies a committed force (implicit → explicit form): the commit pass of a two-pass step.
    fn make_explicit(&mut self) {
        if let Phase::Implicit(_) = self.phase {
            for n in 0..self.q.len() {
                let [q, v, f] = self.mode(n);
                self.q[n] = q;
                self.v[n] = v;
                self.fprev[n] = f;
            }
            self.phase = Phase::Explicit;
        }
        assert!(
            self.phase == Phase::Explicit,
            "the catenary state was read between predict and commit"
        );
    }

    /// Readies the state for the next pass with coefficients `c`: returns the committed force
    /// if the pass can start from the implicit form, `None` if it starts from the explicit one.
    fn prepare(&mut self, c: &Arc<[kernel::CoeffBlock]>) -> Option<f64> {
        match self.phase {
            Phase::Implicit(f) if self.coeffs.as_ref().is_some_and(|k| Arc::ptr_eq(k, c)) => Some(f),
            Phase::Predicted => panic!(
                "CatenaryIntegrator::predict called twice without commit (a step is predict, then commit)"
            ),
            _ => {
                // Explicit, or committed by another integrator (another dt): apply it first.
                self.make_explicit();
                None
            }
        }
    }
}

/// The catenary's step for a fixed dt: predict the wire response, then commit the force.
/// Equal integrators have the same step and the same coefficients.
#[derive(Debug, Clone, PartialEq)]
pub struct CatenaryIntegrator {
    /// Transition coefficients in blocks of [`kernel::LANES`] modes (the last block padded
    /// with zeros); shared with the states it commits.
    blocks: Arc<[kernel::CoeffBlock]>,
    dt: f64,
    /// On a sectioned line: the integrator of each window model (`blocks` is then empty).
    windows: Option<Arc<[CatenaryIntegrator]>>,
}

impl CatenaryIntegrator {
    /// The step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Whether `other` holds the very same coefficients (one computation shared, not merely
    /// equal values).
    pub fn shares_coefficients(&self, other: &CatenaryIntegrator) -> bool {
        Arc::ptr_eq(&self.blocks, &other.blocks)
    }

    /// First half of a step: the wire height and rate at `x_next` (the contact point at the end
    /// of the step) as affine functions of the end-of-step contact force. `speed` (m/s) adds the
    /// convective rate v·∂y/∂x, needed only with contact damping (`with_rate`).
    ///
    /// A step is `predict`, then [`Self::commit`], once each: `predict` consumes the state at the
    /// start of the step (it panics if called again before `commit`).
    #[inline]
    pub fn predict(
        &self,
        cat: &Catenary,
        s: &mut CatenaryState,
        x_next: f64,
        speed: f64,
        with_rate: bool,
    ) -> Affine {
        let (static_h, static_slope) = if with_rate {
            cat.static_height(x_next)
        } else {
            (cat.static_height_only(x_next), 0.0)
        };
        match &cat.windows {
            None => self.predict_on(cat, s, x_next, static_h, static_slope, speed, with_rate),
            Some(w) => {
                // A sectioned line: shift the window when the pantograph enters a section whose
                // window starts elsewhere, then the window's modes at the local position.
                let to = w.window_for(x_next);
                if to != s.window {
                    w.shift(s, to);
                }
                let (model, o, mi) = w.window(s.window);
                s.x_last = x_next;
                let integ = &self
                    .windows
                    .as_ref()
                    .expect("the integrator of a sectioned line has the windows' integrators")[mi];
                integ.predict_on(
                    model,
                    s,
                    x_next - o,
                    static_h,
                    static_slope,
                    speed,
                    with_rate,
                )
            }
        }
    }

    /// [`Self::predict`] on the modes of `cat` at its own position `x_next`, with the static
    /// height and slope of the wire there.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn predict_on(
        &self,
        cat: &Catenary,
        s: &mut CatenaryState,
        x_next: f64,
        static_h: f64,
        static_slope: f64,
        speed: f64,
        with_rate: bool,
    ) -> Affine {
        let e = cat.locate(x_next, s.cursor);
        s.cursor = e;
        let (n, d) = cat.shape(e, x_next);
        let rows = kernel::Rows {
            wi: cat.w_at(e),
            ti: cat.th_at(e),
            wj: cat.w_at(e + 1),
            tj: cat.th_at(e + 1),
        };
        let at = kernel::Contact {
            n,
            rate: with_rate.then_some((d, speed)),
        };
        let start = match s.prepare(&self.blocks) {
            Some(f) => kernel::Start::Implicit { f },
            None => kernel::Start::Explicit {
                q: &s.q,
                v: &s.v,
                fp: &s.fprev,
            },
        };
        let [y, g, r, gr] = kernel::predict(&self.blocks, &rows, &at, start, &mut s.free);
        s.phase = Phase::Predicted;
        let g = g + cat.residual_with(e, &n);
        if !with_rate {
            return Affine {
                height0: static_h + y,
                height_per_n: g,
                rate0: 0.0,
                rate_per_n: 0.0,
            };
        }
        Affine {
            height0: static_h + y,
            height_per_n: g,
            rate0: r + speed * static_slope,
            rate_per_n: gr,
        }
    }

    /// Second half of a step: applies the solved end-of-step contact force `f` (N). The force
    /// is applied to the modes in the next step's pass (the state reads the same either way).
    ///
    /// # Panics
    /// Without a [`Self::predict`] of the step before it.
    #[inline]
    pub fn commit(&self, s: &mut CatenaryState, f: f64) {
        assert!(
            matches!(s.phase, Phase::Predicted | Phase::Implicit(_)),
            "CatenaryIntegrator::commit without predict (a step is predict, then commit)"
        );
        let blocks = match &self.windows {
            None => &self.blocks,
            Some(w) => &w[s.model].blocks,
        };
        if !s.coeffs.as_ref().is_some_and(|k| Arc::ptr_eq(k, blocks)) {
            s.coeffs = Some(Arc::clone(blocks));
        }
        s.phase = Phase::Implicit(f);
        s.from_points = false;
    }
}

/// The unit tests' line: the nominal rigid catenary (8.5 m spans, ρA 7.1 kg/m, EI 2.7e5 N m²,
/// k_eq 6e5 N/m, m_eq 7 kg, 2.84 kg joints every 12 m, Rayleigh α 0.0125 1/s, β 1e-4 s) with
/// `spans` spans of `elements_per_span` elements and `modes`; no wear, no support-height errors,
/// no line layout, one beam.
#[cfg(test)]
pub(crate) fn test_params(
    spans: usize,
    elements_per_span: usize,
    modes: ModeSelection,
) -> CatenaryParams {
    CatenaryParams::uniform(
        spans,
        CatenaryProperties::default(),
        elements_per_span,
        modes,
    )
}

#[cfg(test)]
mod line_tests {
    use super::line::ExpansionJointSpec;
    use super::*;

    fn params(line: Option<LineLayout>) -> CatenaryParams {
        CatenaryParams {
            line: line.map(Arc::new),
            ..test_params(6, 10, ModeSelection::Count(24))
        }
    }

    /// The nodal finite-element sag (used with expansion joints) is exact inside the elements:
    /// on a continuous beam it is the three-moment solution.
    #[test]
    fn nodal_sag_is_the_three_moment_sag_on_a_continuous_beam() {
        let p = params(None);
        let layout = p.layout();
        let mesh = build_mesh(&p, &layout);
        let (w, th) = fe_static_sag(&p, &layout, &mesh);
        let tm = static_sag(&p);
        let nd = StaticSag::nodal(
            layout.spacing(),
            mesh.x.clone(),
            w,
            th,
            p.properties.ei_n_m2,
            7.1 * GRAVITY,
        );
        let max = tm.max_sag(0.01);
        let (mut dw, mut ds) = (0.0f64, 0.0f64);
        for i in 0..=5100 {
            let x = i as f64 * 0.01;
            let (a, sa) = tm.eval(x);
            let (b, sb) = nd.eval(x);
            dw = dw.max((a - b).abs());
            ds = ds.max((sa - sb).abs());
        }
        assert!(dw < 1e-10 * max, "height {dw} of {max}");
        assert!(ds < 1e-8, "slope {ds}");
    }

    /// An expansion joint: stiff springs give the continuous beam (sag and frequencies); a hinge
    /// (no rotational stiffness) carries no moment, so the curvature vanishes on both sides of
    /// it, and sags more there.
    #[test]
    fn expansion_joint_springs_span_from_continuous_beam_to_hinge() {
        let base = params(None);
        let mut layout = (*base.layout()).clone();
        let xe = 2.0 * 8.5 + 3.1;
        let ej = |k_r: f64| ExpansionJointSpec {
            x_m: xe,
            vertical_n_per_m: 1.0e12,
            rotational_n_m_per_rad: k_r,
            mass_kg: 0.0,
        };
        layout.expansion_joints = vec![ej(1.0e12)];
        let stiff = Catenary::try_new(params(Some(layout.clone()))).unwrap();
        let cont = Catenary::try_new(base.clone()).unwrap();
        let max = cont.sag().max_sag(0.01);
        let mut worst = 0.0f64;
        for i in 0..=510 {
            let x = i as f64 * 0.1;
            worst = worst.max((stiff.sag().height(x) - cont.sag().height(x)).abs());
        }
        assert!(worst < 1e-5 * max, "{worst} of {max}");
        let fl = |c: &Catenary| c.frequencies_hz()[..6].to_vec();
        for (a, b) in fl(&stiff).iter().zip(fl(&cont)) {
            assert!((a - b).abs() < 1e-4 * b, "{a} {b}");
        }
        layout.expansion_joints = vec![ej(0.0)];
        let hinge = Catenary::try_new(params(Some(layout))).unwrap();
        let curv = |x: f64| {
            let d = 1e-4;
            (hinge.sag().height(x + d) - 2.0 * hinge.sag().height(x) + hinge.sag().height(x - d))
                / (d * d)
        };
        let c_mid = curv(2.0 * 8.5 + 6.0).abs();
        for x in [xe - 2e-4, xe + 2e-4] {
            assert!(curv(x).abs() < 1e-2 * c_mid, "{} vs {c_mid}", curv(x));
        }
        assert!(hinge.sag().height(xe) < cont.sag().height(xe));
        let (a, b) = hinge.mesh().expansion_nodes[0];
        assert_eq!(hinge.mesh().x[a], hinge.mesh().x[b]);
    }
}
