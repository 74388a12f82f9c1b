//! [`Material`]: a scene material compiled — its verified program, the registers of the fields
//! the renderer fills and reads back, its textures and what the estimates need to know of it.
//! (The scene's description of a material is [`crate::scene::MaterialSpec`]; its poxel source,
//! [`crate::scene::source`].)

use crate::budget::MemoryBudget;
use crate::error::SceneError;
use crate::scene::{MaterialFields, MaterialSpec};
use crate::texture::TextureSet;
use poxel_vm::{Reg, Services, VerifiedProgram};
use std::path::Path;

/// The registers of the built-in fields a program reads (and of `C`/`opacity`, which the
/// renderer reads back).
#[derive(Clone, Debug, Default)]
pub struct FieldRegs {
    pub(crate) p: Option<Reg>,
    pub(crate) n: Option<Reg>,
    pub(crate) ng: Option<Reg>,
    pub(crate) uv: Option<Reg>,
    pub(crate) dpdu: Option<Reg>,
    pub(crate) dpdv: Option<Reg>,
    pub(crate) i: Option<Reg>,
    pub(crate) eye: Option<Reg>,
    pub(crate) t: Option<Reg>,
    pub(crate) duvdx: Option<Reg>,
    pub(crate) duvdy: Option<Reg>,
    pub(crate) backface: Option<Reg>,
    pub(crate) ray_pdf: Option<Reg>,
    pub(crate) kd: Option<Reg>,
    pub(crate) ks: Option<Reg>,
    pub(crate) roughness: Option<Reg>,
    pub(crate) ior: Option<Reg>,
    pub(crate) opacity: Option<Reg>,
    pub(crate) emission: Option<Reg>,
    pub(crate) depth: Option<Reg>,
    /// `C`, if the program writes it.
    pub(crate) c_out: Option<Reg>,
    /// `opacity`, if the program writes it.
    pub(crate) opacity_out: Option<Reg>,
    /// `kd`, if the program writes it (the albedo AOV reads it back).
    pub(crate) kd_out: Option<Reg>,
    /// `N`, if the program writes it (the normal AOV reads it back).
    pub(crate) n_out: Option<Reg>,
}

impl FieldRegs {
    /// The read built-in fields of `program` (user fields start at zero, as the packet binds).
    pub fn of(program: &poxel_vm::Program) -> FieldRegs {
        let mut f = FieldRegs::default();
        for slot in &program.fields {
            let expect = poxel_vm::builtin_field(&slot.name).map(|b| b.ty);
            if expect.is_none() || expect != Some(slot.ty) {
                continue;
            }
            if slot.written {
                match slot.name.as_str() {
                    "C" => f.c_out = Some(slot.reg),
                    "opacity" => f.opacity_out = Some(slot.reg),
                    "kd" => f.kd_out = Some(slot.reg),
                    "N" => f.n_out = Some(slot.reg),
                    _ => {}
                }
            }
            if !slot.read {
                continue;
            }
            let r = Some(slot.reg);
            match slot.name.as_str() {
                "P" => f.p = r,
                "N" => f.n = r,
                "Ng" => f.ng = r,
                "uv" => f.uv = r,
                "dPdu" => f.dpdu = r,
                "dPdv" => f.dpdv = r,
                "I" => f.i = r,
                "eye" => f.eye = r,
                "t" => f.t = r,
                "duvdx" => f.duvdx = r,
                "duvdy" => f.duvdy = r,
                "backface" => f.backface = r,
                "ray_pdf" => f.ray_pdf = r,
                "kd" => f.kd = r,
                "ks" => f.ks = r,
                "roughness" => f.roughness = r,
                "ior" => f.ior = r,
                "opacity" => f.opacity = r,
                "emission" => f.emission = r,
                "depth" => f.depth = r,
                _ => {}
            }
        }
        f
    }

    pub(crate) fn needs_uv(&self) -> bool {
        self.uv.is_some() || self.needs_differentials()
    }
    pub(crate) fn needs_tangents(&self) -> bool {
        self.dpdu.is_some() || self.dpdv.is_some() || self.needs_differentials()
    }
    pub(crate) fn needs_differentials(&self) -> bool {
        self.duvdx.is_some() || self.duvdy.is_some()
    }
}

