//! MaterialX materials in scenes: the example scene's documents load, compile at -O0 and -O2
//! to the same pixels and render finite; a document's problems are scene errors naming the
//! document's file, line and column.

mod common;

use common::{bits, example, prepare, small};
use poxel_optimizer::Level;

#[test]
fn the_materialx_example_renders_the_same_at_o0_and_o2_and_finite() {
    let render = |level| {
        let renderer = prepare(example("materialx.toml"), level);
        let (film, stats) = renderer.render(&small((64, 36), 2)).unwrap();
        (film, stats)
    };
    let (o0, stats) = render(Level::O0);
    let (o2, _) = render(Level::O2);
    assert_eq!(bits(&o0), bits(&o2));
    assert_eq!(stats.nonfinite, 0);
    assert!(o0.pixels.iter().flatten().all(|c| c.is_finite()));
    // Every sphere's material was shaded (seven documents, the floor).
    assert_eq!(stats.materials.len(), 8, "{:?}", stats.materials);
}

/// Every upstream example document copied into the repository (all of MaterialX's
/// resources/Materials/Examples but the seven poxel refuses), each of its materials on a
/// sphere over a floor, lit by a quad and the environment: the same pixels at
/// -O0 and -O2, every one finite. (Their textures are not copied: the image nodes take their
/// defaults, with a warning.)
#[test]
fn the_upstream_example_documents_render_the_same_at_o0_and_o2_and_finite() {
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../materialx/tests/data/upstream");
    let mut docs: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mtlx"))
        .collect();
    docs.sort();
    assert_eq!(docs.len(), 50, "{docs:?}");
    let mut rendered = 0;
    for doc in &docs {
        // The documents poxel refuses (materialx/tests/import.rs names them and the reasons).
        let Ok(imported) = poxel_materialx::import_file(doc) else {
            continue;
        };
        for material in &imported.materials {
            let text = format!(
                "[render]\nsize = [24, 24]\nspp = 2\nmax_depth = 4\n\
                 [camera]\nposition = [0.0, 1.0, -3.0]\nlook_at = [0.0, 0.5, 0.0]\nfov = 40.0\n\
                 [[lights]]\ntype = \"environment\"\nradiance = [0.3, 0.3, 0.3]\n\
                 [[lights]]\ntype = \"quad\"\ncorner = [-1.0, 3.0, -1.0]\nedge_u = [2.0, 0.0, 0.0]\n\
                 edge_v = [0.0, 0.0, 2.0]\nradiance = [5.0, 5.0, 5.0]\n\
                 [materials.m]\nmaterialx = {:?}\nname = {:?}\n\
                 [materials.floor]\nshader = \"open_pbr_surface()\"\n\
                 [[objects]]\ntype = \"sphere\"\ncenter = [0.0, 0.5, 0.0]\nradius = 0.5\nmaterial = \"m\"\n\
                 [[objects]]\ntype = \"plane\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 1.0, 0.0]\n\
                 size = 10.0\nmaterial = \"floor\"\n",
                doc.display().to_string(),
                material.name
            );
            let render = |level| {
                let renderer = prepare(common::load(&text, "upstream.toml"), level);
                renderer.render(&small((24, 24), 2)).unwrap()
            };
            let (o0, stats) = render(Level::O0);
            let (o2, _) = render(Level::O2);
            let what = format!("{}: {}", doc.display(), material.name);
            assert_eq!(bits(&o0), bits(&o2), "{what}");
            assert_eq!(stats.nonfinite, 0, "{what}");
            assert!(o0.pixels.iter().flatten().all(|c| c.is_finite()), "{what}");
            assert!(
                stats.materials.contains_key("m"),
                "{what}: {:?}",
                stats.materials
            );
            rendered += 1;
        }
    }
    assert!(rendered >= 43, "{rendered}");
}

