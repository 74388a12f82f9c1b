//! Global illumination against independent references: the McGuire Cornell box
//! (CornellBox-Original) path traced by std's shaders and solved by two-pass radiosity, each
//! compared with Mitsuba 3's converged path tracer (`tools/reference/mitsuba_cornell.py`,
//! 4096 samples per pixel, one-sided light); the white furnace's closed form; the
//! estimator's 1/√spp convergence; and the same pixels at every exact level, thread count
//! and tile split.

mod common;

use common::{bits, examples_dir, load, prepare, small};
use poxel_optimizer::Level;
use poxel_renderer::film::Film;
use poxel_renderer::RenderOptions;

/// Pixel rows `y0..y1` and columns `x0..x1` as `(y0, y1, x0, x1)`.
type Rect = (usize, usize, usize, usize);

/// The McGuire box's blocks have duplicated faces (the short block's "bottom" repeats its
/// front): the path tracer sees one of each pair, the radiosity solver lets only the first
/// shoot.
///
/// `(name, (first row, end row, first column, end column))` at 128×128: rectangles that
/// each lie inside one face (found with Mitsuba's normal AOV).
const REGIONS: [(&str, Rect); 7] = [
    ("ceiling", (0, 8, 8, 119)),
    ("right_wall", (24, 105, 106, 128)),
    ("left_wall", (13, 66, 0, 10)),
    ("back_wall", (26, 84, 68, 103)),
    ("tall_box_front", (55, 115, 37, 59)),
    ("short_box_front", (92, 126, 62, 98)),
    ("floor", (120, 128, 9, 59)),
];

/// Mitsuba 3, global illumination, 4096 spp: the image mean and each region's mean.
const MITSUBA_IMAGE_MEAN: [f32; 3] = [0.255_973, 0.168_958, 0.049_294];
const MITSUBA_GI: [[f32; 3]; 7] = [
    [0.086739, 0.051348, 0.011801],
    [0.041595, 0.090531, 0.005552],
    [0.197629, 0.014027, 0.003285],
    [0.176494, 0.131213, 0.034322],
    [0.075822, 0.046263, 0.012571],
    [0.013916, 0.006173, 0.001676],
    [0.188677, 0.110152, 0.033713],
];

/// The McGuire box with every diffuse surface shaded by `shader` (the light by `emission()`),
/// at 128×128, in the camera of the reference.
fn mcguire(shader: &str, extra: &str) -> String {
    format!(
        r#"
[render]
size = [128, 128]
spp = 16
max_depth = 64
{extra}

[camera]
position = [0.0, 1.0, 3.4]
look_at = [0.0, 1.0, 0.0]
fov = 39.3

[materials.white]
shader = "{shader}"
kd = [0.725, 0.71, 0.68]
[materials.red]
shader = "{shader}"
kd = [0.63, 0.065, 0.05]
[materials.green]
shader = "{shader}"
kd = [0.14, 0.45, 0.091]
# The reference's light reflects nothing (and neither does `emission()`); the radiosity
# solver reflects by `kd`, so the light's is black.
[materials.light]
shader = "emission()"
kd = [0.0, 0.0, 0.0]
emission = [17.0, 12.0, 4.0]

[[objects]]
type = "obj"
file = "mcguire_cornell/CornellBox-Original.obj"
materials = {{ leftWall = "red", rightWall = "green", floor = "white", ceiling = "white", backWall = "white", shortBox = "white", tallBox = "white", light = "light" }}
"#
    )
}

fn render(text: &str, level: Level, opts: &RenderOptions) -> Film {
    let scene = load(text, examples_dir().join("gi.toml").to_str().unwrap());
    let renderer = prepare(scene, level);
    renderer.render(opts).unwrap_or_else(|e| panic!("{e}")).0
}

fn pixel(film: &Film, row: usize, col: usize) -> [f32; 3] {
    film.pixels[row * film.width as usize + col]
}

