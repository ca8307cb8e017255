//! pcsim's plant as an FMI 2.0 Co-Simulation FMU: the loop of Fig. 1 (sensor delay, zero-order
//! hold, actuator delay, limit, lag, noise) around the pantograph–rigid-catenary plant, with
//! the controller left to the importer.
//!
//! - [`model`]: the variables, units, GUID and the `modelDescription.xml` (`pcsim fmu` writes
//!   it; the binary answers to the same value references).
//! - [`instance`]: one instance's state machine over a [`pcs_sim::session::Session`], in safe
//!   Rust.
//! - `ffi`: every `fmi2*` C function, each under `catch_unwind`.
//!
//! Built as a `cdylib`, this crate is the FMU's `binaries/<platform>/pcsim_plant` library;
//! docs/fmu.md tells what the FMU holds and how an importer drives it.

mod ffi;
pub mod instance;
pub mod model;
