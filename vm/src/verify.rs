//! The verifier: the checks that make bytecode from anywhere safe and deterministic to run.
//!
//! [`verify`] turns a [`Program`] into a [`VerifiedProgram`], the only thing the interpreter
//! runs. A verified program
//!
//! * **cannot panic or index out of bounds** in the interpreter: every register of every operand
//!   (all `shape.n()` registers of a vector operand) exists and has the class the operand
//!   needs, every texture slot exists, and the structured control flow is well nested with
//!   every jump target pointing at its matching op, so the control stack never underflows and
//!   never outgrows [`VerifiedProgram::max_depth`] frames;
//! * **terminates within [`VerifiedProgram::cost_bound`] op executions** per packet: every
//!   loop has a bound of at most [`MAX_LOOP_ITERATIONS`] and exactly one `loopif` at its top
//!   level, which counts the bound down, and the static worst case is at most [`MAX_COST`];
//! * **is deterministic**: it never reads a temporary register before writing it on every
//!   path, so results do not depend on values a previous packet left behind, and no op reads
//!   a source register it has already overwritten (see *Overlap* below).
//!
//! # Rules
//!
//! *Registers.* A program has at most [`MAX_REGISTERS`] registers. Fields and constants must
//! lie inside the register file with the right class (float, or mask for `bool` fields); fields
//! do not share registers with each other or with constants; a constant register is listed once
//! and never written.
//!
//! *Shapes.* A component-wise op has `1..=4` components (`noise`, `fbm` and `mxcell`: `1..=3`;
//! the other MaterialX noises `2..=3`, [`Op::shape_counts`]), and
//! broadcast bits only on float sources the op has.
//!
//! *Overlap.* Component-wise ops read and write one component at a time, so a destination
//! range may coincide with a source range (same first register) or be disjoint from it, but
//! not overlap it partially, and a broadcast source may lie inside the destination only for one
//! component. `cross`, `refract`, `reflect`, `norm`, `dot`, `len`, the noises, the
//! comparisons, mask ops and host services read all their sources before writing anything, so
//! any overlap with them is fine; `faceforward` reads `i` and `nref` first but `n`
//! component by component, so only `n` follows the component-wise rule. The four
//! destinations of `light` must not overlap each other.
//!
//! *Control flow.* `if m, @e` … (`else @x` …) `endif`: `e` is the index of the matching `else`
//! (or of the `endif` when there is none) and `x` that of the `endif`. `loop max, @x` … `endloop
//! @h`: `x` is the index of the matching `endloop`, `h` the index just after the `loop`, and the
//! body holds exactly one `loopif m, @x` at its own level (not inside an `if` of the body).
//! Nesting is at most [`MAX_NESTING_DEPTH`] frames.
//!
//! *Cost.* The interpreter leaves a loop at its `loopif` once the counter, set to `max` on
//! entry and decremented by every `loopif` that continues, reaches zero, so each op of a loop
//! body runs at most `max + 1` times per entry. The bound is the sum over all ops of the
//! product of `max + 1` over the loops enclosing the op.
//!
//! *Prologue.* The ops of [`Program::prologue`] are computations on registers (no control
//! flow, no host service) checked as any op is (registers, classes, shapes, overlap); they read
//! only parameters, constants and registers an earlier prologue op wrote, and write no field,
//! constant or parameter. The registers the prologue writes are its *uniform registers*
//! ([`VerifiedProgram::uniform_registers`]): the code reads them and never writes them.
//!
//! *Definite assignment.* Constants, parameters, uniform registers and the fields marked `read`
//! (the host fills them) hold values on entry; every other register — temporaries and fields the program only writes —
//! must be written before it is read on every path. Writes in one branch of an `if` count
//! after the `endif` only if the other branch writes too; a loop body is checked from the state
//! at loop entry, and after the loop only the writes made before its `loopif` count (the ops
//! before the `loopif` always run once, for every lane that entered the loop).

use crate::op::{Kind, Op, Reg};
use crate::program::{Program, RegType};
use std::fmt;
use thiserror::Error;

/// The most registers a program may have (every register a 16-bit index can name).
pub const MAX_REGISTERS: usize = 1 << 16;
/// The largest `max` a `loop` may have.
pub const MAX_LOOP_ITERATIONS: u32 = 1 << 16;
/// The largest static worst-case number of op executions per packet
/// ([`VerifiedProgram::cost_bound`]).
pub const MAX_COST: u64 = 1 << 32;
/// The deepest nesting of `if` and `loop` frames (the interpreter keeps two masks per frame).
pub const MAX_NESTING_DEPTH: usize = 1024;

