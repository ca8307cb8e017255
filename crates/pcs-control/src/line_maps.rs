//! Speed-scheduled line maps: what trip-to-trip learning over a line produces, and the
//! controller that plays it.
//!
//! A *line map* is a table of hinge torque (N m) against the position along the line, on a
//! uniform grid: the feedforward that cancels the repeating part of the contact-force error at
//! one speed ([`crate::ilc`] learns one). The error a line excites depends on the speed more than
//! a map can follow (on a lightly damped catenary a change of 1 km/h changes the force pattern
//! noticeably), so [`LineMaps`] holds one map per *speed band*, each learned at its band's speed,
//! and [`ScheduledMaps`] plays, at the measured speed `v`, the linear interpolation between the
//! two bands around `v`, read at `x + v τa` (ahead of the actuator delay):
//!
//! ```text
//! u(x, v) = (1 − t) U_k(x + v τa) + t U_{k+1}(x + v τa),   t = (v − v_k) / (v_{k+1} − v_k)
//! ```
//!
//! Beyond the first or the last band the nearest band is held for up to half the neighbouring
//! spacing; further out nothing is played (nothing was learned there). A single band is played
//! at every speed (the map of one speed, frozen).
//!
//! The maps are independent of the sensor and actuator delays (they are exact position shifts,
//! applied when the map is played and when the error is recorded) and of the sample time; they
//! belong to a line and a pantograph type. [`LineMaps::to_csv`] writes them losslessly (the
//! scenario layer reads the file back, `pcs_sim::learn::parse_maps_csv`: reading files is not
//! this crate's business), so what a learning experiment produced can be stored, shared and
//! handed to a controller's constructor: building a [`ScheduledMaps`] never simulates anything.
//!
//! Sign convention of the crate: the output is a hinge torque, positive raises the head.

use crate::ilc::{map_value, measured_speed};
use crate::{ControlError, ControlInput, Controller};
use std::sync::Arc;

/// Most speed bands of a [`LineMaps`].
pub const MAX_SPEED_BANDS: usize = 256;

/// One torque map per speed band over a stretch of line (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct LineMaps {
    start_m: f64,
    grid_m: f64,
    speeds_kmh: Vec<f64>,
    maps: Vec<Vec<f64>>,
    /// Bands learned on speed ramps (see [`RampBands`]); not written by [`LineMaps::to_csv`].
    ramps: Option<Arc<RampBands>>,
}

/// Speed bands learned on trips whose speed rises or falls at a constant acceleration over the
/// whole line: at a position a ramp trip's force carries the ringing of excitations made at
/// the speeds of the last seconds, which no constant-speed map holds. Each band's map is
/// labelled by its trip's start speed. [`ScheduledMaps`] plays them on a trip whose measured
/// acceleration `a` is at least half the learned one in the same direction (`a / a_L ≥ ½`),
/// in place of the constant-speed bands, at the start speed of the learned ramp whose averaged
/// speed equals the trip's: `v_ref = √(v_k² − 2 a_L (x − x₀))`, `v_k = v + (a_L − a) τ`
/// (τ: [`ScheduledMapsParams::average_time_s`]; the averaged speed lags the speed by `a τ` on a
/// ramp), `a = (v² − v₀²) / 2 (x − x₀)` from the speed at the trip's first measured sample
/// and now, from 5 m after it; where `v_ref` lies outside the ramp bands, the constant-speed
/// bands. A trip at `a_L` plays one constant blend of two ramp bands.
#[derive(Debug, Clone, PartialEq)]
pub struct RampBands {
    accel_m_s2: f64,
    rising: Option<LineMaps>,
    falling: Option<LineMaps>,
}

impl RampBands {
    /// Ramp bands learned at the acceleration `accel_m_s2` (m/s², finite, `> 0`): `rising` at
    /// `+accel`, `falling` at `−accel` (at least one; without ramp bands of their own).
    pub fn try_new(
        accel_m_s2: f64,
        rising: Option<LineMaps>,
        falling: Option<LineMaps>,
    ) -> Result<Self, ControlError> {
        ControlError::check(
            accel_m_s2.is_finite() && accel_m_s2 > 0.0,
            "control.ilc.ramp_accel_m_s2",
            accel_m_s2,
            "finite and > 0 (0: no ramp bands)",
        )?;
        ControlError::check(
            rising.is_some() || falling.is_some(),
            "control.ilc.ramp_accel_m_s2",
            accel_m_s2,
            "ramp bands of at least one direction",
        )?;
        let rising = rising.map(|m| LineMaps { ramps: None, ..m });
        let falling = falling.map(|m| LineMaps { ramps: None, ..m });
        Ok(RampBands {
            accel_m_s2,
            rising,
            falling,
        })
    }

    /// The learned acceleration a_L, m/s² (`> 0`).
    pub fn accel_m_s2(&self) -> f64 {
        self.accel_m_s2
    }

    /// The bands learned on rising trips (labelled by their start speeds), if any.
    pub fn rising(&self) -> Option<&LineMaps> {
        self.rising.as_ref()
    }

    /// The bands learned on falling trips (labelled by their start speeds), if any.
    pub fn falling(&self) -> Option<&LineMaps> {
        self.falling.as_ref()
    }
}

impl LineMaps {
    /// Maps from `start_m` (m, finite) on a grid of `grid_m` (m, `> 0`, ≤ 10), one per speed of
    /// `speeds_kmh` (km/h, `1..=256` values, finite, `> 0`, strictly increasing); every map has
    /// the same number of nodes (at least 2) and finite values (N m).
    pub fn try_new(
        start_m: f64,
        grid_m: f64,
        speeds_kmh: Vec<f64>,
        maps: Vec<Vec<f64>>,
    ) -> Result<Self, ControlError> {
        ControlError::check(start_m.is_finite(), "line maps start_m", start_m, "finite")?;
        ControlError::check(
            grid_m.is_finite() && grid_m > 0.0 && grid_m <= 10.0,
            "control.ilc.grid_m",
            grid_m,
            "> 0 and <= 10 m",
        )?;
        let n = speeds_kmh.len();
        ControlError::check(
            (1..=MAX_SPEED_BANDS).contains(&n),
            "line maps speed bands",
            format_args!("{n} bands"),
            "1..=256 bands",
        )?;
        for (i, &v) in speeds_kmh.iter().enumerate() {
            ControlError::check(
                v.is_finite() && v > 0.0 && (i == 0 || v > speeds_kmh[i - 1]),
                format_args!("line maps speed band {i}"),
                format_args!("{v} km/h"),
                "finite, > 0 and strictly increasing",
            )?;
        }
        ControlError::check(
            maps.len() == n,
            "line maps",
            format_args!("{} maps", maps.len()),
            format_args!("one map per speed band ({n})"),
        )?;
        let nodes = maps[0].len();
        for (k, m) in maps.iter().enumerate() {
            ControlError::check(
                m.len() == nodes && nodes >= 2 && m.iter().all(|u| u.is_finite()),
                format_args!("line map of the {} km/h band", speeds_kmh[k]),
                format_args!("{} values", m.len()),
                format_args!("{nodes} finite values (at least 2), as many as every other band"),
            )?;
        }
        Ok(LineMaps {
            start_m,
            grid_m,
            speeds_kmh,
            maps,
            ramps: None,
        })
    }

    /// These maps with bands learned on speed ramps beside them ([`RampBands`]); their grid
    /// must be this one (the same start, spacing and number of nodes).
    pub fn with_ramps(mut self, ramps: RampBands) -> Result<Self, ControlError> {
        for m in [&ramps.rising, &ramps.falling].into_iter().flatten() {
            ControlError::check(
                m.start_m == self.start_m && m.grid_m == self.grid_m && m.nodes() == self.nodes(),
                "line maps ramp bands",
                format_args!(
                    "{} nodes from {} m every {} m",
                    m.nodes(),
                    m.start_m,
                    m.grid_m
                ),
                format_args!(
                    "the grid of the constant-speed bands: {} nodes from {} m every {} m",
                    self.nodes(),
                    self.start_m,
                    self.grid_m
                ),
            )?;
        }
        self.ramps = Some(Arc::new(ramps));
        Ok(self)
    }

    /// The bands learned on speed ramps, if any.
    pub fn ramps(&self) -> Option<&RampBands> {
        self.ramps.as_deref()
    }

    /// Position of the first node, m.
    pub fn start_m(&self) -> f64 {
        self.start_m
    }

    /// Node spacing, m.
    pub fn grid_m(&self) -> f64 {
        self.grid_m
    }

    /// Nodes per map.
    pub fn nodes(&self) -> usize {
        self.maps[0].len()
    }

    /// Position of the last node, m.
    pub fn end_m(&self) -> f64 {
        self.start_m + (self.nodes() - 1) as f64 * self.grid_m
    }

    /// The speed of each band, km/h (ascending).
    pub fn speeds_kmh(&self) -> &[f64] {
        &self.speeds_kmh
    }

    /// The map of band `k` (N m per node).
    pub fn map(&self, k: usize) -> &[f64] {
        &self.maps[k]
    }

    /// The bands played at `speed_kmh` and their weights: `(k, 1 − t, k + 1, t)` between two
    /// bands, `(k, 1, k, 0)` for a band held alone, `None` outside the covered speeds (see the
    /// module docs).
    pub fn weights(&self, speed_kmh: f64) -> Option<(usize, f64, usize, f64)> {
        let v = &self.speeds_kmh;
        let n = v.len();
        if !speed_kmh.is_finite() {
            return None;
        }
        if n == 1 {
            return Some((0, 1.0, 0, 0.0));
        }
        if speed_kmh < v[0] {
            return (v[0] - speed_kmh <= 0.5 * (v[1] - v[0])).then_some((0, 1.0, 0, 0.0));
        }
        if speed_kmh >= v[n - 1] {
            let hold = speed_kmh == v[n - 1] || speed_kmh - v[n - 1] <= 0.5 * (v[n - 1] - v[n - 2]);
            return hold.then_some((n - 1, 1.0, n - 1, 0.0));
        }
        let k = v.partition_point(|&b| b <= speed_kmh) - 1;
        let t = (speed_kmh - v[k]) / (v[k + 1] - v[k]);
        Some((k, 1.0 - t, k + 1, t))
    }

    /// The torque of one map at position `x_m` (m), N m: linear interpolation between nodes,
    /// 0 outside the map.
    #[inline]
    pub fn map_at(&self, k: usize, x_m: f64) -> f64 {
        map_value(&self.maps[k], self.start_m, self.grid_m, x_m)
    }

    /// The scheduled torque at speed `speed_kmh` (km/h) and position `x_m` (m), N m (module docs).
    #[inline]
    pub fn torque_at(&self, speed_kmh: f64, x_m: f64) -> f64 {
        match self.weights(speed_kmh) {
            Some((a, wa, b, wb)) if wb != 0.0 => {
                wa * self.map_at(a, x_m) + wb * self.map_at(b, x_m)
            }
            Some((a, _, _, _)) => self.map_at(a, x_m),
            None => 0.0,
        }
    }

