//! Prints the IR and bytecode of a material: `cargo run -p poxel-compiler --example dump -- FILE MATERIAL`.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut s = poxel_compiler::Session::new();
    let text = std::fs::read_to_string(&args[1]).unwrap();
    if let Err(d) = s.add_source(&args[1], &text) {
        eprintln!("{d}");
        return;
    }
    match s.lower(&args[2], &[]) {
        Ok(f) => {
            println!("{f}");
            let p = poxel_compiler::codegen(&f);
            println!("{p}");
            println!(
                "regs {} fields {:?}",
                p.regs.len(),
                p.fields
                    .iter()
                    .map(|f| (&f.name, f.reg.0, f.read, f.written))
                    .collect::<Vec<_>>()
            );
            println!("{:?}", poxel_vm::verify(p).err());
        }
        Err(d) => eprintln!("{d}"),
    }
}
