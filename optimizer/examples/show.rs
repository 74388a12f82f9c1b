//! Prints a material's IR before and after optimization, the per-pass statistics and the VM
//! code: `cargo run -p poxel-optimizer --example show -- "shadowed(lambert())" 2 [lights]`
//! (`OUTPUTS=C,opacity` sets `Facts::outputs`).

use poxel_optimizer::{optimize, Facts, Level, Options};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let expr = args
        .get(1)
        .map(String::as_str)
        .unwrap_or("shadowed(lambert())");
    let level: Level = args
        .get(2)
        .map(|s| s.parse().expect("level 0-3"))
        .unwrap_or(Level::O2);
    let lights = args.get(3).map(|s| s.parse().expect("a light count"));
    let mut session = poxel_compiler::Session::new();
    if let Err(d) = session.add_source("show.pxl", &format!("material shown = {expr};")) {
        eprintln!("{d}");
        std::process::exit(1);
    }
    let f = match session.lower("shown", &[]) {
        Ok(f) => f,
        Err(d) => {
            eprintln!("{d}");
            std::process::exit(1);
        }
    };
    println!("{f}");
    let options = Options {
        facts: Facts {
            light_count: lights,
            outputs: std::env::var("OUTPUTS")
                .ok()
                .map(|o| o.split(',').map(str::to_string).collect()),
            ..Facts::default()
        },
        ..Options::level(level)
    };
    let (g, stats) = optimize(f, &options);
    println!("{g}");
    for s in &stats {
        println!(
            "{:<24} {:>5} -> {:<5} removed {} ({:.1} µs)",
            s.name,
            s.instructions_before,
            s.instructions_after,
            s.shaders_removed,
            s.seconds * 1e6
        );
    }
    println!("{}", poxel_compiler::codegen(&g));
}
