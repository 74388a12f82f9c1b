//! Renderer throughput: rays per second (closest hit and occlusion) on the Cornell box and
//! `spot`: the renderer's queries, its bare 4-wide BVH and obvhs' bare CwBvh traversal of the
//! same rays (what the renderer used before); shading samples per second for each
//! example scene; 1 against 2 threads.
//!
//! `cargo bench -p poxel-renderer --bench renderer`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::{Vec3, Vec3A};
use obvhs::ray::{Ray, RayHit};
use poxel_optimizer::Level;
use poxel_renderer::geometry::Geometry;
use poxel_renderer::prepare::{CompileOptions, Prepared};
use poxel_renderer::{scene, RenderOptions, Renderer, Scene};
use std::hint::black_box;
use std::path::{Path, PathBuf};

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes")
}

fn spot_scene() -> Scene {
    let text = r#"
        [camera]
        position = [0.0, 0.3, 2.6]
        look_at = [0.0, 0.1, 0.0]
        fov = 40.0
        [[lights]]
        type = "point"
        position = [1.0, 2.0, 2.0]
        intensity = [4.0, 4.0, 4.0]
        [materials.m]
        shader = "shadowed(lambert())"
        [[objects]]
        type = "obj"
        file = "spot/spot_triangulated.obj"
        material = "m"
    "#;
    scene::load_str(&examples().join("spot_bench.toml"), text).unwrap()
}

fn prepared(s: Scene) -> Renderer {
    Prepared::new(s, CompileOptions::level(Level::O0))
        .unwrap()
        .renderer
}

/// Origin and direction.
type PrimaryRay = (Vec3, Vec3);
/// Origin, direction and length.
type ShadowRay = (Vec3, Vec3, f32);

/// Camera rays through a 128×128 grid, and shadow rays from their hits to `light`.
fn rays(r: &Renderer, light: Vec3) -> (Vec<PrimaryRay>, Vec<ShadowRay>) {
    let cam = r.scene.camera.with_size(128, 128);
    let mut primary = Vec::new();
    let mut shadow = Vec::new();
    for y in 0..128 {
        for x in 0..128 {
            let ray = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
            primary.push((ray.origin, ray.dir));
            if let Some(h) = r.geometry.closest_hit(ray.origin, ray.dir, f32::INFINITY) {
                let p = ray.origin + ray.dir * h.t;
                let d = light - p;
                let tri = &r.scene.triangles[h.triangle as usize];
                let ng = (tri.p[1] - tri.p[0]).cross(tri.p[2] - tri.p[0]).normalize();
                let o = poxel_renderer::geometry::offset_origin(p, ng, d);
                shadow.push((o, d.normalize(), d.length() * 0.999));
            }
        }
    }
    (primary, shadow)
}

