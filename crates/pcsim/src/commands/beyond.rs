//! `pcsim beyond`: beyond the paper. Runs the fair baselines (the paper's controllers and
//! a PID tuned per delay), the online position-indexed repetitive controller and the trip-to-trip
//! ILC (the named controller beyond the paper) and its robustness cases on the default paper plant and
//! line with a torque limit, and writes CSV tables, SVG figures and a Markdown summary. See
//! `docs/beyond.md`.
//!
//! Files in `--out`: `heldout.csv` (the headline: held-out trips), `heldout_learning_trips.csv`,
//! `line_maps.csv` (the maps learned for it), `response.csv` (the plant's torque → force response used by the
//! controllers), `sigma_vs_delay.csv`, `tuned_pid.csv`, `robustness.csv`,
//! `robustness_trips.csv`, `learning_curve.csv`, `traces_20_20.csv`,
//! `sigma_{sensor,actuator,both}.svg`, `traces_20_20.svg`, `learning_curve.svg`, `summary.md`.

use crate::cli::CliError;
use crate::io;
use anyhow::Context;
use pcs_control::Gains;
use pcs_model::catenary::Catenary;
use pcs_sim::run::{self, Recording, RunOutput};
use pcs_sim::scenario::{ActsOn, ControllerKind, PantographPreset, Scenario};
use pcs_sim::tuning::{self, IlcSettings, PidSearch, RepetitiveSettings};
use pcs_sim::verdict::Verdict;
use pcs_sim::SimError;
use pcs_sim::{build, heldout};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Options of `pcsim beyond`.
#[derive(Debug, Clone, clap::Args)]
pub struct BeyondArgs {
    /// Output directory.
    #[arg(long, default_value = "out/beyond")]
    pub out: PathBuf,
    /// Coarser grid (delays 0, 10, 20, 30 ms; smaller PID budget; fewer robustness cases; 7 of
    /// the held-out conditions, no re-learned column).
    #[arg(long)]
    pub quick: bool,
    /// Actuator torque limit for every controller, N m (`control.torque_limit_nm`).
    #[arg(long = "torque-limit-nm", default_value_t = 200.0)]
    pub torque_limit_nm: f64,
    /// Learning trips per speed band of the named controller (default: the scenario's
    /// `control.ilc.trips`) and of the single-map learning-trip figures (default 8).
    #[arg(long)]
    pub trips: Option<u32>,
    /// Runs of the Nelder–Mead PID search per delay case (quick: 16).
    #[arg(long = "pid-budget", default_value_t = 40)]
    pub pid_budget: usize,
}

/// The controllers compared, in table order.
const CONTROLLERS: [&str; 8] = [
    "none",
    "pid",
    "fuzzy-pid",
    "improved-fuzzy-pid",
    "dmc-fuzzy-pid",
    "tuned-pid",
    "repetitive",
    "ilc",
];

/// Frequencies of the response identification, Hz: every 0.25 Hz from 0.25 to 25 Hz.
pub fn response_freqs() -> Vec<f64> {
    (1..=100).map(|i| i as f64 * 0.25).collect()
}

fn scenario(sets: &[(&str, String)]) -> Result<Scenario, CliError> {
    let mut v: Vec<(&str, String)> = vec![("pantograph.preset", "multibody".to_string())];
    v.extend(sets.iter().cloned());
    Scenario::from_toml_with_overrides(None, &v).map_err(|e| CliError::Input(e.to_string()))
}

fn with_delays(s: &Scenario, sensor_ms: f64, actuator_ms: f64) -> Scenario {
    let mut s = s.clone();
    s.control.sensor_delay_ms = sensor_ms;
    s.control.actuator_delay_ms = actuator_ms;
    s
}

/// One row of `sigma_vs_delay.csv`.
#[derive(Debug, Clone)]
struct Row {
    mode: &'static str,
    delay_ms: f64,
    controller: &'static str,
    sigma_n: f64,
    loss_pct: f64,
    torque_max_nm: f64,
    status: String,
}

/// The verdict of a run that returned an error: `diverged` when it stopped (a numerical
/// failure or the end stop), `invalid` when the case could not be built.
fn verdict_of_error(e: &SimError) -> Verdict {
    if e.failure_kind().is_some() {
        Verdict::Diverged
    } else {
        Verdict::Invalid
    }
}

// The controllers, the settings of both learning setups and the trips of the named one.
#[allow(clippy::too_many_arguments)]
fn run_named(
    s: &Scenario,
    cat: Arc<Catenary>,
    name: &str,
    tuned: Gains,
    rep: &RepetitiveSettings,
    ilc: &IlcSettings,
    trips: u32,
    recording: Recording,
) -> Result<RunOutput, SimError> {
    match name {
        "tuned-pid" => tuning::run_pid(s, cat, tuned, recording),
        "repetitive" => tuning::run_repetitive(s, cat, rep, recording),
        // The named controller as a scenario runs it: learned in speed bands around the run's
        // speed (never at it), then the run itself, a trip it did not learn from.
        "ilc" => {
            let mut s = s.clone();
            s.control.controller = ControllerKind::Repetitive;
            s.control.ilc.learning = pcs_sim::scenario::RepetitiveLearning::Trips;
            s.control.ilc.trips = trips;
            let models = run::Models {
                frequency_response: Some(ilc.response.clone()),
                ..run::Models::default()
            };
            run::run_on_with_models(&s, cat, recording, &models)
        }
        other => {
            let mut s = s.clone();
            s.control.controller = ControllerKind::ALL
                .into_iter()
                .find(|k| k.name() == other)
                .unwrap_or(ControllerKind::None);
            run::run_on(&s, cat, recording)
        }
    }
}

