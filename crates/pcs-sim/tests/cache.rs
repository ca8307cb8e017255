//! The on-disk cache of identified models, learned maps and catenary modes (`pcs_sim::cache`):
//! what comes out is what went in, to the bit; a changed plant, another build, a corrupt file all miss and
//! are computed again.

mod common;

use common::small;
use pcs_control::repetitive::ResponsePoint;
use pcs_model::catenary::store::ModeStore;
use pcs_model::catenary::Catenary;
use pcs_sim::build;
use pcs_sim::cache::DiskCache;
use pcs_sim::identify::StepResponse;
use pcs_sim::learn::LearnedMaps;
use pcs_sim::run::{self, Models, Recording};
use pcs_sim::scenario::Scenario;
use std::cell::Cell;
use std::path::PathBuf;
use std::sync::Arc;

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

/// Every number of a catenary's modes (frequencies, damping, shapes and the static correction;
/// each window model's on a sectioned line), as bits.
fn mode_bits(c: &Catenary) -> Vec<u64> {
    let models: Vec<&Catenary> = if c.is_sectioned() {
        c.window_models().iter().map(|m| &**m).collect()
    } else {
        vec![c]
    };
    let mut v = Vec::new();
    for m in models {
        v.extend(m.frequencies_hz().iter().map(|x| x.to_bits()));
        v.extend(m.damping_ratios().iter().map(|x| x.to_bits()));
        for n in 0..m.modes() {
            v.extend(m.mode_vector(n).iter().map(|x| x.to_bits()));
        }
        for i in 0..40 {
            v.push(m.static_compliance(0.37 * i as f64).to_bits());
        }
    }
    v
}

