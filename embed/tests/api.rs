//! The compile-to-run API: what it gives for good input and the error it gives for bad input.

use poxel_embed::testing::TestHost;
use poxel_embed::{EmbedError, Level, Request, Session, Value, Vm};

fn session() -> Session {
    let mut s = Session::new();
    s.add_source(
        "scene.pxl",
        "material plastic = checker(4.0) >> shadowed(lambert());\nmaterial glow = emission();\n",
    )
    .unwrap();
    s
}

#[test]
fn source_with_errors_gives_the_diagnostics_with_file_line_and_column() {
    let mut s = Session::new();
    let e = s
        .add_source("broken.pxl", "material m = lambert(;\n")
        .unwrap_err();
    let EmbedError::Source(text) = e else {
        panic!("{e:?}")
    };
    assert!(text.contains("broken.pxl:1:"), "{text}");
}

#[test]
fn a_source_shadowing_a_std_shader_compiles_with_a_warning() {
    let mut s = session();
    assert_eq!(s.warnings(), "");
    // Compiled by name before and after a source shadows it: the std `wood`, then the user's
    // (not the cached std one).
    let std_wood = s.compile("wood", &Request::new(Level::O0)).unwrap();
    s.add_source("wood.pxl", "shader wood() { kd = color(0.25); }")
        .unwrap();
    let user_wood = s.compile("wood", &Request::new(Level::O0)).unwrap();
    assert_ne!(
        std_wood.program().program().code.len(),
        user_wood.program().program().code.len()
    );
    s.add_source(
        "mine.pxl",
        "shader shadowed(lit: shader) = each_light(lit);\nmaterial m = shadowed(lambert());\n",
    )
    .unwrap();
    let w = s.warnings();
    assert!(w.contains("shader `wood` shadows"), "{w}");
    assert!(
        w.contains("shader `shadowed` shadows the standard library's `shadowed` (mine.pxl:1:8)"),
        "{w}"
    );
    // The user's, without shadow rays; `plastic`, added before, keeps the std one.
    let m = s.compile("m", &Request::new(Level::O0)).unwrap();
    let plastic = s.compile("plastic", &Request::new(Level::O0)).unwrap();
    assert!(!m.services().names().contains(&"visible"));
    assert!(plastic.services().names().contains(&"visible"));
}

#[test]
fn unknown_materials_and_parameters_are_compile_errors() {
    let mut s = session();
    let e = s.compile("nope", &Request::new(Level::O0)).unwrap_err();
    assert!(
        matches!(&e, EmbedError::Compile(t) if t.contains("nope")),
        "{e:?}"
    );
    let r = Request::new(Level::O2).param("no_such", Value::Float(1.0));
    let e = s.compile("plastic", &r).unwrap_err();
    assert!(
        matches!(&e, EmbedError::Compile(t) if t.contains("no_such")),
        "{e:?}"
    );
    let r = Request::new(Level::O2).param("scale", Value::Bool(true));
    assert!(matches!(
        s.compile("plastic", &r),
        Err(EmbedError::Compile(_))
    ));
}

#[test]
fn a_shader_tells_its_fields_parameters_and_services() {
    let mut s = session();
    let r = Request::new(Level::O2).param("scale", Value::Float(2.0));
    let shader = s.compile("plastic", &r).unwrap();
    assert_eq!(shader.params(), &[("scale".to_string(), Value::Float(2.0))]);
    for name in ["P", "N", "uv"] {
        assert!(shader.field(name).unwrap().read, "{name}");
    }
    assert!(shader.field("C").unwrap().written);
    let names = shader.services().names();
    assert!(
        names.contains(&"visible") && names.contains(&"lights"),
        "{names:?}"
    );
    // Asked again, the same shader: its packets run on either handle.
    let again = s.compile("plastic", &r).unwrap();
    let mut packet = again.packet(8).unwrap();
    shader
        .run(&mut Vm::new(), &mut packet, &mut TestHost::default())
        .unwrap();
}

