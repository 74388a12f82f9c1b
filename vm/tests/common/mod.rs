//! Random programs for the verifier and text-format property tests.
//!
//! Generation reads its choices from a *tape* of `u32`s that proptest produces and shrinks;
//! reading past the end gives 0, the simplest choice, so shrunk tapes give small programs.
//! Most programs are well formed (a consistent register layout, every temporary initialized,
//! structured `if`/`loop` with correct targets) so that the interpreter gets exercised; some
//! are mutated or fully random so that every rejection path is too.
#![allow(dead_code)]

use poxel_vm::{FieldSlot, FieldType, Kind, Op, Program, Reg, RegType, Shape};

/// A source of choices.
pub struct Tape<'a> {
    data: &'a [u32],
    pos: usize,
}

impl<'a> Tape<'a> {
    pub fn new(data: &'a [u32]) -> Tape<'a> {
        Tape { data, pos: 0 }
    }
    pub fn next(&mut self) -> u32 {
        let v = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        v
    }
    /// A number in `0..n` (0 when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        let v = self.next() as usize;
        if n == 0 {
            0
        } else {
            v % n
        }
    }
    /// True with probability `percent` (false for an exhausted tape).
    pub fn chance(&mut self, percent: usize) -> bool {
        self.below(100) >= 100 - percent
    }
    pub fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len())]
    }
}

/// Floats that exercise the edge cases of the math.
pub const INTERESTING: [f32; 18] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
    3.0,
    0.1,
    7.25,
    100.0,
    1e-45,
    -1e-40,
    1e38,
    -3.4e38,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::NAN,
    -2.5,
];

pub fn value(t: &mut Tape) -> f32 {
    if t.chance(20) {
        f32::from_bits(t.next())
    } else {
        t.pick(&INTERESTING)
    }
}

const FIELD_TYPES: [FieldType; 6] = [
    FieldType::Float,
    FieldType::Int,
    FieldType::Bool,
    FieldType::Vec2,
    FieldType::Vec3,
    FieldType::Color,
];
const FIELD_NAMES: [&str; 6] = ["P", "N", "uv", "C", "odd \"name\"", "flag"];

/// Ops that are not structured control flow.
pub fn compute_mnemonics() -> Vec<&'static str> {
    Op::MNEMONICS
        .iter()
        .copied()
        .filter(|m| !matches!(*m, "if" | "else" | "endif" | "loop" | "loopif" | "endloop"))
        .collect()
}

/// A consistent register layout: fields, constants, float temporaries, mask temporaries.
fn layout(t: &mut Tape) -> Program {
    let mut p = Program::default();
    for name in FIELD_NAMES.iter().take(t.below(5)) {
        let ty = t.pick(&FIELD_TYPES);
        let reg = Reg(p.regs.len() as u16);
        p.regs
            .extend(std::iter::repeat_n(ty.reg_type(), ty.components()));
        p.fields.push(FieldSlot {
            name: name.to_string(),
            ty,
            reg,
            read: !t.chance(25),
            written: t.chance(50),
        });
    }
    for _ in 0..t.below(4) {
        p.consts.push((Reg(p.regs.len() as u16), value(t)));
        p.regs.push(RegType::Float);
    }
    let floats = 3 + t.below(8);
    let masks = 1 + t.below(3);
    let masks_first = t.chance(50);
    let (a, b) = if masks_first {
        ((RegType::Mask, masks), (RegType::Float, floats))
    } else {
        ((RegType::Float, floats), (RegType::Mask, masks))
    };
    p.regs.extend(std::iter::repeat_n(a.0, a.1));
    p.regs.extend(std::iter::repeat_n(b.0, b.1));
    for i in 0..t.below(3) {
        p.textures.push(format!("tex{i}.png"));
    }
    p
}

/// Picks registers for operands from a layout.
struct Regs {
    /// Maximal runs `(start, len)` of float registers (any may be read).
    float_runs: Vec<(usize, usize)>,
    /// Maximal runs of float registers that are not constants (any may be written).
    float_dst_runs: Vec<(usize, usize)>,
    masks: Vec<usize>,
    count: usize,
    /// The chance in percent of a deliberate slip (a random register, a bad shape).
    slips: usize,
}

fn runs(ok: impl Fn(usize) -> bool, count: usize) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut r = 0;
    while r < count {
        if ok(r) {
            let start = r;
            while r < count && ok(r) {
                r += 1;
            }
            out.push((start, r - start));
        } else {
            r += 1;
        }
    }
    out
}