/// Why a program was rejected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Reason {
    /// The program has more registers than [`MAX_REGISTERS`].
    TooManyRegisters {
        /// Its register count.
        count: usize,
    },
    /// A field's registers do not all exist.
    FieldOutOfRange {
        /// The field.
        field: String,
    },
    /// A field register has the wrong class for the field's type.
    FieldClass {
        /// The field.
        field: String,
        /// The register.
        reg: u16,
        /// The class its type needs.
        expected: RegType,
    },
    /// Two fields have the same name.
    DuplicateField {
        /// The name.
        field: String,
    },
    /// Two fields share a register.
    FieldsOverlap {
        /// The first field.
        first: String,
        /// The second field.
        second: String,
        /// A register both use.
        reg: u16,
    },
    /// A constant's register does not exist.
    ConstOutOfRange {
        /// The register.
        reg: u16,
    },
    /// A constant's register is a mask register.
    ConstClass {
        /// The register.
        reg: u16,
    },
    /// Two constants name the same register.
    DuplicateConst {
        /// The register.
        reg: u16,
    },
    /// A constant's register belongs to a field.
    ConstIsField {
        /// The register.
        reg: u16,
        /// The field.
        field: String,
    },
    /// A component-wise op's component count is not in `1..=4`.
    ShapeCount {
        /// The count.
        n: usize,
    },
    /// A noise with more components than it takes ([`Op::shape_counts`]).
    ShapeTooWide {
        /// The count.
        n: usize,
        /// The most the op takes.
        max: usize,
    },
    /// A noise with fewer components than it takes (the MaterialX noises of 2-D and 3-D
    /// positions, [`Op::shape_counts`]).
    ShapeTooNarrow {
        /// The count.
        n: usize,
        /// The fewest the op takes.
        min: usize,
    },
    /// A broadcast bit for a float source the op does not have.
    StrayBroadcast {
        /// The float source index of the bit.
        source: usize,
    },
    /// An operand's registers do not all exist.
    RegisterOutOfRange {
        /// The operand's position in the op's text form, from 1 (the first after the mnemonic).
        operand: usize,
        /// Its first register.
        reg: u16,
        /// How many consecutive registers it spans.
        width: usize,
        /// The program's register count.
        count: usize,
    },
    /// An operand register has the wrong class.
    RegisterClass {
        /// The register.
        reg: u16,
        /// The class the operand needs.
        expected: RegType,
    },
    /// An op writes a constant register.
    WriteToConstant {
        /// The register.
        reg: u16,
    },
    /// An op writes a parameter register.
    WriteToParam {
        /// The register.
        reg: u16,
    },
    /// Two parameters have the same name.
    DuplicateParam {
        /// The parameter.
        param: String,
    },
    /// A parameter's value has the wrong number of components.
    ParamValue {
        /// The parameter.
        param: String,
        /// Its type's components.
        expected: usize,
        /// The values given.
        found: usize,
    },
    /// A parameter's registers do not exist.
    ParamOutOfRange {
        /// The parameter.
        param: String,
    },
    /// A parameter register has the wrong class for its type.
    ParamClass {
        /// The parameter.
        param: String,
        /// The register.
        reg: u16,
    },
    /// A parameter register belongs to a field, a constant or another parameter.
    ParamOverlaps {
        /// The parameter.
        param: String,
        /// The register.
        reg: u16,
    },
    /// A destination range overlaps a source range in a way that makes the op read a value
    /// it has already overwritten.
    SourceOverlapsDestination {
        /// The destination's first register.
        dst: u16,
        /// The source's first register.
        src: u16,
    },
    /// Two destinations of one op overlap.
    DestinationsOverlap {
        /// The first destination's first register.
        first: u16,
        /// The second destination's first register.
        second: u16,
    },
    /// A texture slot beyond the program's textures.
    TextureOutOfRange {
        /// The slot.
        slot: u16,
        /// The number of textures.
        count: usize,
    },
    /// A `loop` bound above [`MAX_LOOP_ITERATIONS`].
    LoopBoundTooLarge {
        /// The bound.
        max: u32,
    },
    /// More nested `if`/`loop` frames than [`MAX_NESTING_DEPTH`].
    NestingTooDeep,
    /// An `else`, `endif`, `loopif` or `endloop` with no open structure of its kind.
    Unopened {
        /// The op's mnemonic.
        closer: &'static str,
    },
    /// An `else`/`endif` closing a `loop`, or an `endloop` closing an `if`.
    WrongClose {
        /// The op's mnemonic.
        closer: &'static str,
        /// What is open: `"if"` or `"loop"`.
        open: &'static str,
        /// Where it was opened.
        at: usize,
    },
    /// A second `else` for one `if`.
    SecondElse {
        /// The first `else`.
        first: usize,
    },
    /// A jump target that is not the matching op.
    WrongTarget {
        /// The operand: `"else_pc"`, `"end_pc"` or `"head_pc"`.
        operand: &'static str,
        /// The value in the op.
        found: u32,
        /// The index of the matching op.
        expected: usize,
    },
    /// A `loopif` inside an `if` of the loop body.
    LoopIfInsideIf {
        /// The `if`.
        if_at: usize,
    },
    /// A second `loopif` in one loop.
    SecondLoopIf {
        /// The first one.
        first: usize,
    },
    /// A loop without a `loopif`, which would never stop.
    LoopWithoutLoopIf,
    /// An `if` or `loop` without its `endif`/`endloop`.
    Unclosed {
        /// `"if"` or `"loop"`.
        open: &'static str,
    },
    /// The worst-case op count is above [`MAX_COST`].
    CostTooHigh {
        /// The bound.
        bound: u64,
    },
    /// A temporary register read before it is written on every path.
    UninitializedRead {
        /// The register.
        reg: u16,
    },
    /// A field register read before it is written, of a field not marked `read` (the host
    /// would not fill it).
    FieldNotMarkedRead {
        /// The field.
        field: String,
        /// The register.
        reg: u16,
    },
    /// A prologue op that is control flow or calls a host service: the prologue is
    /// straight-line code over parameters and constants, run once per parameter block.
    PrologueOp {
        /// The op's mnemonic.
        mnemonic: &'static str,
    },
    /// A prologue op reads a register that is neither a parameter, a constant nor one the
    /// prologue wrote before (a field or a temporary of the code, which differ per lane).
    PrologueReadsVarying {
        /// The register.
        reg: u16,
    },
    /// A prologue op writes a field register (the prologue's results are uniform registers
    /// of their own; fields belong to the host and the code).
    PrologueWritesField {
        /// The register.
        reg: u16,
        /// The field.
        field: String,
    },
    /// The code writes a uniform register (one the prologue writes): it would hold values
    /// that differ per lane and per packet, and the next bind would not restore them.
    WriteToUniform {
        /// The register.
        reg: u16,
    },
}

