//! The paper's block diagrams and sketches: Fig. 1 (the delayed control loop), Fig. 2 (the
//! coupled model), Fig. 12 (two readings of DMC-Fuzzy-PID) and a planar-linkage drawing for
//! the pantograph frame ([`frame_drawing`]). Each is at most 900 px wide, so it is shown at
//! 1:1 (12 px labels) in a report column. The signs at the junctions follow the paper:
//! e = Fc − f0 (Eq. 4).

use crate::charts::diagram::Canvas;
use crate::charts::doc::{Anchor, Rect, Text};

const PLANT: &str = "#e8f1fa";
const CTRL: &str = "#fdf0e0";
const DELAY: &str = "#eeeeee";

/// Fig. 1: the delayed active-control loop. x(t) = v t drives the plant (rigid catenary ⇄
/// contact ⇄ pantograph); the contact force Fc goes through the sensor delay τs to the
/// controller, sampled every Ts, whose output goes through the actuator delay τa back to the
/// pantograph as the torque u(t − τa).
pub fn fig01_delay_loop() -> String {
    let mut c = Canvas::new(900.0, 380.0);
    c.dashed_box(150.0, 45.0, 700.0, 120.0, "plant");
    c.text(20.0, 100.0, 13.0, Anchor::Start, "x(t) = v t");
    c.arrow(&[(90.0, 105.0), (178.0, 105.0)]);
    c.boxed(
        260.0,
        105.0,
        160.0,
        54.0,
        PLANT,
        &["rigid catenary", "(modal beam, Eq. 2)"],
    );
    c.boxed(
        500.0,
        105.0,
        140.0,
        54.0,
        PLANT,
        &["contact", "(penalty, Eq. 3)"],
    );
    c.boxed(
        730.0,
        105.0,
        160.0,
        54.0,
        PLANT,
        &["pantograph", "(multibody, Eq. 1)"],
    );
    c.arrow2((342.0, 105.0), (428.0, 105.0));
    c.text(385.0, 98.0, 12.0, Anchor::Middle, "Fc");
    c.arrow2((572.0, 105.0), (648.0, 105.0));
    c.text(610.0, 98.0, 12.0, Anchor::Middle, "Fc");
    // Fc(t) out of the contact, down to the sensor.
    c.dot(500.0, 165.0);
    c.arrow(&[
        (500.0, 133.0),
        (500.0, 165.0),
        (160.0, 165.0),
        (160.0, 252.0),
    ]);
    c.text(330.0, 159.0, 12.0, Anchor::Middle, "Fc(t)");
    c.boxed(160.0, 280.0, 150.0, 54.0, DELAY, &["sensor delay τs"]);
    c.arrow(&[(235.0, 280.0), (329.0, 280.0)]);
    c.text(280.0, 272.0, 11.0, Anchor::Middle, "Fc(t − τs)");
    c.sum(340.0, 280.0, &[("+", -17.0, -6.0), ("−", -12.0, 28.0)]);
    c.text(
        340.0,
        345.0,
        12.0,
        Anchor::Middle,
        "f0 = 70 + 0.00097 v² (Eq. 5)",
    );
    c.arrow(&[(340.0, 330.0), (340.0, 292.0)]);
    c.arrow(&[(351.0, 280.0), (390.0, 280.0)]);
    c.text(370.0, 272.0, 12.0, Anchor::Middle, "e");
    c.boxed(
        480.0,
        280.0,
        180.0,
        54.0,
        CTRL,
        &["controller", "(sampled every Ts, ZOH)"],
    );
    c.arrow(&[(570.0, 280.0), (645.0, 280.0)]);
    c.text(607.0, 272.0, 12.0, Anchor::Middle, "u(t)");
    c.boxed(730.0, 280.0, 170.0, 54.0, DELAY, &["actuator delay τa"]);
    c.arrow(&[
        (815.0, 280.0),
        (870.0, 280.0),
        (870.0, 210.0),
        (760.0, 210.0),
        (760.0, 133.0),
    ]);
    c.text(865.0, 200.0, 12.0, Anchor::End, "torque u(t − τa)");
    c.finish("Fig. 1. The delayed active-control loop")
}

