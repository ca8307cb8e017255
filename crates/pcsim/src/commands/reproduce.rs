//! `pcsim reproduce`: the paper's whole study in one command (issue 7).
//!
//! Runs [`pcs_sim::study`] on the paper's plant, then writes under `--out DIR`:
//! `figures/fig01.svg … fig15.svg`, `figures/figS1.svg` (identified DMC step responses),
//! `figures/figS2.svg` (sensitivity |S(jω)|, when a claim fails), `tables/table1…4.{csv,md}`,
//! `results.csv`, `claims.json`, `report.html` and `report.md`. With `--readme PATH` it rewrites
//! the block between `<!-- headline:start -->` and `<!-- headline:end -->` of that file and
//! writes the headline figure (Fig. 8) to `docs/figures/headline.svg` next to it. The file
//! formats and the claim criteria are in `docs/reproduce.md`.

use crate::cli::CliError;
use crate::io::{self, format_float, FloatFormat, OutputDir};
use crate::report::{Block, Report, Table};
use crate::svg::{BarChart, BarSeries, LegendPos, LinePlot, Panel, Series, Style, SurfacePlot};
use anyhow::Context;
use pcs_control::fuzzy::{format_rule_table, Defuzz, FuzzyScheduler, MembershipKind, RuleBase};
use pcs_sim::run::{self, Models, Recording};
use pcs_sim::scenario::{ActsOn, ControllerKind, PantographPreset, Scenario};
use pcs_sim::study::{self, CaseResult, Claim, DelayMode, Sigma, Study, HEADLINE_DELAY_MS};
use pcs_sim::tuning;
use rayon::prelude::*;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Start marker of the README headline block.
pub const HEADLINE_START: &str = "<!-- headline:start -->";
/// End marker of the README headline block.
pub const HEADLINE_END: &str = "<!-- headline:end -->";

/// Options of `pcsim reproduce`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReproduceArgs {
    /// Output directory.
    #[arg(long, default_value = "out/reproduce")]
    pub out: PathBuf,
    /// Coarser delay grid (0, 10, 20, 30 ms) for CI.
    #[arg(long)]
    pub quick: bool,
    /// Worker threads (results are identical whatever the number).
    #[arg(long, default_value_t = default_jobs())]
    pub jobs: usize,
    /// Rewrite the headline block of this Markdown file (e.g. README.md) and write the headline
    /// figure to docs/figures/headline.svg next to it.
    #[arg(long)]
    pub readme: Option<PathBuf>,
}

fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The label of a controller in figures and tables.
fn label(k: ControllerKind) -> &'static str {
    match k {
        ControllerKind::None => "no control",
        ControllerKind::Pid => "PID",
        ControllerKind::FuzzyPid => "fuzzy PID",
        ControllerKind::ImprovedFuzzyPid => "improved fuzzy PID",
        ControllerKind::Dmc => "DMC",
        ControllerKind::DmcFuzzyPid => "DMC-Fuzzy-PID",
        ControllerKind::Repetitive => "repetitive",
    }
}

/// The controlled columns of the tables and findings: the paper's four, then the repetitive
/// controller (beyond the paper; not used by any claim).
const CONTROLLED: [ControllerKind; 5] = [
    ControllerKind::Pid,
    ControllerKind::FuzzyPid,
    ControllerKind::ImprovedFuzzyPid,
    ControllerKind::DmcFuzzyPid,
    ControllerKind::Repetitive,
];

fn fmt3(v: f64) -> String {
    format!("{v:.3}")
}

fn sigma_cell(s: Sigma) -> String {
    match s {
        Sigma::Value(v) => fmt3(v),
        Sigma::Unstable => "unstable".into(),
        Sigma::Missing => "".into(),
    }
}

fn change_cell(st: &Study, s: Sigma) -> String {
    match s {
        Sigma::Value(v) => format!("{:+.2}", st.change_pct(v)),
        Sigma::Unstable => "unstable".into(),
        Sigma::Missing => "".into(),
    }
}

/// Splits `text` at the headline markers: (before, after), the markers excluded.
pub fn split_headline(text: &str) -> Option<(&str, &str)> {
    let i = text.find(HEADLINE_START)?;
    let j = text[i..].find(HEADLINE_END)? + i;
    Some((&text[..i], &text[j + HEADLINE_END.len()..]))
}

/// Runs the study and writes every output (see the module docs).
pub fn reproduce(args: &ReproduceArgs) -> Result<(), CliError> {
    let t0 = Instant::now();
    let readme_text = match &args.readme {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| CliError::Input(format!("--readme {}: {e}", p.display())))?;
            if split_headline(&text).is_none() {
                return Err(CliError::Input(format!(
                    "--readme {}: the file has no `{HEADLINE_START}` … `{HEADLINE_END}` block to rewrite; add the two lines where the headline table should go",
                    p.display()
                )));
            }
            Some(text)
        }
        None => None,
    };
    let mut base = study::base_scenario();
    // The repetitive column is the trip-to-trip ILC, the named controller of issue 8.
    base.control.ilc.learning = pcs_sim::scenario::RepetitiveLearning::Trips;
    let delays: &[f64] = if args.quick {
        &study::QUICK_DELAYS_MS
    } else {
        &study::FULL_DELAYS_MS
    };
    let tty = std::io::stderr().is_terminal();
    let progress = move |done: usize, total: usize| {
        if tty {
            let w = 30;
            let filled = done * w / total.max(1);
            let mut e = std::io::stderr().lock();
            let _ = write!(
                e,
                "\rreproduce [{}{}] {done}/{total} runs",
                "#".repeat(filled),
                " ".repeat(w - filled)
            );
            if done == total {
                let _ = writeln!(e);
            }
        }
    };
    let st = study::run_study(&base, delays, args.jobs, &progress)?;
    let claims = st.claims();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.max(1))
        .build()
        .map_err(|e| CliError::Other(anyhow::anyhow!("thread pool: {e}")))?;
    let t_extra = Instant::now();
    // Independent extras on the same pool, side by side.
    let (exploration, long) = pool.install(|| rayon::join(|| exploration(&st), || long_line(&st)));
    let (exploration, long) = (exploration?, long?);
    let sensitivity = if claims.iter().any(|c| !c.holds) {
        Some(sensitivity_figure(&base)?)
    } else {
        None
    };
    let extra_s = t_extra.elapsed().as_secs_f64();

    let out =
        OutputDir::new(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let figs = figures(&st, sensitivity);
    for (id, svg, _) in &figs {
        out.write(format!("figures/{id}.svg"), svg.as_bytes())
            .with_context(|| format!("writing figures/{id}.svg"))?;
    }
    let tables = tables(&st);
    for (name, t, _) in &tables {
        let md = match name.as_str() {
            "table1" => table1_markdown(),
            _ => t.to_markdown(),
        };
        out.write(format!("tables/{name}.csv"), t.to_csv().as_bytes())?;
        out.write(format!("tables/{name}.md"), md.as_bytes())?;
    }
    io::write_csv_records(
        &out.path("results.csv")?,
        &RESULTS_HEADER,
        results_rows(&st),
    )
    .context("writing results.csv")?;
    out.write_json("claims.json", &claims)
        .context("writing claims.json")?;
    let elapsed = t0.elapsed().as_secs_f64();
    let rep = report(
        &st,
        &claims,
        &figs,
        &tables,
        &exploration,
        &long,
        args,
        elapsed,
        extra_s,
    );
    out.write("report.html", rep.to_html().as_bytes())?;
    out.write("report.md", rep.to_markdown("figures").as_bytes())?;

    if let (Some(p), Some(text)) = (&args.readme, readme_text) {
        write_readme(p, &text, &st, &claims, &figs)?;
    }
    let held = claims.iter().filter(|c| c.holds).count();
    let total = t0.elapsed().as_secs_f64();
    println!(
        "pcsim reproduce: {} runs ({} grid), {} catenary modes built in {:.3} s, runs {:.3} s (sum of time loops {:.3} s on {} threads), exploration + long line + sensitivity {extra_s:.3} s; {held}/10 claims hold",
        st.results.len(),
        if args.quick { "quick" } else { "full" },
        st.modes,
        st.catenary_wall_s,
        st.runs_wall_s,
        study::loop_wall_s(&st.results),
        args.jobs
    );
    for c in &claims {
        println!(
            "  {:<4}{:<6}{}",
            c.id,
            if c.holds { "holds" } else { "fails" },
            c.measured
        );
    }
    println!("  wrote {}", args.out.display());
    println!("total wall time {total:.2} s");
    Ok(())
}

