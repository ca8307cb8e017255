//! Delay-compensated narrow-band feedback: damping for a lightly damped resonance that no map
//! can predict (it does not repeat from trip to trip), through the loop delay.
//!
//! ## Law
//! A complex one-pole resonator tracks the error's content near `f_c`:
//!
//! ```text
//! z[n] = ρ e^{iω_c Ts} z[n−1] + (1 − ρ) e[n],      ρ = exp(−2π B Ts)
//! u[n] = −K · Re(2 e^{iφ} z[n])                                   (N m)
//! ```
//!
//! For `e = A cos(ω_c t)` the resonator settles to `z = (A/2) e^{iω_c t}` (unit gain at `+f_c`,
//! the mirror `−f_c` attenuated by `(1 − ρ)/|1 − ρ e^{2iω_c Ts}|`), so `u = −K A cos(ω_c t + φ)`:
//! the error band-passed around `f_c` (half-power half-width `B` Hz), shifted by `φ` and scaled.
//! Far from `f_c` the output falls like `B/|f − f_c|`.
//!
//! ## Phase: compensating the delay
//! With the sensor and actuator delays `τ = τs + τa` and the plant's torque → force response
//! `P(f)`, the error obeys `E = D / (1 + L)` with the loop gain `L(f) = −C(f) e^{−i2πfτ} P(f)`,
//! `C` the feedback's response ([`NarrowbandFeedback::response`]); at `f_c`,
//! `L ≈ K e^{iφ} e^{−iω_c τ} P(f_c)`. [`design_phase_deg`] chooses `φ` so that `L(f_c)` has a
//! given phase: 0° (the default use) makes it real and positive, so the error there is divided
//! by `1 + |L|` — disturbance rejection with the delay compensated exactly at `f_c`; across the
//! band the phase drifts by `360° · τ · Δf` plus the resonator's own ±45° at `f_c ± B`.
//!
//! [`NarrowbandFeedback::step`] allocates nothing. Sign convention of the crate: the output is a
//! hinge torque, positive raises the head.

use crate::repetitive::{inverse_response, ResponsePoint};
use crate::{ControlError, ControlInput, Controller};
use std::f64::consts::PI;

/// Parameters of [`NarrowbandFeedback`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NarrowbandParams {
    /// Sample period Ts, s (`> 0`, ≤ 10).
    pub sample_time_s: f64,
    /// Centre frequency `f_c`, Hz (`> 0`, below the Nyquist frequency `1 / (2 Ts)`).
    pub centre_hz: f64,
    /// Half-power half-width `B`, Hz (`> 0`, ≤ `f_c`).
    pub bandwidth_hz: f64,
    /// Gain `K`, N m per N (`>= 0`, finite).
    pub gain_nm_per_n: f64,
    /// Phase `φ`, degrees (finite; see [`design_phase_deg`]).
    pub phase_deg: f64,
}

impl NarrowbandParams {
    /// Checks every field; the errors name `control.ilc.feedback_<field>`.
    pub fn validate(&self) -> Result<(), ControlError> {
        let ts = self.sample_time_s;
        ControlError::check_sample_time(ts)?;
        let nyq = 0.5 / ts;
        ControlError::check_below_nyquist("control.ilc.feedback_hz", self.centre_hz, nyq)?;
        ControlError::check(
            self.bandwidth_hz.is_finite()
                && self.bandwidth_hz > 0.0
                && self.bandwidth_hz <= self.centre_hz,
            "control.ilc.feedback_bandwidth_hz",
            self.bandwidth_hz,
            format_args!("> 0 and <= feedback_hz = {}", self.centre_hz),
        )?;
        ControlError::check_nonneg("control.ilc.feedback_gain_nm_per_n", self.gain_nm_per_n)?;
        ControlError::check(
            self.phase_deg.is_finite(),
            "control.ilc.feedback_phase_deg",
            self.phase_deg,
            "finite",
        )?;
        Ok(())
    }
}

/// The phase `φ` (degrees, in [0, 360)) that gives the loop gain at `centre_hz` the phase
/// `loop_phase_deg` for a loop delay `delay_s` (s, sensor plus actuator) and the plant response
/// `response` (module docs): `φ = loop_phase + 360° f_c τ − arg P(f_c)`, with `arg P`
/// interpolated along the (unwrapped) curve.
pub fn design_phase_deg(
    response: &[ResponsePoint],
    centre_hz: f64,
    delay_s: f64,
    loop_phase_deg: f64,
) -> f64 {
    let (lr, li) = inverse_response(response, centre_hz);
    // arg P = −arg(1/P).
    let arg_p = -li.atan2(lr).to_degrees();
    (loop_phase_deg + 360.0 * centre_hz * delay_s - arg_p).rem_euclid(360.0)
}

