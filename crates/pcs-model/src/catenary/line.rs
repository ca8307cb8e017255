//! The layout of a line: where its supports and busbar joints are, what each carries, and the
//! measured wire heights, as one general description ([`LineLayout`]).
//!
//! The uniform line of N equal spans ([`LineLayout::uniform`]) is one such layout; every catenary
//! is built from a layout. Support positions are kept as a [`Spacing`]: when the supports sit at
//! exactly `k · s` (to the bit) the spacing is [`Spacing::Uniform`] and positions are found by a
//! division, otherwise [`Spacing::Positions`] and a binary search. The two give the same span for
//! the same x except within a rounding error of a support, where both sides agree to rounding.

use crate::ModelError;

/// One support of the line (the first and the last are the pinned ends of the beam: their
/// stiffness and mass have no effect there).
#[derive(Debug, Clone, PartialEq)]
pub struct SupportSpec {
    /// Position along the line, m (the first support is at 0).
    pub x_m: f64,
    /// Equivalent suspension stiffness to ground, N/m.
    pub k_n_per_m: f64,
    /// Equivalent suspension mass on the beam, kg.
    pub m_kg: f64,
    /// Height offset of the support from its nominal height, m (positive up).
    pub height_offset_m: f64,
}

/// One busbar joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpec {
    /// Position along the line, m (strictly between the end supports).
    pub x_m: f64,
    /// Point mass of the joint, kg.
    pub mass_kg: f64,
    /// Height step of the wire at the joint, m (positive: the wire after the joint is higher).
    pub step_m: f64,
    /// Kink angle at the joint, rad (positive: a peak, the wire turns down by this angle).
    pub kink_rad: f64,
}

/// An expansion joint between two anchor sections, inside the one beam: the two rail ends are
/// two nodes at the same position, joined by a vertical spring and a rotational spring, with the
/// joint's mass shared equally between them.
#[derive(Debug, Clone, PartialEq)]
pub struct ExpansionJointSpec {
    /// Position along the line, m (inside a span, away from supports and busbar joints).
    pub x_m: f64,
    /// Vertical stiffness between the two rail ends, N/m.
    pub vertical_n_per_m: f64,
    /// Rotational stiffness between the two rail ends, N m/rad (0: a hinge).
    pub rotational_n_m_per_rad: f64,
    /// Mass of the joint, kg (half on each rail end).
    pub mass_kg: f64,
}

/// An overlap span: over the span from support `span` to `span + 1` two rails run side by
/// side, the anchor section's rail that ends there (the *ending* rail, pinned at support
/// `span + 1`) and the next section's rail that starts there (the *starting* rail, pinned at
/// support `span`). The ending rail's last `ending_ramp_m` before its end rise away from the
/// pantograph by up to `ending_rise_m` at its end, the starting rail's first `starting_ramp_m`
/// likewise at its start (a parabola: zero height and slope where the ramp begins).
#[derive(Debug, Clone, PartialEq)]
pub struct OverlapSpec {
    /// Index of the overlap span's first support (the span runs to the next support).
    pub span: usize,
    /// Rise of the ending rail at its end, m (> 0).
    pub ending_rise_m: f64,
    /// Length of the ending rail's end ramp, m (inside the overlap span).
    pub ending_ramp_m: f64,
    /// Rise of the starting rail at its start, m (> 0).
    pub starting_rise_m: f64,
    /// Length of the starting rail's ramp, m (inside the overlap span).
    pub starting_ramp_m: f64,
}

/// An entry of a layout at one position along the line: a support or a joint.
pub trait Placed: Clone {
    /// Its position, m.
    fn x_m(&self) -> f64;
    /// The same entry at `x_m` (m).
    fn at(&self, x_m: f64) -> Self;
}

macro_rules! placed {
    ($($t:ty),*) => {$(
        impl Placed for $t {
            fn x_m(&self) -> f64 {
                self.x_m
            }
            fn at(&self, x_m: f64) -> Self {
                Self { x_m, ..self.clone() }
            }
        }
    )*};
}
placed!(SupportSpec, JointSpec, ExpansionJointSpec);

/// The entries of `items` whose position `keep` takes, in order, each moved to `to` of its
/// position.
pub fn relocated<T: Placed>(
    items: &[T],
    keep: impl Fn(f64) -> bool,
    to: impl Fn(f64) -> f64,
) -> Vec<T> {
    items
        .iter()
        .filter(|i| keep(i.x_m()))
        .map(|i| i.at(to(i.x_m())))
        .collect()
}

