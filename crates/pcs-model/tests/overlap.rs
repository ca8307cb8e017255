//! Overlap spans: two rails over one span (`catenary::rails`), checked against the single-rail
//! model and hand-computed results. `cargo test --release -p pcs-model --test overlap --
//! --nocapture` prints the figures.

use pcs_model::catenary::line::{LineLayout, OverlapSpec};
use pcs_model::catenary::points::PointsAffine;
use pcs_model::catenary::sections::SectionParams;
use pcs_model::catenary::{
    static_sag, Catenary, CatenaryParams, CatenaryProperties, ModeSelection,
};
use pcs_model::contact::{Affine, ContactLaw};
use pcs_model::pantograph::lumped::{LumpedPantograph, LumpedParams};
use pcs_model::pantograph::Pantograph;
use pcs_model::plant::{Plant, PlantParams, PlantState, Trailing};
use std::sync::Arc;

const SPAN: f64 = 8.5;
const DT: f64 = 1e-4;

/// The nominal rail on `spans` spans of 8.5 m without busbar joints, with `overlaps`.
fn params(spans: usize, overlaps: Vec<OverlapSpec>) -> CatenaryParams {
    let props = CatenaryProperties::default();
    let mut line = LineLayout::uniform(
        spans,
        SPAN,
        props.k_eq_n_per_m,
        props.m_eq_kg,
        0.0,
        12.0,
        0.0,
    );
    line.overlaps = overlaps;
    let mut p = CatenaryParams::uniform(spans, props, 10, ModeSelection::CutoffHz(60.0));
    p.line = Some(Arc::new(line));
    p
}

/// The wire at two points at rest: static heights `h` (m), compliance matrix `c` (m/N).
fn at_rest(h: [f64; 2], c: &[f64]) -> PointsAffine {
    PointsAffine {
        height0: h.to_vec(),
        rate0: vec![0.0; 2],
        height_per_n: c.to_vec(),
        rate_per_n: vec![0.0; 4],
    }
}

fn overlap(span: usize, ending: (f64, f64), starting: (f64, f64)) -> OverlapSpec {
    OverlapSpec {
        span,
        ending_rise_m: ending.0,
        ending_ramp_m: ending.1,
        starting_rise_m: starting.0,
        starting_ramp_m: starting.1,
    }
}

fn plant(p: CatenaryParams, start_m: f64) -> Plant {
    plant_at(p, start_m, 200.0)
}

fn plant_at(p: CatenaryParams, start_m: f64, kmh: f64) -> Plant {
    train(p, start_m, kmh, &[])
}

/// The three-mass lumped pantograph of these tests.
fn lumped() -> Pantograph {
    Pantograph::Lumped(
        LumpedPantograph::try_new(
            LumpedParams {
                masses_kg: vec![7.51, 5.855, 4.645],
                stiffness_n_per_m: vec![8380.0, 6200.0, 80.0],
                damping_n_s_per_m: vec![0.0, 0.0, 70.0],
                uplift_n: 108.8,
                control_mass: 2,
                lever_m_per_rad: 1.0,
            },
            DT,
        )
        .unwrap(),
    )
}

/// A train of pantographs on the line of `p`: the leading one at `start_m`, one more at each of
/// `offsets` (m) behind it (none: the one-pantograph plant).
fn train(p: CatenaryParams, start_m: f64, kmh: f64, offsets: &[f64]) -> Plant {
    train_with(p, start_m, kmh, offsets, ContactLaw::default())
}

/// [`train`] with the contact law `contact`.
fn train_with(
    p: CatenaryParams,
    start_m: f64,
    kmh: f64,
    offsets: &[f64],
    contact: ContactLaw,
) -> Plant {
    train_on(
        Arc::new(Catenary::try_new(p).unwrap()),
        start_m,
        kmh,
        offsets,
        contact,
    )
}

/// [`train_with`] on the catenary `cat`.
fn train_on(
    cat: Arc<Catenary>,
    start_m: f64,
    kmh: f64,
    offsets: &[f64],
    contact: ContactLaw,
) -> Plant {
    let params = PlantParams {
        speed_m_s: kmh / 3.6,
        accel_m_s2: 0.0,
        start_m,
        dt_s: DT,
        contact,
    };
    if offsets.is_empty() {
        return Plant::try_new(cat, lumped(), params).unwrap();
    }
    let trailing = offsets
        .iter()
        .map(|&offset_m| Trailing {
            offset_m,
            pantograph: lumped(),
        })
        .collect();
    Plant::try_new_multi(cat, lumped(), trailing, params).unwrap()
}

/// Runs `with` (a line whose starting rail over an overlap span is raised far away) and `alone`
/// (its ending rail alone) side by side until the leading pantograph is at `until_m` (m: the
/// span's middle, where the starting rail is still 0.25 m above the nominal height), calling `each`
/// on both states after every step: the largest difference of any pantograph's force (N, the
/// start included), the steps with the leading one over the span and the steps run; the far
/// rail is never touched.
fn far_against_alone(
    with: &Plant,
    alone: &Plant,
    until_m: f64,
    mut each: impl FnMut(&PlantState, &PlantState),
) -> (f64, usize, u64) {
    let np = with.pantographs();
    let (mut a, mut b) = (
        with.initial_state().unwrap(),
        alone.initial_state().unwrap(),
    );
    let difference = |a: &PlantState, b: &PlantState| {
        (0..np)
            .map(|i| (of(a, i).0 - of(b, i).0).abs())
            .fold(0.0, f64::max)
    };
    let mut worst = difference(&a, &b);
    let mut on_two = 0;
    let steps = with.steps_until(until_m);
    let trailing = vec![0.0; np - 1];
    for _ in 0..steps {
        if np == 1 {
            with.step(&mut a, 0.0).unwrap();
            alone.step(&mut b, 0.0).unwrap();
        } else {
            with.step_multi(&mut a, 0.0, &trailing).unwrap();
            alone.step_multi(&mut b, 0.0, &trailing).unwrap();
        }
        worst = worst.max(difference(&a, &b));
        if let Some([_, fb]) = a.overlap_forces_n {
            assert_eq!(fb, 0.0, "the far rail is never touched");
            on_two += 1;
        }
        each(&a, &b);
    }
    (worst, on_two, steps)
}

