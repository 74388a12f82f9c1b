//! Scene values that used to be dropped or let through silently: arrays with extra elements,
//! OBJ geometry beyond the coordinate limit, OBJ files without faces.

mod common;

use common::*;
use poxel_optimizer::Level;
use poxel_renderer::{scene, SceneError};
use std::path::{Path, PathBuf};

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

/// A scratch directory with an OBJ file of `obj` text and a scene placing it with
/// `transform`, and the scene's path.
fn obj_scene(obj: &str, transform: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = scratch();
    let d = dir.path();
    std::fs::write(d.join("m.obj"), obj).unwrap();
    let scene = format!(
        "{CAMERA}[materials.m]\nshader = \"lambert()\"\n\n[[objects]]\ntype = \"obj\"\n\
         file = \"m.obj\"\nmaterial = \"m\"\n{transform}\n"
    );
    let path = d.join("scene.toml");
    std::fs::write(&path, scene).unwrap();
    (dir, path)
}

const TRIANGLE: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

#[test]
fn obj_vertices_and_transforms_beyond_the_coordinate_limit_are_errors() {
    let (_far, far) = obj_scene("v 1e38 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n", "");
    let e = scene::load(&far).unwrap_err().to_string();
    assert!(e.contains("m.obj") && e.contains("coordinate limit"), "{e}");
    let (_scaled, scaled) = obj_scene(
        "v 5e6 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n",
        "transform = { scale = 4.0 }",
    );
    let e = scene::load(&scaled).unwrap_err().to_string();
    assert!(
        e.contains("objects[0].transform") && e.contains("coordinate limit"),
        "{e}"
    );
    let (_huge, huge) = obj_scene(TRIANGLE, "transform = { scale = 1e30 }");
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
    let (_moved, moved) = obj_scene(
        TRIANGLE,
        "transform = { translate = [9e6, 0.0, 0.0], scale = 2e6 }",
    );
    let e = scene::load(&moved).unwrap_err().to_string();
    assert!(e.contains("coordinate limit"), "{e}");
    let lamp = format!(
        "{CAMERA}[materials.m]\nshader = \"emission()\"\nemission = [1.0, 1.0, 1.0]\n\
         [[lights]]\ntype = \"quad\"\ncorner = [9e6, 0.0, 0.0]\nedge_u = [9e6, 0.0, 0.0]\n\
         edge_v = [0.0, 1.0, 0.0]\nradiance = [1.0, 1.0, 1.0]\nmaterial = \"m\"\n"
    );
    let e = load_err(&lamp).to_string();
    assert!(
        e.contains("lights[0]") && e.contains("coordinate limit"),
        "{e}"
    );
    let (_fine, fine) = obj_scene(TRIANGLE, "transform = { scale = 1e6 }");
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
        let (_path, path) = obj_scene(text, "");
        let e = scene::load(&path).unwrap_err().to_string();
        assert!(e.contains("m.obj") && e.contains("no faces"), "{name}: {e}");
    }
}

#[test]
fn a_texture_that_is_a_directory_device_or_fifo_is_named_as_such() {
    let dir = scratch();
    let d = dir.path();
    std::fs::create_dir_all(d.join("dir.png")).unwrap();
    mkfifo(&d.join("fifo.png"));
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
        let e = prepare_err(s, Level::O2).to_string();
        assert!(e.contains(name) && e.contains(expect), "{name}: {e}");
    }
}
