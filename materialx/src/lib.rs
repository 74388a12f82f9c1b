//! MaterialX documents (`.mtlx`, MaterialX 1.38/1.39) to poxel shader graphs.
//!
//! A document is read with its includes ([`document`]); each node resolves to its node
//! definition in the document or in MaterialX's own standard library, bundled from upstream
//! ([`library`]); nodes MaterialX defines by a node graph are expanded from that graph, the
//! others are poxel's implementations of MaterialX's code ([`nodes`]); each material
//! (`surfacematerial`) becomes one shader calling std `open_pbr_surface` ([`surface`]). The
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

/// A document's materials as poxel items.
#[derive(Clone, Debug)]
pub struct Imported {
    /// The shaders and materials.
    pub graph: Graph,
    /// Each material, in document order.
    pub materials: Vec<Material>,
    /// Inputs accepted but ignored, each said once, with its place.
    pub warnings: Vec<String>,
    /// Every file read (the document and its includes).
    pub files: Vec<PathBuf>,
}

impl Imported {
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
    if !problems.is_empty() {
        return Err(ImportError::Unsupported { problems });
    }
    Ok(Imported {
        graph,
        materials,
        warnings,
        files: doc.files().to_vec(),
    })
}

/// Whether the importer translates a node of definition `nodedef` (a definition of
/// MaterialX's standard library), and why not: the definition's node alone, all its inputs
/// at their defaults, translated as in a document. Outputs of types poxel does not hold
/// (`color4`, matrices, BSDFs) are not translated.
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
        if o.ty.poxel().is_none() {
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
