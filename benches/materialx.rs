//! MaterialX documents: import (read, resolve, translate to a shader graph) and compile
//! (lower, optimize, codegen, verify) per example document, and all of them together.
//!
//! `cargo bench --bench materialx` runs `materialx/import/<doc>`, `materialx/compile_O0/<doc>`,
//! `materialx/compile_O2/<doc>` and `materialx/all_O2` (every document of
//! examples/scenes/materialx imported and compiled).

use criterion::{criterion_group, criterion_main, Criterion};
use poxel_optimizer::{Level, Options};
use poxel_renderer::prepare::compile_material;
use std::hint::black_box;
use std::path::{Path, PathBuf};

fn documents() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes/materialx");
    let mut docs: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mtlx"))
        .collect();
    docs.sort();
    docs
}

/// Imports `path` and compiles each of its materials at `level`.
fn import_and_compile(path: &Path, level: Level) -> usize {
    let imported = poxel_materialx::import_file(path).unwrap();
    let mut session = poxel_compiler::Session::new();
    session
        .add_graph(&path.display().to_string(), &imported.graph)
        .unwrap();
    let options = Options {
        level,
        ..Options::default()
    };
    imported
        .materials
        .iter()
        .map(|m| {
            compile_material(&session, &m.material, &[], &options)
                .unwrap()
                .program
                .program()
                .code
                .len()
        })
        .sum()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("materialx");
    for doc in documents() {
        let name = doc.file_stem().unwrap().to_string_lossy().into_owned();
        g.bench_function(format!("import/{name}"), |b| {
            b.iter(|| poxel_materialx::import_file(black_box(&doc)).unwrap())
        });
        for (label, level) in [("compile_O0", Level::O0), ("compile_O2", Level::O2)] {
            g.bench_function(format!("{label}/{name}"), |b| {
                b.iter(|| import_and_compile(black_box(&doc), level))
            });
        }
    }
    let docs = documents();
    g.bench_function("all_O2", |b| {
        b.iter(|| {
            docs.iter()
                .map(|d| import_and_compile(d, Level::O2))
                .sum::<usize>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
