//! Geometry sources: OBJ/MTL files through tobj, and the built-in shapes (sphere, quad, box).

use poxel_compiler::input::{read_regular_file, InputError};

use super::build::{within_limit, Builder};
use super::{MaterialFields, MaterialSource, MaterialSpec, MtlMaterial};
use crate::error::SceneError;
use crate::geometry::{Triangle, TRIANGLE_BYTES};
use crate::units::Count;
use glam::{Affine3A, Vec2, Vec3};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The file name inside an MTL texture statement such as `-bm 3 bump.jpg` or
/// `-imfchan r bump2.jpg -bm 1.5`: tobj keeps the option flags in the name, so they are
/// skipped here with their arguments. `None` if no file name is left.
pub fn parse_texture_option_string(s: &str) -> Option<String> {
    let tokens: Vec<&str> = s.split_whitespace().collect();
    let mut i = 0;
    let mut name = None;
    while i < tokens.len() {
        let t = tokens[i];
        // Options with a fixed number of arguments, then those with up to three numbers.
        let fixed = match t {
            "-blendu" | "-blendv" | "-bm" | "-boost" | "-cc" | "-clamp" | "-imfchan"
            | "-texres" | "-type" => Some(1),
            "-mm" => Some(2),
            _ => None,
        };
        if let Some(n) = fixed {
            i += 1 + n;
            continue;
        }
        if matches!(t, "-o" | "-s" | "-t") {
            i += 1;
            let mut taken = 0;
            while taken < 3 && i < tokens.len() && tokens[i].parse::<f32>().is_ok() {
                i += 1;
                taken += 1;
            }
            continue;
        }
        name = Some(t.to_string());
        i += 1;
    }
    name
}

/// The largest OBJ file read: 1 GiB.
pub const MAX_OBJ_BYTES: u64 = 1 << 30;
/// The largest MTL file read: 64 MiB.
pub const MAX_MTL_BYTES: u64 = 64 << 20;

/// What an OBJ file holds, counted by [`scan_obj`] before tobj parses it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ObjCounts {
    /// `v`, `vt` and `vn` statements.
    pub attributes: u64,
    /// Face corners (vertex references of `f` statements).
    pub corners: u64,
    /// Triangles after fan triangulation (`n − 2` per face of `n` corners).
    pub triangles: u64,
    /// `o` and `g` statements (each may start a model).
    pub groups: u64,
    /// The longest line in bytes (tobj reads line by line).
    pub longest_line: u64,
}

impl ObjCounts {
    /// An upper bound of tobj's working memory while it parses the file (GPU load options:
    /// triangulated, one index per vertex), from measurements of tobj 4: about 35 bytes per
    /// face corner for the parsed faces, up to 111 bytes per distinct vertex (at most one per
    /// corner) for the single-index meshes and their hash map, the raw attribute arrays and
    /// the index lists, with the doubling of growing vectors.
    pub fn tobj_bytes(&self) -> u64 {
        let per_corner = 48 + 128;
        self.corners
            .saturating_mul(per_corner)
            .saturating_add(self.attributes.saturating_mul(24))
            .saturating_add(self.triangles.saturating_mul(24))
            .saturating_add(self.groups.saturating_mul(512))
            .saturating_add(self.longest_line.saturating_mul(2))
    }
}

/// Counts the statements of an OBJ file's bytes in one pass (no line is copied, so a file
/// without line breaks costs nothing but the scan).
pub fn scan_obj(bytes: &[u8]) -> ObjCounts {
    let mut counts = ObjCounts::default();
    // Per line: the keyword's first bytes, whether it is complete, the tokens after it.
    let (mut keyword, mut keyword_len, mut in_keyword) = ([0u8; 3], 0usize, true);
    let (mut tokens, mut in_token, mut line_len) = (0u64, false, 0u64);
    let mut finish_line = |keyword: &[u8], tokens: u64, line_len: u64| {
        counts.longest_line = counts.longest_line.max(line_len);
        match keyword {
            b"v" | b"vt" | b"vn" => counts.attributes += 1,
            b"f" => {
                counts.corners += tokens;
                counts.triangles += tokens.saturating_sub(2);
            }
            b"o" | b"g" => counts.groups += 1,
            _ => {}
        }
    };
    for &c in bytes {
        if c == b'\n' {
            finish_line(&keyword[..keyword_len.min(3)], tokens, line_len);
            (keyword_len, in_keyword, tokens, in_token, line_len) = (0, true, 0, false, 0);
            continue;
        }
        line_len += 1;
        let blank = c.is_ascii_whitespace();
        if in_keyword {
            if blank {
                in_keyword = keyword_len == 0;
            } else {
                if keyword_len < 3 {
                    keyword[keyword_len] = c;
                }
                keyword_len += 1;
            }
        } else if !blank && !in_token {
            tokens += 1;
            in_token = true;
        } else if blank {
            in_token = false;
        }
    }
    finish_line(&keyword[..keyword_len.min(3)], tokens, line_len);
    counts
}

