//! The `Session` API the renderer calls (documented on `poxel_compiler::Session`): files and
//! imports, materials, overrides.

use poxel_compiler::{Session, Value};

#[test]
fn materials_and_shaders_are_listed() {
    let mut s = Session::new();
    assert!(s.has_shader("lambert") && s.has_shader("mtl_illum") && !s.has_shader("nope"));
    assert!(s.materials().is_empty());
    s.add_source("a.pxl", "shader glow(k: float = 1.0) { C += emission * k; }\nmaterial m1 = glow();\nmaterial m2 = glow(2.0) >> lambert();").unwrap();
    assert_eq!(s.materials(), vec!["m1".to_string(), "m2".to_string()]);
    assert!(s.has_shader("glow"));
    // A failed addition leaves the session as it was.
    assert!(s
        .add_source("b.pxl", "material m3 = glow(); material m4 = nope();")
        .is_err());
    assert_eq!(s.materials().len(), 2);
    assert!(s.lower("m1", &[]).is_ok());
    // A shader with defaulted parameters lowers on its own.
    assert!(s.lower("glow", &[]).is_ok());
    let d = s.lower("shadowed", &[]).unwrap_err();
    assert!(
        d.render(false).contains("parameter `lit` has no default"),
        "{}",
        d.render(false)
    );
}

