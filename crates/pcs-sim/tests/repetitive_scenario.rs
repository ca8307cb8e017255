//! `control.controller = "repetitive"` as a first-class controller: trip-to-trip learning
//! (`[control.ilc]`, the default) or online learning (`control.ilc.learning = "online"`,
//! `[control.repetitive]`), its plant response identified by the run (once per plant),
//! deterministic, and the same controller as `pcs_sim::tuning`'s direct construction.
//! A small, fast plant (the lumped dsa250 on a 40-span line with joints every span, as in
//! `tests/tuning.rs`); a few seconds in `--release`.

use pcs_sim::build;
use pcs_sim::run::{self, Models, Recording};
use pcs_sim::scenario::RepetitiveLearning;
use pcs_sim::scenario::{ControllerKind, Scenario};
use pcs_sim::tuning::{self, IlcSettings, Periods, RepetitiveSettings};
use std::sync::Arc;

mod common;
use common::{assert_learns_on_small, small, uncontrolled};

/// The online setting at 20 + 20 ms.
fn repetitive_20_20(extra: &[(&str, &str)]) -> Scenario {
    let mut v = vec![
        ("control.controller", "repetitive"),
        ("control.ilc.learning", "online"),
        ("control.repetitive.periods", "span"),
        ("control.sensor_delay_ms", "20"),
        ("control.actuator_delay_ms", "20"),
    ];
    v.extend_from_slice(extra);
    small(&v)
}

#[test]
fn response_frequencies_cover_the_learned_band() {
    // Trip learning is the default: every 0.25 Hz up to stop_hz = 20 Hz (80 points).
    let d = Scenario::default();
    assert_eq!(d.control.ilc.learning, RepetitiveLearning::Trips);
    let f = build::response_freqs_hz(&d);
    assert_eq!((f.len(), f[0], f[79]), (80, 0.25, 20.0));
    // 12.1 Hz rounds up to the next point, 12.25 Hz; capped at 100 points (25 Hz).
    let s = small(&[
        ("control.ilc.stop_hz", "12.1"),
        ("control.ilc.pass_hz", "10"),
    ]);
    assert_eq!(build::response_freqs_hz(&s).last().copied(), Some(12.25));
    let s = small(&[("control.ilc.stop_hz", "1e4")]);
    let f = build::response_freqs_hz(&s);
    assert_eq!((f.len(), f.last().copied()), (100, Some(25.0)));
    // Online: default max_freq_hz = 15 Hz: 0.5, 1.0, …, 15.0 Hz (30 points).
    let online = |extra: (&str, &str)| small(&[("control.ilc.learning", "online"), extra]);
    let f = build::response_freqs_hz(&online(("control.repetitive.max_freq_hz", "15")));
    assert_eq!(f.len(), 30);
    assert_eq!((f[0], f[29]), (0.5, 15.0));
    // 12.2 Hz rounds up to the next point, 12.5 Hz; below 0.5 Hz one point.
    let s = online(("control.repetitive.max_freq_hz", "12.2"));
    assert_eq!(build::response_freqs_hz(&s).last().copied(), Some(12.5));
    let s = online(("control.repetitive.max_freq_hz", "0.1"));
    assert_eq!(build::response_freqs_hz(&s), vec![0.5]);
    // Capped at 100 points (50 Hz).
    let s = online(("control.repetitive.max_freq_hz", "1e4"));
    let f = build::response_freqs_hz(&s);
    assert_eq!((f.len(), f.last().copied()), (100, Some(50.0)));
}

