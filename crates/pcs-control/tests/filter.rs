//! Validation of the Butterworth low-pass against closed-form values.
//!
//! Reference magnitude: the bilinear transform with pre-warping maps the analog Butterworth
//! magnitude onto the digital one at the pre-warped frequency,
//! `|H(f)| = 1/√(1 + (tan(πf/fs)/tan(πfc/fs))^(2n))`.

use pcs_control::filter::Butterworth;
use std::f64::consts::PI;

/// Analog Butterworth magnitude at the pre-warped frequency (hand formula, independent of the
/// coefficients).
fn reference_gain(order: usize, fc: f64, fs: f64, f: f64) -> f64 {
    let r = (PI * f / fs).tan() / (PI * fc / fs).tan();
    1.0 / (1.0 + r.powi(2 * order as i32)).sqrt()
}

/// Cases: the EN 50317 default at the plant rate, a coarser rate, and a cut-off near Nyquist.
const CASES: [(f64, f64); 4] = [
    (20.0, 10_000.0),
    (20.0, 1_000.0),
    (100.0, 1_000.0),
    (3_000.0, 8_000.0),
];

/// Over every design (orders 1 to 12 of each of [`CASES`]) and every frequency `freqs(fc, fs)`
/// gives: asserts `||H(f)| − reference(order, fc, fs, f)| < tol`, naming the design and the
/// frequency, and returns the largest deviation.
fn worst_gain_error(
    tol: f64,
    freqs: impl Fn(f64, f64) -> Vec<f64>,
    reference: impl Fn(usize, f64, f64, f64) -> f64,
) -> f64 {
    let mut worst = 0.0f64;
    for order in 1..=12 {
        for &(fc, fs) in &CASES {
            let f = Butterworth::try_new(order, fc, fs).unwrap();
            for fr in freqs(fc, fs) {
                let g = f.gain_at(fr);
                let r = reference(order, fc, fs, fr);
                worst = worst.max((g - r).abs());
                assert!(
                    (g - r).abs() < tol,
                    "order {order} fc {fc} fs {fs}: |H({fr})| = {g} vs {r}"
                );
            }
        }
    }
    worst
}

#[test]
fn unit_gain_at_dc() {
    let worst = worst_gain_error(1e-12, |_, _| vec![0.0], |_, _, _, _| 1.0);
    println!("measured: max ||H(0)| - 1| = {worst:.2e}");
}

#[test]
fn half_power_at_cutoff() {
    let worst = worst_gain_error(1e-9, |fc, _| vec![fc], |_, _, _, _| 0.5f64.sqrt());
    println!("measured: max ||H(fc)| - 1/sqrt(2)| = {worst:.2e}");
}

#[test]
fn magnitude_matches_prewarped_analog_butterworth() {
    // 200 frequencies from fs/10⁴ to just below Nyquist.
    let freqs = |_, fs: f64| {
        (1..=200)
            .map(|i| fs * 0.4999 * (i as f64 / 200.0).powi(2))
            .collect()
    };
    let worst = worst_gain_error(1e-9, freqs, reference_gain);
    println!("measured: max ||H(f)| - analog| over 12 orders x 4 designs x 200 f = {worst:.2e}");
}

#[test]
fn known_attenuation_of_the_en50317_filter() {
    // 6th order, 20 Hz at 10 kHz: one decade above fc the analog value is 1/√(1 + 10¹²) ≈ 1e-6;
    // pre-warping at fc/fs = 0.02 changes it by well under 1 %.
    let f = Butterworth::try_new(6, 20.0, 10_000.0).unwrap();
    let g = f.gain_at(200.0);
    assert!((g / 1e-6 - 1.0).abs() < 0.01, "|H(200 Hz)| = {g}");
    // One octave below fc: 1/√(1 + 2⁻¹²) = 0.999878 (analog).
    let g = f.gain_at(10.0);
    assert!((g - 0.999_878).abs() < 1e-5, "|H(10 Hz)| = {g}");
    for fr in [2.0, 5.0, 10.0, 20.0, 40.0, 100.0, 200.0] {
        println!(
            "measured: 6th order 20 Hz at 10 kHz: |H({fr} Hz)| = {:.6e}",
            f.gain_at(fr)
        );
    }
}

