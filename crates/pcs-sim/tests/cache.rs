//! The on-disk cache of identified models and learned maps (`pcs_sim::cache`): what comes out
//! is what went in, to the bit; a changed plant, another build, a corrupt file all miss and
//! are computed again.

mod common;

use common::small;
use pcs_control::repetitive::ResponsePoint;
use pcs_sim::build;
use pcs_sim::cache::DiskCache;
use pcs_sim::identify::StepResponse;
use pcs_sim::learn::LearnedMaps;
use pcs_sim::run::{self, Models, Recording};
use std::cell::Cell;
use std::path::PathBuf;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pcsim-cache-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Models whose numbers are awkward to write: a negative zero, a subnormal, NaN, ±∞, π.
fn awkward_models() -> Models {
    let v = vec![
        -0.0,
        5e-324,
        f64::NAN,
        f64::INFINITY,
        -f64::INFINITY,
        std::f64::consts::PI,
    ];
    Models {
        step_response: Some(StepResponse {
            mean: v.clone(),
            individual: vec![v.clone(), vec![1.0; 6]],
            instants_m: vec![17.25, 1e300],
            delay_samples: 3,
            sample_time_s: 1e-3,
        }),
        frequency_response: Some(vec![ResponsePoint {
            freq_hz: 0.25,
            gain_n_per_nm: 0.1 + 0.2,
            phase_deg: -179.999_999_999,
        }]),
        line_maps: None,
    }
}

fn bits(m: &Models) -> Vec<u64> {
    let sr = m.step_response.as_ref().unwrap();
    let mut b: Vec<u64> = sr.mean.iter().map(|x| x.to_bits()).collect();
    b.extend(sr.individual.iter().flatten().map(|x| x.to_bits()));
    b.extend(sr.instants_m.iter().map(|x| x.to_bits()));
    b.push(sr.sample_time_s.to_bits());
    for p in m.frequency_response.as_ref().unwrap() {
        b.extend([
            p.freq_hz.to_bits(),
            p.gain_n_per_nm.to_bits(),
            p.phase_deg.to_bits(),
        ]);
    }
    b
}

#[test]
fn models_come_back_to_the_bit_and_a_changed_plant_misses() {
    let d = temp_dir("models");
    let cache = DiskCache::new(&d, "test build");
    let s = small(&[]);
    let computed = Cell::new(0);
    let compute = || {
        computed.set(computed.get() + 1);
        Ok(awkward_models())
    };
    let a = cache.models(&s, true, compute).unwrap();
    let b = cache.models(&s, true, compute).unwrap();
    assert_eq!(computed.get(), 1, "the second lookup is a hit");
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(bits(&b), bits(&awkward_models()));
    // Without the frequency response: another entry.
    cache.models(&s, false, compute).unwrap();
    assert_eq!(computed.get(), 2);

    // A changed plant (another pantograph, another uplift force, the speed): a miss each.
    for (k, v) in [
        ("pantograph.preset", "dsa380"),
        ("pantograph.uplift_n", "125"),
        ("train.speed_kmh", "201"),
    ] {
        let c = small(&[(k, v)]);
        let before = computed.get();
        cache.models(&c, true, compute).unwrap();
        assert_eq!(computed.get(), before + 1, "{k} = {v} must miss");
    }
    // Another build: a miss, the entry replaced; the first build then misses once again.
    let other = DiskCache::new(&d, "another build");
    other.models(&s, true, compute).unwrap();
    assert_eq!(other.counts(), (0, 1, 1));
    assert!(other.take_warnings().is_empty());
    let n = computed.get();
    cache.models(&s, true, compute).unwrap();
    assert_eq!(computed.get(), n + 1);
    // A scenario that reads a file is never cached.
    let mut f = s.clone();
    f.control.ilc.maps_csv = "maps.csv".into();
    cache.models(&f, true, compute).unwrap();
    cache.models(&f, true, compute).unwrap();
    assert_eq!(computed.get(), n + 3);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_corrupt_file_is_rebuilt_with_a_warning() {
    let d = temp_dir("corrupt");
    let cache = DiskCache::new(&d, "test build");
    let s = small(&[]);
    cache.models(&s, true, || Ok(awkward_models())).unwrap();
    let file = std::fs::read_dir(&d)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(&file, &text[..text.len() / 2]).unwrap();
    let computed = Cell::new(false);
    let m = cache
        .models(&s, true, || {
            computed.set(true);
            Ok(awkward_models())
        })
        .unwrap();
    assert!(computed.get());
    assert_eq!(bits(&m), bits(&awkward_models()));
    let w = cache.take_warnings();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("ignored and rebuilt"), "{w:?}");
    // Rewritten whole: the next lookup is a hit.
    assert_eq!(std::fs::read_to_string(&file).unwrap(), text);
    cache
        .models(&s, true, || panic!("must be read from the cache"))
        .unwrap();
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn learned_maps_come_back_equal_and_a_changed_run_misses() {
    let d = temp_dir("learned");
    let cache = DiskCache::new(&d, "test build");
    let s = small(&[
        ("control.controller", "repetitive"),
        ("control.sensor_delay_ms", "20"),
        ("control.actuator_delay_ms", "20"),
        ("control.ilc.pass_hz", "8"),
        ("control.ilc.stop_hz", "10"),
        ("control.ilc.trips", "3"),
    ]);
    let cat = build::catenary(&s).unwrap();
    let resp = run::cached_repetitive_response(&s, cat.clone()).unwrap();
    let l: LearnedMaps = pcs_sim::learn::learn_for_run(&s, cat.clone(), &resp).unwrap();
    assert!(cache.learned_maps(&s, &resp).is_none());
    cache.put_learned_maps(&s, &resp, &l);
    let back = cache.learned_maps(&s, &resp).expect("a hit");
    assert_eq!(back, l);
    for (a, b) in back.trips.iter().zip(&l.trips) {
        assert_eq!(a.sigma_n.to_bits(), b.sigma_n.to_bits());
        assert_eq!(a.measured.std_n.to_bits(), b.measured.std_n.to_bits());
    }
    for k in 0..l.maps.speeds_kmh().len() {
        let (x, y) = (back.maps.map(k), l.maps.map(k));
        assert!(x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()));
    }
    // The run with the cached maps is the run with the learned ones.
    let with = |m: LearnedMaps| Models {
        frequency_response: Some(resp.to_vec()),
        line_maps: Some(std::sync::Arc::new(m)),
        ..Models::default()
    };
    let a = run::attempt(&s, cat.clone(), Recording::Minimal, &with(back)).unwrap();
    let b = run::attempt(&s, cat.clone(), Recording::Minimal, &with(l)).unwrap();
    assert_eq!(a.stats.std_n.to_bits(), b.stats.std_n.to_bits());
    // Another delay split, another noise seed, another response: a miss each.
    let mut t = s.clone();
    t.control.sensor_delay_ms = 10.0;
    t.control.actuator_delay_ms = 30.0;
    assert!(cache.learned_maps(&t, &resp).is_none());
    let mut t = s.clone();
    t.control.noise_seed += 1;
    assert!(cache.learned_maps(&t, &resp).is_none());
    let mut r2 = resp.to_vec();
    r2[0].gain_n_per_nm = f64::from_bits(r2[0].gain_n_per_nm.to_bits() + 1);
    assert!(cache.learned_maps(&s, &r2).is_none());
    assert!(cache.take_warnings().is_empty());
    let _ = std::fs::remove_dir_all(&d);
}
