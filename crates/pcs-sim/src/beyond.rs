//! Beyond the paper: the experiments of `pcsim beyond` (`docs/beyond.md`). On the default paper
//! plant and line with a torque limit on every controller: the plant's measured response; the
//! held-out study of the named controller ([`crate::heldout`]); the delay sweep of the
//! contenders (the paper's controllers, a PID tuned per delay case, the online repetitive
//! controller and the trip-learning ILC) over sensor, actuator and combined delays; the traces
//! and the ILC's learning curve at 20 ms + 20 ms; the robustness cases (the single-map ILC
//! learned afresh on changed plants, and a second, lumped plant).
//!
//! No I/O here: [`Beyond`] holds the set-up shared by the steps and each step returns typed
//! rows; the `pcsim beyond` command writes the files, figures and the summary. Every list of
//! independent runs is a [`Grid`] (results in a fixed order whatever the thread count).

use crate::grid::{Grid, JobObserver};
use crate::heldout::{self, Condition, HeldoutStudy};
use crate::run::{self, Recording, RunOutput};
use crate::scenario::{ActsOn, ControllerKind, PantographPreset, RepetitiveLearning, Scenario};
use crate::study::DelayMode;
use crate::tuning::{self, IlcOutcome, IlcSettings, PidSearch, RepetitiveSettings, TunedPid};
use crate::verdict::Verdict;
use crate::{build, SimError};
use pcs_control::ilc::SafeguardAction;
use pcs_control::repetitive::ResponsePoint;
use pcs_control::Gains;
use pcs_model::catenary::Catenary;
use std::sync::Arc;

/// What `pcsim beyond` runs.
#[derive(Debug, Clone, PartialEq)]
pub struct BeyondOptions {
    /// Coarser grid (delays 0, 10, 20, 30 ms; PID budget 16; fewer robustness cases; 7 of the
    /// held-out conditions, no re-learned column).
    pub quick: bool,
    /// Actuator torque limit for every controller, N m (`control.torque_limit_nm`).
    pub torque_limit_nm: f64,
    /// Learning trips per speed band of the named controller (default: the scenario's
    /// `control.ilc.trips`) and of the single-map learning-trip figures (default 8).
    pub trips: Option<u32>,
    /// Runs of the Nelder–Mead PID search per delay case (ignored with `quick`: 16).
    pub pid_budget: usize,
}

impl Default for BeyondOptions {
    fn default() -> Self {
        BeyondOptions {
            quick: false,
            torque_limit_nm: 200.0,
            trips: None,
            pid_budget: 40,
        }
    }
}

/// A column of the delay sweep: a controller and how it is set up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contender {
    /// A controller of the scenario, with the scenario's settings.
    Scenario(ControllerKind),
    /// PID with the gains tuned for the delay case ([`tuning::tune_pid`]).
    TunedPid,
    /// The repetitive controller learning online within the run ([`tuning::run_repetitive`];
    /// `control.ilc.learning = "online"`), `online-repetitive` in the tables.
    RepetitiveOnline,
    /// The named controller as a scenario runs it (repetitive, trip learning in speed bands
    /// around the run's speed, never at it), then the run itself, a trip it did not learn from.
    Ilc,
}

impl Contender {
    /// The name in the tables and figures.
    pub fn name(self) -> &'static str {
        match self {
            Contender::Scenario(k) => k.name(),
            Contender::TunedPid => "tuned-pid",
            Contender::RepetitiveOnline => "online-repetitive",
            Contender::Ilc => "ilc",
        }
    }

    /// The controller the contender runs.
    pub fn kind(self) -> ControllerKind {
        match self {
            Contender::Scenario(k) => k,
            Contender::TunedPid => ControllerKind::Pid,
            Contender::RepetitiveOnline | Contender::Ilc => ControllerKind::Repetitive,
        }
    }
}

