//! Shared harness: compile a material, fill fields, run it on the VM with a `TestHost`.
#![allow(dead_code)]

use poxel_compiler::{codegen, Session, Value};
use poxel_vm::{Packet, TestHost, TestLight, VerifiedProgram, Vm};

/// A compiled and run material.
pub struct Run {
    pub program: VerifiedProgram,
    pub packet: Packet,
    pub ir: String,
}

impl Run {
    /// Field `name` in lane 0 (panics if the program lacks it).
    pub fn get(&self, name: &str) -> [f32; 3] {
        let slot = self
            .program
            .program()
            .field(name)
            .unwrap_or_else(|| panic!("no field {name} in\n{}", self.ir));
        self.packet.get(slot, 0)
    }
}

/// Compiles `material` from `src` (std always loaded), sets `fields` in every lane, runs.
pub fn run(src: &str, material: &str, fields: &[(&str, &[f32])], host: &mut TestHost) -> Run {
    run_with(src, material, &[], fields, host)
}

/// [`run`] with parameter overrides.
pub fn run_with(
    src: &str,
    material: &str,
    overrides: &[(String, Value)],
    fields: &[(&str, &[f32])],
    host: &mut TestHost,
) -> Run {
    let mut s = Session::new();
    s.add_source("test.pxl", src)
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    let f = s
        .lower(material, overrides)
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    let ir = f.to_string();
    let program = poxel_vm::verify(codegen(&f))
        .unwrap_or_else(|e| panic!("verify: {e}\n{ir}\n{}", codegen(&f)));
    let mut packet = Packet::new(&program, 8).unwrap();
    for (name, v) in fields {
        if let Some(slot) = program.program().field(name) {
            for lane in 0..8 {
                packet.set(slot, lane, v);
            }
        }
    }
    Vm::new().run(&program, &mut packet, host);
    Run {
        program,
        packet,
        ir,
    }
}

/// A host with one point light.
pub fn one_light(position: [f32; 3], intensity: [f32; 3]) -> TestHost {
    TestHost {
        lights: vec![TestLight {
            position,
            intensity,
        }],
        ..TestHost::default()
    }
}

/// Asserts `a ≈ b` component-wise with relative/absolute tolerance `tol`.
#[track_caller]
pub fn close(a: [f32; 3], b: [f64; 3], tol: f64) {
    for k in 0..3 {
        let (x, y) = (a[k] as f64, b[k]);
        assert!(
            (x - y).abs() <= tol * y.abs().max(1.0),
            "component {k}: got {a:?}, want {b:?}"
        );
    }
}

pub fn norm(v: [f64; 3]) -> [f64; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / l, v[1] / l, v[2] / l]
}

pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub fn f(v: [f64; 3]) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}
