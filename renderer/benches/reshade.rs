//! Re-shading (`--vary`): a full frame of `examples/scenes/reshade.toml` against
//! `reshade::render_varying` with 2 and with 10 values of `glossy.ns`. The cost of each
//! further frame is (vary_10 − vary_2) / 8; the target is a full frame / that ≥ 5.
//!
//! `cargo bench -p poxel-renderer --bench reshade`

use criterion::{criterion_group, criterion_main, Criterion};
use poxel_compiler::Value;
use poxel_optimizer::Level;
use poxel_renderer::prepare::{CompileOptions, Prepared};
use poxel_renderer::reshade::{render_varying, Method};
use poxel_renderer::{scene, RenderOptions};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes/reshade.toml");
    let s = scene::load(&path).unwrap();
    let options = CompileOptions::level(Level::O2);
    let renderer = Prepared::new(s.clone(), options.clone()).unwrap().renderer;
    let opts = RenderOptions::default();
    let values = |n: usize| -> Vec<Value> {
        (0..n)
            .map(|k| Value::Float(5.0 * 1.6f32.powi(k as i32)))
            .collect()
    };
    let mut g = c.benchmark_group("reshade/glossy.ns");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(4));
    g.bench_function("full_frame", |b| {
        b.iter(|| black_box(renderer.render(&opts).unwrap()))
    });
    for n in [2, 10] {
        let v = values(n);
        let first = render_varying(s.clone(), &options, "glossy", "ns", &v, &opts).unwrap();
        assert!(matches!(first.method, Method::Reshaded { .. }));
        g.bench_function(format!("vary_{n}"), |b| {
            b.iter(|| {
                black_box(render_varying(s.clone(), &options, "glossy", "ns", &v, &opts).unwrap())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
