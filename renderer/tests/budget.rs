//! Accepted input within bounds: the ray budget (bounded ray trees, unbiased, deterministic),
//! memory estimates refused before allocating, the frame-time estimate, thread counts.
//! Everything here uses small inputs with small limits; nothing is timed.

mod common;

use common::*;
use poxel_optimizer::Level;
use poxel_renderer::budget::RayBudget;
use poxel_renderer::budget::{Limits, MemoryBudget, PROGRAM_BYTES};
use poxel_renderer::film::Film;
use poxel_renderer::prepare::CompileOptions;
use poxel_renderer::{scene, RenderOptions, Renderer, SceneError, Stats};
use std::path::Path;

/// Render options for a square image `size` pixels on a side at `spp`.
fn options(size: u32, spp: u32) -> RenderOptions {
    small((size, size), spp)
}

fn prepare_str(text: &str, level: Level) -> Renderer {
    prepare(load(text, "budget.toml"), level)
}

fn render(r: &Renderer, opts: &RenderOptions) -> (Film, Stats) {
    r.render(opts).unwrap_or_else(|e| panic!("{e}"))
}

fn mean(film: &Film) -> f64 {
    let sum: f64 = film
        .pixels
        .iter()
        .map(|p| p.iter().map(|&c| c as f64).sum::<f64>() / 3.0)
        .sum();
    sum / film.pixels.len() as f64
}

/// `|mean(a) − mean(b)|` in standard errors, the error estimated from the spread of the
/// per-pixel differences (each pixel is an independent estimate).
fn standard_errors_apart(a: &Film, b: &Film) -> f64 {
    let d: Vec<f64> = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (0..3).map(|c| p[c] as f64 - q[c] as f64).sum::<f64>() / 3.0)
        .collect();
    let n = d.len() as f64;
    let m = d.iter().sum::<f64>() / n;
    let var = d.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    m.abs() / (var / n).sqrt()
}

/// Two parallel panes (thin slabs) of std `glass()` seen at an angle, the background behind:
/// every hit reflects and refracts, and most rays of both kinds meet a pane again.
fn glass_panes(max_depth: u32) -> String {
    tinted_glass_panes(max_depth, "glass()")
}

/// [`glass_panes`] with the panes' shader `shader`.
fn tinted_glass_panes(max_depth: u32, shader: &str) -> String {
    format!(
        r#"
[render]
size = [8, 8]
spp = 1
max_depth = {max_depth}
background = [1.0, 0.9, 0.8]

[camera]
position = [0.3, 0.2, -3.0]
look_at = [0.0, 0.0, 0.0]
fov = 30.0

[materials.glass]
shader = "{shader}"

[[objects]]
type = "box"
min = [-50.0, -50.0, 0.0]
max = [50.0, 50.0, 0.05]
material = "glass"

[[objects]]
type = "box"
min = [-50.0, -50.0, 0.3]
max = [50.0, 50.0, 0.35]
material = "glass"
"#
    )
}

/// The inside of a box of double mirrors: each hit emits 1 and traces twice with weight 0.5,
/// so the ray tree doubles per level and a camera sample's radiance is exactly
/// `max_depth + 1`.
fn mirror_box(max_depth: u32) -> String {
    format!(
        r#"
[render]
size = [8, 8]
spp = 1
max_depth = {max_depth}

[camera]
position = [0.1, 0.2, -0.3]
look_at = [0.4, 0.1, 1.0]
fov = 60.0

[materials.mirrors]
shader = "emission(two_sided: true) >> mirror(0.5) >> mirror(0.5)"
emission = [1.0, 1.0, 1.0]

[[objects]]
type = "box"
min = [-1.0, -1.0, -1.0]
max = [1.0, 1.0, 1.0]
material = "mirrors"
"#
    )
}

const UNLIMITED: RayBudget = RayBudget {
    split: u32::MAX,
    max: u32::MAX,
};

#[test]
fn glass_panes_at_depth_64_finish_with_a_bounded_ray_count() {
    let r = prepare_str(&glass_panes(64), Level::O2);
    let budget = r.scene.limits.rays;
    assert_eq!(budget, RayBudget::default());
    let (film, stats) = render(&r, &options(8, 1));
    let samples = 64;
    assert!(
        stats.rays <= samples * (1 + budget.max as u64),
        "{} rays",
        stats.rays
    );
    // The tree outgrew the budget: the roulette took over (unbudgeted it would have about
    // 1.5^64 rays).
    assert!(
        stats.rays > samples * budget.split as u64,
        "{} rays",
        stats.rays
    );
    assert_eq!(stats.nonfinite, 0);
    assert!(film.pixels.iter().flatten().all(|c| c.is_finite()));
}

