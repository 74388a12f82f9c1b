//! MaterialX documents (`.mtlx`, MaterialX 1.38/1.39) to poxel shader graphs.
//!
//! A document is read with its includes ([`document`]); each node resolves to its node
//! definition in the document or in MaterialX's own standard library, bundled from upstream
//! ([`library`]); nodes MaterialX defines by a node graph are expanded from that graph, the
//! others are poxel's implementations of MaterialX's code ([`nodes`]); each material
//! (`surfacematerial`) becomes one shader calling std `open_pbr_surface` (`surface.rs`). The
//! result is a [`builder::Graph`](poxel_compiler::builder::Graph) the compiler checks like a
//! file.
//!
//! ```
//! let text = r#"<?xml version="1.0"?>
//! <materialx version="1.39">
//!   <surfacematerial name="Red" type="material">
//!     <input name="surfaceshader" type="surfaceshader" nodename="red_surface" />
//!   </surfacematerial>
//!   <open_pbr_surface name="red_surface" type="surfaceshader">
//!     <input name="base_color" type="color3" value="0.8, 0.1, 0.1" />
//!   </open_pbr_surface>
//! </materialx>"#;
//! let doc = poxel_materialx::Document::parse("red.mtlx".as_ref(), text).unwrap();
//! let imported = poxel_materialx::import(&doc).unwrap();
//! assert_eq!(imported.materials[0].name, "Red");
//! let mut session = poxel_compiler::Session::new();
//! session.add_graph("red.mtlx", &imported.graph).unwrap();
//! assert!(session.lower(&imported.materials[0].material, &[]).is_ok());
//! ```

pub mod document;
pub mod error;
pub mod library;
pub mod nodes;
mod noise;
mod surface;
mod translate;
pub mod types;

pub use document::Document;
pub use error::{ImportError, Place, Problem};
pub use library::Library;

use poxel_compiler::builder::{call, Graph};
use std::path::{Path, PathBuf};

/// One material of a document, as poxel has it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Material {
    /// Its name in the document.
    pub name: String,
    /// The poxel material (`material NAME = SHADER();`).
    pub material: String,
    /// The shader the material runs; its parameters are the inputs the document sets.
    pub shader: String,
}

/// One `materialassign` of a look: a material of the document and the geometry it goes to.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Assignment {
    /// The material's name in the document.
    pub material: String,
    /// The geometry names (`geom="/a, /b"`, or a collection's `includegeom`), each without
    /// its leading `/`.
    pub geoms: Vec<String>,
    /// Where the assignment is.
    pub place: Place,
}

/// A `look`: materials assigned to geometry.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Look {
    /// Its name.
    pub name: String,
    /// Its assignments, in document order.
    pub assignments: Vec<Assignment>,
}

/// A document's materials as poxel items.
#[derive(Clone, Debug)]
pub struct Imported {
    /// The shaders and materials.
    pub graph: Graph,
    /// Each material, in document order.
    pub materials: Vec<Material>,
    /// The document's looks.
    pub looks: Vec<Look>,
    /// Inputs accepted but ignored, each said once, with its place.
    pub warnings: Vec<String>,
    /// Every file read (the document and its includes).
    pub files: Vec<PathBuf>,
}

