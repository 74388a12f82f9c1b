//! Expected-output tests: every `tests/compiler/*.pxl` is compiled (source → IR → bytecode)
//! and run on the VM. The case format and `POXEL_BLESS=1` are described in
//! `tests/filetest/mod.rs`.
//!
//! Directives:
//! - `// ; material: NAME` — a material to test (repeatable; default: every material in the
//!   file);
//! - `// ; run: FIELD=x,y,z … [light=px,py,pz:ix,iy,iz] [occluder=y]` — fields to set in
//!   every lane before running (repeatable).
//!
//! Sections per material: `ir M` (the IR, which must also parse back to itself),
//! `bytecode M`, and `run M: …` for every run, listing every field the program writes.

#[path = "../../tests/filetest/mod.rs"]
mod filetest;

use filetest::{Case, Output};
use poxel_compiler::{codegen, ir, Session};
use poxel_vm::{Packet, TestHost, TestLight, Vm};
use std::path::PathBuf;

fn nums(s: &str) -> Result<Vec<f32>, String> {
    s.split(',')
        .map(|x| {
            x.trim()
                .parse::<f32>()
                .map_err(|_| format!("`{x}` is not a number"))
        })
        .collect()
}

fn produce(case: &Case) -> Result<Output, String> {
    case.check_keys(&["material", "run"])?;
    let name = &case.name;
    let mut s = Session::new();
    s.add_source(&format!("{name}.pxl"), &case.source)
        .map_err(|d| d.to_string())?;
    let mut materials: Vec<String> = case.all("material").map(str::to_string).collect();
    if materials.is_empty() {
        materials = s
            .user_files()
            .flat_map(|(_, items)| items.iter())
            .filter_map(|i| match i {
                poxel_compiler::ast::Item::Material { name, .. } => Some(name.name.clone()),
                _ => None,
            })
            .collect();
    }
    let mut out = Output::default();
    for m in materials {
        let f = s.lower(&m, &[]).map_err(|d| format!("{m}: {d}"))?;
        // The printed IR parses back to the same function.
        let text = f.to_string();
        let back = ir::parse(&text).map_err(|e| format!("{m}: {e}\n{text}"))?;
        if back != f {
            return Err(format!("{m}: the IR does not round-trip\n{text}"));
        }
        out.section(&format!("ir {m}"));
        out.lines(&text);
        let p = codegen(&f);
        out.section(&format!("bytecode {m}"));
        out.lines(&p.to_string());
        let vp = poxel_vm::verify(p).map_err(|e| format!("{m}: {e}"))?;
        for run in case.all("run") {
            let mut host = TestHost::default();
            let mut packet = Packet::new(&vp, 8).unwrap();
            for kv in run.split_whitespace() {
                let (k, v) = kv
                    .split_once('=')
                    .ok_or(format!("`{kv}`: expected FIELD=values"))?;
                match k {
                    "light" => {
                        let (p, i) = v
                            .split_once(':')
                            .ok_or(format!("`{kv}`: expected light=pos:intensity"))?;
                        let (p, i) = (nums(p)?, nums(i)?);
                        host.lights.push(TestLight {
                            position: [p[0], p[1], p[2]],
                            intensity: [i[0], i[1], i[2]],
                        });
                    }
                    "occluder" => host.occluder_y = Some(nums(v)?[0]),
                    _ => {
                        if let Some(slot) = vp.program().field(k) {
                            let values = nums(v)?;
                            for lane in 0..8 {
                                packet.set(slot, lane, &values);
                            }
                        }
                    }
                }
            }
            Vm::new().run(&vp, &mut packet, &mut host);
            out.section(&format!("run {m}: {run}"));
            let mut written = String::new();
            for slot in vp.program().fields.iter().filter(|f| f.written) {
                let v = packet.get(slot, 0);
                let v: Vec<String> = v[..slot.ty.components()]
                    .iter()
                    .map(|x| format!("{x:?}"))
                    .collect();
                written.push_str(&format!("{} = {}\n", slot.name, v.join(", ")));
            }
            out.lines(&written);
        }
    }
    Ok(out)
}

#[test]
fn expected_output_cases() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/compiler");
    filetest::run(&dir, 8, produce);
}