#[test]
fn double_mirrors_at_depth_64_finish_with_a_bounded_ray_count_and_the_exact_mean() {
    let mut r = prepare_str(&mirror_box(64), Level::O2);
    let budget = r.scene.limits.rays;
    // Unbudgeted the tree would have 2^65 rays; unbiased roulette keeps the mean at 65. The
    // roulette's weights compound along the paths, so one tree's value has a standard
    // deviation of about 170: the frame means of 16 seeds (256 trees each) are compared with
    // 65 within four standard errors of their mean (measured about 2.7, so 4 SE ≈ 17 %).
    let means: Vec<f64> = (0..16)
        .map(|seed| {
            r.scene.settings.seed = seed;
            let (film, stats) = render(&r, &options(8, 4));
            let samples = 8 * 8 * 4;
            assert!(
                stats.rays <= samples * (1 + budget.max as u64),
                "{} rays",
                stats.rays
            );
            mean(&film)
        })
        .collect();
    let n = means.len() as f64;
    let m = means.iter().sum::<f64>() / n;
    let se = (means.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
    eprintln!("mean {m}, standard error {se}, frame means {means:?}");
    assert!(
        se < 0.1 * 65.0,
        "standard error {se}: the check says nothing"
    );
    assert!((m - 65.0).abs() < 4.0 * se, "mean {m} ± {se}");
}

#[test]
fn roulette_converges_to_the_unbudgeted_mean() {
    // At depth 10 the glass panes' tree is small enough to trace in full. (Tinted glass: with
    // clear glass the roulette's weights 2·(1 − F) compound along paths that refract again
    // and again, and the mean converges as slowly as a path tracer's would.)
    let scene = tinted_glass_panes(10, "glass(tint: color(0.5))");
    let mut full = prepare_str(&scene, Level::O2);
    full.scene.limits.rays = UNLIMITED;
    let (reference, full_stats) = render(&full, &options(8, 64));
    let mut tight = prepare_str(&scene, Level::O2);
    tight.scene.limits.rays = RayBudget {
        split: 4,
        max: 1 << 16,
    };
    let (budgeted, stats) = render(&tight, &options(8, 256));
    assert!(stats.rays < full_stats.rays, "{stats:?} {full_stats:?}");
    let (a, b) = (mean(&reference), mean(&budgeted));
    let z = standard_errors_apart(&reference, &budgeted);
    println!("unbudgeted {a}, budgeted {b}: {z} standard errors apart");
    assert!(
        z < 4.0,
        "unbudgeted {a}, budgeted {b}: {z} standard errors apart"
    );

    // The double mirrors: 2^10 rays per sample at the deepest level, traced in full, against
    // a budget of 4 rays; both means are 11.
    let mut full = prepare_str(&mirror_box(10), Level::O2);
    full.scene.limits.rays = UNLIMITED;
    let (reference, _) = render(&full, &options(4, 4));
    assert!(
        (mean(&reference) - 11.0).abs() < 1e-4,
        "{}",
        mean(&reference)
    );
    let mut tight = prepare_str(&mirror_box(10), Level::O2);
    tight.scene.limits.rays = RayBudget {
        split: 4,
        max: 1 << 16,
    };
    let (budgeted, _) = render(&tight, &options(8, 16));
    let m = mean(&budgeted);
    assert!((m - 11.0).abs() < 0.03 * 11.0, "{m}");
}

#[test]
fn budgeted_trees_are_the_same_for_any_threads_tiles_and_level() {
    let budget = RayBudget { split: 16, max: 64 };
    let prepared = |level| {
        let mut r = prepare_str(&mirror_box(12), level);
        r.scene.limits.rays = budget;
        r
    };
    let r = prepared(Level::O2);
    let opts = |threads, tile| RenderOptions {
        threads: Some(threads),
        tile,
        ..options(12, 3)
    };
    let (one, stats) = render(&r, &opts(1, None));
    assert!(stats.rays <= 12 * 12 * 3 * 65, "{}", stats.rays);
    let (two, _) = render(&r, &opts(2, None));
    assert_eq!(bits(&one), bits(&two));
    for i in 0..5 {
        let (band, _) = render(&r, &opts(2, Some((i, 5))));
        for y in band.y0..band.y0 + band.rows {
            for x in 0..12 {
                assert_eq!(
                    band.get(x, y).map(f32::to_bits),
                    one.get(x, y).map(f32::to_bits)
                );
            }
        }
    }
    for level in [Level::O0, Level::O1] {
        let (other, _) = render(&prepared(level), &opts(1, None));
        assert_eq!(bits(&one), bits(&other), "{level:?}");
    }
}

#[test]
fn trees_within_the_budget_render_as_without_one() {
    // 126 secondary rays per sample: within the default 1024.
    let r = prepare_str(&mirror_box(6), Level::O2);
    let (within, stats) = render(&r, &options(8, 2));
    let mut free = prepare_str(&mirror_box(6), Level::O2);
    free.scene.limits.rays = UNLIMITED;
    let (unlimited, free_stats) = render(&free, &options(8, 2));
    assert_eq!(bits(&within), bits(&unlimited));
    assert_eq!(stats.rays, free_stats.rays);
    assert_eq!(stats.rays, 8 * 8 * 2 * 127);
}

#[test]
fn the_worst_case_ray_count_is_a_geometric_sum_within_the_cap() {
    let b = RayBudget::default();
    assert_eq!(b.worst_case_rays(0, 64), 0);
    assert_eq!(b.worst_case_rays(1, 64), 64);
    assert_eq!(b.worst_case_rays(2, 6), 126);
    assert_eq!(b.worst_case_rays(2, 64), b.max as u64);
    assert_eq!(b.worst_case_rays(u64::MAX, 64), b.max as u64);
    assert_eq!(b.survival(0, 2), 1.0);
    assert_eq!(b.survival(b.split - 1, 2), 1.0);
    assert_eq!(b.survival(b.split, 2), 0.5);
    assert_eq!(b.survival(b.split, 4), 0.25);
    assert_eq!(b.survival(b.split, 1), 1.0);
}

// ---- memory ---------------------------------------------------------------------------------

/// A material the memory tests' objects use.
const WHITE: &str = "[materials.white]\nshader = \"constant()\"\n";

/// Loads `text` with a memory limit of `bytes` besides what the program itself takes.
fn load_limited(path: &Path, text: &str, bytes: u64) -> Result<scene::Scene, SceneError> {
    scene::load_str_with(path, text, Limits::with_memory(PROGRAM_BYTES + bytes))
}

fn memory_error(e: SceneError) -> (u64, u64, String) {
    let text = e.to_string();
    match e {
        SceneError::MemoryLimit { needed, limit, .. } => (needed, limit, text),
        other => panic!("not a memory error: {other}"),
    }
}

#[test]
fn a_huge_sphere_is_refused_before_its_triangles_are_made() {
    let text = format!(
        "{CAMERA}{WHITE}\n[[objects]]\ntype = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\n\
         material = \"white\"\nrings = 4096\n"
    );
    // 16 GiB is far below the tens of GB the sphere needs (a limit given, not the machine's
    // default, so the test never builds it on a large machine).
    let e = load_limited(Path::new("s.toml"), &text, 16 << 30).unwrap_err();
    let (needed, limit, message) = memory_error(e);
    assert!(needed > 30 << 30 && needed > limit, "{message}");
    assert!(
        message.contains("sphere objects[0] rings = 4096: 67.1 M triangles"),
        "{message}"
    );
    assert!(message.contains("--memory-limit"), "{message}");
    // Small spheres fit a small budget, and the budget holds their triangles.
    let small = text.replace("rings = 4096", "rings = 32");
    let s = load_limited(Path::new("s.toml"), &small, 64 << 20).unwrap();
    assert_eq!(
        s.limits.memory.held(),
        PROGRAM_BYTES + 32 * 32 * 4 * poxel_renderer::geometry::TRIANGLE_BYTES,
        "{}",
        s.triangles.len()
    );
    assert!(load_limited(Path::new("s.toml"), &small, 1 << 20).is_err());
}

#[test]
fn a_large_obj_is_counted_and_refused_before_tobj_parses_it() {
    let tmp = scratch();
    let dir = tmp.path();
    let obj = dir.join("grid.obj");
    let n = 200;
    let mut text = String::new();
    for j in 0..=n {
        for i in 0..=n {
            text.push_str(&format!("v {i} {j} 0\n"));
        }
    }
    text.push_str("o grid\n");
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i + 1;
            text.push_str(&format!("f {a} {} {} {}\n", a + 1, a + n + 2, a + n + 1));
        }
    }
    std::fs::write(&obj, text).unwrap();
    let counts = scene::scan_obj(&std::fs::read(&obj).unwrap());
    assert_eq!(counts.attributes, (n as u64 + 1).pow(2));
    assert_eq!(counts.corners, 4 * (n as u64).pow(2));
    assert_eq!(counts.triangles, 2 * (n as u64).pow(2));
    assert_eq!(counts.groups, 1);
    let scene_text = format!(
        "{CAMERA}{WHITE}\n[[objects]]\ntype = \"obj\"\nfile = \"grid.obj\"\nmaterial = \"white\"\n"
    );
    let path = dir.join("s.toml");
    let (_, _, message) = memory_error(load_limited(&path, &scene_text, 8 << 20).unwrap_err());
    assert!(message.contains("grid.obj"), "{message}");
    let s = load_limited(&path, &scene_text, 256 << 20).unwrap();
    assert_eq!(s.triangles.len(), 2 * n * n);
}

