//! # poxel-compiler
//!
//! The poxel shading language: `.pxl` source → AST → checked shader declarations → one IR
//! [`ir::Function`] per material (every shader call inlined, control shaders lowered to
//! structured masked control flow) → VM bytecode ([`codegen()`]).
//!
//! The pipeline an embedder calls:
//!
//! ```
//! use poxel_compiler::{codegen, Session};
//! let mut s = Session::new(); // the standard library is always loaded
//! s.add_source("scene.pxl", "material m = shadowed(lambert());").unwrap();
//! let f = s.lower("m", &[]).unwrap();
//! let program = poxel_vm::verify(codegen(&f)).unwrap();
//! assert!(program.program().field("C").unwrap().written);
//! ```
//!
//! Shaders are typeless functions poxel → poxel: a primitive shader is a body of statements
//! over the poxel's fields, a composite shader an expression of shaders (`a >> b`,
//! `if c then a else b`, `while c max 8 do a`, `each_light(a)`); shader-typed parameters make
//! shaders higher-order. Lowering inlines everything with the arguments bound, so a material
//! is one straight program the optimizer and the VM see whole. The language is described in
//! `compiler/README.md`.
#![deny(missing_docs)]

pub mod ast;
pub mod builder;
pub mod codegen;
pub mod diag;
pub mod input;
pub mod ir;
pub mod lexer;
pub mod lower;
pub mod parser;
mod session;
pub mod stdlib;
mod symbols;
pub mod types;

pub use codegen::{codegen, codegen_plain, codegen_with_prologue};
pub use diag::{Diagnostic, Diagnostics, Location, Span};
pub use session::{ExprOrigin, LowerStats, Session};
pub use types::Type;

/// A scene-supplied parameter value (an override of a material's parameter). `Vec3` is also
/// accepted for `color` parameters and `Int` for `float`; `Float` for `int` is an error.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A float.
    Float(f32),
    /// An integer.
    Int(i32),
    /// A boolean.
    Bool(bool),
    /// Two floats.
    Vec2([f32; 2]),
    /// Three floats (also for colours).
    Vec3([f32; 3]),
    /// A string (a file name).
    Str(String),
}

impl Value {
    /// The type of the value as written (`Vec3` for three floats, `Str` for a string).
    pub fn ty(&self) -> Type {
        match self {
            Value::Float(_) => Type::Float,
            Value::Int(_) => Type::Int,
            Value::Bool(_) => Type::Bool,
            Value::Vec2(_) => Type::Vec2,
            Value::Vec3(_) => Type::Vec3,
            Value::Str(_) => Type::Str,
        }
    }

    /// Whether the value may override a parameter of type `ty`: its own type, an `Int` for a
    /// `float`, a `Vec3` for a `color`.
    pub fn fits(&self, ty: Type) -> bool {
        let own = self.ty();
        own == ty
            || (own == Type::Int && ty == Type::Float)
            || (own == Type::Vec3 && ty == Type::Color)
    }

    /// The components as an IR constant holds them (ints and bools as floats, `false` = 0,
    /// `true` = 1); none for a string.
    pub fn components(&self) -> smallvec::SmallVec<[f32; 4]> {
        match self {
            Value::Float(x) => smallvec::smallvec![*x],
            Value::Int(i) => smallvec::smallvec![*i as f32],
            Value::Bool(b) => smallvec::smallvec![*b as u8 as f32],
            Value::Vec2(v) => v.iter().copied().collect(),
            Value::Vec3(v) => v.iter().copied().collect(),
            Value::Str(_) => smallvec::SmallVec::new(),
        }
    }
}
