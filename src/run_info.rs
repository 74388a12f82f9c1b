//! What a run ran on, for the records that outlive it (`render --stats`, `bench`'s
//! `runs.json`, the `poxel report` page): poxel's version and commit, the CPU, the VM's
//! instruction-set path, the thread count and the OS. One [`RunInfo`] serves them all, so
//! the records name the same things the same way.

use serde::Serialize;

/// poxel's version (the workspace's).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The commit the binary was built from (`git rev-parse --short HEAD` at build time), or
/// `unknown` when it was built without git or outside a repository.
pub const COMMIT: &str = env!("POXEL_COMMIT");

/// `poxel --version`: the version and the commit.
pub const LONG_VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (", env!("POXEL_COMMIT"), ")");

/// The machine and build a run ran on.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunInfo {
    /// poxel's version ([`VERSION`]).
    pub version: &'static str,
    /// The commit ([`COMMIT`]; `unknown` if not known at build time).
    pub commit: &'static str,
    /// The CPU model (Linux: `/proc/cpuinfo`'s `model name`; else `unknown`).
    pub cpu: String,
    /// The VM's instruction-set path on this CPU: `avx2+fma` or `baseline`.
    pub isa: &'static str,
    /// The threads the run shades on.
    pub threads: usize,
    /// The operating system (`linux`, `macos`, `windows`, …).
    pub os: &'static str,
    /// The CPU architecture (`x86_64`, `aarch64`, …).
    pub arch: &'static str,
}

impl RunInfo {
    /// This build on this machine, for a run of `threads` (`--threads`; `None`: the
    /// renderer's default).
    pub fn new(threads: Option<usize>) -> RunInfo {
        RunInfo {
            version: VERSION,
            commit: COMMIT,
            cpu: cpu_model(),
            isa: poxel_vm::Vm::new().isa_name(),
            threads: poxel_renderer::frame::pool::thread_count(threads),
            os: std::env::consts::OS,
            arch: std::env::consts::ARCH,
        }
    }

    /// One line for a page: `poxel 0.1.0 (abc1234), CPU, VM avx2+fma, N threads, linux x86_64`.
    pub fn describe(&self) -> String {
        format!(
            "poxel {} ({}), {}, VM {}, {} threads, {} {}",
            self.version, self.commit, self.cpu, self.isa, self.threads, self.os, self.arch
        )
    }

    /// As JSON.
    pub fn json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("run metadata serializes")
    }
}

/// The CPU model of this machine, or `unknown`.
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| model_name(&text))
        .unwrap_or_else(|| "unknown".into())
}

/// The first `model name` of a `/proc/cpuinfo` text.
fn model_name(cpuinfo: &str) -> Option<String> {
    cpuinfo
        .lines()
        .filter_map(|l| l.split_once(':'))
        .find(|(key, _)| key.trim() == "model name")
        .map(|(_, model)| model.trim().to_string())
        .filter(|m| !m.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cpu_model_is_read_from_cpuinfo() {
        let text = "processor\t: 0\nvendor_id\t: GenuineIntel\nmodel\t\t: 85\n\
                    model name\t: Intel(R) Xeon(R) CPU @ 2.00GHz\nprocessor\t: 1\n\
                    model name\t: other\n";
        assert_eq!(
            model_name(text).as_deref(),
            Some("Intel(R) Xeon(R) CPU @ 2.00GHz")
        );
        assert_eq!(model_name("processor\t: 0\nmodel\t: 85\n"), None);
        assert_eq!(model_name("model name\t:\n"), None);
    }

    #[test]
    fn run_info_names_this_build_and_machine() {
        let info = RunInfo::new(Some(3));
        assert_eq!(info.version, env!("CARGO_PKG_VERSION"));
        assert!(!info.commit.is_empty());
        assert!(!info.cpu.is_empty());
        assert!(["avx2+fma", "baseline"].contains(&info.isa));
        assert_eq!(info.threads, 3);
        assert_eq!(info.os, std::env::consts::OS);
        assert!(RunInfo::new(None).threads >= 1);
        let json = info.json();
        for key in ["version", "commit", "cpu", "isa", "threads", "os", "arch"] {
            assert!(json.get(key).is_some(), "{key}");
        }
        let line = info.describe();
        assert!(line.starts_with(&format!("poxel {} (", VERSION)), "{line}");
        assert!(line.contains("3 threads"), "{line}");
    }
}
