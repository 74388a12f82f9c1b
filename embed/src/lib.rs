//! # poxel-embed
//!
//! Poxel inside another renderer, from `.pxl` source to shaded samples: one entry point that
//! takes source (or a [`builder`] graph), a material name, an optimization level, scene facts
//! and parameter values, and gives a verified [`Shader`] — its fields (names, types, register
//! layout), the parameter values it was specialized on, the services it calls. A
//! [`ShaderPacket`] is filled by field name, run with the embedder's [`Host`] and read back.
//!
//! ```
//! use poxel_embed::{Level, Request, Session, Vm};
//! use poxel_embed::testing::TestHost;
//!
//! let mut session = Session::new(); // the standard library is always there
//! session
//!     .add_source("scene.pxl", "material plastic = checker(4.0) >> shadowed(lambert());")
//!     .unwrap();
//! let request = Request::new(Level::O2).param("scale", poxel_embed::Value::Float(2.0));
//! let shader = session.compile("plastic", &request).unwrap();
//! assert!(shader.field("P").unwrap().read);
//! assert!(shader.field("C").unwrap().written);
//!
//! let mut packet = shader.packet(8).unwrap();
//! for lane in 0..8 {
//!     packet.set("P", lane, &[lane as f32, 0.0, 0.0]).unwrap();
//!     packet.set("N", lane, &[0.0, 1.0, 0.0]).unwrap();
//!     packet.set("uv", lane, &[lane as f32 / 8.0, 0.5]).unwrap();
//! }
//! let mut host = TestHost::two_lights(); // the embedder's lights and shadow rays
//! shader.run(&mut Vm::new(), &mut packet, &mut host).unwrap();
//! let c = packet.get("C", 3).unwrap();
//! assert!(c.iter().all(|x| x.is_finite() && *x > 0.0));
//! ```
//!
//! Bad input is an [`EmbedError`], never a panic: source with errors (the rendered
//! diagnostics), an unknown material or parameter, a field the program does not have, a lane
//! outside the packet, a value with the wrong number of components, a packet of another
//! shader.
//!
//! # Threads
//!
//! A [`Shader`] is immutable and cheap to clone (`Arc`): share it between threads. A
//! [`ShaderPacket`] and a [`Vm`] (scratch memory) belong to one thread at a time, as does
//! the [`Session`] (compiling needs `&mut`).
#![deny(missing_docs)]

use poxel_optimizer::cache::SpecializationKey;
use poxel_optimizer::Options;
use poxel_vm::{Packet, PacketError, VerifiedProgram, VerifyError};
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

pub use poxel_compiler::{builder, Type, Value};
pub use poxel_optimizer::{Facts, Level};
pub use poxel_vm::host::{LaneMask, Vec3Lanes, Vec3LanesMut};
pub use poxel_vm::{testing, FieldSlot, FieldType, Host, Services, Vm, DEFAULT_WIDTH, WIDTHS};

/// What can go wrong between source and shaded samples.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EmbedError {
    /// Source (or a graph) that does not parse or check: the rendered diagnostics, with file,
    /// line and column.
    #[error("{0}")]
    Source(String),
    /// A material that does not compile (unknown name, unknown or mistyped parameter, a
    /// program too large): the rendered diagnostics.
    #[error("{0}")]
    Compile(String),
    /// The generated program failed verification (a compiler bug; never run).
    #[error("the compiled program does not verify: {0}")]
    Verify(VerifyError),
    /// A packet width that is not one of [`WIDTHS`], or more lanes than the width.
    #[error(transparent)]
    Packet(#[from] PacketError),
    /// The shader has no field of this name.
    #[error("the shader has no field `{0}`")]
    NoField(String),
    /// A value with another number of components than its field's type.
    #[error("field `{field}` is a {ty} ({expected} components); {given} given")]
    Components {
        /// The field.
        field: String,
        /// Its type's name.
        ty: &'static str,
        /// The components of the type.
        expected: usize,
        /// The components given.
        given: usize,
    },
    /// A component index past the field's type.
    #[error("field `{field}` has {components} components; there is no component {component}")]
    Component {
        /// The field.
        field: String,
        /// The components of its type.
        components: usize,
        /// The component asked for.
        component: usize,
    },
    /// A lane (or a run of lanes) outside the packet.
    #[error("lane {lane} is outside the packet's {width} lanes")]
    Lane {
        /// The first lane outside.
        lane: usize,
        /// The packet's width.
        width: usize,
    },
    /// A packet made by another shader.
    #[error("the packet was made for shader `{packet}`, not for `{shader}`")]
    WrongShader {
        /// The material of the packet's shader.
        packet: String,
        /// The material of the shader asked to run it.
        shader: String,
    },
}

