//! DMC-Fuzzy-PID, the paper's §4.2 and Fig. 12: dynamic matrix control combined with the
//! improved fuzzy adaptive PID.
//!
//! The paper says: "use the prediction controller to obtain the deviation between the optimal
//! input value and the given input value and the deviation conversion rate as the input of the
//! fuzzy PID controller. Then according to the principle of fuzzy control, the three parameters
//! of the PID controller are adjusted online, and then the output is applied to the controlled
//! object to determine the input value of the prediction controller." The wiring is left open;
//! [`DmcFuzzyWiring`] offers three readings (block diagrams in `docs/control-dmc.md`):
//!
//! * [`DmcFuzzyWiring::PredictedError`] (default): the fuzzy PID acts on the DMC-predicted error
//!   `ê(k) = ỹ(k+d|k)` (`d` = delay samples): the error the plant will show at the last sample
//!   the present move cannot yet affect, i.e. what a delay-free plant would show now. This is a
//!   Smith predictor whose model is DMC's step response and whose mismatch correction is DMC's
//!   feedback correction (Eq. 13). With an exact model the loop behaves like the fuzzy PID on the
//!   delay-free plant, shifted by the delay.
//! * [`DmcFuzzyWiring::DmcPlusCorrection`]: DMC's own output `u_dmc(k) = u_dmc(k−1) + Δu*(k)`
//!   plus a fuzzy-PID correction acting on the measured (delayed) error.
//! * [`DmcFuzzyWiring::Literal`]: the fuzzy PID's input is the deviation between DMC's optimal
//!   input `u*(k) = u(k−1) + Δu*(k)` and the applied input `u(k−1)`, i.e. `Δu*(k)`, converted to
//!   an equivalent force with the model's steady-state gain `a_N`: `ê(k) = −a_N Δu*(k)`.
//!
//! In every wiring the torque applied to the plant is what the DMC predictor is told
//! ([`Dmc::notify_applied`]), and the predictor is corrected with the measured error each
//! sample, so the predictions stay consistent whatever the fuzzy PID does. One update costs O(N)
//! (the DMC correction and prediction update) plus the fuzzy inference, and allocates nothing.

use crate::dmc::{Dmc, DmcParams};
use crate::fuzzy::{FuzzyPid, FuzzyPidConfig};
use crate::{ControlError, ControlInput, Controller, Gains};

/// How the DMC predictor and the improved fuzzy PID are combined (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum DmcFuzzyWiring {
    /// Fuzzy PID on the predicted error `ỹ(k+d|k)` (a Smith predictor built from DMC's model and
    /// correction); its output is the control. The default.
    #[default]
    PredictedError,
    /// DMC's optimal move accumulated into `u_dmc`, plus the fuzzy PID's output on the measured
    /// error.
    DmcPlusCorrection,
    /// Fuzzy PID on the equivalent force `−a_N Δu*(k)` of the deviation between DMC's optimal
    /// input and the applied input (the paper's words taken literally).
    Literal,
}

/// DMC-Fuzzy-PID controller (paper §4.2, Fig. 12). Output in N m, positive raises the head.
#[derive(Debug, Clone)]
pub struct DmcFuzzyPid {
    dmc: Dmc,
    fuzzy: FuzzyPid,
    wiring: DmcFuzzyWiring,
    /// DMC's own accumulated output (wiring `DmcPlusCorrection`), N m.
    u_dmc: f64,
    /// Steady-state gain of the model `a_N` (wiring `Literal`), N per N m.
    static_gain: f64,
    /// The error fed to the fuzzy PID at the last step, N.
    fuzzy_input: f64,
}

impl DmcFuzzyPid {
    /// Builds the DMC part from `dmc` (see [`Dmc::try_new`]) and the fuzzy PID from `fuzzy`
    /// sampled every `sample_time_s` (s); the output limit is `dmc.output_limit_nm`.
    ///
    /// # Errors
    /// Those of [`Dmc::try_new`] and [`FuzzyPid::try_new`]; for [`DmcFuzzyWiring::Literal`],
    /// `control.dmc.step_response` when its last coefficient `a_N` is zero or the DMC gain has
    /// the wrong sign for negative feedback (`a_N Σd ≤ 0`).
    pub fn try_new(
        dmc: DmcParams,
        fuzzy: FuzzyPidConfig,
        wiring: DmcFuzzyWiring,
        sample_time_s: f64,
    ) -> Result<Self, ControlError> {
        let dmc = Dmc::try_new(dmc)?;
        let fuzzy = FuzzyPid::try_new(fuzzy, sample_time_s)?;
        let static_gain = *dmc.params().step_response.last().unwrap_or(&0.0);
        if wiring == DmcFuzzyWiring::Literal {
            let sum_d: f64 = dmc.gain_row().iter().sum();
            ControlError::check(
                static_gain * sum_d > 0.0,
                "control.dmc.step_response",
                format_args!("a_N = {static_gain}"),
                "a settled, nonzero a_N of the same sign as the DMC gain (Literal wiring)",
            )?;
        }
        Ok(DmcFuzzyPid {
            dmc,
            fuzzy,
            wiring,
            u_dmc: 0.0,
            static_gain,
            fuzzy_input: 0.0,
        })
    }

    /// The wiring in use.
    pub fn wiring(&self) -> DmcFuzzyWiring {
        self.wiring
    }

    /// The DMC part (predictions, gain, last output).
    pub fn dmc(&self) -> &Dmc {
        &self.dmc
    }

    /// The inner improved fuzzy PID.
    pub fn fuzzy(&self) -> &FuzzyPid {
        &self.fuzzy
    }