/// With the starting rail raised far away over the whole overlap span (1 m at its start, never
/// touched before mid-span), the run on the ending rail equals the run on that rail alone (the
/// line ending at the overlap's last support), to 1e-9 N: the rails are structurally
/// independent.
#[test]
fn a_far_starting_rail_is_the_ending_rail_alone() {
    // Overlap span 8: supports 8 and 9 (68 to 76.5 m); the ending rail is the 9-span line.
    let with = plant(params(16, vec![overlap(8, (0.05, 3.0), (1.0, SPAN))]), 17.0);
    let alone = plant(params(9, Vec::new()), 17.0);
    let (worst, steps_on_two, steps) =
        far_against_alone(&with, &alone, 68.0 + SPAN / 2.0, |_, _| {});
    println!(
        "far starting rail against the ending rail alone: worst force difference {worst:.3e} N over {steps} steps ({steps_on_two} over the overlap span)"
    );
    assert!(steps_on_two > 300, "{steps_on_two}");
    assert!(worst < 1e-9, "{worst:e} N");
}

/// The static sag of each rail of the unfolded beam (its finite-element solve on rigid
/// supports) equals the three-moment sag of that rail's own line, to 1e-9 of the largest sag.
#[test]
fn each_rail_sags_as_its_own_beam() {
    let p = params(16, vec![overlap(8, (0.05, 3.0), (0.05, 3.0))]);
    let cat = Catenary::try_new(p).unwrap();
    let rails = cat.rails().expect("two rails");
    assert_eq!(rails.rails.len(), 2);
    let own = [
        static_sag(&params(9, Vec::new())),
        static_sag(&params(8, Vec::new())),
    ];
    let mut worst: f64 = 0.0;
    let mut max: f64 = 0.0;
    for (r, rail) in rails.rails.iter().enumerate() {
        let n = 2000;
        for i in 0..=n {
            let x = rail.start_m + (rail.end_m - rail.start_m) * i as f64 / n as f64;
            let u = rails.model_position(x, r);
            let w = cat.sag().height(u);
            let w_own = own[r].height(x - rail.start_m);
            worst = worst.max((w - w_own).abs());
            max = max.max(w_own.abs());
        }
    }
    println!("rail sag against its own beam's: worst {worst:.3e} m (max sag {max:.3e} m)");
    // The overlap span sags as the end span of each rail, more than a span of one continuous
    // rail there.
    let x = 68.0 + SPAN / 2.0;
    let continuous = static_sag(&params(16, Vec::new())).height(x);
    let ending = cat.sag().height(rails.model_position(x, 0));
    let starting = cat.sag().height(rails.model_position(x, 1));
    println!(
        "sag at mid-overlap: ending rail {:.3} mm, starting rail {:.3} mm, one continuous rail {:.3} mm",
        ending * 1e3,
        starting * 1e3,
        continuous * 1e3
    );
    assert!(ending.abs() > 2.0 * continuous.abs() && starting.abs() > 2.0 * continuous.abs());
    assert!(worst < 1e-9 * max, "{worst:e} m of {max:e} m");
    // The band of the unfolded beam keeps its half-bandwidth.
    assert_eq!(cat.matrices().0.bandwidth(), 3);
    // The gap between the rails (1 m) is not an element: the shortest element is the spans'
    // (0.85 m with 10 a span; 2.125 m with 4, longer than the gap).
    assert_eq!(cat.mesh().breaks.len(), 1);
    assert!((cat.mesh().shortest_element_m() - SPAN / 10.0).abs() < 1e-12);
    let mut long = params(16, vec![overlap(8, (0.05, 3.0), (0.05, 3.0))]);
    long.elements_per_span = 4;
    let cat = Catenary::try_new(long).unwrap();
    assert!((cat.mesh().shortest_element_m() - SPAN / 4.0).abs() < 1e-12);
}

/// At mid-overlap, where both rails are at their nominal height, a head held at a fixed height
/// shares its force between the rails by their stiffness: F_p = kc (H − h_p) / (1 + kc c_p)
/// with c_p each rail's static point compliance (no cross compliance: the rails are
/// independent).
#[test]
fn mid_overlap_shares_the_force_by_stiffness() {
    let mut p = params(16, vec![overlap(8, (0.05, 3.0), (0.05, 3.0))]);
    // A soft suspension at the overlap's first support: only the ending rail hangs on it (the
    // starting rail is pinned there), so the two rails differ in stiffness.
    let mut line = (**p.line.as_ref().unwrap()).clone();
    line.supports[8].k_n_per_m = 1.0e5;
    p.line = Some(Arc::new(line));
    let cat = Catenary::try_new(p).unwrap();
    let rails = cat.rails().unwrap();
    let x = 68.0 + SPAN / 2.0;
    let us = [rails.model_position(x, 0), rails.model_position(x, 1)];
    let c = cat.static_compliances(&us);
    assert!(
        c[1].abs() < 1e-9 * c[0] && c[2].abs() < 1e-9 * c[3],
        "{c:?}"
    );
    let h = [cat.static_height(us[0]).0, cat.static_height(us[1]).0];
    let head_h = h[0].max(h[1]) + 2e-3;
    let law = ContactLaw::default();
    let wire = at_rest(h, &c);
    let head = Affine {
        height0: head_h,
        ..Affine::default()
    };
    let f = law.solve_pair(&head, &wire).expect("a solution");
    let kc = law.stiffness;
    for p in 0..2 {
        let hand = kc * (head_h - h[p]) / (1.0 + kc * c[p * 2 + p]);
        println!(
            "rail {p}: compliance {:.4e} m/N, static height {:.4e} m, force {:.6} N (hand {hand:.6} N)",
            c[p * 2 + p],
            h[p],
            f[p]
        );
        assert!(
            (f[p] - hand).abs() < 1e-9 * hand,
            "rail {p}: {} against {hand}",
            f[p]
        );
    }
    // On the ending rail's ramp (2 m into its 3 m, 22 mm up) a head 1 mm above the starting
    // rail meets only the starting rail: the force of the one-rail law.
    let x = 75.5;
    let us = [rails.model_position(x, 0), rails.model_position(x, 1)];
    let c = cat.static_compliances(&us);
    let h = [cat.static_height(us[0]).0, cat.static_height(us[1]).0];
    assert!(h[0] > h[1] + 0.02, "{h:?}");
    let wire = at_rest(h, &c);
    let head = Affine {
        height0: h[1] + 1e-3,
        height_per_n: -1e-5,
        ..Affine::default()
    };
    let f = law.solve_pair(&head, &wire).unwrap();
    let one = law.solve(
        &head,
        &Affine {
            height0: h[1],
            height_per_n: c[3],
            ..Affine::default()
        },
    );
    assert_eq!(f[0], 0.0);
    assert!((f[1] - one).abs() < 1e-9 * one, "{f:?} against {one}");
}