#[test]
fn scenario_fields_map_onto_the_controller() {
    let resp = [pcs_control::repetitive::ResponsePoint {
        freq_hz: 1.0,
        gain_n_per_nm: 0.5,
        phase_deg: -10.0,
    }];
    // Default line: 8.5 m spans, 12 m joints; LCM 204 m.
    let d = Scenario::default();
    let p = build::repetitive_params(&d, &resp);
    assert!((p.period_m - 204.0).abs() < 1e-12 && p.second_period_m.is_none());
    assert_eq!((p.harmonics, p.max_freq_hz), (128, 15.0));
    assert_eq!(
        (p.learning_gain, p.forgetting, p.feedback_gain),
        (0.2, 0.01, 0.0)
    );
    assert_eq!(p.output_limit_nm, None);
    let s = Scenario::from_toml_with_overrides(
        None,
        &[
            ("control.repetitive.periods", "span-and-joint"),
            ("control.repetitive.harmonics", "16"),
            ("control.repetitive.learning_gain", "0.5"),
            ("control.repetitive.forgetting", "0.1"),
            ("control.repetitive.feedback_gain", "0.02"),
            ("control.repetitive.max_freq_hz", "9"),
            ("control.sensor_delay_ms", "7"),
            ("control.actuator_delay_ms", "3"),
            ("control.torque_limit_nm", "150"),
        ],
    )
    .unwrap();
    let p = build::repetitive_params(&s, &resp);
    assert_eq!((p.period_m, p.second_period_m), (8.5, Some(12.0)));
    assert_eq!((p.harmonics, p.max_freq_hz), (16, 9.0));
    assert_eq!(
        (p.learning_gain, p.forgetting, p.feedback_gain),
        (0.5, 0.1, 0.02)
    );
    // The error seen now was measured τs ago; the torque acts τa later.
    assert!((p.learning_lead_s - 0.007).abs() < 1e-15);
    assert!((p.output_lead_s - 0.003).abs() < 1e-15);
    assert_eq!(p.output_limit_nm, Some(150.0));
    assert_eq!(p.response, resp.to_vec());
    // Without a response the builder refuses, naming the field (online learning here: it does
    // not run learning trips at construction).
    let mut s = s;
    s.control.controller = ControllerKind::Repetitive;
    s.control.ilc.learning = RepetitiveLearning::Online;
    let e = build::controller(&s, None).err().expect("needs a response");
    assert!(e.to_string().contains("control.controller"), "{e}");
    assert!(build::controller_with(&s, None, Some(&resp), None).is_ok());
    // Trip learning plays learned maps: without them the builder refuses (it never learns).
    s.control.ilc.learning = RepetitiveLearning::Trips;
    let e = build::controller_with(&s, None, Some(&resp), None)
        .err()
        .expect("needs maps");
    assert!(e.to_string().contains("learned line maps"), "{e}");
}

#[test]
fn a_repetitive_scenario_runs_learns_and_is_deterministic() {
    let s = repetitive_20_20(&[]);
    s.validate().unwrap();
    let cat = build::catenary(&s).unwrap();
    let a = run::run_on(&s, cat.clone(), Recording::Minimal).unwrap();
    let b = run::run_on(&s, cat.clone(), Recording::Minimal).unwrap();
    assert_eq!(a.stats.std_n.to_bits(), b.stats.std_n.to_bits());
    assert!(a.trace.pantograph.contact_force_n == b.trace.pantograph.contact_force_n);

    // The response is identified once per plant: a scenario differing only in its delays,
    // gains, torque limit or other repetitive settings reuses the cached curve.
    let r1 = run::cached_repetitive_response(&s, cat.clone()).unwrap();
    let mut other = s.clone();
    other.control.sensor_delay_ms = 0.0;
    other.control.kp = 0.0;
    other.control.torque_limit_nm = None;
    other.control.repetitive.learning_gain = 0.5;
    other.control.ilc.trip_gain = 0.1;
    other.control.ilc.trips = 3;
    other.control.ilc.safeguard = false;
    let r2 = run::cached_repetitive_response(&other, cat.clone()).unwrap();
    assert!(Arc::ptr_eq(&r1, &r2));
    assert_eq!(r1.len(), 30);
    // How it learns and (for trips) stop_hz choose the identification frequencies: they are
    // part of the key, so a trip-learning scenario gets its own 80-point curve, and another
    // stop_hz yet another.
    let mut trips = s.clone();
    trips.control.ilc.learning = RepetitiveLearning::Trips;
    let r3 = run::cached_repetitive_response(&trips, cat.clone()).unwrap();
    assert_eq!(r3.len(), 80);
    trips.control.ilc.stop_hz = 10.0;
    let r4 = run::cached_repetitive_response(&trips, cat.clone()).unwrap();
    assert_eq!(r4.len(), 40);
    // The shared points are the same measurement (the identification is deterministic).
    assert_eq!(r4[3], r3[3]);

    // Explicit models give the same run as the cached identification.
    let models = Models {
        step_response: None,
        frequency_response: Some(r1.as_ref().clone()),
        line_maps: None,
    };
    let c = run::run_on_with_models(&s, cat.clone(), Recording::Minimal, &models).unwrap();
    assert_eq!(a.stats.std_n.to_bits(), c.stats.std_n.to_bits());

    // The same controller as the direct construction of `pcs_sim::tuning`.
    let mut direct = RepetitiveSettings::with_response(r1.as_ref().clone());
    direct.periods = Periods::Span;
    let d = tuning::run_repetitive(&s, cat.clone(), &direct, Recording::Minimal).unwrap();
    assert_eq!(a.stats.std_n.to_bits(), d.stats.std_n.to_bits());

    // It learns: against no control with the same delays. tests/tuning.rs measured
    // 10.876 N → 8.110 N (−25 %) on this plant; a controller that does not learn stays at 1.0.
    assert_learns_on_small("repetitive", &uncontrolled(&s, cat), &a);
}

