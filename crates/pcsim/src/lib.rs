//! # pcsim: command-line workbench and report layer
//!
//! Commands (`run`, `sweep`, `merge`, `plot`, `analyze`, `surface`, `reproduce`, `scenario`,
//! `presets`, `bench`), file writers (CSV, JSON, NumPy `.npz`, MATLAB `.mat`, atomic writes),
//! the SVG charts (`charts`), the figures built with them (`figures`) and the HTML report.
//! Physics lives in `pcs-model`, the loop and studies in `pcs-sim`, controllers in `pcs-control`.
#![warn(missing_docs)]

pub mod charts;
pub mod cli;
pub mod commands;
pub mod common;
pub mod figures;
pub mod formats;
pub mod io;
pub mod report;
pub mod signal;
pub mod svg;