fn class_name(c: RegType) -> &'static str {
    match c {
        RegType::Float => "float",
        RegType::Mask => "mask",
    }
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use Reason::*;
        match self {
            TooManyRegisters { count } => {
                write!(f, "{count} registers (at most {MAX_REGISTERS})")
            }
            FieldOutOfRange { field } => {
                write!(f, "field `{field}` lies outside the register file")
            }
            FieldClass {
                field,
                reg,
                expected,
            } => write!(
                f,
                "field `{field}` needs {} register r{reg}",
                class_name(*expected)
            ),
            DuplicateField { field } => write!(f, "field `{field}` is declared twice"),
            FieldsOverlap { first, second, reg } => {
                write!(f, "fields `{first}` and `{second}` share register r{reg}")
            }
            ConstOutOfRange { reg } => {
                write!(f, "constant register r{reg} is outside the register file")
            }
            ConstClass { reg } => write!(f, "constant register r{reg} is a mask register"),
            DuplicateConst { reg } => write!(f, "constant register r{reg} is listed twice"),
            ConstIsField { reg, field } => {
                write!(f, "constant register r{reg} belongs to field `{field}`")
            }
            ShapeCount { n } => write!(f, "component count {n} (must be 1 to 4)"),
            ShapeTooWide { n, max } => {
                write!(f, "component count {n} (this op takes 1 to {max})")
            }
            ShapeTooNarrow { n, min } => {
                write!(f, "component count {n} (this op takes {min} to 3)")
            }
            StrayBroadcast { source } => write!(
                f,
                "broadcast bit for float source {source}, which the op does not have"
            ),
            RegisterOutOfRange {
                operand,
                reg,
                width,
                count,
            } => write!(
                f,
                "operand {operand} (r{reg}, {width} register{}) is outside the {count} registers",
                if *width == 1 { "" } else { "s" }
            ),
            RegisterClass { reg, expected } => {
                write!(f, "r{reg} is not a {} register", class_name(*expected))
            }
            WriteToConstant { reg } => write!(f, "writes constant register r{reg}"),
            WriteToParam { reg } => write!(f, "writes parameter register r{reg}"),
            DuplicateParam { param } => write!(f, "parameter `{param}` is declared twice"),
            ParamValue {
                param,
                expected,
                found,
            } => write!(
                f,
                "parameter `{param}` has {found} values for its {expected} components"
            ),
            ParamOutOfRange { param } => {
                write!(f, "the registers of parameter `{param}` are outside the register file")
            }
            ParamClass { param, reg } => {
                write!(f, "register r{reg} of parameter `{param}` has the wrong class")
            }
            ParamOverlaps { param, reg } => write!(
                f,
                "register r{reg} of parameter `{param}` belongs to a field, a constant or \
                 another parameter"
            ),
            SourceOverlapsDestination { dst, src } => write!(
                f,
                "destination r{dst} overlaps source r{src} (the op would read a component it \
                 already overwrote)"
            ),
            DestinationsOverlap { first, second } => {
                write!(f, "destinations r{first} and r{second} overlap")
            }
            TextureOutOfRange { slot, count } => {
                write!(f, "texture slot t{slot} (the program has {count} textures)")
            }
            LoopBoundTooLarge { max } => write!(
                f,
                "loop bound {max} is above the limit {MAX_LOOP_ITERATIONS}"
            ),
            NestingTooDeep => write!(
                f,
                "if/loop nesting deeper than {MAX_NESTING_DEPTH} frames"
            ),
            Unopened { closer } => write!(f, "`{closer}` without an open structure"),
            WrongClose { closer, open, at } => {
                write!(f, "`{closer}` inside the `{open}` opened at op {at}")
            }
            SecondElse { first } => write!(f, "second `else` (the first is op {first})"),
            WrongTarget {
                operand,
                found,
                expected,
            } => write!(
                f,
                "{operand} is @{found}, the matching op is @{expected}"
            ),
            LoopIfInsideIf { if_at } => write!(
                f,
                "`loopif` inside the `if` at op {if_at} (it must be at the loop's own level)"
            ),
            SecondLoopIf { first } => {
                write!(f, "second `loopif` in one loop (the first is op {first})")
            }
            LoopWithoutLoopIf => write!(f, "loop without a `loopif`: it would never end"),
            Unclosed { open } => write!(f, "`{open}` is never closed"),
            CostTooHigh { bound } => write!(
                f,
                "worst case of {bound} op executions per packet (the limit is {MAX_COST})"
            ),
            UninitializedRead { reg } => write!(
                f,
                "reads r{reg} before it is written on every path"
            ),
            FieldNotMarkedRead { field, reg } => write!(
                f,
                "reads r{reg} of field `{field}` before writing it, but the field is not marked read"
            ),
            PrologueOp { mnemonic } => write!(
                f,
                "`{mnemonic}` in the prologue (it holds only computations on registers: no \
                 control flow, no host service)"
            ),
            PrologueReadsVarying { reg } => write!(
                f,
                "the prologue reads r{reg}, which is not a parameter, a constant or a register \
                 the prologue wrote before"
            ),
            PrologueWritesField { reg, field } => write!(
                f,
                "the prologue writes r{reg} of field `{field}`"
            ),
            WriteToUniform { reg } => write!(
                f,
                "writes r{reg}, a uniform register (the prologue's result)"
            ),
        }
    }
}