fn row(
    mode: &'static str,
    delay_ms: f64,
    controller: &'static str,
    r: &Result<RunOutput, SimError>,
) -> Row {
    // The `status` column is the run's verdict (`pcs_sim::verdict`): ok, contact-loss, growing,
    // diverged or invalid.
    match r {
        Ok(o) => Row {
            mode,
            delay_ms,
            controller,
            sigma_n: o.stats.std_n,
            loss_pct: o.stats.contact_loss_pct,
            torque_max_nm: o.torque_max_nm,
            status: o.verdict().name().into(),
        },
        Err(e) => Row {
            mode,
            delay_ms,
            controller,
            sigma_n: f64::NAN,
            loss_pct: f64::NAN,
            torque_max_nm: f64::NAN,
            status: verdict_of_error(e).name().into(),
        },
    }
}

fn f3(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.3}")
    } else {
        "nan".into()
    }
}

fn write(path: &Path, text: &str) -> Result<(), CliError> {
    io::atomic_write(path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
        .map_err(CliError::from)
}

/// Runs `pcsim beyond`.
pub fn beyond(args: &BeyondArgs) -> Result<(), CliError> {
    let out = &args.out;
    io::ensure_dir(out).with_context(|| format!("creating {}", out.display()))?;
    let quick = args.quick;
    let limit = args.torque_limit_nm.to_string();
    let base = scenario(&[("control.torque_limit_nm", limit.clone())])?;
    let cat = build::catenary(&base)?;

    // 1. The plant's response, once, on the nominal plant (no delay).
    let resp = tuning::frequency_response(&base, cat.clone(), &response_freqs(), 20.0)?;
    let mut csv = String::from("freq_hz,gain_n_per_nm,phase_deg\n");
    for p in &resp {
        let _ = writeln!(
            csv,
            "{},{:.6},{:.3}",
            p.freq_hz, p.gain_n_per_nm, p.phase_deg
        );
    }
    write(&out.join("response.csv"), &csv)?;
    let rep = RepetitiveSettings::with_response(resp.clone());
    // The single-map setting (one map at the run's own speed, the earlier settings) for the
    // learning-trip figures (learning curve, re-learned robustness): 8 trips unless given.
    let mut ilc = IlcSettings::with_response(resp.clone());
    ilc.trips = args.trips.unwrap_or(8);
    // The named controller's learning trips per band (the held-out runs).
    let trips = args.trips.unwrap_or(base.control.ilc.trips);
    eprintln!(
        "beyond: plant response measured at {} frequencies",
        resp.len()
    );

    // 1b. The headline: held-out trips with maps learned once on the nominal line.
    let hb = heldout_base(&base, trips);
    let mut conds = heldout::conditions(&hb, HELDOUT_FLEET_UNITS);
    if quick {
        conds = quick_conditions(conds);
    }
    eprintln!(
        "beyond: held-out study, {} conditions{}",
        conds.len(),
        if quick {
            " (quick: a subset, no re-learned column)"
        } else {
            ", with the re-learned column"
        }
    );
    let hsettings = build::ilc_settings(&hb, &resp);
    let held = heldout::run_heldout(&hb, cat.clone(), &hsettings, &conds, !quick)?;
    write(&out.join("heldout.csv"), &heldout_csv(&held))?;
    write(
        &out.join("heldout_learning_trips.csv"),
        &held.learned.trips_csv(),
    )?;
    write(&out.join("line_maps.csv"), &held.learned.maps.to_csv())?;
    let held_md = heldout_markdown(&held, &hb, quick);

    // 2. Delay cases, on the default line.
    let delays: Vec<f64> = if quick {
        vec![0.0, 10.0, 20.0, 30.0]
    } else {
        (0..=6).map(|i| i as f64 * 5.0).collect()
    };
    let mut cases: Vec<(&'static str, f64, f64, f64)> = Vec::new();
    for &d in &delays {
        cases.push(("sensor", d, d, 0.0));
        cases.push(("actuator", d, 0.0, d));
        cases.push(("both", d, d, d));
    }
    let budget = if quick { 16 } else { args.pid_budget };
    eprintln!(
        "beyond: {} delay cases, line of {} spans, PID budget {budget} runs per case, ILC {} learning trips per band (single-map figures: {})",
        cases.len(),
        base.catenary.spans,
        trips,
        ilc.trips
    );
    let results: Vec<(Vec<Row>, tuning::TunedPid)> = cases
        .par_iter()
        .map(|&(mode, d, ts, ta)| {
            let s = with_delays(&base, ts, ta);
            let tuned = tuning::tune_pid(
                &s,
                cat.clone(),
                &PidSearch {
                    budget,
                    ..PidSearch::default()
                },
            );
            let rows = CONTROLLERS
                .iter()
                .map(|&c| {
                    let r = run_named(
                        &s,
                        cat.clone(),
                        c,
                        tuned.gains,
                        &rep,
                        &ilc,
                        trips,
                        Recording::Minimal,
                    );
                    row(mode, d, c, &r)
                })
                .collect::<Vec<_>>();
            (rows, tuned)
        })
        .collect();
    let mut csv = String::from(
        "mode,delay_ms,controller,sigma_20hz_n,change_vs_none_pct,contact_loss_pct,torque_max_nm,verdict\n",
    );
    let mut tcsv =
        String::from("mode,delay_ms,kp_nm_per_n,ki_nm_per_n_s,kd_nm_s_per_n,sigma_n,runs\n");
    let all: Vec<&Row> = results.iter().flat_map(|r| r.0.iter()).collect();
    for (rows, tuned) in &results {
        let none = rows[0].sigma_n;
        for r in rows {
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{}",
                r.mode,
                r.delay_ms,
                r.controller,
                f3(r.sigma_n),
                f3(100.0 * (r.sigma_n / none - 1.0)),
                f3(r.loss_pct),
                f3(r.torque_max_nm),
                r.status
            );
        }
        let _ = writeln!(
            tcsv,
            "{},{},{:.6},{:.6},{:.7},{},{}",
            rows[0].mode,
            rows[0].delay_ms,
            tuned.gains.kp,
            tuned.gains.ki,
            tuned.gains.kd,
            f3(tuned.sigma_n),
            tuned.evaluations
        );
    }
    write(&out.join("sigma_vs_delay.csv"), &csv)?;
    write(&out.join("tuned_pid.csv"), &tcsv)?;
    for mode in ["sensor", "actuator", "both"] {
        let curves = CONTROLLERS
            .iter()
            .map(|c| {
                let pts = all
                    .iter()
                    .filter(|r| r.mode == mode && r.controller == *c)
                    .map(|r| {
                        let v = if r.status == "ok" {
                            crate::figures::no_value(Some(r.sigma_n), "no σ")
                        } else {
                            Err(r.status.clone())
                        };
                        (r.delay_ms, v)
                    })
                    .collect();
                (c.to_string(), pts)
            })
            .collect();
        let none_sigma = all
            .iter()
            .find(|r| r.mode == mode && r.controller == "none" && r.status == "ok")
            .map(|r| r.sigma_n);
        let svg = crate::figures::beyond::sigma_vs_delay(
            &format!(
                "σ of the 20 Hz contact force against the {} (torque limit {limit} N m)",
                if mode == "both" {
                    "delay of the sensor and of the actuator".to_string()
                } else {
                    format!("{mode} delay")
                }
            ),
            if mode == "both" {
                "delay of the sensor and of the actuator, each (ms)"
            } else {
                "delay (ms)"
            },
            curves,
            none_sigma,
        );
        write(&out.join(format!("sigma_{mode}.svg")), &svg)?;
    }
    // Does the ILC beat every other controller in every case (a contact-losing or diverged run
    // of another controller counts as beaten)?
    let mut beaten = 0usize;
    let mut not_beaten: Vec<String> = Vec::new();
    let mut ilc_not_ok: Vec<String> = Vec::new();
    for (rows, _) in &results {
        let Some(il) = rows.iter().find(|r| r.controller == "ilc") else {
            continue;
        };
        if il.status != "ok" {
            ilc_not_ok.push(format!("{} {} ms ({})", il.mode, il.delay_ms, il.status));
            continue;
        }
        for r in rows.iter().filter(|r| r.controller != "ilc") {
            let ok = il.status == "ok"
                && il.loss_pct == 0.0
                && (r.status != "ok" || r.loss_pct > 0.0 || il.sigma_n < r.sigma_n);
            if ok {
                beaten += 1;
            } else {
                not_beaten.push(format!("{} {} ms {}", r.mode, r.delay_ms, r.controller));
            }
        }
    }
    eprintln!("beyond: delay sweep done");

    // 3. Traces and learning curve at 20 + 20 ms.
    let s22 = with_delays(&base, 20.0, 20.0);
    let tuned22 = results
        .iter()
        .find(|r| r.0[0].mode == "both" && r.0[0].delay_ms == 20.0)
        .map(|r| r.1.gains)
        .unwrap_or_default();
    let trace_names = ["none", "dmc-fuzzy-pid", "tuned-pid", "repetitive", "ilc"];
    let mut s22f = s22.clone();
    s22f.output.trace_every = 4;
    let traces: Vec<(&str, Result<RunOutput, SimError>)> = trace_names
        .par_iter()
        .map(|&c| {
            (
                c,
                run_named(
                    &s22f,
                    cat.clone(),
                    c,
                    tuned22,
                    &rep,
                    &ilc,
                    trips,
                    Recording::Full,
                ),
            )
        })
        .collect();
    let (w0, w1) = s22.stats_window_m();
    let mut curves: Vec<(String, crate::figures::beyond::Trace)> = Vec::new();
    let mut tr_csv = String::from("controller,position_m,force_20hz_n,torque_nm\n");
    for (c, r) in &traces {
        // A run that did not complete has no trace: a legend entry with its verdict.
        if let Err(e) = r {
            curves.push((c.to_string(), Err(verdict_of_error(e).name().to_string())));
        }
        if let Ok(o) = r {
            let t = &o.trace;
            let mut pts = Vec::new();
            for i in 0..t.position_m.len().min(t.contact_force_filtered_n.len()) {
                let x = t.position_m[i];
                if x >= w0 && x < w0 + 0.25 * (w1 - w0) {
                    pts.push((x, t.contact_force_filtered_n[i]));
                    let _ = writeln!(
                        tr_csv,
                        "{c},{:.4},{:.4},{:.4}",
                        x,
                        t.contact_force_filtered_n[i],
                        t.control_torque_nm.get(i).copied().unwrap_or(f64::NAN)
                    );
                }
            }
            // A trace whose verdict is not ok is evidence, not a measurement: its label says so.
            let label = if o.verdict().is_ok() {
                c.to_string()
            } else {
                format!("{c}: {}", o.verdict())
            };
            curves.push((label, Ok(pts)));
        }
    }
    let svg = crate::figures::beyond::traces(
        "Contact force (20 Hz) at 20 ms sensor + 20 ms actuator delay",
        curves,
        Some(crate::figures::line_marks(&cat, (w0, w1))),
    );
    write(&out.join("traces_20_20.svg"), &svg)?;
    write(&out.join("traces_20_20.csv"), &tr_csv)?;
    let mut ilc_long = ilc.clone();
    ilc_long.trips = ilc.trips.max(if quick { 8 } else { 20 });
    let lc = tuning::run_ilc(&s22, cat.clone(), &ilc_long, Recording::Minimal)?;
    let none22 = run::run_on(&s22, cat.clone(), Recording::Minimal)?;
    let mut lc_csv = String::from(
        "trip,sigma_20hz_n,reduction_pct,contact_loss_pct,torque_max_nm,recorded_error_rms_n,map_max_nm,growing_bands_hz,safeguard,best_trip,next_gain\n",
    );
    let mut lc_pts = Vec::new();
    for t in &lc.trips {
        let (sg, loss, tq) = match &t.run {
            Ok(o) => (o.stats.std_n, o.stats.contact_loss_pct, o.torque_max_nm),
            Err(_) => (f64::NAN, f64::NAN, f64::NAN),
        };
        let (erms, mmax, grow, sga) = match &t.update {
            Some(u) => (
                f3(u.error_rms_n),
                f3(u.map_max_nm),
                u.growing_bands
                    .iter()
                    .map(|b| b.to_string())
                    .collect::<Vec<_>>()
                    .join(" "),
                format!(
                    "{},{},{}",
                    action_name(u.safeguard),
                    u.best_trip.map_or("-".into(), |b| b.to_string()),
                    u.learning_gain
                ),
            ),
            None => ("".into(), "".into(), "".into(), "measured,,".into()),
        };
        let _ = writeln!(
            lc_csv,
            "{},{},{},{},{},{erms},{mmax},{grow},{sga}",
            t.trip,
            f3(sg),
            f3(100.0 * (1.0 - sg / none22.stats.std_n)),
            f3(loss),
            f3(tq)
        );
        // σ of a trip whose verdict is ok; any other trip is its verdict in the figure.
        lc_pts.push((
            t.trip as f64,
            match &t.run {
                Ok(o) if o.verdict().is_ok() => crate::figures::no_value(Some(sg), "no σ"),
                Ok(o) => Err(o.verdict().name().to_string()),
                Err(_) => Err(Verdict::Diverged.name().to_string()),
            },
        ));
    }
    write(&out.join("learning_curve.csv"), &lc_csv)?;
    let svg = crate::figures::beyond::learning_curve(
        "ILC learning curve at 20 ms + 20 ms delay: σ of the statistics window per trip",
        lc_pts,
        none22.stats.std_n,
    );
    write(&out.join("learning_curve.svg"), &svg)?;
    eprintln!("beyond: traces and learning curve done");

    // 4. Robustness at 20 + 20 ms, without retuning (the response curve of the nominal plant).
    let rob = robustness(args, &base, &ilc)?;
    let mut rcsv = String::from("case,sigma_none_n,contact_loss_none_pct,sigma_ilc_n,reduction_pct,contact_loss_ilc_pct,torque_max_nm,trips_to_50pct,max_convergence_factor,bands_hz,safeguard,status\n");
    let mut tcsv = String::from("case,trip,sigma_20hz_n,contact_loss_pct\n");
    for r in &rob {
        let _ = writeln!(
            rcsv,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            r.name,
            f3(r.none_sigma),
            f3(r.none_loss),
            f3(r.sigma),
            f3(100.0 * (1.0 - r.sigma / r.none_sigma)),
            f3(r.loss),
            f3(r.torque_max),
            r.trips_to_half.map_or("-".into(), |t| t.to_string()),
            f3(r.convergence),
            r.growing,
            r.safeguard,
            r.status
        );
        for (j, (sg, loss)) in r.per_trip.iter().enumerate() {
            let _ = writeln!(tcsv, "{},{j},{},{}", r.name, f3(*sg), f3(*loss));
        }
    }
    write(&out.join("robustness.csv"), &rcsv)?;
    write(&out.join("robustness_trips.csv"), &tcsv)?;

    // 5. Summary.
    let mut md = String::new();
    let _ = writeln!(md, "# pcsim beyond: summary\n");
    md.push_str(&held_md);
    let _ = writeln!(
        md,
        "Default paper plant and line (multibody, hinge torque, hu2025-case2, {} spans, 200 km/h, f0 = 108.8 N), torque limit {limit} N m on every controller; ilc: the named controller, {} learning trips per speed band with the scenario's [control.ilc] settings; the single-map learning-trip figures below: {} learning trips, γ = {}, Q flat {}–{} Hz, zero from {} Hz (`pcsim beyond{}`).\n",
        base.catenary.spans,
        trips,
        ilc.trips,
        ilc.learning_gain,
        ilc.low_cut_hz,
        ilc.pass_hz,
        ilc.stop_hz,
        if quick { " --quick" } else { "" }
    );
    let _ = writeln!(
        md,
        "## Delay sweep (the ilc column: held-out runs, learned in bands around the run's speed)\n\nThe ILC's held-out run is ok in {} of {} delay cases{}. Where it is ok it beats the other controller in {beaten} of {} (case, controller) pairs{}.\n",
        results.len() - ilc_not_ok.len(),
        results.len(),
        if ilc_not_ok.is_empty() {
            String::new()
        } else {
            format!(
                "; not ok (σ not a valid measurement): {}",
                ilc_not_ok.join(", ")
            )
        },
        beaten + not_beaten.len(),
        if not_beaten.is_empty() {
            String::new()
        } else {
            format!("; not in: {}", not_beaten.join(", "))
        }
    );
    for mode in ["sensor", "actuator", "both"] {
        let _ = writeln!(md, "## σ (20 Hz, N) vs {mode} delay\n");
        let _ = write!(md, "| delay ms |");
        for c in CONTROLLERS {
            let _ = write!(md, " {c} |");
        }
        let _ = write!(md, "\n|---|");
        for _ in CONTROLLERS {
            let _ = write!(md, "---|");
        }
        let _ = writeln!(md);
        for &d in &delays {
            let _ = write!(md, "| {d} |");
            for c in CONTROLLERS {
                let r = all
                    .iter()
                    .find(|r| r.mode == mode && r.delay_ms == d && r.controller == c);
                let cell = match r {
                    Some(r) if r.status == "ok" && r.loss_pct == 0.0 => f3(r.sigma_n),
                    Some(r) if r.status == "ok" => {
                        format!("{} (loss {:.1} %)", f3(r.sigma_n), r.loss_pct)
                    }
                    Some(r) => r.status.clone(),
                    None => "-".into(),
                };
                let _ = write!(md, " {cell} |");
            }
            let _ = writeln!(md);
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md, "## Learning curve at 20 + 20 ms: learning-trip figures, not held out\n\nOne map learned at the run's own speed and noise (the single-map setting with the earlier settings: γ 0.5, Q with a 16–19 Hz notch); the last row replays the best learning trip's map on the same trip, so it is a learning-trip figure.\n\n| trip | σ N | reduction % | max torque N m | safeguard | best trip | next γ |\n|---|---|---|---|---|---|---|");
    for t in &lc.trips {
        if let Ok(o) = &t.run {
            let (a, b, g) = match &t.update {
                Some(u) => (
                    action_name(u.safeguard).to_string(),
                    u.best_trip.map_or("-".into(), |b| b.to_string()),
                    u.learning_gain.to_string(),
                ),
                None => ("measured".into(), String::new(), String::new()),
            };
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {a} | {b} | {g} |",
                t.trip,
                f3(o.stats.std_n),
                f3(100.0 * (1.0 - o.stats.std_n / none22.stats.std_n)),
                f3(o.torque_max_nm)
            );
        }
    }
    let _ = writeln!(md, "\n## Re-learned on each changed plant at 20 + 20 ms: learning-trip figures, not held out\n\nThe single-map setting learned afresh on each plant (the response of the nominal plant, no retuning); what re-learning recovers, not what a learned controller holds (that is the held-out table above).\n");
    let _ = writeln!(md, "| case | σ none N (loss %) | σ ilc N (loss %) | reduction % | max torque N m | trips to −50 % | max |Q(1 − γΔ)| | flagged bands Hz | safeguard |\n|---|---|---|---|---|---|---|---|---|");
    for r in &rob {
        let _ = writeln!(
            md,
            "| {} | {} ({}) | {} ({}) | {} | {} | {} | {} | {} | {} |",
            r.name,
            f3(r.none_sigma),
            f3(r.none_loss),
            f3(r.sigma),
            f3(r.loss),
            f3(100.0 * (1.0 - r.sigma / r.none_sigma)),
            f3(r.torque_max),
            r.trips_to_half.map_or("-".into(), |t| t.to_string()),
            f3(r.convergence),
            r.growing,
            r.safeguard
        );
    }
    write(&out.join("summary.md"), &md)?;
    eprintln!("beyond: wrote {}", out.display());
    println!("{held_md}");
    Ok(())
}

/// Other units of the pantograph type among the held-out conditions (the fleet view).
const HELDOUT_FLEET_UNITS: usize = 3;

/// The nominal scenario of the held-out study: `base` with the named controller (trip learning
/// in speed bands), 20 ms sensor + 20 ms actuator delay, sensor noise 0.5 N and `trips` learning
/// trips per band.
fn heldout_base(base: &Scenario, trips: u32) -> Scenario {
    let mut s = with_delays(base, 20.0, 20.0);
    s.control.controller = ControllerKind::Repetitive;
    s.control.ilc.learning = pcs_sim::scenario::RepetitiveLearning::Trips;
    s.control.ilc.trips = trips;
    s.control.sensor_noise_n = 0.5;
    s
}

/// The conditions of `--quick`: the speeds 190, 200 and 210 km/h, the speed varying within the
/// trip (195 → 205 km/h), the support-height errors, k_eq × 1.1 and the first fleet unit.
fn quick_conditions(all: Vec<heldout::Condition>) -> Vec<heldout::Condition> {
    let keep = |n: &str| {
        n == "speed 190 km/h"
            || n == "speed 200 km/h"
            || n == "speed 210 km/h"
            || n.starts_with("speed 195 → 205")
            || n.starts_with("support-height")
            || n == "k_eq ×1.1"
            || n.starts_with("fleet unit 1:")
    };
    all.into_iter().filter(|c| keep(&c.name)).collect()
}

/// `heldout.csv`: one row per held-out condition.
pub fn heldout_csv(h: &heldout::HeldoutStudy) -> String {
    let mut out = io::csv_line(&[
        "condition",
        "noise_seed",
        "sigma_none_n",
        "contact_loss_none_pct",
        "sigma_n",
        "change_pct",
        "contact_loss_pct",
        "torque_max_nm",
        "verdict",
        "meets_goal",
        "not_worse_than_none",
        "sigma_relearned_n",
        "relearned_change_pct",
        "error",
    ]);
    for r in &h.rows {
        out.push_str(&io::csv_line(&[
            r.condition.name.clone(),
            r.noise_seed.to_string(),
            f3(r.sigma_none_n),
            f3(r.contact_loss_none_pct),
            f3(r.sigma_n),
            f3(r.change_pct),
            f3(r.contact_loss_pct),
            f3(r.torque_max_nm),
            r.verdict.name().to_string(),
            r.meets_goal().to_string(),
            r.not_worse().to_string(),
            f3(r.sigma_relearned_n),
            f3(r.relearned_change_pct),
            r.error.clone().unwrap_or_default(),
        ]));
    }
    out
}

/// The held-out section of the summary (and of the terminal output): the goal, the table, the
/// learning trips beside it.
fn heldout_markdown(h: &heldout::HeldoutStudy, hb: &Scenario, quick: bool) -> String {
    let mut md = String::new();
    let n = h.rows.len();
    let met = h.rows.iter().filter(|r| r.meets_goal()).count();
    let worse: Vec<&str> = h
        .rows
        .iter()
        .filter(|r| !r.not_worse())
        .map(|r| r.condition.name.as_str())
        .collect();
    let not_ok: Vec<String> = h
        .rows
        .iter()
        .filter(|r| r.verdict != pcs_sim::verdict::Verdict::Ok)
        .map(|r| format!("{} ({})", r.condition.name, r.verdict.name()))
        .collect();
    let bands = h.learned.maps.speeds_kmh();
    let _ = writeln!(
        md,
        "## Held-out trips: the headline\n\nThe named controller (trip learning in speed bands) learned once on the nominal line (multibody pantograph, 20 ms sensor + 20 ms actuator delay, torque limit {} N m, sensor noise {} N): {} learning trips in {} bands at {} km/h, {} trips per band. Every trip below is one it never learned from, with its own sensor-noise seed{}.\n",
        hb.control.torque_limit_nm.unwrap_or(f64::INFINITY),
        hb.control.sensor_noise_n,
        h.learned.trips.len(),
        bands.len(),
        bands.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(", "),
        hb.control.ilc.trips,
        if quick {
            "; --quick: 7 of the 17 conditions, no re-learned column"
        } else {
            ""
        }
    );
    let _ = writeln!(
        md,
        "**Goal (σ reduced by at least {} %, no loss of contact, verdict ok): met on {met} of {n} held-out trips.** {}{}\n",
        heldout::GOAL_REDUCTION_PCT,
        if worse.is_empty() {
            "No held-out trip is worse than no control. ".to_string()
        } else {
            format!("Worse than no control: {}. ", worse.join(", "))
        },
        if not_ok.is_empty() {
            String::new()
        } else {
            format!(
                "Not ok (their σ is not a valid measurement): {}.",
                not_ok.join(", ")
            )
        }
    );
    let _ = writeln!(md, "| held-out trip | σ none N | σ N | change % | loss % | max torque N m | verdict | goal | σ re-learned on it N (change %) |\n|---|---|---|---|---|---|---|---|---|");
    for r in &h.rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} ({}) |",
            r.condition.name,
            f3(r.sigma_none_n),
            f3(r.sigma_n),
            f3(r.change_pct),
            f3(r.contact_loss_pct),
            f3(r.torque_max_nm),
            r.verdict.name(),
            if r.meets_goal() { "met" } else { "missed" },
            f3(r.sigma_relearned_n),
            f3(r.relearned_change_pct)
        );
    }
    let _ = writeln!(
        md,
        "\nThe learning trips beside it (σ of the simulated force; the safeguard judged each trip by the measured force): per band, the first trip (no map) and the best learning trip.\n\n| band km/h | first trip σ N | best learning trip σ N | worst learning trip / first trip |\n|---|---|---|---|"
    );
    for (b, (v, best, first)) in h.learned.best_per_band().iter().enumerate() {
        let worst = h
            .learned
            .worst_against_no_control(b)
            .map_or(f64::NAN, |w| w.0);
        let _ = writeln!(
            md,
            "| {v} | {} | {} | {} |",
            f3(*first),
            f3(*best),
            f3(worst)
        );
    }
    let _ = writeln!(md);
    md
}

