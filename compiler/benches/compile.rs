//! Parse + check + lower + codegen of the whole std library and every example material.
//! Target: under 5 ms in total, so compiling at scene load is never noticed.

use criterion::{criterion_group, criterion_main, Criterion};
use poxel_compiler::{codegen, Session};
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

criterion_group!(benches, bench);
criterion_main!(benches);