impl Regs {
    fn new(p: &Program, slips: usize) -> Regs {
        let count = p.regs.len();
        let is_const = |r: usize| p.consts.iter().any(|c| c.0.index() == r);
        // Without slips, sources avoid fields the host does not fill.
        let unfilled = |r: usize| {
            slips == 0
                && p.fields.iter().any(|f| {
                    !f.read && (f.reg.index()..f.reg.index() + f.ty.components()).contains(&r)
                })
        };
        Regs {
            float_runs: runs(|r| p.regs[r] == RegType::Float && !unfilled(r), count),
            float_dst_runs: runs(|r| p.regs[r] == RegType::Float && !is_const(r), count),
            masks: (0..count)
                .filter(|&r| p.regs[r] == RegType::Mask && !unfilled(r))
                .collect(),
            count,
            slips,
        }
    }
    fn pick_in_runs(&self, t: &mut Tape, runs: &[(usize, usize)], width: usize) -> u32 {
        let count = self.count;
        let fits: Vec<_> = runs.iter().filter(|r| r.1 >= width).collect();
        if fits.is_empty() || t.chance(self.slips) {
            return t.below(count + 3) as u32;
        }
        let (start, len) = *fits[t.below(fits.len())];
        (start + t.below(len - width + 1)) as u32
    }
    fn src(&self, t: &mut Tape, width: usize) -> u32 {
        self.pick_in_runs(t, &self.float_runs, width)
    }
    fn dst(&self, t: &mut Tape, width: usize) -> u32 {
        self.pick_in_runs(t, &self.float_dst_runs, width)
    }
    fn mask(&self, t: &mut Tape) -> u32 {
        if self.masks.is_empty() || t.chance(self.slips) {
            return t.below(self.count + 3) as u32;
        }
        t.pick(&self.masks) as u32
    }
}

/// A compute op with plausible operands for the layout.
fn compute_op(t: &mut Tape, regs: &Regs, textures: usize) -> Op {
    let mnemonics = compute_mnemonics();
    let mut m = t.pick(&mnemonics);
    if m == "tex" && textures == 0 && regs.slips == 0 {
        m = "mov";
    }
    let kinds = Op::signature(m).expect("listed mnemonic");
    // The component counts the op takes (`noise` 1 to 3, the MaterialX noises 2 or 3, …).
    let counts = Op::from_operands(m, &vec![0; kinds.len()])
        .expect("zero operands fit every op")
        .shape_counts();
    let mut n = counts.start() + t.below(counts.end() - counts.start() + 1);
    if t.chance(regs.slips) {
        n = t.pick(&[0, 4, 5, 7]);
    }
    let mut shape = n as u32;
    let float_sources = kinds.iter().filter(|&&k| k == Kind::FS).count();
    for i in 0..float_sources {
        if t.chance(25) {
            shape |= 8 << i;
        }
    }
    if t.chance(regs.slips) {
        shape |= 8 << t.below(5);
    }
    let mut fs = 0;
    // Destinations first, so that sources can mostly avoid a partial overlap with them.
    let fd = regs.dst(t, n);
    let retries = if regs.slips == 0 { 20 } else { 4 };
    // The destinations of `light` should not overlap each other either.
    let mut dsts: Vec<(u32, usize)> = Vec::new();
    let mut disjoint_dst = |t: &mut Tape, width: usize| {
        let mut d = regs.dst(t, width);
        for _ in 0..retries {
            if !dsts
                .iter()
                .any(|&(e, w)| d < e + w as u32 && e < d + width as u32)
            {
                break;
            }
            d = regs.dst(t, width);
        }
        dsts.push((d, width));
        d
    };
    let values: Vec<u32> = kinds
        .iter()
        .map(|&k| match k {
            Kind::Shape => shape,
            Kind::FD => fd,
            Kind::F1D => disjoint_dst(t, 1),
            Kind::V3D => disjoint_dst(t, 3),
            Kind::V4D => disjoint_dst(t, 4),
            Kind::FS => {
                let broadcast = shape & (8 << fs) != 0;
                fs += 1;
                let width = if broadcast { 1 } else { n };
                let mut src = regs.src(t, width);
                for _ in 0..retries {
                    let overlaps = src < fd + n as u32 && fd < src + width as u32;
                    if n == 1 || !overlaps || (src == fd && !broadcast) {
                        break;
                    }
                    src = regs.src(t, width);
                }
                src
            }
            Kind::F1S => regs.src(t, 1),
            Kind::V2S => regs.src(t, 2),
            Kind::V3S => regs.src(t, 3),
            Kind::MD | Kind::MS => regs.mask(t),
            Kind::TEX => {
                if t.chance(3 * regs.slips) {
                    textures as u32
                } else {
                    t.below(textures.max(1)) as u32
                }
            }
            Kind::PC | Kind::IMM => t.below(4) as u32,
        })
        .collect();
    Op::from_operands(m, &values).expect("operands fit their fields")
}

