//! Register allocation, copy avoidance and the prologue change no result: every std shader,
//! example and fuzzed program computes the same bits with `codegen` as with `codegen_plain`
//! (every value in its own registers, every load and store a move) and as with
//! `codegen_with_prologue` (what depends only on parameters and constants run once per
//! parameter block), on random field values.

use poxel_compiler::{codegen, codegen_plain, codegen_with_prologue, ir::Function, Session};
use poxel_vm::{Packet, TestHost, Vm};
use proptest::prelude::*;

#[derive(Copy, Clone, Debug)]
enum Codegen {
    Plain,
    Default,
    Prologue,
}

fn outputs(f: &Function, how: Codegen, seed: u64) -> Vec<(String, Vec<u32>)> {
    let p = match how {
        Codegen::Plain => codegen_plain(f),
        Codegen::Default => codegen(f),
        Codegen::Prologue => codegen_with_prologue(f),
    };
    let vp = poxel_vm::verify(p).unwrap_or_else(|e| panic!("{e}\n{f}"));
    let mut packet = Packet::new(&vp, 8).unwrap();
    let mut x = seed | 1;
    for slot in vp.program().fields.iter().filter(|s| s.read) {
        for lane in 0..8 {
            let mut v = [0.0f32; 3];
            for c in v.iter_mut() {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                *c = (x % 2000) as f32 / 1000.0 - 1.0;
            }
            packet.set(slot, lane, &v);
        }
    }
    let mut host = TestHost::two_lights()
        .with_occluder(1.5)
        .with_radiosity([0.1, 0.2, 0.3]);
    Vm::new().run(&vp, &mut packet, &mut host);
    let mut out: Vec<(String, Vec<u32>)> = vp
        .program()
        .fields
        .iter()
        .filter(|s| s.written)
        .map(|s| {
            let bits = (0..8)
                .flat_map(|lane| packet.get(s, lane)[..s.ty.components()].to_vec())
                .map(|v| if v.is_nan() { u32::MAX } else { v.to_bits() })
                .collect();
            (s.name.clone(), bits)
        })
        .collect();
    out.sort();
    out
}

fn check(f: &Function, seed: u64) {
    let plain = outputs(f, Codegen::Plain, seed);
    assert_eq!(outputs(f, Codegen::Default, seed), plain, "{f}");
    assert_eq!(
        outputs(f, Codegen::Prologue, seed),
        plain,
        "with the prologue: {f}"
    );
}

#[test]
fn std_shaders_and_examples_agree() {
    let s = Session::new();
    let mut with_prologue = 0;
    for (name, params) in s.std_shaders() {
        if params.iter().all(|(_, t)| t != "shader" && t != "string") {
            let f = s.lower(&name, &[]).unwrap();
            with_prologue += usize::from(!codegen_with_prologue(&f).prologue.is_empty());
            for seed in 0..4 {
                check(&f, seed);
            }
        }
    }
    assert!(
        with_prologue >= 10,
        "{with_prologue} std shaders have a prologue"
    );
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/compiler");
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "pxl") {
            let mut s = Session::new();
            s.add_file(&p).unwrap();
            for m in s.materials() {
                let f = s.lower(&m, &[]).unwrap();
                check(&f, 7);
            }
        }
    }
}

