//! Learning experiments: the trips a learning controller makes over a line before it is used,
//! and what they produce — the learned [`LineMaps`], an artefact that is handed to the
//! controller's constructor (`build::controller_with`) and can be written to and read from a
//! file ([`LineMaps::to_csv`], `control.ilc.maps_csv`). Building a controller never simulates;
//! this module does, once, before.
//!
//! ## What is learned
//! One line map per *speed band* (`pcs_control::line_maps`): trip-to-trip iterative learning
//! control (`pcs_control::ilc`) at each band's speed, `trips` learning trips per band (the first
//! with an empty map, i.e. no control), each followed by the offline update. The bands of a
//! run are placed *between* speeds: at `v_ref ± (k + ½)·step` around the run's reference speed
//! `v_ref` (its mean speed), as many as needed so that every speed of the run lies between two
//! learned bands. So a run is never made at a learned speed: it is held out by construction,
//! and at the worst place, mid-way between two bands. `step = 0` learns one map at `v_ref`
//! itself (the "one map" setting: held out only in its sensor noise).
//!
//! ## The learning-trip bound
//! Every learning trip is judged by what a controller on a line could see: the *measured*
//! contact force, delayed and noisy ([`crate::run::MeasuredStats`]), never the simulated one.
//! The trip-level safeguard (`pcs_control::ilc::Safeguard`) compares each trip's measured σ and
//! measured loss of contact with the best trip of its band so far, starting with trip 0, which
//! plays nothing: a trip worse than the best by more than the tolerance is rejected (the best
//! map restored, γ halved, frozen at the floor), so the map a learning trip plays is always the
//! best one so far or one damped update of it, and a band never keeps a map that measured worse
//! than no control. [`LearningTrip`] keeps both the simulated and the measured figures of every
//! trip, so that the bound can be checked against the simulated force.
//!
//! Each learning trip draws its own sensor noise ([`learning_seed`]: band and trip in the seed),
//! never the seed of the run that is then evaluated.

use crate::build;
use crate::grid::Grid;
use crate::run::{run_plant, MeasuredStats, Recording};
use crate::scenario::Scenario;
use crate::tuning::{end_learning_trip, ilc_params, IlcSettings};
use crate::SimError;
use pcs_control::ilc::{Ilc, SafeguardAction, SharedIlc, TripReport};
use pcs_control::line_maps::{LineMaps, Parallel, RampBands};
use pcs_control::narrowband::NarrowbandFeedback;
use pcs_model::catenary::Catenary;
use pcs_model::plant::Plant;
use std::sync::{Arc, Mutex};

/// Most speed bands one learning experiment makes.
pub const MAX_BANDS: usize = 64;

/// Offset of the learning trips' noise seeds from the run's own (`"LEARN"` in ASCII, shifted):
/// far from any small offset a study adds to a seed for its held-out trips.
pub const LEARNING_SEED_OFFSET: u64 = 0x4C45_4152_4E00_0000;

/// The sensor-noise seed of learning trip `trip` of band `band`, for a run whose own seed is
/// `base`: `base + LEARNING_SEED_OFFSET + band·2¹⁶ + trip` (wrapping). Distinct for every (band,
/// trip) with `trip < 2¹⁶`, and never `base + k` for a small `k`.
pub fn learning_seed(base: u64, band: usize, trip: u32) -> u64 {
    base.wrapping_add(LEARNING_SEED_OFFSET)
        .wrapping_add((band as u64) << 16)
        .wrapping_add(trip as u64)
}

/// The speeds (km/h) of the bands that cover `[v_min, v_max]` (km/h) around the reference speed
/// `v_ref`: `v_ref ± (k + ½)·step` for `k = 0, 1, …` until the first band at or below `v_min` and
/// the first at or above `v_max` (so every covered speed lies between two bands). `step = 0`:
/// the one band `v_ref`. Errors name `control.ilc.speed_step_kmh` when more than [`MAX_BANDS`]
/// bands would be needed or a band speed would not be positive.
pub fn band_speeds_kmh(
    v_ref: f64,
    (v_min, v_max): (f64, f64),
    step: f64,
) -> Result<Vec<f64>, SimError> {
    if step == 0.0 {
        return Ok(vec![v_ref]);
    }
    if !(step.is_finite() && step > 0.0) {
        return Err(SimError::field(
            "control.ilc.speed_step_kmh",
            step,
            "0 (one map) or > 0 km/h",
        ));
    }
    // Counted in floating point first: a tiny step gives counts beyond any integer.
    let below_f = ((v_ref - v_min) / step - 0.5).max(0.0).ceil();
    let above_f = ((v_max - v_ref) / step - 0.5).max(0.0).ceil();
    if !(below_f + above_f + 2.0 <= MAX_BANDS as f64) {
        return Err(SimError::field(
            "control.ilc.speed_step_kmh",
            step,
            &format!(
                "too small for the run's speeds {v_min}..{v_max} km/h: at most {MAX_BANDS} bands (use a larger step)"
            ),
        ));
    }
    let (below, above) = (below_f as usize, above_f as usize);
    let mut v: Vec<f64> = (0..=below)
        .rev()
        .map(|k| v_ref - (k as f64 + 0.5) * step)
        .chain((0..=above).map(|k| v_ref + (k as f64 + 0.5) * step))
        .collect();
    v.dedup();
    if v[0] <= 0.0 {
        return Err(SimError::field(
            "control.ilc.speed_step_kmh",
            step,
            &format!("too large: a band would lie at {} km/h (must be > 0)", v[0]),
        ));
    }
    Ok(v)
}

