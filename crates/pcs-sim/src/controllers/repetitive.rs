//! `controller = "repetitive"`: trip-to-trip iterative learning of line maps (`pcs_control::ilc`,
//! `pcs_control::line_maps`, the default) or online position-indexed learning
//! (`pcs_control::repetitive`), beyond the paper (`docs/beyond.md`), with its sections
//! `[control.repetitive]` and `[control.ilc]`. Its caller hands it the plant's frequency response
//! (`crate::tuning::frequency_response`, through [`repetitive_response`]) and, for trip learning,
//! the learned line maps (`crate::learn`, or `control.ilc.maps_csv`): building it never
//! simulates.

use super::{ControllerEntry, ControllerKind, Handed, Needs};
use crate::scenario::schema::{closed, closed_open, ints, open_closed, opt_field, req, req_field, Field, Range, Ty, Value};
use crate::scenario::validate::{band_count, bands_in_order, feedback_band, MAX_GAIN as G};
use crate::scenario::{Schedule, Scenario, ScenarioError};
use crate::tuning::{self, IlcSettings, Periods, RepetitiveSettings};
use crate::SimError;
use pcs_control::line_maps::{LineMaps, Parallel, ScheduledMaps, ScheduledMapsParams};
use pcs_control::narrowband::{
    closed_loop_response_of, design_phase_deg, NarrowbandFeedback, NarrowbandParams,
};
use pcs_control::repetitive::{Repetitive, RepetitiveParams, ResponsePoint};
use pcs_control::Controller;
use pcs_model::catenary::Catenary;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The table's entry of the repetitive controller.
pub struct Entry;

impl ControllerEntry for Entry {
    const NEEDS: Needs = Needs::FrequencyResponse;

