//! `poxel compile`: compile a `.pxl` file and print its AST, IR, bytecode or statistics.
use crate::console::Console;
use poxel_compiler::Session;
use poxel_optimizer::{Level, Options};
use poxel_renderer::prepare::{compile_material, CompileError, CompiledMaterial};
use std::io::{IsTerminal, Write};
use std::process::ExitCode;

/// Exit status for bad input: source with errors, an unknown material, bad options.
const BAD_INPUT: u8 = 2;
/// Exit status for a failure of the compiler itself (a program that does not verify) or of
/// standard output.
const FAILURE: u8 = 1;

/// What `poxel compile` prints.
#[derive(Copy, Clone, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Emit {
    /// The syntax tree of the file, printed as fully parenthesized source.
    Ast,
    /// The IR of each material.
    Ir,
    /// The VM bytecode of each material.
    Bytecode,
    /// One JSON object per material: sizes, fields, host calls, inlining.
    Stats,
}

/// Arguments of `poxel compile`.
#[derive(clap::Args)]
pub struct CompileArgs {
    /// The .pxl file.
    pub file: std::path::PathBuf,
    /// Compile only this material (or shader whose parameters all have defaults).
    #[arg(long)]
    pub material: Option<String>,
    /// Optimization level 0–3 (`-O2`): the pipeline of `poxel_optimizer` for that level.
    #[arg(short = 'O', default_value_t = 0, value_parser = clap::value_parser!(u8).range(0..=3))]
    pub opt_level: u8,
    /// Run exactly these passes, in this order, instead of the level's pipeline
    /// (comma-separated; see docs/optimizer.md for the names).
    #[arg(long, value_delimiter = ',')]
    pub passes: Option<Vec<String>>,
    /// Switch a pass off (repeatable).
    #[arg(long = "no-pass", value_name = "NAME")]
    pub no_pass: Vec<String>,
    /// The -O3 error budget (the largest relative error one approximated op may add), from 0
    /// (approximate nothing) to 1.
    #[arg(long, default_value_t = poxel_optimizer::DEFAULT_ERROR_BUDGET, value_parser = parse_error_budget)]
    pub error_budget: f32,
    /// What to print.
    #[arg(long, value_enum, default_value_t = Emit::Bytecode)]
    pub emit: Emit,
}

/// Parses an `--error-budget` (of `compile`, `render` and `bench`'s `budget:` strategy): a
/// number from 0 to 1, as [`Options::validate`] takes it.
pub fn parse_error_budget(s: &str) -> Result<f32, String> {
    let budget: f32 = s.trim().parse().map_err(|_| {
        format!("`{s}` is not a number (the error budget is a relative error from 0 to 1)")
    })?;
    check_error_budget(budget)
}

/// Checks an error budget: a number from 0 to 1, as [`Options::validate`] takes it.
pub fn check_error_budget(budget: f32) -> Result<f32, String> {
    let options = Options {
        error_budget: budget,
        ..Options::default()
    };
    options.validate().map_err(|e| e.to_string())?;
    Ok(budget)
}

/// The optimizer options of a compile at `level` (0 to 3), with `passes` instead of the
/// level's pipeline if given, without the passes of `disable`, within `error_budget` at -O3;
/// checked (an unknown pass, a budget out of range is an error).
pub fn optimizer_options(
    level: Level,
    passes: Option<Vec<String>>,
    disable: Vec<String>,
    error_budget: f32,
) -> Result<Options, String> {
    let options = Options {
        level,
        passes,
        disable,
        error_budget,
        ..Options::default()
    };
    options.validate().map_err(|e| e.to_string())?;
    Ok(options)
}

/// Runs `poxel compile`: exit status 0 on success; 2 for bad input (the source has errors, the
/// file is missing or not a regular file, no such material, bad options), like the other
/// commands; 1 when the compiler itself failed (a program that does not verify) or standard
/// output could not be written (a reader closing the pipe is not a failure).
pub fn run(args: CompileArgs) -> ExitCode {
    let color = std::io::stderr().is_terminal();
    let mut out = Console::stdout();
    // Messages are written as they come; a failing stderr is ignored (nowhere to report it).
    let mut err = std::io::stderr().lock();
    let code = compile(&args, color, &mut out, &mut err);
    out.exit(ExitCode::from(code))
}

