//! Codegen: IR → VM bytecode, with liveness-based register allocation.
//!
//! Steps:
//! 1. Number every statement in program order and record where values are defined and last
//!    used; a value live into a loop stays live to the loop's end (the next iteration may
//!    read it again).
//! 2. Give values a location without code where possible: constants live in the constant
//!    pool (deduplicated by bit pattern), swizzles of consecutive components alias part of
//!    their operand, and a load aliases the field or variable it reads when nothing stores
//!    there while the load's value is live.
//!    A value computed only to be stored, in the same block, into a field or variable that
//!    nothing reads or writes in between, is computed in the destination's registers.
//! 3. Fields take the first registers, parameters the next, then constants; the rest is a linear scan over
//!    live intervals: a value takes the lowest run of `width` consecutive registers of its
//!    class that are free before its definition, so dead registers are reused. A destination
//!    never overlaps a source of the same op (sources die only after the op).
//! 4. Emit ops, patching the jump targets of structured control flow.
//!
//! With a prologue ([`codegen_with_prologue`]), step 2 also picks the *uniform* values — those
//! computed from parameters and constants alone, by ops that call no host service — wherever
//! they are defined; step 3 gives them registers of their own after the constants (a value the
//! code reads keeps its registers for the whole program, one only the prologue reads frees
//! them for a later prologue value), and step 4 emits their ops, in program order, into the
//! program's prologue, which the VM runs once per parameter block instead of once per packet.

use crate::ir::walk::{for_each_stmt, operands, uniform_values_where};
use crate::ir::{Block, Function, Inst, Opcode, Stmt, Storage, Value};
use crate::types::Type;
use poxel_vm::{FieldSlot, Op, ParamSlot, Program, Reg, RegType, Services, Shape};
use smallvec::SmallVec;
use std::collections::HashMap;

#[derive(Copy, Clone, Debug, PartialEq)]
enum Loc {
    /// Registers of its own (assigned in step 3).
    Own,
    /// Part of another value.
    Value(Value, u16),
    /// Part of a field or variable.
    Storage(Storage, u16),
    /// A constant-pool entry.
    Const(usize),
    /// A parameter's registers.
    Param(usize),
    /// Nowhere: a constant nothing reads (no register, no code).
    Unused,
    /// Computed by its own op directly into a field or variable (a coalesced store).
    Into(Storage),
}

struct Analysis {
    def: Vec<usize>,
    last: Vec<usize>,
    loops: Vec<(usize, usize)>,
    loop_tree: LoopTree,
    stores: HashMap<Storage, Vec<usize>>,
    var_first: HashMap<Storage, usize>,
    var_last: HashMap<Storage, usize>,
    /// Stores of a value defined in the same block: the value, the storage, the store's
    /// position (candidates for computing the value in the storage's registers).
    stored_defs: Vec<(Value, Storage, usize)>,
}

fn class(ty: Type) -> RegType {
    if ty == Type::Bool {
        RegType::Mask
    } else {
        RegType::Float
    }
}

/// Compiles `f` to a program. The IR must be well formed, as lowering and the IR parser
/// produce it: every op has [`Opcode::arity`] operands, each value is defined before it is
/// used and is used only inside the block that defines it (or blocks nested in it).
pub fn codegen(f: &Function) -> Program {
    generate(f, true, false)
}

/// As [`codegen`], with the work that depends only on parameters and constants in the
/// program's prologue (see the module documentation). The same bits in every lane: the VM
/// runs the prologue's ops with the handlers the code's would run with. The arena should be
/// in definition order (as the optimizer's `compact` leaves it); a value defined before an
/// operand stays in the code.
pub fn codegen_with_prologue(f: &Function) -> Program {
    generate(f, true, true)
}

/// Codegen without the copy-avoiding locations of step 2: every value gets registers of its
/// own and every load and store is a move. The result computes the same bits as
/// [`codegen`]'s; tests compare the two.
pub fn codegen_plain(f: &Function) -> Program {
    generate(f, false, false)
}

fn generate(f: &Function, aliases: bool, prologue: bool) -> Program {
    let mut a = analyse_function(f);
    let locations = locate(f, &mut a, aliases, prologue);
    let registers = allocate(f, &a, &locations);
    emit(f, &locations, registers)
}

/// Step 1: positions of definitions and last uses, live ranges extended over loops.
fn analyse_function(f: &Function) -> Analysis {
    let n = f.values.len();
    let mut a = Analysis {
        def: vec![0; n],
        last: vec![0; n],
        loops: Vec::new(),
        loop_tree: LoopTree { loops: Vec::new() },
        stores: HashMap::new(),
        var_first: HashMap::new(),
        var_last: HashMap::new(),
        stored_defs: Vec::new(),
    };
    let mut pos = 0;
    analyse(f, &f.body, &mut a, &mut pos);
    let loops = LoopTree::new(&a.loops);
    for (d, l) in a.def.iter().zip(a.last.iter_mut()) {
        *l = loops.live_end(*d, *l);
    }
    a.loop_tree = loops;
    a
}

