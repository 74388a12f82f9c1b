//! Whole frames through the real pipeline (compiler + optimizer + renderer): tile determinism,
//! merge byte-identity, thread-count and packet-width independence, and every example scene rendering without
//! a non-finite sample, identically at -O0, -O1 and -O2 (with fewer shadow rays at -O2).

mod common;

use common::*;
use poxel_compiler::Value;
use poxel_optimizer::Level;
use poxel_renderer::film::{self, Format};
use poxel_renderer::prepare::{CompileOptions, Prepared};
use poxel_renderer::sampling::SamplerKind;
use poxel_renderer::{RenderOptions, Renderer};

#[test]
fn a_tile_renders_identically_alone_and_in_the_frame() {
    let mut r = prepare(example("cornell_box.toml"), Level::O0);
    for sampler in SamplerKind::ALL {
        r.sampler = sampler;
        tiles_merge_into_the_frame(&r);
    }
}

/// Bands of `r`'s frame are the same rows of the whole frame, and merge to its bytes.
fn tiles_merge_into_the_frame(r: &Renderer) {
    let (full, _) = r.render(&small((40, 30), 4)).unwrap();
    let n = 4;
    let mut tiles = Vec::new();
    for i in 0..n {
        let (tile, _) = r
            .render(&RenderOptions {
                tile: Some((i, n)),
                ..small((40, 30), 4)
            })
            .unwrap();
        for y in tile.y0..tile.y0 + tile.rows {
            for x in 0..40 {
                let (a, b) = (tile.get(x, y), full.get(x, y));
                assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits), "pixel {x},{y}");
            }
        }
        tiles.push(tile);
    }
    // Bands cover the frame exactly once.
    assert_eq!(tiles.iter().map(|t| t.rows).sum::<u32>(), 30);

    // Merging the encoded bands gives the single render's file, byte for byte.
    let tmp = scratch();
    let dir = tmp.path();
    for format in [Format::Png, Format::Exr] {
        let ext = if format == Format::Png { "png" } else { "exr" };
        let paths: Vec<_> = tiles
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let p = dir.join(format!("band_{i}.{ext}"));
                t.write(&p).unwrap();
                p
            })
            .collect();
        let merged = dir.join(format!("merged.{ext}"));
        film::merge(&paths, &merged).unwrap();
        let single = full.encode(format).unwrap();
        assert_eq!(std::fs::read(&merged).unwrap(), single, "{ext}");
    }
}

#[test]
fn thread_count_does_not_change_the_image() {
    let mut r = prepare(example("cornell_box.toml"), Level::O0);
    for sampler in SamplerKind::ALL {
        r.sampler = sampler;
        same_image_on_one_and_two_threads(&r);
    }
}

fn same_image_on_one_and_two_threads(r: &Renderer) {
    let one = r
        .render(&RenderOptions {
            threads: Some(1),
            ..small((24, 24), 2)
        })
        .unwrap()
        .0;
    let two = r
        .render(&RenderOptions {
            threads: Some(2),
            ..small((24, 24), 2)
        })
        .unwrap()
        .0;
    assert_eq!(one, two);
}

#[test]
fn packet_width_does_not_change_the_image() {
    // The renderer shades a bucket's last, partly filled packet (and the few rays a `trace`
    // or a bounce brings to one material) in the narrowest packet that holds them; a lane's
    // result must not depend on the width. The path-traced Cornell box (bounces, small
    // buckets) and the std shader gallery (every std shader, textures, traced glass).
    for name in ["cornell_box.toml", "std_shaders.toml"] {
        let mut r = prepare(example(name), Level::O2);
        let images: Vec<_> = poxel_vm::WIDTHS
            .iter()
            .map(|&w| {
                r.packet_width = w;
                bits(&r.render(&small((32, 24), 1)).unwrap().0)
            })
            .collect();
        for (w, image) in poxel_vm::WIDTHS.iter().zip(&images) {
            assert!(
                image == &images[0],
                "{name}: width {w} differs from width 8"
            );
        }
    }
}

