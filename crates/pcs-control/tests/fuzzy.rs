//! Validation of the fuzzy gain scheduler and the fuzzy PID.

use pcs_control::fuzzy::{
    Defuzz, FuzzyPid, FuzzyPidConfig, FuzzyScheduler, MembershipKind, QueryTable, RuleBase, Term,
};
use pcs_control::{ControlInput, Controller};

#[path = "../src/test_rng.rs"]
mod test_rng;

fn trad(defuzz: Defuzz) -> FuzzyScheduler {
    FuzzyScheduler::new(RuleBase::traditional(), MembershipKind::LiuJinkun, defuzz)
}

/// Published test vectors: (E, EC) → (ΔKp, ΔKi, ΔKd), traditional tables, Liu Jinkun's membership
/// functions, 101-point centroid, to within 1e-3.
#[test]
fn published_test_vectors() {
    let s = trad(Defuzz::Centroid101);
    let cases: [([f64; 2], [f64; 3]); 8] = [
        ([0.0, 0.0], [0.0998, 0.0, -0.6902]),
        ([1.0, -1.0], [0.0, -0.0998, 0.0]),
        ([-1.0, 1.0], [-0.0998, 0.0998, -1.0879]),
        ([-2.5, 0.7], [0.5376, -0.5376, -1.5296]),
        ([2.0, 2.0], [-1.3547, 1.4819, 0.8000]),
        ([3.0, 3.0], [-2.4340, 2.4340, 2.4340]),
        ([-3.0, -3.0], [2.4340, -2.4340, 0.9998]),
        ([0.4, -1.6], [0.4733, -0.5120, -0.3141]),
    ];
    for ([e, ec], want) in cases {
        let got = s.infer(e, ec);
        for k in 0..3 {
            // Required: 1e-3. They also agree to the four printed decimals (half a unit of the
            // last place, 5e-5), which is checked too.
            assert!(
                (got[k] - want[k]).abs() <= 5e-5 + 1e-12,
                "({e}, {ec}) output {k}: got {:.5}, want {}",
                got[k],
                want[k]
            );
        }
    }
}

/// A table with `T[6−r][6−c] = −T[r][c]` (index r + c − 3, clamped): with the mirror-symmetric
/// Liu Jinkun membership set the inferred output must then be odd, f(−E, −EC) = −f(E, EC).
fn antisymmetric_table() -> [[Term; 7]; 7] {
    let mut t = [[Term::ZO; 7]; 7];
    for (r, row) in t.iter_mut().enumerate() {
        for (c, cell) in row.iter_mut().enumerate() {
            *cell = Term::ALL[(r + c).saturating_sub(3).min(6)];
        }
    }
    t
}

#[test]
fn antisymmetric_rules_give_odd_surface() {
    let t = antisymmetric_table();
    let rules = RuleBase {
        dkp: t,
        dki: t,
        dkd: t,
    };
    for defuzz in [Defuzz::Centroid101, Defuzz::Exact] {
        let s = FuzzyScheduler::new(rules, MembershipKind::LiuJinkun, defuzz);
        assert!(s.infer(0.0, 0.0)[0].abs() < 1e-12);
        for (e, ec) in [
            (0.3, -1.7),
            (2.2, 0.9),
            (-2.9, 2.5),
            (1.0, 1.0),
            (0.05, 0.0),
        ] {
            let a = s.infer(e, ec)[0];
            let b = s.infer(-e, -ec)[0];
            assert!((a + b).abs() < 1e-12, "{defuzz:?} ({e}, {ec}): {a} vs {b}");
            assert!(a.abs() > 1e-3, "non-trivial value expected at ({e}, {ec})");
        }
    }
}

#[test]
fn inputs_are_clamped_to_the_universe() {
    for defuzz in [Defuzz::Centroid101, Defuzz::Exact] {
        let s = trad(defuzz);
        assert_eq!(s.infer(10.0, -7.0), s.infer(3.0, -3.0));
        assert_eq!(s.infer(-1e9, 4.0), s.infer(-3.0, 3.0));
        assert_eq!(s.infer(f64::NAN, 0.0), s.infer(0.0, 0.0));
        for v in s.infer(1e300, -1e300) {
            assert!(v.is_finite() && v.abs() <= 3.0);
        }
    }
}