/// Fig. 2: the coupled model. The conductor-rail beam hangs from the tunnel roof (ground) at each
/// support through the equivalent suspension mass m_eq and stiffness k_eq; busbar joints add
/// lumped masses; the moving contact spring kc joins the rail to the pantograph head (a lumped
/// head m1 on k1, c1 over a frame driven by the control torque u on the lower-arm hinge).
pub fn fig02_model_sketch() -> String {
    let mut c = Canvas::new(900.0, 480.0);
    c.ground(40.0, 860.0, 64.0, false);
    c.text(860.0, 48.0, 11.0, Anchor::End, "tunnel roof (ground)");
    let rail_y = 174.0;
    // Conductor rail as a beam.
    c.rect(
        Rect {
            x0: 40.0,
            y0: rail_y,
            x1: 860.0,
            y1: rail_y + 10.0,
        },
        "#b9c7d6",
        Some("#000000"),
    );
    c.text(
        860.0,
        rail_y + 30.0,
        12.0,
        Anchor::End,
        "conductor rail + π-profile, an Euler–Bernoulli beam (modal, Eq. 2)",
    );
    for (i, x) in [100.0, 320.0, 540.0, 760.0].iter().enumerate() {
        c.spring((*x, 64.0), (*x, 109.0), if i == 0 { "k_eq" } else { "" });
        c.boxed(*x, 124.0, 44.0, 28.0, PLANT, &["m_eq"]);
        c.line(&[(*x, 138.0), (*x, rail_y)], 1.2, "#000000");
    }
    c.text(210.0, 152.0, 11.0, Anchor::Middle, "span s");
    c.arrow2((100.0, 158.0), (320.0, 158.0));
    for x in [430.0, 650.0] {
        c.rect(
            Rect {
                x0: x - 7.0,
                y0: rail_y - 4.0,
                x1: x + 7.0,
                y1: rail_y + 14.0,
            },
            "#555555",
            None,
        );
    }
    c.text(
        430.0,
        rail_y - 10.0,
        11.0,
        Anchor::Middle,
        "m_j (busbar joints)",
    );
    // Pantograph at x(t) = v t.
    let px = 250.0;
    c.spring(
        (px, rail_y + 10.0),
        (px, 254.0),
        "kc (penalty contact, moves with x = v t)",
    );
    c.arrow(&[(px + 64.0, 266.0), (px + 120.0, 266.0)]);
    c.text(px + 126.0, 270.0, 12.0, Anchor::Start, "v");
    c.boxed(px, 266.0, 120.0, 24.0, "#f6d8b8", &["pan head m1"]);
    c.spring((px - 25.0, 278.0), (px - 25.0, 334.0), "");
    c.text(px - 45.0, 310.0, 12.0, Anchor::End, "k1");
    c.damper((px + 25.0, 278.0), (px + 25.0, 334.0), "c1");
    c.line(&[(px - 40.0, 334.0), (px + 40.0, 334.0)], 2.0, "#000000");
    // Frame: upper arm and lower arm, hinged on the base; the control torque on that hinge.
    let (top, knee, base) = ((px, 334.0), (px + 90.0, 379.0), (px - 30.0, 434.0));
    c.line(&[top, knee], 4.0, "#444444");
    c.line(&[knee, base], 4.0, "#444444");
    for p in [top, knee, base] {
        c.dot(p.0, p.1);
    }
    c.torque(base, 20.0, 200.0, 20.0);
    c.text(px + 60.0, 349.0, 11.0, Anchor::Start, "upper arm");
    c.text(px + 40.0, 424.0, 11.0, Anchor::Start, "lower arm");
    c.text(
        12.0,
        404.0,
        12.0,
        Anchor::Start,
        "torque u on the lower-arm hinge",
    );
    c.ground(px - 80.0, px + 60.0, 436.0, true);
    c.text(px + 70.0, 458.0, 11.0, Anchor::Start, "car roof");
    c.text(
        620.0,
        324.0,
        12.0,
        Anchor::Middle,
        "pantograph: multibody frame (Eq. 1)",
    );
    c.text(
        620.0,
        342.0,
        12.0,
        Anchor::Middle,
        "or a lumped model with head m1/k1/c1",
    );
    c.finish("Fig. 2. Coupling model of the pantograph and the rigid catenary")
}