    /// The maps as CSV: a comment line, the header `position_m,u_<v>kmh_nm,...` (one column per
    /// band, `<v>` its speed in km/h) and one row per node; the constant-speed bands only (ramp
    /// bands are not written). Values are written in Rust's
    /// shortest round-trip form, so the scenario layer's reader (`control.ilc.maps_csv`) reads back
    /// exactly these maps.
    pub fn to_csv(&self) -> String {
        let mut out = String::with_capacity(self.nodes() * (12 + 20 * self.maps.len()));
        out.push_str(
            "# pcsim line maps: hinge torque (N m, positive raises the head) against the position along the line (m), one column per learned speed band\n",
        );
        out.push_str("position_m");
        for v in &self.speeds_kmh {
            out.push_str(&format!(",u_{v}kmh_nm"));
        }
        out.push('\n');
        for i in 0..self.nodes() {
            out.push_str(&format!("{}", self.start_m + i as f64 * self.grid_m));
            for m in &self.maps {
                out.push_str(&format!(",{}", m[i]));
            }
            out.push('\n');
        }
        out
    }
}

/// Which speed selects the bands ([`ScheduledMapsParams::schedule`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum Schedule {
    /// The mean speed since the trip's first sample, `(x − x₀) / (t − t₀)`: the speed of the
    /// constant-speed trip that reaches the current position at the same time. On a lightly
    /// damped line the force at a position depends on when the pantograph arrives there (the
    /// free vibrations started at the trip's start keep their phase) more than on its speed
    /// at that moment; at constant speed it is the speed.
    #[default]
    MeanSpeed,
    /// The speed at the moment, `(x − x_prev) / Ts`.
    Speed,
    /// The speed averaged over the line's memory: an exponential average of the speed at the
    /// moment with the time constant [`ScheduledMapsParams::average_time_s`] τ,
    /// `v̄_n = v̄_{n−1} + α (v_n − v̄_{n−1})`, `α = 1 − exp(−Ts/τ)`, from the first measured speed.
    /// A component that rings for τ after it was excited carries the speeds of the last τ: its
    /// phase at a position is set by the time taken since each excitation, and for excitations
    /// spread evenly along the line with weights `e^(−Δt/τ)` the constant speed with the least
    /// weighted phase error on a ramp of slope `a` is `v − a τ`, the lag of this average. At
    /// constant speed it is the speed; as τ → 0 it becomes [`Schedule::Speed`].
    AveragedSpeed,
}

/// Parameters of [`ScheduledMaps`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduledMapsParams {
    /// Which speed selects the bands.
    pub schedule: Schedule,
    /// Sample period Ts, s (`> 0`, ≤ 10): the speed is the position change over one sample.
    pub sample_time_s: f64,
    /// Actuator delay τa, s (`0..=10`): the map is read at `x + v τa`.
    pub output_lead_s: f64,
    /// Torque limit, N m (`None`: unlimited; else `> 0`): the output is clamped to `[−L, L]`.
    pub output_limit_nm: Option<f64>,
    /// Time-locked band `(from, to)`, Hz (`None`: none; else `0 ≤ from < to`, finite): the part
    /// of each band's map at these *temporal* frequencies (at the band's speed) is played by the
    /// time since the trip's start instead of by position (see [`TimeLocked`]).
    pub time_locked_hz: Option<(f64, f64)>,
    /// How two neighbouring bands are blended (see [`Interpolation`]).
    pub interpolation: Interpolation,
    /// Time constant τ of [`Schedule::AveragedSpeed`] and of the averaged band, s (`> 0`,
    /// ≤ 1000; unused without either).
    pub average_time_s: f64,
    /// Averaged band `(from, to)`, Hz (`None`: none; else `0 ≤ from < to`, finite; not with
    /// `time_locked_hz`): the part of each band's map at these temporal frequencies (at the
    /// band's speed, split as [`TimeLocked`] splits) is blended at the averaged speed of
    /// [`Schedule::AveragedSpeed`] (time constant `average_time_s`), the rest at the
    /// [`ScheduledMapsParams::schedule`] speed: a component that rings for τ is scheduled by the
    /// speeds of the last τ.
    pub averaged_hz: Option<(f64, f64)>,
}

/// How [`ScheduledMaps`] blends the two bands around the speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Interpolation {
    /// `(1 − t) U_k + t U_{k+1}` at each position (module docs).
    #[default]
    Linear,
    /// Amplitude and phase interpolated separately, per local spatial frequency
    /// ([`PhaseBlend`]).
    Phase,
}

impl ScheduledMapsParams {
    /// Checks every field; the errors name the scenario keys.
    pub fn validate(&self) -> Result<(), ControlError> {
        ControlError::check_sample_time(self.sample_time_s)?;
        delay_in_range("control.actuator_delay_ms", self.output_lead_s)?;
        ControlError::check_torque_limit(self.output_limit_nm)?;
        let averages = self.schedule == Schedule::AveragedSpeed || self.averaged_hz.is_some();
        let t = self.average_time_s;
        ControlError::check(
            !averages || (t.is_finite() && t > 0.0 && t <= 1000.0),
            "control.ilc.speed_average_s",
            self.average_time_s,
            "> 0 and <= 1000 s",
        )?;
        if let Some((a, b)) = self.averaged_hz {
            band_in_order("control.ilc.averaged_band_hz", (a, b))?;
            ControlError::check(
                self.time_locked_hz.is_none(),
                "control.ilc.averaged_band_hz",
                format_args!("[{a}, {b}]"),
                "empty when control.ilc.time_locked_hz is set",
            )?;
        }
        if let Some(band) = self.time_locked_hz {
            band_in_order("control.ilc.time_locked_hz", band)?;
        }
        Ok(())
    }
}

/// A delay `s` (s) finite and in 0..=10 s; the error names the key `key` in ms.
fn delay_in_range(key: &str, s: f64) -> Result<(), ControlError> {
    ControlError::check(
        s.is_finite() && (0.0..=10.0).contains(&s),
        key,
        s * 1e3,
        "0..=10000 ms",
    )?;
    Ok(())
}

/// A band `(from, to)` in Hz, finite with 0 <= from < to; the error names `key`.
fn band_in_order(key: &str, (a, b): (f64, f64)) -> Result<(), ControlError> {
    ControlError::check(
        a.is_finite() && b.is_finite() && a >= 0.0 && b > a,
        key,
        format_args!("[{a}, {b}]"),
        "0 <= from < to, finite (Hz)",
    )?;
    Ok(())
}

/// Width of the raised-cosine edges of the time-locked band ([`TimeLocked`]), Hz.
pub const TIME_LOCKED_EDGE_HZ: f64 = 0.5;

/// The split of each band's map into a position-locked part and a *time-locked* part (the
/// content at the temporal frequencies `[from, to]` Hz), for playing the time-locked part by
/// the time since the trip's start.
///
/// ## Why
/// A free vibration that starts at the trip's start (the lightly damped catenary and pantograph
/// modes set ringing when the pantograph is raised) keeps its *temporal* frequency `f` whatever
/// the speed: at band speed `v_k` it appears in the map as `cos(2π f (x − x₀)/v_k + φ)`. Read at
/// the same position on a trip at another speed `v`, two neighbouring bands disagree in phase by
/// `2π f t Δv/v` (`t` the time since the start), and their linear interpolation loses amplitude
/// and phase as `t` grows: the residual grows along the line. Read at the same *time since the
/// start*, `x_k = x₀ + v_k (t − t₀)`, every band gives the same phase, `cos(2π f (t − t₀) + φ)`.
///
/// ## Split
/// Per band, zero-phase over position: `T_k = IFFT(W(f) · FFT(U_k))` with `f = v_k κ` the
/// temporal frequency of the spatial frequency κ at the band's speed and `W` 1 over
/// `[from, to]`, a raised cosine to 0 over [`TIME_LOCKED_EDGE_HZ`] on each side; the
/// position-locked part is `U_k − T_k` (so the parts add up to the map exactly).
#[derive(Debug, Clone, PartialEq)]
pub struct TimeLocked {
    /// Position-locked parts, one per band (the maps' grid).
    pub position: LineMaps,
    /// Time-locked parts, one per band (the maps' grid, read at `x₀ + v_k (t − t₀)`).
    pub time: LineMaps,
}

/// One band's map filtered by its temporal frequency: the map (nodes `grid_m` apart)
/// zero-padded to `npad` points and transformed, each bin `z` replaced by `gain(f, z)` where `f`
/// is the bin's temporal frequency at `speed_m_s` (Hz, negative below zero), transformed back;
/// the real part at the map's own nodes.
fn filter_in_time(
    map: &[f64],
    speed_m_s: f64,
    grid_m: f64,
    npad: usize,
    gain: impl Fn(f64, (f64, f64)) -> (f64, f64),
) -> Vec<f64> {
    let mut z: Vec<(f64, f64)> = vec![(0.0, 0.0); npad];
    for (zi, &u) in z.iter_mut().zip(map) {
        *zi = (u, 0.0);
    }
    crate::ilc::fft(&mut z, false);
    for (j, zj) in z.iter_mut().enumerate() {
        let signed = if j <= npad / 2 {
            j as f64
        } else {
            j as f64 - npad as f64
        };
        let f = signed * speed_m_s / (npad as f64 * grid_m);
        *zj = gain(f, *zj);
    }
    crate::ilc::fft(&mut z, true);
    z[..map.len()].iter().map(|c| c.0).collect()
}

/// The weight `W(f)` of the time-locked band `(a, b)` at temporal frequency `f` (Hz).
pub fn time_locked_weight((a, b): (f64, f64), f_hz: f64) -> f64 {
    let f = f_hz.abs();
    let e = TIME_LOCKED_EDGE_HZ;
    if f >= a && f <= b {
        1.0
    } else if f < a && f > a - e {
        0.5 * (1.0 + (std::f64::consts::PI * (a - f) / e).cos())
    } else if f > b && f < b + e {
        0.5 * (1.0 + (std::f64::consts::PI * (f - b) / e).cos())
    } else {
        0.0
    }
}

