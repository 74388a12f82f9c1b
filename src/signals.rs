//! SIGINT, SIGTERM and SIGHUP: remove the temporary files of outputs being written, then exit
//! with status 128 + the signal (130, 143, 129), as the shell reports a process the signal
//! killed. Outputs already complete stay; an output being replaced keeps its old content.
//!
//! A progressive render that can write the passes it finished ([`stop_renders_on_signal`])
//! takes the first signal as a request instead: it sets the render's
//! [`StopFlag`], the render returns its finished passes, the command writes them and exits
//! with the same status ([`received`]). A second signal exits at once, as above.

use poxel_renderer::frame::StopFlag;
use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use signal_hook::iterator::Signals;
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::Mutex;

/// The flag the next signal sets instead of exiting, while a [`Deferred`] lives.
static DEFERRED: Mutex<Option<StopFlag>> = Mutex::new(None);

/// The signal taken as a stop request (0: none).
static RECEIVED: AtomicI32 = AtomicI32::new(0);

/// Starts the thread that waits for the signals. If they cannot be caught the default action
/// stays (the process dies, leaving the temporary file of an output being written).
pub fn install() {
    let Ok(mut signals) = Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        for signal in signals.forever() {
            // Under the lock, so that once a `Deferred` is dropped `received` is final.
            let mut deferred = DEFERRED.lock().unwrap_or_else(|e| e.into_inner());
            match deferred.take() {
                Some(flag) => {
                    RECEIVED.store(signal, Ordering::SeqCst);
                    flag.stop();
                    drop(deferred);
                    crate::console::eprint_line(format_args!(
                        "{}: stopping after the tiles in flight, then writing the passes \
                         finished (a second signal exits at once)",
                        name(signal)
                    ));
                }
                None => {
                    poxel_renderer::film::remove_temporary_files();
                    std::process::exit(128 + signal);
                }
            }
        }
    });
}

/// While it lives, the first signal sets the flag instead of ending the process.
pub struct Deferred(());

impl Drop for Deferred {
    fn drop(&mut self) {
        *DEFERRED.lock().unwrap_or_else(|e| e.into_inner()) = None;
    }
}

/// Until the guard is dropped, the first SIGINT, SIGTERM or SIGHUP sets `flag` (and is
/// remembered, [`received`]) instead of ending the process.
pub fn stop_renders_on_signal(flag: &StopFlag) -> Deferred {
    *DEFERRED.lock().unwrap_or_else(|e| e.into_inner()) = Some(flag.clone());
    Deferred(())
}

/// The signal that set a deferred stop flag, if one did: the command exits with 128 + it.
/// Final once the [`Deferred`] guard is dropped.
pub fn received() -> Option<i32> {
    match RECEIVED.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// `SIGINT`, `SIGTERM` or `SIGHUP`.
pub fn name(signal: i32) -> &'static str {
    match signal {
        SIGINT => "SIGINT",
        SIGTERM => "SIGTERM",
        SIGHUP => "SIGHUP",
        _ => "a signal",
    }
}
