//! Re-shading by data specialization: the invariant part once, then the variant part per
//! value, must give the bits of the whole program lowered with that value.

mod common;

use poxel_compiler::{Session, Value};
use poxel_optimizer::{split_on_param, Facts, Level, Options};

const SOURCE: &str = "
shader tint(gain: float = 1.0) {
    C = C * gain + kd * (0.1 * gain);
}
material m = mtl_material(kd: color(0.6, 0.5, 0.4), ks: color(0.3), ns: 60.0)
    >> shadowed(lambert() >> blinn_phong()) >> tint();
";

fn options() -> Options {
    Options {
        facts: Facts {
            light_count: Some(2),
            outputs: Some(vec!["C".to_string()]),
            ..Facts::default()
        },
        ..Options::level(Level::O2)
    }
}

#[test]
fn invariant_then_variant_equals_the_whole_program() {
    let mut session = Session::new();
    session.add_source("split.pxl", SOURCE).unwrap();
    let values = [
        Value::Float(1.0),
        Value::Float(2.0),
        Value::Float(-0.5),
        Value::Float(0.0),
    ];
    let opts = options();
    let split = split_on_param(&session, "m", &[], "gain", &values, &opts).expect("splits");
    assert!(!split.cache_fields.is_empty());
    let inv = poxel_compiler::codegen(&split.invariant);
    let var = poxel_compiler::codegen(&split.variant);
    // The expensive part (light samples, shadow rays, pow) is in the invariant half.
    let services = |p: &poxel_vm::Program| {
        p.code
            .iter()
            .filter(|op| op.service() != poxel_vm::Services::NONE)
            .count()
    };
    assert!(services(&inv) > 0, "{}", split.invariant);
    assert_eq!(services(&var), 0, "{}", split.variant);
    println!(
        "invariant {} ops, variant {} ops, {} cache fields",
        inv.code.len(),
        var.code.len(),
        split.cache_fields.len()
    );
    let mut rng = common::Rng(42);
    let samples = common::inputs(&inv, 24, &mut rng, false);
    let cached = common::run_on(&inv, &samples, &mut common::host_for(&opts.facts));
    for v in &values {
        let Value::Float(g) = v else { unreachable!() };
        let whole = poxel_optimizer::compile(&session, "m", &[("gain".into(), v.clone())], &opts)
            .unwrap()
            .program;
        let expected = common::run_on(&whole, &samples, &mut common::host_for(&opts.facts));
        let per_frame: Vec<Vec<(String, Vec<f32>)>> = samples
            .iter()
            .zip(&cached)
            .map(|(s, c)| {
                let mut s = s.clone();
                s.extend(
                    c.iter()
                        .filter(|f| split.cache_fields.contains(&f.0))
                        .cloned(),
                );
                s.push((split.varying_field.clone(), vec![*g]));
                s
            })
            .collect();
        let got = common::run_on(&var, &per_frame, &mut common::host_for(&opts.facts));
        common::compare_exact(&expected, &got, &["C".to_string()])
            .unwrap_or_else(|e| panic!("gain {g}: {e}\n{}", split.variant));
        assert!(
            var.code.len() < whole.code.len(),
            "variant {} ops, whole {}",
            var.code.len(),
            whole.code.len()
        );
    }
}

#[test]
fn a_parameter_that_picks_code_splits_and_a_file_name_is_refused() {
    let mut s = Session::new();
    s.add_source(
        "s.pxl",
        "material m = mtl_material() >> mtl_texture(\"a.png\") >> mtl_illum(2);",
    )
    .unwrap();
    // `illum` chooses the illumination model at run time: the choice is in the variant part.
    let illum = [Value::Int(1), Value::Int(2)];
    let split = split_on_param(&s, "m", &[], "illum", &illum, &options()).expect("splits");
    assert!(split
        .variant
        .body
        .iter()
        .any(|st| matches!(st, poxel_compiler::ir::Stmt::If { .. })));
    // A file name selects a texture when the program is made: no run-time parameter.
    let files = [Value::Str("a.png".into()), Value::Str("b.png".into())];
    let e = split_on_param(&s, "m", &[], "file", &files, &options()).unwrap_err();
    assert!(e.to_string().contains("not a run-time parameter"), "{e}");
}
