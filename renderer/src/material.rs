//! Compiling a scene's materials: the std library plus the scene's shader files in one
//! compiler [`Session`], MTL materials turned into std-shader source (API.md), every material
//! compiled by [`compile_material`] — the one place the pipeline
//! `lower → optimize → codegen → verify` is called.

use crate::error::SceneError;
use crate::scene::{MaterialSource, MaterialSpec, MtlMaterial, Scene};
use crate::Renderer;
use poxel_compiler::{ExprOrigin, Session};
use poxel_optimizer::{Facts, Level, Options};
use poxel_vm::{Services, VerifiedProgram};
use std::fmt::Write;
use std::path::Path;
use std::time::Instant;

/// A string literal in poxel source.
fn quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn colour(c: [f32; 3]) -> String {
    // `{:?}` prints the shortest representation that reads back to the same f32.
    format!("color({:?}, {:?}, {:?})", c[0], c[1], c[2])
}

fn absolute(p: &Path) -> String {
    std::fs::canonicalize(p)
        .unwrap_or_else(|_| p.to_path_buf())
        .to_string_lossy()
        .into_owned()
}

/// The poxel source of the shader an MTL material maps to (API.md):
/// `mtl_material(…) [>> mtl_texture(kd map)] [>> normal_map(bump map)] >> mtl_illum(illum)`,
/// with `specular: false` when Ks is black (no highlight or mirror term to add).
pub fn mtl_source(m: &MtlMaterial) -> String {
    let mut s = format!(
        "mtl_material(kd: {}, ks: {}, ns: {:?}, ni: {:?}, d: {:?}, ke: {})",
        colour(m.kd),
        colour(m.ks),
        m.ns,
        m.ni,
        m.d,
        colour(m.ke)
    );
    if let Some(t) = &m.diffuse_texture {
        let _ = write!(s, " >> mtl_texture({})", quote(&absolute(t)));
    }
    if let Some(t) = &m.normal_texture {
        let _ = write!(s, " >> normal_map({})", quote(&absolute(t)));
    }
    if m.ks == [0.0; 3] {
        let _ = write!(s, " >> mtl_illum({}, specular: false)", m.illum);
    } else {
        let _ = write!(s, " >> mtl_illum({})", m.illum);
    }
    s
}

/// The session every material of `scene` compiles in: std, the scene's shader files, and one
/// material per scene material that is not simply the name of an existing material (its
/// `shader` string parsed as exactly one shader expression, diagnostics pointing into the
/// scene file). `each_light` visits every light of the scene. Returns the session and the
/// name to compile for each material.
pub fn session_for(scene: &Scene) -> Result<(Session, Vec<String>), SceneError> {
    let mut session = Session::new();
    // Every light loop visits every light (`scene::load` refuses more than a loop may run).
    let lights = scene.lights.len();
    session.set_light_loop_bound(u32::try_from(lights).unwrap_or(u32::MAX));
    for f in &scene.shader_files {
        session.add_file(f).map_err(|d| SceneError::Material {
            material: format!("(shader file {})", f.display()),
            message: d.to_string(),
        })?;
    }
    let scene_file = session.add_context_file(&scene.path.display().to_string(), &scene.text);
    let mut names = Vec::with_capacity(scene.materials.len());
    for m in &scene.materials {
        let (text, origin) = match &m.source {
            MaterialSource::Expr(e) if session.has_material(e.trim()) => {
                names.push(e.trim().to_string());
                continue;
            }
            MaterialSource::Expr(e) => (e.clone(), expr_origin(scene, scene_file, m, e)),
            MaterialSource::Mtl(mtl) => (mtl_source(mtl), ExprOrigin::Standalone),
        };
        // A name no source can define (not an identifier), so it never clashes.
        let name = format!("scene:{}", m.name);
        session
            .add_material_expr(&name, &text, origin)
            .map_err(|d| SceneError::Material {
                material: m.name.clone(),
                message: d.to_string(),
            })?;
        names.push(name);
    }
    Ok((session, names))
}

/// Where the shader string `text` of material `m` is in the scene file: its exact bytes when
/// the TOML string has no escapes (positions map one to one), else the whole string.
fn expr_origin(scene: &Scene, file: u32, m: &MaterialSpec, text: &str) -> ExprOrigin {
    let Some(span) = m.shader_span.clone() else {
        return ExprOrigin::Standalone;
    };
    let Some(raw) = scene.text.get(span.clone()) else {
        return ExprOrigin::Standalone;
    };
    // `"…"` and `'…'`, or `"""…"""` and `'''…'''`.
    for quote in [3, 1] {
        if raw.len() >= 2 * quote && raw.get(quote..raw.len() - quote) == Some(text) {
            return ExprOrigin::At {
                file,
                start: span.start + quote,
            };
        }
    }
    ExprOrigin::DecodedFrom { file, range: span }
}

