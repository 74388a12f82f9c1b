//! Differential property tests: random well-typed IR functions (arithmetic, vectors, masks,
//! selects, `if`s, bounded loops, repeated and dead stores) run on the VM over random poxels
//! with NaN, ±Inf, ±0, denormals and 1e±38; O1 and O2 must give the bits of O0, and O3 must
//! stay within its error budget on well-conditioned programs.

mod common;

use poxel_compiler::ir::{FieldId, Function, Inst, Opcode, Stmt, Storage, Value, VarId};
use poxel_compiler::types::Type;
use poxel_optimizer::{optimize_verified, Facts, Level, Options};
use poxel_vm::Kind;
use proptest::prelude::*;
use smallvec::smallvec;

/// One step of program construction; `kind` picks what, the others pick operands.
type Gene = (u8, u8, u8, u8);

struct Builder {
    f: Function,
    floats: Vec<Value>,
    vecs: Vec<Value>,
    bools: Vec<Value>,
    outputs: [FieldId; 3],
    var: VarId,
    counter: VarId,
}

const F_BIN: &[Opcode] = &[
    Opcode::Add,
    Opcode::Sub,
    Opcode::Mul,
    Opcode::Div,
    Opcode::Min,
    Opcode::Max,
    Opcode::Mod,
    Opcode::Pow,
    Opcode::Atan2,
    Opcode::Step,
];
const F_UN: &[Opcode] = &[
    Opcode::Neg,
    Opcode::Abs,
    Opcode::Sign,
    Opcode::Floor,
    Opcode::Ceil,
    Opcode::Fract,
    Opcode::Sqrt,
    Opcode::Sin,
    Opcode::Cos,
    Opcode::Tan,
    Opcode::Asin,
    Opcode::Acos,
    Opcode::Atan,
    Opcode::Exp,
    Opcode::Exp2,
    Opcode::Log,
];
const F_TERN: &[Opcode] = &[Opcode::Mad, Opcode::Mix, Opcode::Clamp, Opcode::Smoothstep];
const CMP: &[Opcode] = &[
    Opcode::Lt,
    Opcode::Le,
    Opcode::Gt,
    Opcode::Ge,
    Opcode::Eq,
    Opcode::Ne,
];
const CONSTS: &[f32] = &[
    0.0,
    -0.0,
    1.0,
    -1.0,
    2.0,
    0.5,
    3.0,
    f32::INFINITY,
    f32::NAN,
    1e-40,
];

impl Builder {
    fn new() -> Builder {
        let mut f = Function::new("random");
        let mut b = Builder {
            floats: Vec::new(),
            vecs: Vec::new(),
            bools: Vec::new(),
            outputs: [FieldId(0); 3],
            var: VarId(0),
            counter: VarId(0),
            f: Function::new("x"),
        };
        for (i, ty) in [Type::Float, Type::Float, Type::Vec3, Type::Vec3, Type::Bool]
            .into_iter()
            .enumerate()
        {
            let id = f.field(&format!("in{i}"), ty);
            let v = f.add_value(ty, Inst::Load(Storage::Field(id)));
            f.body.push(Stmt::Def(v));
            match ty {
                Type::Float => b.floats.push(v),
                Type::Vec3 => b.vecs.push(v),
                _ => b.bools.push(v),
            }
        }
        b.outputs = [
            f.field("out0", Type::Float),
            f.field("out1", Type::Color),
            f.field("out2", Type::Float),
        ];
        b.var = f.var("acc", Type::Float);
        b.counter = f.var("i", Type::Int);
        b.f = f;
        b
    }

    fn def(&mut self, ty: Type, inst: Inst) -> Value {
        let v = self.f.add_value(ty, inst);
        self.f.body.push(Stmt::Def(v));
        match ty {
            Type::Float | Type::Int => self.floats.push(v),
            Type::Vec3 | Type::Color => self.vecs.push(v),
            Type::Bool => self.bools.push(v),
            _ => {}
        }
        v
    }

