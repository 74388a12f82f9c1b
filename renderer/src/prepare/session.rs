//! [`SceneSession`]: one compiler session per scene — std, the scene's shader files and one
//! material per scene material — and every way the scene's materials are compiled through
//! it: each on its own, all of them (generic programs shared by the materials of one shader
//! graph), or split on a parameter for re-shading.

use super::compile::{
    compile_lowered, compile_material, generate, material_error, CompileError, CompileOptions,
    Specialize,
};
use crate::error::SceneError;
use crate::film::{Aov, AovSet};
use crate::scene::{source, MaterialSource, MaterialSpec, Scene};
use crate::texture;
use poxel_compiler::ir::Function;
use poxel_compiler::{Diagnostics, Session, Value};
use poxel_optimizer::{Facts, Level, Options, SplitError};
use poxel_vm::{Services, VerifiedProgram};
use std::path::PathBuf;

/// The compiler session of a scene: std, the scene's shader files, and one material per scene
/// material that is not simply the name of a material of those files (its `shader` string
/// parsed as exactly one shader expression, diagnostics pointing into the scene file; an MTL
/// material as std-shader source). Every light loop visits every light of the scene.
pub struct SceneSession {
    session: Session,
    /// The name to compile for each scene material.
    names: Vec<String>,
    /// The scene's light count.
    light_count: u32,
    /// The scene's AOVs (the fields they read back are outputs too).
    aovs: AovSet,
}

impl SceneSession {
    /// The session for `scene`; a shader file or shader string with errors is an error naming
    /// it.
    pub fn new(scene: &Scene) -> Result<SceneSession, SceneError> {
        let mut session = Session::new();
        // `scene::load` refuses more lights than a loop may run.
        let light_count = u32::try_from(scene.lights.len()).unwrap_or(u32::MAX);
        session.set_light_loop_bound(light_count);
        for f in &scene.shader_files {
            session.add_file(f).map_err(|d| SceneError::Material {
                material: format!("(shader file {})", f.display()),
                message: d.to_string(),
            })?;
        }
        for d in &scene.materialx {
            session
                .add_graph(&d.path.display().to_string(), &d.imported.graph)
                .map_err(|diag| SceneError::Material {
                    material: format!("(MaterialX document {})", d.path.display()),
                    message: diag.to_string(),
                })?;
        }
        let scene_file = session.add_context_file(&scene.path.display().to_string(), &scene.text);
        let mut names = Vec::with_capacity(scene.materials.len());
        for spec in &scene.materials {
            if let MaterialSource::MaterialX { material, .. } = &spec.source {
                names.push(material.clone());
                continue;
            }
            if let MaterialSource::Expr(e) = &spec.source {
                if session.has_material(e.trim()) {
                    names.push(e.trim().to_string());
                    continue;
                }
            }
            let (text, origin) = source::shader_source(scene, scene_file, spec);
            // A name no source can define (not an identifier), so it never clashes.
            let name = format!("scene:{}", spec.name);
            session
                .add_material_expr(&name, &text, origin)
                .map_err(|d| SceneError::Material {
                    material: spec.name.clone(),
                    message: d.to_string(),
                })?;
            names.push(name);
        }
        Ok(SceneSession {
            session,
            names,
            light_count,
            aovs: scene.settings.aovs,
        })
    }

    /// The compiler session.
    pub fn session(&self) -> &Session {
        &self.session
    }

    /// The compiler's warnings about the scene's shader files (a user shader, field or
    /// material shadowing a std one), one string each: rendered as `poxel compile` renders
    /// them, without colour and without the leading `Warning: ` (a scene warning is shown
    /// after `warning: `). [`Compiled`](super::Compiled) adds them to the scene's warnings.
    pub fn warnings(&self) -> Vec<String> {
        let all = self.session.warnings();
        all.items
            .iter()
            .map(|d| {
                let text = Diagnostics::new(vec![d.clone()], all.sources()).render(false);
                let text = text.trim_end();
                text.strip_prefix("Warning: ").unwrap_or(text).to_string()
            })
            .collect()
    }

