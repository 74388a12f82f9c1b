//! Loading a scene: the TOML file parsed ([`super::schema`]), each section checked and
//! turned into camera, lights, materials and triangles through the [`Builder`] (OBJ/MTL files
//! through [`super::mesh`]), and the mesh lights made once every triangle is known.

use super::build::Builder;
use super::{
    mesh, schema, MaterialFields, MaterialSource, MaterialSpec, MaterialxDocument,
    RadiositySettings, Scene, Settings, MAX_COORDINATE, MAX_DEPTH, MAX_LIGHTS, MAX_SCENE_BYTES,
    MAX_SPP,
};
use crate::budget::Limits;
use crate::camera::Camera;
use crate::error::SceneError;
use crate::film::AovSet;
use crate::film::MAX_IMAGE_SIDE;
use crate::lights::{self, Light, SphereObject};
use glam::Vec3;
use poxel_compiler::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Reads and validates the scene at `path`, loading every OBJ/MTL it references, within the
/// machine's default [`Limits`]. The scene file must be a regular file of at most
/// [`MAX_SCENE_BYTES`].
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    load_with(path, Limits::default())
}

/// Like [`load`], within `limits`: an object whose triangles (with the BVH they need) do not
/// fit the memory budget is an error before it is built.
pub fn load_with(path: &Path, limits: Limits) -> Result<Scene, SceneError> {
    let bytes = poxel_compiler::input::read_regular_file(path, MAX_SCENE_BYTES)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let text = String::from_utf8_lossy(valid);
        let (line, column) = line_column(&text, text.len());
        SceneError::Syntax {
            path: path.to_path_buf(),
            line,
            column,
            message: "the file is not valid UTF-8".into(),
        }
    })?;
    load_str_with(path, &text, limits)
}

/// Like [`load`], with the scene text given (`path` names it and anchors relative paths).
pub fn load_str(path: &Path, text: &str) -> Result<Scene, SceneError> {
    load_str_with(path, text, Limits::default())
}

/// Like [`load_with`], with the scene text given.
pub fn load_str_with(path: &Path, text: &str, limits: Limits) -> Result<Scene, SceneError> {
    let file: schema::SceneFile = toml::from_str(text).map_err(|e| {
        let (line, column) = e
            .span()
            .map(|s| line_column(text, s.start))
            .unwrap_or((1, 1));
        SceneError::Syntax {
            path: path.to_path_buf(),
            line,
            column,
            message: e.message().to_string(),
        }
    })?;
    let dir = path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    let mut b = Builder {
        path: path.to_path_buf(),
        dir: dir.clone(),
        materials: Vec::new(),
        by_name: BTreeMap::new(),
        triangles: Vec::new(),
        spheres: Vec::new(),
        warnings: Vec::new(),
        inputs: vec![path.to_path_buf()],
        materialx: Vec::new(),
        limits,
    };
    let settings = b.settings(&file.render)?;
    let camera = b.camera(&file.camera, settings.width, settings.height)?;
    for (name, m) in &file.materials {
        b.add_scene_material(name, m)?;
    }
    let mut lights = Vec::new();
    for (i, l) in file.lights.iter().enumerate() {
        lights.push(b.light(i, l)?);
    }
    for (i, o) in file.objects.iter().enumerate() {
        b.object(i, o)?;
    }
    let shader_files = file.shaders.iter().map(|s| dir.join(s)).collect();
    lights.extend(lights::mesh_lights(
        &Scene::emission(&b.materials),
        &b.triangles,
        &b.spheres,
        &mut b.limits.memory,
        path,
    )?);
    // Every light loop visits every light: more than a loop may run cannot be rendered.
    if lights.len() > MAX_LIGHTS {
        return Err(SceneError::invalid(
            path,
            "lights",
            format!(
                "the scene has {} lights (explicit ones and one per emissive material); at most {MAX_LIGHTS} are supported",
                lights.len()
            ),
        ));
    }
    // Vec growth may have left up to twice the room; the budget holds what is kept.
    b.triangles.shrink_to_fit();
    let scene = Scene {
        path: path.to_path_buf(),
        dir,
        settings,
        camera,
        lights,
        materials: b.materials,
        shader_files,
        materialx: b.materialx,
        triangles: b.triangles,
        warnings: b.warnings,
        text: std::sync::Arc::from(text),
        inputs: b.inputs,
        limits: b.limits,
    };
    Ok(scene)
}

