//! One run of a scenario: the closed loop over the plant, its trace and its statistics.

use crate::build;
use crate::metrics::{self, ContactStats};
use crate::scenario::{DelayStart, Scenario};
use crate::session::{self, LoopConfig, Observer, Session, StepView};
use crate::verdict::{self, Assessment, Limits, Verdict};
use crate::SimError;
use pcs_control::repetitive::ResponsePoint;
use pcs_control::{ControlInput, Controller};
use pcs_model::catenary::line::Spacing;
use pcs_model::catenary::Catenary;
use pcs_model::plant::{Plant, PlantState};
use std::borrow::Borrow;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

pub use crate::session::RunFailure;

/// What a run records besides the force and position needed for the statistics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Recording {
    /// Force and position only (sweeps).
    #[default]
    Minimal,
    /// Every trace column, decimated by `output.trace_every`.
    Full,
    /// As [`Recording::Minimal`], without the support uplift ([`RunOutput::max_support_uplift_mm`]
    /// is NaN): for runs whose uplift nobody reads (learning trips, the reference runs of the
    /// verdicts). Everything else is the same to the bit.
    NoUplift,
    /// As [`Recording::NoUplift`], and a run with torque makes no reference run for its verdict
    /// (the reference ratio is NaN, the growth ratio alone is tested): for learning trips, whose
    /// verdict nobody reads. Everything else is the same to the bit.
    Trip,
}

/// Time series of a run (SI units; decimated for the full columns). The leading pantograph's
/// own columns are [`Trace::pantograph`], of the type every pantograph's trace has
/// ([`PantographOutput::trace`]): `trace.pantograph.contact_force_n`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// Time, s.
    pub time_s: Vec<f64>,
    /// The leading pantograph's position, forces, heights and torque.
    pub pantograph: PantographTrace,
    /// Error the controller saw (after the sensor delay), N.
    pub controller_input_n: Vec<f64>,
    /// Lower-arm angle, rad (multibody only; empty otherwise).
    pub lower_arm_angle_rad: Vec<f64>,
    /// Scheduled gains (Kp, Ki, Kd) of the controller, where it has them (empty otherwise).
    pub gains: Vec<[f64; 3]>,
}

/// Result of a run.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// The trace (full columns only with [`Recording::Full`]; the force and position always at
    /// every step).
    pub trace: Trace,
    /// Contact-force statistics over the window.
    pub stats: ContactStats,
    /// Largest dynamic uplift of the wire at a support while the pantograph is in the window,
    /// mm: the larger of the wire's dynamic height at the contact point as the pantograph
    /// passes each support, and the modal displacement of the two supports on either side of
    /// the pantograph, sampled every 4 steps.
    pub max_support_uplift_mm: f64,
    /// Plant steps taken.
    pub steps: u64,
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Wall-clock time of the time loop (modes excluded), s.
    pub wall_s: f64,
    /// Number of catenary modes.
    pub modes: usize,
    /// RMS of the applied control torque over the window, N m.
    pub torque_rms_nm: f64,
    /// Largest |applied torque| over the window, N m.
    pub torque_max_nm: f64,
    /// The step-response model a DMC controller ran with (identified, passed in, or loaded from
    /// `control.dmc.step_response_csv`), with the run's loop delay; `None` for the other
    /// controllers. `pcsim run` writes it as `step_response.csv` ([`StepResponse::to_csv`]),
    /// which `control.dmc.step_response_csv` reads back.
    ///
    /// [`StepResponse::to_csv`]: crate::identify::StepResponse::to_csv
    pub step_response: Option<crate::identify::StepResponse>,
    /// The run's verdict and the figures behind it ([`crate::verdict`]).
    pub assessment: Assessment,
    /// Why the run stopped before the end of the line (`None`: it completed). A stopped run's
    /// trace ends at the last step before the failure; its statistics are NaN.
    pub failure: Option<RunFailure>,
    /// The statistics of the force as the controller measured it: [`MeasuredStats`].
    pub measured: MeasuredStats,
    /// The line maps a trip-learning controller played and the learning trips that produced
    /// them (no trips when the maps were read from `control.ilc.maps_csv` or handed in);
    /// `None` for the other controllers. `pcsim run` writes the maps as `line_maps.csv`.
    pub learned: Option<Arc<crate::learn::LearnedMaps>>,
    /// The contact force over each span of the line ([`metrics::SpanStats`]), computed after
    /// the run from the low-passed force at every step; the uplift at the supports only with
    /// [`Recording::Full`] (from the trace's wire height, NaN otherwise).
    pub spans: Vec<metrics::SpanStats>,
    /// With several pantographs (`[[train.pantographs]]` of two or more entries): each
    /// pantograph's figures, the leading one first (its figures are also the run's own above);
    /// empty with one pantograph. The run's [`RunOutput::assessment`] is then the leading
    /// pantograph's unless that is `ok` and another's is not: then it is the first such other
    /// pantograph's, its detail naming the pantograph.
    pub pantographs: Vec<PantographOutput>,
}

/// The figures of one pantograph of a run with several ([`RunOutput::pantographs`]).
#[derive(Debug, Clone)]
pub struct PantographOutput {
    /// Distance behind the leading pantograph, m.
    pub offset_m: f64,
    /// Its contact-force statistics over the statistics window (by its own position).
    pub stats: ContactStats,
    /// Its verdict: its contact loss and growth ratio, against its own growth ratio on the same
    /// train without control (against the run's own ratio when it took no torque).
    pub assessment: Assessment,
    /// RMS and largest |torque| applied on it over the window, N m.
    pub torque_rms_nm: f64,
    /// Largest |torque| applied on it over the window, N m.
    pub torque_max_nm: f64,
    /// Whether any torque was applied on it during the run (if not, its verdict's reference
    /// growth ratio is its own).
    pub torque_seen: bool,
    /// Its trace: contact force, 20 Hz force, head and wire displacement and torque, at the
    /// rows of the run's trace (every step without [`Recording::Full`]: the force and position
    /// only). Empty for the leading pantograph, whose columns are the run's
    /// ([`Trace::pantograph`]).
    pub trace: PantographTrace,
    /// Its force span by span along the line, by its own position (the leading one's are the
    /// run's [`RunOutput::spans`]; a trailing one's uplift is NaN).
    pub spans: Vec<metrics::SpanStats>,
}

