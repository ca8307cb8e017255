//! Ctrl-C (SIGINT) as a request to stop: long commands poll [`interrupted`] between units of
//! work (a sweep between cases), let the running ones finish and write their files, then exit
//! with code 130. A second Ctrl-C ends the process at once. Outputs are written atomically, so
//! even then no file is left half-written under its final name.
//!
//! The handler is the `ctrlc` crate's (a thread woken by the signal, so the work done on a
//! press need not be async-signal-safe; on Windows it handles the console's Ctrl-C too).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Once;

static INTERRUPTED: AtomicBool = AtomicBool::new(false);
static INSTALL: Once = Once::new();

/// Whether Ctrl-C has been pressed since [`install`].
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}

/// Installs the Ctrl-C handler (idempotent). If the handler cannot be installed, Ctrl-C keeps
/// its default meaning (the process ends at once; outputs are still never half-written).
pub fn install() {
    INSTALL.call_once(|| {
        let _ = ctrlc::set_handler(|| {
            if INTERRUPTED.swap(true, Ordering::Relaxed) {
                std::process::exit(130);
            }
        });
    });
}