/// Fig. 12 (default reading): the DMC predictor supplies the predicted error
/// ẽ = ỹ(k+d+1|k) − f0, at the first sample the current move can affect, and its rate to the
/// fuzzy scheduler, which tunes the PID; the PID output u(k) drives the plant through the delays
/// and is fed back to the predictor; the measured (delayed) force corrects the prediction
/// (Eq. 13), as in a Smith predictor.
pub fn fig12_predicted_error() -> String {
    let mut c = Canvas::new(900.0, 400.0);
    c.text(30.0, 95.0, 12.0, Anchor::Start, "f0");
    c.arrow(&[(48.0, 91.0), (119.0, 91.0)]);
    c.sum(130.0, 91.0, &[("−", -18.0, -6.0), ("+", 10.0, 30.0)]);
    c.arrow(&[(141.0, 91.0), (210.0, 91.0)]);
    c.text(176.0, 84.0, 12.0, Anchor::Middle, "ẽ(k)");
    c.boxed(250.0, 91.0, 80.0, 40.0, CTRL, &["d/dt"]);
    c.dot(176.0, 91.0);
    c.arrow(&[
        (176.0, 91.0),
        (176.0, 140.0),
        (335.0, 140.0),
        (335.0, 111.0),
    ]);
    c.arrow(&[
        (290.0, 91.0),
        (300.0, 91.0),
        (300.0, 60.0),
        (335.0, 60.0),
        (335.0, 71.0),
    ]);
    c.text(300.0, 54.0, 12.0, Anchor::Middle, "dẽ/dt");
    c.boxed(
        400.0,
        91.0,
        130.0,
        40.0,
        CTRL,
        &["fuzzy scheduler", "(improved rules)"],
    );
    c.arrow(&[(465.0, 91.0), (540.0, 91.0), (540.0, 150.0)]);
    c.text(545.0, 120.0, 11.0, Anchor::Start, "ΔKp, ΔKi, ΔKd (Eq. 7)");
    c.arrow(&[(176.0, 140.0), (176.0, 175.0), (490.0, 175.0)]);
    c.boxed(540.0, 175.0, 100.0, 50.0, CTRL, &["PID"]);
    c.arrow(&[(590.0, 175.0), (640.0, 175.0)]);
    c.text(615.0, 168.0, 12.0, Anchor::Middle, "u(k)");
    c.dot(615.0, 175.0);
    c.boxed(715.0, 175.0, 150.0, 40.0, DELAY, &["actuator delay τa"]);
    c.arrow(&[
        (790.0, 175.0),
        (840.0, 175.0),
        (840.0, 265.0),
        (790.0, 265.0),
    ]);
    c.boxed(
        715.0,
        265.0,
        150.0,
        54.0,
        PLANT,
        &["plant", "catenary +", "pantograph"],
    );
    c.arrow(&[(640.0, 265.0), (580.0, 265.0)]);
    c.text(612.0, 258.0, 12.0, Anchor::Middle, "Fc");
    c.boxed(505.0, 265.0, 150.0, 40.0, DELAY, &["sensor delay τs"]);
    c.arrow(&[
        (505.0, 285.0),
        (505.0, 300.0),
        (440.0, 300.0),
        (440.0, 313.0),
    ]);
    c.text(512.0, 306.0, 12.0, Anchor::Start, "y(k) measured");
    c.boxed(
        330.0,
        340.0,
        300.0,
        54.0,
        PLANT,
        &[
            "DMC predictor: step-response model",
            "(Eqs. 8–9, correction Eq. 13, shift Eq. 14)",
        ],
    );
    c.arrow(&[
        (615.0, 175.0),
        (615.0, 215.0),
        (420.0, 215.0),
        (420.0, 313.0),
    ]);
    c.text(425.0, 230.0, 11.0, Anchor::Start, "u(k) fed back");
    c.arrow(&[
        (180.0, 340.0),
        (60.0, 340.0),
        (60.0, 135.0),
        (130.0, 135.0),
        (130.0, 102.0),
    ]);
    c.text(65.0, 240.0, 11.0, Anchor::Start, "ỹ(k+d+1|k)");
    c.finish("Fig. 12 (default). DMC-Fuzzy-PID: fuzzy PID on the DMC-predicted error")
}

