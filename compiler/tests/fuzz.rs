//! No input crashes or hangs the compiler: random bytes, token soup, mutated library sources
//! and deep nesting all give diagnostics or a program that verifies.

use poxel_compiler::{codegen, Session};
use proptest::prelude::*;

/// Compiles `bytes`; if it is accepted, lowers every material and defaulted shader, and the
/// resulting programs must pass the VM verifier.
pub fn compile_everything(bytes: &[u8]) {
    let mut s = Session::new();
    let before: Vec<String> = s.materials();
    match s.add_bytes("fuzz.pxl", bytes) {
        Err(d) => {
            assert!(d.has_errors());
            let text = d.render(false);
            assert!(
                text.contains("fuzz.pxl"),
                "diagnostics name the file: {text}"
            );
        }
        Ok(()) => {
            let mut names: Vec<String> = s
                .materials()
                .into_iter()
                .filter(|m| !before.contains(m))
                .collect();
            for (_, items) in s.user_files() {
                for i in items {
                    if let poxel_compiler::ast::Item::Shader(d) = i {
                        names.push(d.name.name.clone());
                    }
                }
            }
            for m in names {
                if let Ok(f) = s.lower(&m, &[]) {
                    let p = codegen(&f);
                    if let Err(e) = poxel_vm::verify(p) {
                        panic!("codegen produced an invalid program for {m}: {e}\n{f}");
                    }
                }
            }
        }
    }
}

const VOCAB: &[&str] = &[
    "shader",
    "material",
    "field",
    "import",
    "let",
    "if",
    "then",
    "else",
    "while",
    "max",
    "do",
    "each_light",
    "true",
    "false",
    "and",
    "or",
    "not",
    "(",
    ")",
    "{",
    "}",
    ",",
    ";",
    ":",
    ".",
    "=",
    "+=",
    "*=",
    ">>",
    "+",
    "-",
    "*",
    "/",
    "<",
    ">=",
    "==",
    "!",
    "1",
    "2.5",
    "0.0",
    "1e3",
    "16",
    "\"t.png\"",
    "C",
    "kd",
    "N",
    "L",
    "I",
    "P",
    "uv",
    "Cl",
    "x",
    "s",
    "m",
    "a",
    "b",
    "float",
    "color",
    "vec3",
    "vec2",
    "int",
    "bool",
    "shader",
    "string",
    "lambert",
    "phong",
    "shadowed",
    "mirror",
    "glass",
    "lod",
    "texture",
    "visible",
    "dot",
    "normalize",
    "mix",
    "color",
    "noise",
    "fbm",
    "trace",
    "xyz",
    "rgb",
    "\n",
];

fn token_soup() -> impl Strategy<Value = String> {
    prop::collection::vec(prop::sample::select(VOCAB), 0..80).prop_map(|t| t.join(" "))
}

fn library() -> String {
    poxel_compiler::stdlib::FILES
        .iter()
        .map(|(_, t)| *t)
        .collect::<Vec<_>>()
        .join("\n")
        .replace("shader ", "shader u_")
}

