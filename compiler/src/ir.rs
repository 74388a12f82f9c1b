//! The IR: one [`Function`] per material, over the poxel fields, with structured control flow.
//!
//! Values live in an arena ([`Function::values`]) and are named by [`Value`] handles; each is
//! defined once by a [`Stmt::Def`] in a block, in arena order. Mutable state is *storage*: the
//! poxel fields and local variables, read with [`Inst::Load`] and written with
//! [`Stmt::Store`]. Inside an `if` or a loop only the active lanes change, so a store in a
//! branch is simply a store. The text form (`Display`, [`parse`]) round-trips exactly:
//!
//! ```text
//! function m {
//!   field C: color
//!   v0: color = load C
//!   v1: float = const 0.5
//!   v2: color = mul v0, v1
//!   store C, v2
//! }
//! ```
//!
//! Every store and every value records the shader instance whose code produced it (its
//! *provenance*: [`Function::shaders`], printed as `shader s0 tint` declarations and ` @s0`
//! suffixes), so the optimizer can tell which shaders of the program still do any work.

use crate::types::Type;
use smallvec::SmallVec;
use std::fmt;

pub use crate::ir_parse::{parse, ParseError};

/// A value handle: an index into [`Function::values`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Value(pub u32);

/// A field handle: an index into [`Function::fields`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct FieldId(pub u32);

/// A local variable handle: an index into [`Function::vars`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct VarId(pub u32);

/// A shader instance handle: an index into [`Function::shaders`]. Each inlined shader call
/// (and each control-structure shader such as `each_light`) is one instance.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ShaderId(pub u32);

/// Something a [`Stmt::Store`] writes and an [`Inst::Load`] reads.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum Storage {
    /// A poxel field.
    Field(FieldId),
    /// A local variable.
    Var(VarId),
}

/// A poxel field the function uses.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldDecl {
    /// Its name.
    pub name: String,
    /// Its type.
    pub ty: Type,
}

/// A local variable (a `let` that is assigned again, a loop counter).
#[derive(Clone, Debug, PartialEq)]
pub struct VarDecl {
    /// A name for reading the IR.
    pub name: String,
    /// Its type.
    pub ty: Type,
}