/// Columns of `results.csv`.
pub const RESULTS_HEADER: [&str; 12] = [
    "controller",
    "delay_mode",
    "sensor_delay_ms",
    "actuator_delay_ms",
    "mean_n",
    "std_n",
    "std_raw_n",
    "change_pct",
    "contact_loss_pct",
    "torque_rms_nm",
    "stable",
    "reason",
];

fn results_rows(st: &Study) -> Vec<Vec<String>> {
    let f = |v: f64| format_float(v, FloatFormat::RoundTrip);
    st.grid()
        .map(|r| {
            let c = &r.case;
            let (mean, std, raw, ch, loss, tq) = match &r.run {
                Some(o) => (
                    o.stats.mean_n,
                    o.stats.std_n,
                    o.stats.std_raw_n,
                    st.change_pct(o.stats.std_n),
                    o.stats.contact_loss_pct,
                    o.torque_rms_nm,
                ),
                None => (f64::NAN, f64::NAN, f64::NAN, f64::NAN, f64::NAN, f64::NAN),
            };
            vec![
                c.controller.name().to_string(),
                c.mode.name().to_string(),
                f(c.sensor_delay_ms()),
                f(c.actuator_delay_ms()),
                f(mean),
                f(std),
                f(raw),
                f(ch),
                f(loss),
                f(tq),
                r.stable().to_string(),
                r.reason.clone().unwrap_or_default(),
            ]
        })
        .collect()
}

// ---------------------------------------------------------------- figures

/// The x stretch drawn in the time-domain figures: four spans from the start of the window, m.
fn trace_window(st: &Study) -> (f64, f64) {
    let (w0, _) = st.base.stats_window_m();
    let span = st.base.catenary_values().span_m;
    (w0, w0 + 4.0 * span)
}

fn trace_series(name: &str, r: Option<&CaseResult>, x: (f64, f64), torque: bool) -> Series {
    match r.and_then(|r| r.run.as_ref()) {
        Some(o) if !o.trace.contact_force_filtered_n.is_empty() => {
            let t = &o.trace;
            let y = if torque {
                &t.control_torque_nm
            } else {
                &t.contact_force_filtered_n
            };
            let pts = t
                .position_m
                .iter()
                .zip(y)
                .filter(|(p, _)| **p >= x.0 && **p <= x.1)
                .map(|(p, v)| (*p, *v))
                .collect();
            Series::new(name, pts)
        }
        _ => Series::new(format!("{name}: unstable (diverged)"), Vec::new()),
    }
}

fn force_plot(title: &str, st: &Study, lines: &[(String, Option<&CaseResult>)]) -> String {
    let x = trace_window(st);
    let mut p = LinePlot::new(title, "position x (m)", "contact force Fc, 20 Hz (N)")
        .size(820.0, 420.0)
        .x_range(x.0, x.1)
        .hline(st.base.target_force_n(), "f0");
    for (i, (name, r)) in lines.iter().enumerate() {
        let mut s = trace_series(name, *r, x, false);
        if i == 0 {
            s = s.color("#777777").dashed();
        }
        p = p.series(s);
    }
    p.render()
}

fn none(st: &Study) -> Option<&CaseResult> {
    st.uncontrolled()
}

fn unstable_list(st: &Study, pts: &[(ControllerKind, DelayMode, f64)]) -> String {
    let v: Vec<String> = pts
        .iter()
        .filter(|(k, m, d)| st.sigma(*k, *m, *d) == Sigma::Unstable)
        .map(|(k, m, d)| format!("{} {} {d} ms", label(*k), m.name()))
        .collect();
    if v.is_empty() {
        String::new()
    } else {
        format!(" Unstable (run diverged, no curve): {}.", v.join(", "))
    }
}

/// Fig. 8: PID σ against delay in the three modes, with the uncontrolled σ.
fn fig08(st: &Study) -> String {
    let mut p = LinePlot::new(
        "Fig. 8: σ of the contact force with PID (and repetitive) against the delay",
        "delay (ms)",
        "σ of Fc, 20 Hz (N)",
    )
    .size(720.0, 420.0);
    let all: Vec<f64> = std::iter::once(0.0)
        .chain(st.delays_ms.iter().copied())
        .collect();
    for m in DelayMode::MODES {
        let pts = all
            .iter()
            .map(|&d| {
                (
                    d,
                    st.sigma(ControllerKind::Pid, m, d)
                        .value()
                        .unwrap_or(f64::NAN),
                )
            })
            .collect();
        p = p
            .series(Series::new(format!("PID, {} delay", m.name()), pts).style(Style::LineMarkers));
    }
    // Beyond the paper: the repetitive controller's σ in the same modes (dashed).
    for m in DelayMode::MODES {
        let pts = all
            .iter()
            .map(|&d| {
                (
                    d,
                    st.sigma(ControllerKind::Repetitive, m, d)
                        .value()
                        .unwrap_or(f64::NAN),
                )
            })
            .collect();
        p = p.series(
            Series::new(format!("repetitive, {} delay", m.name()), pts)
                .style(Style::LineMarkers)
                .dashed(),
        );
    }
    if let Some(s0) = none(st).and_then(|r| r.std_n()) {
        p = p.hline(s0, format!("no control {s0:.2} N"));
    }
    p.render()
}

fn bar_chart(title: &str, st: &Study, ks: &[ControllerKind], mode: DelayMode, d: f64) -> String {
    let cats: Vec<String> = ks.iter().map(|k| label(*k).to_string()).collect();
    let vals = ks
        .iter()
        .map(|k| st.sigma(*k, mode, d).value().unwrap_or(f64::NAN))
        .collect();
    let mut b = BarChart::new(title, "σ of Fc, 20 Hz (N)", cats).series(BarSeries::new("σ", vals));
    if let Some(s0) = none(st).and_then(|r| r.std_n()) {
        b = b.hline(s0, format!("no control {s0:.2} N"));
    }
    b.render()
}

fn surface(rules: RuleBase, title: &str) -> String {
    let sch = FuzzyScheduler::new(rules, MembershipKind::LiuJinkun, Defuzz::Centroid101);
    let n = 31;
    let pts = sch.surface(0, n);
    let axis: Vec<f64> = (0..n).map(|j| pts[j].1).collect();
    let z: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| pts[i * n + j].2).collect())
        .collect();
    SurfacePlot::new(title, axis.clone(), axis, z)
        .labels("E", "EC", "ΔKp")
        .z_range(-3.0, 3.0)
        .render()
}

fn fig15(st: &Study) -> String {
    let at = |mode, d| {
        st.get(ControllerKind::DmcFuzzyPid, mode, d)
            .and_then(|r| r.run.as_ref())
    };
    // At 20 + 20 ms if that run survived; otherwise the gains of the 0 ms run, said in the title.
    let (r, title) = match at(DelayMode::Both, HEADLINE_DELAY_MS) {
        Some(o) => (
            Some(o),
            "Fig. 15: gains of DMC-Fuzzy-PID at 20 ms + 20 ms delay".to_string(),
        ),
        None => (
            at(DelayMode::None, 0.0),
            "Fig. 15: gains of DMC-Fuzzy-PID without delay (the 20 ms + 20 ms run diverged)"
                .to_string(),
        ),
    };
    let mut p = LinePlot::new(title, "time t (s)", "Kp (N m/N), Ki (N m/(N s))").size(820.0, 480.0);
    let mut lower = Panel::new("Kd (N m s/N)");
    match r {
        Some(o) if !o.trace.gains.is_empty() => {
            let t = &o.trace.time_s;
            let g = &o.trace.gains;
            let col = |k: usize| -> Vec<f64> { g.iter().map(|x| x[k]).collect() };
            p = p
                .series(Series::from_xy("Kp", t, &col(0)))
                .series(Series::from_xy("Ki", t, &col(1)));
            lower = lower.series(Series::from_xy("Kd", t, &col(2)).color("#009E73"));
        }
        _ => {
            p = p.series(Series::new(
                "DMC-Fuzzy-PID: unstable (diverged)",
                Vec::new(),
            ));
        }
    }
    p.lower_panel(lower).render()
}