#[test]
fn no_learning_gives_no_control() {
    // A band below the first harmonic (span 8.5 m at 55.6 m/s: 6.5 Hz) and no feedback: nothing
    // learns or plays, so the run is the uncontrolled one, bit for bit.
    let s = repetitive_20_20(&[("control.repetitive.max_freq_hz", "1")]);
    let cat = build::catenary(&s).unwrap();
    let r = run::run_on(&s, cat.clone(), Recording::Minimal).unwrap();
    let n = uncontrolled(&s, cat);
    assert_eq!(r.stats.std_n.to_bits(), n.stats.std_n.to_bits());
    assert_eq!(r.torque_max_nm, 0.0);
}

/// Trip learning (the default) at 20 + 20 ms with Q up to 10 Hz (40 identification points, to
/// keep the test fast) and without the narrow-band feedback (designed for the paper plant).
fn trips_20_20(extra: &[(&str, &str)]) -> Scenario {
    let mut v = vec![
        ("control.controller", "repetitive"),
        ("control.sensor_delay_ms", "20"),
        ("control.actuator_delay_ms", "20"),
        ("control.ilc.pass_hz", "8"),
        ("control.ilc.stop_hz", "10"),
        ("control.ilc.trips", "4"),
        ("control.ilc.feedback_gain_nm_per_n", "0"),
    ];
    v.extend_from_slice(extra);
    small(&v)
}

#[test]
fn trip_learning_is_the_default_runs_learns_and_matches_the_direct_construction() {
    let s = trips_20_20(&[]);
    s.validate().unwrap();
    assert_eq!(s.control.ilc.learning, RepetitiveLearning::Trips);
    assert!(s.control.ilc.safeguard);
    let cat = build::catenary(&s).unwrap();
    let a = run::run_on(&s, cat.clone(), Recording::Minimal).unwrap();
    let b = run::run_on(&s, cat.clone(), Recording::Minimal).unwrap();
    assert_eq!(a.stats.std_n.to_bits(), b.stats.std_n.to_bits());

    // The run learned two bands around its own speed (200 km/h ± 0.625), 4 trips each, and
    // played them at 200 km/h: a speed it never learned at.
    let learned = a.learned.as_ref().expect("learned maps");
    assert_eq!(learned.maps.speeds_kmh(), &[199.375, 200.625]);
    assert_eq!(learned.trips.len(), 8);
    assert!(learned.trips.iter().all(|t| t.speed_kmh != 200.0));

    // The same as the learning experiment plus the controller built from its maps.
    let resp = run::cached_repetitive_response(&s, cat.clone()).unwrap();
    let settings: IlcSettings = build::ilc_settings(&s, &resp);
    assert_eq!((settings.trips, settings.safeguard), (4, true));
    let l = pcs_sim::learn::learn_for_run(&s, cat.clone(), &resp).unwrap();
    assert_eq!(&l, learned.as_ref());
    let plant = build::plant(&s, cat.clone()).unwrap();
    let mut c = build::controller_with(&s, None, Some(&resp), Some(&l.maps)).unwrap();
    let d = run::run_plant(&s, &plant, c.as_mut(), Recording::Minimal).unwrap();
    assert_eq!(a.stats.std_n.to_bits(), d.stats.std_n.to_bits());

    let per_trip: Vec<f64> = learned.trips.iter().map(|t| t.sigma_n).collect();
    eprintln!("learning trips σ {per_trip:?} N");
    let n = uncontrolled(&s, cat.clone());
    assert_learns_on_small("held out", &n, &a);

    // One map (speed_step_kmh = 0) is learned at the run's own speed; without sensor noise the
    // run then repeats the best learning trip, bit for bit, and trip 0 is no control.
    let one = trips_20_20(&[("control.ilc.speed_step_kmh", "0")]);
    let o = run::run_on(&one, cat, Recording::Minimal).unwrap();
    let lo = o.learned.as_ref().unwrap();
    assert_eq!(lo.maps.speeds_kmh(), &[200.0]);
    let sig: Vec<f64> = lo.trips.iter().map(|t| t.sigma_n).collect();
    let best = sig.iter().cloned().fold(f64::INFINITY, f64::min);
    assert_eq!(o.stats.std_n.to_bits(), best.to_bits(), "{sig:?}");
    assert_eq!(sig[0].to_bits(), n.stats.std_n.to_bits());
}

