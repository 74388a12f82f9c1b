//! [`StopFlag`]: a request to stop a render early, from outside it (a signal handler, a
//! binding's Ctrl-C, a user interface).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// A request to stop a render early, shared by the render and whoever may ask (clones share
/// one flag). The renderer checks it before each tile; once it is set no further tile is
/// started, the tiles in flight finish, and the render returns:
///
/// - a progressive render ([`Renderer::render_progressive`](crate::Renderer::render_progressive))
///   drops the pass it was in and returns the passes finished before it
///   ([`Ended::Stopped`](super::progressive::Ended::Stopped)), or
///   [`SceneError::Stopped`](crate::SceneError::Stopped) if no pass finished;
/// - any other render ([`Renderer::render_rows`](crate::Renderer::render_rows),
///   [`Renderer::render`](crate::Renderer::render)) returns
///   [`SceneError::Stopped`](crate::SceneError::Stopped): its tiles hold all their samples
///   at once, so no smaller image is complete.
///
/// The renderer knows nothing of signals: the `poxel` command sets the flag on SIGINT or
/// SIGTERM, an embedding sets it on whatever its own interrupt is. Setting it is cheap and
/// safe from any thread; it is never cleared (make a new flag for the next render).
#[derive(Clone, Debug, Default)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    /// A flag not set.
    pub fn new() -> StopFlag {
        StopFlag::default()
    }

    /// Asks the renders watching this flag to stop.
    pub fn stop(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether [`StopFlag::stop`] was called.
    pub fn is_stopped(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}
