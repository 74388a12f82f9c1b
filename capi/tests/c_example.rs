//! The C example (`examples/c/`), built with the machine's C compiler against this crate's
//! static library: `render.c` gives, bit for bit, the image `examples/embed.rs` gives through
//! the Rust API; `params.c` shades several materials with one generic program and gets the
//! bits of each material's specialized program; `bad_input.c` gets a status and a message
//! for every bad argument.
//!
//! Without a C compiler (`$CC`, else `cc`) the tests say so and pass without running.

use std::path::{Path, PathBuf};
use std::process::Command;

#[path = "../../examples/embed.rs"]
mod embed;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("capi/ is in the workspace")
        .to_path_buf()
}

/// The C compiler, or `None` (with a message) if there is none.
fn c_compiler() -> Option<String> {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
    match Command::new(&cc).arg("--version").output() {
        Ok(o) if o.status.success() => Some(cc),
        _ => {
            eprintln!("skipped: no C compiler (`{cc}`; set CC) to build examples/c with");
            None
        }
    }
}

/// This crate's static library, built by cargo for this test run: `libpoxel.a` in the
/// target directory of the test binary, or the newest in its `deps/`.
fn static_library() -> PathBuf {
    let exe = std::env::current_exe().expect("the test's path");
    let deps = exe.parent().expect("deps/");
    let profile = deps.parent().expect("the profile directory");
    let mut candidates: Vec<PathBuf> = [profile, deps]
        .iter()
        .flat_map(|d| std::fs::read_dir(d).into_iter().flatten().flatten())
        .map(|e| e.path())
        .filter(|p| {
            p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                n.starts_with("libpoxel") && n.ends_with(".a") && !n.contains("embed")
            })
        })
        .collect();
    candidates.sort_by_key(|p| std::fs::metadata(p).and_then(|m| m.modified()).ok());
    candidates
        .pop()
        .expect("libpoxel.a next to the test binary (crate-type staticlib)")
}

/// Compiles `examples/c/NAME.c` into `dir` and returns the executable.
fn build(cc: &str, name: &str, dir: &Path) -> PathBuf {
    let root = workspace();
    let exe = dir.join(name);
    let out = Command::new(cc)
        .args([
            "-std=c11",
            "-O2",
            "-ffp-contract=off",
            "-Wall",
            "-Werror",
            "-I",
        ])
        .arg(root.join("capi/include"))
        .arg(root.join(format!("examples/c/{name}.c")))
        .arg(static_library())
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&exe)
        .output()
        .expect("run the C compiler");
    assert!(
        out.status.success(),
        "{cc} failed on examples/c/{name}.c:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

/// The floats of a PFM file, rows from the top.
fn read_pfm(path: &Path) -> (usize, usize, Vec<f32>) {
    let bytes = std::fs::read(path).expect("the PFM the example wrote");
    let mut lines = 0;
    let mut at = 0;
    while lines < 3 {
        if bytes[at] == b'\n' {
            lines += 1;
        }
        at += 1;
    }
    let header = std::str::from_utf8(&bytes[..at]).expect("an ASCII header");
    let mut words = header.split_whitespace();
    assert_eq!(words.next(), Some("PF"));
    let width: usize = words.next().unwrap().parse().unwrap();
    let height: usize = words.next().unwrap().parse().unwrap();
    assert_eq!(words.next(), Some("-1.0"), "little-endian");
    let floats: Vec<f32> = bytes[at..]
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    assert_eq!(floats.len(), width * height * 3);
    let rows: Vec<f32> = floats
        .chunks(width * 3)
        .rev()
        .flat_map(|r| r.iter().copied())
        .collect();
    (width, height, rows)
}

#[test]
fn the_c_renderer_gives_the_bits_of_the_rust_api() {
    let Some(cc) = c_compiler() else { return };
    let dir = tempfile::tempdir().expect("a temporary directory");
    let render = build(&cc, "render", dir.path());
    let image = dir.path().join("c.pfm");
    let out = Command::new(&render)
        .args(["--size", "96x64", "--repeat", "1", "-o"])
        .arg(&image)
        .output()
        .expect("run the C renderer");
    assert!(
        out.status.success(),
        "render failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (width, height, c_pixels) = read_pfm(&image);
    assert_eq!((width, height), (96, 64));

    let shader = embed::compile(poxel_embed::Level::O2);
    let rust_pixels = embed::render(&shader, width, height);
    let lit = rust_pixels.iter().filter(|&&v| v > 0.0).count();
    assert!(lit > rust_pixels.len() / 10, "the spheres are in the frame");
    for (i, (c, r)) in c_pixels.iter().zip(&rust_pixels).enumerate() {
        assert_eq!(
            c.to_bits(),
            r.to_bits(),
            "pixel {}, channel {}: C {c}, Rust {r}",
            i / 3,
            i % 3
        );
    }
    // -O0 gives the same bits as -O2 (the levels are exact).
    let o0 = embed::render(&embed::compile(poxel_embed::Level::O0), width, height);
    assert!(o0
        .iter()
        .zip(&rust_pixels)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
}

#[test]
fn one_generic_program_in_c_gives_the_bits_of_each_specialized_one() {
    let Some(cc) = c_compiler() else { return };
    let dir = tempfile::tempdir().expect("a temporary directory");
    let exe = build(&cc, "params", dir.path());
    let out = Command::new(&exe)
        .args(["--size", "48x32"])
        .output()
        .expect("run params");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "params failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("4 materials: generic == specialized, bit for bit"),
        "{stdout}"
    );
    assert_eq!(stdout.matches("the same bits").count(), 4, "{stdout}");
}

#[test]
fn bad_input_from_c_gets_a_status_and_a_message() {
    let Some(cc) = c_compiler() else { return };
    let dir = tempfile::tempdir().expect("a temporary directory");
    let exe = build(&cc, "bad_input", dir.path());
    let out = Command::new(&exe).output().expect("run bad_input");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "bad_input failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains(" passed, 0 failed"), "{stdout}");
}
