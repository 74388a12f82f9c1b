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
//! # Parameter blocks: generic or specialized
//!
//! Lowering makes every numeric, colour, vector, `int` and `bool` parameter of the material's
//! top-level shader calls a *run-time parameter* of the program ([`Shader::param_slots`]),
//! read from registers a packet fills with a parameter block. By default (`-O2`/`-O3`) the
//! optimizer's `specialize_params` folds the request's values into the code: the fastest
//! program, one compile per set of values, and no run-time parameters left. A request with
//! [`Request::generic()`] keeps them (at `-O0`/`-O1` every program is generic anyway): one
//! program for every material of the graph, each packet given its material's values with
//! [`ShaderPacket::set_param`]. Either way the results are the same, bit for bit, up to
//! `-O2` (at `-O3`, whose approximations may treat a folded constant otherwise than a
//! run-time value, within its error budget):
//!
//! ```
//! use poxel_embed::{Level, Request, Session, Value, Vm};
//! use poxel_embed::testing::TestHost;
//!
//! let mut session = Session::new();
//! session
//!     .add_source("scene.pxl", "material plastic = checker(4.0) >> shadowed(lambert());")
//!     .unwrap();
//! // One generic program for every colour pair...
//! let generic = session
//!     .compile("plastic", &Request::new(Level::O2).generic(true))
//!     .unwrap();
//! assert!(!generic.is_specialized());
//! assert!(generic.param_slot("a").is_some() && generic.param_slot("scale").is_some());
//!
//! let shade = |shader: &poxel_embed::Shader, values: &[(&str, [f32; 3])]| {
//!     let mut packet = shader.packet(8).unwrap();
//!     for (name, value) in values {
//!         packet.set_param(name, value).unwrap(); // stays for later runs of this packet
//!     }
//!     for lane in 0..8 {
//!         packet.set("P", lane, &[lane as f32 * 0.3, 0.0, 0.0]).unwrap();
//!         packet.set("N", lane, &[0.0, 1.0, 0.0]).unwrap();
//!         packet.set("uv", lane, &[lane as f32 / 8.0, 0.3]).unwrap();
//!     }
//!     let mut host = TestHost::two_lights();
//!     shader.run(&mut Vm::new(), &mut packet, &mut host).unwrap();
//!     (0..8).flat_map(|lane| packet.get("C", lane).unwrap()).collect::<Vec<f32>>()
//! };
//! let red = [("a", [0.9, 0.1, 0.1]), ("b", [0.2, 0.0, 0.0])];
//! let blue = [("a", [0.1, 0.2, 0.9]), ("b", [0.0, 0.0, 0.3])];
//! let (generic_red, generic_blue) = (shade(&generic, &red), shade(&generic, &blue));
//! assert_ne!(generic_red, generic_blue);
//!
//! // ...gives the bits of each material compiled specialized on its values.
//! for (values, generic_result) in [(&red, &generic_red), (&blue, &generic_blue)] {
//!     let mut request = Request::new(Level::O2);
//!     for (name, value) in values.iter() {
//!         request.set_param(name, Value::Vec3(*value));
//!     }
//!     let specialized = session.compile("plastic", &request).unwrap();
//!     assert!(specialized.is_specialized() && specialized.param_slots().is_empty());
//!     let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
//!     assert_eq!(bits(&shade(&specialized, &[])), bits(generic_result));
//! }
//! ```
//!
//! Choose generic when values change often (an editor, a material library shaded from one
//! graph, parameters animated per frame) or when compile time counts (many materials, time to
//! first pixel); choose specialized for the materials that take most of the shading time once
//! their values are fixed (the specialized program skips what the values switch off).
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

mod cache;
mod graph;
mod host;

use poxel_optimizer::cache::SpecializationKey;
use poxel_optimizer::Options;
use poxel_vm::{Packet, PacketError, VerifiedProgram, VerifyError};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use cache::ShaderCache;
use host::LightWatch;