/// Where each value lives (step 2) and the constant pool.
struct Locations {
    loc: Vec<Loc>,
    /// Pool entries: the bits of each component and the register class.
    consts: Vec<(Vec<u32>, RegType)>,
    /// The pool entry of the float 0 boolean constants are computed from.
    zero_const: Option<usize>,
    /// Effective last uses: a root's include those of everything aliasing it.
    eff: Vec<usize>,
    /// The values computed in the prologue.
    in_prologue: Vec<bool>,
    /// Of those, the ones the code reads (directly or through an alias).
    read_by_code: Vec<bool>,
}

/// Step 2: locations without code where possible.
fn locate(f: &Function, a: &mut Analysis, aliases: bool, prologue: bool) -> Locations {
    let mut locations = pool_constants(f, a, aliases);
    locations.eff = effective_last_uses(a, &locations.loc);
    if prologue {
        pick_prologue(f, a, &mut locations);
    }
    if aliases {
        alias_loads(f, a, &mut locations);
        let Locations {
            loc,
            eff,
            in_prologue,
            ..
        } = &mut locations;
        coalesce_stores(f, a, eff, in_prologue, loc);
    }
    locations
}

/// The prologue's values: uniform ones (from parameters and constants, no host service) in
/// registers of their own, with code (an op, a copy or a boolean constant). Also marks those
/// the code reads.
fn pick_prologue(f: &Function, a: &Analysis, locations: &mut Locations) {
    let uniform = uniform_values_where(f, |op| op.service() != Services::NONE);
    let n = f.values.len();
    locations.in_prologue = (0..n)
        .map(|i| {
            let d = &f.values[i];
            uniform[i]
                && a.def[i] > 0
                && locations.loc[i] == Loc::Own
                && match d.inst {
                    Inst::Op(..) | Inst::Swizzle(..) | Inst::Construct(_) => true,
                    Inst::Const(_) => d.ty == Type::Bool,
                    Inst::Load(_) | Inst::Param(_) | Inst::Texture(..) => false,
                }
        })
        .collect();
    let mut read = vec![false; n];
    let loc = &locations.loc;
    let in_prologue = &locations.in_prologue;
    // The value whose registers `v` reads (through swizzle aliases).
    let root = |mut v: Value| {
        while let Loc::Value(src, _) = loc[v.0 as usize] {
            v = src;
        }
        v.0 as usize
    };
    let mut mark = |v: Value| {
        let r = root(v);
        if in_prologue[r] {
            read[r] = true;
        }
    };
    for_each_stmt(&f.body, &mut |s| match s {
        Stmt::Def(v) if !in_prologue[v.0 as usize] => {
            // An alias is no code: its readers are the code's uses.
            if !matches!(loc[v.0 as usize], Loc::Value(..)) {
                operands(&f.value(*v).inst).into_iter().for_each(&mut mark);
            }
        }
        Stmt::Def(_) => {}
        Stmt::Store(_, v, _) | Stmt::If { cond: v, .. } | Stmt::Loop { cond: v, .. } => mark(*v),
    });
    locations.read_by_code = read;
}

/// Constants go to the pool (deduplicated by bit pattern; one nothing reads takes no register,
/// so a program's layout does not depend on a dead constant's value); with `aliases`,
/// swizzles of consecutive components alias part of their operand.
fn pool_constants(f: &Function, a: &Analysis, aliases: bool) -> Locations {
    let mut loc = vec![Loc::Own; f.values.len()];
    let mut consts: Vec<(Vec<u32>, RegType)> = Vec::new();
    let mut const_index: HashMap<(Vec<u32>, bool), usize> = HashMap::new();
    let mut zero_const = None;
    for (i, d) in f.values.iter().enumerate() {
        let unused = a.last[i] <= a.def[i];
        match &d.inst {
            Inst::Const(_) if unused => loc[i] = Loc::Unused,
            Inst::Const(_) if d.ty == Type::Bool => {
                // Constant registers hold floats only: a boolean constant is computed as
                // `0 == 0` or `0 != 0` from the float constant 0 where it is defined.
                let key = (vec![0u32], false);
                let idx = *const_index.entry(key).or_insert_with(|| {
                    consts.push((vec![0], RegType::Float));
                    consts.len() - 1
                });
                zero_const = Some(idx);
            }
            Inst::Const(c) => {
                let bits: Vec<u32> = c.iter().map(|x| x.to_bits()).collect();
                let key = (bits.clone(), false);
                let idx = *const_index.entry(key).or_insert_with(|| {
                    consts.push((bits, class(d.ty)));
                    consts.len() - 1
                });
                loc[i] = Loc::Const(idx);
            }
            Inst::Param(p) => loc[i] = Loc::Param(p.0 as usize),
            Inst::Swizzle(src, comps) if aliases => {
                let consecutive = comps.windows(2).all(|w| w[1] == w[0] + 1);
                if consecutive && !comps.is_empty() {
                    loc[i] = Loc::Value(*src, comps[0] as u16);
                }
            }
            _ => {}
        }
    }
    let n = loc.len();
    Locations {
        loc,
        consts,
        zero_const,
        eff: Vec::new(),
        in_prologue: vec![false; n],
        read_by_code: vec![false; n],
    }
}