/// Loads an OBJ with its MTL into the builder's triangles and materials. Both must be regular
/// files within [`MAX_OBJ_BYTES`] and [`MAX_MTL_BYTES`]. `what` names the scene's object
/// (`objects[2]`) in messages; `xf` places it; `forced` is the scene material of every face,
/// if given, and `mapped` maps MTL material (or OBJ object) names to scene materials.
pub(super) fn load_obj(
    b: &mut Builder,
    what: &str,
    path: &Path,
    xf: &Affine3A,
    forced: Option<u32>,
    mapped: &BTreeMap<String, u32>,
    looked: &[LookedObject],
) -> Result<(), SceneError> {
    let bytes = read_regular_file(path, MAX_OBJ_BYTES)?;
    b.inputs.push(path.to_path_buf());
    reserve_for_obj(b, what, path, &bytes)?;
    let obj_dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let (models, mtls) = parse_obj(b, path, &obj_dir, &bytes)?;
    if models.iter().all(|m| m.mesh.indices.is_empty()) {
        return Err(SceneError::Mesh {
            path: path.to_path_buf(),
            message: "the file has no faces (no `f` line with three or more vertices): is it an \
                      OBJ file?"
                .into(),
        });
    }
    let mut materials = ObjMaterials {
        file_name: path
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default(),
        obj_dir,
        ids: vec![None; mtls.len()],
        mtls,
        forced,
        mapped,
        looked,
    };
    let mut placement = Placement {
        path,
        what,
        xf,
        normal_xf: normal_matrix(xf),
        dropped: 0,
        fixed_normals: 0,
    };
    for model in &models {
        placement.check_positions(model)?;
        let material = materials.of(b, model);
        placement.add_triangles(b, model, material)?;
    }
    placement.warn(b);
    for l in looked {
        if !models.iter().any(|m| m.name == l.object) {
            b.warnings.push(format!(
                "{}: look assignment {} names `{}`, which is not an object of {}",
                what,
                l.assignment,
                l.object,
                path.display()
            ));
        }
    }
    Ok(())
}

/// An OBJ object a MaterialX look assigns a material to.
#[derive(Clone, Debug)]
pub(super) struct LookedObject {
    /// The OBJ object's name (`o`).
    pub object: String,
    /// The scene material.
    pub material: u32,
    /// The assignment, for messages (`Red (file:line:column)`).
    pub assignment: String,
}

/// Checks the memory tobj and the triangles of the OBJ `bytes` will need, before tobj
/// allocates it, and holds the triangles'.
fn reserve_for_obj(
    b: &mut Builder,
    what: &str,
    path: &Path,
    bytes: &[u8],
) -> Result<(), SceneError> {
    let counts = scan_obj(bytes);
    let object = format!("{what} ({})", path.display());
    b.limits.memory.check(
        path,
        &format!(
            "{object}: parsing {} face corners with tobj",
            Count(counts.corners)
        ),
        counts
            .tobj_bytes()
            .saturating_add(counts.triangles.saturating_mul(TRIANGLE_BYTES)),
    )?;
    b.reserve_triangles_of(path, &object, counts.triangles)
}

