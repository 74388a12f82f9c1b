//! Materials (`surfacematerial`) to poxel shaders: the surface shader node it names becomes a
//! call of std `open_pbr_surface`, directly for `open_pbr_surface` and through MaterialX's own
//! translation graph (`standard_surface_to_open_pbr_surface`) for `standard_surface`. Inputs
//! the document sets to a value become parameters of the material's shader (run-time
//! parameters at -O0, specialized at -O2); connected inputs become the expressions of their
//! graphs.

use crate::document::{Document, ElementId};
use crate::library::{resolve, Library, NodeDef, Signature};
use crate::translate::{Scope, Translator, Val};
use crate::types::{parse_value, MxType};
use poxel_compiler::builder::{call_args, field, Arg, ShaderBuilder};
use poxel_compiler::{Session, Type};
use std::collections::HashMap;
use std::sync::OnceLock;

/// The parameters of std `open_pbr_surface`: name and type.
fn open_pbr_params() -> &'static [(String, Type)] {
    static PARAMS: OnceLock<Vec<(String, Type)>> = OnceLock::new();
    PARAMS.get_or_init(|| {
        Session::new()
            .std_shaders()
            .into_iter()
            .find(|(name, _)| name == "open_pbr_surface")
            .map(|(_, params)| {
                params
                    .into_iter()
                    .filter_map(|(n, t)| Type::from_name(&t).map(|t| (n, t)))
                    .collect()
            })
            .unwrap_or_default()
    })
}

/// The shader of material `material` (a `surfacematerial` of `doc`), named `shader`; `None`
/// after problems, which `tr` has.
pub(crate) fn material_shader<'a>(
    tr: &mut Translator<'a>,
    doc: &'a Document,
    own: &'a Library,
    material: ElementId,
    shader: &str,
) -> Option<ShaderBuilder> {
    let scope = tr.root_scope(doc);
    let Some(input) = doc.child_of(material, "input", "surfaceshader") else {
        tr.problem(
            &scope,
            material,
            "the material has no `surfaceshader` input".into(),
        );
        return None;
    };
    for other in ["backsurfaceshader", "displacementshader"] {
        if let Some(i) = doc.child_of(material, "input", other) {
            if doc.get(i).attr("nodename").is_some() || doc.get(i).attr("nodegraph").is_some() {
                tr.warn(
                    &doc.place(i),
                    format!(
                        "`{other}` is accepted but ignored: poxel shades the front surface only"
                    ),
                );
            }
        }
    }
    let Some(node_name) = doc.get(input).attr("nodename") else {
        tr.problem(
            &scope,
            input,
            "`surfaceshader` must name a surface shader node (`nodename=`)".into(),
        );
        return None;
    };
    let Some(node) = doc.child(doc.root(), node_name) else {
        tr.problem(&scope, input, format!("no node `{node_name}`"));
        return None;
    };
    let category = doc.get(node).category.clone();
    let libraries = [own, Library::standard()];
    let def = match surface_def(&libraries, doc, node) {
        Ok(d) => d,
        Err(m) => {
            tr.problem(&scope, node, m);
            return None;
        }
    };
    let mut params = Vec::new();
    let values = inputs(tr, &scope, doc, node, def, &mut params);
    let args: Vec<(String, Val)> = match category.as_str() {
        "open_pbr_surface" => values.into_iter().collect(),
        other if translation(other).is_some() => {
            let outputs = tr.expand(&scope, node, translation(other).expect("checked"), values)?;
            outputs
                .into_iter()
                .filter_map(|(name, v)| name.strip_suffix("_out").map(|n| (n.to_string(), v)))
                .collect()
        }
        other => {
            tr.problem(
                &scope,
                node,
                format!(
                    "surface shader `{other}` ({}) is not supported (open_pbr_surface, standard_surface, gltf_pbr and UsdPreviewSurface are)",
                    def.name
                ),
            );
            return None;
        }
    };
    if !tr.problems.is_empty() {
        return None;
    }
    let known = open_pbr_params();
    let mut call_list = Vec::new();
    let mut sorted: Vec<(String, Val)> = args;
    sorted.sort_by_key(|(n, _)| known.iter().position(|(k, _)| k == n));
    for (name, v) in sorted {
        match known.iter().find(|(k, _)| *k == name) {
            Some((_, ty)) => {
                let e = if *ty == Type::Float && v.ty == MxType::Integer {
                    poxel_compiler::builder::call("float", [v.e])
                } else {
                    v.e
                };
                call_list.push(Arg::named(&name, e));
            }
            None => tr.warn(&doc.place(node), ignored(&name)),
        }
    }
    let mut b = ShaderBuilder::new(shader);
    for (name, ty, default) in params {
        b = b.param(&name, ty, Some(default));
    }
    for (local, e) in std::mem::take(&mut tr.lets) {
        b = b.let_(&local, e);
    }
    Some(b.run(call_args("open_pbr_surface", call_list)))
}

