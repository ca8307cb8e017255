//! EN 50317/50318 contact-force statistics over a position window.
//!
//! Current-collection quality is judged on the contact force low-passed at 20 Hz (6th-order
//! Butterworth by default, [`pcs_control::filter::Butterworth`]): its mean `Fm`, its standard
//! deviation `σ`, the statistical extremes `Fm ± 3σ` and the actual extremes, plus the percentage
//! of loss of contact on the raw force. The paper's "standard deviation of the dynamic contact
//! force" (Figs. 8, 11, 14; Tables 2–4) is [`ContactStats::std_n`], the 20 Hz one.
//!
//! The filter runs over the whole record, so its start transient falls in the skipped run-in and
//! not in the window; the statistics are then taken over the samples whose position lies in the
//! half-open window `[start, end)` m. See `docs/statistics.md`.

use pcs_control::filter::Butterworth;
use pcs_control::ControlError;

/// How the force is filtered before the statistics (the `[stats]` filter settings).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ForceFilter {
    /// Low-pass cut-off frequency, Hz (EN 50317/50318: 20 Hz).
    pub cutoff_hz: f64,
    /// Butterworth order, 1..=12 (default 6).
    pub order: usize,
    /// Forward-backward (zero-phase) filtering instead of the default causal single pass.
    pub zero_phase: bool,
}

impl Default for ForceFilter {
    fn default() -> Self {
        Self {
            cutoff_hz: 20.0,
            order: 6,
            zero_phase: false,
        }
    }
}

/// Contact-force statistics over one window. Standard deviations are population values
/// (divide by the number of samples `n`, not `n − 1`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ContactStats {
    /// Mean `Fm` of the low-pass force over the window, N.
    pub mean_n: f64,
    /// Mean of the raw force over the window, N (equals `mean_n` up to the filter's edge effects).
    pub mean_raw_n: f64,
    /// Standard deviation `σ` of the low-pass (20 Hz) force, N: the headline figure.
    pub std_n: f64,
    /// Standard deviation of the raw (unfiltered) force, N.
    pub std_raw_n: f64,
    /// Statistical maximum `Fm + 3σ` (low-pass σ), N.
    pub stat_max_n: f64,
    /// Statistical minimum `Fm − 3σ` (low-pass σ), N.
    pub stat_min_n: f64,
    /// Actual maximum of the low-pass force in the window, N.
    pub max_n: f64,
    /// Actual minimum of the low-pass force in the window, N.
    pub min_n: f64,
    /// Actual maximum of the raw force in the window, N.
    pub max_raw_n: f64,
    /// Actual minimum of the raw force in the window, N.
    pub min_raw_n: f64,
    /// Percentage of the window's samples with raw force `<= 0` (loss of contact), %. With a
    /// uniform time step this is the percentage of time.
    pub contact_loss_pct: f64,
    /// Number of samples in the window.
    pub samples: usize,
    /// Start of the requested window (inclusive), m.
    pub window_start_m: f64,
    /// End of the requested window (exclusive), m.
    pub window_end_m: f64,
}

impl ContactStats {
    /// Statistics of a run that has none (it stopped before the end): every figure NaN, no
    /// samples, the requested window kept.
    pub fn undefined(window: (f64, f64)) -> ContactStats {
        let n = f64::NAN;
        ContactStats {
            mean_n: n,
            mean_raw_n: n,
            std_n: n,
            std_raw_n: n,
            stat_max_n: n,
            stat_min_n: n,
            max_n: n,
            min_n: n,
            max_raw_n: n,
            min_raw_n: n,
            contact_loss_pct: n,
            samples: 0,
            window_start_m: window.0,
            window_end_m: window.1,
        }
    }
}