    fn konst(&mut self, ty: Type, x: f32) -> Value {
        let n = ty.width();
        self.def(ty, Inst::Const((0..n).map(|_| x).collect()))
    }

    fn pick(pool: &[Value], i: u8) -> Value {
        pool[pool.len() - 1 - (i as usize % pool.len())]
    }

    fn op(&mut self, ty: Type, op: Opcode, args: &[Value]) -> Value {
        self.def(ty, Inst::Op(op, args.iter().copied().collect()))
    }

    /// A float or (if `vec`) a vec3 operand, sometimes a constant.
    fn float(&mut self, i: u8) -> Value {
        if i % 7 == 6 {
            self.konst(Type::Float, CONSTS[(i as usize / 7) % CONSTS.len()])
        } else {
            Self::pick(&self.floats, i)
        }
    }

    fn gene(&mut self, (kind, i, j, k): Gene, exact: bool) {
        let fv = |b: &mut Builder, x: u8| b.float(x);
        match kind % 12 {
            0 => {
                let op = F_BIN[k as usize % F_BIN.len()];
                let (a, b2) = (fv(self, i), fv(self, j));
                self.op(Type::Float, op, &[a, b2]);
            }
            1 => {
                let op = F_BIN[k as usize % F_BIN.len()];
                let a = Self::pick(&self.vecs, i);
                let b2 = if j % 2 == 0 {
                    Self::pick(&self.vecs, j / 2)
                } else {
                    fv(self, j / 2)
                };
                self.op(Type::Vec3, op, &[a, b2]);
            }
            2 => {
                let op = F_UN[k as usize % F_UN.len()];
                let a = fv(self, i);
                self.op(Type::Float, op, &[a]);
            }
            3 => {
                let op = F_TERN[k as usize % F_TERN.len()];
                let (a, b2, c) = (fv(self, i), fv(self, j), fv(self, k / 4));
                self.op(Type::Float, op, &[a, b2, c]);
            }
            4 => {
                let (a, b2) = (Self::pick(&self.vecs, i), Self::pick(&self.vecs, j));
                match k % 9 {
                    0 => self.op(Type::Float, Opcode::Dot, &[a, b2]),
                    1 => self.op(Type::Float, Opcode::Length, &[a]),
                    2 => self.op(Type::Vec3, Opcode::Normalize, &[a]),
                    3 => self.op(Type::Vec3, Opcode::Cross, &[a, b2]),
                    4 => self.op(Type::Vec3, Opcode::Reflect, &[a, b2]),
                    5 => self.def(Type::Float, Inst::Swizzle(a, smallvec![j % 3])),
                    // MaterialX's noises of a 3-D position (float operands: octaves and
                    // lacunarity, jitter and style, …).
                    7 => {
                        let (x, y, z) = (fv(self, i / 2), fv(self, j), fv(self, k / 9));
                        match (k / 9) % 4 {
                            0 => self.op(Type::Float, Opcode::MxNoise, &[a]),
                            1 => self.op(Type::Float, Opcode::MxCell, &[a]),
                            2 => self.op(Type::Float, Opcode::MxFractal, &[a, x, y, z]),
                            _ => self.op(Type::Float, Opcode::MxWorley, &[a, x, y, z]),
                        }
                    }
                    8 => {
                        let (x, y, z) = (fv(self, i / 2), fv(self, j), fv(self, k / 9));
                        match (k / 9) % 3 {
                            0 => self.op(Type::Vec3, Opcode::MxNoise3, &[a]),
                            1 => self.op(Type::Vec3, Opcode::MxFractal3, &[a, x, y, z]),
                            _ => self.op(Type::Vec3, Opcode::MxWorley3, &[a, x, y, z]),
                        }
                    }
                    _ => {
                        let (x, y) = (fv(self, i), fv(self, j));
                        self.def(Type::Vec3, Inst::Construct(smallvec![x, y, x]))
                    }
                };
            }
            5 => {
                if k % 3 == 0 && self.bools.len() > 1 {
                    let (a, b2) = (Self::pick(&self.bools, i), Self::pick(&self.bools, j));
                    let op = [Opcode::And, Opcode::Or, Opcode::Xor][k as usize / 3 % 3];
                    self.op(Type::Bool, op, &[a, b2]);
                } else if k % 3 == 1 {
                    let a = Self::pick(&self.bools, i);
                    self.op(Type::Bool, Opcode::Not, &[a]);
                } else {
                    let op = CMP[k as usize % CMP.len()];
                    let (a, b2) = (fv(self, i), fv(self, j));
                    self.op(Type::Bool, op, &[a, b2]);
                }
            }
            6 => {
                let m = Self::pick(&self.bools, k);
                if i % 2 == 0 {
                    let (a, b2) = (fv(self, i), fv(self, j));
                    self.op(Type::Float, Opcode::Select, &[m, a, b2]);
                } else {
                    self.op(Type::Float, Opcode::MaskToFloat, &[m]);
                }
            }
            7 => {
                // Constant arithmetic (folding fodder) and identities.
                let c = self.konst(Type::Float, CONSTS[i as usize % CONSTS.len()]);
                let a = fv(self, j);
                let op = [Opcode::Add, Opcode::Mul, Opcode::Sub, Opcode::Div][k as usize % 4];
                if k % 8 < 4 {
                    self.op(Type::Float, op, &[a, c]);
                } else {
                    self.op(Type::Float, op, &[c, a]);
                }
            }
            8 => self.store_output(i, j),
            9 => {
                // if m { out = a; acc = b } else { out = c }
                let m = Self::pick(&self.bools, k);
                let (a, b2, c) = (fv(self, i), fv(self, j), fv(self, k / 2));
                let o = Storage::Field(self.outputs[(i % 3) as usize]);
                let o = if i % 3 == 1 {
                    Storage::Var(self.var)
                } else {
                    o
                };
                // The branch computes something of its own from outer values (hoistable) and
                // from a load of what it stores (not hoistable).
                let op = F_BIN[k as usize % F_BIN.len()];
                let inner = self
                    .f
                    .add_value(Type::Float, Inst::Op(op, smallvec![a, b2]));
                let acc = Storage::Var(self.var);
                let old = self.f.add_value(Type::Float, Inst::Load(acc));
                let sum = self
                    .f
                    .add_value(Type::Float, Inst::Op(Opcode::Add, smallvec![old, inner]));
                let then = vec![
                    Stmt::Def(inner),
                    Stmt::Store(o, inner, None),
                    Stmt::Def(old),
                    Stmt::Store(acc, b2, None),
                    Stmt::Def(sum),
                    Stmt::Store(acc, sum, None),
                ];
                let otherwise = if j % 2 == 0 {
                    vec![Stmt::Store(o, c, None)]
                } else {
                    Vec::new()
                };
                self.f.body.push(Stmt::If {
                    cond: m,
                    then,
                    otherwise,
                });
            }
            10 => {
                // Read back an output or the accumulator.
                let s = match i % 3 {
                    0 => Storage::Field(self.outputs[0]),
                    1 => Storage::Var(self.var),
                    _ => Storage::Field(self.outputs[2]),
                };
                self.def(Type::Float, Inst::Load(s));
                if j % 2 == 0 {
                    let s = Storage::Field(self.outputs[1]);
                    self.def(Type::Color, Inst::Load(s));
                }
            }
            _ => {
                if !exact {
                    return;
                }
                // A counted loop: acc = acc * x + y, n times (bound max).
                let (x, y) = (fv(self, i), fv(self, j));
                let n = (k % 5) as f32;
                let max = (j % 6) as u32;
                let ctr = Storage::Var(self.counter);
                let acc = Storage::Var(self.var);
                let zero = self.f.add_value(Type::Int, Inst::Const(smallvec![0.0]));
                let nv = self.f.add_value(Type::Int, Inst::Const(smallvec![n]));
                let one = self.f.add_value(Type::Int, Inst::Const(smallvec![1.0]));
                self.f
                    .body
                    .extend([Stmt::Def(zero), Stmt::Def(nv), Stmt::Def(one)]);
                self.f.body.push(Stmt::Store(ctr, zero, None));
                let li = self.f.add_value(Type::Int, Inst::Load(ctr));
                let c = self
                    .f
                    .add_value(Type::Bool, Inst::Op(Opcode::Lt, smallvec![li, nv]));
                let li2 = self.f.add_value(Type::Int, Inst::Load(ctr));
                let a = self.f.add_value(Type::Float, Inst::Load(acc));
                let m = self
                    .f
                    .add_value(Type::Float, Inst::Op(Opcode::Mul, smallvec![a, x]));
                let s = self
                    .f
                    .add_value(Type::Float, Inst::Op(Opcode::Add, smallvec![m, y]));
                let next = self
                    .f
                    .add_value(Type::Int, Inst::Op(Opcode::Add, smallvec![li2, one]));
                self.f.body.push(Stmt::Loop {
                    max,
                    header: vec![Stmt::Def(li), Stmt::Def(c)],
                    cond: c,
                    body: vec![
                        Stmt::Def(li2),
                        Stmt::Def(a),
                        Stmt::Def(m),
                        Stmt::Def(s),
                        Stmt::Store(acc, s, None),
                        Stmt::Def(next),
                        Stmt::Store(ctr, next, None),
                    ],
                });
            }
        }
    }

