//! SIGINT and SIGTERM: the first asks the running command to stop cleanly (a run then writes
//! everything for the frames processed so far, marked interrupted); the second exits at once.

use std::sync::atomic::{AtomicBool, Ordering};

/// Set by the first signal.
static REQUESTED: AtomicBool = AtomicBool::new(false);

/// The exit code of a command stopped by a signal (128 + SIGINT, as shells report it).
pub const EXIT_CODE: u8 = 130;

/// Installs the handler (once per process; a failure to install is only a warning: the
/// command then dies on a signal as it would without it).
pub fn install() {
    let installed = ctrlc::set_handler(|| {
        if REQUESTED.swap(true, Ordering::SeqCst) {
            std::process::exit(i32::from(EXIT_CODE));
        }
        eprintln!(
            "\nmonocle: interrupted: finishing the current frame and writing the outputs (a second signal exits at once)"
        );
    });
    if let Err(e) = installed {
        tracing::warn!("cannot handle SIGINT/SIGTERM: {e}");
    }
}

/// Whether a signal asked the command to stop.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// The error a command returns when it stopped on a signal after writing what it had.
#[derive(Debug)]
pub struct Interrupted(pub String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Interrupted {}
