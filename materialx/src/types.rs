//! MaterialX data types, how poxel holds each, and values written in documents
//! (`value="0.1, 0.2, 0.3"`) as poxel expressions.
//!
//! Poxel's values hold at most three components, so the importer holds a four-component
//! value (`color4`, `vector4`) as two: its first three components (a `color3` or `vector3`,
//! [`MxType::first_three`]) and its fourth (a `float`), each its own expression
//! (`translate::Val`'s `e` and `w`).

use poxel_compiler::builder::{boolean, call, float, int, string, E};
use poxel_compiler::Type;

/// A MaterialX data type.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum MxType {
    /// `float`.
    Float,
    /// `integer`.
    Integer,
    /// `boolean`.
    Boolean,
    /// `color3`.
    Color3,
    /// `color4`.
    Color4,
    /// `vector2`.
    Vector2,
    /// `vector3`.
    Vector3,
    /// `vector4`.
    Vector4,
    /// `matrix33`.
    Matrix33,
    /// `matrix44`.
    Matrix44,
    /// `string`.
    String,
    /// `filename`.
    Filename,
    /// `surfaceshader`.
    SurfaceShader,
    /// `displacementshader`.
    DisplacementShader,
    /// `volumeshader`.
    VolumeShader,
    /// `lightshader`.
    LightShader,
    /// `material`.
    Material,
    /// `multioutput` (a node with several outputs).
    MultiOutput,
    /// Any other type name (`geomname`, arrays, BSDFs, …): nothing poxel evaluates.
    Other,
}

impl MxType {
    /// The type named `name` in a document ([`MxType::Other`] for one poxel has no use for).
    pub fn from_name(name: &str) -> MxType {
        NAMES
            .iter()
            .find(|(_, n)| *n == name)
            .map_or(MxType::Other, |(t, _)| *t)
    }

    /// The poxel type holding a value of this type, if poxel holds it.
    pub fn poxel(self) -> Option<Type> {
        Some(match self {
            MxType::Float => Type::Float,
            MxType::Integer => Type::Int,
            MxType::Boolean => Type::Bool,
            MxType::Color3 => Type::Color,
            MxType::Vector2 => Type::Vec2,
            MxType::Vector3 => Type::Vec3,
            MxType::String | MxType::Filename => Type::Str,
            _ => return None,
        })
    }

    /// The type of the first three components of a four-component type (`color3` of a
    /// `color4`, `vector3` of a `vector4`), which the importer holds apart from the fourth
    /// (a `float`); `None` for the other types.
    pub fn first_three(self) -> Option<MxType> {
        match self {
            MxType::Color4 => Some(MxType::Color3),
            MxType::Vector4 => Some(MxType::Vector3),
            _ => None,
        }
    }

    /// Whether the importer holds values of this type: as one poxel value
    /// ([`MxType::poxel`]), or a four-component one as two ([`MxType::first_three`]).
    pub fn held(self) -> bool {
        self.poxel().is_some() || self.first_three().is_some()
    }

    /// The number of float components (0 for non-numeric types).
    pub fn components(self) -> usize {
        match self {
            MxType::Float | MxType::Integer | MxType::Boolean => 1,
            MxType::Vector2 => 2,
            MxType::Color3 | MxType::Vector3 => 3,
            MxType::Color4 | MxType::Vector4 => 4,
            MxType::Matrix33 => 9,
            MxType::Matrix44 => 16,
            _ => 0,
        }
    }

    /// A value of this type with every component `x` (a `float`-typed expression is
    /// broadcast by the constructor).
    pub fn splat(self, x: E) -> Option<E> {
        Some(match self {
            MxType::Float => call("float", [x]),
            MxType::Color3 => call("color", [x]),
            MxType::Vector2 => call("vec2", [x.clone(), x]),
            MxType::Vector3 => call("vec3", [x.clone(), x.clone(), x]),
            _ => return None,
        })
    }
}

/// `text` (a document's `value=`) as an expression of type `ty`, or why it is not one; of a
/// four-component type, the expression of its first three components and that of its fourth.
pub fn parse_value(ty: MxType, text: &str) -> Result<(E, Option<E>), String> {
    let numbers = || -> Result<Vec<f64>, String> {
        text.split(',')
            .map(|p| {
                let p = p.trim();
                p.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| format!("`{p}` is not a finite number"))
            })
            .collect()
    };
    let exactly = |n: usize| -> Result<Vec<f64>, String> {
        let v = numbers()?;
        if v.len() == n {
            Ok(v)
        } else {
            Err(format!(
                "a {} needs {n} numbers, `{text}` has {}",
                type_name(ty),
                v.len()
            ))
        }
    };
    if let Some(three) = ty.first_three() {
        let v = exactly(4)?;
        let f = if three == MxType::Color3 {
            "color"
        } else {
            "vec3"
        };
        let first = call(f, [float(v[0]), float(v[1]), float(v[2])]);
        return Ok((first, Some(float(v[3]))));
    }
    Ok((
        match ty {
            MxType::Float => float(exactly(1)?[0]),
            MxType::Integer => {
                let t = text.trim();
                let n: i32 = t
                    .parse()
                    .map_err(|_| format!("`{t}` is not a 32-bit integer"))?;
                int(n as i64)
            }
            MxType::Boolean => match text.trim() {
                "true" => boolean(true),
                "false" => boolean(false),
                t => return Err(format!("`{t}` is not a boolean (true or false)")),
            },
            MxType::Color3 => {
                let v = exactly(3)?;
                call("color", [float(v[0]), float(v[1]), float(v[2])])
            }
            MxType::Vector3 => {
                let v = exactly(3)?;
                call("vec3", [float(v[0]), float(v[1]), float(v[2])])
            }
            MxType::Vector2 => {
                let v = exactly(2)?;
                call("vec2", [float(v[0]), float(v[1])])
            }
            MxType::String | MxType::Filename => string(text),
            other => return Err(format!("poxel holds no {} value", type_name(other))),
        },
        None,
    ))
}

/// The document's name of `ty`.
pub fn type_name(ty: MxType) -> &'static str {
    NAMES
        .iter()
        .find(|(t, _)| *t == ty)
        .map_or("(another type)", |(_, n)| n)
}

/// Each type and its name in documents.
const NAMES: &[(MxType, &str)] = &[
    (MxType::Float, "float"),
    (MxType::Integer, "integer"),
    (MxType::Boolean, "boolean"),
    (MxType::Color3, "color3"),
    (MxType::Color4, "color4"),
    (MxType::Vector2, "vector2"),
    (MxType::Vector3, "vector3"),
    (MxType::Vector4, "vector4"),
    (MxType::Matrix33, "matrix33"),
    (MxType::Matrix44, "matrix44"),
    (MxType::String, "string"),
    (MxType::Filename, "filename"),
    (MxType::SurfaceShader, "surfaceshader"),
    (MxType::DisplacementShader, "displacementshader"),
    (MxType::VolumeShader, "volumeshader"),
    (MxType::LightShader, "lightshader"),
    (MxType::Material, "material"),
    (MxType::MultiOutput, "multioutput"),
];
