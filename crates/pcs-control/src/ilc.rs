//! Trip-to-trip iterative learning control (ILC) on a *line map*: a feedforward torque table
//! indexed by the position along the whole line, played during a trip and updated offline,
//! between trips, from the whole recorded error of the previous trip.
//!
//! ## Idea
//! A railway line is driven over and over, and the pantograph's excitation (supports, droppers,
//! busbar joints, the start transient) is the same on every trip at the same position. During a
//! trip the controller plays `u(x + v τa)` from the map — ahead of the actuator delay, so the
//! torque acts where it was meant to — and records the error it sees at the position where it was
//! measured, `x − v τs`. After the trip the whole record is known, so the update may be
//! *non-causal* and zero-phase:
//!
//! ```text
//! U_{j+1}(f) = Q(f) · ( U_j(f) − γ · E_j(f) / P(f) )           (per spatial frequency)
//! ```
//!
//! with `U`, `E` the Fourier transforms over position of map and error (a spatial frequency κ
//! is the time frequency `f = v κ / 2π` at the trip's speed `v`), `P(f)` the plant's torque →
//! force response measured once (N per N m, as for [`crate::repetitive`]), `γ` the learning gain
//! and `Q` a zero-phase filter: 0 at DC rising to 1 at `low_cut_hz`, 1 up to `pass_hz`, a raised
//! cosine down to 0 at `stop_hz`, and 0 in optional notch bands (where the measured phase is not
//! trusted). The delays are no part of `P`: they are exact position shifts.
//!
//! ## Convergence
//! With `e_j = d + P_true u_j` for a repeating disturbance `d`, the error at each frequency obeys
//! `E_{j+1} = Q(1 − γ P_true/P) E_j + (1 − Q) d` (up to the `Q`-filtering of `U_j`): it converges
//! where `|Q (1 − γ Δ)| < 1`, `Δ = P_true/P = r e^{iφ}`, i.e. for `Q = 1` where
//! `γ r < 2 cos φ` — a phase error below 90° and a small enough γ. With `Q = 1` and an exact
//! model the error falls by `(1 − γ)` per trip; the limit error is `(1 − Q) d / (1 − Q + QγΔ)`.
//! [`TripReport::growing_bands`] flags the 1 Hz bands whose error grew since the previous trip
//! (the sign of a band that does not converge).
//!
//! ## Safeguard
//! Where the model is wrong (or the plant leaves the linear regime, e.g. the contact opens), an
//! update can make the next trip worse. The trip-level [`Safeguard`] (on by default) compares
//! each trip's measure (given by the caller, e.g. the windowed 20 Hz σ, with its contact loss)
//! with the best trip so far; a trip worse by more than a tolerance, or with more loss of
//! contact, is rejected: the best map is restored, γ is halved (not below a floor; a rejection
//! at the floor freezes the learning) and the update is made again from the best trip's record.
//! So the best trip's measure never increases, and [`Ilc::restore_best`] gives the map that
//! achieved it.
//!
//! [`Ilc::step`] allocates nothing (map and record are allocated at construction); the update
//! ([`Ilc::end_trip`]) allocates and runs between trips. Sign convention of the crate: the output
//! is a hinge torque, positive raises the head.

use crate::repetitive::{inverse_response, ResponsePoint};
use crate::{ControlError, ControlInput, Controller};
use std::f64::consts::PI;
use std::sync::{Arc, Mutex};

/// Most nodes of a line map.
pub const MAX_MAP_NODES: usize = 1 << 21;
/// Most notch bands.
pub const MAX_NOTCHES: usize = 16;
/// Width of the bands of [`TripReport::band_error_rms_n`], Hz.
pub const BAND_HZ: f64 = 1.0;

/// Parameters of [`Ilc`]. Start from [`IlcParams::default_for`] and override.
#[derive(Debug, Clone, PartialEq)]
pub struct IlcParams {
    /// Sample period Ts, s (`> 0`, ≤ 10).
    pub sample_time_s: f64,
    /// Position of the map's first node, m (finite).
    pub start_m: f64,
    /// Length of the map, m (`> 0`; at most [`MAX_MAP_NODES`] nodes).
    pub length_m: f64,
    /// Node spacing of the map, m (`> 0`, ≤ 10). Default 0.1 m.
    pub grid_m: f64,
    /// Learning gain γ per trip, dimensionless (`0 < γ ≤ 2`). Default 0.5.
    pub learning_gain: f64,
    /// Q rises from 0 at DC to 1 at this frequency, Hz (`0 ≤ low_cut < pass`). Default 0.5 Hz.
    pub low_cut_hz: f64,
    /// Q = 1 up to this frequency, Hz (`> 0`). Default 15 Hz.
    pub pass_hz: f64,
    /// Q = 0 from this frequency on, Hz (`> pass_hz`, ≤ 1e4). Default 20 Hz.
    pub stop_hz: f64,
    /// Bands `(from, to)` in Hz where Q = 0 (`0 ≤ from < to`, at most [`MAX_NOTCHES`]).
    pub notches_hz: Vec<(f64, f64)>,
    /// Sensor delay τs, s (`0..=10`): the error seen now was measured at `x − v τs`.
    pub sensor_lag_s: f64,
    /// Actuator delay τa, s (`0..=10`): the torque is read from the map at `x + v τa`.
    pub output_lead_s: f64,
    /// The plant's torque → force response (`1..=256` points, frequencies strictly increasing;
    /// see [`crate::repetitive::RepetitiveParams::inverse_response`]).
    pub response: Vec<ResponsePoint>,
    /// Torque limit, N m (`None`: unlimited): the output is clamped to `[−L, L]`, and so is the
    /// map after each update (anti-windup). `> 0`.
    pub output_limit_nm: Option<f64>,
    /// Phase guard, degrees (`None`: off; else in (0, 180)): after each trip the plant's response
    /// in every [`GUARD_BAND_HZ`] band is estimated from the trip-to-trip changes,
    /// `P̂ = Σ ΔE ΔU* / Σ |ΔU|²`; a band whose map changed (at least [`GUARD_MIN_SHARE`] of the
    /// largest band's `Σ|ΔU|²`), whose changes are coherent (coherence ≥ ½: explained by the
    /// map, not by noise) and where `P̂` and the model `P` differ in phase by more than
    /// this is switched off for good (Q = 0 there: its map content is removed too). Default 60°.
    pub phase_guard_deg: Option<f64>,
    /// Trip-level safeguard (`None`: off; see [`Safeguard`]). Default on, with
    /// [`Safeguard::default`].
    pub safeguard: Option<Safeguard>,
    /// In-trip guard (`None`: off; see [`TripGuard`]). Default off.
    pub trip_guard: Option<TripGuard>,
}

