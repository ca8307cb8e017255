//! The fuzzy rule surfaces (the paper's Fig. 9) and the identified DMC step responses.

use crate::charts::{fit, LinePlot, Series, SurfacePlot};
use pcs_control::fuzzy::{Defuzz, FuzzyScheduler, MembershipKind, RuleBase};
use pcs_sim::identify::StepResponse;

/// The names of the three outputs.
pub const OUTPUTS: [&str; 3] = ["ΔKp", "ΔKi", "ΔKd"];

/// The rule surface of output `output` (0 ΔKp, 1 ΔKi, 2 ΔKd) of `rules` on an n × n grid over
/// E, EC ∈ [−3, 3] (Liu Jinkun memberships, 101-point centroid), z fixed to [−3, 3] so that two
/// surfaces share one colour scale.
pub fn rule_surface(rules: RuleBase, output: usize, n: usize, title: &str) -> String {
    let sched = FuzzyScheduler::new(rules, MembershipKind::LiuJinkun, Defuzz::Centroid101);
    let n = n.max(2);
    let pts = sched.surface(output.min(2), n);
    let axis: Vec<f64> = (0..n).map(|i| pts[i * n].0).collect();
    let z: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| pts[i * n + j].2).collect())
        .collect();
    SurfacePlot::new(title, axis.clone(), axis, z)
        .labels("error E", "error rate EC", OUTPUTS[output.min(2)])
        .z_range(-3.0, 3.0)
        .render()
}

/// Fig. 9: the ΔKp surfaces of the traditional (a) and the improved (b) rule base side by side
/// (990 px, within the report's column).
pub fn fig09(n: usize, titles: [&str; 2]) -> String {
    fit(&[
        rule_surface(RuleBase::traditional(), 0, n, titles[0]),
        rule_surface(RuleBase::improved(), 0, n, titles[1]),
    ])
}

/// An identified step response: each step instant (thin) and their mean (the model, black).
pub fn step_response(sr: &StepResponse, title: &str) -> String {
    let t: Vec<f64> = (1..=sr.mean.len())
        .map(|i| i as f64 * sr.sample_time_s * 1e3)
        .collect();
    let mut plot = LinePlot::new(
        title,
        "time after the torque step (ms)",
        "contact-force change ΔFc/Δu (N per N m)",
    )
    .size(760.0, 440.0);
    if let Some(&last) = t.last() {
        plot = plot.x_range(0.0, last);
    }
    for (j, r) in sr.individual.iter().enumerate() {
        plot = plot.series(
            Series::from_xy(format!("step at x = {:.2} m", sr.instants_m[j]), &t, r)
                .line_width(0.8),
        );
    }
    plot.series(
        Series::from_xy("mean (the model)", &t, &sr.mean)
            .color("#000000")
            .line_width(2.2),
    )
    .render()
}