    fn store_output(&mut self, i: u8, j: u8) {
        match i % 3 {
            1 => {
                let v = Self::pick(&self.vecs, j);
                self.f
                    .body
                    .push(Stmt::Store(Storage::Field(self.outputs[1]), v, None));
            }
            o => {
                let v = self.float(j);
                self.f.body.push(Stmt::Store(
                    Storage::Field(self.outputs[o as usize]),
                    v,
                    None,
                ));
            }
        }
    }

    fn finish(mut self) -> Function {
        // Every output written at least once, the accumulator too.
        for (o, g) in [(0u8, 1u8), (1, 2), (2, 3)] {
            self.store_output(o, g);
        }
        let acc = self
            .f
            .add_value(Type::Float, Inst::Load(Storage::Var(self.var)));
        self.f.body.push(Stmt::Def(acc));
        self.f
            .body
            .push(Stmt::Store(Storage::Field(self.outputs[2]), acc, None));
        self.f
    }
}

fn build(genes: &[Gene], exact: bool) -> Function {
    let mut b = Builder::new();
    // The accumulator starts defined.
    let zero = b.konst(Type::Float, 0.5);
    b.f.body.push(Stmt::Store(Storage::Var(b.var), zero, None));
    for g in genes {
        b.gene(*g, exact);
    }
    b.finish()
}