/// Why a program was rejected: the op index (if any), its section and the reason.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{}: {reason}", match (.op, .prologue) {
    (Some(i), false) => format!("op {i}"),
    (Some(i), true) => format!("prologue op {i}"),
    (None, _) => "program".to_string(),
})]
pub struct VerifyError {
    /// Index of the offending op (in [`Program::code`], or in [`Program::prologue`] when
    /// `prologue` is set), `None` for program-level problems.
    pub op: Option<usize>,
    /// The op is one of the prologue's.
    pub prologue: bool,
    /// What is wrong.
    pub reason: Reason,
}

fn err<T>(op: Option<usize>, reason: Reason) -> Result<T, VerifyError> {
    Err(VerifyError {
        op,
        prologue: false,
        reason,
    })
}

fn prologue_err<T>(op: usize, reason: Reason) -> Result<T, VerifyError> {
    Err(VerifyError {
        op: Some(op),
        prologue: true,
        reason,
    })
}

/// A program that passed [`verify`]: the interpreter runs only these.
#[derive(Clone, Debug)]
pub struct VerifiedProgram {
    program: Program,
    max_depth: usize,
    cost_bound: u64,
    /// The field registers as maximal runs `start..end`: the ones [`Packet::bind`] zeroes.
    ///
    /// [`Packet::bind`]: crate::Packet::bind
    field_runs: Vec<std::ops::Range<usize>>,
    /// The registers the prologue writes, in increasing order.
    uniform_regs: Vec<Reg>,
    /// Their values for the program's own parameter values (what [`Packet::bind`] fills).
    ///
    /// [`Packet::bind`]: crate::Packet::bind
    uniform_values: Vec<f32>,
}

impl VerifiedProgram {
    /// This program with the values of the parameters `values` names as its own (what
    /// [`Packet::bind`](crate::Packet::bind) fills): one graph's program given a material's
    /// values. Names the program has no parameter of are skipped (the optimizer drops
    /// parameters nothing reads); a value of the wrong length is an error.
    pub fn with_param_values<'v>(
        &self,
        values: impl IntoIterator<Item = (&'v str, &'v [f32])>,
    ) -> Result<VerifiedProgram, crate::ParamError> {
        let mut out = self.clone();
        for (name, value) in values {
            let Some(slot) = out.program.params.iter_mut().find(|s| s.name == name) else {
                continue;
            };
            slot.check(value)?;
            slot.value.copy_from_slice(value);
        }
        // The prologue runs once here, for every packet bound to the program later.
        let own = crate::ParamBlock::of(&out.program);
        let mut scratch = Vec::new();
        out.uniform_values = out.eval_prologue(own.values(), &mut scratch).to_vec();
        Ok(out)
    }

    /// Runs the prologue for the parameter values `params` (one float per component, in the
    /// order of [`Program::params`]; booleans 0 or 1) on one lane in `scratch` (grown to the
    /// register count) and returns the values of the [uniform
    /// registers](VerifiedProgram::uniform_registers), in their order. The interpreter's own
    /// handlers compute them, so they are the bits every lane of a packet would compute.
    /// `params` must hold [`Program::param_components`] values.
    pub(crate) fn eval_prologue<'s>(&self, params: &[f32], scratch: &'s mut Vec<f32>) -> &'s [f32] {
        let p = &self.program;
        scratch.resize(p.regs.len(), 0.0);
        if p.prologue.is_empty() {
            return &scratch[..0];
        }
        for &(r, v) in &p.consts {
            scratch[r.index()] = v;
        }
        let mut offset = 0;
        for slot in &p.params {
            let n = slot.ty.components();
            let mask = slot.ty == crate::FieldType::Bool;
            for (k, &x) in params[offset..offset + n].iter().enumerate() {
                scratch[slot.reg.index() + k] = if mask {
                    crate::packet::mask_value(x != 0.0)
                } else {
                    x
                };
            }
            offset += n;
        }
        crate::interp::run_uniform(&p.prologue, scratch);
        // Gathered to the front: the uniform registers are sorted, each at or after its slot.
        for (k, r) in self.uniform_regs.iter().enumerate() {
            scratch[k] = scratch[r.index()];
        }
        &scratch[..self.uniform_regs.len()]
    }

    /// The registers the prologue writes, in increasing order: the same value in every lane
    /// of a bound packet, never written by the code.
    pub fn uniform_registers(&self) -> &[Reg] {
        &self.uniform_regs
    }

    /// The values of the [uniform registers](VerifiedProgram::uniform_registers) for the
    /// program's own parameter values, in their order (computed once, when the program was
    /// verified or given its values).
    pub fn uniform_values(&self) -> &[f32] {
        &self.uniform_values
    }

    /// The verified program.
    pub fn program(&self) -> &Program {
        &self.program
    }
    /// The verified program, by value.
    pub fn into_program(self) -> Program {
        self.program
    }
    /// The deepest nesting of `if`/`loop` frames in the code.
    pub fn max_depth(&self) -> usize {
        self.max_depth
    }
    /// An upper bound of the ops one packet executes (see the module documentation).
    pub fn cost_bound(&self) -> u64 {
        self.cost_bound
    }
    /// The cost bound with each op weighted: the sum over all ops of `weight(op)` times the
    /// product of `max + 1` over the loops enclosing the op (saturating). With a weight of 1
    /// for every op this is [`VerifiedProgram::cost_bound`]; with 1 for `trace` and 0 for
    /// everything else it bounds the `trace` calls one lane makes per run.
    pub fn weighted_cost_bound(&self, weight: impl Fn(&Op) -> u64) -> u64 {
        weighted_cost(&self.program.code, weight)
    }
    /// The registers that belong to fields, as maximal runs of consecutive registers in
    /// increasing order (what [`Packet::bind`](crate::Packet::bind) zeroes).
    pub fn field_runs(&self) -> &[std::ops::Range<usize>] {
        &self.field_runs
    }
}

