//! SIGINT and SIGTERM: the first asks the running command to stop cleanly (a run then writes
//! everything for the frames processed so far, marked interrupted); a later one exits at once.
//! Signals within [`SAME_REQUEST`] of the first are the same request: `timeout -s INT` and a
//! terminal's Ctrl-C under a wrapper script send one to the process and one to its group.
//! Exiting at once loses only the run's own outputs: the output folder keeps what it held
//! (`crate::output`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Set by the first signal.
static REQUESTED: AtomicBool = AtomicBool::new(false);

/// When the first signal came.
static FIRST: OnceLock<Instant> = OnceLock::new();

/// How long after the first signal another one is the same request.
pub const SAME_REQUEST: Duration = Duration::from_secs(1);

/// The exit code of a command stopped by a signal (128 + SIGINT, as shells report it).
pub const EXIT_CODE: u8 = 130;

/// Installs the handler (once per process; a failure to install is only a warning: the
/// command then dies on a signal as it would without it).
pub fn install() {
    let installed = ctrlc::set_handler(|| {
        let now = Instant::now();
        let first = *FIRST.get_or_init(|| now);
        if REQUESTED.swap(true, Ordering::SeqCst) {
            if is_new_request(first, now) {
                std::process::exit(i32::from(EXIT_CODE));
            }
            return;
        }
        eprintln!(
            "\nmonocle: interrupted: finishing the current frame and writing the outputs (another signal a second from now exits at once, leaving the output folder as it was)"
        );
    });
    if let Err(e) = installed {
        tracing::warn!("cannot handle SIGINT/SIGTERM: {e}");
    }
}

/// Whether a signal at `now` is a new request, after a first one at `first`.
fn is_new_request(first: Instant, now: Instant) -> bool {
    now.duration_since(first) >= SAME_REQUEST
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signals_within_a_second_of_the_first_are_one_request() {
        let first = Instant::now();
        assert!(!is_new_request(first, first));
        assert!(!is_new_request(first, first + Duration::from_millis(900)));
        assert!(is_new_request(first, first + SAME_REQUEST));
    }
}