#[test]
fn corner_fires_a_single_rule() {
    // At (3, 3) only the rule (PB, PB) fires, with strength 1 (zmf/trimf vanish at ±3 except
    // PB = smf[1,3]). The traditional ΔKp cell is NB, the improved one PB: mirror images, so
    // the two outputs are exact negatives of each other.
    let t = trad(Defuzz::Exact);
    let i = FuzzyScheduler::new(
        RuleBase::improved(),
        MembershipKind::LiuJinkun,
        Defuzz::Exact,
    );
    let a = t.infer(3.0, 3.0)[0];
    let b = i.infer(3.0, 3.0)[0];
    assert!((a + b).abs() < 1e-12);
    // Exact centroid of PB = smf[1,3] (zero below 1): with s = y − 2 the spline is
    // μ = 0.5 + g(s), g odd, g(s) = 0.5 − (1 − s)²/2 on [0, 1]. Area = ∫ μ = 1;
    // ∫ y μ = 2·1 + ∫ s g(s) ds = 2 + 2·∫_0^1 s (0.5 − (1 − s)²/2) ds = 2 + 2·(1/4 − 1/24)
    // = 2 + 5/12, so the centroid is 29/12.
    assert!((b - 29.0 / 12.0).abs() < 1e-12, "{b}");
}

#[test]
fn tables_differ_exactly_where_the_paper_says() {
    let t = RuleBase::traditional();
    let i = RuleBase::improved();
    // ΔKi: the paper's Table 1 keeps the traditional table.
    assert_eq!(t.dki, i.dki);
    // ΔKd: identical except E = PM, EC = NM (PS in Table 1, NS in Liu Jinkun's table).
    for r in 0..7 {
        for c in 0..7 {
            if (r, c) == (5, 1) {
                assert_eq!((t.dkd[r][c], i.dkd[r][c]), (Term::NS, Term::PS));
            } else {
                assert_eq!(t.dkd[r][c], i.dkd[r][c], "ΔKd at {r},{c}");
            }
        }
    }
    // ΔKp: the paper's example, E = EC = PB: NB → PB.
    assert_eq!((t.dkp[6][6], i.dkp[6][6]), (Term::NB, Term::PB));
    // Cells that differ, counted by hand row by row from the two printed tables:
    // NB 4, NM 4, NS 3, ZO 3, PS 4, PM 7, PB 7 = 32.
    let per_row: Vec<usize> = (0..7)
        .map(|r| (0..7).filter(|&c| t.dkp[r][c] != i.dkp[r][c]).count())
        .collect();
    assert_eq!(per_row, vec![4, 4, 3, 3, 4, 7, 7]);
    // The improved ΔKp never asks for a smaller Kp: every cell is ZO or positive.
    assert!(i.dkp.iter().flatten().all(|&x| x >= Term::ZO));
}

/// Dense midpoint rule of the aggregated membership, independent of the scheduler's own
/// defuzzification (only its firing strengths are reused).
fn centroid_midpoint(s: &FuzzyScheduler, w: &[f64; 7], n: usize) -> f64 {
    let mfs = MembershipKind::LiuJinkun.terms();
    let h = 6.0 / n as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..n {
        let y = -3.0 + (i as f64 + 0.5) * h;
        let mu = (0..7)
            .map(|t| w[t].min(mfs[t].eval(y)))
            .fold(0.0f64, f64::max);
        num += y * mu;
        den += mu;
    }
    let _ = s;
    num / den
}

#[test]
fn exact_centroid_agrees_with_dense_quadrature() {
    let s = trad(Defuzz::Exact);
    let pts = [
        (0.0, 0.0),
        (0.4, -1.6),
        (-2.5, 0.7),
        (1.3, 2.1),
        (-0.7, -0.2),
        (2.9, -2.95),
    ];
    for (e, ec) in pts {
        let w = s.firing(e, ec);
        for (k, wk) in w.iter().enumerate() {
            let exact = s.defuzzify(wk);
            let mid = centroid_midpoint(&s, wk, 100_000);
            // Midpoint error is O(h²) = O(4e-9) at h = 6e-5, kinks included.
            assert!(
                (exact - mid).abs() < 1e-8,
                "({e},{ec}) k={k}: {exact} vs {mid}"
            );
        }
    }
}