/// One robustness case.
#[derive(Debug, Clone, Default)]
struct RobRow {
    name: String,
    none_sigma: f64,
    none_loss: f64,
    sigma: f64,
    loss: f64,
    torque_max: f64,
    /// First trip whose σ is at most half the uncontrolled σ.
    trips_to_half: Option<usize>,
    /// max over f of |Q(1 − γ P_case/P_nominal)| from the case's own measured response (NaN in
    /// quick mode).
    convergence: f64,
    /// Bands flagged as growing at the last update.
    growing: String,
    /// What the safeguard did (rejections, best trip, final gain).
    safeguard: String,
    per_trip: Vec<(f64, f64)>,
    status: String,
}

impl RobRow {
    fn failed(name: &str, m: String) -> Self {
        RobRow {
            name: name.to_string(),
            none_sigma: f64::NAN,
            none_loss: f64::NAN,
            sigma: f64::NAN,
            loss: f64::NAN,
            torque_max: f64::NAN,
            convergence: f64::NAN,
            status: m,
            ..RobRow::default()
        }
    }
}

fn robustness(
    args: &BeyondArgs,
    base: &Scenario,
    ilc: &IlcSettings,
) -> Result<Vec<RobRow>, CliError> {
    let c = base.catenary_values();
    let keq = c.k_eq_n_per_m;
    let kc = base.contact.stiffness_n_per_m;
    let mut cases: Vec<(String, Vec<(&str, String)>)> = vec![("nominal".into(), vec![])];
    for f in [0.8, 1.2] {
        cases.push((
            format!("k_eq ×{f}"),
            vec![("catenary.k_eq_n_per_m", (keq * f).to_string())],
        ));
        cases.push((
            format!("kc ×{f}"),
            vec![("contact.stiffness_n_per_m", (kc * f).to_string())],
        ));
    }
    for v in [160.0, 250.0] {
        cases.push((
            format!("{v} km/h"),
            vec![("train.speed_kmh", v.to_string())],
        ));
    }
    for sp in [c.span_m - 0.5, c.span_m + 0.5] {
        cases.push((
            format!("span {sp} m"),
            vec![("catenary.span_m", sp.to_string())],
        ));
    }
    for n in [1.0, 5.0] {
        cases.push((
            format!("sensor noise {n} N"),
            vec![("control.sensor_noise_n", n.to_string())],
        ));
    }
    if args.quick {
        cases.truncate(5);
    }
    let limit = base.control.torque_limit_nm.unwrap_or(200.0).to_string();
    let quick = args.quick;
    let mut rows: Vec<RobRow> = cases
        .par_iter()
        .map(|(name, sets)| {
            let mut v: Vec<(&str, String)> = vec![
                ("control.torque_limit_nm", limit.clone()),
                ("control.sensor_delay_ms", "20".into()),
                ("control.actuator_delay_ms", "20".into()),
            ];
            v.extend(sets.iter().cloned());
            guarded(name, || match scenario(&v) {
                Ok(s) => one_robust(name, s, ilc, quick),
                Err(e) => RobRow::failed(name, e.to_string()),
            })
        })
        .collect();
    // Second plant: the lumped dsa250 with the force on its lower frame, masses ±20 %, with its
    // own response curve measured once on its nominal masses.
    let lumped = |f: f64| -> Result<Scenario, CliError> {
        let mut s = scenario(&[
            ("control.torque_limit_nm", limit.clone()),
            ("control.sensor_delay_ms", "20".into()),
            ("control.actuator_delay_ms", "20".into()),
        ])?;
        s.pantograph.preset = PantographPreset::Dsa250;
        s.control.acts_on = ActsOn::LowerFrame;
        if f != 1.0 {
            let m = s.lumped_values().map(|l| l.masses_kg).unwrap_or_default();
            s.pantograph.masses_kg = Some(m.iter().map(|x| x * f).collect());
        }
        Ok(s)
    };
    let nominal = lumped(1.0)?;
    let cat = build::catenary(&nominal)?;
    let resp = tuning::frequency_response(&nominal, cat, &response_freqs(), 20.0)?;
    let mut ilc_l = ilc.clone();
    ilc_l.response = resp;
    let factors: &[f64] = if args.quick { &[1.0] } else { &[1.0, 0.8, 1.2] };
    let lrows: Vec<RobRow> = factors
        .par_iter()
        .map(|&f| {
            let name = if f == 1.0 {
                "dsa250 lumped (lower frame)".to_string()
            } else {
                format!("dsa250 masses ×{f}")
            };
            match lumped(f) {
                Ok(s) => guarded(&name, || one_robust(&name, s, &ilc_l, quick)),
                Err(e) => RobRow::failed(&name, e.to_string()),
            }
        })
        .collect();
    rows.extend(lrows);
    Ok(rows)
}

