//! The pipeline API: levels, pass selection, statistics, the verifier, the cache.

use poxel_compiler::ir::{Function, Inst, Stmt, Storage};
use poxel_compiler::types::Type;
use poxel_compiler::{Session, Value};
use poxel_optimizer::{
    compile, driver, optimize, optimize_verified, verify::verify, Level, Options, OptionsError,
    SpecializationCache, VerifyError,
};
use smallvec::smallvec;

fn session() -> Session {
    let mut s = Session::new();
    s.add_source(
        "api.pxl",
        "shader gain(k: float = 2.0) { C = C * k; }\nmaterial m = shadowed(lambert()) >> gain();",
    )
    .unwrap();
    s
}

#[test]
fn levels_parse_from_digits_and_names() {
    assert_eq!("0".parse::<Level>().unwrap(), Level::O0);
    assert_eq!("O2".parse::<Level>().unwrap(), Level::O2);
    assert_eq!("-O3".parse::<Level>().unwrap(), Level::O3);
    assert!("4".parse::<Level>().is_err());
    assert_eq!(Options::default().level, Level::O0);
}

#[test]
fn o0_runs_no_pass_and_levels_grow() {
    assert!(driver::pipeline(Level::O0).is_empty());
    let (o1, o2, o3) = (
        driver::pipeline(Level::O1),
        driver::pipeline(Level::O2),
        driver::pipeline(Level::O3),
    );
    assert!(o1.len() < o2.len() && o2.len() < o3.len());
    assert!(!o1.contains(&"specialize_facts") && o2.contains(&"specialize_facts"));
    assert!(o3.contains(&"approximate") && !o2.contains(&"approximate"));
    for name in o3 {
        assert!(driver::pass(name).is_some(), "{name}");
    }
}

#[test]
fn passes_and_disable_select_the_pipeline_and_unknown_names_are_reported() {
    let s = session();
    let f = s.lower("m", &[]).unwrap();
    let only = Options {
        passes: Some(vec!["fold_constants".into(), "eliminate_dead_code".into()]),
        ..Options::default()
    };
    let (_, stats) = optimize(f.clone(), &only);
    let names: Vec<&str> = stats.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["fold_constants", "eliminate_dead_code"]);
    let without = Options {
        disable: vec!["eliminate_dead_code".into()],
        ..Options::level(Level::O1)
    };
    let (_, stats) = optimize(f, &without);
    assert!(stats.iter().all(|p| p.name != "eliminate_dead_code"));
    assert!(!stats.is_empty());
    let bad = Options {
        disable: vec!["no_such_pass".into()],
        ..Options::default()
    };
    let e = bad.validate().unwrap_err();
    assert!(e.to_string().contains("no_such_pass") && e.to_string().contains("fold_constants"));
    for budget in [f32::NAN, -1e-6, 2.0, f32::INFINITY] {
        let bad = Options {
            error_budget: budget,
            ..Options::level(Level::O3)
        };
        let e = bad.validate().unwrap_err();
        assert!(matches!(e, OptionsError::ErrorBudget(_)), "{budget}: {e}");
    }
}

#[test]
fn statistics_count_ir_statements_before_and_after() {
    let s = session();
    let c = compile(&s, "m", &[], &Options::level(Level::O2)).unwrap();
    let first = &c.passes[0];
    let last = c.passes.last().unwrap();
    assert!(last.instructions_after < first.instructions_before);
    for w in c.passes.windows(2) {
        assert_eq!(w[0].instructions_after, w[1].instructions_before);
    }
    assert!(c.shaders_inlined > 0);
}

