//! Several ways of *playing* the same learned maps, compared on one set of trips: the maps are
//! learned once (as `heldout_study` and `pcsim beyond` learn them) and each variant plays them
//! with its own settings of the keys that act only when the maps are played (the speed trim,
//! the scheduling speed, the blend), so a comparison of N variants costs one learning
//! experiment instead of N.
//!
//! ```sh
//! cargo run --release -p pcs-sim --example heldout_variants -- validation|heldout|delays "VARIANT" ...
//! ```
//!
//! `validation`: the validation conditions; `heldout`: the reported held-out conditions (both
//! with the nominal scenario of `heldout_study`: multibody pantograph, 20 + 20 ms, 200 N m,
//! sensor noise 0.5 N); `delays`: the delay sweep's 21 cases of `pcsim beyond` (the ilc column:
//! the two bands around 200 km/h learned in each case, then the run at 200 km/h). Each VARIANT
//! is a space-separated list of `KEY=VALUE` (the empty string: the named controller's
//! defaults); only play-time keys are accepted (`control.ilc.speed_trim*`,
//! `control.ilc.schedule_by`, `control.ilc.speed_average_s`, `control.ilc.averaged_band_hz`,
//! `control.ilc.phase_interpolation`). Prints one summary line per variant and one line per
//! trip (with the growth test's r and r / r₀).
use pcs_sim::beyond::{self, Beyond, BeyondOptions};
use pcs_sim::case::DelayMode;
use pcs_sim::grid::Grid;
use pcs_sim::heldout::{self, Condition};
use pcs_sim::run::{self, Models, Recording, RunOutput};
use pcs_sim::scenario::{ControllerKind, RepetitiveLearning, Scenario};
use pcs_sim::verdict::Verdict;
use pcs_sim::{build, learn};
use std::sync::Arc;

mod support;

const PLAY_KEYS: &[&str] = &[
    "control.ilc.speed_trim",
    "control.ilc.schedule_by",
    "control.ilc.speed_average_s",
    "control.ilc.averaged_band_hz",
    "control.ilc.phase_interpolation",
];

fn with_sets(
    s: &Scenario,
    sets: &[(String, String)],
) -> Result<Scenario, Box<dyn std::error::Error>> {
    let toml = toml::to_string(s)?;
    Ok(Scenario::from_toml_with_overrides(Some(&toml), sets)?)
}

fn parse_variant(v: &str) -> Vec<(String, String)> {
    v.split_whitespace()
        .map(|kv| {
            let (k, val) = support::key_value(kv, "KEY=VALUE in a variant");
            if !PLAY_KEYS.iter().any(|p| k.starts_with(p)) {
                eprintln!("{k}: not a play-time key (the maps are learned once for every variant)");
                std::process::exit(2);
            }
            (k.to_string(), val.to_string())
        })
        .collect()
}

struct Row {
    name: String,
    none: f64,
    sigma: f64,
    verdict: Verdict,
    loss: f64,
    /// The growth test's figures: r (last third's σ over the first's) and r / r₀ (against the
    /// same trip without control); `growing` when both exceed the limit (1.2).
    growth: [f64; 2],
}

impl Row {
    fn change(&self) -> f64 {
        100.0 * (self.sigma / self.none - 1.0)
    }
    fn met(&self) -> bool {
        self.verdict == Verdict::Ok && self.change() <= -heldout::GOAL_REDUCTION_PCT
    }
}

fn print(variant: &str, rows: &[Row]) {
    let met = rows.iter().filter(|r| r.met()).count();
    let ok = rows.iter().filter(|r| r.verdict == Verdict::Ok).count();
    let growing = rows
        .iter()
        .filter(|r| r.verdict == Verdict::Growing)
        .count();
    let worst = rows
        .iter()
        .map(Row::change)
        .fold(f64::NEG_INFINITY, f64::max);
    let mean = rows.iter().map(Row::change).sum::<f64>() / rows.len() as f64;
    println!(
        "VARIANT [{variant}]: met {met}/{n} ok {ok}/{n} growing {growing} worst {worst:+.1}% mean {mean:+.1}%",
        n = rows.len()
    );
    for r in rows {
        println!(
            "  {:62} none {:7.3} ctl {:7.3} ({:+6.1}%) loss {:.2} r {:.3} r/r0 {:.3} {}{}",
            r.name,
            r.none,
            r.sigma,
            r.change(),
            r.loss,
            r.growth[0],
            r.growth[1],
            r.verdict,
            if r.met() { " MET" } else { "" }
        );
    }
}

/// A named variant and its keys.
type Variant = (String, Vec<(String, String)>);
/// A run of the comparison: (variant, trip, the trip's scenario with the variant's keys).
type Job = (usize, usize, Scenario);
/// A trip's outcome: σ (N), verdict, contact loss (%) and the growth test's figures.
type Outcome = (f64, Verdict, f64, [f64; 2]);

/// Every variant on every trip.
fn variant_jobs(
    variants: &[Variant],
    trips: &[Scenario],
) -> Result<Vec<Job>, Box<dyn std::error::Error>> {
    let mut jobs = Vec::new();
    for (vi, (_, vs)) in variants.iter().enumerate() {
        for (ci, s) in trips.iter().enumerate() {
            jobs.push((vi, ci, with_sets(s, vs)?));
        }
    }
    Ok(jobs)
}