fn run_level(
    f: &Function,
    level: Level,
    samples: &[Vec<(String, Vec<f32>)>],
) -> Vec<Vec<(String, Vec<f32>)>> {
    let (g, _) = optimize_verified(f.clone(), &Options::level(level))
        .unwrap_or_else(|(p, e)| panic!("verify after {p}: {e}\n{f}"));
    common::run(&poxel_compiler::codegen(&g), samples)
}

fn samples_for(f: &Function, seed: u64, specials: bool) -> Vec<Vec<(String, Vec<f32>)>> {
    let p = poxel_compiler::codegen(f);
    common::inputs(&p, 16, &mut common::Rng(seed | 1), specials)
}

const OUTPUTS: [&str; 3] = ["out0", "out1", "out2"];

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn o1_and_o2_are_bit_identical_to_o0(
        genes in proptest::collection::vec(any::<Gene>(), 1..40),
        seed in any::<u64>(),
    ) {
        let f = build(&genes, true);
        let samples = samples_for(&f, seed, true);
        let outputs: Vec<String> = OUTPUTS.iter().map(|s| s.to_string()).collect();
        let r0 = run_level(&f, Level::O0, &samples);
        for level in [Level::O1, Level::O2] {
            let r = run_level(&f, level, &samples);
            if let Err(e) = common::compare_exact(&r0, &r, &outputs) {
                let (g, _) = optimize_verified(f.clone(), &Options::level(level)).unwrap();
                prop_assert!(false, "{level:?}: {e}\nbefore:\n{f}\nafter:\n{g}");
            }
        }
        // Every exact pass, `convert_ifs` (in no level's pipeline) included.
        let mut passes: Vec<String> =
            poxel_optimizer::driver::pipeline(Level::O2).iter().map(|s| s.to_string()).collect();
        passes.insert(passes.len() - 1, "convert_ifs".to_string());
        let o = Options { passes: Some(passes), ..Options::level(Level::O2) };
        let (g, _) = optimize_verified(f.clone(), &o).unwrap_or_else(|(p, e)| panic!("{p}: {e}"));
        let r = common::run(&poxel_compiler::codegen(&g), &samples);
        if let Err(e) = common::compare_exact(&r0, &r, &outputs) {
            prop_assert!(false, "with convert_ifs: {e}\nbefore:\n{f}\nafter:\n{g}");
        }
    }

    #[test]
    fn o3_stays_within_its_budget(
        genes in proptest::collection::vec((any::<u8>(), any::<u8>(), any::<u8>()), 1..12),
        seed in any::<u64>(),
    ) {
        // Well-conditioned programs: values stay in [-1, 1] (sin, cos, products, means),
        // then exp and pow of them, so errors cannot be amplified without bound.
        let mut b = Builder::new();
        for (kind, i, j) in genes {
            let (x, y) = (Builder::pick(&b.floats, i), Builder::pick(&b.floats, j));
            match kind % 4 {
                0 => { b.op(Type::Float, Opcode::Sin, &[x]); }
                1 => { b.op(Type::Float, Opcode::Cos, &[x]); }
                2 => {
                    let m = b.op(Type::Float, Opcode::Mul, &[x, y]);
                    b.op(Type::Float, Opcode::Sin, &[m]);
                }
                _ => {
                    let h = b.konst(Type::Float, 0.5);
                    b.op(Type::Float, Opcode::Mad, &[x, h, y]);
                    let s = b.op(Type::Float, Opcode::Cos, &[y]);
                    b.op(Type::Float, Opcode::Mul, &[s, h]);
                }
            }
        }
        let last = *b.floats.last().unwrap();
        let e = b.op(Type::Float, Opcode::Exp, &[last]);
        let two = b.konst(Type::Float, 2.5);
        let p = b.op(Type::Float, Opcode::Pow, &[e, two]);
        b.f.body.push(Stmt::Store(Storage::Field(b.outputs[0]), p, None));
        let f = b.f;
        let mut samples = samples_for(&f, seed, false);
        for s in &mut samples {
            for (_, v) in s.iter_mut() {
                for x in v.iter_mut() {
                    *x *= 0.5; // inputs in [-1, 1]
                }
            }
        }
        let r0 = run_level(&f, Level::O0, &samples);
        let r3 = run_level(&f, Level::O3, &samples);
        let budget = Options::default().error_budget;
        for (a, b2) in r0.iter().zip(&r3) {
            let get = |s: &[(String, Vec<f32>)]| s.iter().find(|x| x.0 == "out0").unwrap().1[0];
            let (x, y) = (get(a), get(b2));
            // At most 12 approximated steps, each within the budget, Lipschitz ≤ 2 each, and
            // exp/pow at the end (relative error × 2.5 + budget).
            let tol = 64.0 * budget * x.abs().max(1.0);
            prop_assert!((x - y).abs() <= tol, "O0 {x} vs O3 {y} (tolerance {tol})\n{f}");
        }
    }
}

