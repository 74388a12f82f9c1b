//! Parse + check + lower + codegen of the whole std library and every example material.
//! Target: under 5 ms in total, so compiling at scene load is never noticed.

use criterion::{criterion_group, criterion_main, Criterion};
use poxel_compiler::{codegen, ExprOrigin, Session};
use std::hint::black_box;
use std::path::Path;

/// The example sources: the expected-output cases and any `.pxl` under `examples/`.
fn examples() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut out = Vec::new();
    let mut dirs = vec![root.join("tests/compiler"), root.join("examples")];
    while let Some(d) = dirs.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "pxl") {
                if let Ok(t) = std::fs::read_to_string(&p) {
                    out.push((p.display().to_string(), t));
                }
            }
        }
    }
    out.sort();
    out
}

/// Compiles everything once: the std library, each of its shaders that needs no arguments,
/// and every material of every example file (each file in its own copy of the session, as
/// a renderer loads one scene); returns the number of programs made.
fn compile_all(examples: &[(String, String)]) -> usize {
    let base = Session::new();
    let mut n = 0;
    for (name, params) in base.std_shaders() {
        if params.iter().all(|(_, t)| t != "shader" && t != "string") {
            if let Ok(f) = base.lower(&name, &[]) {
                black_box(codegen(&f));
                n += 1;
            }
        }
    }
    for (file, text) in examples {
        let mut s = base.clone();
        // The error cases are meant to fail; they still cost a parse and check.
        if s.add_source(file, text).is_err() {
            continue;
        }
        let materials: Vec<String> = s
            .user_files()
            .flat_map(|(_, items)| items.iter())
            .filter_map(|i| match i {
                poxel_compiler::ast::Item::Material { name, .. } => Some(name.name.clone()),
                _ => None,
            })
            .collect();
        for m in materials {
            if let Ok(f) = s.lower(&m, &[]) {
                black_box(codegen(&f));
                n += 1;
            }
        }
    }
    n
}

fn bench(c: &mut Criterion) {
    let ex = examples();
    let n = compile_all(&ex);
    eprintln!(
        "compiling {n} programs from the std library and {} example files",
        ex.len()
    );
    c.bench_function("compile std + examples", |b| {
        b.iter(|| compile_all(black_box(&ex)))
    });
    c.bench_function("load std library (parse + check)", |b| {
        b.iter(|| black_box(Session::new()))
    });
}

/// `n` materials added one by one as expressions (as the renderer adds a scene's materials),
/// each lowered and compiled.
fn many_materials(n: usize) -> usize {
    let mut s = Session::new();
    for i in 0..n {
        let text = format!(
            "shadowed(lambert() >> blinn_phong()) >> mirror({}.5)",
            i % 7
        );
        s.add_material_expr(&format!("m{i}"), &text, ExprOrigin::Standalone)
            .unwrap();
    }
    (0..n)
        .map(|i| {
            black_box(codegen(&s.lower(&format!("m{i}"), &[]).unwrap()))
                .code
                .len()
        })
        .sum()
}

/// One shader with `n` defaulted parameters, each added to `C`.
fn many_params(n: usize) -> String {
    let params: Vec<String> = (0..n)
        .map(|i| format!("p{i}: float = {}.5", i % 7))
        .collect();
    let body: String = (0..n).map(|i| format!("  C += color(p{i});\n")).collect();
    format!(
        "shader big({}) {{\n{body}}}\nmaterial m = big();\n",
        params.join(", ")
    )
}

/// One shader of `n` chained `let`s.
fn many_lets(n: usize) -> String {
    let mut s = String::from("shader chain() {\n  let a0 = kd.r;\n");
    for i in 1..n {
        s.push_str(&format!("  let a{i} = a{} * 0.5 + 0.25;\n", i - 1));
    }
    s.push_str(&format!(
        "  C = color(a{});\n}}\nmaterial m = chain();\n",
        n - 1
    ));
    s
}

/// About `bytes` of source: small shaders, one material each.
fn big_source(bytes: usize) -> String {
    let mut s = String::new();
    let mut i = 0;
    while s.len() < bytes {
        s.push_str(&format!(
            "shader s{i}(k: float = 0.5, c: color = color(0.1, 0.2, 0.3)) {{ C = C * k + c; kd = kd * 0.9; }}\nmaterial m{i} = s{i}() >> lambert();\n"
        ));
        i += 1;
    }
    s
}

/// Adds `text` and compiles every material in it.
fn compile_source(text: &str) -> usize {
    let mut s = Session::new();
    s.add_source("bench.pxl", text).unwrap();
    s.materials()
        .iter()
        .map(|m| black_box(codegen(&s.lower(m, &[]).unwrap())).code.len())
        .sum()
}

/// Compile time against input size: each case should grow linearly.
fn scaling(c: &mut Criterion) {
    let mut g = c.benchmark_group("scaling");
    g.sample_size(10);
    for n in [1000, 2000, 4000, 8000] {
        g.bench_function(format!("{n} materials"), |b| b.iter(|| many_materials(n)));
    }
    let params = many_params(20_000);
    g.bench_function("20k parameters", |b| b.iter(|| compile_source(&params)));
    let lets = many_lets(50_000);
    g.bench_function("50k lets", |b| b.iter(|| compile_source(&lets)));
    let big = big_source(10_000_000);
    g.bench_function("10 MB of shaders", |b| b.iter(|| compile_source(&big)));
    g.finish();
}

criterion_group!(benches, bench, scaling);
criterion_main!(benches);
