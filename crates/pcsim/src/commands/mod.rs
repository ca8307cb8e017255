//! Subcommands with more than a few lines of logic.

pub mod analyze;
pub mod bench;
pub mod beyond;
pub mod cache;
pub mod fmu;
pub mod plot;
pub mod readings;
pub mod reproduce;
pub mod sweep;