    /// Its rows of the field table.
    #[rustfmt::skip]
    const FIELDS: &'static [Field] = &[
        // [control.repetitive]
        req_field!(control.repetitive.learning_gain, Ty::Float, "", open_closed(0.0, 2.0),
            "Learning gain γ per pass, dimensionless.", ""),
        req_field!(control.repetitive.forgetting, Ty::Float, "", closed_open(0.0, 1.0),
            "Forgetting factor λ per pass, dimensionless.", ""),
        req_field!(control.repetitive.harmonics, Ty::Int, "",
            ints(1, crate::scenario::validate::MAX_REPETITIVE_HARMONICS as u64),
            "Harmonics per period.", ""),
        req_field!(control.repetitive.max_freq_hz, Ty::Float, "Hz", open_closed(0.0, 1.0e4),
            "Highest harmonic frequency that learns and plays.", ""),
        req("control.repetitive.periods", Ty::Choice(&["lcm", "span", "span-and-joint"]), "",
            Range::Any,
            "Periods learned: \"lcm\": one table over the least common multiple of span and joint \
             spacing (204 m by default); \"span\": one over the span; \"span-and-joint\": one over the \
             span plus one over the joint spacing.", "",
            |s| s.control.repetitive.periods.name().into()),
        req_field!(control.repetitive.feedback_gain, Ty::Float, "N m per N", closed(0.0, G),
            "Proportional feedback gain (0: off).", ""),
        // [control.ilc]
        req("control.ilc.learning", Ty::Choice(&["trips", "online"]), "", Range::Any,
            "How it learns.", "", |s| s.control.ilc.learning.name().into()),
        req_field!(control.ilc.trips, Ty::Int, "", ints(0, 1000),
            "Learning trips per speed band before the measured run.", ""),
        req_field!(control.ilc.speed_step_kmh, Ty::Float, "km/h", closed(0.0, 50.0),
            "Spacing of the learned speed bands: maps are learned at the run's mean speed ± (k + ½)·step, \
             as many as cover its speeds, and the run plays at its speed the interpolation between the \
             two bands around it, so it is never at a learned speed. 0: one map, learned at the run's \
             own speed and played at any speed.", ""),
        req("control.ilc.schedule_by", Ty::Choice(&["mean-speed", "speed", "averaged-speed"]), "", Range::Any,
            "Which speed selects the bands when the maps are played: the mean speed since the start of \
             the run (distance over time: the constant-speed trip that arrives at the same moment), \
             the speed at the moment, or the speed averaged over the line's memory (an exponential \
             average with the time constant speed_average_s).", "", |s| crate::scenario::enum_name(&s.control.ilc.schedule_by).as_str().into()),
        req_field!(control.ilc.speed_average_s, Ty::Float, "s", open_closed(0.0, 1000.0),
            "Time constant of the averaged speed that selects the bands with schedule_by = \
             \"averaged-speed\" (the decay time of the line's lightly damped ringing).", ""),
        req("control.ilc.maps_csv", Ty::Text, "", Range::Any,
            "Learned maps to play instead of learning: a line_maps.csv as written by `pcsim run`. \
             Relative to this file's directory (to the working directory with --set). \"\": learn.", "",
            |s| s.control.ilc.maps_csv.as_str().into()),
        req_field!(control.ilc.online_correction, Ty::Bool, "", Range::Any,
            "On-line correction within the trip: the online tables of [control.repetitive] learn \
             during the run beside the played maps.", ""),
        req_field!(control.ilc.feedback_gain_nm_per_n, Ty::Float, "N m per N", closed(0.0, G),
            "Gain of the delay-compensated narrow-band feedback beside the maps, while learning and \
             when played (0: off).", ""),
        req_field!(control.ilc.feedback_hz, Ty::Float, "Hz", open_closed(0.0, 1.0e4),
            "Centre frequency of the narrow-band feedback.", "below half the sample rate"),
        req_field!(control.ilc.feedback_bandwidth_hz, Ty::Float, "Hz", closed(1.0e-3, 1.0e4),
            "Half-power half-width of the narrow-band feedback.", "at most feedback_hz"),
        opt_field!(control.ilc.feedback_phase_deg, Ty::Float, "degrees", closed(-3600.0, 3600.0),
            "Phase of the narrow-band feedback.", "",
            "designed from the identified plant response and the delays so that the loop gain is real \
             and positive at feedback_hz"),
        req_field!(control.ilc.second_feedback_gain_nm_per_n, Ty::Float, "N m per N", closed(0.0, G),
            "Gain of a second delay-compensated narrow-band feedback beside the maps and the first \
             (0: off): damping for a second lightly damped resonance.", ""),
        req_field!(control.ilc.second_feedback_hz, Ty::Float, "Hz", open_closed(0.0, 1.0e4),
            "Centre frequency of the second narrow-band feedback.", "below half the sample rate"),
        req_field!(control.ilc.second_feedback_bandwidth_hz, Ty::Float, "Hz", closed(1.0e-3, 1.0e4),
            "Half-power half-width of the second narrow-band feedback.", "at most second_feedback_hz"),
        opt_field!(control.ilc.second_feedback_phase_deg, Ty::Float, "degrees", closed(-3600.0, 3600.0),
            "Phase of the second narrow-band feedback.", "",
            "designed from the identified plant response and the delays so that the loop gain is real \
             and positive at second_feedback_hz"),
        req_field!(control.ilc.phase_interpolation, Ty::Bool, "", Range::Any,
            "Blend the two speed bands around the speed in amplitude and phase, per local spatial \
             frequency, instead of linearly at each position.", ""),
        req_field!(control.ilc.speed_trim, Ty::Bool, "", Range::Any,
            "In-trip speed trim: while the run goes on, the factor on the scheduling speed that best \
             explains the force measured so far (from 1 s after the start) is re-estimated every \
             0.25 s from 2 s after the start (steps of 0.1 %); it leaves 1 only where that lowers \
             the modelled error by speed_trim_threshold_pct.", ""),
        req_field!(control.ilc.speed_trim_range_pct, Ty::Float, "%", open_closed(0.0, 20.0),
            "Largest speed trim, a share of the speed.", ""),
        req_field!(control.ilc.speed_trim_threshold_pct, Ty::Float, "%", closed_open(0.0, 100.0),
            "The speed trim leaves 1 only where that lowers the modelled error by this share.", ""),
        req_field!(control.ilc.speed_trim_cutoff_hz, Ty::Float, "Hz", open_closed(0.0, 1.0e4),
            "The speed trim judges the force below this temporal frequency (where the maps are fully \
             learned; 1e4: every frequency).", ""),
        req_field!(control.ilc.speed_trim_max_change_kmh, Ty::Float, "km/h", open_closed(0.0, 1.0e4),
            "The speed trim acts while the trip's measured speeds span at most this; once they span \
             more, it is 1 for the rest of the trip (its model is a trip at one constant speed).", ""),
        req_field!(control.ilc.ramp_accel_m_s2, Ty::Float, "m/s²", closed(0.0, 10.0),
            "Acceleration of the learning trips on speed ramps (0: none). A run whose speed varies at \
             a rate of at least half of it, in either direction, also learns speed bands on trips that \
             rise (or fall) at this acceleration from the start of the line to its end, each labelled \
             by its start speed, and plays them in place of the constant-speed bands while its measured \
             acceleration is at least half of it: at the start speed of the learned ramp whose speed \
             averaged over speed_average_s equals the run's. line_maps.csv does not hold them.", ""),
        req("control.ilc.averaged_band_hz", Ty::Bands, "Hz", Range::Any,
            "Averaged band of the played maps: the part of each speed band's map at these temporal \
             frequencies is blended at the speed averaged over speed_average_s (the speeds of the line's \
             memory there), the rest at the schedule_by speed.",
            "at most 1 band; 0 <= from < to; empty: none; not with time_locked_hz",
            |s| Value::Bands(s.control.ilc.averaged_band_hz.clone())),
        req("control.ilc.time_locked_hz", Ty::Bands, "Hz", Range::Any,
            "Time-locked band of the played maps: the part of each speed band's map at these \
             temporal frequencies is played by the time since the run's start instead of by position \
             (free vibrations that began at the start keep their phase in time when the speed \
             differs from the learned one).", "at most 1 band; 0 <= from < to; empty: none",
            |s| Value::Bands(s.control.ilc.time_locked_hz.clone())),
        req_field!(control.ilc.trip_gain, Ty::Float, "", open_closed(0.0, 2.0),
            "Learning gain γ per trip, dimensionless.", ""),
        req_field!(control.ilc.low_cut_hz, Ty::Float, "Hz", Range::Any,
            "Q rises from 0 at DC to 1 here.", "in [0, pass_hz)"),
        req_field!(control.ilc.pass_hz, Ty::Float, "Hz", open_closed(0.0, 1.0e4),
            "Q = 1 up to here.", ""),
        req_field!(control.ilc.stop_hz, Ty::Float, "Hz", Range::Any,
            "Q = 0 from here on (raised cosine from pass_hz).", "in (pass_hz, 1e4]"),
        req("control.ilc.notches_hz", Ty::Bands, "Hz", Range::Any,
            "Bands [from, to] where Q = 0.", "at most 16 bands; 0 <= from < to",
            |s| Value::Bands(s.control.ilc.notches_hz.clone())),
        req_field!(control.ilc.grid_m, Ty::Float, "m", closed(0.001, 10.0),
            "Node spacing of the line map.", ""),
        req_field!(control.ilc.phase_guard_deg, Ty::Float, "degrees", closed_open(0.0, 180.0),
            "Phase guard (0: off): a 0.5 Hz band whose response, estimated from the trip-to-trip \
             changes, differs in phase from the identified one by more than this stops learning.", ""),
        req_field!(control.ilc.safeguard, Ty::Bool, "", Range::Any,
            "Trip-level safeguard: a learning trip whose 20 Hz σ of the measured (delayed, noisy) force \
             over the window is worse than the best trip's of its band by more than \
             safeguard_tolerance, or that loses contact more, is rejected (best map restored, trip \
             gain halved); each band keeps its best learning trip's map.", ""),
        req_field!(control.ilc.safeguard_tolerance, Ty::Float, "", closed(0.0, 1.0),
            "Relative tolerance of the safeguard, dimensionless.", ""),
        req_field!(control.ilc.trip_guard, Ty::Bool, "", Range::Any,
            "In-trip guard of the learning trips: a trip whose measured 20 Hz error over the last \
             trip_guard_window_s exceeds its band's first trip at the same positions by more than \
             trip_guard_tolerance falls back to the best map for the rest of the trip and is rejected.",
            ""),
        req_field!(control.ilc.trip_guard_window_s, Ty::Float, "s", open_closed(0.0, 10.0),
            "Comparison window of the in-trip guard.", ""),
        req_field!(control.ilc.trip_guard_tolerance, Ty::Float, "", closed(0.0, 1.0),
            "Relative tolerance of the in-trip guard on the RMS, dimensionless.", ""),
        req_field!(control.ilc.safeguard_halvings, Ty::Int, "", ints(0, 20),
            "Most halvings of the trip gain by the safeguard (floor trip_gain / 2^n; a rejection at \
             the floor stops the learning).", ""),
    ];
    const SECTIONS: &'static [(&'static str, &'static str)] = &[
        (
            "control.repetitive",
            "Position-indexed repetitive controller (controller = \"repetitive\", beyond the paper: \
             docs/beyond.md), online learning (control.ilc.learning set to \"online\"): it learns, pass \
             after pass, the torque pattern over one period of the line and plays it ahead of the \
             actuator delay. Its delays, sample time and torque limit (torque_limit_nm) are those of \
             [control]; the plant's torque -> force response at the learned harmonics is identified by \
             the simulation before the run.",
        ),
        (
            "control.ilc",
            "How controller = \"repetitive\" learns, and trip-to-trip learning (beyond the paper: \
             docs/beyond.md). With learning set to \"trips\" maps of the torque along the whole line, \
             one per speed band around the run's speed (speed_step_kmh), are each learned over \
             `trips` learning trips over the same line, updated after each trip from the whole \
             recorded error (zero-phase, through the inverse plant response and the filter Q) and \
             played ahead of the actuator delay; then the run is made at its own speed, between the \
             bands, playing their interpolation: a trip the controller never learned from. \
             \"online\" uses [control.repetitive] within the run.",
        ),
    ];

    /// The narrow-band feedbacks below Nyquist, the filter Q's corners in order, the bands.
    fn check(s: &Scenario) -> Result<(), ScenarioError> {
        let r = &s.control.ilc;
        let nyquist = 0.5 / (s.control.sample_time_ms * 1e-3);
        feedback_band("feedback", r.feedback_hz, r.feedback_bandwidth_hz, nyquist)?;
        let (hz, bandwidth_hz) = (r.second_feedback_hz, r.second_feedback_bandwidth_hz);
        feedback_band("second_feedback", hz, bandwidth_hz, nyquist)?;
        if !(r.stop_hz.is_finite() && r.stop_hz > r.pass_hz && r.stop_hz <= 1e4) {
            return Err(ScenarioError::field(
                "control.ilc.stop_hz",
                r.stop_hz,
                format!("must be in (pass_hz = {}, 1e4] Hz", r.pass_hz),
            ));
        }
        if !(r.low_cut_hz.is_finite() && r.low_cut_hz >= 0.0 && r.low_cut_hz < r.pass_hz) {
            return Err(ScenarioError::field(
                "control.ilc.low_cut_hz",
                r.low_cut_hz,
                format!("must be in [0, pass_hz = {}) Hz", r.pass_hz),
            ));
        }
        band_count(
            "control.ilc.notches_hz",
            &r.notches_hz,
            pcs_control::ilc::MAX_NOTCHES,
        )?;
        band_count("control.ilc.averaged_band_hz", &r.averaged_band_hz, 1)?;
        bands_in_order(&r.averaged_band_hz, |_| {
            "control.ilc.averaged_band_hz".into()
        })?;
        if let Some([a, b]) = r.averaged_band_hz.first() {
            if !r.time_locked_hz.is_empty() {
                return Err(ScenarioError::field(
                    "control.ilc.averaged_band_hz",
                    format!("[{a}, {b}]"),
                    "must be empty when control.ilc.time_locked_hz is set",
                ));
            }
        }
        band_count("control.ilc.time_locked_hz", &r.time_locked_hz, 1)?;
        bands_in_order(&r.time_locked_hz, |_| "control.ilc.time_locked_hz".into())?;
        bands_in_order(&r.notches_hz, |i| format!("control.ilc.notches_hz[{i}]"))?;
        Ok(())
    }

    fn build(s: &Scenario, handed: &Handed) -> Result<Box<dyn Controller>, SimError> {
        match s.control.ilc.learning {
            RepetitiveLearning::Online => {
                let r = handed.response.ok_or_else(|| {
                    super::missing(
                        ControllerKind::Repetitive,
                        "needs an identified frequency response",
                    )
                })?;
                Ok(Box::new(Repetitive::try_new(repetitive_params(s, r))?))
            }
            RepetitiveLearning::Trips => trip_controller(s, handed.response, handed.maps),
        }
    }
}

