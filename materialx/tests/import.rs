//! Importing MaterialX documents: the shaders they become, that those compile, and what the
//! importer refuses (with file, line, column and the node's path).

use poxel_compiler::builder::write_item;
use poxel_materialx::{import, import_file, Document, ImportError, Imported};
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn source(imported: &Imported) -> String {
    let mut s = String::new();
    for item in &imported.graph.items {
        write_item(&mut s, item).unwrap();
        s.push('\n');
    }
    s
}

/// `body` (elements of a document) wrapped in a 1.39 document with one material whose
/// surface is `surface`.
fn doc(body: &str) -> String {
    format!("<?xml version=\"1.0\"?>\n<materialx version=\"1.39\">\n{body}\n</materialx>\n")
}

fn material_of(surface: &str) -> String {
    format!(
        "{surface}\n  <surfacematerial name=\"M\" type=\"material\">\n    <input name=\"surfaceshader\" type=\"surfaceshader\" nodename=\"s\" />\n  </surfacematerial>"
    )
}

fn import_text(text: &str) -> Result<Imported, ImportError> {
    import(&Document::parse(Path::new("test.mtlx"), text)?)
}

/// Imports and compiles (lowers) every material of `text`; returns the generated source.
fn compiles(text: &str) -> String {
    let imported = import_text(text).unwrap_or_else(|e| panic!("{e}"));
    let mut session = poxel_compiler::Session::new();
    session
        .add_graph("test.mtlx", &imported.graph)
        .unwrap_or_else(|d| panic!("{d}\n{}", source(&imported)));
    for m in &imported.materials {
        session
            .lower(&m.material, &[])
            .unwrap_or_else(|d| panic!("{d}\n{}", source(&imported)));
    }
    source(&imported)
}

#[test]
fn a_node_graph_document_compiles_and_warns_of_ignored_inputs() {
    let imported = import_file(&data("graph.mtlx")).unwrap();
    let text = source(&imported);
    assert!(
        text.contains("shader mx_Pattern(base_metalness: float = 0.25)"),
        "{text}"
    );
    assert!(text.contains("material Pattern = mx_Pattern();"), "{text}");
    assert_eq!(imported.warnings.len(), 1, "{:?}", imported.warnings);
    assert!(imported.warnings[0]
        .contains("graph.mtlx:39:5: input `geometry_normal` is accepted but ignored"));
    let mut session = poxel_compiler::Session::new();
    session.add_graph("graph.mtlx", &imported.graph).unwrap();
    session.lower("Pattern", &[]).unwrap();
}

#[test]
fn the_example_scenes_documents_compile() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes/materialx");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "mtlx") {
            compiles(&std::fs::read_to_string(&path).unwrap());
            n += 1;
        }
    }
    // Five OpenPBR examples, the Standard Surface marble, pattern.mtlx.
    assert_eq!(n, 7);
}

#[test]
fn nodes_resolve_by_their_input_types() {
    // color3 × float is ND_multiply_color3FA; the result is a colour times a number.
    let text = compiles(&doc(&material_of(
        r#"  <multiply name="m" type="color3">
    <input name="in1" type="color3" value="0.5, 0.25, 1.0" />
    <input name="in2" type="float" value="2.0" />
  </multiply>
  <open_pbr_surface name="s" type="surfacesshader_typo_is_not_here" />"#,
    )
    .replace("surfacesshader_typo_is_not_here", "surfaceshader")
    .replace(
        "<open_pbr_surface name=\"s\" type=\"surfaceshader\" />",
        "<open_pbr_surface name=\"s\" type=\"surfaceshader\"><input name=\"base_color\" type=\"color3\" nodename=\"m\" /></open_pbr_surface>",
    )));
    assert!(text.contains("(color(0.5, 0.25, 1.0) * 2.0)"), "{text}");
}