/// Largest and mean |query table − full inference| over all three outputs, on an off-node
/// grid of step 0.025 (241 × 241 points: node, quarter, half and
/// three-quarter positions of the 61×61 grid).
fn query_table_error(s: &FuzzyScheduler, n: usize) -> (f64, f64) {
    let q = QueryTable::build(s, n).unwrap();
    let m = 241;
    let (mut worst, mut sum): (f64, f64) = (0.0, 0.0);
    for i in 0..m {
        let e = -3.0 + 6.0 * i as f64 / (m - 1) as f64;
        for j in 0..m {
            let ec = -3.0 + 6.0 * j as f64 / (m - 1) as f64;
            let a = q.lookup(e, ec);
            let b = s.infer(e, ec);
            for k in 0..3 {
                let d = (a[k] - b[k]).abs();
                worst = worst.max(d);
                sum += d;
            }
        }
    }
    (worst, sum / (3 * m * m) as f64)
}

#[test]
fn query_table_error_is_bounded() {
    // Measured (docs/control-pid-fuzzy.md gives the command): with the default 61×61 grid the
    // largest error is 0.182 (ΔKd near the corner E = 3, EC = −3, where weakly fired wide
    // terms bend the surface sharply); the mean error is far smaller. The bounds leave a
    // little margin; the second grid checks that the error falls with the spacing.
    for (i, rules) in [RuleBase::traditional(), RuleBase::improved()]
        .into_iter()
        .enumerate()
    {
        let s = FuzzyScheduler::new(rules, MembershipKind::LiuJinkun, Defuzz::Centroid101);
        let (max61, mean61) = query_table_error(&s, 61);
        eprintln!("rules {i}: 61x61: max {max61:.4} mean {mean61:.5}");
        assert!(max61 < 0.2, "{max61}");
        assert!(mean61 < MEAN61_BOUND, "{mean61}");
        if i == 0 {
            let (max121, mean121) = query_table_error(&s, 121);
            eprintln!("rules {i}: 121x121: max {max121:.4} mean {mean121:.5}");
            assert!(max121 < 0.11, "{max121}");
            assert!(mean121 < 0.5 * mean61, "{mean121} vs {mean61}");
        }
    }
}

const MEAN61_BOUND: f64 = 0.002;

#[test]
fn scheduler_sees_reference_minus_output() {
    // Ke = 1, Kec = 0 (EC = 0): e = +2 N (force above target) must reach the tables as E = −2.
    // Row E = NM of the traditional ΔKp table around EC = ZO reads PM PS PS (and its
    // neighbours NB: PM PM PS, NS: PM PS ZO): ΔKp > 0, so Kp rises above Kp0. For e = −2 N
    // (E = +2, rows PS/PM/PB: ZO NS NS / NM NM NM / NM NM NM) ΔKp < 0.
    let cfg = FuzzyPidConfig {
        ke: 1.0,
        kec: 0.0,
        ..FuzzyPidConfig::traditional()
    };
    let mut f = FuzzyPid::try_new(cfg, 0.001).unwrap();
    let s = f.scheduler().clone();
    let u = f.step(&ControlInput::error(2.0));
    assert!(u < 0.0, "force above target must lower the head: u = {u}");
    let d = s.infer(-2.0, 0.0);
    assert!(d[0] > 0.1);
    let g = f.gains().unwrap();
    assert_eq!(g.kp, 3.7 + 0.37 * d[0]);
    assert_eq!(g.ki, 7.5 + 0.75 * d[1]);
    assert_eq!(g.kd, 0.0049 + 0.00049 * d[2]);
    assert!(g.kp > 3.7);
    f.reset();
    f.step(&ControlInput::error(-2.0));
    assert!(f.gains().unwrap().kp < 3.7);
    assert_eq!(f.delta(), s.infer(2.0, 0.0));
}