impl Imported {
    /// The look named `name`; with `None`, the only one.
    pub fn look(&self, name: Option<&str>, file: &Path) -> Result<&Look, ImportError> {
        let names = || {
            self.looks
                .iter()
                .map(|l| format!("`{}`", l.name))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let missing = |message: String| ImportError::NoMaterial {
            file: file.to_path_buf(),
            message,
        };
        match name {
            Some(n) => self
                .looks
                .iter()
                .find(|l| l.name == n)
                .ok_or_else(|| missing(format!("no look `{n}` (the document has {})", names()))),
            None => match self.looks.as_slice() {
                [one] => Ok(one),
                [] => Err(missing("the document has no look".into())),
                _ => Err(missing(format!(
                    "the document has several looks: name one of {}",
                    names()
                ))),
            },
        }
    }

    /// The material named `name` in the document; with `None`, the only one.
    pub fn material(&self, name: Option<&str>, file: &Path) -> Result<&Material, ImportError> {
        let names = || {
            self.materials
                .iter()
                .map(|m| format!("`{}`", m.name))
                .collect::<Vec<_>>()
                .join(", ")
        };
        match name {
            Some(n) => {
                self.materials
                    .iter()
                    .find(|m| m.name == n)
                    .ok_or_else(|| ImportError::NoMaterial {
                        file: file.to_path_buf(),
                        message: format!("no material `{n}` (the document has {})", names()),
                    })
            }
            None => match self.materials.as_slice() {
                [one] => Ok(one),
                [] => Err(ImportError::NoMaterial {
                    file: file.to_path_buf(),
                    message: "the document has no material (surfacematerial)".into(),
                }),
                _ => Err(ImportError::NoMaterial {
                    file: file.to_path_buf(),
                    message: format!(
                        "the document has several materials: name one of {}",
                        names()
                    ),
                }),
            },
        }
    }
}

/// Reads and imports the document at `path`.
pub fn import_file(path: &Path) -> Result<Imported, ImportError> {
    import(&Document::load(path)?)
}

/// Every material of `doc`, or every node and input that cannot be translated.
pub fn import(doc: &Document) -> Result<Imported, ImportError> {
    let own = Library::from_documents(vec![doc.clone()]);
    let mut graph = Graph::new();
    let mut materials = Vec::new();
    let mut problems = Vec::new();
    let mut warnings = Vec::new();
    let mut used = std::collections::HashSet::new();
    for id in doc.children(doc.root()) {
        let e = doc.get(id);
        if e.category != "surfacematerial" {
            continue;
        }
        let base = identifier(&e.name);
        let mut material = base.clone();
        let mut k = 1;
        while !used.insert(material.clone()) {
            k += 1;
            material = format!("{base}_{k}");
        }
        let shader = format!("mx_{material}");
        let mut tr = translate::Translator::new(&own, &format!("{shader}_"));
        let built = surface::material_shader(&mut tr, doc, &own, id, &shader);
        problems.append(&mut tr.problems);
        warnings.append(&mut tr.warnings);
        if let Some(b) = built {
            graph.shader(b);
            graph.material(&material, call(&shader, []));
            materials.push(Material {
                name: e.name.clone(),
                material,
                shader,
            });
        }
    }
    let looks = looks(doc, &materials, &mut problems);
    if !problems.is_empty() {
        return Err(ImportError::Unsupported { problems });
    }
    Ok(Imported {
        graph,
        materials,
        looks,
        warnings,
        files: doc.files().to_vec(),
    })
}

/// One output of a document, as a shader that writes it to `C` (and the fourth component of
/// a `color4` or `vector4` to `opacity`) ([`bake_graph`]).
#[derive(Clone, Debug)]
pub struct Bake {
    /// The shader (`shader`) and what it needs.
    pub graph: Graph,
    /// The shader's name.
    pub shader: String,
    /// The output's type.
    pub ty: types::MxType,
    /// Inputs accepted but ignored, each said once.
    pub warnings: Vec<String>,
}

/// The output `path` of `doc` — `NODEGRAPH/OUTPUT`, a top-level `<output>`, or a top-level
/// node (its first output) — as a shader writing it to `C`: a float to every channel, a
/// `vector2` to red and green, a `vector3` or `color3` to all three; a `color4` or
/// `vector4` its first three components to `C` and its fourth to `opacity`.
pub fn bake_graph(doc: &Document, path: &str) -> Result<Bake, ImportError> {
    let own = Library::from_documents(vec![doc.clone()]);
    let shader = "mx_bake".to_string();
    let mut tr = translate::Translator::new(&own, "mx_bake_");
    let scope = tr.root_scope(doc);
    let root = doc.root();
    let not_found = |message: String| ImportError::NoMaterial {
        file: doc.file(doc.get(root).file).to_path_buf(),
        message,
    };
    let value = match path.split_once('/') {
        Some((graph, output)) => {
            let g = doc
                .child_of(root, "nodegraph", graph)
                .ok_or_else(|| not_found(format!("no node graph `{graph}`")))?;
            let o = doc
                .child_of(g, "output", output)
                .ok_or_else(|| not_found(format!("node graph `{graph}` has no output `{output}`")))?;
            let ty = types::MxType::from_name(doc.get(o).attr("type").unwrap_or(""));
            tr.graph_output_of(&scope, g, o, ty)
        }
        None => match doc.child(root, path) {
            Some(o) if doc.get(o).category == "output" => {
                let ty = types::MxType::from_name(doc.get(o).attr("type").unwrap_or(""));
                tr.connection(&scope, o, ty).unwrap_or_else(|| tr.zero(ty))
            }
            Some(n) if !matches!(doc.get(n).category.as_str(), "nodegraph" | "nodedef") => {
                // A multi-output node's first output, of whatever type it has.
                let ty = match types::MxType::from_name(doc.get(n).attr("type").unwrap_or("")) {
                    types::MxType::MultiOutput => types::MxType::Other,
                    ty => ty,
                };
                tr.node_output(&scope, n, None, ty)
            }
            _ => {
                return Err(not_found(format!(
                    "no output or node `{path}` (name `NODEGRAPH/OUTPUT`, a top-level output or a top-level node)"
                )))
            }
        },
    };
    if !tr.problems.is_empty() {
        return Err(ImportError::Unsupported {
            problems: std::mem::take(&mut tr.problems),
        });
    }
    let e = value.e.clone();
    let colour = match value.ty {
        types::MxType::Color3 | types::MxType::Color4 => e,
        types::MxType::Float => call("color", [e]),
        types::MxType::Integer => call("color", [call("float", [e])]),
        types::MxType::Boolean => call(
            "color",
            [call(
                "select",
                [
                    e,
                    poxel_compiler::builder::float(1.0),
                    poxel_compiler::builder::float(0.0),
                ],
            )],
        ),
        types::MxType::Vector2 => call(
            "color",
            [
                e.clone().swizzle("x"),
                e.swizzle("y"),
                poxel_compiler::builder::float(0.0),
            ],
        ),
        types::MxType::Vector3 | types::MxType::Vector4 => call(
            "color",
            [
                e.clone().swizzle("x"),
                e.clone().swizzle("y"),
                e.swizzle("z"),
            ],
        ),
        other => {
            return Err(ImportError::Unsupported {
                problems: vec![Problem {
                    place: doc.place(root),
                    path: path.to_string(),
                    message: format!(
                        "a {} output cannot be baked (poxel holds no such value)",
                        types::type_name(other)
                    ),
                }],
            })
        }
    };
    let mut b = poxel_compiler::builder::ShaderBuilder::new(&shader);
    for (local, e) in std::mem::take(&mut tr.lets) {
        b = b.let_(&local, e);
    }
    b = b.assign("C", colour);
    if let Some(w) = value.w.clone() {
        b = b.assign("opacity", w);
    }
    let mut graph = Graph::new();
    graph.shader(b);
    Ok(Bake {
        graph,
        shader,
        ty: value.ty,
        warnings: tr.warnings,
    })
}

/// Whether the importer translates a node of definition `nodedef` (a definition of
/// MaterialX's standard library), and why not: the definition's node alone, all its inputs
/// at their defaults, translated as in a document. Outputs of types poxel does not hold
/// (matrices, BSDFs) are not translated.
pub fn supports(nodedef: &str) -> Result<(), String> {
    let def = Library::standard()
        .get(nodedef)
        .ok_or_else(|| format!("no definition `{nodedef}`"))?;
    let out_ty = def.node_type();
    let type_attr = if out_ty == types::MxType::MultiOutput {
        "multioutput".to_string()
    } else {
        types::type_name(out_ty).to_string()
    };
    let outputs: String = def
        .outputs
        .iter()
        .map(|o| {
            format!(
                "<output name=\"{0}\" type=\"{1}\" nodename=\"n\" output=\"{0}\" />",
                o.name,
                types::type_name(o.ty)
            )
        })
        .collect();
    let text = format!(
        "<?xml version=\"1.0\"?><materialx version=\"1.39\"><nodegraph name=\"g\">\
         <{node} name=\"n\" type=\"{type_attr}\" nodedef=\"{nodedef}\" />{outputs}</nodegraph></materialx>",
        node = def.node,
    );
    let doc = Document::parse(Path::new(nodedef), &text).map_err(|e| e.to_string())?;
    let own = Library::default();
    let mut tr = translate::Translator::new(&own, "t");
    let scope = tr.root_scope(&doc);
    let graph = doc.child(doc.root(), "g").expect("the graph");
    for o in &def.outputs {
        if !o.ty.held() {
            return Err(format!(
                "its output `{}` is a {}",
                o.name,
                types::type_name(o.ty)
            ));
        }
        let output = doc.child_of(graph, "output", &o.name).expect("the output");
        tr.graph_output_of(&scope, graph, output, o.ty);
    }
    match tr.problems.first() {
        None => Ok(()),
        Some(p) => Err(p.message.clone()),
    }
}

/// The looks of `doc`: each `materialassign` with its material (one of `materials`) and its
/// geometry (`geom`, or the `includegeom` of the `collection` it names).
fn looks(doc: &Document, materials: &[Material], problems: &mut Vec<Problem>) -> Vec<Look> {
    let root = doc.root();
    let split = |list: &str| -> Vec<String> {
        list.split(',')
            .map(|g| g.trim().trim_start_matches('/').to_string())
            .filter(|g| !g.is_empty())
            .collect()
    };
    let mut out = Vec::new();
    for id in doc.children(root) {
        let e = doc.get(id);
        if e.category != "look" {
            continue;
        }
        let mut look = Look {
            name: e.name.clone(),
            assignments: Vec::new(),
        };
        for a in doc.children(id) {
            let ae = doc.get(a);
            if ae.category != "materialassign" {
                continue;
            }
            let mut problem = |message: String| {
                problems.push(Problem {
                    place: doc.place(a),
                    path: format!("{}/{}", e.name, ae.name),
                    message,
                })
            };
            let Some(material) = ae.attr("material") else {
                problem("a materialassign without `material`".into());
                continue;
            };
            if !materials.iter().any(|m| m.name == material) {
                problem(format!("no material `{material}` in the document"));
                continue;
            }
            let mut geoms = ae.attr("geom").map(split).unwrap_or_default();
            if let Some(c) = ae.attr("collection") {
                match doc.child_of(root, "collection", c) {
                    Some(ce) => {
                        let ce = doc.get(ce);
                        geoms.extend(ce.attr("includegeom").map(split).unwrap_or_default());
                        if ce.attr("excludegeom").is_some()
                            || ce.attr("includecollection").is_some()
                        {
                            problem(format!("collection `{c}`: only `includegeom` is supported"));
                        }
                    }
                    None => problem(format!("no collection `{c}`")),
                }
            }
            look.assignments.push(Assignment {
                material: material.to_string(),
                geoms,
                place: doc.place(a),
            });
        }
        out.push(look);
    }
    out
}

/// `name` as a poxel identifier: letters, digits and `_`, not starting with a digit.
fn identifier(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, '_');
    }
    s
}
