//! # poxel-optimizer
//!
//! IR → IR passes over the compiler's [`ir::Function`], the pipelines behind the
//! optimization levels, specialization on scene facts, a specialization cache and the
//! data-specialization split used for re-shading.
//!
//! The one entry point callers need is [`compile`]: `Session::lower` → [`optimize`] →
//! `poxel_compiler::codegen`.
//!
//! # Exactness
//!
//! `-O1` and `-O2` are exact: every input gives the same bits as `-O0` (NaNs compare as
//! NaNs: IEEE 754 does not specify which NaN an operation returns, and neither does the VM).
//! Each rewrite rule states its identity and its NaN/Inf/−0 policy beside it. `-O3` adds
//! approximations, each with a documented error bound that must fit [`Options::error_budget`].
#![deny(missing_docs)]

pub mod cache;
pub mod driver;
pub mod passes;
pub mod reference;
pub mod split;
pub mod stats;
pub mod walk;

pub use cache::SpecializationCache;
pub use poxel_compiler::ir;
pub use poxel_compiler::ir::{eval, verify};
pub use split::{split_on_field, split_on_param, Split, SplitError};
pub use verify::VerifyError;

use poxel_compiler::{Diagnostics, Session, Value};
use std::str::FromStr;

/// An optimization level.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Level {
    /// No pass.
    #[default]
    O0,
    /// Cheap exact passes: folding, identities, forwarding, dead code and stores.
    O1,
    /// Every exact pass plus specialization on scene facts.
    O2,
    /// `O2` plus approximations within the error budget.
    O3,
}

/// A level name that is not `0`–`3` (or `O0`–`O3`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown optimization level `{0}` (expected 0, 1, 2 or 3)")]
pub struct LevelError(pub String);

impl FromStr for Level {
    type Err = LevelError;
    fn from_str(s: &str) -> Result<Level, LevelError> {
        match s.trim_start_matches('-').trim_start_matches(['O', 'o']) {
            "0" => Ok(Level::O0),
            "1" => Ok(Level::O1),
            "2" => Ok(Level::O2),
            "3" => Ok(Level::O3),
            _ => Err(LevelError(s.to_string())),
        }
    }
}

/// Scene facts for specialization (all optional; `None` means unknown).
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct Facts {
    /// The exact number of lights.
    pub light_count: Option<u32>,
    /// The services the host really has.
    pub services: Option<poxel_vm::Services>,
    /// The fields the caller reads back (`None` = every written field).
    pub outputs: Option<Vec<String>>,
    /// `visible` is expensive (the renderer traces a ray per lane): worth a per-lane test,
    /// before asking, of whether the answer can change anything (`narrow_visibility`).
    pub costly_visibility: bool,
}

/// The default `-O3` error budget: the largest error one approximated operation may add,
/// relative to its result (absolute for results in [−1, 1]). 1e-5 admits every `fast_*` op
/// of the VM (the worst, `fast_pow`, is documented at 2e-6) and FMA contraction (6e-8).
pub const DEFAULT_ERROR_BUDGET: f32 = 1e-5;

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// The level whose pipeline runs (unless `passes` is given).
    pub level: Level,
    /// Exactly these passes, in this order (`--passes a,b,c`).
    pub passes: Option<Vec<String>>,
    /// Passes not to run (`--no-pass NAME`).
    pub disable: Vec<String>,
    /// The error budget of `-O3` approximations ([`DEFAULT_ERROR_BUDGET`]).
    pub error_budget: f32,
    /// Scene facts (used from `-O2` on, or when `passes` is given).
    pub facts: Facts,
    /// From `-O2` on, codegen puts the work that depends only on run-time parameters and
    /// constants in the program's prologue, run once per parameter block instead of once per
    /// packet (`poxel_compiler::codegen_with_prologue`; the same bits). On by default; off
    /// for measuring what it saves.
    pub prologue: bool,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            level: Level::O0,
            passes: None,
            disable: Vec::new(),
            error_budget: DEFAULT_ERROR_BUDGET,
            facts: Facts::default(),
            prologue: true,
        }
    }
}

/// Options that cannot run: what [`Options::validate`] reports.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptionsError {
    /// A pass name in `passes` or `disable` that does not exist.
    #[error("unknown pass `{name}`; the passes are: {known}")]
    UnknownPass {
        /// The name given.
        name: String,
        /// Every pass name, comma-separated.
        known: String,
    },
    /// An error budget that is not a number in `[0, 1]` (NaN would make every comparison with
    /// it false, so no bound would hold).
    #[error("error budget {0}: must be a number from 0 to 1 (a relative error)")]
    ErrorBudget(f32),
}