pub use cache::DEFAULT_CACHE_CAPACITY;
pub use graph::MAX_GRAPH_DEPTH;
pub use host::HostCall;
pub use poxel_compiler::{builder, Type, Value};
pub use poxel_optimizer::{Facts, Level, DEFAULT_ERROR_BUDGET};
pub use poxel_vm::host::{LaneMask, Vec3Lanes, Vec3LanesMut};
pub use poxel_vm::{
    testing, FieldSlot, FieldType, Host, ParamBlock, ParamSlot, Services, Vm, DEFAULT_WIDTH, WIDTHS,
};

/// This crate's version, e.g. `0.1.0` (the C API's `pxl_version` packs the same numbers).
pub fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

/// This crate's version as `(major, minor, patch)`.
pub fn version_parts() -> (u32, u32, u32) {
    let part = |s: &str| s.parse().expect("Cargo gives numeric version parts");
    (
        part(env!("CARGO_PKG_VERSION_MAJOR")),
        part(env!("CARGO_PKG_VERSION_MINOR")),
        part(env!("CARGO_PKG_VERSION_PATCH")),
    )
}

/// This crate's version as one number, `(major << 16) | (minor << 8) | patch`, as the C API's
/// `pxl_version` gives it: versions compare as numbers.
pub fn version_number() -> u32 {
    let (major, minor, patch) = version_parts();
    (major << 16) | (minor << 8) | patch
}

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
    /// The generated program does not verify, so it never runs: it exceeds a limit of the VM
    /// (its worst-case cost, its registers, its nesting; a material too large for the VM to
    /// run safely), or a compiler bug made it wrong.
    #[error("the compiled program does not verify: {0}")]
    Verify(VerifyError),
    /// A light-loop bound the VM cannot take ([`Session::set_light_loop_bound`]).
    #[error(
        "light-loop bound {lights} is above {MAX_LIGHT_LOOP_BOUND}, the most iterations the VM \
         lets one loop have"
    )]
    LightLoopBound {
        /// The bound asked for.
        lights: u32,
    },
    /// An `-O3` error budget that is not a number from 0 to [`MAX_ERROR_BUDGET`]
    /// ([`Request::error_budget`], [`Session::set_error_budget`]).
    #[error("error budget {0}: must be a number from 0 to 1 (a relative error)")]
    ErrorBudget(f32),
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
    /// A run-time parameter the shader does not have (and its material never had).
    #[error("shader `{material}` has no run-time parameter `{name}` (its parameters: {known})")]
    NoParam {
        /// The shader's material.
        material: String,
        /// The name asked for.
        name: String,
        /// The names it has, comma-separated (`none` if none).
        known: String,
    },
    /// A parameter of the material that the shader folded into its code: it was compiled
    /// specialized (`-O2`/`-O3` without [`Request::generic()`]).
    #[error(
        "parameter `{name}` of `{material}` was compiled specialized (its value is folded into \
         the program); request a generic program to vary it"
    )]
    Specialized {
        /// The shader's material.
        material: String,
        /// The parameter.
        name: String,
    },
    /// A parameter value of the wrong type, number of components or range.
    #[error("parameter `{name}` {problem}")]
    ParamValue {
        /// The parameter.
        name: String,
        /// What is wrong, e.g. "is a color (3 components); 2 given".
        problem: String,
    },
    /// A packet made by another shader.
    #[error("the packet was made for shader `{packet}`, not for `{shader}`")]
    WrongShader {
        /// The material of the packet's shader.
        packet: String,
        /// The material of the shader asked to run it.
        shader: String,
    },
    /// More lights than the shader's light loops visit ([`Shader::light_loop_bound`]): the
    /// loops would leave the lights past the bound out. Reported by [`Shader::run`] for the
    /// count the host gives (before anything runs, or after the run if the host changed its
    /// answer during it), and by [`Session::compile`] for `facts.light_count`.
    #[error(
        "{} {count} lights, but the light loops of `{material}` visit at most {bound}: set the \
         light-loop bound (Session::set_light_loop_bound, pxl_session_set_light_loop_bound) to \
         at least {count} and compile again",
        if *.from_facts { "the facts give" } else { "the host reports" }
    )]
    TooManyLights {
        /// The shader's material.
        material: String,
        /// The light count.
        count: u32,
        /// The most lights the shader's light loops visit.
        bound: u32,
        /// The count came from the request's facts, not from the host.
        from_facts: bool,
    },
}