/// The effective last use of a root includes the uses of everything aliasing it. An alias is
/// defined after its root, so walking definitions backwards sees an alias first (the arena
/// order may differ from the program order after optimizer passes).
fn effective_last_uses(a: &Analysis, loc: &[Loc]) -> Vec<usize> {
    let mut eff = a.last.clone();
    let mut by_def: Vec<usize> = (0..loc.len()).filter(|&i| a.def[i] > 0).collect();
    by_def.sort_by_key(|&i| std::cmp::Reverse(a.def[i]));
    for i in by_def {
        if let Loc::Value(src, _) = loc[i] {
            let s = src.0 as usize;
            eff[s] = eff[s].max(eff[i]);
        }
    }
    eff
}

/// A load aliases the field or variable it reads when nothing stores there while its value
/// is live (a variable then stays live as long as the load's value).
fn alias_loads(f: &Function, a: &mut Analysis, locations: &mut Locations) {
    for (i, d) in f.values.iter().enumerate() {
        if let Inst::Load(s) = d.inst {
            let (from, to) = (a.def[i], locations.eff[i]);
            let clobbered = a.stores.get(&s).is_some_and(|st| any_in(st, from, to + 1));
            if !clobbered {
                locations.loc[i] = Loc::Storage(s, 0);
                if let Storage::Var(_) = s {
                    let e = a.var_last.entry(s).or_insert(to);
                    *e = (*e).max(to);
                }
            }
        }
    }
}

/// The register file (step 3): fields, then the constant pool, then temporaries.
struct Registers {
    regs: Vec<RegType>,
    /// The first register of each field.
    field_regs: Vec<usize>,
    /// The first register of each parameter.
    param_regs: Vec<usize>,
    /// The first register of each pool entry.
    const_regs: Vec<usize>,
    /// The constant registers' values.
    pool: Vec<(Reg, f32)>,
    /// The first register of each value located in registers of its own.
    value_reg: Vec<u16>,
    /// The first register of each variable.
    var_reg: Vec<u16>,
}

impl Registers {
    fn storage(&self, s: Storage) -> u16 {
        match s {
            Storage::Field(fid) => self.field_regs[fid.0 as usize] as u16,
            Storage::Var(v) => self.var_reg[v.0 as usize],
        }
    }
}

/// Who a live interval belongs to.
enum Who {
    Val(usize),
    Var(usize),
}

/// A live interval: from a definition to the last use, `width` registers of class `class`.
struct Interval {
    start: usize,
    end: usize,
    width: usize,
    class: RegType,
    who: Who,
}

/// Step 3: fields and constants first, then a linear scan over the live intervals of values
/// with registers of their own and of variables.
fn allocate(f: &Function, a: &Analysis, locations: &Locations) -> Registers {
    let mut regs: Vec<RegType> = Vec::new();
    let mut field_regs = Vec::with_capacity(f.fields.len());
    for fd in &f.fields {
        field_regs.push(regs.len());
        for _ in 0..fd.ty.width() {
            regs.push(class(fd.ty));
        }
    }
    let mut param_regs = Vec::with_capacity(f.params.len());
    for p in &f.params {
        param_regs.push(regs.len());
        for _ in 0..p.ty.width() {
            regs.push(class(p.ty));
        }
    }
    let mut const_regs = Vec::with_capacity(locations.consts.len());
    let mut pool = Vec::new();
    for (bits, cls) in &locations.consts {
        const_regs.push(regs.len());
        for b in bits {
            pool.push((Reg(regs.len() as u16), f32::from_bits(*b)));
            regs.push(*cls);
        }
    }
    let mut registers = Registers {
        regs,
        field_regs,
        param_regs,
        const_regs,
        pool,
        value_reg: vec![u16::MAX; f.values.len()],
        var_reg: vec![u16::MAX; f.vars.len()],
    };
    let (prologue, code) = live_intervals(f, a, locations)
        .into_iter()
        .partition(|iv| matches!(iv.who, Who::Val(i) if locations.in_prologue[i]));
    // The prologue's registers first, apart: the code never writes them.
    assign_temporaries(&mut registers, prologue);
    assign_temporaries(&mut registers, code);
    registers
}

