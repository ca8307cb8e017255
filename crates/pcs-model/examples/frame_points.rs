//! Prints an SVG drawing of the default multibody pantograph (`MultibodyParams::default()`) to
//! stdout: the frame in static contact with the wire at the working height (black), and at the two
//! ends of its angle range (grey).
//!
//! `cargo run -p pcs-model --example frame_points > docs/figures/multibody-frame.svg`
//!
//! The design figures quoted in `docs/multibody.md` are printed to stderr.
use pcs_model::contact::ContactLaw;
use pcs_model::pantograph::multibody::{MultibodyPantograph, MultibodyParams};
use pcs_model::pantograph::PantographModel;
use std::fmt::Write;

const SCALE: f64 = 180.0; // px per m
const X0: f64 = -1.0; // m, left edge
const Y_TOP: f64 = 0.9; // m, top edge
const W: f64 = 3.4; // m
const H: f64 = 3.3; // m

fn px(p: (f64, f64)) -> (f64, f64) {
    ((p.0 - X0) * SCALE, (Y_TOP - p.1) * SCALE)
}

fn line(out: &mut String, a: (f64, f64), b: (f64, f64), stroke: &str, width: f64) {
    let (a, b) = (px(a), px(b));
    writeln!(
        out,
        r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{stroke}" stroke-width="{width}" stroke-linecap="round"/>"#,
        a.0, a.1, b.0, b.1
    )
    .unwrap();
}

