//! What the renderer's tests share: programs assembled by hand from VM ops (so renderer tests
//! need not depend on the compiler), scene snippets and loaders, preparation at a level, small
//! render options, scratch directories and FIFOs, and the bits of an image.
#![allow(dead_code)]

use poxel_optimizer::Level;
use poxel_renderer::film::Film;
use poxel_renderer::prepare::{CompileOptions, Prepared};
use poxel_renderer::scene;
use poxel_renderer::{RenderOptions, Renderer, Scene, SceneError};
use poxel_vm::asm::{Assembler, LightLoop};
use poxel_vm::{verify, FieldType, Op, Reg, RegType, Shape, VerifiedProgram};
use std::path::{Path, PathBuf};

/// A camera on the −z axis looking at the origin, for scenes whose image does not matter.
pub const CAMERA: &str = "[camera]\nposition = [0.0, 0.0, -4.0]\nlook_at = [0.0, 0.0, 0.0]\n";

/// `C = emission; each light: [if visible] C += kd/π · Cl · max(dot(N, L), 0)`.
pub fn lambert(shadowed: bool) -> VerifiedProgram {
    let mut a = Assembler::new();
    let pos = a.field("P", FieldType::Vec3);
    let nrm = a.field("N", FieldType::Vec3);
    let kd = a.field("kd", FieldType::Color);
    let emission = a.field("emission", FieldType::Color);
    let c = a.field("C", FieldType::Color);
    let l = a.field("L", FieldType::Vec3);
    let cl = a.field("Cl", FieldType::Color);
    let dist = a.field("Ldist", FieldType::Float);
    let i = a.field("light", FieldType::Int);
    let vis = a.regs(1, RegType::Mask);
    let cos = a.temp();
    let tmp = a.regs(3, RegType::Float);
    let zero = a.constant(0.0);
    let inv_pi = a.constant(std::f32::consts::FRAC_1_PI);
    let s3 = Shape::VEC3;
    a.push(Op::Mov {
        s: s3,
        d: c,
        a: emission,
    });
    let regs = LightLoop {
        index: i,
        p: pos,
        n: nrm,
        l,
        cl,
        dist,
    };
    a.begin_light_loop(64, regs);
    if shadowed {
        a.push(Op::Visible {
            d: vis,
            p: pos,
            l,
            dist,
        });
        a.begin_if(vis);
    }
    a.push(Op::Dot {
        s: s3,
        d: cos,
        a: nrm,
        b: l,
    });
    a.push(Op::Max {
        s: Shape::SCALAR,
        d: cos,
        a: cos,
        b: zero,
    });
    a.push(Op::Mul {
        s: Shape::SCALAR,
        d: cos,
        a: cos,
        b: inv_pi,
    });
    a.push(Op::Mul {
        s: s3.with_broadcast(1),
        d: tmp,
        a: cl,
        b: cos,
    });
    a.push(Op::Mad {
        s: s3,
        d: c,
        a: tmp,
        b: kd,
        c,
    });
    if shadowed {
        a.end_if();
    }
    a.end_loop();
    verify(a.finish()).unwrap()
}

/// `C = trace(P, reflect(-I, N))`: a perfect mirror.
pub fn mirror() -> VerifiedProgram {
    let mut a = Assembler::new();
    let pos = a.field("P", FieldType::Vec3);
    let nrm = a.field("N", FieldType::Vec3);
    let eye_dir = a.field("I", FieldType::Vec3);
    let c = a.field("C", FieldType::Color);
    let inc = a.regs(3, RegType::Float);
    let r = a.regs(3, RegType::Float);
    a.push(Op::Neg {
        s: Shape::VEC3,
        d: inc,
        a: eye_dir,
    });
    a.push(Op::Reflect {
        s: Shape::VEC3,
        d: r,
        i: inc,
        n: nrm,
    });
    a.push(Op::Trace {
        d: c,
        o: pos,
        dir: r,
    });
    verify(a.finish()).unwrap()
}

