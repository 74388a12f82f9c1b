//! Parameters: lowering makes every numeric top-level shader parameter a run-time parameter
//! (nothing folds on its value at -O0); `specialize_params` (-O2) binds the material's values.
//! For random parameter values — extreme ones included — the generic program at O0 and O1,
//! the generic program optimized at O2 without `specialize_params`, and the specialized O2
//! program compute the same bits; so does the generic O2 program compiled once, with its
//! prologue (what depends only on parameters) run for each block when it is bound.

mod common;

use poxel_compiler::ir::Function;
use poxel_compiler::types::Type;
use poxel_compiler::{Session, Value};
use poxel_optimizer::{optimize_verified, Facts, Level, Options};
use poxel_vm::Services;

/// `f` with random values for its parameters: special floats a quarter of the time.
fn with_random_values(f: &Function, rng: &mut common::Rng) -> Function {
    let mut g = f.clone();
    for p in &mut g.params {
        for x in p.value.iter_mut() {
            *x = match p.ty {
                Type::Bool => (rng.next_u32() % 2) as f32,
                Type::Int => (rng.next_u32() % 10) as f32 - 2.0,
                _ => rng.float(true),
            };
        }
    }
    g
}

fn compile(f: &Function, level: Level, specialize: bool, facts: &Facts) -> poxel_vm::Program {
    let mut o = Options {
        facts: facts.clone(),
        ..Options::level(level)
    };
    if !specialize {
        o.disable.push("specialize_params".into());
    }
    let (g, _) = optimize_verified(f.clone(), &o)
        .unwrap_or_else(|(p, e)| panic!("{}: verify after {p}: {e}", f.name));
    if o.uses_prologue() {
        poxel_compiler::codegen_with_prologue(&g)
    } else {
        poxel_compiler::codegen(&g)
    }
}

#[test]
fn specialized_and_generic_programs_agree_bit_for_bit_for_random_parameter_values() {
    let session = Session::new();
    let facts = Facts {
        light_count: Some(2),
        ..Facts::default()
    };
    let mut rng = common::Rng(0x2545_f491_4f6c_dd1d);
    let (mut tested, mut failures, mut with_prologue) = (0, Vec::new(), 0);
    for (name, _) in session.std_shaders() {
        let Ok(f) = session.lower(&name, &[]) else {
            continue; // a parameter without a default
        };
        if f.params.is_empty() {
            continue;
        }
        tested += 1;
        // One generic program for every block: its prologue runs when a block is bound.
        let bound = compile(&f, Level::O2, false, &facts);
        with_prologue += usize::from(!bound.prologue.is_empty());
        for _ in 0..6 {
            let g = with_random_values(&f, &mut rng);
            let generic = poxel_compiler::codegen(&g);
            let samples = common::inputs(&generic, 32, &mut rng, true);
            let outputs = common::written(&generic);
            let run =
                |p: &poxel_vm::Program| common::run_on(p, &samples, &mut common::host_for(&facts));
            let r0 = run(&generic);
            let block: Vec<(String, Vec<f32>)> = (g.params.iter())
                .map(|p| (p.name.clone(), p.value.to_vec()))
                .collect();
            let r = common::run_with_params(
                &bound,
                &samples,
                &mut common::host_for(&facts),
                Some(&block),
            );
            if let Err(e) = common::compare_exact(&r0, &r, &outputs) {
                failures.push(format!(
                    "{name} generic O2 with a bound block {block:?}: {e}"
                ));
            }
            for (level, specialize) in [(Level::O1, false), (Level::O2, false), (Level::O2, true)] {
                let p = compile(&g, level, specialize, &facts);
                if let Err(e) = common::compare_exact(&r0, &run(&p), &outputs) {
                    let values: Vec<String> = g
                        .params
                        .iter()
                        .map(|p| format!("{}={:?}", p.name, p.value))
                        .collect();
                    failures.push(format!(
                        "{name} {level:?} specialize={specialize} [{}]: {e}",
                        values.join(", ")
                    ));
                }
            }
        }
    }
    assert!(tested >= 10, "only {tested} std shaders have parameters");
    assert!(
        with_prologue >= 10,
        "only {with_prologue} of {tested} generic programs have a prologue"
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn lowering_folds_nothing_on_a_parameter_and_specialization_removes_the_unused_models() {
    let mut s = Session::new();
    s.add_source("a.pxl", "material m = mtl_material() >> mtl_illum(2);")
        .unwrap();
    let facts = Facts::default();
    let lower = |illum: i32| {
        s.lower("m", &[("illum".into(), Value::Int(illum))])
            .unwrap()
    };
    let (two, four) = (lower(2), lower(4));
    // One generic program for both: the values are the parameter block's.
    let generic = |f: &Function| compile(f, Level::O2, false, &facts);
    assert_eq!(generic(&two).code, generic(&four).code);
    assert!(generic(&two).services().contains(Services::TRACE));
    // Specialized, illum 2 (Blinn–Phong) has no ray tracing left; illum 4 (glass) has.
    let (s2, s4) = (
        compile(&two, Level::O2, true, &facts),
        compile(&four, Level::O2, true, &facts),
    );
    assert!(!s2.services().contains(Services::TRACE));
    assert!(s4.services().contains(Services::TRACE));
    assert!(s2.code.len() < generic(&two).code.len());
    // A specialized program has no parameters left; the generic one has the block.
    assert!(s2.params.is_empty());
    assert!(generic(&two).param("illum").is_some());
}

#[test]
fn the_pass_statistics_show_the_specialization() {
    let mut s = Session::new();
    s.add_source("a.pxl", "material m = mtl_material() >> mtl_illum(2);")
        .unwrap();
    let f = s.lower("m", &[]).unwrap();
    let (_, stats) = optimize_verified(f, &Options::level(Level::O2)).unwrap();
    let first = &stats[0];
    assert_eq!(first.name, "specialize_params");
    assert!(first.params_bound >= 7, "{first:?}"); // mtl_material's six and illum (and specular)
                                                   // The folding after it removes what the parameter values switch off.
    let after = stats.last().unwrap().instructions_after;
    assert!(after < first.instructions_after / 2, "{stats:?}");
}