/// The contenders compared, in table order.
pub const CONTENDERS: [Contender; 8] = [
    Contender::Scenario(ControllerKind::None),
    Contender::Scenario(ControllerKind::Pid),
    Contender::Scenario(ControllerKind::FuzzyPid),
    Contender::Scenario(ControllerKind::ImprovedFuzzyPid),
    Contender::Scenario(ControllerKind::DmcFuzzyPid),
    Contender::TunedPid,
    Contender::RepetitiveOnline,
    Contender::Ilc,
];

/// The contenders whose traces at 20 ms + 20 ms are drawn.
pub const TRACE_CONTENDERS: [Contender; 5] = [
    Contender::Scenario(ControllerKind::None),
    Contender::Scenario(ControllerKind::DmcFuzzyPid),
    Contender::TunedPid,
    Contender::RepetitiveOnline,
    Contender::Ilc,
];

/// The delay of the traces, the learning curve and the robustness cases, ms in each of the
/// sensor and the actuator.
pub const HEADLINE_DELAY_MS: f64 = 20.0;

/// Other units of the pantograph type among the held-out conditions (the fleet view).
pub const HELDOUT_FLEET_UNITS: usize = 3;

/// Frequencies of the response identification, Hz: every 0.25 Hz from 0.25 to 25 Hz.
pub fn response_freqs() -> Vec<f64> {
    (1..=100).map(|i| i as f64 * 0.25).collect()
}

/// The default paper plant (multibody pantograph) with the `--set` pairs `sets`.
pub fn scenario(sets: &[(&str, String)]) -> Result<Scenario, SimError> {
    let mut v: Vec<(&str, String)> = vec![("pantograph.preset", "multibody".to_string())];
    v.extend(sets.iter().cloned());
    Ok(Scenario::from_toml_with_overrides(None, &v)?)
}

/// `s` with the sensor and actuator delays, ms.
pub fn with_delays(s: &Scenario, sensor_ms: f64, actuator_ms: f64) -> Scenario {
    let mut s = s.clone();
    s.control.sensor_delay_ms = sensor_ms;
    s.control.actuator_delay_ms = actuator_ms;
    s
}

/// The verdict of a run that returned an error: `diverged` when it stopped (a numerical
/// failure or the end stop), `invalid` when the case could not be built.
pub fn verdict_of_error(e: &SimError) -> Verdict {
    if e.failure_kind().is_some() {
        Verdict::Diverged
    } else {
        Verdict::Invalid
    }
}

/// One row of `sigma_vs_delay.csv`: a contender in a delay case.
#[derive(Debug, Clone)]
pub struct SigmaRow {
    /// Where the delay sits.
    pub mode: DelayMode,
    /// The delay, ms (in each delayed element).
    pub delay_ms: f64,
    /// The contender.
    pub contender: Contender,
    /// σ of the 20 Hz force, N (NaN: the run failed).
    pub sigma_n: f64,
    /// Loss of contact, %.
    pub loss_pct: f64,
    /// Largest |torque|, N m.
    pub torque_max_nm: f64,
    /// The run's verdict ([`crate::verdict`]).
    pub verdict: Verdict,
}

impl SigmaRow {
    fn of(
        mode: DelayMode,
        delay_ms: f64,
        contender: Contender,
        r: &Result<RunOutput, SimError>,
    ) -> Self {
        match r {
            Ok(o) => SigmaRow {
                mode,
                delay_ms,
                contender,
                sigma_n: o.stats.std_n,
                loss_pct: o.stats.contact_loss_pct,
                torque_max_nm: o.torque_max_nm,
                verdict: o.verdict(),
            },
            Err(e) => SigmaRow {
                mode,
                delay_ms,
                contender,
                sigma_n: f64::NAN,
                loss_pct: f64::NAN,
                torque_max_nm: f64::NAN,
                verdict: verdict_of_error(e),
            },
        }
    }
}

/// One delay case of the sweep: every contender's row (in [`CONTENDERS`] order) and the PID
/// gains tuned for it.
#[derive(Debug, Clone)]
pub struct DelayCase {
    /// Where the delay sits.
    pub mode: DelayMode,
    /// The delay, ms.
    pub delay_ms: f64,
    /// One row per contender.
    pub rows: Vec<SigmaRow>,
    /// The tuned PID of the case.
    pub tuned: TunedPid,
}

