//! The precomputed query table: the usual fast path of fuzzy PIDs on embedded controllers.

use super::scheduler::{clamp_universe, grid_point, FuzzyScheduler, UNIVERSE};
use crate::ControlError;

/// Default grid size (61 × 61 nodes, spacing 0.1 on [−3, 3]).
pub const DEFAULT_QUERY_TABLE_N: usize = 61;

/// Largest accepted grid size per axis.
pub const MAX_QUERY_TABLE_N: usize = 1001;

/// Full inference sampled on an `n × n` grid of (E, EC) over [−3, 3]², bilinear in between.
/// Built once (allocates); [`QueryTable::lookup`] allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct QueryTable {
    n: usize,
    /// Grid spacing, universe units.
    step: f64,
    /// `data[i n + j] = infer(E_i, EC_j)`.
    data: Vec<[f64; 3]>,
}

impl QueryTable {
    /// Samples `scheduler` on an `n × n` grid (`2 <= n <= 1001`; error names
    /// `control.query_table_n`).
    pub fn build(scheduler: &FuzzyScheduler, n: usize) -> Result<Self, ControlError> {
        ControlError::check(
            (2..=MAX_QUERY_TABLE_N).contains(&n),
            "control.query_table_n",
            n,
            "2 ..= 1001",
        )?;
        let mut data = Vec::with_capacity(n * n);
        for i in 0..n {
            let e = grid_point(i, n);
            for j in 0..n {
                data.push(scheduler.infer(e, grid_point(j, n)));
            }
        }
        Ok(QueryTable {
            n,
            step: 2.0 * UNIVERSE / (n - 1) as f64,
            data,
        })
    }

    /// Grid size per axis.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Bilinear interpolation of `[ΔKp, ΔKi, ΔKd]` at `(E, EC)` (clamped to [−3, 3]).
    #[inline]
    pub fn lookup(&self, e: f64, ec: f64) -> [f64; 3] {
        let (i, u) = self.cell(e);
        let (j, v) = self.cell(ec);
        let n = self.n;
        let a = &self.data[i * n + j];
        let b = &self.data[i * n + j + 1];
        let c = &self.data[(i + 1) * n + j];
        let d = &self.data[(i + 1) * n + j + 1];
        let mut out = [0.0; 3];
        for k in 0..3 {
            let lo = a[k] + v * (b[k] - a[k]);
            let hi = c[k] + v * (d[k] - c[k]);
            out[k] = lo + u * (hi - lo);
        }
        out
    }

    /// Cell index and fractional position of `x` along one axis.
    #[inline]
    fn cell(&self, x: f64) -> (usize, f64) {
        let f = (clamp_universe(x) + UNIVERSE) / self.step;
        let i = (f.floor() as usize).min(self.n - 2);
        (i, f - i as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Defuzz, MembershipKind, RuleBase};
    use super::*;

    #[test]
    fn nodes_reproduce_inference_exactly_and_size_is_checked() {
        let s = FuzzyScheduler::new(
            RuleBase::traditional(),
            MembershipKind::LiuJinkun,
            Defuzz::Centroid101,
        );
        let q = QueryTable::build(&s, 7).unwrap();
        // n = 7: nodes at the integers −3..3.
        for e in -3..=3 {
            for ec in -3..=3 {
                let (e, ec) = (e as f64, ec as f64);
                let a = q.lookup(e, ec);
                let b = s.infer(e, ec);
                for k in 0..3 {
                    assert!((a[k] - b[k]).abs() < 1e-12);
                }
            }
        }
        assert!(QueryTable::build(&s, 1).is_err());
        let msg = QueryTable::build(&s, 5000).unwrap_err().to_string();
        assert!(msg.contains("control.query_table_n"), "{msg}");
    }
}