/// Any op, with operand values near (and slightly beyond) the program's ranges.
pub fn raw_op(t: &mut Tape, regs: usize, code_len: usize, textures: usize) -> Op {
    let m = t.pick(Op::MNEMONICS);
    let kinds = Op::signature(m).expect("listed mnemonic");
    let values: Vec<u32> = kinds
        .iter()
        .map(|&k| match k {
            Kind::Shape => {
                if t.chance(30) {
                    t.below(256) as u32
                } else {
                    1 + t.below(4) as u32
                }
            }
            Kind::PC => t.below(code_len + 2) as u32,
            Kind::IMM => {
                if t.chance(5) {
                    t.pick(&[65535, 65536, 65537, u32::MAX])
                } else {
                    t.below(6) as u32
                }
            }
            Kind::TEX => t.below(textures + 2) as u32,
            _ => t.below(regs + 3) as u32,
        })
        .collect();
    Op::from_operands(m, &values).expect("values fit their fields")
}

struct Gen<'t, 'd> {
    t: &'t mut Tape<'d>,
    regs: Regs,
    textures: usize,
    code: Vec<Op>,
}

impl Gen<'_, '_> {
    fn block(&mut self, depth: usize) {
        for _ in 0..self.t.below(6) {
            if self.code.len() > 100 {
                return;
            }
            match self.t.below(10) {
                0 if depth < 4 => self.if_(depth),
                1 if depth < 4 => self.loop_(depth),
                _ => {
                    let op = compute_op(self.t, &self.regs, self.textures);
                    self.code.push(op);
                }
            }
        }
    }
    fn if_(&mut self, depth: usize) {
        let at = self.code.len();
        let m = Reg(self.regs.mask(self.t) as u16);
        self.code.push(Op::If { m, else_pc: 0 });
        self.block(depth + 1);
        let else_at = self.code.len();
        let has_else = self.t.chance(50);
        if has_else {
            self.code.push(Op::Else { end_pc: 0 });
            self.block(depth + 1);
        }
        let end = self.code.len() as u32;
        self.code.push(Op::EndIf {});
        self.code[at] = Op::If {
            m,
            else_pc: if has_else { else_at as u32 } else { end },
        };
        if has_else {
            self.code[else_at] = Op::Else { end_pc: end };
        }
    }
    fn loop_(&mut self, depth: usize) {
        let at = self.code.len();
        let max = self.t.below(5) as u32;
        self.code.push(Op::Loop { max, end_pc: 0 });
        self.block(depth + 1);
        let loop_if = self.code.len();
        let m = Reg(self.regs.mask(self.t) as u16);
        self.code.push(Op::LoopIf { m, end_pc: 0 });
        self.block(depth + 1);
        if self.t.chance(50) {
            // Let lanes leave early: recompute the condition from a float.
            let a = Reg(self.regs.src(self.t, 1) as u16);
            let b = Reg(self.regs.src(self.t, 1) as u16);
            self.code.push(Op::Lt { d: m, a, b });
        }
        let end = self.code.len() as u32;
        self.code.push(Op::EndLoop {
            head_pc: at as u32 + 1,
        });
        self.code[at] = Op::Loop { max, end_pc: end };
        self.code[loop_if] = Op::LoopIf { m, end_pc: end };
    }
}