/// The in-trip guard of [`Ilc`]: the bound on what a learning trip may do, judged from the
/// measured force while the trip runs.
///
/// The first trip the controller makes (with an empty map: no control) is kept as the
/// *reference*: its measured error, low-passed (2nd-order Butterworth at `cutoff_hz`), on every
/// node of the map. On every later trip the controller low-passes its measured error the same
/// way and compares, sample by sample, the sum of its squares over the last `window_s` with the
/// reference's sum over the same nodes. When the trip's exceeds `(1 + tolerance)²` times the
/// reference's, the trip is worse than no control was there: the controller *falls back* for
/// the rest of the trip to the map of the best trip so far (the empty map when there is none
/// or the safeguard is off), and the trip counts as rejected by the safeguard (its mixed record
/// is not used for an update). The reference is a measurement (noise included), so the guard
/// never needs the simulated force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TripGuard {
    /// Length of the comparison window, s (`> 0`, ≤ 10). Default 1 s.
    pub window_s: f64,
    /// Relative tolerance on the RMS over the window, dimensionless (`0..=1`). Default 0.
    pub tolerance: f64,
    /// Cut-off of the low-pass of the measured error, Hz (`> 0`, below half the sample rate).
    /// Default 20 Hz (the statistics' band).
    pub cutoff_hz: f64,
}

impl Default for TripGuard {
    fn default() -> Self {
        TripGuard {
            window_s: 1.0,
            tolerance: 0.0,
            cutoff_hz: 20.0,
        }
    }
}

/// The trip-level safeguard of [`Ilc`] (standard in practical ILC: a monotone-in-the-best
/// iteration with step halving).
///
/// After each trip its *measure* (a number where smaller is better: the caller's score given to
/// [`Ilc::end_trip_scored`], e.g. the windowed 20 Hz σ of the contact force, or else the RMS of
/// the recorded error) and its contact loss are compared with the best trip so far. The trip is
/// **rejected** when its measure exceeds the best one by more than `tolerance` (relative), when
/// it lost contact more than the best trip, or when it failed (a non-finite measure). On a
/// rejection the map is restored to the best trip's map and the learning gain is halved, and the
/// update is made from the best trip's record with the halved gain. The gain is not halved below
/// `γ / 2^max_halvings`; a rejection at that floor **freezes** the learning (the map stays the
/// best one). A trip is the new best when it is accepted and lexicographically better in
/// (contact loss, measure). [`Ilc::restore_best`] puts the best map back (for the evaluation).
/// The gain is never raised again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Safeguard {
    /// Relative tolerance on the measure, dimensionless (`0..=1`). Default 0.02: a trip more than
    /// 2 % worse than the best one is rejected.
    pub tolerance: f64,
    /// Most halvings of the learning gain (`0..=20`); the floor is `γ / 2^max_halvings`.
    /// Default 4 (γ = 0.5 → floor 0.03125).
    pub max_halvings: u32,
}

impl Default for Safeguard {
    fn default() -> Self {
        Safeguard {
            tolerance: 0.02,
            max_halvings: 4,
        }
    }
}

/// A trip's score for the safeguard ([`Ilc::end_trip_scored`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TripScore {
    /// The trip's measure, any unit, smaller is better (non-finite: the trip failed).
    pub measure: f64,
    /// Share of the trip (or its window) without contact, %.
    pub contact_loss_pct: f64,
}

/// What the safeguard did after a trip ([`TripReport::safeguard`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SafeguardAction {
    /// The safeguard is off.
    Off,
    /// The trip was accepted and is the best so far (the first trip always is).
    Best,
    /// The trip was accepted (within the tolerance of the best) but is not the best.
    Accepted,
    /// The trip was rejected: the map was restored to the best one, the gain halved and the
    /// update made from the best trip.
    Rejected,
    /// Rejected at the gain floor (or earlier frozen): the map stays the best one, no update.
    Frozen,
}

/// Width of the bands of the phase guard, Hz.
pub const GUARD_BAND_HZ: f64 = 0.5;
/// The phase guard judges only bands whose map change `Σ|ΔU|²` is at least this share of the
/// largest band's.
pub const GUARD_MIN_SHARE: f64 = 0.01;

impl IlcParams {
    /// Defaults for a sample time (s), a map from `start_m` over `length_m` (m) and known sensor
    /// and actuator delays (s): grid 0.1 m, γ = 0.5, Q from 0.5 Hz, flat to 15 Hz, zero from
    /// 20 Hz, no notch, a flat unit response, no limit.
    pub fn default_for(
        sample_time_s: f64,
        start_m: f64,
        length_m: f64,
        sensor_delay_s: f64,
        actuator_delay_s: f64,
    ) -> Self {
        IlcParams {
            sample_time_s,
            start_m,
            length_m,
            grid_m: 0.1,
            learning_gain: 0.5,
            low_cut_hz: 0.5,
            pass_hz: 15.0,
            stop_hz: 20.0,
            notches_hz: Vec::new(),
            sensor_lag_s: sensor_delay_s,
            output_lead_s: actuator_delay_s,
            response: vec![ResponsePoint {
                freq_hz: 0.0,
                gain_n_per_nm: 1.0,
                phase_deg: 0.0,
            }],
            output_limit_nm: None,
            phase_guard_deg: Some(60.0),
            safeguard: Some(Safeguard::default()),
            trip_guard: None,
        }
    }

    /// Number of map nodes.
    pub fn nodes(&self) -> usize {
        (self.length_m / self.grid_m).ceil() as usize + 1
    }