/// Errors of [`contact_stats`]; each names the setting or data at fault, the value and what is valid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StatsError {
    /// No sample's position lies in the window.
    #[error(
        "stats.skip_start_spans/stats.skip_end_spans: the statistics window [{start_m}, {end_m}) m \
         contains no sample (the record covers positions {record_min_m} m to {record_max_m} m); \
         skip fewer spans or run a longer line so that the window overlaps the record"
    )]
    EmptyWindow {
        /// Window start, m.
        start_m: f64,
        /// Window end, m.
        end_m: f64,
        /// Smallest position in the record, m (NaN for an empty record).
        record_min_m: f64,
        /// Largest position in the record, m (NaN for an empty record).
        record_max_m: f64,
    },
    /// The force and position records differ in length.
    #[error(
        "position_m has {position_len} samples but force_n has {force_len}: \
         the two records must have the same length"
    )]
    LengthMismatch {
        /// Number of force samples.
        force_len: usize,
        /// Number of position samples.
        position_len: usize,
    },
    /// A sample is NaN or infinite.
    #[error("{name}[{index}] = {value} is not finite: every sample must be a finite number")]
    NonFinite {
        /// Which record (`force_n` or `position_m`).
        name: &'static str,
        /// Sample index.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// The filter settings (order, cut-off, sample rate) are invalid.
    #[error(transparent)]
    Filter(#[from] ControlError),
}

impl ForceFilter {
    /// Designs this configuration's filter for `sample_rate_hz` (Hz); errors name
    /// `stats.filter_order`, `stats.cutoff_hz` or `stats.sample_rate_hz`.
    pub fn filter(&self, sample_rate_hz: f64) -> Result<Butterworth, StatsError> {
        Ok(Butterworth::try_new(
            self.order,
            self.cutoff_hz,
            sample_rate_hz,
        )?)
    }
}

/// Low-passes a whole force record (N) as `cfg` says: a causal single pass from the steady state
/// of the first sample, or forward-backward (zero phase). Returns the filtered force, N.
pub fn filter_force(
    force_n: &[f64],
    sample_rate_hz: f64,
    cfg: &ForceFilter,
) -> Result<Vec<f64>, StatsError> {
    check_finite("force_n", force_n)?;
    let f = cfg.filter(sample_rate_hz)?;
    Ok(if cfg.zero_phase {
        f.apply_zero_phase(force_n)
    } else {
        f.apply(force_n)
    })
}

/// EN 50317/50318 statistics of a contact-force record.
///
/// `force_n` is the raw contact force (N) sampled uniformly at `sample_rate_hz` (Hz) and
/// `position_m` the pantograph position (m) at each sample. The force is low-passed over the whole
/// record (see [`filter_force`]); the statistics are taken over the samples with
/// `window.0 <= position < window.1` (m).
pub fn contact_stats(
    force_n: &[f64],
    position_m: &[f64],
    sample_rate_hz: f64,
    window: (f64, f64),
    cfg: &ForceFilter,
) -> Result<ContactStats, StatsError> {
    check_lengths(force_n, position_m)?;
    let filtered = filter_force(force_n, sample_rate_hz, cfg)?;
    contact_stats_filtered(force_n, &filtered, position_m, window)
}

/// As [`contact_stats`], for a caller that already holds the filtered force (N), e.g. to write it
/// to a trace as well.
pub fn contact_stats_filtered(
    force_n: &[f64],
    filtered_n: &[f64],
    position_m: &[f64],
    window: (f64, f64),
) -> Result<ContactStats, StatsError> {
    check_lengths(force_n, position_m)?;
    check_lengths(filtered_n, position_m)?;
    check_finite("force_n", force_n)?;
    check_finite("force_n (filtered)", filtered_n)?;
    check_finite("position_m", position_m)?;
    let (a, b) = window;
    let (mut raw, mut lp) = (Vec::new(), Vec::new());
    for ((&p, &f), &g) in position_m.iter().zip(force_n).zip(filtered_n) {
        if p >= a && p < b {
            raw.push(f);
            lp.push(g);
        }
    }
    let (Some((mean_n, std_n)), Some((mean_raw_n, std_raw_n))) = (mean_std(&lp), mean_std(&raw))
    else {
        let (lo, hi) = min_max(position_m).unwrap_or((f64::NAN, f64::NAN));
        return Err(StatsError::EmptyWindow {
            start_m: a,
            end_m: b,
            record_min_m: lo,
            record_max_m: hi,
        });
    };
    // Both vectors are non-empty here.
    let (min_n, max_n) = min_max(&lp).unwrap_or((f64::NAN, f64::NAN));
    let (min_raw_n, max_raw_n) = min_max(&raw).unwrap_or((f64::NAN, f64::NAN));
    let lost = raw.iter().filter(|&&f| f <= 0.0).count();
    Ok(ContactStats {
        mean_n,
        mean_raw_n,
        std_n,
        std_raw_n,
        stat_max_n: mean_n + 3.0 * std_n,
        stat_min_n: mean_n - 3.0 * std_n,
        max_n,
        min_n,
        max_raw_n,
        min_raw_n,
        contact_loss_pct: 100.0 * lost as f64 / raw.len() as f64,
        samples: raw.len(),
        window_start_m: a,
        window_end_m: b,
    })
}

/// The contact force over one span of the line (from support `span` to `span + 1`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpanStats {
    /// Index of the span's first support (0 at the start of the line).
    pub span: usize,
    /// Position of that support, m.
    pub start_m: f64,
    /// Span length, m.
    pub length_m: f64,
    /// Whether the whole span lies inside the statistics window.
    pub in_window: bool,
    /// Time steps with the pantograph in the span (0: it never ran there; the statistics are
    /// then NaN).
    pub samples: usize,
    /// Mean of the low-passed force over the span, N.
    pub mean_n: f64,
    /// σ of the low-passed force over the span, N.
    pub std_n: f64,
    /// Largest low-passed force over the span, N.
    pub max_n: f64,
    /// Smallest low-passed force over the span, N.
    pub min_n: f64,
    /// Dynamic uplift of the wire at the span's first support as the pantograph passes it, mm
    /// (NaN without a full trace, or where the pantograph did not pass).
    pub uplift_mm: f64,
}

