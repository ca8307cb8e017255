//! `controller = "smith-pi"`: a PI controller around a Smith predictor, the classic compensator of
//! a known loop delay, with its section `[control.smith]`.
//!
//! ## The predictor
//! The model is the step response `a_1 … a_N` of the loop (N of error per N m of torque, `a_j`
//! the response `j` samples after a unit torque step), the one DMC uses (its first
//! `control.dmc.model_horizon` coefficients when that key is set): identified from the
//! plant or read from `control.dmc.step_response_csv`, so it includes the loop delay `d`
//! (sensor + actuator, samples) as leading zeros. Without the delay the same plant answers with
//! `b_j = a_{j+d}` (`b_j = a_N` beyond the model, where it has settled). From the moves
//! `Δu_{k−j} = u_{k−j} − u_{k−j−1}` the controller has made, the model's delayed and undelayed
//! outputs differ by
//! ```text
//! c_k = Σ_{j=1}^{N} (b_j − a_j) Δu_{k−j}          (the terms beyond N are zero)
//! ```
//! and the PI acts on the measured error corrected by it, `e*_k = e_k + c_k`: the error the plant
//! would show now if the loop had no delay. With the exact model the delayed loop then runs as
//! the undelayed loop with the same PI would (tested below), its output delayed by `d`.
//!
//! ## The PI (sample period `Ts`)
//! ```text
//! I_k = I_{k−1} + Ki Ts e*_k,   u_k = −gain_scale (Kp e*_k + I_k)      (crate sign convention)
//! ```
//! With a torque limit `L`, `u_k` is clamped to `[−L, L]` and, while it is clamped, `I` keeps its
//! last value (conditional integration, so the integral does not wind up); the moves the
//! predictor remembers are those of the applied torque. Each step costs O(N) and allocates
//! nothing (a ring of the last N moves).

use super::{ControllerEntry, ControllerKind, Handed, Needs};
use crate::scenario::schema::{closed, req_field, Field, Ty};
use crate::scenario::validate::MAX_GAIN as G;
use crate::scenario::{Scenario, ScenarioError};
use crate::SimError;
use pcs_control::{ControlError, ControlInput, Controller};
use serde::{Deserialize, Serialize};

/// The table's entry of the Smith-predictor PI.
pub struct Entry;

impl ControllerEntry for Entry {
    const NEEDS: Needs = Needs::StepResponse;

    #[rustfmt::skip]
    const FIELDS: &'static [Field] = &[
        // [control.smith]
        req_field!(control.smith.kp, Ty::Float, "N m per N", closed(0.0, G),
            "Proportional gain Kp of the PI.", ""),
        req_field!(control.smith.ki, Ty::Float, "N m per (N s)", closed(0.0, G),
            "Integral gain Ki of the PI.", ""),
    ];
    const SECTIONS: &'static [(&'static str, &'static str)] = &[(
        "control.smith",
        "Smith predictor with a PI (controller = \"smith-pi\"): the PI acts on the measured error \
         plus the difference between the loop's step-response model without and with the loop \
         delay (sensor + actuator) driven by the torque it has applied, the error the plant would \
         show now without the delay. The model is the DMC's (control.dmc: model_horizon, \
         identification_steps, step_response_csv), identified from the plant before the run; \
         it must reach beyond the loop delay. The torque limit (the integral stops while it \
         holds) and gain scale of [control] apply.",
    )];

    /// With `smith-pi`, a model horizon that reaches beyond the loop delay.
    fn check(s: &Scenario) -> Result<(), ScenarioError> {
        if s.control.controller != ControllerKind::SmithPi {
            return Ok(());
        }
        let d = s.sensor_delay_samples() + s.actuator_delay_samples();
        match s.control.dmc.model_horizon {
            Some(n) if (n as usize) <= d => Err(ScenarioError::field(
                "control.dmc.model_horizon",
                n,
                format!(
                    "must exceed the loop delay (sensor + actuator) of {d} samples for the \
                     Smith predictor"
                ),
            )),
            _ => Ok(()),
        }
    }

    fn build(s: &Scenario, handed: &Handed) -> Result<Box<dyn Controller>, SimError> {
        let a = handed.step_response.ok_or_else(|| {
            super::missing(ControllerKind::SmithPi, "needs an identified step response")
        })?;
        let c = &s.control.smith;
        // The DMC's model: the first `control.dmc.model_horizon` coefficients when it is set.
        let mut model = a.to_vec();
        let dm = &s.control.dmc;
        if let Some(n) = dm.model_horizon {
            model.truncate(n as usize);
        }
        // A model within the loop delay (one identified at another delay and shifted, say): the
        // error names the key that set its length.
        let d = s.sensor_delay_samples() + s.actuator_delay_samples();
        if model.len() <= d {
            let n = model.len();
            let (key, value) = if !dm.step_response_csv.is_empty() {
                (crate::identify::MODEL_FILE_KEY, format!("`{}` with {n} samples", dm.step_response_csv))
            } else if dm.model_horizon.is_some() {
                ("control.dmc.model_horizon", n.to_string())
            } else {
                ("control.dmc.identification_steps", n.to_string())
            };
            return Err(SimError::field(
                key,
                value,
                &format!(
                    "must give the Smith predictor's model more samples than the loop delay \
                     (sensor + actuator) of {d} samples"
                ),
            ));
        }
        Ok(Box::new(SmithPi::try_new(SmithPiParams {
            kp: c.kp,
            ki: c.ki,
            step_response: model,
            delay_samples: s.sensor_delay_samples() + s.actuator_delay_samples(),
            sample_time_s: s.sample_time_s(),
            output_limit_nm: s.control.torque_limit_nm,
            gain_scale: s.control.gain_scale,
        })?))
    }
}