/// The trace columns of one pantograph: the leading one's in [`Trace::pantograph`], a trailing
/// one's in [`PantographOutput::trace`]. The force and position are at every step without
/// [`Recording::Full`], the other columns empty; with it, every column at the trace's rows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PantographTrace {
    /// Its position, m.
    pub position_m: Vec<f64>,
    /// Contact force, N.
    pub contact_force_n: Vec<f64>,
    /// 20 Hz low-pass contact force (the statistics filter), N (full recording only).
    pub contact_force_filtered_n: Vec<f64>,
    /// Vertical position of the pan-head's contact surface, m, relative to the nominal wire
    /// level at the supports (positive up; not a height above the rail; full recording only).
    pub head_displacement_m: Vec<f64>,
    /// Vertical position of the wire at its contact point, m, relative to the nominal wire level
    /// at the supports (positive up: static sag, irregularity and dynamic motion together; full
    /// recording only).
    pub wire_displacement_m: Vec<f64>,
    /// Torque applied on it, N m (positive raises the head; full recording only).
    pub control_torque_nm: Vec<f64>,
    /// On a line with overlap spans: its forces on the ending and the starting rail of the
    /// overlap span it is over, N (their sum is its contact force; both 0 on one rail, which
    /// carries the whole contact force; full recording only). Empty on a line without
    /// overlaps. Not among [`Self::columns`].
    pub rail_forces_n: Vec<[f64; 2]>,
}

impl PantographTrace {
    /// The columns in file order (`trace.csv`): position, contact force, 20 Hz force, head and
    /// wire displacement, torque.
    pub fn columns(&self) -> [&[f64]; 6] {
        [
            &self.position_m,
            &self.contact_force_n,
            &self.contact_force_filtered_n,
            &self.head_displacement_m,
            &self.wire_displacement_m,
            &self.control_torque_nm,
        ]
    }
}

impl PantographTrace {
    /// [`PantographTrace::columns`], to move out.
    pub fn columns_mut(&mut self) -> [&mut Vec<f64>; 6] {
        [
            &mut self.position_m,
            &mut self.contact_force_n,
            &mut self.contact_force_filtered_n,
            &mut self.head_displacement_m,
            &mut self.wire_displacement_m,
            &mut self.control_torque_nm,
        ]
    }
}

/// Statistics of the *measured* contact force of a run: the delayed, noisy signal the controller
/// received (sensor noise and anti-alias filter included), at the controller's sample rate, each
/// sample placed at the position where its force was measured (`τs` earlier), low-passed with
/// the statistics filter (`[stats]`) and taken over the same window as [`RunOutput::stats`]. It
/// is what a learning controller on a line can judge a trip by; the simulated force is not.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MeasuredStats {
    /// σ of the low-passed measured force over the window, N (NaN when the window holds no
    /// measured sample, or the run stopped early).
    pub std_n: f64,
    /// Share of the window's measured samples with a measured force `<= 0`, %.
    pub contact_loss_pct: f64,
    /// Measured samples in the window.
    pub samples: usize,
}

impl RunOutput {
    /// The run's verdict.
    pub fn verdict(&self) -> Verdict {
        self.assessment.verdict
    }

    /// The run as a `Result`: a run that stopped early becomes its error (what [`run_on`] and
    /// the other `run_*` functions return).
    pub fn into_result(self) -> Result<RunOutput, SimError> {
        match self.failure {
            Some(f) => Err(f.error),
            None => Ok(self),
        }
    }
}

/// The loop settings of a scenario: the leading pantograph's and, with several pantographs,
/// each trailing one's own ([`Scenario::for_pantograph`]).
pub fn loop_config(s: &Scenario) -> LoopConfig {
    LoopConfig {
        steps_per_sample: s.steps_per_sample(),
        target_n: s.target_force_n(),
        sensor_delay: s.sensor_delay_samples(),
        actuator_delay: s.actuator_delay_samples(),
        actuator_tau_s: s.control.actuator_time_constant_ms * 1e-3,
        torque_limit_nm: s.control.torque_limit_nm,
        noise_n: s.control.sensor_noise_n,
        noise_seed: s.control.noise_seed,
        anti_alias_hz: s.control.anti_alias_hz,
        sensor_line_start_n: match s.control.delay_start.unwrap_or_default() {
            DelayStart::Static => 0.0,
            DelayStart::Zero => -s.target_force_n(),
        },
        dt_s: s.dt_s(),
        trailing: (1..s.pantograph_count())
            .map(|i| {
                let one = s.for_pantograph(i);
                crate::session::PantographSettings {
                    sensor_delay: one.sensor_delay_samples(),
                    actuator_delay: one.actuator_delay_samples(),
                    actuator_tau_s: one.control.actuator_time_constant_ms * 1e-3,
                    noise_n: one.control.sensor_noise_n,
                    anti_alias_hz: one.control.anti_alias_hz,
                }
            })
            .collect(),
    }
}

/// The statistics and the verdict of a completed run over the window and statistics settings
/// of `s`: the run's own scenario with other `[stats]` values (another window, cutoff or limits),
/// on `plant`, the run's plant. Computed from the force and position the run recorded at every
/// step, by the code of the run itself, so they equal those of the same run made with `s` to the
/// bit. The run must have completed and recorded at every step (`Recording::Minimal`, or `Full`
/// with `output.trace_every = 1`). The statistics are the leading pantograph's; with several
/// pantographs the verdict is the run's (the leading one's unless that is `ok` and another's is
/// not, as [`RunOutput::assessment`]), each pantograph judged over the window by its own position
/// ([`rewindow_pantographs`] gives each one's).
pub fn rewindow(
    out: &RunOutput,
    s: &Scenario,
    plant: &Plant,
) -> Result<(ContactStats, Assessment), SimError> {
    let mut all = rewindow_pantographs(out, s, plant)?.into_iter();
    let (stats, lead) = all
        .next()
        .ok_or_else(|| SimError::field("rewindow", "a run without a pantograph", "a run"))?;
    let others: Vec<PantographOutput> = all
        .zip(out.pantographs.iter().skip(1))
        .map(|((stats, assessment), p)| PantographOutput {
            offset_m: p.offset_m,
            stats,
            assessment,
            torque_rms_nm: f64::NAN,
            torque_max_nm: f64::NAN,
            torque_seen: p.torque_seen,
            trace: PantographTrace::default(),
            spans: Vec::new(),
        })
        .collect();
    if others.is_empty() {
        return Ok((stats, lead));
    }
    let mut list = vec![PantographOutput {
        offset_m: 0.0,
        stats: stats.clone(),
        assessment: lead.clone(),
        torque_rms_nm: f64::NAN,
        torque_max_nm: f64::NAN,
        torque_seen: out.pantographs.first().is_some_and(|p| p.torque_seen),
        trace: PantographTrace::default(),
        spans: Vec::new(),
    }];
    list.extend(others);
    Ok((stats, run_assessment(lead, &list)))
}