#[test]
fn an_obj_without_line_breaks_is_counted_as_one_long_line() {
    let tmp = scratch();
    let dir = tmp.path();
    let obj = dir.join("one.obj");
    std::fs::write(&obj, "v 0 0 0 ".repeat(100_000)).unwrap();
    let counts = scene::scan_obj(&std::fs::read(&obj).unwrap());
    assert_eq!(counts.attributes, 1);
    assert_eq!(counts.longest_line, 800_000);
}

/// Writes a `w × h` grey PNG (mostly zeros, so it compresses to a small file).
fn grey_png(path: &Path, w: u32, h: u32) {
    let img = image::GrayImage::from_fn(w, h, |x, y| image::Luma([((x ^ y) & 1) as u8 * 200]));
    img.save(path).unwrap();
}

#[test]
fn a_texture_larger_than_the_budget_is_refused_from_its_header() {
    let tmp = scratch();
    let dir = tmp.path();
    grey_png(&dir.join("big.png"), 3000, 3000);
    let text = format!(
        "{CAMERA}{WHITE}\n[materials.tex]\nshader = 'texture_map(\"big.png\")'\n\
         [[objects]]\ntype = \"quad\"\ncorner = [-1.0, -1.0, 0.0]\nedge_u = [2.0, 0.0, 0.0]\n\
         edge_v = [0.0, 2.0, 0.0]\nmaterial = \"tex\"\n"
    );
    let path = dir.join("s.toml");
    // 9 MB of 8-bit texels are kept as they are; the float mips add 12 MB.
    let s = load_limited(&path, &text, 16 << 20).unwrap();
    let e = prepare_err(s, Level::O2);
    let (needed, _, message) = memory_error(e);
    assert!(
        message.contains("big.png") && message.contains("3000x3000"),
        "{message}"
    );
    assert!(needed > 20 << 20, "{message}");
    let s = load_limited(&path, &text, 64 << 20).unwrap();
    let r = prepare(s, Level::O2);
    let held = r.textures.get(0).unwrap().bytes();
    assert!(held < 22 << 20 && held > 9_000_000, "{held}");
}

