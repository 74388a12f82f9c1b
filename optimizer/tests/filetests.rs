//! Expected-output tests: `tests/optimizer/*.pxl` hold a program, the pipeline to run and the
//! IR before and after each pass that changes it. The case also *runs*: the optimized program
//! must give the same bits as the unoptimized one on random poxels (extreme values included).
//! The case format and `POXEL_BLESS=1` are described in `tests/filetest/mod.rs`.
//!
//! Directives:
//! - `// ; material: NAME` — what to lower;
//! - `// ; level: 0..3` or `// ; passes: a,b,c` — the pipeline (default `-O2`);
//! - `// ; lights: N`, `// ; services: texture,visible,…`, `// ; outputs: C,opacity` — scene
//!   facts;
//! - `// ; costly-visibility: true` — `Facts::costly_visibility`;
//! - `// ; error-budget: X` — the `-O3` budget.
//!
//! Sections: `before` (the lowered IR), `after PASS (a -> b instructions…)` for each pass
//! that changed it, `shaders removed: N`, and for a program with a prologue (parameters not
//! bound, from `-O2` on) `prologue (N ops, M uniform registers)` with its bytecode. The
//! program with its prologue runs too: the same bits as the unoptimized one.

mod common;
#[path = "../../tests/filetest/mod.rs"]
mod filetest;

use filetest::{Case, Output};
use poxel_compiler::Session;
use poxel_optimizer::{optimize_verified, Level, Options};
use poxel_vm::Services;
use std::path::{Path, PathBuf};

/// What a case runs.
struct Pipeline {
    material: String,
    options: Options,
}

fn pipeline(case: &Case) -> Result<Pipeline, String> {
    case.check_keys(&[
        "material",
        "level",
        "passes",
        "lights",
        "services",
        "outputs",
        "costly-visibility",
        "error-budget",
    ])?;
    let mut options = Options::level(Level::O2);
    let list = |v: &str| v.split(',').map(|s| s.trim().to_string()).collect();
    for (key, value) in &case.directives {
        let value = value.as_str();
        match key.as_str() {
            "level" => options.level = value.parse().map_err(|e| format!("{e}"))?,
            "passes" => options.passes = Some(list(value)),
            "lights" => options.facts.light_count = Some(value.parse().map_err(|_| "bad lights")?),
            "services" => {
                let mut s = Services::NONE;
                for name in value.split(',').map(str::trim).filter(|n| !n.is_empty()) {
                    let (bit, _) = Services::ALL
                        .iter()
                        .find(|(_, n)| *n == name)
                        .ok_or(format!("unknown service {name}"))?;
                    s = s.union(*bit);
                }
                options.facts.services = Some(s);
            }
            "outputs" => options.facts.outputs = Some(list(value)),
            "costly-visibility" => {
                options.facts.costly_visibility =
                    value.parse().map_err(|_| "bad costly-visibility")?
            }
            "error-budget" => {
                options.error_budget = value.parse().map_err(|_| "bad error budget")?
            }
            _ => {}
        }
    }
    options.validate().map_err(|e| e.to_string())?;
    Ok(Pipeline {
        material: case
            .get("material")
            .ok_or("no `// ; material:` line")?
            .to_string(),
        options,
    })
}

/// The IR before, then after each pass that changed it, and the IR before and after all.
fn render(
    case: &Case,
    pipeline: &Pipeline,
) -> Result<
    (
        Output,
        poxel_compiler::ir::Function,
        poxel_compiler::ir::Function,
    ),
    String,
> {
    let mut session = Session::new();
    session
        .add_source("case.pxl", &case.source)
        .map_err(|d| d.to_string())?;
    let f = session
        .lower(&pipeline.material, &[])
        .map_err(|d| d.to_string())?;
    let mut out = Output::default();
    out.section("before");
    out.lines(&f.to_string());
    let mut current = f.clone();
    let mut total_removed = 0;
    for p in poxel_optimizer::driver::selected(&pipeline.options) {
        let one = Options {
            passes: Some(vec![p.name.to_string()]),
            ..pipeline.options.clone()
        };
        let (g, stats) = optimize_verified(current.clone(), &one)
            .map_err(|(p, e)| format!("verify after {p}: {e}"))?;
        let s = &stats[0];
        total_removed += s.shaders_removed;
        if g != current {
            let removed = if s.shaders_removed > 0 {
                format!(", {} shaders removed", s.shaders_removed)
            } else {
                String::new()
            };
            out.section(&format!(
                "after {} ({} -> {} instructions{removed})",
                p.name, s.instructions_before, s.instructions_after
            ));
            out.lines(&g.to_string());
        }
        current = g;
    }
    out.section(&format!("shaders removed: {total_removed}"));
    if pipeline.options.uses_prologue() {
        let p = poxel_vm::verify(poxel_compiler::codegen_with_prologue(&current))
            .map_err(|e| format!("the program with its prologue does not verify: {e}"))?;
        let prologue = &p.program().prologue;
        if !prologue.is_empty() {
            out.section(&format!(
                "prologue ({} ops, {} uniform registers)",
                prologue.len(),
                p.uniform_registers().len()
            ));
            let text: Vec<String> = prologue.iter().map(|op| op.to_string()).collect();
            out.lines(&text.join("\n"));
        }
    }
    Ok((out, f, current))
}

/// The case's output; first the case runs: the same bits before and after (below `-O3`).
fn produce(case: &Case) -> Result<Output, String> {
    let pipeline = pipeline(case)?;
    let (out, before, after) = render(case, &pipeline)?;
    let p0 = poxel_compiler::codegen(&before);
    let p1 = poxel_compiler::codegen(&after);
    let mut rng = common::Rng(0x1234_5678_9abc_def1);
    let samples = common::inputs(&p0, 48, &mut rng, true);
    let facts = &pipeline.options.facts;
    let outputs: Vec<String> = match &facts.outputs {
        Some(o) => o.clone(),
        None => common::written(&p0),
    };
    if pipeline.options.level < Level::O3 {
        let r0 = common::run_on(&p0, &samples, &mut common::host_for(facts));
        let r1 = common::run_on(&p1, &samples, &mut common::host_for(facts));
        common::compare_exact(&r0, &r1, &outputs)?;
        let p2 = poxel_compiler::codegen_with_prologue(&after);
        let r2 = common::run_on(&p2, &samples, &mut common::host_for(facts));
        common::compare_exact(&r0, &r2, &outputs).map_err(|e| format!("with the prologue: {e}"))?;
    }
    Ok(out)
}

fn case_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/optimizer")
}

#[test]
fn expected_output_cases() {
    filetest::run(&case_dir(), 5, produce);
}