    /// The error fed to the fuzzy PID at the last step, N: `ỹ(k+d|k)`, the measured error, or
    /// `−a_N Δu*(k)` depending on the wiring.
    pub fn fuzzy_input(&self) -> f64 {
        self.fuzzy_input
    }
}

impl Controller for DmcFuzzyPid {
    fn step(&mut self, input: &ControlInput) -> f64 {
        self.dmc.correct(input.error_n);
        let u_prev = self.dmc.output();
        let u = match self.wiring {
            DmcFuzzyWiring::PredictedError => {
                self.fuzzy_input = self.dmc.predicted(self.dmc.delay_samples());
                let u = self.fuzzy.step(&ControlInput {
                    error_n: self.fuzzy_input,
                    ..*input
                });
                self.dmc.limit(u)
            }
            DmcFuzzyWiring::DmcPlusCorrection => {
                self.u_dmc += self.dmc.optimal_move();
                self.fuzzy_input = input.error_n;
                let correction = self.fuzzy.step(input);
                let u = self.dmc.limit(self.u_dmc + correction);
                // Back-calculation: DMC's share does not wind up beyond the limit.
                self.u_dmc = u - correction;
                u
            }
            DmcFuzzyWiring::Literal => {
                self.fuzzy_input = -self.static_gain * self.dmc.optimal_move();
                let u = self.fuzzy.step(&ControlInput {
                    error_n: self.fuzzy_input,
                    ..*input
                });
                self.dmc.limit(u)
            }
        };
        self.dmc.commit(u - u_prev);
        u
    }

    fn reset(&mut self) {
        self.dmc.reset();
        self.fuzzy.reset();
        self.u_dmc = 0.0;
        self.fuzzy_input = 0.0;
    }

    fn gains(&self) -> Option<Gains> {
        self.fuzzy.gains()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dmc::ControlWeight;

    fn dmc_params(a: Vec<f64>, delay: usize) -> DmcParams {
        DmcParams {
            prediction_horizon: a.len(),
            control_horizon: 1,
            control_weight: ControlWeight::Uniform(0.1),
            delay_samples: delay,
            error_weights: None,
            output_limit_nm: Some(50.0),
            step_response: a,
        }
    }

    #[test]
    fn positive_error_lowers_the_head_in_every_wiring() {
        for wiring in [
            DmcFuzzyWiring::PredictedError,
            DmcFuzzyWiring::DmcPlusCorrection,
            DmcFuzzyWiring::Literal,
        ] {
            let mut c = DmcFuzzyPid::try_new(
                dmc_params(vec![0.0, 0.0, 0.5, 0.8, 0.9, 1.0], 2),
                FuzzyPidConfig::improved(),
                wiring,
                1e-3,
            )
            .unwrap();
            let u = c.step(&ControlInput {
                error_n: 5.0,
                ..Default::default()
            });
            assert!(u < 0.0, "{wiring:?}: u = {u}");
            // The predictor was told the applied torque.
            assert_eq!(c.dmc().output(), u);
            assert!((c.dmc().predicted(3) - (5.0 + 0.5 * u)).abs() < 1e-12);
        }
    }

    #[test]
    fn predicted_error_input_is_the_free_prediction_at_the_delay() {
        let mut c = DmcFuzzyPid::try_new(
            dmc_params(vec![0.0, 0.0, 0.5, 0.8, 0.9, 1.0], 2),
            FuzzyPidConfig::improved(),
            DmcFuzzyWiring::PredictedError,
            1e-3,
        )
        .unwrap();
        let inp = |e| ControlInput {
            error_n: e,
            ..Default::default()
        };
        // k = 0: prediction 0, measured 5: every prediction is corrected to 5; ê = ỹ(2|0) = 5.
        let u0 = c.step(&inp(5.0));
        assert_eq!(c.fuzzy_input(), 5.0);
        // k = 1: the plant (exactly this model) shows y(1) = 5 + a_1 u0 = 5, no correction.
        // ê = ỹ(3|1) = 5 + a_3 u0: the delay-free output, which already holds u(k−1).
        let u1 = c.step(&inp(5.0));
        assert!((c.fuzzy_input() - (5.0 + 0.5 * u0)).abs() < 1e-12);
        // k = 2: y(2) = 5 + a_2 Δu0 + a_1 Δu1 = 5; ê = ỹ(4|2) = 5 + a_4 Δu0 + a_3 Δu1 (the
        // model works on moves: Δu0 = u0, Δu1 = u1 − u0).
        c.step(&inp(5.0));
        assert!((c.fuzzy_input() - (5.0 + 0.8 * u0 + 0.5 * (u1 - u0))).abs() < 1e-12);
        // k = 3 with a measurement 1 N above the prediction 5 + a_3 Δu0: ê moves by h·1 = 1.
        let y3 = 5.0 + 0.5 * u0 + 1.0;
        let before = c.dmc().predicted(3); // ỹ(5|2), which u(3) cannot affect
        c.step(&inp(y3));
        assert!((c.fuzzy_input() - (before + 1.0)).abs() < 1e-12);
    }

    #[test]
    fn literal_wiring_needs_a_settled_nonzero_gain() {
        let err = DmcFuzzyPid::try_new(
            dmc_params(vec![0.0, 1.0, 0.0], 1),
            FuzzyPidConfig::improved(),
            DmcFuzzyWiring::Literal,
            1e-3,
        )
        .unwrap_err();
        let ControlError::OutOfRange { name, .. } = err;
        assert_eq!(name, "control.dmc.step_response");
        // The other wirings do not need a_N.
        assert!(DmcFuzzyPid::try_new(
            dmc_params(vec![0.0, 1.0, 0.0], 1),
            FuzzyPidConfig::improved(),
            DmcFuzzyWiring::PredictedError,
            1e-3,
        )
        .is_ok());
    }
}