/// [`rewindow`] for every pantograph of the run, the leading one first (one entry with one
/// pantograph): its statistics and its own verdict over the window of `s` by its own position,
/// as the run judges it: against its growth ratio on the same train without control when it
/// took a torque, else against its own.
pub fn rewindow_pantographs(
    out: &RunOutput,
    s: &Scenario,
    plant: &Plant,
) -> Result<Vec<(ContactStats, Assessment)>, SimError> {
    let every_step = |t: &PantographTrace| {
        t.contact_force_n.len() as u64 == out.steps + 1
            && t.position_m.len() == t.contact_force_n.len()
    };
    let traces: Vec<&PantographTrace> = std::iter::once(&out.trace.pantograph)
        .chain(out.pantographs.iter().skip(1).map(|p| &p.trace))
        .collect();
    if out.failure.is_some() || !traces.iter().all(|t| every_step(t)) {
        return Err(SimError::field(
            "rewindow",
            "a stopped run or a decimated trace",
            "a completed run recorded at every step",
        ));
    }
    let cfg = s.stats.metrics();
    let window = s.stats_window_m();
    let limits = Limits::of(s);
    // As the run judges them: a pantograph that took no torque against its own growth ratio,
    // the others against theirs on the same train without control. (A run of one pantograph
    // keeps no per-pantograph figures: it takes the reference, which for a run without torque
    // is the run itself, so its own ratio to the bit.)
    let torqued = |p: usize| out.pantographs.get(p).is_none_or(|o| o.torque_seen);
    let refs = if (0..traces.len()).any(torqued) {
        verdict::reference_growth_ratios(s, plant)
    } else {
        Vec::new()
    };
    traces
        .iter()
        .enumerate()
        .map(|(p, t)| {
            let filtered = metrics::filter_force(&t.contact_force_n, 1.0 / s.dt_s(), &cfg)?;
            let r0 = torqued(p).then(|| refs.get(p).copied().unwrap_or(f64::NAN));
            judge(
                &t.contact_force_n,
                &filtered,
                &t.position_m,
                window,
                r0,
                limits,
            )
        })
        .collect()
}

/// The statistics over `window` and the verdict of one pantograph's force (`filtered`: its
/// 20 Hz force) at `position`, against the reference growth ratio `r0` (`None`: its own, for a
/// pantograph that took no torque).
fn judge(
    force: &[f64],
    filtered: &[f64],
    position: &[f64],
    window: (f64, f64),
    r0: Option<f64>,
    limits: Limits,
) -> Result<(ContactStats, Assessment), SimError> {
    let stats = metrics::contact_stats_filtered(force, filtered, position, window)?;
    let r = verdict::growth_ratio(filtered, position, window);
    let a = verdict::assess(stats.contact_loss_pct, r, r0.unwrap_or(r), limits);
    Ok((stats, a))
}

/// Runs a scenario on a (shared) catenary. DMC controllers identify their step response first;
/// the repetitive controller its frequency response (once per plant in a process: see
/// [`cached_repetitive_response`]).
pub fn run_on(
    s: &Scenario,
    catenary: Arc<Catenary>,
    recording: Recording,
) -> Result<RunOutput, SimError> {
    run_on_with_models(s, catenary, recording, &Models::default())
}

/// As [`run_on`], with an already identified step-response model (of the same plant; any loop
/// delay: it is re-shifted to the scenario's). Without one, DMC controllers identify it.
pub fn run_on_with_model(
    s: &Scenario,
    catenary: Arc<Catenary>,
    recording: Recording,
    model: Option<&crate::identify::StepResponse>,
) -> Result<RunOutput, SimError> {
    let models = Models {
        step_response: model.cloned(),
        ..Models::default()
    };
    run_on_with_models(s, catenary, recording, &models)
}

/// Identified models of one plant that controllers need: the DMC step response and the
/// repetitive controller's frequency response. Identify them once per plant
/// ([`Models::identify`]) and pass them to every run on that plant
/// ([`run_on_with_models`]); an absent model is identified by the run that needs it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Models {
    /// The DMC step response (any loop delay; re-shifted to each scenario's).
    pub step_response: Option<crate::identify::StepResponse>,
    /// The plant's torque → force response at the repetitive controller's frequencies
    /// ([`build::repetitive_response`]; gain in N per N m, phase in degrees).
    pub frequency_response: Option<Vec<ResponsePoint>>,
    /// Line maps learned beforehand (a learning experiment, [`crate::learn`]) for the
    /// repetitive controller's trip learning: played as they are instead of learning.
    pub line_maps: Option<Arc<crate::learn::LearnedMaps>>,
}

impl Models {
    /// Identifies both models on the plant of `s` (its controller, delays, noise and torque
    /// limit are ignored: the step response is identified as for DMC-Fuzzy-PID without delay,
    /// the frequency response without delay, noise or limit). `s.control.repetitive.max_freq_hz`
    /// sets the frequencies ([`build::response_freqs_hz`]).
    pub fn identify(s: &Scenario, catenary: Arc<Catenary>) -> Result<Models, SimError> {
        one_pantograph_for_models(s)?;
        let mut sd = s.clone();
        sd.control.controller = crate::scenario::ControllerKind::DmcFuzzyPid;
        sd.control.sensor_delay_ms = 0.0;
        sd.control.actuator_delay_ms = 0.0;
        let plant = build::plant(&sd, catenary.clone())?;
        // Independent and each deterministic: identified side by side.
        let (step, freq) = rayon::join(
            || crate::identify::step_response(&sd, &plant),
            || build::repetitive_response(&sd, catenary),
        );
        Ok(Models {
            step_response: Some(step?),
            frequency_response: Some(freq?),
            line_maps: None,
        })
    }

