//! [`Program`]: bytecode plus everything an embedder needs to run it — register types, the
//! poxel fields bound to registers, the constant pool, texture names and host services.

use crate::op::{Op, Reg, Services};

/// The class of a register: float lanes or a lane mask.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum RegType {
    /// One `f32` per lane.
    Float,
    /// One mask per lane (all bits set for true, zero for false).
    Mask,
}

/// The type of a poxel field.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum FieldType {
    /// One float.
    Float,
    /// An integer, held exactly in a float register (|n| ≤ 2^24).
    Int,
    /// A boolean, held in a mask register.
    Bool,
    /// Two floats.
    Vec2,
    /// Three floats.
    Vec3,
    /// Three floats (linear RGB).
    Color,
}

impl FieldType {
    /// The number of registers a value of this type occupies.
    pub fn components(self) -> usize {
        match self {
            FieldType::Float | FieldType::Int | FieldType::Bool => 1,
            FieldType::Vec2 => 2,
            FieldType::Vec3 | FieldType::Color => 3,
        }
    }
    /// The register class of its components.
    pub fn reg_type(self) -> RegType {
        match self {
            FieldType::Bool => RegType::Mask,
            _ => RegType::Float,
        }
    }
    /// The type's name in the language and the text format.
    pub fn name(self) -> &'static str {
        match self {
            FieldType::Float => "float",
            FieldType::Int => "int",
            FieldType::Bool => "bool",
            FieldType::Vec2 => "vec2",
            FieldType::Vec3 => "vec3",
            FieldType::Color => "color",
        }
    }
    /// The type named `name`.
    pub fn from_name(name: &str) -> Option<FieldType> {
        Some(match name {
            "float" => FieldType::Float,
            "int" => FieldType::Int,
            "bool" => FieldType::Bool,
            "vec2" => FieldType::Vec2,
            "vec3" => FieldType::Vec3,
            "color" => FieldType::Color,
            _ => return None,
        })
    }
}

/// A built-in poxel field: name, type and group (G geometry, M material, L lighting, C colour).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct BuiltinField {
    /// The field's name in the language.
    pub name: &'static str,
    /// Its type.
    pub ty: FieldType,
    /// `'G'`, `'M'`, `'L'` or `'C'`.
    pub group: char,
    /// What it holds.
    pub doc: &'static str,
}

macro_rules! builtins {
    ($( $name:literal : $ty:ident, $group:literal, $doc:literal; )*) => {
        /// The built-in fields of the poxel, with what each holds (the language's field
        /// names, see `compiler/README.md`). A renderer fills only those a program reads.
        pub const BUILTIN_FIELDS: &[BuiltinField] = &[
            $( BuiltinField { name: $name, ty: FieldType::$ty, group: $group, doc: $doc }, )*
        ];
    };
}

builtins! {
    "P": Vec3, 'G', "position of the shaded point (world space)";
    "N": Vec3, 'G', "shading normal (unit, facing the viewer)";
    "Ng": Vec3, 'G', "geometric normal (unit, facing the viewer)";
    "uv": Vec2, 'G', "texture coordinates";
    "dPdu": Vec3, 'G', "tangent along u";
    "dPdv": Vec3, 'G', "tangent along v";
    "I": Vec3, 'G', "unit direction from the point towards the viewer";
    "eye": Vec3, 'G', "origin of the ray that hit the point (the camera for primary rays)";
    "t": Float, 'G', "hit distance along the ray";
    "backface": Bool, 'G', "the ray hit the back of the surface (N and Ng were flipped to face the viewer): it leaves a closed object";
    "duvdx": Vec2, 'G', "change of uv per pixel step in x (ray differential)";
    "duvdy": Vec2, 'G', "change of uv per pixel step in y (ray differential)";
    "kd": Color, 'M', "diffuse colour";
    "ks": Color, 'M', "specular colour";
    "roughness": Float, 'M', "microfacet roughness (GGX alpha = roughness²)";
    "ior": Float, 'M', "index of refraction";
    "opacity": Float, 'M', "1 opaque, 0 invisible (the renderer continues the ray behind)";
    "emission": Color, 'M', "emitted radiance";
    "L": Vec3, 'L', "unit direction to the current light sample";
    "Cl": Color, 'L', "light arriving from the current light sample";
    "Ldist": Float, 'L', "distance to the current light sample";
    "light": Int, 'L', "index of the current light";
    "Lpdf": Float, 'L', "solid-angle density of the current light sample's direction (+inf for point and directional lights)";
    "ray_pdf": Float, 'G', "solid-angle density of the sampled direction that made the ray (`bounce`); +inf for camera rays and `trace`";
    "C": Color, 'C', "the result colour (radiance towards the viewer)";
    "depth": Int, 'C', "ray depth (0 for camera rays)";
}