macro_rules! opcodes {
    ($( $(#[$doc:meta])* $name:ident = $mn:literal, )*) => {
        /// A computation; the mnemonics are the VM's (`vm/src/op.rs`).
        #[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
        pub enum Opcode { $( $(#[$doc])* $name, )* }
        impl Opcode {
            /// The mnemonic.
            pub fn mnemonic(self) -> &'static str {
                match self { $( Opcode::$name => $mn, )* }
            }
            /// The opcode with mnemonic `s`.
            pub fn from_mnemonic(s: &str) -> Option<Opcode> {
                match s { $( $mn => Some(Opcode::$name), )* _ => None }
            }
        }
    };
}

opcodes! {
    /// `a + b`
    Add = "add",
    /// `a - b`
    Sub = "sub",
    /// `a * b`
    Mul = "mul",
    /// `a / b`
    Div = "div",
    /// `a * b + c`, rounded twice
    Mad = "mad",
    /// fused `a * b + c` (approximation levels only)
    Fma = "fma",
    /// `min(a, b)`
    Min = "min",
    /// `max(a, b)`
    Max = "max",
    /// `a - b * floor(a / b)`
    Mod = "mod",
    /// `step(edge, x)`
    Step = "step",
    /// `pow(a, b)`
    Pow = "pow",
    /// `atan2(y, x)`
    Atan2 = "atan2",
    /// `mix(a, b, t)`
    Mix = "mix",
    /// `clamp(x, lo, hi)`
    Clamp = "clamp",
    /// `smoothstep(e0, e1, x)`
    Smoothstep = "smoothstep",
    /// `-a`
    Neg = "neg",
    /// `|a|`
    Abs = "abs",
    /// `sign(a)`
    Sign = "sign",
    /// `floor(a)`
    Floor = "floor",
    /// `ceil(a)`
    Ceil = "ceil",
    /// `fract(a)`
    Fract = "fract",
    /// `sqrt(a)`
    Sqrt = "sqrt",
    /// `sin(a)`
    Sin = "sin",
    /// `cos(a)`
    Cos = "cos",
    /// `tan(a)`
    Tan = "tan",
    /// `asin(a)`
    Asin = "asin",
    /// `acos(a)`
    Acos = "acos",
    /// `atan(a)`
    Atan = "atan",
    /// `exp(a)`
    Exp = "exp",
    /// `log(a)`
    Log = "log",
    /// approximate `sin`
    FastSin = "fast_sin",
    /// approximate `cos`
    FastCos = "fast_cos",
    /// approximate `exp`
    FastExp = "fast_exp",
    /// approximate `log`
    FastLog = "fast_log",
    /// approximate `pow`
    FastPow = "fast_pow",
    /// `dot(a, b)`
    Dot = "dot",
    /// `length(a)`
    Length = "len",
    /// `normalize(a)`
    Normalize = "norm",
    /// `cross(a, b)`
    Cross = "cross",
    /// `reflect(i, n)`
    Reflect = "reflect",
    /// `refract(i, n, eta)`
    Refract = "refract",
    /// `faceforward(n, i, nref)`
    Faceforward = "faceforward",
    /// `noise(p)`
    Noise = "noise",
    /// `fbm(p, octaves)`
    Fbm = "fbm",
    /// `a < b`
    Lt = "lt",
    /// `a <= b`
    Le = "le",
    /// `a > b`
    Gt = "gt",
    /// `a >= b`
    Ge = "ge",
    /// `a == b`
    Eq = "eq",
    /// `a != b`
    Ne = "ne",
    /// `a && b`
    And = "and",
    /// `a || b`
    Or = "or",
    /// `a != b` on booleans
    Xor = "xor",
    /// `!a`
    Not = "not",
    /// `m ? 1.0 : 0.0`
    MaskToFloat = "m2f",
    /// `a != 0`
    FloatToMask = "f2m",
    /// `m ? a : b`
    Select = "sel",
    /// shadow ray `visible(p, l, dist)`
    Visible = "visible",
    /// secondary ray `trace(o, dir)`
    Trace = "trace",
    /// `radiosity(p, n)`
    Radiosity = "radiosity",
    /// the number of lights
    LightCount = "nlights",
    /// `light(index, p, n)`: a light sample (`light`-typed)
    LightSample = "light",
}

impl Opcode {
    /// The number of operands the opcode takes.
    pub fn arity(self) -> usize {
        use Opcode as O;
        match self {
            O::LightCount => 0,
            O::Neg
            | O::Abs
            | O::Sign
            | O::Floor
            | O::Ceil
            | O::Fract
            | O::Sqrt
            | O::Sin
            | O::Cos
            | O::Tan
            | O::Asin
            | O::Acos
            | O::Atan
            | O::Exp
            | O::Log
            | O::FastSin
            | O::FastCos
            | O::FastExp
            | O::FastLog
            | O::Length
            | O::Normalize
            | O::Noise
            | O::Not
            | O::MaskToFloat
            | O::FloatToMask => 1,
            O::Mad
            | O::Fma
            | O::Mix
            | O::Clamp
            | O::Smoothstep
            | O::Refract
            | O::Faceforward
            | O::Select
            | O::Visible
            | O::LightSample => 3,
            _ => 2,
        }
    }
}

/// How a value is computed.
#[derive(Clone, Debug, PartialEq)]
pub enum Inst {
    /// A constant: one float per component (booleans: 0 or 1).
    Const(SmallVec<[f32; 4]>),
    /// The current contents of a field or variable.
    Load(Storage),
    /// A computation over values; scalar operands of vector ops are broadcast.
    Op(Opcode, SmallVec<[Value; 3]>),
    /// Components of a value, by flat index (`.x`, `.rgb`, the parts of a light sample;
    /// also a change of type with the same components, e.g. `int` to `float`).
    Swizzle(Value, SmallVec<[u8; 4]>),
    /// A vector from the components of the operands in order (scalars may be repeated).
    Construct(SmallVec<[Value; 4]>),
    /// RGBA texture lookup: slot in [`Function::textures`], uv, filter width.
    Texture(u16, Value, Value),
}

/// One value of the arena.
#[derive(Clone, Debug, PartialEq)]
pub struct ValueData {
    /// Its type.
    pub ty: Type,
    /// How it is computed.
    pub inst: Inst,
    /// The shader instance whose code computes it (`None` for glue the compiler adds).
    pub shader: Option<ShaderId>,
}

/// A statement.
#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    /// Computes a value here.
    Def(Value),
    /// Writes a value to a field or variable (active lanes only), on behalf of a shader
    /// instance.
    Store(Storage, Value, Option<ShaderId>),
    /// Masked conditional.
    If {
        /// The condition (a `bool`).
        cond: Value,
        /// Runs for lanes where it holds.
        then: Block,
        /// Runs for the others.
        otherwise: Block,
    },
    /// Bounded loop: run `header`, leave where `cond` fails, run `body`, repeat, at most
    /// `max` times.
    Loop {
        /// The bound.
        max: u32,
        /// Computes the condition.
        header: Block,
        /// The condition (a `bool` defined in `header` or before).
        cond: Value,
        /// The body.
        body: Block,
    },
}

/// A sequence of statements.
pub type Block = Vec<Stmt>;

/// One function: a whole material inlined.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Function {
    /// The material or shader name.
    pub name: String,
    /// The fields it uses.
    pub fields: Vec<FieldDecl>,
    /// Its local variables.
    pub vars: Vec<VarDecl>,
    /// Texture files, indexed by [`Inst::Texture`]'s slot.
    pub textures: Vec<String>,
    /// The shader instances inlined into it (their names), indexed by [`ShaderId`].
    pub shaders: Vec<String>,
    /// The value arena.
    pub values: Vec<ValueData>,
    /// The code.
    pub body: Block,
}

impl Function {
    /// An empty function named `name`.
    pub fn new(name: &str) -> Function {
        Function {
            name: name.to_string(),
            ..Function::default()
        }
    }
    /// The data of value `v`.
    pub fn value(&self, v: Value) -> &ValueData {
        &self.values[v.0 as usize]
    }
    /// The type of value `v`.
    pub fn ty(&self, v: Value) -> Type {
        self.values[v.0 as usize].ty
    }
    /// Adds a value without provenance to the arena (the caller places its `Def`).
    pub fn add_value(&mut self, ty: Type, inst: Inst) -> Value {
        self.add_value_of(ty, inst, None)
    }
    /// Adds a value computed by shader instance `shader` to the arena.
    pub fn add_value_of(&mut self, ty: Type, inst: Inst, shader: Option<ShaderId>) -> Value {
        self.values.push(ValueData { ty, inst, shader });
        Value(self.values.len() as u32 - 1)
    }
    /// A new shader instance named `name`.
    pub fn shader_instance(&mut self, name: &str) -> ShaderId {
        self.shaders.push(name.to_string());
        ShaderId(self.shaders.len() as u32 - 1)
    }
    /// The field named `name`, added with type `ty` if new.
    pub fn field(&mut self, name: &str, ty: Type) -> FieldId {
        if let Some(i) = self.fields.iter().position(|f| f.name == name) {
            return FieldId(i as u32);
        }
        self.fields.push(FieldDecl {
            name: name.to_string(),
            ty,
        });
        FieldId(self.fields.len() as u32 - 1)
    }
    /// A new variable.
    pub fn var(&mut self, name: &str, ty: Type) -> VarId {
        self.vars.push(VarDecl {
            name: name.to_string(),
            ty,
        });
        VarId(self.vars.len() as u32 - 1)
    }
    /// The texture slot of `file`, added if new.
    pub fn texture(&mut self, file: &str) -> u16 {
        if let Some(i) = self.textures.iter().position(|t| t == file) {
            return i as u16;
        }
        self.textures.push(file.to_string());
        (self.textures.len() - 1) as u16
    }
    /// The type of a storage location.
    pub fn storage_ty(&self, s: Storage) -> Type {
        match s {
            Storage::Field(f) => self.fields[f.0 as usize].ty,
            Storage::Var(v) => self.vars[v.0 as usize].ty,
        }
    }
    /// The name of a storage location as printed (`C`, `%i`).
    pub fn storage_name(&self, s: Storage) -> String {
        match s {
            Storage::Field(f) => self.fields[f.0 as usize].name.clone(),
            Storage::Var(v) => format!("%{}", v.0),
        }
    }
    /// The number of statements that compute something (defs and stores), recursively.
    pub fn instruction_count(&self) -> usize {
        fn count(b: &Block) -> usize {
            b.iter()
                .map(|s| match s {
                    Stmt::Def(_) | Stmt::Store(..) => 1,
                    Stmt::If {
                        then, otherwise, ..
                    } => 1 + count(then) + count(otherwise),
                    Stmt::Loop { header, body, .. } => 1 + count(header) + count(body),
                })
                .sum()
        }
        count(&self.body)
    }
}

/// Writes a float so that parsing it back gives the same bits.
pub(crate) fn write_float(f: &mut fmt::Formatter<'_>, x: f32) -> fmt::Result {
    if x.is_nan() {
        write!(f, "0x{:08x}", x.to_bits())
    } else {
        write!(f, "{x:?}")
    }
}

/// The ` @sN` provenance suffix of a def or store.
fn write_origin(f: &mut fmt::Formatter<'_>, origin: Option<ShaderId>) -> fmt::Result {
    match origin {
        Some(s) => write!(f, " @s{}", s.0),
        None => Ok(()),
    }
}

impl fmt::Display for Function {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "function {} {{", self.name)?;
        for fd in &self.fields {
            writeln!(f, "  field {}: {}", fd.name, fd.ty)?;
        }
        for (i, v) in self.vars.iter().enumerate() {
            writeln!(f, "  var %{i} {}: {}", v.name, v.ty)?;
        }
        for (i, t) in self.textures.iter().enumerate() {
            writeln!(f, "  texture t{i} {t:?}")?;
        }
        for (i, s) in self.shaders.iter().enumerate() {
            writeln!(f, "  shader s{i} {s}")?;
        }
        self.write_block(f, &self.body, 1)?;
        writeln!(f, "}}")
    }
}

