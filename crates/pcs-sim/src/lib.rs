//! # pcs-sim: the closed loop, scenarios and studies
//!
//! The paper's Fig. 1 wired together: the plant of `pcs-model`, the sensor delay, the sampled
//! controller of `pcs-control` with its zero-order hold, and the actuator delay, stepped one
//! controller sample at a time ([`session`]); scenario files (serde/TOML) and presets ([`scenario`]) and their mapping
//! onto model objects ([`build`]); one run ([`run`]); EN 50317/50318 statistics ([`metrics`]);
//! the DMC step-response identification ([`identify`]); the learning experiments of trip-to-trip
//! learning ([`learn`]) and their held-out evaluation ([`heldout`]); the one runner of lists of
//! independent runs ([`grid`]) under the sweeps ([`sweep`]), the paper's study ([`study`]), the
//! readings ([`readings`]) and the experiments beyond the paper ([`beyond`]).
#![warn(missing_docs)]

pub mod analysis;
pub mod beyond;
pub mod build;
pub mod cache;
pub mod case;
pub mod controllers;
pub mod grid;
pub mod heldout;
pub mod identify;
pub mod learn;
pub mod line_file;
pub mod metrics;
pub mod readings;
pub mod roof;
pub mod run;
pub mod scenario;
pub mod session;
pub mod study;
pub mod sweep;
pub mod table;
pub mod timeline;
pub mod tuning;
pub mod verdict;

use pcs_control::ControlError;
use pcs_model::ModelError;
use scenario::ScenarioError;

/// Errors of the simulation layer. Each names what the user can change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The scenario is malformed or inconsistent.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A model parameter is out of range, or the run diverged.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A controller parameter is out of range.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// The statistics could not be computed.
    #[error(transparent)]
    Stats(#[from] metrics::StatsError),
    /// A session was used out of turn (stepped after its end, given a state of another shape).
    #[error("{0}")]
    Session(String),
}

impl SimError {
    /// A field error (field, value, valid range).
    pub fn field(field: &str, value: impl std::fmt::Display, range: &str) -> Self {
        SimError::Scenario(ScenarioError::field(field, value, range.to_string()))
    }

    /// Whether the error ended a run that had started (a numerical failure or the pantograph
    /// reaching its stop, [`SimError::failure_kind`]) as opposed to bad input: the run
    /// diverged.
    pub fn is_numerical(&self) -> bool {
        self.failure_kind().is_some()
    }

    /// What ended a run early, if this error did: [`FailureKind::EndStop`] for the pantograph
    /// driven onto its stop (a physical event), [`FailureKind::Numerical`] for a numerical
    /// failure; `None` for bad input.
    pub fn failure_kind(&self) -> Option<FailureKind> {
        match self {
            SimError::Model(ModelError::EndStop { .. }) => Some(FailureKind::EndStop),
            SimError::Model(ModelError::Numerical { .. }) => Some(FailureKind::Numerical),
            _ => None,
        }
    }
}

/// What ended a run before the end of the line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FailureKind {
    /// The closed loop drove the pantograph onto its stop (or the pan-head far below the wire):
    /// a physical event of this loop and its gains, not a time-step problem.
    EndStop,
    /// The numerical solution blew up (non-finite state, runaway force, a failed solve).
    Numerical,
}

impl FailureKind {
    /// The name written in outputs: `end-stop` or `numerical`.
    pub fn name(self) -> &'static str {
        match self {
            FailureKind::EndStop => "end-stop",
            FailureKind::Numerical => "numerical",
        }
    }
}