/// How to compile a material: the level, the scene facts the optimizer may specialize on
/// (from `-O2`), and the values of the material's top-level parameters (folded into the
/// program; a parameter left out keeps its default).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Request {
    /// The optimization level (`O1`/`O2` are exact: the same bits as `O0`).
    pub level: Level,
    /// What the embedder knows about its scene (all optional).
    pub facts: Facts,
    /// Parameter values by name.
    pub params: Vec<(String, Value)>,
}

impl Request {
    /// A request for `level`, no facts, every parameter at its default.
    pub fn new(level: Level) -> Request {
        Request {
            level,
            ..Request::default()
        }
    }

    /// Sets parameter `name` to `value` (replacing an earlier value of it).
    pub fn param(mut self, name: &str, value: Value) -> Request {
        self.set_param(name, value);
        self
    }

    /// Sets parameter `name` to `value` (replacing an earlier value of it).
    pub fn set_param(&mut self, name: &str, value: Value) {
        match self.params.iter_mut().find(|(n, _)| n == name) {
            Some(slot) => slot.1 = value,
            None => self.params.push((name.to_string(), value)),
        }
    }
}

/// Source files and the shaders compiled from them: the compiler's session (the standard
/// library always loaded) and the shaders by specialization key, so asking again for the same
/// material, level, facts and parameter values gives the same [`Shader`] without compiling.
pub struct Session {
    session: poxel_compiler::Session,
    shaders: HashMap<SpecializationKey, Shader>,
}

impl Default for Session {
    fn default() -> Session {
        Session::new()
    }
}

impl Session {
    /// A session with the standard library.
    pub fn new() -> Session {
        Session {
            session: poxel_compiler::Session::new(),
            shaders: HashMap::new(),
        }
    }

    /// Adds a `.pxl` file's text under `name` (the name diagnostics show).
    pub fn add_source(&mut self, name: &str, text: &str) -> Result<(), EmbedError> {
        self.session
            .add_source(name, text)
            .map_err(|d| EmbedError::Source(d.render(false)))
    }

    /// Adds a shader graph built in Rust (see [`builder`]).
    pub fn add_graph(&mut self, name: &str, graph: &builder::Graph) -> Result<(), EmbedError> {
        self.session
            .add_graph(name, graph)
            .map_err(|d| EmbedError::Source(d.render(false)))
    }

    /// Bounds every light loop (`each_light`) to `lights` iterations: the most lights the
    /// embedder will ever report. Programs already compiled keep their bound.
    pub fn set_light_loop_bound(&mut self, lights: u32) {
        if lights != self.session.light_loop_bound() {
            self.session.set_light_loop_bound(lights);
            // The keys do not hold the bound.
            self.shaders.clear();
        }
    }

    /// The names of the materials defined so far, in definition order.
    pub fn materials(&self) -> Vec<String> {
        self.session.materials()
    }