fn frame(out: &mut String, pts: &[(f64, f64); 6], stroke: &str, width: f64) {
    let [o, e, h, c, b, head] = *pts;
    line(out, o, e, stroke, width); // lower arm
    line(out, e, h, stroke, width); // upper arm
    line(out, e, c, stroke, width); // lever
    line(out, b, c, stroke, width * 0.6); // push rod
    line(out, h, head, stroke, width * 0.5); // head suspension
    line(
        out,
        (head.0 - 0.25, head.1),
        (head.0 + 0.25, head.1),
        stroke,
        width * 1.5,
    ); // pan-head
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let m = MultibodyPantograph::try_new(MultibodyParams::default())?;
    let p = m.params().clone();
    let (lo_rad, hi_rad) = m.angle_range_rad();
    let law = ContactLaw {
        stiffness: 82_300.0,
        damping: 0.0,
    };
    let (s, f) = m.equilibrium(0.0, 0.0, &law)?;
    let mut out = String::new();
    let (wpx, hpx) = (W * SCALE, H * SCALE);
    writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{wpx:.0}" height="{hpx:.0}" viewBox="0 0 {wpx:.0} {hpx:.0}" font-family="sans-serif" font-size="13">"#
    )?;
    writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#)?;
    // Wire at y = 0 and the roof at the main hinge.
    line(&mut out, (X0, 0.0), (X0 + W, 0.0), "#c0392b", 1.5);
    writeln!(
        out,
        r##"<text x="8" y="{:.1}" fill="#c0392b">contact wire, y = 0</text>"##,
        px((0.0, 0.0)).1 - 6.0
    )?;
    let yb = m.base_height_m();
    line(&mut out, (X0, yb - 0.2), (X0 + W, yb - 0.2), "#888", 1.0);
    for (theta, colour) in [(lo_rad, "#bbb"), (hi_rad, "#bbb")] {
        let st = m.state_at(theta, 0.0, 0.0, 0.0, 0.0)?;
        let mut pts = m.frame_points(&st);
        // Unloaded head: the natural length of the suspension above the apex.
        pts[5].1 = pts[2].1 + p.design.head_offset_m;
        frame(&mut out, &pts, colour, 3.0);
    }
    let pts = m.frame_points(&s);
    frame(&mut out, &pts, "#222", 4.0);
    let names = [
        "O main hinge",
        "E elbow",
        "H apex",
        "C lever joint",
        "B push-rod hinge",
        "pan-head",
    ];
    let offsets = [
        (-90.0, 22.0),
        (8.0, 4.0),
        (8.0, 18.0),
        (8.0, 14.0),
        (-40.0, 28.0),
        (30.0, -6.0),
    ];
    for ((pt, name), off) in pts.iter().zip(names).zip(offsets) {
        let q = px(*pt);
        writeln!(
            out,
            r##"<circle cx="{:.1}" cy="{:.1}" r="3.5" fill="#222"/>"##,
            q.0, q.1
        )?;
        writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}">{name}</text>"#,
            q.0 + off.0,
            q.1 + off.1
        )?;
    }
    let caption = [
        format!(
            "Default multibody pantograph at the working height: lower arm {:.2} m at {:.2}°, upper arm {:.2} m,",
            p.design.lower_arm_length_m,
            m.working_angle_rad().to_degrees(),
            p.design.upper_arm_length_m
        ),
        format!(
            "lever {:.2} m, push rod {:.2} m; static contact force {:.2} N; grey: range ends θ = {:.0}° and {:.0}°.",
            p.design.lever_length_m,
            p.design.push_rod_length_m,
            f,
            p.design.min_lower_arm_angle_deg,
            p.design.max_lower_arm_angle_deg
        ),
    ];
    for (i, c) in caption.iter().enumerate() {
        writeln!(
            out,
            r#"<text x="8" y="{:.1}">{c}</text>"#,
            hpx - 30.0 + 16.0 * i as f64
        )?;
    }
    writeln!(out, "</svg>")?;
    print!("{out}");
    // Design figures (stderr).
    let lo = m.frame_points(&m.state_at(lo_rad, 0.0, 0.0, 0.0, 0.0)?)[2];
    let hi = m.frame_points(&m.state_at(hi_rad, 0.0, 0.0, 0.0, 0.0)?)[2];
    let n = 100;
    let (mut xmin, mut xmax) = (f64::MAX, f64::MIN);
    for i in 0..=n {
        let th = lo_rad + (hi_rad - lo_rad) * i as f64 / n as f64;
        let x = m.frame_points(&m.state_at(th, 0.0, 0.0, 0.0, 0.0)?)[2].0;
        xmin = xmin.min(x);
        xmax = xmax.max(x);
    }
    let e = |s: String| eprintln!("{s}");
    e(format!(
        "working angle theta_w        = {:.4} deg",
        m.working_angle_rad().to_degrees()
    ));
    e(format!(
        "lever dy_head/dtheta         = {:.5} m/rad",
        m.lever_m_per_rad()
    ));
    e(format!(
        "equivalent frame mass        = {:.4} kg (target 10.5)",
        m.equivalent_frame_mass_kg()
    ));
    e(format!(
        "air-spring torque tau0       = {:.3} N m",
        m.static_torque_nm()
    ));
    e(format!(
        "hinge damping c_theta        = {:.3} N m s/rad",
        m.hinge_damping_nms_per_rad()
    ));
    e(format!(
        "main hinge height            = {:.3} m",
        m.base_height_m()
    ));
    e(format!(
        "apex height above hinge      = {:.4} .. {:.4} m (travel {:.4} m)",
        lo.1 - m.base_height_m(),
        hi.1 - m.base_height_m(),
        hi.1 - lo.1
    ));
    e(format!(
        "apex horizontal excursion    = {:.4} m ({xmin:.4} .. {xmax:.4} m)",
        xmax - xmin
    ));
    e(format!("static force, wire at y = 0  = {f:.4} N"));
    let fr = m.linearised_frequencies_hz();
    e(format!(
        "linearised, constant force   = {:.4} Hz, {:.4} Hz",
        fr[0], fr[1]
    ));
    let fc = m.linearised(law.stiffness).frequencies_hz();
    e(format!(
        "linearised, kc = 82300 N/m   = {:.4} Hz, {:.4} Hz",
        fc[0], fc[1]
    ));
    Ok(())
}
