//! Bad input never panics: it gives an error naming the file (and line where known) or a
//! warning with a documented fallback; and no partial output file is ever left behind.

mod common;

use common::*;
use poxel_compiler::input::InputError;
use poxel_optimizer::Level;
use poxel_renderer::{film::Film, scene, Renderer, SceneError};
use std::path::Path;

#[test]
fn missing_scene_names_the_file() {
    let e = scene::load(Path::new("/nonexistent/scene.toml")).unwrap_err();
    assert!(matches!(e, SceneError::Input(InputError::NotFound { .. })));
    assert!(e.to_string().contains("/nonexistent/scene.toml"), "{e}");
}

#[test]
fn malformed_toml_gives_line_and_column() {
    let e = load_err("[render]\nsize = [64, 64]\nspp = = 3\n");
    let s = e.to_string();
    assert!(matches!(e, SceneError::Syntax { line: 3, .. }), "{s}");
    assert!(s.starts_with("bad.toml:3:"), "{s}");
}

#[test]
fn schema_errors_give_line_and_column() {
    let text = format!("{CAMERA}\n[render]\nsamples = 4\n");
    let e = load_err(&text);
    assert!(matches!(e, SceneError::Syntax { line: 6, .. }), "{e}");
    assert!(e.to_string().contains("samples"), "{e}");
    let e = load_err("[camera]\nposition = [0.0, 0.0]\nlook_at = [0.0, 0.0, 1.0]\n");
    assert!(matches!(e, SceneError::Syntax { line: 2, .. }), "{e}");
    // A sampler that does not exist is named, with the ones that do.
    let e = load_err(&format!("{CAMERA}\n[render]\nsampler = \"halton\"\n"));
    assert!(matches!(e, SceneError::Syntax { line: 6, .. }), "{e}");
    let s = e.to_string();
    assert!(s.contains("halton") && s.contains("sobol"), "{s}");
}

#[test]
fn nan_and_absurd_numbers_are_rejected() {
    let cases = [
        (
            "[camera]\nposition = [nan, 0.0, 0.0]\nlook_at = [0.0, 0.0, 1.0]\n",
            "camera.position",
        ),
        (
            "[camera]\nposition = [inf, 0.0, 0.0]\nlook_at = [0.0, 0.0, 1.0]\n",
            "camera.position",
        ),
        (
            "[camera]\nposition = [1e30, 0.0, 0.0]\nlook_at = [0.0, 0.0, 1.0]\n",
            "camera.position",
        ),
        (
            "[camera]\nposition = [0.0, 0.0, 0.0]\nlook_at = [0.0, 0.0, 0.0]\n",
            "camera.look_at",
        ),
        (
            "[camera]\nposition = [0.0, 0.0, 0.0]\nlook_at = [0.0, 0.0, 1.0]\nfov = 200.0\n",
            "camera.fov",
        ),
        (
            "[camera]\nposition = [0.0, 0.0, 0.0]\nlook_at = [0.0, 1.0, 0.0]\n",
            "camera.up",
        ),
    ];
    for (text, field) in cases {
        let e = load_err(text);
        assert!(e.to_string().contains(field), "{field}: {e}");
    }
    for (render, field) in [
        ("size = [100000, 10]", "render.size"),
        ("size = [0, 10]", "render.size"),
        ("spp = 0", "render.spp"),
        ("max_depth = 1000", "render.max_depth"),
        ("background = [-1.0, 0.0, 0.0]", "render.background"),
    ] {
        let e = load_err(&format!("{CAMERA}\n[render]\n{render}\n"));
        assert!(e.to_string().contains(field), "{field}: {e}");
    }
    let sphere = |r: &str| {
        format!(
            "{CAMERA}\n[materials.m]\nshader = \"lambert()\"\n[[objects]]\ntype = \"sphere\"\n\
             center = [0.0, 0.0, 0.0]\nradius = {r}\nmaterial = \"m\"\n"
        )
    };
    assert!(load_err(&sphere("nan"))
        .to_string()
        .contains("objects[0].radius"));
    assert!(load_err(&sphere("-1.0"))
        .to_string()
        .contains("objects[0].radius"));
    let e = load_err(&format!(
        "{CAMERA}\n[[objects]]\ntype = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"nope\"\n"
    ));
    assert!(e.to_string().contains("no material named `nope`"), "{e}");
    let e = load_err(&format!(
        "{CAMERA}\n[materials.m]\nshader = \"lambert()\"\nkd = [nan, 0.0, 0.0]\n"
    ));
    assert!(e.to_string().contains("materials.m.kd"), "{e}");
}

