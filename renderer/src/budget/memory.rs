//! [`MemoryBudget`]: memory estimated before it is allocated and held against a limit
//! (`poxel render --memory-limit SIZE`).
//!
//! Every stage that allocates in proportion to its input asks its budget first, with an
//! estimate it computes itself beside its own constants: the scene loader for each object's
//! triangles (with the BVH they will need), OBJ parsing for tobj's working memory, textures at
//! their stored size with mips (and the decoder's buffer, whose limit [`image::Limits`] is set
//! from what is left), the BVH build, the lights, radiosity patches, the film of the band being
//! rendered with the renderer's working memory, and the `--vary` caches. What stays allocated
//! is *held*; working memory is only *checked* (it is freed before the next stage). Over the
//! limit is an error before anything is allocated ([`SceneError::MemoryLimit`]), with the
//! estimate and the limit.
//!
//! The estimates are upper bounds from sizes in this crate and per-item figures measured on
//! the libraries (tobj, obvhs, image): the measurements are next to each owner's constants.
//!
//! The default limit ([`machine_memory_limit`]) is three quarters of the machine's memory
//! (`MemTotal` in `/proc/meminfo`), at most what is available now (`MemAvailable`) and at
//! most a cgroup memory limit if one is set; where `/proc/meminfo` cannot be read it is
//! [`FALLBACK_MEMORY_LIMIT`].

use super::max_threads;
use crate::error::SceneError;
use crate::units::Size;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// The limit when the machine's memory cannot be read (no `/proc/meminfo`): 4 GiB.
pub const FALLBACK_MEMORY_LIMIT: u64 = 4 << 30;
/// What the program itself takes before any scene (code, the compiled standard library, thread
/// stacks): a render of the Cornell box peaks at 15 MiB resident in all.
pub const PROGRAM_BYTES: u64 = 32 << 20;

/// A memory limit and the estimated bytes held against it.
#[derive(Debug)]
pub struct MemoryBudget {
    limit: u64,
    held: u64,
    /// The largest item held, for messages.
    largest: Option<(String, u64)>,
    /// The largest estimate checked so far (held plus working memory).
    peak: AtomicU64,
}

impl Clone for MemoryBudget {
    fn clone(&self) -> MemoryBudget {
        MemoryBudget {
            limit: self.limit,
            held: self.held,
            largest: self.largest.clone(),
            peak: AtomicU64::new(self.peak()),
        }
    }
}

impl MemoryBudget {
    /// A budget of `limit` bytes with nothing held.
    pub fn new(limit: u64) -> MemoryBudget {
        MemoryBudget {
            limit,
            held: 0,
            largest: None,
            peak: AtomicU64::new(0),
        }
    }

    /// A budget of `limit` bytes of which `held` are held already (by the program itself).
    pub fn with_held(limit: u64, held: u64) -> MemoryBudget {
        MemoryBudget {
            held,
            ..MemoryBudget::new(limit)
        }
    }

    /// The limit in bytes.
    pub fn limit(&self) -> u64 {
        self.limit
    }

    /// The bytes held so far.
    pub fn held(&self) -> u64 {
        self.held
    }

    /// The largest estimate that passed a check so far: the estimated peak of the stages
    /// checked (what `--stats` reports as `memory_bound`).
    pub fn peak(&self) -> u64 {
        self.peak.load(Ordering::Relaxed)
    }

    /// The bytes still free.
    pub fn remaining(&self) -> u64 {
        self.limit.saturating_sub(self.held)
    }

    /// Checks that `bytes` more for `what` fit beside what is held, without holding them
    /// (working memory), and that the system can give them now ([`reserve_from_system`]:
    /// where it cannot, as under an address-space limit below the budget's, the stage fails
    /// with [`SceneError::OutOfMemory`] before it allocates instead of aborting halfway). The
    /// error names `path` (the file the item comes from) and `what`.
    pub fn check(&self, path: &Path, what: &str, bytes: u64) -> Result<(), SceneError> {
        let needed = self.held.saturating_add(bytes);
        if needed <= self.limit {
            if !reserve_from_system(bytes) {
                return Err(SceneError::OutOfMemory {
                    path: path.to_path_buf(),
                    bytes,
                    what: what.to_string(),
                });
            }
            self.peak.fetch_max(needed, Ordering::Relaxed);
            return Ok(());
        }
        let mut what = format!("{what}: {}", Size(bytes));
        if let Some((largest, size)) = &self.largest {
            if *size > bytes / 4 {
                what.push_str(&format!("; already held: {largest}: {}", Size(*size)));
            }
        }
        Err(SceneError::MemoryLimit {
            path: path.to_path_buf(),
            needed,
            limit: self.limit,
            what,
        })
    }

