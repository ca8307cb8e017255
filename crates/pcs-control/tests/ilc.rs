//! Validation of the trip-to-trip ILC on a known discrete LTI plant with a disturbance that
//! repeats on every trip, against the analytic limits of `pcs_control::ilc`.

use pcs_control::delay::DelayLine;
use pcs_control::ilc::{Ilc, IlcParams, Safeguard, SafeguardAction, TripReport};
use pcs_control::repetitive::ResponsePoint;
use pcs_control::{ControlInput, Controller};
use std::f64::consts::PI;

const TS: f64 = 1e-3;
const V: f64 = 50.0;
const LEN_M: f64 = 200.0;
const ALPHA: f64 = 0.9;
const GAIN: f64 = -0.4;
/// Sensor and actuator delays, s.
const TAU: f64 = 0.02;

/// The plant y_k = α y_{k−1} + g (1 − α) u_k: its response at f (Hz) as (gain, phase in degrees).
fn plant_response(f: f64) -> (f64, f64) {
    let w = 2.0 * PI * f * TS;
    // H = g (1 − α) / (1 − α e^{−iw})
    let (dr, di) = (1.0 - ALPHA * w.cos(), ALPHA * w.sin());
    let num = GAIN * (1.0 - ALPHA);
    let (hr, hi) = (
        num * dr / (dr * dr + di * di),
        -num * di / (dr * dr + di * di),
    );
    (hr.hypot(hi), hi.atan2(hr).to_degrees())
}

/// The analytic response on a 0.25 Hz grid, its phase shifted by `phase_error_deg`.
fn model(phase_error_deg: f64) -> Vec<ResponsePoint> {
    let mut out: Vec<ResponsePoint> = Vec::new();
    for i in 0..=120 {
        let f = i as f64 * 0.25;
        let (g, mut ph) = plant_response(f);
        if let Some(prev) = out.last() {
            while ph - prev.phase_deg > 180.0 {
                ph -= 360.0;
            }
            while ph - prev.phase_deg < -180.0 {
                ph += 360.0;
            }
        }
        out.push(ResponsePoint {
            freq_hz: f,
            gain_n_per_nm: g,
            phase_deg: ph + if i == 0 { 0.0 } else { phase_error_deg },
        });
    }
    out
}

/// The repeating disturbance at time t (s): 2 and 5 Hz inside Q's pass band, 30 Hz outside.
fn disturbance(t: f64) -> f64 {
    10.0 * (2.0 * PI * 2.0 * t).sin()
        + 4.0 * (2.0 * PI * 5.0 * t + 0.7).cos()
        + 3.0 * (2.0 * PI * 30.0 * t).sin()
}

fn params(gamma: f64, phase_error_deg: f64, guard: Option<f64>) -> IlcParams {
    let mut p = IlcParams::default_for(TS, 0.0, LEN_M, TAU, TAU);
    p.grid_m = 0.05;
    p.learning_gain = gamma;
    p.response = model(phase_error_deg);
    p.phase_guard_deg = guard;
    // The analytic tests below are about the update itself; the safeguard has its own tests.
    p.safeguard = None;
    p
}

/// One trip through the delays; returns the RMS error over the middle half of the trip (2 s: whole periods of every component).
fn trip(c: &mut Ilc) -> f64 {
    let n = (LEN_M / (V * TS)) as usize;
    let d = (TAU / TS).round() as usize;
    let mut sensor = DelayLine::new(d, 0.0);
    let mut actuator = DelayLine::new(d, 0.0);
    let (mut y, mut acc, mut cnt) = (0.0, 0.0, 0usize);
    for k in 0..n {
        let t = k as f64 * TS;
        let e = disturbance(t) + y;
        if k >= n / 4 && k < 3 * n / 4 {
            acc += e * e;
            cnt += 1;
        }
        let u = c.step(&ControlInput {
            error_n: sensor.push(e),
            time_s: t,
            position_m: V * t,
        });
        let ua = actuator.push(u);
        y = ALPHA * y + GAIN * (1.0 - ALPHA) * ua;
    }
    (acc / cnt as f64).sqrt()
}

fn learn(p: IlcParams, trips: usize) -> (Vec<f64>, Vec<TripReport>) {
    let mut c = Ilc::try_new(p).unwrap();
    let mut rms = Vec::new();
    let mut reports = Vec::new();
    for _ in 0..trips {
        rms.push(trip(&mut c));
        reports.push(c.end_trip().expect("a trip with samples"));
    }
    rms.push(trip(&mut c));
    (rms, reports)
}

/// The analytic limit: only the 30 Hz component (Q = 0 there) is left, RMS 3/√2.
const LIMIT: f64 = 2.121_320_343_559_642;