/// Compiles material `name` of `session` with the scene's parameter `overrides` at `level`:
/// `lower → optimize → codegen → verify`. Every material of every render goes through here.
pub fn compile_material(
    session: &Session,
    spec: &MaterialSpec,
    name: &str,
    level: Level,
    light_count: u32,
) -> Result<VerifiedProgram, SceneError> {
    compile_material_with(
        session,
        spec,
        name,
        &Options::level(level),
        true,
        light_count,
    )
}

/// As [`compile_material`] with the optimizer options `base` (pass selection, error budget),
/// adding the scene's facts (light count, services, outputs) when `scene_facts` holds. The
/// benchmark harness compares strategies through this.
pub fn compile_material_with(
    session: &Session,
    spec: &MaterialSpec,
    name: &str,
    base: &Options,
    scene_facts: bool,
    light_count: u32,
) -> Result<VerifiedProgram, SceneError> {
    let facts = if scene_facts {
        Facts {
            light_count: Some(light_count),
            services: Some(Services(
                Services::ALL.iter().fold(0, |acc, (s, _)| acc | s.0),
            )),
            outputs: Some(vec!["C".into(), "opacity".into()]),
            // `PacketHost::visible` traces a ray per lane.
            costly_visibility: true,
        }
    } else {
        Facts::default()
    };
    let options = Options {
        facts,
        ..base.clone()
    };
    let compiled =
        poxel_optimizer::compile(session, name, &spec.overrides, &options).map_err(|d| {
            SceneError::Material {
                material: spec.name.clone(),
                message: d.to_string(),
            }
        })?;
    poxel_vm::verify(compiled.program).map_err(|e| SceneError::Material {
        material: spec.name.clone(),
        message: format!("the compiled program does not verify: {e}"),
    })
}

/// Compiles every material of `scene` at `level`, loads textures, builds the BVH and lights
/// and solves radiosity if needed. Returns the renderer and the seconds spent compiling.
pub fn prepare(scene: Scene, level: Level) -> Result<(Renderer, f64), SceneError> {
    prepare_with(scene, &Options::level(level), true)
}

/// As [`prepare`] with optimizer options `options` (see [`compile_material_with`]).
pub fn prepare_with(
    mut scene: Scene,
    options: &Options,
    scene_facts: bool,
) -> Result<(Renderer, f64), SceneError> {
    let (programs, compile_seconds) = compile_all(&mut scene, options, scene_facts)?;
    Ok((Renderer::from_programs(scene, programs)?, compile_seconds))
}

/// Compiles every material of `scene` (the first half of [`prepare_with`]; the second is
/// [`Renderer::from_programs`]) and adds the files the compilation reads to
/// [`Scene::inputs`]. Returns one program per material and the seconds spent.
pub fn compile_all(
    scene: &mut Scene,
    options: &Options,
    scene_facts: bool,
) -> Result<(Vec<VerifiedProgram>, f64), SceneError> {
    let start = Instant::now();
    let (session, names) = session_for(scene)?;
    let light_count = scene.lights.len() as u32;
    let mut programs = Vec::with_capacity(names.len());
    for (spec, name) in scene.materials.iter().zip(&names) {
        programs.push(compile_material_with(
            &session,
            spec,
            name,
            options,
            scene_facts,
            light_count,
        )?);
    }
    add_compiled_inputs(scene, &session, &programs);
    Ok((programs, start.elapsed().as_secs_f64()))
}

/// Adds to [`Scene::inputs`] what compiling `programs` in `session` reads: the shader files
/// with their imports, and the textures the programs name (resolved as
/// [`Renderer::from_programs`] resolves them to load them).
pub fn add_compiled_inputs(scene: &mut Scene, session: &Session, programs: &[VerifiedProgram]) {
    let textures = programs
        .iter()
        .flat_map(|p| p.program().textures.iter())
        .map(|name| crate::prepare::resolve_texture(&scene.dir, name).0);
    let new: Vec<_> = session.files_read().into_iter().chain(textures).collect();
    for f in new {
        if !scene.inputs.contains(&f) {
            scene.inputs.push(f);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mtl_source_follows_the_api_mapping() {
        let m = MtlMaterial {
            kd: [0.5, 0.25, 1.0],
            ks: [0.0; 3],
            ns: 10.0,
            ni: 1.5,
            d: 1.0,
            ke: [0.0; 3],
            illum: 2,
            diffuse_texture: None,
            normal_texture: None,
        };
        assert_eq!(
            mtl_source(&m),
            "mtl_material(kd: color(0.5, 0.25, 1.0), ks: color(0.0, 0.0, 0.0), ns: 10.0, \
             ni: 1.5, d: 1.0, ke: color(0.0, 0.0, 0.0)) >> mtl_illum(2, specular: false)"
        );
        let shiny = MtlMaterial {
            ks: [0.0, 0.0, 0.5],
            illum: 3,
            ..m
        };
        assert!(mtl_source(&shiny).ends_with(">> mtl_illum(3)"));
        assert_eq!(quote("a\"b\\c"), "\"a\\\"b\\\\c\"");
    }
}