    /// Compiles `material` as `request` asks — lower, optimize, generate bytecode, verify —
    /// or gives the shader compiled before for the same request.
    pub fn compile(&mut self, material: &str, request: &Request) -> Result<Shader, EmbedError> {
        let options = Options {
            facts: request.facts.clone(),
            ..Options::level(request.level)
        };
        let key = SpecializationKey::new(material, &request.params, &options);
        if let Some(shader) = self.shaders.get(&key) {
            return Ok(shader.clone());
        }
        let compiled = poxel_optimizer::compile(&self.session, material, &request.params, &options)
            .map_err(|d| EmbedError::Compile(d.render(false)))?;
        let program = poxel_vm::verify(compiled.program).map_err(EmbedError::Verify)?;
        let shader = Shader(Arc::new(ShaderData {
            id: NEXT_SHADER.fetch_add(1, Ordering::Relaxed),
            material: material.to_string(),
            level: request.level,
            params: request.params.clone(),
            program,
        }));
        self.shaders.insert(key, shader.clone());
        Ok(shader)
    }
}

/// Distinguishes shaders, so a packet of one is refused by another.
static NEXT_SHADER: AtomicU64 = AtomicU64::new(1);

/// A compiled, verified material: immutable, shared by cloning.
#[derive(Clone, Debug)]
pub struct Shader(Arc<ShaderData>);

#[derive(Debug)]
struct ShaderData {
    id: u64,
    material: String,
    level: Level,
    params: Vec<(String, Value)>,
    program: VerifiedProgram,
}

impl Shader {
    /// The material it was compiled from.
    pub fn material(&self) -> &str {
        &self.0.material
    }

    /// The level it was compiled at.
    pub fn level(&self) -> Level {
        self.0.level
    }

    /// The parameter values it was specialized on (the others have their defaults).
    pub fn params(&self) -> &[(String, Value)] {
        &self.0.params
    }

    /// The verified bytecode.
    pub fn program(&self) -> &VerifiedProgram {
        &self.0.program
    }

    /// The poxel fields of the program: name, type, first register, whether the program
    /// reads it (the embedder fills it) and writes it (the embedder may read it back).
    pub fn fields(&self) -> &[FieldSlot] {
        &self.0.program.program().fields
    }

    /// The field named `name`.
    pub fn field(&self, name: &str) -> Option<&FieldSlot> {
        self.0.program.program().field(name)
    }

    /// The host services the program calls: the [`Host`] methods that must answer.
    pub fn services(&self) -> Services {
        self.0.program.program().services()
    }

    /// The texture names, indexed by the slot [`Host::texture`] is called with.
    pub fn textures(&self) -> &[String] {
        &self.0.program.program().textures
    }

    /// A packet of `width` lanes (one of [`WIDTHS`]) for this shader, every field zero and
    /// every lane holding a sample.
    pub fn packet(&self, width: usize) -> Result<ShaderPacket, EmbedError> {
        Ok(ShaderPacket {
            packet: Packet::new(&self.0.program, width)?,
            shader: self.clone(),
        })
    }

    /// Runs the program over the first [`ShaderPacket::len`] lanes of `packet`, calling
    /// `host` for services.
    pub fn run(
        &self,
        vm: &mut Vm,
        packet: &mut ShaderPacket,
        host: &mut dyn Host,
    ) -> Result<(), EmbedError> {
        if packet.shader.0.id != self.0.id {
            return Err(EmbedError::WrongShader {
                packet: packet.shader.material().to_string(),
                shader: self.material().to_string(),
            });
        }
        vm.run(&self.0.program, &mut packet.packet, host);
        Ok(())
    }
}

/// The samples of one packet for one [`Shader`]: fields set and read by name, lane by lane or
/// a component's lanes at once.
#[derive(Clone, Debug)]
pub struct ShaderPacket {
    packet: Packet,
    shader: Shader,
}

impl ShaderPacket {
    /// The shader the packet was made for.
    pub fn shader(&self) -> &Shader {
        &self.shader
    }

    /// The number of lanes.
    pub fn width(&self) -> usize {
        self.packet.width()
    }

    /// The number of lanes, from lane 0, that hold samples (a run shades only those).
    pub fn len(&self) -> usize {
        self.packet.len()
    }

    /// True if no lane holds a sample.
    pub fn is_empty(&self) -> bool {
        self.packet.is_empty()
    }