/// The closed-loop torque → force response when the feedback `p` acts through the loop delay
/// `delay_s` (s) on a plant with the open-loop response `response`: `P / (1 + L)` at each point
/// of the curve, `L = −C e^{−i2πfτ} P` (module docs), phases unwrapped along the curve. What a
/// learning controller acting beside the feedback must invert.
pub fn closed_loop_response(
    response: &[ResponsePoint],
    p: &NarrowbandParams,
    delay_s: f64,
) -> Result<Vec<ResponsePoint>, ControlError> {
    closed_loop_response_of(response, std::slice::from_ref(p), delay_s)
}

/// As [`closed_loop_response`] for several narrow-band feedbacks acting in parallel (at least
/// one): `C = Σ C_i`.
pub fn closed_loop_response_of(
    response: &[ResponsePoint],
    parts: &[NarrowbandParams],
    delay_s: f64,
) -> Result<Vec<ResponsePoint>, ControlError> {
    let fbs: Vec<NarrowbandFeedback> = parts
        .iter()
        .map(|p| NarrowbandFeedback::try_new(*p))
        .collect::<Result<_, _>>()?;
    ControlError::check(
        !fbs.is_empty(),
        "control.ilc.feedback_gain_nm_per_n",
        "no feedback",
        "at least one narrow-band feedback",
    )?;
    let mut out: Vec<ResponsePoint> = Vec::with_capacity(response.len());
    for r in response {
        let ph = r.phase_deg.to_radians();
        let (pr, pi) = (r.gain_n_per_nm * ph.cos(), r.gain_n_per_nm * ph.sin());
        let (mut cr, mut ci) = fbs[0].response(r.freq_hz);
        for fb in &fbs[1..] {
            let (a, b) = fb.response(r.freq_hz);
            cr += a;
            ci += b;
        }
        let w = -2.0 * PI * r.freq_hz * delay_s;
        let (dr, di) = (w.cos(), w.sin());
        // L = −C e^{−iωτ} P.
        let (cdr, cdi) = (cr * dr - ci * di, cr * di + ci * dr);
        let (lr, li) = (-(cdr * pr - cdi * pi), -(cdr * pi + cdi * pr));
        let (nr, ni) = (1.0 + lr, li);
        let n2 = nr * nr + ni * ni;
        let (qr, qi) = ((pr * nr + pi * ni) / n2, (pi * nr - pr * ni) / n2);
        let mut phase = qi.atan2(qr).to_degrees();
        if let Some(prev) = out.last().map(|q| q.phase_deg) {
            while phase - prev > 180.0 {
                phase -= 360.0;
            }
            while phase - prev < -180.0 {
                phase += 360.0;
            }
        } else {
            // Start on the open-loop curve's branch.
            while phase - r.phase_deg > 180.0 {
                phase -= 360.0;
            }
            while phase - r.phase_deg < -180.0 {
                phase += 360.0;
            }
        }
        out.push(ResponsePoint {
            freq_hz: r.freq_hz,
            gain_n_per_nm: qr.hypot(qi).max(1e-12),
            phase_deg: phase,
        });
    }
    Ok(out)
}

/// The narrow-band feedback (module docs).
#[derive(Debug, Clone)]
pub struct NarrowbandFeedback {
    params: NarrowbandParams,
    /// ρ e^{iω_c Ts}.
    pole: (f64, f64),
    /// 1 − ρ.
    input_gain: f64,
    /// 2 K e^{iφ}.
    out: (f64, f64),
    z: (f64, f64),
}

