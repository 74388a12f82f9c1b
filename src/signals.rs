//! SIGINT, SIGTERM and SIGHUP: remove the temporary files of outputs being written, then exit
//! with status 128 + the signal (130, 143, 129), as the shell reports a process the signal
//! killed. Outputs already complete stay; an output being replaced keeps its old content.

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

/// Starts the thread that waits for the signals. If they cannot be caught the default action
/// stays (the process dies, leaving the temporary file of an output being written).
pub fn install() {
    let Ok(mut signals) = Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            poxel_renderer::film::remove_temporary_files();
            std::process::exit(128 + signal);
        }
    });
}