/// `C = 0 / 0` for lanes with `uv.x > 0.5`, else 1: a shader with a bug.
pub fn half_nan() -> VerifiedProgram {
    let mut a = Assembler::new();
    let uv = a.field("uv", FieldType::Vec2);
    let c = a.field("C", FieldType::Color);
    let m = a.regs(1, RegType::Mask);
    let zero = a.constant(0.0);
    let half = a.constant(0.5);
    let one = a.constant(1.0);
    a.push(Op::Mov {
        s: Shape::VEC3.with_broadcast(0),
        d: c,
        a: one,
    });
    a.push(Op::Gt {
        d: m,
        a: uv,
        b: half,
    });
    a.begin_if(m);
    a.push(Op::Div {
        s: Shape::VEC3.with_broadcast(0).with_broadcast(1),
        d: c,
        a: zero,
        b: zero,
    });
    a.end_if();
    verify(a.finish()).unwrap()
}

/// `C = texture(name, uv).rgb` with the footprint `max(|duvdx|, |duvdy|)`.
pub fn textured(name: &str) -> VerifiedProgram {
    let mut a = Assembler::new();
    let uv = a.field("uv", FieldType::Vec2);
    let dx = a.field("duvdx", FieldType::Vec2);
    let dy = a.field("duvdy", FieldType::Vec2);
    let c = a.field("C", FieldType::Color);
    let w = a.temp();
    let w2 = a.temp();
    let rgba = a.regs(4, RegType::Float);
    let t = a.texture(name);
    a.push(Op::Length {
        s: Shape::new(2),
        d: w,
        a: dx,
    });
    a.push(Op::Length {
        s: Shape::new(2),
        d: w2,
        a: dy,
    });
    a.push(Op::Max {
        s: Shape::SCALAR,
        d: w,
        a: w,
        b: w2,
    });
    a.push(Op::Texture {
        d: rgba,
        tex: t,
        uv,
        width: w,
    });
    a.push(Op::Mov {
        s: Shape::VEC3,
        d: c,
        a: rgba,
    });
    verify(a.finish()).unwrap()
}

/// Reads `name` (which must exist and be valid) into a scene.
pub fn load(text: &str, name: &str) -> Scene {
    scene::load_str(Path::new(name), text).unwrap_or_else(|e| panic!("{e}"))
}

/// The error loading the scene `text` (as `bad.toml`) gives.
pub fn load_err(text: &str) -> SceneError {
    match scene::load_str(Path::new("bad.toml"), text) {
        Ok(_) => panic!("the scene loaded:\n{text}"),
        Err(e) => e,
    }
}

/// The example scene `name` (`cornell_box.toml`).
pub fn example(name: &str) -> Scene {
    scene::load(&examples_dir().join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// `scene` compiled at `level` and prepared for rendering.
pub fn prepare(scene: Scene, level: Level) -> Renderer {
    Prepared::new(scene, CompileOptions::level(level))
        .unwrap_or_else(|e| panic!("{e}"))
        .renderer
}

/// The error preparing `scene` at `level` gives.
pub fn prepare_err(scene: Scene, level: Level) -> SceneError {
    match Prepared::new(scene, CompileOptions::level(level)) {
        Ok(_) => panic!("the scene prepared"),
        Err(e) => e,
    }
}

/// Render options for an image of `size` at `spp` samples per pixel, all else the default.
pub fn small(size: (u32, u32), spp: u32) -> RenderOptions {
    RenderOptions {
        size: Some(size),
        spp: Some(spp),
        ..RenderOptions::default()
    }
}

/// The bits of every pixel component, for comparisons that must be exact.
pub fn bits(film: &Film) -> Vec<u32> {
    film.pixels.iter().flatten().map(|c| c.to_bits()).collect()
}

/// A fresh scratch directory, removed when dropped.
pub fn scratch() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// Makes a FIFO at `path`.
pub fn mkfifo(path: &Path) {
    let ok = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "mkfifo {} failed", path.display());
}

/// The workspace's examples directory.
pub fn examples_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes")
}

/// A renderer running `program` for every material of `scene`.
pub fn renderer_with(scene: Scene, program: impl Fn(usize) -> VerifiedProgram) -> Renderer {
    let programs = (0..scene.materials.len()).map(program).collect();
    Renderer::from_programs(scene, programs).unwrap_or_else(|e| panic!("{e}"))
}

/// Register helper for tests that poke packets.
pub fn reg(r: u16) -> Reg {
    Reg(r)
}