    /// The name in [`SceneSession::session`] of scene material `material`.
    pub fn material_name(&self, material: usize) -> &str {
        &self.names[material]
    }

    /// What the optimizer may assume of every program of the scene: the light count, every
    /// service, that only `C` and `opacity` are read back (and `kd`, `N` for the albedo and
    /// normal AOVs), and whether `visible` is worth a test before asking
    /// (`costly_visibility`; `PacketHost::visible` traces a ray per lane).
    pub fn facts(&self, costly_visibility: bool) -> Facts {
        let mut outputs = vec!["C".to_string(), "opacity".to_string()];
        if self.aovs.contains(Aov::Albedo) {
            outputs.push("kd".into());
        }
        if self.aovs.contains(Aov::Normal) {
            outputs.push("N".into());
        }
        Facts {
            light_count: Some(self.light_count),
            services: Some(Services(
                Services::ALL.iter().fold(0, |acc, (s, _)| acc | s.0),
            )),
            outputs: Some(outputs),
            costly_visibility,
        }
    }

    /// The optimizer's options for `options`: the scene's facts if asked for, and
    /// `specialize_params` in the pipeline only if `specialized`.
    fn optimizer_options(&self, options: &CompileOptions, specialized: bool) -> Options {
        let facts = if options.scene_facts {
            self.facts(true)
        } else {
            Facts::default()
        };
        let mut optimizer = Options {
            facts,
            ..options.optimizer.clone()
        };
        if !specialized {
            optimizer.disable.push("specialize_params".into());
        }
        optimizer
    }

    /// Compiles scene material `material`, specified by `spec` (the scene's, or a changed
    /// copy of it), with `options`: specialized on its parameter values with
    /// [`Specialize::All`], else its generic program with its values as the program's own.
    pub fn compile(
        &self,
        material: usize,
        spec: &MaterialSpec,
        options: &CompileOptions,
    ) -> Result<VerifiedProgram, SceneError> {
        self.compile_with(
            material,
            spec,
            options,
            options.specialize == Specialize::All,
        )
    }

    /// Compiles scene material `material` specialized on its parameter values, whatever
    /// `options.specialize` says (what [`Specialize::Hot`] does for a hot material).
    pub fn specialize(
        &self,
        material: usize,
        spec: &MaterialSpec,
        options: &CompileOptions,
    ) -> Result<VerifiedProgram, SceneError> {
        self.compile_with(material, spec, options, true)
    }

    fn compile_with(
        &self,
        material: usize,
        spec: &MaterialSpec,
        options: &CompileOptions,
        specialized: bool,
    ) -> Result<VerifiedProgram, SceneError> {
        compile_material(
            &self.session,
            self.material_name(material),
            &spec.overrides,
            &self.optimizer_options(options, specialized),
        )
        .map(|c| c.program)
        .map_err(|e| material_error(&spec.name, e))
    }