/// Which periods of the line the repetitive controller learns over
/// (`control.repetitive.periods`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RepetitivePeriods {
    /// One table over the least common multiple of span and joint spacing (204 m for 8.5 m
    /// spans and 12 m joints): the whole pattern of the line.
    #[default]
    Lcm,
    /// One table over the span.
    Span,
    /// A table over the span plus one over the busbar-joint spacing.
    SpanAndJoint,
}

/// How the repetitive controller learns (`control.ilc.learning`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RepetitiveLearning {
    /// Trip-to-trip iterative learning control on a map of the whole line
    /// (`pcs_control::ilc`): `trips` learning trips over the same line, each followed by an
    /// offline zero-phase update, then the measured run. The named controller beyond the paper
    /// (`pcsim beyond` and `pcsim reproduce` use it) and the default.
    #[default]
    Trips,
    /// Online learning within the run over one period of the line (`pcs_control::repetitive`,
    /// settings in `[control.repetitive]`).
    Online,
}

impl RepetitiveLearning {
    /// Every choice, in documentation order.
    pub const ALL: [RepetitiveLearning; 2] =
        [RepetitiveLearning::Trips, RepetitiveLearning::Online];

    /// The name used in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            RepetitiveLearning::Trips => "trips",
            RepetitiveLearning::Online => "online",
        }
    }
}