/// The live intervals of values with registers of their own and of variables, by start.
fn live_intervals(f: &Function, a: &Analysis, locations: &Locations) -> Vec<Interval> {
    let mut intervals: Vec<Interval> = Vec::new();
    for (i, d) in f.values.iter().enumerate() {
        // Values no statement defines (left in the arena by a pass) need no registers.
        if locations.loc[i] == Loc::Own && a.def[i] > 0 {
            intervals.push(Interval {
                start: a.def[i],
                end: locations.eff[i].max(a.def[i]),
                width: d.ty.width(),
                class: class(d.ty),
                who: Who::Val(i),
            });
        }
    }
    for (vi, vd) in f.vars.iter().enumerate() {
        let s = Storage::Var(crate::ir::VarId(vi as u32));
        if let Some(&start) = a.var_first.get(&s) {
            let end = a.var_last.get(&s).copied().unwrap_or(start).max(start);
            intervals.push(Interval {
                start,
                end,
                width: vd.ty.width(),
                class: class(vd.ty),
                who: Who::Var(vi),
            });
        }
    }
    // Variables are live over loops like values.
    for iv in &mut intervals {
        iv.end = a.loop_tree.live_end(iv.start, iv.end);
    }
    // The prologue's results the code reads hold for the whole run.
    for iv in &mut intervals {
        if let Who::Val(i) = iv.who {
            if locations.read_by_code[i] {
                iv.end = usize::MAX;
            }
        }
    }
    intervals.sort_by_key(|x| (x.start, x.end));
    intervals
}

/// The linear scan: each interval takes the lowest run of `width` consecutive temporaries of
/// its class free at its start. Register numbers are 16-bit; a program needing more keeps its
/// true count in `regs`, so the verifier rejects it (indices wrap rather than panic).
fn assign_temporaries(registers: &mut Registers, intervals: Vec<Interval>) {
    let temp_base = registers.regs.len();
    // Which temporaries are free for which class. Starts only grow, so a register whose
    // interval ended before the current start stays free until it is taken again.
    let mut temps = TempRegs::new(intervals.iter().map(|x| x.width.max(1)).sum());
    let mut busy: std::collections::BinaryHeap<std::cmp::Reverse<(usize, usize)>> =
        Default::default(); // (end, temp register)
    for iv in intervals {
        let width = iv.width.max(1);
        while let Some(&std::cmp::Reverse((e, r))) = busy.peek() {
            if e >= iv.start {
                break;
            }
            busy.pop();
            temps.set(r, Temp::Free(cls_index(registers.regs[temp_base + r])));
        }
        // The lowest run of `width` registers free for the class (never used ones count).
        let base = temps.lowest_run(cls_index(iv.class), width);
        for r in base..base + width {
            if temp_base + r >= registers.regs.len() {
                registers.regs.push(iv.class);
            }
            temps.set(r, Temp::Busy);
            busy.push(std::cmp::Reverse((iv.end, r)));
        }
        let reg = (temp_base + base) as u16;
        match iv.who {
            Who::Val(i) => registers.value_reg[i] = reg,
            Who::Var(i) => registers.var_reg[i] = reg,
        }
    }
}

/// Step 4: the code, and the program around it.
fn emit(f: &Function, locations: &Locations, registers: Registers) -> Program {
    let zero_reg = locations
        .zero_const
        .map(|c| Reg(registers.const_regs[c] as u16));
    let mut e = Emitter {
        f,
        zero_reg,
        code: Vec::new(),
        prologue: Vec::new(),
        locations,
        registers: &registers,
    };
    e.block(&f.body);
    let (code, prologue) = (e.code, e.prologue);
    let fields = f
        .fields
        .iter()
        .zip(&registers.field_regs)
        .filter_map(|(fd, &r)| {
            Some(FieldSlot {
                name: fd.name.clone(),
                ty: fd.ty.field_type()?,
                reg: Reg(r as u16),
                read: false,
                written: false,
            })
        })
        .collect();
    let params = f
        .params
        .iter()
        .zip(&registers.param_regs)
        .filter_map(|(p, &r)| {
            Some(ParamSlot {
                name: p.name.clone(),
                ty: p.ty.field_type()?,
                reg: Reg(r as u16),
                value: p.value.to_vec(),
            })
        })
        .collect();
    let mut program = Program {
        code,
        prologue,
        regs: registers.regs,
        fields,
        consts: registers.pool,
        textures: f.textures.clone(),
        params,
    };
    program.derive_field_access();
    program.fields.retain(|fs| fs.read || fs.written);
    program
}