#[test]
fn second_order_coefficients_match_the_closed_form_biquad() {
    for &(fc, fs) in &CASES {
        let f = Butterworth::try_new(2, fc, fs).unwrap();
        let k = (PI * fc / fs).tan();
        let sq2 = 2f64.sqrt();
        let d = 1.0 + sq2 * k + k * k;
        let b0 = k * k / d;
        let a1 = 2.0 * (k * k - 1.0) / d;
        let a2 = (1.0 - sq2 * k + k * k) / d;
        let c = f.sections()[0];
        let rel = |x: f64, y: f64| ((x - y) / y).abs();
        assert!(rel(c.b0, b0) < 1e-10, "b0 {} vs {b0}", c.b0);
        assert!(rel(c.b1, 2.0 * b0) < 1e-10);
        assert!(rel(c.b2, b0) < 1e-10);
        assert!(rel(c.a1, a1) < 1e-13, "a1 {} vs {a1}", c.a1);
        assert!(rel(c.a2, a2) < 1e-13, "a2 {} vs {a2}", c.a2);
    }
    // A textbook value: fc = fs/4 gives K = 1, b0 = 1/(2 + √2), a1 = 0, a2 = (2 − √2)/(2 + √2).
    let f = Butterworth::try_new(2, 250.0, 1000.0).unwrap();
    let c = f.sections()[0];
    let sq2 = 2f64.sqrt();
    assert!((c.b0 - 1.0 / (2.0 + sq2)).abs() < 1e-15);
    assert!(c.a1.abs() < 1e-15);
    assert!((c.a2 - (2.0 - sq2) / (2.0 + sq2)).abs() < 1e-15);
}

#[test]
fn fourth_order_q_values() {
    // Order 4: 1/Q = 2 sin(π/8) and 2 sin(3π/8); a2 = (1 − K/Q + K²)/(1 + K/Q + K²).
    let (fc, fs) = (20.0, 1000.0);
    let f = Butterworth::try_new(4, fc, fs).unwrap();
    let k = (PI * fc / fs).tan();
    for (c, inv_q) in f
        .sections()
        .iter()
        .zip([2.0 * (PI / 8.0).sin(), 2.0 * (3.0 * PI / 8.0).sin()])
    {
        let a2 = (1.0 - k * inv_q + k * k) / (1.0 + k * inv_q + k * k);
        assert!((c.a2 - a2).abs() < 1e-14, "{} vs {a2}", c.a2);
    }
}

#[test]
fn step_response_converges_to_one() {
    for order in [1, 2, 5, 6, 12] {
        let mut f = Butterworth::try_new(order, 20.0, 10_000.0).unwrap();
        // 3 s = 60 periods of fc; the slowest pole of order 12 decays with τ = 61 ms.
        let mut y = 0.0;
        for _ in 0..30_000 {
            y = f.filter(1.0);
        }
        assert!((y - 1.0).abs() < 1e-9, "order {order}: step(1 s) = {y}");
    }
    // The 2nd-order Butterworth step overshoots by 4.32 % (analog, ζ = 1/√2).
    let mut f = Butterworth::try_new(2, 20.0, 10_000.0).unwrap();
    let peak = (0..10_000).map(|_| f.filter(1.0)).fold(f64::MIN, f64::max);
    let overshoot = (-PI).exp(); // ζ = 1/√2: exp(−πζ/√(1−ζ²)) = exp(−π)
    assert!(
        ((peak - 1.0) - overshoot).abs() < 1e-3,
        "overshoot {} vs {overshoot}",
        peak - 1.0
    );
}

#[test]
fn reset_to_gives_no_start_transient() {
    let mut f = Butterworth::try_new(6, 20.0, 10_000.0).unwrap();
    f.reset_to(108.8);
    for _ in 0..5_000 {
        let y = f.filter(108.8);
        assert!((y - 108.8).abs() < 1e-9, "y = {y}");
    }
    let ys = f.apply(&[-3.5; 1000]);
    assert!(ys.iter().all(|y| (y + 3.5).abs() < 1e-12));
}

/// A seeded xorshift64* generator: uniform in [−1, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        u as f64 / (1u64 << 52) as f64 - 1.0
    }
}