/// A random program, mostly well formed.
pub fn program(t: &mut Tape) -> Program {
    let mut p = layout(t);
    let lazy = t.chance(35);
    // Lazy programs get an observer field: their epilogue folds temporaries into it, so that a
    // temporary read before it is written everywhere would show in the results.
    let observer = Reg(p.regs.len() as u16);
    if lazy {
        p.regs.extend([RegType::Float; 2]);
        p.fields.push(FieldSlot {
            name: "obs".into(),
            ty: FieldType::Vec2,
            reg: observer,
            read: true,
            written: true,
        });
    }
    let sloppy = t.chance(50);
    let regs = Regs::new(&p, if sloppy { 3 } else { 0 });
    if t.chance(10) {
        // Fully random code.
        let len = 1 + t.below(30);
        p.code = (0..len)
            .map(|_| raw_op(t, p.regs.len(), len, p.textures.len()))
            .collect();
        return p;
    }
    let mut code = Vec::new();
    // Initialize every temporary (sometimes not, for definite assignment to catch). Lazy
    // programs skip this, so their reads rely on writes in the body, across ifs and loops.
    let mut assigned: Vec<u32> = p
        .consts
        .iter()
        .map(|c| c.0 .0 as u32)
        .chain(
            p.fields
                .iter()
                .filter(|f| f.read && f.ty.reg_type() == RegType::Float)
                .map(|f| f.reg.0 as u32),
        )
        .collect();
    let is_temp = |r: usize| {
        !p.consts.iter().any(|c| c.0.index() == r)
            && !p
                .fields
                .iter()
                .any(|f| (f.reg.index()..f.reg.index() + f.ty.components()).contains(&r))
    };
    for r in (0..p.regs.len()).filter(|&r| !lazy && is_temp(r) && p.regs[r] == RegType::Float) {
        if sloppy && t.chance(4) {
            continue;
        }
        let d = Reg(r as u16);
        code.push(if assigned.is_empty() || t.chance(20) {
            Op::LightCount { d }
        } else {
            Op::Mov {
                s: Shape::SCALAR,
                d,
                a: Reg(t.pick(&assigned) as u16),
            }
        });
        assigned.push(r as u32);
    }
    for r in (0..p.regs.len()).filter(|&r| is_temp(r) && p.regs[r] == RegType::Mask) {
        if (sloppy && t.chance(4)) || assigned.is_empty() {
            continue;
        }
        let a = Reg(t.pick(&assigned) as u16);
        let b = Reg(t.pick(&assigned) as u16);
        code.push(Op::Lt {
            d: Reg(r as u16),
            a,
            b,
        });
    }
    let mut gen = Gen {
        t,
        regs,
        textures: p.textures.len(),
        code,
    };
    gen.block(0);
    let Gen { t, mut code, .. } = gen;
    if lazy {
        let temps: Vec<usize> = (0..p.regs.len()).filter(|&r| is_temp(r)).collect();
        for _ in 0..1 + t.below(2) {
            let r = Reg(t.pick(&temps) as u16);
            let (x, scratch) = (observer, Reg(observer.0 + 1));
            if p.regs[r.index()] == RegType::Mask {
                code.push(Op::MaskToFloat { d: scratch, m: r });
                code.push(Op::Add {
                    s: Shape::SCALAR,
                    d: x,
                    a: x,
                    b: scratch,
                });
            } else {
                code.push(Op::Add {
                    s: Shape::SCALAR,
                    d: x,
                    a: x,
                    b: r,
                });
            }
        }
    }
    if sloppy && t.chance(40) {
        for _ in 0..1 + t.below(3) {
            mutate(t, &mut p, &mut code);
        }
    }
    p.code = code;
    p
}

/// One random change that may break a well-formed program.
fn mutate(t: &mut Tape, p: &mut Program, code: &mut Vec<Op>) {
    let len = code.len();
    match t.below(7) {
        0 if len > 0 => {
            let i = t.below(len);
            code[i] = raw_op(t, p.regs.len(), len, p.textures.len());
        }
        1 if len > 0 => {
            code.remove(t.below(len));
        }
        2 => {
            let i = t.below(len + 1);
            let op = raw_op(t, p.regs.len(), len, p.textures.len());
            code.insert(i, op);
        }
        3 if len > 1 => {
            let (i, j) = (t.below(len), t.below(len));
            code.swap(i, j);
        }
        4 if len > 0 => {
            // Move one jump target by one.
            let i = t.below(len);
            let bump = |v: u32, up: bool| if up { v + 1 } else { v.saturating_sub(1) };
            let up = t.chance(50);
            code[i] = match code[i] {
                Op::If { m, else_pc } => Op::If {
                    m,
                    else_pc: bump(else_pc, up),
                },
                Op::Else { end_pc } => Op::Else {
                    end_pc: bump(end_pc, up),
                },
                Op::Loop { max, end_pc } => Op::Loop {
                    max,
                    end_pc: bump(end_pc, up),
                },
                Op::LoopIf { m, end_pc } => Op::LoopIf {
                    m,
                    end_pc: bump(end_pc, up),
                },
                Op::EndLoop { head_pc } => Op::EndLoop {
                    head_pc: bump(head_pc, up),
                },
                other => other,
            };
        }
        5 if !p.regs.is_empty() => {
            let r = t.below(p.regs.len());
            p.regs[r] = match p.regs[r] {
                RegType::Float => RegType::Mask,
                RegType::Mask => RegType::Float,
            };
        }
        _ => match t.below(3) {
            0 if !p.fields.is_empty() => {
                let i = t.below(p.fields.len());
                p.fields[i].reg = Reg(t.below(p.regs.len() + 2) as u16);
            }
            1 if !p.consts.is_empty() => {
                let i = t.below(p.consts.len());
                p.consts[i].0 = Reg(t.below(p.regs.len() + 2) as u16);
            }
            _ => p.regs.truncate(p.regs.len().saturating_sub(1)),
        },
    }
}