/// `[control.smith]`: the gains of the Smith-predictor PI.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SmithConfig {
    /// Proportional gain Kp, N m per N.
    pub kp: f64,
    /// Integral gain Ki, N m per (N s).
    pub ki: f64,
}

impl Default for SmithConfig {
    fn default() -> Self {
        SmithConfig { kp: 0.5, ki: 10.0 }
    }
}

/// Parameters of [`SmithPi`], in SI.
#[derive(Debug, Clone, PartialEq)]
pub struct SmithPiParams {
    /// Proportional gain Kp, N m per N (`>= 0`).
    pub kp: f64,
    /// Integral gain Ki, N m per (N s) (`>= 0`).
    pub ki: f64,
    /// Step-response model `a_1 … a_N` including the loop delay, N per N m, every Ts.
    pub step_response: Vec<f64>,
    /// Loop delay d (sensor + actuator), samples: `d < N`.
    pub delay_samples: usize,
    /// Sample period Ts, s (`> 0`).
    pub sample_time_s: f64,
    /// Torque limit L, N m (`None`: unlimited).
    pub output_limit_nm: Option<f64>,
    /// Factor applied to the output (dimensionless, `>= 0`).
    pub gain_scale: f64,
}

/// The Smith-predictor PI (module docs). Allocation-free in [`Controller::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct SmithPi {
    kp: f64,
    ki_ts: f64,
    scale: f64,
    limit: Option<f64>,
    /// `b_j − a_j` for j = 1..=N.
    weights: Vec<f64>,
    /// The last N moves, `moves[(head + j − 1) % N]` = `Δu_{k−j}`.
    moves: Vec<f64>,
    head: usize,
    integral: f64,
    last_u: f64,
}

impl SmithPi {
    /// Checks the parameters (errors name the scenario key and the valid range) and computes the
    /// predictor's weights.
    pub fn try_new(p: SmithPiParams) -> Result<Self, ControlError> {
        let ts = p.sample_time_s;
        // (key, value as the key gives it, whether it must be above 0 rather than at least 0).
        let limit = p.output_limit_nm.unwrap_or(1.0);
        for (name, v, above) in [
            ("control.sample_time_ms", ts * 1e3, true),
            ("control.smith.kp", p.kp, false),
            ("control.smith.ki", p.ki, false),
            ("control.gain_scale", p.gain_scale, false),
            ("control.torque_limit_nm", limit, true),
        ] {
            if !(v.is_finite() && if above { v > 0.0 } else { v >= 0.0 }) {
                let range = if above { "finite and > 0" } else { "finite and >= 0" };
                return Err(ControlError::out_of_range(name, v, range));
            }
        }
        let a = &p.step_response;
        let n = a.len();
        if n <= p.delay_samples {
            return Err(ControlError::out_of_range(
                "control.dmc.model_horizon",
                n,
                &format!(
                    "more samples than the loop delay of {} samples",
                    p.delay_samples
                ),
            ));
        }
        if let Some(x) = a.iter().find(|x| !x.is_finite()) {
            return Err(ControlError::out_of_range(
                "control.dmc.step_response_csv",
                x,
                "finite step-response coefficients",
            ));
        }
        let d = p.delay_samples;
        let weights = (0..n).map(|i| a[(i + d).min(n - 1)] - a[i]).collect();
        Ok(SmithPi {
            kp: p.kp,
            ki_ts: p.ki * ts,
            scale: p.gain_scale,
            limit: p.output_limit_nm,
            weights,
            moves: vec![0.0; n],
            head: 0,
            integral: 0.0,
            last_u: 0.0,
        })
    }