    /// The DMC step response of the plant of `s` alone (as [`Models::identify`], without the
    /// repetitive controller's frequency response): for studies without the repetitive
    /// controller.
    pub fn identify_step_response(
        s: &Scenario,
        catenary: Arc<Catenary>,
    ) -> Result<Models, SimError> {
        one_pantograph_for_models(s)?;
        let mut sd = s.clone();
        sd.control.controller = crate::scenario::ControllerKind::DmcFuzzyPid;
        sd.control.sensor_delay_ms = 0.0;
        sd.control.actuator_delay_ms = 0.0;
        let plant = build::plant(&sd, catenary)?;
        Ok(Models {
            step_response: Some(crate::identify::step_response(&sd, &plant)?),
            frequency_response: None,
            ..Models::default()
        })
    }
}

/// Most plants whose frequency response [`cached_repetitive_response`] keeps.
const RESPONSE_CACHE_LEN: usize = 16;

type ResponseCache = Mutex<Vec<(String, Arc<Vec<ResponsePoint>>)>>;

fn response_cache() -> &'static ResponseCache {
    static CACHE: OnceLock<ResponseCache> = OnceLock::new();
    CACHE.get_or_init(|| Mutex::new(Vec::new()))
}

/// The key of a plant's frequency response: the scenario with every field the identification
/// ignores (controller, gains, delays, noise, torque limit, the other repetitive settings)
/// reset, as TOML. Everything that shapes the response (line, pantograph, contact, speed,
/// numerics, window, actuator lag, anti-alias filter) and what chooses the identification
/// frequencies (`control.repetitive.max_freq_hz`, `control.ilc.learning`, `control.ilc.stop_hz`:
/// `build::response_freqs_hz`) stays in it.
fn response_key(s: &Scenario) -> String {
    let mut k = s.clone();
    let d = crate::scenario::ControlConfig::default();
    let c = &mut k.control;
    c.controller = d.controller;
    c.sensor_delay_ms = 0.0;
    c.actuator_delay_ms = 0.0;
    c.gain_scale = d.gain_scale;
    c.kp = d.kp;
    c.ki = d.ki;
    c.kd = d.kd;
    c.derivative_filter_ms = None;
    c.torque_limit_nm = None;
    c.sensor_noise_n = 0.0;
    c.noise_seed = d.noise_seed;
    c.fuzzy = d.fuzzy;
    c.dmc = d.dmc;
    c.repetitive = crate::scenario::RepetitiveConfig {
        max_freq_hz: c.repetitive.max_freq_hz,
        ..d.repetitive
    };
    // The identified frequencies depend on how it learns and, for trip learning, on stop_hz
    // (`build::response_freqs_hz`); the other ILC settings do not change the identification.
    c.ilc = crate::scenario::IlcConfig {
        learning: c.ilc.learning,
        stop_hz: c.ilc.stop_hz,
        ..d.ilc
    };
    k.output = Default::default();
    toml::to_string(&k).unwrap_or_default()
}

/// The frequency response of the plant of `s` for the repetitive controller
/// ([`build::repetitive_response`]), identified once per plant and process and then reused:
/// runs of one sweep or study on the same plant (any controller settings, delays, noise or torque
/// limit) identify it once. The identification is deterministic, so the cache never changes a
/// result. `catenary` must be the catenary of `s`.
pub fn cached_repetitive_response(
    s: &Scenario,
    catenary: Arc<Catenary>,
) -> Result<Arc<Vec<ResponsePoint>>, SimError> {
    let key = response_key(s);
    if let Ok(cache) = response_cache().lock() {
        if let Some((_, r)) = cache.iter().find(|(k, _)| *k == key) {
            return Ok(r.clone());
        }
    }
    let r = Arc::new(build::repetitive_response(s, catenary)?);
    if let Ok(mut cache) = response_cache().lock() {
        if !cache.iter().any(|(k, _)| *k == key) {
            if cache.len() >= RESPONSE_CACHE_LEN {
                cache.remove(0);
            }
            cache.push((key, r.clone()));
        }
    }
    Ok(r)
}

/// As [`run_on`], with models identified beforehand on the same plant ([`Models::identify`]);
/// a model the controller needs but `models` lacks is identified here (the frequency response
/// through [`cached_repetitive_response`]). A DMC controller whose scenario names a model file
/// (`control.dmc.step_response_csv`) loads it instead ([`crate::identify::load_step_response_csv`];
/// the file takes precedence over `models.step_response` and is used as it is, not re-shifted).
pub fn run_on_with_models(
    s: &Scenario,
    catenary: Arc<Catenary>,
    recording: Recording,
    models: &Models,
) -> Result<RunOutput, SimError> {
    attempt(s, catenary, recording, models)?.into_result()
}