impl TimeLocked {
    /// Splits `maps` (module docs of [`TimeLocked`]); `band_hz` as
    /// [`ScheduledMapsParams::time_locked_hz`].
    pub fn split(maps: &LineMaps, band_hz: (f64, f64)) -> Result<Self, ControlError> {
        let n = maps.nodes();
        let npad = (2 * n).next_power_of_two();
        let mut pos = Vec::with_capacity(maps.maps.len());
        let mut time = Vec::with_capacity(maps.maps.len());
        for (k, m) in maps.maps.iter().enumerate() {
            let t = filter_in_time(m, maps.speeds_kmh[k] / 3.6, maps.grid_m, npad, |f, z| {
                let w = time_locked_weight(band_hz, f);
                (z.0 * w, z.1 * w)
            });
            pos.push(m.iter().zip(&t).map(|(u, t)| u - t).collect());
            time.push(t);
        }
        Ok(TimeLocked {
            position: LineMaps::try_new(maps.start_m, maps.grid_m, maps.speeds_kmh.clone(), pos)?,
            time: LineMaps::try_new(maps.start_m, maps.grid_m, maps.speeds_kmh.clone(), time)?,
        })
    }

    /// The scheduled torque at band speed `speed_kmh` (km/h), position `x_m` (m) and time since
    /// the start `t_s` (s) for a trip that started at `x0_m` (m): the position-locked parts
    /// interpolated at `x_m`, the time-locked parts of the same two bands read at
    /// `x0_m + v_k t_s`, N m.
    #[inline]
    pub fn torque_at(&self, speed_kmh: f64, x_m: f64, x0_m: f64, t_s: f64) -> f64 {
        let at = |k: usize| {
            self.position.map_at(k, x_m)
                + self
                    .time
                    .map_at(k, x0_m + self.time.speeds_kmh[k] / 3.6 * t_s)
        };
        match self.position.weights(speed_kmh) {
            Some((a, wa, b, wb)) if wb != 0.0 => wa * at(a) + wb * at(b),
            Some((a, _, _, _)) => at(a),
            None => 0.0,
        }
    }
}

/// Window length of [`PhaseBlend`]'s short-time Fourier transform, map nodes (a power of two).
pub const PHASE_BLEND_WINDOW: usize = 512;
/// Hop of [`PhaseBlend`]'s short-time Fourier transform, map nodes.
pub const PHASE_BLEND_HOP: usize = 128;
/// Blends precomputed between two neighbouring bands by [`PhaseBlend`] (`t = j / STEPS`).
pub const PHASE_BLEND_STEPS: usize = 8;

/// Amplitude-and-phase interpolation between neighbouring speed bands.
///
/// ## Why
/// The force a lightly damped line rings with at a position depends on the speed through the
/// *phase* of its components: a component of temporal frequency `f` excited `Δt` earlier has
/// the phase `2π f Δt`, and `Δt` at a position scales with `1/v`. Two neighbouring bands then
/// hold the same component with a phase difference `Δψ` that grows with the memory of the
/// line (the time since the excitation): their linear blend has the amplitude `cos(Δψ/2)` of
/// the true one at mid-band (a loss of 12 % at `Δψ` = 1 rad, of 46 % at 2 rad) and the
/// residual grows along the line.
///
/// ## Blend
/// Both maps are cut into windows of [`PHASE_BLEND_WINDOW`] nodes every [`PHASE_BLEND_HOP`]
/// (a √Hann analysis and synthesis window); in each window and each spatial frequency bin the
/// blend at `t ∈ [0, 1]` has the amplitude `(1 − t)|A| + t|B|` and the phase
/// `arg A + t · wrap(arg B − arg A)` (`wrap` to (−π, π]), and the windows are overlap-added
/// (normalised by `Σ w²`, so `t = 0` and `t = 1` give the bands' maps back). The blends at
/// `t = j / PHASE_BLEND_STEPS` are precomputed for every pair of neighbours; a speed between
/// two of them plays their linear blend.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseBlend {
    /// `blends[k][j]`: the blend of bands `k` and `k + 1` at `t = j / PHASE_BLEND_STEPS`.
    blends: Vec<Vec<Vec<f64>>>,
}

/// The amplitude-and-phase blend of two equally long maps at `t` ([`PhaseBlend`]).
pub fn phase_blend(a: &[f64], b: &[f64], t: f64) -> Vec<f64> {
    phase_blends(a, b, &[t]).pop().unwrap_or_default()
}

/// [`phase_blend`] of `a` and `b` at each of `ts`, in that order. Each window's spectra of `a`
/// and `b`, their amplitudes and their phase difference do not depend on `t`: they are computed
/// once for all of `ts`, and each blend then does exactly the operations of its own
/// [`phase_blend`] call (the same bits).
pub fn phase_blends(a: &[f64], b: &[f64], ts: &[f64]) -> Vec<Vec<f64>> {
    let n = a.len();
    let nw = PHASE_BLEND_WINDOW;
    let hop = PHASE_BLEND_HOP;
    let w: Vec<f64> = (0..nw)
        .map(|i| (0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / nw as f64).cos()).sqrt())
        .collect();
    let mut outs = vec![vec![0.0; n]; ts.len()];
    let mut norm = vec![0.0; n];
    // Windows start at −nw + hop so that every node is covered by nw / hop windows.
    let mut start = -(nw as i64) + hop as i64;
    let (mut za, mut zb) = (vec![(0.0, 0.0); nw], vec![(0.0, 0.0); nw]);
    // Per bin: the amplitudes of a and b, the phase of a and the wrapped phase difference.
    let mut polar = vec![(0.0, 0.0, 0.0, 0.0); nw];
    let mut z = vec![(0.0, 0.0); nw];
    while start < n as i64 {
        for i in 0..nw {
            let j = start + i as i64;
            let (va, vb) = if j >= 0 && (j as usize) < n {
                (a[j as usize], b[j as usize])
            } else {
                (0.0, 0.0)
            };
            za[i] = (va * w[i], 0.0);
            zb[i] = (vb * w[i], 0.0);
        }
        crate::ilc::fft(&mut za, false);
        crate::ilc::fft(&mut zb, false);
        for ((ca, cb), q) in za.iter().zip(&zb).zip(polar.iter_mut()) {
            let (ma, mb) = (ca.0.hypot(ca.1), cb.0.hypot(cb.1));
            let (pa, pb) = (ca.1.atan2(ca.0), cb.1.atan2(cb.0));
            let mut d = pb - pa;
            d -= 2.0
                * std::f64::consts::PI
                * ((d + std::f64::consts::PI) / (2.0 * std::f64::consts::PI)).floor();
            *q = (ma, mb, pa, d);
        }
        for (&t, out) in ts.iter().zip(outs.iter_mut()) {
            for (c, &(ma, mb, pa, d)) in z.iter_mut().zip(&polar) {
                let m = (1.0 - t) * ma + t * mb;
                let p = pa + t * d;
                *c = (m * p.cos(), m * p.sin());
            }
            crate::ilc::fft(&mut z, true);
            for i in 0..nw {
                let j = start + i as i64;
                if j >= 0 && (j as usize) < n {
                    out[j as usize] += z[i].0 * w[i];
                }
            }
        }
        for i in 0..nw {
            let j = start + i as i64;
            if j >= 0 && (j as usize) < n {
                norm[j as usize] += w[i] * w[i];
            }
        }
        start += hop as i64;
    }
    for out in outs.iter_mut() {
        for (o, s) in out.iter_mut().zip(&norm) {
            if *s > 0.0 {
                *o /= s;
            }
        }
    }
    outs
}

impl PhaseBlend {
    /// The blends of every pair of neighbouring bands of `maps`.
    pub fn new(maps: &LineMaps) -> Self {
        let ts: Vec<f64> = (1..PHASE_BLEND_STEPS)
            .map(|j| j as f64 / PHASE_BLEND_STEPS as f64)
            .collect();
        let blends = (0..maps.maps.len().saturating_sub(1))
            .map(|k| {
                let mut v = Vec::with_capacity(PHASE_BLEND_STEPS + 1);
                v.push(maps.maps[k].clone());
                v.extend(phase_blends(&maps.maps[k], &maps.maps[k + 1], &ts));
                v.push(maps.maps[k + 1].clone());
                v
            })
            .collect();
        PhaseBlend { blends }
    }

    /// The blended torque at speed `speed_kmh` (km/h) and position `x_m` (m) for `maps` (the
    /// maps this blend was made from), N m.
    #[inline]
    pub fn torque_at(&self, maps: &LineMaps, speed_kmh: f64, x_m: f64) -> f64 {
        match maps.weights(speed_kmh) {
            Some((a, _, b, wb)) if wb != 0.0 && b == a + 1 => {
                let s = wb * PHASE_BLEND_STEPS as f64;
                let j = (s.floor() as usize).min(PHASE_BLEND_STEPS - 1);
                let f = s - j as f64;
                let m = &self.blends[a];
                let at = |v: &[f64]| map_value(v, maps.start_m, maps.grid_m, x_m);
                (1.0 - f) * at(&m[j]) + f * at(&m[j + 1])
            }
            Some((a, _, _, _)) => maps.map_at(a, x_m),
            None => 0.0,
        }
    }
}

/// Plays [`LineMaps`] at the measured speed (see the module docs). Pure feedforward: the error
/// it is given is not used. [`Controller::step`] allocates nothing.
#[derive(Debug, Clone)]
pub struct ScheduledMaps {
    params: ScheduledMapsParams,
    maps: Arc<LineMaps>,
    /// The in-trip speed trim (when on).
    trim: Option<Box<SpeedTrim>>,
    /// The maps split for [`ScheduledMapsParams::time_locked_hz`].
    split: Option<Arc<TimeLocked>>,
    /// The blends for [`Interpolation::Phase`].
    blend: Option<Arc<PhaseBlend>>,
    /// The maps split for [`ScheduledMapsParams::averaged_hz`]: the rest, the averaged band,
    /// and their blends for [`Interpolation::Phase`].
    averaged: Option<Arc<AveragedSplit>>,
    prev_x: Option<f64>,
    /// Time and position of the trip's first sample.
    first: Option<(f64, f64)>,
    /// The averaged speed of [`Schedule::AveragedSpeed`], m/s (from the first measured speed).
    avg_v: Option<f64>,
    /// The scheduling speed of the last step (before the trim), m/s.
    last_band_speed: f64,
    /// The blends of the ramp bands (rising, falling) for [`Interpolation::Phase`].
    ramp_blends: (Option<PhaseBlend>, Option<PhaseBlend>),
    /// Position and speed at the first measured sample, for the ramp bands.
    ramp_first: Option<(f64, f64)>,
    /// Whether the ramp bands were played at the last step.
    ramp_played: bool,
}

