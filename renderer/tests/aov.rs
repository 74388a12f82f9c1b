//! AOVs: a scene whose first hits are known exactly (two quads facing the camera at known
//! distances, one material writing `kd`, one not, and a background) checked pixel by pixel;
//! the image's pixels are the same with and without AOVs, and the AOVs the same at -O0 and
//! -O2; an EXR holds them as named channels; unknown names are refused with a suggestion.

mod common;

use common::*;
use poxel_optimizer::Level;
use poxel_renderer::film::{Aov, AovSet, Format};
use poxel_renderer::{scene, Renderer, SceneError};
use std::path::Path;

/// A wall at z = 0 over half of the view (x < 0: the right half of the image), its `kd` written by
/// `mtl_material`; a quad at z = 1 in the upper right whose shader does not write `kd`; the
/// camera at z = -3 looking along +z; nothing else (misses) in the lower right.
fn scene_text(aovs: &str) -> String {
    format!(
        "[render]\nsize = [32, 24]\nspp = 4\naovs = [{aovs}]\n\
         [camera]\nposition = [0.0, 0.0, -3.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 60.0\n\
         [[lights]]\ntype = \"point\"\nposition = [0.0, 0.0, -2.0]\nintensity = [5.0, 5.0, 5.0]\n\
         [materials.wall]\nshader = \"mtl_material(kd: color(0.25, 0.5, 0.75)) >> lambert()\"\n\
         [materials.far]\nshader = \"constant()\"\nkd = [0.5, 0.25, 1.0]\n\
         [[objects]]\ntype = \"quad\"\ncorner = [-4.0, -4.0, 0.0]\nedge_u = [4.0, 0.0, 0.0]\n\
         edge_v = [0.0, 8.0, 0.0]\nmaterial = \"wall\"\n\
         [[objects]]\ntype = \"quad\"\ncorner = [0.5, 0.5, 1.0]\nedge_u = [4.0, 0.0, 0.0]\n\
         edge_v = [0.0, 4.0, 0.0]\nmaterial = \"far\"\n"
    )
}

const ALL: &str = "\"albedo\", \"normal\", \"depth\", \"position\", \"material_id\"";

fn renderer(aovs: &str, level: Level) -> Renderer {
    prepare(load(&scene_text(aovs), "aov.toml"), level)
}

/// The rectangle `(x_min, y_min, x_max, y_max)` where pixel `(x, y)`'s rays meet the plane
/// z = `z`.
fn footprint(r: &Renderer, x: u32, y: u32, z: f32) -> (f32, f32, f32, f32) {
    let camera = r.scene.camera.with_size(32, 24);
    let at = |px: f32, py: f32| {
        let ray = camera.ray(px, py);
        let t = (z - ray.origin.z) / ray.dir.z;
        ray.origin + ray.dir * t
    };
    let (a, b) = (at(x as f32, y as f32), at(x as f32 + 1.0, y as f32 + 1.0));
    (a.x.min(b.x), a.y.min(b.y), a.x.max(b.x), a.y.max(b.y))
}