/// [`SpanStats`] of every span between the supports at `supports` (m, ascending) from the
/// low-passed force `filtered_n` at positions `position_m` (ascending: the pantograph moves
/// forward). The same filtered force as the window's statistics; the uplift is left NaN.
pub fn span_stats(
    supports: &[f64],
    position_m: &[f64],
    filtered_n: &[f64],
    window: (f64, f64),
) -> Vec<SpanStats> {
    let n = supports.len().saturating_sub(1);
    let mut out = Vec::with_capacity(n);
    let len = position_m.len().min(filtered_n.len());
    let mut i = 0;
    for k in 0..n {
        let (a, b) = (supports[k], supports[k + 1]);
        // Samples at a ≤ x < b (the last span also holds x = b).
        while i < len && position_m[i] < a {
            i += 1;
        }
        let j0 = i;
        while i < len && (position_m[i] < b || (k + 1 == n && position_m[i] <= b)) {
            i += 1;
        }
        let f = &filtered_n[j0..i];
        let (mean_n, std_n) = mean_std(f).unwrap_or((f64::NAN, f64::NAN));
        let (min_n, max_n) = min_max(f).unwrap_or((f64::NAN, f64::NAN));
        let tol = 1e-9 * b.abs().max(1.0);
        out.push(SpanStats {
            span: k,
            start_m: a,
            length_m: b - a,
            in_window: a >= window.0 - tol && b <= window.1 + tol,
            samples: f.len(),
            mean_n,
            std_n,
            max_n,
            min_n,
            uplift_mm: f64::NAN,
        });
    }
    out
}

