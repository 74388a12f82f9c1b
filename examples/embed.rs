//! Embedding the poxel VM in another renderer.
//!
//! This "renderer" knows nothing of poxel's: it intersects one analytic sphere with
//! orthographic rays, has one point light of its own, and prints the image as characters.
//! It takes a Lambert shader written in bytecode with the VM's assembler
//! ([`Lambert`], verified; any bytecode works: a compiler's output or text parsed back), fills
//! a packet with its own samples — only the fields the program reads — runs the VM and reads
//! the colour back.
//!
//! Run with `cargo run --release --example embed`.

use poxel_vm::host::{LaneMask, Vec3Lanes, Vec3LanesMut};
use poxel_vm::testing::Lambert;
use poxel_vm::{Host, Packet, Vm};

/// The embedding renderer's lighting service: one point light, no shadows.
struct MyLights {
    position: [f32; 3],
    intensity: f32,
}

impl Host for MyLights {
    fn light_count(&mut self) -> u32 {
        1
    }

    fn light_sample(
        &mut self,
        active: LaneMask,
        _index: &[f32],
        p: Vec3Lanes,
        _n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        let [lx, ly, lz] = l;
        let [cr, cg, cb] = cl;
        for i in active {
            let d = [0, 1, 2].map(|c| self.position[c] - p[c][i]);
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            (lx[i], ly[i], lz[i]) = (d[0] / len, d[1] / len, d[2] / len);
            let e = self.intensity / (len * len);
            (cr[i], cg[i], cb[i]) = (e, e, e);
            dist[i] = len;
            // A point light: no sampled direction finds it.
            pdf[i] = f32::INFINITY;
        }
    }
}

fn main() {
    // `C = Σ lights kd · Cl · max(N·L, 0)`, up to 8 lights, written with the Assembler.
    let program = Lambert {
        max_lights: 8,
        kd: 0.8,
        shadowed: false,
    }
    .program();
    println!(
        "{} ops, services: {:?}",
        program.program().code.len(),
        program.program().services().names()
    );
    let fields = program.program();
    let (p, n, c) = (
        fields.field("P").unwrap().clone(),
        fields.field("N").unwrap().clone(),
        fields.field("C").unwrap().clone(),
    );
    assert!(p.read && n.read && c.written);

    let (width, height) = (64usize, 32usize);
    let mut host = MyLights {
        position: [3.0, 3.0, 3.0],
        intensity: 12.0,
    };
    let mut vm = Vm::new();
    let mut packet = Packet::new(&program, poxel_vm::DEFAULT_WIDTH).unwrap();
    let mut image = vec![0.0f32; width * height];

    // Our own samples: pixels whose ray hits the unit sphere, in packets of the VM's width.
    let hits: Vec<(usize, [f32; 3])> = (0..width * height)
        .filter_map(|pix| {
            let x = ((pix % width) as f32 + 0.5) / width as f32 * 2.4 - 1.2;
            let y = 1.2 - ((pix / width) as f32 + 0.5) / height as f32 * 2.4;
            let z2 = 1.0 - x * x - y * y;
            (z2 >= 0.0).then(|| (pix, [x, y, z2.sqrt()]))
        })
        .collect();
    for chunk in hits.chunks(packet.width()) {
        packet.set_len(chunk.len()).unwrap();
        for (lane, (_, point)) in chunk.iter().enumerate() {
            packet.set(&p, lane, point);
            packet.set(&n, lane, point); // the unit sphere's normal is its point
        }
        vm.run(&program, &mut packet, &mut host);
        for (lane, (pix, _)) in chunk.iter().enumerate() {
            image[*pix] = packet.get(&c, lane)[0];
        }
    }

    let ramp = b" .:-=+*#%@";
    for row in image.chunks(width) {
        let line: String = row
            .iter()
            .map(|&v| ramp[((v.clamp(0.0, 1.0) * 9.0).round() as usize).min(9)] as char)
            .collect();
        println!("{line}");
    }
}