/// How to compile a material: the level, the scene facts the optimizer may specialize on
/// (from `-O2`), the values of the material's top-level parameters (a parameter left out
/// keeps its default) and whether the program is specialized on them (the default from
/// `-O2`: folded into the code) or generic (they stay run-time parameters, set per packet).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Request {
    /// The optimization level (`O1`/`O2` are exact: the same bits as `O0`).
    pub level: Level,
    /// What the embedder knows about its scene (all optional).
    pub facts: Facts,
    /// Parameter values by name: string (file) parameters and shader arguments are always
    /// compiled in; the others are folded into a specialized program and are the initial
    /// values of a generic one's parameters.
    pub params: Vec<(String, Value)>,
    /// Keep the run-time parameters: at `-O2`/`-O3` the pipeline runs without
    /// `specialize_params`; at `-O0`/`-O1`, where programs are always generic, it changes
    /// nothing. False by default.
    pub generic: bool,
    /// The `-O3` error budget: the largest error, relative to its result, one approximated
    /// operation may add (0 to [`MAX_ERROR_BUDGET`]; 0 approximates nothing). `None`: the
    /// session's ([`Session::set_error_budget`], [`DEFAULT_ERROR_BUDGET`] until set). Below
    /// `-O3` nothing is approximated and it is not used.
    pub error_budget: Option<f32>,
}

/// The largest `-O3` error budget taken: a relative error of 100%.
pub const MAX_ERROR_BUDGET: f32 = 1.0;

/// Checks that `budget` is an error budget: a number from 0 to [`MAX_ERROR_BUDGET`] (NaN is
/// not: every comparison with it is false, so no bound would hold).
fn check_error_budget(budget: f32) -> Result<f32, EmbedError> {
    if (0.0..=MAX_ERROR_BUDGET).contains(&budget) {
        Ok(budget)
    } else {
        Err(EmbedError::ErrorBudget(budget))
    }
}

impl Request {
    /// A request for `level`, no facts, every parameter at its default.
    pub fn new(level: Level) -> Request {
        Request {
            level,
            ..Request::default()
        }
    }

    /// Asks for a generic program (`true`: parameters stay run-time parameters, see
    /// [`Request::generic()`](struct.Request.html#structfield.generic)) or a specialized one
    /// (`false`, the default).
    pub fn generic(mut self, generic: bool) -> Request {
        self.generic = generic;
        self
    }

    /// Sets the `-O3` error budget ([`Request::error_budget`](struct.Request.html#structfield.error_budget)).
    pub fn error_budget(mut self, budget: f32) -> Request {
        self.error_budget = Some(budget);
        self
    }

    /// True if the program will be specialized on the parameter values: `-O2`/`-O3` and not
    /// `generic`.
    pub fn specializes(&self) -> bool {
        self.level >= Level::O2 && !self.generic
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
/// It keeps the [`Session::cache_capacity`] most recently used ones
/// ([`DEFAULT_CACHE_CAPACITY`]), so that memory stays bounded however many distinct requests
/// come; [`Session::clear_cache`] drops them all.
pub struct Session {
    session: poxel_compiler::Session,
    shaders: ShaderCache,
    /// The `-O3` budget of requests that give none.
    error_budget: f32,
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
            shaders: ShaderCache::new(),
            error_budget: DEFAULT_ERROR_BUDGET,
        }
    }

