//! A compiled scene assembled into a [`Renderer`]: the textures the programs name (each file
//! once), the BVH, the light hierarchy and the radiosity solution if a program needs them,
//! each checked against the scene's memory budget by its owner before it is made.

use super::compile::CompileOptions;
use super::session::SceneSession;
use crate::error::SceneError;
use crate::geometry::Geometry;
use crate::lights::environment_radiance;
use crate::lights::tree::LightTree;
use crate::material::Material;
use crate::radiosity::{self, Solution, Stop};
use crate::renderer::{PrepareSeconds, Renderer};
use crate::scene::Scene;
use crate::texture::TextureSet;
use poxel_compiler::Value;
use poxel_vm::{Services, VerifiedProgram};
use std::path::Path;
use std::time::Instant;

/// A scene with every material compiled, nothing loaded yet for rendering.
pub struct Compiled {
    /// The scene; its [`Scene::inputs`] include what compiling read.
    pub scene: Scene,
    /// Its session.
    pub session: SceneSession,
    /// One program per material.
    pub programs: Vec<VerifiedProgram>,
    /// The options they were compiled with.
    pub options: CompileOptions,
    /// Seconds spent making the session and compiling.
    pub seconds: f64,
}

impl Compiled {
    /// Compiles every material of `scene` with `options`.
    pub fn new(scene: Scene, options: CompileOptions) -> Result<Compiled, SceneError> {
        let start = Instant::now();
        let session = SceneSession::new(&scene)?;
        let mut compiled = Compiled::with_session(scene, session, options)?;
        compiled.seconds = start.elapsed().as_secs_f64();
        Ok(compiled)
    }