fn analyse(f: &Function, b: &Block, a: &mut Analysis, pos: &mut usize) {
    let use_at = |a: &mut Analysis, v: Value, p: usize| {
        let l = &mut a.last[v.0 as usize];
        *l = (*l).max(p);
    };
    // The values this block defines (not the blocks nested in it).
    let mut here: std::collections::HashSet<Value> = Default::default();
    for s in b {
        *pos += 1;
        let p = *pos;
        match s {
            Stmt::Def(v) => {
                here.insert(*v);
                a.def[v.0 as usize] = p;
                a.last[v.0 as usize] = p;
                let inst = &f.value(*v).inst;
                if let Inst::Load(st @ Storage::Var(_)) = inst {
                    let e = a.var_last.entry(*st).or_insert(p);
                    *e = (*e).max(p);
                }
                for x in operands(inst) {
                    use_at(a, x, p);
                }
            }
            Stmt::Store(st, v, _) => {
                if here.contains(v) {
                    a.stored_defs.push((*v, *st, p));
                }
                use_at(a, *v, p);
                a.stores.entry(*st).or_default().push(p);
                if let Storage::Var(_) = st {
                    a.var_first.entry(*st).or_insert(p);
                    let e = a.var_last.entry(*st).or_insert(p);
                    *e = (*e).max(p);
                }
            }
            Stmt::If {
                cond,
                then,
                otherwise,
            } => {
                use_at(a, *cond, p);
                analyse(f, then, a, pos);
                *pos += 1; // else
                analyse(f, otherwise, a, pos);
                *pos += 1; // endif
            }
            Stmt::Loop {
                header, cond, body, ..
            } => {
                let start = p;
                analyse(f, header, a, pos);
                *pos += 1; // loopif
                use_at(a, *cond, *pos);
                analyse(f, body, a, pos);
                *pos += 1; // endloop
                a.loops.push((start, *pos));
            }
        }
    }
}

/// True if the sorted positions `sorted` have one in `from + 1 .. to` (exclusive bounds).
fn any_in(sorted: &[usize], from: usize, to: usize) -> bool {
    let i = sorted.partition_point(|&p| p <= from);
    sorted.get(i).is_some_and(|&p| p < to)
}

/// The loops of a function as a tree of position ranges (structured loops nest).
struct LoopTree {
    /// `(start, end, parent)`, sorted by start.
    loops: Vec<(usize, usize, Option<usize>)>,
}

impl LoopTree {
    fn new(loops: &[(usize, usize)]) -> LoopTree {
        let mut sorted: Vec<(usize, usize)> = loops.to_vec();
        sorted.sort_unstable();
        let mut out: Vec<(usize, usize, Option<usize>)> = Vec::with_capacity(sorted.len());
        let mut open: Vec<usize> = Vec::new();
        for (s, e) in sorted {
            while open.last().is_some_and(|&i| out[i].1 < s) {
                open.pop();
            }
            out.push((s, e, open.last().copied()));
            open.push(out.len() - 1);
        }
        LoopTree { loops: out }
    }

    /// Where a value defined at `def` and last used at `last` must stay live to: a value
    /// defined before a loop and used inside it is live to the loop's end, and so on outwards
    /// (the end of the outermost loop that contains `last` and starts after `def`).
    fn live_end(&self, def: usize, last: usize) -> usize {
        // The innermost loop containing `last`: among the loops starting at or before it, the
        // last one, or the nearest of its ancestors, that has not ended.
        let i = self.loops.partition_point(|l| l.0 <= last);
        let mut cur = i.checked_sub(1);
        while let Some(c) = cur {
            if self.loops[c].1 > last {
                break;
            }
            cur = self.loops[c].2;
        }
        let mut end = last;
        while let Some(c) = cur {
            let (s, e, parent) = self.loops[c];
            if s <= def {
                break;
            }
            end = e;
            cur = parent;
        }
        end
    }
}

fn cls_index(c: RegType) -> usize {
    match c {
        RegType::Float => 0,
        RegType::Mask => 1,
    }
}

/// The state of a temporary register.
#[derive(Copy, Clone, PartialEq, Eq)]
enum Temp {
    /// Never used: free for either class.
    Unused,
    /// Free for the class with this index.
    Free(usize),
    /// Holding a live value.
    Busy,
}

/// Temporary registers in a segment tree that finds the lowest run of free registers of a
/// class in logarithmic time (a scan from register 0 per value was quadratic when many
/// values are live at once).
struct TempRegs {
    /// Leaves start at `size`; node `i` has children `2i`, `2i + 1`.
    nodes: Vec<RunNode>,
    size: usize,
}

/// Per class: the free run at a node's start, at its end, the longest within; and its length.
#[derive(Copy, Clone)]
struct RunNode {
    prefix: [usize; 2],
    suffix: [usize; 2],
    best: [usize; 2],
    len: usize,
}

impl RunNode {
    fn leaf(t: Temp) -> RunNode {
        let free = |c: usize| match t {
            Temp::Unused => 1,
            Temp::Free(k) if k == c => 1,
            _ => 0,
        };
        let f = [free(0), free(1)];
        RunNode {
            prefix: f,
            suffix: f,
            best: f,
            len: 1,
        }
    }