/// Checks `program` against every rule of the module documentation and returns it as a
/// [`VerifiedProgram`], or the first violation found (program-level checks first, then the
/// ops in order, then definite assignment).
///
/// ```
/// use poxel_vm::verify::Reason;
/// use poxel_vm::{verify, Program};
///
/// let ok: Program = ".regs 2\n.const r0 0.5\nadd.1 r1, r0, r0".parse().unwrap();
/// let verified = verify(ok).unwrap();
/// assert_eq!((verified.max_depth(), verified.cost_bound()), (0, 1));
///
/// let bad: Program = ".regs 2\n.const r0 0.5\nadd.1 r0, r1, r1".parse().unwrap();
/// let e = verify(bad).unwrap_err();
/// assert_eq!((e.op, &e.reason), (Some(0), &Reason::WriteToConstant { reg: 0 }));
/// assert_eq!(e.to_string(), "op 0: writes constant register r0");
/// ```
pub fn verify(program: Program) -> Result<VerifiedProgram, VerifyError> {
    let mut owners = check_layout(&program)?;
    let uniform_regs = check_prologue(&program, &owners)?;
    for r in &uniform_regs {
        owners[r.index()] = Owner::Uniform;
    }
    let (max_depth, cost_bound) = check_code(&program, &owners)?;
    check_assignment(&program, &owners)?;
    let mut field_runs: Vec<std::ops::Range<usize>> = Vec::new();
    for (r, owner) in owners.iter().enumerate() {
        if !matches!(owner, Owner::Field(_)) {
            continue;
        }
        match field_runs.last_mut() {
            Some(run) if run.end == r => run.end = r + 1,
            _ => field_runs.push(r..r + 1),
        }
    }
    let mut verified = VerifiedProgram {
        program,
        max_depth,
        cost_bound,
        field_runs,
        uniform_regs,
        uniform_values: Vec::new(),
    };
    let own = crate::ParamBlock::of(&verified.program);
    let mut scratch = Vec::new();
    verified.uniform_values = verified.eval_prologue(own.values(), &mut scratch).to_vec();
    Ok(verified)
}

/// Checks the prologue: pure straight-line ops (each checked as any op is) that read only
/// parameters, constants and registers the prologue wrote before, and write no field.
/// Returns the registers it writes, in increasing order.
fn check_prologue(p: &Program, owners: &[Owner]) -> Result<Vec<Reg>, VerifyError> {
    let mut written = vec![false; p.regs.len()];
    for (i, op) in p.prologue.iter().enumerate() {
        if op.is_control() || op.service() != crate::Services::NONE {
            return prologue_err(
                i,
                Reason::PrologueOp {
                    mnemonic: op.mnemonic(),
                },
            );
        }
        check_operands(p, owners, op).or_else(|reason| prologue_err(i, reason))?;
        let regs = ranges(op);
        for r in regs.iter().filter(|r| !r.kind.is_def()) {
            let varying = (r.start..r.start + r.width)
                .find(|&x| !written[x] && !matches!(owners[x], Owner::Const | Owner::Param(_)));
            if let Some(reg) = varying {
                return prologue_err(i, Reason::PrologueReadsVarying { reg: reg as u16 });
            }
        }
        for r in regs.iter().filter(|r| r.kind.is_def()) {
            for x in r.start..r.start + r.width {
                if let Owner::Field(fi) = owners[x] {
                    let field = p.fields[fi].name.clone();
                    return prologue_err(
                        i,
                        Reason::PrologueWritesField {
                            reg: x as u16,
                            field,
                        },
                    );
                }
                written[x] = true;
            }
        }
    }
    Ok((0..written.len())
        .filter(|&r| written[r])
        .map(|r| Reg(r as u16))
        .collect())
}

/// What a register is, for the checks that care.
#[derive(Copy, Clone, PartialEq, Eq)]
enum Owner {
    Temporary,
    /// Field number `i`.
    Field(usize),
    Const,
    Param(usize),
    /// Written by the prologue.
    Uniform,
}