impl RepetitivePeriods {
    /// Every choice, in documentation order.
    pub const ALL: [RepetitivePeriods; 3] = [
        RepetitivePeriods::Lcm,
        RepetitivePeriods::Span,
        RepetitivePeriods::SpanAndJoint,
    ];

    /// The name used in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            RepetitivePeriods::Lcm => "lcm",
            RepetitivePeriods::Span => "span",
            RepetitivePeriods::SpanAndJoint => "span-and-joint",
        }
    }
}

/// `[control.repetitive]`: the position-indexed repetitive controller (`pcs_control::repetitive`,
/// `docs/beyond.md`). Its delays, sample time, periods (from the line) and torque limit
/// (`control.torque_limit_nm`) come from the rest of the scenario; the plant's torque → force
/// response is identified by the simulation (`pcs_sim::tuning::frequency_response`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RepetitiveConfig {
    /// Learning gain γ per pass, dimensionless, in (0, 2]: the fraction of each harmonic's error
    /// removed per pass on the nominal plant.
    pub learning_gain: f64,
    /// Forgetting factor λ per pass, dimensionless, in [0, 1).
    pub forgetting: f64,
    /// Harmonics per period, 1..=4096.
    pub harmonics: u32,
    /// Highest harmonic frequency that learns and plays, Hz, in (0, 1e4].
    pub max_freq_hz: f64,
    /// Which periods are learned.
    pub periods: RepetitivePeriods,
    /// Proportional feedback gain, N m per N, >= 0 (0: off).
    pub feedback_gain: f64,
}

impl Default for RepetitiveConfig {
    /// The online settings of `docs/beyond.md`: γ 0.2, λ 0.01, 128 harmonics up to 15 Hz over
    /// the LCM period, no feedback.
    fn default() -> Self {
        RepetitiveConfig {
            learning_gain: 0.2,
            forgetting: 0.01,
            harmonics: 128,
            max_freq_hz: 15.0,
            periods: RepetitivePeriods::Lcm,
            feedback_gain: 0.0,
        }
    }
}