#[test]
fn a_scene_material_names_a_document_and_a_material_of_it() {
    let dir = common::scratch();
    let doc = dir.path().join("two.mtlx");
    std::fs::write(
        &doc,
        r#"<?xml version="1.0"?>
<materialx version="1.39">
  <open_pbr_surface name="s1" type="surfaceshader">
    <input name="base_color" type="color3" value="0.8, 0.1, 0.1" />
  </open_pbr_surface>
  <open_pbr_surface name="s2" type="surfaceshader" />
  <surfacematerial name="Red" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="s1" />
  </surfacematerial>
  <surfacematerial name="Grey" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="s2" />
  </surfacematerial>
</materialx>
"#,
    )
    .unwrap();
    let scene = |material: &str| {
        format!(
            "[camera]\nposition = [0.0, 0.0, -3.0]\nlook_at = [0.0, 0.0, 0.0]\n\
             [[lights]]\ntype = \"point\"\nposition = [0.0, 2.0, -2.0]\nintensity = [5.0, 5.0, 5.0]\n\
             [materials.m]\n{material}\n\
             [[objects]]\ntype = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"m\"\n"
        )
    };
    let path = dir.path().join("scene.toml");
    let text = scene("materialx = \"two.mtlx\"\nname = \"Red\"");
    let loaded = common::load(&text, path.to_str().unwrap());
    assert!(loaded.inputs.contains(&doc), "{:?}", loaded.inputs);
    let renderer = prepare(loaded, Level::O2);
    let (film, _) = renderer.render(&small((16, 16), 1)).unwrap();
    let centre = film.pixels[8 * 16 + 8];
    assert!(centre[0] > 2.0 * centre[1], "red: {centre:?}");

    // Two materials: a name is needed, and it must be one of them.
    let err = |text: &str| {
        poxel_renderer::scene::load_str(&path, text)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default()
    };
    let e = err(&scene("materialx = \"two.mtlx\""));
    assert!(
        e.contains("several materials") && e.contains("`Red`"),
        "{e}"
    );
    let e = err(&scene("materialx = \"two.mtlx\"\nname = \"Blue\""));
    assert!(e.contains("no material `Blue`"), "{e}");
    let e = err(&scene("materialx = \"two.mtlx\"\nshader = \"lambert()\""));
    assert!(e.contains("not both"), "{e}");
    let e = err(&scene("name = \"Red\"\nshader = \"lambert()\""));
    assert!(e.contains("materials.m.name"), "{e}");
    let e = err(&scene("kd = [0.5, 0.5, 0.5]"));
    assert!(e.contains("`shader`") && e.contains("`materialx`"), "{e}");
    let e = err(&scene("materialx = \"missing.mtlx\""));
    assert!(
        e.contains("missing.mtlx") && e.contains("cannot read"),
        "{e}"
    );
}

#[test]
fn an_unsupported_node_is_an_error_at_its_place() {
    let dir = common::scratch();
    std::fs::write(
        dir.path().join("bad.mtlx"),
        "<?xml version=\"1.0\"?>\n<materialx version=\"1.39\">\n  <nodegraph name=\"NG\">\n    <geomcolor name=\"gc\" type=\"color3\" />\n    <output name=\"out\" type=\"color3\" nodename=\"gc\" />\n  </nodegraph>\n  <open_pbr_surface name=\"s\" type=\"surfaceshader\">\n    <input name=\"base_color\" type=\"color3\" nodegraph=\"NG\" />\n  </open_pbr_surface>\n  <surfacematerial name=\"M\" type=\"material\">\n    <input name=\"surfaceshader\" type=\"surfaceshader\" nodename=\"s\" />\n  </surfacematerial>\n</materialx>\n",
    )
    .unwrap();
    let text = "[camera]\nposition = [0.0, 0.0, -3.0]\nlook_at = [0.0, 0.0, 0.0]\n[materials.m]\nmaterialx = \"bad.mtlx\"\n";
    let e = poxel_renderer::scene::load_str(&dir.path().join("s.toml"), text)
        .expect_err("an error")
        .to_string();
    assert!(e.contains("bad.mtlx:4:5"), "{e}");
    assert!(e.contains("`NG/gc`") && e.contains("geomcolor"), "{e}");
}