#[test]
fn zero_delta_factors_reduce_to_the_pid() {
    use pcs_control::pid::{Pid, PidParams};
    let cfg = FuzzyPidConfig {
        k_dp: 0.0,
        k_di: 0.0,
        k_dd: 0.0,
        ..FuzzyPidConfig::improved()
    };
    let mut f = FuzzyPid::try_new(cfg, 0.001).unwrap();
    let mut p = Pid::try_new(PidParams::paper(0.001)).unwrap();
    for k in 0..200 {
        let e = 20.0 * (0.07 * k as f64).sin() + 3.0;
        assert_eq!(
            f.step(&ControlInput::error(e)).to_bits(),
            p.step(&ControlInput::error(e)).to_bits()
        );
    }
}

#[test]
fn gains_are_clamped_at_zero_and_scaled() {
    // Kp0 = 0 with K_Δp = 1: any negative ΔKp must give Kp = 0, not a negative gain.
    let cfg = FuzzyPidConfig {
        kp0: 0.0,
        k_dp: 1.0,
        ke: 1.0,
        kec: 0.0,
        gain_scale: 0.5,
        ..FuzzyPidConfig::traditional()
    };
    let mut f = FuzzyPid::try_new(cfg, 0.001).unwrap();
    f.step(&ControlInput::error(-2.0)); // E = +2: ΔKp < 0 (see above)
    let g = f.gains().unwrap();
    assert_eq!(g.kp, 0.0);
    assert_eq!(g.ki, 0.5 * (7.5 + 0.75 * f.delta()[1]));
}

#[test]
fn query_table_setting_tracks_full_inference() {
    let full = FuzzyPidConfig::improved();
    let fast = FuzzyPidConfig {
        use_query_table: true,
        ..full
    };
    let mut a = FuzzyPid::try_new(full, 0.001).unwrap();
    let mut b = FuzzyPid::try_new(fast, 0.001).unwrap();
    assert!(a.query_table().is_none() && b.query_table().is_some());
    for k in 0..500 {
        let e = 25.0 * (0.013 * k as f64).sin();
        a.step(&ControlInput::error(e));
        b.step(&ControlInput::error(e));
        let (ga, gb) = (a.gains().unwrap(), b.gains().unwrap());
        // |ΔKp error| < 0.05 (the table bound) times K_Δp = 0.37.
        assert!((ga.kp - gb.kp).abs() < 0.05 * 0.37);
    }
}

#[test]
fn invalid_config_is_named() {
    let base = FuzzyPidConfig::improved();
    let cases = [
        (FuzzyPidConfig { ke: -1.0, ..base }, "control.ke"),
        (
            FuzzyPidConfig {
                kec: f64::NAN,
                ..base
            },
            "control.kec",
        ),
        (
            FuzzyPidConfig {
                k_dd: -1e-3,
                ..base
            },
            "control.k_dd",
        ),
        (
            FuzzyPidConfig {
                kp0: f64::INFINITY,
                ..base
            },
            "control.kp0",
        ),
        (
            FuzzyPidConfig {
                gain_scale: -1.0,
                ..base
            },
            "control.gain_scale",
        ),
        (
            FuzzyPidConfig {
                use_query_table: true,
                query_table_n: 1,
                ..base
            },
            "control.query_table_n",
        ),
        (
            FuzzyPidConfig {
                output_limit_nm: Some(-5.0),
                ..base
            },
            "control.output_limit_nm",
        ),
    ];
    for (cfg, name) in cases {
        let msg = FuzzyPid::try_new(cfg, 0.001).unwrap_err().to_string();
        assert!(msg.starts_with(name), "{msg}");
    }
    let msg = FuzzyPid::try_new(base, 0.0).unwrap_err().to_string();
    assert!(msg.starts_with("control.sample_time_ms"), "{msg}");
}

#[test]
fn surface_covers_the_grid() {
    let s = trad(Defuzz::Centroid101);
    let v = s.surface(0, 13);
    assert_eq!(v.len(), 169);
    assert_eq!((v[0].0, v[0].1), (-3.0, -3.0));
    assert_eq!((v[168].0, v[168].1), (3.0, 3.0));
    assert!((v[168].2 - s.infer(3.0, 3.0)[0]).abs() == 0.0);
    assert!(s.surface(3, 13).is_empty());
}