#[test]
fn standard_surface_goes_through_upstreams_translation_graph() {
    let text = compiles(&doc(&material_of(
        r#"  <standard_surface name="s" type="surfaceshader">
    <input name="base_color" type="color3" value="0.2, 0.4, 0.8" />
    <input name="metalness" type="float" value="1.0" />
    <input name="coat" type="float" value="0.5" />
  </standard_surface>"#,
    )));
    // The document's values are the shader's parameters; the translation computes the
    // OpenPBR inputs from them.
    assert!(
        text.contains("base_color: color = color(0.2, 0.4, 0.8)"),
        "{text}"
    );
    assert!(text.contains("metalness: float = 1.0"), "{text}");
    assert!(text.contains("open_pbr_surface(base_weight: "), "{text}");
    assert!(text.contains("coat_weight: "), "{text}");
}

#[test]
fn angles_in_radians_are_converted_to_the_definitions_degrees() {
    let text = compiles(&doc(&material_of(
        r#"  <rotate2d name="r" type="vector2">
    <input name="in" type="vector2" value="1.0, 0.0" />
    <input name="amount" type="float" value="1.5707963" unit="radian" unittype="angle" />
  </rotate2d>
  <separate2 name="sep" type="multioutput">
    <input name="in" type="vector2" nodename="r" />
  </separate2>
  <open_pbr_surface name="s" type="surfaceshader">
    <input name="specular_roughness" type="float" nodename="sep" output="outy" />
  </open_pbr_surface>"#,
    )));
    assert!(text.contains("(1.5707963 * 57.29577951308232)"), "{text}");
}

#[test]
fn every_unsupported_node_is_reported_at_once_with_its_place_and_path() {
    let e = import_text(&doc(&material_of(
        r#"  <nodegraph name="NG">
    <geomcolor name="gc" type="color3" />
    <frobnicate name="fx" type="float" />
    <output name="c" type="color3" nodename="gc" />
    <output name="f" type="float" nodename="fx" />
  </nodegraph>
  <open_pbr_surface name="s" type="surfaceshader">
    <input name="base_color" type="color3" nodegraph="NG" output="c" />
    <input name="specular_roughness" type="float" nodegraph="NG" output="f" />
  </open_pbr_surface>"#,
    )))
    .unwrap_err();
    let ImportError::Unsupported { problems } = &e else {
        panic!("{e}");
    };
    assert_eq!(problems.len(), 2, "{e}");
    assert_eq!(problems[0].path, "NG/gc");
    assert_eq!((problems[0].place.line, problems[0].place.column), (4, 5));
    assert!(
        problems[0]
            .message
            .contains("`geomcolor` (ND_geomcolor_color3)"),
        "{e}"
    );
    assert_eq!(problems[1].path, "NG/fx");
    assert!(
        problems[1]
            .message
            .contains("has no definition in the bundled libraries"),
        "{e}"
    );
}

#[test]
fn four_component_values_reach_a_surface_through_explicit_conversions_only() {
    // A color4 converted to the color3 a surface input takes: its first three components.
    let text = compiles(&doc(&material_of(
        r#"  <over name="o" type="color4">
    <input name="fg" type="color4" value="0.5, 0.25, 0.125, 0.5" />
    <input name="bg" type="color4" value="0.1, 0.2, 0.3, 1.0" />
  </over>
  <convert name="c" type="color3">
    <input name="in" type="color4" nodename="o" />
  </convert>
  <open_pbr_surface name="s" type="surfaceshader">
    <input name="base_color" type="color3" nodename="c" />
  </open_pbr_surface>"#,
    )));
    assert!(text.contains("color(0.5, 0.25, 0.125)"), "{text}");
    // Connected directly, a color4 is the wrong type, as in MaterialX.
    let e = import_text(&doc(&material_of(
        r#"  <constant name="k" type="color4">
    <input name="value" type="color4" value="0.5, 0.25, 0.125, 0.5" />
  </constant>
  <open_pbr_surface name="s" type="surfaceshader">
    <input name="base_color" type="color3" nodename="k" />
  </open_pbr_surface>"#,
    )))
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("a color4 is connected where a color3 is expected"),
        "{e}"
    );
    // A color4 value needs four numbers.
    let e = import_text(&doc(&material_of(
        r#"  <constant name="k" type="color4">
    <input name="value" type="color4" value="0.5, 0.25, 0.125" />
  </constant>
  <convert name="c" type="color3">
    <input name="in" type="color4" nodename="k" />
  </convert>
  <open_pbr_surface name="s" type="surfaceshader">
    <input name="base_color" type="color3" nodename="c" />
  </open_pbr_surface>"#,
    )))
    .unwrap_err();
    assert!(
        e.to_string().contains("a color4 needs 4 numbers")
            && e.to_string().contains("test.mtlx:4:5"),
        "{e}"
    );
}

