//! Many lights: `sample_lights` (a light drawn per shading point from the light hierarchy)
//! renders to the same mean as `each_light` (every light in turn) for a thousand point lights
//! and for an emissive mesh of 20 000 triangles; the light loop accounts for every light; the
//! exact levels give the same pixels.

mod common;

use common::{bits, load, prepare, scratch, small};
use poxel_optimizer::Level;
use poxel_renderer::film::Film;
use poxel_renderer::sampling::SplitMix as Rng;
use std::fmt::Write as _;
use std::path::Path;

/// A floor and a sphere under `lights` (TOML), every surface shaded by `shader`.
fn room(shader: &str, lights: &str, objects: &str) -> String {
    format!(
        r#"
[render]
size = [48, 36]
spp = 4

[camera]
position = [0.0, 3.0, -6.0]
look_at = [0.0, 0.5, 0.0]
fov = 50.0

[materials.grey]
shader = "{shader}"
kd = [0.7, 0.7, 0.7]

[[objects]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
size = 12.0
material = "grey"

[[objects]]
type = "sphere"
center = [0.0, 0.8, 0.0]
radius = 0.8
material = "grey"
{objects}
{lights}
"#
    )
}
/// `n` point lights over the room, of total intensity 5 (each's share random).
fn point_lights(n: usize) -> String {
    let mut rng = Rng::new(42);
    let shares: Vec<f32> = (0..n).map(|_| 0.2 + rng.next_f32()).collect();
    let total: f32 = shares.iter().sum();
    let mut out = String::new();
    for share in shares {
        let p = [
            rng.next_f32() * 8.0 - 4.0,
            1.5 + rng.next_f32() * 2.5,
            rng.next_f32() * 8.0 - 4.0,
        ];
        let i = 5.0 * share / total;
        let _ = writeln!(
            out,
            "[[lights]]\ntype = \"point\"\nposition = [{}, {}, {}]\nintensity = [{i}, {i}, {i}]",
            p[0], p[1], p[2]
        );
    }
    out
}

fn render(text: &str, dir: &Path, spp: u32, level: Level) -> Film {
    let scene = load(text, dir.join("lights.toml").to_str().unwrap());
    let renderer = prepare(scene, level);
    renderer
        .render(&small((48, 36), spp))
        .unwrap_or_else(|e| panic!("{e}"))
        .0
}

/// The mean over pixels and channels of `a − b`, and its standard error.
fn mean_difference(a: &Film, b: &Film) -> (f64, f64) {
    let d: Vec<f64> = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(x, y)| (0..3).map(|c| f64::from(x[c] - y[c])).sum::<f64>() / 3.0)
        .collect();
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

fn image_mean(film: &Film) -> f64 {
    let sum: f64 = film.pixels.iter().flatten().map(|&c| f64::from(c)).sum();
    sum / (film.pixels.len() * 3) as f64
}

/// Asserts that `sampled` agrees with `reference` within four standard errors, and that the
/// comparison is sharp (the standard error under 1 % of the mean).
fn assert_same_mean(sampled: &Film, reference: &Film) {
    let (d, se) = mean_difference(sampled, reference);
    let m = image_mean(reference);
    assert!(m > 0.01, "the reference is dark: {m}");
    assert!(se < 0.01 * m, "too noisy to compare: ±{se} of {m}");
    assert!(d.abs() < 4.0 * se, "mean differs by {d} (±{se}) of {m}");
}

#[test]
fn a_thousand_point_lights_drawn_one_at_a_time_render_the_mean_of_all() {
    let dir = scratch();
    let lights = point_lights(1000);
    let every = render(
        &room("shadowed(lambert())", &lights, ""),
        dir.path(),
        1,
        Level::O2,
    );
    let drawn = render(
        &room("sampled_shadowed(lambert())", &lights, ""),
        dir.path(),
        64,
        Level::O2,
    );
    assert_same_mean(&drawn, &every);
    // Eight lights drawn per point: less noise, the same mean.
    let eight = render(
        &room("sample_lights(8, if visible() then lambert())", &lights, ""),
        dir.path(),
        8,
        Level::O2,
    );
    assert_same_mean(&eight, &every);
}

#[test]
fn a_thousand_lights_give_what_ten_of_the_same_total_give_in_the_mean() {
    // The light loop covers every light: 1000 and 10 lights of total intensity 5 light the
    // room alike on average (not a fifth as bright, as a cap of 64 lights once made it).
    let dir = scratch();
    let shader = "unshadowed(lambert())";
    let many = image_mean(&render(
        &room(shader, &point_lights(1000), ""),
        dir.path(),
        1,
        Level::O2,
    ));
    let few = image_mean(&render(
        &room(shader, &point_lights(10), ""),
        dir.path(),
        1,
        Level::O2,
    ));
    assert!((many / few - 1.0).abs() < 0.25, "{many} vs {few}");
}

/// Writes a rippled emissive panel of `2·n²` triangles (`n × n` quads) to `dir/panel.obj`.
fn emissive_panel(dir: &Path, n: usize) {
    let mut obj = String::new();
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
            let y = 3.0 + 0.15 * (u * 25.0).sin() * (v * 19.0).cos();
            let _ = writeln!(obj, "v {} {y} {}", u * 4.0 - 2.0, v * 4.0 - 2.0);
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i + 1;
            let (b, c, d) = (a + 1, a + n + 1, a + n + 2);
            // Wound to face down (−y), towards the room.
            let _ = writeln!(obj, "f {a} {b} {d}\nf {a} {d} {c}");
        }
    }
    std::fs::write(dir.join("panel.obj"), obj).unwrap();
}

#[test]
fn an_emissive_mesh_of_twenty_thousand_triangles_drawn_by_importance_renders_its_mean() {
    let dir = scratch();
    emissive_panel(dir.path(), 100);
    let panel = r#"
[materials.panel]
shader = "emission()"
kd = [0.0, 0.0, 0.0]
emission = [1.5, 1.2, 0.9]

[[objects]]
type = "obj"
file = "panel.obj"
material = "panel"
"#;
    let every = render(
        &room("shadowed(lambert())", "", panel),
        dir.path(),
        64,
        Level::O2,
    );
    let drawn = render(
        &room("sampled_shadowed(lambert())", "", panel),
        dir.path(),
        64,
        Level::O2,
    );
    assert_same_mean(&drawn, &every);
}

#[test]
fn sampled_lights_give_the_same_pixels_at_every_exact_level() {
    let dir = scratch();
    let text = room("sampled_shadowed(lambert())", &point_lights(50), "");
    let reference = bits(&render(&text, dir.path(), 2, Level::O0));
    for level in [Level::O1, Level::O2] {
        assert!(
            reference == bits(&render(&text, dir.path(), 2, level)),
            "{level:?}"
        );
    }
}