    fn join(a: &RunNode, b: &RunNode) -> RunNode {
        let mut n = RunNode {
            prefix: [0; 2],
            suffix: [0; 2],
            best: [0; 2],
            len: a.len + b.len,
        };
        for c in 0..2 {
            n.prefix[c] = if a.prefix[c] == a.len {
                a.len + b.prefix[c]
            } else {
                a.prefix[c]
            };
            n.suffix[c] = if b.suffix[c] == b.len {
                b.len + a.suffix[c]
            } else {
                b.suffix[c]
            };
            n.best[c] = a.best[c].max(b.best[c]).max(a.suffix[c] + b.prefix[c]);
        }
        n
    }
}

impl TempRegs {
    /// Room for `count` registers (the most an allocation can need), all unused.
    fn new(count: usize) -> TempRegs {
        let size = count.max(1).next_power_of_two();
        let mut nodes = vec![RunNode::leaf(Temp::Unused); 2 * size];
        for i in (1..size).rev() {
            nodes[i] = RunNode::join(&nodes[2 * i], &nodes[2 * i + 1]);
        }
        TempRegs { nodes, size }
    }

    fn set(&mut self, r: usize, t: Temp) {
        let mut i = self.size + r;
        self.nodes[i] = RunNode::leaf(t);
        while i > 1 {
            i /= 2;
            self.nodes[i] = RunNode::join(&self.nodes[2 * i], &self.nodes[2 * i + 1]);
        }
    }

    /// The lowest register starting `width` consecutive registers free for class `c`.
    fn lowest_run(&self, c: usize, width: usize) -> usize {
        let mut i = 1;
        let mut start = 0;
        // The room is enough for every interval at once, so a run always exists.
        debug_assert!(self.nodes[1].best[c] >= width);
        while i < self.size {
            let (l, r) = (&self.nodes[2 * i], &self.nodes[2 * i + 1]);
            if l.best[c] >= width {
                i *= 2;
            } else if l.suffix[c] + r.prefix[c] >= width {
                return start + l.len - l.suffix[c];
            } else {
                start += l.len;
                i = 2 * i + 1;
            }
        }
        start
    }
}

struct Emitter<'e> {
    f: &'e Function,
    zero_reg: Option<Reg>,
    code: Vec<Op>,
    prologue: Vec<Op>,
    locations: &'e Locations,
    registers: &'e Registers,
}

