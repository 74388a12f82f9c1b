//! `--specialize none|all|hot`: one generic program per shader graph with per-material
//! parameter blocks, every material specialized, or the hot ones during the render. The
//! pixels are the same, bit for bit, whatever the strategy and level (`-O3` aside: close to
//! `-O0`, and the same from run to run but with `hot`).

mod common;

use common::*;
use poxel_optimizer::Level;
use poxel_renderer::prepare::{CompileOptions, Compiled, Prepared, Specialize};
use poxel_renderer::Scene;
use poxel_renderer::Stats;

/// Six spheres, four sharing one graph (`mtl_material(…) >> mtl_illum(…)`) with their own
/// parameter values — among them `illum`, which picks the illumination model — and a
/// procedural ground whose parameters are its own graph's.
const SCENE: &str = r#"
[render]
size = [64, 48]
spp = 2
max_depth = 3

[camera]
position = [0.0, 1.4, 6.0]
look_at = [0.0, 0.7, 0.0]
fov = 45.0

[[lights]]
type = "point"
position = [2.0, 4.0, 3.0]
intensity = [18.0, 18.0, 18.0]

[materials.ground]
shader = "checker(scale: 4.0) >> shadowed(lambert())"

[materials.red]
shader = "mtl_material() >> mtl_illum()"
params = { kd = [0.7, 0.1, 0.1], ns = 20.0, illum = 2 }

[materials.blue]
shader = "mtl_material() >> mtl_illum()"
params = { kd = [0.1, 0.2, 0.8], ks = [0.4, 0.4, 0.4], ns = 80.0, illum = 2 }

[materials.mirror]
shader = "mtl_material() >> mtl_illum()"
params = { kd = [0.05, 0.05, 0.05], ks = [0.9, 0.9, 0.9], illum = 3 }

[materials.matte]
shader = "mtl_material() >> mtl_illum()"
params = { kd = [0.5, 0.5, 0.2], illum = 1 }

[materials.marble]
shader = "marble(scale: 3.0) >> shadowed(lambert())"

[[objects]]
type = "quad"
corner = [-4.0, 0.0, 3.0]
edge_u = [8.0, 0.0, 0.0]
edge_v = [0.0, 0.0, -7.0]
material = "ground"

[[objects]]
type = "sphere"
center = [-1.8, 0.6, 0.0]
radius = 0.6
material = "red"

[[objects]]
type = "sphere"
center = [-0.6, 0.6, 0.0]
radius = 0.6
material = "blue"

[[objects]]
type = "sphere"
center = [0.6, 0.6, 0.0]
radius = 0.6
material = "mirror"

[[objects]]
type = "sphere"
center = [1.8, 0.6, 0.0]
radius = 0.6
material = "matte"

[[objects]]
type = "sphere"
center = [0.0, 1.8, -1.0]
radius = 0.5
material = "marble"
"#;

fn scene() -> Scene {
    load(SCENE, "specialize.toml")
}

fn prepared(level: Level, specialize: Specialize) -> Prepared {
    let options = CompileOptions {
        specialize,
        ..CompileOptions::level(level)
    };
    Compiled::new(scene(), options).unwrap().assemble().unwrap()
}

fn render(p: &mut Prepared, spp: u32) -> (Vec<u32>, Stats) {
    p.reset_specialization();
    let mut pixels = Vec::new();
    let stats = p
        .render_rows(&small((64, 48), spp), |row, _| {
            pixels.extend(row.iter().flatten().map(|x| x.to_bits()));
            Ok(())
        })
        .unwrap();
    (pixels, stats)
}

#[test]
fn every_strategy_and_level_gives_the_same_pixels() {
    let (reference, _) = render(&mut prepared(Level::O0, Specialize::None), 2);
    assert!(reference.iter().any(|&b| f32::from_bits(b) > 0.0));
    for (level, specialize) in [
        (Level::O1, Specialize::None),
        (Level::O2, Specialize::None),
        (Level::O2, Specialize::All),
        (Level::O2, Specialize::Hot),
    ] {
        let (pixels, _) = render(&mut prepared(level, specialize), 2);
        assert!(
            pixels == reference,
            "{level:?} {specialize:?} differs from -O0"
        );
    }
}

