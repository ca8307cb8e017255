//! The chart module's former path, kept so that code written against `crate::svg` still builds;
//! new code uses [`crate::charts`].

pub use crate::charts::*;
