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

use super::line::{ramp_height, relocated, LineLayout, SupportSpec};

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
