//! Hostile and careless input around compilation: inputs that are not regular files, shader
//! strings that try to be source, and scenes with many lights.

mod common;

use common::*;
use poxel_compiler::input::InputError;
use poxel_optimizer::Level;
use poxel_renderer::{scene, RenderOptions, SceneError};
use std::path::Path;

/// Removes ANSI colour codes (diagnostics are coloured when stderr is a terminal).
fn plain(s: &str) -> String {
    let mut out = String::new();
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            for d in chars.by_ref() {
                if d == 'm' {
                    break;
                }
            }
        } else {
            out.push(c);
        }
    }
    out
}

#[test]
fn scene_obj_mtl_and_shader_files_must_be_regular_files() {
    let tmp = scratch();
    let dir = tmp.path();
    let e = scene::load(dir).unwrap_err();
    assert!(
        matches!(e, SceneError::Input(InputError::Directory { .. })),
        "{e}"
    );
    assert!(e.to_string().contains("is a directory"), "{e}");
    let e = scene::load(Path::new("/dev/zero")).unwrap_err();
    assert!(e.to_string().contains("is not a regular file"), "{e}");
    // A FIFO with no writer: an error at once, not a hang.
    let fifo = dir.join("fifo");
    mkfifo(&fifo);
    let e = scene::load(&fifo).unwrap_err();
    assert!(
        matches!(e, SceneError::Input(InputError::NotRegular { .. })),
        "{e}"
    );
    // An OBJ that is a directory, and one whose MTL is a FIFO.
    std::fs::create_dir_all(dir.join("dir.obj")).unwrap();
    let obj = |file: &str| format!("{CAMERA}\n[[objects]]\ntype = \"obj\"\nfile = \"{file}\"\n");
    let path = dir.join("s.toml");
    let e = scene::load_str(&path, &obj("dir.obj")).unwrap_err();
    assert!(e.to_string().contains("is a directory"), "{e}");
    std::fs::write(
        dir.join("tri.obj"),
        "mtllib fifo\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n",
    )
    .unwrap();
    let e = scene::load_str(&path, &obj("tri.obj")).unwrap_err();
    assert!(
        matches!(e, SceneError::Input(InputError::NotRegular { .. })),
        "{e}"
    );
    // A shader file, and an import inside one, that are devices.
    let shaders = |file: &str| {
        format!("shaders = [\"{file}\"]\n{CAMERA}\n[materials.m]\nshader = \"lambert()\"\n")
    };
    let s = scene::load_str(&path, &shaders("/dev/zero")).unwrap();
    let e = prepare_err(s, Level::O0);
    assert!(e.to_string().contains("is not a regular file"), "{e}");
    std::fs::write(dir.join("imp.pxl"), "import \"fifo\";\n").unwrap();
    let s = scene::load_str(&path, &shaders("imp.pxl")).unwrap();
    let e = prepare_err(s, Level::O0);
    assert!(e.to_string().contains("is not a regular file"), "{e}");
}

/// The error for the scene `text` (at `scene.toml`), with colour codes removed.
fn material_error(text: &str) -> String {
    let s = scene::load_str(Path::new("scene.toml"), text).unwrap();
    plain(&prepare_err(s, Level::O0).to_string())
}