#[test]
fn the_verifier_rejects_uses_out_of_scope_and_double_definitions() {
    let mut f = Function::new("bad");
    let c = f.field("C", Type::Color);
    let v = f.add_value(Type::Color, Inst::Load(Storage::Field(c)));
    let w = f.add_value(
        Type::Color,
        Inst::Op(poxel_compiler::ir::Opcode::Neg, smallvec![v]),
    );
    // `w` uses `v` before it is defined.
    f.body = vec![
        Stmt::Def(w),
        Stmt::Def(v),
        Stmt::Store(Storage::Field(c), w, None),
    ];
    assert!(matches!(verify(&f), Err(VerifyError::NotInScope { .. })));
    f.body = vec![Stmt::Def(v), Stmt::Def(v)];
    assert_eq!(verify(&f), Err(VerifyError::Redefined(v.0)));
    // A value defined inside a branch is not visible after it.
    let m = f.add_value(Type::Bool, Inst::Const(smallvec![1.0]));
    f.body = vec![
        Stmt::Def(m),
        Stmt::If {
            cond: m,
            then: vec![Stmt::Def(v)],
            otherwise: vec![],
        },
        Stmt::Store(Storage::Field(c), v, None),
    ];
    assert!(matches!(verify(&f), Err(VerifyError::NotInScope { .. })));
    assert!(optimize_verified(f, &Options::level(Level::O1)).is_err());
}

#[test]
fn the_verifier_rejects_a_provenance_outside_the_shader_table() {
    let mut f = Function::new("bad");
    let c = f.field("C", Type::Color);
    let lit = f.shader_instance("lambert");
    let v = f.add_value_of(Type::Color, Inst::Load(Storage::Field(c)), Some(lit));
    f.body = vec![Stmt::Def(v), Stmt::Store(Storage::Field(c), v, Some(lit))];
    assert_eq!(verify(&f), Ok(()));
    f.body[1] = Stmt::Store(Storage::Field(c), v, Some(poxel_compiler::ir::ShaderId(1)));
    assert!(matches!(verify(&f), Err(VerifyError::OutOfRange(_))));
}

#[test]
fn the_cache_compiles_each_specialization_once() {
    let s = session();
    let mut cache = SpecializationCache::new();
    let o2 = Options::level(Level::O2);
    let k3 = [("k".to_string(), Value::Float(3.0))];
    let a = cache.get_or_compile(&s, "m", &[], &o2).unwrap();
    let b = cache.get_or_compile(&s, "m", &[], &o2).unwrap();
    assert!(std::sync::Arc::ptr_eq(&a, &b));
    cache.get_or_compile(&s, "m", &k3, &o2).unwrap();
    cache
        .get_or_compile(&s, "m", &[], &Options::level(Level::O1))
        .unwrap();
    assert_eq!((cache.len(), cache.hits(), cache.misses()), (3, 1, 3));
    assert!(cache.get_or_compile(&s, "nope", &[], &o2).is_err());
}

#[test]
fn removed_shaders_are_the_instances_left_without_work() {
    let mut s = Session::new();
    s.add_source(
        "removed.pxl",
        "shader red() { C = color(1.0, 0.0, 0.0); opacity = 0.5; }\n\
         shader dim() { C = C * 0.5; }\n\
         shader blue() { C = kd * 0.5; opacity = 1.0; }\n\
         material overwritten = red() >> dim() >> blue();\n\
         material kept = red() >> dim();\n",
    )
    .unwrap();
    let removed = |name: &str, level: Level| {
        compile(&s, name, &[], &Options::level(level))
            .unwrap()
            .shaders_removed
    };
    // `red` and `dim` write only what `blue` overwrites: both are redundant.
    assert_eq!(removed("overwritten", Level::O0), 0);
    assert_eq!(removed("overwritten", Level::O1), 2);
    // `red`'s colour folds into `dim`'s, but `red` still writes `opacity` and `dim` still
    // writes `C`: neither is removed.
    assert_eq!(removed("kept", Level::O2), 0);
    // The provenance survives the pipeline: the final IR names the instances still working.
    let (f, _) = optimize(
        s.lower("overwritten", &[]).unwrap(),
        &Options::level(Level::O1),
    );
    let working = poxel_optimizer::stats::working_shaders(&f);
    let names: Vec<&str> = working
        .iter()
        .map(|i| f.shaders[i.0 as usize].as_str())
        .collect();
    assert_eq!(names, ["blue"]);
}
