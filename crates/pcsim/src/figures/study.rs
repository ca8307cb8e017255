//! The figures of the paper's study (`pcsim reproduce`): Figs. 1–15, S1 (identified step
//! responses) and S2 (sensitivity, given by the caller), each with its caption.

use super::{diagrams, fuzzy, line_marks, no_value};
use crate::charts::{stack, BarChart, BarSeries, LineMarks, LinePlot, Panel, Series};
use crate::report::listed;
use pcs_sim::run::RunOutput;
use pcs_sim::scenario::ControllerKind;
use pcs_sim::study::{self, CaseResult, DelayMode, Sigma, Study, HEADLINE_DELAY_MS};

/// The label of a controller in figures and tables.
pub fn label(k: ControllerKind) -> &'static str {
    k.label()
}

/// A grid point for a chart: `None` when the grid does not hold it, else its σ (a run whose
/// verdict is `ok`) or the reason it has none: the run's verdict (`contact-loss`, `growing`,
/// `diverged`, `invalid`).
fn point(s: Sigma) -> Option<Result<f64, String>> {
    match s {
        Sigma::Value(v) => Some(no_value(Some(v), "no σ")),
        Sigma::NotOk(v) => Some(Err(v.name().to_string())),
        Sigma::Missing => None,
    }
}

/// The reason a case has no trace to draw (`None`: it has one): its verdict, or "not run".
fn reason(r: Option<&CaseResult>) -> Option<String> {
    match r {
        Some(r)
            if r.run
                .as_ref()
                .is_some_and(|o| !o.trace.pantograph.position_m.is_empty()) =>
        {
            None
        }
        Some(r) if r.verdict.is_ok() => Some("no trace".to_string()),
        Some(r) => Some(r.verdict.name().to_string()),
        None => Some("not run".to_string()),
    }
}

/// The label of a trace in a figure: its name, with the verdict when it is not `ok` (and where
/// a run stopped), since such a trace is evidence, not a measurement.
fn trace_label(name: &str, r: Option<&CaseResult>) -> String {
    match r {
        Some(r) if !r.verdict.is_ok() => match r.run.as_ref().and_then(|o| o.failure.as_ref()) {
            Some(f) => format!("{name}: diverged at x = {:.1} m", f.position_m),
            None => format!("{name}: {}", r.verdict),
        },
        _ => name.to_string(),
    }
}

/// The stretch drawn in the force-against-position figures: one span before the statistics
/// window (so its start shows) and its first four spans, m.
pub fn trace_window(st: &Study) -> (f64, f64) {
    let (w0, _) = st.base.stats_window_m();
    let span = st.base.catenary_values().properties.span_m;
    ((w0 - span).max(st.base.train.start_m), w0 + 4.0 * span)
}

fn marks(st: &Study) -> LineMarks {
    line_marks(&st.catenary, st.base.stats_window_m())
}

/// The trace of a run over `x` (the force, or the torque), whatever its verdict: a run that is
/// not `ok` is drawn as evidence with its verdict in the label, and a run that stopped early
/// ends where it stopped; a case without a trace is a no-value entry with its reason.
fn trace_series(name: &str, r: Option<&CaseResult>, x: (f64, f64), torque: bool) -> Series {
    match r.and_then(|r| r.run.as_deref()) {
        Some(o) if !o.trace.pantograph.contact_force_filtered_n.is_empty() => {
            let t = &o.trace;
            let y = if torque {
                &t.pantograph.control_torque_nm
            } else {
                &t.pantograph.contact_force_filtered_n
            };
            let pts: Vec<(f64, f64)> = t
                .pantograph
                .position_m
                .iter()
                .zip(y)
                .filter(|(p, _)| **p >= x.0 && **p <= x.1)
                .map(|(p, v)| (*p, *v))
                .collect();
            match &o.failure {
                // Stopped before the stretch drawn: nothing to draw, the legend says where.
                Some(f) if pts.is_empty() && f.position_m < x.0 => Series::absent(
                    name,
                    format!("diverged at x = {:.1} m, before this stretch", f.position_m),
                ),
                _ => Series::new(trace_label(name, r), pts),
            }
        }
        _ => Series::absent(name, reason(r).unwrap_or_else(|| "no trace".into())),
    }
}