#[test]
fn imports_resolve_relative_to_the_importing_file() {
    let dir = std::env::temp_dir().join(format!("poxel-import-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("lib")).unwrap();
    std::fs::write(
        dir.join("lib/tint.pxl"),
        "shader tint(c: color = color(1.0, 0.5, 0.0)) { C *= c; }\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("lib/again.pxl"),
        "import \"tint.pxl\";\nshader twice() = tint() >> tint();\n",
    )
    .unwrap();
    std::fs::write(dir.join("scene.pxl"), "import \"lib/tint.pxl\";\nimport \"lib/again.pxl\";\nmaterial m = emission() >> twice();\n").unwrap();
    let mut s = Session::new();
    s.add_file(&dir.join("scene.pxl"))
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    let f = s.lower("m", &[]).unwrap();
    assert!(f.to_string().contains("field emission"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn overrides_are_checked() {
    let mut s = Session::new();
    s.add_source(
        "a.pxl",
        "material m = mtl_material(kd: color(0.5)) >> mtl_illum(2);",
    )
    .unwrap();
    // Vec3 for a color, Int for an int: fine.
    assert!(s
        .lower(
            "m",
            &[
                ("kd".into(), Value::Vec3([1.0, 0.0, 0.0])),
                ("illum".into(), Value::Int(1))
            ]
        )
        .is_ok());
    // Float for int: an error.
    let d = s
        .lower("m", &[("illum".into(), Value::Float(1.0))])
        .unwrap_err();
    assert!(
        d.render(false).contains("expected `int`, found `float`"),
        "{}",
        d.render(false)
    );
    // Unknown parameter.
    let d = s
        .lower("m", &[("shininess".into(), Value::Float(1.0))])
        .unwrap_err();
    assert!(
        d.render(false)
            .contains("no top-level parameter `shininess`"),
        "{}",
        d.render(false)
    );
    // Unknown material.
    let d = s.lower("mm", &[]).unwrap_err();
    assert!(
        d.render(false)
            .contains("no material or shader named `mm` (did you mean `m`?)"),
        "{}",
        d.render(false)
    );
}

#[test]
fn an_override_changes_the_parameter_block_not_the_program() {
    let mut s = Session::new();
    s.add_source("a.pxl", "material m = mtl_material() >> mtl_illum(2);")
        .unwrap();
    let a = s.lower("m", &[]).unwrap();
    let b = s.lower("m", &[("illum".into(), Value::Int(4))]).unwrap();
    let pa = poxel_compiler::codegen(&a);
    let pb = poxel_compiler::codegen(&b);
    // The generic program keeps every illumination model: `illum` is read at run time.
    assert_eq!(pa.code, pb.code);
    assert!(pa.services().contains(poxel_vm::Services::TRACE));
    assert_eq!(pa.param("illum").unwrap().value, [2.0]);
    assert_eq!(pb.param("illum").unwrap().value, [4.0]);
    // Every numeric top-level parameter is in the block, with its default where not given.
    assert_eq!(pa.param("ns").unwrap().value, [10.0]);
    assert_eq!(pa.param("kd").unwrap().value, [0.8; 3]);
}

#[test]
fn missing_texture_files_are_reported_at_lowering_when_asked() {
    let dir = std::env::temp_dir().join(format!("poxel-tex-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("wood.png"), b"not really a png").unwrap();
    let scene = dir.join("scene.pxl");
    std::fs::write(&scene, "material ok = texture_map(\"wood.png\");\nmaterial bad = texture_map(\"nope.png\") >> bump(\"wood.png\");\n").unwrap();
    let mut s = Session::new();
    s.add_file(&scene).unwrap();
    // Off by default: names are not looked up.
    assert!(s.lower("bad", &[]).is_ok());
    s.set_check_textures(true);
    assert!(s.lower("ok", &[]).is_ok());
    let d = s.lower("bad", &[]).unwrap_err();
    let text = d.render(false);
    assert!(
        text.contains("nope.png` not found") && text.contains("scene.pxl:2:28"),
        "{text}"
    );
    assert_eq!(d.len(), 1);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_deeply_shared_constant_default_becomes_a_parameter_quickly() {
    // `color(x)` repeats x three times: nested 40 deep, a walk without memory would take 3^40
    // steps; the value is folded once per node (and beyond the depth limit left a constant).
    let mut e = "0.5".to_string();
    for _ in 0..40 {
        e = format!("color({e}).x");
    }
    let mut s = Session::new();
    s.add_source(
        "a.pxl",
        &format!("shader f(k: float = {e}, j: float = color(0.25).y) {{ C = kd * k * j; }}\nmaterial m = f();"),
    )
    .unwrap();
    let f = s.lower("m", &[]).unwrap();
    // `j` is shallow: a run-time parameter with its folded value.
    let j = f
        .params
        .iter()
        .find(|p| p.name == "j")
        .expect("j is a parameter");
    assert_eq!(j.value.as_slice(), &[0.25]);
}

/// Whether the IR of material `m` casts shadow rays.
fn casts_shadows(s: &Session, m: &str) -> bool {
    let ir = s.lower(m, &[]).unwrap().to_string();
    ir.contains("visible")
}

#[test]
fn a_user_shader_shadows_the_std_one_of_its_name_with_a_warning() {
    let mut s = Session::new();
    assert!(s.warnings().is_empty());
    s.add_source("early.pxl", "material before = shadowed(lambert());")
        .unwrap();
    // `shadowed` without the shadow test.
    s.add_source(
        "a.pxl",
        "shader shadowed(lit: shader) = each_light(lit);\nmaterial mine = shadowed(lambert());\n",
    )
    .unwrap_or_else(|d| panic!("{}", d.render(false)));
    s.add_source(
        "b.pxl",
        "material later = shadowed(lambert());\nmaterial lib = mtl_illum(1);",
    )
    .unwrap();
    // The user's definition in its file and later files; the std one in the library
    // (`mtl_illum(1)` is `shadowed(lambert())` in std) and in the file added before.
    assert!(!casts_shadows(&s, "mine"));
    assert!(!casts_shadows(&s, "later"));
    assert!(casts_shadows(&s, "lib"));
    assert!(casts_shadows(&s, "before"));
    // Asked for by name, a shader is the latest definition.
    assert!(!s
        .lower("shadowed", &[])
        .is_ok_and(|f| f.to_string().contains("visible")));
    let w = s.warnings();
    assert!(!w.has_errors());
    assert_eq!(w.len(), 1);
    let text = w.render(false);
    assert!(
        text.contains(
            "Warning: shader `shadowed` shadows the standard library's `shadowed` (a.pxl:1:8)"
        ) && text.contains("<std>/lighting.pxl"),
        "{text}"
    );
}

#[test]
fn a_second_user_definition_of_a_std_name_is_still_an_error() {
    let mut s = Session::new();
    s.add_source("a.pxl", "shader wood() { C = kd; }").unwrap();
    let d = s
        .add_source("b.pxl", "shader wood() { C = ks; }")
        .unwrap_err()
        .render(false);
    assert!(
        d.contains("shader `wood` is defined twice (b.pxl:1:8)"),
        "{d}"
    );
    // Within one file too, and the failed file leaves no warning behind.
    let mut s = Session::new();
    let d = s
        .add_source(
            "a.pxl",
            "shader wood() { C = kd; }\nshader wood() { C = ks; }",
        )
        .unwrap_err()
        .render(false);
    assert!(
        d.contains("shader `wood` is defined twice (a.pxl:2:8)"),
        "{d}"
    );
    assert!(s.warnings().is_empty());
    // The standard library's own definitions are still one per name.
    assert!(Session::new()
        .add_source("c.pxl", "material m = wood();")
        .is_ok());
}

#[test]
fn a_user_field_shadows_the_std_field_as_another_variable() {
    let mut s = Session::new();
    // std `brdf` is a colour `cook_torrance` writes; the user's is a float of its own.
    s.add_source(
        "a.pxl",
        "field brdf: float = 0.25;\nshader mine() { C = color(brdf); }\nmaterial m = cook_torrance() >> mine();\n",
    )
    .unwrap_or_else(|d| panic!("{}", d.render(false)));
    let ir = s.lower("m", &[]).unwrap().to_string();
    assert!(
        ir.contains(" brdf: float") && ir.contains(" brdf: color"),
        "{ir}"
    );
    let text = s.warnings().render(false);
    assert!(
        text.contains("field `brdf` shadows the standard library's `brdf` (a.pxl:1:7)"),
        "{text}"
    );
}