    /// Compiles every material of `scene`, in order, on rayon's threads (the programs, and
    /// the error reported — the first material's that fails — do not depend on them). With
    /// [`Specialize::All`] each on its own; else the materials are lowered ([`LOWER_CHUNK`] at
    /// a time side by side), grouped by shader graph (equal generic IR but for the parameter
    /// values), and each graph is optimized and generated once, its program given to each of
    /// its materials with that material's parameter values.
    pub fn compile_all(
        &self,
        scene: &Scene,
        options: &CompileOptions,
    ) -> Result<Vec<VerifiedProgram>, SceneError> {
        use rayon::prelude::*;
        if options.specialize == Specialize::All {
            let programs: Vec<_> = (scene.materials.par_iter().enumerate())
                .map(|(i, spec)| self.compile(i, spec, options))
                .collect();
            return programs.into_iter().collect();
        }
        let optimizer = self.optimizer_options(options, false);
        let mut graphs: std::collections::HashMap<String, VerifiedProgram> = Default::default();
        let mut programs = Vec::with_capacity(scene.materials.len());
        // Lowered a chunk at a time, side by side: the lowered IR of a chunk is all that is
        // held beside the programs, however many materials the scene has.
        for (c, chunk) in scene.materials.chunks(LOWER_CHUNK).enumerate() {
            let lowered: Vec<_> = (chunk.par_iter().enumerate())
                .map(|(j, spec)| {
                    let name = self.material_name(c * LOWER_CHUNK + j);
                    let (f, stats) = (self.session)
                        .lower_with_stats(name, &spec.overrides)
                        .map_err(|d| material_error(&spec.name, CompileError::Source(d)))?;
                    let key = graph_key(&f);
                    Ok::<_, SceneError>((f, stats, key))
                })
                .collect();
            for (spec, lowered) in chunk.iter().zip(lowered) {
                let failed = |e| material_error(&spec.name, e);
                let (f, stats, key) = lowered?;
                let generic = match graphs.get(&key) {
                    Some(p) => p,
                    None => {
                        let c = compile_lowered(f.clone(), &stats, &optimizer).map_err(failed)?;
                        graphs.entry(key).or_insert(c.program)
                    }
                };
                let values = f.params.iter().map(|p| (p.name.as_str(), &p.value[..]));
                let program =
                    generic
                        .with_param_values(values)
                        .map_err(|e| SceneError::Material {
                            material: spec.name.clone(),
                            message: format!("parameter block (a compiler bug): {e}"),
                        })?;
                programs.push(program);
            }
        }
        Ok(programs)
    }

    /// Splits scene material `material` (`spec`) on its parameter `param` for the `values`
    /// given (the re-shading of `--vary`): optimized at `-O2` at least, with the scene's facts
    /// but for narrowed shadow rays, which would depend on the parameter (through the value
    /// the lit branch stores) and move every ray into the per-frame part. A plain number
    /// given for a colour or vector parameter means a grey or uniform vector: when the values
    /// as given do not lower, they are tried as such.
    pub fn split(
        &self,
        material: usize,
        spec: &MaterialSpec,
        param: &str,
        values: &[Value],
        options: &CompileOptions,
    ) -> Result<SplitMaterial, SceneError> {
        let optimizer = Options {
            facts: self.facts(false),
            level: options.optimizer.level.max(Level::O2),
            ..options.optimizer.clone()
        };
        let split = |values: &[Value]| {
            poxel_optimizer::split_on_param(
                &self.session,
                self.material_name(material),
                &spec.overrides,
                param,
                values,
                &optimizer,
            )
        };
        let split = match split(values) {
            Err(SplitError::Lower(as_given)) => match uniform_vectors(values) {
                Some(wide) => match split(&wide) {
                    Err(SplitError::Lower(_)) => Err(SplitError::Lower(as_given)),
                    r => r.map(|s| (s, wide)),
                },
                None => Err(SplitError::Lower(as_given)),
            },
            r => r.map(|s| (s, values.to_vec())),
        };
        let (split, values) = split.map_err(|e| SceneError::Material {
            material: spec.name.clone(),
            message: match e {
                SplitError::NoField(_) => format!(
                    "cannot vary `{param}`: it is not a parameter of a top-level shader of \
                     this material, or it has no effect on the program"
                ),
                e => format!("cannot vary `{param}`: {e}"),
            },
        })?;
        let part = |f: &Function, part: &str| {
            generate(f).map_err(|source| SceneError::Unverified {
                material: format!("{} (the {part} part of its split)", spec.name),
                source,
            })
        };
        Ok(SplitMaterial {
            invariant: part(&split.invariant, "invariant")?,
            variant: part(&split.variant, "variant")?,
            cache_fields: split.cache_fields,
            varying_field: split.varying_field,
            values,
        })
    }

