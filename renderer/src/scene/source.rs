//! Scene materials as poxel source: an MTL material becomes an expression over std shaders
//! ([`mtl_source`], the mapping `docs/scenes.md` describes), and a scene's shader string
//! keeps its place in the scene file so that diagnostics point there ([`shader_source`]).
//! [`crate::prepare`] compiles them.

use super::{MaterialSource, MaterialSpec, MtlMaterial, Scene};
use poxel_compiler::ExprOrigin;
use std::fmt::Write;
use std::path::Path;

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

/// The poxel source of the shader an MTL material maps to (`docs/scenes.md`):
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

/// The poxel source of material `spec` of `scene` and where it is: a scene shader string at
/// its place in the scene file (`scene_file`, the file's number in the compiler session), an
/// MTL material's [`mtl_source`] standalone.
pub fn shader_source(scene: &Scene, scene_file: u32, spec: &MaterialSpec) -> (String, ExprOrigin) {
    match &spec.source {
        MaterialSource::Expr(e) => (e.clone(), expr_origin(scene, scene_file, spec, e)),
        MaterialSource::Mtl(mtl) => (mtl_source(mtl), ExprOrigin::Standalone),
        // The document's material, as the session has it from the imported graph.
        MaterialSource::MaterialX { material, .. } => (material.clone(), ExprOrigin::Standalone),
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mtl_source_follows_the_documented_mapping() {
        let m = MtlMaterial {
            kd: [0.5, 0.25, 1.0],
            ..MtlMaterial::default()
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
