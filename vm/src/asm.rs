//! [`Assembler`]: a small helper to build [`Program`]s by hand — for embedders, tests and
//! benchmarks that do not go through the compiler.
//!
//! ```
//! use poxel_vm::{asm::Assembler, FieldType, Op, Packet, Shape, TestHost, Vm, verify};
//!
//! let mut a = Assembler::new();
//! let uv = a.field("uv", FieldType::Vec2);
//! let c = a.field("C", FieldType::Color);
//! let half = a.constant(0.5);
//! // C = (uv.x * 0.5, uv.x * 0.5, uv.x * 0.5)
//! a.push(Op::Mul { s: Shape::new(3).with_broadcast(0).with_broadcast(1), d: c, a: uv, b: half });
//! let program = verify(a.finish()).unwrap();
//!
//! let mut packet = Packet::new(&program, 8).unwrap();
//! let uv_slot = program.program().field("uv").unwrap().clone();
//! packet.set(&uv_slot, 3, &[0.25, 0.0]);
//! Vm::new().run(&program, &mut packet, &mut TestHost::default());
//! let c_slot = program.program().field("C").unwrap();
//! assert_eq!(packet.get(c_slot, 3), [0.125; 3]);
//! ```

use crate::op::{Op, Reg, Shape};
use crate::program::{FieldSlot, FieldType, Program, RegType};

/// The registers of a light loop ([`Assembler::begin_light_loop`]).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct LightLoop {
    /// The light index (an integer-valued float); the loop sets and steps it.
    pub index: Reg,
    /// The position lights are sampled from (3 registers).
    pub p: Reg,
    /// The normal at `p` (3 registers).
    pub n: Reg,
    /// Filled each iteration: unit direction to the light sample (3 registers).
    pub l: Reg,
    /// Filled each iteration: light arriving (3 registers).
    pub cl: Reg,
    /// Filled each iteration: distance to the light sample.
    pub dist: Reg,
}

/// Builds a [`Program`] op by op, allocating registers for fields, constants and temporaries.
#[derive(Debug, Default)]
pub struct Assembler {
    program: Program,
    /// Open structures: (`if`/`else` op index or `loop` op index, loop `loopif` indices).
    open: Vec<Open>,
}

#[derive(Debug)]
enum Open {
    If {
        at: usize,
        else_at: Option<usize>,
    },
    /// `step`: the index a light loop adds 1 to at the end of each iteration.
    Loop {
        at: usize,
        test: Option<usize>,
        step: Option<Reg>,
    },
}

impl Assembler {
    /// An empty program.
    pub fn new() -> Assembler {
        Assembler::default()
    }

    /// Allocates `n` consecutive registers of class `ty` and returns the first.
    pub fn regs(&mut self, n: usize, ty: RegType) -> Reg {
        let r = Reg(self.program.regs.len() as u16);
        self.program.regs.extend(std::iter::repeat_n(ty, n));
        r
    }

    /// One float temporary.
    pub fn temp(&mut self) -> Reg {
        self.regs(1, RegType::Float)
    }

    /// Binds field `name` of type `ty` to fresh registers (its read/written flags are derived
    /// from the code in [`finish`](Assembler::finish)).
    pub fn field(&mut self, name: &str, ty: FieldType) -> Reg {
        let reg = self.regs(ty.components(), ty.reg_type());
        self.program.fields.push(FieldSlot {
            name: name.to_string(),
            ty,
            reg,
            read: false,
            written: false,
        });
        reg
    }

    /// A constant register holding `value` (shared between equal bit patterns).
    pub fn constant(&mut self, value: f32) -> Reg {
        if let Some(&(r, _)) = self
            .program
            .consts
            .iter()
            .find(|(_, v)| v.to_bits() == value.to_bits())
        {
            return r;
        }
        let r = self.regs(1, RegType::Float);
        self.program.consts.push((r, value));
        r
    }

    /// Registers texture `name` and returns its slot.
    pub fn texture(&mut self, name: &str) -> u16 {
        self.program.textures.push(name.to_string());
        (self.program.textures.len() - 1) as u16
    }

    /// Appends an op and returns its index.
    pub fn push(&mut self, op: Op) -> usize {
        self.program.code.push(op);
        self.program.code.len() - 1
    }

    /// Appends an op to the prologue (run once per parameter block, see
    /// [`Program::prologue`]) and returns its index there.
    pub fn push_prologue(&mut self, op: Op) -> usize {
        self.program.prologue.push(op);
        self.program.prologue.len() - 1
    }

    /// Binds run-time parameter `name` of type `ty`, compiled with `value` (one float per
    /// component), to fresh registers.
    pub fn param(&mut self, name: &str, ty: FieldType, value: &[f32]) -> Reg {
        let reg = self.regs(ty.components(), ty.reg_type());
        self.program.params.push(crate::ParamSlot {
            name: name.to_string(),
            ty,
            reg,
            value: value.to_vec(),
        });
        reg
    }

    /// The index the next op will get.
    pub fn pc(&self) -> u32 {
        self.program.code.len() as u32
    }

