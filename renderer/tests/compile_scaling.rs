//! Compile time grows linearly with the number of scene materials. Not a timed test of speed:
//! it compares two measurements of one run, each the fastest of a few, so a slow or busy
//! machine slows both alike. A quadratic step (a per-material table rebuilt for every
//! material, as before) makes 4× the materials cost about 16× the time; linear code about 4×.
//! The bound asserted, 8×, leaves room for noise and caches that a quadratic algorithm cannot
//! meet.

use poxel_optimizer::Level;
use poxel_renderer::prepare::{CompileOptions, SceneSession};
use poxel_renderer::scene;
use std::path::Path;
use std::time::Instant;

fn scene_text(materials: usize) -> String {
    let mut s = String::from(
        "[render]\nsize = [4, 4]\nspp = 1\n\n[camera]\nposition = [0.0, 0.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\n\n[[lights]]\ntype = \"point\"\nposition = [0.0, 2.0, 2.0]\nintensity = [1.0, 1.0, 1.0]\n\n[[objects]]\ntype = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"m0\"\nrings = 4\n",
    );
    for i in 0..materials {
        s.push_str(&format!(
            "\n[materials.m{i}]\nshader = \"unshadowed(lambert() >> mirror({}.5))\"\n",
            i % 7
        ));
    }
    s
}

/// The fastest of `runs` compilations of every material of a scene with `n` materials.
fn seconds(n: usize, runs: usize) -> f64 {
    let text = scene_text(n);
    (0..runs)
        .map(|_| {
            let s = scene::load_str(Path::new("scaling.toml"), &text).unwrap();
            let start = Instant::now();
            let session = SceneSession::new(&s).unwrap();
            for (i, spec) in s.materials.iter().enumerate() {
                session
                    .compile(i, spec, &CompileOptions::level(Level::O0))
                    .unwrap();
            }
            start.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn compile_time_is_linear_in_the_number_of_materials() {
    let small = seconds(2000, 3);
    let large = seconds(8000, 3);
    assert!(
        large < 8.0 * small,
        "2000 materials: {small:.3} s, 8000: {large:.3} s ({:.1}×)",
        large / small
    );
}