#[test]
fn first_hits_are_the_analytic_values_pixel_by_pixel() {
    let r = renderer(ALL, Level::O2);
    let (film, _) = r.render(&small((32, 24), 4)).unwrap();
    assert_eq!(
        film.aovs,
        AovSet::parse_list("albedo,normal,depth,position,material_id").unwrap()
    );
    let id = |name: &str| {
        r.scene
            .materials
            .iter()
            .position(|m| m.name == name)
            .unwrap() as f32
    };
    let (mut walls, mut fars, mut misses) = (0, 0, 0);
    for y in 0..24 {
        for x in 0..32 {
            let get = |aov| film.aov(aov, x, y).unwrap().to_vec();
            let wall = footprint(&r, x, y, 0.0);
            let far = footprint(&r, x, y, 1.0);
            if wall.2 < 0.0 {
                // Every sample on the wall: exact values (z = 0 and the normal are exact,
                // four equal samples average exactly).
                walls += 1;
                assert_eq!(get(Aov::Albedo), [0.25, 0.5, 0.75], "{x},{y}");
                assert_eq!(get(Aov::Normal), [0.0, 0.0, -1.0], "{x},{y}");
                assert_eq!(get(Aov::Depth), [3.0], "{x},{y}");
                assert_eq!(get(Aov::MaterialId), [id("wall")], "{x},{y}");
                let p = get(Aov::Position);
                assert_eq!(p[2], 0.0);
                assert!(
                    p[0] >= wall.0 - 1e-5 && p[0] <= wall.2 + 1e-5,
                    "{x},{y}: {p:?}"
                );
                assert!(
                    p[1] >= wall.1 - 1e-5 && p[1] <= wall.3 + 1e-5,
                    "{x},{y}: {p:?}"
                );
            } else if wall.0 > 0.0 && far.0 > 0.5 && far.1 > 0.5 {
                fars += 1;
                // `constant()` does not write kd: the material's own kd.
                assert_eq!(get(Aov::Albedo), [0.5, 0.25, 1.0], "{x},{y}");
                assert_eq!(get(Aov::Normal), [0.0, 0.0, -1.0], "{x},{y}");
                assert!((get(Aov::Depth)[0] - 4.0).abs() < 1e-5, "{x},{y}");
                assert!((get(Aov::Position)[2] - 1.0).abs() < 1e-5, "{x},{y}");
                assert_eq!(get(Aov::MaterialId), [id("far")], "{x},{y}");
            } else if wall.0 > 0.0 && (far.3 < 0.5 || far.2 < 0.5) {
                misses += 1;
                assert_eq!(get(Aov::Albedo), [0.0; 3], "{x},{y}");
                assert_eq!(get(Aov::Normal), [0.0; 3], "{x},{y}");
                assert_eq!(get(Aov::Depth), [f32::INFINITY], "{x},{y}");
                assert_eq!(get(Aov::Position), [0.0; 3], "{x},{y}");
                assert_eq!(get(Aov::MaterialId), [-1.0], "{x},{y}");
            }
        }
    }
    assert!(
        walls > 300 && fars > 40 && misses > 40,
        "{walls} {fars} {misses}"
    );
}

#[test]
fn aovs_leave_the_image_as_it_is_and_agree_across_levels() {
    let mut aov_values = Vec::new();
    for level in [Level::O0, Level::O2] {
        let (plain, _) = renderer("", level).render(&small((32, 24), 4)).unwrap();
        assert!(plain.aovs.is_empty() && plain.aov_values.is_empty());
        let (with, _) = renderer(ALL, level).render(&small((32, 24), 4)).unwrap();
        assert_eq!(bits(&plain), bits(&with), "{level:?}");
        aov_values.push(
            with.aov_values
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>(),
        );
    }
    assert_eq!(aov_values[0], aov_values[1]);
}

#[test]
fn an_exr_holds_the_aovs_as_named_channels() {
    let r = renderer("\"albedo\", \"normal\", \"depth\"", Level::O2);
    let (film, _) = r.render(&small((32, 24), 4)).unwrap();
    let dir = scratch();
    let path = dir.path().join("aov.exr");
    std::fs::write(&path, film.encode(Format::Exr).unwrap()).unwrap();
    let image = exr::prelude::read_all_flat_layers_from_file(&path).unwrap();
    let layer = &image.layer_data[0];
    let names: Vec<String> = (layer.channel_data.list.iter())
        .map(|c| c.name.to_string())
        .collect();
    assert_eq!(
        names,
        ["B", "G", "N.X", "N.Y", "N.Z", "R", "Z", "albedo.B", "albedo.G", "albedo.R"]
    );
    let channel = |name: &str| -> Vec<f32> {
        let c = layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .unwrap();
        c.sample_data.values_as_f32().collect()
    };
    // Every pixel's channels hold the film's values (the camera's right is world -x: the
    // wall, x < 0, is the right half of the image).
    for y in 0..24 {
        for x in 0..32 {
            let i = (y * 32 + x) as usize;
            let aov = |a| film.aov(a, x, y).unwrap().to_vec();
            assert_eq!(channel("R")[i], film.get(x, y)[0]);
            assert_eq!(channel("B")[i], film.get(x, y)[2]);
            assert_eq!(channel("Z")[i].to_bits(), aov(Aov::Depth)[0].to_bits());
            assert_eq!(channel("albedo.R")[i], aov(Aov::Albedo)[0]);
            assert_eq!(channel("albedo.B")[i], aov(Aov::Albedo)[2]);
            assert_eq!(channel("N.Z")[i], aov(Aov::Normal)[2]);
            assert_eq!(channel("N.X")[i], aov(Aov::Normal)[0]);
        }
    }
    let i = 12 * 32 + 29;
    assert_eq!(channel("Z")[i], 3.0);
    assert_eq!(channel("albedo.G")[i], 0.5);
    assert_eq!(channel("N.Z")[i], -1.0);
    // The image without AOVs: the same bytes as before AOVs existed (B, G, R only).
    let (plain, _) = renderer("", Level::O2).render(&small((32, 24), 4)).unwrap();
    let bytes = plain.encode(Format::Exr).unwrap();
    std::fs::write(&path, &bytes).unwrap();
    let image = exr::prelude::read_all_flat_layers_from_file(&path).unwrap();
    assert_eq!(image.layer_data[0].channel_data.list.len(), 3);
}