/// Looks up a built-in field by name.
pub fn builtin_field(name: &str) -> Option<&'static BuiltinField> {
    BUILTIN_FIELDS.iter().find(|f| f.name == name)
}

/// A poxel field bound to registers `reg .. reg + ty.components()`.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldSlot {
    /// The field's name (built-in or user-declared).
    pub name: String,
    /// Its type.
    pub ty: FieldType,
    /// Its first register.
    pub reg: Reg,
    /// The program reads the value the host puts there.
    pub read: bool,
    /// The program writes it (the host may read the result).
    pub written: bool,
}

/// A run-time parameter: registers `reg .. reg + ty.components()` hold the same value in
/// every lane, filled when a packet is bound (the program's own [`ParamSlot::value`] by
/// [`Packet::bind`](crate::Packet::bind), another by
/// [`Packet::bind_params`](crate::Packet::bind_params)); the code never writes them. One
/// program serves every material with its graph; each material has its own parameter block.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamSlot {
    /// The parameter's name.
    pub name: String,
    /// Its type.
    pub ty: FieldType,
    /// Its first register.
    pub reg: Reg,
    /// The value the program was compiled with, one float per component (booleans 0 or 1).
    pub value: Vec<f32>,
}

impl ParamSlot {
    /// `Ok` if `value` has one float per component of the parameter's type.
    pub fn check(&self, value: &[f32]) -> Result<(), ParamError> {
        let expected = self.ty.components();
        if value.len() == expected {
            Ok(())
        } else {
            Err(ParamError::Components {
                name: self.name.clone(),
                ty: self.ty.name(),
                expected,
                found: value.len(),
            })
        }
    }
}

/// Values for the parameters of one program, one float per component in the order of
/// [`Program::params`] (booleans 0 or 1): what [`Packet::bind_params`](crate::Packet::bind_params)
/// fills the parameter registers with.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ParamBlock {
    values: Vec<f32>,
}

/// Why a parameter value was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ParamError {
    /// The program has no parameter of that name.
    #[error("the program has no parameter `{0}`")]
    NoParam(String),
    /// The value has the wrong number of components.
    #[error("parameter `{name}` is a {ty}: it takes {expected} values, not {found}")]
    Components {
        /// The parameter.
        name: String,
        /// Its type's name.
        ty: &'static str,
        /// Its component count.
        expected: usize,
        /// The values given.
        found: usize,
    },
    /// The block was made for another program (its length differs).
    #[error("the parameter block holds {found} values; the program's parameters take {expected}")]
    Layout {
        /// The program's parameter components.
        expected: usize,
        /// The block's.
        found: usize,
    },
}