/// `[control.ilc]`: how `controller = "repetitive"` learns, and the settings of trip-to-trip
/// learning (`pcs_control::ilc`, `docs/beyond.md`). With `learning = "trips"` every
/// run first makes `trips` learning trips over the same line, each followed by the offline
/// update of the line map (the default); with `"online"` the `[control.repetitive]` settings
/// learn within the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IlcConfig {
    /// How it learns: trip to trip (the default) or online within the run.
    pub learning: RepetitiveLearning,
    /// Learning trips per speed band before the measured run, 0..=1000.
    pub trips: u32,
    /// Spacing of the learned speed bands, km/h, in [0, 50]: a map is learned at the run's mean
    /// speed ± (k + ½)·step for as many k as cover the run's speeds, and the run plays, at its
    /// measured speed, the interpolation between the two bands around it (so the run is never
    /// at a learned speed). 0: one map, learned at the run's own speed and played at any speed.
    pub speed_step_kmh: f64,
    /// Learned maps to play instead of learning (empty: learn them): a CSV in the format
    /// `pcsim run` writes (`line_maps.csv`). A relative path is relative to the scenario file's
    /// directory when the key is in the file, to the working directory when it is given by
    /// `--set`.
    pub maps_csv: String,
    /// Which speed selects the bands when the maps are played: the speed averaged over the last
    /// `speed_average_s` (an exponential average; the default), the mean speed since the start
    /// of the run, or the speed at the moment.
    pub schedule_by: Schedule,
    /// Time constant of the averaged speed (`schedule_by = "averaged-speed"`, and of
    /// `averaged_band_hz`), s, in (0, 1000].
    pub speed_average_s: f64,
    /// Averaged band of the played maps, Hz: at most one band `[from, to]` (0 <= from < to;
    /// empty: none; not with `time_locked_hz`). The part of each band's map at these temporal
    /// frequencies is blended at the speed averaged over `speed_average_s`, the rest at the
    /// `schedule_by` speed.
    pub averaged_band_hz: Vec<[f64; 2]>,
    /// Time-locked band of the played maps, Hz: at most one band `[from, to]` (0 <= from < to;
    /// empty: none). The part of each band's map at these temporal frequencies (at the band's
    /// speed) is played by the time since the run's start instead of by position
    /// (`pcs_control::line_maps::TimeLocked`): free vibrations that began at the start keep
    /// their phase in time, not in position, when the speed differs from the learned one.
    pub time_locked_hz: Vec<[f64; 2]>,
    /// Amplitude-and-phase interpolation between the two speed bands around the speed
    /// (`pcs_control::line_maps::PhaseBlend`) instead of the linear blend at each position.
    pub phase_interpolation: bool,
    /// In-trip speed trim (`pcs_control::line_maps::SpeedTrim`): while the run goes on, the
    /// factor on the scheduling speed (within ± `speed_trim_range_pct`) that best explains the
    /// force measured so far is re-estimated every 0.25 s from 2 s after the start (from the
    /// error measured from 1 s on, judged below `speed_trim_cutoff_hz`); it leaves 1 only where
    /// it lowers the modelled error by `speed_trim_threshold_pct`.
    pub speed_trim: bool,
    /// Largest speed trim, % of the speed, in (0, 20].
    pub speed_trim_range_pct: f64,
    /// The speed trim leaves 1 only where that lowers the modelled error by this share, %, in
    /// [0, 100).
    pub speed_trim_threshold_pct: f64,
    /// The speed trim judges the force below this temporal frequency, Hz, in (0, 1e4].
    pub speed_trim_cutoff_hz: f64,
    /// The speed trim acts while the trip's measured speeds span at most this, km/h, in
    /// (0, 1e4]; beyond, it is 1 for the rest of the trip.
    pub speed_trim_max_change_kmh: f64,
    /// Acceleration of the learning trips on speed ramps, m/s², in [0, 10] (0: none). A run
    /// whose speed varies at a rate of at least half of it (in either direction) also learns
    /// bands on trips that rise (or fall) at this acceleration over the whole line, labelled by
    /// their start speeds, and plays them in place of the constant-speed bands
    /// (`pcs_control::line_maps::RampBands`).
    pub ramp_accel_m_s2: f64,
    /// On-line correction within the trip: the online repetitive tables of
    /// `[control.repetitive]` learn, during the run, beside the played maps (off by default).
    pub online_correction: bool,
    /// Gain of the delay-compensated narrow-band feedback that acts beside the maps (while
    /// learning and when played), N m per N, >= 0 (0: off; `pcs_control::narrowband`).
    pub feedback_gain_nm_per_n: f64,
    /// Centre frequency of the narrow-band feedback, Hz, > 0 and below half the sample rate.
    pub feedback_hz: f64,
    /// Half-power half-width of the narrow-band feedback, Hz, in (0, feedback_hz].
    pub feedback_bandwidth_hz: f64,
    /// Phase of the narrow-band feedback, degrees (absent: designed from the plant response and
    /// the delays so that the loop gain is real and positive at `feedback_hz`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub feedback_phase_deg: Option<f64>,
    /// Gain of a second delay-compensated narrow-band feedback beside the maps (and the first),
    /// N m per N, >= 0 (0: off): damping for a second lightly damped resonance.
    pub second_feedback_gain_nm_per_n: f64,
    /// Centre frequency of the second narrow-band feedback, Hz, > 0 and below half the sample
    /// rate.
    pub second_feedback_hz: f64,
    /// Half-power half-width of the second narrow-band feedback, Hz, in (0, second_feedback_hz].
    pub second_feedback_bandwidth_hz: f64,
    /// Phase of the second narrow-band feedback, degrees (absent: designed like
    /// `feedback_phase_deg`, at `second_feedback_hz`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub second_feedback_phase_deg: Option<f64>,
    /// Learning gain γ per trip, dimensionless, in (0, 2].
    pub trip_gain: f64,
    /// Q rises from 0 at DC to 1 at this frequency, Hz, in [0, pass_hz).
    pub low_cut_hz: f64,
    /// Q = 1 up to this frequency, Hz, in (0, 1e4].
    pub pass_hz: f64,
    /// Q = 0 from this frequency on, Hz, in (pass_hz, 1e4].
    pub stop_hz: f64,
    /// Bands `[from, to]` in Hz where Q = 0 (at most 16; 0 <= from < to).
    pub notches_hz: Vec<[f64; 2]>,
    /// Node spacing of the line map, m, in (0, 10].
    pub grid_m: f64,
    /// Phase guard, degrees, in [0, 180) (0: off): a band whose response,
    /// estimated from the trip-to-trip changes, differs in phase from the model by more than
    /// this stops learning.
    pub phase_guard_deg: f64,
    /// Trip-level safeguard on (`pcs_control::ilc::Safeguard`): a learning trip whose 20 Hz σ
    /// over the window exceeds the best trip's by more than `safeguard_tolerance`, or that loses
    /// contact more, is rejected (the best map restored, the trip gain halved); the measured run
    /// plays the best learning trip's map.
    pub safeguard: bool,
    /// Relative tolerance of the safeguard, dimensionless, in [0, 1].
    pub safeguard_tolerance: f64,
    /// In-trip guard of the learning trips (`pcs_control::ilc::TripGuard`): a learning trip
    /// whose measured 20 Hz error over the last `trip_guard_window_s` exceeds its band's first
    /// trip (no control) at the same positions by more than `trip_guard_tolerance` falls back
    /// to the best map for the rest of the trip, and is rejected.
    pub trip_guard: bool,
    /// Comparison window of the in-trip guard, s, in (0, 10].
    pub trip_guard_window_s: f64,
    /// Relative tolerance of the in-trip guard on the RMS, dimensionless, in [0, 1].
    pub trip_guard_tolerance: f64,
    /// Most halvings of the trip gain by the safeguard, 0..=20 (the floor is
    /// `trip_gain / 2^safeguard_halvings`; a rejection at the floor stops the learning).
    pub safeguard_halvings: u32,
}

