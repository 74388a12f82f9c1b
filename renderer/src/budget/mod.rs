//! The limiter: what a render may use — memory ([`memory`]), the frame's worst-case time
//! ([`time`]), the secondary rays of a camera sample ([`rays`]) and worker threads — and the
//! checks against it. It knows no other module of the renderer: each owner of an allocation
//! or a cost computes its own estimate beside its own constants (the scene loader its
//! triangles, [`crate::geometry`] its BVH, [`crate::texture`] its images, [`crate::lights`]
//! its emitters and hierarchy, [`crate::radiosity`] its patches and visibility rays,
//! [`crate::frame`] its tiles and the frame's time) and asks the [`Limits`] it is given.

pub mod memory;
pub mod rays;
pub mod time;

pub use memory::{
    machine_memory_limit, parse_size, MemoryBudget, FALLBACK_MEMORY_LIMIT, PROGRAM_BYTES,
};
pub use rays::RayBudget;
pub use time::DEFAULT_MAX_FRAME_SECONDS;

/// At most this many worker threads per core (`--threads`): more only adds start-up time and
/// memory (each thread keeps its own packets).
pub const MAX_THREADS_PER_CORE: usize = 4;

/// What a render may use: memory, frame time and secondary rays.
#[derive(Clone, Debug)]
pub struct Limits {
    /// The memory limit and what is held of it.
    pub memory: MemoryBudget,
    /// Refuse frames estimated to take longer than this (seconds); `None` renders them anyway
    /// (`--force`).
    pub max_frame_seconds: Option<f64>,
    /// Secondary rays per camera sample.
    pub rays: RayBudget,
}

impl Default for Limits {
    /// The machine's default memory limit, [`DEFAULT_MAX_FRAME_SECONDS`] and the default
    /// ray budget.
    fn default() -> Limits {
        Limits::with_memory(machine_memory_limit())
    }
}

impl Limits {
    /// The default limits with a memory limit of `bytes`, of which [`PROGRAM_BYTES`] are held
    /// for the program itself.
    pub fn with_memory(bytes: u64) -> Limits {
        Limits {
            memory: MemoryBudget::with_held(bytes, PROGRAM_BYTES.min(bytes)),
            max_frame_seconds: Some(DEFAULT_MAX_FRAME_SECONDS),
            rays: RayBudget::default(),
        }
    }
}

/// The largest `--threads` accepted on this machine: [`MAX_THREADS_PER_CORE`] per core.
pub fn max_threads() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    cores * MAX_THREADS_PER_CORE
}

/// Checks a requested thread count: at least 1, at most [`max_threads`].
pub fn check_threads(threads: usize) -> Result<usize, String> {
    let max = max_threads();
    if threads == 0 {
        return Err("--threads must be at least 1".into());
    }
    if threads > max {
        return Err(format!(
            "--threads {threads} is more than {max} ({MAX_THREADS_PER_CORE} per core on this \
             machine)"
        ));
    }
    Ok(threads)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_counts_are_bounded() {
        assert!(check_threads(0).is_err());
        assert_eq!(check_threads(1), Ok(1));
        assert!(check_threads(max_threads()).is_ok());
        assert!(check_threads(max_threads() + 1).is_err());
        assert!(check_threads(100_000).is_err());
    }
}