/// Checks the register file, fields and constants; returns the owner of every register.
fn check_layout(p: &Program) -> Result<Vec<Owner>, VerifyError> {
    let count = p.regs.len();
    if count > MAX_REGISTERS {
        return err(None, Reason::TooManyRegisters { count });
    }
    let mut owners = vec![Owner::Temporary; count];
    let mut names = std::collections::HashSet::new();
    for (fi, field) in p.fields.iter().enumerate() {
        if !names.insert(field.name.as_str()) {
            return err(
                None,
                Reason::DuplicateField {
                    field: field.name.clone(),
                },
            );
        }
        let start = field.reg.index();
        if start + field.ty.components() > count {
            return err(
                None,
                Reason::FieldOutOfRange {
                    field: field.name.clone(),
                },
            );
        }
        let span = start..start + field.ty.components();
        for (r, (class, owner)) in p.regs[span.clone()]
            .iter()
            .zip(&mut owners[span])
            .enumerate()
        {
            let r = start + r;
            if *class != field.ty.reg_type() {
                return err(
                    None,
                    Reason::FieldClass {
                        field: field.name.clone(),
                        reg: r as u16,
                        expected: field.ty.reg_type(),
                    },
                );
            }
            if let Owner::Field(other) = *owner {
                return err(
                    None,
                    Reason::FieldsOverlap {
                        first: p.fields[other].name.clone(),
                        second: field.name.clone(),
                        reg: r as u16,
                    },
                );
            }
            *owner = Owner::Field(fi);
        }
    }
    for &(reg, _) in &p.consts {
        let r = reg.index();
        if r >= count {
            return err(None, Reason::ConstOutOfRange { reg: reg.0 });
        }
        if p.regs[r] != RegType::Float {
            return err(None, Reason::ConstClass { reg: reg.0 });
        }
        match owners[r] {
            Owner::Const => return err(None, Reason::DuplicateConst { reg: reg.0 }),
            Owner::Field(fi) => {
                return err(
                    None,
                    Reason::ConstIsField {
                        reg: reg.0,
                        field: p.fields[fi].name.clone(),
                    },
                )
            }
            // Parameters are placed after the constants (and checked against them there).
            Owner::Temporary | Owner::Param(_) | Owner::Uniform => owners[r] = Owner::Const,
        }
    }
    let mut param_names = std::collections::HashSet::new();
    for (pi, param) in p.params.iter().enumerate() {
        let bad = |reason| err(None, reason);
        if !param_names.insert(param.name.as_str()) {
            return bad(Reason::DuplicateParam {
                param: param.name.clone(),
            });
        }
        let n = param.ty.components();
        if param.value.len() != n {
            return bad(Reason::ParamValue {
                param: param.name.clone(),
                expected: n,
                found: param.value.len(),
            });
        }
        let start = param.reg.index();
        if start + n > count {
            return bad(Reason::ParamOutOfRange {
                param: param.name.clone(),
            });
        }
        let regs = &p.regs[start..start + n];
        for (k, (class, owner)) in regs.iter().zip(&mut owners[start..start + n]).enumerate() {
            let reg = (start + k) as u16;
            if *class != param.ty.reg_type() {
                let param = param.name.clone();
                return bad(Reason::ParamClass { param, reg });
            }
            if *owner != Owner::Temporary {
                let param = param.name.clone();
                return bad(Reason::ParamOverlaps { param, reg });
            }
            *owner = Owner::Param(pi);
        }
    }
    Ok(owners)
}

/// An open structure during [`check_code`].
enum Frame {
    If { at: usize, else_at: Option<usize> },
    Loop { at: usize, loop_if: Option<usize> },
}

/// Checks every op on its own and the control structure; returns the deepest nesting and
/// the cost bound.
fn check_code(p: &Program, owners: &[Owner]) -> Result<(usize, u64), VerifyError> {
    let mut stack: Vec<Frame> = Vec::new();
    let mut max_depth = 0;
    for (i, op) in p.code.iter().enumerate() {
        check_operands(p, owners, op).map_err(|reason| VerifyError {
            op: Some(i),
            prologue: false,
            reason,
        })?;
        let at = Some(i);
        match *op {
            Op::If { .. } | Op::Loop { .. } => {
                if stack.len() == MAX_NESTING_DEPTH {
                    return err(at, Reason::NestingTooDeep);
                }
                stack.push(match *op {
                    Op::Loop { max, .. } => {
                        if max > MAX_LOOP_ITERATIONS {
                            return err(at, Reason::LoopBoundTooLarge { max });
                        }
                        Frame::Loop {
                            at: i,
                            loop_if: None,
                        }
                    }
                    _ => Frame::If {
                        at: i,
                        else_at: None,
                    },
                });
                max_depth = max_depth.max(stack.len());
            }
            Op::Else { .. } => match stack.last_mut() {
                None => return err(at, Reason::Unopened { closer: "else" }),
                Some(Frame::Loop { at: l, .. }) => {
                    return err(
                        at,
                        Reason::WrongClose {
                            closer: "else",
                            open: "loop",
                            at: *l,
                        },
                    )
                }
                Some(Frame::If {
                    else_at: Some(first),
                    ..
                }) => return err(at, Reason::SecondElse { first: *first }),
                Some(Frame::If { else_at, .. }) => *else_at = Some(i),
            },
            Op::EndIf {} => match stack.pop() {
                None => return err(at, Reason::Unopened { closer: "endif" }),
                Some(Frame::Loop { at: l, .. }) => {
                    return err(
                        at,
                        Reason::WrongClose {
                            closer: "endif",
                            open: "loop",
                            at: l,
                        },
                    )
                }
                Some(Frame::If { at: if_at, else_at }) => {
                    let Op::If { else_pc, .. } = p.code[if_at] else {
                        unreachable!("an if frame is opened by an if");
                    };
                    target(if_at, "else_pc", else_pc, else_at.unwrap_or(i))?;
                    if let Some(e) = else_at {
                        let Op::Else { end_pc } = p.code[e] else {
                            unreachable!("else_at is an else");
                        };
                        target(e, "end_pc", end_pc, i)?;
                    }
                }
            },
            Op::LoopIf { .. } => {
                let in_loop = stack.iter().any(|f| matches!(f, Frame::Loop { .. }));
                match stack.last_mut() {
                    Some(Frame::Loop {
                        loop_if: Some(first),
                        ..
                    }) => return err(at, Reason::SecondLoopIf { first: *first }),
                    Some(Frame::Loop { loop_if, .. }) => *loop_if = Some(i),
                    Some(Frame::If { at: if_at, .. }) if in_loop => {
                        return err(at, Reason::LoopIfInsideIf { if_at: *if_at })
                    }
                    _ => return err(at, Reason::Unopened { closer: "loopif" }),
                }
            }
            Op::EndLoop { head_pc } => match stack.pop() {
                None => return err(at, Reason::Unopened { closer: "endloop" }),
                Some(Frame::If { at: if_at, .. }) => {
                    return err(
                        at,
                        Reason::WrongClose {
                            closer: "endloop",
                            open: "if",
                            at: if_at,
                        },
                    )
                }
                Some(Frame::Loop {
                    at: loop_at,
                    loop_if,
                    ..
                }) => {
                    let Op::Loop { end_pc, .. } = p.code[loop_at] else {
                        unreachable!("a loop frame is opened by a loop");
                    };
                    target(loop_at, "end_pc", end_pc, i)?;
                    target(i, "head_pc", head_pc, loop_at + 1)?;
                    let Some(li) = loop_if else {
                        return err(Some(loop_at), Reason::LoopWithoutLoopIf);
                    };
                    let Op::LoopIf { end_pc, .. } = p.code[li] else {
                        unreachable!("loop_if is a loopif");
                    };
                    target(li, "end_pc", end_pc, i)?;
                }
            },
            _ => {}
        }
    }
    if let Some(frame) = stack.last() {
        let (open, at) = match frame {
            Frame::If { at, .. } => ("if", *at),
            Frame::Loop { at, .. } => ("loop", *at),
        };
        return err(Some(at), Reason::Unclosed { open });
    }
    // The structure is well nested now, which is what the weighted walk relies on.
    let cost = weighted_cost(&p.code, |_| 1);
    if cost > MAX_COST {
        return err(None, Reason::CostTooHigh { bound: cost });
    }
    Ok((max_depth, cost))
}