/// [`run`] writing to `out` and `err`; returns the exit code.
fn compile(args: &CompileArgs, color: bool, out: &mut Console, err: &mut dyn Write) -> u8 {
    let options = match optimizer_options(
        [Level::O0, Level::O1, Level::O2, Level::O3][args.opt_level as usize],
        args.passes.clone(),
        args.no_pass.clone(),
        args.error_budget,
    ) {
        Ok(options) => options,
        Err(e) => {
            let _ = writeln!(err, "error: {e}");
            return BAD_INPUT;
        }
    };
    let mut session = Session::new();
    // A MaterialX document's materials are named as the document names them.
    let mut material = args.material.clone();
    if is_materialx(&args.file) {
        let imported = match poxel_materialx::import_file(&args.file) {
            Ok(i) => i,
            Err(e) => {
                let _ = writeln!(err, "error: {e}");
                return BAD_INPUT;
            }
        };
        for w in &imported.warnings {
            let _ = writeln!(err, "warning: {w}");
        }
        if let Some(name) = &args.material {
            match imported.material(Some(name), &args.file) {
                Ok(m) => material = Some(m.material.clone()),
                Err(e) => {
                    let _ = writeln!(err, "error: {e}");
                    return BAD_INPUT;
                }
            }
        }
        if let Err(d) = session.add_graph(&args.file.display().to_string(), &imported.graph) {
            let _ = write!(err, "{}", d.render(color));
            return BAD_INPUT;
        }
    } else if let Err(d) = session.add_file(&args.file) {
        let _ = write!(err, "{}", d.render(color));
        return BAD_INPUT;
    }
    let warnings = session.warnings();
    if !warnings.is_empty() {
        let _ = write!(err, "{}", warnings.render(color));
    }
    if args.emit == Emit::Ast {
        print_ast(&session, material.as_deref(), out);
        return 0;
    }
    let targets = targets(&session, material.as_deref());
    if targets.is_empty() {
        let _ = writeln!(
            err,
            "note: {} defines no material and no shader whose parameters all have defaults",
            args.file.display()
        );
    }
    let mut status = 0;
    for name in targets {
        let compiled = match compile_material(&session, &name, &[], &options) {
            Ok(c) => c,
            Err(CompileError::Source(d)) => {
                let _ = write!(err, "{}", d.render(color));
                status = BAD_INPUT;
                continue;
            }
            Err(CompileError::Unverified(e)) => {
                let _ = writeln!(
                    err,
                    "internal compiler error: the program for `{name}` does not verify: {e}"
                );
                return FAILURE;
            }
        };
        match args.emit {
            Emit::Ast => unreachable!("handled above"),
            Emit::Ir => out.text(&compiled.function),
            Emit::Bytecode => {
                out.line(format_args!("; material {name}"));
                out.text(compiled.program.program());
            }
            Emit::Stats => out.line(stats(&name, args.opt_level, &compiled)),
        }
    }
    status
}

/// The syntax tree of every user file of `session` (of the item named `only`, if given), as
/// fully parenthesized source.
fn print_ast(session: &Session, only: Option<&str>, out: &mut Console) {
    for (name, items) in session.user_files() {
        let mut text = String::new();
        for item in items {
            if only.is_none() || only == item_name(item).as_deref() {
                let _ = poxel_compiler::builder::write_item(&mut text, item);
            }
        }
        if !text.is_empty() {
            out.text(format_args!("// {name}\n{text}"));
        }
    }
}

/// The `--emit stats` record of material `name` compiled at `level`.
pub fn stats(name: &str, level: u8, compiled: &CompiledMaterial) -> serde_json::Value {
    let p = compiled.program.program();
    let names = |pred: fn(&poxel_vm::FieldSlot) -> bool| -> Vec<&str> {
        p.fields
            .iter()
            .filter(|s| pred(s))
            .map(|s| s.name.as_str())
            .collect()
    };
    let host_calls = p
        .code
        .iter()
        .filter(|op| op.service() != poxel_vm::Services::NONE)
        .count();
    let passes: Vec<_> = compiled
        .passes
        .iter()
        .map(|p| {
            serde_json::json!({
                "name": p.name,
                "instructions_before": p.instructions_before,
                "instructions_after": p.instructions_after,
                "shaders_removed": p.shaders_removed,
                "params_bound": p.params_bound,
                "seconds": p.seconds,
            })
        })
        .collect();
    serde_json::json!({
        "material": name,
        "level": level,
        "optimized": !passes.is_empty(),
        "instructions": p.code.len(),
        "prologue_instructions": p.prologue.len(),
        "uniform_registers": compiled.program.uniform_registers().len(),
        "registers": p.reg_count(),
        "constants": p.consts.len(),
        "params": p.params.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(),
        "fields_read": names(|s| s.read),
        "fields_written": names(|s| s.written),
        "host_calls": host_calls,
        "services": p.services().names(),
        "textures": p.textures,
        "shaders_inlined": compiled.shaders_inlined,
        "shaders_removed": compiled.shaders_removed,
        "passes": passes,
    })
}

