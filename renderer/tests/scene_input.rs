//! Scene values that used to be dropped or let through silently: arrays with extra elements,
//! OBJ geometry beyond the coordinate limit, OBJ files without faces.

use poxel_optimizer::Level;
use poxel_renderer::prepare::{CompileOptions, Prepared};
use poxel_renderer::{scene, SceneError};
use std::path::{Path, PathBuf};

fn load_err(text: &str) -> SceneError {
    match scene::load_str(Path::new("bad.toml"), text) {
        Ok(_) => panic!("the scene loaded:\n{text}"),
        Err(e) => e,
    }
}

const CAMERA: &str = "[camera]\nposition = [0.0, 0.0, -4.0]\nlook_at = [0.0, 0.0, 0.0]\n";

#[test]
fn arrays_with_extra_or_missing_elements_are_errors_with_their_line() {
    let cases = [
        (format!("[render]\nsize = [32, 32, 99]\n{CAMERA}"), 2, "3"),
        (
            "[camera]\nposition = [0.0, 0.0, -4.0, 7.0]\nlook_at = [0.0, 0.0, 0.0]\n".to_string(),
            2,
            "4",
        ),
        (
            format!("{CAMERA}[materials.m]\nshader = \"lambert()\"\nkd = [0.5, 0.5, 0.5, -7]\n"),
            6,
            "4",
        ),
        (
            format!("{CAMERA}[[lights]]\ntype = \"point\"\nposition = [0.0, 1.0]\nintensity = [1.0, 1.0, 1.0]\n"),
            0,
            "2",
        ),
    ];
    for (text, line, found) in cases {
        let e = load_err(&text);
        let msg = e.to_string();
        assert!(matches!(e, SceneError::Syntax { .. }), "{msg}");
        assert!(
            msg.contains(&format!("invalid length {found}")) && msg.contains("elements"),
            "{msg}"
        );
        if line > 0 {
            assert!(msg.starts_with(&format!("bad.toml:{line}:")), "{msg}");
        }
    }
    // Exactly right still loads.
    scene::load_str(
        Path::new("ok.toml"),
        &format!("[render]\nsize = [32, 16]\n{CAMERA}"),
    )
    .unwrap();
}

/// A scratch directory with an OBJ file of `obj` text and a scene placing it with `transform`.
fn obj_scene(name: &str, obj: &str, transform: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("poxel-scene-input-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("m.obj"), obj).unwrap();
    let scene = format!(
        "{CAMERA}[materials.m]\nshader = \"lambert()\"\n\n[[objects]]\ntype = \"obj\"\n\
         file = \"m.obj\"\nmaterial = \"m\"\n{transform}\n"
    );
    let path = d.join("scene.toml");
    std::fs::write(&path, scene).unwrap();
    path
}

const TRIANGLE: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

#[test]
fn obj_vertices_and_transforms_beyond_the_coordinate_limit_are_errors() {
    let far = obj_scene("far", "v 1e38 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n", "");
    let e = scene::load(&far).unwrap_err().to_string();
    assert!(e.contains("m.obj") && e.contains("coordinate limit"), "{e}");
    let scaled = obj_scene(
        "scaled",
        "v 5e6 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n",
        "transform = { scale = 4.0 }",
    );
    let e = scene::load(&scaled).unwrap_err().to_string();
    assert!(
        e.contains("objects[0].transform") && e.contains("coordinate limit"),
        "{e}"
    );
    let huge = obj_scene("huge", TRIANGLE, "transform = { scale = 1e30 }");
    let e = scene::load(&huge).unwrap_err().to_string();
    assert!(e.contains("objects[0].transform.scale"), "{e}");
    let sphere = format!(
        "{CAMERA}[materials.m]\nshader = \"lambert()\"\n[[objects]]\ntype = \"sphere\"\n\
         center = [9e6, 0.0, 0.0]\nradius = 9e6\nmaterial = \"m\"\nrings = 4\n"
    );
    let e = load_err(&sphere).to_string();
    assert!(
        e.contains("objects[0]") && e.contains("coordinate limit"),
        "{e}"
    );
    let moved = obj_scene(
        "moved",
        TRIANGLE,
        "transform = { translate = [9e6, 0.0, 0.0], scale = 2e6 }",
    );
    let e = scene::load(&moved).unwrap_err().to_string();
    assert!(e.contains("coordinate limit"), "{e}");
    let fine = obj_scene("fine", TRIANGLE, "transform = { scale = 1e6 }");
    assert_eq!(scene::load(&fine).unwrap().triangles.len(), 1);
}

#[test]
fn an_obj_without_faces_is_an_error() {
    for (name, text) in [
        ("empty", ""),
        ("vertices", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"),
        (
            "passwd",
            "root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1::/usr/sbin:/usr/sbin/nologin\n",
        ),
    ] {
        let path = obj_scene(name, text, "");
        let e = scene::load(&path).unwrap_err().to_string();
        assert!(e.contains("m.obj") && e.contains("no faces"), "{name}: {e}");
    }
}

#[test]
fn a_texture_that_is_a_directory_device_or_fifo_is_named_as_such() {
    let d = std::env::temp_dir().join(format!("poxel-scene-input-tex-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("dir.png")).unwrap();
    let fifo = d.join("fifo.png");
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    for (name, expect) in [
        ("dir.png", "is a directory"),
        ("/dev/zero", "is not a regular file"),
        ("fifo.png", "is not a regular file"),
        ("missing.png", "does not exist"),
    ] {
        let text = format!(
            "{CAMERA}[materials.m]\nshader = \"texture_map(\\\"{name}\\\")\"\n[[objects]]\n\
             type = \"quad\"\ncorner = [-1.0, -1.0, 0.0]\nedge_u = [2.0, 0.0, 0.0]\n\
             edge_v = [0.0, 2.0, 0.0]\nmaterial = \"m\"\n"
        );
        let path = d.join("scene.toml");
        std::fs::write(&path, text).unwrap();
        let s = scene::load(&path).unwrap();
        let e = match Prepared::new(s, CompileOptions::level(Level::O2)) {
            Ok(_) => panic!("{name}: the scene prepared"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(name) && e.contains(expect), "{name}: {e}");
    }
}