/// The lowest 20 Hz force of a case over the stretch `x`, N (`None`: no trace there).
pub fn lowest_force(r: Option<&CaseResult>, x: (f64, f64)) -> Option<f64> {
    let t = &r?.run.as_deref()?.trace;
    t.pantograph
        .position_m
        .iter()
        .zip(&t.pantograph.contact_force_filtered_n)
        .filter(|(p, v)| **p >= x.0 && **p <= x.1 && v.is_finite())
        .map(|(_, v)| *v)
        .reduce(f64::min)
}

/// The caption sentence for force plots in which a drawn 20 Hz trace goes below 0 N (a run
/// that loses contact): what that is, and which traces; empty when none does.
fn below_zero_note(st: &Study, lines: &[(String, Option<&CaseResult>)]) -> String {
    let x = trace_window(st);
    let v: Vec<String> = lines
        .iter()
        .filter_map(|(name, r)| {
            lowest_force(*r, x).filter(|m| *m < 0.0).map(|m| {
                let dec = if m > -10.0 { 1 } else { 0 };
                format!(
                    "{name} (lowest {} N)",
                    crate::charts::text::trim_num(m, dec)
                )
            })
        })
        .collect();
    listed(
        " Below 0 N: ",
        &v,
        ". Where contact is lost the contact force is 0 N (the contact cannot pull); its 20 Hz low-pass, the quantity plotted and the one the statistics use, overshoots that clipped signal and dips below 0 N. A negative value is the filter's honest output, not a tensile force.",
    )
}

/// A force-against-position figure of `lines` (the first, the uncontrolled run, dashed grey)
/// and its caption note on traces below 0 N ([`below_zero_note`]).
fn force_plot(
    title: &str,
    st: &Study,
    lines: &[(String, Option<&CaseResult>)],
) -> (String, String) {
    let x = trace_window(st);
    let mut p = LinePlot::new(
        title,
        "position x (m)",
        "contact force Fc, 20 Hz low-pass (N)",
    )
    .size(900.0, 440.0)
    .x_range(x.0, x.1)
    .line_marks(marks(st))
    .hline(st.base.target_force_n(), "target f0");
    for (i, (name, r)) in lines.iter().enumerate() {
        let mut s = trace_series(name, *r, x, false);
        if i == 0 {
            s = s.color("#555555").dashed();
        }
        p = p.series(s);
    }
    (p.render(), below_zero_note(st, lines))
}

fn none(st: &Study) -> Option<&CaseResult> {
    st.uncontrolled()
}

/// The caption sentence listing the points of `pts` whose runs are not `ok` (so have no σ, or a
/// trace that is not a valid measurement), with their verdicts.
fn not_ok_list(st: &Study, pts: &[(ControllerKind, DelayMode, f64)]) -> String {
    let v: Vec<String> = pts
        .iter()
        .filter_map(|&(k, m, d)| match st.sigma(k, m, d) {
            Sigma::NotOk(v) => Some(format!(
                "{} {}{v}",
                label(k),
                if d == 0.0 || m == DelayMode::None {
                    String::new()
                } else {
                    format!("{} {d} ms: ", m.name())
                }
            )),
            _ => None,
        })
        .collect();
    listed(
        " Runs whose verdict is not ok (no σ; a trace is drawn as evidence only): ",
        &v,
        ".",
    )
}

/// The delays of controller `k`'s grid: 0 ms and the study's delays (the repetitive
/// controller's own).
fn delays_of(st: &Study, k: ControllerKind) -> Vec<f64> {
    let d = if k == ControllerKind::Repetitive {
        &st.repetitive_delays_ms
    } else {
        &st.delays_ms
    };
    std::iter::once(0.0).chain(d.iter().copied()).collect()
}

