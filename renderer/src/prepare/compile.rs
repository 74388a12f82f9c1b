//! The one compilation pipeline, `lower → optimize → codegen → verify`
//! ([`compile_material`]), and the options a scene's materials are compiled with
//! ([`CompileOptions`], [`Specialize`]).

use crate::error::SceneError;
use poxel_compiler::ir::Function;
use poxel_compiler::{Diagnostics, Session, Value};
use poxel_optimizer::{Level, Options, PassStats};
use poxel_vm::{VerifiedProgram, VerifyError};
use thiserror::Error;

/// How a scene's materials are compiled.
#[derive(Clone, Debug, PartialEq)]
pub struct CompileOptions {
    /// The optimizer's options (level, pass selection, error budget). Their `facts` are not
    /// used: the scene's are given instead, or none.
    pub optimizer: Options,
    /// Give the optimizer the scene's facts
    /// ([`SceneSession::facts`](super::SceneSession::facts)); off only to measure what they
    /// are worth (`poxel bench --strategies no-specialize`).
    pub scene_facts: bool,
    /// What becomes of the materials' parameter values (`--specialize`).
    pub specialize: Specialize,
}

impl CompileOptions {
    /// The pipeline of `level` with the scene's facts; materials specialized from `-O2` on
    /// (where `specialize_params` is in the pipeline), generic below.
    pub fn level(level: Level) -> CompileOptions {
        CompileOptions {
            optimizer: Options::level(level),
            scene_facts: true,
            specialize: Specialize::default_for(level),
        }
    }
}

/// What becomes of the materials' parameter values (`poxel render --specialize`). Below `-O3`
/// the image is the same, bit for bit, whatever the choice: every pass is exact. At `-O3` a
/// specialized program's approximations differ from the generic program's (each within the
/// error budget): `None` and `All` differ slightly, each repeating exactly, and `Hot`'s image
/// depends on when its programs were swapped in, so it may differ between runs.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Specialize {
    /// Generic programs: one per shader graph, compiled once and shared by every material
    /// with that graph, each material with its own parameter block (the level's pipeline
    /// without `specialize_params`).
    None,
    /// Every material specialized on its parameter values before rendering (the level's
    /// pipeline, `specialize_params` first).
    All,
    /// Generic programs first; the materials whose packets take most of the time of the
    /// render so far are specialized meanwhile, within a share of the frame's time, each
    /// swapped in between packets once compiled
    /// ([`Prepared::render_rows`](super::Prepared::render_rows)).
    Hot,
}

impl Specialize {
    /// The names `--specialize` takes.
    pub const NAMES: [(&'static str, Specialize); 3] = [
        ("none", Specialize::None),
        ("all", Specialize::All),
        ("hot", Specialize::Hot),
    ];
    /// The choice named `name`.
    pub fn from_name(name: &str) -> Option<Specialize> {
        Specialize::NAMES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, s)| *s)
    }
    /// Its name.
    pub fn name(self) -> &'static str {
        Specialize::NAMES
            .iter()
            .find(|(_, s)| *s == self)
            .map_or("none", |(n, _)| n)
    }
    /// `all` from `-O2` on (`specialize_params` is an `-O2` pass), `none` below.
    pub fn default_for(level: Level) -> Specialize {
        if level >= Level::O2 {
            Specialize::All
        } else {
            Specialize::None
        }
    }
}

/// A material through the whole pipeline.
#[derive(Clone, Debug)]
pub struct CompiledMaterial {
    /// The verified bytecode.
    pub program: VerifiedProgram,
    /// The optimized IR it was generated from.
    pub function: Function,
    /// What each optimizer pass did.
    pub passes: Vec<PassStats>,
    /// Shader calls the front end inlined.
    pub shaders_inlined: usize,
    /// Shaders removed by the front end and the passes (`poxel_optimizer::Compiled`).
    pub shaders_removed: usize,
}

/// Why [`compile_material`] failed.
#[derive(Debug, Error)]
pub enum CompileError {
    /// The source has errors: bad input.
    #[error("{0}")]
    Source(Diagnostics),
    /// The generated program does not verify: a bug in the compiler, not in the input.
    #[error("the compiled program does not verify (a compiler bug): {0}")]
    Unverified(VerifyError),
}

/// Compiles material (or shader) `name` of `session` with its top-level parameters bound to
/// `overrides`: `lower → optimize → codegen → verify`, the one pipeline.
pub fn compile_material(
    session: &Session,
    name: &str,
    overrides: &[(String, Value)],
    options: &Options,
) -> Result<CompiledMaterial, CompileError> {
    let (f, lowered) = session
        .lower_with_stats(name, overrides)
        .map_err(CompileError::Source)?;
    compile_lowered(f, &lowered, options)
}

/// [`compile_material`] after lowering: `optimize → codegen → verify` of `f`.
pub fn compile_lowered(
    f: Function,
    lowered: &poxel_compiler::LowerStats,
    options: &Options,
) -> Result<CompiledMaterial, CompileError> {
    let compiled = poxel_optimizer::compile_lowered(f, lowered, options);
    let program = poxel_vm::verify(compiled.program).map_err(CompileError::Unverified)?;
    Ok(CompiledMaterial {
        program,
        function: compiled.function,
        passes: compiled.passes,
        shaders_inlined: compiled.shaders_inlined,
        shaders_removed: compiled.shaders_removed,
    })
}

/// The last steps of the pipeline for an optimized function from elsewhere (a half of a
/// split): `codegen → verify`.
pub fn generate(function: &Function) -> Result<VerifiedProgram, VerifyError> {
    poxel_vm::verify(poxel_compiler::codegen(function))
}

/// A [`CompileError`] of scene material `material` as a [`SceneError`].
pub(super) fn material_error(material: &str, e: CompileError) -> SceneError {
    match e {
        CompileError::Source(d) => SceneError::Material {
            material: material.to_string(),
            message: d.to_string(),
        },
        CompileError::Unverified(source) => SceneError::Unverified {
            material: material.to_string(),
            source,
        },
    }
}
