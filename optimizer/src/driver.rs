//! The pass driver: the registry of named passes, the pipeline of each level, statistics and
//! verification between passes (after Cranelift's `Context::optimize`).

use crate::passes::*;
use crate::{Level, Options, PassContext, PassStats};
use poxel_compiler::ir::Function;
use std::time::Instant;

/// A named IR → IR pass.
pub struct Pass {
    /// The name `--passes` and `--no-pass` use.
    pub name: &'static str,
    /// What it does, in one line.
    pub doc: &'static str,
    /// The pass.
    pub run: fn(&mut Function, &PassContext),
    /// Exact (bit-identical results) or an approximation (`-O3` only).
    pub exact: bool,
}

/// Every pass, by name.
pub const PASSES: &[Pass] = &[
    Pass {
        name: "specialize_params",
        doc: "bind the material's parameter values: its generic program becomes its own",
        run: specialize_params::specialize_params,
        exact: true,
    },
    Pass {
        name: "specialize_facts",
        doc: "replace service calls and nlights by what the scene facts say they return",
        run: specialize_facts::specialize_facts,
        exact: true,
    },
    Pass {
        name: "fold_constants",
        doc: "evaluate operations over constants with the VM's semantics",
        run: fold_constants::fold_constants,
        exact: true,
    },
    Pass {
        name: "simplify",
        doc: "exact algebraic identities (x*1, x-0, x+(-0), --x, select on a constant, ...)",
        run: simplify::simplify_with_constants,
        exact: true,
    },
    Pass {
        name: "forward_stores",
        doc: "store-to-load forwarding and copy propagation for fields and variables",
        run: forward_stores::forward_stores,
        exact: true,
    },
    Pass {
        name: "fold_branches",
        doc: "keep only the taken side of an if on a constant",
        run: fold_branches::fold_branches,
        exact: true,
    },
    Pass {
        name: "hoist_invariants",
        doc: "move pure code out of ifs and loops when its operands come from outside",
        run: hoist_invariants::hoist_invariants,
        exact: true,
    },
    Pass {
        name: "number_values",
        doc: "value numbering: reuse an earlier identical pure computation",
        run: number_values::number_values,
        exact: true,
    },
    Pass {
        name: "unroll_loops",
        doc: "unroll loops with a constant trip count (the light loop with a known light count)",
        run: unroll_loops::unroll_loops,
        exact: true,
    },
    Pass {
        name: "eliminate_dead_stores",
        doc: "remove writes no one reads (redundant shaders); fields not in Facts::outputs",
        run: eliminate_dead_stores::eliminate_dead_stores,
        exact: true,
    },
    Pass {
        name: "eliminate_dead_code",
        doc: "remove unused definitions and control flow that stores nothing",
        run: eliminate_dead_code::eliminate_dead_code,
        exact: true,
    },
    Pass {
        name: "convert_ifs",
        doc: "turn small ifs of pure code into straight-line code and selects",
        run: convert_ifs::convert_ifs,
        exact: true,
    },
    Pass {
        name: "narrow_visibility",
        doc: "ask visible() only for lanes whose lit branch would change a bit (Facts::costly_visibility)",
        run: narrow_visibility::narrow_visibility,
        exact: true,
    },
    Pass {
        name: "fuse_mad",
        doc: "fuse mul + add into mad (two roundings: exact)",
        run: fuse_mad::fuse_mad,
        exact: true,
    },
    Pass {
        name: "approximate",
        doc: "fast_* math, mad -> fma, 0*x -> 0, x-x -> 0 within the error budget (-O3)",
        run: approximate::approximate,
        exact: false,
    },
];

/// The pass named `name`.
pub fn pass(name: &str) -> Option<&'static Pass> {
    PASSES.iter().find(|p| p.name == name)
}

/// The cheap exact cleanup every level from `-O1` runs.
const CLEANUP: &[&str] = &[
    "fold_constants",
    "simplify",
    "fold_branches",
    "forward_stores",
    "fold_constants",
    "simplify",
    "fold_branches",
    "eliminate_dead_code",
    "eliminate_dead_stores",
    "eliminate_dead_code",
];

/// The passes `level` runs, in order.
pub fn pipeline(level: Level) -> Vec<&'static str> {
    let mut p: Vec<&'static str> = Vec::new();
    match level {
        Level::O0 => {}
        Level::O1 => p.extend(CLEANUP),
        Level::O2 | Level::O3 => {
            p.push("specialize_params");
            p.push("specialize_facts");
            p.extend(CLEANUP);
            p.push("unroll_loops");
            p.push("hoist_invariants");
            p.push("number_values");
            p.extend(CLEANUP);
            p.push("hoist_invariants");
            p.push("number_values");
            p.push("forward_stores");
            p.extend(CLEANUP);
            p.push("narrow_visibility");
            // `convert_ifs` is not in the pipeline: measured slower (a `sel` per stored
            // component costs more than the VM's `if`/`endif` when most lanes enter).
            p.push("fuse_mad");
            if level == Level::O3 {
                p.extend(["approximate", "fold_constants", "simplify"]);
            }
            p.push("eliminate_dead_code");
        }
    }
    p
}

/// The pipeline `options` selects: `passes` if given, else the level's; minus `disable`.
pub fn selected(options: &Options) -> Vec<&'static Pass> {
    let names: Vec<String> = match &options.passes {
        Some(list) => list.clone(),
        None => pipeline(options.level)
            .iter()
            .map(|s| s.to_string())
            .collect(),
    };
    names
        .iter()
        .filter(|n| !options.disable.contains(n))
        .filter_map(|n| pass(n))
        .collect()
}

/// Runs the selected passes over `f`, recording statistics; between passes the IR is
/// compacted (values renumbered in definition order, unused fields dropped) and, with
/// `verify`, checked.
pub fn run(
    mut f: Function,
    options: &Options,
    verify: bool,
) -> Result<(Function, Vec<PassStats>), (String, crate::verify::VerifyError)> {
    let cx = PassContext {
        facts: &options.facts,
        error_budget: options.error_budget,
        specialize: options.level >= Level::O2 || options.passes.is_some(),
    };
    let mut stats = Vec::new();
    // What one pass leaves is what the next starts from.
    let mut size = f.instruction_count();
    let mut working = crate::stats::working_shaders(&f);
    for p in selected(options) {
        let start = Instant::now();
        let params = f.params.len();
        (p.run)(&mut f, &cx);
        crate::walk::compact(&mut f);
        let seconds = start.elapsed().as_secs_f64();
        if verify {
            crate::verify::verify(&f).map_err(|e| (p.name.to_string(), e))?;
        }
        let (size_after, working_after) =
            (f.instruction_count(), crate::stats::working_shaders(&f));
        stats.push(PassStats {
            name: p.name.to_string(),
            instructions_before: size,
            instructions_after: size_after,
            shaders_removed: working.difference(&working_after).count(),
            params_bound: params.saturating_sub(f.params.len()),
            seconds,
        });
        (size, working) = (size_after, working_after);
    }
    Ok((f, stats))
}