fn mean(film: &Film, (y0, y1, x0, x1): Rect) -> [f32; 3] {
    let mut sum = [0.0f64; 3];
    for y in y0..y1 {
        for x in x0..x1 {
            let p = pixel(film, y, x);
            for c in 0..3 {
                sum[c] += p[c] as f64;
            }
        }
    }
    let n = ((y1 - y0) * (x1 - x0)) as f64;
    sum.map(|s| (s / n) as f32)
}

fn ratio(a: [f32; 3], b: [f32; 3]) -> f32 {
    a.iter().sum::<f32>() / b.iter().sum::<f32>()
}

/// Checks the image mean (within `image_tol`), every wall region (within `wall_tol`) and the
/// blocks' fronts (within `block_tol`) of a 128×128 render of the McGuire box against
/// Mitsuba's converged global illumination.
fn assert_matches_mitsuba(film: &Film, image_tol: f32, wall_tol: f32, block_tol: f32) {
    let image = mean(film, (0, 128, 0, 128));
    let r = ratio(image, MITSUBA_IMAGE_MEAN);
    assert!(
        (r - 1.0).abs() < image_tol,
        "image mean {image:?} against {MITSUBA_IMAGE_MEAN:?}: ratio {r}"
    );
    for ((name, rect), reference) in REGIONS.iter().zip(MITSUBA_GI) {
        let m = mean(film, *rect);
        let r = ratio(m, reference);
        let tol = if name.ends_with("box_front") {
            block_tol
        } else {
            wall_tol
        };
        assert!(
            (r - 1.0).abs() < tol,
            "{name}: {m:?} against {reference:?}: ratio {r}"
        );
    }
}

#[test]
fn path_traced_cornell_box_matches_mitsuba() {
    for method in ["area", "solid-angle"] {
        let film = render(
            &mcguire("path_lambert()", &format!("light_sampling = \"{method}\"")),
            Level::O2,
            &small((128, 128), 32),
        );
        assert_matches_mitsuba(&film, 0.01, 0.03, 0.03);
    }
}