fn bench_rays(c: &mut Criterion) {
    let cornell = prepared(scene::load(&examples().join("cornell_box.toml")).unwrap());
    let spot = prepared(spot_scene());
    for (name, r, light) in [
        ("cornell", &cornell, Vec3::new(278.0, 540.0, 280.0)),
        ("spot", &spot, Vec3::new(1.0, 2.0, 2.0)),
    ] {
        let (primary, shadow) = rays(r, light);
        let reference = Geometry::cwbvh_reference(&r.scene.triangles).unwrap();
        let (bvh, tris) = (&reference.bvh, &reference.rt);
        let wide = r.geometry.bare_bvh();
        let s = r.geometry.internal_scale();
        let mut g = c.benchmark_group(format!("rays/{name}"));
        g.throughput(Throughput::Elements(primary.len() as u64));
        g.bench_function("closest_hit/renderer", |b| {
            b.iter(|| {
                let mut n = 0u32;
                for &(o, d) in &primary {
                    n += r.geometry.closest_hit(o, d, f32::INFINITY).is_some() as u32;
                }
                black_box(n)
            })
        });
        g.bench_function("closest_hit/wide", |b| {
            b.iter(|| {
                let mut n = 0u32;
                for &(o, d) in &primary {
                    let ray = Ray::new(
                        Vec3A::from(o) * s,
                        Vec3A::from(d) + Vec3A::ZERO,
                        0.0,
                        f32::INFINITY,
                    );
                    n += wide.closest_hit(&ray).is_some() as u32;
                }
                black_box(n)
            })
        });
        g.bench_function("closest_hit/obvhs", |b| {
            b.iter(|| {
                let mut n = 0u32;
                for &(o, d) in &primary {
                    let ray = Ray::new(
                        Vec3A::from(o) * s,
                        Vec3A::from(d) + Vec3A::ZERO,
                        0.0,
                        f32::INFINITY,
                    );
                    let mut hit = RayHit::none();
                    n += bvh.ray_traverse(ray, &mut hit, |ray, id| tris[id].intersect(ray)) as u32;
                }
                black_box(n)
            })
        });
        g.throughput(Throughput::Elements(shadow.len() as u64));
        g.bench_function("occlusion/renderer", |b| {
            b.iter(|| {
                let mut n = 0u32;
                for &(o, d, t) in &shadow {
                    n += r.geometry.unoccluded(o, d, t) as u32;
                }
                black_box(n)
            })
        });
        g.bench_function("occlusion/wide", |b| {
            b.iter(|| {
                let mut n = 0u32;
                for &(o, d, t) in &shadow {
                    let ray =
                        Ray::new(Vec3A::from(o) * s, Vec3A::from(d) + Vec3A::ZERO, 0.0, t * s);
                    n += wide.unoccluded(&ray) as u32;
                }
                black_box(n)
            })
        });
        g.bench_function("occlusion/obvhs", |b| {
            b.iter(|| {
                let mut n = 0u32;
                for &(o, d, t) in &shadow {
                    let ray =
                        Ray::new(Vec3A::from(o) * s, Vec3A::from(d) + Vec3A::ZERO, 0.0, t * s);
                    n += bvh.ray_traverse_miss(ray, |ray, id| tris[id].intersect(ray)) as u32;
                }
                black_box(n)
            })
        });
        g.finish();
    }
}

fn bench_shading(c: &mut Criterion) {
    let mut g = c.benchmark_group("shading");
    g.sample_size(10);
    for name in [
        "cornell_box",
        "spheres",
        "textured",
        "lod",
        "invisible",
        "std_shaders",
    ] {
        let mut s = scene::load(&examples().join(format!("{name}.toml"))).unwrap();
        // The radiosity solve is not part of shading throughput.
        s.settings.radiosity.patch_size = s.settings.radiosity.patch_size.max(1e3);
        s.settings.radiosity.tolerance = 0.5;
        let r = prepared(s);
        let opts = RenderOptions {
            size: Some((64, 64)),
            spp: Some(1),
            threads: Some(1),
            ..RenderOptions::default()
        };
        let samples = r.render(&opts).unwrap().1.shading_samples;
        g.throughput(Throughput::Elements(samples));
        g.bench_with_input(BenchmarkId::new("samples", name), &opts, |b, o| {
            b.iter(|| black_box(r.render(o).unwrap().1.rays))
        });
    }
    g.finish();
}

fn bench_threads(c: &mut Criterion) {
    let r = prepared(scene::load(&examples().join("cornell_box.toml")).unwrap());
    let mut g = c.benchmark_group("threads/cornell_box_128x128_4spp");
    g.sample_size(10);
    for threads in [1usize, 2] {
        let opts = RenderOptions {
            size: Some((128, 128)),
            spp: Some(4),
            threads: Some(threads),
            ..RenderOptions::default()
        };
        g.throughput(Throughput::Elements(128 * 128 * 4));
        g.bench_with_input(BenchmarkId::from_parameter(threads), &opts, |b, o| {
            b.iter(|| black_box(r.render(o).unwrap().1.rays))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_rays, bench_shading, bench_threads);
criterion_main!(benches);