/// As [`run_on_with_models`], but a run that stops early (a numerical failure, or the pantograph
/// driven onto its stop) is not an error: it returns its output up to the failure, with
/// [`RunOutput::failure`] set and the verdict `diverged`. Errors are bad input only (the case
/// cannot be built).
pub fn attempt(
    s: &Scenario,
    catenary: Arc<Catenary>,
    recording: Recording,
    models: &Models,
) -> Result<RunOutput, SimError> {
    per_pantograph_controllers(s)?;
    // A model file is read and checked before the plant is built and anything runs.
    let from_file =
        if s.control.controller.uses_dmc() && !s.control.dmc.step_response_csv.is_empty() {
            Some(crate::identify::load_step_response_csv(s)?)
        } else {
            None
        };
    let plant = build::plant(s, catenary.clone())?;
    let step_response = if s.control.controller.uses_dmc() {
        let d = s.sensor_delay_samples() + s.actuator_delay_samples();
        Some(match (from_file, &models.step_response) {
            (Some(m), _) => m,
            (None, Some(m)) => m.with_delay(d),
            (None, None) => crate::identify::step_response(s, &plant)?,
        })
    } else {
        None
    };
    let cached;
    // Trip learning needs the response only to learn; maps handed in or read from a file
    // do not.
    let ilc = &s.control.ilc;
    let needs_response = s.control.controller.uses_response()
        && !(ilc.learning == crate::scenario::RepetitiveLearning::Trips
            && (models.line_maps.is_some() || !ilc.maps_csv.is_empty())
            && (ilc.feedback_gain_nm_per_n == 0.0 || ilc.feedback_phase_deg.is_some())
            && (ilc.second_feedback_gain_nm_per_n == 0.0
                || ilc.second_feedback_phase_deg.is_some())
            && !ilc.online_correction
            && !ilc.speed_trim);
    let response: Option<&[ResponsePoint]> = if needs_response {
        match &models.frequency_response {
            Some(r) => Some(r.as_slice()),
            None => {
                cached = cached_repetitive_response(s, catenary.clone())?;
                Some(cached.as_slice())
            }
        }
    } else {
        None
    };
    let learned = if s.control.controller == crate::scenario::ControllerKind::Repetitive
        && s.control.ilc.learning == crate::scenario::RepetitiveLearning::Trips
    {
        Some(
            match (&models.line_maps, s.control.ilc.maps_csv.is_empty()) {
                (Some(m), _) => m.clone(),
                (None, false) => Arc::new(crate::learn::load_maps_csv(s)?),
                (None, true) => {
                    let r = response.ok_or_else(|| {
                        SimError::field("control.controller", "repetitive", "needs a response")
                    })?;
                    Arc::new(crate::learn::learn_for_run(s, catenary.clone(), r)?)
                }
            },
        )
    } else {
        None
    };
    if let Some(l) = &learned {
        crate::learn::check_covers(s, &l.maps)?;
    }
    let mut controller = build::controller_with(
        s,
        step_response.as_ref().map(|m| m.mean.as_slice()),
        response,
        learned.as_ref().map(|l| &l.maps),
    )?;
    let mut out = attempt_plant(s, &plant, controller.as_mut(), recording)?;
    out.step_response = step_response;
    out.learned = learned;
    Ok(out)
}

/// With several pantographs, every pantograph's controller must be one that needs no model of
/// the plant (validation checks a scenario as read; this checks the scenarios that sweeps, the
/// study and the experiments derive from it by setting `control.controller`).
fn per_pantograph_controllers(s: &Scenario) -> Result<(), SimError> {
    if s.pantograph_count() < 2 {
        return Ok(());
    }
    let allowed = crate::scenario::PER_PANTOGRAPH_CONTROLLERS;
    for i in 0..s.pantograph_count() {
        let c = s.for_pantograph(i).control.controller;
        if !allowed.contains(&c) {
            let names: Vec<&str> = allowed.iter().map(|k| k.name()).collect();
            return Err(SimError::field(
                "control.controller",
                format!("\"{}\"", c.name()),
                &format!(
                    "with several pantographs (train.pantographs) only the controllers that need \
                     no model of the plant run: {}",
                    names.join(", ")
                ),
            ));
        }
    }
    Ok(())
}

/// The plant models (DMC step response, frequency response) are identified for one pantograph.
fn one_pantograph_for_models(s: &Scenario) -> Result<(), SimError> {
    if s.pantograph_count() > 1 {
        return Err(SimError::field(
            "train.pantographs",
            format!("{} entries", s.train.pantographs.len()),
            "the identified models (DMC step response, frequency response) are for one \
             pantograph: identify them on a scenario without train.pantographs",
        ));
    }
    Ok(())
}

/// Builds the catenary and runs a scenario.
pub fn run(s: &Scenario, recording: Recording) -> Result<RunOutput, SimError> {
    run_on(s, build::catenary(s)?, recording)
}

/// Steps between samples of the support nodes next to the pantograph for the largest support
/// uplift (2 ms at the default dt; 0.11 m of travel at 200 km/h).
const UPLIFT_EVERY: u64 = 4;

/// Runs the closed loop of a scenario on a built plant (the plant of `s`) with a given
/// controller. A run that stops early is an error ([`attempt_plant`] keeps its output).
pub fn run_plant(
    s: &Scenario,
    plant: &Plant,
    controller: &mut dyn pcs_control::Controller,
    recording: Recording,
) -> Result<RunOutput, SimError> {
    attempt_plant(s, plant, controller, recording)?.into_result()
}

/// As [`run_plant`], but a run that stops early returns its output up to the failure
/// ([`RunOutput::failure`], verdict `diverged`); errors are bad input only. Every output carries
/// its verdict ([`RunOutput::assessment`]); a run whose torque was not identically zero is
/// judged against the same plant without control ([`verdict::reference_growth_ratio`]).
///
/// This is [`session::drive`] over a [`Session`] of the scenario's loop with a [`RunRecorder`].
pub fn attempt_plant(
    s: &Scenario,
    plant: &Plant,
    controller: &mut dyn pcs_control::Controller,
    recording: Recording,
) -> Result<RunOutput, SimError> {
    let mut trailing = build::trailing_controllers(s)?;
    let mut session = Session::new(plant, loop_config(s))?;
    let mut recorder = RunRecorder::new(s, &session, controller, recording);
    let t0 = Instant::now();
    session::drive_all(&mut session, controller, &mut trailing, &mut recorder)?;
    let wall_s = t0.elapsed().as_secs_f64();
    recorder.finish(s, &session, wall_s)
}

/// The observer of a run: the force and position at every step (for the statistics), the
/// trace's other columns every `output.trace_every` steps with [`Recording::Full`], the largest
/// support uplift and the torque figures over the window. Its buffers are allocated up front for
/// the whole line, so recording never allocates in the loop. [`RunRecorder::finish`] turns it
/// into the [`RunOutput`].
#[derive(Debug, Clone)]
pub struct RunRecorder {
    full: bool,
    uplift: bool,
    reference: bool,
    every: u64,
    window: (f64, f64),
    /// The supports of the line.
    spacing: Spacing,
    dt_s: f64,
    /// The measured force at each controller sample (target added back) and the step at which
    /// it was measured (`τs` before the sample), for [`MeasuredStats`].
    meas_force: Vec<f64>,
    meas_at: Vec<usize>,
    lag_steps: u64,
    target_n: f64,
    multibody: bool,
    /// A line with overlap spans: record every pantograph's rails' forces.
    overlaps: bool,
    has_gains: bool,
    gains: [f64; 3],
    /// The leading pantograph's position at every step (a trailing one's is this less its
    /// offset).
    position: Vec<f64>,
    /// The trace's own columns (time, controller input, lower-arm angle, gains); the
    /// pantographs' columns are in `pantographs`.
    trace: Trace,
    max_uplift_m: f64,
    /// Every pantograph's record, the leading one first.
    pantographs: Vec<PantographRecord>,
}