#[test]
fn bad_packet_arguments_are_errors_not_panics() {
    let mut s = session();
    let plastic = s.compile("plastic", &Request::new(Level::O1)).unwrap();
    let glow = s.compile("glow", &Request::new(Level::O1)).unwrap();
    assert!(matches!(plastic.packet(12), Err(EmbedError::Packet(_))));
    let mut packet = plastic.packet(8).unwrap();
    assert!(matches!(
        packet.set("N", 8, &[0.0, 1.0, 0.0]),
        Err(EmbedError::Lane { lane: 8, width: 8 })
    ));
    assert!(matches!(
        packet.set("N", 0, &[0.0, 1.0]),
        Err(EmbedError::Components {
            expected: 3,
            given: 2,
            ..
        })
    ));
    assert!(matches!(packet.get("nope", 0), Err(EmbedError::NoField(_))));
    assert!(matches!(
        packet.set_lanes("N", 3, &[0.0; 8]),
        Err(EmbedError::Component { component: 3, .. })
    ));
    assert!(matches!(
        packet.set_lanes("N", 0, &[0.0; 9]),
        Err(EmbedError::Lane { .. })
    ));
    assert!(matches!(packet.set_len(9), Err(EmbedError::Packet(_))));
    let e = glow
        .run(&mut Vm::new(), &mut packet, &mut TestHost::default())
        .unwrap_err();
    assert!(matches!(e, EmbedError::WrongShader { .. }), "{e:?}");
}

#[test]
fn lanes_and_single_values_agree() {
    let mut s = session();
    let shader = s.compile("plastic", &Request::new(Level::O2)).unwrap();
    let mut a = shader.packet(16).unwrap();
    let mut b = shader.packet(16).unwrap();
    let xs: Vec<f32> = (0..16).map(|i| i as f32 / 16.0).collect();
    for (c, name) in [(0, "uv"), (1, "uv")] {
        a.set_lanes(name, c, &xs).unwrap();
    }
    for (lane, &x) in xs.iter().enumerate() {
        b.set("uv", lane, &[x, x]).unwrap();
    }
    for p in [&mut a, &mut b] {
        for lane in 0..16 {
            p.set("N", lane, &[0.0, 1.0, 0.0]).unwrap();
            p.set("P", lane, &[0.0, 0.0, 0.0]).unwrap();
        }
        shader
            .run(&mut Vm::new(), p, &mut TestHost::two_lights())
            .unwrap();
    }
    let mut red = [0.0f32; 16];
    a.get_lanes("C", 0, &mut red).unwrap();
    for (lane, r) in red.iter().enumerate() {
        assert_eq!(r.to_bits(), b.get("C", lane).unwrap()[0].to_bits());
    }
}

#[test]
fn the_version_is_the_crates() {
    assert_eq!(poxel_embed::version(), env!("CARGO_PKG_VERSION"));
    let (major, minor, patch) = poxel_embed::version_parts();
    assert_eq!(format!("{major}.{minor}.{patch}"), poxel_embed::version());
    assert_eq!(
        poxel_embed::version_number(),
        (major << 16) | (minor << 8) | patch
    );
}

#[test]
fn the_error_budget_reaches_the_o3_optimizer_and_bad_budgets_are_refused() {
    let mut s = Session::new();
    s.add_source("m.pxl", "material m = marble() >> constant();\n")
        .unwrap();
    let code = |s: &mut Session, request: &Request| {
        let shader = s.compile("m", request).unwrap();
        shader.program().program().code.clone()
    };
    // Budget 0 approximates nothing; the largest takes fast math and fewer fbm octaves.
    let exact = code(&mut s, &Request::new(Level::O3).error_budget(0.0));
    let loose = code(&mut s, &Request::new(Level::O3).error_budget(1.0));
    let default = code(&mut s, &Request::new(Level::O3));
    assert_ne!(exact, loose);
    // The session's budget is the default of requests that give none.
    assert_eq!(s.error_budget(), poxel_embed::DEFAULT_ERROR_BUDGET);
    s.set_error_budget(1.0).unwrap();
    assert_eq!(code(&mut s, &Request::new(Level::O3)), loose);
    assert_eq!(
        code(&mut s, &Request::new(Level::O3).error_budget(1e-5)),
        default
    );
    // Below -O3 it is not used: one shader whatever the budget.
    let a = s
        .compile("m", &Request::new(Level::O2).error_budget(0.0))
        .unwrap();
    let b = s
        .compile("m", &Request::new(Level::O2).error_budget(0.5))
        .unwrap();
    assert_eq!(a.program().program().code, b.program().program().code);
    for bad in [f32::NAN, -1e-3, 1.5, f32::INFINITY] {
        let e = s
            .compile("m", &Request::new(Level::O3).error_budget(bad))
            .unwrap_err();
        assert!(
            matches!(e, EmbedError::ErrorBudget(b) if b.to_bits() == bad.to_bits()),
            "{bad}: {e}"
        );
        assert!(s.set_error_budget(bad).is_err(), "{bad}");
    }
    assert_eq!(
        s.error_budget(),
        1.0,
        "a refused budget leaves the session's"
    );
}