#[test]
fn apply_equals_streaming_filter() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let xs: Vec<f64> = (0..100_000).map(|_| 100.0 + 30.0 * rng.next()).collect();
    for order in [3, 6] {
        let f = Butterworth::try_new(order, 20.0, 10_000.0).unwrap();
        let batch = f.apply(&xs);
        let mut s = f;
        s.reset_to(xs[0]);
        let stream: Vec<f64> = xs.iter().map(|&x| s.filter(x)).collect();
        assert_eq!(batch, stream, "order {order}");
        // And apply does not touch the original filter's state.
        assert_eq!(f.apply(&xs), batch);
    }
}

#[test]
fn single_pass_has_the_butterworth_phase_lag_and_zero_phase_has_none() {
    let (fc, fs) = (20.0, 10_000.0);
    let f = Butterworth::try_new(6, fc, fs).unwrap();
    let f0 = 2.0; // well inside the pass-band
    let n = 50_000; // 5 s, 10 periods
    let xs: Vec<f64> = (0..n)
        .map(|i| (2.0 * PI * f0 * i as f64 / fs).sin())
        .collect();
    // Phase of a sinusoid over whole periods in [t0, t0 + 2 s): project on sin and cos.
    let phase = |ys: &[f64]| {
        let (mut s, mut c) = (0.0, 0.0);
        for (i, y) in ys.iter().enumerate().take(40_000).skip(20_000) {
            let w = 2.0 * PI * f0 * i as f64 / fs;
            s += y * w.sin();
            c += y * w.cos();
        }
        c.atan2(s) // y ≈ A sin(w + φ) → φ
    };
    let lag_single = -phase(&f.apply(&xs));
    // Analog 6th-order Butterworth phase at the pre-warped ratio r = tan(πf/fs)/tan(πfc/fs) ≈ 0.1:
    // φ = Σ atan2(r/Q_k, 1 − r²) over the three sections.
    let r = (PI * f0 / fs).tan() / (PI * fc / fs).tan();
    let expected: f64 = (0..3)
        .map(|k| {
            let inv_q = 2.0 * ((2 * k + 1) as f64 * PI / 12.0).sin();
            (r * inv_q).atan2(1.0 - r * r)
        })
        .sum();
    assert!(
        (lag_single - expected).abs() < 1e-3,
        "single-pass lag {lag_single} rad vs {expected} rad"
    );
    let zp = f.apply_zero_phase(&xs);
    let lag_zero = phase(&zp);
    assert!(lag_zero.abs() < 1e-6, "zero-phase lag {lag_zero} rad");
    // Amplitude |H|² ≈ 1 at 2 Hz, and the edges are clean (odd reflection + steady-state start).
    let g2 = f.gain_at(f0).powi(2);
    let mut worst = 0.0f64;
    for (i, y) in zp.iter().enumerate() {
        let x = g2 * xs[i];
        worst = worst.max((y - x).abs());
        assert!((y - x).abs() < 1e-4, "sample {i}: {y} vs {x}");
    }
    println!(
        "measured (6th order, 20 Hz, 10 kHz, 2 Hz unit sine): single-pass lag {lag_single:.6} rad \
         (analog {expected:.6} rad, {:.2} ms), zero-phase lag {lag_zero:.1e} rad, \
         zero-phase max error incl. edges {worst:.1e}",
        1e3 * lag_single / (2.0 * PI * f0)
    );
}

#[test]
fn zero_phase_handles_short_records() {
    let f = Butterworth::try_new(6, 20.0, 10_000.0).unwrap();
    assert!(f.apply_zero_phase(&[]).is_empty());
    assert_eq!(f.apply_zero_phase(&[4.0]), vec![4.0]);
    let ys = f.apply_zero_phase(&[2.0; 7]);
    assert!(ys.iter().all(|y| (y - 2.0).abs() < 1e-12), "{ys:?}");
    assert_eq!(f.zero_phase_padding(7), 6);
    // ⌈10 fs/(2π fc sin(π/12))⌉ = ⌈3074.6⌉ for 6th order, 20 Hz, 10 kHz.
    assert_eq!(f.zero_phase_padding(100_000), 3075);
}