    /// The `-O3` error budget of requests that give none ([`DEFAULT_ERROR_BUDGET`] until set).
    pub fn error_budget(&self) -> f32 {
        self.error_budget
    }

    /// Sets the `-O3` error budget of requests that give none: from 0 (nothing approximated)
    /// to [`MAX_ERROR_BUDGET`] ([`EmbedError::ErrorBudget`] otherwise, the session unchanged).
    /// Shaders compiled before keep theirs (the budget is part of what a shader is cached by).
    pub fn set_error_budget(&mut self, budget: f32) -> Result<(), EmbedError> {
        self.error_budget = check_error_budget(budget)?;
        Ok(())
    }

    /// Adds a `.pxl` file's text under `name` (the name diagnostics show). A shader of the
    /// file that shadows a std one ([`Session::warnings`]) empties the cache: a shader compiled
    /// by that name before was the std one.
    pub fn add_source(&mut self, name: &str, text: &str) -> Result<(), EmbedError> {
        let warnings = self.session.warnings().len();
        self.session
            .add_source(name, text)
            .map_err(|d| EmbedError::Source(d.render(false)))?;
        self.forget_shadowed(warnings);
        Ok(())
    }

    /// Empties the cache if the session has more warnings than `before` (a std name shadowed).
    fn forget_shadowed(&mut self, before: usize) {
        if self.session.warnings().len() > before {
            self.shaders.clear();
        }
    }

    /// The warnings of every source added so far, rendered without colour as
    /// [`EmbedError::Source`] renders errors (file, line and column); empty if there are none.
    /// Today: each user shader or field that shadows a std one of its name (the user's is used
    /// by its source and the sources added after it, std keeps using its own).
    pub fn warnings(&self) -> String {
        self.session.warnings().render(false)
    }

    /// Adds a shader graph built in Rust (see [`builder`]). A graph nesting deeper than
    /// [`MAX_GRAPH_DEPTH`] is refused ([`EmbedError::Source`]) before it is printed as source:
    /// the printer and the parser recurse once per level, and a deep enough graph would
    /// overflow the stack.
    pub fn add_graph(&mut self, name: &str, graph: &builder::Graph) -> Result<(), EmbedError> {
        if let Some(item) = graph::too_deep(graph) {
            return Err(EmbedError::Source(format!(
                "error: graph `{name}`: {item} nests deeper than {MAX_GRAPH_DEPTH} levels \
                 (expressions within expressions); split it with `let` or into several shaders"
            )));
        }
        let warnings = self.session.warnings().len();
        self.session
            .add_graph(name, graph)
            .map_err(|d| EmbedError::Source(d.render(false)))?;
        self.forget_shadowed(warnings);
        Ok(())
    }

    /// Bounds every light loop (`each_light`) to `lights` iterations: the most lights the
    /// embedder will ever report ([`DEFAULT_LIGHT_LOOP_BOUND`] until set). Programs already
    /// compiled keep their bound; a run whose host reports more lights than its program's
    /// bound is refused ([`EmbedError::TooManyLights`]), never cut short.
    ///
    /// At most [`MAX_LIGHT_LOOP_BOUND`] ([`EmbedError::LightLoopBound`] above it, the session
    /// unchanged); 0 is taken as 1. A material whose loops nest can still be too costly for
    /// the VM at a large bound: its compile says so ([`EmbedError::Compile`] or
    /// [`EmbedError::Verify`]).
    pub fn set_light_loop_bound(&mut self, lights: u32) -> Result<(), EmbedError> {
        if lights > MAX_LIGHT_LOOP_BOUND {
            return Err(EmbedError::LightLoopBound { lights });
        }
        if lights != self.session.light_loop_bound() {
            self.session.set_light_loop_bound(lights);
            // The keys do not hold the bound.
            self.shaders.clear();
        }
        Ok(())
    }

