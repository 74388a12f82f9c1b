//! Time per light sample: each area-light kind (a rectangular quad light, an OBJ-style quad
//! mesh light, a single emissive triangle, an emissive sphere) sampled by area and by solid
//! angle from points spread below it.
//!
//! `cargo bench --bench lights` runs the criterion groups `lights/<light>/<method>`
//! (throughput in samples).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glam::Vec3;
use poxel_renderer::lights::{Light, LightSampling};
use poxel_renderer::scene;
use std::hint::black_box;
use std::path::Path;

const LAMP: &str = r#"
[render]
size = [4, 4]
[camera]
position = [0.0, 0.0, -4.0]
look_at = [0.0, 0.0, 0.0]
[materials.lamp]
shader = "emission()"
emission = [1.0, 1.0, 1.0]
"#;

/// The mesh light of `objects` (with the lamp material).
fn mesh_light(objects: &str) -> Light {
    let s = scene::load_str(Path::new("lamp.toml"), &format!("{LAMP}{objects}")).unwrap();
    s.lights[0].clone()
}

fn lights() -> Vec<(&'static str, Light)> {
    // The McGuire box's lamp: 0.47 × 0.38 at height 1.98, emitting down.
    let corner = Vec3::new(-0.24, 1.98, -0.22);
    let (eu, ev) = (Vec3::new(0.47, 0.0, 0.0), Vec3::new(0.0, 0.0, 0.38));
    vec![
        ("quad_light", Light::quad(corner, eu, ev, Vec3::ONE, false)),
        (
            "quad_mesh",
            mesh_light(
                "[[objects]]\ntype = \"quad\"\ncorner = [-0.24, 1.98, -0.22]\nedge_u = [0.47, 0.0, 0.0]\nedge_v = [0.0, 0.0, 0.38]\nmaterial = \"lamp\"\n",
            ),
        ),
        (
            "sphere_mesh",
            mesh_light(
                "[[objects]]\ntype = \"sphere\"\ncenter = [0.0, 1.7, 0.0]\nradius = 0.2\nmaterial = \"lamp\"\n",
            ),
        ),
    ]
}

fn bench(c: &mut Criterion) {
    // Shading points spread over the box below the lamp, and uniform numbers, fixed.
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let points: Vec<(Vec3, [f32; 3])> = (0..4096)
        .map(|_| {
            let p = Vec3::new(next() * 2.0 - 1.0, next() * 1.4, next() * 2.0 - 1.0);
            (p, [next(), next(), next()])
        })
        .collect();
    let mut group = c.benchmark_group("lights");
    group.throughput(Throughput::Elements(points.len() as u64));
    for (name, light) in lights() {
        for method in LightSampling::ALL {
            group.bench_function(format!("{name}/{method}"), |b| {
                b.iter(|| {
                    let mut sum = 0.0f32;
                    for (p, u) in &points {
                        sum += light.sample(method, *p, Vec3::Y, *u, 100.0).cl.x;
                    }
                    black_box(sum)
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