fn fig_s1(st: &Study) -> String {
    let svgs: Vec<String> = st
        .step_responses
        .iter()
        .map(|(_, _, _, sr)| crate::cli::step_response_svg(sr))
        .collect();
    crate::svg::side_by_side(&svgs)
}

/// The sensitivity |S(jω)| of the paper's PID on the paper's plant at 0, 10 and 20 ms total
/// delay, at a support and at mid-span (from `pcs_sim::analysis`).
fn sensitivity_figure(base: &Scenario) -> Result<String, CliError> {
    use pcs_sim::analysis::{analyze, AnalysisConfig, Position};
    let mut s = base.clone();
    s.control.controller = ControllerKind::Pid;
    let cfg = AnalysisConfig {
        positions: vec![Position::Support, Position::Mid],
        delays_ms: vec![0.0, 10.0, 20.0],
        points: 200,
        predict_sigma: false,
        simulate: false,
        ..AnalysisConfig::default()
    };
    let a = analyze(&s, &cfg)?;
    let mut p = LinePlot::new(
        "Fig. S2: sensitivity |S(jω)| of PID on the paper's plant (|S| > 1 amplifies)",
        "frequency f (Hz)",
        "|S| at a support",
    )
    .x_log()
    .y_log()
    .size(820.0, 520.0)
    .hline(1.0, "|S| = 1");
    let mut lower = Panel::new("|S| at mid-span").y_log().hline(1.0, "");
    for l in &a.loops {
        let name = format!("τ = {} ms", l.delay_ms);
        let series = Series::from_xy(name, &a.freq_hz, &l.s_mag);
        if l.position == 0 {
            p = p.series(series);
        } else {
            lower = lower.series(
                series.color(
                    crate::svg::PALETTE[a
                        .delays_ms
                        .iter()
                        .position(|d| *d == l.delay_ms)
                        .unwrap_or(0)
                        % 8],
                ),
            );
        }
    }
    let f = a.span_passing_hz;
    for h in 1..=3 {
        p = p.vline(
            h as f64 * f,
            if h == 1 {
                "v/s".to_string()
            } else {
                format!("{h}v/s")
            },
        );
    }
    Ok(p.lower_panel(lower).render())
}

/// Every figure as (id, svg, caption), in report order.
fn figures(st: &Study, sensitivity: Option<String>) -> Vec<(String, String, String)> {
    use ControllerKind as K;
    use DelayMode as M;
    let h = HEADLINE_DELAY_MS;
    let mut v: Vec<(String, String, String)> = Vec::new();
    let mut add = |id: &str, svg: String, cap: String| v.push((id.to_string(), svg, cap));
    add("fig01", crate::diagrams::fig01_delay_loop(), "Fig. 1: the delayed control loop (sensor delay τs, sampled controller with zero-order hold, actuator delay τa).".into());
    // The sketch's label "π-profile: …" reads as a `file:` URL to the external-reference
    // checkers (report::external_references, scripts/check-report.sh); the colon is written as
    // the XML character reference `&#58;`, which renders the same.
    let fig02 = crate::diagrams::fig02_model_sketch().replace("profile:", "profile&#58;");
    add("fig02", fig02, "Fig. 2: the coupled model: multibody pantograph, penalty contact, rigid catenary (modal beam on suspensions).".into());
    let pid0 = st.get(K::Pid, M::None, 0.0);
    add(
        "fig03",
        force_plot(
            "Fig. 3: contact force with and without PID (no delay)",
            st,
            &[("no control".into(), none(st)), ("PID".into(), pid0)],
        ),
        format!("Fig. 3: 20 Hz contact force over the first four spans of the statistics window, uncontrolled and with the paper's PID (Kp 3.7, Ki 7.5, Kd 0.0049), no delay.{}", unstable_list(st, &[(K::Pid, M::None, 0.0)])),
    );
    let x = trace_window(st);
    add(
        "fig04",
        LinePlot::new("Fig. 4: control torque of PID (no delay)", "position x (m)", "hinge torque u (N m)")
            .size(820.0, 380.0)
            .x_range(x.0, x.1)
            .legend(LegendPos::None)
            .series(trace_series("PID torque", pid0, x, true))
            .render(),
        "Fig. 4: torque the PID applies on the lower-arm hinge (positive raises the head), same stretch as Fig. 3.".into(),
    );
    for (id, m) in [
        ("fig05", M::Sensor),
        ("fig06", M::Actuator),
        ("fig07", M::Both),
    ] {
        let mut lines = vec![
            ("no control".to_string(), none(st)),
            ("PID 0 ms".to_string(), pid0),
        ];
        let mut pts = Vec::new();
        for d in study::FIGURE_DELAYS_MS {
            if st.delays_ms.contains(&d) {
                lines.push((format!("PID {d} ms"), st.get(K::Pid, m, d)));
                pts.push((K::Pid, m, d));
            }
        }
        let what = match m {
            M::Sensor => "sensor",
            M::Actuator => "actuator",
            _ => "sensor and actuator (each)",
        };
        add(
            id,
            force_plot(
                &format!("Fig. {}: PID with {what} delay", &id[4..]),
                st,
                &lines,
            ),
            format!(
                "Fig. {}: 20 Hz contact force with PID and a {what} delay of 10, 20, 30 ms.{}",
                &id[4..],
                unstable_list(st, &pts)
            ),
        );
    }
    let pid_pts: Vec<_> = DelayMode::MODES
        .iter()
        .flat_map(|&m| st.delays_ms.iter().map(move |&d| (K::Pid, m, d)))
        .collect();
    let rep_pts: Vec<_> = DelayMode::MODES
        .iter()
        .flat_map(|&m| st.delays_ms.iter().map(move |&d| (K::Repetitive, m, d)))
        .collect();
    add("fig08", fig08(st), format!("Fig. 8: σ of the 20 Hz contact force with PID against the delay, per delay mode; dashed: the repetitive controller (beyond the paper, not in the paper's figure); the line is the uncontrolled σ.{}{}", unstable_list(st, &pid_pts), unstable_list(st, &rep_pts)));
    add(
        "fig09",
        crate::svg::side_by_side(&[
            surface(RuleBase::traditional(), "(a) traditional ΔKp rules"),
            surface(RuleBase::improved(), "(b) improved ΔKp rules (Table 1)"),
        ]),
        "Fig. 9: ΔKp rule surfaces over E, EC ∈ [−3, 3] (Liu Jinkun membership functions, 101-point centroid); traditional (a) and the paper's improved base (b).".into(),
    );
    add(
        "fig10",
        force_plot(
            "Fig. 10: PID, fuzzy PID and improved fuzzy PID (no delay)",
            st,
            &[
                ("no control".into(), none(st)),
                ("PID".into(), pid0),
                ("fuzzy PID".into(), st.get(K::FuzzyPid, M::None, 0.0)),
                (
                    "improved fuzzy PID".into(),
                    st.get(K::ImprovedFuzzyPid, M::None, 0.0),
                ),
            ],
        ),
        "Fig. 10: 20 Hz contact force with the three PID variants, no delay.".into(),
    );
    let three = [K::Pid, K::FuzzyPid, K::ImprovedFuzzyPid];
    add(
        "fig11",
        bar_chart("Fig. 11: σ without delay", st, &three, M::None, 0.0),
        "Fig. 11: σ of the 20 Hz contact force without delay; the line is the uncontrolled σ."
            .into(),
    );
    add(
        "fig12",
        crate::svg::side_by_side(&[
            crate::diagrams::fig12_predicted_error(),
            crate::diagrams::fig12_dmc_plus_correction(),
        ]),
        "Fig. 12: DMC-Fuzzy-PID. Left: the default wiring used in this study (the fuzzy PID acts on the DMC-predicted error ỹ(k+d|k)); right: the alternative reading (DMC move plus a fuzzy-PID correction), see docs/control-dmc.md.".into(),
    );
    let fig13 = [K::Pid, K::ImprovedFuzzyPid, K::DmcFuzzyPid, K::Repetitive];
    let pts13: Vec<_> = fig13.iter().map(|&k| (k, M::Both, h)).collect();
    add(
        "fig13",
        force_plot(
            "Fig. 13: controllers at 20 ms sensor + 20 ms actuator delay",
            st,
            &[
                ("no control".into(), none(st)),
                ("PID".into(), st.get(K::Pid, M::Both, h)),
                (
                    "improved fuzzy PID".into(),
                    st.get(K::ImprovedFuzzyPid, M::Both, h),
                ),
                ("DMC-Fuzzy-PID".into(), st.get(K::DmcFuzzyPid, M::Both, h)),
                ("repetitive".into(), st.get(K::Repetitive, M::Both, h)),
            ],
        ),
        format!(
            "Fig. 13: 20 Hz contact force at 20 ms sensor + 20 ms actuator delay; the repetitive controller (beyond the paper) is added to the paper's three.{}",
            unstable_list(st, &pts13)
        ),
    );
    add("fig14", bar_chart("Fig. 14: σ at 20 ms + 20 ms delay", st, &fig13, M::Both, h), format!("Fig. 14: σ at 20 ms sensor + 20 ms actuator delay (n/a: unstable), with the repetitive controller (beyond the paper) added; the line is the uncontrolled σ.{}", unstable_list(st, &pts13)));
    add(
        "fig15",
        fig15(st),
        format!(
            "Fig. 15: Kp, Ki, Kd scheduled by DMC-Fuzzy-PID over the run at 20 ms + 20 ms, or without delay when that run diverged.{}",
            unstable_list(st, &[(K::DmcFuzzyPid, M::Both, h)])
        ),
    );
    add("figS1", fig_s1(st), "Fig. S1: identified DMC step-response models (contact force per N m of hinge-torque step; each step instant and their mean) without delay and at 20 ms + 20 ms; the first τ/Ts samples are zero.".into());
    if let Some(svg) = sensitivity {
        add("figS2", svg, "Fig. S2: sensitivity |S(jω)| of the paper's PID on the paper's plant (linearised at a support and at mid-span) for total delays of 0, 10, 20 ms. Where |S| > 1 feedback amplifies the force fluctuation; the marked span-passing frequency v/s and its harmonics carry most of it (pcs_sim::analysis, docs/analysis.md).".into());
    }
    v
}