    /// How many shaders the session keeps for requests asked again: at most
    /// [`Session::cache_capacity`].
    pub fn cached_shaders(&self) -> usize {
        self.shaders.len()
    }

    /// The most shaders the session keeps ([`DEFAULT_CACHE_CAPACITY`] until set).
    pub fn cache_capacity(&self) -> usize {
        self.shaders.capacity()
    }

    /// Keeps at most `capacity` shaders from now on, dropping the least recently used beyond
    /// it (0: none; every request compiles). A request whose shader was dropped compiles
    /// again and gives a new shader, the same bits.
    pub fn set_cache_capacity(&mut self, capacity: usize) {
        self.shaders.set_capacity(capacity);
    }

    /// Drops every shader the session keeps (shaders handed out stay valid): the memory of
    /// programs no one holds any more goes back.
    pub fn clear_cache(&mut self) {
        self.shaders.clear();
    }

    /// The names of the materials defined so far, in definition order.
    pub fn materials(&self) -> Vec<String> {
        self.session.materials()
    }

    /// Compiles `material` as `request` asks — lower, optimize, generate bytecode, verify —
    /// or gives the shader compiled before for the same request. A generic program is
    /// compiled once per graph: a generic request that differs from an earlier one only in
    /// numeric parameter values is lowered (which checks the values) and given the earlier
    /// program with its own values, without optimizing again.
    pub fn compile(&mut self, material: &str, request: &Request) -> Result<Shader, EmbedError> {
        let mut options = Options {
            facts: request.facts.clone(),
            ..Options::level(request.level)
        };
        if request.generic && request.level >= Level::O2 {
            options.disable.push("specialize_params".to_string());
        }
        let budget = check_error_budget(request.error_budget.unwrap_or(self.error_budget))?;
        // Below -O3 the budget is not used: requests that differ only in it share a shader.
        if request.level == Level::O3 {
            options.error_budget = budget;
        }
        let key = SpecializationKey::new(material, &request.params, &options);
        if let Some(shader) = self.shaders.get(&key) {
            return Ok(shader);
        }
        // `poxel_optimizer::compile`, keeping the lowered function's parameters.
        let (lowered, stats) = self
            .session
            .lower_with_stats(material, &request.params)
            .map_err(|d| EmbedError::Compile(d.render(false)))?;
        let bound = self.session.light_loop_bound();
        let over = |&count: &u32| count > bound && asks_light_count(&lowered);
        if let Some(count) = request.facts.light_count.filter(over) {
            return Err(EmbedError::TooManyLights {
                material: material.to_string(),
                count,
                bound,
                from_facts: true,
            });
        }
        let material_params = lowered
            .params
            .iter()
            .filter_map(|p| Some((p.name.clone(), p.ty.field_type()?)))
            .collect();
        // The graph of a generic program depends on the file names only: numeric values are
        // run-time parameters.
        let files: Vec<(String, Value)> = (request.params.iter())
            .filter(|(_, v)| matches!(v, Value::Str(_)))
            .cloned()
            .collect();
        let graph = (!request.specializes()).then(|| {
            // Marked apart from the exact keys: a request without numeric values has the same
            // overrides, but its exact entry must keep its own values.
            let mut k = SpecializationKey::new(material, &files, &options);
            k.overrides.push("(generic)".into());
            k
        });
        let program = match graph.as_ref().and_then(|g| self.shaders.get(g)) {
            Some(same_graph) => {
                // Same graph, so same parameters: a failure here is a compiler bug.
                let values = lowered
                    .params
                    .iter()
                    .map(|p| (p.name.as_str(), &p.value[..]));
                same_graph
                    .program()
                    .with_param_values(values)
                    .map_err(|e| {
                        EmbedError::Compile(format!("parameter block of `{material}`: {e}"))
                    })?
            }
            None => {
                let compiled = poxel_optimizer::compile_lowered(lowered, &stats, &options);
                poxel_vm::verify(compiled.program).map_err(EmbedError::Verify)?
            }
        };
        let host_calls = HostCall::in_program(program.program());
        let shader = Shader(Arc::new(ShaderData {
            id: NEXT_SHADER.fetch_add(1, Ordering::Relaxed),
            material: material.to_string(),
            level: request.level,
            specialized: request.specializes(),
            params: request.params.clone(),
            material_params,
            light_loop_bound: host_calls
                .contains(&HostCall::LightCount)
                .then(|| self.session.light_loop_bound()),
            host_calls,
            program,
        }));
        // The graph's entry first: when the cache is full, the exact entry of this request is
        // the last to go.
        if let Some(g) = graph {
            self.shaders.insert(g, &shader, true);
        }
        self.shaders.insert(key, &shader, false);
        Ok(shader)
    }
}