/// Shape of a rail's end ramp: the rise at a distance `d` (m) from where the ramp begins, over a
/// ramp of `length` (m) rising by `rise` (m) at the rail's end, and its slope along `d`; zero
/// before the ramp.
#[inline]
pub fn ramp_height(d: f64, length: f64, rise: f64) -> (f64, f64) {
    if d <= 0.0 {
        return (0.0, 0.0);
    }
    let t = (d / length).min(1.0);
    (rise * t * t, 2.0 * rise * t / length)
}

/// The general description of a line (SI).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LineLayout {
    /// Supports in ascending order, the first at 0, at least two.
    pub supports: Vec<SupportSpec>,
    /// Busbar joints in ascending order.
    pub joints: Vec<JointSpec>,
    /// Measured wire-height profile (position m, height m), ascending, linearly interpolated;
    /// empty for none. Zero outside its range.
    pub profile: Vec<(f64, f64)>,
    /// Expansion joints between anchor sections, in ascending order.
    pub expansion_joints: Vec<ExpansionJointSpec>,
    /// Overlap spans between anchor sections (two rails over one span), in ascending order.
    pub overlaps: Vec<OverlapSpec>,
}

/// Shortest and longest span, m.
pub const SPAN_RANGE_M: (f64, f64) = (0.5, 1000.0);

impl LineLayout {
    /// The uniform line: `spans` spans of `span_m`, every interior support with `k` and `m`,
    /// joints of `joint_mass_kg` every `joint_spacing_m` from `joint_offset_m` (none when the
    /// joint mass is 0), no offsets, no steps, kinks or profile.
    pub fn uniform(
        spans: usize,
        span_m: f64,
        k_n_per_m: f64,
        m_kg: f64,
        joint_mass_kg: f64,
        joint_spacing_m: f64,
        joint_offset_m: f64,
    ) -> LineLayout {
        let supports = (0..=spans)
            .map(|k| SupportSpec {
                x_m: k as f64 * span_m,
                k_n_per_m,
                m_kg,
                height_offset_m: 0.0,
            })
            .collect();
        let len = spans as f64 * span_m;
        let mut joints = Vec::new();
        if joint_mass_kg > 0.0 {
            let mut xj = joint_offset_m.rem_euclid(joint_spacing_m);
            while xj < len {
                if xj > 0.0 {
                    joints.push(JointSpec {
                        x_m: xj,
                        mass_kg: joint_mass_kg,
                        step_m: 0.0,
                        kink_rad: 0.0,
                    });
                }
                xj += joint_spacing_m;
            }
        }
        LineLayout {
            supports,
            joints,
            profile: Vec::new(),
            expansion_joints: Vec::new(),
            overlaps: Vec::new(),
        }
    }

    /// Number of spans.
    pub fn spans(&self) -> usize {
        self.supports.len().saturating_sub(1)
    }

    /// Length of the line (position of the last support), m.
    pub fn length_m(&self) -> f64 {
        self.supports.last().map_or(0.0, |s| s.x_m)
    }

    /// The support positions as a [`Spacing`].
    pub fn spacing(&self) -> Spacing {
        let xs: Vec<f64> = self.supports.iter().map(|s| s.x_m).collect();
        Spacing::of(&xs)
    }