impl ScheduledMaps {
    /// Builds the controller from learned maps (shared, not copied); parameters are checked.
    pub fn try_new(params: ScheduledMapsParams, maps: Arc<LineMaps>) -> Result<Self, ControlError> {
        params.validate()?;
        let split = match params.time_locked_hz {
            Some(b) => Some(Arc::new(TimeLocked::split(&maps, b)?)),
            None => None,
        };
        let phase = params.interpolation == Interpolation::Phase;
        let averaged = match params.averaged_hz {
            Some(b) => {
                let sp = TimeLocked::split(&maps, b)?;
                Some(Arc::new(AveragedSplit {
                    rest_blend: phase.then(|| PhaseBlend::new(&sp.position)),
                    band_blend: phase.then(|| PhaseBlend::new(&sp.time)),
                    rest: sp.position,
                    band: sp.time,
                }))
            }
            None => None,
        };
        let blend = (phase && averaged.is_none()).then(|| Arc::new(PhaseBlend::new(&maps)));
        let ramp_blends = match (maps.ramps(), phase) {
            (Some(r), true) => (
                r.rising().map(PhaseBlend::new),
                r.falling().map(PhaseBlend::new),
            ),
            _ => (None, None),
        };
        Ok(ScheduledMaps {
            params,
            maps,
            trim: None,
            split,
            blend,
            averaged,
            prev_x: None,
            first: None,
            avg_v: None,
            last_band_speed: 0.0,
            ramp_blends,
            ramp_first: None,
            ramp_played: false,
        })
    }

    /// Whether the last step played the ramp bands ([`RampBands`]) instead of the
    /// constant-speed bands.
    pub fn ramp_played(&self) -> bool {
        self.ramp_played
    }

    /// The torque of the ramp bands at `x` (m) and the speed `v` (m/s) measured at this sample,
    /// when the trip's acceleration calls for them ([`RampBands`]), N m before the limit.
    fn ramp_torque(&mut self, x: f64, v: f64) -> Option<f64> {
        let r = self.maps.ramps.clone()?;
        let (x0, v0) = *self.ramp_first.get_or_insert((x, v));
        if x - x0 < 5.0 {
            return None;
        }
        let a = (v * v - v0 * v0) / (2.0 * (x - x0));
        let (maps, blend, acc) = if a > 0.0 {
            (r.rising()?, self.ramp_blends.0.as_ref(), r.accel_m_s2())
        } else {
            (r.falling()?, self.ramp_blends.1.as_ref(), -r.accel_m_s2())
        };
        if !(a / acc >= 0.5) {
            return None;
        }
        let vk = v + (acc - a) * self.params.average_time_s;
        let vr2 = vk * vk - 2.0 * acc * (x - x0);
        if !(vr2 > 0.0) {
            return None;
        }
        let (kmh, xp) = (vr2.sqrt() * 3.6, x + v * self.params.output_lead_s);
        // Outside the ramp bands' start speeds: the constant-speed bands.
        maps.weights(kmh)?;
        Some(match blend {
            Some(b) => b.torque_at(maps, kmh, xp),
            None => maps.torque_at(kmh, xp),
        })
    }

    /// As [`ScheduledMaps::try_new`], with the in-trip speed trim ([`SpeedTrim`]): `response`
    /// is the torque → force response the maps were learned against (with any feedback closed
    /// around the plant).
    pub fn try_new_with_trim(
        params: ScheduledMapsParams,
        maps: Arc<LineMaps>,
        response: &[crate::repetitive::ResponsePoint],
        trim: SpeedTrimParams,
    ) -> Result<Self, ControlError> {
        let mut c = ScheduledMaps::try_new(params, maps)?;
        c.trim = Some(Box::new(SpeedTrim::new(
            &c.maps,
            response,
            trim,
            params.interpolation,
        )?));
        Ok(c)
    }

    /// The speed trim's current factor on the scheduling speed (1 without the trim).
    pub fn speed_trim(&self) -> f64 {
        self.trim.as_ref().map_or(1.0, |t| t.scale)
    }

    /// The speed that scheduled the bands at the last step (m/s, before the speed trim):
    /// [`ScheduledMapsParams::schedule`]'s speed.
    pub fn scheduling_speed(&self) -> f64 {
        self.last_band_speed
    }

    /// The maps played.
    pub fn maps(&self) -> &Arc<LineMaps> {
        &self.maps
    }
}

impl Controller for ScheduledMaps {
    fn step(&mut self, input: &ControlInput) -> f64 {
        let x = input.position_m;
        let ts = self.params.sample_time_s;
        let v = measured_speed(self.prev_x, x, ts);
        let measured = self.prev_x.is_some();
        self.prev_x = Some(x);
        let (t0, x0) = *self.first.get_or_insert((input.time_s, x));
        let avg = if self.params.schedule == Schedule::AveragedSpeed || self.averaged.is_some() {
            if measured {
                let a = match self.avg_v {
                    None => v,
                    Some(m) => m + (1.0 - (-ts / self.params.average_time_s).exp()) * (v - m),
                };
                self.avg_v = Some(a);
                a
            } else {
                v
            }
        } else {
            v
        };
        let band_speed = match self.params.schedule {
            Schedule::Speed => v,
            Schedule::MeanSpeed if input.time_s > t0 => (x - x0) / (input.time_s - t0),
            Schedule::MeanSpeed => v,
            Schedule::AveragedSpeed => avg,
        };
        self.last_band_speed = band_speed;
        // The speed trim: record what was measured, re-estimate the factor at its checkpoints.
        let (band_speed, avg) = match self.trim.as_mut() {
            Some(tr) => {
                if measured {
                    tr.note_speed(v);
                }
                if self.first.is_some() && input.time_s > t0 {
                    if input.time_s - t0 >= tr.p.record_from_s {
                        tr.observe(x - v * tr.p.sensor_lag_s, input.error_n, band_speed);
                    }
                    tr.maybe_update(input.time_s - t0);
                }
                (band_speed * tr.scale, avg * tr.scale)
            }
            None => (band_speed, avg),
        };
        // At the first sample there is no speed yet (0): a single map is read at the position
        // itself (as the learning controller did), several bands play nothing.
        let lead = self.params.output_lead_s;
        let u = match &self.split {
            // At the first sample (no speed yet) the time since the start is 0.
            Some(sp) => sp.torque_at(band_speed * 3.6, x + v * lead, x0, input.time_s - t0 + lead),
            None => match (&self.averaged, &self.blend) {
                (Some(av), _) => av.torque_at(band_speed * 3.6, avg * 3.6, x + v * lead),
                (None, Some(b)) => b.torque_at(&self.maps, band_speed * 3.6, x + v * lead),
                (None, None) => self.maps.torque_at(band_speed * 3.6, x + v * lead),
            },
        };
        // On a ramp the bands learned on ramps replace the constant-speed bands.
        let ramp = if measured && self.maps.ramps.is_some() {
            self.ramp_torque(x, v)
        } else {
            None
        };
        self.ramp_played = ramp.is_some();
        let u = ramp.unwrap_or(u);
        match self.params.output_limit_nm {
            Some(l) => u.clamp(-l, l),
            None => u,
        }
    }

    fn reset(&mut self) {
        self.prev_x = None;
        self.first = None;
        self.avg_v = None;
        self.last_band_speed = 0.0;
        self.ramp_first = None;
        self.ramp_played = false;
        if let Some(t) = self.trim.as_mut() {
            t.reset();
        }
    }
}

/// The maps split for [`ScheduledMapsParams::averaged_hz`]: `rest + band` is the maps.
#[derive(Debug, Clone)]
pub struct AveragedSplit {
    rest: LineMaps,
    band: LineMaps,
    rest_blend: Option<PhaseBlend>,
    band_blend: Option<PhaseBlend>,
}

impl AveragedSplit {
    /// The rest blended at `kmh` plus the averaged band blended at `avg_kmh`, at `x` (N m).
    #[inline]
    fn torque_at(&self, kmh: f64, avg_kmh: f64, x: f64) -> f64 {
        let r = match &self.rest_blend {
            Some(b) => b.torque_at(&self.rest, kmh, x),
            None => self.rest.torque_at(kmh, x),
        };
        let a = match &self.band_blend {
            Some(b) => b.torque_at(&self.band, avg_kmh, x),
            None => self.band.torque_at(avg_kmh, x),
        };
        r + a
    }
}

/// Parameters of the in-trip speed trim ([`SpeedTrim`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedTrimParams {
    /// Largest trim, a fraction of the speed (`> 0`, ≤ 0.2): candidates `1 ± k · step` within it.
    pub range: f64,
    /// Step between candidates, a fraction (`> 0`, ≤ `range`).
    pub step: f64,
    /// Time since the start from which the measured error is recorded, s (`>= 0`): the start
    /// transient, which the maps' response model does not describe, is left out.
    pub record_from_s: f64,
    /// Time since the start of the first estimate, s (`> 0`).
    pub first_s: f64,
    /// Time between estimates, s (`> 0`).
    pub every_s: f64,
    /// Sensor delay τs, s (`0..=10`): the error seen now was measured at `x − v τs`.
    pub sensor_lag_s: f64,
    /// Least relative reduction of the cost `J` against `s = 1` for the trim to leave 1
    /// (`0..1`).
    pub min_gain: f64,
    /// The cost is taken over the temporal frequencies below this, Hz (`> 0`; infinite: all):
    /// where the maps are fully learned, not where the learning filter fades out and the
    /// learned maps leave a residual of their own.
    pub cost_cutoff_hz: f64,
    /// Largest change of the measured speed within the trip, m/s (`> 0`; infinite: any), with
    /// which the trim acts: once the speed has varied by more, the trim is 1 for the rest of the
    /// trip. Its model is a constant-speed trip at `s v̄`; on a trip whose speed varies, the
    /// lag of the scheduling speed behind the speeds that shaped the force is confounded with
    /// `s`.
    pub max_speed_change: f64,
}

impl SpeedTrimParams {
    /// The candidates are `1 + j · step` for `j` in `−k..=k`; returns `k`.
    fn candidate_steps(&self) -> i64 {
        (self.range / self.step + 1e-9).floor() as i64
    }

    /// Checks every field; the errors name the scenario keys.
    pub fn validate(&self) -> Result<(), ControlError> {
        ControlError::check(
            self.range.is_finite() && self.range > 0.0 && self.range <= 0.2,
            "control.ilc.speed_trim_range_pct",
            self.range * 100.0,
            "> 0 and <= 20 %",
        )?;
        // At most 1 001 candidates: each estimate evaluates every one, and their responses are
        // kept per node.
        ControlError::check(
            self.step.is_finite()
                && self.step > 0.0
                && self.step <= self.range
                && self.step * 500.0 >= self.range,
            "control.ilc.speed_trim_step_pct",
            self.step * 100.0,
            "> 0, <= speed_trim_range_pct and >= speed_trim_range_pct / 500",
        )?;
        ControlError::check(
            self.min_gain.is_finite() && (0.0..1.0).contains(&self.min_gain),
            "control.ilc.speed_trim_threshold_pct",
            self.min_gain * 100.0,
            "0 <= threshold < 100 %",
        )?;
        ControlError::check(
            self.max_speed_change > 0.0,
            "control.ilc.speed_trim_max_change_kmh",
            self.max_speed_change * 3.6,
            "> 0 km/h",
        )?;
        ControlError::check(
            self.cost_cutoff_hz > 0.0,
            "control.ilc.speed_trim_cutoff_hz",
            self.cost_cutoff_hz,
            "> 0 Hz",
        )?;
        ControlError::check(
            self.record_from_s.is_finite() && self.record_from_s >= 0.0,
            "control.ilc.speed_trim_record_from_s",
            self.record_from_s,
            "finite and >= 0 s",
        )?;
        for (k, v) in [("first_s", self.first_s), ("every_s", self.every_s)] {
            ControlError::check(
                v.is_finite() && v > 0.0,
                format_args!("control.ilc.speed_trim_{k}"),
                v,
                "finite and > 0 s",
            )?;
        }
        delay_in_range("control.sensor_delay_ms", self.sensor_lag_s)?;
        Ok(())
    }
}