#[test]
fn a_shader_string_is_one_expression_and_errors_point_into_the_scene_file() {
    // Trailing tokens (an attempt to add an item) are an error at their place in the file.
    let got = material_error(&format!(
        "{CAMERA}\n[materials.floor]\nshader = \"lambert(); material x = lambert()\"\n"
    ));
    let want = "material `floor`: Error: expected the end of the shader expression, found `;` (scene.toml:6:20)
   ╭─[ scene.toml:6:20 ]
   │
 6 │ shader = \"lambert(); material x = lambert()\"
   │                    ┬  
   │                    ╰── nothing may follow the expression
   │ 
   │ Help: a material's shader is one expression; join shaders with `>>`, and define materials and shaders in a shader file
───╯
";
    assert_eq!(got, want);
    // A type error deep in the string: the true line and column in the scene file.
    let got = material_error(&format!(
        "{CAMERA}\n[materials.wall]\nkd = [0.5, 0.5, 0.5]\nshader = 'lambert() >> mirror(nope)'\n"
    ));
    let want = "material `wall`: Error: unknown name `nope` (scene.toml:7:31)
   ╭─[ scene.toml:7:31 ]
   │
 7 │ shader = 'lambert() >> mirror(nope)'
   │                               ──┬─  
   │                                 ╰─── not found in this scope
───╯
";
    assert_eq!(got, want);
    // With escapes the positions inside do not map: the error points at the string and says
    // where in its text the error is.
    let got = material_error(&format!(
        "{CAMERA}\n[materials.glass]\nshader = \"lambert() >> \\u006dirror(nope)\"\n"
    ));
    assert!(
        got.starts_with("material `glass`: Error: unknown name `nope` (scene.toml:6:10)"),
        "{got}"
    );
    assert!(
        got.contains("Note: the string has escape sequences, so this points at its start; the error is at column 21 of its text `lambert() >> mirror(nope)`"),
        "{got}"
    );
    assert!(!got.contains("scene_material"), "{got}");
}

/// A scene of a unit sphere seen from the front, lit by `lights`, shaded `shadowed(lambert())`.
fn sphere_scene(lights: &str) -> String {
    format!(
        "[render]\nsize = [16, 16]\nspp = 1\n\n[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 40.0\n\n{lights}\n[materials.m]\nshader = \"unshadowed(lambert())\"\nkd = [0.8, 0.8, 0.8]\n\n[[objects]]\ntype = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"m\"\nrings = 16\n"
    )
}

fn point(position: [f32; 3], intensity: f32) -> String {
    format!(
        "[[lights]]\ntype = \"point\"\nposition = [{:?}, {:?}, {:?}]\nintensity = [{intensity:?}, {intensity:?}, {intensity:?}]\n",
        position[0], position[1], position[2]
    )
}

fn mean_red(text: &str, level: Level) -> f64 {
    let s = scene::load_str(Path::new("lights.toml"), text).unwrap();
    let r = prepare(s, level);
    let (film, _) = r.render(&RenderOptions::default()).unwrap();
    film.pixels.iter().map(|p| p[0] as f64).sum::<f64>() / film.pixels.len() as f64
}

#[test]
fn every_light_is_visited() {
    // 64 dark lights and a bright one: the 65th light is not dropped.
    let mut lights: String = (0..64).map(|_| point([0.0, 0.0, 5.0], 0.0)).collect();
    lights.push_str(&point([0.0, 0.0, 5.0], 20.0));
    let lit = mean_red(&sphere_scene(&lights), Level::O2);
    assert!(lit > 0.05, "mean {lit}");
    assert_eq!(lit, mean_red(&sphere_scene(&lights), Level::O0));
    // The same total intensity split over 1000 or 10 lights at one place gives the same image
    // (up to float rounding of the sums).
    let split = |n: usize| -> String {
        (0..n)
            .map(|_| point([0.0, 0.0, 5.0], 20.0 / n as f32))
            .collect()
    };
    let many = mean_red(&sphere_scene(&split(1000)), Level::O2);
    let few = mean_red(&sphere_scene(&split(10)), Level::O2);
    assert!(few > 0.05, "mean {few}");
    assert!((many - few).abs() < 1e-3 * few, "{many} vs {few}");
    assert!((lit - few).abs() < 1e-3 * few, "{lit} vs {few}");
}

#[test]
fn more_lights_than_a_loop_may_run_are_an_error_at_load() {
    let n = scene::MAX_LIGHTS + 1;
    let lights: String = (0..n).map(|_| point([0.0, 0.0, 5.0], 0.0)).collect();
    let e = scene::load_str(Path::new("lights.toml"), &sphere_scene(&lights)).unwrap_err();
    assert!(e.to_string().contains(&format!("{n} lights")), "{e}");
}