impl Default for IlcConfig {
    /// Trip learning, the named controller of `docs/beyond.md`: speed bands 1.25 km/h apart
    /// scheduled by the speed averaged over 3.25 s and blended in amplitude and phase, with the
    /// in-trip speed trim (± 2 %, threshold 15 %, judged below 12.5 Hz, while the trip's speeds
    /// span at most 1.25 km/h), 6 trips per band, γ 0.5 per trip, Q flat 0.5–15 Hz, zero
    /// from 20 Hz, no notch, grid 0.1 m, phase guard 60°, safeguard on (2 %, at most 4
    /// halvings), narrow-band feedback 0.5 N m/N at 3.5 Hz (±1.5 Hz).
    fn default() -> Self {
        IlcConfig {
            learning: RepetitiveLearning::Trips,
            trips: 6,
            speed_step_kmh: 1.25,
            maps_csv: String::new(),
            schedule_by: Schedule::AveragedSpeed,
            speed_average_s: 3.25,
            averaged_band_hz: Vec::new(),
            time_locked_hz: Vec::new(),
            phase_interpolation: true,
            speed_trim: true,
            speed_trim_range_pct: 2.0,
            speed_trim_threshold_pct: 15.0,
            speed_trim_cutoff_hz: 12.5,
            speed_trim_max_change_kmh: 1.25,
            ramp_accel_m_s2: 0.378,
            online_correction: false,
            feedback_gain_nm_per_n: 0.5,
            feedback_hz: 3.5,
            feedback_bandwidth_hz: 1.5,
            feedback_phase_deg: None,
            second_feedback_gain_nm_per_n: 0.0,
            second_feedback_hz: 17.5,
            second_feedback_bandwidth_hz: 1.0,
            second_feedback_phase_deg: None,
            trip_gain: 0.5,
            low_cut_hz: 0.5,
            pass_hz: 15.0,
            stop_hz: 20.0,
            notches_hz: Vec::new(),
            grid_m: 0.1,
            phase_guard_deg: 60.0,
            safeguard: true,
            safeguard_tolerance: 0.02,
            trip_guard: true,
            trip_guard_window_s: 1.0,
            trip_guard_tolerance: 0.0,
            safeguard_halvings: 4,
        }
    }
}

/// Spacing of the identification frequencies of the repetitive controller's response, Hz
/// (online learning).
pub const RESPONSE_STEP_HZ: f64 = 0.5;

/// Spacing of the identification frequencies for trip learning, Hz (finer: the response is
/// inverted up to `stop_hz`, across the plant's resonances).
pub const TRIP_RESPONSE_STEP_HZ: f64 = 0.25;

/// Most identification frequencies (up to 50 Hz; the response is held constant beyond the last).
pub const MAX_RESPONSE_FREQS: usize = 100;

/// Sine amplitude of the response identification, N m (as in `pcsim beyond`).
pub const RESPONSE_AMPLITUDE_NM: f64 = 20.0;

/// The frequencies (Hz) at which the repetitive controller's plant response is identified:
/// every [`RESPONSE_STEP_HZ`] from 0.5 Hz up to the first point at or above
/// `control.repetitive.max_freq_hz` (only harmonics up to it learn), at most
/// [`MAX_RESPONSE_FREQS`] points. 30 points for the default 15 Hz. With trip learning: every
/// [`TRIP_RESPONSE_STEP_HZ`] up to `control.ilc.stop_hz` (80 points for 20 Hz), at most
/// [`MAX_RESPONSE_FREQS`].
pub fn response_freqs_hz(s: &Scenario) -> Vec<f64> {
    let (top, step) = match s.control.ilc.learning {
        RepetitiveLearning::Online => (s.control.repetitive.max_freq_hz, RESPONSE_STEP_HZ),
        RepetitiveLearning::Trips => (s.control.ilc.stop_hz, TRIP_RESPONSE_STEP_HZ),
    };
    let n = ((top / step).ceil().max(1.0) as usize).min(MAX_RESPONSE_FREQS);
    (1..=n).map(|i| i as f64 * step).collect()
}