/// A floor under a small emissive sphere and an emissive quad (one mesh light of two parts),
/// by either light sampling method: light sampling alone and MIS with BSDF sampling agree
/// only if the densities `light_pdf()` gives for the points bounces find are the samples'
/// (the sphere's cone and the quad's spherical triangles chosen by solid angle, or by area).
#[test]
fn emissive_sphere_mis_agrees_with_light_sampling_by_either_method() {
    let scene = |shader: &str, method: &str| {
        format!(
            r#"
[render]
size = [64, 64]
max_depth = 3
light_sampling = "{method}"
[camera]
position = [0.0, 2.5, 3.0]
look_at = [0.0, 0.0, 0.0]
fov = 50.0
[materials.floor]
shader = "{shader}"
kd = [0.6, 0.6, 0.6]
[materials.lamp]
shader = "emission()"
kd = [0.0, 0.0, 0.0]
emission = [8.0, 8.0, 8.0]
[[objects]]
type = "quad"
corner = [0.6, 1.2, -0.5]
edge_u = [0.4, 0.0, 0.0]
edge_v = [0.0, 0.0, 0.6]
material = "lamp"
[[objects]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
size = 6.0
material = "floor"
[[objects]]
type = "sphere"
center = [-0.4, 0.6, 0.0]
radius = 0.25
material = "lamp"
"#
        )
    };
    let whole = (0, 64, 0, 64);
    for method in ["area", "solid-angle"] {
        let opts = small((64, 64), 64);
        let nee = render(&scene("shadowed(lambert())", method), Level::O2, &opts);
        let mis = render(&scene("path_lambert()", method), Level::O2, &opts);
        // One bounce off the floor lights nothing but the floor's own upper half-space: the
        // path tracer's extra light is the lamp's light reflected by itself — none (kd 0) —
        // so both estimate the direct light.
        // Measured 1.0010 (area) and 0.99997 (solid angle); with light_pdf() halved, 1.042
        // and 1.0072.
        let r = ratio(mean(&mis, whole), mean(&nee, whole));
        assert!(
            (r - 1.0).abs() < 0.004,
            "{method}: MIS / light sampling = {r}"
        );
    }
}

#[test]
fn direct_light_plus_indirect_is_the_same_global_illumination() {
    // Emitters the bounce finds are left to the light loop: no double counting, nothing lost.
    let shader = "shadowed(lambert()) >> indirect()";
    let film = render(&mcguire(shader, ""), Level::O2, &small((128, 128), 32));
    assert_matches_mitsuba(&film, 0.01, 0.03, 0.03);
}

#[test]
fn two_pass_radiosity_matches_mitsuba() {
    // Direct light by light sampling, interreflection from the radiosity solution.
    let shader = "shadowed(lambert()) >> radiosity_indirect()";
    let extra = "[render.radiosity]\npatch_size = 0.05\ntolerance = 0.001";
    let film = render(&mcguire(shader, extra), Level::O2, &small((128, 128), 16));
    // The short block's front sees no light directly: all of it is the solution's.
    assert_matches_mitsuba(&film, 0.01, 0.03, 0.04);
}

/// A closed cube of side 2 about the origin, every face wound to face inwards, as OBJ text.
fn inward_cube() -> String {
    let mut text = String::new();
    for z in [-1, 1] {
        for y in [-1, 1] {
            for x in [-1, 1] {
                text += &format!("v {x} {y} {z}\n");
            }
        }
    }
    // Vertex k (1-based) is (x, y, z) with bit 0 of k − 1 for x, bit 1 for y, bit 2 for z.
    for f in [
        [1, 2, 4, 3], // z = -1, normal +z
        [5, 7, 8, 6], // z = +1, normal -z
        [1, 3, 7, 5], // x = -1, normal +x
        [2, 6, 8, 4], // x = +1, normal -x
        [1, 5, 6, 2], // y = -1, normal +y
        [3, 4, 8, 7], // y = +1, normal -y
    ] {
        text += &format!(
            "f {} {} {}\nf {} {} {}\n",
            f[0], f[1], f[2], f[0], f[2], f[3]
        );
    }
    text
}

/// A closed unit sphere of `rings` × 2·`rings` quads, wound to face inwards, as OBJ text.
fn inward_sphere(rings: u32) -> String {
    let mut text = String::new();
    let segments = 2 * rings;
    let pi = std::f64::consts::PI;
    // Vertex 1 the south pole, then rings − 1 rings of `segments` vertices, the north pole.
    text += "v 0 -1 0\n";
    for i in 1..rings {
        let theta = pi * i as f64 / rings as f64;
        for j in 0..segments {
            let phi = 2.0 * pi * j as f64 / segments as f64;
            let (y, r) = (-theta.cos(), theta.sin());
            text += &format!("v {} {y} {}\n", r * phi.cos(), r * phi.sin());
        }
    }
    text += "v 0 1 0\n";
    let north = 2 + (rings - 1) * segments;
    let at = |i: u32, j: u32| 2 + (i - 1) * segments + j % segments;
    for j in 0..segments {
        // (pole, j, j + 1) at the south pole would face outwards (down); reversed, inwards.
        text += &format!("f 1 {} {}\n", at(1, j + 1), at(1, j));
        text += &format!("f {north} {} {}\n", at(rings - 1, j), at(rings - 1, j + 1));
        for i in 1..rings - 1 {
            let (a, b, c, d) = (at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
            text += &format!("f {a} {b} {c}\nf {a} {c} {d}\n");
        }
    }
    text
}

#[test]
fn a_one_sided_area_light_lights_nothing_behind_its_plane() {
    // A lamp above a floor, in the dark: facing up, the floor sees only its back, which emits
    // nothing, by light sampling or by bounces; turned over, it lights the floor.
    let text = |shader: &str, lamp_edges: &str| {
        format!(
            r#"
[render]
max_depth = 8

[camera]
position = [0.0, 1.5, 4.0]
look_at = [0.0, 0.0, 0.0]
fov = 40.0

[materials.floor]
shader = "{shader}"
kd = [0.5, 0.5, 0.5]
[materials.lamp]
shader = "emission()"
emission = [10.0, 10.0, 10.0]

[[objects]]
type = "quad"
corner = [-2.0, 0.0, -2.0]
edge_u = [0.0, 0.0, 4.0]
edge_v = [4.0, 0.0, 0.0]
material = "floor"
[[objects]]
type = "quad"
corner = [-0.5, 1.0, -0.5]
{lamp_edges}
material = "lamp"
"#
        )
    };
    let up = "edge_u = [0.0, 0.0, 1.0]\nedge_v = [1.0, 0.0, 0.0]";
    let down = "edge_u = [1.0, 0.0, 0.0]\nedge_v = [0.0, 0.0, 1.0]";
    for shader in ["path_lambert()", "shadowed(lambert()) >> indirect()"] {
        let floor = |edges: &str| {
            let path = examples_dir().join("lamp.toml");
            let s = load(&text(shader, edges), path.to_str().unwrap());
            let film = prepare(s, Level::O2)
                .render(&small((32, 32), 16))
                .unwrap()
                .0;
            // The bottom rows show the floor in front of the lamp.
            mean(&film, (28, 32, 0, 32))
        };
        assert_eq!(floor(up), [0.0; 3], "{shader}: lit from behind the lamp");
        assert!(floor(down)[0] > 0.005, "{shader}: {:?}", floor(down));
    }
}

#[test]
fn white_furnace_converges_to_emission_over_one_minus_albedo() {
    // Inside a closed room whose walls all emit Le and reflect ρ, every point sees
    // L = Le + ρ L, so L = Le / (1 − ρ), whatever the room's shape.
    let dir = common::scratch();
    std::fs::write(dir.path().join("cube.obj"), inward_cube()).unwrap();
    std::fs::write(dir.path().join("sphere.obj"), inward_sphere(24)).unwrap();
    let (le, rho) = (0.5f32, 0.6f32);
    let cases = [
        // The cube's corners are where light sampling alone is at its worst (1/d² at the
        // edges); MIS with the BSDF's directions takes them.
        ("cube.obj", "emission() >> path_lambert()"),
        ("sphere.obj", "emission() >> path_lambert()"),
        // Direct light from light sampling only, the bounce's emitters left to it.
        (
            "sphere.obj",
            "emission() >> shadowed(lambert()) >> indirect()",
        ),
    ];
    for (obj, shader) in cases {
        let text = format!(
            r#"
[render]
max_depth = 64

[camera]
position = [0.0, 0.0, 0.5]
look_at = [0.3, -0.2, -1.0]
fov = 90.0

[materials.furnace]
shader = "{shader}"
kd = [{rho}, {rho}, {rho}]
emission = [{le}, {le}, {le}]

[[objects]]
type = "obj"
file = "{obj}"
material = "furnace"
"#
        );
        let s = load(&text, dir.path().join("furnace.toml").to_str().unwrap());
        let film = prepare(s, Level::O2)
            .render(&small((32, 32), 64))
            .unwrap()
            .0;
        let m = mean(&film, (0, 32, 0, 32));
        let expected = le / (1.0 - rho);
        for c in m {
            assert!(
                (c / expected - 1.0).abs() < 0.01,
                "{obj}, {shader}: {m:?}, expected {expected}"
            );
        }
    }
}

/// The McGuire box with glossy walls and blocks (`cook_torrance`, roughness 0.3) shaded by
/// `shader`.
fn glossy(shader: &str) -> String {
    mcguire(shader, "").replace(
        "kd = [0.725, 0.71, 0.68]",
        "kd = [0.4, 0.4, 0.4]\nks = [0.3, 0.3, 0.3]\nroughness = 0.3",
    )
}

#[test]
fn microfacet_light_sampling_bsdf_sampling_and_mis_agree() {
    // Three estimators of the same glossy box: emitters by light sampling alone, by the GGX
    // visible-normal sampling alone, and by both with MIS. Each is unbiased only if its
    // weights and densities are right (BSDF sampling alone tests the sampling density, MIS
    // that both densities agree); MIS also has the least noise.
    let below_light = (20, 128, 0, 128);
    let stats = |shader: &str| {
        let film = render(&glossy(shader), Level::O2, &small((128, 128), 32));
        let m = mean(&film, below_light);
        let (y0, y1, x0, x1) = below_light;
        let mut sq = 0.0f64;
        for y in y0..y1 {
            for x in x0..x1 {
                let p = pixel(&film, y, x);
                sq += ((p[0] + p[1] + p[2]) as f64 - m.iter().sum::<f32>() as f64).powi(2);
            }
        }
        (m, (sq / ((y1 - y0) * (x1 - x0)) as f64).sqrt())
    };
    let (mis, mis_noise) = stats("path_cook_torrance()");
    let (nee, _) = stats("shadowed(cook_torrance()) >> microfacet_bounce(0)");
    let (bsdf, bsdf_noise) = stats("microfacet_bounce(2)");
    let r = ratio(nee, mis);
    assert!(
        (r - 1.0).abs() < 0.015,
        "light sampling {nee:?}, MIS {mis:?}"
    );
    let r = ratio(bsdf, mis);
    assert!(
        (r - 1.0).abs() < 0.04,
        "BSDF sampling {bsdf:?}, MIS {mis:?}"
    );
    assert!(mis_noise < bsdf_noise, "{mis_noise} {bsdf_noise}");
}

#[test]
fn error_falls_as_one_over_the_square_root_of_the_samples() {
    // The difference of two independent renders (two seeds) is the estimator's noise: with
    // independent samples four times the samples halve it; Sobol's (0, 2)-nets make it fall
    // faster. The path tracer's fireflies make one pair of frames a poor measure (the ratio of
    // one pair ranged from 1.4 to 2.95 at 8 spp), so the squared noise is pooled over four
    // pairs (measured: independent ÷ 2.02, sobol ÷ 4.5).
    let noise = |sampler: &str, spp: u32| {
        let frame = |seed: u32| {
            let text = mcguire(
                "path_lambert()",
                &format!("seed = {seed}\nsampler = \"{sampler}\""),
            );
            render(&text, Level::O2, &small((64, 64), spp))
        };
        let mut sq = 0.0;
        let mut n = 0;
        for pair in 0..4 {
            let (a, b) = (frame(2 * pair + 1), frame(2 * pair + 2));
            sq += a
                .pixels
                .iter()
                .flatten()
                .zip(b.pixels.iter().flatten())
                .map(|(x, y)| ((x - y) as f64).powi(2))
                .sum::<f64>();
            n += a.pixels.len();
        }
        (sq / n as f64).sqrt()
    };
    let independent = noise("independent", 2) / noise("independent", 8);
    assert!(
        (1.6..2.5).contains(&independent),
        "independent: 4× the samples: noise ÷ {independent}"
    );
    let sobol = noise("sobol", 2) / noise("sobol", 8);
    assert!(sobol > 3.0, "sobol: 4× the samples: noise ÷ {sobol}");
}

#[test]
fn path_tracing_gives_the_same_pixels_at_every_exact_level_thread_count_and_tile_split() {
    let opts = small((32, 32), 4);
    let glossy = glossy("path_cook_torrance()");
    let reference = bits(&render(&glossy, Level::O0, &opts));
    for level in [Level::O1, Level::O2] {
        assert!(
            bits(&render(&glossy, level, &opts)) == reference,
            "{level:?} differs from -O0"
        );
    }
    let text = mcguire("path_lambert()", "");
    let reference = bits(&render(&text, Level::O0, &opts));
    for level in [Level::O1, Level::O2] {
        assert!(
            bits(&render(&text, level, &opts)) == reference,
            "{level:?} differs from -O0"
        );
    }
    let one_thread = RenderOptions {
        threads: Some(1),
        ..small((32, 32), 4)
    };
    assert!(bits(&render(&text, Level::O0, &one_thread)) == reference);
    // The bottom band of two, rendered alone, is the bottom half of the frame.
    let band = RenderOptions {
        tile: Some((1, 2)),
        ..small((32, 32), 4)
    };
    let bottom = bits(&render(&text, Level::O0, &band));
    assert!(bottom == reference[reference.len() / 2..]);
}
