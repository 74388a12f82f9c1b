//! The builder API produces the same IR as the equivalent source.

use poxel_compiler::builder::{
    call, call_args, field, float, if_then, string, while_max, Arg, Graph, ShaderBuilder,
};
use poxel_compiler::{Session, Type};

fn lower(setup: impl FnOnce(&mut Session), name: &str) -> String {
    let mut s = Session::new();
    setup(&mut s);
    s.lower(name, &[])
        .unwrap_or_else(|d| panic!("{}", d.render(false)))
        .to_string()
}

#[test]
fn built_graph_lowers_to_the_same_ir_as_source() {
    let src = "shader tint(k: color = color(1.0, 0.5, 0.25), s: float = 2.0) {\n    let g = k * s;\n    C *= g;\n}\n\
               material m = tile_uv(4.0) >> texture_map(\"wood.png\") >> shadowed(phong(exponent: 40.0)) >> (if length(P - eye) < 3.0 then mirror(0.1) else tint()) >> (while C.r < 1.0 max 4 do tint(s: 1.5));";
    let from_source = lower(|s| s.add_source("x.pxl", src).unwrap(), "m");

    let mut g = Graph::new();
    g.shader(
        ShaderBuilder::new("tint")
            .param(
                "k",
                Type::Color,
                Some(call("color", [float(1.0), float(0.5), float(0.25)])),
            )
            .param("s", Type::Float, Some(float(2.0)))
            .let_("g", field("k") * field("s"))
            .mul_assign("C", field("g")),
    );
    let m = call("tile_uv", [float(4.0)])
        .then(call("texture_map", [string("wood.png")]))
        .then(call(
            "shadowed",
            [call_args(
                "phong",
                vec![Arg::named("exponent", float(40.0))],
            )],
        ))
        .then(if_then(
            call("length", [field("P") - field("eye")]).lt(float(3.0)),
            call("mirror", [float(0.1)]),
            Some(call("tint", [])),
        ))
        .then(while_max(
            field("C").swizzle("r").lt(float(1.0)),
            4,
            call_args("tint", vec![Arg::named("s", float(1.5))]),
        ));
    g.material("m", m);
    let from_graph = lower(|s| s.add_graph("graph", &g).unwrap(), "m");
    assert_eq!(from_source, from_graph);
}

#[test]
fn builder_errors_are_diagnostics() {
    let mut g = Graph::new();
    g.material("m", call("lamber", []));
    let mut s = Session::new();
    let d = s.add_graph("graph", &g).unwrap_err();
    assert!(
        d.render(false).contains("did you mean `lambert`?"),
        "{}",
        d.render(false)
    );
}