    /// Checks the layout: positions, spans, values and the profile, with `elements_per_span`
    /// (joints must be at least one element apart).
    pub fn validate(&self, elements_per_span: usize) -> Result<(), LineError> {
        let n = self.supports.len();
        if n < 2 {
            return Err(LineError::new(
                Entry::Line,
                "supports",
                format!("{n} supports"),
                "a line needs at least two supports (one span)".into(),
            ));
        }
        if self.supports[0].x_m != 0.0 {
            return Err(LineError::new(
                Entry::Support(0),
                "x_m",
                self.supports[0].x_m,
                "the first support is the start of the line, at 0 m".into(),
            ));
        }
        let (lo, hi) = SPAN_RANGE_M;
        for (i, s) in self.supports.iter().enumerate() {
            let e = Entry::Support(i);
            if !s.x_m.is_finite() {
                return Err(LineError::new(e, "x_m", s.x_m, "must be finite".into()));
            }
            if i > 0 {
                let prev = self.supports[i - 1].x_m;
                let l = s.x_m - prev;
                if !(l >= lo && l <= hi) {
                    return Err(LineError::new(
                        e,
                        "x_m",
                        s.x_m,
                        format!(
                            "supports must be in ascending order with spans of {lo} to {hi} m; the previous support is at {prev} m (span {l:.3} m)"
                        ),
                    ));
                }
            }
            in_range(e, "k_eq_n_per_m", s.k_n_per_m, 0.0, 1.0e13)?;
            in_range(e, "m_eq_kg", s.m_kg, 0.0, 1.0e5)?;
            in_range(
                e,
                "height_offset_mm",
                s.height_offset_m * 1e3,
                -1000.0,
                1000.0,
            )?;
        }
        let len = self.length_m();
        let sp = self.spacing();
        let mut prev: Option<f64> = None;
        for (i, j) in self.joints.iter().enumerate() {
            let e = Entry::Joint(i);
            if !(j.x_m > 0.0 && j.x_m < len) {
                return Err(LineError::new(
                    e,
                    "x_m",
                    j.x_m,
                    format!("must be strictly inside the line, in (0, {len}) m"),
                ));
            }
            let h = sp.len(sp.locate(j.x_m)) / elements_per_span.max(1) as f64;
            if let Some(p) = prev {
                if !(j.x_m - p >= h) {
                    return Err(LineError::new(
                        e,
                        "x_m",
                        j.x_m,
                        format!(
                            "joints must be in ascending order, at least one beam element ({h:.4} m) apart; the previous joint is at {p} m"
                        ),
                    ));
                }
            }
            prev = Some(j.x_m);
            in_range(e, "mass_kg", j.mass_kg, 0.0, 1.0e4)?;
            in_range(e, "step_mm", j.step_m * 1e3, -100.0, 100.0)?;
            in_range(e, "kink_mrad", j.kink_rad * 1e3, -100.0, 100.0)?;
        }
        let mut prev: Option<f64> = None;
        for (i, e) in self.expansion_joints.iter().enumerate() {
            let en = Entry::ExpansionJoint(i);
            if !(e.x_m > 0.0 && e.x_m < len) {
                return Err(LineError::new(
                    en,
                    "x_m",
                    e.x_m,
                    format!("must be strictly inside the line, in (0, {len}) m"),
                ));
            }
            let k = sp.locate(e.x_m);
            let h = sp.len(k) / elements_per_span.max(1) as f64;
            let near_support = (e.x_m - sp.start(k)).min(sp.start(k + 1) - e.x_m) < h;
            let near_joint = self.joints.iter().any(|j| (j.x_m - e.x_m).abs() < h);
            let near_other = prev.is_some_and(|p| !(e.x_m - p >= h));
            if near_support || near_joint || near_other {
                return Err(LineError::new(
                    en,
                    "x_m",
                    e.x_m,
                    format!(
                        "an expansion joint must lie at least one beam element ({h:.4} m) from the supports, the busbar joints and the expansion joint before it (in ascending order)"
                    ),
                ));
            }
            prev = Some(e.x_m);
            in_range(
                en,
                "vertical_stiffness_n_per_m",
                e.vertical_n_per_m,
                1.0,
                1.0e13,
            )?;
            in_range(
                en,
                "rotational_stiffness_n_m_per_rad",
                e.rotational_n_m_per_rad,
                0.0,
                1.0e13,
            )?;
            in_range(en, "mass_kg", e.mass_kg, 0.0, 1.0e4)?;
        }
        self.validate_overlaps()?;
        if self.profile.len() == 1 {
            return Err(LineError::new(
                Entry::Line,
                "profile",
                "1 point",
                "a measured profile needs at least two points (or none)".into(),
            ));
        }
        for (i, &(x, h)) in self.profile.iter().enumerate() {
            let e = Entry::Profile(i);
            if !(x.is_finite() && (0.0..=len).contains(&x)) {
                return Err(LineError::new(
                    e,
                    "x_m",
                    x,
                    format!("must be on the line, in [0, {len}] m"),
                ));
            }
            if i > 0 && !(x > self.profile[i - 1].0) {
                return Err(LineError::new(
                    e,
                    "x_m",
                    x,
                    format!(
                        "profile positions must be strictly ascending; the previous point is at {} m",
                        self.profile[i - 1].0
                    ),
                ));
            }
            in_range(e, "height_mm", h * 1e3, -1000.0, 1000.0)?;
        }
        Ok(())
    }
}

