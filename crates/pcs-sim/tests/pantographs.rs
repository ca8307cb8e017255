//! Several pantographs on one line (`[[train.pantographs]]`, docs/pantographs.md): a one-entry
//! table is the default run to the bit; two pantographs far apart each equal a run of one; a
//! trailing pantograph 31 m behind meets the wire the leading one disturbed; per-pantograph
//! controllers and verdicts; the moving window of a sectioned line; every refusal; a seeded fuzz
//! of the table (it is not in the field table, so the general fuzz target does not generate it).
//!
//! Figures: `cargo test --release -p pcs-sim --test pantographs -- --nocapture`.

mod common;

use common::{assert_same_trace, run};
use pcs_model::rng::SplitMix64;
use pcs_sim::build;
use pcs_sim::run::{self, Models, Recording, RunOutput};
use pcs_sim::scenario::{ControllerKind, Scenario, ScenarioError};
use std::panic::{catch_unwind, AssertUnwindSafe};

fn load(text: &str, sets: &[(&str, &str)]) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml_with_overrides(Some(text), sets)
}

/// `[[train.pantographs]]` entries with these offsets (and optional extra lines per entry).
fn table(entries: &[(f64, &str)]) -> String {
    entries
        .iter()
        .map(|(d, extra)| format!("[[train.pantographs]]\noffset_m = {d:?}\n{extra}\n"))
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// A table of one entry (the leading pantograph at offset 0) is the run without the table: the
/// same bits in every trace column and statistic.
#[test]
fn a_one_entry_table_is_the_default_run_to_the_bit() {
    let a = run(&Scenario::default(), Recording::Full);
    let s = load(&table(&[(0.0, "")]), &[]).unwrap();
    assert_eq!(s.pantograph_count(), 1);
    let b = run(&s, Recording::Full);
    assert!(b.pantographs.is_empty());
    assert_same_trace(&a, &b);
    assert_eq!(a.stats.std_n.to_bits(), b.stats.std_n.to_bits());
    assert_eq!(
        a.max_support_uplift_mm.to_bits(),
        b.max_support_uplift_mm.to_bits()
    );
}

/// The far-apart case: a line of 207 spans (1 759.5 m), the trailing pantograph 600 m behind
/// the leading one, starting at 204 m; both judged over the same 24 spans (952–1 156 m), which
/// the trailing one has passed when the leading one reaches the end of the line.
const FAR: &[(&str, &str)] = &[
    ("catenary.spans", "207"),
    ("stats.skip_start_spans", "112"),
    ("stats.skip_end_spans", "71"),
    ("train.start_m", "804"),
];

/// Runs the two-pantograph train of `sets` and each pantograph alone (the trailing one starting
/// where it starts); returns the relative differences of σ, mean, max and min of each.
fn far_apart(name: &str, sets: &[(&str, &str)]) -> [[f64; 4]; 2] {
    let two = load(&table(&[(0.0, ""), (600.0, "")]), sets).unwrap();
    let both = run(&two, Recording::Minimal);
    assert_eq!(both.pantographs.len(), 2);
    let lead = run(&load("", sets).unwrap(), Recording::Minimal);
    let mut alone = sets.to_vec();
    alone.push(("train.start_m", "204"));
    let trail = run(&load("", &alone).unwrap(), Recording::Minimal);
    assert_eq!(lead.stats.window_start_m, trail.stats.window_start_m);
    // The leading pantograph's figures are the run's own.
    assert_eq!(
        both.stats.std_n.to_bits(),
        both.pantographs[0].stats.std_n.to_bits()
    );
    let mut out = [[0.0; 4]; 2];
    for (k, (who, multi, single)) in [
        ("leading", &both.pantographs[0], &lead),
        ("trailing", &both.pantographs[1], &trail),
    ]
    .into_iter()
    .enumerate()
    {
        let (m, s) = (&multi.stats, &single.stats);
        assert_eq!(m.samples, s.samples, "{who}");
        assert!(multi.assessment.verdict.is_ok(), "{who}");
        out[k] = [
            rel(m.std_n, s.std_n),
            rel(m.mean_n, s.mean_n),
            rel(m.max_n, s.max_n),
            rel(m.min_n, s.min_n),
        ];
        println!(
            "{name}, {who}: σ {:.5} N alone {:.5} N ({:+.4} %), mean {:.4} / {:.4} N, max {:.3} / {:.3} N, min {:.3} / {:.3} N",
            m.std_n,
            s.std_n,
            100.0 * (m.std_n - s.std_n) / s.std_n,
            m.mean_n,
            s.mean_n,
            m.max_n,
            s.max_n,
            m.min_n,
            s.min_n
        );
    }
    out
}

/// Two pantographs 600 m apart each equal a run of one pantograph on the same line (the
/// trailing one's run starting where it starts), when the wake of the leading one has died
/// before the trailing one comes: on the line with Rayleigh α = 5 1/s (ζ = 4 % at 10 Hz: the
/// wave decays in 0.4 s, the trailing pantograph passes 10.8 s after the leading one) σ, mean,
/// max and min within 0.05 %. On the default line (α = 0.0125 1/s, ζ = 0.3 % at 10 Hz, a wave
/// decays over some 5 s) the leading pantograph still equals its run alone within 0.05 %, but
/// the trailing one meets the leading one's wake, still a tenth of its near value 600 m behind
/// (docs/catenary.md) and periodic with the spans like its own excitation: its σ differs by
/// several per cent (printed), so that case is a report, bounded at 10 %.
#[test]
fn two_pantographs_far_apart_each_equal_a_single_run() {
    let mut damped = FAR.to_vec();
    damped.push(("catenary.rayleigh_alpha_per_s", "5"));
    for (k, d) in far_apart("damped line", &damped).iter().enumerate() {
        assert!(d.iter().all(|&x| x < 5e-4), "pantograph {}: {d:?}", k + 1);
    }
    let d = far_apart("default line", FAR);
    assert!(d[0].iter().all(|&x| x < 5e-4), "leading: {:?}", d[0]);
    assert!(d[1].iter().all(|&x| x < 0.1), "trailing: {:?}", d[1]);
}

/// A trailing pantograph with its own loop (`sensor_delay_ms`, `actuator_delay_ms`,
/// `actuator_time_constant_ms`, `sensor_noise_n`, `anti_alias_hz` in its entry) runs as one
/// pantograph alone with those `[control]` settings: 600 m apart on the damped line of the
/// far-apart case, both under a PID (`control.gain_scale = 0.1`), the leading one with the run's
/// settings (no delay) and the trailing one with 10 ms + 6 ms of delay, a 4 ms lag, 1 N of noise
/// and a 60 Hz filter, each equals its run alone (the trailing one's noise seeded with the
/// run's seed + 1) within 0.05 % in σ, mean, max, min and torque RMS. The test can fail: the
/// trailing pantograph without its own settings differs from its run alone with them by more
/// than that.
#[test]
fn a_trailing_pantograph_with_its_own_delays_equals_a_single_run_with_them() {
    let mut sets = FAR.to_vec();
    sets.extend([
        ("catenary.rayleigh_alpha_per_s", "5"),
        ("control.controller", "pid"),
        ("control.gain_scale", "0.1"),
    ]);
    let own = "sensor_delay_ms = 10.0\nactuator_delay_ms = 6.0\nactuator_time_constant_ms = 4.0\n\
               sensor_noise_n = 1.0\nanti_alias_hz = 60.0";
    let two = load(&table(&[(0.0, ""), (600.0, own)]), &sets).unwrap();
    let seed = (two.control.noise_seed + 1).to_string();
    let both = run(&two, Recording::Minimal);
    let plain = run(
        &load(&table(&[(0.0, ""), (600.0, "")]), &sets).unwrap(),
        Recording::Minimal,
    );
    let lead = run(&load("", &sets).unwrap(), Recording::Minimal);
    let mut alone = sets.clone();
    alone.extend([
        ("train.start_m", "204"),
        ("control.sensor_delay_ms", "10"),
        ("control.actuator_delay_ms", "6"),
        ("control.actuator_time_constant_ms", "4"),
        ("control.sensor_noise_n", "1"),
        ("control.anti_alias_hz", "60"),
        ("control.noise_seed", &seed),
    ]);
    let trail = run(&load("", &alone).unwrap(), Recording::Minimal);
    let figures = |p: &run::PantographOutput| {
        let s = &p.stats;
        [s.std_n, s.mean_n, s.max_n, s.min_n, p.torque_rms_nm]
    };
    let single = |r: &RunOutput| {
        let s = &r.stats;
        [s.std_n, s.mean_n, s.max_n, s.min_n, r.torque_rms_nm]
    };
    for (who, multi, one) in [
        ("leading", figures(&both.pantographs[0]), single(&lead)),
        ("trailing", figures(&both.pantographs[1]), single(&trail)),
    ] {
        let d: Vec<f64> = multi.iter().zip(&one).map(|(&a, &b)| rel(a, b)).collect();
        println!(
            "own loop, {who}: σ {:.5} N alone {:.5} N ({:+.4} %), torque RMS {:.4} / {:.4} N m; \
             largest relative difference of σ, mean, max, min, torque RMS {:.2e}",
            multi[0],
            one[0],
            100.0 * (multi[0] - one[0]) / one[0],
            multi[4],
            one[4],
            d.iter().cloned().fold(0.0, f64::max)
        );
        assert!(d.iter().all(|&x| x < 5e-4), "{who}: {d:?}");
        assert!(one[4] > 0.0, "{who}: the controller acted");
    }
    let off = rel(plain.pantographs[1].stats.std_n, trail.stats.std_n);
    let off_torque = rel(plain.pantographs[1].torque_rms_nm, trail.torque_rms_nm);
    println!(
        "own loop: the trailing pantograph with the run's settings instead: σ {:.5} N \
         ({:+.4} % from its run alone with its own), torque RMS {:.4} N m ({:+.2} %)",
        plain.pantographs[1].stats.std_n,
        100.0 * (plain.pantographs[1].stats.std_n - trail.stats.std_n) / trail.stats.std_n,
        plain.pantographs[1].torque_rms_nm,
        100.0 * (plain.pantographs[1].torque_rms_nm - trail.torque_rms_nm) / trail.torque_rms_nm
    );
    assert!(
        off.max(off_torque) > 5e-3,
        "σ {off:e}, torque {off_torque:e}"
    );
}

/// `run::rewindow` of a two-pantograph run judges every pantograph: the statistics of each over
/// another window (`rewindow_pantographs`) and the run's verdict (`rewindow`) equal those of the
/// same train run with that window, to the bit, on the default line at 301 km/h where only the
/// trailing pantograph loses contact (so the run's verdict comes from it, not from the leading
/// one), from a run over a window of 44 and 10 spans from the ends to the default window.
#[test]
fn rewindow_judges_every_pantograph() {
    let sets = [("train.speed_kmh", "301")];
    let text = table(&[(0.0, ""), (31.0, "")]);
    let mut other = sets.to_vec();
    other.extend([
        ("stats.skip_start_spans", "44"),
        ("stats.skip_end_spans", "10"),
    ]);
    let a = load(&text, &other).unwrap();
    let b = load(&text, &sets).unwrap();
    let cat = build::catenary(&a).unwrap();
    let plant = build::plant(&a, cat.clone()).unwrap();
    let ra = run::attempt(&a, cat.clone(), Recording::Minimal, &Models::default()).unwrap();
    let rb = run::attempt(&b, cat, Recording::Minimal, &Models::default()).unwrap();
    let each = run::rewindow_pantographs(&ra, &b, &plant).unwrap();
    assert_eq!(each.len(), 2);
    for (k, (stats, assessment)) in each.iter().enumerate() {
        let direct = &rb.pantographs[k];
        assert_eq!(stats, &direct.stats, "pantograph {}", k + 1);
        assert_eq!(assessment.verdict, direct.assessment.verdict);
        assert_eq!(
            assessment.growth_ratio.to_bits(),
            direct.assessment.growth_ratio.to_bits()
        );
    }
    let (stats, verdict) = run::rewindow(&ra, &b, &plant).unwrap();
    assert_eq!(stats, rb.stats);
    assert_eq!(verdict.verdict, rb.assessment.verdict);
    assert_eq!(verdict.detail, rb.assessment.detail);
    assert_ne!(stats, ra.stats, "the window matters");
    println!(
        "rewindow: leading {} ({:.3} % loss), trailing {} ({:.3} % loss), the run {}: {}",
        each[0].1.verdict,
        each[0].0.contact_loss_pct,
        each[1].1.verdict,
        each[1].0.contact_loss_pct,
        verdict.verdict,
        verdict.detail
    );
    assert!(rb.pantographs[1].assessment.verdict != rb.pantographs[0].assessment.verdict);
}

/// A pantograph 31 m behind the leading one on the default line meets the wire still moving
/// from the leading one's passage 0.56 s earlier: its σ differs from the leading one's. The
/// leading one's σ moves a little from the run alone (the trailing one's waves that run ahead).
#[test]
fn a_trailing_pantograph_at_31_m_meets_a_disturbed_wire() {
    let s = load(&table(&[(0.0, ""), (31.0, "")]), &[]).unwrap();
    let r = run(&s, Recording::Full);
    let alone = run(&Scenario::default(), Recording::Minimal);
    let (a, b) = (&r.pantographs[0], &r.pantographs[1]);
    // The standard deviation over the window of the wire's dynamic height (about the static
    // sag) at the trailing pantograph's contact point, against that at the leading one's.
    let dyn_rms = |pos: &[f64], wire: &[f64]| {
        let cat = build::catenary(&s).unwrap();
        let (w0, w1) = r.stats_window();
        let v: Vec<f64> = pos
            .iter()
            .zip(wire)
            .filter(|(x, _)| **x >= w0 && **x < w1)
            .map(|(x, w)| w - cat.static_height(*x).0)
            .collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|d| (d - m) * (d - m)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let lead_dyn = dyn_rms(
        &r.trace.pantograph.position_m,
        &r.trace.pantograph.wire_displacement_m,
    );
    let trail_dyn = dyn_rms(&b.trace.position_m, &b.trace.wire_displacement_m);
    println!(
        "31 m: leading σ {:.4} N (alone {:.4} N), trailing σ {:.4} N; σ of the wire's dynamic height at the contact point {:.4} mm leading, {:.4} mm trailing; min {:.3} / {:.3} N",
        a.stats.std_n,
        alone.stats.std_n,
        b.stats.std_n,
        lead_dyn * 1e3,
        trail_dyn * 1e3,
        a.stats.min_n,
        b.stats.min_n
    );
    assert!(rel(b.stats.std_n, a.stats.std_n) > 0.1);
    assert!(trail_dyn > lead_dyn);
    // Each trace column of the trailing pantograph has a row per row of the run's trace, at its
    // own position.
    assert_eq!(b.trace.contact_force_n.len(), r.trace.time_s.len());
    for (x, y) in r
        .trace
        .pantograph
        .position_m
        .iter()
        .zip(&b.trace.position_m)
    {
        assert_eq!((x - 31.0).to_bits(), y.to_bits());
    }
    // Each pantograph's force span by span: the leading one's are the run's; over the spans
    // inside the window (the window is whole spans) their sample-weighted mean is the
    // pantograph's mean, and the trailing one's spans differ from the leading one's.
    // (Debug text: the spans the pantograph never ran in hold NaN, which `==` never equals.)
    assert_eq!(format!("{:?}", a.spans), format!("{:?}", r.spans));
    assert_eq!(b.spans.len(), r.spans.len());
    for p in [a, b] {
        let inside: Vec<_> = p.spans.iter().filter(|x| x.in_window).collect();
        let n: usize = inside.iter().map(|x| x.samples).sum();
        let mean = inside
            .iter()
            .map(|x| x.mean_n * x.samples as f64)
            .sum::<f64>()
            / n as f64;
        assert!(
            rel(mean, p.stats.mean_n) < 1e-3,
            "{mean} against {}",
            p.stats.mean_n
        );
    }
    let worst = |p: &pcs_sim::run::PantographOutput| {
        p.spans
            .iter()
            .filter(|x| x.in_window)
            .map(|x| x.std_n)
            .fold(0.0, f64::max)
    };
    assert!(worst(b) > worst(a), "{} against {}", worst(b), worst(a));
    assert!(b.spans.iter().all(|x| x.uplift_mm.is_nan()));
}

trait Window {
    fn stats_window(&self) -> (f64, f64);
}
impl Window for RunOutput {
    fn stats_window(&self) -> (f64, f64) {
        (self.stats.window_start_m, self.stats.window_end_m)
    }
}

/// Each pantograph runs its own controller: a PID on the trailing one alone applies torque on
/// it and none on the leading one, and changes the trailing one's force; its verdict is judged
/// against its own growth ratio on the same train without control.
#[test]
fn each_pantograph_runs_its_own_controller() {
    let short = [
        ("catenary.spans", "40"),
        ("stats.skip_start_spans", "30"),
        ("stats.skip_end_spans", "4"),
        ("train.start_m", "170"),
        ("control.gain_scale", "0.1"),
    ];
    let passive = run(
        &load(&table(&[(0.0, ""), (31.0, "")]), &short).unwrap(),
        Recording::Minimal,
    );
    let s = load(&table(&[(0.0, ""), (31.0, "controller = \"pid\"")]), &short).unwrap();
    let r = run(&s, Recording::Full);
    let (a, b) = (&r.pantographs[0], &r.pantographs[1]);
    println!(
        "trailing PID: torque RMS {:.3} N m (leading {:.3} N m); trailing σ {:.4} N passive {:.4} N; r {:.3} r0 {:.3}",
        b.torque_rms_nm,
        a.torque_rms_nm,
        b.stats.std_n,
        passive.pantographs[1].stats.std_n,
        b.assessment.growth_ratio,
        b.assessment.reference_growth_ratio
    );
    assert_eq!(a.torque_rms_nm, 0.0);
    assert!(b.torque_rms_nm > 0.0);
    assert!(b.trace.control_torque_nm.iter().any(|&u| u != 0.0));
    assert_ne!(
        b.stats.std_n.to_bits(),
        passive.pantographs[1].stats.std_n.to_bits()
    );
    // The reference is the passive train's trailing pantograph.
    assert_eq!(
        b.assessment.reference_growth_ratio.to_bits(),
        passive.pantographs[1].assessment.growth_ratio.to_bits()
    );
    // And the other way round: the leading one controlled, the trailing one passive.
    let s = load(
        &table(&[(0.0, ""), (31.0, "controller = \"none\"")]),
        &short,
    )
    .unwrap()
    .with_controller(ControllerKind::Pid);
    let r = run(&s, Recording::Minimal);
    assert!(r.pantographs[0].torque_rms_nm > 0.0);
    assert_eq!(r.pantographs[1].torque_rms_nm, 0.0);
}

trait WithController {
    fn with_controller(self, c: ControllerKind) -> Scenario;
}
impl WithController for Scenario {
    fn with_controller(mut self, c: ControllerKind) -> Scenario {
        self.control.controller = c;
        self.validate().unwrap();
        self
    }
}

/// A trailing pantograph of another preset is that preset: on its own, at the same start, it
/// gives a different force from the default preset's.
#[test]
fn a_trailing_pantograph_has_its_own_preset() {
    let short = [
        ("catenary.spans", "40"),
        ("stats.skip_start_spans", "30"),
        ("stats.skip_end_spans", "4"),
        ("train.start_m", "170"),
    ];
    let same = run(
        &load(&table(&[(0.0, ""), (31.0, "")]), &short).unwrap(),
        Recording::Minimal,
    );
    let other = run(
        &load(&table(&[(0.0, ""), (31.0, "preset = \"dsa380\"")]), &short).unwrap(),
        Recording::Minimal,
    );
    println!(
        "trailing dsa250 σ {:.4} N, trailing dsa380 σ {:.4} N",
        same.pantographs[1].stats.std_n, other.pantographs[1].stats.std_n
    );
    assert!(
        rel(
            other.pantographs[1].stats.std_n,
            same.pantographs[1].stats.std_n
        ) > 1e-3
    );
}

/// On a line cut into sections the window follows the leading pantograph and holds the
/// trailing one: 31 m behind, the two-pantograph run on a sectioned line agrees with the same
/// run on the line as one beam (σ of each within 0.5 %); a window that keeps nothing behind
/// the leading pantograph's section is refused, naming the key to raise.
#[test]
fn the_moving_window_holds_every_pantograph() {
    let line = [
        ("catenary.spans", "180"),
        ("stats.skip_start_spans", "40"),
        ("stats.skip_end_spans", "8"),
    ];
    let two = table(&[(0.0, ""), (31.0, "")]);
    let beam = run(&load(&two, &line).unwrap(), Recording::Minimal);
    let mut sets = line.to_vec();
    sets.extend([
        ("catenary.section_spans", "30"),
        ("catenary.sections_behind", "2"),
        ("catenary.sections_ahead", "2"),
    ]);
    let s = load(&two, &sets).unwrap();
    assert!(build::catenary(&s).unwrap().is_sectioned());
    let win = run(&s, Recording::Minimal);
    for i in 0..2 {
        let (a, b) = (&win.pantographs[i].stats, &beam.pantographs[i].stats);
        println!(
            "sections of 30 spans, window 2 + 1 + 2, pantograph {}: σ {:.4} N, one beam {:.4} N ({:+.3} %)",
            i + 1,
            a.std_n,
            b.std_n,
            100.0 * (a.std_n - b.std_n) / b.std_n
        );
        assert!(rel(a.std_n, b.std_n) < 0.005, "{i}");
    }
    let mut sets = line.to_vec();
    sets.extend([
        ("catenary.section_spans", "30"),
        ("catenary.sections_behind", "0"),
        ("catenary.sections_ahead", "2"),
    ]);
    // Refused when the scenario is read, before any catenary is built.
    let e = load(&two, &sets).unwrap_err();
    println!("{e}");
    let m = e.to_string();
    assert!(
        m.contains("train.pantographs[1].offset_m") && m.contains("catenary.sections_behind"),
        "{m}"
    );
}

/// Every refusal names the field, the value and the valid range.
#[test]
fn bad_tables_are_refused_naming_the_field() {
    let nine: Vec<(f64, &str)> = (0..9).map(|i| (i as f64 * 5.0, "")).collect();
    let cases: Vec<(String, &str, &str)> = vec![
        (
            table(&[(2.0, "")]),
            "train.pantographs[0].offset_m",
            "must be 0",
        ),
        (
            table(&[(0.0, ""), (31.0, ""), (20.0, "")]),
            "train.pantographs[2].offset_m",
            "ascend",
        ),
        (
            table(&[(0.0, ""), (0.0, "")]),
            "train.pantographs[1].offset_m",
            "ascend",
        ),
        (
            table(&[(0.0, ""), (-5.0, "")]),
            "train.pantographs[1].offset_m",
            "ascend",
        ),
        (
            table(&[(0.0, ""), (250.0, "")]),
            "train.pantographs[1].offset_m",
            "on the line",
        ),
        (
            table(&[(0.0, ""), (100.0, "")]),
            "train.pantographs[1].offset_m",
            "statistics window",
        ),
        (table(&nine), "train.pantographs", "1 to 8 pantographs"),
        (
            table(&[(0.0, ""), (31.0, "controller = \"dmc\"")]),
            "train.pantographs[1].controller",
            "no model of the plant",
        ),
        (
            table(&[(0.0, ""), (31.0, "controller = \"repetitive\"")]),
            "train.pantographs[1].controller",
            "no model of the plant",
        ),
        (
            format!(
                "[control]\ncontroller = \"dmc-fuzzy-pid\"\n{}",
                table(&[(0.0, ""), (31.0, "controller = \"pid\"")])
            ),
            "control.controller",
            "no model of the plant",
        ),
        (
            table(&[(0.0, "preset = \"dsa380\""), (31.0, "")]),
            "train.pantographs[0].preset",
            "pantograph.preset",
        ),
        (
            table(&[(0.0, "controller = \"pid\""), (31.0, "")]),
            "train.pantographs[0].controller",
            "control.controller",
        ),
        (
            format!(
                "[control]\nacts_on = \"lower-frame\"\n{}",
                table(&[(0.0, ""), (31.0, "preset = \"multibody\"")])
            ),
            "control.acts_on",
            "train.pantographs[1]",
        ),
        (
            table(&[(0.0, "sensor_delay_ms = 4.0"), (31.0, "")]),
            "train.pantographs[0].sensor_delay_ms",
            "control.sensor_delay_ms",
        ),
        (
            table(&[(0.0, ""), (31.0, "sensor_delay_ms = 2.5")]),
            "train.pantographs[1].sensor_delay_ms",
            "multiple of control.sample_time_ms",
        ),
        (
            table(&[(0.0, ""), (31.0, "actuator_delay_ms = -2.0")]),
            "train.pantographs[1].actuator_delay_ms",
            "in [0, 1000] ms",
        ),
        (
            table(&[(0.0, ""), (31.0, "actuator_time_constant_ms = nan")]),
            "train.pantographs[1].actuator_time_constant_ms",
            "must be",
        ),
        (
            table(&[(0.0, ""), (31.0, "sensor_noise_n = -1.0")]),
            "train.pantographs[1].sensor_noise_n",
            "must be",
        ),
        (
            table(&[(0.0, ""), (31.0, "anti_alias_hz = 5000.0")]),
            "train.pantographs[1].anti_alias_hz",
            "1/(2 solver.dt_s)",
        ),
        (
            table(&[(0.0, ""), (31.0, "offset = 3")]),
            "train.pantographs.offset",
            "unknown key",
        ),
        (
            table(&[(0.0, ""), (31.0, "preset = \"dsa999\"")]),
            "dsa999",
            "unknown variant",
        ),
    ];
    for (text, field, words) in cases {
        let e = load(&text, &[]).unwrap_err().to_string();
        println!("{e}");
        assert!(e.contains(field) && e.contains(words), "{text}\n→ {e}");
    }
    // Through `--set` too, as an array of inline tables.
    let e = Scenario::from_toml_with_overrides(
        None,
        &[("train.pantographs", "[{offset_m = 0}, {offset_m = 500}]")],
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("train.pantographs[1].offset_m"), "{e}");
    let ok = Scenario::from_toml_with_overrides(
        None,
        &[("train.pantographs", "[{offset_m = 0}, {offset_m = 31}]")],
    )
    .unwrap();
    assert_eq!(ok.pantograph_count(), 2);
}

/// A seeded fuzz of the table on a short line: random entry counts, offsets (negative, NaN,
/// huge, near the limits), presets, controllers and each entry's own loop settings (delays, lag,
/// noise, filter; good, bad and not finite, from a second generator). Every table either validates and runs to
/// the end of the line (or stops with a run failure, never a panic) or is refused with a message
/// that names `train.pantographs` or a key.
#[test]
fn fuzzed_tables_validate_or_are_refused_and_never_panic() {
    let mut rng = SplitMix64::new(0x70a7_2026);
    let presets = ["", "dsa250", "dsa380", "tsg18f", "en50318", "multibody"];
    let controllers = [
        "",
        "none",
        "pid",
        "fuzzy-pid",
        "improved-fuzzy-pid",
        "lead-lag",
        "dmc",
        "repetitive",
    ];
    let loop_keys = [
        "sensor_delay_ms",
        "actuator_delay_ms",
        "actuator_time_constant_ms",
        "sensor_noise_n",
        "anti_alias_hz",
    ];
    let loop_values = ["0.0", "2.0", "3.5", "-1.0", "nan", "inf", "40.0", "2000.0"];
    let mut own = SplitMix64::new(0x10_0b5);
    let (mut ran, mut refused) = (0, 0);
    for _ in 0..120 {
        let n = (rng.next_u64() % 5) as usize;
        let mut text = String::from(
            "[catenary]\nspans = 10\n[stats]\nskip_start_spans = 4\nskip_end_spans = 2\n[train]\nstart_m = 30.0\n",
        );
        for i in 0..n {
            let pick = rng.next_u64() % 10;
            let d = match pick {
                0 => "nan".to_string(),
                1 => "-3.0".to_string(),
                2 => "1e300".to_string(),
                _ if i == 0 && pick < 8 => "0.0".to_string(),
                _ => format!("{:?}", (rng.next_u64() % 400) as f64 / 10.0 * i as f64),
            };
            text.push_str(&format!("[[train.pantographs]]\noffset_m = {d}\n"));
            let p = presets[(rng.next_u64() % presets.len() as u64) as usize];
            if !p.is_empty() && (i > 0 || rng.next_u64().is_multiple_of(4)) {
                text.push_str(&format!("preset = \"{p}\"\n"));
            }
            let c = controllers[(rng.next_u64() % controllers.len() as u64) as usize];
            if !c.is_empty() && (i > 0 || rng.next_u64().is_multiple_of(4)) {
                text.push_str(&format!("controller = \"{c}\"\n"));
            }
            for k in loop_keys {
                if own.next_u64().is_multiple_of(4) && (i > 0 || own.next_u64().is_multiple_of(4)) {
                    let v = loop_values[(own.next_u64() % loop_values.len() as u64) as usize];
                    text.push_str(&format!("{k} = {v}\n"));
                }
            }
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| match Scenario::from_toml_str(&text) {
            Ok(s) => {
                let cat = build::catenary(&s).map_err(|e| e.to_string())?;
                match run::attempt(&s, cat, Recording::Minimal, &Models::default()) {
                    Ok(o) => {
                        assert_eq!(
                            o.pantographs.len(),
                            if s.pantograph_count() > 1 {
                                s.pantograph_count()
                            } else {
                                0
                            }
                        );
                        Ok(())
                    }
                    Err(e) => Err(e.to_string()),
                }
            }
            Err(e) => Err(e.to_string()),
        }));
        match outcome {
            Ok(Ok(())) => ran += 1,
            Ok(Err(m)) => {
                refused += 1;
                assert!(
                    m.contains("train.pantographs")
                        || m.contains("control.")
                        || m.contains("pantograph.")
                        || m.contains("solver.")
                        || m.contains("line "),
                    "{text}\n→ {m}"
                );
            }
            Err(_) => panic!("panicked on\n{text}"),
        }
    }
    println!("fuzzed tables: {ran} ran, {refused} refused");
    assert!(ran > 10 && refused > 10, "{ran} ran, {refused} refused");
}

/// The example of docs/pantographs.md reads and runs, with two pantographs.
#[test]
fn the_documented_example_runs() {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../docs/examples/pantographs/two-pantographs.toml");
    let s = Scenario::load_with_overrides(Some(&path), &[] as &[(&str, &str)]).unwrap();
    assert_eq!(s.pantograph_count(), 2);
    let r = run(&s, Recording::Minimal);
    assert_eq!(r.pantographs.len(), 2);
    assert!(r.assessment.verdict.is_ok());
}

/// A scenario derived from a valid one by setting a controller that needs a plant model (as
/// sweeps and the study do) is refused when it runs, and the models are not identified for
/// several pantographs.
#[test]
fn derived_scenarios_with_model_controllers_are_refused() {
    let mut s = load(&table(&[(0.0, ""), (31.0, "")]), &[]).unwrap();
    s.control.controller = ControllerKind::Dmc;
    let cat = build::catenary(&s).unwrap();
    let e = run::attempt(&s, cat.clone(), Recording::Minimal, &Models::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("control.controller") && e.contains("\"dmc\""),
        "{e}"
    );
    let e = Models::identify(&s, cat).unwrap_err().to_string();
    assert!(e.contains("train.pantographs"), "{e}");
}

/// A run in which only a trailing pantograph loses contact says so: at 301 km/h on the default
/// line, 31 m apart, the leading pantograph keeps contact and the trailing one does not; the
/// run's verdict is `contact-loss`, its detail naming pantograph 2, while the leading
/// pantograph's own verdict is `ok`.
#[test]
fn a_trailing_pantograph_losing_contact_makes_the_run_say_so() {
    let s = load(
        &table(&[(0.0, ""), (31.0, "")]),
        &[("train.speed_kmh", "301")],
    )
    .unwrap();
    let r = run(&s, Recording::Minimal);
    let (a, b) = (&r.pantographs[0], &r.pantographs[1]);
    println!(
        "301 km/h: leading loss {:.3} % ({}), trailing loss {:.3} % ({}); run: {} — {}",
        a.stats.contact_loss_pct,
        a.assessment.verdict,
        b.stats.contact_loss_pct,
        b.assessment.verdict,
        r.assessment.verdict,
        r.assessment.detail
    );
    assert!(a.assessment.verdict.is_ok());
    assert_eq!(b.assessment.verdict, pcs_sim::verdict::Verdict::ContactLoss);
    assert_eq!(r.assessment.verdict, pcs_sim::verdict::Verdict::ContactLoss);
    assert!(r
        .assessment
        .detail
        .starts_with("pantograph 2 (31 m behind the leading one): loss of contact"));
    // The run's own statistics stay the leading pantograph's.
    assert_eq!(r.stats.std_n.to_bits(), a.stats.std_n.to_bits());
}

/// `run::rewindow_pantographs` judges a pantograph that took no torque as the run does: against
/// its own growth ratio, not that of the same train without control. Here the leading
/// pantograph runs PID and the trailing one (31 m behind) none, so the train without control
/// is another run and its trailing growth ratio another number; rewindowed to the run's own
/// window, each pantograph's assessment must be the run's to the bit. (PID at
/// `control.gain_scale = 0.1`, stable on the default line.)
#[test]
fn rewindow_judges_a_passive_pantograph_against_itself() {
    let text = format!(
        "[control]\ncontroller = \"pid\"\ngain_scale = 0.1\n{}",
        table(&[(0.0, ""), (31.0, "controller = \"none\"")])
    );
    let s = load(&text, &[]).unwrap();
    let cat = build::catenary(&s).unwrap();
    let plant = build::plant(&s, cat.clone()).unwrap();
    let r = run::attempt(&s, cat, Recording::Minimal, &Models::default()).unwrap();
    let trailing = &r.pantographs[1].assessment;
    assert_eq!(
        trailing.reference_growth_ratio.to_bits(),
        trailing.growth_ratio.to_bits(),
        "the run judges the passive pantograph against itself"
    );
    let each = run::rewindow_pantographs(&r, &s, &plant).unwrap();
    for (k, (stats, a)) in each.iter().enumerate() {
        let direct = &r.pantographs[k];
        assert_eq!(stats, &direct.stats, "pantograph {}", k + 1);
        assert_eq!(a.verdict, direct.assessment.verdict, "pantograph {}", k + 1);
        assert_eq!(a.detail, direct.assessment.detail, "pantograph {}", k + 1);
        assert_eq!(
            a.reference_growth_ratio.to_bits(),
            direct.assessment.reference_growth_ratio.to_bits(),
            "pantograph {}: rewindow's reference {} against the run's {}",
            k + 1,
            a.reference_growth_ratio,
            direct.assessment.reference_growth_ratio
        );
    }
}
