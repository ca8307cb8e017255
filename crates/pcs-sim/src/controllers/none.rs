//! `controller = "none"`: no active control (the passive pantograph), no section of its own.

use super::{ControllerEntry, Handed};
use crate::scenario::Scenario;
use crate::SimError;
use pcs_control::{Controller, NoControl};

/// The table's entry of the uncontrolled pantograph.
pub struct Entry;

impl ControllerEntry for Entry {
    fn build(_s: &Scenario, _handed: &Handed) -> Result<Box<dyn Controller>, SimError> {
        Ok(Box::new(NoControl))
    }
}