    /// The predictor's correction `c_k` for the moves made so far.
    fn correction(&self) -> f64 {
        let (older, newer) = self.moves.split_at(self.head);
        // moves[head..] are Δu_{k−1}, Δu_{k−2}, …; then moves[..head] continue the sequence.
        let mut c = 0.0;
        for (w, m) in self.weights.iter().zip(newer.iter().chain(older)) {
            c += w * m;
        }
        c
    }
}

impl Controller for SmithPi {
    fn step(&mut self, input: &ControlInput) -> f64 {
        let e = input.error_n + self.correction();
        let integral = self.integral + self.ki_ts * e;
        let mut u = -self.scale * (self.kp * e + integral);
        match self.limit {
            Some(l) if u.abs() > l => u = u.clamp(-l, l),
            _ => self.integral = integral,
        }
        // Δu_k becomes the newest move: the ring's head moves back by one.
        let n = self.moves.len();
        self.head = (self.head + n - 1) % n;
        self.moves[self.head] = u - self.last_u;
        self.last_u = u;
        u
    }

    fn reset(&mut self) {
        self.moves.iter_mut().for_each(|m| *m = 0.0);
        self.head = 0;
        self.integral = 0.0;
        self.last_u = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(kp: f64, ki: f64, a: &[f64], d: usize) -> SmithPiParams {
        SmithPiParams {
            kp,
            ki,
            step_response: a.to_vec(),
            delay_samples: d,
            sample_time_s: 0.01,
            output_limit_nm: None,
            gain_scale: 1.0,
        }
    }

    /// One sample of `c` at the error `e` (N), its torque (N m).
    fn at(c: &mut dyn Controller, e: f64) -> f64 {
        c.step(&ControlInput {
            error_n: e,
            time_s: 0.0,
            position_m: 0.0,
        })
    }

    /// `a` equals the hand-computed `b` to rounding.
    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * (1.0 + b.abs())
    }

    /// The controller `s` builds on the step response `a`, at a constant error of 1 N, gives
    /// the torques `want`, sample by sample.
    fn torques_at_unit_error(s: &Scenario, a: &[f64], want: &[f64]) {
        let handed = Handed {
            step_response: Some(a),
            ..Default::default()
        };
        let mut c = crate::controllers::build(s, &handed).unwrap();
        for &w in want {
            let u = at(c.as_mut(), 1.0);
            assert!(close(u, w), "got {u} want {w}");
        }
    }

    /// a = [0, 0, 1, 1], d = 2: b = [1, 1, 1, 1], weights [1, 1, 0, 0]. Kp = 0.5, Ki = 0, a
    /// constant measured error 1 (open loop), by hand:
    /// k = 0: c = 0, e* = 1, u = −0.5 (Δu −0.5);
    /// k = 1: c = −0.5, e* = 0.5, u = −0.25 (Δu +0.25);
    /// k = 2: c = 0.25 − 0.5 = −0.25, e* = 0.75, u = −0.375 (Δu −0.125);
    /// k = 3: c = −0.125 + 0.25 = 0.125, e* = 1.125, u = −0.5625.
    #[test]
    fn open_loop_samples_by_hand() {
        let mut c = SmithPi::try_new(params(0.5, 0.0, &[0.0, 0.0, 1.0, 1.0], 2)).unwrap();
        for want in [-0.5, -0.25, -0.375, -0.5625] {
            let u = at(&mut c, 1.0);
            assert!(close(u, want), "got {u} want {want}");
        }
        c.reset();
        assert!(close(at(&mut c, 1.0), -0.5), "reset restarts the sequence");
    }

    /// The integral: Kp = 0, Ki = 10, Ts = 0.01 (Ki Ts = 0.1), no delay (d = 0, weights 0):
    /// u = −0.1, −0.2, −0.3 for a constant error 1; with the limit 0.25 the third sample is
    /// clamped to −0.25 and the integral holds at 0.2, so a zero error then gives −0.2.
    #[test]
    fn integral_and_its_clamp_by_hand() {
        let mut c = SmithPi::try_new(params(0.0, 10.0, &[1.0, 1.0], 0)).unwrap();
        for want in [-0.1, -0.2, -0.3] {
            assert!(close(at(&mut c, 1.0), want));
        }
        let mut p = params(0.0, 10.0, &[1.0, 1.0], 0);
        p.output_limit_nm = Some(0.25);
        let mut c = SmithPi::try_new(p).unwrap();
        for want in [-0.1, -0.2, -0.25] {
            let u = at(&mut c, 1.0);
            assert!(close(u, want), "got {u} want {want}");
        }
        assert!(close(at(&mut c, 0.0), -0.2));
    }

