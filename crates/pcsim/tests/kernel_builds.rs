//! Whole runs of the plant give the same bits with every build of the catenary's modal pass
//! that this CPU runs (scalar, AVX2, AVX-512): the contact force and the wire height of every
//! step and the catenary's displacement at a few mesh nodes every 500 steps, for the lumped
//! pantograph without and with contact damping and for the multibody pantograph, on the
//! default line (275 modes) and with 77 modes (neither a multiple of 4 nor of 8).
//!
//! One test in a file of its own: the build is chosen for the whole process.

use pcs_model::catenary::{use_kernel_build, KernelBuild};
use pcs_sim::scenario::Scenario;

fn scenario(pairs: &[(&str, &str)]) -> Scenario {
    Scenario::from_toml_with_overrides(None, pairs).expect("valid scenario")
}

/// The run's history as bits.
fn history(s: &Scenario, cat: &std::sync::Arc<pcs_model::catenary::Catenary>) -> Vec<u64> {
    let plant = pcs_sim::build::plant(s, cat.clone()).expect("plant");
    let steps = plant.steps_until(cat.length_m() - 1e-9);
    let mut st = plant.initial_state().expect("initial state");
    let mut out = Vec::new();
    for k in 0..steps {
        plant.step(&mut st, 0.0).expect("a stable run");
        out.push(st.force_n.to_bits());
        out.push(st.wire_height_m.to_bits());
        if k % 500 == 0 {
            for node in [3, 40, 101] {
                out.push(cat.node_displacement(&st.catenary, node).to_bits());
            }
        }
    }
    out
}

#[test]
fn whole_runs_are_the_same_bits_with_every_build() {
    let builds = KernelBuild::available();
    if builds.len() < KernelBuild::ALL.len() {
        eprintln!("only {builds:?} run on this CPU");
    }
    for modes in [None, Some("77")] {
        let extra: Vec<(&str, &str)> = modes.map(|m| ("solver.modes", m)).into_iter().collect();
        let with = |p: &[(&str, &str)]| scenario(&[&extra[..], p].concat());
        let cat = pcs_sim::build::catenary(&with(&[])).expect("catenary");
        assert_eq!(cat.modes(), modes.map_or(275, |m| m.parse().unwrap()));
        for case in [
            vec![],
            vec![("contact.damping_n_s_per_m", "50")],
            vec![("pantograph.preset", "multibody")],
        ] {
            let s = with(&case);
            let runs: Vec<Vec<u64>> = builds
                .iter()
                .map(|&b| {
                    use_kernel_build(Some(b)).expect("a build of this CPU");
                    history(&s, &cat)
                })
                .collect();
            use_kernel_build(None).expect("the default");
            assert!(runs[0].len() > 1000 && runs[0].iter().any(|&x| f64::from_bits(x) != 0.0));
            for (b, r) in builds.iter().zip(&runs).skip(1) {
                let first = runs[0].iter().zip(r).position(|(x, y)| x != y);
                assert_eq!(
                    first, None,
                    "{b:?} differs from scalar: {case:?}, {modes:?} modes"
                );
            }
        }
    }
    // A build the CPU cannot run is refused with an error naming it.
    for b in KernelBuild::ALL {
        if !b.supported() {
            let e = use_kernel_build(Some(b)).unwrap_err().to_string();
            assert!(e.contains(b.name()), "{e}");
        }
    }
}