/// A pantograph running through the overlap span hands its force over from the ending rail to
/// the starting one: all of it on the ending rail before the span, on the starting rail after,
/// both in contact over part of it, and the total force changes by less than 1 N from one step
/// of 0.1 ms to the next (measured 0.89 N; 0.31 N on one rail), at 100 km/h with the line
/// file's default ramps.
#[test]
fn the_force_hands_over_continuously() {
    // The line file's default ramps (20 mm over 70 % of the span) at 100 km/h.
    let ramp = (0.02, 0.7 * SPAN);
    let plant = plant_at(params(16, vec![overlap(8, ramp, ramp)]), 17.0, 100.0);
    let mut s = plant.initial_state().unwrap();
    let (mut jump_in, mut jump_out): (f64, f64) = (0.0, 0.0);
    let mut prev = s.force_n;
    let mut both = 0;
    let (mut min_in, mut max_in) = (f64::INFINITY, f64::NEG_INFINITY);
    for _ in 0..plant.steps_until(110.0) {
        plant.step(&mut s, 0.0).unwrap();
        let d = (s.force_n - prev).abs();
        prev = s.force_n;
        let x = s.position_m;
        if (68.0..76.5).contains(&x) {
            jump_in = jump_in.max(d);
            min_in = min_in.min(s.force_n);
            max_in = max_in.max(s.force_n);
            let [fa, fb] = s.overlap_forces_n.expect("two rails over the overlap span");
            assert!((fa + fb - s.force_n).abs() <= 1e-12 * s.force_n);
            if fa > 0.0 && fb > 0.0 {
                both += 1;
            }
        } else {
            assert!(s.overlap_forces_n.is_none());
            if (34.0..68.0).contains(&x) || (76.5..110.0).contains(&x) {
                jump_out = jump_out.max(d);
            }
        }
    }
    println!(
        "largest step-to-step change of the total force: {jump_in:.4} N over the overlap span, {jump_out:.4} N on one rail; force over the span {min_in:.2} to {max_in:.2} N; {both} steps with both rails in contact"
    );
    assert!(both > 100, "{both}");
    assert!(min_in > 0.0, "contact kept over the overlap span");
    // No jump: at this step (0.1 ms) the total force changes by less than 1 N a step over the
    // overlap span (the entry and the exit included; on one rail the largest change is 0.3 N).
    assert!(jump_in < 1.0, "{jump_in} N");
}

/// Steeper ramps (50 mm over 3 m) at 200 km/h: the pantograph loses contact over the overlap
/// span (the force falls to 0 there), while before the span it stays in contact.
#[test]
fn steep_ramps_at_200_kmh_lose_contact_over_the_span() {
    let steep = (0.05, 3.0);
    let plant = plant(params(16, vec![overlap(8, steep, steep)]), 17.0);
    let mut s = plant.initial_state().unwrap();
    let (mut before, mut over, mut peak) = (f64::INFINITY, f64::INFINITY, 0.0f64);
    for _ in 0..plant.steps_until(76.5) {
        plant.step(&mut s, 0.0).unwrap();
        if (34.0..68.0).contains(&s.position_m) {
            before = before.min(s.force_n);
        } else if s.position_m >= 68.0 {
            over = over.min(s.force_n);
            peak = peak.max(s.force_n);
        }
    }
    println!(
        "50 mm over 3 m at 200 km/h: least force {before:.2} N before the span, {over:.2} N over it (largest {peak:.1} N)"
    );
    assert!(before > 50.0 && over == 0.0, "{before} {over}");
}

/// Two overlap spans make three rails: the middle rail's sag is that of its own line (supports 6
/// to 15), the supports of the line map to the rail running there, and a run at 100 km/h passes
/// both overlaps in contact, on two rails over each span and on one elsewhere.
#[test]
fn two_overlaps_make_three_rails() {
    let ramp = (0.02, 0.7 * SPAN);
    let p = params(24, vec![overlap(6, ramp, ramp), overlap(14, ramp, ramp)]);
    let plant = plant_at(p, 17.0, 100.0);
    let cat = plant.catenary().clone();
    let rails = cat.rails().unwrap();
    assert_eq!(rails.rails.len(), 3);
    assert_eq!(rails.rails[1].supports, (6, 15));
    let own = static_sag(&params(9, Vec::new()));
    let mut worst: f64 = 0.0;
    for i in 0..=900 {
        let x = 51.0 + 76.5 * i as f64 / 900.0;
        let w = cat.sag().height(rails.model_position(x, 1));
        worst = worst.max((w - own.height(x - 51.0)).abs());
    }
    assert!(worst < 1e-12, "{worst:e} m");
    // Each support of the line is a node of the rail running there, at its position.
    for (k, &node) in cat.line_support_nodes().iter().enumerate() {
        assert!(
            (cat.node_line_position(node) - k as f64 * SPAN).abs() < 1e-9,
            "{k}"
        );
    }
    let mut s = plant.initial_state().unwrap();
    let (mut min, mut two) = (f64::INFINITY, 0);
    for _ in 0..plant.steps_until(190.0) {
        plant.step(&mut s, 0.0).unwrap();
        let x = s.position_m;
        let over = (51.0..59.5).contains(&x) || (119.0..127.5).contains(&x);
        assert_eq!(s.overlap_forces_n.is_some(), over, "{x}");
        if over {
            two += 1;
        }
        if x > 34.0 {
            min = min.min(s.force_n);
        }
    }
    println!("two overlaps at 100 km/h: least force {min:.2} N, {two} steps on two rails");
    assert!(min > 0.0);
}

/// Pantograph `i`'s (0: the leading one) force (N), position (m) and rail forces over an
/// overlap span in a plant state.
fn of(s: &PlantState, i: usize) -> (f64, f64, Option<[f64; 2]>) {
    match i {
        0 => (s.force_n, s.position_m, s.overlap_forces_n),
        _ => {
            let t = &s.trailing[i - 1];
            (t.force_n, t.position_m, t.overlap_forces_n)
        }
    }
}