/// One learning trip.
#[derive(Debug, Clone, PartialEq)]
pub struct LearningTrip {
    /// Index of the speed band.
    pub band: usize,
    /// The band's speed, km/h.
    pub speed_kmh: f64,
    /// Trip index within the band (0: the first, empty map).
    pub trip: u32,
    /// The trip's sensor-noise seed.
    pub noise_seed: u64,
    /// σ of the simulated 20 Hz contact force over the window, N (NaN: the trip failed).
    pub sigma_n: f64,
    /// Loss of contact of the simulated force in the window, %.
    pub contact_loss_pct: f64,
    /// The measured force's statistics, which the safeguard judged the trip by.
    pub measured: MeasuredStats,
    /// Largest |torque| in the window, N m.
    pub torque_max_nm: f64,
    /// What the offline update did after the trip (`None` when the trip failed without a
    /// safeguard).
    pub update: Option<TripReport>,
    /// The failure, when the trip diverged.
    pub error: Option<String>,
}

impl LearningTrip {
    /// What the safeguard did after this trip.
    pub fn action(&self) -> Option<SafeguardAction> {
        self.update.as_ref().map(|u| u.safeguard)
    }
}

/// The result of a learning experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnedMaps {
    /// The learned maps (each band's best learning trip's map).
    pub maps: Arc<LineMaps>,
    /// Every learning trip, band by band.
    pub trips: Vec<LearningTrip>,
}

/// The name of a safeguard action in CSV files and reports.
pub fn action_name(a: SafeguardAction) -> &'static str {
    match a {
        SafeguardAction::Off => "off",
        SafeguardAction::Best => "best",
        SafeguardAction::Accepted => "accepted",
        SafeguardAction::Rejected => "rejected",
        SafeguardAction::Frozen => "frozen",
    }
}

impl LearnedMaps {
    /// The learning trips as CSV (one row per trip; `sigma_20hz_n` of the simulated force, the
    /// `measured_` columns of the measured force the safeguard judged by).
    pub fn trips_csv(&self) -> String {
        let f = |v: f64| {
            if v.is_finite() {
                format!("{v:.4}")
            } else {
                "nan".into()
            }
        };
        let mut out = String::from(
            "band,speed_kmh,trip,noise_seed,sigma_20hz_n,contact_loss_pct,measured_sigma_20hz_n,measured_contact_loss_pct,torque_max_nm,safeguard,best_trip,next_gain,guard_fell_back_at_m,error\n",
        );
        for t in &self.trips {
            let u = t.update.as_ref();
            out.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                t.band,
                t.speed_kmh,
                t.trip,
                t.noise_seed,
                f(t.sigma_n),
                f(t.contact_loss_pct),
                f(t.measured.std_n),
                f(t.measured.contact_loss_pct),
                f(t.torque_max_nm),
                u.map_or("", |u| action_name(u.safeguard)),
                u.and_then(|u| u.best_trip)
                    .map_or(String::new(), |b| b.to_string()),
                u.map_or(String::new(), |u| u.learning_gain.to_string()),
                u.and_then(|u| u.guard_fell_back_at_m)
                    .map_or(String::new(), |x| format!("{x:.2}")),
                t.error.as_deref().unwrap_or("").replace(',', ";"),
            ));
        }
        out
    }

    /// The best learning trip of each band: (band speed km/h, its simulated σ in N, its trip 0's
    /// σ, no control, in N). Bands without a scored trip are left out.
    pub fn best_per_band(&self) -> Vec<(f64, f64, f64)> {
        let mut out = Vec::new();
        for (b, &v) in self.maps.speeds_kmh().iter().enumerate() {
            let trips: Vec<&LearningTrip> = self.band_trips(b).collect();
            let Some(t0) = trips.first() else { continue };
            let best = trips
                .iter()
                .rev()
                .find_map(|t| t.update.as_ref().and_then(|u| u.best_trip))
                .and_then(|k| trips.get(k))
                .map_or(t0.sigma_n, |t| t.sigma_n);
            out.push((v, best, t0.sigma_n));
        }
        out
    }

    /// How many learning trips the in-trip guard fell back on (to the best map, during the trip).
    pub fn guard_fall_backs(&self) -> usize {
        self.trips
            .iter()
            .filter(|t| {
                t.update
                    .as_ref()
                    .is_some_and(|u| u.guard_fell_back_at_m.is_some())
            })
            .count()
    }

    /// The trips of band `band`.
    pub fn band_trips(&self, band: usize) -> impl Iterator<Item = &LearningTrip> {
        self.trips.iter().filter(move |t| t.band == band)
    }

    /// The largest simulated σ of a learning trip of band `band` relative to its trip 0 (no
    /// control), and whether any of its trips lost contact more than trip 0.
    pub fn worst_against_no_control(&self, band: usize) -> Option<(f64, bool)> {
        let mut it = self.band_trips(band);
        let t0 = it.next()?;
        let mut worst = 1.0f64;
        let mut lost = false;
        for t in self.band_trips(band).skip(1) {
            worst = worst.max(t.sigma_n / t0.sigma_n);
            lost |= t.contact_loss_pct > t0.contact_loss_pct;
        }
        Some((worst, lost))
    }
}