/// Whether the ILC beats every other contender in the delay cases (a contact-losing or
/// not-ok run of another contender counts as beaten).
#[derive(Debug, Clone, Default)]
pub struct IlcComparison {
    /// (case, contender) pairs where the ILC's ok run beats the other.
    pub beaten: usize,
    /// The pairs where it does not: mode, delay (ms), contender.
    pub not_beaten: Vec<(DelayMode, f64, Contender)>,
    /// The cases where the ILC's run is not ok: mode, delay (ms), verdict.
    pub ilc_not_ok: Vec<(DelayMode, f64, Verdict)>,
}

/// One robustness case: the single-map ILC learned afresh on a changed plant.
#[derive(Debug, Clone, Default)]
pub struct RobustnessRow {
    /// The case.
    pub name: String,
    /// σ without control, N.
    pub none_sigma: f64,
    /// Loss of contact without control, %.
    pub none_loss: f64,
    /// σ of the measured trip, N.
    pub sigma: f64,
    /// Its loss of contact, %.
    pub loss: f64,
    /// Its largest |torque|, N m.
    pub torque_max: f64,
    /// First trip whose σ is at most half the uncontrolled σ.
    pub trips_to_half: Option<usize>,
    /// max over f of |Q(1 − γ P_case/P_nominal)| from the case's own measured response (NaN in
    /// quick mode).
    pub convergence: f64,
    /// Bands flagged as growing at the last update.
    pub growing: String,
    /// What the safeguard did (rejections, best trip, final gain).
    pub safeguard: String,
    /// σ (N) and loss of contact (%) of each trip.
    pub per_trip: Vec<(f64, f64)>,
    /// The measured trip's verdict, or why the case failed.
    pub status: String,
}

impl RobustnessRow {
    fn failed(name: &str, m: String) -> Self {
        RobustnessRow {
            name: name.to_string(),
            none_sigma: f64::NAN,
            none_loss: f64::NAN,
            sigma: f64::NAN,
            loss: f64::NAN,
            torque_max: f64::NAN,
            convergence: f64::NAN,
            status: m,
            ..RobustnessRow::default()
        }
    }
}

/// The ILC's learning curve at 20 ms + 20 ms.
#[derive(Debug, Clone)]
pub struct LearningCurve {
    /// The learning trips and the measured one.
    pub outcome: IlcOutcome,
    /// The same trip without control.
    pub none: RunOutput,
}

/// The set-up every step shares: the plant, its line, its measured response and the learning
/// settings.
#[derive(Debug, Clone)]
pub struct Beyond {
    /// What runs.
    pub options: BeyondOptions,
    /// The default paper plant with the torque limit.
    pub base: Scenario,
    /// Its line, built once.
    pub catenary: Arc<Catenary>,
    /// The single-map setting (one map at the run's own speed, the earlier settings) of the
    /// learning-trip figures (learning curve, re-learned robustness), with the plant's
    /// response ([`Beyond::response`]).
    pub ilc: IlcSettings,
    /// The named controller's learning trips per band (the held-out runs, the ilc column).
    pub trips: u32,
}

impl Beyond {
    /// Builds the plant and its line and measures the plant's response, once, on the nominal
    /// plant (no delay).
    pub fn new(options: BeyondOptions) -> Result<Beyond, SimError> {
        let limit = options.torque_limit_nm.to_string();
        let base = scenario(&[("control.torque_limit_nm", limit)])?;
        let catenary = build::catenary(&base)?;
        let response =
            tuning::frequency_response(&base, catenary.clone(), &response_freqs(), 20.0)?;
        let mut ilc = IlcSettings::with_response(response);
        ilc.trips = options.trips.unwrap_or(8);
        let trips = options.trips.unwrap_or(base.control.ilc.trips);
        Ok(Beyond {
            options,
            base,
            catenary,
            ilc,
            trips,
        })
    }