/// Identifies the plant's torque → force response for the repetitive controller of a scenario
/// (`tuning::frequency_response` at [`response_freqs_hz`], amplitude [`RESPONSE_AMPLITUDE_NM`],
/// without delays, noise or torque limit): one uncontrolled run plus one run per frequency.
pub fn repetitive_response(
    s: &Scenario,
    catenary: Arc<Catenary>,
) -> Result<Vec<ResponsePoint>, SimError> {
    tuning::frequency_response(s, catenary, &response_freqs_hz(s), RESPONSE_AMPLITUDE_NM)
}

/// The repetitive settings of a scenario (`[control.repetitive]`) with a measured response.
pub fn repetitive_settings(s: &Scenario, response: &[ResponsePoint]) -> RepetitiveSettings {
    let r = &s.control.repetitive;
    RepetitiveSettings {
        learning_gain: r.learning_gain,
        forgetting: r.forgetting,
        harmonics: r.harmonics as usize,
        max_freq_hz: r.max_freq_hz,
        periods: match r.periods {
            RepetitivePeriods::Lcm => Periods::Lcm,
            RepetitivePeriods::Span => Periods::Span,
            RepetitivePeriods::SpanAndJoint => Periods::SpanAndJoint,
        },
        feedback_gain: r.feedback_gain,
        response: response.to_vec(),
    }
}

/// The trip-learning settings of a scenario (`[control.ilc]`) with a measured response.
pub fn ilc_settings(s: &Scenario, response: &[ResponsePoint]) -> IlcSettings {
    let r = &s.control.ilc;
    IlcSettings {
        learning_gain: r.trip_gain,
        low_cut_hz: r.low_cut_hz,
        pass_hz: r.pass_hz,
        stop_hz: r.stop_hz,
        notches_hz: r.notches_hz.iter().map(|[a, b]| (*a, *b)).collect(),
        grid_m: r.grid_m,
        trips: r.trips,
        phase_guard_deg: r.phase_guard_deg,
        safeguard: r.safeguard,
        safeguard_tolerance: r.safeguard_tolerance,
        safeguard_halvings: r.safeguard_halvings,
        // With the feedback beside it, the map acts on the closed loop: its update inverts the
        // closed-loop response.
        response: match narrowband_bank(s, response) {
            fb if fb.is_empty() => response.to_vec(),
            fb => closed_loop_response_of(
                response,
                &fb,
                (s.control.sensor_delay_ms + s.control.actuator_delay_ms) * 1e-3,
            )
            .unwrap_or_else(|_| response.to_vec()),
        },
        feedback: narrowband_bank(s, response),
        trip_guard: r.trip_guard.then_some(pcs_control::ilc::TripGuard {
            window_s: r.trip_guard_window_s,
            tolerance: r.trip_guard_tolerance,
            cutoff_hz: s.stats.cutoff_hz,
        }),
    }
}

/// The narrow-band feedback of a scenario's trip learning (`control.ilc.feedback_*`), its phase
/// designed from the plant response and the scenario's delays
/// (`pcs_control::narrowband::design_phase_deg`) unless `feedback_phase_deg` is given; `None`
/// when `feedback_gain_nm_per_n` is 0.
pub fn narrowband_params(s: &Scenario, response: &[ResponsePoint]) -> Option<NarrowbandParams> {
    feedback_params(s, response, false)
}

/// The second narrow-band feedback of a scenario's trip learning
/// (`control.ilc.second_feedback_*`), designed like [`narrowband_params`]; `None` when
/// `second_feedback_gain_nm_per_n` is 0.
pub fn second_narrowband_params(
    s: &Scenario,
    response: &[ResponsePoint],
) -> Option<NarrowbandParams> {
    feedback_params(s, response, true)
}

/// The first (`control.ilc.feedback_*`) or the `second` (`control.ilc.second_feedback_*`)
/// narrow-band feedback: its phase the key's or, when that is not given, designed from
/// `response` and the scenario's delays (0 without a response); `None` when its gain is 0.
fn feedback_params(
    s: &Scenario,
    response: &[ResponsePoint],
    second: bool,
) -> Option<NarrowbandParams> {
    let r = &s.control.ilc;
    let (gain_nm_per_n, hz, bandwidth_hz, phase_deg) = if second {
        let g = r.second_feedback_gain_nm_per_n;
        (
            g,
            r.second_feedback_hz,
            r.second_feedback_bandwidth_hz,
            r.second_feedback_phase_deg,
        )
    } else {
        let g = r.feedback_gain_nm_per_n;
        (
            g,
            r.feedback_hz,
            r.feedback_bandwidth_hz,
            r.feedback_phase_deg,
        )
    };
    if gain_nm_per_n == 0.0 {
        return None;
    }
    let delay = (s.control.sensor_delay_ms + s.control.actuator_delay_ms) * 1e-3;
    let phase = match phase_deg {
        Some(p) => p,
        None if response.is_empty() => 0.0,
        None => design_phase_deg(response, hz, delay, 0.0),
    };
    Some(NarrowbandParams {
        sample_time_s: s.sample_time_s(),
        centre_hz: hz,
        bandwidth_hz,
        gain_nm_per_n,
        phase_deg: phase,
    })
}