/// The translation of surface shader `category` to `open_pbr_surface` inputs: upstream's
/// for `standard_surface`, poxel's own (`libraries/poxel/`) for `gltf_pbr` and
/// `UsdPreviewSurface`.
fn translation(category: &str) -> Option<&'static NodeDef> {
    let name = match category {
        "standard_surface" => "ND_standard_surface_to_open_pbr_surface",
        "gltf_pbr" => "ND_gltf_pbr_to_open_pbr_surface",
        "UsdPreviewSurface" => "ND_UsdPreviewSurface_to_open_pbr_surface",
        _ => return None,
    };
    Library::standard().get(name)
}

/// The warning for an input of the surface std `open_pbr_surface` does not have.
fn ignored(name: &str) -> String {
    format!(
        "input `{name}` is accepted but ignored: poxel's open_pbr_surface does not read it (see docs/openpbr.md)"
    )
}

fn surface_def<'l>(
    libraries: &[&'l Library],
    doc: &Document,
    node: ElementId,
) -> Result<&'l NodeDef, String> {
    let e = doc.get(node);
    let inputs = doc
        .children(node)
        .into_iter()
        .filter(|&c| doc.get(c).category == "input")
        .map(|c| {
            let ce = doc.get(c);
            (
                ce.name.as_str(),
                MxType::from_name(ce.attr("type").unwrap_or("")),
            )
        })
        .collect();
    resolve(
        libraries,
        &Signature {
            category: &e.category,
            ty: MxType::from_name(e.attr("type").unwrap_or("")),
            inputs,
            nodedef: e.attr("nodedef"),
            version: e.attr("version"),
        },
    )
}

/// The values of the surface node's inputs: a connected input's graph, a value written in
/// the document as a parameter of the material's shader (added to `params`), and, for the
/// inputs the document leaves unset, the definition's default (only where a translation
/// graph needs it: `open_pbr_surface`'s unset inputs keep std's defaults, which are
/// MaterialX's).
fn inputs<'a>(
    tr: &mut Translator<'a>,
    scope: &Scope<'a>,
    doc: &'a Document,
    node: ElementId,
    def: &NodeDef,
    params: &mut Vec<(String, Type, poxel_compiler::builder::E)>,
) -> HashMap<String, Val> {
    let direct = doc.get(node).category == "open_pbr_surface";
    let mut values = HashMap::new();
    let known = open_pbr_params();
    for input in &def.inputs {
        let Some(ty) = input.ty.poxel() else {
            continue;
        };
        let given = doc.child_of(node, "input", &input.name);
        // What reads the inputs: std open_pbr_surface's parameters, or the translation
        // graph's inputs (standard_surface's `normal`, `tangent`, `coat_normal` it has not).
        let read = if direct {
            known.iter().any(|(k, _)| *k == input.name)
        } else {
            translation(&doc.get(node).category).is_some_and(|t| t.input(&input.name).is_some())
        };
        if !read {
            if let Some(i) = given {
                tr.warn(&doc.place(i), ignored(&input.name));
            }
            continue;
        }
        let connected = given.is_some_and(|i| {
            let e = doc.get(i);
            e.attr("nodename").is_some()
                || e.attr("nodegraph").is_some()
                || e.attr("interfacename").is_some()
        });
        let value = given.and_then(|i| doc.get(i).attr("value"));
        if connected {
            if let Some(v) = tr.connection(scope, given.expect("connected"), input.ty) {
                values.insert(input.name.clone(), v);
            }
        } else if let (Some(text), false) = (value, ty == Type::Str) {
            match parse_value(input.ty, text) {
                Ok((default, _)) => {
                    params.push((input.name.clone(), ty, default));
                    values.insert(
                        input.name.clone(),
                        Val::number(input.ty, field(&input.name)),
                    );
                }
                Err(m) => tr.problem(scope, given.expect("given"), m),
            }
        } else if !direct {
            if let Some(text) = &input.value {
                if let Ok((e, _)) = parse_value(input.ty, text) {
                    values.insert(
                        input.name.clone(),
                        Val::written(input.ty, e, Some(text.clone())),
                    );
                }
            }
        }
    }
    values
}
