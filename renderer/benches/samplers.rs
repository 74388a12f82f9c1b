//! The cost of the samplers' numbers, per sampler: one 2-D pair (a pixel offset, of samplers
//! made beforehand), and a camera sample's numbers of a direct-lit sample (its sampler, the
//! pixel offset, a child's first three shader dimensions and one light point).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use poxel_renderer::sampling::{Child, RaySampler, SamplerKind};
use std::hint::black_box;

fn bench_pairs(c: &mut Criterion) {
    let mut g = c.benchmark_group("samplers/pair");
    let samples = 4096u32;
    g.throughput(Throughput::Elements(samples as u64));
    for kind in SamplerKind::ALL {
        let samplers: Vec<RaySampler> = (0..samples)
            .map(|s| RaySampler::camera(kind, (s % 64, s / 64), s % 16, 16, 0))
            .collect();
        g.bench_with_input(
            BenchmarkId::from_parameter(kind),
            &samplers,
            |b, samplers| {
                b.iter(|| {
                    let mut sum = 0.0f32;
                    for r in black_box(samplers) {
                        let [x, y] = r.pixel_offset();
                        sum += x + y;
                    }
                    black_box(sum)
                })
            },
        );
    }
    g.finish();
}

fn bench_samplers(c: &mut Criterion) {
    let mut g = c.benchmark_group("samplers/direct_sample");
    let samples = 4096u32;
    g.throughput(Throughput::Elements(samples as u64));
    for kind in SamplerKind::ALL {
        g.bench_with_input(BenchmarkId::from_parameter(kind), &kind, |b, &kind| {
            b.iter(|| {
                let mut sum = 0.0f32;
                for s in 0..samples {
                    let r = RaySampler::camera(kind, (s % 64, s / 64), s % 16, 16, 0);
                    let [x, y] = r.pixel_offset();
                    let [u, v, w] = r.child(Child::Spawn(0)).shader_dimensions(0);
                    let [p, q, t] = r.light_point(0, 1);
                    sum += x + y + u + v + w + p + q + t;
                }
                black_box(sum)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_pairs, bench_samplers);
criterion_main!(benches);