    /// Checks every field; the errors name `control.ilc.<field>`.
    pub fn validate(&self) -> Result<(), ControlError> {
        let f = |name: &str| format!("control.ilc.{name}");
        let pos = |name: &str, v: f64, max: f64| ControlError::check_positive(&f(name), v, max);
        pos("sample_time_s", self.sample_time_s, 10.0)?;
        ControlError::check(
            self.start_m.is_finite(),
            f("start_m"),
            self.start_m,
            "finite",
        )?;
        pos("length_m", self.length_m, 1.0e7)?;
        pos("grid_m", self.grid_m, 10.0)?;
        ControlError::check(
            self.nodes() <= MAX_MAP_NODES,
            f("grid_m"),
            self.grid_m,
            format_args!(
                "at least length_m / {} = {} m",
                MAX_MAP_NODES - 1,
                self.length_m / (MAX_MAP_NODES - 1) as f64
            ),
        )?;
        pos("learning_gain", self.learning_gain, 2.0)?;
        pos("pass_hz", self.pass_hz, 1.0e4)?;
        ControlError::check(
            self.stop_hz.is_finite() && self.stop_hz > self.pass_hz && self.stop_hz <= 1.0e4,
            f("stop_hz"),
            self.stop_hz,
            format_args!("> pass_hz = {} and <= 10000", self.pass_hz),
        )?;
        ControlError::check(
            self.low_cut_hz.is_finite() && self.low_cut_hz >= 0.0 && self.low_cut_hz < self.pass_hz,
            f("low_cut_hz"),
            self.low_cut_hz,
            format_args!(">= 0 and < pass_hz = {}", self.pass_hz),
        )?;
        ControlError::check(
            self.notches_hz.len() <= MAX_NOTCHES,
            f("notches_hz"),
            format_args!("{} bands", self.notches_hz.len()),
            "at most 16 bands",
        )?;
        for (i, &(a, b)) in self.notches_hz.iter().enumerate() {
            ControlError::check(
                a.is_finite() && b.is_finite() && a >= 0.0 && b > a,
                format_args!("control.ilc.notches_hz[{i}]"),
                format_args!("[{a}, {b}]"),
                "0 <= from < to, finite",
            )?;
        }
        ControlError::check_lead_s(&f("sensor_lag_s"), self.sensor_lag_s)?;
        ControlError::check_lead_s(&f("output_lead_s"), self.output_lead_s)?;
        // The response curve has the repetitive controller's rules; re-use its checks, with
        // this controller's field names.
        let mut rp = crate::repetitive::RepetitiveParams::default_for(1e-3, 0.0, 0.0);
        rp.response = self.response.clone();
        rp.validate().map_err(|e| match e {
            ControlError::OutOfRange { name, value, range } => ControlError::OutOfRange {
                name: name.replace("control.repetitive.", "control.ilc."),
                value,
                range,
            },
        })?;
        ControlError::check_torque_limit(self.output_limit_nm)?;
        if let Some(g) = self.phase_guard_deg {
            ControlError::check(
                g.is_finite() && g > 0.0 && g < 180.0,
                f("phase_guard_deg"),
                g,
                "> 0 and < 180 degrees",
            )?;
        }
        if let Some(g) = self.trip_guard {
            ControlError::check(
                g.window_s.is_finite() && g.window_s > 0.0 && g.window_s <= 10.0,
                f("trip_guard_window_s"),
                g.window_s,
                "> 0 and <= 10 s",
            )?;
            ControlError::check(
                g.tolerance.is_finite() && (0.0..=1.0).contains(&g.tolerance),
                f("trip_guard_tolerance"),
                g.tolerance,
                "0..=1 (a fraction)",
            )?;
            let nyq = 0.5 / self.sample_time_s;
            ControlError::check_below_nyquist(f("trip_guard_cutoff_hz"), g.cutoff_hz, nyq)?;
        }
        if let Some(sg) = self.safeguard {
            ControlError::check(
                sg.tolerance.is_finite() && (0.0..=1.0).contains(&sg.tolerance),
                f("safeguard_tolerance"),
                sg.tolerance,
                "0..=1 (a fraction)",
            )?;
            ControlError::check(
                sg.max_halvings <= 20,
                f("safeguard_halvings"),
                sg.max_halvings,
                "0..=20",
            )?;
        }
        Ok(())
    }

    /// The zero-phase learning filter Q at `freq_hz` (Hz, its absolute value is used), in [0, 1].
    pub fn q(&self, freq_hz: f64) -> f64 {
        let f = freq_hz.abs();
        if self.notches_hz.iter().any(|&(a, b)| f >= a && f <= b) {
            return 0.0;
        }
        if f >= self.stop_hz {
            0.0
        } else if f > self.pass_hz {
            0.5 * (1.0 + (PI * (f - self.pass_hz) / (self.stop_hz - self.pass_hz)).cos())
        } else if f < self.low_cut_hz {
            0.5 * (1.0 - (PI * f / self.low_cut_hz).cos())
        } else {
            1.0
        }
    }

    /// `1 / P(f)` as (re, im), N m per N (see
    /// [`crate::repetitive::RepetitiveParams::inverse_response`]).
    pub fn inverse_response(&self, freq_hz: f64) -> (f64, f64) {
        inverse_response(&self.response, freq_hz)
    }
}

/// What one offline update saw and did ([`Ilc::end_trip`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TripReport {
    /// Index of the trip just finished (0: the first).
    pub trip: usize,
    /// Samples recorded on the map.
    pub samples: usize,
    /// Mean speed of the trip, m/s.
    pub speed_m_s: f64,
    /// RMS of the recorded error over the covered nodes, N.
    pub error_rms_n: f64,
    /// RMS of the recorded error in each 1 Hz band `[k, k + 1)` Hz up to `stop_hz`, N (Parseval
    /// over the covered nodes).
    pub band_error_rms_n: Vec<f64>,
    /// Bands (their lower edge, Hz) where Q > 0 and the error grew by more than 10 % since the
    /// previous trip: a sign of non-convergence there (empty on the first trip).
    pub growing_bands: Vec<f64>,
    /// Bands (their lower edge, Hz) that the phase guard has switched off so far.
    pub guarded_bands: Vec<f64>,
    /// RMS of the new map over the covered nodes, N m.
    pub map_rms_nm: f64,
    /// Largest |value| of the new map, N m.
    pub map_max_nm: f64,
    /// The trip's measure used by the safeguard (the caller's score, or `error_rms_n`).
    pub measure: f64,
    /// What the safeguard did ([`SafeguardAction::Off`] when it is off).
    pub safeguard: SafeguardAction,
    /// The best trip so far (after this one), when the safeguard is on.
    pub best_trip: Option<usize>,
    /// The learning gain of this update (after any halving), dimensionless (0 when frozen).
    pub learning_gain: f64,
    /// Where the in-trip guard fell back to the best map during the trip, m (`None`: it did
    /// not, or it is off).
    pub guard_fell_back_at_m: Option<f64>,
}

/// Spectra (U, E) per FFT bin of a map and its recorded error.
type Spectra = Vec<((f64, f64), (f64, f64))>;

/// The best trip so far (safeguard).
#[derive(Debug, Clone)]
struct BestTrip {
    trip: usize,
    measure: f64,
    loss_pct: f64,
    map: Vec<f64>,
    spec: Spectra,
    df: f64,
}