#[test]
fn radiosity_the_film_and_vary_caches_are_checked_before_they_are_allocated() {
    let text = format!(
        "{CAMERA}{WHITE}\n[materials.rad]\nshader = \"radiosity()\"\nemission = [1.0, 1.0, 1.0]\n\
         [[objects]]\ntype = \"box\"\nmin = [-1.0, -1.0, -1.0]\nmax = [1.0, 1.0, 1.0]\n\
         material = \"rad\"\n"
    );
    let path = Path::new("rad.toml");
    // The solver may use up to 20 000 patches and a 64 MB form-factor cache.
    let s = load_limited(path, &text, 32 << 20).unwrap();
    let (_, _, message) = memory_error(prepare_err(s, Level::O2));
    assert!(message.contains("radiosity"), "{message}");

    let flat = format!(
        "{CAMERA}{WHITE}\n[[objects]]\ntype = \"quad\"\ncorner = [-1.0, -1.0, 0.0]\n\
         edge_u = [2.0, 0.0, 0.0]\nedge_v = [0.0, 2.0, 0.0]\nmaterial = \"white\"\n"
    );
    let s = load_limited(path, &flat, 64 << 20).unwrap();
    let r = prepare(s, Level::O2);
    // In memory, the whole film is held (192 MB); streamed, a few rows of tiles beside each
    // worker's packets and rays in flight (about 6 MB each at max_depth 5).
    let (_, _, message) = memory_error(r.render(&options(4096, 1)).expect_err("refused"));
    assert!(
        message.contains("in-memory film of 16777216 pixels"),
        "{message}"
    );
    assert!(r.render_bytes(4096, 4096, 2) < 16 << 20);
    r.check_frame(4096, 4096, (0, 4096), 1, 2).unwrap();
    let (_, _, message) = memory_error(
        r.check_frame(1 << 20, 16, (0, 16), 1, 2)
            .expect_err("refused"),
    );
    assert!(message.contains("film of 1048576x16"), "{message}");

    // `--vary`: the frame being made and the cache of every camera sample.
    let s = load_limited(path, &flat.replace("constant()", "ambient()"), 40 << 20).unwrap();
    let values: Vec<_> = (0..64)
        .map(|k| poxel_compiler::Value::Vec3([k as f32 / 64.0; 3]))
        .collect();
    let e = poxel_renderer::reshade::render_varying(
        s,
        &CompileOptions::level(Level::O2),
        "white",
        "intensity",
        &values,
        &options(1024, 1),
    )
    .err()
    .expect("refused");
    let (_, _, message) = memory_error(e);
    assert!(
        message.contains("--vary: a frame of 1024x1024 and the cache"),
        "{message}"
    );
}