/// The sum over `code` of `weight(op)` times the product of `max + 1` over the loops
/// enclosing the op (a `loop` op itself counts outside its loop, its `endloop` inside), for
/// well-nested code (checked by [`check_code`]).
fn weighted_cost(code: &[Op], weight: impl Fn(&Op) -> u64) -> u64 {
    let mut multipliers: Vec<u64> = Vec::new();
    let mut cost: u64 = 0;
    for op in code {
        let multiplier = multipliers.last().copied().unwrap_or(1);
        cost = cost.saturating_add(multiplier.saturating_mul(weight(op)));
        match *op {
            Op::Loop { max, .. } => {
                multipliers.push(multiplier.saturating_mul(max as u64 + 1));
            }
            Op::EndLoop { .. } => {
                multipliers.pop();
            }
            _ => {}
        }
    }
    cost
}

/// Checks that jump operand `operand` of op `at` holds `expected`.
fn target(
    at: usize,
    operand: &'static str,
    found: u32,
    expected: usize,
) -> Result<(), VerifyError> {
    if found as usize != expected {
        return err(
            Some(at),
            Reason::WrongTarget {
                operand,
                found,
                expected,
            },
        );
    }
    Ok(())
}

/// A register operand with its extent.
#[derive(Copy, Clone)]
struct Range {
    kind: Kind,
    start: usize,
    width: usize,
    /// For `FS` operands: its index among the op's float sources.
    float_source: Option<usize>,
    broadcast: bool,
}

impl Range {
    fn overlaps(&self, other: &Range) -> bool {
        self.start < other.start + other.width && other.start < self.start + self.width
    }
}

/// The register operands of `op` in table order (the op's shape must be valid).
fn ranges(op: &Op) -> smallvec::SmallVec<[Range; 8]> {
    let shape = op.shape();
    let mut fs = 0;
    let mut out = smallvec::SmallVec::new();
    for o in op.operands().iter().filter(|o| o.kind.is_reg()) {
        let (float_source, broadcast) = if o.kind == Kind::FS {
            fs += 1;
            (Some(fs - 1), shape.broadcast(fs - 1))
        } else {
            (None, false)
        };
        out.push(Range {
            kind: o.kind,
            start: o.value as usize,
            width: o.kind.width(shape, broadcast),
            float_source,
            broadcast,
        });
    }
    out
}

/// Checks one op's shape, registers, texture slot and overlaps.
fn check_operands(p: &Program, owners: &[Owner], op: &Op) -> Result<(), Reason> {
    let operands = op.operands();
    if operands.iter().any(|o| o.kind == Kind::Shape) {
        let shape = op.shape();
        let n = shape.n();
        if !(1..=4).contains(&n) {
            return Err(Reason::ShapeCount { n });
        }
        let counts = op.shape_counts();
        if n > *counts.end() {
            return Err(Reason::ShapeTooWide {
                n,
                max: *counts.end(),
            });
        }
        if n < *counts.start() {
            return Err(Reason::ShapeTooNarrow {
                n,
                min: *counts.start(),
            });
        }
        let float_sources = operands.iter().filter(|o| o.kind == Kind::FS).count();
        if let Some(source) = (float_sources..5).find(|&s| shape.broadcast(s)) {
            return Err(Reason::StrayBroadcast { source });
        }
    }
    let count = p.regs.len();
    let regs = ranges(op);
    for (operand, r) in regs.iter().enumerate() {
        if r.start + r.width > count {
            return Err(Reason::RegisterOutOfRange {
                operand: text_position(op, operand),
                reg: r.start as u16,
                width: r.width,
                count,
            });
        }
        let expected = if r.kind.is_mask() {
            RegType::Mask
        } else {
            RegType::Float
        };
        if let Some(bad) = (r.start..r.start + r.width).find(|&x| p.regs[x] != expected) {
            return Err(Reason::RegisterClass {
                reg: bad as u16,
                expected,
            });
        }
        if r.kind.is_def() {
            if let Some(c) = (r.start..r.start + r.width).find(|&x| owners[x] == Owner::Const) {
                return Err(Reason::WriteToConstant { reg: c as u16 });
            }
            if let Some(c) =
                (r.start..r.start + r.width).find(|&x| matches!(owners[x], Owner::Param(_)))
            {
                return Err(Reason::WriteToParam { reg: c as u16 });
            }
            if let Some(c) = (r.start..r.start + r.width).find(|&x| owners[x] == Owner::Uniform) {
                return Err(Reason::WriteToUniform { reg: c as u16 });
            }
        }
    }
    if let Op::Texture { tex, .. } = *op {
        if tex as usize >= p.textures.len() {
            return Err(Reason::TextureOutOfRange {
                slot: tex,
                count: p.textures.len(),
            });
        }
    }
    check_overlap(op, &regs)
}