#[test]
fn exact_model_converges_to_the_out_of_band_error() {
    let (rms, _) = learn(params(0.5, 0.0, Some(60.0)), 10);
    let initial = (100.0f64 / 2.0 + 16.0 / 2.0 + 9.0 / 2.0).sqrt();
    assert!((rms[0] - initial).abs() < 0.1, "{rms:?}");
    // In-band error × (1 − γ) per trip: after one trip √(0.25·58 + 4.5).
    let one = (0.25 * 58.0f64 + 4.5).sqrt();
    assert!((rms[1] - one).abs() < 0.1, "{} vs {one}", rms[1]);
    let last = *rms.last().unwrap();
    assert!((last - LIMIT).abs() < 0.05, "{rms:?}");
}

#[test]
fn phase_error_below_90_degrees_converges_at_reduced_gain() {
    // |1 − 0.3 e^{−i50°}| = 0.84 per trip.
    let (rms, reports) = learn(params(0.3, 50.0, Some(60.0)), 40);
    let last = *rms.last().unwrap();
    assert!((last - LIMIT).abs() < 0.05, "{rms:?}");
    let g: Vec<_> = reports.iter().map(|r| r.guarded_bands.clone()).collect();
    assert!(g.iter().all(|r| r.is_empty()), "{g:?}");
}

#[test]
fn phase_error_above_90_degrees_diverges_and_is_flagged() {
    // |1 − 0.3 e^{−i120°}| = 1.18 per trip: the in-band error grows.
    let (rms, reports) = learn(params(0.3, 120.0, None), 12);
    assert!(rms[12] > 2.0 * rms[0], "{rms:?}");
    assert!(
        reports[5].growing_bands.contains(&2.0) && reports[5].growing_bands.contains(&5.0),
        "{:?}",
        reports[5].growing_bands
    );
    // The phase guard sees the trip-to-trip response disagree with the model and stops learning
    // in those bands: the error stays near its uncontrolled level instead of growing.
    let (rms, reports) = learn(params(0.3, 120.0, Some(60.0)), 12);
    assert!(rms[12] < 1.3 * rms[0], "{rms:?}");
    let g = &reports.last().unwrap().guarded_bands;
    assert!(g.contains(&2.0) && g.contains(&5.0), "{g:?}");
}

#[test]
fn bad_settings_name_their_field() {
    let with = |guard_deg: Option<f64>, change: fn(&mut IlcParams)| {
        let mut p = params(0.5, 0.0, guard_deg);
        change(&mut p);
        p
    };
    let cases: [(IlcParams, &[&str]); 5] = [
        (
            with(None, |p| p.learning_gain = 2.5),
            &["control.ilc.learning_gain", "2.5"],
        ),
        (
            with(None, |p| p.stop_hz = 10.0),
            &["control.ilc.stop_hz", "pass_hz = 15"],
        ),
        (
            with(None, |p| p.notches_hz = vec![(5.0, 4.0)]),
            &["control.ilc.notches_hz[0]"],
        ),
        (
            with(None, |p| p.response[3].gain_n_per_nm = 0.0),
            &["control.ilc.response[3].gain_n_per_nm"],
        ),
        (
            with(Some(200.0), |p| p.grid_m = 0.05),
            &["control.ilc.phase_guard_deg"],
        ),
    ];
    for (p, words) in cases {
        let e = Ilc::try_new(p).unwrap_err().to_string();
        assert!(words.iter().all(|w| e.contains(w)), "{e}");
    }
}

/// The model's gain too small by 0.3 (|Δ| = 3.33): with γ = 1, |1 − γΔ| = 2.33 per trip, the
/// in-band error grows; with γ = 0.5 it is 0.67 and converges.
fn underestimated_gain_model(gamma: f64, safeguard: Option<Safeguard>) -> IlcParams {
    let mut p = params(gamma, 0.0, None);
    for r in p.response.iter_mut() {
        r.gain_n_per_nm *= 0.3;
    }
    p.safeguard = safeguard;
    p
}