/// True if `f` has a light loop that asks the host how many lights there are (`nlights`):
/// facts that give the count fold it into the loop, whose bound stays.
fn asks_light_count(f: &poxel_compiler::ir::Function) -> bool {
    use poxel_compiler::ir::{Inst, Opcode};
    f.values
        .iter()
        .any(|v| matches!(v.inst, Inst::Op(Opcode::LightCount, _)))
}

/// The light-loop bound of a new [`Session`]: the most lights one `each_light` visits until
/// [`Session::set_light_loop_bound`] says otherwise.
pub const DEFAULT_LIGHT_LOOP_BOUND: u32 = poxel_compiler::lower::MAX_LIGHTS;

/// The largest light-loop bound [`Session::set_light_loop_bound`] takes: the most iterations
/// the VM's verifier lets a loop have.
pub const MAX_LIGHT_LOOP_BOUND: u32 = poxel_vm::verify::MAX_LOOP_ITERATIONS;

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
    specialized: bool,
    params: Vec<(String, Value)>,
    material_params: Vec<(String, FieldType)>,
    /// The host methods the program calls.
    host_calls: Vec<HostCall>,
    /// The light-loop bound, if the program asks the host for its light count.
    light_loop_bound: Option<u32>,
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

    /// The parameter values the request set (the others have their defaults): what a
    /// specialized shader was specialized on, and the initial values of a generic one's
    /// run-time parameters ([`Shader::param_slots`] holds those as numbers).
    pub fn params(&self) -> &[(String, Value)] {
        &self.0.params
    }

    /// True if the parameter values are folded into the code (`-O2`/`-O3` without
    /// [`Request::generic()`]): the program has no run-time parameters left to set.
    pub fn is_specialized(&self) -> bool {
        self.0.specialized
    }

    /// The program's run-time parameters: name (unique in the program: `kd`, `kd.1`, … when
    /// two calls have one of the same name), type, first register and the value a new packet
    /// starts with (one float per component, booleans 0 or 1). Empty for a specialized
    /// shader; a generic one at `-O2`/`-O3` drops the parameters its code does not read.
    pub fn param_slots(&self) -> &[ParamSlot] {
        &self.0.program.program().params
    }

    /// The run-time parameter named `name`.
    pub fn param_slot(&self, name: &str) -> Option<&ParamSlot> {
        self.0.program.program().param(name)
    }

    /// The run-time parameters of the material's graph as lowering made them, before any
    /// optimization: name and type. A generic program has each of them in
    /// [`Shader::param_slots`] (but those it does not read at `-O2`/`-O3`), a specialized one
    /// none.
    pub fn material_params(&self) -> &[(String, FieldType)] {
        &self.0.material_params
    }

    /// The values a new packet's parameters start with, as a block.
    pub fn param_block(&self) -> ParamBlock {
        ParamBlock::of(self.0.program.program())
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

    /// The most lights the program's light loops (`each_light`) visit, if it asks the host
    /// how many there are (`Host::light_count`): the session's light-loop bound when it was
    /// compiled. [`Shader::run`] refuses a host that reports more.
    pub fn light_loop_bound(&self) -> Option<u32> {
        self.0.light_loop_bound
    }

    /// The host methods the program calls, each once, in [`HostCall::ALL`]'s order: finer
    /// than [`Shader::services`] (an embedder that answers some methods of a service and not
    /// others can tell whether the program needs them).
    pub fn host_calls(&self) -> &[HostCall] {
        &self.0.host_calls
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
            block: None,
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
        let Some(bound) = self.0.light_loop_bound else {
            vm.run(&self.0.program, &mut packet.packet, host);
            return Ok(());
        };
        // Asked once before the run, so that a count over the bound changes nothing; then
        // watched during it, for a host whose answer changes.
        let count = host.light_count();
        if count > bound {
            return Err(self.too_many_lights(count, bound));
        }
        let mut watch = LightWatch::new(host, bound);
        vm.run(&self.0.program, &mut packet.packet, &mut watch);
        match watch.over {
            Some(count) => Err(self.too_many_lights(count, bound)),
            None => Ok(()),
        }
    }

    fn too_many_lights(&self, count: u32, bound: u32) -> EmbedError {
        EmbedError::TooManyLights {
            material: self.material().to_string(),
            count,
            bound,
            from_facts: false,
        }
    }
}