const PIECES: &[&str] = &[
    "C += kd * 0.5;",
    "C = C * C;",
    "kd = C;",
    "uv = vec2(uv.y, uv.x);",
    "let t = C; C = kd; kd = t;",
    "C.r = C.g + C.b;",
    "N = normalize(N + L);",
    "let k = 1.0; if C.r > 0.0 { k = k + C.g; } C *= k;",
    "C = if kd.r > 0.2 then C + kd else C - kd;",
    "let q = N; N = L; L = q;",
    "P = P + N * 0.5;",
    "C += texture(\"t.png\", uv);",
    "C = color(C.g, C.b, C.r);",
    "opacity = opacity * 0.5 + 0.1;",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]
    #[test]
    fn random_bodies_agree(picks in prop::collection::vec(0..PIECES.len(), 1..8), wrap in 0..4usize, seed in any::<u64>()) {
        let body: Vec<&str> = picks.iter().map(|&i| PIECES[i]).collect();
        let inner = "s()";
        let material = match wrap {
            0 => inner.to_string(),
            1 => format!("shadowed({inner})"),
            2 => format!("while C.r < 2.0 max 3 do {inner}"),
            _ => format!("{inner} >> (if C.g > 0.0 then mirror(0.5) else {inner})"),
        };
        let src = format!("shader s() {{ {} }}\nmaterial m = {material};", body.join(" "));
        let mut s = Session::new();
        s.add_source("x.pxl", &src).unwrap_or_else(|d| panic!("{d}\n{src}"));
        let f = s.lower("m", &[]).unwrap();
        check(&f, seed);
    }
}

#[test]
fn boolean_select_from_hand_written_ir() {
    // The optimizer may produce `sel` on booleans; masks have no `sel` op.
    let text = "function f {\n  field N: vec3\n  field C: color\n  v0: vec3 = load N\n  v1: float = swizzle v0, 0\n  v2: float = swizzle v0, 1\n  v3: float = const 0.0\n  v4: bool = gt v1, v3\n  v5: bool = gt v2, v3\n  v6: bool = lt v1, v2\n  v7: bool = sel v4, v5, v6\n  v8: float = m2f v7\n  v9: color = construct v8, v8, v8\n  store C, v9\n}\n";
    let f = poxel_compiler::ir::parse(text).unwrap();
    let vp = poxel_vm::verify(codegen(&f)).unwrap();
    for (n, want) in [
        ([1.0f32, 2.0, 0.0], 1.0f32),
        ([1.0, -2.0, 0.0], 0.0),
        ([-1.0, 2.0, 0.0], 1.0),
        ([-3.0, -2.0, 0.0], 1.0),
        ([-1.0, -2.0, 0.0], 0.0),
    ] {
        let mut p = Packet::new(&vp, 8).unwrap();
        p.set(vp.program().field("N").unwrap(), 0, &n);
        Vm::new().run(&vp, &mut p, &mut TestHost::default());
        assert_eq!(p.get(vp.program().field("C").unwrap(), 0)[0], want, "{n:?}");
    }
}

#[test]
fn uniform_booleans_and_selects_go_to_the_prologue() {
    // From the parameters alone: a comparison, a boolean constant, a select on masks, a
    // swizzle that is no alias; the code reads the results under an `if` on one of them.
    let text = "function f {\n  field N: vec3\n  field C: color\n  param a: float = 0.25\n  param t: color = 0.5, 0.25, 0.125\n  v0: float = param a\n  v1: color = param t\n  v2: float = const 0.5\n  v3: bool = gt v0, v2\n  v4: bool = const 1.0\n  v5: bool = sel v3, v4, v3\n  v6: float = swizzle v1, 2\n  v7: color = construct v6, v0, v6\n  v8: vec3 = load N\n  v9: float = swizzle v8, 0\n  v10: bool = gt v9, v6\n  v11: bool = and v10, v5\n  if v11 {\n    v12: color = mul v7, v8\n    store C, v12\n  }\n}\n";
    let f = poxel_compiler::ir::parse(text).unwrap_or_else(|e| panic!("{e}"));
    let p = poxel_vm::verify(codegen_with_prologue(&f)).unwrap();
    let mnemonics: Vec<&str> = p
        .program()
        .prologue
        .iter()
        .map(|op| op.mnemonic())
        .collect();
    assert!(
        mnemonics.contains(&"gt") && mnemonics.contains(&"xor"),
        "{mnemonics:?}"
    );
    assert!(!p.program().code.iter().any(|op| op.mnemonic() == "xor"));
    for a in [0.25f32, 0.75] {
        let g = poxel_compiler::ir::parse(
            &text.replace("0.25\n  param t", &format!("{a:?}\n  param t")),
        )
        .unwrap();
        for seed in 0..4 {
            check(&g, seed);
        }
    }
}