/// Three rails (overlap spans 51 to 59.5 m and 85 to 93.5 m on a line of 24 spans), the line
/// file's default ramps.
fn three_rails() -> CatenaryParams {
    let ramp = (0.02, 0.7 * SPAN);
    params(24, vec![overlap(6, ramp, ramp), overlap(10, ramp, ramp)])
}

/// Two pantographs, one of them over an overlap span while the other runs on a rail neither
/// rail of that span touches: the rails are structurally independent, so the one over the
/// span equals a run of that pantograph alone (the same start), every step's force within
/// 1e-9 N, its two rails' forces included. Both ways: the leading pantograph (from 60 m, on the
/// middle rail) through the second overlap span while the trailing one (50 m behind) is still
/// on the first rail, and the trailing one (from 40 m, 60 m behind) through the first span
/// while the leading one runs on the third rail; the first again with a contact damping of
/// 30 N s/m (the rates of the two-rail solve). The test can fail: with the trailing
/// pantograph 20 m behind the leading one, which comes onto the middle rail while the leading
/// one still runs on it, the leading one's force differs from its run alone by more than
/// 1e-3 N.
#[test]
fn a_pantograph_on_another_rail_leaves_the_overlap_run_alone() {
    // (leading start, offset, the pantograph compared, its start, its position at the end,
    // the contact damping)
    let cases: [(f64, f64, usize, f64, f64, f64); 4] = [
        (60.0, 50.0, 0, 60.0, 100.0, 0.0),
        (100.0, 60.0, 1, 40.0, 84.0, 0.0),
        (60.0, 50.0, 0, 60.0, 100.0, 30.0),
        (60.0, 20.0, 0, 60.0, 100.0, 0.0),
    ];
    for (k, &(start, offset, who, alone_start, until, damping)) in cases.iter().enumerate() {
        let contact = ContactLaw {
            damping,
            ..ContactLaw::default()
        };
        let two = train_with(three_rails(), start, 100.0, &[offset], contact);
        let one = train_with(three_rails(), alone_start, 100.0, &[], contact);
        let (mut a, mut b) = (two.initial_state().unwrap(), one.initial_state().unwrap());
        let mut worst: f64 = (of(&a, who).0 - b.force_n).abs();
        let mut worst_at = alone_start;
        let mut on_two = 0;
        let mut steps = 0;
        while of(&a, who).1 < until {
            two.step_multi(&mut a, 0.0, &[0.0]).unwrap();
            one.step(&mut b, 0.0).unwrap();
            let (f, x, split) = of(&a, who);
            assert!((x - b.position_m).abs() < 1e-9, "{x} {}", b.position_m);
            if (f - b.force_n).abs() > worst {
                (worst, worst_at) = ((f - b.force_n).abs(), x);
            }
            assert_eq!(split.is_some(), b.overlap_forces_n.is_some(), "at {x} m");
            if let (Some(p), Some(q)) = (split, b.overlap_forces_n) {
                worst = worst.max((p[0] - q[0]).abs()).max((p[1] - q[1]).abs());
                on_two += 1;
            }
            steps += 1;
        }
        println!(
            "case {k}: pantograph {} of two (offset {offset} m, contact damping {damping} N s/m) against its run alone: worst force difference {worst:.3e} N (at {worst_at:.2} m) over {steps} steps ({on_two} over an overlap span)",
            who + 1
        );
        assert!(on_two > 250, "{on_two}");
        if k < 3 {
            assert!(worst < 1e-9, "case {k}: {worst:e} N");
        } else {
            assert!(worst > 1e-3, "the coupled case differs: {worst:e} N");
        }
    }
}

/// With the starting rail raised far away over the whole overlap span (1 m at its start), two
/// pantographs on the line equal the same two on the ending rail alone (the line cut at the
/// overlap's last support): every step's force of each within 1e-9 N up to the leading one's
/// mid-span, the far rail never touched (the two-rail solve of each pantograph with its own
/// gaps, the other one's force through the wire).
#[test]
fn a_far_starting_rail_is_the_ending_rail_alone_with_two_pantographs() {
    let with = train(
        params(16, vec![overlap(8, (0.05, 3.0), (1.0, SPAN))]),
        30.0,
        200.0,
        &[12.75],
    );
    let alone = train(params(9, Vec::new()), 30.0, 200.0, &[12.75]);
    let (worst, on_two, steps) = far_against_alone(&with, &alone, 68.0 + SPAN / 2.0, |a, _| {
        assert!(a.trailing[0].overlap_forces_n.is_none());
    });
    println!(
        "far starting rail, two pantographs, against the ending rail alone: worst force difference {worst:.3e} N over {steps} steps ({on_two} with the leading one over the overlap span)"
    );
    assert!(on_two > 300, "{on_two}");
    assert!(worst < 1e-9, "{worst:e} N");
}

/// The largest step-to-step change of each pantograph's total force over an overlap span
/// (N), the steps each has both rails in contact, its least force over a span (N), and the
/// steps both pantographs are over a span at once, and each one's largest change at a step
/// where the other one enters or leaves a span (the points laid out anew), running `plant`
/// until the leading one reaches `end_m`; checks on every step that a pantograph is over two
/// rails exactly over `spans` and that its rails' forces sum to its force.
fn hand_over(plant: &Plant, spans: &[(f64, f64)], end_m: f64) -> HandOver {
    let np = plant.pantographs();
    let mut s = plant.initial_state().unwrap();
    let over = |x: f64| spans.iter().any(|&(a, b)| (a..b).contains(&x));
    let mut prev = [0.0; 2];
    for (i, p) in prev.iter_mut().enumerate().take(np) {
        *p = of(&s, i).0;
    }
    let (mut jump, mut both, mut least) = ([0.0f64; 2], [0usize; 2], [f64::INFINITY; 2]);
    let mut at_once = 0;
    let mut was_on = [false; 2];
    let mut relayout = [0.0f64; 2];
    while s.position_m < end_m {
        plant.step_multi(&mut s, 0.0, &[]).unwrap();
        let mut on = 0;
        let is_on: [bool; 2] = std::array::from_fn(|i| i < np && of(&s, i).2.is_some());
        for i in 0..np {
            let (f, x, split) = of(&s, i);
            let other = 1 - i;
            if other < np && is_on[other] != was_on[other] {
                relayout[i] = relayout[i].max((f - prev[i]).abs());
            }
            assert_eq!(split.is_some(), over(x), "pantograph {} at {x} m", i + 1);
            if let Some([fa, fb]) = split {
                jump[i] = jump[i].max((f - prev[i]).abs());
                assert!((fa + fb - f).abs() <= 1e-12 * f);
                if fa > 0.0 && fb > 0.0 {
                    both[i] += 1;
                }
                least[i] = least[i].min(f);
                on += 1;
            }
            prev[i] = f;
        }
        if on == 2 {
            at_once += 1;
        }
        was_on = is_on;
    }
    HandOver {
        jump,
        both,
        least,
        at_once,
        relayout,
    }
}