/// What [`RunRecorder`] keeps of one pantograph (the leading one included).
#[derive(Debug, Clone)]
struct PantographRecord {
    offset_m: f64,
    /// Contact force at every step, N.
    force: Vec<f64>,
    /// Head, wire and torque at the full trace's rows.
    head: Vec<f64>,
    wire: Vec<f64>,
    torque: Vec<f64>,
    /// Its forces on the two rails of an overlap span at the full trace's rows (a line with
    /// overlaps only).
    rails: Vec<[f64; 2]>,
    /// Sum of squares, count and largest |torque| over the window (by its own position).
    torque_sq: f64,
    torque_n: u64,
    torque_max: f64,
    /// Whether any torque was applied on it.
    torque_seen: bool,
}

impl PantographRecord {
    fn new(offset_m: f64, steps: usize, rows: usize, overlaps: bool) -> Self {
        PantographRecord {
            offset_m,
            force: Vec::with_capacity(steps),
            head: Vec::with_capacity(rows),
            wire: Vec::with_capacity(rows),
            torque: Vec::with_capacity(rows),
            rails: Vec::with_capacity(if overlaps { rows } else { 0 }),
            torque_sq: 0.0,
            torque_n: 0,
            torque_max: 0.0,
            torque_seen: false,
        }
    }
}

/// Head height (m) and wire height at the contact point (m) of pantograph `p` (0: the leading
/// one) in a plant state.
#[inline]
fn heights_of(plant: &Plant, st: &PlantState, p: usize) -> (f64, f64) {
    match p {
        0 => (plant.head_height_m(st), st.wire_height_m),
        _ => (
            plant.trailing_head_height_m(st, p - 1),
            st.trailing[p - 1].wire_height_m,
        ),
    }
}

/// Forces (N) of pantograph `p` (0: the leading one) on the ending and the starting rail of the
/// overlap span it is over in a plant state (both 0 on one rail).
#[inline]
fn rails_of(st: &PlantState, p: usize) -> [f64; 2] {
    match p {
        0 => st.overlap_forces_n,
        _ => st.trailing[p - 1].overlap_forces_n,
    }
    .unwrap_or([0.0; 2])
}

/// Contact force (N) and position (m) of pantograph `p` (0: the leading one) in a plant state.
#[inline]
fn contact_of(st: &PlantState, p: usize) -> (f64, f64) {
    match p {
        0 => (st.force_n, st.position_m),
        _ => (st.trailing[p - 1].force_n, st.trailing[p - 1].position_m),
    }
}

impl RunRecorder {
    /// A recorder for a run of scenario `s` on `session` (not yet stepped) with `controller`;
    /// records the initial state.
    pub fn new<P: Borrow<Plant>>(
        s: &Scenario,
        session: &Session<P>,
        controller: &dyn pcs_control::Controller,
        recording: Recording,
    ) -> RunRecorder {
        let plant = session.plant();
        let state = session.plant_state();
        let steps = session.end_step();
        let sps = s.steps_per_sample().max(1);
        let full = recording == Recording::Full;
        let every = s.output.trace_every.max(1) as u64;
        let cap = steps as usize + 1;
        let has_gains = controller.gains().is_some();
        let overlaps = full && plant.catenary().rails().is_some();
        let multibody = plant
            .pantograph()
            .lower_arm_angle_rad(&state.pantograph)
            .is_some();
        // The full columns are preallocated too, so the time loop never reallocates.
        let rows = if full {
            steps as usize / every as usize + 1
        } else {
            0
        };
        let col = |on: bool| Vec::with_capacity(if on { rows } else { 0 });
        let trace = Trace {
            time_s: col(true),
            controller_input_n: col(true),
            lower_arm_angle_rad: col(multibody),
            gains: Vec::with_capacity(if has_gains { rows } else { 0 }),
            ..Trace::default()
        };
        let g = controller.gains().unwrap_or_default();
        let offsets = std::iter::once(0.0).chain(plant.trailing().iter().map(|t| t.offset_m));
        let mut r = RunRecorder {
            full,
            uplift: !matches!(recording, Recording::NoUplift | Recording::Trip),
            reference: recording != Recording::Trip,
            every,
            window: s.stats_window_m(),
            spacing: plant.catenary().spacing().clone(),
            dt_s: plant.params().dt_s,
            meas_force: Vec::with_capacity(steps as usize / sps + 2),
            meas_at: Vec::with_capacity(steps as usize / sps + 2),
            lag_steps: (s.sensor_delay_samples() * sps) as u64,
            target_n: s.target_force_n(),
            multibody,
            overlaps,
            has_gains,
            gains: [g.kp, g.ki, g.kd],
            position: Vec::with_capacity(cap),
            trace,
            max_uplift_m: 0.0,
            pantographs: offsets
                .map(|offset_m| PantographRecord::new(offset_m, cap, rows, overlaps))
                .collect(),
        };
        r.position.push(state.position_m);
        for (p, rec) in r.pantographs.iter_mut().enumerate() {
            rec.force.push(contact_of(state, p).0);
        }
        if full {
            r.record(plant, state, 0.0, &[]);
        }
        r
    }

    /// A row of the full trace: every pantograph's head, wire and torque (`torques_nm`, the
    /// leading one first; absent: 0), the time, the controller's input and the lower-arm angle.
    #[inline]
    fn record(&mut self, plant: &Plant, st: &PlantState, input_n: f64, torques_nm: &[f64]) {
        for (p, rec) in self.pantographs.iter_mut().enumerate() {
            let (head, wire) = heights_of(plant, st, p);
            rec.head.push(head);
            rec.wire.push(wire);
            rec.torque.push(torques_nm.get(p).copied().unwrap_or(0.0));
            if self.overlaps {
                rec.rails.push(rails_of(st, p));
            }
        }
        let tr = &mut self.trace;
        tr.time_s.push(st.time_s);
        tr.controller_input_n.push(input_n);
        if self.multibody {
            tr.lower_arm_angle_rad.push(
                plant
                    .pantograph()
                    .lower_arm_angle_rad(&st.pantograph)
                    .unwrap_or(f64::NAN),
            );
        }
        if self.has_gains {
            tr.gains.push(self.gains);
        }
    }