/// A material ready to shade: its verified program and what the renderer must provide.
pub struct Material {
    /// The scene's name for it.
    pub name: String,
    /// The program.
    pub program: VerifiedProgram,
    /// Initial values of the material fields.
    pub fields: MaterialFields,
    /// Field registers.
    pub regs: FieldRegs,
    /// Index into the renderer's [`TextureSet`] of each of the program's texture slots.
    pub textures: Vec<usize>,
    /// The host services the program calls.
    pub services: Services,
    /// The most `trace` calls one lane makes per run (the program's static bound).
    pub traces: u64,
    /// False when the material is opaque for certain: its initial opacity is at least 1 and
    /// every write of `opacity` copies a constant of at least 1 (as MTL materials with `d 1`
    /// compile to). Used by the frame-time estimate.
    pub may_be_transparent: bool,
    /// The material specialized on its parameter values, once a background compile has made
    /// it (`--specialize hot`): packets started after that run it instead.
    pub specialized: std::sync::OnceLock<Box<Material>>,
    /// Samples shaded so far (all threads).
    pub shaded: std::sync::atomic::AtomicU64,
    /// Nanoseconds its packets took so far (all threads), the host services they called
    /// included but not the other materials' packets a `trace` or a bounce shaded: what
    /// `--specialize hot` ranks materials by.
    pub shading_nanos: std::sync::atomic::AtomicU64,
}

impl Material {
    /// Prepares `program` for shading.
    pub fn new(
        name: impl Into<String>,
        program: VerifiedProgram,
        fields: MaterialFields,
        textures: Vec<usize>,
    ) -> Material {
        let regs = FieldRegs::of(program.program());
        let services = program.program().services();
        let traces = program.weighted_cost_bound(|op| {
            matches!(op, poxel_vm::Op::Trace { .. } | poxel_vm::Op::Bounce { .. }) as u64
        });
        let may_be_transparent = fields.opacity < 1.0 || writes_opacity_below_one(&program);
        Material {
            name: name.into(),
            program,
            fields,
            regs,
            textures,
            services,
            traces,
            may_be_transparent,
            specialized: std::sync::OnceLock::new(),
            shaded: std::sync::atomic::AtomicU64::new(0),
            shading_nanos: std::sync::atomic::AtomicU64::new(0),
        }
    }

    /// Material `spec` running `program`, with the textures it names in `textures` (loaded the
    /// first time, relative to `scene_dir`, within `memory`).
    pub fn load(
        spec: &MaterialSpec,
        program: VerifiedProgram,
        textures: &mut TextureSet,
        scene_dir: &Path,
        memory: &mut MemoryBudget,
    ) -> Result<Material, SceneError> {
        let slots = (program.program().textures.iter())
            .map(|name| textures.slot(scene_dir, name, memory))
            .collect::<Result<_, _>>()?;
        Ok(Material::new(
            spec.name.clone(),
            program,
            spec.fields.clone(),
            slots,
        ))
    }

    /// What shades the next packet: the specialized material once there is one, else this.
    pub fn current(&self) -> &Material {
        self.specialized.get().map_or(self, |m| m)
    }
}

/// True unless every op that writes the program's `opacity` field copies a constant of at
/// least 1 into it.
fn writes_opacity_below_one(program: &VerifiedProgram) -> bool {
    let p = program.program();
    let Some(opacity) = p.field("opacity").filter(|f| f.written) else {
        return false;
    };
    let at_least_one = |r: Reg| p.consts.iter().any(|&(c, v)| c == r && v >= 1.0);
    p.code.iter().any(|op| {
        let mut writes = false;
        op.for_each_reg(|r, n, kind| {
            writes |= kind.is_def() && (r.0..r.0 + n as u16).contains(&opacity.reg.0);
        });
        writes && !matches!(*op, poxel_vm::Op::Mov { a, .. } if at_least_one(a))
    })
}