#[test]
fn the_memory_budget_can_be_asked_directly() {
    let mut b = MemoryBudget::new(10 << 20);
    b.hold(Path::new("a"), "a", 4 << 20).unwrap();
    assert_eq!(b.remaining(), 6 << 20);
    assert!(b.check(Path::new("a"), "b", 7 << 20).is_err());
}

// ---- frame time and threads -----------------------------------------------------------------

#[test]
fn a_frame_of_nested_loops_around_marble_is_refused_unless_forced() {
    let tmp = scratch();
    let dir = tmp.path();
    std::fs::write(
        dir.join("heavy.pxl"),
        "shader darken() { C += kd * 0.001; }\n\
         shader wander() { P += vec3(C) * 0.001; }\n\
         material heavy = while C.r < 1e30 max 65535 do (while C.g < 1e30 max 63 do (marble() >> darken() >> wander()));\n",
    )
    .unwrap();
    let text = format!(
        "shaders = [\"heavy.pxl\"]\n{CAMERA}{WHITE}\n[materials.h]\nshader = \"heavy\"\n\
         [[objects]]\ntype = \"quad\"\ncorner = [-1.0, -1.0, 0.0]\nedge_u = [2.0, 0.0, 0.0]\n\
         edge_v = [0.0, 2.0, 0.0]\nmaterial = \"h\"\n"
    );
    let path = dir.join("s.toml");
    let s = scene::load_str(&path, &text).unwrap();
    let mut r = prepare(s, Level::O2);
    let cost = r.frame_cost(256, 256, 1, 1);
    // About 4 M runs of marble per packet: seconds per packet, hours for 1024 packets.
    assert!(cost.costliest.1 > 5_000_000_000, "{cost:?}");
    assert!(cost.seconds > 3600.0, "{cost:?}");
    let e = r.render(&options(256, 1)).expect_err("refused");
    assert!(matches!(e, SceneError::FrameCost { .. }), "{e}");
    assert!(e.to_string().contains("--force"), "{e}");
    r.scene.limits.max_frame_seconds = None;
    r.check_frame(256, 256, (0, 256), 1, 1).unwrap();
}

#[test]
fn a_radiosity_solve_of_a_trillion_rays_is_refused_unless_forced() {
    let text = format!(
        "[render.radiosity]\nmax_rays = 1099511627776\nrays = 4096\n{CAMERA}{WHITE}\n\
         [materials.rad]\nshader = \"radiosity()\"\nemission = [1.0, 1.0, 1.0]\n\
         [[objects]]\ntype = \"box\"\nmin = [-1.0, -1.0, -1.0]\nmax = [1.0, 1.0, 1.0]\n\
         material = \"rad\"\n"
    );
    let s = scene::load_str(Path::new("rad.toml"), &text).unwrap();
    let e = prepare_err(s, Level::O2);
    assert!(matches!(e, SceneError::FrameCost { .. }), "{e}");
    assert!(e.to_string().contains("max_rays"), "{e}");
    let mut s = scene::load_str(Path::new("rad.toml"), &text).unwrap();
    s.limits.max_frame_seconds = None;
    poxel_renderer::radiosity::check_time(&s).unwrap();
}

#[test]
fn absurd_thread_counts_are_errors() {
    let r = prepare_str(&mirror_box(1), Level::O2);
    for threads in [0, 100_000] {
        let e = r
            .render(&RenderOptions {
                threads: Some(threads),
                ..options(4, 1)
            })
            .expect_err("refused");
        assert!(e.to_string().contains("--threads"), "{e}");
    }
}