/// The models of the OBJ `bytes` (the file `path` in `obj_dir`) and its MTL materials. An MTL
/// file that is there but is no regular file (or too large) is an error; one that is missing
/// or does not parse leaves the faces the default material, with a warning. The MTL files
/// read are inputs of the scene.
fn parse_obj(
    b: &mut Builder,
    path: &Path,
    obj_dir: &Path,
    bytes: &[u8],
) -> Result<(Vec<tobj::Model>, Vec<tobj::Material>), SceneError> {
    let mtl_refused: std::cell::RefCell<Option<InputError>> = Default::default();
    let mtl_files = std::cell::RefCell::new(Vec::new());
    let (models, mtls) = tobj::load_obj_buf(&mut &bytes[..], &tobj::GPU_LOAD_OPTIONS, |mtl| {
        let mtl = obj_dir.join(mtl);
        match read_regular_file(&mtl, MAX_MTL_BYTES) {
            Ok(text) => {
                mtl_files.borrow_mut().push(mtl);
                tobj::load_mtl_buf(&mut &text[..])
            }
            Err(InputError::NotFound { .. }) => Err(tobj::LoadError::OpenFileFailed),
            Err(e) => {
                *mtl_refused.borrow_mut() = Some(e);
                Err(tobj::LoadError::OpenFileFailed)
            }
        }
    })
    .map_err(|e| SceneError::Mesh {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    if let Some(e) = mtl_refused.into_inner() {
        return Err(e.into());
    }
    b.inputs.extend(mtl_files.into_inner());
    let mtls = mtls.unwrap_or_else(|e| {
        b.warnings.push(format!(
            "{}: its MTL file could not be loaded ({e}); faces use the default material",
            path.display()
        ));
        Vec::new()
    });
    Ok((models, mtls))
}

/// Which scene material each model of an OBJ file gets.
struct ObjMaterials<'a> {
    /// The OBJ file's name (MTL materials are named `file.obj:name`).
    file_name: String,
    /// Its directory (MTL textures are relative to it).
    obj_dir: PathBuf,
    /// Its MTL materials.
    mtls: Vec<tobj::Material>,
    /// The scene material made for each MTL material, once used.
    ids: Vec<Option<u32>>,
    /// The scene's material for every face, if given.
    forced: Option<u32>,
    /// MTL material (or OBJ object) name → scene material.
    mapped: &'a BTreeMap<String, u32>,
    /// OBJ objects a MaterialX look assigns materials to.
    looked: &'a [LookedObject],
}

impl ObjMaterials<'_> {
    /// The scene material of `model`: the forced one; else the scene material its MTL
    /// material or its object name maps to; else its MTL material (made a scene material on
    /// first use); else the default material.
    fn of(&mut self, b: &mut Builder, model: &tobj::Model) -> u32 {
        if let Some(m) = self.forced {
            return m;
        }
        let by_object = self.mapped.get(&model.name).copied().or_else(|| {
            self.looked
                .iter()
                .find(|l| l.object == model.name)
                .map(|l| l.material)
        });
        let Some(id) = model.mesh.material_id.filter(|&i| i < self.mtls.len()) else {
            return by_object.unwrap_or_else(|| default_material(b));
        };
        if let Some(&m) = self.mapped.get(&self.mtls[id].name) {
            return m;
        }
        if let Some(m) = by_object.or(self.ids[id]) {
            return m;
        }
        let spec = mtl_material(b, &self.obj_dir, &self.file_name, &self.mtls[id]);
        let m = b.push_material(spec);
        self.ids[id] = Some(m);
        m
    }
}

/// The models of one OBJ file placed in the scene, with what was repaired on the way.
struct Placement<'a> {
    /// The file.
    path: &'a Path,
    /// The scene's object (`objects[2]`).
    what: &'a str,
    /// Its transform, and the one of its normals.
    xf: &'a Affine3A,
    normal_xf: glam::Mat3,
    /// Zero-area triangles dropped.
    dropped: usize,
    /// Zero or invalid vertex normals replaced by the face normal.
    fixed_normals: usize,
}