impl Emitter<'_> {
    /// The first register of `v`: its root's (a value with registers, a storage or a
    /// constant), offset by the components the aliases on the way skip.
    fn reg_of(&self, v: Value) -> Reg {
        let loc = &self.locations.loc;
        let mut cur = v;
        let mut off = 0u16;
        let root = loop {
            match loc[cur.0 as usize] {
                Loc::Value(src, o) => {
                    off += o;
                    cur = src;
                }
                Loc::Storage(s, o) => {
                    off += o;
                    break self.registers.storage(s);
                }
                Loc::Into(s) => break self.registers.storage(s),
                Loc::Const(c) => break self.registers.const_regs[c] as u16,
                Loc::Param(p) => break self.registers.param_regs[p] as u16,
                // Nothing reads it, so nothing asks where it is.
                Loc::Unused => break u16::MAX,
                Loc::Own => break self.registers.value_reg[cur.0 as usize],
            }
        };
        Reg(root.wrapping_add(off))
    }

    fn storage_reg(&self, s: Storage) -> u16 {
        self.registers.storage(s)
    }

    fn width(&self, v: Value) -> usize {
        self.f.ty(v).width()
    }

    fn mov(&mut self, ty: Type, d: Reg, a: Reg, n: usize, broadcast: bool) {
        if d == a && !broadcast {
            return;
        }
        if ty == Type::Bool {
            self.code.push(Op::MovMask { d, a });
        } else {
            let mut s = Shape::new(n as u8);
            if broadcast && n > 1 {
                s = s.with_broadcast(0);
            }
            self.code.push(Op::Mov { s, d, a });
        }
    }

    fn block(&mut self, b: &Block) {
        for s in b {
            match s {
                Stmt::Def(v) => self.def(*v),
                Stmt::Store(st, v, _) => {
                    let d = Reg(self.storage_reg(*st));
                    let a = self.reg_of(*v);
                    let ty = self.f.storage_ty(*st);
                    let bc = self.width(*v) == 1 && ty.width() > 1;
                    self.mov(ty, d, a, ty.width(), bc);
                }
                Stmt::If {
                    cond,
                    then,
                    otherwise,
                } => {
                    let m = self.reg_of(*cond);
                    let at = self.code.len();
                    self.code.push(Op::If { m, else_pc: 0 });
                    self.block(then);
                    if otherwise.is_empty() {
                        let end = self.code.len() as u32;
                        self.code[at] = Op::If { m, else_pc: end };
                        self.code.push(Op::EndIf {});
                    } else {
                        let el = self.code.len();
                        self.code[at] = Op::If {
                            m,
                            else_pc: el as u32,
                        };
                        self.code.push(Op::Else { end_pc: 0 });
                        self.block(otherwise);
                        let end = self.code.len() as u32;
                        self.code[el] = Op::Else { end_pc: end };
                        self.code.push(Op::EndIf {});
                    }
                }
                Stmt::Loop {
                    max,
                    header,
                    cond,
                    body,
                } => {
                    let at = self.code.len();
                    self.code.push(Op::Loop {
                        max: *max,
                        end_pc: 0,
                    });
                    self.block(header);
                    let test = self.code.len();
                    let m = self.reg_of(*cond);
                    self.code.push(Op::LoopIf { m, end_pc: 0 });
                    self.block(body);
                    let end = self.code.len() as u32;
                    self.code.push(Op::EndLoop {
                        head_pc: at as u32 + 1,
                    });
                    self.code[at] = Op::Loop {
                        max: *max,
                        end_pc: end,
                    };
                    self.code[test] = Op::LoopIf { m, end_pc: end };
                }
            }
        }
    }

    fn def(&mut self, v: Value) {
        if !matches!(self.locations.loc[v.0 as usize], Loc::Own | Loc::Into(_)) {
            return;
        }
        if self.locations.in_prologue[v.0 as usize] {
            std::mem::swap(&mut self.code, &mut self.prologue);
            self.def_ops(v);
            std::mem::swap(&mut self.code, &mut self.prologue);
        } else {
            self.def_ops(v);
        }
    }

    /// Emits the ops computing `v` into `self.code`.
    fn def_ops(&mut self, v: Value) {
        let d = self.reg_of(v);
        let data = self.f.value(v);
        let ty = data.ty;
        match &data.inst {
            Inst::Const(c) => {
                // Only boolean constants have registers of their own (see `codegen`).
                if let Some(z) = self.zero_reg {
                    self.code.push(if c[0] != 0.0 {
                        Op::Eq { d, a: z, b: z }
                    } else {
                        Op::Ne { d, a: z, b: z }
                    });
                }
            }
            Inst::Load(s) => {
                let a = Reg(self.storage_reg(*s));
                self.mov(ty, d, a, ty.width(), false);
            }
            // A parameter lives in its own registers (`Loc::Param`): no code.
            Inst::Param(_) => {}
            Inst::Swizzle(src, comps) => {
                let a = self.reg_of(*src);
                let bool_src = self.f.ty(*src) == Type::Bool;
                for (k, c) in comps.iter().enumerate() {
                    let t = if bool_src { Type::Bool } else { Type::Float };
                    self.mov(
                        t,
                        Reg(d.0.wrapping_add(k as u16)),
                        Reg(a.0.wrapping_add(*c as u16)),
                        1,
                        false,
                    );
                }
            }
            Inst::Construct(parts) => {
                let first = parts[0];
                if parts.len() == ty.width()
                    && parts.iter().all(|p| *p == first)
                    && self.width(first) == 1
                {
                    let a = self.reg_of(first);
                    self.mov(ty, d, a, ty.width(), true);
                    return;
                }
                let mut k = 0;
                for p in parts {
                    let w = self.width(*p).max(1);
                    let a = self.reg_of(*p);
                    self.mov(self.f.ty(*p), Reg(d.0.wrapping_add(k)), a, w, false);
                    k += w as u16;
                }
            }
            Inst::Texture(tex, uv, w) => {
                let uv = self.reg_of(*uv);
                let width = self.reg_of(*w);
                self.code.push(Op::Texture {
                    d,
                    tex: *tex,
                    uv,
                    width,
                });
            }
            Inst::Op(op, args) => self.op(*op, ty, d, args),
        }
    }

    fn op(&mut self, op: Opcode, ty: Type, d: Reg, args: &[Value]) {
        let r: SmallVec<[Reg; 3]> = args.iter().map(|a| self.reg_of(*a)).collect();
        if op == Opcode::Select && ty == Type::Bool {
            // Masks have no `sel`: m ? a : b == b ^ (m & (a ^ b)); d is disjoint from the
            // sources, so it can hold the partial results.
            let (m, a, b) = (r[0], r[1], r[2]);
            self.code.push(Op::Xor { d, a, b });
            self.code.push(Op::And { d, a: m, b: d });
            self.code.push(Op::Xor { d, a: b, b: d });
            return;
        }
        let widths: SmallVec<[usize; 3]> = args.iter().map(|a| self.width(*a)).collect();
        self.code.push(op.vm_op(d, &r, &widths, ty.width()));
    }
}

/// The root storage a value's location aliases, if any (through swizzle aliases).
fn storage_root(v: Value, loc: &[Loc]) -> Option<(Storage, u16)> {
    let mut cur = v;
    let mut off = 0;
    loop {
        match loc[cur.0 as usize] {
            Loc::Value(src, o) => {
                off += o;
                cur = src;
            }
            Loc::Storage(s, o) => return Some((s, off + o)),
            Loc::Into(s) => return Some((s, off)),
            _ => return None,
        }
    }
}