    /// The plant of a step-response model: y_k = Σ_j a_j Δu_{k−j} plus a disturbance.
    fn plant_output(a: &[f64], moves: &[f64], disturbance: f64) -> f64 {
        let n = a.len();
        let k = moves.len();
        (1..=k)
            .map(|j| a[(j - 1).min(n - 1)] * moves[k - j])
            .sum::<f64>()
            + disturbance
    }

    /// With the exact model, the Smith PI on the delayed plant makes the same torques as the
    /// same PI on the undelayed plant (to rounding): the delay is taken out of the loop. A
    /// first-order step response a_j = 0.3 (1 − e^{−j/15}) behind d = 8 samples and a step
    /// disturbance of 40 N; the delayed loop without the predictor, for contrast, differs.
    #[test]
    fn exact_model_gives_the_undelayed_loop() {
        let d = 8;
        let undelayed: Vec<f64> = (1..=150)
            .map(|j| 0.3 * (1.0 - (-(j as f64) / 15.0).exp()))
            .collect();
        let delayed: Vec<f64> = (0..150 + d)
            .map(|i| if i < d { 0.0 } else { undelayed[i - d] })
            .collect();
        let (kp, ki) = (0.8, 20.0);
        let run = |a: &[f64], mut c: Box<dyn Controller>| {
            let mut moves = Vec::new();
            let mut us = Vec::new();
            let mut last = 0.0;
            for _ in 0..600 {
                let e = plant_output(a, &moves, 40.0);
                let u = at(c.as_mut(), e);
                moves.push(u - last);
                last = u;
                us.push(u);
            }
            us
        };
        let pi_undelayed = run(
            &undelayed,
            Box::new(SmithPi::try_new(params(kp, ki, &undelayed, 0)).unwrap()),
        );
        let smith = run(
            &delayed,
            Box::new(SmithPi::try_new(params(kp, ki, &delayed, d)).unwrap()),
        );
        for (k, (a, b)) in pi_undelayed.iter().zip(&smith).enumerate() {
            assert!((a - b).abs() <= 1e-9 * (1.0 + a.abs()), "k = {k}: {a} vs {b}");
        }
        // The PI alone on the delayed plant: the predictor is what makes the two loops equal.
        let plain = run(
            &delayed,
            Box::new(SmithPi::try_new(params(kp, ki, &[1.0], 0)).unwrap()),
        );
        let gap = plain
            .iter()
            .zip(&smith)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(gap > 1.0, "the PI alone differs by {gap} N m only");
        // The torque settles where the disturbance is cancelled: 40 N over the model's last
        // coefficient, 0.3 (1 − e^{−10}) N per N m.
        let settled = -40.0 / undelayed[149];
        assert!((smith[599] - settled).abs() < 1e-6, "u = {}", smith[599]);
    }