/// `value` checked for a parameter of type `ty`: its components, an `int` integral and at
/// most 2^24 in magnitude, a `bool` 0 or 1.
fn checked_value(name: &str, ty: FieldType, value: &[f32]) -> Result<Vec<f32>, EmbedError> {
    let expected = ty.components();
    if value.len() != expected {
        return Err(EmbedError::ParamValue {
            name: name.to_string(),
            problem: format!(
                "is a {} ({expected} component{}); {} given",
                ty.name(),
                if expected == 1 { "" } else { "s" },
                value.len()
            ),
        });
    }
    match ty {
        FieldType::Int => {
            let x = value[0];
            if x.fract() != 0.0 || !(-16_777_216.0..=16_777_216.0).contains(&x) {
                return Err(EmbedError::ParamValue {
                    name: name.to_string(),
                    problem: format!("is an int; {x} is not an integer of at most 2^24"),
                });
            }
            Ok(vec![x])
        }
        FieldType::Bool => Ok(vec![if value[0] != 0.0 { 1.0 } else { 0.0 }]),
        _ => Ok(value.to_vec()),
    }
}

/// The samples of one packet for one [`Shader`]: fields set and read by name, lane by lane or
/// a component's lanes at once, and the values of the shader's run-time parameters for its
/// runs (the shader's own until [`ShaderPacket::set_param`]).
#[derive(Clone, Debug)]
pub struct ShaderPacket {
    packet: Packet,
    shader: Shader,
    /// The parameter values set on this packet, if any (else the shader's own).
    block: Option<ParamBlock>,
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

    /// Zeroes every field for the next samples (what [`Shader::packet`] starts with). The
    /// parameter values set with [`ShaderPacket::set_param`] stay.
    pub fn clear(&mut self) {
        // The parameters and the prologue's results for them stay: the code never writes them.
        self.packet.clear_fields(&self.shader.0.program);
    }

