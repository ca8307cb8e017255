//! Validation of the growth test of the run verdicts against the linear analysis.
//!
//! For each case: the number of unstable closed-loop poles the linear analysis finds at a
//! support, a quarter span and mid-span (`pcsim analyze`), and the run's verdict, loss of contact,
//! growth ratio r (σ of the window's last third over its first third) and r / r₀ (against the
//! same line without control). With `long`, the marginal multibody cases are also run on a line
//! of 216 spans and σ is printed per 24-span period (the line's pattern repeats every 204 m), to
//! show whether σ grows over many periods where a single window cannot tell.
//!
//! ```text
//! cargo run --release -p pcs-sim --example growth_validation           # the table
//! cargo run --release -p pcs-sim --example growth_validation -- long   # and the long line
//! ```

use pcs_sim::analysis::{analyze, AnalysisConfig};
use pcs_sim::run::{self, Recording};
use pcs_sim::scenario::{ControllerKind as K, PantographPreset, Scenario};

// The cases are those of the growth test's test (`tests/verdicts.rs`).
#[path = "../tests/common/mod.rs"]
mod common;
use common::on_default_line as case;

fn poles(s: &Scenario) -> String {
    // At a support, a quarter span and mid-span (the default positions).
    let cfg = AnalysisConfig::loops_only(vec![
        s.control.sensor_delay_ms + s.control.actuator_delay_ms,
    ]);
    match analyze(s, &cfg) {
        Ok(a) => a
            .loops
            .iter()
            .map(|l| l.unstable_poles.map_or("?".into(), |p| p.to_string()))
            .collect::<Vec<_>>()
            .join("/"),
        Err(e) => format!("error: {e}"),
    }
}

fn main() {
    use PantographPreset::{Dsa250, Multibody};
    let long = std::env::args().any(|a| a == "long");
    let mut cases: Vec<(PantographPreset, K, f64, f64)> = Vec::new();
    for g in [
        0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 1.0, 1.1,
    ] {
        cases.push((Multibody, K::Pid, g, 0.0));
    }
    for g in [0.2, 0.5] {
        for d in [5.0, 10.0, 20.0] {
            cases.push((Multibody, K::Pid, g, d));
        }
    }
    for k in [K::FuzzyPid, K::ImprovedFuzzyPid, K::DmcFuzzyPid] {
        for (g, d) in [(0.25, 0.0), (0.25, 10.0), (0.5, 0.0), (0.5, 10.0)] {
            cases.push((Multibody, k, g, d));
        }
    }
    for g in [0.05, 0.1, 0.2, 0.3, 0.35, 0.4] {
        for d in [0.0, 10.0, 20.0] {
            cases.push((Dsa250, K::Pid, g, d));
        }
    }
    println!("| pantograph | controller | gain scale | sensor delay (ms) | unstable poles (support/quarter/mid) | verdict | loss of contact (%) | σ (N) | r | r / r₀ |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (p, k, g, d) in cases {
        let s = case(p, k, g, d);
        let pl = poles(&s);
        match run::attempt(
            &s,
            pcs_sim::build::catenary(&s).expect("catenary"),
            Recording::Minimal,
            &Default::default(),
        ) {
            Ok(o) => {
                let a = &o.assessment;
                println!(
                    "| {} | {} | {g} | {d} | {pl} | {} | {:.2} | {:.2} | {:.3} | {:.3} |",
                    p.name(),
                    k.name(),
                    a.verdict,
                    o.stats.contact_loss_pct,
                    o.stats.std_n,
                    a.growth_ratio,
                    a.relative_growth()
                );
            }
            Err(e) => println!(
                "| {} | {} | {g} | {d} | {pl} | error: {e} |",
                p.name(),
                k.name()
            ),
        }
    }
    if !long {
        return;
    }
    println!();
    // The default window ends 8 spans before the line's end; the same window on a line that goes
    // on for 32 more spans shows how much of r comes from the approach of the end.
    for g in [0.0, 1.0] {
        let mut s = case(Multibody, K::Pid, g, 0.0);
        s.catenary.spans = 96;
        s.stats.skip_end_spans = 32;
        let o = run::run(&s, Recording::Minimal).expect("runs");
        println!(
            "default window on a 96-span line, multibody PID gain scale {g}, no delay: verdict {}, σ {:.2} N, r = {:.3}, r / r₀ = {:.3}",
            o.verdict(),
            o.stats.std_n,
            o.assessment.growth_ratio,
            o.assessment.relative_growth()
        );
    }
    println!();
    println!("σ (N) of the 20 Hz force per 24-span period on a 216-span line (multibody, PID, no delay; window from span 40 to span 208):");
    for g in [0.0, 0.6, 0.7, 0.85, 1.0] {
        let mut s = case(Multibody, K::Pid, g, 0.0);
        s.catenary.spans = 216;
        s.stats.skip_start_spans = 40;
        s.stats.skip_end_spans = 8;
        let o = match run::run(&s, Recording::Minimal) {
            Ok(o) => o,
            Err(e) => {
                println!("gain scale {g}: {e}");
                continue;
            }
        };
        let f = pcs_sim::metrics::filter_force(
            &o.trace.pantograph.contact_force_n,
            1.0 / s.dt_s(),
            &s.stats.metrics(),
        )
        .expect("finite force");
        let period = 24.0 * s.catenary_values().properties.span_m;
        let (w0, w1) = s.stats_window_m();
        let mut parts = Vec::new();
        let mut a = w0;
        while a + period <= w1 + 1e-9 {
            let v: Vec<f64> = f
                .iter()
                .zip(&o.trace.pantograph.position_m)
                .filter(|(_, x)| **x >= a && **x < a + period)
                .map(|(v, _)| *v)
                .collect();
            let sd = pcs_sim::metrics::mean_std(&v).map_or(f64::NAN, |m| m.1);
            parts.push(format!("{sd:.2}"));
            a += period;
        }
        println!(
            "gain scale {g}: {} (verdict over the whole window: {}, r = {:.3})",
            parts.join(", "),
            o.verdict(),
            o.assessment.growth_ratio
        );
    }
}