#[test]
fn every_example_renders_finite_and_identically_at_exact_levels() {
    let mut names: Vec<String> = std::fs::read_dir(examples_dir())
        .unwrap()
        .filter_map(|e| {
            let n = e.unwrap().file_name().to_string_lossy().into_owned();
            n.ends_with(".toml").then_some(n)
        })
        .collect();
    names.sort();
    assert!(names.iter().any(|n| n == "cornell_box.toml"));
    for name in &names {
        let mut reference: Option<Vec<u32>> = None;
        for level in [Level::O0, Level::O1, Level::O2] {
            let r = prepare(example(name), level);
            let (film, stats) = r.render(&small((32, 32), 2)).unwrap();
            assert_eq!(
                stats.nonfinite, 0,
                "{name} at {level:?}: {:?}",
                stats.nonfinite_materials
            );
            assert!(stats.shading_samples > 0, "{name}: nothing was shaded");
            let b = bits(&film);
            match &reference {
                None => reference = Some(b),
                Some(r0) => assert!(*r0 == b, "{name}: {level:?} differs from O0"),
            }
        }
    }
}

#[test]
fn o2_traces_no_shadow_ray_whose_answer_cannot_change_the_image() {
    // Lights behind a surface point (N·L ≤ 0) contribute ±0: at -O2 the renderer does not ask
    // whether they are visible (`narrow_visibility`), and the image keeps every bit.
    // How many samples land behind depends on the light sampling: by area ≥ 10 % of the
    // shadow rays go, by solid angle (the default, whose samples are spread evenly over what
    // the lamp subtends) 7.8 % when measured.
    use poxel_renderer::lights::LightSampling;
    let options = small((48, 48), 2);
    for (method, percent) in [(LightSampling::Area, 10), (LightSampling::SolidAngle, 5)] {
        let render = |level| {
            let mut renderer = prepare(example("spheres.toml"), level);
            renderer.light_sampling = method;
            renderer.render(&options).unwrap()
        };
        let (f0, s0) = render(Level::O0);
        let (f2, s2) = render(Level::O2);
        assert!(bits(&f0) == bits(&f2), "{method}: -O2 changed the image");
        assert!(
            s2.rays * 100 < s0.rays * (100 - percent),
            "{method}: expected ≥ {percent} % fewer rays at -O2: {} vs {}",
            s2.rays,
            s0.rays
        );
    }
}

#[test]
fn a_recompiled_material_renders_as_a_fresh_preparation_and_shares_the_rest() {
    let options = small((40, 24), 1);
    let load = || example("textured.toml");
    let mut prepared = Prepared::new(load(), CompileOptions::level(Level::O2)).unwrap();
    let floor = (prepared.renderer.scene.materials.iter())
        .position(|m| m.name == "floor")
        .unwrap();
    let held = prepared.renderer.scene.limits.memory.held();
    let textures = prepared.renderer.textures.iter().count();
    let grey = Value::Vec3([0.5; 3]);
    prepared.set_param(floor, "a", grey.clone()).unwrap();
    // The triangles, BVH and textures were not made again.
    assert_eq!(prepared.renderer.scene.limits.memory.held(), held);
    assert_eq!(prepared.renderer.textures.iter().count(), textures);
    let mut scene = load();
    scene.materials[floor].set_override("a", grey);
    let fresh = Prepared::new(scene, CompileOptions::level(Level::O2)).unwrap();
    let (shared, _) = prepared.renderer.render(&options).unwrap();
    let (alone, _) = fresh.renderer.render(&options).unwrap();
    assert!(bits(&shared) == bits(&alone), "the shared renderer differs");
    let (before, _) = prepare(load(), Level::O2).render(&options).unwrap();
    assert!(
        bits(&shared) != bits(&before),
        "the parameter changed nothing"
    );
    // Every material recompiled at -O0: the same image (-O2 is exact), nothing loaded again.
    prepared
        .recompile(CompileOptions::level(Level::O0))
        .unwrap();
    assert_eq!(prepared.renderer.scene.limits.memory.held(), held);
    let (o0, _) = prepared.renderer.render(&options).unwrap();
    assert!(bits(&o0) == bits(&alone), "-O0 differs from -O2");
}