impl Options {
    /// Options for `level`, everything else default.
    pub fn level(level: Level) -> Options {
        Options {
            level,
            ..Options::default()
        }
    }
    /// True if codegen makes a prologue: [`Options::prologue`] at `-O2` and above.
    pub fn uses_prologue(&self) -> bool {
        self.prologue && self.level >= Level::O2
    }
    /// Checks that every name in `passes` and `disable` is a pass and that the error budget is
    /// in `[0, 1]` (the CLI calls this; [`optimize`] skips unknown names).
    pub fn validate(&self) -> Result<(), OptionsError> {
        if !(0.0..=1.0).contains(&self.error_budget) {
            return Err(OptionsError::ErrorBudget(self.error_budget));
        }
        let names = self.passes.iter().flatten().chain(&self.disable);
        for n in names {
            if driver::pass(n).is_none() {
                return Err(OptionsError::UnknownPass {
                    name: n.clone(),
                    known: driver::PASSES
                        .iter()
                        .map(|p| p.name)
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
        }
        Ok(())
    }
}

/// What a pass is given besides the function.
#[derive(Debug, Clone, Copy)]
pub struct PassContext<'a> {
    /// The scene facts.
    pub facts: &'a Facts,
    /// The `-O3` budget.
    pub error_budget: f32,
    /// Whether scene facts may be used (from `-O2` on).
    pub specialize: bool,
}

/// Statistics of one pass run. Instructions are IR statements (`Function::instruction_count`:
/// definitions, stores, `if`s and loops), not VM ops.
#[derive(Clone, Debug, PartialEq)]
pub struct PassStats {
    /// The pass.
    pub name: String,
    /// IR statements before it ran.
    pub instructions_before: usize,
    /// IR statements after.
    pub instructions_after: usize,
    /// Shaders it removed (see `docs/optimizer.md` for how they are counted).
    pub shaders_removed: usize,
    /// Run-time parameters that left the parameter block (bound by `specialize_params`, or
    /// no longer read).
    pub params_bound: usize,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// A compiled material.
#[derive(Clone, Debug)]
pub struct Compiled {
    /// The bytecode.
    pub program: poxel_vm::Program,
    /// The optimized IR the bytecode was generated from.
    pub function: ir::Function,
    /// What each pass did.
    pub passes: Vec<PassStats>,
    /// Shader calls the front end inlined.
    pub shaders_inlined: usize,
    /// Shaders removed: by the front end (an `if` on a compile-time constant) plus the
    /// shader instances that did work in the lowered IR and do none in the optimized IR
    /// (`stats::working_shaders`).
    pub shaders_removed: usize,
}

/// Runs the IR passes of `options` (IR → IR). In debug builds the IR is verified after every
/// pass and a broken invariant panics naming the pass (a bug in this crate, never bad input).
pub fn optimize(f: ir::Function, options: &Options) -> (ir::Function, Vec<PassStats>) {
    match driver::run(f, options, cfg!(debug_assertions)) {
        Ok(r) => r,
        Err((pass, e)) => panic!("IR verification failed after pass `{pass}`: {e}"),
    }
}

/// As [`optimize`], verifying after every pass in any build and returning the first failure
/// (the pass name and the error). Tests use this.
pub fn optimize_verified(
    f: ir::Function,
    options: &Options,
) -> Result<(ir::Function, Vec<PassStats>), (String, VerifyError)> {
    verify::verify(&f).map_err(|e| ("<input>".to_string(), e))?;
    driver::run(f, options, true)
}

/// The one pipeline: `session.lower` → [`optimize`] → `codegen`. Callers (CLI, renderer,
/// embedders) use only this (or its two halves, `lower_with_stats` and [`compile_lowered`]).
/// Lowering makes the numeric top-level shader parameters run-time parameters, with the
/// values of the scene's `overrides` (or the defaults) as the program's own; `-O2`'s
/// `specialize_params` binds them and the passes fold them.
pub fn compile(
    session: &Session,
    name: &str,
    overrides: &[(String, Value)],
    options: &Options,
) -> Result<Compiled, Diagnostics> {
    let (f, lowered) = session.lower_with_stats(name, overrides)?;
    Ok(compile_lowered(f, &lowered, options))
}

/// The pipeline after lowering: [`optimize`] → `codegen` of a function `session.lower` made
/// (`lowered`: its statistics).
pub fn compile_lowered(
    f: ir::Function,
    lowered: &poxel_compiler::LowerStats,
    options: &Options,
) -> Compiled {
    let working = stats::working_shaders(&f);
    let (f, passes) = optimize(f, options);
    let program = if options.uses_prologue() {
        poxel_compiler::codegen_with_prologue(&f)
    } else {
        poxel_compiler::codegen(&f)
    };
    let removed_by_passes = working.difference(&stats::working_shaders(&f)).count();
    let shaders_removed = lowered.shaders_removed + removed_by_passes;
    Compiled {
        program,
        function: f,
        passes,
        shaders_inlined: lowered.shaders_inlined,
        shaders_removed,
    }
}
