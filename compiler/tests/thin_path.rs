//! End to end: source → IR → bytecode → verify → run on the VM, against hand-computed values.

use poxel_compiler::{codegen, Session};
use poxel_vm::{Packet, TestHost, TestLight, Vm};

fn run(src: &str, material: &str, setup: &[(&str, &[f32])], host: &mut TestHost) -> Packet {
    let mut s = Session::new();
    s.add_source("test.pxl", src)
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    let f = s
        .lower(material, &[])
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    let p = codegen(&f);
    let vp = poxel_vm::verify(p).unwrap_or_else(|e| panic!("{e}\n{f}"));
    let mut packet = Packet::new(&vp, 8).unwrap();
    for (name, v) in setup {
        if let Some(slot) = vp.program().field(name) {
            for lane in 0..8 {
                packet.set(slot, lane, v);
            }
        }
    }
    Vm::new().run(&vp, &mut packet, host);
    let slot = vp.program().field("C").expect("C written").clone();
    let _ = slot;
    packet
}

#[test]
fn shadowed_lambert_matches_hand_computed_value() {
    let src = "material m = shadowed(lambert());";
    let mut host = TestHost {
        lights: vec![TestLight {
            position: [0.0, 2.0, 0.0],
            intensity: [4.0, 8.0, 12.0],
        }],
        ..TestHost::default()
    };
    let mut s = Session::new();
    s.add_source("test.pxl", src).unwrap();
    let f = s.lower("m", &[]).unwrap();
    let vp = poxel_vm::verify(codegen(&f)).unwrap();
    let prog = vp.program();
    let mut packet = Packet::new(&vp, 8).unwrap();
    let set = |p: &mut Packet, name: &str, v: &[f32]| {
        if let Some(slot) = prog.field(name) {
            for lane in 0..8 {
                p.set(slot, lane, v);
            }
        }
    };
    set(&mut packet, "P", &[0.0, 0.0, 0.0]);
    set(&mut packet, "N", &[0.0, 1.0, 0.0]);
    set(&mut packet, "kd", &[0.5, 0.5, 0.5]);
    set(&mut packet, "C", &[0.0, 0.0, 0.0]);
    Vm::new().run(&vp, &mut packet, &mut host);
    let c = packet.get(prog.field("C").unwrap(), 0);
    // Light 2 above: Cl = I / 4, cos = 1, C = kd / π * Cl.
    let want = [
        0.5 / std::f32::consts::PI * 1.0,
        0.5 / std::f32::consts::PI * 2.0,
        0.5 / std::f32::consts::PI * 3.0,
    ];
    for k in 0..3 {
        assert!((c[k] - want[k]).abs() < 1e-6, "{c:?} vs {want:?}\n{f}");
    }
    // A plane between the point and the light blocks it.
    host.occluder_y = Some(1.0);
    let mut packet = Packet::new(&vp, 8).unwrap();
    set(&mut packet, "N", &[0.0, 1.0, 0.0]);
    set(&mut packet, "kd", &[0.5, 0.5, 0.5]);
    Vm::new().run(&vp, &mut packet, &mut host);
    assert_eq!(packet.get(prog.field("C").unwrap(), 0), [0.0; 3]);
    let _ = run;
}