/// The trip-to-trip ILC controller (see the module docs).
#[derive(Debug, Clone)]
pub struct Ilc {
    params: IlcParams,
    map: Vec<f64>,
    err_sum: Vec<f64>,
    err_n: Vec<u32>,
    prev_x: Option<f64>,
    first: Option<(f64, f64)>,
    last: (f64, f64),
    trips: usize,
    prev_bands: Vec<f64>,
    /// Spectra (U, E) of the previous update, per FFT bin.
    prev_spec: Spectra,
    /// Bands switched off by the phase guard.
    guarded: Vec<bool>,
    /// The current learning gain (halved by the safeguard).
    gain: f64,
    /// Halvings done by the safeguard.
    halvings: u32,
    /// The safeguard froze the learning.
    frozen: bool,
    best: Option<BestTrip>,
    /// The in-trip guard's state (when on).
    guard: Option<GuardState>,
}

/// The in-trip guard's state ([`TripGuard`]); every buffer is allocated at construction.
#[derive(Debug, Clone)]
struct GuardState {
    params: TripGuard,
    lp: crate::filter::Butterworth,
    /// Low-passed measured error of this trip, summed and counted per node.
    lp_sum: Vec<f64>,
    lp_n: Vec<u32>,
    /// The reference trip's low-passed measured error per node (NaN: not measured there).
    reference: Vec<f64>,
    has_reference: bool,
    /// The last `window` samples' (error², reference²), a ring.
    ring: Vec<(f64, f64)>,
    next: usize,
    filled: usize,
    sum_e: f64,
    sum_r: f64,
    /// The map played after a fall-back (the best map at the trip's start).
    fallback: Vec<f64>,
    fell_back_at: Option<f64>,
}

impl GuardState {
    fn new(params: TripGuard, sample_time_s: f64, nodes: usize) -> Result<Self, ControlError> {
        let window = ((params.window_s / sample_time_s).round() as usize).max(1);
        Ok(GuardState {
            lp: crate::filter::Butterworth::try_new_named(
                "control.ilc.trip_guard",
                2,
                params.cutoff_hz,
                1.0 / sample_time_s,
            )?,
            params,
            lp_sum: vec![0.0; nodes],
            lp_n: vec![0; nodes],
            reference: vec![f64::NAN; nodes],
            has_reference: false,
            ring: vec![(0.0, 0.0); window],
            next: 0,
            filled: 0,
            sum_e: 0.0,
            sum_r: 0.0,
            fallback: vec![0.0; nodes],
            fell_back_at: None,
        })
    }

    fn begin_trip(&mut self, best: Option<&[f64]>) {
        self.lp.reset_to(0.0);
        self.lp_sum.iter_mut().for_each(|v| *v = 0.0);
        self.lp_n.iter_mut().for_each(|v| *v = 0);
        self.ring.iter_mut().for_each(|v| *v = (0.0, 0.0));
        self.next = 0;
        self.filled = 0;
        self.sum_e = 0.0;
        self.sum_r = 0.0;
        self.fell_back_at = None;
        match best {
            Some(m) => self.fallback.copy_from_slice(m),
            None => self.fallback.iter_mut().for_each(|v| *v = 0.0),
        }
    }

    /// One measured error `e` at node `node` (`None`: off the map) and position `x`.
    #[inline]
    fn observe(&mut self, e: f64, node: Option<usize>, x: f64) {
        let y = self.lp.filter(e);
        let Some(i) = node else { return };
        self.lp_sum[i] += y;
        self.lp_n[i] += 1;
        let r = self.reference[i];
        if !self.has_reference || !r.is_finite() || self.fell_back_at.is_some() {
            return;
        }
        let (oe, or) = self.ring[self.next];
        self.sum_e += y * y - oe;
        self.sum_r += r * r - or;
        self.ring[self.next] = (y * y, r * r);
        self.next = (self.next + 1) % self.ring.len();
        self.filled = (self.filled + 1).min(self.ring.len());
        let lim = (1.0 + self.params.tolerance).powi(2);
        if self.filled == self.ring.len() && self.sum_e > lim * self.sum_r.max(0.0) {
            self.fell_back_at = Some(x);
        }
    }

    /// After the first trip: its record becomes the reference.
    fn take_reference(&mut self) {
        for (r, (&s, &n)) in self
            .reference
            .iter_mut()
            .zip(self.lp_sum.iter().zip(&self.lp_n))
        {
            *r = if n > 0 { s / n as f64 } else { f64::NAN };
        }
        self.has_reference = true;
    }
}

impl Ilc {
    /// Builds the controller with an empty (zero) map; every parameter is checked
    /// ([`IlcParams::validate`]).
    pub fn try_new(params: IlcParams) -> Result<Self, ControlError> {
        params.validate()?;
        let n = params.nodes();
        let (params_guard, sample_time) = (params.trip_guard, params.sample_time_s);
        Ok(Ilc {
            gain: params.learning_gain,
            params,
            map: vec![0.0; n],
            err_sum: vec![0.0; n],
            err_n: vec![0; n],
            prev_x: None,
            first: None,
            last: (0.0, 0.0),
            trips: 0,
            prev_bands: Vec::new(),
            prev_spec: Vec::new(),
            guarded: Vec::new(),
            halvings: 0,
            frozen: false,
            best: None,
            guard: match params_guard {
                Some(g) => Some(GuardState::new(g, sample_time, n)?),
                None => None,
            },
        })
    }

    /// Builds the controller with a given map (N m per node, [`IlcParams::nodes`] values).
    pub fn with_map(params: IlcParams, map: &[f64]) -> Result<Self, ControlError> {
        let mut c = Ilc::try_new(params)?;
        ControlError::check(
            map.len() == c.map.len() && map.iter().all(|v| v.is_finite()),
            "control.ilc.map",
            format_args!("{} values", map.len()),
            format_args!("{} finite values (one per node)", c.map.len()),
        )?;
        c.map.copy_from_slice(map);
        Ok(c)
    }

    /// The parameters.
    pub fn params(&self) -> &IlcParams {
        &self.params
    }

    /// The map, N m, at nodes `start_m + i · grid_m`.
    pub fn map(&self) -> &[f64] {
        &self.map
    }

    /// Trips finished (updates done).
    pub fn trips(&self) -> usize {
        self.trips
    }

    /// The current learning gain, dimensionless (the safeguard halves it on a rejection).
    pub fn learning_gain(&self) -> f64 {
        self.gain
    }

    /// Whether the safeguard has frozen the learning.
    pub fn frozen(&self) -> bool {
        self.frozen
    }

    /// The best trip so far and its measure (safeguard on and at least one trip scored).
    pub fn best_trip(&self) -> Option<(usize, f64)> {
        self.best.as_ref().map(|b| (b.trip, b.measure))
    }