/// Fig. 12 (alternative reading): the DMC's optimal move u*(k) (Eq. 12, first row) plus a
/// fuzzy-PID correction on the measured error drive the plant; the applied input and the
/// measured force feed the DMC predictor.
pub fn fig12_dmc_plus_correction() -> String {
    let mut c = Canvas::new(900.0, 360.0);
    c.text(30.0, 95.0, 12.0, Anchor::Start, "f0");
    c.arrow(&[(48.0, 91.0), (170.0, 91.0)]);
    c.boxed(
        260.0,
        91.0,
        180.0,
        54.0,
        CTRL,
        &["DMC optimiser", "Δu = first row of Eq. 12"],
    );
    c.arrow(&[(350.0, 91.0), (519.0, 91.0)]);
    c.text(435.0, 84.0, 12.0, Anchor::Middle, "u*(k)");
    c.sum(530.0, 91.0, &[("+", -18.0, -8.0), ("+", 12.0, 30.0)]);
    c.arrow(&[(541.0, 91.0), (640.0, 91.0)]);
    c.text(572.0, 84.0, 12.0, Anchor::Middle, "u(k)");
    c.dot(610.0, 91.0);
    c.boxed(715.0, 91.0, 150.0, 40.0, DELAY, &["actuator delay τa"]);
    c.arrow(&[(790.0, 91.0), (840.0, 91.0), (840.0, 200.0), (790.0, 200.0)]);
    c.boxed(
        715.0,
        200.0,
        150.0,
        54.0,
        PLANT,
        &["plant", "catenary +", "pantograph"],
    );
    c.arrow(&[(715.0, 227.0), (715.0, 256.0)]);
    c.text(722.0, 244.0, 12.0, Anchor::Start, "Fc");
    c.boxed(715.0, 276.0, 150.0, 40.0, DELAY, &["sensor delay τs"]);
    c.arrow(&[
        (640.0, 276.0),
        (620.0, 276.0),
        (620.0, 320.0),
        (230.0, 320.0),
        (230.0, 118.0),
    ]);
    c.dot(300.0, 320.0);
    c.arrow(&[(300.0, 320.0), (300.0, 287.0)]);
    c.text(460.0, 314.0, 12.0, Anchor::Middle, "y(k) measured");
    c.text(225.0, 200.0, 11.0, Anchor::End, "correction (Eq. 13)");
    c.sum(300.0, 276.0, &[("+", 14.0, 26.0), ("−", -14.0, -14.0)]);
    c.text(300.0, 228.0, 12.0, Anchor::Middle, "f0");
    c.arrow(&[(300.0, 234.0), (300.0, 265.0)]);
    c.arrow(&[(311.0, 276.0), (400.0, 276.0)]);
    c.text(355.0, 269.0, 12.0, Anchor::Middle, "e = y − f0");
    c.boxed(
        480.0,
        276.0,
        160.0,
        54.0,
        CTRL,
        &["fuzzy PID", "(improved rules)"],
    );
    c.arrow(&[
        (560.0, 276.0),
        (600.0, 276.0),
        (600.0, 140.0),
        (530.0, 140.0),
        (530.0, 102.0),
    ]);
    c.text(595.0, 200.0, 11.0, Anchor::End, "Δu_c(k)");
    c.arrow(&[(610.0, 91.0), (610.0, 50.0), (260.0, 50.0), (260.0, 64.0)]);
    c.text(
        420.0,
        44.0,
        11.0,
        Anchor::Middle,
        "u(k) fed back to the predictor",
    );
    c.finish("Fig. 12 (alternative). DMC optimal move plus fuzzy-PID correction")
}

