//! `poxel bake`: one output of a MaterialX document evaluated over texture space, as
//! MaterialX's texture baker does. Pixel `(x, y)`, row 0 at the top, is the sample at texture
//! coordinates `u = (x + 0.5)/W`, `v = 1 − (y + 0.5)/H` on a unit quad: position (2u − 1,
//! 2v − 1, 0), normal (0, 0, 1), tangent (1, 0, 0), bitangent (0, 1, 0), seen head-on; a
//! texture lookup's footprint is one pixel. A `color4` or `vector4` output has its fourth
//! component beside the pixels ([`Baked::alpha`]).

use crate::budget::Limits;
use crate::error::SceneError;
use crate::film::MAX_IMAGE_SIDE;
use crate::prepare::{compile_material, CompileError};
use crate::texture::{Texture, TextureSet};
use poxel_compiler::Session;
use poxel_optimizer::Options;
use poxel_vm::host::LaneMask;
use poxel_vm::{Host, Packet, Vm};
use std::path::Path;

/// Lanes per packet of baked pixels.
const LANES: usize = 64;

/// A baked output: its pixels row by row (top first), as linear RGB, and what the import
/// warned about.
#[derive(Clone, Debug)]
pub struct Baked {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The pixels, row by row from the top.
    pub pixels: Vec<[f32; 3]>,
    /// The fourth component of each pixel of a `color4` or `vector4` output (its alpha),
    /// in the pixels' order; `None` for an output of fewer components.
    pub alpha: Option<Vec<f32>>,
    /// The importer's warnings (inputs accepted but ignored), each once.
    pub warnings: Vec<String>,
    /// Every file read (the document, its includes, the textures).
    pub inputs: Vec<std::path::PathBuf>,
}

/// Bakes output `node` (`NODEGRAPH/OUTPUT`, a top-level output or node) of the document at
/// `path` at `width × height`, compiled with `options`, within `limits`.
pub fn bake(
    path: &Path,
    node: &str,
    (width, height): (u32, u32),
    options: &Options,
    mut limits: Limits,
) -> Result<Baked, SceneError> {
    let bad = |m: String| SceneError::invalid(path, "--size", m);
    if width == 0 || height == 0 || width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
        return Err(bad(format!(
            "{width}x{height}: each side must be from 1 to {MAX_IMAGE_SIDE}"
        )));
    }
    let pixels = u64::from(width) * u64::from(height);
    limits.memory.check(
        path,
        &format!("a baked image of {pixels} pixels"),
        pixels.saturating_mul(16),
    )?;
    let doc = poxel_materialx::Document::load(path)?;
    let baked = poxel_materialx::bake_graph(&doc, node)?;
    let mut session = Session::new();
    session
        .add_graph(&path.display().to_string(), &baked.graph)
        .map_err(|d| SceneError::Material {
            material: node.to_string(),
            message: d.to_string(),
        })?;
    let compiled =
        compile_material(&session, &baked.shader, &[], options).map_err(|e| match e {
            CompileError::Source(d) => SceneError::Material {
                material: node.to_string(),
                message: d.to_string(),
            },
            CompileError::Unverified(source) => SceneError::Unverified {
                material: node.to_string(),
                source,
            },
        })?;
    let program = &compiled.program;
    let dir = path.parent().unwrap_or(Path::new(""));
    let mut set = TextureSet::default();
    let mut inputs = doc.files().to_vec();
    let mut slots = Vec::new();
    for name in &program.program().textures {
        slots.push(set.slot(dir, name, &mut limits.memory)?);
        inputs.push(crate::texture::resolve(dir, name).0);
    }
    let textures: Vec<&Texture> = slots
        .iter()
        .map(|&s| set.get(s).expect("a loaded slot"))
        .collect();
    let mut host = BakeHost { textures };
    let mut packet = Packet::new(program, LANES).map_err(|e| bad(e.to_string()))?;
    let mut vm = Vm::new();
    let fields = program.program().fields.clone();
    let colour = fields.iter().find(|f| f.name == "C").cloned();
    let four = baked.ty.first_three().is_some();
    // The bake's shader writes a four-component output's fourth component to `opacity`.
    let opacity = fields.iter().find(|f| four && f.name == "opacity").cloned();
    let (w, h) = (width as usize, height as usize);
    let mut out = vec![[0.0f32; 3]; w * h];
    let mut alpha = four.then(|| vec![0.0f32; w * h]);
    let (du, dv) = (1.0 / width as f32, 1.0 / height as f32);
    for start in (0..w * h).step_by(LANES) {
        let n = LANES.min(w * h - start);
        packet.bind(program);
        packet.set_len(n).map_err(|e| bad(e.to_string()))?;
        for lane in 0..n {
            let (x, y) = ((start + lane) % w, (start + lane) / w);
            let u = (x as f32 + 0.5) / width as f32;
            let v = 1.0 - (y as f32 + 0.5) / height as f32;
            for f in &fields {
                if let Some(value) = field_value(&f.name, u, v, du, dv) {
                    packet.set(f, lane, &value);
                }
            }
        }
        vm.run(program, &mut packet, &mut host);
        if let Some(c) = &colour {
            for lane in 0..n {
                out[start + lane] = packet.get(c, lane);
            }
        }
        if let (Some(o), Some(alpha)) = (&opacity, &mut alpha) {
            for lane in 0..n {
                alpha[start + lane] = packet.get(o, lane)[0];
            }
        }
    }
    Ok(Baked {
        width,
        height,
        pixels: out,
        alpha,
        warnings: baked.warnings,
        inputs,
    })
}

/// The value of built-in field `name` at texture coordinates `(u, v)` of the baked quad,
/// for the fields the bake defines.
fn field_value(name: &str, u: f32, v: f32, du: f32, dv: f32) -> Option<Vec<f32>> {
    Some(match name {
        "uv" => vec![u, v],
        "P" => vec![2.0 * u - 1.0, 2.0 * v - 1.0, 0.0],
        "N" | "Ng" | "I" => vec![0.0, 0.0, 1.0],
        "dPdu" => vec![2.0, 0.0, 0.0],
        "dPdv" => vec![0.0, 2.0, 0.0],
        "eye" => vec![2.0 * u - 1.0, 2.0 * v - 1.0, 1.0],
        "t" => vec![1.0],
        "duvdx" => vec![du, 0.0],
        "duvdy" => vec![0.0, -dv],
        _ => return None,
    })
}

/// The services of a bake: texture lookups only (a baked output lights nothing).
struct BakeHost<'t> {
    textures: Vec<&'t Texture>,
}

impl Host for BakeHost<'_> {
    fn texture(
        &mut self,
        tex: u32,
        active: LaneMask,
        uv: [&[f32]; 2],
        width: &[f32],
        out: [&mut [f32]; 4],
    ) {
        let texture = self.textures.get(tex as usize).copied();
        let lanes = out[0].len();
        crate::texture::sample_lanes(texture, active, lanes, uv, width, out);
    }
}