#[test]
fn safeguard_halves_a_gain_that_makes_the_error_grow() {
    // Without the safeguard the error grows: trip 1 ≈ √(2.33²·58 + 4.5) ≈ 17.9 N against 8.9 N.
    let (rms, _) = learn(underestimated_gain_model(1.0, None), 4);
    let initial = (100.0f64 / 2.0 + 16.0 / 2.0 + 9.0 / 2.0).sqrt();
    assert!((rms[0] - initial).abs() < 0.1, "{rms:?}");
    assert!(rms[1] > 1.8 * rms[0] && rms[4] > 10.0 * rms[0], "{rms:?}");

    // With it: trip 1 is rejected (far worse than trip 0), γ is halved to 0.5, the update is made
    // again from trip 0, and from then on every trip is better (|1 − 0.5·3.33| = 0.67 per trip).
    let mut c = Ilc::try_new(underestimated_gain_model(1.0, Some(Safeguard::default()))).unwrap();
    let mut rms = Vec::new();
    let mut reports = Vec::new();
    for _ in 0..14 {
        rms.push(trip(&mut c));
        reports.push(c.end_trip().unwrap());
    }
    let actions: Vec<_> = reports.iter().map(|r| r.safeguard).collect();
    assert_eq!(actions[0], SafeguardAction::Best);
    assert_eq!(actions[1], SafeguardAction::Rejected, "{actions:?}");
    assert_eq!(reports[1].learning_gain, 0.5);
    assert_eq!(reports[1].best_trip, Some(0));
    assert!(
        actions[2..].iter().all(|a| *a == SafeguardAction::Best),
        "{actions:?}"
    );
    // Trip 2 plays trip 0's map updated with γ = 0.5: the in-band error × 0.67.
    let two = ((0.667f64 * 0.667) * 58.0 + 4.5).sqrt();
    assert!((rms[2] - two).abs() < 0.15, "{} vs {two}", rms[2]);
    // It converges to the analytic limit and the best map is never worse than the start.
    c.restore_best();
    let last = trip(&mut c);
    assert!(
        last < rms[0] && (last - LIMIT).abs() < 0.1,
        "{last} {rms:?}"
    );
}

#[test]
fn safeguard_freezes_a_learning_that_never_improves() {
    // 120° of phase error: |1 − γ e^{−i120°}| > 1 for every γ > 0, so every update is worse than
    // the empty map. Rejections halve γ 4 times (0.3 → 0.01875), the 5th freezes the learning;
    // the best map stays the empty one: exactly no control. (Tolerance 0 here: at the smallest
    // gains the error grows by less than 2 % per trip, which the default tolerance accepts.)
    let mut p = params(0.3, 120.0, None);
    p.safeguard = Some(Safeguard {
        tolerance: 0.0,
        max_halvings: 4,
    });
    let mut c = Ilc::try_new(p).unwrap();
    let start = trip(&mut c);
    let mut reports = vec![c.end_trip().unwrap()];
    for _ in 0..8 {
        trip(&mut c);
        reports.push(c.end_trip().unwrap());
    }
    let actions: Vec<_> = reports.iter().map(|r| r.safeguard).collect();
    assert!(
        actions[1..5]
            .iter()
            .all(|a| *a == SafeguardAction::Rejected),
        "{actions:?}"
    );
    assert!(
        actions[5..].iter().all(|a| *a == SafeguardAction::Frozen),
        "{actions:?}"
    );
    assert!((reports[4].learning_gain - 0.3 / 16.0).abs() < 1e-15);
    assert!(c.frozen() && c.best_trip().map(|b| b.0) == Some(0));
    assert!(c.map().iter().all(|&u| u == 0.0));
    let end = trip(&mut c);
    assert_eq!(end.to_bits(), start.to_bits());

    // With the default 2 % tolerance some slightly worse trips are accepted on the way, but the
    // best map is still the empty one: restored, it is exactly no control.
    let mut p = params(0.3, 120.0, None);
    p.safeguard = Some(Safeguard::default());
    let mut c = Ilc::try_new(p).unwrap();
    let mut worst = 0.0f64;
    for _ in 0..12 {
        worst = worst.max(trip(&mut c));
        c.end_trip().unwrap();
    }
    // No trip is worse than the first, rejected one (γ = 0.3: |1 − 0.3 e^{−i120°}| = 1.18 in band).
    let first_rejected = (1.18f64 * 1.18 * 58.0 + 4.5).sqrt();
    assert!(worst < first_rejected + 0.1, "{worst} vs {first_rejected}");
    assert!(c.restore_best() && c.best_trip().map(|b| b.0) == Some(0));
    assert_eq!(trip(&mut c).to_bits(), start.to_bits());
}