    /// Puts the best trip's map back (the map the best trip played). Returns `false` (and
    /// changes nothing) when there is no best trip (safeguard off, or no trip scored yet).
    pub fn restore_best(&mut self) -> bool {
        match &self.best {
            Some(b) => {
                self.map.copy_from_slice(&b.map);
                true
            }
            None => false,
        }
    }

    /// The map's torque at position `x_m` (m), N m: linear interpolation, 0 outside the map.
    #[inline]
    pub fn feedforward_at(&self, x_m: f64) -> f64 {
        map_value(&self.map, self.params.start_m, self.params.grid_m, x_m)
    }

    /// Records an error `e_n` (N) measured at position `x_m` (m) at time `t_s` (s) on the
    /// nearest node. Allocation-free.
    #[inline]
    pub fn record(&mut self, x_m: f64, e_n: f64, t_s: f64) {
        let p = &self.params;
        let s = ((x_m - p.start_m) / p.grid_m).round();
        if s >= 0.0 && (s as usize) < self.map.len() && e_n.is_finite() {
            let i = s as usize;
            self.err_sum[i] += e_n;
            self.err_n[i] += 1;
            if self.first.is_none() {
                self.first = Some((t_s, x_m));
            }
            self.last = (t_s, x_m);
        }
    }

    /// Clears the record of the current trip (the map is kept).
    pub fn begin_trip(&mut self) {
        self.err_sum.iter_mut().for_each(|v| *v = 0.0);
        self.err_n.iter_mut().for_each(|v| *v = 0);
        self.prev_x = None;
        self.first = None;
        if let Some(g) = self.guard.as_mut() {
            g.begin_trip(self.best.as_ref().map(|b| b.map.as_slice()));
        }
    }

    /// Whether the in-trip guard has fallen back during the current trip, and where (m).
    pub fn guard_fell_back_at(&self) -> Option<f64> {
        self.guard.as_ref().and_then(|g| g.fell_back_at)
    }

    /// Whether the in-trip guard holds its reference (after the first trip).
    pub fn guard_has_reference(&self) -> bool {
        self.guard.as_ref().is_some_and(|g| g.has_reference)
    }

    /// The recorded error per node, N: the mean of its samples; nodes without samples between
    /// recorded ones are interpolated linearly, those outside are 0. Also the covered node range.
    pub fn recorded_error(&self) -> (Vec<f64>, Option<(usize, usize)>) {
        let n = self.map.len();
        let mut e = vec![0.0; n];
        let mut last: Option<usize> = None;
        let mut first: Option<usize> = None;
        for i in 0..n {
            if self.err_n[i] == 0 {
                continue;
            }
            e[i] = self.err_sum[i] / self.err_n[i] as f64;
            if let Some(j) = last {
                for k in j + 1..i {
                    let t = (k - j) as f64 / (i - j) as f64;
                    e[k] = e[j] + t * (e[i] - e[j]);
                }
            }
            first.get_or_insert(i);
            last = Some(i);
        }
        (e, first.zip(last))
    }

    /// The offline update after a trip (module docs), then [`Ilc::begin_trip`], with the
    /// safeguard (if on) judging the trip by the RMS of its recorded error and no contact loss.
    /// See [`Ilc::end_trip_scored`].
    pub fn end_trip(&mut self) -> Option<TripReport> {
        self.end_trip_scored(None)
    }

    /// The offline update after a trip (module docs), then [`Ilc::begin_trip`]. `score` is the
    /// trip's measure for the safeguard ([`Safeguard`]; `None`: the RMS of the recorded error,
    /// no contact loss). Returns `None` (and changes nothing but the record) when the trip
    /// recorded fewer than two samples or no speed, unless the safeguard rejects it (a failed
    /// trip with a non-finite score): then the best map is restored and the gain halved as for
    /// any rejection.
    pub fn end_trip_scored(&mut self, score: Option<TripScore>) -> Option<TripReport> {
        // The in-trip guard: the first trip is its reference; a trip that fell back is
        // rejected (its record mixes two maps).
        let fell_back = self.guard_fell_back_at();
        if let Some(g) = self.guard.as_mut() {
            if !g.has_reference {
                g.take_reference();
            }
        }
        let (e, range) = self.recorded_error();
        let samples: usize = self.err_n.iter().map(|&c| c as usize).sum();
        let record = match (range, self.first) {
            (Some((i0, i1)), Some((t0, x0))) => {
                let (t1, x1) = self.last;
                (samples >= 2 && t1 > t0 && x1 > x0).then_some((i0, i1, (x1 - x0) / (t1 - t0)))
            }
            _ => None,
        };
        let failed = score.is_some_and(|s| !s.measure.is_finite());
        let Some((i0, i1, v)) = record else {
            if failed && self.params.safeguard.is_some() && self.best.is_some() {
                self.reject();
            }
            self.begin_trip();
            return None;
        };
        let covered = (i1 - i0 + 1) as f64;
        let err_rms = (e[i0..=i1].iter().map(|x| x * x).sum::<f64>() / covered).sqrt();
        let (measure, loss) = match score {
            Some(s) => (s.measure, s.contact_loss_pct),
            None => (err_rms, 0.0),
        };
        let n = self.map.len();
        let npad = (2 * n).next_power_of_two();
        let spec = self.spectra(&e);
        let df = v / (npad as f64 * self.params.grid_m);
        if fell_back.is_none() {
            self.phase_guard(&spec, df);
        }

        // The safeguard's judgement of the trip just made (with the current map).
        let action = match (self.params.safeguard, &self.best) {
            _ if fell_back.is_some() && self.frozen => SafeguardAction::Frozen,
            _ if fell_back.is_some() => SafeguardAction::Rejected,
            (None, _) => SafeguardAction::Off,
            _ if self.frozen => SafeguardAction::Frozen,
            (Some(_), None) if measure.is_finite() => SafeguardAction::Best,
            (Some(_), None) => SafeguardAction::Rejected,
            (Some(sg), Some(b)) => {
                if measure.is_finite()
                    && measure <= b.measure * (1.0 + sg.tolerance)
                    && loss <= b.loss_pct
                {
                    if loss < b.loss_pct || measure < b.measure {
                        SafeguardAction::Best
                    } else {
                        SafeguardAction::Accepted
                    }
                } else {
                    SafeguardAction::Rejected
                }
            }
        };
        let action = match action {
            SafeguardAction::Best => {
                self.best = Some(BestTrip {
                    trip: self.trips,
                    measure,
                    loss_pct: loss,
                    map: self.map.clone(),
                    spec: spec.clone(),
                    df,
                });
                self.update(&spec, df);
                action
            }
            SafeguardAction::Off | SafeguardAction::Accepted => {
                self.update(&spec, df);
                action
            }
            SafeguardAction::Rejected => {
                if self.best.is_some() {
                    self.reject()
                } else {
                    // A first trip that failed: nothing to restore; keep the map, halve.
                    self.halve();
                    SafeguardAction::Rejected
                }
            }
            SafeguardAction::Frozen => SafeguardAction::Frozen,
        };

        let p = &self.params;
        let bands = (p.stop_hz / BAND_HZ).ceil() as usize;
        let mut band_e2 = vec![0.0; bands];
        for (k, &(_, (er, ei))) in spec.iter().enumerate() {
            let signed = if k <= npad / 2 {
                k as f64
            } else {
                k as f64 - npad as f64
            };
            let b = ((signed * df).abs() / BAND_HZ) as usize;
            if b < bands {
                band_e2[b] += er * er + ei * ei;
            }
        }
        // Parseval: Σ|E_k|² = npad Σ e², so the band RMS over the covered nodes is
        // sqrt(Σ_band |E_k|² / (npad · covered)).
        let band_rms: Vec<f64> = band_e2
            .iter()
            .map(|s| (s / (npad as f64 * covered)).sqrt())
            .collect();
        let mut growing = Vec::new();
        if self.prev_bands.len() == band_rms.len() {
            for (b, (&now, &before)) in band_rms.iter().zip(&self.prev_bands).enumerate() {
                let fb = b as f64 * BAND_HZ;
                if p.q(fb + 0.5 * BAND_HZ) > 0.0 && now > 1.1 * before && now > 1e-9 {
                    growing.push(fb);
                }
            }
        }
        let map_rms = (self.map[i0..=i1].iter().map(|x| x * x).sum::<f64>() / covered).sqrt();
        let map_max = self.map.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let report = TripReport {
            trip: self.trips,
            samples,
            speed_m_s: v,
            error_rms_n: err_rms,
            band_error_rms_n: band_rms.clone(),
            growing_bands: growing,
            guarded_bands: self
                .guarded
                .iter()
                .enumerate()
                .filter(|(_, g)| **g)
                .map(|(b, _)| b as f64 * GUARD_BAND_HZ)
                .collect(),
            map_rms_nm: map_rms,
            map_max_nm: map_max,
            measure,
            safeguard: action,
            best_trip: self.best.as_ref().map(|b| b.trip),
            learning_gain: if self.frozen { 0.0 } else { self.gain },
            guard_fell_back_at_m: fell_back,
        };
        self.prev_bands = band_rms;
        self.prev_spec = spec;
        self.trips += 1;
        self.begin_trip();
        Some(report)
    }

