//! The samplers in whole renders: every sampler converges to the same image, and Sobol's
//! error per sample is lower than the independent sampler's where the integrand is smooth
//! (direct light from an area light, with penumbrae).

mod common;

use common::*;
use poxel_optimizer::Level;
use poxel_renderer::film::Film;
use poxel_renderer::sampling::SamplerKind;
use poxel_renderer::Renderer;

/// A floor under a square area light, a box between them casting a soft shadow, seen from
/// above at an angle; every surface shaded by `shader`.
fn room(shader: &str) -> String {
    format!(
        r#"
[render]
size = [32, 32]
spp = 16
max_depth = 8

[camera]
position = [0.0, 3.0, -4.0]
look_at = [0.0, 0.0, 0.0]
fov = 50.0

[materials.grey]
shader = "{shader}"
kd = [0.7, 0.6, 0.5]
[materials.lamp]
shader = "emission()"
kd = [0.0, 0.0, 0.0]
emission = [6.0, 6.0, 6.0]

[[objects]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
size = 6.0
material = "grey"

[[objects]]
type = "box"
min = [-0.5, 0.0, -0.5]
max = [0.5, 0.8, 0.5]
material = "grey"

# Emits downwards: cross(edge_u, edge_v) = -y.
[[objects]]
type = "quad"
corner = [-0.75, 2.0, -0.75]
edge_u = [1.5, 0.0, 0.0]
edge_v = [0.0, 0.0, 1.5]
material = "lamp"
"#
    )
}

fn renderer(shader: &str) -> Renderer {
    prepare(load(&room(shader), "room.toml"), Level::O2)
}

/// The frame of `renderer` with `sampler`, `seed` and `spp`.
fn frame(renderer: &mut Renderer, sampler: SamplerKind, seed: u64, spp: u32) -> Film {
    renderer.sampler = sampler;
    renderer.scene.settings.seed = seed;
    renderer.render(&small((32, 32), spp)).unwrap().0
}

fn rmse(a: &Film, b: &Film) -> f64 {
    let sum: f64 = a
        .pixels
        .iter()
        .flatten()
        .zip(b.pixels.iter().flatten())
        .map(|(x, y)| (f64::from(*x) - f64::from(*y)).powi(2))
        .sum();
    (sum / (a.pixels.len() * 3) as f64).sqrt()
}

fn mean(f: &Film) -> f64 {
    f.pixels
        .iter()
        .flatten()
        .map(|&x| f64::from(x))
        .sum::<f64>()
        / (f.pixels.len() * 3) as f64
}

#[test]
fn sobol_has_a_lower_error_per_sample_than_independent_on_direct_light() {
    let mut r = renderer("shadowed(lambert())");
    // The reference with another seed, so that no sampler shares its numbers.
    let reference = frame(&mut r, SamplerKind::Sobol, 1_000_003, 1024);
    let mut error = |kind: SamplerKind| -> f64 {
        (1..=3)
            .map(|seed| rmse(&frame(&mut r, kind, seed, 16), &reference))
            .sum::<f64>()
            / 3.0
    };
    let independent = error(SamplerKind::Independent);
    let stratified = error(SamplerKind::Stratified);
    let sobol = error(SamplerKind::Sobol);
    eprintln!("RMSE at 16 spp: independent {independent:.5}, stratified {stratified:.5}, sobol {sobol:.5}");
    // Measured: independent 0.0316, stratified 0.0184, sobol 0.0183 (sobol 0.58× independent).
    // Each RMSE averages 3 × 1024 pixels' squared errors; its relative noise is a few per
    // cent, so a margin of 0.7× cannot be luck.
    assert!(
        sobol < 0.7 * independent,
        "sobol {sobol} against independent {independent}"
    );
    assert!(
        stratified < independent,
        "stratified {stratified} against independent {independent}"
    );
}

#[test]
fn every_sampler_converges_to_the_same_image() {
    // Direct light and path tracing (bounces, the lobe choice, roulette): the frame means of
    // the three samplers agree with a reference of many independent samples.
    for shader in ["shadowed(lambert())", "path_lambert()"] {
        let mut r = renderer(shader);
        let reference = mean(&frame(&mut r, SamplerKind::Independent, 77, 512));
        for kind in SamplerKind::ALL {
            let m = mean(&frame(&mut r, kind, 5, 64));
            let rel = (m - reference).abs() / reference;
            eprintln!("{shader}: {kind} mean {m:.5}, reference {reference:.5}");
            assert!(rel < 0.01, "{shader}: {kind} mean {m} against {reference}");
        }
    }
}
