//! `poxel verify` and `poxel disasm` as a user calls them: verdicts, exit statuses and
//! messages naming file and line.

mod common;

use common::{mkfifo, poxel, run, scratch, text};
use std::path::{Path, PathBuf};
use std::process::Output;

/// `poxel ARGS` run in `dir`.
fn poxel_in(dir: &Path, args: &[&str]) -> Output {
    run(poxel(dir).args(args))
}

/// A compiled material's bytecode text, written by `poxel compile`.
fn compiled(dir: &Path) -> PathBuf {
    let src = dir.join("m.pxl");
    std::fs::write(&src, "material m = shadowed(lambert());\n").unwrap();
    let out = poxel_in(
        dir,
        &["compile", src.to_str().unwrap(), "--emit", "bytecode"],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let path = dir.join("m.txt");
    std::fs::write(&path, &out.stdout).unwrap();
    path
}

#[test]
fn a_compiled_program_verifies_and_disassembles_to_itself() {
    let tmp = scratch();
    let dir = tmp.path();
    let path = compiled(dir);
    let out = poxel_in(dir, &["verify", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let verdict = text(&out.stdout);
    assert!(
        verdict.contains(": ok: ") && verdict.contains("services: visible, lights"),
        "{verdict}"
    );
    let json = poxel_in(dir, &["verify", "--json", path.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(v["ok"], true);
    assert!(v["cost_bound"].as_u64().unwrap() > 0);
    // The listing is the canonical text: printing it again changes nothing.
    let listing = poxel_in(dir, &["disasm", path.to_str().unwrap()]);
    assert_eq!(listing.status.code(), Some(0));
    let again = dir.join("again.txt");
    std::fs::write(&again, &listing.stdout).unwrap();
    assert_eq!(
        poxel_in(dir, &["disasm", again.to_str().unwrap()]).stdout,
        listing.stdout
    );
}

#[test]
fn rejections_and_syntax_errors_name_file_and_line_with_status_2() {
    let tmp = scratch();
    let dir = tmp.path();
    let path = compiled(dir);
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
    let out = poxel_in(dir, &["verify", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let msg = text(&out.stderr);
    assert!(
        msg.contains(&format!("bad.txt:{}: rejected: op 1:", line_no + 1)),
        "{msg}"
    );
    let json = poxel_in(dir, &["verify", "--json", bad.to_str().unwrap()]);
    assert_eq!(json.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!((v["ok"].clone(), v["op"].clone()), (false.into(), 1.into()));
    // disasm still lists a program that parses, with a warning.
    let listing = poxel_in(dir, &["disasm", bad.to_str().unwrap()]);
    assert_eq!(listing.status.code(), Some(0));
    assert!(text(&listing.stderr).contains("warning: "));

    let syntax = dir.join("syntax.txt");
    std::fs::write(&syntax, ".regs 2\nadd.1 r1\n").unwrap();
    for cmd in ["verify", "disasm"] {
        let out = poxel_in(dir, &[cmd, syntax.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2));
        assert!(text(&out.stderr).contains("syntax.txt:2: `add` takes 3 operands"));
    }
}

#[test]
fn directories_devices_and_fifos_are_refused_without_reading() {
    let tmp = scratch();
    let dir = tmp.path();
    let fifo = dir.join("fifo");
    mkfifo(&fifo);
    for (path, expect) in [
        (dir.to_str().unwrap(), "is a directory"),
        ("/dev/zero", "is not a regular file"),
        (fifo.to_str().unwrap(), "is not a regular file"),
        ("/nonexistent/p.txt", "does not exist"),
    ] {
        let out = poxel_in(dir, &["verify", path]);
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
    let tmp = scratch();
    let dir = tmp.path();
    let path = compiled(dir);
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = poxel(dir)
        .args(["disasm", path.to_str().unwrap()])
        .stdout(full)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("cannot write to standard output"));
    // A reader that has gone: the listing ends quietly.
    let mut child = poxel(dir)
        .args(["disasm", path.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
}

#[test]
fn an_empty_file_is_not_a_program() {
    let tmp = scratch();
    let dir = tmp.path();
    for (name, content) in [("empty.txt", ""), ("blank.txt", "\n  \n; only a comment\n")] {
        std::fs::write(dir.join(name), content).unwrap();
        for cmd in ["verify", "disasm"] {
            let out = poxel_in(dir, &[cmd, name]);
            assert_eq!(out.status.code(), Some(2), "{cmd} {name}");
            let msg = text(&out.stderr);
            assert!(
                msg.contains(&format!("{name}: no program: the file is empty")),
                "{cmd} {name}: {msg}"
            );
            assert!(out.stdout.is_empty(), "{cmd} {name}");
        }
    }
    // The header stays optional, as the text format has it.
    std::fs::write(
        dir.join("headless.txt"),
        "; a program\n.regs 2\n.const r0 0.5\nadd.1 r1, r0, r0.x\n",
    )
    .unwrap();
    let out = poxel_in(dir, &["verify", "headless.txt"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
}

#[test]
fn control_bytes_from_the_file_are_escaped_not_sent_to_the_terminal() {
    let tmp = scratch();
    let dir = tmp.path();
    // An unknown directive, an unknown op, and a file name, each with an escape sequence.
    let cases = [
        ("directive.txt", ".poxel 1\n.\u{1b}[31mevil\n"),
        ("op.txt", ".poxel 1\n.regs 2\n\u{1b}[5m\u{7}blink r1\n"),
        ("name\u{1b}[2J.txt", ".poxel 1\n.regs 2\n.bogus\n"),
    ];
    for (name, content) in cases {
        std::fs::write(dir.join(name), content).unwrap();
        for cmd in ["verify", "disasm"] {
            let out = poxel_in(dir, &[cmd, name]);
            assert_eq!(out.status.code(), Some(2), "{cmd} {name}");
            let msg = text(&out.stderr);
            assert!(
                !msg.contains('\u{1b}') && !msg.contains('\u{7}'),
                "{cmd}: {msg:?}"
            );
            assert!(msg.contains("\\u{1b}"), "{cmd}: {msg:?}");
        }
    }
    // A verdict naming such a file, and a rejection in a listing.
    let good = compiled(dir);
    let odd = dir.join("ok\u{1b}[31m.txt");
    std::fs::copy(&good, &odd).unwrap();
    let out = poxel_in(dir, &["verify", odd.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let verdict = text(&out.stdout);
    assert!(verdict.contains("ok\\u{1b}[31m.txt: ok: "), "{verdict:?}");
    assert!(!verdict.contains('\u{1b}'), "{verdict:?}");
}

#[test]
fn a_generic_program_shows_its_prologue_and_its_rejections_name_the_prologue_line() {
    let tmp = scratch();
    let dir = tmp.path();
    let src = dir.join("g.pxl");
    std::fs::write(&src, "material m = open_pbr_surface();\n").unwrap();
    let args = [
        "compile",
        src.to_str().unwrap(),
        "-O2",
        "--no-pass",
        "specialize_params",
    ];
    let out = poxel_in(dir, &[&args[..], &["--emit", "bytecode"]].concat());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let listing = text(&out.stdout);
    assert!(listing.contains("\n.prologue\n") && listing.contains("\n.code\n"));
    let path = dir.join("g.txt");
    std::fs::write(&path, &out.stdout).unwrap();
    let verdict = text(&poxel_in(dir, &["verify", path.to_str().unwrap()]).stdout);
    assert!(
        verdict.contains("ops once per parameter block"),
        "{verdict}"
    );
    let stats = poxel_in(dir, &[&args[..], &["--emit", "stats"]].concat());
    let v: serde_json::Value = serde_json::from_slice(&stats.stdout).unwrap();
    assert!(v["prologue_instructions"].as_u64().unwrap() > 50, "{v}");
    // A prologue op that reads a field (kd differs per lane): rejected, its line named.
    let bad = dir.join("bad.txt");
    std::fs::write(
        &bad,
        ".regs 6\n.field C float r0 write\n.field kd float r1 read\n.param a float r2 1.5\n\
         .prologue\nmul.1 r4, r2, r2\nadd.1 r5, r1, r4\n.code\nmov.1 r0, r5\n",
    )
    .unwrap();
    let out = poxel_in(dir, &["verify", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let msg = text(&out.stderr);
    assert!(
        msg.contains("bad.txt:7: rejected: prologue op 1: the prologue reads r1"),
        "{msg}"
    );
    let json = poxel_in(dir, &["verify", "--json", bad.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(
        (v["op"].clone(), v["in_prologue"].clone(), v["line"].clone()),
        (1.into(), true.into(), 7.into())
    );
}