#[test]
fn learned_maps_written_and_read_back_give_the_same_run() {
    let s = trips_20_20(&[]);
    let cat = build::catenary(&s).unwrap();
    let a = run::run_on(&s, cat.clone(), Recording::Minimal).unwrap();
    let maps = &a.learned.as_ref().unwrap().maps;
    let dir = common::scratch("maps");
    let path = dir.join("line_maps.csv");
    std::fs::write(&path, maps.to_csv()).unwrap();
    let mut from_file = s.clone();
    from_file.control.ilc.maps_csv = path.to_string_lossy().into_owned();
    let b = run::run_on(&from_file, cat.clone(), Recording::Minimal).unwrap();
    assert_eq!(a.stats.std_n.to_bits(), b.stats.std_n.to_bits());
    assert!(a.trace.pantograph.contact_force_n == b.trace.pantograph.contact_force_n);
    assert!(b.learned.as_ref().unwrap().trips.is_empty());
    // Maps of another speed do not cover the run: the error names the key and the speeds.
    let mut fast = from_file.clone();
    fast.train.speed_kmh = 250.0;
    let e = run::run_on(&fast, cat.clone(), Recording::Minimal)
        .unwrap_err()
        .to_string();
    let (lo, hi) = (maps.speeds_kmh()[0], *maps.speeds_kmh().last().unwrap());
    assert!(
        e.contains("control.ilc.maps_csv")
            && e.contains("250 km/h")
            && e.contains(&format!("between {lo} and {hi} km/h")),
        "{e}"
    );
    // A file that is not there: the error names the key and the path, and nothing runs.
    let mut missing = from_file.clone();
    missing.control.ilc.maps_csv = dir.join("no_such_maps.csv").to_string_lossy().into_owned();
    let e = run::run_on(&missing, cat.clone(), Recording::Minimal)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("control.ilc.maps_csv")
            && e.contains("no_such_maps.csv")
            && e.contains("readable line-maps CSV"),
        "{e}"
    );
    // A file that is not a maps file: the error names the key and the line.
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "position_m,200\n0,abc\n").unwrap();
    let mut garbled = from_file.clone();
    garbled.control.ilc.maps_csv = bad.to_string_lossy().into_owned();
    let e = run::run_on(&garbled, cat, Recording::Minimal)
        .unwrap_err()
        .to_string();
    assert!(e.contains("control.ilc.maps_csv"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn safeguard_keeps_maps_that_measured_no_worse_than_no_control() {
    // γ = 2 with Q up to 10 Hz: the update overshoots (|1 − 2Δ| ≈ 1 on the nominal model, more
    // wherever the plant's gain exceeds the identified one). With the safeguard each band keeps
    // a map whose measured σ is no worse than its trip 0 (no control), and the held-out run is
    // no worse than no control; without it the last update is played.
    // (The speed trim is off: it would play the overshooting maps at another speed.)
    let s = trips_20_20(&[
        ("control.ilc.trip_gain", "2"),
        ("control.ilc.trip_guard", "false"),
        ("control.ilc.speed_trim", "false"),
    ]);
    let cat = build::catenary(&s).unwrap();
    let n = uncontrolled(&s, cat.clone());
    let a = run::run_on(&s, cat.clone(), Recording::Minimal).unwrap();
    let mut off = s.clone();
    off.control.ilc.safeguard = false;
    let b = run::run_on(&off, cat, Recording::Minimal).unwrap();
    eprintln!(
        "γ = 2: none σ {:.3} N, with safeguard {:.3} N, without {:.3} N",
        n.stats.std_n, a.stats.std_n, b.stats.std_n
    );
    assert!(
        b.stats.std_n > 2.0 * n.stats.std_n,
        "the case must make the error grow"
    );
    assert!(a.stats.std_n <= n.stats.std_n && a.stats.contact_loss_pct == 0.0);
    let l = a.learned.as_ref().unwrap();
    for band in 0..2 {
        let trips: Vec<_> = l.band_trips(band).collect();
        let best = trips
            .iter()
            .filter_map(|t| t.update.as_ref())
            .rfind(|u| u.best_trip.is_some())
            .and_then(|u| u.best_trip)
            .unwrap();
        assert!(trips[best].measured.std_n <= trips[0].measured.std_n);
    }
}

#[test]
fn the_trip_guard_bounds_every_learning_trip_by_no_control() {
    // γ = 2: without the in-trip guard trip 1 of each band is 1.56–1.58 × worse than no
    // control (the safeguard only rejects it afterwards). The guard (judged from the measured
    // force, here with 1 N of sensor noise) falls back to the empty map after 1 s of it; the
    // catenary (0.2 % damping in its first band) keeps ringing from what was played before,
    // so the trip stays worse than no control, but by far less (1.17–1.26 × measured).
    let worst = |guard: &str| {
        let s = trips_20_20(&[
            ("control.ilc.trip_gain", "2"),
            ("control.ilc.trip_guard", guard),
            ("control.ilc.trips", "5"),
            ("control.sensor_noise_n", "1"),
        ]);
        let cat = build::catenary(&s).unwrap();
        let o = run::run_on(&s, cat, Recording::Minimal).unwrap();
        let l = o.learned.unwrap();
        let w: Vec<f64> = (0..2)
            .map(|b| l.worst_against_no_control(b).unwrap().0)
            .collect();
        (w, l.guard_fall_backs())
    };
    let (off, _) = worst("false");
    let (on, fell) = worst("true");
    eprintln!(
        "γ = 2, worst learning trip / no control: guard off {off:?}, on {on:?} ({fell} fall-backs)"
    );
    assert!(off.iter().any(|&w| w > 1.5), "{off:?}");
    assert!(fell > 0);
    assert!(
        on.iter().zip(&off).all(|(&a, &b)| a < 1.3 && a < b),
        "{on:?} {off:?}"
    );
}

#[test]
fn with_the_default_gain_no_learning_trip_is_worse_than_no_control() {
    // The default learning gain, the in-trip guard and the safeguard, 1 N of sensor noise: every
    // learning trip of every band is no worse than that band's trip 0 (no control), in the
    // simulated force and in the measured one the guards judge by, and none loses contact.
    let s = trips_20_20(&[("control.ilc.trips", "5"), ("control.sensor_noise_n", "1")]);
    assert!(s.control.ilc.trip_guard && s.control.ilc.safeguard);
    let cat = build::catenary(&s).unwrap();
    let o = run::run_on(&s, cat, Recording::Minimal).unwrap();
    let l = o.learned.unwrap();
    for band in 0..l.maps.speeds_kmh().len() {
        let trips: Vec<_> = l.band_trips(band).collect();
        let t0 = trips[0];
        for t in &trips[1..] {
            assert!(
                t.sigma_n <= t0.sigma_n && t.measured.std_n <= t0.measured.std_n,
                "band {band} trip {}: σ {} (measured {}) against no control {} ({})",
                t.trip,
                t.sigma_n,
                t.measured.std_n,
                t0.sigma_n,
                t0.measured.std_n
            );
            assert_eq!(t.contact_loss_pct, 0.0);
        }
    }
}

#[test]
fn heldout_trips_use_noise_seeds_the_learning_never_used() {
    use pcs_sim::heldout::{self, Condition};
    let s = trips_20_20(&[("control.ilc.trips", "2"), ("control.sensor_noise_n", "1")]);
    let cat = build::catenary(&s).unwrap();
    let response = run::cached_repetitive_response(&s, cat.clone()).unwrap();
    let settings = build::ilc_settings(&s, &response);
    let cond = |name: &str, k: &str, v: &str| Condition {
        name: name.into(),
        sets: vec![(k.into(), v.into())],
    };
    let conds = [
        cond("speed 199 km/h", "train.speed_kmh", "199"),
        cond("speed 200 km/h", "train.speed_kmh", "200"),
        cond("sensor noise 2 N", "control.sensor_noise_n", "2"),
    ];
    let st = heldout::run_heldout(&s, cat, &settings, &conds, false).unwrap();
    let learning: Vec<u64> = st.learned.trips.iter().map(|t| t.noise_seed).collect();
    assert!(!learning.is_empty());
    assert!(!learning.contains(&s.control.noise_seed));
    let mut seen = Vec::new();
    for r in &st.rows {
        assert!(
            !learning.contains(&r.noise_seed),
            "{}: seed {} was a learning seed",
            r.condition.name,
            r.noise_seed
        );
        assert_ne!(r.noise_seed, s.control.noise_seed);
        assert!(!seen.contains(&r.noise_seed), "two trips share a seed");
        seen.push(r.noise_seed);
        // The trips ran: their own figures, a verdict, and the bands cover their speeds.
        assert!(r.sigma_n.is_finite() && r.sigma_none_n.is_finite(), "{r:?}");
        assert!(r.error.is_none(), "{r:?}");
    }
    // No learning trip ran at a held-out speed.
    assert!(st
        .learned
        .trips
        .iter()
        .all(|t| t.speed_kmh != 199.0 && t.speed_kmh != 200.0));
    // Trip i's seed is the nominal seed + 1000 + i.
    assert_eq!(
        st.rows[1].noise_seed,
        heldout::heldout_seed(s.control.noise_seed, 1)
    );
}

#[test]
fn the_phase_blend_is_what_the_scenario_plays_between_its_bands() {
    use pcs_control::line_maps::PhaseBlend;
    use pcs_control::ControlInput;
    // The default blends the two bands in amplitude and phase; `phase_interpolation = false`
    // blends them linearly. Both controllers, built from the same learned maps, are stepped
    // at 200 km/h (mid-way between the bands) and compared with the blends computed directly.
    // (The speed trim, on by default, is off: it would move the blend's speed.)
    let s = trips_20_20(&[("control.ilc.speed_trim", "false")]);
    assert!(s.control.ilc.phase_interpolation);
    let cat = build::catenary(&s).unwrap();
    let resp = run::cached_repetitive_response(&s, cat.clone()).unwrap();
    let l = pcs_sim::learn::learn_for_run(&s, cat.clone(), &resp).unwrap();
    let maps = l.maps.clone();
    let mut lin_s = s.clone();
    lin_s.control.ilc.phase_interpolation = false;
    let mut phase = build::controller_with(&s, None, None, Some(&maps)).unwrap();
    let mut linear = build::controller_with(&lin_s, None, None, Some(&maps)).unwrap();
    let blend = PhaseBlend::new(&maps);
    let (v, ts, lead) = (200.0 / 3.6, s.sample_time_s(), 0.02);
    let x0 = s.train.start_m;
    let (mut differ, mut n) = (0.0f64, 0);
    for k in 0..4000usize {
        let x = x0 + v * ts * k as f64;
        let input = ControlInput {
            error_n: 0.0,
            time_s: ts * k as f64,
            position_m: x,
        };
        let (up, ul) = (phase.step(&input), linear.step(&input));
        if k == 0 {
            continue;
        }
        let xr = x + v * lead;
        let vk = (x - x0) / (ts * k as f64) * 3.6;
        assert!((up - blend.torque_at(&maps, vk, xr).clamp(-200.0, 200.0)).abs() < 1e-9);
        assert!((ul - maps.torque_at(vk, xr).clamp(-200.0, 200.0)).abs() < 1e-9);
        differ = differ.max((up - ul).abs());
        n += 1;
    }
    assert!(
        n > 0 && differ > 1e-6,
        "the two blends should differ: {differ}"
    );
    // Both complete the trip within the torque limit.
    let models = Models {
        line_maps: Some(Arc::new(l)),
        ..Models::default()
    };
    for sc in [&s, &lin_s] {
        let o = run::attempt(sc, cat.clone(), Recording::Minimal, &models).unwrap();
        assert!(o.failure.is_none() && o.torque_max_nm <= 200.0 + 1e-9);
    }
}

#[test]
fn scheduling_keys_map_onto_the_played_maps() {
    use pcs_control::line_maps::Schedule;
    // The named controller: bands by the speed averaged over 3.25 s, no averaged band.
    let d = Scenario::default();
    let p = build::scheduled_maps_params(&d);
    assert_eq!(p.schedule, Schedule::AveragedSpeed);
    assert_eq!((p.average_time_s, p.averaged_hz), (3.25, None));
    let s = Scenario::from_toml_with_overrides(
        None,
        &[
            ("control.ilc.schedule_by", "mean-speed"),
            ("control.ilc.speed_average_s", "1.7"),
            ("control.ilc.averaged_band_hz", "[[16, 19]]"),
        ],
    )
    .unwrap();
    let p = build::scheduled_maps_params(&s);
    assert_eq!(p.schedule, Schedule::MeanSpeed);
    assert_eq!((p.average_time_s, p.averaged_hz), (1.7, Some((16.0, 19.0))));
}

#[test]
fn a_run_on_a_ramp_learns_ramp_bands_around_its_start_speed_and_plays_them() {
    // 200 → 210 km/h over the small line; the ramp bands learned at the run's own acceleration.
    let probe = trips_20_20(&[("train.end_speed_kmh", "210")]);
    let a = probe.acceleration_m_s2();
    assert!(a > 0.0);
    let a_text = a.to_string();
    let s = trips_20_20(&[
        ("train.end_speed_kmh", "210"),
        ("control.ilc.ramp_accel_m_s2", a_text.as_str()),
    ]);
    assert_eq!(pcs_sim::learn::ramp_direction(&s), Some(true));
    let cat = build::catenary(&s).unwrap();
    let o = run::run_on(&s, cat.clone(), Recording::Minimal).unwrap();
    let l = o.learned.as_ref().unwrap();
    let r = l.maps.ramps().expect("ramp bands");
    assert_eq!(r.accel_m_s2(), a);
    assert!(r.falling().is_none());
    // Two rising bands around the start speed, labelled by their start speeds; 4 trips each,
    // numbered from 1000, with noise seeds of their own.
    assert_eq!(r.rising().unwrap().speeds_kmh(), &[199.375, 200.625]);
    let ramp_trips: Vec<_> = l.trips.iter().filter(|t| t.band >= 1000).collect();
    assert_eq!(ramp_trips.len(), 8);
    assert!(ramp_trips.iter().all(|t| t.band == 1000 || t.band == 1001));
    let mut seeds: Vec<u64> = l.trips.iter().map(|t| t.noise_seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    assert_eq!(seeds.len(), l.trips.len());
    // Without ramp bands the same run differs (the ramp bands replaced the constant-speed
    // bands once the measured acceleration was known), and a gentle ramp learns none.
    let off = trips_20_20(&[
        ("train.end_speed_kmh", "210"),
        ("control.ilc.ramp_accel_m_s2", "0"),
    ]);
    let p = run::run_on(&off, cat.clone(), Recording::Minimal).unwrap();
    assert!(p.learned.as_ref().unwrap().maps.ramps().is_none());
    assert_ne!(o.stats.std_n.to_bits(), p.stats.std_n.to_bits());
    let twice = (2.5 * a).to_string();
    let gentle = trips_20_20(&[
        ("train.end_speed_kmh", "210"),
        ("control.ilc.ramp_accel_m_s2", twice.as_str()),
    ]);
    assert_eq!(pcs_sim::learn::ramp_direction(&gentle), None);
    let g = run::run_on(&gentle, cat.clone(), Recording::Minimal).unwrap();
    assert!(g.learned.as_ref().unwrap().maps.ramps().is_none());
    assert_eq!(g.stats.std_n.to_bits(), p.stats.std_n.to_bits());
    // A constant-speed run learns no ramp bands.
    let c = run::run_on(&trips_20_20(&[]), cat, Recording::Minimal).unwrap();
    assert!(c.learned.as_ref().unwrap().maps.ramps().is_none());
    eprintln!(
        "ramp run σ {} N with ramp bands, {} N without",
        o.stats.std_n, p.stats.std_n
    );
}