    /// [`MemoryBudget::check`], then holds the bytes.
    pub fn hold(&mut self, path: &Path, what: &str, bytes: u64) -> Result<(), SceneError> {
        self.check(path, what, bytes)?;
        self.held += bytes;
        if self.largest.as_ref().is_none_or(|(_, b)| bytes > *b) {
            self.largest = Some((what.to_string(), bytes));
        }
        Ok(())
    }
}

/// Whether the system gives `bytes` of address space now: they are reserved and released at
/// once (an untouched reservation costs no memory).
pub fn reserve_from_system(bytes: u64) -> bool {
    let Ok(bytes) = usize::try_from(bytes) else {
        return false;
    };
    let mut probe: Vec<u8> = Vec::new();
    probe.try_reserve_exact(bytes).is_ok()
}

/// Parses a memory size: a number of bytes with an optional binary unit `K`, `M`, `G` or `T`
/// (also written `KB`/`KiB`, any case), e.g. `8G`, `512M`, `1.5G`, `1000000`. At least 1 MiB,
/// at most 1 EiB.
pub fn parse_size(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let digits = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(digits);
    let number: f64 = number
        .parse()
        .map_err(|_| format!("`{text}`: expected a size such as 8G or 512M"))?;
    let shift = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 0,
        "k" | "kb" | "kib" => 10,
        "m" | "mb" | "mib" => 20,
        "g" | "gb" | "gib" => 30,
        "t" | "tb" | "tib" => 40,
        _ => {
            return Err(format!(
                "`{text}`: unknown unit `{unit}` (use K, M, G or T)"
            ))
        }
    };
    let bytes = number * (1u64 << shift) as f64;
    if !(bytes >= (1u64 << 20) as f64 && bytes <= (1u64 << 60) as f64) {
        return Err(format!("`{text}`: must be between 1M and 1024P"));
    }
    Ok(bytes as u64)
}

/// The default memory limit: three quarters of `MemTotal`, at most `MemAvailable`, at most a
/// cgroup limit (v2 `memory.max` or v1 `memory.limit_in_bytes`) and at most what the
/// address-space limit leaves (`RLIMIT_AS`, `ulimit -v`; [`address_space_share`]);
/// [`FALLBACK_MEMORY_LIMIT`] where `/proc/meminfo` cannot be read.
pub fn machine_memory_limit() -> u64 {
    let info = std::fs::read_to_string("/proc/meminfo").ok();
    let cgroups = [
        "/sys/fs/cgroup/memory.max",
        "/sys/fs/cgroup/memory/memory.limit_in_bytes",
    ]
    .map(|f| std::fs::read_to_string(f).ok());
    default_limit(
        info.as_deref(),
        &cgroups,
        address_space_limit(),
        max_threads(),
    )
}

/// [`machine_memory_limit`] from the text of `/proc/meminfo` (`None`: unreadable), of the
/// cgroup limit files, the address-space limit and the most threads a render may run.
fn default_limit(
    meminfo: Option<&str>,
    cgroups: &[Option<String>],
    address_space: Option<u64>,
    threads: usize,
) -> u64 {
    let field = |name: &str| -> Option<u64> {
        let line = meminfo?.lines().find(|l| l.starts_with(name))?;
        let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kib.saturating_mul(1024))
    };
    let mut limit = match field("MemTotal:") {
        Some(total) => total / 4 * 3,
        None => FALLBACK_MEMORY_LIMIT,
    };
    if let Some(available) = field("MemAvailable:") {
        limit = limit.min(available);
    }
    for value in cgroups.iter().flatten() {
        if let Ok(bytes) = value.trim().parse::<u64>() {
            limit = limit.min(bytes / 4 * 3);
        }
    }
    if let Some(bytes) = address_space {
        limit = limit.min(address_space_share(bytes, threads));
    }
    limit.max(1 << 20)
}

/// Address space each thread reserves beyond its share of the heap: its stack (the shading
/// stack, 64 MiB, of which only the pages used are committed) and a malloc arena (glibc
/// reserves 64 MiB per arena). Measured: a render of the Cornell box maps 530 MiB with 2
/// threads, 1.2 GiB with 8, for 12–19 MiB resident.
pub const ADDRESS_SPACE_PER_THREAD: u64 = 160 << 20;
/// Address space the process maps before any scene: code, libraries, the main thread's stack
/// and arena, the global thread pool.
pub const ADDRESS_SPACE_BASE: u64 = 256 << 20;

