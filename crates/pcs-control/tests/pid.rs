//! Validation of the paper's PID.

use pcs_control::pid::{Pid, PidCore, PidParams};
use pcs_control::{ControlInput, Controller, Gains};

fn params(kp: f64, ki: f64, kd: f64, ts: f64, tf: f64) -> PidParams {
    PidParams {
        kp,
        ki,
        kd,
        sample_time_s: ts,
        derivative_filter_s: tf,
        output_limit_nm: None,
        gain_scale: 1.0,
    }
}

/// Kp = 2, Ki = 10, Kd = 0.5, Ts = 0.1 s, Tf = 0.1 s, e = 1, 3, −2, 0, 4.
/// I_k = I_{k−1} + Ts e_k; D_k = (Tf D_{k−1} + e_k − e_{k−1}) / (Tf + Ts); u = −(Kp e + Ki I + Kd D)
/// k=1: I = 0.1, D = (0 + 1)/0.2 = 5,                 v = 2 + 1 + 2.5       = 5.5
/// k=2: I = 0.4, D = (0.5 + 2)/0.2 = 12.5,            v = 6 + 4 + 6.25      = 16.25
/// k=3: I = 0.2, D = (1.25 − 5)/0.2 = −18.75,         v = −4 + 2 − 9.375    = −11.375
/// k=4: I = 0.2, D = (−1.875 + 2)/0.2 = 0.625,        v = 0 + 2 + 0.3125    = 2.3125
/// k=5: I = 0.6, D = (0.0625 + 4)/0.2 = 20.3125,      v = 8 + 6 + 10.15625  = 24.15625
#[test]
fn hand_computed_five_samples() {
    let mut pid = Pid::try_new(params(2.0, 10.0, 0.5, 0.1, 0.1)).unwrap();
    let e = [1.0, 3.0, -2.0, 0.0, 4.0];
    let want = [-5.5, -16.25, 11.375, -2.3125, -24.15625];
    for k in 0..5 {
        let u = pid.step(&ControlInput::error(e[k]));
        assert!(
            (u - want[k]).abs() < 1e-12,
            "k = {}: {u} vs {}",
            k + 1,
            want[k]
        );
    }
    assert!((pid.core().integral() - 0.6).abs() < 1e-12);
    assert!((pid.core().derivative() - 20.3125).abs() < 1e-12);
}

#[test]
fn force_above_target_lowers_the_head() {
    // e = Fc − f0 > 0 ⇒ u < 0 (u positive raises the head), for every sample of a held error.
    let mut pid = Pid::try_new(PidParams::paper(0.001)).unwrap();
    for _ in 0..100 {
        assert!(pid.step(&ControlInput::error(5.0)) < 0.0);
    }
    let mut pid = Pid::try_new(PidParams::paper(0.001)).unwrap();
    for _ in 0..100 {
        assert!(pid.step(&ControlInput::error(-5.0)) > 0.0);
    }
}

#[test]
fn zero_gains_give_exactly_zero() {
    let mut pid = Pid::try_new(params(0.0, 0.0, 0.0, 0.001, 0.003)).unwrap();
    let mut scaled = Pid::try_new(PidParams {
        gain_scale: 0.0,
        ..PidParams::paper(0.001)
    })
    .unwrap();
    for k in 0..1000 {
        let e = 30.0 * (0.01 * k as f64).sin();
        // Bit-exact +0.0 (not −0.0), so a zero-gain run equals the uncontrolled one bit for bit.
        assert_eq!(
            pid.step(&ControlInput::error(e)).to_bits(),
            0.0f64.to_bits()
        );
        assert_eq!(
            scaled.step(&ControlInput::error(e)).to_bits(),
            0.0f64.to_bits()
        );
    }
}