/// The dynamic wire height at each support `x_k` as the pantograph passes it, mm: `dynamic`
/// (the wire's height less its static height, m) at positions `position_m` (ascending),
/// linear between the two samples around `x_k`; NaN where no sample lies on both sides.
pub fn passing_uplift_mm(supports: &[f64], position_m: &[f64], dynamic_m: &[f64]) -> Vec<f64> {
    let len = position_m.len().min(dynamic_m.len());
    supports
        .iter()
        .map(|&x| {
            let i = position_m[..len].partition_point(|&p| p < x);
            if i == 0 || i >= len {
                return if i < len && position_m[i] == x {
                    dynamic_m[i] * 1e3
                } else {
                    f64::NAN
                };
            }
            let (x0, x1) = (position_m[i - 1], position_m[i]);
            let t = if x1 > x0 { (x - x0) / (x1 - x0) } else { 1.0 };
            (dynamic_m[i - 1] + t * (dynamic_m[i] - dynamic_m[i - 1])) * 1e3
        })
        .collect()
}

/// Mean and population standard deviation (divide by `n`) by the corrected two-pass algorithm:
/// a first mean `m`, then the deviations `d = x − m`; the mean is refined to `m + Σd/n` (this
/// removes the rounding of the first sum, so a constant record gives its value exactly) and the
/// variance is `(Σd² − (Σd)²/n)/n`, accurate for a large mean and a small spread (a 100 N force
/// with a 0.01 N ripple). `None` for an empty slice.
pub fn mean_std(xs: &[f64]) -> Option<(f64, f64)> {
    if xs.is_empty() {
        return None;
    }
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let (mut s1, mut s2) = (0.0, 0.0);
    for &x in xs {
        let d = x - mean;
        s1 += d;
        s2 += d * d;
    }
    let var = ((s2 - s1 * s1 / n) / n).max(0.0);
    Some((mean + s1 / n, var.sqrt()))
}

/// Largest absolute value (0 for an empty slice; NaN samples are ignored).
pub fn max_abs(xs: &[f64]) -> f64 {
    xs.iter().fold(0.0, |m: f64, &x| m.max(x.abs()))
}

/// Smallest and largest value, `None` for an empty slice.
pub fn min_max(xs: &[f64]) -> Option<(f64, f64)> {
    let first = *xs.first()?;
    Some(
        xs.iter()
            .fold((first, first), |(lo, hi), &x| (lo.min(x), hi.max(x))),
    )
}

fn check_lengths(force_n: &[f64], position_m: &[f64]) -> Result<(), StatsError> {
    if force_n.len() != position_m.len() {
        return Err(StatsError::LengthMismatch {
            force_len: force_n.len(),
            position_len: position_m.len(),
        });
    }
    Ok(())
}