impl NarrowbandFeedback {
    /// Builds the feedback; every parameter is checked.
    pub fn try_new(params: NarrowbandParams) -> Result<Self, ControlError> {
        params.validate()?;
        let ts = params.sample_time_s;
        let rho = (-2.0 * PI * params.bandwidth_hz * ts).exp();
        let w = 2.0 * PI * params.centre_hz * ts;
        let ph = params.phase_deg.to_radians();
        Ok(NarrowbandFeedback {
            pole: (rho * w.cos(), rho * w.sin()),
            input_gain: 1.0 - rho,
            out: (
                2.0 * params.gain_nm_per_n * ph.cos(),
                2.0 * params.gain_nm_per_n * ph.sin(),
            ),
            z: (0.0, 0.0),
            params,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &NarrowbandParams {
        &self.params
    }

    /// The feedback's frequency response `C(f) = U/E` at `freq_hz` (Hz), as (re, im) in N m per
    /// N: `C = −K [e^{iφ} H(f) + e^{−iφ} H̄(−f)]` with the resonator's
    /// `H(f) = (1 − ρ) / (1 − ρ e^{i(ω_c − ω) Ts})`.
    pub fn response(&self, freq_hz: f64) -> (f64, f64) {
        let ts = self.params.sample_time_s;
        let w = 2.0 * PI * freq_hz * ts;
        let (pr, pi) = self.pole;
        let g = self.input_gain;
        // H(ω) = g / (1 − pole e^{−iω}); conj(H(−ω)) = g / (1 − conj(pole) e^{−iω}).
        let h = |qr: f64, qi: f64| {
            let (er, ei) = (w.cos(), -w.sin());
            let (dr, di) = (1.0 - (qr * er - qi * ei), -(qr * ei + qi * er));
            let d2 = dr * dr + di * di;
            (g * dr / d2, -g * di / d2)
        };
        let (h1r, h1i) = h(pr, pi);
        let (h2r, h2i) = h(pr, -pi);
        let (o1r, o1i) = (0.5 * self.out.0, 0.5 * self.out.1); // K e^{iφ}
                                                               // e^{iφ} H + e^{−iφ} H̃, times −K.
        let (ar, ai) = (o1r * h1r - o1i * h1i, o1r * h1i + o1i * h1r);
        let (br, bi) = (o1r * h2r + o1i * h2i, o1r * h2i - o1i * h2r);
        (-(ar + br), -(ai + bi))
    }
}

impl Controller for NarrowbandFeedback {
    fn step(&mut self, input: &ControlInput) -> f64 {
        let e = if input.error_n.is_finite() {
            input.error_n
        } else {
            0.0
        };
        let (pr, pi) = self.pole;
        let (zr, zi) = self.z;
        self.z = (pr * zr - pi * zi + self.input_gain * e, pr * zi + pi * zr);
        // u = −Re(2 K e^{iφ} z).
        -(self.out.0 * self.z.0 - self.out.1 * self.z.1)
    }

    fn reset(&mut self) {
        self.z = (0.0, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(phase_deg: f64) -> NarrowbandParams {
        NarrowbandParams {
            sample_time_s: 1e-3,
            centre_hz: 17.0,
            bandwidth_hz: 2.0,
            gain_nm_per_n: 3.0,
            phase_deg,
        }
    }

    /// Steady-state output for e = cos(2π f t): amplitude and phase (degrees) against e, by
    /// projection over the last whole periods.
    fn response(c: &mut NarrowbandFeedback, f: f64) -> (f64, f64) {
        let ts = 1e-3;
        let n = 20_000;
        let (mut a, mut b, mut m) = (0.0, 0.0, 0);
        for k in 0..n {
            let t = k as f64 * ts;
            let w = 2.0 * PI * f * t;
            let u = c.step(&ControlInput {
                error_n: w.cos(),
                time_s: t,
                position_m: 0.0,
            });
            if k >= n / 2 {
                a += u * w.cos();
                b += u * w.sin();
                m += 1;
            }
        }
        let (a, b) = (2.0 * a / m as f64, 2.0 * b / m as f64);
        (a.hypot(b), (-b).atan2(a).to_degrees())
    }

    #[test]
    fn centre_response_is_minus_k_rotated_by_phi() {
        for phi in [0.0, 90.0, 225.0] {
            let mut c = NarrowbandFeedback::try_new(params(phi)).unwrap();
            let (amp, ph) = response(&mut c, 17.0);
            // u = −K cos(ωt + φ) = K cos(ωt + φ + 180°).
            let expect = (phi + 180.0_f64).rem_euclid(360.0);
            let d = (ph - expect + 540.0).rem_euclid(360.0) - 180.0;
            // The mirror frequency leaks (1 − ρ)/|1 − ρ e^{2iωTs}| ≈ 5.8 % at most.
            assert!((amp - 3.0).abs() < 0.06 * 3.0, "amp {amp}");
            assert!(d.abs() < 4.0, "phase {ph} vs {expect}");
        }
    }

    #[test]
    fn far_from_the_centre_the_output_is_small() {
        let mut c = NarrowbandFeedback::try_new(params(0.0)).unwrap();
        let (amp, _) = response(&mut c, 4.0);
        // |H| ≈ B / |f − f_c| = 2 / 13 for the resonant branch, plus the mirror's.
        assert!(amp < 3.0 * 0.25, "amp {amp}");
        let mut c = NarrowbandFeedback::try_new(params(0.0)).unwrap();
        let dc: f64 = (0..5000)
            .map(|_| {
                c.step(&ControlInput {
                    error_n: 1.0,
                    time_s: 0.0,
                    position_m: 0.0,
                })
            })
            .last()
            .unwrap();
        assert!(dc.abs() < 3.0 * 0.15, "dc {dc}");
    }

    #[test]
    fn design_phase_compensates_delay_and_plant() {
        // A flat plant with phase −240° at 17 Hz and τ = 40 ms: for a real loop gain
        // φ = 0 + 244.8 + 240 = 484.8 ≡ 124.8°.
        let r = vec![
            ResponsePoint {
                freq_hz: 10.0,
                gain_n_per_nm: 0.5,
                phase_deg: -240.0,
            },
            ResponsePoint {
                freq_hz: 20.0,
                gain_n_per_nm: 0.5,
                phase_deg: -240.0,
            },
        ];
        let phi = design_phase_deg(&r, 17.0, 0.04, 0.0);
        assert!((phi - 124.8).abs() < 1e-9, "{phi}");
        assert!((design_phase_deg(&r, 17.0, 0.04, 90.0) - 214.8).abs() < 1e-9);
        // Then L = K e^{iφ} e^{−iωτ} P has phase 0 (mod 360).
        let arg = phi - 360.0 * 17.0 * 0.04 - 240.0;
        assert!(((arg + 180.0).rem_euclid(360.0) - 180.0).abs() < 1e-9);
    }

    #[test]
    fn response_matches_the_simulated_steady_state() {
        for (phi, f) in [(0.0, 17.0), (225.0, 17.0), (60.0, 15.5), (300.0, 4.0)] {
            let c = NarrowbandFeedback::try_new(params(phi)).unwrap();
            let (re, im) = c.response(f);
            let mut sim = NarrowbandFeedback::try_new(params(phi)).unwrap();
            let (amp, ph) = response(&mut sim, f);
            assert!(
                (re.hypot(im) - amp).abs() < 2e-3 * (1.0 + amp),
                "{f} Hz: {amp}"
            );
            let d = (im.atan2(re).to_degrees() - ph + 540.0).rem_euclid(360.0) - 180.0;
            assert!(
                d.abs() < 0.2,
                "{f} Hz: phase {ph} vs {}",
                im.atan2(re).to_degrees()
            );
        }
    }

    #[test]
    fn closed_loop_response_is_p_over_one_plus_l() {
        // A flat plant P = 0.5 e^{−i30°}; with zero gain the closed loop is the open loop.
        let r: Vec<ResponsePoint> = (1..=5)
            .map(|i| ResponsePoint {
                freq_hz: 2.0 * i as f64,
                gain_n_per_nm: 0.5,
                phase_deg: -30.0,
            })
            .collect();
        let mut p = params(0.0);
        p.gain_nm_per_n = 0.0;
        let cl = closed_loop_response(&r, &p, 0.04).unwrap();
        for (a, b) in r.iter().zip(&cl) {
            assert!((a.gain_n_per_nm - b.gain_n_per_nm).abs() < 1e-12);
            assert!((a.phase_deg - b.phase_deg).abs() < 1e-9);
        }
        // At the centre with φ designed for a real loop gain |L| = K |P| = 1.5: P / 2.5.
        let mut p = params(0.0);
        p.centre_hz = 6.0;
        p.phase_deg = design_phase_deg(&r, 6.0, 0.04, 0.0);
        let cl = closed_loop_response(&r, &p, 0.04).unwrap();
        let c = NarrowbandFeedback::try_new(p).unwrap();
        let (cr, ci) = c.response(6.0);
        let w = -2.0 * PI * 6.0 * 0.04;
        let pp = (
            0.5 * (-30f64).to_radians().cos(),
            0.5 * (-30f64).to_radians().sin(),
        );
        // L = −C e^{−iωτ} P by hand.
        let (er, ei) = (cr * w.cos() - ci * w.sin(), cr * w.sin() + ci * w.cos());
        let (lr, li) = (-(er * pp.0 - ei * pp.1), -(er * pp.1 + ei * pp.0));
        let expect = 0.5 / (1.0 + lr).hypot(li);
        assert!((cl[2].gain_n_per_nm - expect).abs() < 1e-12);
        // |L| ≈ 1.5 and nearly real: the gain is close to 0.5 / 2.5.
        assert!(
            (cl[2].gain_n_per_nm - 0.2).abs() < 0.02,
            "{}",
            cl[2].gain_n_per_nm
        );
    }

    #[test]
    fn bad_parameters_name_their_key() {
        let mut p = params(0.0);
        p.centre_hz = 600.0;
        let e = NarrowbandFeedback::try_new(p).unwrap_err().to_string();
        assert!(
            e.contains("control.ilc.feedback_hz") && e.contains("Nyquist"),
            "{e}"
        );
        let mut p = params(0.0);
        p.bandwidth_hz = 0.0;
        assert!(NarrowbandFeedback::try_new(p)
            .unwrap_err()
            .to_string()
            .contains("feedback_bandwidth_hz"));
        let mut p = params(0.0);
        p.gain_nm_per_n = -1.0;
        assert!(NarrowbandFeedback::try_new(p).is_err());
    }
}