/// The learning trips of one band: `r.trips` trips of `s` (its speed, line and plant) on
/// `plant`, trip `j` with the noise seed `seed(j)`, each followed by the offline update; the
/// safeguard (when on) judges each trip by its measured force. Returns the learned controller
/// (holding the best trip's map when the safeguard is on, else the last update; record cleared)
/// and the trips.
pub fn learn_band(
    s: &Scenario,
    plant: &Plant,
    r: &IlcSettings,
    band: usize,
    seed: impl Fn(u32) -> u64,
) -> Result<(Ilc, Vec<LearningTrip>), SimError> {
    let shared = Arc::new(Mutex::new(Ilc::try_new(ilc_params(s, r))?));
    let mut trips = Vec::with_capacity(r.trips as usize);
    for j in 0..r.trips {
        let mut sj = s.clone();
        sj.control.noise_seed = seed(j);
        if let Ok(mut c) = shared.lock() {
            c.begin_trip();
        }
        let mut learner: Box<dyn pcs_control::Controller> = if r.feedback.is_empty() {
            Box::new(SharedIlc(shared.clone()))
        } else {
            let mut parts: Vec<Box<dyn pcs_control::Controller>> =
                vec![Box::new(SharedIlc(shared.clone()))];
            for p in &r.feedback {
                parts.push(Box::new(NarrowbandFeedback::try_new(*p)?));
            }
            Box::new(Parallel::try_new(parts, s.control.torque_limit_nm)?)
        };
        let out = run_plant(&sj, plant, learner.as_mut(), Recording::Trip);
        let update = end_learning_trip(&shared, &out, r.safeguard);
        let trip = match out {
            Ok(o) => LearningTrip {
                band,
                speed_kmh: s.train.speed_kmh,
                trip: j,
                noise_seed: sj.control.noise_seed,
                sigma_n: o.stats.std_n,
                contact_loss_pct: o.stats.contact_loss_pct,
                measured: o.measured,
                torque_max_nm: o.torque_max_nm,
                update,
                error: None,
            },
            Err(e) => LearningTrip {
                band,
                speed_kmh: s.train.speed_kmh,
                trip: j,
                noise_seed: sj.control.noise_seed,
                sigma_n: f64::NAN,
                contact_loss_pct: f64::NAN,
                measured: MeasuredStats {
                    std_n: f64::NAN,
                    ..MeasuredStats::default()
                },
                torque_max_nm: f64::NAN,
                update,
                error: Some(e.to_string()),
            },
        };
        trips.push(trip);
    }
    Ok((crate::tuning::finish_learning(shared, r.safeguard), trips))
}

/// The learning experiment of a scenario: the bands of [`band_speeds_kmh`] around the reference
/// speed `v_ref` covering `speeds` (km/h), each learned by [`learn_band`] on the scenario's line
/// and plant at the band's constant speed, with the noise seeds of [`learning_seed`] (from the
/// scenario's own seed). The bands are independent and learned in parallel (the result does not
/// depend on the thread count). A band whose learning fails makes the experiment fail.
pub fn learn_line_maps(
    s: &Scenario,
    catenary: Arc<Catenary>,
    r: &IlcSettings,
    v_ref: f64,
    speeds: (f64, f64),
    step_kmh: f64,
) -> Result<LearnedMaps, SimError> {
    let bands = band_speeds_kmh(v_ref, speeds, step_kmh)?;
    let base_seed = s.control.noise_seed;
    let learned: Vec<Result<(Ilc, Vec<LearningTrip>), SimError>> =
        Grid::current().map(&bands, |b, &v| {
            let mut sb = s.clone();
            sb.train.speed_kmh = v;
            sb.train.end_speed_kmh = None;
            sb.validate()?;
            let _t = crate::timeline::span(|| "band".into());
            let plant = build::plant(&sb, catenary.clone())?;
            learn_band(&sb, &plant, r, b, |j| learning_seed(base_seed, b, j))
        });
    let mut trips = Vec::new();
    let maps = band_maps(s, r, bands, learned, &mut trips)?;
    Ok(LearnedMaps {
        maps: Arc::new(maps),
        trips,
    })
}