/// Runs a robustness case, turning a panic of the model code into a row that says so instead of
/// aborting the whole command.
fn guarded(name: &str, f: impl FnOnce() -> RobRow) -> RobRow {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .unwrap_or_else(|_| RobRow::failed(name, "panic in the model code (see stderr)".into()))
}

/// The predicted convergence factor `max_f |Q(f) (1 − γ P_case(f)/P_model(f))|` over the
/// identified frequencies.
fn convergence_factor(ilc: &IlcSettings, case: &[pcs_control::repetitive::ResponsePoint]) -> f64 {
    let mut p = pcs_control::ilc::IlcParams::default_for(1e-3, 0.0, 1.0, 0.0, 0.0);
    p.low_cut_hz = ilc.low_cut_hz;
    p.pass_hz = ilc.pass_hz;
    p.stop_hz = ilc.stop_hz;
    p.notches_hz = ilc.notches_hz.clone();
    p.response = ilc.response.clone();
    let mut worst = 0.0f64;
    for c in case {
        let q = p.q(c.freq_hz);
        if q == 0.0 {
            continue;
        }
        let (ir, ii) = p.inverse_response(c.freq_hz);
        let ph = c.phase_deg.to_radians();
        let (pr, pi) = (c.gain_n_per_nm * ph.cos(), c.gain_n_per_nm * ph.sin());
        // Δ = P_case / P_model = P_case · (1/P_model).
        let (dr, di) = (pr * ir - pi * ii, pr * ii + pi * ir);
        let g = ilc.learning_gain;
        worst = worst.max(q * (1.0 - g * dr).hypot(g * di));
    }
    worst
}

