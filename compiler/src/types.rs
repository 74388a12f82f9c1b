//! The types of the language and the IR.

use std::fmt;

/// A type. `Str` and `Shader` exist only in the front end; `Vec4` (a texture lookup) and
/// `Light` (a light sample: `L`, `Cl`, `Ldist`, `Lpdf`) only in the IR.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum Type {
    /// One float.
    Float,
    /// An integer held exactly in a float.
    Int,
    /// A boolean (a mask register).
    Bool,
    /// Two floats.
    Vec2,
    /// Three floats (a direction or point).
    Vec3,
    /// Three floats (linear RGB).
    Color,
    /// Four floats (RGBA of a texture lookup).
    Vec4,
    /// Eight floats: light direction (3), light colour (3), distance (1), the direction's
    /// solid-angle density (1).
    Light,
    /// A file name, known at compile time.
    Str,
    /// A shader (poxel → poxel).
    Shader,
    /// The type of an expression that already failed to check (suppresses follow-on errors).
    Error,
}

impl Type {
    /// The number of registers a value of the type occupies.
    pub fn width(self) -> usize {
        match self {
            Type::Float | Type::Int | Type::Bool => 1,
            Type::Vec2 => 2,
            Type::Vec3 | Type::Color => 3,
            Type::Vec4 => 4,
            Type::Light => 8,
            Type::Str | Type::Shader | Type::Error => 0,
        }
    }
    /// The type's name.
    pub fn name(self) -> &'static str {
        match self {
            Type::Float => "float",
            Type::Int => "int",
            Type::Bool => "bool",
            Type::Vec2 => "vec2",
            Type::Vec3 => "vec3",
            Type::Color => "color",
            Type::Vec4 => "vec4",
            Type::Light => "light",
            Type::Str => "string",
            Type::Shader => "shader",
            Type::Error => "<error>",
        }
    }
    /// The type named `name` (as written in source or IR).
    pub fn from_name(name: &str) -> Option<Type> {
        Some(match name {
            "float" => Type::Float,
            "int" => Type::Int,
            "bool" => Type::Bool,
            "vec2" => Type::Vec2,
            "vec3" => Type::Vec3,
            "color" => Type::Color,
            "vec4" => Type::Vec4,
            "light" => Type::Light,
            "string" => Type::Str,
            "shader" => Type::Shader,
            _ => return None,
        })
    }
    /// True for types held in float registers (`float`, `int`, vectors).
    pub fn is_numeric(self) -> bool {
        matches!(
            self,
            Type::Float | Type::Int | Type::Vec2 | Type::Vec3 | Type::Color | Type::Vec4
        )
    }
    /// True for the types a run-time parameter may have: those of poxel fields.
    pub fn is_parameter(self) -> bool {
        self.field_type().is_some()
    }
    /// True for one-register numeric types.
    pub fn is_scalar(self) -> bool {
        matches!(self, Type::Float | Type::Int)
    }
    /// The VM field type of a value type.
    pub fn field_type(self) -> Option<poxel_vm::FieldType> {
        use poxel_vm::FieldType as F;
        Some(match self {
            Type::Float => F::Float,
            Type::Int => F::Int,
            Type::Bool => F::Bool,
            Type::Vec2 => F::Vec2,
            Type::Vec3 => F::Vec3,
            Type::Color => F::Color,
            _ => return None,
        })
    }
    /// The type of a VM field type.
    pub fn of_field(t: poxel_vm::FieldType) -> Type {
        use poxel_vm::FieldType as F;
        match t {
            F::Float => Type::Float,
            F::Int => Type::Int,
            F::Bool => Type::Bool,
            F::Vec2 => Type::Vec2,
            F::Vec3 => Type::Vec3,
            F::Color => Type::Color,
        }
    }
}

impl fmt::Display for Type {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
