//! The IR's opcodes, generated from the `ir` section of the VM's op table
//! ([`poxel_vm::for_each_op!`]): every computation the IR names is one VM op, with the same
//! mnemonic, documentation and operands in the same order, so codegen's IR → VM mapping
//! ([`Opcode::vm_op`]) is generic.

use poxel_vm::{Kind, Op, Reg, Services, Shape};

/// 1 for a source operand kind, 0 for the rest (the arity counts sources).
macro_rules! source_count {
    (FS) => {
        1
    };
    (F1S) => {
        1
    };
    (V2S) => {
        1
    };
    (V3S) => {
        1
    };
    (MS) => {
        1
    };
    ($other:ident) => {
        0
    };
}

/// One operand of the VM op, from the builder `$b`.
macro_rules! vm_operand {
    (Shape, $b:ident) => {
        $b.shape
    };
    ($kind:ident, $b:ident) => {
        $b.next(Kind::$kind)
    };
}

macro_rules! ir_opcodes {
    (
        ir {
            $(
                $(#[$doc:meta])*
                $name:ident = $mn:literal { $($field:ident : $kind:ident),* $(,)? }
                    nan: $nan:literal, => $how:ident $exec:tt;
            )*
        }
        $($section:ident { $($rest:tt)* })*
    ) => {
        /// A computation: one row of the `ir` section of the VM's op table. The operands are
        /// the VM op's sources in table order; scalar operands of vector ops are broadcast.
        #[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
        pub enum Opcode {
            $(
                $(#[$doc])*
                #[doc = ""]
                #[doc = concat!("NaN/Inf: ", $nan, ".")]
                $name,
            )*
        }

        impl Opcode {
            /// Every opcode, in table order.
            pub const ALL: &'static [Opcode] = &[$(Opcode::$name),*];

            /// The mnemonic (the VM op's).
            pub fn mnemonic(self) -> &'static str {
                match self { $( Opcode::$name => $mn, )* }
            }

            /// The opcode with mnemonic `s`.
            pub fn from_mnemonic(s: &str) -> Option<Opcode> {
                match s { $( $mn => Some(Opcode::$name), )* _ => None }
            }

            /// The number of operands the opcode takes (the VM op's sources).
            pub fn arity(self) -> usize {
                match self { $( Opcode::$name => 0 $(+ source_count!($kind))*, )* }
            }

            /// The VM op's operand kinds, in table order.
            pub fn vm_signature(self) -> &'static [Kind] {
                match self { $( Opcode::$name => &[$(Kind::$kind),*], )* }
            }

            /// The host service the opcode calls, if any (the VM op's, [`Op::service`]).
            pub fn service(self) -> Services {
                // Every opcode has at most this many operands; their registers do not matter.
                const MOST_OPERANDS: usize = 8;
                let n = self.arity();
                let regs = [Reg(0); MOST_OPERANDS];
                self.vm_op(Reg(0), &regs[..n], &[1; MOST_OPERANDS][..n], 1).service()
            }

            /// The VM op that computes this opcode: the result in the registers from `d` on,
            /// operand `i` in the registers from `args[i]`, `widths[i]` of them (a width-1
            /// operand of a vector op is broadcast), the result `width` components wide.
            /// Component-wise ops have the result's width; reductions (`dot`, `len`,
            /// `noise`, `fbm`) the widest operand's. `args` has [`Opcode::arity`] entries.
            pub fn vm_op(self, d: Reg, args: &[Reg], widths: &[usize], width: usize) -> Op {
                let mut b = Operands::new(self.vm_signature(), d, args, widths, width);
                match self {
                    $( Opcode::$name => Op::$name { $( $field: vm_operand!($kind, b) ),* }, )*
                }
            }
        }
    };
}

poxel_vm::for_each_op!(ir_opcodes);

/// Hands out a VM op's operands in table order (struct fields are evaluated in the order
/// written): the shape, destinations one after the other from `d`, then the sources.
struct Operands<'a> {
    shape: Shape,
    dest: u16,
    args: std::slice::Iter<'a, Reg>,
}

impl<'a> Operands<'a> {
    fn new(
        kinds: &[Kind],
        d: Reg,
        args: &'a [Reg],
        widths: &[usize],
        width: usize,
    ) -> Operands<'a> {
        let n = if kinds.contains(&Kind::FD) {
            width.max(1)
        } else {
            widths.iter().copied().max().unwrap_or(1)
        };
        let mut shape = Shape::new(n as u8);
        let sources = kinds.iter().filter(|k| k.is_reg() && !k.is_def());
        let float_sources = sources
            .zip(widths)
            .filter(|(k, _)| **k == Kind::FS)
            .map(|(_, w)| *w);
        for (i, w) in float_sources.enumerate() {
            if w == 1 && n > 1 {
                shape = shape.with_broadcast(i);
            }
        }
        Operands {
            shape,
            dest: d.0,
            args: args.iter(),
        }
    }

    fn next(&mut self, kind: Kind) -> Reg {
        if kind.is_def() {
            let r = Reg(self.dest);
            self.dest = self.dest.wrapping_add(kind.width(self.shape, false) as u16);
            r
        } else {
            *self
                .args
                .next()
                .expect("one register per operand (`Opcode::arity`)")
        }
    }
}