/// What [`hand_over`] measures, per pantograph.
struct HandOver {
    jump: [f64; 2],
    both: [usize; 2],
    least: [f64; 2],
    at_once: usize,
    relayout: [f64; 2],
}

/// Two pantographs 17 m apart through the overlap span of `the_force_hands_over_continuously`
/// (68 to 76.5 m, the default ramps, 100 km/h): each hands its force over from the ending rail
/// to the starting one within that test's bound, the total force changing by less than 1 N
/// from one 0.1 ms step to the next over the span (entry and exit included), both rails in
/// contact over part of it, contact kept; the trailing one meets the rails the leading one has
/// left moving.
#[test]
fn each_pantograph_hands_over_continuously() {
    let ramp = (0.02, 0.7 * SPAN);
    let plant = train(
        params(16, vec![overlap(8, ramp, ramp)]),
        34.0,
        100.0,
        &[17.0],
    );
    let HandOver {
        jump, both, least, ..
    } = hand_over(&plant, &[(68.0, 76.5)], 127.0);
    println!(
        "two pantographs 17 m apart: largest step-to-step change over the span {:.4} N and {:.4} N; steps with both rails in contact {} and {}; least force over the span {:.2} N and {:.2} N",
        jump[0], jump[1], both[0], both[1], least[0], least[1]
    );
    for i in 0..2 {
        assert!(jump[i] < 1.0, "pantograph {}: {} N", i + 1, jump[i]);
        assert!(both[i] > 100, "pantograph {}: {}", i + 1, both[i]);
        assert!(least[i] > 0.0, "pantograph {} keeps contact", i + 1);
    }
}

/// Two pantographs 34 m apart through two overlap spans 34 m apart (51 to 59.5 m and 85 to
/// 93.5 m, the default ramps, 100 km/h): both are over a span at once (four contact points)
/// whenever the leading one is over the second. Each hands over as it does alone on this line
/// (one pantograph alone changes by up to 1.15 N a step over these spans, printed): its largest
/// step-to-step change over a span below 1.5 N, both rails in contact over part of each span,
/// contact kept; and at the steps where the other pantograph enters or leaves a span (the
/// contact points laid out anew) its force changes by less than 0.5 N, no jump from the
/// re-layout.
#[test]
fn two_pantographs_hand_over_through_two_overlaps_at_once() {
    let spans = [(51.0, 59.5), (85.0, 93.5)];
    let plant = train(three_rails(), 40.0, 100.0, &[34.0]);
    let h = hand_over(&plant, &spans, 130.0);
    let alone = [
        hand_over(&train(three_rails(), 40.0, 100.0, &[]), &spans, 130.0).jump[0],
        hand_over(&train(three_rails(), 6.0, 100.0, &[]), &spans, 96.0).jump[0],
    ];
    println!(
        "two pantographs, two overlaps: largest step-to-step change over a span {:.4} N and {:.4} N (alone {:.4} N and {:.4} N), at the other's entries and exits {:.4} N and {:.4} N; steps with both rails in contact {} and {}; least force over a span {:.2} N and {:.2} N; {} steps with both over a span",
        h.jump[0], h.jump[1], alone[0], alone[1], h.relayout[0], h.relayout[1], h.both[0], h.both[1], h.least[0], h.least[1], h.at_once
    );
    for i in 0..2 {
        assert!(h.jump[i] < 1.5, "pantograph {}: {} N", i + 1, h.jump[i]);
        assert!(
            h.relayout[i] < 0.5,
            "pantograph {}: {} N",
            i + 1,
            h.relayout[i]
        );
        assert!(h.both[i] > 200, "pantograph {}: {}", i + 1, h.both[i]);
        assert!(h.least[i] > 0.0, "pantograph {} keeps contact", i + 1);
    }
    // The leading one is over the second span for 8.5 m at 100 km/h: 3 060 steps of 0.1 ms.
    assert!((3055..=3065).contains(&h.at_once), "{}", h.at_once);
}

/// The plant parameters of a run at 100 km/h from `start_m` (m), the default contact.
fn at_100_kmh(start_m: f64) -> PlantParams {
    PlantParams {
        speed_m_s: 100.0 / 3.6,
        accel_m_s2: 0.0,
        start_m,
        dt_s: DT,
        contact: ContactLaw::default(),
    }
}

/// A train on a line with overlap spans: every pantograph must start on one rail, and at most
/// half the pantographs of a line without them (two contact points each over a span).
#[test]
fn a_train_over_overlaps_is_refused_where_it_cannot_run() {
    let cat = Arc::new(Catenary::try_new(three_rails()).unwrap());
    let params = at_100_kmh(70.0);
    let t = |offset_m: f64| Trailing {
        offset_m,
        pantograph: lumped(),
    };
    let e = Plant::try_new_multi(cat.clone(), lumped(), vec![t(15.0)], params)
        .unwrap_err()
        .to_string();
    println!("{e}");
    assert!(
        e.contains("train.pantographs[1].offset_m") && e.contains("from 51 to 59.5 m"),
        "{e}"
    );
    let e = Plant::try_new_multi(
        cat,
        lumped(),
        (1..=4).map(|k| t(k as f64 * 10.0)).collect(),
        params,
    )
    .unwrap_err()
    .to_string();
    println!("{e}");
    assert!(
        e.contains("train.pantographs") && e.contains("at most 4"),
        "{e}"
    );
}

/// `p` cut into anchor sections at the supports `ends`, with `behind` sections kept behind the
/// pantograph's and `ahead` held ahead of it.
fn cut(mut p: CatenaryParams, ends: &[usize], behind: usize, ahead: usize) -> CatenaryParams {
    p.sections = SectionParams {
        ends: ends.to_vec(),
        behind,
        ahead,
    };
    p
}

/// Five rails of 8 spans (overlap spans from supports 8, 16, 24 and 32 of a line of 41 spans,
/// the line file's default ramps).
fn five_rails() -> CatenaryParams {
    let ramp = (0.02, 0.7 * SPAN);
    params(41, (1..=4).map(|i| overlap(8 * i, ramp, ramp)).collect())
}