#[test]
fn a_cycle_of_nodes_is_an_error() {
    let e = import_text(&doc(&material_of(
        r#"  <add name="a" type="float"><input name="in1" type="float" nodename="b" /></add>
  <add name="b" type="float"><input name="in1" type="float" nodename="a" /></add>
  <open_pbr_surface name="s" type="surfaceshader">
    <input name="specular_roughness" type="float" nodename="a" />
  </open_pbr_surface>"#,
    )))
    .unwrap_err();
    assert!(e.to_string().contains("depends on itself"), "{e}");
}

#[test]
fn bad_documents_are_errors_with_their_place() {
    let e = import_text(
        "<?xml version=\"1.0\"?>\n<materialx version=\"1.39\">\n  <oops>\n</materialx>\n",
    )
    .unwrap_err();
    assert!(matches!(e, ImportError::Xml { .. }), "{e}");
    assert!(e.to_string().starts_with("test.mtlx:4:"), "{e}");
    let e = import_text("<?xml version=\"1.0\"?>\n<materialx version=\"1.36\" />").unwrap_err();
    assert!(e.to_string().contains("1.36 documents are not read"), "{e}");
    let e = import_text("<?xml version=\"1.0\"?>\n<scene />").unwrap_err();
    assert!(e.to_string().contains("not <materialx>"), "{e}");
    let e = import_text(&doc(&material_of(
        r#"  <open_pbr_surface name="s" type="surfaceshader">
    <input name="base_color" type="color3" value="0.5, nan, 1" />
  </open_pbr_surface>"#,
    )))
    .unwrap_err();
    assert!(
        e.to_string().contains("test.mtlx:4:5") && e.to_string().contains("`nan`"),
        "{e}"
    );
}

