//! `poxel verify` and `poxel disasm` as a user calls them: verdicts, exit statuses and
//! messages naming file and line.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn poxel(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_poxel"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("poxel-program-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(o: &[u8]) -> String {
    String::from_utf8_lossy(o).into_owned()
}

/// A compiled material's bytecode text, written by `poxel compile`.
fn compiled(dir: &Path) -> PathBuf {
    let src = dir.join("m.pxl");
    std::fs::write(&src, "material m = shadowed(lambert());\n").unwrap();
    let out = poxel(&["compile", src.to_str().unwrap(), "--emit", "bytecode"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let path = dir.join("m.txt");
    std::fs::write(&path, &out.stdout).unwrap();
    path
}

#[test]
fn a_compiled_program_verifies_and_disassembles_to_itself() {
    let dir = scratch("ok");
    let path = compiled(&dir);
    let out = poxel(&["verify", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let verdict = text(&out.stdout);
    assert!(
        verdict.contains(": ok: ") && verdict.contains("services: visible, lights"),
        "{verdict}"
    );
    let json = poxel(&["verify", "--json", path.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(v["ok"], true);
    assert!(v["cost_bound"].as_u64().unwrap() > 0);
    // The listing is the canonical text: printing it again changes nothing.
    let listing = poxel(&["disasm", path.to_str().unwrap()]);
    assert_eq!(listing.status.code(), Some(0));
    let again = dir.join("again.txt");
    std::fs::write(&again, &listing.stdout).unwrap();
    assert_eq!(
        poxel(&["disasm", again.to_str().unwrap()]).stdout,
        listing.stdout
    );
}

#[test]
fn rejections_and_syntax_errors_name_file_and_line_with_status_2() {
    let dir = scratch("bad");
    let path = compiled(&dir);
    let good = std::fs::read_to_string(&path).unwrap();
    // Op 1 reads a register nothing wrote.
    let (line_no, line) = good
        .lines()
        .enumerate()
        .find(|(_, l)| l.trim_start().starts_with("1: "))
        .unwrap();
    let regs: usize = good
        .lines()
        .find_map(|l| l.strip_prefix(".regs "))
        .unwrap()
        .parse()
        .unwrap();
    let last = format!("r{}", regs - 1);
    let broken_line = format!("   1: mov.1 r{}, {last}", regs - 2);
    let broken = good.replace(line, &broken_line);
    let bad = dir.join("bad.txt");
    std::fs::write(&bad, broken).unwrap();
    let out = poxel(&["verify", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let msg = text(&out.stderr);
    assert!(
        msg.contains(&format!("bad.txt:{}: rejected: op 1:", line_no + 1)),
        "{msg}"
    );
    let json = poxel(&["verify", "--json", bad.to_str().unwrap()]);
    assert_eq!(json.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!((v["ok"].clone(), v["op"].clone()), (false.into(), 1.into()));
    // disasm still lists a program that parses, with a warning.
    let listing = poxel(&["disasm", bad.to_str().unwrap()]);
    assert_eq!(listing.status.code(), Some(0));
    assert!(text(&listing.stderr).contains("warning: "));

    let syntax = dir.join("syntax.txt");
    std::fs::write(&syntax, ".regs 2\nadd.1 r1\n").unwrap();
    for cmd in ["verify", "disasm"] {
        let out = poxel(&[cmd, syntax.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2));
        assert!(text(&out.stderr).contains("syntax.txt:2: `add` takes 3 operands"));
    }
}

#[test]
fn directories_devices_and_fifos_are_refused_without_reading() {
    let dir = scratch("files");
    let fifo = dir.join("fifo");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    for (path, expect) in [
        (dir.to_str().unwrap(), "is a directory"),
        ("/dev/zero", "is not a regular file"),
        (fifo.to_str().unwrap(), "is not a regular file"),
        ("/nonexistent/p.txt", "does not exist"),
    ] {
        let out = poxel(&["verify", path]);
        assert_eq!(out.status.code(), Some(2), "{path}");
        assert!(
            text(&out.stderr).contains(expect),
            "{path}: {}",
            text(&out.stderr)
        );
    }
}

#[test]
fn a_full_stdout_is_a_failure_and_a_closed_pipe_is_not() {
    let dir = scratch("stdout");
    let path = compiled(&dir);
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_poxel"))
        .args(["disasm", path.to_str().unwrap()])
        .stdout(full)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("cannot write to standard output"));
    // A reader that has gone: the listing ends quietly.
    let mut child = Command::new(env!("CARGO_BIN_EXE_poxel"))
        .args(["disasm", path.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
}
