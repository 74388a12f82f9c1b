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
//!
//! Everything that walks the IR lives here: the opcodes (generated from the VM's op table),
//! the printer and the parser, [`walk`] (operands, statements in order, use counts,
//! rewriting), [`verify`], [`renumber`]/[`compact`] and [`eval`] (one operation on
//! constants, for folding). Lowering builds the IR, the optimizer rewrites it, codegen
//! compiles it.

use crate::types::Type;
use smallvec::SmallVec;

pub mod eval;
mod opcode;
mod parse;
mod print;
mod renumber;
pub mod verify;
pub mod walk;

pub use opcode::Opcode;
pub use parse::{parse, ParseError};
pub use renumber::{compact, renumber};

/// A value handle: an index into [`Function::values`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Value(pub u32);

/// A field handle: an index into [`Function::fields`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct FieldId(pub u32);

/// A parameter handle: an index into [`Function::params`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct ParamId(pub u32);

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

/// A run-time parameter of the material: a value of its parameter block, the same in every
/// lane of a run ([`Inst::Param`]). Lowering makes one of each numeric top-level shader
/// parameter; the optimizer's `specialize_params` replaces its reads by [`ParamDecl::value`].
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDecl {
    /// Its name (the shader parameter's, made unique within the function).
    pub name: String,
    /// Its type (numeric or `bool`).
    pub ty: Type,
    /// The material's value of it, one float per component (booleans: 0 or 1).
    pub value: SmallVec<[f32; 4]>,
}

/// A local variable (a `let` that is assigned again, a loop counter).
#[derive(Clone, Debug, PartialEq)]
pub struct VarDecl {
    /// A name for reading the IR.
    pub name: String,
    /// Its type.
    pub ty: Type,
}

/// How a value is computed.
#[derive(Clone, Debug, PartialEq)]
pub enum Inst {
    /// A constant: one float per component (booleans: 0 or 1).
    Const(SmallVec<[f32; 4]>),
    /// The current contents of a field or variable.
    Load(Storage),
    /// A parameter's value in the run's parameter block.
    Param(ParamId),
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
    /// Its run-time parameters: the layout of its parameter block.
    pub params: Vec<ParamDecl>,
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
    /// A new parameter with the material's value `value`: instance `instance` (counting from
    /// 0) of the shader parameter `name`, named `name` for the first and `name.K` for
    /// instance K (as [`Function::params_named`] finds them). The caller counts the
    /// instances, so that a material calling one shader many times does not search the
    /// names taken at every call.
    pub fn param(&mut self, name: &str, instance: u32, ty: Type, value: &[f32]) -> ParamId {
        let unique = match instance {
            0 => name.to_string(),
            k => format!("{name}.{k}"),
        };
        self.params.push(ParamDecl {
            name: unique,
            ty,
            value: value.iter().copied().collect(),
        });
        ParamId(self.params.len() as u32 - 1)
    }
    /// The parameters [`Function::param`] made for the shader parameter `name`: one per
    /// top-level call that has it (`name`, `name.1`, …).
    pub fn params_named(&self, name: &str) -> Vec<ParamId> {
        let of_name = |p: &ParamDecl| {
            p.name == name
                || (p.name.strip_prefix(name))
                    .and_then(|rest| rest.strip_prefix('.'))
                    .is_some_and(|k| k.parse::<u32>().is_ok())
        };
        (self.params.iter().enumerate())
            .filter(|(_, p)| of_name(p))
            .map(|(i, _)| ParamId(i as u32))
            .collect()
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