/// Every step's force of every pantograph (the leading one first) running `plant` until the
/// leading one reaches `end_m`, and the windows the state was in (none on one model).
fn forces(plant: &Plant, end_m: f64) -> (Vec<Vec<f64>>, Vec<usize>) {
    let np = plant.pantographs();
    let mut s = plant.initial_state().unwrap();
    let (mut out, mut windows) = (vec![Vec::new(); np], Vec::new());
    while s.position_m < end_m {
        if np == 1 {
            plant.step(&mut s, 0.0).unwrap();
        } else {
            plant.step_multi(&mut s, 0.0, &[]).unwrap();
        }
        for (i, f) in out.iter_mut().enumerate() {
            f.push(of(&s, i).0);
        }
        if let Some((w, _)) = plant.catenary().state_window(&s.catenary) {
            if windows.last() != Some(&w) {
                windows.push(w);
            }
        }
    }
    (out, windows)
}

/// The largest difference between two runs' forces, N.
fn worst(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
        .fold(0.0, f64::max)
}

/// A line of five rails cut into anchor sections at its overlaps (each rail a section; one end
/// given at an overlap span's first support, the others at its last: both are the break)
/// against the same line solved as one model, one pantograph and a train of two 17 m apart, at
/// 100 km/h through all four overlap spans: every step's force within 1e-10 N (measured
/// 5.7e-12 N; 2.3e-10 N when each model was solved as one eigen-problem holding all its
/// rails), the window shifting at every section. The rails are structurally independent and a
/// window holds whole rails, so a window has exactly its rails' dynamics and the rails it
/// leaves out are at rest (ahead) or cannot reach the pantograph (behind): the window
/// truncates nothing, and its modes are its rails' own solves, the one model's: what is left
/// is rounding. The
/// same line with one rail throughout (no overlaps) cut at the same supports differs from its
/// one model by 1.5 to 24 N (printed: the pinned window ends and the projection at a shift
/// truncate one continuous beam). The test can fail: a shift on leaving an overlap span that
/// carried over the last step's modal force from the ending rail's point alone (the one-point
/// hand-over) differs by 0.08 N.
#[test]
fn a_sectioned_line_with_overlaps_is_its_one_model_line() {
    let ends = [8, 17, 25, 33];
    for (behind, offsets) in [(0, &[][..]), (1, &[][..]), (1, &[17.0][..])] {
        let one = train(five_rails(), 34.0, 100.0, offsets);
        let sec = train(cut(five_rails(), &ends, behind, 1), 34.0, 100.0, offsets);
        assert_eq!(sec.catenary().window_count(), 5 - behind - 1);
        let (a, _) = forces(&one, 320.0);
        let (b, shifts) = forces(&sec, 320.0);
        let d = worst(&a, &b);
        // Without overlaps, the same cut of one continuous rail.
        let plain = |p: CatenaryParams| train(p, 34.0, 100.0, offsets);
        let (c, _) = forces(&plain(params(41, Vec::new())), 320.0);
        let (e, _) = forces(&plain(cut(params(41, Vec::new()), &ends, behind, 1)), 320.0);
        println!(
            "sections behind {behind}, {} pantographs: windows {shifts:?}; worst force difference to the one model {d:.3e} N with overlaps, {:.3e} N without",
            offsets.len() + 1,
            worst(&c, &e)
        );
        assert_eq!(
            shifts,
            (0..sec.catenary().window_count()).collect::<Vec<_>>()
        );
        assert!(d < 1e-10, "{d:e} N");
    }
}

/// The hand-over of `the_force_hands_over_continuously` where the window shifts: the five rails
/// cut at their overlaps with no section behind (the window holds the pantograph's rail and
/// the next, and shifts on the step the pantograph leaves an overlap span, its two points'
/// modal force carried over), at 100 km/h with the default ramps. Over every span the total
/// force changes by less than 1 N from one 0.1 ms step to the next (that test's bound; the one
/// model's largest change, printed, the same to 1e-8 N), and on the step of each shift by no
/// more than on the one model's same step plus 1e-8 N.
#[test]
fn the_force_hands_over_continuously_where_the_window_shifts() {
    let spans: Vec<(f64, f64)> = (1..=4)
        .map(|i| (8.0 * i as f64 * SPAN, (8.0 * i as f64 + 1.0) * SPAN))
        .collect();
    // Each step's change of the force, whether it ends over a span, and the steps where the
    // window shifted (with the position there).
    let run = |p: CatenaryParams| {
        let plant = plant_at(p, 34.0, 100.0);
        let mut s = plant.initial_state().unwrap();
        let (mut prev, mut window) = (s.force_n, None);
        let (mut steps, mut shifts) = (Vec::new(), Vec::new());
        while s.position_m < 320.0 {
            plant.step(&mut s, 0.0).unwrap();
            let over = spans.iter().any(|&(a, b)| (a..b).contains(&s.position_m));
            steps.push(((s.force_n - prev).abs(), over));
            prev = s.force_n;
            let w = plant.catenary().state_window(&s.catenary).map(|w| w.0);
            if window.is_some() && w != window {
                shifts.push((steps.len() - 1, s.position_m));
            }
            window = w;
        }
        (steps, shifts)
    };
    let (one, _) = run(five_rails());
    let (sec, shifts) = run(cut(five_rails(), &[8, 16, 24, 32], 0, 1));
    let largest = |j: &[(f64, bool)]| j.iter().filter(|x| x.1).map(|x| x.0).fold(0.0, f64::max);
    println!(
        "largest step-to-step change over the overlap spans: {:.4} N sectioned, {:.4} N one model; at the {} shifts {:?} N (one model {:?} N)",
        largest(&sec),
        largest(&one),
        shifts.len(),
        shifts.iter().map(|&(i, _)| sec[i].0).collect::<Vec<_>>(),
        shifts.iter().map(|&(i, _)| one[i].0).collect::<Vec<_>>(),
    );
    assert_eq!(shifts.len(), 3);
    assert!(largest(&sec) < 1.0, "{} N", largest(&sec));
    assert!((largest(&sec) - largest(&one)).abs() < 1e-8);
    for (&(i, x), &(_, b)) in shifts.iter().zip(&spans) {
        // The first step after the span.
        assert!(x >= b && x < b + 0.01 && sec[i - 1].1, "a shift at {x} m");
        assert!(sec[i].0 <= one[i].0 + 1e-8, "{} N at {x} m", sec[i].0);
    }
}