fn one_robust(name: &str, s: Scenario, ilc: &IlcSettings, quick: bool) -> RobRow {
    let fail = |m: String| RobRow::failed(name, m);
    let cat = match build::catenary(&s) {
        Ok(c) => c,
        Err(e) => return fail(e.to_string()),
    };
    let none = match run::run_on(&s, cat.clone(), Recording::Minimal) {
        Ok(n) => n,
        Err(e) => return fail(e.to_string()),
    };
    let convergence = if quick {
        f64::NAN
    } else {
        match tuning::frequency_response(&s, cat.clone(), &response_freqs(), 20.0) {
            Ok(r) => convergence_factor(ilc, &r),
            Err(_) => f64::NAN,
        }
    };
    let o = match tuning::run_ilc(&s, cat, ilc, Recording::Minimal) {
        Ok(o) => o,
        Err(e) => return fail(e.to_string()),
    };
    let per_trip: Vec<(f64, f64)> = o
        .trips
        .iter()
        .map(|t| match &t.run {
            Ok(r) => (r.stats.std_n, r.stats.contact_loss_pct),
            Err(_) => (f64::NAN, f64::NAN),
        })
        .collect();
    let trips_to_half = per_trip
        .iter()
        .position(|(sg, loss)| *sg <= 0.5 * none.stats.std_n && *loss == 0.0);
    let growing = o
        .trips
        .iter()
        .rev()
        .find_map(|t| t.update.as_ref())
        .map(|u| {
            let j = |v: &[f64]| {
                v.iter()
                    .map(|b| b.to_string())
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            match (u.growing_bands.is_empty(), u.guarded_bands.is_empty()) {
                (true, true) => String::new(),
                (false, true) => format!("growing {}", j(&u.growing_bands)),
                (true, false) => format!("guarded {}", j(&u.guarded_bands)),
                (false, false) => format!(
                    "growing {}; guarded {}",
                    j(&u.growing_bands),
                    j(&u.guarded_bands)
                ),
            }
        })
        .unwrap_or_default();
    let safeguard = safeguard_summary(&o.trips);
    RobRow {
        name: name.to_string(),
        safeguard,
        none_sigma: none.stats.std_n,
        none_loss: none.stats.contact_loss_pct,
        sigma: o.measured.stats.std_n,
        loss: o.measured.stats.contact_loss_pct,
        torque_max: o.measured.torque_max_nm,
        trips_to_half,
        convergence,
        growing,
        per_trip,
        status: o.measured.verdict().name().into(),
    }
}

/// The name of a safeguard action in the CSV files and the summary.
fn action_name(a: pcs_control::ilc::SafeguardAction) -> &'static str {
    use pcs_control::ilc::SafeguardAction as A;
    match a {
        A::Off => "off",
        A::Best => "best",
        A::Accepted => "accepted",
        A::Rejected => "rejected",
        A::Frozen => "frozen",
    }
}