    /// The plant's torque → force response at [`response_freqs`], measured once on the
    /// nominal plant (no delay): the model of every learning controller here.
    pub fn response(&self) -> &[ResponsePoint] {
        &self.ilc.response
    }

    /// The delays of the sweep, ms.
    pub fn delays_ms(&self) -> Vec<f64> {
        if self.options.quick {
            vec![0.0, 10.0, 20.0, 30.0]
        } else {
            (0..=6).map(|i| i as f64 * 5.0).collect()
        }
    }

    /// Runs of the PID search per delay case.
    pub fn pid_budget(&self) -> usize {
        if self.options.quick {
            16
        } else {
            self.options.pid_budget
        }
    }

    /// The delay cases, in table order: for each delay, sensor, actuator, both.
    pub fn delay_cases(&self) -> Vec<(DelayMode, f64)> {
        let mut cases = Vec::new();
        for d in self.delays_ms() {
            for m in DelayMode::MODES {
                cases.push((m, d));
            }
        }
        cases
    }

    /// The nominal scenario of the held-out study: the base with the named controller (trip
    /// learning in speed bands), 20 ms sensor + 20 ms actuator delay, sensor noise 0.5 N and
    /// [`Beyond::trips`] learning trips per band.
    pub fn heldout_base(&self) -> Scenario {
        let mut s = with_delays(&self.base, HEADLINE_DELAY_MS, HEADLINE_DELAY_MS);
        s.control.controller = ControllerKind::Repetitive;
        s.control.ilc.learning = RepetitiveLearning::Trips;
        s.control.ilc.trips = self.trips;
        s.control.sensor_noise_n = 0.5;
        s
    }