    /// [`Compiled::new`] in a session already made for `scene`. The session's compiler
    /// warnings ([`SceneSession::warnings`]) are added to [`Scene::warnings`].
    pub fn with_session(
        mut scene: Scene,
        session: SceneSession,
        options: CompileOptions,
    ) -> Result<Compiled, SceneError> {
        let start = Instant::now();
        let programs = session.compile_all(&scene, &options)?;
        scene.warnings.extend(session.warnings());
        for f in session.files_read(&scene, &programs) {
            if !scene.inputs.contains(&f) {
                scene.inputs.push(f);
            }
        }
        Ok(Compiled {
            scene,
            session,
            programs,
            options,
            seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// Loads what the programs need and builds the renderer ([`Renderer::from_programs`]).
    pub fn assemble(self) -> Result<Prepared, SceneError> {
        Ok(Prepared {
            renderer: Renderer::from_programs(self.scene, self.programs)?,
            session: self.session,
            options: self.options,
            compile_seconds: self.seconds,
        })
    }
}

/// A renderer with the session its materials were compiled in.
pub struct Prepared {
    /// The renderer.
    pub renderer: Renderer,
    /// The scene's session.
    pub session: SceneSession,
    /// The options the materials were compiled with.
    pub options: CompileOptions,
    /// Seconds spent compiling.
    pub compile_seconds: f64,
}

impl Prepared {
    /// Compiles every material of `scene` with `options`, then loads and builds what they
    /// need: [`Compiled::new`], then [`Compiled::assemble`].
    pub fn new(scene: Scene, options: CompileOptions) -> Result<Prepared, SceneError> {
        Compiled::new(scene, options)?.assemble()
    }

    /// Sets parameter `param` of material `material` to `value` (replacing the scene's
    /// override) and recompiles that material alone; the rest of the renderer stays.
    pub fn set_param(
        &mut self,
        material: usize,
        param: &str,
        value: Value,
    ) -> Result<(), SceneError> {
        let mut spec = self.renderer.scene.materials[material].clone();
        spec.set_override(param, value);
        let program = self.session.compile(material, &spec, &self.options)?;
        self.renderer.scene.materials[material] = spec;
        self.renderer.set_program(material, program)
    }

    /// Recompiles every material with `options`; returns the seconds spent compiling.
    pub fn recompile(&mut self, options: CompileOptions) -> Result<f64, SceneError> {
        let start = Instant::now();
        let programs = self.session.compile_all(&self.renderer.scene, &options)?;
        let seconds = start.elapsed().as_secs_f64();
        for (i, program) in programs.into_iter().enumerate() {
            self.renderer.set_program(i, program)?;
        }
        self.options = options;
        self.compile_seconds = seconds;
        Ok(seconds)
    }
}

impl Renderer {
    /// A renderer for `scene` whose material `i` runs `programs[i]`: the textures the
    /// programs name are loaded (a missing or undecodable one is an error naming the file),
    /// the BVH is built, and radiosity is solved if a program reads it, each checked against
    /// the scene's memory budget first.
    ///
    /// # Panics
    ///
    /// If there is not one program per material of the scene.
    pub fn from_programs(
        mut scene: Scene,
        programs: Vec<VerifiedProgram>,
    ) -> Result<Renderer, SceneError> {
        assert_eq!(
            programs.len(),
            scene.materials.len(),
            "one program per scene material"
        );
        let mut textures = TextureSet::default();
        let mut materials = Vec::with_capacity(programs.len());
        for (spec, program) in scene.materials.iter().zip(programs) {
            let memory = &mut scene.limits.memory;
            materials.push(Material::load(
                spec,
                program,
                &mut textures,
                &scene.dir,
                memory,
            )?);
        }
        let geometry =
            Geometry::build_within(&scene.triangles, &mut scene.limits.memory, &scene.path)?;
        let (centre, radius) = geometry.bounds();
        let mut renderer = Renderer {
            prepare_seconds: PrepareSeconds {
                bvh: geometry.build_time.as_secs_f64(),
                radiosity: 0.0,
            },
            far: 4.0 * (radius + centre.abs().max_element()) + 1.0,
            environment: environment_radiance(&scene.lights),
            sampler: scene.settings.sampler,
            light_sampling: scene.settings.light_sampling,
            aovs: scene.settings.aovs,
            scene,
            geometry,
            materials,
            textures,
            radiosity: None,
            light_tree: None,
            packet_width: poxel_vm::DEFAULT_WIDTH,
            dynamic: true,
            carry_differentials: false,
        };
        renderer.carry_differentials = renderer.reads_differentials();
        renderer.solve_radiosity_if_read()?;
        renderer.build_light_tree_if_used()?;
        Ok(renderer)
    }

    /// Replaces the program of material `material` (loading the textures it names that are
    /// not loaded yet, and solving radiosity if it reads it and nothing did before).
    pub fn set_program(
        &mut self,
        material: usize,
        program: VerifiedProgram,
    ) -> Result<(), SceneError> {
        let spec = &self.scene.materials[material];
        let memory = &mut self.scene.limits.memory;
        self.materials[material] =
            Material::load(spec, program, &mut self.textures, &self.scene.dir, memory)?;
        self.carry_differentials = self.reads_differentials();
        self.solve_radiosity_if_read()?;
        self.build_light_tree_if_used()
    }

    /// Some material's program reads texture-coordinate differentials.
    fn reads_differentials(&self) -> bool {
        self.materials.iter().any(|m| m.regs.needs_differentials())
    }

    /// Builds the light hierarchy if some program draws lights from it and it is not built
    /// yet, its memory held first.
    fn build_light_tree_if_used(&mut self) -> Result<(), SceneError> {
        let used = self
            .materials
            .iter()
            .any(|m| m.services.contains(Services::LIGHT_SELECTION));
        if !used || self.light_tree.is_some() {
            return Ok(());
        }
        let scene = &mut self.scene;
        let tree = LightTree::build(&scene.lights, &mut scene.limits.memory, &scene.path)?;
        self.light_tree = Some(tree);
        Ok(())
    }

    /// Solves radiosity if some program reads it and it is not solved yet, its memory and
    /// worst-case time checked first. A solution that did not converge adds a warning to
    /// [`Scene::warnings`].
    fn solve_radiosity_if_read(&mut self) -> Result<(), SceneError> {
        let read = self
            .materials
            .iter()
            .any(|m| m.services.contains(Services::RADIOSITY));
        if !read || self.radiosity.is_some() {
            return Ok(());
        }
        let start = Instant::now();
        let scene = &mut self.scene;
        radiosity::reserve(scene)?;
        let solution = Solution::solve(scene, &self.geometry)?;
        if let Some(w) =
            unconverged_warning(&scene.path, &solution, scene.settings.radiosity.max_rays)
        {
            scene.warnings.push(w);
        }
        self.radiosity = Some(solution);
        self.prepare_seconds.radiosity += start.elapsed().as_secs_f64();
        Ok(())
    }
}

/// The warning for a radiosity solution that stopped before its tolerance (`max_rays` as the
/// scene set it), if it did.
fn unconverged_warning(path: &Path, s: &Solution, max_rays: u64) -> Option<String> {
    let limit = match s.stop {
        Stop::Converged => return None,
        Stop::MaxRays => {
            format!("`render.radiosity.max_rays` ({max_rays}) was spent; raise it or the tolerance")
        }
        Stop::MaxShots => {
            "the solver takes no more shots for this many patches; raise the tolerance".into()
        }
    };
    Some(format!(
        "{}: radiosity did not converge: {:.4} of the emitted power is still unshot (missing \
         from the image), above `render.radiosity.tolerance` = {}, after {} shot(s): {limit}",
        path.display(),
        s.residual,
        s.tolerance,
        s.shots,
    ))
}