impl ParamBlock {
    /// The values `program` was compiled with.
    pub fn of(program: &Program) -> ParamBlock {
        ParamBlock {
            values: program
                .params
                .iter()
                .flat_map(|p| p.value.iter().copied())
                .collect(),
        }
    }
    /// Sets parameter `name` of `program` (the program this block is for) to `value`.
    /// An integer parameter takes its value as a float; a boolean 0 or 1 (any non-zero is
    /// true).
    pub fn set(&mut self, program: &Program, name: &str, value: &[f32]) -> Result<(), ParamError> {
        let mut offset = 0;
        for p in &program.params {
            let n = p.ty.components();
            if p.name == name {
                p.check(value)?;
                let found = self.values.len();
                let dst = self
                    .values
                    .get_mut(offset..offset + n)
                    .ok_or(ParamError::Layout {
                        expected: program.param_components(),
                        found,
                    })?;
                dst.copy_from_slice(value);
                return Ok(());
            }
            offset += n;
        }
        Err(ParamError::NoParam(name.to_string()))
    }
    /// The values, in the order of the program's parameters.
    pub fn values(&self) -> &[f32] {
        &self.values
    }
}

/// A bytecode program: what a compiler produces and what the VM runs once verified.
///
/// Registers `0..regs.len()` hold, by convention, the fields first, then the parameters, then
/// the constants, then the prologue's results, then temporaries; only `fields`, `params`,
/// `consts` and `prologue` give registers a meaning, so any layout verifies.
///
/// Two sections of code: the **prologue** runs once per parameter block (when a packet is
/// bound, on one lane, with the interpreter's own handlers), the **code** once per packet.
/// The prologue is straight-line and pure: it reads parameters, constants and its own
/// results, calls no host service, and the registers it writes (its *uniform registers*)
/// hold the same value in every lane of a bound packet; the code only reads them.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Program {
    /// The instructions run once per packet.
    pub code: Vec<Op>,
    /// The instructions run once per parameter block (see the type's documentation): what
    /// depends only on parameters and constants. Empty for a program without one.
    pub prologue: Vec<Op>,
    /// The class of every register.
    pub regs: Vec<RegType>,
    /// Fields bound to registers.
    pub fields: Vec<FieldSlot>,
    /// Constant registers and their values, filled when a packet is bound; never written.
    pub consts: Vec<(Reg, f32)>,
    /// Texture file names, indexed by the `tex` ops' slot.
    pub textures: Vec<String>,
    /// Run-time parameters: registers filled from a parameter block, never written.
    pub params: Vec<ParamSlot>,
}

impl Program {
    /// The host services the code calls.
    pub fn services(&self) -> Services {
        self.prologue
            .iter()
            .chain(&self.code)
            .fold(Services::NONE, |s, op| s.union(op.service()))
    }

    /// The parameter named `name`.
    pub fn param(&self, name: &str) -> Option<&ParamSlot> {
        self.params.iter().find(|p| p.name == name)
    }

    /// The number of floats a parameter block of this program holds.
    pub fn param_components(&self) -> usize {
        self.params.iter().map(|p| p.ty.components()).sum()
    }

    /// The field bound under `name`.
    pub fn field(&self, name: &str) -> Option<&FieldSlot> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// Recomputes every field's `read` and `written` flags from the code: a field is read if
    /// any op uses one of its registers as a source, written if any op defines one.
    pub fn derive_field_access(&mut self) {
        let mut read = vec![false; self.regs.len()];
        let mut written = vec![false; self.regs.len()];
        for op in self.prologue.iter().chain(&self.code) {
            op.for_each_reg(|r, n, kind| {
                for i in r.index()..(r.index() + n).min(self.regs.len()) {
                    if kind.is_def() {
                        written[i] = true;
                    } else {
                        read[i] = true;
                    }
                }
            });
        }
        for f in &mut self.fields {
            let range = f.reg.index()..(f.reg.index() + f.ty.components()).min(self.regs.len());
            f.read = range.clone().any(|i| read[i]);
            f.written = range.into_iter().any(|i| written[i]);
        }
    }

    /// The number of registers.
    pub fn reg_count(&self) -> usize {
        self.regs.len()
    }
}