/// Step 2, last part: `v = op(…); store S, v` computes `op` into S directly when that is
/// unobservable: same block, `v` used no later than the store, nothing stores to or loads
/// from S in between, no value aliasing S is live across the definition except an operand
/// covering S exactly (component-wise ops read component c before writing it).
fn coalesce_stores(
    f: &Function,
    a: &Analysis,
    eff: &[usize],
    in_prologue: &[bool],
    loc: &mut [Loc],
) {
    // Store positions, in program order, with their block-local definitions.
    let touching = Touching::new(f, a, eff, loc);
    let loc0 = loc.to_vec();
    for &(v, s, store_pos) in &a.stored_defs {
        let vi = v.0 as usize;
        let d = f.value(v);
        // A prologue value has registers of its own; the code copies it.
        if loc[vi] != Loc::Own || in_prologue[vi] || !matches!(d.inst, Inst::Op(..)) {
            continue;
        }
        let sty = f.storage_ty(s);
        if d.ty.width() != sty.width() || class(d.ty) != class(sty) || eff[vi] != store_pos {
            continue;
        }
        let def = a.def[vi];
        if let Storage::Var(_) = s {
            if a.var_first.get(&s).is_none_or(|&first| first >= def) {
                continue;
            }
        }
        if a.stores
            .get(&s)
            .is_some_and(|st| any_in(st, def, store_pos))
        {
            continue;
        }
        let Inst::Op(_, args) = &d.inst else { continue };
        let Some(t) = touching.of.get(&s) else {
            loc[vi] = Loc::Into(s);
            continue;
        };
        // A copy or an alias of S made between the definition and the store would see v
        // early.
        if any_in(&t.defs, def, store_pos) {
            continue;
        }
        // An alias of S live across the definition would be overwritten early.
        let before = t.alias_defs.partition_point(|&p| p < def);
        let latest_end = before.checked_sub(1).map_or(0, |i| t.alias_max_end[i]);
        if latest_end > def {
            continue;
        }
        let mut ok = true;
        if latest_end == def {
            // Aliases of S whose last use is v's own op: operands of v or what operands alias
            // (a last use is a use by the op, or by an alias). Fine only as exact,
            // non-broadcast operands.
            for &x in args.iter() {
                let mut cur = x;
                loop {
                    let wi = cur.0 as usize;
                    if storage_root(cur, &loc0).is_some_and(|(r, _)| r == s)
                        && a.def[wi] < def
                        && eff[wi] == def
                    {
                        let exact = storage_root(cur, &loc0) == Some((s, 0))
                            && f.value(cur).ty.width() == sty.width();
                        if !exact || !args.contains(&cur) {
                            ok = false;
                        }
                    }
                    match loc0[wi] {
                        Loc::Value(src, _) => cur = src,
                        _ => break,
                    }
                }
            }
        }
        if ok {
            loc[vi] = Loc::Into(s);
        }
    }
}

/// For each storage, the values that read it or alias it (by the locations before stores are
/// coalesced: a coalesced store only adds values that no later candidate can see, since its
/// definition and store lie before that candidate's definition).
struct Touching {
    of: HashMap<Storage, Touch>,
}

#[derive(Default)]
struct Touch {
    /// Definition positions of every touching value, sorted.
    defs: Vec<usize>,
    /// Definition positions of the aliases (values located in the storage), sorted.
    alias_defs: Vec<usize>,
    /// `alias_max_end[i]`: the latest last use among the aliases up to `alias_defs[i]`.
    alias_max_end: Vec<usize>,
}

impl Touching {
    fn new(f: &Function, a: &Analysis, eff: &[usize], loc: &[Loc]) -> Touching {
        // Per storage: the definitions of all touching values; (definition, last use) of the
        // aliases.
        type Lists = (Vec<usize>, Vec<(usize, usize)>);
        let mut lists: HashMap<Storage, Lists> = HashMap::new();
        for (wi, wd) in f.values.iter().enumerate() {
            let w = Value(wi as u32);
            if let Some((root, _)) = storage_root(w, loc) {
                let e = lists.entry(root).or_default();
                e.0.push(a.def[wi]);
                e.1.push((a.def[wi], eff[wi]));
            } else if let (Inst::Load(l), Loc::Own) = (&wd.inst, loc[wi]) {
                lists.entry(*l).or_default().0.push(a.def[wi]);
            }
        }
        let of = lists
            .into_iter()
            .map(|(s, (mut defs, mut aliases))| {
                defs.sort_unstable();
                aliases.sort_unstable();
                let mut max_end = 0;
                let alias_max_end = aliases
                    .iter()
                    .map(|&(_, e)| {
                        max_end = max_end.max(e);
                        max_end
                    })
                    .collect();
                let alias_defs = aliases.iter().map(|&(d, _)| d).collect();
                (
                    s,
                    Touch {
                        defs,
                        alias_defs,
                        alias_max_end,
                    },
                )
            })
            .collect();
        Touching { of }
    }
}