#[test]
fn missing_and_malformed_obj_name_the_file() {
    let tmp = scratch();
    let dir = tmp.path();
    let scene = |obj: &str| format!("{CAMERA}\n[[objects]]\ntype = \"obj\"\nfile = \"{obj}\"\n");
    let path = dir.join("s.toml");
    let e = scene::load_str(&path, &scene("missing.obj")).unwrap_err();
    assert!(matches!(e, SceneError::Input(InputError::NotFound { .. })));
    assert!(e.to_string().contains("missing.obj"), "{e}");
    std::fs::write(dir.join("bad.obj"), "v 1 2 x\nv 0 0 0\nv 1 1 1\nf 1 2 3\n").unwrap();
    let e = scene::load_str(&path, &scene("bad.obj")).unwrap_err();
    assert!(e.to_string().contains("bad.obj"), "{e}");
    std::fs::write(
        dir.join("nan.obj"),
        "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let e = scene::load_str(&path, &scene("nan.obj")).unwrap_err();
    assert!(
        e.to_string().contains("nan.obj") && e.to_string().contains("non-finite"),
        "{e}"
    );
    std::fs::write(dir.join("idx.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    match scene::load_str(&path, &scene("idx.obj")) {
        Ok(_) => panic!("an index out of range loaded"),
        Err(e) => assert!(e.to_string().contains("idx.obj"), "{e}"),
    }
}

#[test]
fn zero_area_triangles_and_zero_normals_fall_back_with_warnings() {
    let tmp = scratch();
    let dir = tmp.path();
    std::fs::write(
        dir.join("d.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nvn 0 0 0\nvn 0 0 1\n\
         f 1//1 2//2 3//2\nf 1//2 2//2 4//2\n",
    )
    .unwrap();
    let text = format!("{CAMERA}\n[[objects]]\ntype = \"obj\"\nfile = \"d.obj\"\n");
    let s = scene::load_str(&dir.join("s.toml"), &text).unwrap();
    assert_eq!(s.triangles.len(), 1, "the collinear triangle is dropped");
    let n = s.triangles[0].n.unwrap();
    assert!(n.iter().all(|n| (n.length() - 1.0).abs() < 1e-6), "{n:?}");
    let w = s.warnings.join("\n");
    assert!(w.contains("zero-area") && w.contains("d.obj"), "{w}");
    assert!(w.contains("normal"), "{w}");
}

#[test]
fn missing_mtl_textures_warn_and_are_dropped() {
    // bullet's cube.mtl names map_Ka cube.tga, which does not exist; map_Kd cube.png does.
    let text =
        format!("{CAMERA}\n[[objects]]\ntype = \"obj\"\nfile = \"bullet_textured/cube.obj\"\n");
    let s = scene::load_str(&examples_dir().join("t.toml"), &text).unwrap();
    let w = s.warnings.join("\n");
    assert!(
        w.contains("cube.tga") && w.contains("does not exist"),
        "{w}"
    );
    let mtl = s
        .materials
        .iter()
        .find_map(|m| match &m.source {
            scene::MaterialSource::Mtl(m) => Some(m.clone()),
            _ => None,
        })
        .unwrap();
    assert!(mtl.diffuse_texture.unwrap().ends_with("cube.png"));
}

#[test]
fn texture_option_strings_and_missing_maps_warn() {
    for obj in ["texture-options-issue-85.obj", "map-bump.obj"] {
        let text =
            format!("{CAMERA}\n[[objects]]\ntype = \"obj\"\nfile = \"parser_edge_cases/{obj}\"\n");
        let s = scene::load_str(&examples_dir().join("t.toml"), &text).unwrap();
        let w = s.warnings.join("\n");
        assert!(
            !w.contains("-bm") && !w.contains("-o 0.1"),
            "option text leaked: {w}"
        );
        if obj.starts_with("texture") {
            assert!(
                w.contains("diffuse.jpg") && w.contains("bumpmap.jpg"),
                "{w}"
            );
        } else {
            assert!(w.contains("bump.jpg"), "{w}");
        }
    }
}

#[test]
fn undecodable_and_missing_shader_textures_are_errors() {
    let tmp = scratch();
    let dir = tmp.path();
    std::fs::write(dir.join("broken.png"), b"this is not a png").unwrap();
    for (name, expect) in [("broken.png", "broken.png"), ("absent.png", "absent.png")] {
        let text = format!(
            "{CAMERA}\n[materials.m]\nshader = \"lambert()\"\n[[objects]]\ntype = \"quad\"\n\
             corner = [0.0, 0.0, 0.0]\nedge_u = [1.0, 0.0, 0.0]\nedge_v = [0.0, 1.0, 0.0]\n\
             material = \"m\"\n"
        );
        let s = scene::load_str(&dir.join("s.toml"), &text).unwrap();
        let e = match Renderer::from_programs(s, vec![textured(name)]) {
            Ok(_) => panic!("a bad texture loaded"),
            Err(e) => e,
        };
        assert!(matches!(e, SceneError::Texture { .. }));
        assert!(e.to_string().contains(expect), "{e}");
    }
}

#[test]
fn shader_errors_name_the_material() {
    let text = format!(
        "{CAMERA}\n[materials.shiny]\nshader = \"lambert() >> no_such_shader()\"\n\
         [[objects]]\ntype = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"shiny\"\n"
    );
    let s = scene::load_str(Path::new("s.toml"), &text).unwrap();
    let e = prepare_err(s, Level::O0);
    assert!(e.to_string().contains("shiny"), "{e}");
    assert!(e.to_string().contains("no_such_shader"), "{e}");
    let text = format!("shaders = [\"missing.pxl\"]\n{CAMERA}");
    let s = scene::load_str(Path::new("s.toml"), &text).unwrap();
    let e = prepare_err(s, Level::O0);
    assert!(e.to_string().contains("missing.pxl"), "{e}");
}

#[test]
fn the_first_failing_material_is_reported_whatever_the_threads() {
    // Materials compile side by side; the error is still the first failing one's, at the
    // generic (-O0) and the specializing (-O2) path alike.
    let mut text = CAMERA.to_string();
    for i in 0..12 {
        let shader = match i {
            3 => "lambert() >> missing_three()".to_string(),
            9 => "missing_nine()".to_string(),
            _ => format!("lambert() >> ambient(intensity: color(0.0{i}))"),
        };
        text += &format!(
            "[materials.m{i}]\nshader = \"{shader}\"\n[[objects]]\ntype = \"sphere\"\n\
             center = [{i}.0, 0.0, 0.0]\nradius = 0.4\nmaterial = \"m{i}\"\n"
        );
    }
    for level in [Level::O0, Level::O2] {
        for _ in 0..4 {
            let s = scene::load_str(Path::new("s.toml"), &text).unwrap();
            let e = prepare_err(s, level).to_string();
            assert!(
                e.contains("m3") && e.contains("missing_three"),
                "{level:?}: {e}"
            );
        }
    }
}

#[test]
fn failed_writes_leave_no_file() {
    let tmp = scratch();
    let dir = tmp.path();
    let film = Film::new(4, 4, 0, 4);
    // A missing directory is made; a path under a file cannot be.
    film.write(&dir.join("newdir/x.png")).unwrap();
    std::fs::remove_dir_all(dir.join("newdir")).unwrap();
    std::fs::write(dir.join("plain"), "x").unwrap();
    let e = film.write(&dir.join("plain/x.png")).unwrap_err();
    assert!(e.to_string().contains("x.png"), "{e}");
    std::fs::remove_file(dir.join("plain")).unwrap();
    let e = film.write(&dir.join("x.jpg")).unwrap_err();
    assert!(e.to_string().contains(".png or .exr"), "{e}");
    film.write(&dir.join("ok.png")).unwrap();
    film.write(&dir.join("ok.exr")).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["ok.exr", "ok.png"], "no temporary files remain");
}

#[test]
fn empty_and_unlit_scenes_render() {
    // No objects: every pixel is the background.
    let text = format!("[render]\nsize = [8, 8]\nspp = 1\nbackground = [0.25, 0.5, 1.0]\n{CAMERA}");
    let s = scene::load_str(Path::new("empty.toml"), &text).unwrap();
    let r = Renderer::from_programs(s, Vec::new()).unwrap();
    let (film, stats) = r.render(&Default::default()).unwrap();
    assert!(film.pixels.iter().all(|p| *p == [0.25, 0.5, 1.0]));
    assert_eq!(stats.shading_samples, 0);
    // Objects but no lights: black, finite.
    let text = format!(
        "[render]\nsize = [8, 8]\nspp = 1\n{CAMERA}\n[materials.m]\nshader = \"shadowed(lambert())\"\n\
         [[objects]]\ntype = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 3.0\nmaterial = \"m\"\n"
    );
    let s = scene::load_str(Path::new("unlit.toml"), &text).unwrap();
    let r = prepare(s, Level::O2);
    let (film, stats) = r.render(&Default::default()).unwrap();
    assert!(film.pixels.iter().all(|p| *p == [0.0; 3]));
    assert_eq!(stats.nonfinite, 0);
    assert_eq!(stats.shading_samples, 64);
}

#[test]
fn nan_shader_results_are_counted_and_kept_out_of_the_image() {
    let text = "[render]\nsize = [16, 16]\nspp = 1\n[camera]\nposition = [0.5, 0.5, -2.0]\n\
         look_at = [0.5, 0.5, 0.0]\nfov = 20.0\n[materials.buggy]\nshader = \"constant()\"\n\
         [[objects]]\ntype = \"quad\"\ncorner = [-1.0, -1.0, 0.0]\nedge_u = [3.0, 0.0, 0.0]\n\
         edge_v = [0.0, 3.0, 0.0]\nmaterial = \"buggy\"\n";
    let s = scene::load_str(Path::new("nan.toml"), text).unwrap();
    let r = renderer_with(s, |_| half_nan());
    let (film, stats) = r.render(&Default::default()).unwrap();
    assert!(stats.nonfinite > 0);
    assert_eq!(
        stats.nonfinite_materials.get("buggy"),
        Some(&stats.nonfinite)
    );
    assert!(film.pixels.iter().flatten().all(|c| c.is_finite()));
    assert!(film.pixels.contains(&[1.0; 3]));
}