fn outcome(o: &RunOutput) -> Outcome {
    (
        o.stats.std_n,
        o.verdict(),
        o.stats.contact_loss_pct,
        [o.assessment.growth_ratio, o.assessment.relative_growth()],
    )
}

/// Prints each variant's rows; `trip(ci)` gives the trip's name and its σ without control.
fn print_variants(
    variants: &[Variant],
    jobs: &[Job],
    out: &[Outcome],
    trip: impl Fn(usize) -> (String, f64),
) {
    for (vi, (name, _)) in variants.iter().enumerate() {
        let rows: Vec<Row> = jobs
            .iter()
            .zip(out)
            .filter(|((v, _, _), _)| *v == vi)
            .map(|((_, ci, _), &(sigma, verdict, loss, growth))| {
                let (name, none) = trip(*ci);
                Row {
                    name,
                    none,
                    sigma,
                    verdict,
                    loss,
                    growth,
                }
            })
            .collect();
        print(name, &rows);
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(set) = args.first() else {
        eprintln!("usage: heldout_variants validation|heldout|delays \"VARIANT\"...");
        std::process::exit(2);
    };
    let variants: Vec<Variant> = args[1..]
        .iter()
        .map(|v| (v.clone(), parse_variant(v)))
        .collect();
    let t = std::time::Instant::now();
    match set.as_str() {
        "validation" | "heldout" => {
            let support::Nominal {
                base,
                cat,
                settings,
                ..
            } = support::nominal(&support::nominal_sets())?;
            let conds: Vec<Condition> = if set == "validation" {
                heldout::validation_conditions(&base)
            } else {
                heldout::conditions(&base, 3)
            };
            let learned = Arc::new(heldout::learn_for_conditions(
                &base,
                cat.clone(),
                &settings,
                &conds,
            )?);
            eprintln!("learned in {:.1} s", t.elapsed().as_secs_f64());
            let scen = heldout::trip_scenarios(&base, &conds)?;
            let cats: Vec<_> = scen
                .iter()
                .map(|s| build::catenary_like(s, &base, &cat))
                .collect::<Result<_, _>>()?;
            let none: Vec<f64> = Grid::current().map(&scen, |i, s| {
                let mut n = s.clone();
                n.control.controller = ControllerKind::None;
                run::run_on(&n, cats[i].clone(), Recording::Minimal)
                    .map_or(f64::NAN, |o| o.stats.std_n)
            });
            let jobs = variant_jobs(&variants, &scen)?;
            let models = Models {
                line_maps: Some(learned.clone()),
                ..Models::default()
            };
            let out = Grid::current().map(&jobs, |_, (_, ci, s)| {
                run::attempt(s, cats[*ci].clone(), Recording::Minimal, &models)
                    .map(|o| outcome(&o))
                    .unwrap_or((f64::NAN, Verdict::Invalid, f64::NAN, [f64::NAN; 2]))
            });
            print_variants(&variants, &jobs, &out, |ci| {
                (conds[ci].name.clone(), none[ci])
            });
        }
        "delays" => {
            let b = Beyond::new(BeyondOptions::default())?;
            let response = b.response().to_vec();
            let cases: Vec<(DelayMode, f64)> = b.delay_cases();
            let scen: Vec<Scenario> = cases
                .iter()
                .map(|&(m, d)| {
                    let (ts, ta) = m.delays_ms(d);
                    let mut s = beyond::with_delays(&b.base, ts, ta);
                    s.control.controller = ControllerKind::Repetitive;
                    s.control.ilc.learning = RepetitiveLearning::Trips;
                    s.control.ilc.trips = b.trips;
                    s
                })
                .collect();
            let learned: Vec<_> = Grid::current().map(&scen, |_, s| {
                learn::learn_for_run(s, b.catenary.clone(), &response).map(Arc::new)
            });
            let learned: Vec<_> = learned.into_iter().collect::<Result<_, _>>()?;
            eprintln!("learned in {:.1} s", t.elapsed().as_secs_f64());
            let jobs = variant_jobs(&variants, &scen)?;
            let out = Grid::current().map(&jobs, |_, (_, ci, s)| {
                let models = Models {
                    frequency_response: Some(response.clone()),
                    line_maps: Some(learned[*ci].clone()),
                    ..Models::default()
                };
                run::run_on_with_models(s, b.catenary.clone(), Recording::Minimal, &models)
                    .map(|o| outcome(&o))
                    .unwrap_or_else(|e| {
                        (
                            f64::NAN,
                            beyond::verdict_of_error(&e),
                            f64::NAN,
                            [f64::NAN; 2],
                        )
                    })
            });
            // Without control the delays act on nothing: one run serves every case.
            let mut n = b.base.clone();
            n.control.controller = ControllerKind::None;
            let none = run::run_on(&n, b.catenary.clone(), Recording::Minimal)?
                .stats
                .std_n;
            print_variants(&variants, &jobs, &out, |ci| {
                (format!("{} {} ms", cases[ci].0.name(), cases[ci].1), none)
            });
        }
        other => {
            eprintln!("expected validation, heldout or delays, got {other:?}");
            std::process::exit(2);
        }
    }
    eprintln!("done in {:.1} s", t.elapsed().as_secs_f64());
    Ok(())
}