    fn scenario(sets: &[(&str, &str)]) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml_with_overrides(None, sets)
    }

    /// Its keys through the scenario: the echo keeps them, a bad value or a model horizon within
    /// the loop delay names its key, and the built controller is the one of its parameters.
    #[test]
    fn scenario_keys_are_checked_and_build_the_controller() {
        let bad = scenario(&[("control.smith.kp", "-1")]).unwrap_err();
        assert!(bad.to_string().contains("control.smith.kp"), "{bad}");
        let sets = [
            ("control.controller", "\"smith-pi\""),
            ("control.sensor_delay_ms", "3"),
            ("control.actuator_delay_ms", "2"),
            ("control.dmc.model_horizon", "5"),
        ];
        let bad = scenario(&sets).unwrap_err().to_string();
        assert!(
            bad.contains("control.dmc.model_horizon") && bad.contains("5 samples"),
            "{bad}"
        );
        let s = scenario(&[
            ("control.controller", "\"smith-pi\""),
            ("control.actuator_delay_ms", "2"),
            ("control.smith.kp", "0.5"),
            ("control.smith.ki", "0"),
        ])
        .unwrap();
        let echo = toml::to_string(&s).unwrap();
        assert_eq!(Scenario::from_toml_str(&echo).unwrap(), s);
        // d = 2 samples (Ts = 1 ms): the hand case of `open_loop_samples_by_hand`.
        torques_at_unit_error(&s, &[0.0, 0.0, 1.0, 1.0], &[-0.5, -0.25, -0.375, -0.5625]);
        let e = crate::controllers::build(&s, &Handed::default()).err().unwrap();
        assert!(e.to_string().contains("step response"), "{e}");
    }

    /// A handed model within the loop delay (d = 2, two samples) names the key that set its
    /// length: the identification's when the model horizon is not set, else the horizon.
    #[test]
    fn a_model_within_the_delay_names_the_key_of_its_length() {
        let sets = [
            ("control.controller", "\"smith-pi\""),
            ("control.actuator_delay_ms", "2"),
        ];
        let a = [0.0, 0.0];
        let handed = Handed {
            step_response: Some(&a),
            ..Default::default()
        };
        let e = crate::controllers::build(&scenario(&sets).unwrap(), &handed)
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("`control.dmc.identification_steps` = 2") && e.contains("of 2 samples"),
            "{e}"
        );
        let mut with_n = sets.to_vec();
        with_n.push(("control.dmc.model_horizon", "3"));
        let e = crate::controllers::build(&scenario(&with_n).unwrap(), &handed)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("`control.dmc.model_horizon` = 2"), "{e}");
    }

    /// `control.dmc.model_horizon` shapes the predictor's model as it does the DMC's: with
    /// N = 3 the handed response [0, 0, 1, 1, 5] (d = 2) is the model [0, 0, 1], weights
    /// [1, 1, 0], and the torques are those of the hand case of `open_loop_samples_by_hand`
    /// (the whole response would weigh the moves 1, 1, 4, 4 and differ from k = 2 on).
    #[test]
    fn the_model_horizon_truncates_the_model() {
        let s = scenario(&[
            ("control.controller", "\"smith-pi\""),
            ("control.actuator_delay_ms", "2"),
            ("control.smith.kp", "0.5"),
            ("control.smith.ki", "0"),
            ("control.dmc.model_horizon", "3"),
        ])
        .unwrap();
        torques_at_unit_error(
            &s,
            &[0.0, 0.0, 1.0, 1.0, 5.0],
            &[-0.5, -0.25, -0.375, -0.5625],
        );
    }

    /// On the default plant with 20 ms sensor and 20 ms actuator delay, where the PID of the
    /// default gains diverges, the Smith PI of the default gains runs `ok` and lowers σ below
    /// that without control (`pcsim run --set control.controller="smith-pi" --set
    /// control.sensor_delay_ms=20 --set control.actuator_delay_ms=20`).
    #[test]
    fn takes_the_delay_out_where_the_pid_diverges() {
        use crate::run::{attempt, run, Recording};
        use crate::verdict::Verdict;
        let delays = [
            ("control.sensor_delay_ms", "20"),
            ("control.actuator_delay_ms", "20"),
        ];
        let with = |c: &str| {
            let mut sets = delays.to_vec();
            sets.push(("control.controller", c));
            scenario(&sets).unwrap()
        };
        let none = run(&with("\"none\""), Recording::Minimal).unwrap();
        let smith = run(&with("\"smith-pi\""), Recording::Minimal).unwrap();
        assert_eq!(smith.assessment.verdict, Verdict::Ok);
        assert!(
            smith.stats.std_n < 0.95 * none.stats.std_n,
            "σ {} N with the Smith PI, {} N without control",
            smith.stats.std_n,
            none.stats.std_n
        );
        let p = with("\"pid\"");
        let cat = crate::build::catenary(&p).unwrap();
        let pid = attempt(&p, cat, Recording::Minimal, &Default::default()).unwrap();
        assert_ne!(pid.assessment.verdict, Verdict::Ok);
    }

    #[test]
    fn bad_parameters_name_the_key() {
        let e = SmithPi::try_new(params(-1.0, 0.0, &[0.0, 1.0], 1)).unwrap_err();
        assert!(e.to_string().contains("control.smith.kp"), "{e}");
        let e = SmithPi::try_new(params(1.0, 0.0, &[0.0, 0.0], 2)).unwrap_err();
        assert!(e.to_string().contains("control.dmc.model_horizon"), "{e}");
        let mut p = params(1.0, 0.0, &[0.0, 1.0], 1);
        p.output_limit_nm = Some(0.0);
        let e = SmithPi::try_new(p).unwrap_err();
        assert!(e.to_string().contains("control.torque_limit_nm = 0"), "{e}");
        let mut p = params(1.0, 0.0, &[0.0, 1.0], 1);
        p.sample_time_s = f64::NAN;
        let e = SmithPi::try_new(p).unwrap_err();
        assert!(e.to_string().contains("control.sample_time_ms"), "{e}");
    }
}