/// Draws a planar linkage: joints `points` (x, y) in metres (y up), `links` as thick lines
/// between joint indices with a label at their middle, `labels` next to joints. Scaled to fit
/// a 600 × 450 px image with equal aspect ratio; a ground hatch is drawn under the lowest
/// joint(s). Indices out of range and non-finite points are skipped (never a panic).
pub fn frame_drawing(
    points: &[(f64, f64)],
    links: &[(usize, usize, &str)],
    labels: &[(usize, &str)],
) -> String {
    let (w, h, m) = (600.0, 450.0, 60.0);
    let mut c = Canvas::new(w, h);
    let ok = |i: usize| {
        points
            .get(i)
            .is_some_and(|p| p.0.is_finite() && p.1.is_finite())
    };
    let finite: Vec<(f64, f64)> = (0..points.len())
        .filter(|&i| ok(i))
        .map(|i| points[i])
        .collect();
    if finite.is_empty() {
        c.put(&Text::new(w / 2.0, h / 2.0, "no data").size(14.0).middle());
        return c.finish("Pantograph frame");
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in &finite {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    let span = (x1 - x0).max(y1 - y0).max(1e-9);
    let scale = ((w - 2.0 * m) / (x1 - x0).max(span * 1e-3))
        .min((h - 2.0 * m - 20.0) / (y1 - y0).max(span * 1e-3));
    let cx = w / 2.0 - (x0 + x1) / 2.0 * scale;
    let cy = (h + 10.0) / 2.0 + (y0 + y1) / 2.0 * scale;
    let px = |p: (f64, f64)| (cx + p.0 * scale, cy - p.1 * scale);
    // Ground under the lowest joints.
    let tol = 0.02 * span;
    let low: Vec<f64> = finite
        .iter()
        .filter(|p| p.1 <= y0 + tol)
        .map(|p| px(*p).0)
        .collect();
    let gy = px((0.0, y0)).1 + 8.0;
    let gx0 = low.iter().copied().fold(f64::MAX, f64::min) - 30.0;
    let gx1 = low.iter().copied().fold(f64::MIN, f64::max) + 30.0;
    c.ground(gx0, gx1, gy, true);
    for &(i, j, label) in links {
        if !ok(i) || !ok(j) {
            continue;
        }
        let (a, b) = (px(points[i]), px(points[j]));
        c.line(&[a, b], 5.0, "#4d6a8a");
        if !label.is_empty() {
            c.text(
                (a.0 + b.0) / 2.0 + 8.0,
                (a.1 + b.1) / 2.0 - 6.0,
                12.0,
                Anchor::Start,
                label,
            );
        }
    }
    for p in &finite {
        let q = px(*p);
        c.joint(q.0, q.1);
    }
    for &(i, label) in labels {
        if ok(i) {
            let q = px(points[i]);
            c.text(q.0 - 9.0, q.1 - 9.0, 12.0, Anchor::End, label);
        }
    }
    // Scale bar: 0.1 m, 0.2 m, 0.5 m, … whichever fits in about a fifth of the width.
    let target = (w - 2.0 * m) / 5.0 / scale;
    let bar = crate::charts::nice_step(0.0, target, 1).min(target * 2.0);
    if bar.is_finite() && bar > 0.0 {
        let l = bar * scale;
        c.line(&[(m, h - 20.0), (m + l, h - 20.0)], 2.0, "#000000");
        c.text(
            m + l + 6.0,
            h - 16.0,
            11.0,
            Anchor::Start,
            &format!("{} m", trim(bar)),
        );
    }
    c.finish("Pantograph frame")
}

fn trim(v: f64) -> String {
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagrams_are_complete_svg() {
        for s in [
            fig01_delay_loop(),
            fig02_model_sketch(),
            fig12_predicted_error(),
            fig12_dmc_plus_correction(),
        ] {
            assert!(s.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\" width="));
            assert!(s.trim_end().ends_with("</svg>"));
            assert_eq!(s.matches("<text").count(), s.matches("</text>").count());
        }
        assert!(fig01_delay_loop().contains("sensor delay τs"));
        assert!(fig01_delay_loop().contains("u(t − τa)"));
    }

    #[test]
    fn frame_is_scaled_with_equal_aspect() {
        // A 1 m × 1 m square: the drawable box is 480 × 310 px, so the scale is 310 px/m,
        // and the centre (0.5, 0.5) maps to (300, 230).
        let pts = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
        let s = frame_drawing(
            &pts,
            &[(0, 1, "a"), (1, 2, "b"), (9, 0, "bad")],
            &[(2, "head")],
        );
        assert!(s.contains("<circle cx=\"145.00\" cy=\"385.00\""), "{s}");
        assert!(s.contains("<circle cx=\"455.00\" cy=\"75.00\""));
        assert!(s.contains(">head</text>"));
        assert!(!s.contains(">bad</text>"));
        assert!(frame_drawing(&[], &[], &[]).contains("no data"));
    }
}