/// The modes' entries in `d`.
fn mode_files(d: &std::path::Path) -> Vec<PathBuf> {
    let mut f: Vec<PathBuf> = std::fs::read_dir(d)
        .map(|r| r.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    f.retain(|p| {
        let n = p.file_name().unwrap().to_string_lossy();
        n.starts_with("modes-") && n.ends_with(".bin")
    });
    f.sort();
    f
}

#[test]
fn catenary_modes_come_back_to_the_bit_and_only_for_their_problem() {
    let d = temp_dir("modes");
    let cache = DiskCache::new(&d, "test build");
    let store = Some(&cache as &dyn ModeStore);
    // One beam, and a sectioned line of 10 sections of 4 spans in windows of 3 (its window
    // models solved, warm-started from each other, or reflected).
    let sectioned = small(&[
        ("catenary.section_spans", "4"),
        ("catenary.sections_behind", "1"),
        ("catenary.sections_ahead", "1"),
    ]);
    for s in [small(&[]), sectioned] {
        let p = build::catenary_params(&s);
        let plain = mode_bits(&Catenary::try_new(p.clone()).unwrap());
        let (h0, m0, _) = cache.counts();
        let cold = Catenary::try_new_with(p.clone(), store).unwrap();
        let (h1, m1, _) = cache.counts();
        let solves = m1 - m0;
        assert!(
            solves >= 1 && h1 == h0,
            "cold: computed {solves}, read {}",
            h1 - h0
        );
        let warm = Catenary::try_new_with(p.clone(), store).unwrap();
        assert_eq!(cache.counts().0, h1 + solves, "warm: every solve read");
        assert_eq!(cache.counts().1, m1, "warm: none computed");
        assert!(mode_bits(&cold) == plain && mode_bits(&warm) == plain);
        // A run on the loaded modes is the run on the computed ones, to the bit.
        let run_on = |c: Catenary| {
            let r = run::attempt(&s, Arc::new(c), Recording::Full, &Models::default()).unwrap();
            r.trace
                .pantograph
                .contact_force_n
                .iter()
                .map(|x| x.to_bits())
                .collect::<Vec<_>>()
        };
        assert!(run_on(warm) == run_on(Catenary::try_new(p).unwrap()));
    }
    assert!(cache.take_warnings().is_empty());
    let files = mode_files(&d);
    assert!(!files.is_empty());
    // A changed line (its stiffness, its mesh, its mode count) misses.
    let p = build::catenary_params(&small(&[]));
    for s in [
        small(&[("catenary.ei_n_m2", "2.7000001e5")]),
        small(&[("solver.elements_per_span", "5")]),
        small(&[("solver.modes", "60")]),
    ] {
        let (h, m, _) = cache.counts();
        Catenary::try_new_with(build::catenary_params(&s), store).unwrap();
        assert_eq!(cache.counts().0, h, "{:?} must miss", s.catenary);
        assert_eq!(cache.counts().1, m + 1);
    }
    // A corrupt entry: a warning, computed again, the same bits.
    let plain = mode_bits(&Catenary::try_new(p.clone()).unwrap());
    for f in &files {
        let b = std::fs::read(f).unwrap();
        std::fs::write(f, &b[..b.len() - 5]).unwrap();
    }
    let again = Catenary::try_new_with(p.clone(), store).unwrap();
    assert!(mode_bits(&again) == plain);
    let w = cache.take_warnings();
    assert!(w.iter().any(|w| w.contains("ignored and rebuilt")), "{w:?}");
    // Another build misses, and replaces the entry.
    let other = DiskCache::new(&d, "another build");
    Catenary::try_new_with(p, Some(&other as &dyn ModeStore)).unwrap();
    assert_eq!(other.counts(), (0, 1, 1));
    let _ = std::fs::remove_dir_all(&d);
}

/// A line file's line is kept by its assembled problem, not by the file: the same line in
/// another file (another name, another comment) reads the first one's modes.
#[test]
fn a_line_files_modes_are_kept_by_the_line_not_the_file() {
    let d = temp_dir("line-file");
    std::fs::create_dir_all(&d).unwrap();
    let mut line = String::from("format = 1\n");
    for k in 0..=12 {
        line += &format!(
            "\n[[supports]]\nx_m = {:?}\nk_eq_n_per_m = {:?}\nm_eq_kg = 7.0\n",
            8.5 * k as f64,
            6.0e5 + 1.0e4 * k as f64
        );
    }
    let scenario = |name: &str, text: &str| {
        let path = d.join(name);
        std::fs::write(&path, text).unwrap();
        let path = path.to_string_lossy().into_owned();
        Scenario::from_toml_with_overrides(
            None,
            &[
                ("catenary.line_file", path.as_str()),
                ("catenary.spans", "12"),
                ("stats.skip_start_spans", "4"),
                ("stats.skip_end_spans", "2"),
                ("train.start_m", "17"),
            ],
        )
        .unwrap()
    };
    let a = scenario("a.toml", &line);
    let b = scenario("b.toml", &format!("# the same line\n{line}"));
    let cache = DiskCache::new(d.join("cache"), "test build");
    let store = Some(&cache as &dyn ModeStore);
    let ca = Catenary::try_new_with(build::catenary_params(&a), store).unwrap();
    assert_eq!(cache.counts(), (0, 1, 0));
    let cb = Catenary::try_new_with(build::catenary_params(&b), store).unwrap();
    assert_eq!(cache.counts(), (1, 1, 0));
    assert!(mode_bits(&ca) == mode_bits(&cb));
    // Another stiffness at one support: another problem.
    let c = scenario(
        "c.toml",
        &line.replacen("k_eq_n_per_m = 610000.0", "k_eq_n_per_m = 610000.5", 1),
    );
    Catenary::try_new_with(build::catenary_params(&c), store).unwrap();
    assert_eq!(cache.counts(), (1, 2, 0));
    let _ = std::fs::remove_dir_all(&d);
}

/// A line whose window models take more than the cache's size, run twice in the same order (a
/// long sectioned line, every command solving its windows one after the other): the second
/// run reads the entries the first one kept instead of trimming each one away just before it
/// is needed again (least recently used with a cyclic order misses every time).
#[test]
fn modes_of_more_than_the_cache_holds_are_read_by_the_next_run() {
    let d = temp_dir("cyclic");
    // Entries of 100 payload bytes and a key of 8 bytes, a file of 169 bytes each (61 bytes
    // of header lines, 14 + 8 + 11 + 6 + 22): four of them do not fit in 600 bytes, three do.
    let run = || {
        let c = DiskCache::new(&d, "b").with_max_bytes(600);
        let store: &dyn ModeStore = &c;
        let mut hits = 0;
        for k in 0u64..4 {
            let key = k.to_le_bytes();
            match store.get(&key) {
                Some(v) => {
                    assert_eq!(v, vec![k as u8; 100], "entry {k}");
                    hits += 1;
                }
                None => store.put(&key, &[k as u8; 100]),
            }
        }
        assert!(c.take_warnings().is_empty());
        hits
    };
    assert_eq!(run(), 0);
    let sizes: Vec<u64> = std::fs::read_dir(&d)
        .unwrap()
        .flatten()
        .map(|e| e.metadata().unwrap().len())
        .collect();
    assert_eq!(
        sizes, [169; 3],
        "three entries kept, within the cache's size"
    );
    for second in 0..2 {
        let hits = run();
        assert_eq!(
            hits, 3,
            "run {second} after the first: the three entries kept read"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}