/// What an address-space limit of `bytes` leaves for the estimates when up to `threads`
/// threads render: three quarters of what the threads' stacks and arenas and the program's
/// own mappings ([`ADDRESS_SPACE_BASE`]) leave, as for the machine's memory. Beyond it an
/// allocation fails where the estimate says it fits, and fails as an abort.
pub fn address_space_share(bytes: u64, threads: usize) -> u64 {
    let reserved = ADDRESS_SPACE_BASE
        .saturating_add(ADDRESS_SPACE_PER_THREAD.saturating_mul(threads as u64 + 1));
    bytes.saturating_sub(reserved) / 4 * 3
}

/// The address-space limit of the process (`RLIMIT_AS`), if it has one.
#[cfg(unix)]
fn address_space_limit() -> Option<u64> {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // Safety: `getrlimit` writes one `rlimit` through the pointer, which points to one.
    let status = unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut limit) };
    // `rlim_t` is 64 bits on Linux, not on every Unix.
    #[allow(clippy::unnecessary_cast)]
    let current = limit.rlim_cur as u64;
    (status == 0 && limit.rlim_cur != libc::RLIM_INFINITY).then_some(current)
}

#[cfg(not(unix))]
fn address_space_limit() -> Option<u64> {
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_binary_units() {
        assert_eq!(parse_size("8G"), Ok(8 << 30));
        assert_eq!(parse_size("512M"), Ok(512 << 20));
        assert_eq!(parse_size("512mib"), Ok(512 << 20));
        assert_eq!(parse_size("1.5G"), Ok(3 << 29));
        assert_eq!(parse_size(" 2 GB "), Ok(2 << 30));
        assert_eq!(parse_size("1048576"), Ok(1 << 20));
        for bad in [
            "",
            "G",
            "8X",
            "-1G",
            "0",
            "1K",
            "nanG",
            "1e30",
            "99999999999T",
        ] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_budget_holds_and_refuses_with_the_estimate() {
        let mut b = MemoryBudget::new(100 << 20);
        let path = Path::new("s.toml");
        b.hold(path, "triangles", 60 << 20).unwrap();
        b.check(path, "bvh", 40 << 20).unwrap();
        assert_eq!(b.held(), 60 << 20);
        let e = b.check(path, "texture t.png", 41 << 20).unwrap_err();
        let SceneError::MemoryLimit { needed, limit, .. } = &e else {
            panic!("{e}")
        };
        assert_eq!((*needed, *limit), (101 << 20, 100 << 20));
        let text = e.to_string();
        assert!(
            text.contains("101.0 MiB") && text.contains("100.0 MiB"),
            "{text}"
        );
        assert!(
            text.contains("texture t.png") && text.contains("triangles"),
            "{text}"
        );
    }

    #[test]
    fn what_the_system_cannot_give_is_an_error_not_an_abort() {
        // More than any address space (2^62 bytes), within a budget of 1 EiB.
        let b = MemoryBudget::new(1 << 62);
        let e = b
            .check(Path::new("s.toml"), "the BVH", 1 << 61)
            .unwrap_err();
        assert!(matches!(e, SceneError::OutOfMemory { .. }), "{e}");
        assert!(e.is_runtime_failure());
        assert!(
            e.to_string().contains("the BVH") && e.to_string().contains("2.0 EiB"),
            "{e}"
        );
        assert_eq!(b.peak(), 0);
        assert!(reserve_from_system(64 << 20));
    }

    #[test]
    fn the_machine_limit_is_positive() {
        assert!(machine_memory_limit() >= 1 << 20);
    }

    #[test]
    fn the_default_limit_takes_the_least_of_memory_cgroup_and_address_space() {
        let info = "MemTotal:       16777216 kB\nMemAvailable:    8388608 kB\n";
        let none = [None, None];
        // Three quarters of 16 GiB is 12, available 8: 8 GiB.
        assert_eq!(default_limit(Some(info), &none, None, 2), 8 << 30);
        let cgroup = [Some("4294967296\n".to_string()), Some("max\n".to_string())];
        assert_eq!(default_limit(Some(info), &cgroup, None, 2), 3 << 30);
        // `ulimit -v 8G` with 8 threads: 8 GiB less 256 MiB and 9 × 160 MiB, three quarters.
        let share = ((8u64 << 30) - (256 << 20) - 9 * (160 << 20)) / 4 * 3;
        assert_eq!(address_space_share(8 << 30, 8), share);
        assert_eq!(default_limit(Some(info), &none, Some(8 << 30), 8), share);
        // An address space smaller than the threads' reservations leaves the floor.
        assert_eq!(default_limit(Some(info), &none, Some(1 << 30), 8), 1 << 20);
        // No /proc/meminfo: the fallback, still bounded by the address space.
        assert_eq!(default_limit(None, &none, None, 2), FALLBACK_MEMORY_LIMIT);
        assert_eq!(
            default_limit(None, &none, Some(2 << 30), 1),
            address_space_share(2 << 30, 1)
        );
    }
}