    /// The held-out conditions: [`heldout::conditions`] with [`HELDOUT_FLEET_UNITS`] fleet
    /// units; with `quick` the speeds 190, 200 and 210 km/h, the speed varying within the trip
    /// (195 → 205 km/h), the support-height errors, k_eq × 1.1 and the first fleet unit.
    pub fn heldout_conditions(&self) -> Vec<Condition> {
        let all = heldout::conditions(&self.heldout_base(), HELDOUT_FLEET_UNITS);
        if !self.options.quick {
            return all;
        }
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

    /// The headline: held-out trips of `conditions` with maps learned once on the nominal line
    /// ([`Beyond::heldout_base`]), with the re-learned column unless `quick`.
    pub fn heldout(&self, conditions: &[Condition]) -> Result<HeldoutStudy, SimError> {
        let hb = self.heldout_base();
        let settings = build::ilc_settings(&hb, self.response());
        heldout::run_heldout(
            &hb,
            self.catenary.clone(),
            &settings,
            conditions,
            !self.options.quick,
        )
    }

    /// One run of `contender` on `s`, with the tuned gains `tuned` (for [`Contender::TunedPid`]).
    pub fn run(
        &self,
        s: &Scenario,
        contender: Contender,
        tuned: Gains,
        recording: Recording,
    ) -> Result<RunOutput, SimError> {
        let cat = self.catenary.clone();
        match contender {
            Contender::TunedPid => tuning::run_pid(s, cat, tuned, recording),
            Contender::RepetitiveOnline => {
                let online = RepetitiveSettings::with_response(self.response().to_vec());
                tuning::run_repetitive(s, cat, &online, recording)
            }
            Contender::Ilc => {
                let mut s = s.clone();
                s.control.controller = ControllerKind::Repetitive;
                s.control.ilc.learning = RepetitiveLearning::Trips;
                s.control.ilc.trips = self.trips;
                let models = run::Models {
                    frequency_response: Some(self.response().to_vec()),
                    ..run::Models::default()
                };
                run::run_on_with_models(&s, cat, recording, &models)
            }
            Contender::Scenario(k) => {
                let mut s = s.clone();
                s.control.controller = k;
                run::run_on(&s, cat, recording)
            }
        }
    }

    /// The delay sweep: in each case of [`Beyond::delay_cases`], the PID tuned for it and every
    /// contender's run, the cases on the grid runner. `observer` sees each case start and
    /// finish and can ask to stop: the cases not yet started are then left out (`None`), the
    /// running ones finish.
    pub fn delay_sweep(&self, observer: &dyn JobObserver<DelayCase>) -> Vec<Option<DelayCase>> {
        let budget = self.pid_budget();
        Grid::current().run(&self.delay_cases(), observer, |_, &(mode, d)| {
            let (ts, ta) = mode.delays_ms(d);
            let s = with_delays(&self.base, ts, ta);
            let tuned = tuning::tune_pid(
                &s,
                self.catenary.clone(),
                &PidSearch {
                    budget,
                    ..PidSearch::default()
                },
            );
            let rows = CONTENDERS
                .iter()
                .map(|&c| {
                    let r = self.run(&s, c, tuned.gains, Recording::Minimal);
                    SigmaRow::of(mode, d, c, &r)
                })
                .collect();
            DelayCase {
                mode,
                delay_ms: d,
                rows,
                tuned,
            }
        })
    }

    /// The scenario of the traces and the learning curve: the base at 20 ms + 20 ms.
    pub fn headline_scenario(&self) -> Scenario {
        with_delays(&self.base, HEADLINE_DELAY_MS, HEADLINE_DELAY_MS)
    }

    /// The full traces (every fourth step) of [`TRACE_CONTENDERS`] at 20 ms + 20 ms, the tuned
    /// PID with the gains of the sweep's case (`cases`) at that delay in both.
    pub fn traces(&self, cases: &[DelayCase]) -> Vec<(Contender, Result<RunOutput, SimError>)> {
        let tuned22 = cases
            .iter()
            .find(|c| c.mode == DelayMode::Both && c.delay_ms == HEADLINE_DELAY_MS)
            .map(|c| c.tuned.gains)
            .unwrap_or_default();
        let mut s22f = self.headline_scenario();
        s22f.output.trace_every = 4;
        Grid::current().map(&TRACE_CONTENDERS, |_, &c| {
            (c, self.run(&s22f, c, tuned22, Recording::Full))
        })
    }

    /// The single-map ILC's learning curve at 20 ms + 20 ms (at least 8 learning trips, 20
    /// unless `quick`) and the same trip without control.
    pub fn learning_curve(&self) -> Result<LearningCurve, SimError> {
        let s22 = self.headline_scenario();
        let mut ilc_long = self.ilc.clone();
        ilc_long.trips = self.ilc.trips.max(if self.options.quick { 8 } else { 20 });
        let outcome = tuning::run_ilc(&s22, self.catenary.clone(), &ilc_long, Recording::Minimal)?;
        let none = run::run_on(&s22, self.catenary.clone(), Recording::Minimal)?;
        Ok(LearningCurve { outcome, none })
    }

    /// Robustness at 20 ms + 20 ms, without retuning (the response curve of the nominal plant):
    /// the single-map ILC on k_eq and the contact stiffness × 0.8 and × 1.2, 160 and 250 km/h,
    /// the span ± 0.5 m, sensor noise 1 and 5 N (`quick`: the first five cases); then the
    /// lumped dsa250 with the force on its lower frame, masses × 0.8 and × 1.2 (`quick`: the
    /// nominal masses), with its own response curve measured once on its nominal masses.
    pub fn robustness(&self) -> Result<Vec<RobustnessRow>, SimError> {
        let base = &self.base;
        let ilc = &self.ilc;
        let quick = self.options.quick;
        let c = base.catenary_values();
        let keq = c.properties.k_eq_n_per_m;
        let kc = base.contact.stiffness;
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
        for sp in [c.properties.span_m - 0.5, c.properties.span_m + 0.5] {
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
        if quick {
            cases.truncate(5);
        }
        let limit = base.control.torque_limit_nm.unwrap_or(200.0).to_string();
        let mut rows: Vec<RobustnessRow> = Grid::current().map(&cases, |_, (name, sets)| {
            let mut v: Vec<(&str, String)> = vec![
                ("control.torque_limit_nm", limit.clone()),
                ("control.sensor_delay_ms", "20".into()),
                ("control.actuator_delay_ms", "20".into()),
            ];
            v.extend(sets.iter().cloned());
            guarded(name, || match scenario(&v) {
                Ok(s) => one_robust(name, s, ilc, quick),
                Err(e) => RobustnessRow::failed(name, e.to_string()),
            })
        });
        // Second plant: the lumped dsa250 with the force on its lower frame, masses ±20 %, with
        // its own response curve measured once on its nominal masses.
        let lumped = |f: f64| -> Result<Scenario, SimError> {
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
        let factors: &[f64] = if quick { &[1.0] } else { &[1.0, 0.8, 1.2] };
        let lrows: Vec<RobustnessRow> = Grid::current().map(factors, |_, &f| {
            let name = if f == 1.0 {
                "dsa250 lumped (lower frame)".to_string()
            } else {
                format!("dsa250 masses ×{f}")
            };
            match lumped(f) {
                Ok(s) => guarded(&name, || one_robust(&name, s, &ilc_l, quick)),
                Err(e) => RobustnessRow::failed(&name, e.to_string()),
            }
        });
        rows.extend(lrows);
        Ok(rows)
    }
}

/// Whether the ILC beats every other contender in every delay case (a contact-losing or not-ok
/// run of another contender counts as beaten).
pub fn ilc_comparison(cases: &[DelayCase]) -> IlcComparison {
    let mut out = IlcComparison::default();
    for case in cases {
        let Some(il) = case.rows.iter().find(|r| r.contender == Contender::Ilc) else {
            continue;
        };
        if !il.verdict.is_ok() {
            out.ilc_not_ok.push((il.mode, il.delay_ms, il.verdict));
            continue;
        }
        for r in case.rows.iter().filter(|r| r.contender != Contender::Ilc) {
            let ok = il.verdict.is_ok()
                && il.loss_pct == 0.0
                && (!r.verdict.is_ok() || r.loss_pct > 0.0 || il.sigma_n < r.sigma_n);
            if ok {
                out.beaten += 1;
            } else {
                out.not_beaten.push((r.mode, r.delay_ms, r.contender));
            }
        }
    }
    out
}

/// Runs a robustness case, turning a panic of the model code into a row that says so instead of
/// aborting the whole experiment.
fn guarded(name: &str, f: impl FnOnce() -> RobustnessRow) -> RobustnessRow {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|_| {
        RobustnessRow::failed(name, "panic in the model code (see stderr)".into())
    })
}

/// The predicted convergence factor `max_f |Q(f) (1 − γ P_case(f)/P_model(f))|` over the
/// identified frequencies.
pub fn convergence_factor(ilc: &IlcSettings, case: &[ResponsePoint]) -> f64 {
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

fn one_robust(name: &str, s: Scenario, ilc: &IlcSettings, quick: bool) -> RobustnessRow {
    let fail = |m: String| RobustnessRow::failed(name, m);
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
    RobustnessRow {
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

/// The name of a safeguard action in the tables.
pub fn action_name(a: SafeguardAction) -> &'static str {
    use SafeguardAction as A;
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
pub fn safeguard_summary(trips: &[tuning::IlcTrip]) -> String {
    use SafeguardAction as A;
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

    #[test]
    fn contenders_dispatch_by_kind_and_keep_their_table_names() {
        // The paper's controllers under their scenario names, then the three set up here.
        for c in &CONTENDERS[..5] {
            assert!(matches!(c, Contender::Scenario(_)));
            assert_eq!(c.name(), c.kind().name());
        }
        let own: Vec<&str> = CONTENDERS[5..].iter().map(|c| c.name()).collect();
        assert_eq!(own, ["tuned-pid", "online-repetitive", "ilc"]);
        // One name per thing: "repetitive" alone is the scenario's named controller (trip
        // learning by default), which is the `ilc` column here; no column takes its name.
        assert!(CONTENDERS.iter().all(|c| c.name() != "repetitive"));
        assert_eq!(Contender::TunedPid.kind(), ControllerKind::Pid);
        assert_eq!(Contender::Ilc.kind(), ControllerKind::Repetitive);
        assert_eq!(
            Contender::RepetitiveOnline.kind(),
            ControllerKind::Repetitive
        );
        assert!(TRACE_CONTENDERS.iter().all(|c| CONTENDERS.contains(c)));
    }

    fn row(mode: DelayMode, c: Contender, sigma: f64, loss: f64, v: Verdict) -> SigmaRow {
        SigmaRow {
            mode,
            delay_ms: 10.0,
            contender: c,
            sigma_n: sigma,
            loss_pct: loss,
            torque_max_nm: 1.0,
            verdict: v,
        }
    }

    #[test]
    fn the_ilc_comparison_counts_by_hand() {
        use Contender as C;
        use ControllerKind as K;
        let tuned = TunedPid {
            gains: Gains::default(),
            sigma_n: 1.0,
            evaluations: 1,
        };
        let m = DelayMode::Sensor;
        let cases = vec![
            DelayCase {
                mode: m,
                delay_ms: 10.0,
                rows: vec![
                    // Beaten: higher σ; beaten: loses contact; beaten: not ok; not beaten: lower σ.
                    row(m, C::Scenario(K::None), 9.0, 0.0, Verdict::Ok),
                    row(m, C::Scenario(K::Pid), 1.0, 2.0, Verdict::Ok),
                    row(m, C::TunedPid, f64::NAN, f64::NAN, Verdict::Diverged),
                    row(m, C::RepetitiveOnline, 1.5, 0.0, Verdict::Ok),
                    row(m, C::Ilc, 2.0, 0.0, Verdict::Ok),
                ],
                tuned,
            },
            DelayCase {
                mode: DelayMode::Both,
                delay_ms: 30.0,
                rows: vec![
                    row(DelayMode::Both, C::Scenario(K::None), 9.0, 0.0, Verdict::Ok),
                    row(DelayMode::Both, C::Ilc, 2.0, 0.0, Verdict::Growing),
                ],
                tuned,
            },
        ];
        let c = ilc_comparison(&cases);
        assert_eq!(c.beaten, 3);
        assert_eq!(c.not_beaten, [(m, 10.0, C::RepetitiveOnline)]);
        assert_eq!(c.ilc_not_ok.len(), 1);
        assert_eq!(c.ilc_not_ok[0].2, Verdict::Growing);
    }

    #[test]
    fn the_quick_plan_is_the_coarse_grid() {
        let b = Beyond {
            options: BeyondOptions {
                quick: true,
                ..BeyondOptions::default()
            },
            base: scenario(&[]).unwrap(),
            catenary: build::catenary(
                &scenario(&[
                    ("catenary.spans", "12".into()),
                    ("train.start_m", "17".into()),
                    ("stats.skip_start_spans", "4".into()),
                    ("stats.skip_end_spans", "2".into()),
                ])
                .unwrap(),
            )
            .unwrap(),
            ilc: IlcSettings::with_response(Vec::new()),
            trips: 6,
        };
        assert_eq!(b.delays_ms(), [0.0, 10.0, 20.0, 30.0]);
        assert_eq!(b.pid_budget(), 16);
        let cases = b.delay_cases();
        assert_eq!(cases.len(), 12);
        assert_eq!(cases[0], (DelayMode::Sensor, 0.0));
        assert_eq!(cases[5], (DelayMode::Both, 10.0));
        assert_eq!(b.heldout_conditions().len(), 7);
        let hb = b.heldout_base();
        assert_eq!(hb.control.controller, ControllerKind::Repetitive);
        assert_eq!(hb.control.ilc.trips, 6);
        assert_eq!(
            (hb.control.sensor_delay_ms, hb.control.actuator_delay_ms),
            (20.0, 20.0)
        );
    }
}