    /// Mutable access to an op already pushed (to patch jump targets).
    pub fn op_mut(&mut self, index: usize) -> &mut Op {
        &mut self.program.code[index]
    }

    /// Opens `if m`; close it with [`end_if`](Assembler::end_if).
    pub fn begin_if(&mut self, m: Reg) {
        let at = self.push(Op::If { m, else_pc: 0 });
        self.open.push(Open::If { at, else_at: None });
    }

    /// Switches the innermost open `if` to its `else` part.
    pub fn begin_else(&mut self) {
        let at = self.push(Op::Else { end_pc: 0 });
        match self.open.last_mut() {
            Some(Open::If { at: if_at, else_at }) if else_at.is_none() => {
                let if_at = *if_at;
                *else_at = Some(at);
                self.program.code[if_at] = match self.program.code[if_at] {
                    Op::If { m, .. } => Op::If {
                        m,
                        else_pc: at as u32,
                    },
                    op => op,
                };
            }
            _ => panic!("begin_else without an open if"),
        }
    }

    /// Closes the innermost open `if`, patching its jump targets.
    pub fn end_if(&mut self) {
        let end = self.push(Op::EndIf {}) as u32;
        match self.open.pop() {
            Some(Open::If { at, else_at }) => {
                if let Op::If { m, .. } = self.program.code[at] {
                    self.program.code[at] = Op::If {
                        m,
                        else_pc: else_at.map_or(end, |e| e as u32),
                    };
                }
                if let Some(e) = else_at {
                    self.program.code[e] = Op::Else { end_pc: end };
                }
            }
            _ => panic!("end_if without an open if"),
        }
    }

    /// Opens a loop of at most `max` iterations; its condition code follows, then
    /// [`loop_if`](Assembler::loop_if), the body and [`end_loop`](Assembler::end_loop).
    pub fn begin_loop(&mut self, max: u32) {
        let at = self.push(Op::Loop { max, end_pc: 0 });
        self.open.push(Open::Loop {
            at,
            test: None,
            step: None,
        });
    }

    /// Opens the light loop as the language's `each_light` lowers it: `index = 0`, then at most
    /// `max` iterations while `index < nlights`, each sampling light `index` from `regs.p`,
    /// `regs.n` into `regs.l`, `regs.cl`, `regs.dist`. The body follows; close it with
    /// [`end_loop`](Assembler::end_loop), which also steps the index.
    pub fn begin_light_loop(&mut self, max: u32, regs: LightLoop) {
        let zero = self.constant(0.0);
        let count = self.temp();
        let more = self.regs(1, RegType::Mask);
        self.push(Op::Mov {
            s: Shape::SCALAR,
            d: regs.index,
            a: zero,
        });
        self.push(Op::LightCount { d: count });
        self.begin_loop(max);
        self.push(Op::Lt {
            d: more,
            a: regs.index,
            b: count,
        });
        self.loop_if(more);
        // The sample's density is for multiple importance sampling, which these loops do not
        // do: it goes to a temporary.
        let pdf = self.temp();
        self.push(Op::LightSample {
            l: regs.l,
            cl: regs.cl,
            dist: regs.dist,
            pdf,
            index: regs.index,
            p: regs.p,
            n: regs.n,
        });
        if let Some(Open::Loop { step, .. }) = self.open.last_mut() {
            *step = Some(regs.index);
        }
    }

    /// The loop test of the innermost open loop: lanes where `m` fails leave it.
    pub fn loop_if(&mut self, m: Reg) {
        let at = self.push(Op::LoopIf { m, end_pc: 0 });
        match self.open.last_mut() {
            // The verifier accepts exactly one test per loop, at the loop's own level.
            Some(Open::Loop {
                test: test @ None, ..
            }) => *test = Some(at),
            Some(Open::Loop { .. }) => panic!("a loop has exactly one loop_if"),
            _ => panic!("loop_if outside a loop"),
        }
    }

    /// Closes the innermost open loop, patching its jump targets.
    pub fn end_loop(&mut self) {
        match self.open.pop() {
            Some(Open::Loop { at, test, step }) => {
                if let Some(index) = step {
                    let one = self.constant(1.0);
                    self.push(Op::Add {
                        s: Shape::SCALAR,
                        d: index,
                        a: index,
                        b: one,
                    });
                }
                let end = self.push(Op::EndLoop {
                    head_pc: at as u32 + 1,
                }) as u32;
                if let Op::Loop { max, .. } = self.program.code[at] {
                    self.program.code[at] = Op::Loop { max, end_pc: end };
                }
                if let Some(t) = test {
                    if let Op::LoopIf { m, .. } = self.program.code[t] {
                        self.program.code[t] = Op::LoopIf { m, end_pc: end };
                    }
                }
            }
            _ => panic!("end_loop without an open loop"),
        }
    }

    /// The program, with field access flags derived from the code.
    pub fn finish(mut self) -> Program {
        assert!(self.open.is_empty(), "unclosed if or loop");
        self.program.derive_field_access();
        self.program
    }
}