#[test]
fn facts_do_not_change_fact_free_programs() {
    // Specializing on facts that do not apply (no services used) changes nothing observable.
    let f = build(
        &[(0, 1, 2, 3), (9, 4, 5, 6), (11, 7, 8, 9), (8, 1, 1, 1)],
        true,
    );
    let samples = samples_for(&f, 7, true);
    let r0 = run_level(&f, Level::O0, &samples);
    let o = Options {
        facts: Facts {
            light_count: Some(0),
            services: Some(poxel_vm::Services::NONE),
            outputs: None,
            costly_visibility: false,
        },
        ..Options::level(Level::O2)
    };
    let (g, _) = optimize_verified(f, &o).unwrap();
    let r = common::run(&poxel_compiler::codegen(&g), &samples);
    let outputs: Vec<String> = OUTPUTS.iter().map(|s| s.to_string()).collect();
    common::compare_exact(&r0, &r, &outputs).unwrap();
}

/// Runs `f` on the reference interpreter (one sample at a time, `eval_op` semantics).
fn run_reference(
    f: &Function,
    samples: &[Vec<(String, Vec<f32>)>],
) -> Vec<Vec<(String, Vec<f32>)>> {
    let mut h = common::host();
    samples
        .iter()
        .map(|s| {
            let mut st = poxel_optimizer::reference::Sample::new(f);
            for (name, v) in s {
                if let Some(i) = f.fields.iter().position(|d| d.name == *name) {
                    st.fields[i] = v.iter().copied().collect();
                }
            }
            poxel_optimizer::reference::run(f, &mut st, &mut h);
            let mut out: Vec<(String, Vec<f32>)> = f
                .fields
                .iter()
                .zip(&st.fields)
                .map(|(d, v)| (d.name.clone(), v.to_vec()))
                .collect();
            out.sort_by(|a, b| a.0.cmp(&b.0));
            out
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, failure_persistence: None, ..ProptestConfig::default() })]

    /// Constant folding is only as exact as `eval_op`: the reference interpreter built on it
    /// must agree bit for bit with the VM on every random program and extreme input.
    #[test]
    fn the_reference_interpreter_agrees_with_the_vm(
        genes in proptest::collection::vec(any::<Gene>(), 1..40),
        seed in any::<u64>(),
    ) {
        let f = build(&genes, true);
        let samples = samples_for(&f, seed, true);
        let outputs: Vec<String> = OUTPUTS.iter().map(|s| s.to_string()).collect();
        let vm = run_level(&f, Level::O0, &samples);
        let reference = run_reference(&f, &samples);
        if let Err(e) = common::compare_exact(&vm, &reference, &outputs) {
            prop_assert!(false, "VM vs reference: {e}\n{f}");
        }
    }
}

#[test]
fn the_random_programs_draw_from_every_plain_float_op_of_the_op_table() {
    // Left out: what only `-O3` emits, and vector ops (those the programs use are built on
    // vectors above).
    let left_out = [
        Opcode::Fma,
        Opcode::FastPow,
        Opcode::FastSin,
        Opcode::FastCos,
        Opcode::FastExp,
        Opcode::FastLog,
        Opcode::Reflect,
        Opcode::Normalize,
        Opcode::Faceforward,
    ];
    for &op in Opcode::ALL {
        let sig = op.vm_signature();
        let list = match sig {
            [Kind::Shape, Kind::FD, Kind::FS] => F_UN,
            [Kind::Shape, Kind::FD, Kind::FS, Kind::FS] => F_BIN,
            [Kind::Shape, Kind::FD, Kind::FS, Kind::FS, Kind::FS] => F_TERN,
            [Kind::MD, Kind::F1S, Kind::F1S] => CMP,
            _ => continue,
        };
        assert!(
            list.contains(&op) || left_out.contains(&op),
            "`{}` ({sig:?}) is in no list of the random programs",
            op.mnemonic()
        );
    }
}