    /// Sets how many lanes, from lane 0, hold samples.
    pub fn set_len(&mut self, len: usize) -> Result<(), EmbedError> {
        Ok(self.packet.set_len(len)?)
    }

    /// Zeroes every field for the next samples (what [`Shader::packet`] starts with).
    pub fn clear(&mut self) {
        self.packet.bind(&self.shader.0.program);
    }

    /// The packet's register file (for a [`Vm`] run by hand and for inspection).
    pub fn packet(&self) -> &Packet {
        &self.packet
    }

    fn slot(&self, field: &str) -> Result<&FieldSlot, EmbedError> {
        self.shader
            .field(field)
            .ok_or_else(|| EmbedError::NoField(field.to_string()))
    }

    fn check_lane(&self, lane: usize) -> Result<(), EmbedError> {
        if lane >= self.width() {
            return Err(EmbedError::Lane {
                lane,
                width: self.width(),
            });
        }
        Ok(())
    }

    /// Writes `value`, one number per component of the field's type, into `field` at `lane`
    /// (booleans: non-zero is true).
    pub fn set(&mut self, field: &str, lane: usize, value: &[f32]) -> Result<(), EmbedError> {
        self.check_lane(lane)?;
        let slot = self.slot(field)?.clone();
        let expected = slot.ty.components();
        if value.len() != expected {
            return Err(EmbedError::Components {
                field: field.to_string(),
                ty: slot.ty.name(),
                expected,
                given: value.len(),
            });
        }
        self.packet.set(&slot, lane, value);
        Ok(())
    }

    /// Reads `field` at `lane`: its components (booleans as 0 or 1), as many as its type has.
    pub fn get(&self, field: &str, lane: usize) -> Result<Vec<f32>, EmbedError> {
        self.check_lane(lane)?;
        let slot = self.slot(field)?;
        let value = self.packet.get(slot, lane);
        Ok(value[..slot.ty.components()].to_vec())
    }

    /// Writes component `component` of `field` in lanes `0..values.len()` at once (booleans:
    /// non-zero is true).
    pub fn set_lanes(
        &mut self,
        field: &str,
        component: usize,
        values: &[f32],
    ) -> Result<(), EmbedError> {
        let reg = self.component(field, component, values.len())?;
        let mask = self.slot(field)?.ty.reg_type() == poxel_vm::RegType::Mask;
        let lanes = &mut self.packet.lanes_mut(reg)[..values.len()];
        if mask {
            for (l, &v) in lanes.iter_mut().zip(values) {
                *l = f32::from_bits(if v != 0.0 { u32::MAX } else { 0 });
            }
        } else {
            lanes.copy_from_slice(values);
        }
        Ok(())
    }

    /// Reads component `component` of `field` in lanes `0..out.len()` at once (booleans as 0
    /// or 1).
    pub fn get_lanes(
        &self,
        field: &str,
        component: usize,
        out: &mut [f32],
    ) -> Result<(), EmbedError> {
        let reg = self.component(field, component, out.len())?;
        let mask = self.slot(field)?.ty.reg_type() == poxel_vm::RegType::Mask;
        let lanes = &self.packet.lanes(reg)[..out.len()];
        if mask {
            for (o, l) in out.iter_mut().zip(lanes) {
                *o = if l.to_bits() != 0 { 1.0 } else { 0.0 };
            }
        } else {
            out.copy_from_slice(lanes);
        }
        Ok(())
    }

    /// The register of component `component` of `field`, checking that `lanes` lanes fit.
    fn component(
        &self,
        field: &str,
        component: usize,
        lanes: usize,
    ) -> Result<poxel_vm::Reg, EmbedError> {
        if lanes > self.width() {
            return Err(EmbedError::Lane {
                lane: self.width(),
                width: self.width(),
            });
        }
        let slot = self.slot(field)?;
        let components = slot.ty.components();
        if component >= components {
            return Err(EmbedError::Component {
                field: field.to_string(),
                components,
                component,
            });
        }
        Ok(poxel_vm::Reg(slot.reg.0 + component as u16))
    }
}
