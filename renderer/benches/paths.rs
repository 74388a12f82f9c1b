//! Camera paths per second: McGuire's CornellBox-Original path traced with `path_lambert()`
//! (`examples/scenes/bench/mcguire_gi.toml`: max depth 64, Russian roulette), and the same box
//! lit directly (`examples/scenes/bench/mcguire_direct.toml`), at -O2 on 1 and 2 threads. The
//! throughput is camera paths (pixels × samples): per second and per thread on 1 thread,
//! divide by 2 on 2. The rays each path traces (camera, shadow, bounce), counted by a pilot
//! render, are printed first: rays per second are paths per second times that.
//!
//! `cargo bench -p poxel-renderer --bench paths`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use poxel_optimizer::Level;
use poxel_renderer::prepare::{CompileOptions, Prepared};
use poxel_renderer::{scene, RenderOptions, Renderer};
use std::hint::black_box;
use std::path::{Path, PathBuf};

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes")
}

fn prepared(name: &str) -> Renderer {
    let s = scene::load(&examples().join(name)).unwrap();
    Prepared::new(s, CompileOptions::level(Level::O2))
        .unwrap()
        .renderer
}

/// 128 × 128 pixels, 4 samples each: 65 536 camera paths per iteration.
fn options(threads: usize) -> RenderOptions {
    RenderOptions {
        size: Some((128, 128)),
        spp: Some(4),
        threads: Some(threads),
        ..RenderOptions::default()
    }
}

fn bench_paths(c: &mut Criterion) {
    for (label, name) in [
        ("gi", "bench/mcguire_gi.toml"),
        ("direct", "bench/mcguire_direct.toml"),
    ] {
        let r = prepared(name);
        let paths = 128 * 128 * 4;
        let stats = r.render(&options(1)).unwrap().1;
        eprintln!(
            "mcguire_{label}: {:.2} rays and {:.2} shading samples per camera path",
            stats.rays as f64 / paths as f64,
            stats.shading_samples as f64 / paths as f64
        );
        let mut g = c.benchmark_group(format!("paths/mcguire_{label}"));
        g.sample_size(10);
        g.throughput(Throughput::Elements(paths));
        for threads in [1usize, 2] {
            let opts = options(threads);
            g.bench_with_input(BenchmarkId::new("threads", threads), &opts, |b, o| {
                b.iter(|| black_box(r.render(o).unwrap().1.rays))
            });
        }
        g.finish();
    }
}

criterion_group!(benches, bench_paths);
criterion_main!(benches);