/// Cost of one controller update (run with `--release -- --ignored --nocapture`). The default
/// (101-point) and query-table paths must be well under 1 % of Ts = 1 ms, i.e. < 10 µs; the
/// exact centroid is an offline/reference option and is only reported.
#[test]
#[ignore]
fn bench_update_cost() {
    use std::time::Instant;
    let mut costs = Vec::new();
    for (name, defuzz, table) in [
        ("full, 101-point", Defuzz::Centroid101, false),
        ("full, exact", Defuzz::Exact, false),
        ("query table 61x61", Defuzz::Centroid101, true),
    ] {
        let cfg = FuzzyPidConfig {
            defuzz,
            use_query_table: table,
            ..FuzzyPidConfig::improved()
        };
        let mut f = FuzzyPid::try_new(cfg, 0.001).unwrap();
        let n = 200_000;
        let t0 = Instant::now();
        let mut acc = 0.0;
        for k in 0..n {
            acc += f.step(&ControlInput::error(25.0 * (0.0131 * k as f64).sin()));
        }
        let per = t0.elapsed().as_secs_f64() / n as f64;
        eprintln!("{name}: {:.3} us per update (checksum {acc:.3})", per * 1e6);
        costs.push(per);
    }
    assert!(costs[0] < 10e-6 && costs[2] < 10e-6, "{costs:?}");
}

/// A straightforward Mamdani inference with MATLAB's 101-point centroid, written from the
/// definitions (min for AND and implication, max for aggregation, `Σ y μ / Σ μ` over
/// `y_i = −3 + 6 i / 100`, every point, one output at a time). The membership functions are the
/// library's, which have their own hand-value tests.
fn reference_infer(rules: &RuleBase, kind: MembershipKind, e: f64, ec: f64) -> [f64; 3] {
    let clamp = |x: f64| if x.is_nan() { 0.0 } else { x.clamp(-3.0, 3.0) };
    let terms = kind.terms();
    let (e, ec) = (clamp(e), clamp(ec));
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let table = rules.table(k).unwrap();
        let mut w = [0.0f64; 7];
        for r in 0..7 {
            for c in 0..7 {
                let t = table[r][c].index();
                w[t] = w[t].max(terms[r].eval(e).min(terms[c].eval(ec)));
            }
        }
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..=100 {
            let y = -3.0 + 6.0 * i as f64 / 100.0;
            let mu = (0..7)
                .map(|t| w[t].min(terms[t].eval(y)))
                .fold(0.0, f64::max);
            num += y * mu;
            den += mu;
        }
        *o = if den > 0.0 { num / den } else { 0.0 };
    }
    out
}

#[test]
fn fast_inference_equals_the_straightforward_reference() {
    let mut rnd = test_rng::uniform(0x9e37_79b9_7f4a_7c15);
    // Random points over [−4.5, 4.5]² (a third of them saturated), the universe edges and
    // beyond, the term peaks, and non-finite inputs.
    let mut pts: Vec<(f64, f64)> = (0..4000)
        .map(|_| (9.0 * rnd() - 4.5, 9.0 * rnd() - 4.5))
        .collect();
    let special = [
        -3.0,
        3.0,
        -3.0 - 1e-12,
        3.0 + 1e-12,
        1e300,
        -1e300,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        -2.0,
        -1.0,
        0.0,
        1.0,
        2.0,
        2.9999999,
    ];
    for &x in &special {
        for &y in &special {
            pts.push((x, y));
        }
    }
    for rules in [RuleBase::traditional(), RuleBase::improved()] {
        for kind in [MembershipKind::LiuJinkun, MembershipKind::Triangles] {
            let s = FuzzyScheduler::new(rules, kind, Defuzz::Centroid101);
            let mut identical = 0;
            for &(e, ec) in &pts {
                let fast = s.infer(e, ec);
                let want = reference_infer(&rules, kind, e, ec);
                for k in 0..3 {
                    let tol = 1e-12 * want[k].abs().max(1e-300);
                    assert!(
                        (fast[k] - want[k]).abs() <= tol,
                        "{kind:?} ({e}, {ec}) output {k}: {} vs {}",
                        fast[k],
                        want[k]
                    );
                    identical += usize::from(fast[k] == want[k]);
                }
            }
            // The fast path keeps every sum's order of operations, so it is in fact exact.
            assert_eq!(identical, 3 * pts.len(), "{kind:?}");
        }
    }
}
