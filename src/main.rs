//! `poxel`: the command-line front end (compile shader files, render scenes, merge tiles).

use clap::{Parser, Subcommand};
use poxel::{bake_cmd, bench, compile_cmd, program_cmd, render_cmd, run_info, signals, stress};
use std::process::ExitCode;

/// Poxel: typeless poxel shaders compiled to a packet VM, and a ray tracer that runs them.
#[derive(Parser)]
#[command(name = "poxel", version = run_info::LONG_VERSION, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Compile a .pxl file and print its AST, IR, bytecode or statistics.
    Compile(compile_cmd::CompileArgs),
    /// Render a scene to PNG or EXR.
    Render(render_cmd::RenderArgs),
    /// Assemble tiles rendered with `--tile I/N` into one image.
    Merge(render_cmd::MergeArgs),
    /// Measure run time against error over optimization levels, sample counts and strategies.
    Bench(bench::BenchArgs),
    /// Regenerate the performance report in docs/report (bench on every example scene).
    Report(bench::report::ReportArgs),
    /// Check a bytecode program (the VM's text format) with the verifier.
    Verify(program_cmd::VerifyArgs),
    /// Print a bytecode program (the VM's text format) in canonical form.
    Disasm(program_cmd::DisasmArgs),
    /// Evaluate one output of a MaterialX document over texture space into an image.
    Bake(bake_cmd::BakeArgs),
    /// Stress numerical stability: random shader graphs on extreme poxels, extreme scenes.
    Stress(stress::StressArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    signals::install();
    match cli.command {
        Command::Compile(args) => compile_cmd::run(args),
        Command::Render(args) => render_cmd::run(args),
        Command::Merge(args) => render_cmd::merge(args),
        Command::Bench(args) => bench::run(args),
        Command::Report(args) => bench::report::run(args),
        Command::Stress(args) => stress::run(args),
        Command::Bake(args) => bake_cmd::run(args),
        Command::Verify(args) => program_cmd::run_verify(args),
        Command::Disasm(args) => program_cmd::run_disasm(args),
    }
}