    /// Sets run-time parameter `name` to `value`, one number per component of its type (an
    /// `int` an integer of at most 2^24 in magnitude; a `bool` non-zero for true), for every
    /// lane and every later run of this packet, until [`ShaderPacket::reset_params`].
    ///
    /// Errors: [`EmbedError::Specialized`] for a parameter the shader folded into its code,
    /// [`EmbedError::NoParam`] for a name that is no run-time parameter of the material,
    /// [`EmbedError::ParamValue`] for the wrong number of components or an `int` that is not
    /// one. A parameter of the material that a generic program at `-O2`/`-O3` does not read
    /// (so no value of it changes a result) is checked and then ignored.
    pub fn set_param(&mut self, name: &str, value: &[f32]) -> Result<(), EmbedError> {
        let ty = self.param_type(name)?;
        let value = checked_value(name, ty, value)?;
        let program = &self.shader.0.program;
        if program.program().param(name).is_none() {
            return Ok(()); // not read by the code
        }
        let block = self
            .block
            .get_or_insert_with(|| ParamBlock::of(program.program()));
        block
            .set(program.program(), name, &value)
            .expect("the parameter and its components are checked");
        self.packet
            .bind_params(program, block)
            .expect("the block was made for this program");
        Ok(())
    }

    /// As [`ShaderPacket::set_param`], from a typed value: [`Value::Float`] for a `float`,
    /// [`Value::Int`] for an `int`, [`Value::Bool`] for a `bool`, [`Value::Vec2`] for a `vec2`,
    /// [`Value::Vec3`] for a `vec3` or a `color`; anything else is [`EmbedError::ParamValue`].
    pub fn set_param_value(&mut self, name: &str, value: &Value) -> Result<(), EmbedError> {
        let ty = self.param_type(name)?;
        let numbers: Vec<f32> = match (value, ty) {
            (Value::Float(x), FieldType::Float) => vec![*x],
            (Value::Int(n), FieldType::Int) => vec![*n as f32],
            (Value::Bool(b), FieldType::Bool) => vec![f32::from(u8::from(*b))],
            (Value::Vec2(v), FieldType::Vec2) => v.to_vec(),
            (Value::Vec3(v), FieldType::Vec3 | FieldType::Color) => v.to_vec(),
            _ => {
                return Err(EmbedError::ParamValue {
                    name: name.to_string(),
                    problem: format!("is a {}; {value:?} given", ty.name()),
                })
            }
        };
        self.set_param(name, &numbers)
    }

    /// The value of run-time parameter `name` this packet's runs use, one float per
    /// component (booleans 0 or 1). Errors as [`ShaderPacket::set_param`]; a parameter the
    /// code does not read has no value ([`EmbedError::NoParam`]).
    pub fn param(&self, name: &str) -> Result<Vec<f32>, EmbedError> {
        self.param_type(name)?;
        let program = self.shader.0.program.program();
        let mut offset = 0;
        for slot in &program.params {
            let n = slot.ty.components();
            if slot.name == name {
                return Ok(match &self.block {
                    Some(block) => block.values()[offset..offset + n].to_vec(),
                    None => slot.value.clone(),
                });
            }
            offset += n;
        }
        Err(self.no_param(name))
    }

    /// Gives every run-time parameter the shader's own value again (as a new packet has).
    pub fn reset_params(&mut self) {
        if self.block.take().is_some() {
            let program = &self.shader.0.program;
            self.packet
                .bind_params(program, &ParamBlock::of(program.program()))
                .expect("the shader's own block fits it");
        }
    }

    /// The type of run-time parameter `name` of the material, or why it has none to set.
    fn param_type(&self, name: &str) -> Result<FieldType, EmbedError> {
        let shader = &self.shader.0;
        if let Some(slot) = shader.program.program().param(name) {
            return Ok(slot.ty);
        }
        match shader.material_params.iter().find(|(n, _)| n == name) {
            Some(_) if shader.specialized => Err(EmbedError::Specialized {
                material: shader.material.clone(),
                name: name.to_string(),
            }),
            Some(&(_, ty)) => Ok(ty),
            None => Err(self.no_param(name)),
        }
    }

    fn no_param(&self, name: &str) -> EmbedError {
        let names: Vec<&str> = self
            .shader
            .param_slots()
            .iter()
            .map(|p| p.name.as_str())
            .collect();
        EmbedError::NoParam {
            material: self.shader.material().to_string(),
            name: name.to_string(),
            known: if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            },
        }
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