/// 1-based line and column of byte offset `at` in `text`.
fn line_column(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..at.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

impl Builder {
    fn settings(&self, r: &schema::RenderSection) -> Result<Settings, SceneError> {
        let [w, h] = r.size;
        if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
            return Err(self.invalid(
                "render.size",
                format!("{w}x{h}: each side must be between 1 and {MAX_IMAGE_SIDE}"),
            ));
        }
        if r.spp == 0 || r.spp > MAX_SPP {
            return Err(self.invalid(
                "render.spp",
                format!("{}: must be between 1 and {MAX_SPP}", r.spp),
            ));
        }
        if r.max_depth > MAX_DEPTH {
            return Err(self.invalid(
                "render.max_depth",
                format!("{}: at most {MAX_DEPTH}", r.max_depth),
            ));
        }
        let rad = &r.radiosity;
        if !(rad.patch_size.is_finite() && rad.patch_size >= 0.0) {
            return Err(self.invalid("render.radiosity.patch_size", "must be ≥ 0"));
        }
        if !(rad.tolerance.is_finite() && rad.tolerance > 0.0 && rad.tolerance < 1.0) {
            return Err(self.invalid("render.radiosity.tolerance", "must be in (0, 1)"));
        }
        if rad.rays == 0 || rad.rays > 4096 {
            return Err(self.invalid("render.radiosity.rays", "must be in 1..=4096"));
        }
        if rad.max_rays == 0 || rad.max_rays > 1 << 40 {
            return Err(self.invalid("render.radiosity.max_rays", "must be in 1..=2^40"));
        }
        let aovs = AovSet::of_names(&r.aovs).map_err(|m| self.invalid("render.aovs", m))?;
        Ok(Settings {
            aovs,
            width: w,
            height: h,
            spp: r.spp,
            max_depth: r.max_depth,
            background: self.colour("render.background", r.background)?,
            seed: r.seed,
            sampler: r.sampler,
            light_sampling: r.light_sampling,
            radiosity: RadiositySettings {
                patch_size: rad.patch_size,
                tolerance: rad.tolerance,
                rays: rad.rays,
                max_rays: rad.max_rays,
            },
        })
    }

    fn camera(&self, c: &schema::CameraSection, w: u32, h: u32) -> Result<Camera, SceneError> {
        let position = self.vec3("camera.position", c.position)?;
        let look_at = self.vec3("camera.look_at", c.look_at)?;
        let up = self.direction("camera.up", c.up)?;
        let forward = (look_at - position).normalize_or_zero();
        if forward == Vec3::ZERO {
            return Err(self.invalid("camera.look_at", "must differ from camera.position"));
        }
        if forward.cross(up).length() < 1e-6 {
            return Err(self.invalid("camera.up", "must not be parallel to the view direction"));
        }
        match c.kind.as_deref().unwrap_or("perspective") {
            "perspective" => {
                if !(c.fov.is_finite() && c.fov > 0.0 && c.fov < 179.0) {
                    return Err(self.invalid(
                        "camera.fov",
                        format!("{}: must be between 0 and 179 degrees", c.fov),
                    ));
                }
                Ok(Camera::perspective(position, look_at, up, c.fov, w, h))
            }
            "orthographic" => {
                let height = c.height.ok_or_else(|| {
                    self.invalid("camera.height", "an orthographic camera needs `height`")
                })?;
                if !(height.is_finite() && height > 0.0 && height < MAX_COORDINATE) {
                    return Err(self.invalid("camera.height", "must be a positive number"));
                }
                Ok(Camera::orthographic(position, look_at, up, height, w, h))
            }
            other => Err(self.invalid(
                "camera.type",
                format!("unknown camera type `{other}` (perspective or orthographic)"),
            )),
        }
    }

    fn add_scene_material(
        &mut self,
        name: &str,
        m: &schema::MaterialSection,
    ) -> Result<u32, SceneError> {
        let field = |f: &str| format!("materials.{name}.{f}");
        let mut fields = MaterialFields::default();
        if let Some(kd) = m.kd {
            fields.kd = self.colour(&field("kd"), kd)?.into();
        }
        if let Some(ks) = m.ks {
            fields.ks = self.colour(&field("ks"), ks)?.into();
        }
        if let Some(e) = m.emission {
            fields.emission = self.colour(&field("emission"), e)?.into();
        }
        for (f, v, lo, hi) in [
            ("roughness", m.roughness, 0.0, 1.0),
            ("ior", m.ior, 1e-3, 100.0),
            ("opacity", m.opacity, 0.0, 1.0),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && (lo..=hi).contains(&v)) {
                    return Err(self.invalid(field(f), format!("{v}: must be in [{lo}, {hi}]")));
                }
            }
        }
        fields.roughness = m.roughness.unwrap_or(fields.roughness);
        fields.ior = m.ior.unwrap_or(fields.ior);
        fields.opacity = m.opacity.unwrap_or(fields.opacity);
        let mut overrides = Vec::new();
        for (k, v) in &m.params {
            overrides.push((k.clone(), self.param(&field(&format!("params.{k}")), v)?));
        }
        let (source, shader_span) = match (&m.shader, &m.materialx) {
            (Some(shader), None) => {
                if shader.get_ref().trim().is_empty() {
                    return Err(self.invalid(field("shader"), "must not be empty"));
                }
                if m.name.is_some() {
                    return Err(self.invalid(
                        field("name"),
                        "names a material of a `materialx` document; this material has none",
                    ));
                }
                (
                    MaterialSource::Expr(shader.get_ref().clone()),
                    Some(shader.span()),
                )
            }
            (None, Some(file)) => (self.materialx_material(file, m.name.as_deref())?, None),
            (Some(_), Some(_)) => {
                return Err(self.invalid(
                    field("materialx"),
                    "give either `shader` or `materialx`, not both",
                ))
            }
            (None, None) => {
                return Err(self.invalid(
                    field("shader"),
                    "missing: a material needs `shader` (a poxel shader expression) or `materialx` (a MaterialX document)",
                ))
            }
        };
        Ok(self.push_material(MaterialSpec {
            name: name.to_string(),
            source,
            overrides,
            shader_span,
            fields,
        }))
    }

    /// The assignments of look `name` (or the only one) of the MaterialX document `file`:
    /// (OBJ object name, scene material), each material of the document made the scene
    /// material `FILE.mtlx:NAME` once.
    fn look(
        &mut self,
        file: &str,
        name: Option<&str>,
    ) -> Result<Vec<mesh::LookedObject>, SceneError> {
        let document = self.materialx_document(file)?;
        let d = &self.materialx[document];
        let look = d.imported.look(name, &d.path)?.clone();
        let file_name = d
            .path
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut out = Vec::new();
        for a in &look.assignments {
            let d = &self.materialx[document];
            let material = d
                .imported
                .material(Some(&a.material), &d.path)?
                .material
                .clone();
            let scene_name = format!("{file_name}:{}", a.material);
            let id = match self.by_name.get(&scene_name) {
                Some(&id) => id,
                None => self.push_material(MaterialSpec {
                    name: scene_name,
                    source: MaterialSource::MaterialX { document, material },
                    overrides: Vec::new(),
                    shader_span: None,
                    fields: MaterialFields::default(),
                }),
            };
            for g in &a.geoms {
                // A geometry path names the OBJ object by its last part (`/body/wheel`).
                let object = g.rsplit('/').next().unwrap_or(g).to_string();
                out.push(mesh::LookedObject {
                    object,
                    material: id,
                    assignment: format!("{} ({})", a.material, a.place),
                });
            }
        }
        Ok(out)
    }

    /// Material `name` (or the only one) of the MaterialX document `file` (relative to the
    /// scene), the document imported once however many materials use it.
    fn materialx_material(
        &mut self,
        file: &str,
        name: Option<&str>,
    ) -> Result<MaterialSource, SceneError> {
        let document = self.materialx_document(file)?;
        let d = &self.materialx[document];
        let material = d.imported.material(name, &d.path)?.material.clone();
        Ok(MaterialSource::MaterialX { document, material })
    }

    /// The index of the MaterialX document `file` (relative to the scene), imported the
    /// first time it is named.
    fn materialx_document(&mut self, file: &str) -> Result<usize, SceneError> {
        let path = self.dir.join(file);
        let document = match self.materialx.iter().position(|d| d.path == path) {
            Some(i) => i,
            None => {
                let imported = poxel_materialx::import_file(&path)?;
                for w in &imported.warnings {
                    self.warnings.push(w.clone());
                }
                self.inputs.extend(imported.files.iter().cloned());
                self.materialx.push(MaterialxDocument { path, imported });
                self.materialx.len() - 1
            }
        };
        Ok(document)
    }

    fn light(&mut self, i: usize, l: &schema::LightSection) -> Result<Light, SceneError> {
        let f = |n: &str| format!("lights[{i}].{n}");
        Ok(match l {
            schema::LightSection::Point {
                position,
                intensity,
            } => Light::Point {
                position: self.vec3(&f("position"), *position)?,
                intensity: self.colour(&f("intensity"), *intensity)?,
            },
            schema::LightSection::Directional {
                direction,
                irradiance,
            } => Light::directional(
                self.direction(&f("direction"), *direction)?,
                self.colour(&f("irradiance"), *irradiance)?,
            ),
            schema::LightSection::Environment { radiance } => Light::Environment {
                radiance: self.colour(&f("radiance"), *radiance)?,
            },
            schema::LightSection::Quad {
                corner,
                edge_u,
                edge_v,
                radiance,
                two_sided,
                material,
            } => {
                let corner = self.vec3(&f("corner"), *corner)?;
                let edge_u = self.vec3(&f("edge_u"), *edge_u)?;
                let edge_v = self.vec3(&f("edge_v"), *edge_v)?;
                if edge_u.cross(edge_v).length() <= 0.0 {
                    return Err(self.invalid(f("edge_v"), "the quad has zero area"));
                }
                if let Some(m) = material {
                    let id = self.material_id(&f("material"), m)?;
                    self.reserve_triangles(&format!("lights[{i}] (quad)"), 2)?;
                    let first = self.triangles.len();
                    self.triangles
                        .extend(mesh::quad(corner, edge_u, edge_v, id));
                    self.check_reach(&format!("lights[{i}]"), first)?;
                }
                Light::quad(
                    corner,
                    edge_u,
                    edge_v,
                    self.colour(&f("radiance"), *radiance)?,
                    *two_sided,
                )
            }
        })
    }

    fn object(&mut self, i: usize, o: &schema::ObjectSection) -> Result<(), SceneError> {
        let first = self.triangles.len();
        self.add_object(i, o)?;
        self.check_reach(&format!("objects[{i}]"), first)
    }

    fn add_object(&mut self, i: usize, o: &schema::ObjectSection) -> Result<(), SceneError> {
        let f = |n: &str| format!("objects[{i}].{n}");
        match o {
            schema::ObjectSection::Obj {
                file,
                material,
                materials,
                materialx,
                look,
                transform,
            } => {
                let xf = self.transform(&f("transform"), transform)?;
                let forced = match material {
                    Some(m) => Some(self.material_id(&f("material"), m)?),
                    None => None,
                };
                let mut mapped = BTreeMap::new();
                for (k, v) in materials {
                    mapped.insert(
                        k.clone(),
                        self.material_id(&f(&format!("materials.{k}")), v)?,
                    );
                }
                let looked =
                    match materialx {
                        Some(_) if material.is_some() => return Err(self.invalid(
                            f("materialx"),
                            "give either `material` (every face) or `materialx` (a look), not both",
                        )),
                        Some(doc) => self.look(doc, look.as_deref())?,
                        None if look.is_some() => {
                            return Err(self.invalid(
                                f("look"),
                                "names a look of a `materialx` document; this object has none",
                            ))
                        }
                        None => Vec::new(),
                    };
                let path = self.dir.join(file);
                let what = format!("objects[{i}]");
                mesh::load_obj(self, &what, &path, &xf, forced, &mapped, &looked)?;
            }
            schema::ObjectSection::Sphere {
                center,
                radius,
                material,
                rings,
            } => {
                let c = self.vec3(&f("center"), *center)?;
                let r = self.finite(&f("radius"), [*radius])?[0];
                if r <= 0.0 {
                    return Err(self.invalid(f("radius"), format!("{r}: must be positive")));
                }
                let rings = rings.unwrap_or(64);
                if !(3..=4096).contains(&rings) {
                    return Err(self.invalid(f("rings"), "must be in 3..=4096"));
                }
                let id = self.material_id(&f("material"), material)?;
                self.reserve_triangles(
                    &format!("sphere objects[{i}] rings = {rings}"),
                    mesh::sphere_triangles(rings),
                )?;
                let first = self.triangles.len();
                mesh::sphere(&mut self.triangles, c, r, rings, id);
                self.spheres.push(SphereObject {
                    center: c,
                    radius: r,
                    triangles: first..self.triangles.len(),
                });
            }
            schema::ObjectSection::Plane {
                point,
                normal,
                size,
                material,
            } => {
                let p = self.vec3(&f("point"), *point)?;
                let n = self.direction(&f("normal"), *normal)?;
                let s = self.finite(&f("size"), [*size])?[0];
                if s <= 0.0 {
                    return Err(self.invalid(f("size"), "must be positive"));
                }
                let id = self.material_id(&f("material"), material)?;
                self.reserve_triangles(&format!("plane objects[{i}]"), 2)?;
                let (t, b) = n.any_orthonormal_pair();
                let corner = p - (t + b) * (s * 0.5);
                self.triangles.extend(mesh::quad(corner, t * s, b * s, id));
            }
            schema::ObjectSection::Quad {
                corner,
                edge_u,
                edge_v,
                material,
            } => {
                let c = self.vec3(&f("corner"), *corner)?;
                let u = self.vec3(&f("edge_u"), *edge_u)?;
                let v = self.vec3(&f("edge_v"), *edge_v)?;
                if u.cross(v).length() <= 0.0 {
                    return Err(self.invalid(f("edge_v"), "the quad has zero area"));
                }
                let id = self.material_id(&f("material"), material)?;
                self.reserve_triangles(&format!("quad objects[{i}]"), 2)?;
                self.triangles.extend(mesh::quad(c, u, v, id));
            }
            schema::ObjectSection::Box {
                min,
                max,
                material,
                transform,
            } => {
                let lo = self.vec3(&f("min"), *min)?;
                let hi = self.vec3(&f("max"), *max)?;
                if !(hi.cmpgt(lo).all()) {
                    return Err(self.invalid(f("max"), "every component must exceed `min`'s"));
                }
                let xf = self.transform(&f("transform"), transform)?;
                let id = self.material_id(&f("material"), material)?;
                self.reserve_triangles(&format!("box objects[{i}]"), 12)?;
                let tris = mesh::cuboid(lo, hi, id);
                self.triangles
                    .extend(tris.into_iter().map(|t| mesh::transformed(t, &xf)));
            }
        }
        Ok(())
    }

    fn transform(
        &self,
        field: &str,
        t: &schema::TransformSection,
    ) -> Result<glam::Affine3A, SceneError> {
        let translate = self.vec3(
            &format!("{field}.translate"),
            t.translate.unwrap_or([0.0; 3]),
        )?;
        let rotate = self.vec3(&format!("{field}.rotate"), t.rotate.unwrap_or([0.0; 3]))?;
        let scale = match &t.scale {
            None => Vec3::ONE,
            Some(v) => match self.param(&format!("{field}.scale"), v)? {
                Value::Float(s) => Vec3::splat(s),
                Value::Int(s) => Vec3::splat(s as f32),
                Value::Vec3(s) => Vec3::from(s),
                _ => {
                    return Err(
                        self.invalid(format!("{field}.scale"), "expected a number or [x, y, z]")
                    )
                }
            },
        };
        if scale.cmpeq(Vec3::ZERO).any() {
            return Err(self.invalid(format!("{field}.scale"), "a scale must not be zero"));
        }
        let r = rotate * (std::f32::consts::PI / 180.0);
        let rotation = glam::Quat::from_euler(glam::EulerRot::ZYX, r.z, r.y, r.x);
        Ok(glam::Affine3A::from_scale_rotation_translation(
            scale, rotation, translate,
        ))
    }
}