#[test]
fn anti_windup_respects_limit_and_recovers() {
    // Paper gains, Ts = 1 ms, Tf = 3 ms, limit 50 N m. 2 s of e = +100 N saturate the output.
    let p = PidParams {
        output_limit_nm: Some(50.0),
        ..PidParams::paper(0.001)
    };
    let mut pid = Pid::try_new(p).unwrap();
    for _ in 0..2000 {
        let u = pid.step(&ControlInput::error(100.0));
        assert!(u.abs() <= 50.0);
        assert_eq!(u, -50.0);
    }
    // Kp e = 370 > 50 from the first sample, so the integral never ran: I = 0 (without
    // anti-windup it would be 2 s · 100 N = 200 N s, i.e. Ki I = 1500 N m of wound-up torque).
    assert_eq!(pid.core().integral(), 0.0);
    // The error changes sign (−5 N): Kp e = −18.5 N m and the derivative kick are against the
    // old saturation, so the torque turns positive at the first sample and stays so.
    for k in 0..200 {
        let u = pid.step(&ControlInput::error(-5.0));
        assert!(u > 0.0 && u <= 50.0, "k = {k}: u = {u}");
    }
    // The derivative kick of the step −105 N saturates the *other* side for a few samples:
    // D_k = −105/(Tf + Ts)·0.75^(k−1) = −26250·0.75^(k−1) N/s, Kd D_k = −128.6, −96.5, −72.3,
    // −54.3, −40.7, −30.5 N m; with Kp e = −18.5 N m, |v| > 50 for k = 1..5 (−59.2 at k = 5) and
    // there integrating (e < 0) would deepen it, so I stays 0; from k = 6 it integrates. After
    // 201 samples I = −5 N · 196 · 1 ms = −0.98 N s and the derivative has decayed
    // (0.75^200 ≈ 1e-25): u = −(Kp e + Ki I) = 18.5 + 7.35 = 25.85 N m.
    let u = pid.step(&ControlInput::error(-5.0));
    let i = -5.0 * 0.196;
    assert!((u - (18.5 - 7.5 * i)).abs() < 1e-9, "{u}");

    // Same run without a limit: the integral winds up and the torque stays negative.
    let mut free = Pid::try_new(PidParams::paper(0.001)).unwrap();
    for _ in 0..2000 {
        free.step(&ControlInput::error(100.0));
    }
    assert!(free.step(&ControlInput::error(-5.0)) < 0.0);
}

#[test]
fn integral_still_moves_out_of_saturation() {
    // Saturated negative (v > L) with e < 0: integrating reduces v, so it must integrate.
    let mut c = PidCore::try_new(0.1, 0.0, Some(1.0)).unwrap();
    let g = Gains {
        kp: 0.0,
        ki: 1.0,
        kd: 0.0,
    };
    for _ in 0..30 {
        c.update(1.0, g); // winds up to I = 1.0 (ten samples), then stops
    }
    assert!((c.integral() - 1.0).abs() < 1e-12, "{}", c.integral());
    c.update(-1.0, g);
    assert!((c.integral() - 0.9).abs() < 1e-12);
}

#[test]
fn gain_scale_halves_pure_p_output() {
    let base = params(3.7, 0.0, 0.0, 0.001, 0.0);
    let mut full = Pid::try_new(base).unwrap();
    let mut half = Pid::try_new(PidParams {
        gain_scale: 0.5,
        ..base
    })
    .unwrap();
    for e in [1.0, -7.5, 12.25, 0.0, 3.0] {
        let (a, b) = (
            full.step(&ControlInput::error(e)),
            half.step(&ControlInput::error(e)),
        );
        assert_eq!(a, -3.7 * e);
        assert_eq!(b, 0.5 * a);
    }
    assert_eq!(half.gains().unwrap().kp, 1.85);
}

#[test]
fn paper_defaults() {
    let p = PidParams::paper(0.001);
    assert_eq!((p.kp, p.ki, p.kd), (3.7, 7.5, 0.0049));
    assert_eq!(p.derivative_filter_s, 0.003);
    assert_eq!(p.output_limit_nm, None);
    assert_eq!(p.gain_scale, 1.0);
}