/// With the starting rail raised far away over the whole overlap span (1 m at its start, never
/// touched before mid-span), a sectioned line whose last section holds the overlap runs as the
/// ending rail alone cut at the same supports (sections of 4 spans, one behind and one ahead:
/// the same windows of the ending rail, the starting rail an independent beam beside it in the
/// last ones), every step's force within 1e-8 N (measured 1.9e-9 N: a window's modes are its
/// rails' own solves, the ending rail's part in a window the same beam as the rail alone's
/// window, solved with the one beam's options where the rail alone's window takes the
/// window's cheaper solve; solved as one eigen-problem holding both rails, as before, the
/// windows differed by 1.1e-7 N), the far rail never touched, the window shifting once.
#[test]
fn a_far_starting_rail_on_a_sectioned_line_is_the_ending_rail_alone() {
    let ends = [4, 8, 12];
    let with = plant(
        cut(
            params(24, vec![overlap(16, (0.05, 3.0), (1.0, SPAN))]),
            &ends,
            1,
            1,
        ),
        17.0,
    );
    let alone = plant(cut(params(17, Vec::new()), &ends, 1, 1), 17.0);
    let mut windows = vec![0];
    let (worst, on_two, _) = far_against_alone(&with, &alone, 16.5 * SPAN, |a, b| {
        let (wa, wb) = (
            with.catenary().state_window(&a.catenary).unwrap(),
            alone.catenary().state_window(&b.catenary).unwrap(),
        );
        assert_eq!(wa.0, wb.0);
        if windows.last() != Some(&wa.0) {
            windows.push(wa.0);
        }
    });
    println!(
        "far starting rail on a sectioned line against the ending rail alone: worst force difference {worst:.3e} N ({on_two} steps over the overlap span, windows {windows:?})"
    );
    assert_eq!(windows, [0, 1]);
    assert!(on_two > 300, "{on_two}");
    assert!(worst < 1e-8, "{worst:e} N");
}

/// Windows of the same layout share one model on a line with overlaps too: ten rails of 7
/// spans (overlap spans every 6 spans, no busbar joints), cut at every overlap, one section
/// behind and one ahead: 8 windows of three whole rails, one model. And the windows' layouts
/// compare their overlaps: 48 spans cut every 4 spans, one overlap span (supports 22 to 23,
/// inside a section): the 10 windows of 12 spans are the same beam but for the three holding
/// the overlap (at spans 10, 6 and 2 of the window), so 4 models; without the overlap, 1.
#[test]
fn identical_sections_share_one_model_with_overlaps() {
    let ramp = (0.02, 0.7 * SPAN);
    let line = params(61, (1..=9).map(|i| overlap(6 * i, ramp, ramp)).collect());
    let breaks: Vec<usize> = (1..=9).map(|i| 6 * i).collect();
    let cat = Catenary::try_new(cut(line, &breaks, 1, 1)).unwrap();
    assert_eq!((cat.window_count(), cat.window_models().len()), (8, 1));
    let every4: Vec<usize> = (1..12).map(|i| 4 * i).collect();
    let count = |overlaps: Vec<OverlapSpec>| {
        let c = Catenary::try_new(cut(params(48, overlaps), &every4, 1, 1)).unwrap();
        (c.window_count(), c.window_models().len())
    };
    assert_eq!(count(vec![overlap(22, ramp, ramp)]), (10, 4));
    assert_eq!(count(Vec::new()), (10, 1));
}

/// On the five rails cut at their overlaps with one section behind, the window holds 68 m
/// behind the leading pantograph: from each section's entry (the end of the overlap span
/// before it) back to the entry of the section behind, a whole rail but its overlap spans. A
/// pantograph 68 m behind is accepted; 68.1 m behind, it would be over the overlap span before
/// the window's first rail when the leading one enters a section, and is refused naming
/// `catenary.sections_behind`; with no section behind, any trailing pantograph is.
#[test]
fn the_window_holds_the_train_on_a_sectioned_line_with_overlaps() {
    let ends = [8, 17, 25, 33];
    let cat =
        |behind: usize| Arc::new(Catenary::try_new(cut(five_rails(), &ends, behind, 1)).unwrap());
    let params = at_100_kmh(80.0);
    let t = |offset_m: f64| {
        vec![Trailing {
            offset_m,
            pantograph: lumped(),
        }]
    };
    assert_eq!(cat(1).reach_behind(params.start_m), 68.0);
    assert!(Plant::try_new_multi(cat(1), lumped(), t(68.0), params).is_ok());
    for (behind, offset) in [(1, 68.1), (0, 2.0)] {
        let e = Plant::try_new_multi(cat(behind), lumped(), t(offset), params)
            .unwrap_err()
            .to_string();
        println!("{e}");
        assert!(
            e.contains("train.pantographs[1].offset_m") && e.contains("catenary.sections_behind"),
            "{e}"
        );
    }
}

/// The modes of `new` (from its rails' own solves) against `old` (the same model solved as one
/// eigen-problem holding all its rails): the largest relative eigenvalue difference, the
/// largest departure of `new`'s modes from M-orthonormality, and the largest difference of a
/// mode (of its largest component): an isolated mode against `old`'s, a sign flip allowed; a
/// group of near-equal eigenvalues (1e-4 relative, the identical rails' degenerate ones among
/// them) by subspace: each of `old`'s modes of the group less its M-projection onto `new`'s
/// modes of the same group (their basis is arbitrary). Also the size of the largest group.
fn against_one_solve(new: &Catenary, old: &Catenary) -> ([f64; 3], usize) {
    let nm = new.modes();
    assert_eq!(nm, old.modes());
    let lam = |c: &Catenary| -> Vec<f64> {
        c.frequencies_hz()
            .iter()
            .map(|f| (2.0 * std::f64::consts::PI * f).powi(2))
            .collect()
    };
    let (ln, lo) = (lam(new), lam(old));
    let (_, m) = new.matrices();
    let n = m.order();
    let xs: Vec<Vec<f64>> = (0..nm).map(|j| new.mode_vector(j)).collect();
    let ys: Vec<Vec<f64>> = (0..nm).map(|j| old.mode_vector(j)).collect();
    let mx: Vec<Vec<f64>> = xs
        .iter()
        .map(|x| {
            let mut y = vec![0.0; n];
            m.mul_vec(x, &mut y);
            y
        })
        .collect();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
    let mut worst = [0.0f64; 3];
    for (a, b) in ln.iter().zip(&lo) {
        worst[0] = worst[0].max((a - b).abs() / b);
    }
    for j in 0..nm {
        // Modes of different rails are orthogonal exactly (disjoint): the pairs that can
        // depart are those of one rail, near each other in the order.
        for i in j.saturating_sub(40)..(j + 40).min(nm) {
            let d = dot(&xs[i], &mx[j]) - if i == j { 1.0 } else { 0.0 };
            worst[1] = worst[1].max(d.abs());
        }
    }
    let mut largest = 0;
    let mut j = 0;
    while j < nm {
        let mut g = j + 1;
        while g < nm && (lo[g] - lo[g - 1]).abs() <= 1e-4 * lo[g - 1] {
            g += 1;
        }
        largest = largest.max(g - j);
        for y in &ys[j..g] {
            let peak = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let mut r = y.clone();
            for (x, mxk) in xs[j..g].iter().zip(&mx[j..g]) {
                let c = dot(y, mxk);
                for (ri, xi) in r.iter_mut().zip(x) {
                    *ri -= c * xi;
                }
            }
            let e = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            worst[2] = worst[2].max(e / peak);
        }
        j = g;
    }
    (worst, largest)
}