fn check_finite(name: &'static str, xs: &[f64]) -> Result<(), StatsError> {
    match xs.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(StatsError::NonFinite {
            name,
            index,
            value: xs[index],
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn span_stats_split_the_record_at_the_supports() {
        let supports = [0.0, 2.0, 5.0, 6.0];
        let pos: Vec<f64> = (0..=12).map(|k| k as f64 * 0.5).collect();
        let f: Vec<f64> = pos
            .iter()
            .map(|&x| if x < 2.0 { 10.0 } else { x })
            .collect();
        let s = span_stats(&supports, &pos, &f, (2.0, 6.0));
        assert_eq!(s.len(), 3);
        assert_eq!(s[0].samples, 4);
        assert_eq!((s[0].mean_n, s[0].std_n), (10.0, 0.0));
        assert!(!s[0].in_window && s[1].in_window && s[2].in_window);
        // Span 1 holds x = 2, 2.5, …, 4.5: mean 3.25, σ of six equally spaced values.
        assert_eq!(s[1].samples, 6);
        assert!((s[1].mean_n - 3.25).abs() < 1e-12);
        let sd = (((0..6)
            .map(|i| (2.0 + 0.5 * i as f64 - 3.25).powi(2))
            .sum::<f64>())
            / 6.0)
            .sqrt();
        assert!((s[1].std_n - sd).abs() < 1e-12);
        assert_eq!((s[1].min_n, s[1].max_n), (2.0, 4.5));
        // The last span holds its end point.
        assert_eq!(s[2].samples, 3);
        // An uncovered span has no statistics.
        let s = span_stats(&[0.0, 1.0, 10.0], &pos[4..], &f[4..], (0.0, 10.0));
        assert_eq!(s[0].samples, 0);
        assert!(s[0].std_n.is_nan());
        let u = passing_uplift_mm(&[0.0, 1.25, 7.0], &pos, &pos);
        assert!(u[0] == 0.0 && (u[1] - 1250.0).abs() < 1e-9 && u[2].is_nan());
    }
    use std::f64::consts::PI;

    const FS: f64 = 10_000.0;
    /// Train speed of the synthetic records, m/s (180 km/h).
    const V: f64 = 50.0;

    /// `n` samples of `f(t)` with positions `V t`.
    fn record(n: usize, f: impl Fn(f64) -> f64) -> (Vec<f64>, Vec<f64>) {
        let t = |i: usize| i as f64 / FS;
        (
            (0..n).map(|i| f(t(i))).collect(),
            (0..n).map(|i| V * t(i)).collect(),
        )
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn constant_force_has_zero_sigma_and_exact_mean() {
        let (force, pos) = record(30_000, |_| 108.8);
        let cfg = ForceFilter::default();
        for zero_phase in [false, true] {
            let cfg = ForceFilter { zero_phase, ..cfg };
            let s = contact_stats(&force, &pos, FS, (20.0, 130.0), &cfg).unwrap();
            assert!(close(s.mean_n, 108.8, 1e-10), "{s:?}");
            assert!(close(s.mean_raw_n, 108.8, 1e-12), "{s:?}");
            assert!(s.std_n < 1e-10 && s.std_raw_n < 1e-12, "{s:?}");
            assert!(close(s.max_n, 108.8, 1e-10) && close(s.min_n, 108.8, 1e-10));
            assert!(close(s.stat_max_n, 108.8, 1e-9) && close(s.stat_min_n, 108.8, 1e-9));
            assert_eq!(s.contact_loss_pct, 0.0);
            // Positions 20 m ..< 130 m at 5 mm per sample: 22 000 samples.
            assert_eq!(s.samples, 22_000);
        }
    }

    #[test]
    fn two_hz_sine_has_sigma_a_over_root_two() {
        let (a, f0) = (20.0, 2.0);
        let (force, pos) = record(60_000, |t| 100.0 + a * (2.0 * PI * f0 * t).sin());
        // [50, 250) m = [1, 5) s: eight whole periods, 1 s after the start (32 time constants).
        let cfg = ForceFilter::default();
        let s = contact_stats(&force, &pos, FS, (50.0, 250.0), &cfg).unwrap();
        let g = Butterworth::try_new(6, 20.0, FS).unwrap().gain_at(f0);
        // Analog: 1/√(1 + 0.1¹²) = 1 − 5e-13; the 20 Hz filter passes 2 Hz untouched.
        assert!(close(g, 1.0, 1e-9), "{g}");
        let sigma = a * g / 2f64.sqrt();
        assert!(close(s.std_n, sigma, 1e-6), "{} vs {sigma}", s.std_n);
        assert!(close(s.std_raw_n, a / 2f64.sqrt(), 1e-9), "{}", s.std_raw_n);
        assert!(close(s.mean_n, 100.0, 1e-6) && close(s.mean_raw_n, 100.0, 1e-9));
        assert!(close(s.stat_max_n, 100.0 + 3.0 * sigma, 1e-5));
        assert!(close(s.stat_min_n, 100.0 - 3.0 * sigma, 1e-5));
        // Peaks at t = 1/8 + k/2 s are sampled exactly; the filter delays but keeps them.
        assert!(close(s.max_raw_n, 120.0, 1e-9) && close(s.min_raw_n, 80.0, 1e-9));
        assert!(
            close(s.max_n, 120.0, 1e-3) && close(s.min_n, 80.0, 1e-3),
            "{s:?}"
        );
        assert_eq!(s.samples, 40_000);
        // Zero phase: gain |H|², same σ to 1e-6.
        let zp = ForceFilter {
            zero_phase: true,
            ..cfg
        };
        let s = contact_stats(&force, &pos, FS, (50.0, 250.0), &zp).unwrap();
        assert!(close(s.std_n, a * g * g / 2f64.sqrt(), 1e-6), "{}", s.std_n);
    }

    #[test]
    fn two_hundred_hz_sine_is_removed_from_filtered_sigma_only() {
        let a = 20.0;
        let (force, pos) = record(30_000, |t| 100.0 + a * (2.0 * PI * 200.0 * t).sin());
        let s = contact_stats(&force, &pos, FS, (50.0, 100.0), &ForceFilter::default()).unwrap();
        // One decade above fc a 6th-order Butterworth passes 1e-6: σ = 20e-6/√2 = 1.4e-5 N.
        assert!(s.std_n < 2e-5, "std_n = {}", s.std_n);
        println!(
            "measured: 200 Hz, 20 N sine: std_n = {:.3e} N, std_raw_n = {:.6} N",
            s.std_n, s.std_raw_n
        );
        assert!(close(s.std_raw_n, a / 2f64.sqrt(), 1e-9), "{}", s.std_raw_n);
        assert!(close(s.mean_n, 100.0, 1e-6), "{}", s.mean_n);
    }

    #[test]
    fn contact_loss_percentage_and_window_by_position() {
        // Ten samples, one per metre; raw force <= 0 at indices 1, 2, 4, 8.
        let force = [5.0, 0.0, -1.0, 3.0, 0.0, 2.0, 2.0, 2.0, -0.5, 4.0];
        let pos: Vec<f64> = (0..10).map(f64::from).collect();
        let cfg = ForceFilter::default();
        let all = contact_stats(&force, &pos, 1000.0, (0.0, 10.0), &cfg).unwrap();
        assert_eq!(all.samples, 10);
        assert_eq!(all.contact_loss_pct, 40.0);
        assert_eq!((all.min_raw_n, all.max_raw_n), (-1.0, 5.0));
        assert!(close(all.mean_raw_n, 1.65, 1e-12));
        // [3, 7) m: indices 3, 4, 5, 6 (7 excluded) -> forces 3, 0, 2, 2.
        let w = contact_stats(&force, &pos, 1000.0, (3.0, 7.0), &cfg).unwrap();
        assert_eq!(w.samples, 4);
        assert_eq!(w.contact_loss_pct, 25.0);
        assert!(close(w.mean_raw_n, 1.75, 1e-12));
        // Population σ of {3, 0, 2, 2}: √((1.25² + 1.75² + 0.25² + 0.25²)/4) = √1.1875.
        assert!(
            close(w.std_raw_n, 1.1875f64.sqrt(), 1e-12),
            "{}",
            w.std_raw_n
        );
        assert_eq!((w.min_raw_n, w.max_raw_n), (0.0, 3.0));
        assert_eq!((w.window_start_m, w.window_end_m), (3.0, 7.0));
    }

    #[test]
    fn window_selects_by_position_not_by_index() {
        // A record that runs backwards (the pantograph going towards x = 0).
        let force = [1.0, 2.0, 3.0, 4.0, 5.0];
        let pos = [9.0, 7.0, 5.0, 3.0, 1.0];
        let s = contact_stats_filtered(&force, &force, &pos, (2.0, 7.5)).unwrap();
        assert_eq!(s.samples, 3);
        assert!(close(s.mean_raw_n, 3.0, 1e-15));
    }

    #[test]
    fn filter_transient_stays_outside_the_window() {
        // The record starts at its static value; a force step of 10 N at t = 0.5 s (25 m)
        // settles within 0.3 s (≈ 10 time constants): the window from 50 m sees a constant.
        let (force, pos) = record(20_000, |t| if t < 0.5 { 100.0 } else { 110.0 });
        let s = contact_stats(&force, &pos, FS, (50.0, 100.0), &ForceFilter::default()).unwrap();
        assert!(close(s.mean_n, 110.0, 1e-6) && s.std_n < 1e-6, "{s:?}");
    }

    #[test]
    fn error_cases_name_the_field_value_and_range() {
        let (force, pos) = record(1000, |_| 100.0);
        let cfg = ForceFilter::default();
        let e = contact_stats(&force, &pos, FS, (10.0, 20.0), &cfg).unwrap_err();
        assert!(matches!(e, StatsError::EmptyWindow { .. }));
        let msg = e.to_string();
        assert!(
            msg.contains("stats.skip_start_spans")
                && msg.contains("stats.skip_end_spans")
                && msg.contains("[10, 20) m contains no sample"),
            "{msg}"
        );
        // An inverted window is empty too.
        assert!(matches!(
            contact_stats(&force, &pos, FS, (4.0, 1.0), &cfg),
            Err(StatsError::EmptyWindow { .. })
        ));
        assert!(matches!(
            contact_stats(&[], &[], FS, (0.0, 1.0), &cfg),
            Err(StatsError::EmptyWindow { .. })
        ));
        let e = contact_stats(&force, &pos[..999], FS, (0.0, 1.0), &cfg).unwrap_err();
        assert_eq!(
            e,
            StatsError::LengthMismatch {
                force_len: 1000,
                position_len: 999
            }
        );
        let mut bad_force = force.clone();
        bad_force[17] = f64::NAN;
        let mut bad_pos = pos.clone();
        bad_pos[3] = f64::INFINITY;
        let cases = [
            (&bad_force, &pos, FS, cfg, "force_n[17] = NaN"),
            (&force, &bad_pos, FS, cfg, "position_m[3] = inf"),
            (
                &force,
                &pos,
                FS,
                ForceFilter { order: 0, ..cfg },
                "stats.filter_order",
            ),
            (
                &force,
                &pos,
                FS,
                ForceFilter {
                    cutoff_hz: 6000.0,
                    ..cfg
                },
                "stats.cutoff_hz = 6000",
            ),
            (&force, &pos, -1.0, cfg, "stats.sample_rate_hz"),
        ];
        for (force, pos, fs, cfg, what) in cases {
            let e = contact_stats(force, pos, fs, (0.0, 1.0), &cfg).unwrap_err();
            assert!(e.to_string().contains(what), "{e}");
        }
    }

    #[test]
    fn stable_variance_for_large_mean_and_small_spread() {
        // 1e6 ± 1e-3: the naive E[x²] − E[x]² (ulp of 1e12 ≈ 1e-4) loses everything; σ = 1e-3.
        let xs: Vec<f64> = (0..1000)
            .map(|i| 1e6 + if i % 2 == 0 { 1e-3 } else { -1e-3 })
            .collect();
        let (m, s) = mean_std(&xs).unwrap();
        assert!(close(m, 1e6, 1e-9) && close(s, 1e-3, 1e-9), "{m} {s}");
        assert_eq!(mean_std(&[]), None);
        assert_eq!(max_abs(&[1.0, -3.0, 2.0]), 3.0);
        assert_eq!(min_max(&[1.0, -3.0, 2.0]), Some((-3.0, 2.0)));
    }

    #[test]
    fn config_defaults_and_serde_keys() {
        let c = ForceFilter::default();
        assert_eq!((c.cutoff_hz, c.order, c.zero_phase), (20.0, 6, false));
        let c: ForceFilter = toml::from_str("zero_phase = true").unwrap();
        assert!(c.zero_phase && c.order == 6);
        assert!(toml::from_str::<ForceFilter>("cutof_hz = 10.0").is_err());
    }
}