// ---------------------------------------------------------------- tables

fn table1() -> Table {
    let terms = ["NB", "NM", "NS", "ZO", "PS", "PM", "PB"];
    let mut t = Table::new(
        ["rule_base", "output", "E"]
            .into_iter()
            .map(String::from)
            .chain(terms.iter().map(|x| format!("EC={x}"))),
    );
    for (name, rb) in [
        ("improved", RuleBase::improved()),
        ("traditional", RuleBase::traditional()),
    ] {
        for (k, out) in ["dKp", "dKi", "dKd"].iter().enumerate() {
            let tab = rb.table(k).copied().unwrap_or(rb.dkp);
            for (i, row) in tab.iter().enumerate() {
                let mut r = vec![name.to_string(), out.to_string(), terms[i].to_string()];
                r.extend(row.iter().map(|x| x.name().to_string()));
                t.push(r);
            }
        }
    }
    t
}

/// Table 1 in the paper's layout: cells ΔKp/ΔKi/ΔKd, improved then traditional.
fn table1_markdown() -> String {
    let terms = ["NB", "NM", "NS", "ZO", "PS", "PM", "PB"];
    let mut s = String::from("# Table 1: fuzzy rules, cells ΔKp/ΔKi/ΔKd (rows E, columns EC)\n\n");
    for (name, rb) in [
        (
            "Improved rule base (the paper's Table 1)",
            RuleBase::improved(),
        ),
        (
            "Traditional rule base (Liu Jinkun)",
            RuleBase::traditional(),
        ),
    ] {
        let mut t = Table::new(
            std::iter::once("E \\ EC".to_string()).chain(terms.iter().map(|x| x.to_string())),
        );
        for i in 0..7 {
            let mut r = vec![terms[i].to_string()];
            for j in 0..7 {
                r.push(format!(
                    "{}/{}/{}",
                    rb.dkp[i][j].name(),
                    rb.dki[i][j].name(),
                    rb.dkd[i][j].name()
                ));
            }
            t.push(r);
        }
        s.push_str(&format!("## {name}\n\n{}\n", t.to_markdown()));
        s.push_str(&format!(
            "One-line form: ΔKp `{}`; ΔKi `{}`; ΔKd `{}`\n\n",
            format_rule_table(&rb.dkp),
            format_rule_table(&rb.dki),
            format_rule_table(&rb.dkd)
        ));
    }
    s
}

fn delay_table(st: &Study, mode: DelayMode) -> Table {
    let mut header = vec!["delay (ms)".to_string(), "no control σ (N)".to_string()];
    for k in CONTROLLED {
        header.push(format!("{} σ (N)", label(k)));
        header.push(format!("{} change (%)", label(k)));
    }
    let mut t = Table::new(header);
    let s0 = st.sigma(ControllerKind::None, DelayMode::None, 0.0);
    for d in std::iter::once(0.0).chain(st.delays_ms.iter().copied()) {
        let mut r = vec![format!("{d}"), sigma_cell(s0)];
        for k in CONTROLLED {
            let s = st.sigma(k, mode, d);
            r.push(sigma_cell(s));
            r.push(change_cell(st, s));
        }
        t.push(r);
    }
    t
}

/// Tables as (file stem, table, caption).
fn tables(st: &Study) -> Vec<(String, Table, String)> {
    vec![
        ("table1".into(), table1(), "Table 1: rule tables of the improved base (the paper's Table 1) and the traditional base; rows E, columns EC.".into()),
        ("table2".into(), delay_table(st, DelayMode::Sensor), "Table 2: σ of the 20 Hz contact force against the sensor delay, and its change against no control.".into()),
        ("table3".into(), delay_table(st, DelayMode::Actuator), "Table 3: the same against the actuator delay.".into()),
        ("table4".into(), delay_table(st, DelayMode::Both), "Table 4: the same with the delay in both the sensor and the actuator (each).".into()),
    ]
}

// ---------------------------------------------------------------- exploration

/// Runs of the exploration section: the lumped DSA250 with the control force on the pan-head.
struct Exploration {
    rows: Vec<(ControllerKind, f64, Result<f64, String>)>,
}

fn exploration(st: &Study) -> Result<Exploration, CliError> {
    let mut base = st.base.clone();
    base.pantograph.preset = PantographPreset::Dsa250;
    base.control.acts_on = ActsOn::Head;
    let mut list = vec![(ControllerKind::None, 0.0)];
    for k in [
        ControllerKind::Pid,
        ControllerKind::ImprovedFuzzyPid,
        ControllerKind::DmcFuzzyPid,
    ] {
        list.push((k, 0.0));
        list.push((k, HEADLINE_DELAY_MS));
    }
    let rows = list
        .par_iter()
        .map(|&(k, d)| {
            let mut s = base.clone();
            s.control.controller = k;
            s.control.sensor_delay_ms = d;
            s.control.actuator_delay_ms = d;
            match run::run_on(&s, st.catenary.clone(), Recording::Minimal) {
                Ok(o) => Ok((k, d, Ok(o.stats.std_n))),
                Err(e) if e.is_numerical() => Ok((k, d, Err(e.to_string()))),
                Err(e) => Err(CliError::from(e)),
            }
        })
        .collect::<Result<Vec<_>, CliError>>()?;
    Ok(Exploration { rows })
}