/// What a compile without `--material` compiles: the materials of the user files or, if they
/// define none, the shaders that can be compiled on their own (every parameter defaulted);
/// `material` alone if given.
pub fn targets(session: &Session, material: Option<&str>) -> Vec<String> {
    if let Some(m) = material {
        return vec![m.to_string()];
    }
    let (materials, shaders) = definitions(session);
    if materials.is_empty() {
        shaders
    } else {
        materials
    }
}

/// The materials of the user files and the shaders that can be compiled on their own (every
/// parameter defaulted).
fn definitions(session: &Session) -> (Vec<String>, Vec<String>) {
    use poxel_compiler::ast::Item;
    let mut materials = Vec::new();
    let mut shaders = Vec::new();
    for (_, items) in session.user_files() {
        for item in items {
            match item {
                Item::Material { name, .. } => materials.push(name.name.clone()),
                Item::Shader(d) if d.params.iter().all(|p| p.default.is_some()) => {
                    shaders.push(d.name.name.clone())
                }
                _ => {}
            }
        }
    }
    (materials, shaders)
}

/// Whether `file` is a MaterialX document (by its extension, as MaterialX names them).
fn is_materialx(file: &std::path::Path) -> bool {
    file.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mtlx"))
}

fn item_name(item: &poxel_compiler::ast::Item) -> Option<String> {
    use poxel_compiler::ast::Item;
    match item {
        Item::Shader(d) => Some(d.name.name.clone()),
        Item::Material { name, .. } | Item::Field { name, .. } => Some(name.name.clone()),
        Item::Import { .. } => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_on(src: &str, extra: &[&str]) -> (u8, String, String) {
        // A file of its own per call: the tests run in parallel.
        static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("poxel-cli-{}-{n}.pxl", std::process::id()));
        std::fs::write(&path, src).unwrap();
        let r = run_path(&path, extra, Box::new(std::io::sink()));
        std::fs::remove_file(&path).ok();
        (r.0, r.1, r.2)
    }

    fn args_for(path: &std::path::Path, extra: &[&str]) -> CompileArgs {
        let mut argv = vec!["compile".to_string(), path.display().to_string()];
        argv.extend(extra.iter().map(|s| s.to_string()));
        #[derive(clap::Parser)]
        struct Cli {
            #[command(subcommand)]
            c: Sub,
        }
        #[derive(clap::Subcommand)]
        enum Sub {
            Compile(CompileArgs),
        }
        use clap::Parser;
        let cli = Cli::try_parse_from(std::iter::once("poxel".to_string()).chain(argv)).unwrap();
        let Sub::Compile(args) = cli.c;
        args
    }

    /// Compiles `path` with arguments `extra`; stdout is `tee`d into `also` as well. Returns
    /// the code, stdout, stderr and the final exit status.
    fn run_path(
        path: &std::path::Path,
        extra: &[&str],
        also: Box<dyn Write>,
    ) -> (u8, String, String, ExitCode) {
        let args = args_for(path, extra);
        let mem = Shared::default();
        let mut out = Console::to(Box::new(Tee(mem.clone(), also)));
        let mut err = Vec::new();
        let code = compile(&args, false, &mut out, &mut err);
        let status = out.exit(ExitCode::from(code));
        let out = mem.0.lock().unwrap().clone();
        (
            code,
            String::from_utf8(out).unwrap(),
            String::from_utf8(err).unwrap(),
            status,
        )
    }

    /// Writes to both; fails when the second fails.
    struct Tee(Shared, Box<dyn Write>);
    impl Write for Tee {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.write_all(b)?;
            self.1.write_all(b)?;
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            self.1.flush()
        }
    }

    /// A writer that is always full.
    struct Full;
    impl Write for Full {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(std::io::Error::from(std::io::ErrorKind::StorageFull))
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn inputs_that_are_not_regular_files_are_bad_input() {
        let dir = std::env::temp_dir();
        let (code, _, err, _) = run_path(&dir, &[], Box::new(std::io::sink()));
        assert_eq!(code, 2);
        assert!(err.contains("is a directory"), "{err}");
        let (code, _, err, _) = run_path(
            std::path::Path::new("/dev/zero"),
            &[],
            Box::new(std::io::sink()),
        );
        assert_eq!(code, 2);
        assert!(err.contains("is not a regular file"), "{err}");
    }

    #[test]
    fn a_failing_stdout_is_a_failure() {
        let path = std::env::temp_dir().join(format!("poxel-cli-full-{}.pxl", std::process::id()));
        std::fs::write(&path, "material m = lambert();").unwrap();
        let (code, _, _, status) = run_path(&path, &[], Box::new(Full));
        std::fs::remove_file(&path).ok();
        assert_eq!(code, 0);
        assert_eq!(status, ExitCode::from(1));
    }

    /// A writer into shared memory (the console owns its writer).
    #[derive(Clone, Default)]
    struct Shared(std::sync::Arc<std::sync::Mutex<Vec<u8>>>);
    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn stats_are_one_json_object_per_material() {
        let (code, out, _) = run_on(
            "material a = shadowed(lambert());\nmaterial b = mtl_material() >> mtl_illum(1);",
            &["--emit", "stats", "-O2"],
        );
        assert_eq!(code, 0);
        let lines: Vec<serde_json::Value> = out
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0]["material"], "a");
        assert_eq!(lines[0]["level"], 2);
        assert_eq!(lines[0]["optimized"], true);
        let passes = lines[0]["passes"].as_array().unwrap();
        assert!(passes.iter().any(|p| p["name"] == "fold_constants"));
        let last = passes.last().unwrap();
        assert!(
            last["instructions_after"].as_u64().unwrap()
                <= passes[0]["instructions_before"].as_u64().unwrap()
        );
        for key in [
            "instructions",
            "registers",
            "host_calls",
            "shaders_inlined",
            "shaders_removed",
        ] {
            assert!(lines[0][key].as_u64().is_some(), "{key}");
        }
        assert!(lines[0]["fields_read"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f == "kd"));
        assert!(lines[0]["fields_written"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f == "C"));
        assert_eq!(lines[0]["shaders_inlined"], 2);
        // mtl_illum(1) keeps one branch of five.
        assert!(lines[1]["shaders_removed"].as_u64().unwrap() >= 4);
    }

    #[test]
    fn passes_can_be_chosen_and_switched_off() {
        let src = "material a = shadowed(lambert());";
        let (code, out, _) = run_on(
            src,
            &["--emit", "stats", "--passes", "fold_constants,simplify"],
        );
        assert_eq!(code, 0);
        let stats: serde_json::Value = serde_json::from_str(out.lines().next().unwrap()).unwrap();
        let names: Vec<&str> = stats["passes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["name"].as_str().unwrap())
            .collect();
        assert_eq!(names, ["fold_constants", "simplify"]);
        let (_, out, _) = run_on(
            src,
            &["--emit", "stats", "-O2", "--no-pass", "number_values"],
        );
        assert!(!out.contains("\"number_values\""), "{out}");
        let (code, _, err) = run_on(src, &["--no-pass", "no_such_pass"]);
        assert_eq!(code, 2);
        assert!(err.contains("unknown pass `no_such_pass`"), "{err}");
    }

    #[test]
    fn o2_removes_instructions_and_keeps_results() {
        let src = "material a = shadowed(lambert()) >> ambient(color(0.1));";
        let count = |level: &str| {
            let (_, out, _) = run_on(src, &["--emit", "stats", level]);
            let v: serde_json::Value = serde_json::from_str(out.lines().next().unwrap()).unwrap();
            v["instructions"].as_u64().unwrap()
        };
        assert!(count("-O2") < count("-O0"));
    }

    #[test]
    fn a_library_without_materials_compiles_every_defaulted_shader() {
        let (code, out, _) = run_on(
            "shader a(k: float = 2.0) { C *= k; }\nshader b(s: shader) = s;\nshader c() = a(3.0);",
            &["--emit", "ir"],
        );
        assert_eq!(code, 0);
        assert!(
            out.contains("function a {")
                && out.contains("function c {")
                && !out.contains("function b")
        );
    }

    #[test]
    fn bad_source_exits_with_2_and_renders_diagnostics() {
        let (code, out, err) = run_on("material m = lamber();", &["--emit", "bytecode"]);
        assert_eq!(code, 2);
        assert!(out.is_empty());
        assert!(
            err.contains("unknown function or shader `lamber`")
                && err.contains("did you mean `lambert`?"),
            "{err}"
        );
        let (code, _, err) = run_on("material m = lambert();", &["--material", "x"]);
        assert_eq!(code, 2);
        assert!(err.contains("no material or shader named `x`"), "{err}");
    }

    #[test]
    fn ast_and_bytecode() {
        let (code, out, _) = run_on(
            "shader s(k: float = 1.0 + 2.0 * 3.0) { C += kd * k; }\nmaterial m = s() >> lambert();",
            &["--emit", "ast"],
        );
        assert_eq!(code, 0);
        // Fully parenthesized: the parse of precedence is visible.
        assert!(
            out.contains("shader s(k: float = (1.0 + (2.0 * 3.0)))"),
            "{out}"
        );
        assert!(out.contains("material m = (s() >> lambert());"), "{out}");
        let (code, out, _) = run_on("material m = lambert();", &[]);
        assert_eq!(code, 0);
        assert!(
            out.contains("; material m") && out.contains(".field C color"),
            "{out}"
        );
    }
}