/// The entries of [`Memory`], by key.
type Entries = std::collections::HashMap<Vec<u8>, Vec<u8>>;

/// A store of bytes in memory that counts its puts.
#[derive(Default)]
struct Memory(std::sync::Mutex<(Entries, usize)>);

impl pcs_model::catenary::store::ModeStore for Memory {
    fn get(&self, key: &[u8]) -> Option<Vec<u8>> {
        self.0.lock().unwrap().0.get(key).cloned()
    }
    fn put(&self, key: &[u8], value: &[u8]) {
        let mut m = self.0.lock().unwrap();
        m.0.insert(key.to_vec(), value.to_vec());
        m.1 += 1;
    }
}

/// The modes of a model of several rails come from each distinct rail's own eigen-solve: the
/// five identical rails of 9 spans (one model, and cut at their overlaps in windows of three
/// rails) take one solve (one entry put in the store), and a line of three rails of 7, 9 and
/// 10 spans (`two_overlaps_make_three_rails`' line, with its busbar joints) three; built again
/// through the store, nothing is solved and the model is the same to the bit (and the same as
/// without a store). Against
/// the same models solved as one eigen-problem holding all their rails (the solve before):
/// every eigenvalue within 1e-9 relative, the modes M-orthonormal within 5e-6 and each the
/// one solve's within 5e-6 of its largest component (a sign flip allowed; the five-fold
/// degenerate eigenvalues of the identical rails by subspace); every step's force of a run at
/// 100 km/h through all overlap spans within 1e-7 N.
#[test]
fn rail_solves_are_the_one_solve_of_all_rails() {
    let ends = [8, 17, 25, 33];
    let three = {
        let ramp = (0.02, 0.7 * SPAN);
        let mut p = params(24, vec![overlap(6, ramp, ramp), overlap(14, ramp, ramp)]);
        let mut l = (**p.line.as_ref().unwrap()).clone();
        l.joints = LineLayout::uniform(24, SPAN, 1.0, 1.0, 0.9, 17.0, 12.0).joints;
        p.line = Some(Arc::new(l));
        p
    };
    let cases = [
        (
            "five identical rails, one model",
            five_rails(),
            1usize,
            320.0,
        ),
        (
            "five identical rails, windows of three",
            cut(five_rails(), &ends, 1, 1),
            1,
            320.0,
        ),
        ("three rails with joints, one model", three, 3, 190.0),
    ];
    for (what, p, solves, end_m) in cases {
        let store = Memory::default();
        let new = Catenary::try_new_with(p.clone(), Some(&store)).unwrap();
        assert_eq!(store.0.lock().unwrap().1, solves, "{what}: solves");
        // Built again through the filled store: every rail read from it (nothing put), the
        // same modes to the bit.
        let warm = Catenary::try_new_with(p.clone(), Some(&store)).unwrap();
        assert_eq!(store.0.lock().unwrap().1, solves, "{what}: warm");
        let bits = |c: &Catenary| -> Vec<u64> {
            let models: Vec<&Catenary> = if c.is_sectioned() {
                c.window_models().iter().map(|m| &**m).collect()
            } else {
                vec![c]
            };
            let mut v = Vec::new();
            for m in models {
                v.extend(m.frequencies_hz().iter().map(|f| f.to_bits()));
                for j in 0..m.modes() {
                    v.extend(m.mode_vector(j).iter().map(|x| x.to_bits()));
                }
                v.extend((0..50).map(|i| {
                    m.static_compliance(m.length_m() * i as f64 / 49.0)
                        .to_bits()
                }));
            }
            v
        };
        assert_eq!(bits(&warm), bits(&new), "{what}: warm");
        assert_eq!(
            bits(&Catenary::try_new(p.clone()).unwrap()),
            bits(&new),
            "{what}: without a store"
        );
        let old = Catenary::try_new_split(p.clone(), None, false).unwrap();
        let pairs: Vec<(&Catenary, &Catenary)> = if new.is_sectioned() {
            new.window_models()
                .iter()
                .zip(old.window_models())
                .map(|(a, b)| (&**a, &**b))
                .collect()
        } else {
            vec![(&new, &old)]
        };
        let (mut most, mut group) = ([0.0f64; 3], 0);
        for (a, b) in pairs {
            let (w, g) = against_one_solve(a, b);
            for k in 0..3 {
                most[k] = most[k].max(w[k]);
            }
            group = group.max(g);
        }
        let run = |c: Catenary| {
            forces(
                &train_on(Arc::new(c), 34.0, 100.0, &[], ContactLaw::default()),
                end_m,
            )
            .0
        };
        let d = worst(&run(new), &run(old));
        println!(
            "{what}: {solves} rail solves; against the one solve: eigenvalues {:.1e}, M-orthonormality {:.1e}, modes {:.1e} (groups of up to {group}); every step's force {d:.1e} N",
            most[0], most[1], most[2]
        );
        assert!(
            most[0] < 1e-9 && most[1] < 5e-6 && most[2] < 5e-6,
            "{what}: {most:?}"
        );
        assert!(d < 1e-7, "{what}: {d:e} N");
    }
}
