//! Prints the IR and bytecode of one material of a file, and whether it verifies:
//! `cargo run -p poxel-compiler --example dump -- FILE MATERIAL`.
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let (Some(file), Some(material)) = (args.get(1), args.get(2)) else {
        eprintln!("usage: dump FILE MATERIAL");
        return ExitCode::from(2);
    };
    let mut s = poxel_compiler::Session::new();
    if let Err(d) = s.add_file(std::path::Path::new(file)) {
        eprint!("{d}");
        return ExitCode::from(1);
    }
    let f = match s.lower(material, &[]) {
        Ok(f) => f,
        Err(d) => {
            eprint!("{d}");
            return ExitCode::from(1);
        }
    };
    println!("{f}");
    let p = poxel_compiler::codegen(&f);
    print!("{p}");
    match poxel_vm::verify(p) {
        Ok(_) => println!("; verifies"),
        Err(e) => println!("; does not verify: {e}"),
    }
    ExitCode::SUCCESS
}