// ---------------------------------------------------------------- beyond the paper

/// Learning passes of the long-line run (as `pcsim beyond`).
pub const LONG_LINE_PASSES: u32 = 5;

/// The repetitive controller on the line lengthened for learning (`tuning::with_learning_passes`,
/// [`LONG_LINE_PASSES`] × the LCM period before the same 24-span window), at
/// [`HEADLINE_DELAY_MS`] + [`HEADLINE_DELAY_MS`], with the study's frequency response.
struct LongLine {
    /// Spans of the long line.
    spans: u32,
    /// Start of the statistics window, m.
    window_start_m: f64,
    /// (σ in N, contact loss in %, largest torque in N m) of no control and of repetitive, or the
    /// reason a run failed.
    none: Result<(f64, f64, f64), String>,
    /// As `none`, for the repetitive controller.
    repetitive: Result<(f64, f64, f64), String>,
    /// Wall time (catenary and both runs), s.
    wall_s: f64,
}

fn long_line(st: &Study) -> Result<LongLine, CliError> {
    let t0 = Instant::now();
    let mut s = st.base.clone();
    s.control.sensor_delay_ms = HEADLINE_DELAY_MS;
    s.control.actuator_delay_ms = HEADLINE_DELAY_MS;
    let c = s.catenary_values();
    let period_m = tuning::lcm_m(c.span_m, c.joint_spacing_m);
    let mut long = tuning::with_learning_passes(&s, period_m, LONG_LINE_PASSES);
    // This run measures the online setting (learning within the run), which needs the long line.
    long.control.ilc.learning = pcs_sim::scenario::RepetitiveLearning::Online;
    long.validate()
        .map_err(|e| CliError::Input(e.to_string()))?;
    let cat = pcs_sim::build::catenary(&long)?;
    let models = Models {
        step_response: None,
        frequency_response: st.models.frequency_response.clone(),
    };
    let outs = [ControllerKind::None, ControllerKind::Repetitive]
        .par_iter()
        .map(|&k| {
            let mut sk = long.clone();
            sk.control.controller = k;
            match run::run_on_with_models(&sk, cat.clone(), Recording::Minimal, &models) {
                Ok(o) => Ok(Ok((
                    o.stats.std_n,
                    o.stats.contact_loss_pct,
                    o.torque_max_nm,
                ))),
                Err(e) if e.is_numerical() => Ok(Err(e.to_string())),
                Err(e) => Err(CliError::from(e)),
            }
        })
        .collect::<Result<Vec<_>, CliError>>()?;
    let mut it = outs.into_iter();
    let none = it.next().unwrap_or_else(|| Err("not run".into()));
    let repetitive = it.next().unwrap_or_else(|| Err("not run".into()));
    Ok(LongLine {
        spans: long.catenary.spans,
        window_start_m: long.stats_window_m().0,
        none,
        repetitive,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// The section "Beyond the paper: repetitive control" (numbers from this run only).
fn beyond_section(st: &Study, long: &LongLine) -> Vec<Block> {
    use ControllerKind as K;
    use DelayMode as M;
    let mut v = Vec::new();
    let s = &st.base;
    let (w0, _) = s.stats_window_m();
    let r = &s.control.repetitive;
    let c = s.catenary_values();
    let period = tuning::lcm_m(c.span_m, c.joint_spacing_m);
    v.push(Block::Paragraph(format!(
        "Not part of the paper and not used by any claim (issue 8, docs/beyond.md). The repetitive controller (control.controller = \"repetitive\", here with control.ilc.learning = \"trips\": trip-to-trip iterative learning control, pcs_control::ilc) holds a map of the torque along the whole line, indexed by the train's position, and plays it ahead of the actuator delay; after each of {} learning trips over the same line it updates the map offline from the whole recorded error (zero-phase: through the inverse of the plant's torque → force response, γ = {} per trip, Q flat {}–{} Hz, zero from {} Hz and over {:?} Hz, phase guard {}°, safeguard {}: a trip worse than the best by more than {} % or with more loss of contact is rejected, the best map restored and γ halved), then the measured run is made (with the safeguard: with the best learning trip's map). The response is identified once in this run ({} frequencies, up to {} Hz, sines of 20 N m; pcs_sim::build::repetitive_response). It is a column of Tables 2–4 and results.csv and a dashed curve in Fig. 8 and is added to Figs. 13–14, with the same plant, line, delays and (absent) torque limit as the paper's controllers.",
        s.control.ilc.trips, s.control.ilc.trip_gain, s.control.ilc.low_cut_hz, s.control.ilc.pass_hz, s.control.ilc.stop_hz, s.control.ilc.notches_hz, s.control.ilc.phase_guard_deg, if s.control.ilc.safeguard { "on" } else { "off" }, 100.0 * s.control.ilc.safeguard_tolerance,
        st.models.frequency_response.as_ref().map_or(0, |x| x.len()),
        st.models.frequency_response.as_ref().and_then(|x| x.last()).map_or(0.0, |p| p.freq_hz),
    )));
    let s0 = st.sigma(K::None, M::None, 0.0).value();
    let at = |m: M, d: f64| -> String {
        match st.sigma(K::Repetitive, m, d) {
            Sigma::Value(x) => format!("{x:.3} N ({:+.1} %)", st.change_pct(x)),
            Sigma::Unstable => "unstable".into(),
            Sigma::Missing => "not run".into(),
        }
    };
    let h = HEADLINE_DELAY_MS;
    v.push(Block::Paragraph(format!(
        "On the default line (window from {:.0} m after the start at {:.0} m; every learning trip runs the same line), measured here (uncontrolled σ {}): without delay {}, at {h} ms + {h} ms {}; over the whole grid its σ ranges {}. The delays are exact position shifts of the map, so its σ hardly depends on them.",
        w0 - s.train.start_m,
        s.train.start_m,
        s0.map_or("n/a".into(), |z| format!("{z:.3} N")),
        at(M::None, 0.0),
        at(M::Both, h),
        {
            let vals: Vec<f64> = st.grid().filter(|r| r.case.controller == K::Repetitive).filter_map(|r| r.std_n()).collect();
            let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if vals.is_empty() { "n/a (no completed run)".to_string() } else { format!("{lo:.3}–{hi:.3} N over {} completed runs", vals.len()) }
        }
    )));
    let cell = |r: &Result<(f64, f64, f64), String>| -> [String; 3] {
        match r {
            Ok((sd, loss, tq)) => [fmt3(*sd), format!("{loss:.2}"), format!("{tq:.1}")],
            Err(_) => ["unstable".into(), "".into(), "".into()],
        }
    };
    let mut t = Table::new([
        "controller",
        "σ (N)",
        "change (%)",
        "contact loss (%)",
        "largest torque (N m)",
    ]);
    let z = long.none.as_ref().ok().map(|x| x.0);
    for (name, r) in [
        ("no control", &long.none),
        // The caption says it is the online setting; tests/reproduce.rs looks for this row.
        ("repetitive", &long.repetitive),
    ] {
        let [a, b, c] = cell(r);
        let ch = match (r, z) {
            (Ok((x, _, _)), Some(z)) => format!("{:+.2}", 100.0 * (x - z) / z),
            _ => "".into(),
        };
        t.push([name.to_string(), a, ch, b, c]);
    }
    v.push(Block::Paragraph(format!(
        "The online setting (control.ilc.learning = \"online\": {} harmonics over one {period} m period, learning within the run up to {} Hz, γ = {} and λ = {} per pass) cannot learn on the default line, whose window begins less than one period after the start; on a lengthened line, measured in this run ({:.2} s): {} spans instead of {}, the train starts at {} m as usual and runs {LONG_LINE_PASSES} × {period} m before the same 24-span window (from {:.0} m; pcs_sim::tuning::with_learning_passes), at {h} ms sensor + {h} ms actuator delay, with the response identified on the default line and no torque limit.",
        r.harmonics, r.max_freq_hz, r.learning_gain, r.forgetting,
        long.wall_s, long.spans, c.spans, s.train.start_m, long.window_start_m
    )));
    v.push(Block::table(
        t,
        Some(&format!(
            "Online repetitive setting after {LONG_LINE_PASSES} learning passes on the lengthened line, {h} ms + {h} ms delay"
        )),
    ));
    v.push(Block::Paragraph("More in `pcsim beyond` and docs/beyond.md: every delay 0–30 ms in each mode against the paper's controllers and a PID tuned per delay, all with a 200 N m torque limit, robustness to k_eq, kc, speed, span and noise, and the learning curve over the passes.".into()));
    v
}

// ---------------------------------------------------------------- report

fn kv(k: &str, v: impl Into<String>) -> (String, String) {
    (k.to_string(), v.into())
}

#[allow(clippy::too_many_arguments)]
fn report(
    st: &Study,
    claims: &[Claim],
    figs: &[(String, String, String)],
    tables: &[(String, Table, String)],
    ex: &Exploration,
    long: &LongLine,
    args: &ReproduceArgs,
    elapsed_s: f64,
    extra_s: f64,
) -> Report {
    use ControllerKind as K;
    use DelayMode as M;
    let s = &st.base;
    let mut rep = Report::new("pcsim reproduce: active pantograph control under sensor and actuator delay (Qi et al., IAVSD 2021)");
    let fig = |id: &str| -> Block {
        let (i, svg, cap) = figs.iter().find(|f| f.0 == id).cloned().unwrap_or_default();
        Block::figure(&i, svg, cap)
    };
    let held = claims.iter().filter(|c| c.holds).count();

    // Summary
    {
        let sec = rep.section("Summary");
        sec.paragraph(format!(
            "The paper's study redone on a transparent model: {} controllers (none, PID, traditional and improved fuzzy PID, DMC-Fuzzy-PID) with delays of {} ms in the sensor, the actuator and both, plus a repetitive controller beyond the paper (its own section; not used by the claims), {} runs in all ({} grid). {held} of the paper's 10 claims hold on this plant; see \"Claims\" for each criterion and \"Findings\" for what the numbers say.",
            study::PAPER_CONTROLLERS.len(),
            std::iter::once(0.0).chain(st.delays_ms.iter().copied()).map(|d| format!("{d}")).collect::<Vec<_>>().join(", "),
            st.results.len(),
            if args.quick { "--quick" } else { "full" },
        ));
        sec.push(Block::Preformatted(format!(
            "cargo run --release -- reproduce{}   # this report; total wall time {elapsed_s:.2} s (catenary {:.3} s, study runs {:.3} s, exploration, long line and sensitivity {extra_s:.3} s) with --jobs {}",
            if args.quick { " --quick" } else { "" },
            st.catenary_wall_s,
            st.runs_wall_s,
            args.jobs
        )));
    }

    // Model
    {
        let cv = s.catenary_values();
        let mb = pcs_sim::build::multibody(s).ok();
        let mp = pcs_model::pantograph::multibody::MultibodyParams::default();
        let fz = pcs_control::fuzzy::FuzzyPidConfig::improved();
        let (w0, w1) = s.stats_window_m();
        let sec = rep.section("Model, parameters and sources");
        sec.paragraph("Every value below is the one this run used (read from the scenario and the model at run time). The paper gives no plant parameters; the sources are given per group.");
        sec.push(Block::Heading(format!(
            "Catenary: {} ({})",
            s.catenary.preset.name(),
            s.catenary.preset.source()
        )));
        sec.push(Block::KeyValue(vec![
            kv(
                "spans × span",
                format!(
                    "{} × {} m (line {:.1} m)",
                    cv.spans,
                    cv.span_m,
                    cv.length_m()
                ),
            ),
            kv("mass per length ρA", format!("{} kg/m", cv.rho_a_kg_per_m)),
            kv("bending stiffness EI", format!("{} N m²", cv.ei_n_m2)),
            kv(
                "suspension k_eq, m_eq",
                format!("{} N/m, {} kg", cv.k_eq_n_per_m, cv.m_eq_kg),
            ),
            kv(
                "busbar joints",
                format!("{} kg every {} m", cv.joint_mass_kg, cv.joint_spacing_m),
            ),
            kv(
                "Rayleigh damping α, β",
                format!("{} 1/s, {} s", cv.rayleigh_alpha_per_s, cv.rayleigh_beta_s),
            ),
            kv(
                "modes",
                format!(
                    "{} (all below {} Hz, {} elements per span)",
                    st.modes, s.solver.mode_cutoff_hz, s.solver.elements_per_span
                ),
            ),
        ]));
        sec.push(Block::Heading(
            "Pantograph: multibody frame (docs/multibody.md), torque on the lower-arm hinge".into(),
        ));
        let mut kvs = vec![
            kv(
                "arms L1, L2, lever c, push rod L3",
                format!(
                    "{} m, {} m, {} m, {} m",
                    mp.lower_arm_length_m,
                    mp.upper_arm_length_m,
                    mp.lever_length_m,
                    mp.push_rod_length_m
                ),
            ),
            kv(
                "pan-head (DSA250 m1, k1, c1)",
                format!(
                    "{} kg, {} N/m, {} N s/m",
                    mp.head_mass_kg, mp.head_stiffness_n_per_m, mp.head_damping_n_s_per_m
                ),
            ),
            kv(
                "hinge damper",
                format!(
                    "equivalent to {} N s/m at the head (DSA250 c3)",
                    mp.hinge_damping_at_head_n_s_per_m
                ),
            ),
        ];
        if let Some(m) = &mb {
            kvs.push(kv(
                "lever ∂y_head/∂θ at working height",
                format!("{:.4} m/rad", m.lever_m_per_rad()),
            ));
            kvs.push(kv(
                "equivalent frame mass",
                format!("{:.3} kg", m.equivalent_frame_mass_kg()),
            ));
            kvs.push(kv(
                "static air-spring torque",
                format!("{:.3} N m", m.static_torque_nm()),
            ));
            kvs.push(kv(
                "working lower-arm angle",
                format!("{:.2}°", m.working_angle_rad().to_degrees()),
            ));
        }
        sec.push(Block::KeyValue(kvs));
        sec.push(Block::Heading(
            "Contact, train, numerics, statistics".into(),
        ));
        sec.push(Block::KeyValue(vec![
            kv("contact (paper Eq. 3)", format!("k_c = {} N/m, c_c = {} N s/m", s.contact.stiffness_n_per_m, s.contact.damping_n_s_per_m)),
            kv("speed, target f0 = 70 + 0.00097 v²", format!("{} km/h, {:.1} N", s.train.speed_kmh, s.target_force_n())),
            kv("start position", format!("{} m", s.train.start_m)),
            kv("solver step dt", format!("{} s", s.dt_s())),
            kv("statistics window", format!("{w0:.1}–{w1:.1} m, 20 Hz low-pass (order {}, {})", s.stats.filter_order, if s.stats.zero_phase { "zero phase" } else { "causal" })),
            kv("controller sample time Ts", format!("{} ms; delays are shift registers of whole samples filled with the static state", s.control.sample_time_ms)),
            kv("PID (paper §3.2)", format!("Kp {}, Ki {}, Kd {} (N m per N)", s.control.kp, s.control.ki, s.control.kd)),
            kv("fuzzy PID (docs/control-pid-fuzzy.md)", format!("Ke {}, Kec {}, K_Δp {}, K_Δi {}, K_Δd {}", fz.ke, fz.kec, fz.k_dp, fz.k_di, fz.k_dd)),
            kv("DMC-Fuzzy-PID (docs/control-dmc.md)", format!("model from {} step instants over a span, N = {} samples; default horizons P = delay + 20, M = 5; wiring: predicted error", pcs_sim::identify::INSTANTS, pcs_sim::identify::DEFAULT_SAMPLES)),
        ]));
        sec.push(fig("fig01"));
        sec.push(fig("fig02"));
    }

    // Verification
    {
        let sec = rep.section("Verification (computed in this run)");
        let mut t = Table::new(["check", "expected", "measured", "result"]);
        let f0 = s.target_force_n();
        if let Some(o) = none(st).and_then(|r| r.run.as_ref()) {
            let d = o.stats.mean_n - f0;
            t.push([
                "uncontrolled mean contact force vs f0".to_string(),
                format!("≈ {f0:.1} N (static uplift f0; mean of a linear contact ≈ static force)"),
                format!("{:.3} N ({:+.3} %)", o.stats.mean_n, 100.0 * d / f0),
                if (d / f0).abs() < 0.01 {
                    "pass (within 1 %)".into()
                } else {
                    "fail (off by more than 1 %)".into()
                },
            ]);
        }
        match (
            none(st).and_then(|r| r.std_n()),
            st.zero_gain_pid().and_then(|r| r.std_n()),
        ) {
            (Some(a), Some(b)) => t.push([
                "PID with Kp = Ki = Kd = 0 vs no control".to_string(),
                "σ bit-identical".to_string(),
                format!("{a:.6} N vs {b:.6} N"),
                if a.to_bits() == b.to_bits() {
                    "pass".into()
                } else {
                    "fail".into()
                },
            ]),
            _ => t.push([
                "PID with zero gains".to_string(),
                "σ bit-identical".into(),
                "a run failed".into(),
                "fail".into(),
            ]),
        }
        match (
            st.sigma(K::Pid, M::Sensor, 10.0),
            st.sigma(K::Pid, M::Actuator, 10.0),
        ) {
            (Sigma::Value(a), Sigma::Value(b)) => t.push([
                "PID σ, 10 ms sensor-only vs 10 ms actuator-only".to_string(),
                "equal (time-invariant controller, see C10)".to_string(),
                format!("{a:.6} N vs {b:.6} N (difference {:.1e} N)", (a - b).abs()),
                if a.to_bits() == b.to_bits() {
                    "pass (bit-identical)".into()
                } else if (a - b).abs() <= 1e-9 * a.abs() {
                    "pass (within 1e-9)".into()
                } else {
                    "fail".into()
                },
            ]),
            (a, b) => t.push([
                "PID σ at 10 ms sensor vs actuator".to_string(),
                "equal".into(),
                format!("{} vs {}", sigma_cell(a), sigma_cell(b)),
                if a == b {
                    "pass (both unstable)".into()
                } else {
                    "fail or not run".into()
                },
            ]),
        }
        for (lab, sd, ad, sr) in &st.step_responses {
            let d = ((sd + ad) / s.control.sample_time_ms).round() as usize;
            let zeros = sr.mean.iter().take(d).all(|v| *v == 0.0);
            let next = sr.mean.get(d).copied().unwrap_or(0.0);
            t.push([
                format!("DMC step response ({lab}): first τ/Ts = {d} samples"),
                "exactly 0, then non-zero".to_string(),
                format!(
                    "{} zeros; a_(d+1) = {next:.3e} N per N m",
                    sr.mean.iter().take_while(|v| **v == 0.0).count()
                ),
                if zeros && next != 0.0 {
                    "pass".into()
                } else {
                    "fail".into()
                },
            ]);
        }
        sec.push(Block::table(t, Some("Run-time checks")));
        sec.paragraph("Test suites behind the model (run with `cargo test --release`): crates/pcs-control/tests (delay line, PID against hand-computed sequences, fuzzy test vectors, DMC on a known plant), crates/pcs-model/tests (catenary modes, multibody closure, energy, frequencies), crates/pcs-sim/tests (scenarios, closed loop, analysis), crates/pcsim/tests (SVG, report, this command). Docs: docs/multibody.md, docs/control-pid-fuzzy.md, docs/control-dmc.md, docs/statistics.md, docs/scenario.md, docs/reproduce.md.");
    }

    // Figures
    {
        let sec = rep.section("PID under delay (paper §3, Figs. 3–8)");
        for id in ["fig03", "fig04", "fig05", "fig06", "fig07", "fig08"] {
            sec.push(fig(id));
        }
    }
    {
        let sec = rep.section("Fuzzy PID (paper §4.1, Figs. 9–11, Table 1)");
        for id in ["fig09", "fig10", "fig11"] {
            sec.push(fig(id));
        }
    }
    {
        let sec = rep.section("DMC-Fuzzy-PID under delay (paper §4.2–4.3, Figs. 12–15)");
        for id in ["fig12", "fig13", "fig14", "fig15", "figS1"] {
            sec.push(fig(id));
        }
    }
    {
        let sec = rep.section("Tables");
        for (name, t, cap) in tables {
            if name == "table1" {
                let mut short = Table::new([
                    "rule base",
                    "output",
                    "rows E = NB … PB (columns EC = NB … PB)",
                ]);
                for (n, rb) in [
                    ("improved", RuleBase::improved()),
                    ("traditional", RuleBase::traditional()),
                ] {
                    for (k, o) in ["ΔKp", "ΔKi", "ΔKd"].iter().enumerate() {
                        short.push([
                            n.to_string(),
                            o.to_string(),
                            rb.table(k).map(format_rule_table).unwrap_or_default(),
                        ]);
                    }
                }
                sec.push(Block::table(short, Some(cap)));
            } else {
                sec.push(Block::table(t.clone(), Some(cap)));
            }
        }
    }
    {
        let sec = rep.section("Claims");
        let mut t = Table::new(["id", "claim", "paper", "measured", "holds"]);
        for c in claims {
            t.push([
                c.id.clone(),
                c.claim.clone(),
                c.paper.clone(),
                c.measured.clone(),
                if c.holds {
                    "holds".into()
                } else {
                    "fails".to_string()
                },
            ]);
        }
        sec.push(Block::table(
            t,
            Some("The paper's claims, evaluated on this study (claims.json)"),
        ));
        for c in claims {
            sec.paragraph(format!(
                "{} ({}): {}",
                c.id,
                if c.holds { "holds" } else { "fails" },
                c.why
            ));
        }
        if figs.iter().any(|f| f.0 == "figS2") {
            sec.paragraph("Why claims fail: Fig. S2 shows the sensitivity of the paper's PID on this plant. Where |S| exceeds 1 at the frequencies that carry the contact-force fluctuation (the span-passing frequency and its harmonics), feedback amplifies σ instead of reducing it, and each millisecond of delay adds phase lag that raises |S| further.");
            sec.push(fig("figS2"));
        }
    }
    {
        let sec = rep.section("Findings");
        for p in findings(st, claims) {
            sec.paragraph(p);
        }
    }
    {
        let sec = rep.section("Beyond the paper: repetitive control");
        for b in beyond_section(st, long) {
            sec.push(b);
        }
    }
    {
        let sec = rep.section("Exploration (not the paper's plant)");
        sec.paragraph("Not part of the reproduction and not used by any claim. The same controllers with the same gains on a different plant: the lumped three-mass DSA250 pantograph (pantograph.preset = dsa250) with the control acting as a force on the pan-head (control.acts_on = head, force = torque / lever, the multibody lever), on the same catenary. Range searched: this one configuration, at 0 ms and at 20 ms + 20 ms; nothing was tuned.");
        let s0 = ex
            .rows
            .iter()
            .find(|r| r.0 == K::None)
            .and_then(|r| r.2.as_ref().ok().copied());
        let mut t = Table::new(["controller", "delay", "σ (N)", "change (%)"]);
        for (k, d, r) in &ex.rows {
            t.push([
                label(*k).to_string(),
                if *d == 0.0 {
                    "none".to_string()
                } else {
                    format!("{d} ms + {d} ms")
                },
                match r {
                    Ok(v) => fmt3(*v),
                    Err(_) => "unstable".into(),
                },
                match (r, s0) {
                    (Ok(v), Some(z)) => format!("{:+.2}", 100.0 * (v - z) / z),
                    (Err(_), _) => "unstable".into(),
                    _ => "".into(),
                },
            ]);
        }
        sec.push(Block::table(
            t,
            Some("DSA250 lumped, control force on the head"),
        ));
        let pid0 = ex
            .rows
            .iter()
            .find(|r| r.0 == K::Pid && r.1 == 0.0)
            .and_then(|r| r.2.as_ref().ok().copied());
        if let (Some(z), Some(p)) = (s0, pid0) {
            sec.paragraph(format!(
                "Found: on this plant the paper's PID without delay {} σ from {z:.2} N to {p:.2} N ({:+.1} %), whereas with the paper's hinge torque on the multibody frame it {} ({}).",
                if p < z { "reduces" } else { "raises" },
                100.0 * (p - z) / z,
                match st.sigma(K::Pid, M::None, 0.0).value() { Some(v) if v < none(st).and_then(|r| r.std_n()).unwrap_or(f64::NAN) => "reduces it", _ => "raises it" },
                match (st.sigma(K::Pid, M::None, 0.0).value(), none(st).and_then(|r| r.std_n())) { (Some(v), Some(z0)) => format!("{z0:.2} N → {v:.2} N"), _ => "unstable".into() }
            ));
        }
    }
    {
        let sec = rep.section("Reproducing");
        sec.push(Block::Preformatted("cargo run --release -- reproduce            # full grid, writes out/reproduce\ncargo run --release -- reproduce --quick    # 0, 10, 20, 30 ms\nscripts/check-report.sh out/reproduce       # headless-Chromium check of report.html".into()));
        sec.paragraph("Files: figures/fig01–fig15.svg, figS1.svg (and figS2.svg when a claim fails), tables/table1–4.csv/.md, results.csv (every case), claims.json, report.html, report.md. Formats and criteria: docs/reproduce.md.");
    }
    rep
}

/// Sentences generated from the measured numbers only.
fn findings(st: &Study, claims: &[Claim]) -> Vec<String> {
    use DelayMode as M;
    let mut v = Vec::new();
    let Some(s0) = none(st).and_then(|r| r.std_n()) else {
        return vec!["The uncontrolled run diverged; no finding can be drawn.".into()];
    };
    let (mut red, mut rai) = (Vec::new(), Vec::new());
    for k in CONTROLLED {
        match st.sigma(k, M::None, 0.0) {
            Sigma::Value(x) if x < s0 => red.push(format!(
                "{} ({x:.2} N, {:+.1} %)",
                label(k),
                st.change_pct(x)
            )),
            Sigma::Value(x) => rai.push(format!(
                "{} ({x:.2} N, {:+.1} %)",
                label(k),
                st.change_pct(x)
            )),
            _ => rai.push(format!("{} (unstable)", label(k))),
        }
    }
    v.push(format!(
        "Without delay the uncontrolled σ is {s0:.2} N. Controllers that reduce it: {}. Controllers that raise it: {}.",
        if red.is_empty() { "none".into() } else { red.join(", ") },
        if rai.is_empty() { "none".into() } else { rai.join(", ") }
    ));
    for k in CONTROLLED {
        let parts: Vec<String> = DelayMode::MODES
            .iter()
            .map(|&m| {
                match st
                    .delays_ms
                    .iter()
                    .find(|&&d| st.sigma(k, m, d) == Sigma::Unstable)
                {
                    Some(d) => format!("{} from {d} ms", m.name()),
                    None => format!(
                        "{} stable up to {} ms",
                        m.name(),
                        st.delays_ms.last().copied().unwrap_or(0.0)
                    ),
                }
            })
            .collect();
        let best = st
            .delays_ms
            .iter()
            .flat_map(|&d| DelayMode::MODES.iter().map(move |&m| (m, d)))
            .filter_map(|(m, d)| st.sigma(k, m, d).value().map(|x| (x, m, d)))
            .filter(|(x, _, _)| *x < s0)
            .count();
        let any_unstable = DelayMode::MODES.iter().any(|&m| {
            st.delays_ms
                .iter()
                .any(|&d| st.sigma(k, m, d) == Sigma::Unstable)
        });
        let stability = if any_unstable {
            "the loop goes unstable"
        } else {
            "stable at every delay"
        };
        v.push(format!(
            "{}: {stability} ({}); it reduces σ below the uncontrolled value at {best} of {} delayed grid points.",
            label(k),
            parts.join("; "),
            3 * st.delays_ms.len()
        ));
    }
    let h = HEADLINE_DELAY_MS;
    let at: Vec<String> = CONTROLLED
        .iter()
        .map(|&k| match st.sigma(k, M::Both, h) {
            Sigma::Value(x) => format!("{} {x:.2} N ({:+.1} %)", label(k), st.change_pct(x)),
            Sigma::Unstable => format!("{} unstable", label(k)),
            Sigma::Missing => format!("{} not run", label(k)),
        })
        .collect();
    v.push(format!("At {h} ms + {h} ms: {}.", at.join(", ")));
    let held: Vec<&str> = claims
        .iter()
        .filter(|c| c.holds)
        .map(|c| c.id.as_str())
        .collect();
    let failed: Vec<&str> = claims
        .iter()
        .filter(|c| !c.holds)
        .map(|c| c.id.as_str())
        .collect();
    v.push(format!(
        "Of the paper's claims, {} hold ({}) and {} fail ({}) on this plant with the paper's gains.",
        held.len(),
        if held.is_empty() { "none".into() } else { held.join(", ") },
        failed.len(),
        if failed.is_empty() { "none".into() } else { failed.join(", ") }
    ));
    v
}

// ---------------------------------------------------------------- README

/// The headline block (Markdown) for the README; `figure` is the figure's path relative to the
/// README.
pub fn headline_markdown(st: &Study, claims: &[Claim], figure: &str, quick: bool) -> String {
    let mut t = Table::new(["claim", "paper", "measured", "holds"]);
    for id in ["C1", "C5", "C7", "C8"] {
        if let Some(c) = claims.iter().find(|c| c.id == id) {
            t.push([
                format!("{}: {}", c.id, c.claim),
                c.paper.clone(),
                c.measured.clone(),
                if c.holds {
                    "yes".into()
                } else {
                    "no".to_string()
                },
            ]);
        }
    }
    let mut s2 = Table::new([
        "controller",
        "σ, no delay (N)",
        "change (%)",
        "σ, 20 ms + 20 ms (N)",
        "change (%)",
    ]);
    for k in study::STUDY_CONTROLLERS {
        let a = st.sigma(k, DelayMode::None, 0.0);
        let b = st.sigma(k, DelayMode::Both, HEADLINE_DELAY_MS);
        s2.push([
            label(k).to_string(),
            sigma_cell(a),
            change_cell(st, a),
            sigma_cell(b),
            change_cell(st, b),
        ]);
    }
    format!(
        "{HEADLINE_START}\n<!-- generated by `pcsim reproduce{} --readme`; do not edit by hand -->\n\n{}\n{}\n![Fig. 8: σ with PID against the delay]({figure})\n\n{} of 10 claims hold; the full report is `out/reproduce/report.html`.\n{HEADLINE_END}",
        if quick { " --quick" } else { "" },
        t.to_markdown(),
        s2.to_markdown(),
        claims.iter().filter(|c| c.holds).count()
    )
}

fn write_readme(
    path: &Path,
    text: &str,
    st: &Study,
    claims: &[Claim],
    figs: &[(String, String, String)],
) -> Result<(), CliError> {
    let (before, after) = split_headline(text).ok_or_else(|| {
        CliError::Input(format!(
            "--readme {}: headline markers vanished",
            path.display()
        ))
    })?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let fig_rel = "docs/figures/headline.svg";
    let fig_path = dir.join(fig_rel);
    if let Some(p) = fig_path.parent() {
        io::ensure_dir(p)?;
    }
    let svg = figs
        .iter()
        .find(|f| f.0 == "fig08")
        .map(|f| f.1.clone())
        .unwrap_or_default();
    io::atomic_write(&fig_path, svg.as_bytes())?;
    let quick = st.delays_ms.len() < study::FULL_DELAYS_MS.len() - 1;
    let new = format!(
        "{before}{}{after}",
        headline_markdown(st, claims, fig_rel, quick)
    );
    io::atomic_write(path, new.as_bytes())?;
    Ok(())
}