/// The in-trip speed trim of [`ScheduledMaps`]: the factor `s` on the scheduling speed that
/// best explains the force measured so far in the trip.
///
/// ## Why
/// A line that differs from the learned one (a suspension stiffness changed by 10 %) rings
/// like the learned line at a slightly different speed: its force pattern is closest to the
/// maps' at `s v`, `s` within a percent of 1. The trim finds `s` from the measured force.
///
/// ## Estimate
/// Each band's map `U_k` makes the force `R_k = P U_k` (per spatial frequency, `f = v_k κ`,
/// `P` the response the maps were learned against): the part of the error it cancels. While
/// the trip runs, the measured error `e` is recorded per map node with the response `R_p` of
/// what was played there (the bands blended at the trimmed speed). With `e = D + R_p` (the
/// learning's model of the error), at `first_s` after the start and every `every_s` after, for
/// each candidate `s = 1 + j · step` within `± range`,
/// `J(s) = Σ (e − R_p + R(s v̄))²` over the recorded nodes is the error the trip would have
/// measured had it played the maps at `s v̄` (`v̄` the scheduling speed at the node, `R` the
/// bands' responses blended like the maps); the trim becomes the `s` with the smallest `J`
/// when that `J` is below `(1 − min_gain) J(1)`, else 1.
/// Judged from the measured force only; nothing is learned across trips.
#[derive(Debug, Clone)]
pub struct SpeedTrim {
    p: SpeedTrimParams,
    resp: LineMaps,
    resp_blend: Option<PhaseBlend>,
    /// Work buffer of the cost's low-pass (allocated once).
    work: Vec<(f64, f64)>,
    /// The low-passed measured residual `e − R_p` per node.
    d_lp: Vec<f64>,
    e_sum: Vec<f64>,
    r_sum: Vec<f64>,
    v_sum: Vec<f64>,
    n: Vec<u32>,
    range: Option<(usize, usize)>,
    scale: f64,
    next_s: f64,
    /// Least and largest measured speed of the trip, m/s.
    v_range: Option<(f64, f64)>,
    /// The speed has varied by more than `max_speed_change`: the trim stays 1.
    frozen: bool,
    /// The candidates' responses per node, `r_cache[i · candidates + j]` (N): the response of
    /// candidate `j` at node `i` depends only on that node's speeds, which no longer change
    /// once the train has passed it, so each estimate computes it only for the nodes observed
    /// since the one before (`cached_n[i]`: the node's count when it was computed, 0: never).
    r_cache: Vec<f64>,
    cached_n: Vec<u32>,
    /// The candidates' costs of one estimate (allocated once).
    costs: Vec<f64>,
}

impl SpeedTrim {
    fn new(
        maps: &LineMaps,
        response: &[crate::repetitive::ResponsePoint],
        p: SpeedTrimParams,
        interpolation: Interpolation,
    ) -> Result<Self, ControlError> {
        p.validate()?;
        let n = maps.nodes();
        let npad = (2 * n).next_power_of_two();
        let mut resp = Vec::with_capacity(maps.maps.len());
        for (k, m) in maps.maps.iter().enumerate() {
            resp.push(filter_in_time(
                m,
                maps.speeds_kmh[k] / 3.6,
                maps.grid_m,
                npad,
                |f, z| {
                    // P = conj(1/P) / |1/P|², conjugated below zero.
                    let (lr, li) = crate::repetitive::inverse_response(response, f.abs());
                    let g = 1.0 / (lr * lr + li * li);
                    let (pr, pi) = (lr * g, if f < 0.0 { li * g } else { -li * g });
                    let w = cost_weight(p.cost_cutoff_hz, f);
                    (w * (z.0 * pr - z.1 * pi), w * (z.0 * pi + z.1 * pr))
                },
            ));
        }
        ControlError::check(
            resp.iter().flatten().all(|r| r.is_finite()),
            "control.ilc.speed_trim",
            "true",
            "needs a plant response that is finite at every frequency of the maps (the \
                 identified response or the narrow-band feedback's closed loop is not)",
        )?;
        let resp = LineMaps::try_new(maps.start_m, maps.grid_m, maps.speeds_kmh.clone(), resp)?;
        let resp_blend = (interpolation == Interpolation::Phase).then(|| PhaseBlend::new(&resp));
        let candidates = 2 * p.candidate_steps() as usize + 1;
        Ok(SpeedTrim {
            p,
            resp,
            resp_blend,
            work: vec![(0.0, 0.0); npad],
            d_lp: vec![0.0; n],
            e_sum: vec![0.0; n],
            r_sum: vec![0.0; n],
            v_sum: vec![0.0; n],
            n: vec![0; n],
            range: None,
            scale: 1.0,
            next_s: p.first_s,
            v_range: None,
            frozen: false,
            r_cache: vec![0.0; n * candidates],
            cached_n: vec![0; n],
            costs: vec![0.0; candidates],
        })
    }

    /// The bands' blended response at speed `kmh` and position `x` (N).
    #[inline]
    fn r_at(&self, kmh: f64, x: f64) -> f64 {
        response_at(&self.resp, self.resp_blend.as_ref(), kmh, x)
    }

    /// One measured error `e` (N) at position `xm` (m), the scheduling speed `v̄` (m/s).
    #[inline]
    fn observe(&mut self, xm: f64, e: f64, vbar: f64) {
        if !e.is_finite() {
            return;
        }
        let s = ((xm - self.resp.start_m) / self.resp.grid_m).round();
        if !(s >= 0.0 && (s as usize) < self.n.len()) {
            return;
        }
        let i = s as usize;
        let rp = self.r_at(self.scale * vbar * 3.6, xm);
        self.e_sum[i] += e;
        self.r_sum[i] += rp;
        self.v_sum[i] += vbar;
        self.n[i] += 1;
        self.range = Some(match self.range {
            Some((a, b)) => (a.min(i), b.max(i)),
            None => (i, i),
        });
    }

    /// One measured speed `v` (m/s): once the trip's speeds span more than `max_speed_change`,
    /// the trim is 1 from now on.
    #[inline]
    fn note_speed(&mut self, v: f64) {
        let (lo, hi) = match self.v_range {
            Some((lo, hi)) => (lo.min(v), hi.max(v)),
            None => (v, v),
        };
        self.v_range = Some((lo, hi));
        if hi - lo > self.p.max_speed_change {
            self.frozen = true;
            self.scale = 1.0;
        }
    }

    /// Re-estimates the trim when a checkpoint is reached (`t` since the start, s).
    fn maybe_update(&mut self, t: f64) {
        if t < self.next_s {
            return;
        }
        self.next_s = t + self.p.every_s;
        let Some((a, b)) = self.range else { return };
        // The measured residual e − R_p per node, low-passed (zero phase, over the recorded
        // nodes) at the cut-off the responses were low-passed with.
        let (mut vs, mut vn) = (0.0, 0.0);
        for z in self.work.iter_mut() {
            *z = (0.0, 0.0);
        }
        for i in a..=b {
            let c = self.n[i];
            if c > 0 {
                let w = 1.0 / c as f64;
                self.work[i - a] = ((self.e_sum[i] - self.r_sum[i]) * w, 0.0);
                vs += self.v_sum[i] * w;
                vn += 1.0;
            }
        }
        if self.p.cost_cutoff_hz.is_finite() && vn > 0.0 {
            let npad = self.work.len();
            let v = vs / vn;
            crate::ilc::fft(&mut self.work, false);
            for (j, z) in self.work.iter_mut().enumerate() {
                let signed = if j <= npad / 2 {
                    j as f64
                } else {
                    j as f64 - npad as f64
                };
                let w = cost_weight(
                    self.p.cost_cutoff_hz,
                    signed * v / (npad as f64 * self.resp.grid_m),
                );
                *z = (z.0 * w, z.1 * w);
            }
            crate::ilc::fft(&mut self.work, true);
        }
        for i in a..=b {
            self.d_lp[i] = self.work[i - a].0;
        }
        // The cost of each candidate s = 1 + j · step, summed over the nodes in ascending order
        // (each candidate's sum has its own accumulator, so the order of its terms is that of
        // one candidate at a time).
        let steps = self.p.candidate_steps();
        let nc = self.costs.len();
        self.costs.iter_mut().for_each(|c| *c = 0.0);
        for i in a..=b {
            let c = self.n[i];
            if c == 0 {
                continue;
            }
            let row = &mut self.r_cache[i * nc..(i + 1) * nc];
            if self.cached_n[i] != c {
                let w = 1.0 / c as f64;
                let x = self.resp.start_m + i as f64 * self.resp.grid_m;
                for (jj, r) in row.iter_mut().enumerate() {
                    let s = 1.0 + (jj as i64 - steps) as f64 * self.p.step;
                    *r = response_at(
                        &self.resp,
                        self.resp_blend.as_ref(),
                        s * self.v_sum[i] * w * 3.6,
                        x,
                    );
                }
                self.cached_n[i] = c;
            }
            let dl = self.d_lp[i];
            for (cost, &r) in self.costs.iter_mut().zip(row.iter()) {
                let d = dl + r;
                *cost += d * d;
            }
        }
        let mut best = (f64::INFINITY, 1.0);
        let mut at_one = f64::NAN;
        for (jj, &cost) in self.costs.iter().enumerate() {
            let j = jj as i64 - steps;
            let s = 1.0 + j as f64 * self.p.step;
            if j == 0 {
                at_one = cost;
            }
            if cost < best.0 {
                best = (cost, s);
            }
        }
        // Away from 1 only for a clear gain: the response model is not exact, and on the
        // learned line its best factor scatters by a few tenths of a percent.
        self.scale = if !self.frozen && best.0 < (1.0 - self.p.min_gain) * at_one {
            best.1
        } else {
            1.0
        };
    }

    fn reset(&mut self) {
        self.e_sum.iter_mut().for_each(|v| *v = 0.0);
        self.r_sum.iter_mut().for_each(|v| *v = 0.0);
        self.v_sum.iter_mut().for_each(|v| *v = 0.0);
        self.n.iter_mut().for_each(|v| *v = 0);
        self.range = None;
        self.scale = 1.0;
        self.next_s = self.p.first_s;
        self.v_range = None;
        self.frozen = false;
        self.cached_n.iter_mut().for_each(|v| *v = 0);
    }
}

