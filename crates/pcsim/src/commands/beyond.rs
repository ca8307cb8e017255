//! `pcsim beyond`: beyond the paper. Runs the experiments of `pcs_sim::beyond` (the fair
//! baselines — the paper's controllers and a PID tuned per delay —, the online
//! position-indexed repetitive controller and the trip-to-trip ILC, the named controller beyond
//! the paper, its held-out trips and its robustness cases on the default paper plant and line
//! with a torque limit) and writes CSV tables, SVG figures and a Markdown summary. See
//! `docs/beyond.md`.
//!
//! Files in `--out`: `heldout.csv` (the headline: held-out trips), `heldout_learning_trips.csv`,
//! `line_maps.csv` (the maps learned for it), `response.csv` (the plant's torque → force response used by the
//! controllers), `sigma_vs_delay.csv`, `tuned_pid.csv`, `robustness.csv`,
//! `robustness_trips.csv`, `learning_curve.csv`, `traces_20_20.csv`,
//! `sigma_{sensor,actuator,both}.svg`, `traces_20_20.svg`, `learning_curve.svg`, `summary.md`.

use crate::common::CliError;
use crate::io;
use crate::report::listed;
use anyhow::Context;
use pcs_sim::beyond::{self, action_name, Beyond, CONTENDERS};
use pcs_sim::heldout;
use pcs_sim::scenario::Scenario;
use pcs_sim::study::DelayMode;
use pcs_sim::verdict::Verdict;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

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
    /// Runs of the Nelder–Mead PID search per delay case, 1 to 1000 [default: 40; with --quick
    /// 16, which it does not take].
    #[arg(long = "pid-budget")]
    pub pid_budget: Option<usize>,
}

/// The most runs of the PID search per delay case `--pid-budget` takes (25 times the default).
const MAX_PID_BUDGET: usize = 1000;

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