    /// The run's output: statistics over the window, the verdict, the trace (decimated for the
    /// full columns). `session` is the session the recorder watched, `wall_s` the time of its
    /// loop.
    pub fn finish<P: Borrow<Plant>>(
        self,
        s: &Scenario,
        session: &Session<P>,
        wall_s: f64,
    ) -> Result<RunOutput, SimError> {
        let plant = session.plant();
        let failure = session.failure().cloned();
        let RunRecorder {
            full,
            uplift,
            reference,
            every,
            window,
            position,
            trace: mut tr,
            mut max_uplift_m,
            meas_force,
            meas_at,
            pantographs: records,
            ..
        } = self;
        let taken = position.len() as u64 - 1;
        let limits = Limits::of(s);
        let measured = match &failure {
            None => measured_stats(s, &meas_force, &meas_at, &position, window)?,
            Some(_) => MeasuredStats {
                std_n: f64::NAN,
                ..MeasuredStats::default()
            },
        };
        // The growth ratios of the same train without control, for the pantographs that took a
        // torque (one run, cached per plant); a learning trip makes none (its verdict is never
        // read: a pantograph that took a torque is then judged on its growth ratio alone).
        let refs = if reference && records.iter().any(|r| r.torque_seen) && failure.is_none() {
            verdict::reference_growth_ratios(s, plant)
        } else {
            Vec::new()
        };
        let cat = plant.catenary();
        let supports = cat.spacing().positions();
        let count = records.len();
        let mut records = records.into_iter();
        let lead_record = records.next().ok_or_else(|| {
            SimError::field(
                "train.pantographs",
                "no pantograph",
                "at least one pantograph",
            )
        })?;
        let mut pantographs = Vec::with_capacity(count);
        pantographs.push(None);
        // The trailing pantographs first, while the leading one's positions are at hand: a
        // trailing one's are the leading one's less its offset (the plant's own arithmetic).
        for (i, rec) in records.enumerate() {
            let own: Vec<f64> = position.iter().map(|&x| x - rec.offset_m).collect();
            let r0 = refs.get(i + 1).copied();
            pantographs.push(Some(pantograph_output(
                s,
                rec,
                own,
                &supports,
                window,
                failure.as_ref(),
                r0,
                limits,
                full.then_some(every as usize),
            )?));
        }
        let lead_passive = !lead_record.torque_seen;
        let mut lead = pantograph_output(
            s,
            lead_record,
            position,
            &supports,
            window,
            failure.as_ref(),
            refs.first().copied(),
            limits,
            full.then_some(every as usize),
        )?;
        if failure.is_none() && count == 1 && lead_passive {
            // A completed run without torque is its plant's uncontrolled run.
            verdict::offer_reference_growth_ratio(s, lead.assessment.growth_ratio);
        }
        if full {
            // The wire's dynamic height at the contact point at each recorded row.
            let t = &lead.trace;
            let dynamic: Vec<f64> = t
                .position_m
                .iter()
                .zip(&t.wire_displacement_m)
                .map(|(&x, &w)| w - cat.line_static_height(x).0)
                .collect();
            let up = metrics::passing_uplift_mm(&supports, &t.position_m, &dynamic);
            for (sp, u) in lead.spans.iter_mut().zip(up) {
                sp.uplift_mm = u;
            }
        }
        tr.pantograph = std::mem::take(&mut lead.trace);
        let (stats, spans) = (lead.stats.clone(), lead.spans.clone());
        let (torque_rms_nm, torque_max_nm) = (lead.torque_rms_nm, lead.torque_max_nm);
        let lead_assessment = lead.assessment.clone();
        pantographs[0] = Some(lead);
        let pantographs: Vec<PantographOutput> = if count > 1 {
            pantographs.into_iter().flatten().collect()
        } else {
            Vec::new()
        };
        let assessment = run_assessment(lead_assessment, &pantographs);
        // A stopped run has no window statistics: the torque and uplift figures are NaN too (the
        // trace keeps every value up to the failure).
        if failure.is_some() || !uplift {
            max_uplift_m = f64::NAN;
        }
        Ok(RunOutput {
            trace: tr,
            stats,
            max_support_uplift_mm: max_uplift_m * 1e3,
            steps: taken,
            simulated_s: taken as f64 * s.dt_s(),
            wall_s,
            modes: cat.modes(),
            torque_rms_nm,
            torque_max_nm,
            step_response: None,
            assessment,
            failure,
            measured,
            learned: None,
            spans,
            pantographs,
        })
    }
}

/// The run's verdict with several pantographs: the leading one's, unless that is `ok` and
/// another's is not (then the first such, its detail naming the pantograph).
fn run_assessment(lead: Assessment, all: &[PantographOutput]) -> Assessment {
    if lead.verdict != Verdict::Ok {
        return lead;
    }
    match all
        .iter()
        .enumerate()
        .skip(1)
        .find(|(_, p)| p.assessment.verdict != Verdict::Ok)
    {
        Some((i, p)) => {
            let mut a = p.assessment.clone();
            a.detail = format!(
                "pantograph {} ({} m behind the leading one): {}",
                i + 1,
                p.offset_m,
                a.detail
            );
            a
        }
        None => lead,
    }
}