#[test]
fn safeguard_judges_the_callers_score_and_contact_loss() {
    use pcs_control::ilc::TripScore;
    // An exact model that converges: a score that says "worse" (or more contact loss) rejects.
    let mut c = Ilc::try_new(underestimated_gain_model(0.15, Some(Safeguard::default()))).unwrap();
    let score = |m: f64, l: f64| {
        Some(TripScore {
            measure: m,
            contact_loss_pct: l,
        })
    };
    trip(&mut c);
    assert_eq!(
        c.end_trip_scored(score(10.0, 1.0)).unwrap().safeguard,
        SafeguardAction::Best
    );
    trip(&mut c);
    // Within 2 %: accepted, not the best.
    assert_eq!(
        c.end_trip_scored(score(10.19, 1.0)).unwrap().safeguard,
        SafeguardAction::Accepted
    );
    trip(&mut c);
    // Better σ but more contact loss: rejected.
    let r = c.end_trip_scored(score(5.0, 1.5)).unwrap();
    assert_eq!(
        (r.safeguard, r.best_trip),
        (SafeguardAction::Rejected, Some(0))
    );
    trip(&mut c);
    // Less contact loss at a slightly larger σ (within the tolerance): the new best.
    let r = c.end_trip_scored(score(10.1, 0.5)).unwrap();
    assert_eq!((r.safeguard, r.best_trip), (SafeguardAction::Best, Some(3)));
    trip(&mut c);
    // A failed trip (non-finite score) is rejected.
    let r = c.end_trip_scored(score(f64::NAN, 0.0)).unwrap();
    assert_eq!(r.safeguard, SafeguardAction::Rejected);
    assert!((r.learning_gain - 0.15 / 4.0).abs() < 1e-15);
}

#[test]
fn bad_safeguard_settings_name_their_field() {
    for (tolerance, max_halvings, want) in [
        (1.5, 4, ["control.ilc.safeguard_tolerance", "1.5", "0..=1"]),
        (0.02, 21, ["control.ilc.safeguard_halvings", "21", "0..=20"]),
        (
            f64::NAN,
            4,
            ["control.ilc.safeguard_tolerance", "NaN", "0..=1"],
        ),
    ] {
        let mut p = params(0.5, 0.0, None);
        p.safeguard = Some(Safeguard {
            tolerance,
            max_halvings,
        });
        let e = Ilc::try_new(p).unwrap_err().to_string();
        assert!(want.iter().all(|w| e.contains(w)), "{e}");
    }
}

#[test]
fn trip_guard_falls_back_before_a_trip_gets_worse_than_no_control() {
    use pcs_control::ilc::TripGuard;
    let guard = TripGuard {
        window_s: 0.5,
        tolerance: 0.0,
        cutoff_hz: 20.0,
    };
    // The model's gain 0.3× the plant's with γ = 1: without the guard trip 1 doubles the error
    // (`safeguard_halves_a_gain_that_makes_the_error_grow`).
    let mut p = underestimated_gain_model(1.0, Some(Safeguard::default()));
    p.trip_guard = Some(guard);
    let mut c = Ilc::try_new(p).unwrap();
    let rms0 = trip(&mut c);
    let r0 = c.end_trip().unwrap();
    assert!(c.guard_has_reference() && r0.guard_fell_back_at_m.is_none());
    // Trip 1 plays the harmful update until the guard has seen 0.5 s of it worse than trip 0
    // (25 m at 50 m/s), then the best map (here the empty one): its middle half (50–150 m) is
    // no control again.
    let rms1 = trip(&mut c);
    let at = c.guard_fell_back_at().expect("the guard falls back");
    assert!(at > 20.0 && at < 40.0, "fell back at {at} m");
    let r1 = c.end_trip().unwrap();
    assert_eq!(r1.guard_fell_back_at_m, Some(at));
    assert_eq!(r1.safeguard, SafeguardAction::Rejected);
    assert_eq!((r1.best_trip, r1.learning_gain), (Some(0), 0.5));
    assert!((rms1 - rms0).abs() < 1e-9 * rms0, "{rms1} vs {rms0}");
    // Trip 2 plays trip 0's map updated with γ = 0.5 (factor 0.67 in band): better than no
    // control, so the guard stays quiet, and learning goes on.
    let rms2 = trip(&mut c);
    assert!(c.guard_fell_back_at().is_none());
    let two = ((0.667f64 * 0.667) * 58.0 + 4.5).sqrt();
    assert!((rms2 - two).abs() < 0.15, "{rms2} vs {two}");
    assert_eq!(c.end_trip().unwrap().safeguard, SafeguardAction::Best);

    // With an exact model every update is an improvement: the guard never falls back.
    let mut p = params(0.5, 0.0, Some(60.0));
    p.trip_guard = Some(guard);
    let mut c = Ilc::try_new(p).unwrap();
    for _ in 0..6 {
        trip(&mut c);
        assert!(c.guard_fell_back_at().is_none());
        c.end_trip().unwrap();
    }
    // Its settings name their fields.
    for (bad, field) in [
        (
            TripGuard {
                window_s: 0.0,
                ..guard
            },
            "control.ilc.trip_guard_window_s",
        ),
        (
            TripGuard {
                cutoff_hz: 600.0,
                ..guard
            },
            "control.ilc.trip_guard_cutoff_hz",
        ),
    ] {
        let mut p = params(0.5, 0.0, None);
        p.trip_guard = Some(bad);
        let e = Ilc::try_new(p).unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
    }
}