/// What happened at every delay of controller `k`, per delay mode, in words: runs grouped by
/// verdict over consecutive delays of the grid, e.g. "sensor and actuator delay: growing at
/// 0 ms, contact-loss at 5–15 ms, diverged at 20–30 ms; both: …" (modes with the same sequence
/// are named together; "ok" means the run has a σ).
pub fn verdicts_by_delay(st: &Study, k: ControllerKind) -> String {
    let delays = delays_of(st, k);
    let cell = |m: DelayMode, d: f64| match st.sigma(k, m, d) {
        Sigma::Value(_) => "ok".to_string(),
        Sigma::NotOk(v) => v.name().to_string(),
        Sigma::Missing => "not run".to_string(),
    };
    let ms = |a: f64, b: f64| {
        if a == b {
            format!("{a} ms")
        } else {
            format!("{a}–{b} ms")
        }
    };
    let mut groups: Vec<(Vec<&str>, String)> = Vec::new();
    for m in DelayMode::MODES {
        let cells: Vec<String> = delays.iter().map(|&d| cell(m, d)).collect();
        let mut parts: Vec<String> = Vec::new();
        let mut i = 0;
        while i < cells.len() {
            let mut j = i;
            while j + 1 < cells.len() && cells[j + 1] == cells[i] {
                j += 1;
            }
            parts.push(if i == 0 && j + 1 == cells.len() {
                format!("{} at every delay", cells[i])
            } else {
                format!("{} at {}", cells[i], ms(delays[i], delays[j]))
            });
            i = j + 1;
        }
        let text = parts.join(", ");
        match groups.iter_mut().find(|g| g.1 == text) {
            Some(g) => g.0.push(m.name()),
            None => groups.push((vec![m.name()], text)),
        }
    }
    groups
        .iter()
        .map(|(names, text)| {
            let n = match names.as_slice() {
                [a] => format!("{a} delay"),
                [a, b] => format!("{a} and {b} delay"),
                _ => "every delay mode".to_string(),
            };
            format!("{n}: {text}")
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// The largest difference of controller `k`'s σ between the delay modes at one delay, N, over
/// the delays where at least two modes have a σ (`None`: no such delay).
fn mode_spread(st: &Study, k: ControllerKind) -> Option<f64> {
    delays_of(st, k)
        .into_iter()
        .filter(|&d| d > 0.0)
        .filter_map(|d| {
            let v: Vec<f64> = DelayMode::MODES
                .iter()
                .filter_map(|&m| st.sigma(k, m, d).value())
                .collect();
            (v.len() >= 2).then(|| {
                v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                    - v.iter().copied().fold(f64::INFINITY, f64::min)
            })
        })
        .reduce(f64::max)
}

/// The caption of Fig. 8: what the marks mean, what happened at every delay of each
/// controller, and how far apart curves are that (nearly) coincide.
fn fig08_caption(st: &Study) -> String {
    let mut c = "Fig. 8: σ of the 20 Hz contact force with PID against the delay, per delay mode; dashed: the repetitive controller (beyond the paper, not in the paper's figure); the line is the uncontrolled σ. Only a run whose verdict is ok has a σ; any other run is a glyph for its verdict in the \"no value\" strip above the plot, one row per curve.".to_string();
    for (k, name) in [
        (ControllerKind::Pid, "PID"),
        (ControllerKind::Repetitive, "Repetitive"),
    ] {
        c.push_str(&format!(" {name}: {}.", verdicts_by_delay(st, k)));
    }
    // Curves with exactly the same values (the chart draws the later one over the earlier in
    // equal dashes and says "same as" in the legend).
    let mut same = Vec::new();
    for (k, name) in [
        (ControllerKind::Pid, "PID"),
        (ControllerKind::Repetitive, "repetitive"),
    ] {
        let delays = delays_of(st, k);
        let seq = |m| -> Vec<Sigma> { delays.iter().map(|&d| st.sigma(k, m, d)).collect() };
        // As the chart pairs them: each curve with the first earlier one of the same values.
        for (j, &b) in DelayMode::MODES.iter().enumerate() {
            if let Some(&a) = DelayMode::MODES[..j].iter().find(|&&a| seq(a) == seq(b)) {
                same.push((name, b, a));
            }
        }
    }
    if !same.is_empty() {
        let list: Vec<String> = same
            .iter()
            .map(|(n, b, a)| {
                format!(
                    "{n} with {} delay has exactly the values of {n} with {} delay",
                    b.name(),
                    a.name()
                )
            })
            .collect();
        c.push_str(&format!(
            " {} (the same runs: the loop is time-invariant, claim C10); such a curve is drawn over the other in equal dashes, its marks as dots inside the other's, and its legend entry says \"same as\".",
            capitalise(&list.join("; "))
        ));
    }
    // Curves that nearly coincide: how far apart they are, so that a reader knows that the
    // one visible line is all three.
    let top = [ControllerKind::Pid, ControllerKind::Repetitive]
        .iter()
        .flat_map(|&k| {
            DelayMode::MODES
                .iter()
                .flat_map(move |&m| delays_of(st, k).into_iter().map(move |d| (k, m, d)))
        })
        .filter_map(|(k, m, d)| st.sigma(k, m, d).value())
        .chain(none(st).and_then(|r| r.ok_std_n()))
        .fold(0.0, f64::max);
    for (k, name) in [
        (ControllerKind::Pid, "PID"),
        (ControllerKind::Repetitive, "repetitive controller"),
    ] {
        if let Some(sp) = mode_spread(st, k) {
            c.push_str(&format!(
                " The {name}'s σ differs between the delay modes by at most {sp:.3} N at any delay{}.",
                if sp > 0.0 && sp < 0.02 * top {
                    ", less than 2 % of the axis: its curves nearly coincide"
                } else {
                    ""
                }
            ));
        }
    }
    c
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map_or_else(String::new, |f| f.to_uppercase().chain(c).collect())
}

/// Fig. 8: PID σ against delay in the three modes (and the repetitive controller, dashed),
/// with the uncontrolled σ; a run without σ is a glyph at the top edge.
pub fn fig08(st: &Study) -> String {
    // Said in the title when PID has no point at all: the plot area alone would not show it.
    let pid_none = DelayMode::MODES.iter().all(|&m| {
        delays_of(st, ControllerKind::Pid)
            .iter()
            .all(|&d| st.sigma(ControllerKind::Pid, m, d).value().is_none())
    });
    let title = if pid_none {
        "Fig. 8: σ of the contact force with PID (and repetitive) against the delay; no PID run has a σ (verdicts above the plot)"
    } else {
        "Fig. 8: σ of the contact force with PID (and repetitive) against the delay"
    };
    let mut p = LinePlot::new(
        title,
        "delay of the sensor, the actuator or each (ms)",
        "σ of Fc, 20 Hz low-pass (N)",
    )
    .size(760.0, 440.0)
    .y_from_zero();
    for (k, what, delays) in [
        (ControllerKind::Pid, "PID", &st.delays_ms),
        (
            ControllerKind::Repetitive,
            "repetitive",
            &st.repetitive_delays_ms,
        ),
    ] {
        let all: Vec<f64> = std::iter::once(0.0).chain(delays.iter().copied()).collect();
        for m in DelayMode::MODES {
            let pts: Vec<(f64, Result<f64, String>)> = all
                .iter()
                .filter_map(|&d| point(st.sigma(k, m, d)).map(|v| (d, v)))
                .collect();
            let mut s = Series::from_results(format!("{what}, {} delay", m.name()), pts);
            if k == ControllerKind::Repetitive {
                s = s.dashed();
            }
            p = p.series(s);
        }
    }
    if let Some(s0) = none(st).and_then(|r| r.ok_std_n()) {
        p = p.hline(s0, format!("no control {s0:.2} N"));
    }
    p.render()
}

fn bar_chart(title: &str, st: &Study, ks: &[ControllerKind], mode: DelayMode, d: f64) -> String {
    let cats: Vec<String> = ks.iter().map(|k| label(*k).to_string()).collect();
    let vals = ks
        .iter()
        .map(|k| point(st.sigma(*k, mode, d)).unwrap_or_else(|| Err("not run".into())));
    let mut b = BarChart::new(title, "σ of Fc, 20 Hz low-pass (N)", cats)
        .size(720.0, 420.0)
        .series(BarSeries::from_results("σ", vals));
    if let Some(s0) = none(st).and_then(|r| r.ok_std_n()) {
        b = b.hline(s0, format!("no control {s0:.2} N"));
    }
    b.render()
}

/// Fig. 15: Kp, Ki, Kd scheduled by DMC-Fuzzy-PID over the run, each in its own panel.
fn fig15(st: &Study) -> String {
    let case = st.get(
        ControllerKind::DmcFuzzyPid,
        DelayMode::Both,
        HEADLINE_DELAY_MS,
    );
    // The run at 20 + 20 ms whatever its verdict (said in the title), up to where it stopped.
    let r: Option<&RunOutput> = case.and_then(|r| r.run.as_deref());
    let title = match (case, r.and_then(|o| o.failure.as_ref())) {
        (Some(c), _) if c.verdict.is_ok() => {
            "Fig. 15: gains of DMC-Fuzzy-PID at 20 ms + 20 ms delay".to_string()
        }
        (_, Some(f)) => format!(
            "Fig. 15: gains of DMC-Fuzzy-PID at 20 ms + 20 ms delay, up to t = {:.2} s, where the run stopped (diverged)",
            f.time_s
        ),
        (Some(c), None) => format!(
            "Fig. 15: gains of DMC-Fuzzy-PID at 20 ms + 20 ms delay (verdict: {})",
            c.verdict
        ),
        (None, None) => "Fig. 15: gains of DMC-Fuzzy-PID at 20 ms + 20 ms delay (not run)".into(),
    };
    let mut p = LinePlot::new(title.clone(), "time t (s)", "Kp (N m/N)")
        .size(900.0, 560.0)
        .legend(crate::charts::LegendPos::None);
    p.main_fraction = 1.0 / 3.0;
    let mut ki = Panel::new("Ki (N m/(N s))");
    let mut kd = Panel::new("Kd (N m s/N)");
    match r {
        Some(o) if !o.trace.gains.is_empty() => {
            let t = &o.trace.time_s;
            let g = &o.trace.gains;
            let col = |k: usize| -> Vec<f64> { g.iter().map(|x| x[k]).collect() };
            p = p.series(Series::from_xy("", t, &col(0)).line_width(1.0));
            ki = ki.series(
                Series::from_xy("", t, &col(1))
                    .color(crate::charts::PALETTE[1])
                    .line_width(1.0),
            );
            kd = kd.series(
                Series::from_xy("", t, &col(2))
                    .color(crate::charts::PALETTE[2])
                    .line_width(1.0),
            );
            p.lower_panel(ki).lower_panel(kd).render()
        }
        // No run to show: one panel that says so, not three empty ones.
        // The title says why (not run, or the verdict of a run that left no gains).
        _ => LinePlot::new(title, "time t (s)", "gains Kp, Ki, Kd")
            .size(900.0, 300.0)
            .series(Series::absent(
                "DMC-Fuzzy-PID",
                reason(case).unwrap_or_else(|| "no trace".into()),
            ))
            .render(),
    }
}

fn fig_s1(st: &Study) -> String {
    let svgs: Vec<String> = st
        .step_responses
        .iter()
        .map(|(_, ts, ta, sr)| {
            let when = if *ts == 0.0 && *ta == 0.0 {
                "without delay".to_string()
            } else {
                format!("at {ts} ms sensor + {ta} ms actuator delay")
            };
            fuzzy::step_response(sr, &format!("Identified DMC step response {when}"))
        })
        .collect();
    stack(&svgs)
}

/// Every figure as (id, svg, caption), in report order; `sensitivity` is Fig. S2 when given.
pub fn all(st: &Study, sensitivity: Option<String>) -> Vec<(String, String, String)> {
    use ControllerKind as K;
    use DelayMode as M;
    let h = HEADLINE_DELAY_MS;
    let mut v: Vec<(String, String, String)> = Vec::new();
    let mut add = |id: &str, svg: String, cap: String| v.push((id.to_string(), svg, cap));
    let grid =
        "grid lines: supports; triangles: busbar joints; shaded: outside the statistics window";
    add("fig01", diagrams::fig01_delay_loop(), "Fig. 1: the delayed control loop (sensor delay τs, sampled controller with zero-order hold, actuator delay τa).".into());
    add("fig02", diagrams::fig02_model_sketch(), "Fig. 2: the coupled model: multibody pantograph, penalty contact, rigid catenary (modal beam on suspensions).".into());
    let pid0 = st.get(K::Pid, M::None, 0.0);
    let (svg, below) = force_plot(
        "Fig. 3: contact force with and without PID (no delay)",
        st,
        &[("no control".into(), none(st)), ("PID".into(), pid0)],
    );
    add(
        "fig03",
        svg,
        format!("Fig. 3: 20 Hz contact force from one span before the statistics window over its first four spans ({grid}), uncontrolled and with the PID (Kp {}, Ki {}, Kd {}{}), no delay.{}{below}", st.base.control.kp, st.base.control.ki, st.base.control.kd, if st.base.control.gain_scale == 1.0 { String::new() } else { format!(", output × {}", st.base.control.gain_scale) }, not_ok_list(st, &[(K::Pid, M::None, 0.0)])),
    );
    let x = trace_window(st);
    add(
        "fig04",
        LinePlot::new(
            "Fig. 4: control torque of PID (no delay)",
            "position x (m)",
            "hinge torque u (N m)",
        )
        .size(900.0, 400.0)
        .x_range(x.0, x.1)
        .line_marks(marks(st))
        .series(trace_series("PID", pid0, x, true))
        .render(),
        format!(
            "Fig. 4: torque the PID applies (positive raises the head), same stretch as Fig. 3.{}",
            not_ok_list(st, &[(K::Pid, M::None, 0.0)])
        ),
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
        let (svg, below) = force_plot(
            &format!("Fig. {}: PID with {what} delay", &id[4..]),
            st,
            &lines,
        );
        add(
            id,
            svg,
            format!(
                "Fig. {}: 20 Hz contact force with PID and {} {what} delay of 10, 20, 30 ms, same stretch as Fig. 3.{}{below}",
                &id[4..],
                if what.starts_with('a') { "an" } else { "a" },
                not_ok_list(st, &pts)
            ),
        );
    }
    add("fig08", fig08(st), fig08_caption(st));
    add(
        "fig09",
        fuzzy::fig09(31, ["(a) traditional ΔKp rules", "(b) improved ΔKp rules (Table 1)"]),
        "Fig. 9: ΔKp rule surfaces over E, EC ∈ [−3, 3] (Liu Jinkun membership functions, 101-point centroid); traditional (a) and the paper's improved base (b).".into(),
    );
    let pts10 = [
        (K::Pid, M::None, 0.0),
        (K::FuzzyPid, M::None, 0.0),
        (K::ImprovedFuzzyPid, M::None, 0.0),
    ];
    let (svg, below) = force_plot(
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
    );
    add(
        "fig10",
        svg,
        format!(
            "Fig. 10: 20 Hz contact force with the three PID variants, no delay, same stretch as Fig. 3.{}{below}",
            not_ok_list(st, &pts10)
        ),
    );
    let three = [K::Pid, K::FuzzyPid, K::ImprovedFuzzyPid];
    add(
        "fig11",
        bar_chart("Fig. 11: σ without delay", st, &three, M::None, 0.0),
        format!(
            "Fig. 11: σ of the 20 Hz contact force without delay (a controller without σ shows the run's verdict in place of a bar); the line is the uncontrolled σ.{}",
            not_ok_list(st, &pts10)
        ),
    );
    add(
        "fig12",
        stack(&[diagrams::fig12_predicted_error(), diagrams::fig12_dmc_plus_correction()]),
        "Fig. 12: DMC-Fuzzy-PID. Top: the default wiring used in this study (the fuzzy PID acts on the DMC-predicted error ỹ(k+d|k)); bottom: the alternative reading (DMC move plus a fuzzy-PID correction), see docs/control-dmc.md.".into(),
    );
    let fig13 = [K::Pid, K::ImprovedFuzzyPid, K::DmcFuzzyPid, K::Repetitive];
    let pts13: Vec<_> = fig13.iter().map(|&k| (k, M::Both, h)).collect();
    let (svg, below) = force_plot(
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
    );
    add(
        "fig13",
        svg,
        format!(
            "Fig. 13: 20 Hz contact force at 20 ms sensor + 20 ms actuator delay, same stretch as Fig. 3; the repetitive controller (beyond the paper) is added to the paper's three.{}{below}",
            not_ok_list(st, &pts13)
        ),
    );
    add("fig14", bar_chart("Fig. 14: σ at 20 ms + 20 ms delay", st, &fig13, M::Both, h), format!("Fig. 14: σ at 20 ms sensor + 20 ms actuator delay (a controller without σ shows the run's verdict in place of a bar), with the repetitive controller (beyond the paper) added; the line is the uncontrolled σ.{}", not_ok_list(st, &pts13)));
    add(
        "fig15",
        fig15(st),
        format!(
            "Fig. 15: Kp, Ki, Kd scheduled by DMC-Fuzzy-PID over the run at 20 ms + 20 ms (up to the failure when the run stopped early).{}",
            not_ok_list(st, &[(K::DmcFuzzyPid, M::Both, h)])
        ),
    );
    add("figS1", fig_s1(st), "Fig. S1: identified DMC step-response models (contact force per N m of hinge-torque step; each step instant and their mean) without delay and at 20 ms + 20 ms; the first τ/Ts samples are zero.".into());
    if let Some(svg) = sensitivity {
        add("figS2", svg, "Fig. S2: sensitivity |S(jω)| of the paper's PID on the paper's plant (linearised at a support and at mid-span) for total delays of 0, 10, 20 ms. Where |S| > 1 feedback amplifies the force fluctuation; the marked span-passing frequency v/s and its harmonics carry most of it (the linear analysis of `pcsim analyze`, docs/analysis.md).".into());
    }
    v
}
