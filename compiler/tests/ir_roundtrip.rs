//! The IR printer and parser round-trip: `parse(print(f)) == f`, for random functions and for
//! every std shader and material lowered.

use poxel_compiler::ir::{self, Function, Inst, Opcode, Stmt, Storage, Value};
use poxel_compiler::{Session, Type};
use proptest::prelude::*;
use smallvec::SmallVec;

const TYPES: &[Type] = &[
    Type::Float,
    Type::Int,
    Type::Bool,
    Type::Vec2,
    Type::Vec3,
    Type::Color,
    Type::Vec4,
    Type::Light,
];
const OPS: &[Opcode] = &[
    Opcode::Add,
    Opcode::Mul,
    Opcode::Mix,
    Opcode::Neg,
    Opcode::Dot,
    Opcode::Lt,
    Opcode::Not,
    Opcode::Select,
    Opcode::Trace,
    Opcode::LightCount,
    Opcode::Fbm,
    Opcode::Fma,
];
const FLOATS: &[f32] = &[
    0.0,
    -0.0,
    1.0,
    0.1,
    -3.5e-38,
    1e-45,
    f32::MAX,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::NAN,
];

/// A tiny deterministic generator driven by proptest's choice of seed.
struct Gen(u64);
impl Gen {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn random_function(seed: u64) -> Function {
    let mut g = Gen(seed | 1);
    let mut f = Function::new("random");
    for (i, b) in poxel_vm::BUILTIN_FIELDS.iter().enumerate() {
        if g.below(3) == 0 || i == 0 {
            f.field(b.name, Type::of_field(b.ty));
        }
    }
    for i in 0..g.below(3) {
        f.var(&format!("x{i}"), TYPES[g.below(6)]);
    }
    for i in 0..g.below(3) {
        f.texture(&format!("tex \"{i}\"\\.png"));
    }
    for i in 0..g.below(4) {
        f.shader_instance(&format!("shader_{i}"));
    }
    for i in 0..g.below(4) {
        let ty = [
            Type::Float,
            Type::Int,
            Type::Bool,
            Type::Vec2,
            Type::Vec3,
            Type::Color,
        ][g.below(6)];
        let value: Vec<f32> = (0..ty.width())
            .map(|_| FLOATS[g.below(FLOATS.len())])
            .collect();
        // Two instances of one name get unique names (`p0`, `p0.1`).
        f.param(&format!("p{}", i / 2), (i % 2) as u32, ty, &value);
    }
    let mut live: Vec<Value> = Vec::new();
    f.body = block(&mut g, &mut f, &mut live, 0);
    // Random provenance on values (stores get theirs when made).
    for i in 0..f.values.len() {
        f.values[i].shader = origin(&mut g, &f);
    }
    f
}

/// A random shader instance of `f`, or none.
fn origin(g: &mut Gen, f: &Function) -> Option<ir::ShaderId> {
    match g.below(f.shaders.len() + 1) {
        0 => None,
        i => Some(ir::ShaderId(i as u32 - 1)),
    }
}

fn block(g: &mut Gen, f: &mut Function, live: &mut Vec<Value>, depth: usize) -> Vec<Stmt> {
    let mut b = Vec::new();
    let scope = live.len();
    for _ in 0..g.below(12) {
        match g.below(10) {
            0 | 1 => {
                let ty = TYPES[g.below(TYPES.len())];
                let c: SmallVec<[f32; 4]> = (0..ty.width())
                    .map(|_| {
                        let x = FLOATS[g.below(FLOATS.len())];
                        if x.is_nan() {
                            f32::from_bits(0x7fc0_0000 | g.below(1000) as u32)
                        } else {
                            x
                        }
                    })
                    .collect();
                let v = f.add_value(ty, Inst::Const(c));
                b.push(Stmt::Def(v));
                live.push(v);
            }
            2 if !f.params.is_empty() && g.below(3) == 0 => {
                let p = g.below(f.params.len());
                let v = f.add_value(f.params[p].ty, Inst::Param(ir::ParamId(p as u32)));
                b.push(Stmt::Def(v));
                live.push(v);
            }
            2 => {
                let s = if !f.vars.is_empty() && g.below(2) == 0 {
                    Storage::Var(ir::VarId(g.below(f.vars.len()) as u32))
                } else {
                    Storage::Field(ir::FieldId(g.below(f.fields.len()) as u32))
                };
                let v = f.add_value(f.storage_ty(s), Inst::Load(s));
                b.push(Stmt::Def(v));
                live.push(v);
            }
            3 | 4 if !live.is_empty() => {
                let op = OPS[g.below(OPS.len())];
                let n = op.arity();
                let args: SmallVec<[Value; 3]> =
                    (0..n).map(|_| live[g.below(live.len())]).collect();
                let v = f.add_value(TYPES[g.below(TYPES.len())], Inst::Op(op, args));
                b.push(Stmt::Def(v));
                live.push(v);
            }
            5 if !live.is_empty() => {
                let src = live[g.below(live.len())];
                let w = f.ty(src).width();
                let comps: SmallVec<[u8; 4]> =
                    (0..1 + g.below(4)).map(|_| g.below(w) as u8).collect();
                let v = f.add_value(Type::Float, Inst::Swizzle(src, comps));
                b.push(Stmt::Def(v));
                live.push(v);
            }
            6 if !live.is_empty() => {
                let parts: SmallVec<[Value; 4]> = (0..1 + g.below(3))
                    .map(|_| live[g.below(live.len())])
                    .collect();
                let v = f.add_value(Type::Vec3, Inst::Construct(parts));
                b.push(Stmt::Def(v));
                live.push(v);
                if !f.textures.is_empty() {
                    let t = f.add_value(
                        Type::Vec4,
                        Inst::Texture(g.below(f.textures.len()) as u16, v, v),
                    );
                    b.push(Stmt::Def(t));
                    live.push(t);
                }
            }
            7 if !live.is_empty() => {
                let v = live[g.below(live.len())];
                let s = Storage::Field(ir::FieldId(g.below(f.fields.len()) as u32));
                let o = origin(g, f);
                b.push(Stmt::Store(s, v, o));
            }
            8 if depth < 3 && !live.is_empty() => {
                let cond = live[g.below(live.len())];
                let then = block(g, f, live, depth + 1);
                let otherwise = if g.below(2) == 0 {
                    block(g, f, live, depth + 1)
                } else {
                    Vec::new()
                };
                b.push(Stmt::If {
                    cond,
                    then,
                    otherwise,
                });
            }
            9 if depth < 3 && !live.is_empty() => {
                let header = block(g, f, live, depth + 1);
                let cond = live[g.below(live.len())];
                let body = block(g, f, live, depth + 1);
                b.push(Stmt::Loop {
                    max: g.below(100) as u32 + 1,
                    header,
                    cond,
                    body,
                });
            }
            _ => {}
        }
    }
    live.truncate(scope);
    b
}

/// Equality that treats NaN constants by their bits.
fn same(a: &Function, b: &Function) -> bool {
    a.to_string() == b.to_string()
        && a.values.len() == b.values.len()
        && a.values
            .iter()
            .zip(&b.values)
            .all(|(x, y)| match (&x.inst, &y.inst) {
                (Inst::Const(p), Inst::Const(q)) => {
                    p.iter().zip(q).all(|(m, n)| m.to_bits() == n.to_bits())
                }
                _ => x == y,
            })
        && a.body == b.body
        && a.fields == b.fields
        && a.vars == b.vars
        && a.textures == b.textures
        && a.shaders == b.shaders
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]
    #[test]
    fn random_functions_round_trip(seed in any::<u64>()) {
        let f = random_function(seed);
        let text = f.to_string();
        let back = ir::parse(&text).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert!(same(&f, &back), "{text}\n---\n{back}");
        // Loosely typed random IR still compiles without a panic (the verifier judges it).
        let _ = poxel_vm::verify(poxel_compiler::codegen(&f));
        let _ = poxel_vm::verify(poxel_compiler::codegen_plain(&f));
    }

    #[test]
    fn garbage_ir_is_an_error_not_a_crash(text in "[a-z0-9%:=,{} \\n.-]{0,200}") {
        let _ = ir::parse(&text);
    }
}

#[test]
fn lowered_std_shaders_round_trip() {
    let s = Session::new();
    let mut n = 0;
    for (name, params) in s.std_shaders() {
        if params.iter().any(|(_, t)| t == "shader" || t == "string") {
            continue;
        }
        if let Ok(f) = s.lower(&name, &[]) {
            let back = ir::parse(&f.to_string()).unwrap();
            assert!(same(&f, &back), "{name}");
            n += 1;
        }
    }
    assert!(n > 15);
}

#[test]
fn parse_errors_name_the_line() {
    let e = ir::parse("function f {\n  v0: float = frob v1\n}\n").unwrap_err();
    assert_eq!(e.line, 2);
    let e = ir::parse("function f {\n  v0: float = const 1.0\n").unwrap_err();
    assert!(e.message.contains("end of input"), "{e}");
}