/// One pantograph's figures from what the recorder kept of it, `position` its position at every
/// step: its statistics and verdict over the window by its own position (against `r0`, its growth
/// ratio on the same train without control, when it took a torque), its spans, its trace (the
/// columns at every `every`-th step with the full recording, else the force and position at every
/// step) and its torque figures.
#[allow(clippy::too_many_arguments)]
fn pantograph_output(
    s: &Scenario,
    rec: PantographRecord,
    position: Vec<f64>,
    supports: &[f64],
    window: (f64, f64),
    failure: Option<&RunFailure>,
    r0: Option<f64>,
    limits: Limits,
    every: Option<usize>,
) -> Result<PantographOutput, SimError> {
    let cfg = s.stats.metrics();
    let filtered = metrics::filter_force(&rec.force, 1.0 / s.dt_s(), &cfg)?;
    let (stats, assessment) = match failure {
        None => {
            // Without a torque on it, its reference is its own growth ratio.
            let r0 = rec.torque_seen.then(|| r0.unwrap_or(f64::NAN));
            judge(&rec.force, &filtered, &position, window, r0, limits)?
        }
        Some(f) => (
            metrics::ContactStats::undefined(window),
            Assessment::diverged(f.message(), limits),
        ),
    };
    let spans = metrics::span_stats(supports, &position, &filtered, window);
    let trace = match every {
        Some(e) => PantographTrace {
            position_m: position.iter().step_by(e).copied().collect(),
            contact_force_n: rec.force.iter().step_by(e).copied().collect(),
            contact_force_filtered_n: filtered.iter().step_by(e).copied().collect(),
            head_displacement_m: rec.head,
            wire_displacement_m: rec.wire,
            control_torque_nm: rec.torque,
            rail_forces_n: rec.rails,
        },
        None => PantographTrace {
            position_m: position,
            contact_force_n: rec.force,
            ..PantographTrace::default()
        },
    };
    // A stopped run has no window statistics: its torque figures are NaN too.
    Ok(PantographOutput {
        offset_m: rec.offset_m,
        stats,
        assessment,
        torque_seen: rec.torque_seen,
        torque_rms_nm: if failure.is_some() {
            f64::NAN
        } else if rec.torque_n > 0 {
            (rec.torque_sq / rec.torque_n as f64).sqrt()
        } else {
            0.0
        },
        torque_max_nm: if failure.is_some() {
            f64::NAN
        } else {
            rec.torque_max
        },
        trace,
        spans,
    })
}

/// [`MeasuredStats`] of measured forces `force_n` (N, one per controller sample) measured at the
/// steps `at` (indices into `position_m`).
fn measured_stats(
    s: &Scenario,
    force_n: &[f64],
    at: &[usize],
    position_m: &[f64],
    window: (f64, f64),
) -> Result<MeasuredStats, SimError> {
    if force_n.is_empty() {
        return Ok(MeasuredStats {
            std_n: f64::NAN,
            ..MeasuredStats::default()
        });
    }
    let filtered = metrics::filter_force(force_n, 1.0 / s.sample_time_s(), &s.stats.metrics())?;
    let (mut lp, mut lost) = (Vec::with_capacity(force_n.len()), 0usize);
    for ((&f, &g), &i) in force_n.iter().zip(&filtered).zip(at) {
        let x = position_m[i];
        if x >= window.0 && x < window.1 {
            lp.push(g);
            if f <= 0.0 {
                lost += 1;
            }
        }
    }
    Ok(match metrics::mean_std(&lp) {
        Some((_, sd)) => MeasuredStats {
            std_n: sd,
            contact_loss_pct: 100.0 * lost as f64 / lp.len() as f64,
            samples: lp.len(),
        },
        None => MeasuredStats {
            std_n: f64::NAN,
            ..MeasuredStats::default()
        },
    })
}

impl Observer for RunRecorder {
    #[inline]
    fn sample(&mut self, input: &ControlInput, _torque_nm: f64, controller: &dyn Controller) {
        // The error the controller got at this sample was measured `lag_steps` earlier (before
        // the start: the delay line's fill value, not a measurement).
        let n = (self.position.len() - 1) as u64;
        if n >= self.lag_steps && self.meas_force.len() < self.meas_force.capacity() {
            self.meas_force.push(input.error_n + self.target_n);
            self.meas_at.push((n - self.lag_steps) as usize);
        }
        if self.has_gains {
            let g = controller.gains().unwrap_or_default();
            self.gains = [g.kp, g.ki, g.kd];
        }
    }

    #[inline]
    fn step(&mut self, v: &StepView<'_>) {
        let (plant, state) = (v.plant, v.state);
        let k = state.step;
        self.position.push(state.position_m);
        let x = state.position_m;
        let (w0, w1) = self.window;
        if x >= w0 && x < w1 && self.uplift {
            let cat = plant.catenary();
            // Distance from the support behind (r), span length, index of the support behind.
            let (r, span, behind) = match &self.spacing {
                Spacing::Uniform { span, .. } => {
                    let span = *span;
                    (x.rem_euclid(span), span, (x / span).floor() as usize)
                }
                Spacing::Positions(p) => {
                    let k = self.spacing.locate(x);
                    (x - p[k], p[k + 1] - p[k], k)
                }
            };
            let dx = plant.speed_at(state.time_s) * self.dt_s;
            // At the support the pantograph is passing: the wire's dynamic height at the
            // contact point (with the static correction of the truncated modes).
            if r < dx || span - r < dx {
                let uplift = state.wire_height_m - cat.line_static_height(x).0;
                self.max_uplift_m = self.max_uplift_m.max(uplift);
            }
            // And the two interior supports on either side of the pantograph, every
            // UPLIFT_EVERY steps (modal displacement of the support node), so an uplift that
            // peaks before or after the passage is seen too.
            if k % UPLIFT_EVERY == 0 {
                let supports = cat.line_support_nodes();
                for ks in [behind, behind + 1] {
                    if ks >= 1 && ks + 1 < supports.len() {
                        let up = cat.node_displacement(&state.catenary, supports[ks]);
                        self.max_uplift_m = self.max_uplift_m.max(up);
                    }
                }
            }
        }
        // Every pantograph's force, and its torque over the window by its own position.
        for (p, rec) in self.pantographs.iter_mut().enumerate() {
            let (force, at) = contact_of(state, p);
            rec.force.push(force);
            let u = v.torques_nm.get(p).copied().unwrap_or(0.0);
            rec.torque_seen |= u != 0.0;
            if at >= w0 && at < w1 {
                rec.torque_sq += u * u;
                rec.torque_n += 1;
                rec.torque_max = rec.torque_max.max(u.abs());
            }
        }
        if self.full && k % self.every == 0 {
            self.record(plant, state, v.controller_input_n, v.torques_nm);
        }
    }
}