impl LineLayout {
    /// Checks the overlap spans: each span's supports interior, in ascending order with at least
    /// one span of one rail between two overlaps, no busbar or expansion joint inside the span,
    /// a rise in (0, 1] m and a ramp in (0, span] m.
    fn validate_overlaps(&self) -> Result<(), LineError> {
        let n = self.spans();
        let mut prev: Option<usize> = None;
        for (i, o) in self.overlaps.iter().enumerate() {
            let e = Entry::Overlap(i);
            let k = o.span;
            let x0 = self.supports.get(k).map_or(f64::NAN, |s| s.x_m);
            if !(k >= 1 && k + 2 <= n) {
                return Err(LineError::new(
                    e,
                    "start_m",
                    x0,
                    format!(
                        "must be the position of an interior support with a span after the overlap span: supports 1 to {} of the line's {} (at {} to {} m)",
                        n.saturating_sub(2),
                        n + 1,
                        self.supports[1.min(n)].x_m,
                        self.supports[n.saturating_sub(2)].x_m
                    ),
                ));
            }
            if let Some(p) = prev {
                if k < p + 2 {
                    return Err(LineError::new(
                        e,
                        "start_m",
                        x0,
                        format!(
                            "overlaps must be in ascending order with at least one span between them: the previous overlap spans {} to {} m, so this one may start at {} m at the earliest",
                            self.supports[p].x_m,
                            self.supports[p + 1].x_m,
                            self.supports[p + 2].x_m
                        ),
                    ));
                }
            }
            prev = Some(k);
            let x1 = self.supports[k + 1].x_m;
            if let Some(j) = self.joints.iter().find(|j| j.x_m >= x0 && j.x_m <= x1) {
                return Err(LineError::new(
                    e,
                    "start_m",
                    x0,
                    format!(
                        "an overlap span holds no busbar joint: the joint at {} m lies in the overlap span {x0} to {x1} m (move the joint or the overlap)",
                        j.x_m
                    ),
                ));
            }
            if let Some(j) = self
                .expansion_joints
                .iter()
                .find(|j| j.x_m >= x0 && j.x_m <= x1)
            {
                return Err(LineError::new(
                    e,
                    "start_m",
                    x0,
                    format!(
                        "an overlap span holds no expansion joint: the expansion joint at {} m lies in the overlap span {x0} to {x1} m",
                        j.x_m
                    ),
                ));
            }
            let span = x1 - x0;
            for (field, rise) in [
                ("ending_rise_mm", o.ending_rise_m),
                ("starting_rise_mm", o.starting_rise_m),
            ] {
                if !(rise.is_finite() && rise > 0.0 && rise <= 1.0) {
                    return Err(LineError::new(
                        e,
                        field,
                        rise * 1e3,
                        "must be in (0, 1000] mm (a rail end that does not rise would meet the pantograph head-on)".into(),
                    ));
                }
            }
            for (field, len) in [
                ("ending_ramp_length_m", o.ending_ramp_m),
                ("starting_ramp_length_m", o.starting_ramp_m),
            ] {
                if !(len.is_finite() && len > 0.0 && len <= span) {
                    return Err(LineError::new(
                        e,
                        field,
                        len,
                        format!("must be in (0, {span}] m (inside the overlap span)"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Which entry of a line a [`LineError`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Entry {
    /// The line as a whole.
    Line,
    /// Support i (from 0).
    Support(usize),
    /// Joint i (from 0).
    Joint(usize),
    /// Point i of the measured profile (from 0).
    Profile(usize),
    /// Expansion joint i (from 0).
    ExpansionJoint(usize),
    /// Overlap span i (from 0).
    Overlap(usize),
}

impl std::fmt::Display for Entry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Entry::Line => write!(f, "line"),
            Entry::Support(i) => write!(f, "supports[{i}]"),
            Entry::Joint(i) => write!(f, "joints[{i}]"),
            Entry::Profile(i) => write!(f, "profile[{i}]"),
            Entry::ExpansionJoint(i) => write!(f, "expansion_joints[{i}]"),
            Entry::Overlap(i) => write!(f, "overlaps[{i}]"),
        }
    }
}

/// A value of a line out of its range: the entry, the field (in the line file's units), the
/// value and the valid range.
#[derive(Debug, Clone, PartialEq)]
pub struct LineError {
    /// The entry.
    pub entry: Entry,
    /// The field, as the line file names it.
    pub field: String,
    /// The value, formatted.
    pub value: String,
    /// The valid range in words.
    pub range: String,
}

impl LineError {
    fn new(entry: Entry, field: &str, value: impl std::fmt::Display, range: String) -> Self {
        LineError {
            entry,
            field: field.to_string(),
            value: value.to_string(),
            range,
        }
    }
}

impl From<LineError> for ModelError {
    fn from(e: LineError) -> Self {
        let name = match e.entry {
            Entry::Line => format!("catenary.line_file: {}", e.field),
            entry => format!("catenary.line_file: {entry}.{}", e.field),
        };
        ModelError::out_of_range(&name, e.value, &e.range)
    }
}

fn in_range(entry: Entry, field: &str, value: f64, lo: f64, hi: f64) -> Result<(), LineError> {
    if value.is_finite() && value >= lo && value <= hi {
        return Ok(());
    }
    Err(LineError::new(
        entry,
        field,
        value,
        format!("must be in [{lo}, {hi}]"),
    ))
}

/// The support positions of a line.
#[derive(Debug, Clone, PartialEq)]
pub enum Spacing {
    /// Supports at exactly `k · span`, k = 0..=spans.
    Uniform {
        /// Number of spans.
        spans: usize,
        /// Span length, m.
        span: f64,
    },
    /// Supports at these positions (ascending, at least two).
    Positions(Vec<f64>),
}

impl Spacing {
    /// The spacing of support positions `xs` (ascending, at least two): uniform when every
    /// `xs[k]` is `k as f64 * xs[1]` to the bit.
    pub fn of(xs: &[f64]) -> Spacing {
        if xs.len() >= 2 {
            let s = xs[1];
            if xs.iter().enumerate().all(|(k, &x)| x == k as f64 * s) {
                return Spacing::Uniform {
                    spans: xs.len() - 1,
                    span: s,
                };
            }
        }
        Spacing::Positions(xs.to_vec())
    }

    /// Number of spans.
    #[inline]
    pub fn spans(&self) -> usize {
        match self {
            Spacing::Uniform { spans, .. } => *spans,
            Spacing::Positions(x) => x.len().saturating_sub(1),
        }
    }

    /// Position of support `k` (0..=spans), m.
    #[inline]
    pub fn start(&self, k: usize) -> f64 {
        match self {
            Spacing::Uniform { span, .. } => k as f64 * span,
            Spacing::Positions(x) => x[k],
        }
    }

    /// Length of span `k` (from support k to k + 1), m.
    #[inline]
    pub fn len(&self, k: usize) -> f64 {
        match self {
            Spacing::Uniform { span, .. } => *span,
            Spacing::Positions(x) => x[k + 1] - x[k],
        }
    }

    /// Whether there is no span.
    pub fn is_empty(&self) -> bool {
        self.spans() == 0
    }

    /// Position of the last support, m.
    #[inline]
    pub fn end(&self) -> f64 {
        match self {
            Spacing::Uniform { spans, span } => *spans as f64 * span,
            Spacing::Positions(x) => *x.last().expect("at least two supports"),
        }
    }

    /// The span containing x (clamped to 0..spans; NaN gives 0).
    #[inline]
    pub fn locate(&self, x: f64) -> usize {
        match self {
            // Truncation is the floor here: negative and NaN quotients clamp to 0 either way.
            Spacing::Uniform { spans, span } => ((x / span).max(0.0) as usize).min(spans - 1),
            Spacing::Positions(p) => p
                .partition_point(|&s| s <= x)
                .saturating_sub(1)
                .min(p.len() - 2),
        }
    }

    /// All support positions, m.
    pub fn positions(&self) -> Vec<f64> {
        (0..=self.spans()).map(|k| self.start(k)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_positions_are_detected_and_located_alike() {
        let xs: Vec<f64> = (0..=12).map(|k| k as f64 * 8.33).collect();
        let u = Spacing::of(&xs);
        assert!(matches!(u, Spacing::Uniform { spans: 12, .. }));
        let g = Spacing::Positions(xs.clone());
        for i in 0..=1000 {
            let x = i as f64 * 0.1 + 0.013;
            assert_eq!(u.locate(x).min(11), g.locate(x).min(11), "x = {x}");
        }
        let mut odd = xs;
        odd[3] += 0.5;
        assert!(matches!(Spacing::of(&odd), Spacing::Positions(_)));
        assert_eq!(Spacing::of(&odd).locate(3.0 * 8.33 + 0.4), 2);
    }
}