/// The bands' response at speed `kmh` and position `x` (N), blended as the maps are.
#[inline]
fn response_at(resp: &LineMaps, blend: Option<&PhaseBlend>, kmh: f64, x: f64) -> f64 {
    match blend {
        Some(b) => b.torque_at(resp, kmh, x),
        None => resp.torque_at(kmh, x),
    }
}

/// The weight of the speed trim's cost at temporal frequency `f` (Hz): 1 below `0.8 fc`, a
/// raised cosine to 0 at `fc` (1 everywhere for an infinite `fc`).
fn cost_weight(fc: f64, f: f64) -> f64 {
    if !fc.is_finite() {
        return 1.0;
    }
    let (f, a) = (f.abs(), 0.8 * fc);
    if f <= a {
        1.0
    } else if f >= fc {
        0.0
    } else {
        0.5 * (1.0 + (std::f64::consts::PI * (f - a) / (fc - a)).cos())
    }
}

/// Controllers acting in parallel on the same input: the output is the sum of theirs (e.g. a
/// feedforward map plus a feedback part), clamped to an optional torque limit. Each part sees
/// the same [`ControlInput`].
pub struct Parallel {
    parts: Vec<Box<dyn Controller>>,
    output_limit_nm: Option<f64>,
}

impl Parallel {
    /// The sum of `parts` (at least one), clamped to `[−L, L]` when `output_limit_nm` is `Some(L)`
    /// (`L > 0`).
    pub fn try_new(
        parts: Vec<Box<dyn Controller>>,
        output_limit_nm: Option<f64>,
    ) -> Result<Self, ControlError> {
        ControlError::check(
            !parts.is_empty(),
            "control.controller",
            "no part",
            "at least one controller",
        )?;
        ControlError::check_torque_limit(output_limit_nm)?;
        Ok(Parallel {
            parts,
            output_limit_nm,
        })
    }
}

impl Controller for Parallel {
    fn step(&mut self, input: &ControlInput) -> f64 {
        let u: f64 = self.parts.iter_mut().map(|c| c.step(input)).sum();
        match self.output_limit_nm {
            Some(l) => u.clamp(-l, l),
            None => u,
        }
    }

    fn reset(&mut self) {
        self.parts.iter_mut().for_each(|c| c.reset());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The input of a feedforward controller at time `t` (s) and position `x` (m): no error.
    fn at(time_s: f64, position_m: f64) -> ControlInput {
        ControlInput {
            error_n: 0.0,
            time_s,
            position_m,
        }
    }

    /// The parameters of the tests with `schedule`: Ts = 1 ms, no lead, no limit, no time-locked
    /// band, linear interpolation, τ = 1 s.
    fn params(schedule: Schedule) -> ScheduledMapsParams {
        ScheduledMapsParams {
            schedule,
            sample_time_s: 1e-3,
            output_lead_s: 0.0,
            output_limit_nm: None,
            time_locked_hz: None,
            interpolation: Interpolation::Linear,
            average_time_s: 1.0,
            averaged_hz: None,
        }
    }

    /// One step k ≥ 1 of [`drive_ramp`].
    struct RampStep {
        k: usize,
        /// Position, m.
        x: f64,
        /// Speed v_k, m/s.
        v: f64,
        /// The closed form of its exponential average v̄_k, m/s.
        avg: f64,
        /// The controller's output.
        u: f64,
    }

    /// Drives `m` 2 s (steps of `ts`) along a ramp from x = 100 m, the speed `v1 + dv (k − 1)`
    /// m/s at step k ≥ 1 (`v1` at k = 0 too), and calls `check` at every k ≥ 1 with the closed
    /// form of the speed's exponential average of time constant `tau` from v1:
    /// v̄_k = v_k − e* (1 − (1 − α)^(k−1)), α = 1 − e^(−ts/τ), e* = (1 − α) dv / α.
    fn drive_ramp(
        m: &mut ScheduledMaps,
        (tau, ts): (f64, f64),
        (v1, dv): (f64, f64),
        mut check: impl FnMut(&ScheduledMaps, RampStep),
    ) {
        let alpha = 1.0 - (-ts / tau).exp();
        let e_star = (1.0 - alpha) * dv / alpha;
        let mut x = 100.0;
        for k in 0..=2000usize {
            if k > 0 {
                x += (v1 + dv * (k - 1) as f64) * ts;
            }
            let u = m.step(&at(k as f64 * ts, x));
            if k >= 1 {
                let v = v1 + dv * (k - 1) as f64;
                let avg = v - e_star * (1.0 - (1.0 - alpha).powi(k as i32 - 1));
                check(m, RampStep { k, x, v, avg, u });
            }
        }
    }

    fn two_bands() -> LineMaps {
        // Band 190 km/h: u = x − 10; band 200 km/h: u = 2 (x − 10); nodes at 10, 10.5, …, 12.
        let xs: Vec<f64> = (0..5).map(|i| 0.5 * i as f64).collect();
        LineMaps::try_new(
            10.0,
            0.5,
            vec![190.0, 200.0],
            vec![xs.clone(), xs.iter().map(|x| 2.0 * x).collect()],
        )
        .unwrap()
    }

    /// A trip of `n` samples (1 ms) from `x = 10 m` at `v0` km/h with the acceleration `a`
    /// (m/s²): the outputs of `c` at every sample, and whether the last played the ramp bands.
    fn ramp_trip(c: &mut ScheduledMaps, v0: f64, a: f64, n: usize) -> (Vec<f64>, bool) {
        let v0 = v0 / 3.6;
        let out = (0..n)
            .map(|k| {
                let t = k as f64 * 1e-3;
                c.step(&at(t, 10.0 + v0 * t + 0.5 * a * t * t))
            })
            .collect();
        (out, c.ramp_played())
    }

    #[test]
    fn ramp_bands_replace_the_constant_bands_on_a_ramp_only() {
        // Constant-speed bands 190 and 200 km/h: u = x − 10 and 2 (x − 10) over 10..210 m.
        let xs: Vec<f64> = (0..401).map(|i| 0.5 * i as f64).collect();
        let constant = LineMaps::try_new(
            10.0,
            0.5,
            vec![190.0, 200.0],
            vec![xs.clone(), xs.iter().map(|x| 2.0 * x).collect()],
        )
        .unwrap();
        // Rising ramp bands at a_L = 0.4 m/s², start speeds 190 and 200 km/h: 7 and 9 N m.
        let ramp = LineMaps::try_new(
            10.0,
            0.5,
            vec![190.0, 200.0],
            vec![vec![7.0; 401], vec![9.0; 401]],
        )
        .unwrap();
        let with = constant
            .clone()
            .with_ramps(RampBands::try_new(0.4, Some(ramp), None).unwrap())
            .unwrap();
        let p = averaged_params(3.0);
        let mut plain = ScheduledMaps::try_new(p, Arc::new(constant)).unwrap();
        let mut ramps = ScheduledMaps::try_new(p, Arc::new(with)).unwrap();
        // At constant speed, on a gentle ramp (a / a_L < ½) and on a falling one (no falling
        // bands) the ramp bands change nothing, to the bit.
        for a in [0.0, 0.15, -0.4] {
            plain.reset();
            ramps.reset();
            let (u0, _) = ramp_trip(&mut plain, 195.0, a, 2000);
            let (u1, played) = ramp_trip(&mut ramps, 195.0, a, 2000);
            assert!(!played, "a = {a}");
            assert!(
                u0.iter().zip(&u1).all(|(p, q)| p.to_bits() == q.to_bits()),
                "a = {a}"
            );
        }
        // A trip at a_L from 195 km/h plays the ramp bands' blend at its start speed all along:
        // (7 + 9) / 2 = 8 N m (the speeds measured over each sample make a_est and v_ref differ
        // from a_L and 195 km/h by O(Ts)).
        ramps.reset();
        let (u, played) = ramp_trip(&mut ramps, 195.0, 0.4, 3000);
        assert!(played);
        for (k, &v) in u.iter().enumerate().skip(200) {
            assert!((v - 8.0).abs() < 1e-3, "sample {k}: {v}");
        }
        // A ramp whose start speed lies outside the ramp bands plays the constant-speed bands.
        plain.reset();
        ramps.reset();
        let (u0, _) = ramp_trip(&mut plain, 180.0, 0.4, 2000);
        let (u1, played) = ramp_trip(&mut ramps, 180.0, 0.4, 2000);
        assert!(!played);
        assert!(u0.iter().zip(&u1).all(|(p, q)| p.to_bits() == q.to_bits()));
        // Before 5 m after the first measured sample: the constant-speed bands.
        ramps.reset();
        let (u, played) = ramp_trip(&mut ramps, 195.0, 0.4, 50);
        assert!(
            !played
                && (u[49] - 1.5 * (10.0 + 195.0 / 3.6 * 0.049 + 0.2 * 0.049 * 0.049 - 10.0)).abs()
                    < 0.1
        );
    }

    #[test]
    fn ramp_bands_must_share_the_grid() {
        let m = two_bands();
        let other = LineMaps::try_new(10.0, 0.25, vec![190.0], vec![vec![0.0; 9]]).unwrap();
        let e = m
            .clone()
            .with_ramps(RampBands::try_new(0.4, Some(other), None).unwrap())
            .unwrap_err()
            .to_string();
        assert!(e.contains("ramp bands"), "{e}");
        for a in [0.0, -1.0, f64::NAN] {
            let e = RampBands::try_new(a, Some(m.clone()), None)
                .unwrap_err()
                .to_string();
            assert!(e.contains("control.ilc.ramp_accel_m_s2"), "{e}");
        }
        assert!(RampBands::try_new(0.4, None, None).is_err());
    }

    #[test]
    fn weights_interpolate_hold_and_stop() {
        let m = two_bands();
        assert_eq!(m.weights(190.0), Some((0, 1.0, 1, 0.0)));
        let (a, wa, b, wb) = m.weights(192.5).unwrap();
        assert_eq!((a, b), (0, 1));
        assert!((wa - 0.75).abs() < 1e-15 && (wb - 0.25).abs() < 1e-15);
        // Held for half a spacing beyond the ends, nothing further out.
        assert_eq!(m.weights(185.0), Some((0, 1.0, 0, 0.0)));
        assert_eq!(m.weights(184.9), None);
        assert_eq!(m.weights(205.0), Some((1, 1.0, 1, 0.0)));
        assert_eq!(m.weights(205.1), None);
        assert_eq!(m.weights(f64::NAN), None);
    }

    #[test]
    fn torque_is_the_hand_computed_blend() {
        let m = two_bands();
        // At 11.25 m: band 190 gives 1.25, band 200 gives 2.5; at 195 km/h: 1.875.
        assert!((m.torque_at(195.0, 11.25) - 1.875).abs() < 1e-12);
        assert!((m.torque_at(200.0, 11.25) - 2.5).abs() < 1e-12);
        assert_eq!(m.torque_at(195.0, 9.9), 0.0);
        assert_eq!(m.torque_at(195.0, 12.1), 0.0);
        assert!((m.torque_at(190.0, 12.0) - 2.0).abs() < 1e-12);
        assert_eq!(m.torque_at(250.0, 11.0), 0.0);
    }

    #[test]
    fn mean_speed_schedule_follows_the_arrival_time() {
        // Speed 190 km/h for the first second, then 200 km/h: at t = 2 s the mean speed since
        // the start is 195 km/h, and the blend of the two bands is read (1.5 × (x − 10)).
        let mut m = two_bands();
        // Long maps so that the positions stay on them: u = (x − 10) and 2 (x − 10).
        let xs: Vec<f64> = (0..400).map(|i| 0.5 * i as f64).collect();
        m.maps = vec![xs.clone(), xs.iter().map(|x| 2.0 * x).collect()];
        let p = params(Schedule::MeanSpeed);
        let mut c = ScheduledMaps::try_new(p, Arc::new(m)).unwrap();
        let (v1, v2) = (190.0 / 3.6, 200.0 / 3.6);
        let mut out = 0.0;
        let mut x = 10.0;
        for k in 0..=2000 {
            let t = k as f64 * 1e-3;
            if k > 0 {
                x += if t <= 1.0 + 1e-12 { v1 } else { v2 } * 1e-3;
            }
            out = c.step(&at(t, x));
        }
        assert!(
            (out - 1.5 * (x - 10.0)).abs() < 1e-6,
            "{out} vs {}",
            1.5 * (x - 10.0)
        );
    }

    #[test]
    fn scheduled_maps_read_ahead_of_the_actuator_delay() {
        let m = Arc::new(two_bands());
        let p = ScheduledMapsParams {
            output_lead_s: 0.02,
            output_limit_nm: Some(2.0),
            ..params(Schedule::Speed)
        };
        let mut c = ScheduledMaps::try_new(p, m).unwrap();
        let v = 195.0 / 3.6;
        let inp = |x: f64| ControlInput {
            error_n: 5.0,
            time_s: 0.0,
            position_m: x,
        };
        // First sample: no speed yet, outside the bands: nothing.
        assert_eq!(c.step(&inp(10.0)), 0.0);
        // Second sample at x = 10 + v Ts: read at x + v τa, 195 km/h blend (1.5 × (x − 10)).
        let x = 10.0 + v * 1e-3;
        let expect = 1.5 * (x + v * 0.02 - 10.0);
        assert!((c.step(&inp(x)) - expect).abs() < 1e-9);
        // A jump of 1.9 m within one sample is a speed far outside the bands: nothing played.
        assert_eq!(c.step(&inp(x + 1.9)), 0.0);
        // Clamped to the limit: at 195 km/h and 11.05 m (no lead) the blend is 1.58 N m.
        let p = ScheduledMapsParams {
            output_limit_nm: Some(1.0),
            ..params(Schedule::Speed)
        };
        let mut c = ScheduledMaps::try_new(p, Arc::new(two_bands())).unwrap();
        c.step(&inp(11.0));
        assert_eq!(c.step(&inp(11.0 + v * 1e-3)), 1.0);
    }

    /// A free vibration of temporal frequency `f` started at `x0` at the start of a trip at
    /// `v_kmh`, as a map over positions (grid 0.1 m from `x0`): `cos(2π f (x − x0) / v)`.
    fn start_locked(f: f64, v_kmh: f64, nodes: usize) -> Vec<f64> {
        let v = v_kmh / 3.6;
        (0..nodes)
            .map(|i| (2.0 * std::f64::consts::PI * f * (i as f64 * 0.1) / v).cos())
            .collect()
    }

    /// Two bands of [`start_locked`] maps of `f` Hz, learned at the two speeds (km/h).
    fn start_locked_bands(f: f64, speeds_kmh: [f64; 2], nodes: usize) -> LineMaps {
        let maps = speeds_kmh.map(|v| start_locked(f, v, nodes)).to_vec();
        LineMaps::try_new(0.0, 0.1, speeds_kmh.to_vec(), maps).unwrap()
    }

    #[test]
    fn phase_blend_keeps_amplitude_where_the_linear_blend_loses_it() {
        // 5 Hz learned at 199.375 and 200.625 km/h; 340 m after the start the two maps differ
        // in phase by 2π f x (1/v1 − 1/v2) = 1.20 rad. The blend at t = ½ has the phase
        // 2π f x (½/v1 + ½/v2) and amplitude 1 (hand computed); the linear blend has the
        // amplitude cos(0.60) = 0.825 there.
        let (f, v1, v2, n) = (5.0, 199.375, 200.625, 4000);
        let (a, b) = (start_locked(f, v1, n), start_locked(f, v2, n));
        let mid = phase_blend(&a, &b, 0.5);
        let (mut worst_phase, mut worst_linear) = (0.0f64, 0.0f64);
        // Away from the maps' ends (the first and last window).
        for i in 600..3400 {
            let x = i as f64 * 0.1;
            let expect =
                (2.0 * std::f64::consts::PI * f * x * (0.5 / (v1 / 3.6) + 0.5 / (v2 / 3.6))).cos();
            worst_phase = worst_phase.max((mid[i] - expect).abs());
            worst_linear = worst_linear.max((0.5 * (a[i] + b[i]) - expect).abs());
        }
        assert!(worst_phase < 0.02, "phase blend error {worst_phase}");
        assert!(worst_linear > 0.15, "linear blend error {worst_linear}");
        // The ends of the blend are the bands' maps.
        for (t, m) in [(0.0, &a), (1.0, &b)] {
            let e = phase_blend(&a, &b, t);
            assert!(e.iter().zip(m).all(|(x, y)| (x - y).abs() < 1e-9));
        }
    }

    #[test]
    fn phase_blends_give_each_blends_bits() {
        // Two maps of different frequency content and length not a multiple of the hop: the
        // blends computed together are those of separate calls, bit for bit.
        let n = 1500;
        let a: Vec<f64> = (0..n).map(|i| (0.013 * i as f64).sin() + 0.1).collect();
        let b: Vec<f64> = (0..n)
            .map(|i| 0.7 * (0.021 * i as f64 + 0.4).cos() - 0.05 * (0.3 * i as f64).sin())
            .collect();
        let ts = [0.125, 0.5, 0.875, 0.0, 1.0];
        let together = phase_blends(&a, &b, &ts);
        assert_eq!(together.len(), ts.len());
        for (&t, got) in ts.iter().zip(&together) {
            let alone = phase_blend(&a, &b, t);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(got), bits(&alone), "t = {t}");
        }
        // Not all the same blend (a test of the bits above that could not tell them apart
        // would prove nothing).
        assert_ne!(together[0], together[2]);
    }