impl Function {
    fn write_block(&self, f: &mut fmt::Formatter<'_>, b: &Block, depth: usize) -> fmt::Result {
        let pad = "  ".repeat(depth);
        for s in b {
            match s {
                Stmt::Def(v) => {
                    let d = self.value(*v);
                    write!(f, "{pad}v{}: {} = ", v.0, d.ty)?;
                    match &d.inst {
                        Inst::Const(c) => {
                            f.write_str("const")?;
                            for (i, x) in c.iter().enumerate() {
                                f.write_str(if i == 0 { " " } else { ", " })?;
                                write_float(f, *x)?;
                            }
                        }
                        Inst::Load(s) => write!(f, "load {}", self.storage_name(*s))?,
                        Inst::Op(op, args) => {
                            f.write_str(op.mnemonic())?;
                            for (i, a) in args.iter().enumerate() {
                                write!(f, "{}v{}", if i == 0 { " " } else { ", " }, a.0)?;
                            }
                        }
                        Inst::Swizzle(a, comps) => {
                            write!(f, "swizzle v{}", a.0)?;
                            for c in comps {
                                write!(f, ", {c}")?;
                            }
                        }
                        Inst::Construct(args) => {
                            f.write_str("construct")?;
                            for (i, a) in args.iter().enumerate() {
                                write!(f, "{}v{}", if i == 0 { " " } else { ", " }, a.0)?;
                            }
                        }
                        Inst::Texture(t, uv, w) => write!(f, "tex t{t}, v{}, v{}", uv.0, w.0)?,
                    }
                    write_origin(f, d.shader)?;
                    writeln!(f)?;
                }
                Stmt::Store(s, v, origin) => {
                    write!(f, "{pad}store {}, v{}", self.storage_name(*s), v.0)?;
                    write_origin(f, *origin)?;
                    writeln!(f)?;
                }
                Stmt::If {
                    cond,
                    then,
                    otherwise,
                } => {
                    writeln!(f, "{pad}if v{} {{", cond.0)?;
                    self.write_block(f, then, depth + 1)?;
                    if otherwise.is_empty() {
                        writeln!(f, "{pad}}}")?;
                    } else {
                        writeln!(f, "{pad}}} else {{")?;
                        self.write_block(f, otherwise, depth + 1)?;
                        writeln!(f, "{pad}}}")?;
                    }
                }
                Stmt::Loop {
                    max,
                    header,
                    cond,
                    body,
                } => {
                    writeln!(f, "{pad}loop {max} {{")?;
                    self.write_block(f, header, depth + 1)?;
                    writeln!(f, "{pad}}} while v{} {{", cond.0)?;
                    self.write_block(f, body, depth + 1)?;
                    writeln!(f, "{pad}}}")?;
                }
            }
        }
        Ok(())
    }
}
