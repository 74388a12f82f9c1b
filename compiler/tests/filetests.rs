//! Expected-output tests: every `tests/compiler/*.pxl` is compiled (source → IR → bytecode)
//! and run on the VM; the text after the first `// ; check:` line must match what the
//! compiler produces now. `POXEL_BLESS=1` rewrites that part.
//!
//! Directives before it (all `// ;` comment lines, so the file stays valid source):
//! - `// ; material NAME` — which material to test (default: every material in the file);
//! - `// ; run: FIELD=x,y,z … [light=px,py,pz:ix,iy,iz] [occluder=y]` — fields to set in
//!   every lane before running; the output section lists every field the program writes.

use poxel_compiler::{codegen, ir, Session};
use poxel_vm::{Packet, TestHost, TestLight, Vm};
use std::fmt::Write;
use std::path::PathBuf;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/compiler")
}

struct Case {
    source: String,
    materials: Vec<String>,
    runs: Vec<String>,
    expected: String,
}

fn split(text: &str) -> Case {
    let mut source = String::new();
    let mut materials = Vec::new();
    let mut runs = Vec::new();
    let mut expected = String::new();
    let mut in_check = false;
    for line in text.lines() {
        if in_check {
            expected.push_str(line);
            expected.push('\n');
            continue;
        }
        if line.starts_with("// ; check:") {
            in_check = true;
            expected.push_str(line);
            expected.push('\n');
        } else if let Some(m) = line.strip_prefix("// ; material ") {
            materials.push(m.trim().to_string());
            source.push_str(line);
            source.push('\n');
        } else if let Some(r) = line.strip_prefix("// ; run:") {
            runs.push(r.trim().to_string());
            source.push_str(line);
            source.push('\n');
        } else {
            source.push_str(line);
            source.push('\n');
        }
    }
    Case {
        source,
        materials,
        runs,
        expected,
    }
}

fn comment(out: &mut String, text: &str) {
    for l in text.lines() {
        if l.is_empty() {
            out.push_str("//\n");
        } else {
            writeln!(out, "// {l}").unwrap();
        }
    }
}

fn nums(s: &str) -> Vec<f32> {
    s.split(',')
        .map(|x| x.trim().parse::<f32>().expect("a number"))
        .collect()
}

fn produce(name: &str, case: &Case) -> String {
    let mut s = Session::new();
    s.add_source(&format!("{name}.pxl"), &case.source)
        .unwrap_or_else(|d| panic!("{name}: {d}"));
    let materials = if case.materials.is_empty() {
        s.user_files()
            .flat_map(|(_, items)| items.iter())
            .filter_map(|i| match i {
                poxel_compiler::ast::Item::Material { name, .. } => Some(name.name.clone()),
                _ => None,
            })
            .collect()
    } else {
        case.materials.clone()
    };
    let mut out = String::new();
    for m in materials {
        let f = s
            .lower(&m, &[])
            .unwrap_or_else(|d| panic!("{name}/{m}: {d}"));
        // The printed IR parses back to the same function.
        let text = f.to_string();
        let back = ir::parse(&text).unwrap_or_else(|e| panic!("{name}/{m}: {e}\n{text}"));
        assert_eq!(back, f, "{name}/{m}: IR round trip");
        writeln!(out, "// ; check: ir {m}").unwrap();
        comment(&mut out, &text);
        let p = codegen(&f);
        writeln!(out, "// ; check: bytecode {m}").unwrap();
        comment(&mut out, &p.to_string());
        let vp = poxel_vm::verify(p).unwrap_or_else(|e| panic!("{name}/{m}: {e}"));
        for run in &case.runs {
            let mut host = TestHost::default();
            let mut packet = Packet::new(&vp, 8).unwrap();
            for kv in run.split_whitespace() {
                let (k, v) = kv.split_once('=').expect("FIELD=values");
                match k {
                    "light" => {
                        let (p, i) = v.split_once(':').expect("light=pos:intensity");
                        let (p, i) = (nums(p), nums(i));
                        host.lights.push(TestLight {
                            position: [p[0], p[1], p[2]],
                            intensity: [i[0], i[1], i[2]],
                        });
                    }
                    "occluder" => host.occluder_y = Some(nums(v)[0]),
                    _ => {
                        if let Some(slot) = vp.program().field(k) {
                            for lane in 0..8 {
                                packet.set(slot, lane, &nums(v));
                            }
                        }
                    }
                }
            }
            Vm::new().run(&vp, &mut packet, &mut host);
            writeln!(out, "// ; check: run {m}: {run}").unwrap();
            for slot in vp.program().fields.iter().filter(|f| f.written) {
                let v = packet.get(slot, 0);
                let v: Vec<String> = v[..slot.ty.components()]
                    .iter()
                    .map(|x| format!("{x:?}"))
                    .collect();
                writeln!(out, "// {} = {}", slot.name, v.join(", ")).unwrap();
            }
        }
    }
    out
}

#[test]
fn expected_output_cases() {
    let bless = std::env::var("POXEL_BLESS").is_ok_and(|v| v == "1");
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir())
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "pxl"))
        .collect();
    names.sort();
    assert!(names.len() >= 8, "expected-output cases are missing");
    let mut failures = Vec::new();
    for path in names {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(&path).unwrap();
        let case = split(&text);
        let got = produce(&name, &case);
        if bless {
            std::fs::write(&path, format!("{}{}", case.source, got)).unwrap();
        } else if got != case.expected {
            failures.push(format!(
                "=== {name}: expected\n{}\n=== got\n{got}",
                case.expected
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{}\n(re-bless with POXEL_BLESS=1)",
        failures.join("\n")
    );
}