    #[test]
    fn scheduled_phase_blend_plays_the_bands_and_the_blends() {
        let (f, n) = (5.0, 4000);
        let maps = start_locked_bands(f, [199.375, 200.625], n);
        let pb = PhaseBlend::new(&maps);
        // At a band's speed: its map; at t = ½: the precomputed blend j = 4 of 8.
        assert_eq!(pb.torque_at(&maps, 199.375, 123.4), maps.map_at(0, 123.4));
        let mid = phase_blend(maps.map(0), maps.map(1), 0.5);
        assert!((pb.torque_at(&maps, 200.0, 250.0) - mid[2500]).abs() < 1e-12);
        // Outside the covered speeds: nothing.
        assert_eq!(pb.torque_at(&maps, 150.0, 250.0), 0.0);
    }

    #[test]
    fn time_locked_part_is_played_by_the_time_since_the_start() {
        // A 17 Hz vibration started at the trip's start, learned at 190 and 210 km/h: played at
        // 200 km/h by the time since the start it is cos(2π f t) at every t (a band wide enough
        // that the leakage of the maps' finite length stays inside it; a position-indexed
        // blend of the two maps would lose it within a second).
        let (f, n) = (17.0, 6000);
        let maps = start_locked_bands(f, [190.0, 210.0], n);
        let tl = TimeLocked::split(&maps, (12.0, 22.0)).unwrap();
        let v = 200.0 / 3.6;
        let mut worst = 0.0f64;
        let mut worst_linear = 0.0f64;
        for k in 200..1000 {
            let t = k as f64 * 0.01;
            let x = v * t;
            let expect = (2.0 * std::f64::consts::PI * f * t).cos();
            worst = worst.max((tl.torque_at(200.0, x, 0.0, t) - expect).abs());
            worst_linear = worst_linear.max((maps.torque_at(200.0, x) - expect).abs());
        }
        assert!(worst < 0.02, "time-locked error {worst}");
        assert!(worst_linear > 0.5, "{worst_linear}");
        // The weight of the band: 1 inside, ½ half-way down an edge, 0 beyond.
        assert_eq!(time_locked_weight((16.0, 18.0), 17.0), 1.0);
        assert!((time_locked_weight((16.0, 18.0), 15.75) - 0.5).abs() < 1e-12);
        assert_eq!(time_locked_weight((16.0, 18.0), -18.6), 0.0);
    }

    /// Constant maps 1 N m (190 km/h) and 3 N m (200 km/h) over 0–500 m: the linear blend
    /// reveals the scheduling speed, `u = 1 + 2 (v̄ − 190) / 10` (v̄ in km/h).
    fn constant_bands() -> LineMaps {
        LineMaps::try_new(
            0.0,
            1.0,
            vec![190.0, 200.0],
            vec![vec![1.0; 501], vec![3.0; 501]],
        )
        .unwrap()
    }

    fn averaged_params(tau: f64) -> ScheduledMapsParams {
        ScheduledMapsParams {
            average_time_s: tau,
            ..params(Schedule::AveragedSpeed)
        }
    }