/// The maps of the bands `bands` of `s` learned as `learned` (one result per band, the first
/// error returned), on the grid of the first band's controller (the scenario's start and `r`'s
/// grid when there is no band); each band's trips are appended to `trips`, in band order.
fn band_maps(
    s: &Scenario,
    r: &IlcSettings,
    bands: Vec<f64>,
    learned: Vec<Result<(Ilc, Vec<LearningTrip>), SimError>>,
    trips: &mut Vec<LearningTrip>,
) -> Result<LineMaps, SimError> {
    let mut maps = Vec::with_capacity(bands.len());
    let mut start_grid = None;
    for l in learned {
        let (c, t) = l?;
        start_grid.get_or_insert((c.params().start_m, c.params().grid_m));
        maps.push(c.map().to_vec());
        trips.extend(t);
    }
    let (start, grid) = start_grid.unwrap_or((s.train.start_m, r.grid_m));
    Ok(LineMaps::try_new(start, grid, bands, maps)?)
}

/// The band number of the first rising ramp band in the learning seeds and in
/// [`LearningTrip::band`] (the constant-speed bands are numbered from 0, below [`MAX_BANDS`]).
pub const RISING_BAND_OFFSET: usize = 1000;

/// The band number of the first falling ramp band (as [`RISING_BAND_OFFSET`]).
pub const FALLING_BAND_OFFSET: usize = 2000;

/// Whether a run of `s` plays ramp bands (`control.ilc.ramp_accel_m_s2`): `Some(true)` when
/// its speed rises at least half as fast as the ramp bands' acceleration, `Some(false)` when it
/// falls so, `None` otherwise (and when the key is 0).
pub fn ramp_direction(s: &Scenario) -> Option<bool> {
    let al = s.control.ilc.ramp_accel_m_s2;
    let a = s.acceleration_m_s2();
    (al > 0.0 && a.abs() >= 0.5 * al).then_some(a > 0.0)
}

