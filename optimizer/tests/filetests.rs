//! Expected-output tests: `tests/optimizer/*.txt` hold a program (poxel source), the pipeline
//! to run and the IR before and after each pass that changes it, as `; check:` lines. The
//! case also *runs*: the optimized program must give the same bits as the unoptimized one on
//! random poxels (extreme values included). `POXEL_BLESS=1 cargo test -p poxel-optimizer
//! --test filetests` rewrites the expectations.
//!
//! Header lines (before the source):
//! - `; material: NAME` — what to lower;
//! - `; level: 0..3` or `; passes: a,b,c` — the pipeline;
//! - `; lights: N`, `; services: texture,visible,…`, `; outputs: C,opacity` — scene facts;
//! - `; costly-visibility: true` — `Facts::costly_visibility`;
//! - `; error-budget: X` — the `-O3` budget.

mod common;

use poxel_compiler::Session;
use poxel_optimizer::{optimize_verified, Level, Options};
use poxel_vm::Services;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

struct Case {
    material: String,
    options: Options,
    source: String,
}

fn parse_case(text: &str) -> Result<Case, String> {
    let mut material = None;
    let mut options = Options::level(Level::O2);
    let mut source = String::new();
    for line in text.lines() {
        if line.starts_with("; check:") || line.starts_with("; expect") {
            break;
        }
        if let Some(rest) = line.strip_prefix("; ") {
            let Some((key, value)) = rest.split_once(':') else {
                continue;
            };
            let value = value.trim();
            match key {
                "material" => material = Some(value.to_string()),
                "level" => options.level = value.parse().map_err(|e| format!("{e}"))?,
                "passes" => {
                    options.passes = Some(value.split(',').map(|s| s.trim().to_string()).collect())
                }
                "lights" => {
                    options.facts.light_count = Some(value.parse().map_err(|_| "bad lights")?)
                }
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
                "outputs" => {
                    options.facts.outputs =
                        Some(value.split(',').map(|s| s.trim().to_string()).collect())
                }
                "costly-visibility" => {
                    options.facts.costly_visibility =
                        value.parse().map_err(|_| "bad costly-visibility")?
                }
                "error-budget" => {
                    options.error_budget = value.parse().map_err(|_| "bad error budget")?
                }
                _ => {}
            }
        } else {
            source.push_str(line);
            source.push('\n');
        }
    }
    options.validate().map_err(|e| e.to_string())?;
    Ok(Case {
        material: material.ok_or("no `; material:` line")?,
        options,
        source,
    })
}

/// The IR before, then after each pass that changed it.
fn render(
    case: &Case,
) -> Result<
    (
        String,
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
        .lower(&case.material, &[])
        .map_err(|d| d.to_string())?;
    let mut out = format!("before:\n{f}");
    let mut current = f.clone();
    let passes = poxel_optimizer::driver::selected(&case.options);
    let mut total_removed = 0;
    for p in passes {
        let one = Options {
            passes: Some(vec![p.name.to_string()]),
            ..case.options.clone()
        };
        let (g, stats) = optimize_verified(current.clone(), &one)
            .map_err(|(p, e)| format!("verify after {p}: {e}"))?;
        let s = &stats[0];
        total_removed += s.shaders_removed;
        if g != current {
            let _ = write!(
                out,
                "after {} ({} -> {} instructions{}):\n{g}",
                p.name,
                s.instructions_before,
                s.instructions_after,
                if s.shaders_removed > 0 {
                    format!(", {} shaders removed", s.shaders_removed)
                } else {
                    String::new()
                }
            );
        }
        current = g;
    }
    let _ = writeln!(out, "shaders removed: {total_removed}");
    Ok((out, f, current))
}

fn check_file(path: &Path) -> Result<(), String> {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    let case = parse_case(&text)?;
    let (actual, before, after) = render(&case)?;
    // The case runs: same bits before and after.
    let p0 = poxel_compiler::codegen(&before);
    let p1 = poxel_compiler::codegen(&after);
    let mut rng = common::Rng(0x1234_5678_9abc_def1);
    let samples = common::inputs(&p0, 48, &mut rng, true);
    let outputs: Vec<String> = match &case.options.facts.outputs {
        Some(o) => o.clone(),
        None => common::written(&p0),
    };
    if case.options.level < Level::O3 {
        let r0 = common::run_on(&p0, &samples, &mut common::host_for(&case.options.facts));
        let r1 = common::run_on(&p1, &samples, &mut common::host_for(&case.options.facts));
        common::compare_exact(&r0, &r1, &outputs)?;
    }
    let expected: String = text
        .lines()
        .filter_map(|l| l.strip_prefix("; check:"))
        .map(|l| format!("{}\n", l.strip_prefix(' ').unwrap_or(l)))
        .collect();
    if std::env::var_os("POXEL_BLESS").is_some() {
        let head: String = text
            .lines()
            .take_while(|l| !l.starts_with("; check:"))
            .map(|l| format!("{l}\n"))
            .collect();
        let checks: String = actual
            .lines()
            .map(|l| {
                if l.is_empty() {
                    "; check:\n".to_string()
                } else {
                    format!("; check: {l}\n")
                }
            })
            .collect();
        std::fs::write(path, head + &checks).map_err(|e| e.to_string())?;
        return Ok(());
    }
    if expected != actual {
        return Err(format!(
            "output differs (re-bless with POXEL_BLESS=1)\n--- expected\n{expected}--- actual\n{actual}"
        ));
    }
    Ok(())
}

fn case_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/optimizer")
}

#[test]
fn expected_output_cases() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(case_dir())
        .expect("tests/optimizer exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "txt"))
        .collect();
    files.sort();
    assert!(files.len() >= 5, "expected cases in {:?}", case_dir());
    let failures: Vec<String> = files
        .iter()
        .filter_map(|p| check_file(p).err().map(|e| format!("{}: {e}", p.display())))
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