/// Every narrow-band feedback of a scenario's trip learning, in parallel: the first
/// ([`narrowband_params`]) and the second ([`second_narrowband_params`]), those switched on.
pub fn narrowband_bank(s: &Scenario, response: &[ResponsePoint]) -> Vec<NarrowbandParams> {
    narrowband_params(s, response)
        .into_iter()
        .chain(second_narrowband_params(s, response))
        .collect()
}

/// The repetitive controller's parameters of a scenario with a measured response (its delays,
/// sample time, periods from the line, torque limit).
pub fn repetitive_params(s: &Scenario, response: &[ResponsePoint]) -> RepetitiveParams {
    tuning::repetitive_params(s, &repetitive_settings(s, response))
}

/// The controller of trip learning: the learned maps (required), the narrow-band feedback
/// beside them when `control.ilc.feedback_gain_nm_per_n > 0` (its phase designed from
/// `response` unless given), and the online tables of `[control.repetitive]` when
/// `control.ilc.online_correction` (from `response`).
fn trip_controller(
    s: &Scenario,
    response: Option<&[ResponsePoint]>,
    maps: Option<&Arc<LineMaps>>,
) -> Result<Box<dyn Controller>, SimError> {
    let m = maps.ok_or_else(|| {
        SimError::field(
            "control.controller",
            "repetitive",
            "trip learning needs learned line maps (a learning experiment, or control.ilc.maps_csv)",
        )
    })?;
    let ilc = &s.control.ilc;
    let played = if ilc.speed_trim {
        let r = response.ok_or_else(|| {
            SimError::field(
                "control.ilc.speed_trim",
                true,
                "needs the identified frequency response",
            )
        })?;
        // The response the maps were learned against (the feedback closed around the plant).
        let learned_against = ilc_settings(s, r).response;
        ScheduledMaps::try_new_with_trim(
            scheduled_maps_params(s),
            m.clone(),
            &learned_against,
            pcs_control::line_maps::SpeedTrimParams {
                range: ilc.speed_trim_range_pct * 1e-2,
                step: 1e-3,
                record_from_s: 1.0,
                first_s: 2.0,
                every_s: 0.25,
                sensor_lag_s: s.control.sensor_delay_ms * 1e-3,
                min_gain: ilc.speed_trim_threshold_pct * 1e-2,
                cost_cutoff_hz: ilc.speed_trim_cutoff_hz,
                max_speed_change: ilc.speed_trim_max_change_kmh / 3.6,
            },
        )?
    } else {
        ScheduledMaps::try_new(scheduled_maps_params(s), m.clone())?
    };
    let mut parts: Vec<Box<dyn Controller>> = vec![Box::new(played)];
    if ilc.feedback_gain_nm_per_n > 0.0 && ilc.feedback_phase_deg.is_none() && response.is_none() {
        return Err(SimError::field(
            "control.ilc.feedback_phase_deg",
            "(designed)",
            "designing the feedback's phase needs the identified frequency response; give the phase",
        ));
    }
    if ilc.second_feedback_gain_nm_per_n > 0.0
        && ilc.second_feedback_phase_deg.is_none()
        && response.is_none()
    {
        return Err(SimError::field(
            "control.ilc.second_feedback_phase_deg",
            "(designed)",
            "designing the feedback's phase needs the identified frequency response; give the phase",
        ));
    }
    for p in narrowband_bank(s, response.unwrap_or(&[])) {
        parts.push(Box::new(NarrowbandFeedback::try_new(p)?));
    }
    if ilc.online_correction {
        let r = response.ok_or_else(|| {
            SimError::field(
                "control.ilc.online_correction",
                true,
                "needs the identified frequency response",
            )
        })?;
        parts.push(Box::new(Repetitive::try_new(repetitive_params(s, r))?));
    }
    Ok(if parts.len() == 1 {
        parts.pop().expect("one part")
    } else {
        Box::new(Parallel::try_new(parts, s.control.torque_limit_nm)?)
    })
}

/// The parameters with which learned line maps are played in a scenario (its sample time,
/// actuator delay and torque limit).
pub fn scheduled_maps_params(s: &Scenario) -> ScheduledMapsParams {
    ScheduledMapsParams {
        schedule: s.control.ilc.schedule_by,
        sample_time_s: s.sample_time_s(),
        output_lead_s: s.control.actuator_delay_ms * 1e-3,
        output_limit_nm: s.control.torque_limit_nm,
        time_locked_hz: s.control.ilc.time_locked_hz.first().map(|[a, b]| (*a, *b)),
        interpolation: if s.control.ilc.phase_interpolation {
            pcs_control::line_maps::Interpolation::Phase
        } else {
            pcs_control::line_maps::Interpolation::Linear
        },
        average_time_s: s.control.ilc.speed_average_s,
        averaged_hz: s
            .control
            .ilc
            .averaged_band_hz
            .first()
            .map(|[a, b]| (*a, *b)),
    }
}