/// The start speeds (km/h) of the learned ramps a run of `s` on a ramp plays
/// ([`ramp_direction`]; `pcs_control::line_maps::RampBands`): `v_ref = √(v_k² − 2 a_L (x − x₀))`,
/// `v_k = v + (a_L − a) τ`, over its speeds from the start of the line to its end (every metre;
/// τ = `control.ilc.speed_average_s`, a the run's acceleration, a_L signed by its direction),
/// the lowest and the highest. For a run at a_L, its start speed. `None` when it plays none.
pub fn ramp_cover_kmh(s: &Scenario) -> Option<(bool, (f64, f64))> {
    let up = ramp_direction(s)?;
    let al = if up {
        s.control.ilc.ramp_accel_m_s2
    } else {
        -s.control.ilc.ramp_accel_m_s2
    };
    let a = s.acceleration_m_s2();
    let tau = s.control.ilc.speed_average_s;
    let v0 = s.train.speed_kmh / 3.6;
    let d = s.catenary_values().length_m() - s.train.start_m;
    let (mut lo, mut hi) = (s.train.speed_kmh, s.train.speed_kmh);
    let steps = d.max(0.0).ceil() as usize;
    for i in 0..=steps {
        let dx = (i as f64).min(d);
        let v_sq = v0 * v0 + 2.0 * a * dx;
        if !(v_sq > 0.0) {
            break;
        }
        let vk = v_sq.sqrt() + (al - a) * tau;
        let vr_sq = vk * vk - 2.0 * al * dx;
        if vr_sq > 0.0 {
            let v = vr_sq.sqrt() * 3.6;
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    Some((up, (lo, hi)))
}

/// The learning experiment on speed ramps (`control.ilc.ramp_accel_m_s2` = a_L > 0): for each
/// direction with start speeds to cover (`rising`, `falling`: the lowest and highest start
/// speed, km/h), the bands of [`band_speeds_kmh`] around `v_ref` covering them, each learned by
/// [`learn_band`] on a trip of `s`'s line and plant that starts at the band's speed and
/// accelerates at ±a_L to the end of the line; seeds [`learning_seed`] with the band numbers
/// from [`RISING_BAND_OFFSET`] and [`FALLING_BAND_OFFSET`]. `None` when no direction has start
/// speeds or a_L is 0.
pub fn learn_ramp_bands(
    s: &Scenario,
    catenary: Arc<Catenary>,
    r: &IlcSettings,
    v_ref: f64,
    rising: Option<(f64, f64)>,
    falling: Option<(f64, f64)>,
    step_kmh: f64,
) -> Result<(Option<RampBands>, Vec<LearningTrip>), SimError> {
    let al = s.control.ilc.ramp_accel_m_s2;
    if !(al > 0.0) || (rising.is_none() && falling.is_none()) {
        return Ok((None, Vec::new()));
    }
    let d = s.catenary_values().length_m() - s.train.start_m;
    let base_seed = s.control.noise_seed;
    let mut trips = Vec::new();
    let mut learn_dir = |cover: Option<(f64, f64)>,
                         accel: f64,
                         offset: usize|
     -> Result<Option<LineMaps>, SimError> {
        let Some(cover) = cover else { return Ok(None) };
        let bands = band_speeds_kmh(v_ref, cover, step_kmh)?;
        let learned: Vec<Result<(Ilc, Vec<LearningTrip>), SimError>> =
            Grid::current().map(&bands, |b, &v0| {
                let v1_sq = (v0 / 3.6).powi(2) + 2.0 * accel * d;
                if !(v1_sq > 0.0) {
                    return Err(SimError::field(
                        "control.ilc.ramp_accel_m_s2",
                        al,
                        &format!(
                            "too large for a falling ramp from {v0} km/h over {d} m: the train would stop"
                        ),
                    ));
                }
                let mut sb = s.clone();
                sb.train.speed_kmh = v0;
                sb.train.end_speed_kmh = Some(v1_sq.sqrt() * 3.6);
                sb.validate()?;
                let plant = build::plant(&sb, catenary.clone())?;
                learn_band(&sb, &plant, r, offset + b, |j| {
                    learning_seed(base_seed, offset + b, j)
                })
            });
        Ok(Some(band_maps(s, r, bands, learned, &mut trips)?))
    };
    let up = learn_dir(rising, al, RISING_BAND_OFFSET)?;
    let down = learn_dir(falling, -al, FALLING_BAND_OFFSET)?;
    Ok((Some(RampBands::try_new(al, up, down)?), trips))
}

/// `learned` with the ramp bands `ramps` beside its maps and their learning trips after its
/// own.
pub fn with_ramp_bands(
    learned: LearnedMaps,
    ramps: Option<RampBands>,
    trips: Vec<LearningTrip>,
) -> Result<LearnedMaps, SimError> {
    let Some(ramps) = ramps else {
        return Ok(learned);
    };
    let maps = Arc::try_unwrap(learned.maps).unwrap_or_else(|m| (*m).clone());
    let mut all = learned.trips;
    all.extend(trips);
    Ok(LearnedMaps {
        maps: Arc::new(maps.with_ramps(ramps)?),
        trips: all,
    })
}

/// The line-profile approach (compared with the speed bands in `docs/beyond.md`): learn what
/// does not depend on the speed — an effective wire-height profile `R(x)` of the line,
/// identified from the measured force — and compute each band's map through the plant model,
/// `U_v(κ) = −Q(f) H(f) R(κ) / P(f)` at `f = v κ / 2π`, with `P` the torque → force response
/// (`r.response`) and `H` the wire-height → force response (`irregularity`, from
/// `tuning::irregularity_response`), both measured once on the nominal plant.
///
/// Learning runs in rounds, `r.trips` of them: in each round every band makes one trip with
/// the map computed from the current profile (round 0: no profile, no control), recording its
/// measured error `E_b` by position; then the profile is corrected by the least-squares fit
/// over the bands, `R ← R + γ Σ_b H̄_b E_b / Σ_b |H_b|²` per spatial frequency (γ =
/// `r.learning_gain`). The trips of one round are independent and run in parallel. The maps of
/// the last profile are returned, scheduled like the learned bands.
pub fn learn_line_profile(
    s: &Scenario,
    catenary: Arc<Catenary>,
    r: &IlcSettings,
    irregularity: &[pcs_control::repetitive::ResponsePoint],
    v_ref: f64,
    speeds: (f64, f64),
    step_kmh: f64,
) -> Result<(LearnedMaps, Vec<f64>), SimError> {
    use pcs_control::ilc::fft;
    use pcs_control::repetitive::response_at;
    if !r.feedback.is_empty() {
        return Err(SimError::field(
            "control.ilc.feedback_gain_nm_per_n",
            "> 0",
            "must be 0 for the line-profile approach (its plant model is the open loop)",
        ));
    }
    let bands = band_speeds_kmh(v_ref, speeds, step_kmh)?;
    let mut params = ilc_params(s, r);
    params.safeguard = None;
    params.phase_guard_deg = None;
    params.trip_guard = None;
    let n = params.nodes();
    let npad = (2 * n).next_power_of_two();
    let grid = params.grid_m;
    let limit = s.control.torque_limit_nm.unwrap_or(f64::INFINITY);
    // Complex value of a response curve at a signed frequency (conjugate below zero).
    let at = |c: &[pcs_control::repetitive::ResponsePoint], f: f64| {
        let (re, im) = response_at(c, f.abs());
        if f < 0.0 {
            (re, -im)
        } else {
            (re, im)
        }
    };
    let signed = |k: usize| {
        if k <= npad / 2 {
            k as f64
        } else {
            k as f64 - npad as f64
        }
    };
    let map_for = |profile: &[(f64, f64)], v_kmh: f64| -> Vec<f64> {
        let v = v_kmh / 3.6;
        let df = v / (npad as f64 * grid);
        let mut z = vec![(0.0, 0.0); npad];
        for (k, zk) in z.iter_mut().enumerate() {
            let f = signed(k) * df;
            let q = params.q(f);
            if q == 0.0 {
                continue;
            }
            let (hr, hi) = at(irregularity, f);
            let (pr, pi) = at(&r.response, f);
            let (rr, ri) = profile[k];
            // −Q H R / P.
            let (nr, ni) = (hr * rr - hi * ri, hr * ri + hi * rr);
            let p2 = pr * pr + pi * pi;
            *zk = (-q * (nr * pr + ni * pi) / p2, -q * (ni * pr - nr * pi) / p2);
        }
        fft(&mut z, true);
        z[..n].iter().map(|c| c.0.clamp(-limit, limit)).collect()
    };
    let base_seed = s.control.noise_seed;
    let mut profile = vec![(0.0, 0.0); npad];
    let mut trips = Vec::new();
    let scen: Vec<Scenario> = bands
        .iter()
        .map(|&v| {
            let mut sb = s.clone();
            sb.train.speed_kmh = v;
            sb.train.end_speed_kmh = None;
            sb
        })
        .collect();
    for round in 0..r.trips {
        let outs: Vec<Result<(LearningTrip, Vec<f64>), SimError>> =
            Grid::current().map(&scen, |b, sb| {
                let map = map_for(&profile, bands[b]);
                let shared = Arc::new(Mutex::new(Ilc::with_map(params.clone(), &map)?));
                let plant = build::plant(sb, catenary.clone())?;
                let mut sj = sb.clone();
                sj.control.noise_seed = learning_seed(base_seed, b, round);
                let out = run_plant(
                    &sj,
                    &plant,
                    &mut SharedIlc(shared.clone()),
                    Recording::NoUplift,
                )?;
                let e = shared
                    .lock()
                    .map(|c| c.recorded_error().0)
                    .unwrap_or_default();
                Ok((
                    LearningTrip {
                        band: b,
                        speed_kmh: bands[b],
                        trip: round,
                        noise_seed: sj.control.noise_seed,
                        sigma_n: out.stats.std_n,
                        contact_loss_pct: out.stats.contact_loss_pct,
                        measured: out.measured,
                        torque_max_nm: out.torque_max_nm,
                        update: None,
                        error: None,
                    },
                    e,
                ))
            });
        let mut num = vec![(0.0, 0.0); npad];
        let mut den = vec![0.0; npad];
        for (b, o) in outs.into_iter().enumerate() {
            let (t, e) = o?;
            trips.push(t);
            let mut z: Vec<(f64, f64)> = (0..npad)
                .map(|i| (e.get(i).copied().unwrap_or(0.0), 0.0))
                .collect();
            fft(&mut z, false);
            let df = bands[b] / 3.6 / (npad as f64 * grid);
            for k in 0..npad {
                let (hr, hi) = at(irregularity, signed(k) * df);
                let (er, ei) = z[k];
                // conj(H) E.
                num[k].0 += hr * er + hi * ei;
                num[k].1 += hr * ei - hi * er;
                den[k] += hr * hr + hi * hi;
            }
        }
        for k in 0..npad {
            if den[k] > 0.0 {
                profile[k].0 += r.learning_gain * num[k].0 / den[k];
                profile[k].1 += r.learning_gain * num[k].1 / den[k];
            }
        }
    }
    let maps: Vec<Vec<f64>> = bands.iter().map(|&v| map_for(&profile, v)).collect();
    // The profile itself, m, on the map's nodes.
    let mut z = profile.clone();
    fft(&mut z, true);
    let profile_m: Vec<f64> = z[..n].iter().map(|c| c.0).collect();
    Ok((
        LearnedMaps {
            maps: Arc::new(LineMaps::try_new(params.start_m, grid, bands, maps)?),
            trips,
        },
        profile_m,
    ))
}

/// The speeds a run covers, km/h: `(v, v)` at constant speed, else its start and end speeds in
/// ascending order.
pub fn run_speeds_kmh(s: &Scenario) -> (f64, f64) {
    let v0 = s.train.speed_kmh;
    let v1 = s.train.end_speed_kmh.unwrap_or(v0);
    (v0.min(v1), v0.max(v1))
}

/// The learning experiment of a run of `s` with the repetitive controller's trip learning
/// (`[control.ilc]`): [`learn_line_maps`] around the run's mean speed, covering its speeds,
/// with the bands `control.ilc.speed_step_kmh` apart and the plant response `response`; for a
/// run on a ramp ([`ramp_direction`]) also [`learn_ramp_bands`] in its direction, around its
/// start speed, covering the start speeds it plays ([`ramp_cover_kmh`]: at a_L the two bands
/// around its start speed).
pub fn learn_for_run(
    s: &Scenario,
    catenary: Arc<Catenary>,
    response: &[pcs_control::repetitive::ResponsePoint],
) -> Result<LearnedMaps, SimError> {
    let settings = build::ilc_settings(s, response);
    let learned = learn_line_maps(
        s,
        catenary.clone(),
        &settings,
        s.mean_speed_kmh(),
        run_speeds_kmh(s),
        s.control.ilc.speed_step_kmh,
    )?;
    // A run on a ramp: the ramp bands of its direction around its start speed, covering the
    // start speeds it plays.
    let Some((up, cover)) = ramp_cover_kmh(s) else {
        return Ok(learned);
    };
    let cover = Some(cover);
    let (ramps, trips) = learn_ramp_bands(
        s,
        catenary,
        &settings,
        s.train.speed_kmh,
        if up { cover } else { None },
        if up { None } else { cover },
        s.control.ilc.speed_step_kmh,
    )?;
    with_ramp_bands(learned, ramps, trips)
}

/// Reads the maps of `control.ilc.maps_csv` (the scenario's path, already resolved against the
/// scenario file's directory) and checks them against the run ([`check_covers`]). No learning
/// trips are attached.
pub fn load_maps_csv(s: &Scenario) -> Result<LearnedMaps, SimError> {
    let path = &s.control.ilc.maps_csv;
    let text = std::fs::read_to_string(path).map_err(|e| {
        SimError::field(
            "control.ilc.maps_csv",
            format!("`{path}`"),
            &format!("must name a readable line-maps CSV file ({e})"),
        )
    })?;
    let maps = parse_maps_csv(&text)?;
    check_covers(s, &maps)?;
    Ok(LearnedMaps {
        maps: Arc::new(maps),
        trips: Vec::new(),
    })
}

/// Reads maps written by [`LineMaps::to_csv`]: lines starting with `#` are comments; the
/// header names `position_m` and one `u_<v>kmh_nm` column per band; positions must be
/// uniformly spaced (within 1e-6 of the spacing). Errors name `control.ilc.maps_csv`, the
/// line, and the column and value that are wrong.
pub fn parse_maps_csv(text: &str) -> Result<LineMaps, SimError> {
    const KEY: &str = "control.ilc.maps_csv";
    let bad = |line: usize, what: &str, range: &str| {
        SimError::field(&format!("{KEY} (line {line})"), what, range)
    };
    let options = crate::table::ReadOptions {
        comments: true,
        trim: true,
    };
    let table = crate::table::CsvTable::parse(text, options).map_err(|e| {
        bad(
            e.line.unwrap_or(0),
            &e.message,
            "a header and at least two rows",
        )
    })?;
    let (hl, cols) = (table.header_line, &table.header);
    if cols.first().map(String::as_str) != Some("position_m") || cols.len() < 2 {
        return Err(bad(
            hl,
            &cols.join(","),
            "a header `position_m,u_<speed>kmh_nm,...` with at least one band",
        ));
    }
    let mut speeds = Vec::with_capacity(cols.len() - 1);
    for c in &cols[1..] {
        let v = c
            .strip_prefix("u_")
            .and_then(|r| r.strip_suffix("kmh_nm"))
            .and_then(|v| v.parse::<f64>().ok())
            .ok_or_else(|| bad(hl, c, "a column named u_<speed>kmh_nm"))?;
        speeds.push(v);
    }
    let mut pos = Vec::new();
    let mut maps: Vec<Vec<f64>> = vec![Vec::new(); speeds.len()];
    for (ln, vals) in &table.rows {
        if vals.len() != cols.len() {
            return Err(bad(
                *ln,
                &format!("{} values", vals.len()),
                &format!("{} values, one per column", cols.len()),
            ));
        }
        let mut row = Vec::with_capacity(vals.len());
        for (v, c) in vals.iter().zip(cols) {
            match v.parse::<f64>() {
                Ok(x) if x.is_finite() => row.push(x),
                _ => return Err(bad(*ln, &format!("`{c}` = {v:?}"), "a finite number")),
            }
        }
        pos.push(row[0]);
        for (m, &u) in maps.iter_mut().zip(&row[1..]) {
            m.push(u);
        }
    }
    if pos.len() < 2 {
        return Err(bad(
            hl,
            &format!("{} rows", pos.len()),
            "at least two rows (nodes)",
        ));
    }
    let grid = (pos[pos.len() - 1] - pos[0]) / (pos.len() - 1) as f64;
    for (i, &x) in pos.iter().enumerate() {
        let expect = pos[0] + i as f64 * grid;
        if !(grid > 0.0) || (x - expect).abs() > 1e-6 * grid.max(1.0) {
            return Err(bad(
                table.rows[i].0,
                &format!("position {x} m (row {})", i + 1),
                &format!("uniformly spaced positions, {grid} m apart"),
            ));
        }
    }
    Ok(LineMaps::try_new(pos[0], grid, speeds, maps)?)
}

/// Checks that maps fit a run of `s`: they cover its statistics window and every speed of the
/// run lies within their speed bands (errors name `control.ilc.maps_csv`).
pub fn check_covers(s: &Scenario, maps: &LineMaps) -> Result<(), SimError> {
    let (w0, w1) = s.stats_window_m();
    if maps.start_m() > w0 || maps.end_m() < w1 {
        return Err(SimError::field(
            "control.ilc.maps_csv",
            format!("maps over {}..{} m", maps.start_m(), maps.end_m()),
            &format!(
                "must cover the run's statistics window {w0}..{w1} m (maps learned on this line)"
            ),
        ));
    }
    let (v0, v1) = run_speeds_kmh(s);
    for v in [v0, v1] {
        if maps.weights(v).is_none() {
            let b = maps.speeds_kmh();
            let (lo, hi) = (b[0], b[b.len() - 1]);
            return Err(SimError::field(
                "control.ilc.maps_csv",
                format!("speed bands {b:?} km/h"),
                &format!(
                    "must cover the run's speed {v} km/h: these maps play runs between {lo} and {hi} km/h (learn bands around the run's speed)"
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_cover_is_the_start_speed_at_the_learned_slope_and_wider_off_it() {
        let mut s = Scenario {
            train: crate::scenario::TrainConfig {
                speed_kmh: 195.0,
                end_speed_kmh: Some(205.0),
                ..Scenario::default().train
            },
            ..Scenario::default()
        };
        let a = s.acceleration_m_s2();
        s.control.ilc.ramp_accel_m_s2 = a;
        let (up, (lo, hi)) = ramp_cover_kmh(&s).unwrap();
        assert!(up);
        assert!(
            (lo - 195.0).abs() < 1e-9 && (hi - 195.0).abs() < 1e-9,
            "{lo} {hi}"
        );
        // At 1.6 × a_L the learned ramp played drifts by kilometres per hour along the trip.
        s.control.ilc.ramp_accel_m_s2 = a / 1.6;
        let (_, (lo, hi)) = ramp_cover_kmh(&s).unwrap();
        assert!(lo < 195.0 && hi - lo > 2.0, "{lo} {hi}");
        // Below half the slope, and without ramp bands: none.
        s.control.ilc.ramp_accel_m_s2 = 2.5 * a;
        assert_eq!(ramp_cover_kmh(&s), None);
        s.control.ilc.ramp_accel_m_s2 = 0.0;
        assert_eq!(ramp_cover_kmh(&s), None);
        // Falling.
        s.train.speed_kmh = 205.0;
        s.train.end_speed_kmh = Some(195.0);
        s.control.ilc.ramp_accel_m_s2 = a;
        assert_eq!(ramp_cover_kmh(&s).map(|c| c.0), Some(false));
    }

    #[test]
    fn csv_round_trips_exactly() {
        let m = LineMaps::try_new(
            204.0,
            0.1,
            vec![198.75, 201.25],
            vec![
                vec![0.0, 1.0 / 3.0, -2.5e-7, 7.0],
                vec![1e-300, -0.1, 3.25, std::f64::consts::PI],
            ],
        )
        .unwrap();
        let back = parse_maps_csv(&m.to_csv()).unwrap();
        assert_eq!(back.speeds_kmh(), m.speeds_kmh());
        for k in 0..2 {
            assert_eq!(back.map(k), m.map(k));
        }
        assert_eq!(back.start_m(), 204.0);
        assert!((back.grid_m() - 0.1).abs() < 1e-12);
    }

    #[test]
    fn csv_errors_name_the_key_and_line() {
        let e = parse_maps_csv("position_m,u_200kmh_nm\n0,1\n0.1,x\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("control.ilc.maps_csv (line 3)") && e.contains("finite"),
            "{e}"
        );
        for (csv, what) in [
            ("pos,u\n", "position_m"),
            (
                "position_m,u_200kmh_nm\n0,1\n0.1,2\n0.3,3\n",
                "uniformly spaced",
            ),
            (
                "position_m,u_200kmh_nm,u_190kmh_nm\n0,1,1\n1,2,2\n",
                "strictly increasing",
            ),
        ] {
            let e = parse_maps_csv(csv).unwrap_err().to_string();
            assert!(e.contains(what), "{e}");
        }
    }

    #[test]
    fn bands_sit_between_the_speeds_they_cover() {
        let b = band_speeds_kmh(200.0, (200.0, 200.0), 2.5).unwrap();
        assert_eq!(b, vec![198.75, 201.25]);
        let b = band_speeds_kmh(200.0, (190.0, 210.0), 2.5).unwrap();
        assert_eq!(b.len(), 10);
        assert_eq!((b[0], b[9]), (188.75, 211.25));
        // Every held-out speed 190, 195, …, 210 is mid-way between two bands.
        for v in [190.0, 195.0, 200.0, 205.0, 210.0] {
            let k = b.iter().rposition(|&x| x <= v).unwrap();
            assert!((v - b[k] - 1.25).abs() < 1e-9 && (b[k + 1] - v - 1.25).abs() < 1e-9);
        }
        assert_eq!(
            band_speeds_kmh(200.0, (195.0, 205.0), 0.0).unwrap(),
            vec![200.0]
        );
        assert!(band_speeds_kmh(200.0, (100.0, 300.0), 0.5).is_err());
        assert!(band_speeds_kmh(2.0, (2.0, 2.0), 10.0).is_err());
        assert!(band_speeds_kmh(200.0, (200.0, 200.0), -1.0).is_err());
        // A subnormal step (a fuzz finding: the band count overflowed) is a named error.
        for step in [5e-324, 1e-320, 1e-300] {
            let e = band_speeds_kmh(204.9, (204.9, 236.0), step).unwrap_err();
            assert!(e.to_string().contains("control.ilc.speed_step_kmh"), "{e}");
        }
    }

    #[test]
    fn learning_seeds_never_repeat_and_avoid_the_run_seed() {
        let mut seen = std::collections::BTreeSet::new();
        for band in 0..MAX_BANDS {
            for trip in 0..50 {
                let s = learning_seed(1, band, trip);
                assert!(seen.insert(s), "repeated seed {s}");
                assert!(s.wrapping_sub(1) > 1 << 40, "too close to the run's seed");
            }
        }
    }
}
