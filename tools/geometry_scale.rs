//! Measures a scene's geometry at scale: seconds and peak memory of loading it (OBJ parsing
//! included) and of building its BVH, against the estimates the budgets use
//! (`Geometry::build_bytes`, `Geometry::kept_bytes`), and optionally tobj's parse alone, for
//! docs/bench.md's "Scale" table. Linux only (it reads `/proc/self/status` and resets the
//! peak through `/proc/self/clear_refs` between the steps).
//!
//! ```text
//! cargo run --release -p poxel-renderer --example displaced_sphere -- 1000000 /tmp/sphere
//! cargo run --release -p poxel-renderer --example geometry_scale -- \
//!     /tmp/sphere/displaced_sphere.toml /tmp/sphere/displaced_sphere.obj
//! ```
//!
//! The BVH is built on rayon's global pool (all threads; `RAYON_NUM_THREADS=1` for one), as
//! the renderer builds it.

use poxel_renderer::geometry::{Geometry, TRIANGLE_BYTES};
use poxel_renderer::scene;
use std::path::Path;
use std::time::Instant;

/// `VmHWM` (peak) and `VmRSS` (now) of this process, in bytes.
fn memory() -> (u64, u64) {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
            .map_or(0, |kb| kb * 1024)
    };
    (field("VmHWM:"), field("VmRSS:"))
}

/// Makes `VmHWM` start again from `VmRSS`.
fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

fn mb(bytes: u64) -> f64 {
    bytes as f64 / 1e6
}

/// Seconds of tobj's parse of `obj` alone (the renderer's options), the part of the load that
/// runs on one thread.
fn tobj_seconds(obj: &Path) -> Result<(f64, usize), String> {
    let bytes = std::fs::read(obj).map_err(|e| format!("{}: {e}", obj.display()))?;
    let start = Instant::now();
    let (models, _) = tobj::load_obj_buf(&mut &bytes[..], &tobj::GPU_LOAD_OPTIONS, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| format!("{}: {e}", obj.display()))?;
    let triangles = models.iter().map(|m| m.mesh.indices.len() / 3).sum();
    Ok((start.elapsed().as_secs_f64(), triangles))
}

fn main() {
    let usage = "usage: geometry_scale SCENE.toml [OBJ (also times tobj's parse of it alone)]";
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(path), true) = (args.first(), args.len() <= 2) else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let (_, base) = memory();
    reset_peak();
    let start = Instant::now();
    let s = match scene::load(Path::new(path)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("geometry_scale: {e}");
            std::process::exit(1);
        }
    };
    let load = start.elapsed().as_secs_f64();
    let (load_peak, after_load) = memory();
    let n = s.triangles.len() as u64;
    reset_peak();
    let geometry = Geometry::build(&s.triangles);
    let (build_peak, after_build) = memory();
    let per = |bytes: u64| bytes as f64 / n.max(1) as f64;
    println!("scene           {path}");
    println!("triangles       {n}");
    println!(
        "load            {load:.3} s, peak {:.1} MB above the start ({:.0} B/triangle), \
         keeps {:.1} MB (triangles: {:.0} B each)",
        mb(load_peak.saturating_sub(base)),
        per(load_peak.saturating_sub(base)),
        mb(after_load.saturating_sub(base)),
        TRIANGLE_BYTES
    );
    println!(
        "BVH build       {:.3} s, peak {:.1} MB above the loaded scene ({:.0} B/triangle; \
         estimate {:.0}), keeps {:.1} MB ({:.0} B/triangle, tree {:.0}; estimate {:.0})",
        geometry.build_time.as_secs_f64(),
        mb(build_peak.saturating_sub(after_load)),
        per(build_peak.saturating_sub(after_load)),
        per(Geometry::build_bytes(n)),
        mb(after_build.saturating_sub(after_load)),
        per(after_build.saturating_sub(after_load)),
        per(geometry.bytes() as u64),
        per(Geometry::kept_bytes(n)),
    );
    println!(
        "resident        {:.1} MB with scene and BVH ({:.0} B/triangle)",
        mb(after_build),
        per(after_build)
    );
    // Last: tobj's freed memory would stay in the allocator and hide the load's peak.
    if let Some(obj) = args.get(1) {
        match tobj_seconds(Path::new(obj)) {
            Ok((seconds, triangles)) => {
                println!("tobj parse      {seconds:.3} s ({triangles} triangles, one thread)")
            }
            Err(e) => {
                eprintln!("geometry_scale: {e}");
                std::process::exit(1);
            }
        }
    }
}