#[test]
fn a_bake_evaluates_an_output_over_texture_space() {
    let dir = common::scratch();
    let doc = dir.path().join("uv.mtlx");
    std::fs::write(
        &doc,
        r#"<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="NG">
    <texcoord name="t" type="vector2" />
    <position name="p" type="vector3" />
    <output name="uv" type="vector2" nodename="t" />
    <output name="pos" type="vector3" nodename="p" />
  </nodegraph>
  <multiply name="half" type="float">
    <input name="in1" type="float" value="0.25" />
    <input name="in2" type="float" value="2.0" />
  </multiply>
  <separate3 name="parts" type="multioutput">
    <input name="in" type="vector3" value="0.25, 0.5, 0.75" />
  </separate3>
</materialx>
"#,
    )
    .unwrap();
    let bake = |node: &str, level: Level| {
        let options = poxel_optimizer::Options {
            level,
            ..Default::default()
        };
        poxel_renderer::bake::bake(&doc, node, (8, 4), &options, Default::default())
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let uv = bake("NG/uv", Level::O0);
    assert_eq!((uv.width, uv.height, uv.pixels.len()), (8, 4, 32));
    for (i, px) in uv.pixels.iter().enumerate() {
        let (x, y) = ((i % 8) as f32, (i / 8) as f32);
        assert_eq!(
            *px,
            [(x + 0.5) / 8.0, 1.0 - (y + 0.5) / 4.0, 0.0],
            "pixel {i}"
        );
    }
    let pos = bake("NG/pos", Level::O2);
    assert_eq!(
        pos.pixels[0],
        [2.0 * (0.5 / 8.0) - 1.0, 2.0 * (1.0 - 0.5 / 4.0) - 1.0, 0.0]
    );
    // A top-level node; a float fills every channel; -O0 and -O2 agree.
    let a = bake("half", Level::O0);
    assert!(a.pixels.iter().all(|p| *p == [0.5, 0.5, 0.5]));
    // A top-level multi-output node: its first output.
    let parts = bake("parts", Level::O2);
    assert!(parts.pixels.iter().all(|p| *p == [0.25, 0.25, 0.25]));
    assert_eq!(bake("NG/uv", Level::O2).pixels, uv.pixels);
    let err = poxel_renderer::bake::bake(
        &doc,
        "NG/missing",
        (8, 4),
        &Default::default(),
        Default::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("has no output `missing`"), "{err}");
    let err = poxel_renderer::bake::bake(
        &doc,
        "NG/uv",
        (0, 4),
        &Default::default(),
        Default::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("0x4"), "{err}");
}

#[test]
fn image_nodes_look_up_their_file_in_its_colour_space() {
    use poxel_renderer::texture::{Decode, Texture};
    let dir = common::scratch();
    let checker = common::examples_dir().join("bullet_textured/checker_grid.jpg");
    std::fs::copy(&checker, dir.path().join("checker.jpg")).unwrap();
    let doc = dir.path().join("img.mtlx");
    let write = |colorspace: &str, file: &str, umode: &str| {
        std::fs::write(
            &doc,
            format!(
                r#"<?xml version="1.0"?>
<materialx version="1.39" colorspace="{colorspace}">
  <nodegraph name="NG">
    <tiledimage name="t" type="color3">
      <input name="file" type="filename" value="{file}" />
      <input name="uvtiling" type="vector2" value="2.0, 2.0" />
    </tiledimage>
    <image name="i" type="color3">
      <input name="file" type="filename" value="{file}" />
      <input name="default" type="color3" value="0.25, 0.5, 0.75" />
      <input name="uaddressmode" type="string" value="{umode}" />
    </image>
    <output name="tiled" type="color3" nodename="t" />
    <output name="plain" type="color3" nodename="i" />
  </nodegraph>
</materialx>
"#
            ),
        )
        .unwrap();
    };
    let bake = |node: &str| {
        poxel_renderer::bake::bake(&doc, node, (16, 8), &Default::default(), Default::default())
    };
    write("srgb_texture", "checker.jpg", "periodic");
    let tex = Texture::load(
        &dir.path().join("checker.jpg"),
        Decode::Srgb,
        &mut poxel_renderer::budget::Limits::default().memory,
    )
    .unwrap();
    let plain = bake("NG/plain").unwrap();
    let tiled = bake("NG/tiled").unwrap();
    for (i, px) in plain.pixels.iter().enumerate() {
        let (x, y) = ((i % 16) as f32, (i / 16) as f32);
        let (u, v) = ((x + 0.5) / 16.0, 1.0 - (y + 0.5) / 8.0);
        let footprint = (1.0f32 / 16.0).max(1.0 / 8.0);
        let t = tex.sample(u, v, footprint);
        assert_eq!(*px, [t[0], t[1], t[2]], "pixel {i}");
        // tiledimage: place2d-like tiling of the same lookup (uvtiling 2).
        let t2 = tex.sample(u * 2.0, v * 2.0, footprint);
        let d = (0..3)
            .map(|c| (tiled.pixels[i][c] - t2[c]).abs())
            .fold(0.0, f32::max);
        assert!(d < 1e-5, "tiled pixel {i}: {:?} vs {t2:?}", tiled.pixels[i]);
    }
    // lin_rec709: the stored values; with `constant` every pixel centre is inside [0, 1],
    // so the lookup, not the default.
    write("lin_rec709", "checker.jpg", "constant");
    let linear = Texture::load(
        &dir.path().join("checker.jpg"),
        Decode::Linear,
        &mut poxel_renderer::budget::Limits::default().memory,
    )
    .unwrap();
    let stored = bake("NG/plain").unwrap();
    let t = linear.sample(0.5 / 16.0, 1.0 - 0.5 / 8.0, 1.0 / 8.0);
    assert_eq!(stored.pixels[0], [t[0], t[1], t[2]]);
    // A missing file: the default, with a warning naming it.
    write("srgb_texture", "missing.png", "periodic");
    let missing = bake("NG/plain").unwrap();
    assert!(missing.pixels.iter().all(|p| *p == [0.25, 0.5, 0.75]));
    assert!(
        missing
            .warnings
            .iter()
            .any(|w| w.contains("missing.png") && w.contains("default")),
        "{:?}",
        missing.warnings
    );
    // An unknown colour space is an error, not a guess.
    write("acescg_typo", "checker.jpg", "periodic");
    let e = bake("NG/plain").unwrap_err().to_string();
    assert!(e.contains("colour space `acescg_typo`"), "{e}");
}

#[test]
fn a_color4_image_has_the_files_alpha_and_one_without() {
    use poxel_renderer::texture::{Decode, Texture};
    let dir = common::scratch();
    let rgba = dir.path().join("rgba.png");
    let img = image::RgbaImage::from_fn(4, 4, |x, y| {
        image::Rgba([
            (x * 60) as u8,
            (y * 60) as u8,
            200,
            (30 + 50 * x + 5 * y) as u8,
        ])
    });
    img.save(&rgba).unwrap();
    let checker = common::examples_dir().join("bullet_textured/checker_grid.jpg");
    std::fs::copy(&checker, dir.path().join("checker.jpg")).unwrap();
    let doc = dir.path().join("img4.mtlx");
    std::fs::write(
        &doc,
        r#"<?xml version="1.0"?>
<materialx version="1.39" colorspace="lin_rec709">
  <nodegraph name="NG">
    <image name="i" type="color4">
      <input name="file" type="filename" value="rgba.png" />
    </image>
    <image name="j" type="vector4">
      <input name="file" type="filename" value="checker.jpg" />
    </image>
    <image name="k" type="color4">
      <input name="file" type="filename" value="rgba.png" />
      <input name="default" type="color4" value="0.25, 0.5, 0.75, 0.3" />
      <input name="texcoord" type="vector2" value="1.5, 0.5" />
      <input name="uaddressmode" type="string" value="constant" />
    </image>
    <output name="rgba" type="color4" nodename="i" />
    <output name="opaque" type="vector4" nodename="j" />
    <output name="outside" type="color4" nodename="k" />
  </nodegraph>
</materialx>
"#,
    )
    .unwrap();
    let bake = |node: &str, level: Level| {
        let options = poxel_optimizer::Options {
            level,
            ..Default::default()
        };
        poxel_renderer::bake::bake(&doc, node, (16, 8), &options, Default::default())
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let memory = &mut poxel_renderer::budget::Limits::default().memory;
    let tex = Texture::load(&rgba, Decode::Linear, memory).unwrap();
    let baked = bake("NG/rgba", Level::O0);
    let alpha = baked.alpha.as_ref().expect("a color4 bakes its alpha");
    for (i, px) in baked.pixels.iter().enumerate() {
        let (x, y) = ((i % 16) as f32, (i / 16) as f32);
        let (u, v) = ((x + 0.5) / 16.0, 1.0 - (y + 0.5) / 8.0);
        let t = tex.sample(u, v, (1.0f32 / 16.0).max(1.0 / 8.0));
        assert_eq!((*px, alpha[i]), ([t[0], t[1], t[2]], t[3]), "pixel {i}");
    }
    assert!(alpha.iter().any(|&a| a < 0.5) && alpha.iter().any(|&a| a > 0.5));
    // -O2 gives the same pixels and alpha.
    let o2 = bake("NG/rgba", Level::O2);
    assert_eq!((&o2.pixels, &o2.alpha), (&baked.pixels, &baked.alpha));
    // A file without alpha: alpha 1.
    let opaque = bake("NG/opaque", Level::O2);
    assert!(opaque.alpha.unwrap().iter().all(|&a| a == 1.0));
    // Outside the image with address mode `constant`: the default, alpha included.
    let outside = bake("NG/outside", Level::O0);
    assert!(outside.pixels.iter().all(|p| *p == [0.25, 0.5, 0.75]));
    assert!(outside.alpha.unwrap().iter().all(|&a| a == 0.3));
    // A color3 output has no alpha.
    std::fs::write(
        &doc,
        r#"<?xml version="1.0"?>
<materialx version="1.39"><constant name="c" type="color3" /></materialx>"#,
    )
    .unwrap();
    assert!(bake("c", Level::O0).alpha.is_none());
}

#[test]
fn a_look_assigns_the_documents_materials_to_obj_objects() {
    let dir = common::scratch();
    // Two quads side by side facing the camera: objects `left` and `right`.
    std::fs::write(
        dir.path().join("two.obj"),
        "o left\nv -2 -1 0\nv 0 -1 0\nv 0 1 0\nv -2 1 0\nf 1 2 3 4\n\
         o right\nv 0 -1 0\nv 2 -1 0\nv 2 1 0\nv 0 1 0\nf 5 6 7 8\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("look.mtlx"),
        r#"<?xml version="1.0"?>
<materialx version="1.39">
  <open_pbr_surface name="red_s" type="surfaceshader">
    <input name="base_color" type="color3" value="0.9, 0.05, 0.05" />
  </open_pbr_surface>
  <open_pbr_surface name="blue_s" type="surfaceshader">
    <input name="base_color" type="color3" value="0.05, 0.05, 0.9" />
  </open_pbr_surface>
  <surfacematerial name="Red" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="red_s" />
  </surfacematerial>
  <surfacematerial name="Blue" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="blue_s" />
  </surfacematerial>
  <collection name="rights" includegeom="/right" />
  <look name="default">
    <materialassign name="ma1" material="Red" geom="/left, /nowhere" />
    <materialassign name="ma2" material="Blue" collection="rights" />
  </look>
</materialx>
"#,
    )
    .unwrap();
    let text = "[camera]\nposition = [0.0, 0.0, -4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 60.0\n\
                [[lights]]\ntype = \"point\"\nposition = [0.0, 0.0, -3.0]\nintensity = [10.0, 10.0, 10.0]\n\
                [[objects]]\ntype = \"obj\"\nfile = \"two.obj\"\nmaterialx = \"look.mtlx\"\n";
    let path = dir.path().join("scene.toml");
    let scene = common::load(text, path.to_str().unwrap());
    let names: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
    assert!(
        names.contains(&"look.mtlx:Red") && names.contains(&"look.mtlx:Blue"),
        "{names:?}"
    );
    assert!(
        scene.warnings.iter().any(|w| w.contains("`nowhere`")),
        "{:?}",
        scene.warnings
    );
    let renderer = prepare(scene, Level::O2);
    let (film, _) = renderer.render(&small((32, 16), 1)).unwrap();
    // The camera looks along +z, so +x (the `right` object) is on the image's left.
    let px = |x: usize| film.pixels[8 * 32 + x];
    let (on_left, on_right) = (px(11), px(21));
    assert!(
        on_left[2] > 3.0 * on_left[0],
        "blue on the left: {on_left:?}"
    );
    assert!(
        on_right[0] > 3.0 * on_right[2],
        "red on the right: {on_right:?}"
    );
    let e = poxel_renderer::scene::load_str(
        &path,
        &text.replace(
            "materialx = \"look.mtlx\"",
            "materialx = \"look.mtlx\"\nlook = \"other\"",
        ),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("no look `other`"), "{e}");
}