    /// Halves the gain; at the floor, freezes instead. Returns whether it froze.
    fn halve(&mut self) -> bool {
        let max = self.params.safeguard.map_or(0, |s| s.max_halvings);
        if self.halvings >= max {
            self.frozen = true;
        } else {
            self.halvings += 1;
            self.gain *= 0.5;
        }
        self.frozen
    }

    /// A rejection: the best map back, the gain halved and the update from the best trip (or
    /// frozen at the floor).
    fn reject(&mut self) -> SafeguardAction {
        let Some(b) = self.best.take() else {
            return SafeguardAction::Rejected;
        };
        self.map.copy_from_slice(&b.map);
        let action = if self.halve() {
            SafeguardAction::Frozen
        } else {
            self.update(&b.spec, b.df);
            SafeguardAction::Rejected
        };
        self.best = Some(b);
        action
    }

    /// The spectra (U, E) of the current map and a recorded error, zero padded to twice the
    /// map's length (a power of two).
    fn spectra(&self, e: &[f64]) -> Spectra {
        let n = self.map.len();
        let npad = (2 * n).next_power_of_two();
        let mut ue: Vec<(f64, f64)> = vec![(0.0, 0.0); npad];
        // One complex FFT for two real signals: z = u + i e.
        for i in 0..n {
            ue[i] = (self.map[i], e[i]);
        }
        fft(&mut ue, false);
        // Split the two spectra: U = (Z + conj Z[−k]) / 2, E = (Z − conj Z[−k]) / (2i).
        (0..npad)
            .map(|k| {
                let kn = (npad - k) % npad;
                let (zr, zi) = ue[k];
                let (cr, ci) = (ue[kn].0, -ue[kn].1);
                (
                    (0.5 * (zr + cr), 0.5 * (zi + ci)),
                    (0.5 * (zi - ci), -0.5 * (zr - cr)),
                )
            })
            .collect()
    }

    /// The phase guard (see [`IlcParams::phase_guard_deg`]) from this trip's spectra against
    /// the previous trip's.
    fn phase_guard(&mut self, spec: &Spectra, df: f64) {
        let p = &self.params;
        let npad = spec.len();
        let gbands = (p.stop_hz / GUARD_BAND_HZ).ceil() as usize + 1;
        if self.guarded.len() != gbands {
            self.guarded = vec![false; gbands];
        }
        let (Some(lim_deg), true) = (p.phase_guard_deg, self.prev_spec.len() == npad) else {
            return;
        };
        // Per band: Σ ΔE ΔU* and Σ |ΔU|² over the positive bins, and the model's Σ P |ΔU|².
        let mut acc = vec![(0.0, 0.0, 0.0, 0.0, 0.0, 0.0); gbands];
        for k in 1..npad / 2 {
            let f = k as f64 * df;
            let b = (f / GUARD_BAND_HZ) as usize;
            if b >= gbands {
                break;
            }
            let ((ur, ui), (er, ei)) = spec[k];
            let ((pur, pui), (per, pei)) = self.prev_spec[k];
            let (dur, dui, der, dei) = (ur - pur, ui - pui, er - per, ei - pei);
            let w = dur * dur + dui * dui;
            let (lr, li) = inverse_response(&p.response, f);
            let gm = 1.0 / (lr * lr + li * li);
            // P = conj(1/P) / |1/P|².
            let (pr, pi) = (lr * gm, -li * gm);
            let a = &mut acc[b];
            a.0 += der * dur + dei * dui;
            a.1 += dei * dur - der * dui;
            a.2 += w;
            a.3 += pr * w;
            a.4 += pi * w;
            a.5 += der * der + dei * dei;
        }
        let cos_lim = lim_deg.to_radians().cos();
        // Bands whose map hardly changed (edge leakage) are not judged.
        let du_max = acc.iter().fold(0.0f64, |m, a| m.max(a.2));
        for (b, a) in acc.iter().enumerate() {
            if a.2 < GUARD_MIN_SHARE * du_max {
                continue;
            }
            // Only bands where the change of the error is explained by the change of the map
            // (coherence |Σ ΔE ΔU*|² / (Σ|ΔE|² Σ|ΔU|²) ≥ ½), not by noise, are judged.
            let coh = (a.0 * a.0 + a.1 * a.1) / (a.5 * a.2);
            if a.2 <= 0.0 || a.5 <= 0.0 || coh < 0.5 || self.guarded[b] {
                continue;
            }
            // Phase of P̂ against the model's (both |ΔU|²-weighted band means).
            let (hr, hi) = (a.0 / a.2, a.1 / a.2);
            let (mr, mi) = (a.3 / a.2, a.4 / a.2);
            let dot = hr * mr + hi * mi;
            let norm = hr.hypot(hi) * mr.hypot(mi);
            if norm > 0.0 && dot < cos_lim * norm {
                self.guarded[b] = true;
            }
        }
    }