/// The position in the op's text form (operands after the mnemonic, from 1) of its
/// `reg_index`-th register operand (from 0).
fn text_position(op: &Op, reg_index: usize) -> usize {
    op.operands()
        .iter()
        .filter(|o| o.kind != Kind::Shape)
        .enumerate()
        .filter(|(_, o)| o.kind.is_reg())
        .nth(reg_index)
        .map_or(reg_index, |(pos, _)| pos)
        + 1
}

/// Checks that no op reads a register it has already overwritten, and that the destinations
/// of `light` are disjoint (see *Overlap* in the module documentation).
fn check_overlap(op: &Op, regs: &[Range]) -> Result<(), Reason> {
    let dsts: smallvec::SmallVec<[&Range; 4]> = regs.iter().filter(|r| r.kind.is_def()).collect();
    for (k, a) in dsts.iter().enumerate() {
        if let Some(b) = dsts[k + 1..].iter().find(|b| a.overlaps(b)) {
            return Err(Reason::DestinationsOverlap {
                first: a.start as u16,
                second: b.start as u16,
            });
        }
    }
    // Which float sources an op reads component by component, interleaved with its writes.
    let stepwise = |source: usize| match op {
        Op::Normalize { .. } | Op::Reflect { .. } => false,
        Op::Faceforward { .. } => source == 0,
        _ => true,
    };
    for d in dsts.iter().filter(|d| d.kind == Kind::FD && d.width > 1) {
        for s in regs.iter() {
            let Some(source) = s.float_source else {
                continue;
            };
            if !stepwise(source) || !d.overlaps(s) {
                continue;
            }
            // Same first register: component c reads register c before writing it. A
            // broadcast source inside the destination is overwritten before later components
            // read it.
            if s.broadcast || s.start != d.start {
                return Err(Reason::SourceOverlapsDestination {
                    dst: d.start as u16,
                    src: s.start as u16,
                });
            }
        }
    }
    Ok(())
}

/// A set of registers.
#[derive(Clone, PartialEq)]
struct RegSet(Vec<u64>);

impl RegSet {
    fn new(count: usize) -> RegSet {
        RegSet(vec![0; count.div_ceil(64)])
    }
    fn contains(&self, r: usize) -> bool {
        self.0[r / 64] & (1 << (r % 64)) != 0
    }
    fn insert(&mut self, r: usize) {
        self.0[r / 64] |= 1 << (r % 64);
    }
    fn intersect(&mut self, other: &RegSet) {
        for (a, b) in self.0.iter_mut().zip(&other.0) {
            *a &= b;
        }
    }
}

/// An open structure during [`check_assignment`].
enum AssignFrame {
    If {
        /// The registers assigned when the `if` was entered.
        entry: RegSet,
        /// The registers assigned at the end of the `then` part, once its `else` is reached.
        then_part: Option<RegSet>,
    },
    Loop {
        /// The registers assigned when the `loopif` is first reached.
        at_loop_if: Option<RegSet>,
    },
}

/// Definite assignment (the code's structure must already be verified).
fn check_assignment(p: &Program, owners: &[Owner]) -> Result<(), VerifyError> {
    let mut assigned = RegSet::new(p.regs.len());
    for (r, owner) in owners.iter().enumerate() {
        let input = match *owner {
            Owner::Const | Owner::Param(_) | Owner::Uniform => true,
            Owner::Field(fi) => p.fields[fi].read,
            Owner::Temporary => false,
        };
        if input {
            assigned.insert(r);
        }
    }
    let mut stack: Vec<AssignFrame> = Vec::new();
    for (i, op) in p.code.iter().enumerate() {
        for r in ranges(op).iter().filter(|r| !r.kind.is_def()) {
            if let Some(reg) = (r.start..r.start + r.width).find(|&x| !assigned.contains(x)) {
                let reason = match owners[reg] {
                    Owner::Field(fi) => Reason::FieldNotMarkedRead {
                        field: p.fields[fi].name.clone(),
                        reg: reg as u16,
                    },
                    _ => Reason::UninitializedRead { reg: reg as u16 },
                };
                return err(Some(i), reason);
            }
        }
        for r in ranges(op).iter().filter(|r| r.kind.is_def()) {
            for x in r.start..r.start + r.width {
                assigned.insert(x);
            }
        }
        match op {
            Op::If { .. } => stack.push(AssignFrame::If {
                entry: assigned.clone(),
                then_part: None,
            }),
            Op::Else { .. } => {
                if let Some(AssignFrame::If { entry, then_part }) = stack.last_mut() {
                    *then_part = Some(std::mem::replace(&mut assigned, entry.clone()));
                }
            }
            Op::EndIf {} => {
                if let Some(AssignFrame::If { entry, then_part }) = stack.pop() {
                    match then_part {
                        Some(t) => assigned.intersect(&t),
                        None => assigned = entry,
                    }
                }
            }
            Op::Loop { .. } => stack.push(AssignFrame::Loop { at_loop_if: None }),
            Op::LoopIf { .. } => {
                if let Some(AssignFrame::Loop { at_loop_if }) = stack.last_mut() {
                    *at_loop_if = Some(assigned.clone());
                }
            }
            Op::EndLoop { .. } => {
                if let Some(AssignFrame::Loop {
                    at_loop_if: Some(s),
                }) = stack.pop()
                {
                    assigned = s;
                }
            }
            _ => {}
        }
    }
    Ok(())
}
