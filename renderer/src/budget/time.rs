//! Time: before rendering, each stage that may run long estimates its own worst case — the
//! frame ([`crate::frame::cost`]: the programs' weighted cost bounds, the ray budget, a pilot
//! of the ray trees), the radiosity solve ([`crate::radiosity::check_time`]: its visibility
//! rays) — and refuses it above [`Limits::max_frame_seconds`](super::Limits::max_frame_seconds)
//! ([`DEFAULT_MAX_FRAME_SECONDS`] unless changed; `None` with `--force`), with
//! [`SceneError::FrameCost`](crate::error::SceneError::FrameCost). The estimates are worst
//! cases of the *work*, meant to catch frames that would take days, not to predict seconds.

/// Frames whose worst-case time is estimated above this many seconds (one hour) are refused
/// unless forced.
pub const DEFAULT_MAX_FRAME_SECONDS: f64 = 3600.0;

/// The threads that run at once: `threads`, at most one per core (what a time estimate divides
/// the work by).
pub fn parallelism(threads: usize) -> f64 {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    threads.clamp(1, cores) as f64
}