    /// What compiling `programs` read: the shader files with their imports, and the textures
    /// the programs name ([`texture::resolve`]).
    pub(super) fn files_read(&self, scene: &Scene, programs: &[VerifiedProgram]) -> Vec<PathBuf> {
        let textures = programs
            .iter()
            .flat_map(|p| p.program().textures.iter())
            .map(|name| texture::resolve(&scene.dir, name).0);
        self.session
            .files_read()
            .into_iter()
            .chain(textures)
            .collect()
    }
}

/// How many materials [`SceneSession::compile_all`] lowers side by side before grouping them.
pub const LOWER_CHUNK: usize = 64;

/// What makes two lowered materials one shader graph: their IR with the parameter values and
/// the function's name left out, and without the unused definitions (lowering leaves the
/// constant each parameter's value came from), as text.
fn graph_key(f: &Function) -> String {
    let dead_code = Options {
        passes: Some(vec!["eliminate_dead_code".into()]),
        ..Options::default()
    };
    let (mut g, _) = poxel_optimizer::optimize(f.clone(), &dead_code);
    g.name.clear();
    for p in &mut g.params {
        p.value.iter_mut().for_each(|x| *x = 0.0);
    }
    g.to_string()
}

/// `values` as three-component vectors, if every one is a plain number.
fn uniform_vectors(values: &[Value]) -> Option<Vec<Value>> {
    values
        .iter()
        .map(|v| match v {
            Value::Float(x) => Some(Value::Vec3([*x; 3])),
            Value::Int(x) => Some(Value::Vec3([*x as f32; 3])),
            _ => None,
        })
        .collect()
}

/// A material split on one parameter for re-shading ([`SceneSession::split`]).
pub struct SplitMaterial {
    /// Run once per sample: everything that does not depend on the parameter, written to the
    /// cache fields.
    pub invariant: VerifiedProgram,
    /// Run per value: reads the parameter, the cache fields and the ordinary inputs, and
    /// writes the material's outputs.
    pub variant: VerifiedProgram,
    /// The fields the invariant part writes and the variant part reads.
    pub cache_fields: Vec<String>,
    /// The variant part's field holding the parameter.
    pub varying_field: String,
    /// The values the split was made for (plain numbers made vectors where the parameter is
    /// one).
    pub values: Vec<Value>,
}

#[cfg(test)]
mod tests {
    use crate::prepare::{CompileOptions, Compiled};
    use poxel_optimizer::Level;

    #[test]
    fn compiler_warnings_become_scene_warnings() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("mine.pxl"),
            "shader shadowed(lit: shader) = each_light(lit);\n",
        )
        .unwrap();
        let scene = crate::scene::load_str(
            &dir.path().join("scene.toml"),
            "shaders = [\"mine.pxl\"]\n[render]\nsize = [4, 4]\nspp = 1\n\
             [camera]\nposition = [0.0, 0.0, -3.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 60.0\n\
             [materials.m]\nshader = \"shadowed(lambert())\"\n\
             [[objects]]\ntype = \"quad\"\ncorner = [-2.0, -2.0, 0.0]\nedge_u = [4.0, 0.0, 0.0]\n\
             edge_v = [0.0, 4.0, 0.0]\nmaterial = \"m\"\n",
        )
        .unwrap();
        let loaded = scene.warnings.len();
        let compiled = Compiled::new(scene, CompileOptions::level(Level::O0)).unwrap();
        let warnings = &compiled.scene.warnings[loaded..];
        assert_eq!(warnings, compiled.session.warnings(), "{warnings:?}");
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(
            warnings[0]
                .starts_with("shader `shadowed` shadows the standard library's `shadowed` (")
                && warnings[0].contains("mine.pxl:1:8)")
                && warnings[0].contains("<std>/lighting.pxl"),
            "{}",
            warnings[0]
        );
    }
}