#[derive(Debug, Clone)]
enum Edit {
    Delete(usize, usize),
    Insert(usize, &'static str),
    Duplicate(usize, usize),
    Byte(usize, u8),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec(
        prop_oneof![
            (any::<usize>(), 0..40usize).prop_map(|(a, n)| Edit::Delete(a, n)),
            (any::<usize>(), prop::sample::select(VOCAB)).prop_map(|(a, t)| Edit::Insert(a, t)),
            (any::<usize>(), 0..200usize).prop_map(|(a, n)| Edit::Duplicate(a, n)),
            (any::<usize>(), any::<u8>()).prop_map(|(a, b)| Edit::Byte(a, b)),
        ],
        1..6,
    )
}

fn apply(src: &str, edits: &[Edit]) -> Vec<u8> {
    let mut b = src.as_bytes().to_vec();
    for e in edits {
        let len = b.len().max(1);
        match *e {
            Edit::Delete(a, n) => {
                let a = a % len;
                let end = (a + n).min(b.len());
                if a < end {
                    b.drain(a..end);
                }
            }
            Edit::Insert(a, t) => {
                let a = a % (b.len() + 1);
                b.splice(a..a, t.bytes());
            }
            Edit::Duplicate(a, n) => {
                let a = a % len;
                let end = (a + n).min(b.len());
                if a < end {
                    let piece: Vec<u8> = b[a..end].to_vec();
                    b.splice(a..a, piece);
                }
            }
            Edit::Byte(a, x) => {
                if !b.is_empty() {
                    let a = a % b.len();
                    b[a] = x;
                }
            }
        }
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        compile_everything(&bytes);
    }

    #[test]
    fn token_soups(src in token_soup()) {
        compile_everything(src.as_bytes());
    }

    #[test]
    fn mutated_library(e in edits()) {
        compile_everything(&apply(&library(), &e));
    }

    #[test]
    fn mutated_examples(e in edits(), which in 0..4usize) {
        let examples = [
            "material m = shadowed(lambert() >> phong(exponent: 20.0)) >> mirror(0.1);",
            "shader c(scale: float = 8.0, a: color = color(0.9), b: color = color(0.1)) {\n let s = floor(uv.x * scale) + floor(uv.y * scale);\n kd = mix(a, b, mod(s, 2.0));\n}\nmaterial w = tile_uv(4.0) >> c() >> shadowed(cook_torrance());",
            "field wet: float = 0.5;\nshader s() { let k = 1.0; if wet > 0.2 { k = 2.0; } C += kd * k; }\nmaterial m = while length(C) < 1.0 max 4 do s() >> lod(mirror(), glass(), 3.0);",
            "material m = mtl_material(kd: color(0.5), ks: color(0.1), ns: 20.0, ni: 1.5, d: 1.0, ke: color(0.0)) >> mtl_texture(\"a.png\") >> normal_map(\"n.png\") >> mtl_illum(4);",
        ];
        compile_everything(&apply(examples[which], &e));
    }
}

#[test]
fn deep_nesting_is_an_error_not_a_crash() {
    for open in [
        "(",
        "-",
        "!",
        "if true then ",
        "f(",
        "{",
        "each_light(",
        "x.",
        "a + ",
    ] {
        let deep = open.repeat(20_000);
        compile_everything(format!("shader s() {{ C = {deep}1.0; }}").as_bytes());
        compile_everything(format!("material m = {deep}lambert();").as_bytes());
    }
    let long_sum = vec!["1.0"; 50_000].join(" + ");
    compile_everything(format!("shader s() {{ C = color({long_sum}); }}").as_bytes());
    let chain = vec!["lambert()"; 5_000].join(" >> ");
    compile_everything(format!("material m = {chain};").as_bytes());
}

#[test]
fn a_long_flat_sequence_is_not_nesting() {
    // 250 shaders in a row nest no deeper than one: accepted, lowered and verified.
    let chain = vec!["lambert()"; 250].join(" >> ");
    let mut s = Session::new();
    s.add_source("chain.pxl", &format!("material m = unshadowed({chain});"))
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    let f = s.lower("m", &[]).unwrap();
    poxel_vm::verify(codegen(&f)).unwrap();
    // 100 000 in a row: parsing, checking and lowering walk the sequence without recursing
    // per element (a test thread has 2 MiB of stack). Lowering may refuse a program that
    // large, with a diagnostic.
    let chain = vec!["emission()"; 100_000].join(" >> ");
    let mut s = Session::new();
    s.add_source("long.pxl", &format!("material m = {chain};"))
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    if let Ok(f) = s.lower("m", &[]) {
        poxel_vm::verify(codegen(&f)).unwrap();
    }
    let mut s = Session::new();
    s.add_material_expr("m", &chain, poxel_compiler::ExprOrigin::Standalone)
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
}

#[test]
fn sequences_nested_too_deep_are_refused_cleanly() {
    // Each `(… >> …)` is a level of nesting: 20 000 of them are an error, not a crash.
    let n = 20_000;
    let deep = format!(
        "material m = {}lambert(){};",
        "(lambert() >> ".repeat(n),
        ")".repeat(n)
    );
    let mut s = Session::new();
    let d = s.add_source("deep.pxl", &deep).unwrap_err();
    assert!(
        d.render(false).contains("nesting too deep"),
        "{}",
        d.render(false)
    );
    // Just under the limit, the nested sequences lower.
    let n = 60;
    let deep = format!(
        "material m = {}lambert(){};",
        "(lambert() >> ".repeat(n),
        ")".repeat(n)
    );
    let mut s = Session::new();
    s.add_source("deep.pxl", &deep)
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    poxel_vm::verify(codegen(&s.lower("m", &[]).unwrap())).unwrap();
}

#[test]
fn huge_literals_and_truncations() {
    compile_everything(b"shader s() { C = color(1e39); }");
    compile_everything(b"shader s() { C = color(99999999999999999999999999999); }");
    compile_everything(format!("shader s() {{ C = color({}); }}", "9".repeat(10_000)).as_bytes());
    let src = "material m = shadowed(lambert() >> phong(exponent: 20.0)) >> mirror(0.1);";
    for n in 0..src.len() {
        compile_everything(&src.as_bytes()[..n]);
    }
}

#[test]
fn the_deepest_accepted_nesting_compiles_in_a_test_thread() {
    // Just under the parser's limit: lowering and codegen recurse as deep without overflow
    // (test threads have 2 MiB of stack).
    for (open, close) in [
        ("(", ")"),
        ("-(", ")"),
        ("abs(", ")"),
        ("(1.0 + ", ")"),
        ("(if C.r > 0.5 then ", " else 0.0)"),
    ] {
        let n = 60;
        let src = format!(
            "shader s() {{ C = color({}1.0{}); }}",
            open.repeat(n),
            close.repeat(n)
        );
        let mut s = Session::new();
        s.add_source("deep.pxl", &src)
            .unwrap_or_else(|d| panic!("{}", d.render(false)));
        let f = s.lower("s", &[]).unwrap();
        poxel_vm::verify(codegen(&f)).unwrap();
    }
    // Shaders calling shaders, 60 deep.
    let mut src = String::from("shader s0() { C += kd; }\n");
    for i in 1..60 {
        src.push_str(&format!(
            "shader s{i}() = s{}() >> if C.r > 1.0 then s{}();\n",
            i - 1,
            i - 1
        ));
    }
    src.push_str("material m = s59();\n");
    let mut s = Session::new();
    s.add_source("calls.pxl", &src)
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    // Each level inlines the one below twice: 2^59 copies. Lowering stops at its size limit.
    let d = s.lower("m", &[]).unwrap_err();
    assert!(
        d.render(false).contains("too large after inlining"),
        "{}",
        d.render(false)
    );
}