impl Placement<'_> {
    fn mesh_error(&self, message: String) -> SceneError {
        SceneError::Mesh {
            path: self.path.to_path_buf(),
            message,
        }
    }

    /// Every vertex of `model` is finite and, placed, within the coordinate limit.
    fn check_positions(&self, model: &tobj::Model) -> Result<(), SceneError> {
        let mesh = &model.mesh;
        if mesh.positions.iter().any(|x| !x.is_finite()) {
            return Err(self.mesh_error(format!(
                "object `{}` has a non-finite vertex position",
                model.name
            )));
        }
        for (k, v) in mesh.positions.chunks_exact(3).enumerate() {
            let p = self.xf.transform_point3(Vec3::new(v[0], v[1], v[2]));
            if !within_limit(p) {
                let placed = if *self.xf == Affine3A::IDENTITY {
                    String::new()
                } else {
                    format!(" placed by {}.transform at {p}", self.what)
                };
                return Err(self.mesh_error(format!(
                    "object `{}`: vertex {} ({}, {}, {}){placed} is beyond the coordinate limit \
                     (magnitude {:e})",
                    model.name,
                    k + 1,
                    v[0],
                    v[1],
                    v[2],
                    super::MAX_COORDINATE
                )));
            }
        }
        Ok(())
    }

    /// Adds the triangles of `model` with `material` to the builder: zero-area ones dropped,
    /// zero or invalid normals replaced by the face normal, non-finite uvs by zero.
    fn add_triangles(
        &mut self,
        b: &mut Builder,
        model: &tobj::Model,
        material: u32,
    ) -> Result<(), SceneError> {
        let mesh = &model.mesh;
        let has_n = mesh.normals.len() == mesh.positions.len();
        let has_uv = mesh.texcoords.len() / 2 == mesh.positions.len() / 3;
        let xf = self.xf;
        let pos = |i: u32| -> Vec3 {
            let i = i as usize * 3;
            xf.transform_point3(Vec3::new(
                mesh.positions[i],
                mesh.positions[i + 1],
                mesh.positions[i + 2],
            ))
        };
        for tri in mesh.indices.chunks_exact(3) {
            let tri = [tri[0], tri[1], tri[2]];
            if tri
                .iter()
                .any(|&i| i as usize * 3 + 2 >= mesh.positions.len())
            {
                return Err(self.mesh_error(format!(
                    "object `{}` has a vertex index out of range",
                    model.name
                )));
            }
            let p = [pos(tri[0]), pos(tri[1]), pos(tri[2])];
            let ng = (p[1] - p[0]).cross(p[2] - p[0]);
            if !ng.is_finite() || ng.length() <= 0.0 {
                self.dropped += 1;
                continue;
            }
            let ng = ng.normalize();
            let n = has_n.then(|| {
                tri.map(|i| {
                    let i = i as usize * 3;
                    let n = self.normal_xf
                        * Vec3::new(mesh.normals[i], mesh.normals[i + 1], mesh.normals[i + 2]);
                    let n = n.normalize_or_zero();
                    if n == Vec3::ZERO || !n.is_finite() {
                        self.fixed_normals += 1;
                        ng
                    } else {
                        n
                    }
                })
            });
            let uv = has_uv.then(|| {
                tri.map(|i| {
                    let i = i as usize * 2;
                    let uv = Vec2::new(mesh.texcoords[i], mesh.texcoords[i + 1]);
                    if uv.is_finite() {
                        uv
                    } else {
                        Vec2::ZERO
                    }
                })
            });
            b.triangles.push(Triangle { p, n, uv, material });
        }
        Ok(())
    }

    /// The warnings for what was repaired.
    fn warn(&self, b: &mut Builder) {
        if self.dropped > 0 {
            b.warnings.push(format!(
                "{}: dropped {} zero-area triangle(s)",
                self.path.display(),
                self.dropped
            ));
        }
        if self.fixed_normals > 0 {
            b.warnings.push(format!(
                "{}: {} zero or invalid vertex normal(s) replaced by face normals",
                self.path.display(),
                self.fixed_normals
            ));
        }
    }
}

/// The inverse transpose of `xf`'s linear part (normals transform with it).
fn normal_matrix(xf: &Affine3A) -> glam::Mat3 {
    glam::Mat3::from(xf.matrix3).inverse().transpose()
}

/// The scene material for faces without one: MTL defaults (Kd 0.8, illum 1).
fn default_material(b: &mut Builder) -> u32 {
    const NAME: &str = "default:mtl";
    if let Some(&id) = b.by_name.get(NAME) {
        return id;
    }
    let m = MtlMaterial {
        illum: 1,
        ..MtlMaterial::default()
    };
    let fields = mtl_fields(&m);
    b.push_material(MaterialSpec {
        name: NAME.into(),
        source: MaterialSource::Mtl(m),
        overrides: Vec::new(),
        shader_span: None,
        fields,
    })
}