    /// The map update `U ← Q (U − γ E / P)` from spectra (U, E) at bin spacing `df` (Hz), with
    /// the current gain and guarded bands; the new map is clamped to the torque limit (the
    /// projection onto realisable maps: anti-windup in the iteration domain).
    fn update(&mut self, spec: &Spectra, df: f64) {
        let p = &self.params;
        let npad = spec.len();
        let mut out: Vec<(f64, f64)> = vec![(0.0, 0.0); npad];
        for k in 0..npad {
            let ((ur, ui), (er, ei)) = spec[k];
            let signed = if k <= npad / 2 {
                k as f64
            } else {
                k as f64 - npad as f64
            };
            let f = signed * df;
            let gb = (f.abs() / GUARD_BAND_HZ) as usize;
            let q = if gb < self.guarded.len() && self.guarded[gb] {
                0.0
            } else {
                p.q(f)
            };
            if q == 0.0 {
                continue;
            }
            let (lr, mut li) = inverse_response(&p.response, f.abs());
            if f < 0.0 {
                li = -li;
            }
            let g = self.gain;
            let (dr, di) = (er * lr - ei * li, er * li + ei * lr);
            out[k] = (q * (ur - g * dr), q * (ui - g * di));
        }
        fft(&mut out, true);
        let lim = p.output_limit_nm.unwrap_or(f64::INFINITY);
        for (m, o) in self.map.iter_mut().zip(&out) {
            *m = o.0.clamp(-lim, lim);
        }
    }
}

impl Controller for Ilc {
    fn step(&mut self, input: &ControlInput) -> f64 {
        let x = input.position_m;
        let v = measured_speed(self.prev_x, x, self.params.sample_time_s);
        let first = self.prev_x.is_none();
        self.prev_x = Some(x);
        if !first {
            let xm = x - v * self.params.sensor_lag_s;
            self.record(xm, input.error_n, input.time_s - self.params.sensor_lag_s);
            if let Some(g) = self.guard.as_mut() {
                let p = &self.params;
                let s = ((xm - p.start_m) / p.grid_m).round();
                let node = (s >= 0.0 && (s as usize) < g.lp_n.len()).then_some(s as usize);
                if input.error_n.is_finite() {
                    g.observe(input.error_n, node, xm);
                }
            }
        }
        let xo = x + v * self.params.output_lead_s;
        let u = match self.guard.as_ref() {
            Some(g) if g.fell_back_at.is_some() => {
                map_value(&g.fallback, self.params.start_m, self.params.grid_m, xo)
            }
            _ => self.feedforward_at(xo),
        };
        match self.params.output_limit_nm {
            Some(l) => u.clamp(-l, l),
            None => u,
        }
    }

    /// Clears the trip record; the learned map is kept (it is what a trip-to-trip learner is).
    fn reset(&mut self) {
        self.begin_trip();
    }
}

/// The speed measured from the position `x_m` and the one a sample `ts_s` before, m/s (never
/// negative; 0 at the first sample, `prev_x_m` = `None`).
#[inline]
pub(crate) fn measured_speed(prev_x_m: Option<f64>, x_m: f64, ts_s: f64) -> f64 {
    match prev_x_m {
        Some(px) => ((x_m - px) / ts_s).max(0.0),
        None => 0.0,
    }
}

/// A map's value at `x_m` (m) for nodes at `start_m + i · grid_m`: linear interpolation between
/// nodes, 0 outside (also what [`crate::line_maps::LineMaps::map_at`] reads of one band).
#[inline]
pub(crate) fn map_value(map: &[f64], start_m: f64, grid_m: f64, x_m: f64) -> f64 {
    let s = (x_m - start_m) / grid_m;
    if !(s >= 0.0) {
        return 0.0;
    }
    let i = s.floor() as usize;
    if i + 1 >= map.len() {
        return if i + 1 == map.len() && s == i as f64 {
            map[i]
        } else {
            0.0
        };
    }
    let t = s - i as f64;
    map[i] + t * (map[i + 1] - map[i])
}

/// An [`Ilc`] shared between the run that drives it (as a `Box<dyn Controller>`) and the code
/// that updates it between trips. [`Controller::step`] takes the lock (uncontended, no
/// allocation); a poisoned lock yields zero torque.
#[derive(Debug, Clone)]
pub struct SharedIlc(pub Arc<Mutex<Ilc>>);

impl Controller for SharedIlc {
    fn step(&mut self, input: &ControlInput) -> f64 {
        match self.0.lock() {
            Ok(mut c) => c.step(input),
            Err(_) => 0.0,
        }
    }
    fn reset(&mut self) {
        if let Ok(mut c) = self.0.lock() {
            c.reset();
        }
    }
}

/// The twiddle factors of a transform of `n` points: `(sin, cos)` of `±2π k / n` for
/// `k < n / 2` (the sign of the inverse transform for `inverse`).
fn twiddles(n: usize, inverse: bool) -> Vec<(f64, f64)> {
    let sign = if inverse { 1.0 } else { -1.0 };
    let ang = sign * 2.0 * PI / n as f64;
    (0..n / 2).map(|k| (ang * k as f64).sin_cos()).collect()
}

/// Most twiddle tables each thread keeps (the sizes in use are a few powers of two).
const TWIDDLE_TABLES: usize = 8;

/// A twiddle table: `(sin, cos)` per factor.
type Twiddles = std::rc::Rc<[(f64, f64)]>;