    #[test]
    fn averaged_speed_of_a_ramp_lags_by_the_hand_computed_amount() {
        // A ramp from 190 to 200 km/h in 2 s sampled at 1 ms: the speed measured at sample
        // k >= 1 is v_k = v1 + c (k − 1), c = 5 km/h/s · 1 ms. The exponential average from v1,
        // v̄_k = v̄_{k−1} + α (v_k − v̄_{k−1}), lags by e_k = v_k − v̄_k = (1 − α)(e_{k−1} + c),
        // e_1 = 0: e_k = e* (1 − (1 − α)^(k−1)), e* = (1 − α) c / α (→ c τ/Ts − c/2: 2.4975 km/h
        // for τ = 0.5 s once the start has faded).
        let tau: f64 = 0.5;
        let ts: f64 = 1e-3;
        let alpha = 1.0 - (-ts / tau).exp();
        let (v1, c) = (190.0 / 3.6, 5.0 / 3.6 * ts);
        let e_star = (1.0 - alpha) * c / alpha;
        assert!((e_star * 3.6 - 2.4975).abs() < 1e-3, "{}", e_star * 3.6);
        let mut m =
            ScheduledMaps::try_new(averaged_params(tau), Arc::new(constant_bands())).unwrap();
        drive_ramp(&mut m, (tau, ts), (v1, c), |m, r| {
            let (k, want, u) = (r.k, r.avg, r.u);
            assert!(
                (m.scheduling_speed() - want).abs() < 1e-8,
                "k {k}: {} vs {want}",
                m.scheduling_speed()
            );
            // The blend weights at that history: t = (v̄ − 190) / 10 km/h.
            let t = (want * 3.6 - 190.0) / 10.0;
            assert!((u - (1.0 + 2.0 * t)).abs() < 1e-6, "k {k}: {u}");
        });
        // At 2 s (k = 2000): v = 190 + 5 · 1.999 = 199.995 km/h, and
        // v̄ = v − e* (1 − (1 − α)^1999) = 199.995 − 2.4975 · (1 − e^(−3.998)) ≈ 197.543 km/h.
        assert!((m.scheduling_speed() * 3.6 - 197.543).abs() < 2e-3);
        // A reset starts the average afresh.
        m.reset();
        m.step(&at(0.0, 100.0));
        m.step(&at(ts, 100.0 + 195.0 / 3.6 * ts));
        assert!((m.scheduling_speed() * 3.6 - 195.0).abs() < 1e-9);
    }

    #[test]
    fn averaged_speed_is_the_speed_when_constant_and_its_time_constant_is_checked() {
        let mut a =
            ScheduledMaps::try_new(averaged_params(1.7), Arc::new(constant_bands())).unwrap();
        let v = 196.0 / 3.6;
        for k in 0..=3000usize {
            let u = a.step(&at(k as f64 * 1e-3, 50.0 + v * k as f64 * 1e-3));
            if k > 0 {
                assert!((a.scheduling_speed() - v).abs() < 1e-9);
                assert!((u - 2.2).abs() < 1e-9, "{u}");
            }
        }
        for tau in [0.0, -1.0, f64::NAN, 1001.0] {
            let e = ScheduledMaps::try_new(averaged_params(tau), Arc::new(constant_bands()))
                .unwrap_err()
                .to_string();
            assert!(e.contains("control.ilc.speed_average_s"), "{e}");
        }
    }

    #[test]
    fn averaged_band_is_blended_at_the_averaged_speed_and_the_rest_at_the_speed() {
        // Two bands (190, 200 km/h) of 0–400 m at 0.1 m: a slow part (0.5 Hz at the band's
        // speed) and a 17 Hz part of its own amplitude per band. With `averaged_hz` [16, 19] the
        // 17 Hz part is blended at the exponential average of the speed (τ = 0.5 s), the rest at
        // the speed at the moment (linear blend): the output is the split's parts read at the two
        // speeds, the average following the ramp's closed form (see the ramp test above).
        let (n, g) = (4001usize, 0.1);
        let band = |kmh: f64, a: f64| -> Vec<f64> {
            let v = kmh / 3.6;
            (0..n)
                .map(|i| {
                    let x = i as f64 * g;
                    (2.0 * std::f64::consts::PI * 0.5 * x / v).sin()
                        + a * (2.0 * std::f64::consts::PI * 17.0 * x / v).cos()
                })
                .collect()
        };
        let maps = LineMaps::try_new(
            0.0,
            g,
            vec![190.0, 200.0],
            vec![band(190.0, 1.0), band(200.0, 3.0)],
        )
        .unwrap();
        let split = TimeLocked::split(&maps, (16.0, 19.0)).unwrap();
        let mut p = averaged_params(0.5);
        p.schedule = Schedule::Speed;
        p.averaged_hz = Some((16.0, 19.0));
        let mut c = ScheduledMaps::try_new(p, Arc::new(maps.clone())).unwrap();
        let ts: f64 = 1e-3;
        let mut band_seen = 0.0f64;
        drive_ramp(&mut c, (0.5, ts), (190.5 / 3.6, 4.0 / 3.6 * ts), |_, r| {
            let (k, x, u) = (r.k, r.x, r.u);
            let want =
                split.position.torque_at(r.v * 3.6, x) + split.time.torque_at(r.avg * 3.6, x);
            assert!((u - want).abs() < 1e-6, "k {k}: {u} vs {want}");
            band_seen = band_seen.max(split.time.torque_at(r.avg * 3.6, x).abs());
        });
        // The split carries the 17 Hz part (amplitude 1–3 N m), and the parts add up to the maps.
        assert!(band_seen > 0.9, "{band_seen}");
        for xm in [150.0, 170.05, 190.0] {
            for kmh in [190.0, 194.0, 200.0] {
                let sum = split.position.torque_at(kmh, xm) + split.time.torque_at(kmh, xm);
                assert!((sum - maps.torque_at(kmh, xm)).abs() < 1e-9);
            }
        }
        // Not with a time-locked band.
        p.time_locked_hz = Some((16.0, 19.0));
        let e = ScheduledMaps::try_new(p, Arc::new(maps))
            .unwrap_err()
            .to_string();
        assert!(e.contains("control.ilc.averaged_band_hz"), "{e}");
    }

    #[test]
    fn speed_trim_finds_the_speed_whose_maps_explain_the_measured_force() {
        // Bands at 197.5 and 202.5 km/h cancel a 2 Hz vibration started at the trip's start,
        // U_k = −cos(2π f (x − x0)/v_k); with a flat unit response (R_k = U_k) and no delays
        // the measured error is e = d + u. The trip runs at 198 km/h on a line whose vibration
        // is that of 200 km/h, d = cos(2π f (x − x0)/v_200): the trim must find 200/198.
        // (the bands differ by at most 1.25 rad over the trip: the phase blend holds).
        let (f, n) = (2.0, 8000);
        let neg = |v: f64| {
            start_locked(f, v, n)
                .iter()
                .map(|u| -u)
                .collect::<Vec<f64>>()
        };
        let maps = Arc::new(
            LineMaps::try_new(0.0, 0.1, vec![197.5, 202.5], vec![neg(197.5), neg(202.5)]).unwrap(),
        );
        let flat = [crate::repetitive::ResponsePoint {
            freq_hz: 0.0,
            gain_n_per_nm: 1.0,
            phase_deg: 0.0,
        }];
        let p = ScheduledMapsParams {
            interpolation: Interpolation::Phase,
            ..params(Schedule::MeanSpeed)
        };
        let trim = SpeedTrimParams {
            range: 0.02,
            step: 1e-3,
            record_from_s: 0.2,
            first_s: 0.5,
            every_s: 0.25,
            sensor_lag_s: 0.0,
            min_gain: 0.1,
            cost_cutoff_hz: f64::INFINITY,
            max_speed_change: f64::INFINITY,
        };
        let mut c = ScheduledMaps::try_new_with_trim(p, maps, &flat, trim).unwrap();
        let (v, vd) = (198.0 / 3.6, 200.0 / 3.6);
        // 4 s at `v` on a line whose vibration is that of `v_line`: e = d + u.
        let constant_speed_trip = |c: &mut ScheduledMaps, v_line: f64| {
            let mut u = 0.0;
            for k in 0..4000 {
                let t = k as f64 * 1e-3;
                let x = v * t;
                let d = (2.0 * std::f64::consts::PI * f * x / v_line).cos();
                u = c.step(&ControlInput {
                    error_n: d + u,
                    time_s: t,
                    position_m: x,
                });
            }
        };
        constant_speed_trip(&mut c, vd);
        let want = 200.0 / 198.0;
        assert!(
            (c.speed_trim() - want).abs() <= 1.5e-3,
            "{} vs {want}",
            c.speed_trim()
        );
        // Without a mismatch it stays at 1.
        let maps = Arc::new(
            LineMaps::try_new(0.0, 0.1, vec![197.5, 202.5], vec![neg(197.5), neg(202.5)]).unwrap(),
        );
        let mut c = ScheduledMaps::try_new_with_trim(p, maps, &flat, trim).unwrap();
        constant_speed_trip(&mut c, v);
        assert!((c.speed_trim() - 1.0).abs() <= 1.5e-3, "{}", c.speed_trim());

        // With the trim limited to trips whose speeds span at most 1.25 km/h: at constant
        // speed it finds 200/198 as before; once the speed has risen by 1.3 km/h (at 3 s, after
        // it found the factor) it is exactly 1 for the rest of the trip, and a reset re-arms it.
        let limited = SpeedTrimParams {
            max_speed_change: 1.25 / 3.6,
            ..trim
        };
        let maps = Arc::new(
            LineMaps::try_new(0.0, 0.1, vec![197.5, 202.5], vec![neg(197.5), neg(202.5)]).unwrap(),
        );
        let mut c = ScheduledMaps::try_new_with_trim(p, maps, &flat, limited).unwrap();
        let run = |c: &mut ScheduledMaps, jump_at: usize, until: usize| {
            let (mut u, mut x) = (0.0, 0.0);
            for k in 0..until {
                let t = k as f64 * 1e-3;
                if k > 0 {
                    x += if k >= jump_at { (198.0 + 1.3) / 3.6 } else { v } * 1e-3;
                }
                let d = (2.0 * std::f64::consts::PI * f * x / vd).cos();
                u = c.step(&ControlInput {
                    error_n: d + u,
                    time_s: t,
                    position_m: x,
                });
            }
        };
        run(&mut c, usize::MAX, 3000);
        assert!(
            (c.speed_trim() - want).abs() <= 1.5e-3,
            "{}",
            c.speed_trim()
        );
        c.reset();
        run(&mut c, 3000, 4000);
        assert_eq!(c.speed_trim(), 1.0);
        c.reset();
        run(&mut c, usize::MAX, 3000);
        assert!(
            (c.speed_trim() - want).abs() <= 1.5e-3,
            "{}",
            c.speed_trim()
        );
        let bad = SpeedTrimParams {
            max_speed_change: 0.0,
            ..trim
        };
        let maps = Arc::new(
            LineMaps::try_new(0.0, 0.1, vec![197.5, 202.5], vec![neg(197.5), neg(202.5)]).unwrap(),
        );
        let e = ScheduledMaps::try_new_with_trim(p, maps, &flat, bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains("control.ilc.speed_trim_max_change_kmh"), "{e}");
        // More than 1 001 candidates is refused (each is evaluated at every estimate).
        let fine = SpeedTrimParams {
            step: trim.range / 501.0,
            ..trim
        };
        let e = fine.validate().unwrap_err().to_string();
        assert!(e.contains("control.ilc.speed_trim_step_pct"), "{e}");
        assert!(SpeedTrimParams {
            step: trim.range / 500.0,
            ..trim
        }
        .validate()
        .is_ok());
    }
}