#[test]
fn includes_merge_and_cycles_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n);
    std::fs::write(
        p("lib.mtlx"),
        doc(r#"  <open_pbr_surface name="s" type="surfaceshader">
    <input name="base_color" type="color3" value="0.1, 0.2, 0.3" />
  </open_pbr_surface>"#),
    )
    .unwrap();
    std::fs::write(
        p("top.mtlx"),
        doc(
            r#"  <xi:include xmlns:xi="http://www.w3.org/2001/XInclude" href="lib.mtlx" />
  <surfacematerial name="M" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="s" />
  </surfacematerial>"#,
        ),
    )
    .unwrap();
    let imported = import_file(&p("top.mtlx")).unwrap();
    assert_eq!(imported.files.len(), 2);
    assert!(source(&imported).contains("color(0.1, 0.2, 0.3)"));
    std::fs::write(
        p("loop.mtlx"),
        doc(r#"  <xi:include xmlns:xi="http://www.w3.org/2001/XInclude" href="loop.mtlx" />"#),
    )
    .unwrap();
    let e = import_file(&p("loop.mtlx")).unwrap_err();
    assert!(e.to_string().contains("includes itself"), "{e}");
    let e = import_file(Path::new("/dev/null")).unwrap_err();
    assert!(e.to_string().contains("not a regular file"), "{e}");
}

/// A document whose material shows output `ty` of a `category` node with `inputs` (as
/// `<input>` elements): a colour as the base colour, a float as the specular roughness, a
/// vector through `magnitude`.
fn showing(category: &str, ty: &str, inputs: &str) -> String {
    let (shown, extra) = match ty {
        "color3" => ("n", String::new()),
        "float" => ("n", String::new()),
        _ => (
            "m",
            format!(
                "    <magnitude name=\"m\" type=\"float\"><input name=\"in\" type=\"{ty}\" nodename=\"n\" /></magnitude>\n"
            ),
        ),
    };
    let (out_ty, target) = if ty == "color3" {
        ("color3", "base_color")
    } else {
        ("float", "specular_roughness")
    };
    doc(&material_of(&format!(
        r#"  <nodegraph name="NG">
    <{category} name="n" type="{ty}">{inputs}</{category}>
{extra}    <output name="o" type="{out_ty}" nodename="{shown}" />
  </nodegraph>
  <open_pbr_surface name="s" type="surfaceshader">
    <input name="{target}" type="{out_ty}" nodegraph="NG" output="o" />
  </open_pbr_surface>"#
    )))
}

#[test]
fn every_noise_node_poxel_holds_compiles() {
    let mut n = 0;
    for category in ["noise2d", "noise3d", "fractal2d", "fractal3d"] {
        let pivot = if category.starts_with("noise") {
            r#"<input name="pivot" type="float" value="0.5" />"#
        } else {
            r#"<input name="octaves" type="integer" value="5" /><input name="lacunarity" type="float" value="2.1" />"#
        };
        for (ty, amplitude) in [
            ("float", "float\" value=\"0.7"),
            ("vector2", "vector2\" value=\"0.7, 0.3"),
            ("vector3", "vector3\" value=\"0.7, 0.3, 1.0"),
            ("color3", "vector3\" value=\"0.7, 0.3, 1.0"),
            ("vector2", "float\" value=\"0.7"),
            ("vector3", "float\" value=\"0.7"),
            ("color3", "float\" value=\"0.7"),
            ("vector4", "vector4\" value=\"0.7, 0.3, 1.0, 0.5"),
            ("vector4", "float\" value=\"0.7"),
        ] {
            let inputs = format!(r#"<input name="amplitude" type="{amplitude}" />{pivot}"#);
            compiles(&showing(category, ty, &inputs));
            n += 1;
        }
    }
    for category in [
        "cellnoise2d",
        "cellnoise3d",
        "randomfloat",
        "unifiednoise2d",
        "unifiednoise3d",
    ] {
        compiles(&showing(category, "float", ""));
        n += 1;
    }
    for category in ["worleynoise2d", "worleynoise3d"] {
        for ty in ["float", "vector2", "vector3"] {
            let inputs = r#"<input name="jitter" type="float" value="0.8" /><input name="style" type="integer" value="1" />"#;
            compiles(&showing(category, ty, inputs));
            n += 1;
        }
    }
    assert_eq!(n, 47);
}

#[test]
fn noise_nodes_compute_as_materialxs_glsl() {
    // mx_noise2d_float: value * amplitude + pivot, of the texture coordinates by default.
    let text = compiles(&showing(
        "noise2d",
        "float",
        r#"<input name="amplitude" type="float" value="2.0" /><input name="pivot" type="float" value="0.5" />"#,
    ));
    assert!(text.contains("((mx_noise(uv) * 2.0) + 0.5)"), "{text}");
    // mx_noise3d_vector2: value.xy * amplitude + pivot, of the position by default.
    let text = compiles(&showing("noise3d", "vector2", ""));
    assert!(
        text.contains("(((mx_noise3(P)).xy * vec2(1.0, 1.0)) + 0.0)"),
        "{text}"
    );
    // mx_fractal2d_vector2: two float fractals, the second at texcoord + (19, 193); no pivot.
    let text = compiles(&showing("fractal2d", "vector2", ""));
    assert!(
        text.contains("vec2(mx_fractal(mx_M_0, 3, 2.0, 0.5), mx_fractal((mx_M_0 + vec2(19.0, 193.0)), 3, 2.0, 0.5)) * vec2(1.0, 1.0)"),
        "{text}"
    );
    // mx_worleynoise3d_vector3: mx_worley_noise_vec3(position, jitter, style, 0).
    let text = compiles(&showing("worleynoise3d", "vector3", ""));
    assert!(text.contains("mx_worley3(P, 1.0, 0)"), "{text}");
    // mx_noise2d_vector4: vec4(mx_perlin_noise_vec3(texcoord), mx_perlin_noise_float(texcoord
    // + vec2(19, 73))) * amplitude + pivot, the fourth component apart.
    let text = compiles(&showing(
        "noise2d",
        "vector4",
        r#"<input name="amplitude" type="vector4" value="1, 2, 3, 4" />"#,
    ));
    assert!(
        text.contains("((mx_noise3(mx_M_0) * vec3(1.0, 2.0, 3.0)) + mx_M_1)")
            && text.contains("((mx_noise((mx_M_0 + vec2(19.0, 73.0))) * 4.0) + mx_M_1)"),
        "{text}"
    );
}

/// The standard library's coverage: which definitions the importer translates (printed with
/// `--nocapture`), and a floor under their number so coverage cannot shrink unnoticed.
#[test]
fn coverage_of_the_standard_library() {
    use std::collections::BTreeMap;
    let lib = poxel_materialx::Library::standard();
    let mut by_category: BTreeMap<&str, (usize, usize, Vec<String>)> = BTreeMap::new();
    let stdlib: Vec<_> = lib
        .defs()
        .iter()
        .filter(|d| d.name.starts_with("ND_"))
        .collect();
    for def in &stdlib {
        let entry = by_category.entry(def.node.as_str()).or_default();
        entry.1 += 1;
        match poxel_materialx::supports(&def.name) {
            Ok(()) => entry.0 += 1,
            Err(m) => entry.2.push(format!("{}: {m}", def.name)),
        }
    }
    let supported_defs: usize = by_category.values().map(|e| e.0).sum();
    let categories = by_category.values().filter(|e| e.0 > 0).count();
    for (cat, (ok, all, why)) in &by_category {
        println!(
            "{cat}: {ok}/{all}{}",
            why.first().map(|w| format!("  ({w})")).unwrap_or_default()
        );
    }
    println!(
        "{categories} of {} categories, {supported_defs} of {} definitions",
        by_category.len(),
        stdlib.len()
    );
    assert!(categories >= 132, "{categories} categories");
    assert!(supported_defs >= 604, "{supported_defs} definitions");
}

/// Upstream's example documents (all 50 of resources/Materials/Examples, copied without their
/// textures): each imports, and each of its materials compiles at -O0 and -O2 (the renderer's
/// tests compare the pixels) — but the seven poxel refuses, each with the reason it gives.
#[test]
fn upstream_examples_import_and_compile() {
    let refused = [
        ("disney_principled_carpaint.mtlx", "`disney_principled`"),
        ("disney_principled_default.mtlx", "`disney_principled`"),
        ("disney_principled_glass.mtlx", "`disney_principled`"),
        ("disney_principled_gold.mtlx", "`disney_principled`"),
        ("disney_principled_plastic.mtlx", "`disney_principled`"),
        ("simple_hair_default.mtlx", "surface shader `simple_hair`"),
        ("standard_surface_onyx_hextiled.mtlx", "`hextiledimage`"),
    ];
    let dir = data("upstream");
    let (mut imported_names, mut refused_names) = (Vec::new(), Vec::new());
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "mtlx") {
            continue;
        }
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if let Some((_, reason)) = refused.iter().find(|(n, _)| *n == name) {
            let e = import_file(&path).unwrap_err().to_string();
            assert!(e.contains(reason), "{name}: {e}");
            refused_names.push(name);
            continue;
        }
        let imported = import_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut session = poxel_compiler::Session::new();
        session.add_graph("doc.mtlx", &imported.graph).unwrap();
        for m in &imported.materials {
            for level in [poxel_optimizer::Level::O0, poxel_optimizer::Level::O2] {
                let options = poxel_optimizer::Options {
                    level,
                    ..Default::default()
                };
                let (f, lowered) = session.lower_with_stats(&m.material, &[]).unwrap();
                let compiled = poxel_optimizer::compile_lowered(f, &lowered, &options);
                poxel_vm::verify(compiled.program)
                    .unwrap_or_else(|e| panic!("{}: {}: {e}", path.display(), m.name));
            }
        }
        imported_names.push(name);
    }
    assert_eq!(refused_names.len(), refused.len(), "{refused_names:?}");
    assert_eq!(imported_names.len(), 43, "{imported_names:?}");
}