fn mtl_fields(m: &MtlMaterial) -> MaterialFields {
    MaterialFields {
        kd: m.kd,
        ks: m.ks,
        roughness: (2.0 / (m.ns + 2.0)).sqrt().clamp(0.0, 1.0),
        ior: m.ni,
        opacity: m.d,
        emission: m.ke,
    }
}

/// Turns an MTL material into a scene material, checking its textures (a missing or
/// undecodable texture is dropped with a warning).
fn mtl_material(b: &mut Builder, dir: &Path, file_name: &str, m: &tobj::Material) -> MaterialSpec {
    let clean = |c: Option<[f32; 3]>, default: [f32; 3]| {
        let c = c.unwrap_or(default);
        if c.iter().all(|x| x.is_finite()) {
            c.map(|x| x.max(0.0))
        } else {
            default
        }
    };
    let num = |x: Option<f32>, default: f32, lo: f32, hi: f32| {
        x.filter(|x| x.is_finite()).unwrap_or(default).clamp(lo, hi)
    };
    let mut texture = |what: &str, name: &Option<String>| -> Option<PathBuf> {
        let raw = name.as_ref()?;
        let Some(file) = parse_texture_option_string(raw) else {
            b.warnings.push(format!(
                "{file_name}: material `{}`: {what} `{raw}` names no file; ignored",
                m.name
            ));
            return None;
        };
        let path = dir.join(file.replace('\\', "/"));
        if path.exists() {
            b.inputs.push(path.clone());
        }
        match crate::texture::check_image(&path) {
            Ok(()) => Some(path),
            Err(e) => {
                b.warnings.push(format!(
                    "{e} (material `{}` of {file_name}: {what} ignored)",
                    m.name
                ));
                None
            }
        }
    };
    let diffuse_texture = texture("map_Kd", &m.diffuse_texture);
    let default = MtlMaterial::default();
    let normal_texture = texture("map_Bump", &m.normal_texture);
    // Textures the mapping does not use are still checked, so a broken reference is reported.
    let _ = texture("map_Ka", &m.ambient_texture);
    let mtl = MtlMaterial {
        kd: clean(m.diffuse, default.kd),
        ks: clean(m.specular, default.ks),
        ns: num(m.shininess, default.ns, 0.0, 10000.0),
        ni: num(m.optical_density, default.ni, 1e-3, 100.0),
        d: num(m.dissolve, default.d, 0.0, 1.0),
        ke: clean(m.emissive, default.ke),
        illum: m.illumination_model.unwrap_or(default.illum).min(10),
        diffuse_texture,
        normal_texture,
    };
    let fields = mtl_fields(&mtl);
    MaterialSpec {
        name: format!("{file_name}:{}", m.name),
        source: MaterialSource::Mtl(mtl),
        overrides: Vec::new(),
        shader_span: None,
        fields,
    }
}

/// Two triangles for the parallelogram `corner + s·u + t·v`, uv = (s, t).
pub(super) fn quad(corner: Vec3, u: Vec3, v: Vec3, material: u32) -> [Triangle; 2] {
    let p = [corner, corner + u, corner + u + v, corner + v];
    let uv = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
    [
        Triangle {
            p: [p[0], p[1], p[2]],
            n: None,
            uv: Some([uv[0], uv[1], uv[2]]),
            material,
        },
        Triangle {
            p: [p[0], p[2], p[3]],
            n: None,
            uv: Some([uv[0], uv[2], uv[3]]),
            material,
        },
    ]
}

/// The twelve triangles of the box `lo..hi`, wound so normals point outwards.
pub(super) fn cuboid(lo: Vec3, hi: Vec3, material: u32) -> Vec<Triangle> {
    let d = hi - lo;
    let (x, y, z) = (Vec3::X * d.x, Vec3::Y * d.y, Vec3::Z * d.z);
    let faces = [
        (lo, y, x),     // -z
        (lo + z, x, y), // +z
        (lo, z, y),     // -x
        (lo + x, y, z), // +x
        (lo, x, z),     // -y
        (lo + y, z, x), // +y
    ];
    faces
        .iter()
        .flat_map(|&(c, u, v)| quad(c, u, v, material))
        .collect()
}