/// What the safeguard did over the learning trips: the rejected trips, the best trip (whose map
/// the measured trip plays) and the last gain.
fn safeguard_summary(trips: &[tuning::IlcTrip]) -> String {
    use pcs_control::ilc::SafeguardAction as A;
    let ups: Vec<_> = trips.iter().filter_map(|t| t.update.as_ref()).collect();
    let Some(last) = ups.last() else {
        return String::new();
    };
    if last.safeguard == A::Off {
        return "off".into();
    }
    let rejected: Vec<String> = ups
        .iter()
        .filter(|u| matches!(u.safeguard, A::Rejected | A::Frozen))
        .map(|u| u.trip.to_string())
        .collect();
    format!(
        "best trip {}; rejected {}; γ {}{}",
        last.best_trip.map_or("-".into(), |b| b.to_string()),
        if rejected.is_empty() {
            "none".into()
        } else {
            rejected.join(" ")
        },
        last.learning_gain,
        if last.safeguard == A::Frozen {
            " (frozen)"
        } else {
            ""
        }
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use pcs_control::line_maps::LineMaps;
    use pcs_sim::heldout::{Condition, HeldoutRow, HeldoutStudy};
    use pcs_sim::learn::LearnedMaps;
    use pcs_sim::verdict::Verdict;

    fn row(name: &str, none: f64, sigma: f64, verdict: Verdict, error: Option<&str>) -> HeldoutRow {
        HeldoutRow {
            condition: Condition {
                name: name.into(),
                sets: vec![],
            },
            noise_seed: 1042,
            sigma_none_n: none,
            contact_loss_none_pct: 0.0,
            sigma_n: sigma,
            change_pct: 100.0 * (sigma / none - 1.0),
            contact_loss_pct: if sigma.is_finite() { 0.0 } else { f64::NAN },
            torque_max_nm: 150.0,
            verdict,
            sigma_relearned_n: f64::NAN,
            relearned_change_pct: f64::NAN,
            error: error.map(String::from),
        }
    }

    #[test]
    fn heldout_csv_has_the_columns_and_says_each_verdict() {
        let maps = LineMaps::try_new(0.0, 1.0, vec![199.0, 201.0], vec![vec![0.0; 3]; 2]).unwrap();
        let study = HeldoutStudy {
            learned: Arc::new(LearnedMaps {
                maps: Arc::new(maps),
                trips: vec![],
            }),
            rows: vec![
                row("speed 190 km/h", 8.0, 2.0, Verdict::Ok, None),
                row("k_eq ×1.1", 8.0, 5.0, Verdict::Ok, None),
                row("wear 0.5 mm", 8.0, 2.0, Verdict::Growing, None),
                row(
                    "speed 195 → 205 km/h, varying",
                    8.0,
                    f64::NAN,
                    Verdict::Diverged,
                    Some("stopped at 400 m, x"),
                ),
            ],
        };
        let csv = heldout_csv(&study);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "condition,noise_seed,sigma_none_n,contact_loss_none_pct,sigma_n,change_pct,contact_loss_pct,torque_max_nm,verdict,meets_goal,not_worse_than_none,sigma_relearned_n,relearned_change_pct,error"
        );
        assert_eq!(lines.len(), 5);
        assert_eq!(
            lines[1],
            "speed 190 km/h,1042,8.000,0.000,2.000,-75.000,0.000,150.000,ok,true,true,nan,nan,"
        );
        // −37.5 %: not the goal, but not worse than no control.
        assert!(
            lines[2].ends_with(",ok,false,true,nan,nan,"),
            "{}",
            lines[2]
        );
        // A σ that is not a valid measurement never meets the goal.
        assert!(lines[3].contains(",growing,false,"), "{}", lines[3]);
        // A failed trip: NaN figures, its verdict, its message quoted (it holds a comma).
        assert_eq!(
            lines[4],
            "\"speed 195 → 205 km/h, varying\",1042,8.000,0.000,nan,nan,nan,150.000,diverged,false,false,nan,nan,\"stopped at 400 m, x\""
        );
    }
}