/// Writes a CSV table through the quoting writer: `header` (the column names joined by commas),
/// then `rows`.
fn write_table(path: &Path, header: &str, rows: Vec<Vec<String>>) -> Result<(), CliError> {
    let header: Vec<&str> = header.split(',').collect();
    io::write_csv_records(path, &header, rows)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Stops the delay sweep's cases not yet started on Ctrl-C (the running ones finish).
struct StopOnCtrlC;

impl pcs_sim::grid::JobObserver<beyond::DelayCase> for StopOnCtrlC {
    fn stop_requested(&self) -> bool {
        crate::signal::interrupted()
    }
}

/// The error of a `pcsim beyond` stopped by Ctrl-C after `done` (exit code 130).
fn interrupted(out: &Path, done: &str) -> CliError {
    CliError::Interrupted(format!(
        "stopped by Ctrl-C {done}; the files of the finished steps are in {} (summary.md is written last, so it is absent)",
        out.display()
    ))
}

/// Runs `pcsim beyond`. Ctrl-C stops it after the running step (in the delay sweep, after its
/// running cases), with the files of the finished steps written and exit code 130.
pub fn beyond(args: &BeyondArgs) -> Result<(), CliError> {
    let out = &args.out;
    match (args.pid_budget, args.quick) {
        (Some(n), _) if n == 0 || n > MAX_PID_BUDGET => {
            return Err(CliError::Input(format!(
                "--pid-budget = {n} is out of range: must be 1 to {MAX_PID_BUDGET} runs of the \
                 PID search per delay case"
            )))
        }
        (Some(n), true) => {
            return Err(CliError::Input(format!(
                "--pid-budget = {n} is not used with --quick (which searches with 16 runs): \
                 leave one of them out"
            )))
        }
        _ => {}
    }
    let t = args.torque_limit_nm;
    if !(t.is_finite() && t > 0.0 && t <= 1e6) {
        return Err(CliError::Input(format!(
            "--torque-limit-nm = {t} is out of range: must be finite, > 0 and <= 1e6 N m \
             (as control.torque_limit_nm)"
        )));
    }
    if let Some(n) = args.trips.filter(|&n| n > 1000) {
        return Err(CliError::Input(format!(
            "--trips = {n} is out of range: must be an integer in 0..=1000 (as \
             control.ilc.trips)"
        )));
    }
    io::ensure_dir(out).with_context(|| format!("creating {}", out.display()))?;
    crate::signal::install();
    let quick = args.quick;
    let limit = args.torque_limit_nm.to_string();

    // 1. The plant's response, once, on the nominal plant (no delay).
    let plan = Beyond::new(beyond::BeyondOptions {
        quick,
        torque_limit_nm: args.torque_limit_nm,
        trips: args.trips,
        pid_budget: args
            .pid_budget
            .unwrap_or(beyond::BeyondOptions::default().pid_budget),
    })?;
    let (base, cat, ilc, trips) = (&plan.base, &plan.catenary, &plan.ilc, plan.trips);
    let resp = plan.response();
    write_table(
        &out.join("response.csv"),
        "freq_hz,gain_n_per_nm,phase_deg",
        resp.iter()
            .map(|p| {
                vec![
                    p.freq_hz.to_string(),
                    format!("{:.6}", p.gain_n_per_nm),
                    format!("{:.3}", p.phase_deg),
                ]
            })
            .collect(),
    )?;
    eprintln!(
        "beyond: plant response measured at {} frequencies",
        resp.len()
    );

    // 1b. The headline: held-out trips with maps learned once on the nominal line.
    let hb = plan.heldout_base();
    let conds = plan.heldout_conditions();
    eprintln!(
        "beyond: held-out study, {} conditions{}",
        conds.len(),
        if quick {
            " (quick: a subset, no re-learned column)"
        } else {
            ", with the re-learned column"
        }
    );
    let held = plan.heldout(&conds)?;
    write(&out.join("heldout.csv"), &heldout_csv(&held))?;
    write(
        &out.join("heldout_learning_trips.csv"),
        &held.learned.trips_csv(),
    )?;
    write(&out.join("line_maps.csv"), &held.learned.maps.to_csv())?;
    let held_md = heldout_markdown(&held, &hb, quick);
    if crate::signal::interrupted() {
        return Err(interrupted(out, "after the held-out study"));
    }

    // 2. Delay cases, on the default line.
    let delays = plan.delays_ms();
    eprintln!(
        "beyond: {} delay cases, line of {} spans, PID budget {} runs per case, ILC {} learning trips per band (single-map figures: {})",
        plan.delay_cases().len(),
        base.catenary.spans,
        plan.pid_budget(),
        trips,
        ilc.trips
    );
    let results = plan.delay_sweep(&StopOnCtrlC);
    let total = results.len();
    let results: Vec<beyond::DelayCase> = results.into_iter().flatten().collect();
    if results.len() < total {
        // A table with cases missing would pass for the sweep: nothing of it is written.
        return Err(interrupted(
            out,
            &format!(
                "in the delay sweep after {} of its {total} cases (its tables are not written)",
                results.len()
            ),
        ));
    }
    let mut rows = Vec::new();
    let mut trows = Vec::new();
    for case in &results {
        let none = case.rows[0].sigma_n;
        for r in &case.rows {
            rows.push(vec![
                r.mode.name().to_string(),
                r.delay_ms.to_string(),
                r.contender.name().to_string(),
                f3(r.sigma_n),
                f3(100.0 * (r.sigma_n / none - 1.0)),
                f3(r.loss_pct),
                f3(r.torque_max_nm),
                r.verdict.name().to_string(),
            ]);
        }
        let g = case.tuned.gains;
        trows.push(vec![
            case.mode.name().to_string(),
            case.delay_ms.to_string(),
            format!("{:.6}", g.kp),
            format!("{:.6}", g.ki),
            format!("{:.7}", g.kd),
            f3(case.tuned.sigma_n),
            case.tuned.evaluations.to_string(),
        ]);
    }
    write_table(
        &out.join("sigma_vs_delay.csv"),
        "mode,delay_ms,controller,sigma_20hz_n,change_vs_none_pct,contact_loss_pct,torque_max_nm,verdict",
        rows,
    )?;
    write_table(
        &out.join("tuned_pid.csv"),
        "mode,delay_ms,kp_nm_per_n,ki_nm_per_n_s,kd_nm_s_per_n,sigma_n,runs",
        trows,
    )?;
    let all: Vec<&beyond::SigmaRow> = results.iter().flat_map(|r| r.rows.iter()).collect();
    for mode in DelayMode::MODES {
        let curves = CONTENDERS
            .iter()
            .map(|&c| {
                let pts = all
                    .iter()
                    .filter(|r| r.mode == mode && r.contender == c)
                    .map(|r| {
                        let v = if r.verdict.is_ok() {
                            crate::figures::no_value(Some(r.sigma_n), "no σ")
                        } else {
                            Err(r.verdict.name().to_string())
                        };
                        (r.delay_ms, v)
                    })
                    .collect();
                (c.name().to_string(), pts)
            })
            .collect();
        let none_sigma = all
            .iter()
            .find(|r| r.mode == mode && r.contender == CONTENDERS[0] && r.verdict.is_ok())
            .map(|r| r.sigma_n);
        let both = mode == DelayMode::Both;
        let svg = crate::figures::beyond::sigma_vs_delay(
            &format!(
                "σ of the 20 Hz contact force against the {} (torque limit {limit} N m)",
                if both {
                    "delay of the sensor and of the actuator".to_string()
                } else {
                    format!("{} delay", mode.name())
                }
            ),
            if both {
                "delay of the sensor and of the actuator, each (ms)"
            } else {
                "delay (ms)"
            },
            curves,
            none_sigma,
        );
        write(&out.join(format!("sigma_{}.svg", mode.name())), &svg)?;
    }
    let cmp = beyond::ilc_comparison(&results);
    eprintln!("beyond: delay sweep done");
    if crate::signal::interrupted() {
        return Err(interrupted(out, "after the delay sweep"));
    }

    // 3. Traces and learning curve at 20 + 20 ms.
    let s22 = plan.headline_scenario();
    let traces = plan.traces(&results);
    let (w0, w1) = s22.stats_window_m();
    let mut curves: Vec<(String, crate::figures::beyond::TraceCurve)> = Vec::new();
    let mut tr_rows = Vec::new();
    for (c, r) in &traces {
        let c = c.name();
        // A run that did not complete has no trace: a legend entry with its verdict.
        if let Err(e) = r {
            curves.push((
                c.to_string(),
                Err(beyond::verdict_of_error(e).name().to_string()),
            ));
        }
        if let Ok(o) = r {
            let t = &o.trace;
            let mut pts = Vec::new();
            for i in 0..t
                .pantograph
                .position_m
                .len()
                .min(t.pantograph.contact_force_filtered_n.len())
            {
                let x = t.pantograph.position_m[i];
                if x >= w0 && x < w0 + 0.25 * (w1 - w0) {
                    pts.push((x, t.pantograph.contact_force_filtered_n[i]));
                    tr_rows.push(vec![
                        c.to_string(),
                        format!("{x:.4}"),
                        format!("{:.4}", t.pantograph.contact_force_filtered_n[i]),
                        format!(
                            "{:.4}",
                            t.pantograph
                                .control_torque_nm
                                .get(i)
                                .copied()
                                .unwrap_or(f64::NAN)
                        ),
                    ]);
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
        Some(crate::figures::line_marks(cat, (w0, w1))),
    );
    write(&out.join("traces_20_20.svg"), &svg)?;
    write_table(
        &out.join("traces_20_20.csv"),
        "controller,position_m,force_20hz_n,torque_nm",
        tr_rows,
    )?;
    let curve = plan.learning_curve()?;
    let (lc, none22) = (&curve.outcome, &curve.none);
    let mut lc_rows = Vec::new();
    let mut lc_pts = Vec::new();
    for t in &lc.trips {
        let (sg, loss, tq) = match &t.run {
            Ok(o) => (o.stats.std_n, o.stats.contact_loss_pct, o.torque_max_nm),
            Err(_) => (f64::NAN, f64::NAN, f64::NAN),
        };
        let update = match &t.update {
            Some(u) => [
                f3(u.error_rms_n),
                f3(u.map_max_nm),
                u.growing_bands
                    .iter()
                    .map(|b| b.to_string())
                    .collect::<Vec<_>>()
                    .join(" "),
                action_name(u.safeguard).to_string(),
                u.best_trip.map_or("-".into(), |b| b.to_string()),
                u.learning_gain.to_string(),
            ],
            None => [
                String::new(),
                String::new(),
                String::new(),
                "measured".into(),
                String::new(),
                String::new(),
            ],
        };
        let mut row = vec![
            t.trip.to_string(),
            f3(sg),
            f3(100.0 * (1.0 - sg / none22.stats.std_n)),
            f3(loss),
            f3(tq),
        ];
        row.extend(update);
        lc_rows.push(row);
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
    write_table(
        &out.join("learning_curve.csv"),
        "trip,sigma_20hz_n,reduction_pct,contact_loss_pct,torque_max_nm,recorded_error_rms_n,map_max_nm,growing_bands_hz,safeguard,best_trip,next_gain",
        lc_rows,
    )?;
    let svg = crate::figures::beyond::learning_curve(
        "ILC learning curve at 20 ms + 20 ms delay: σ of the statistics window per trip",
        lc_pts,
        none22.stats.std_n,
    );
    write(&out.join("learning_curve.svg"), &svg)?;
    eprintln!("beyond: traces and learning curve done");
    if crate::signal::interrupted() {
        return Err(interrupted(out, "after the traces and the learning curve"));
    }

    // 4. Robustness at 20 + 20 ms, without retuning (the response curve of the nominal plant).
    let rob = plan.robustness()?;
    let mut rrows = Vec::new();
    let mut rtrows = Vec::new();
    for r in &rob {
        rrows.push(vec![
            r.name.clone(),
            f3(r.none_sigma),
            f3(r.none_loss),
            f3(r.sigma),
            f3(100.0 * (1.0 - r.sigma / r.none_sigma)),
            f3(r.loss),
            f3(r.torque_max),
            r.trips_to_half.map_or("-".into(), |t| t.to_string()),
            f3(r.convergence),
            r.growing.clone(),
            r.safeguard.clone(),
            r.status.clone(),
        ]);
        for (j, (sg, loss)) in r.per_trip.iter().enumerate() {
            rtrows.push(vec![r.name.clone(), j.to_string(), f3(*sg), f3(*loss)]);
        }
    }
    write_table(
        &out.join("robustness.csv"),
        "case,sigma_none_n,contact_loss_none_pct,sigma_ilc_n,reduction_pct,contact_loss_ilc_pct,torque_max_nm,trips_to_50pct,max_convergence_factor,bands_hz,safeguard,status",
        rrows,
    )?;
    write_table(
        &out.join("robustness_trips.csv"),
        "case,trip,sigma_20hz_n,contact_loss_pct",
        rtrows,
    )?;
    if crate::signal::interrupted() {
        return Err(interrupted(out, "after the robustness cases"));
    }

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
    let not_beaten: Vec<String> = cmp
        .not_beaten
        .iter()
        .map(|(m, d, c)| format!("{} {d} ms {}", m.name(), c.name()))
        .collect();
    let ilc_not_ok: Vec<String> = cmp
        .ilc_not_ok
        .iter()
        .map(|(m, d, v)| format!("{} {d} ms ({})", m.name(), v.name()))
        .collect();
    let _ = writeln!(
        md,
        "## Delay sweep (the ilc column: held-out runs, learned in bands around the run's speed)\n\nThe ILC's held-out run is ok in {} of {} delay cases{}. Where it is ok it beats the other controller in {} of {} (case, controller) pairs{}.\n",
        results.len() - ilc_not_ok.len(),
        results.len(),
        listed("; not ok (σ not a valid measurement): ", &ilc_not_ok, ""),
        cmp.beaten,
        cmp.beaten + not_beaten.len(),
        listed("; not in: ", &not_beaten, "")
    );
    for mode in DelayMode::MODES {
        let _ = writeln!(md, "## σ (20 Hz, N) vs {} delay\n", mode.name());
        let _ = write!(md, "| delay ms |");
        for c in CONTENDERS {
            let _ = write!(md, " {} |", c.name());
        }
        let _ = write!(md, "\n|---|");
        for _ in CONTENDERS {
            let _ = write!(md, "---|");
        }
        let _ = writeln!(md);
        for &d in &delays {
            let _ = write!(md, "| {d} |");
            for c in CONTENDERS {
                let r = all
                    .iter()
                    .find(|r| r.mode == mode && r.delay_ms == d && r.contender == c);
                let cell = match r {
                    Some(r) if r.verdict.is_ok() && r.loss_pct == 0.0 => f3(r.sigma_n),
                    Some(r) if r.verdict.is_ok() => {
                        format!("{} (loss {:.1} %)", f3(r.sigma_n), r.loss_pct)
                    }
                    Some(r) => r.verdict.name().to_string(),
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
    let list = |v: &[f64]| {
        v.iter()
            .map(|v| format!("{v}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let ramps = match h.learned.maps.ramps() {
        Some(r) => {
            let dir = |name: &str, m: Option<&pcs_control::line_maps::LineMaps>| {
                m.map(|m| format!("; {name} from {} km/h", list(m.speeds_kmh())))
                    .unwrap_or_default()
            };
            format!(
                " Beside them, bands learned on speed ramps at ±{} m/s² from the start of the line to its end, labelled by their start speeds{}{}, played on the trips whose speed varies at least half as fast.",
                r.accel_m_s2(),
                dir("rising", r.rising()),
                dir("falling", r.falling())
            )
        }
        None => String::new(),
    };
    let _ = writeln!(
        md,
        "## Held-out trips: the headline\n\nThe named controller (trip learning in speed bands) learned once on the nominal line (multibody pantograph, 20 ms sensor + 20 ms actuator delay, torque limit {} N m, sensor noise {} N): {} learning trips in all, in {} constant-speed bands at {} km/h, {} trips per band.{ramps} Every trip below is one it never learned from, with its own sensor-noise seed{}.\n",
        hb.control.torque_limit_nm.unwrap_or(f64::INFINITY),
        hb.control.sensor_noise_n,
        h.learned.trips.len(),
        bands.len(),
        list(bands),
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
        listed(
            "Not ok (their σ is not a valid measurement): ",
            &not_ok,
            "."
        )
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
    // The ramp bands: their trips' band numbers start at 1000 (rising) and 2000 (falling).
    if let Some(r) = h.learned.maps.ramps() {
        for (name, offset, m) in [
            ("rising", pcs_sim::learn::RISING_BAND_OFFSET, r.rising()),
            ("falling", pcs_sim::learn::FALLING_BAND_OFFSET, r.falling()),
        ] {
            let Some(m) = m else { continue };
            for (k, v) in m.speeds_kmh().iter().enumerate() {
                let trips: Vec<&pcs_sim::learn::LearningTrip> =
                    h.learned.band_trips(offset + k).collect();
                let first = trips.first().map_or(f64::NAN, |t| t.sigma_n);
                let best = trips
                    .iter()
                    .rev()
                    .find_map(|t| t.update.as_ref().and_then(|u| u.best_trip))
                    .and_then(|j| trips.get(j))
                    .map_or(first, |t| t.sigma_n);
                let worst = h
                    .learned
                    .worst_against_no_control(offset + k)
                    .map_or(f64::NAN, |w| w.0);
                let _ = writeln!(
                    md,
                    "| {name} ramp from {v} | {} | {} | {} |",
                    f3(first),
                    f3(best),
                    f3(worst)
                );
            }
        }
    }
    let _ = writeln!(md);
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use pcs_control::line_maps::LineMaps;
    use pcs_sim::heldout::{Condition, HeldoutRow, HeldoutStudy};
    use pcs_sim::learn::LearnedMaps;
    use pcs_sim::verdict::Verdict;
    use std::sync::Arc;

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