/// `t` moved by `xf` (normals by its inverse transpose).
pub(super) fn transformed(t: Triangle, xf: &Affine3A) -> Triangle {
    let nm = normal_matrix(xf);
    Triangle {
        p: t.p.map(|p| xf.transform_point3(p)),
        n: t.n.map(|n| n.map(|n| (nm * n).normalize_or_zero())),
        ..t
    }
}

/// The most triangles [`sphere`] makes: two per cell of `rings × 2·rings` (the poles' are
/// degenerate and dropped).
pub(super) fn sphere_triangles(rings: u32) -> u64 {
    rings as u64 * rings as u64 * 4
}

/// Appends to `out` a UV sphere with `rings` latitude bands and `2·rings` longitude segments,
/// smooth normals and uv = (longitude / 2π, latitude / π).
pub(super) fn sphere(out: &mut Vec<Triangle>, c: Vec3, r: f32, rings: u32, material: u32) {
    let segs = rings * 2;
    let vertex = |i: u32, j: u32| -> (Vec3, Vec3, Vec2) {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        let phi = 2.0 * std::f32::consts::PI * j as f32 / segs as f32;
        // Exact poles, so the pole triangles are exactly degenerate and get dropped.
        let (st, ct) = match i {
            0 => (0.0, 1.0),
            _ if i == rings => (0.0, -1.0),
            _ => (theta.sin(), theta.cos()),
        };
        let n = Vec3::new(st * phi.cos(), ct, st * phi.sin());
        (
            c + n * r,
            n,
            Vec2::new(j as f32 / segs as f32, 1.0 - i as f32 / rings as f32),
        )
    };
    for i in 0..rings {
        for j in 0..segs {
            let a = vertex(i, j);
            let b = vertex(i + 1, j);
            let cc = vertex(i + 1, j + 1);
            let d = vertex(i, j + 1);
            for tri in [[a, d, cc], [a, cc, b]] {
                let p = tri.map(|v| v.0);
                if (p[1] - p[0]).cross(p[2] - p[0]).length() > 0.0 {
                    out.push(Triangle {
                        p,
                        n: Some(tri.map(|v| v.1)),
                        uv: Some(tri.map(|v| v.2)),
                        material,
                    });
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texture_options_are_skipped() {
        assert_eq!(
            parse_texture_option_string("a.png").as_deref(),
            Some("a.png")
        );
        assert_eq!(
            parse_texture_option_string("-bm 3 bumpmap.jpg").as_deref(),
            Some("bumpmap.jpg")
        );
        assert_eq!(
            parse_texture_option_string("-s 0.1 0.2 specular.jpg").as_deref(),
            Some("specular.jpg")
        );
        assert_eq!(
            parse_texture_option_string("-imfchan r bumpmap2.jpg -bm 1.5").as_deref(),
            Some("bumpmap2.jpg")
        );
        assert_eq!(
            parse_texture_option_string("-type cube_top specular.jpg").as_deref(),
            Some("specular.jpg")
        );
        assert_eq!(parse_texture_option_string("-bm 3"), None);
    }

    #[test]
    fn sphere_faces_outwards() {
        let mut tris = Vec::new();
        sphere(&mut tris, Vec3::ZERO, 2.0, 8, 0);
        assert!(tris.len() as u64 <= sphere_triangles(8));
        for t in tris {
            let ng = (t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]);
            let centre = (t.p[0] + t.p[1] + t.p[2]) / 3.0;
            assert!(ng.dot(centre) > 0.0, "{t:?}");
        }
    }

    #[test]
    fn cuboid_faces_outwards() {
        let tris = cuboid(Vec3::ZERO, Vec3::ONE, 0);
        assert_eq!(tris.len(), 12);
        for t in tris {
            let ng = (t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]);
            let centre = (t.p[0] + t.p[1] + t.p[2]) / 3.0 - Vec3::splat(0.5);
            assert!(ng.dot(centre) > 0.0, "{t:?}");
        }
    }
}
