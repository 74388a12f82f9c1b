//! The thread pool everything that shades runs in (tiles, the cost pilot, re-shading), each
//! thread with a stack deep enough for shading's recursion.

/// The stack of each thread that shades. Shading recurses once per ray depth (a `trace` in a
/// shader shades the rays it asks for before it returns), and unoptimized builds keep large
/// frames: at `max_depth` 64 a debug build needs about 24 MiB (measured with two mirrors and
/// with two glass panes), a release build under 1 MiB. Only the pages used are committed.
pub const SHADING_STACK_BYTES: usize = 64 << 20;

/// The threads a render of `threads` (`RenderOptions::threads`) runs on: that many, or by
/// default rayon's count (one per core unless `RAYON_NUM_THREADS` says otherwise).
pub fn thread_count(threads: Option<usize>) -> usize {
    threads.unwrap_or_else(rayon::current_num_threads).max(1)
}

/// Runs `work` in a pool made for it, of `threads` threads (default: rayon's count, one per
/// core), each with a [`SHADING_STACK_BYTES`] stack; the calling thread only waits, so its
/// stack does not matter. Everything that shades (tiles, the cost pilot, re-shading) runs here.
pub(crate) fn in_pool<T: Send>(
    threads: Option<usize>,
    work: impl FnOnce() -> T + Send,
) -> Result<T, String> {
    let n = thread_count(threads);
    Ok(rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .stack_size(SHADING_STACK_BYTES)
        .build()
        .map_err(|e| format!("cannot start {n} threads: {e}"))?
        .install(work))
}

#[cfg(test)]
mod tests {
    use super::*;

    const FRAME: usize = 64 << 10;

    /// Recurses `depth` levels deep, each level holding a `FRAME`-byte array on the stack.
    fn recurse(depth: usize) -> u8 {
        let frame = std::hint::black_box([depth as u8; FRAME]);
        if depth == 0 {
            frame[0]
        } else {
            recurse(depth - 1).wrapping_add(frame[FRAME - 1])
        }
    }

    #[test]
    fn pool_threads_have_the_shading_stack() {
        // Half the shading stack: far more than a thread's default 2 MiB (an overflow aborts).
        let depth = SHADING_STACK_BYTES / 2 / FRAME;
        let expected = (1..=depth).fold(0u8, |sum, d| sum.wrapping_add(d as u8));
        for threads in [Some(1), Some(2), None] {
            assert_eq!(in_pool(threads, || recurse(depth)), Ok(expected));
        }
    }
}