/// -O3 is the documented exception: a specialized program approximates differently from the
/// generic one, so `none` and `all` differ (each repeats exactly), and with `hot` which
/// packets run the specialized program depends on timing; every one stays within a small
/// relative error of -O0.
#[test]
fn at_o3_none_and_all_repeat_exactly_and_every_strategy_stays_near_o0() {
    let (reference, _) = render(&mut prepared(Level::O0, Specialize::None), 2);
    let close = |pixels: &[u32], what: &str| {
        for (i, (&a, &r)) in pixels.iter().zip(&reference).enumerate() {
            let (a, r) = (f32::from_bits(a), f32::from_bits(r));
            let error = (a - r).abs() / r.abs().max(1.0);
            assert!(
                error <= 1e-3,
                "{what}: pixel value {i}: {a} against -O0 {r}"
            );
        }
    };
    for specialize in [Specialize::None, Specialize::All, Specialize::Hot] {
        let what = format!("-O3 {specialize:?}");
        let mut p = prepared(Level::O3, specialize);
        let (first, _) = render(&mut p, 2);
        close(&first, &what);
        if specialize != Specialize::Hot {
            let (again, _) = render(&mut prepared(Level::O3, specialize), 2);
            assert!(again == first, "{what} differs between two renders");
        }
    }
}

#[test]
fn generic_programs_are_shared_by_the_materials_of_a_graph() {
    let generic = prepared(Level::O2, Specialize::None);
    let all = prepared(Level::O2, Specialize::All);
    let by_name = |p: &Prepared, name: &str| {
        let i = (p.renderer.materials.iter()).position(|m| m.name == name);
        i.unwrap_or_else(|| panic!("no material {name}"))
    };
    let (red, blue, mirror) = (
        by_name(&generic, "red"),
        by_name(&generic, "blue"),
        by_name(&generic, "mirror"),
    );
    let materials = &generic.renderer.materials;
    let (red, blue, mirror) = (&materials[red], &materials[blue], &materials[mirror]);
    // One program for the four `mtl_material >> mtl_illum` materials, their values apart.
    assert_eq!(red.program.program().code, blue.program.program().code);
    assert_eq!(red.program.program().code, mirror.program.program().code);
    let illum = |m: &poxel_renderer::material::Material| {
        m.program.program().param("illum").unwrap().value.clone()
    };
    assert_eq!((illum(red), illum(mirror)), (vec![2.0], vec![3.0]));
    // Specialized, each has its own: the mirror traces, the others do not.
    let traces =
        |m: &poxel_renderer::material::Material| m.services.contains(poxel_vm::Services::TRACE);
    let (red_all, mirror_all) = (
        &all.renderer.materials[by_name(&all, "red")],
        &all.renderer.materials[by_name(&all, "mirror")],
    );
    assert!(traces(red));
    assert!(!traces(red_all));
    assert!(traces(mirror_all));
    assert!(red_all.program.program().params.is_empty());
    assert!(red_all.program.program().code.len() < red.program.program().code.len());
}

#[test]
fn hot_specializes_during_the_render_and_reports_it() {
    let mut p = prepared(Level::O2, Specialize::Hot);
    // Enough samples that the first tiles end long before the frame does.
    let (_, stats) = render(&mut p, 16);
    let s = stats.specialization.expect("reported");
    assert_eq!(s.strategy, "hot");
    assert_eq!(s.programs, 3, "{s:?}"); // the shared graph, the ground, the marble
    assert!(s.specialized >= 1, "{s:?}");
    assert!(s.first_swap > 0.0 && s.background_seconds > 0.0, "{s:?}");
    let swapped = p
        .renderer
        .materials
        .iter()
        .filter(|m| m.specialized.get().is_some())
        .count();
    assert_eq!(swapped, s.specialized);
    // What hot ranks materials by: the time of their own packets, counted for every material
    // that shaded.
    use std::sync::atomic::Ordering::Relaxed;
    for m in &p.renderer.materials {
        let (n, t) = (m.shaded.load(Relaxed), m.shading_nanos.load(Relaxed));
        assert_eq!(n > 0, t > 0, "{}: {n} samples in {t} ns", m.name);
    }
    // A reset drops them: the next render starts generic again.
    p.reset_specialization();
    assert!(p
        .renderer
        .materials
        .iter()
        .all(|m| m.specialized.get().is_none()));
    let all = prepared(Level::O2, Specialize::All);
    let (_, stats) = render(&mut { all }, 2);
    assert_eq!(stats.specialization.unwrap().programs, 6);
}