thread_local! {
    /// The twiddle tables of this thread's recent transforms, by size and direction.
    static TWIDDLE_CACHE: std::cell::RefCell<Vec<(usize, bool, Twiddles)>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// The twiddle table of `n` points, computed once per thread.
fn twiddle_table(n: usize, inverse: bool) -> Twiddles {
    TWIDDLE_CACHE.with(|c| {
        let mut c = c.borrow_mut();
        if let Some((_, _, t)) = c.iter().find(|(m, i, _)| *m == n && *i == inverse) {
            return t.clone();
        }
        let t: Twiddles = twiddles(n, inverse).into();
        if c.len() >= TWIDDLE_TABLES {
            c.remove(0);
        }
        c.push((n, inverse, t.clone()));
        t
    })
}

/// In-place radix-2 complex FFT (`inverse`: with the 1/n factor). `x.len()` must be a power of
/// two.
///
/// The twiddle factor of butterfly `k` of the stage of length `len` is `sin_cos(±2π k / len)`;
/// it is read from one table of `n / 2` factors per size (`±2π (k n/len) / n`, the same f64
/// argument since `n / len` is a power of two, so the same bits), computed once per thread.
pub fn fft(x: &mut [(f64, f64)], inverse: bool) {
    let n = x.len();
    if n <= 1 {
        return;
    }
    debug_assert!(n.is_power_of_two());
    bit_reverse_order(x);
    let tw = twiddle_table(n, inverse);
    let mut len = 2;
    while len <= n {
        let half = len / 2;
        let stride = n / len;
        // Butterflies of one stage touch disjoint pairs: their order does not matter.
        for block in x.chunks_exact_mut(len) {
            let (lo, hi) = block.split_at_mut(half);
            for (k, (a, b)) in lo.iter_mut().zip(hi.iter_mut()).enumerate() {
                let (s, c) = tw[k * stride];
                let ((ar, ai), (br, bi)) = (*a, *b);
                let (tr, ti) = (br * c - bi * s, br * s + bi * c);
                *a = (ar + tr, ai + ti);
                *b = (ar - tr, ai - ti);
            }
        }
        len <<= 1;
    }
    if inverse {
        scale_by_inverse_length(x);
    }
}

/// Puts `x` (length a power of two) in bit-reversed index order, the input order of the
/// in-place radix-2 transform.
fn bit_reverse_order(x: &mut [(f64, f64)]) {
    let n = x.len();
    let mut j = 0usize;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            x.swap(i, j);
        }
    }
}

/// Multiplies every element by `1 / len` (the inverse transform's normalisation).
fn scale_by_inverse_length(x: &mut [(f64, f64)]) {
    let s = 1.0 / x.len() as f64;
    x.iter_mut().for_each(|v| {
        v.0 *= s;
        v.1 *= s;
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fft_of_a_cosine_has_two_lines() {
        let n = 16;
        let mut x: Vec<(f64, f64)> = (0..n)
            .map(|i| ((2.0 * PI * 3.0 * i as f64 / n as f64).cos(), 0.0))
            .collect();
        fft(&mut x, false);
        for (k, v) in x.iter().enumerate() {
            let expect = if k == 3 || k == 13 { 8.0 } else { 0.0 };
            assert!((v.0 - expect).abs() < 1e-9 && v.1.abs() < 1e-9, "{k} {v:?}");
        }
        fft(&mut x, true);
        for (i, v) in x.iter().enumerate() {
            assert!((v.0 - (2.0 * PI * 3.0 * i as f64 / n as f64).cos()).abs() < 1e-12);
        }
    }

    /// The transform with the twiddle factor computed per butterfly (the form before the
    /// factors were hoisted out of the butterfly loop).
    fn fft_per_butterfly(x: &mut [(f64, f64)], inverse: bool) {
        let n = x.len();
        if n <= 1 {
            return;
        }
        bit_reverse_order(x);
        let sign = if inverse { 1.0 } else { -1.0 };
        let mut len = 2;
        while len <= n {
            let ang = sign * 2.0 * PI / len as f64;
            let half = len / 2;
            for start in (0..n).step_by(len) {
                for k in 0..half {
                    let (s, c) = (ang * k as f64).sin_cos();
                    let (ar, ai) = x[start + k];
                    let (br, bi) = x[start + k + half];
                    let (tr, ti) = (br * c - bi * s, br * s + bi * c);
                    x[start + k] = (ar + tr, ai + ti);
                    x[start + k + half] = (ar - tr, ai - ti);
                }
            }
            len <<= 1;
        }
        if inverse {
            scale_by_inverse_length(x);
        }
    }

    #[test]
    fn fft_gives_the_per_butterfly_bits() {
        let mut uniform = crate::test_rng::uniform(0x9E37_79B9_7F4A_7C15);
        let mut next = || uniform() - 0.5;
        // Up to 2^15 points, each size twice (the second transform reads the cached table),
        // with sizes interleaved so that the cache also evicts.
        for log in (0..=15).chain((0..=15).rev()) {
            let n = 1usize << log;
            let x: Vec<(f64, f64)> = (0..n).map(|_| (next(), next())).collect();
            for inverse in [false, true] {
                let (mut a, mut b) = (x.clone(), x.clone());
                fft(&mut a, inverse);
                fft_per_butterfly(&mut b, inverse);
                let bits = |v: &[(f64, f64)]| -> Vec<(u64, u64)> {
                    v.iter().map(|c| (c.0.to_bits(), c.1.to_bits())).collect()
                };
                assert_eq!(bits(&a), bits(&b), "n = {n}, inverse = {inverse}");
            }
        }
    }

    #[test]
    fn q_filter_shape() {
        let p = IlcParams::default_for(1e-3, 0.0, 100.0, 0.0, 0.0);
        assert_eq!(p.q(0.0), 0.0);
        assert!((p.q(0.25) - 0.5).abs() < 1e-12);
        assert_eq!(p.q(10.0), 1.0);
        assert!((p.q(17.5) - 0.5).abs() < 1e-12);
        assert_eq!(p.q(-25.0), 0.0);
        let mut p = p;
        p.notches_hz = vec![(3.0, 5.0)];
        assert_eq!(p.q(4.0), 0.0);
    }

    #[test]
    fn map_interpolates_and_is_zero_outside() {
        let p = IlcParams::default_for(1e-3, 10.0, 1.0, 0.0, 0.0);
        let map: Vec<f64> = (0..p.nodes()).map(|i| i as f64).collect();
        let c = Ilc::with_map(p, &map).unwrap();
        assert!((c.feedforward_at(10.25) - 2.5).abs() < 1e-12);
        assert_eq!(c.feedforward_at(9.99), 0.0);
        assert_eq!(c.feedforward_at(11.5), 0.0);
        assert!((c.feedforward_at(11.0) - 10.0).abs() < 1e-9);
    }
}