#[test]
fn unknown_aov_names_are_refused_with_a_suggestion() {
    let e =
        scene::load_str(Path::new("aov.toml"), &scene_text("\"albedo\", \"nromal\"")).unwrap_err();
    assert!(matches!(e, SceneError::Invalid { .. }), "{e}");
    let m = e.to_string();
    assert!(
        m.contains("render.aovs") && m.contains("did you mean `normal`?"),
        "{m}"
    );
}

/// A progressive render sums the first hits across passes as it sums the radiance: after
/// passes reaching N samples its AOVs (and image) have the bits of a render of N samples.
#[test]
fn a_progressive_render_has_the_aovs_of_a_render_of_its_samples() {
    use poxel_renderer::frame::Passes;
    for level in [Level::O0, Level::O2] {
        let r = renderer(ALL, level);
        // Passes of 1, 1, 2 samples: 4 samples.
        let passes = Passes {
            max_passes: Some(3),
            ..Default::default()
        };
        let progressed = r.render_progressive(&small((32, 24), 16), &passes).unwrap();
        assert_eq!(progressed.reached.samples, 4);
        let (once, _) = r.render(&small((32, 24), 4)).unwrap();
        let film = &progressed.film;
        assert_eq!(film.aovs, once.aovs);
        assert_eq!(bits(film), bits(&once), "{level:?}");
        let aov_bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(aov_bits(&film.aov_values), aov_bits(&once.aov_values));
        assert_eq!(film.aov_values.len(), 32 * 24 * ALL_COMPONENTS);
    }
}

/// albedo, normal and position (3 each), depth and material_id (1 each).
const ALL_COMPONENTS: usize = 11;

/// The albedo of `open_pbr_surface` (which writes `kd` as the sum of its lobes' reflectance
/// at the view angle): a diffuse base without specular is its base colour times its weight;
/// a metal seen head-on is about its colour (Schlick's curve rises only at grazing angles);
/// a plain dielectric adds its Fresnel reflectance to the base beneath it.
#[test]
fn open_pbr_surface_writes_its_albedo() {
    let albedo_at_centre = |params: &str| {
        let text = format!(
            "[render]\nsize = [16, 16]\nspp = 1\naovs = [\"albedo\"]\n\
             [camera]\nposition = [0.0, 0.0, -3.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 20.0\n\
             [[lights]]\ntype = \"point\"\nposition = [0.0, 0.0, -2.0]\nintensity = [5.0, 5.0, 5.0]\n\
             [materials.m]\nshader = \"open_pbr_surface({params})\"\n\
             [[objects]]\ntype = \"quad\"\ncorner = [-4.0, -4.0, 0.0]\nedge_u = [8.0, 0.0, 0.0]\n\
             edge_v = [0.0, 8.0, 0.0]\nmaterial = \"m\"\n"
        );
        let mut values = Vec::new();
        for level in [Level::O0, Level::O2] {
            let r = prepare(load(&text, "opbr_aov.toml"), level);
            let (film, _) = r.render(&small((16, 16), 1)).unwrap();
            values.push(film.aov(Aov::Albedo, 8, 8).unwrap().to_vec());
        }
        assert_eq!(values[0], values[1], "{params}");
        values.remove(0)
    };
    let near =
        |a: &[f32], b: [f32; 3], tol: f32| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol);
    let diffuse = albedo_at_centre(
        "base_weight: 0.5, base_color: color(0.2, 0.4, 0.8), specular_weight: 0.0",
    );
    assert!(near(&diffuse, [0.1, 0.2, 0.4], 1e-6), "{diffuse:?}");
    let metal = albedo_at_centre(
        "base_metalness: 1.0, base_color: color(0.9, 0.6, 0.3), specular_roughness: 0.5",
    );
    assert!(near(&metal, [0.9, 0.6, 0.3], 1e-3), "{metal:?}");
    // Index 1.5 head-on: F = 0.04 of specular, the base gets the remaining 0.96.
    let plastic = albedo_at_centre("base_color: color(0.5, 0.5, 0.5), specular_ior: 1.5");
    let expect = 0.04 + 0.96 * 0.5;
    assert!(near(&plastic, [expect; 3], 2e-3), "{plastic:?}");
}
