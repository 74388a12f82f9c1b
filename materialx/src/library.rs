//! Node definitions (`<nodedef>`) and the node graphs that implement some of them, from
//! MaterialX's own libraries (bundled: `libraries/`, Apache-2.0) and from the document being
//! imported, and the resolution of a node to its definition.

use crate::document::{Document, ElementId};
use crate::types::MxType;
use std::collections::HashMap;
use std::path::Path;
use std::sync::OnceLock;

/// One input of a node definition.
#[derive(Clone, Debug)]
pub struct DefInput {
    /// Its name.
    pub name: String,
    /// Its type.
    pub ty: MxType,
    /// The default value as written (`value=`).
    pub value: Option<String>,
    /// The geometric property standing in when unconnected (`defaultgeomprop="UV0"`).
    pub default_geomprop: Option<String>,
    /// Whether it must be the same for every sample (`uniform="true"`).
    pub uniform: bool,
    /// The unit type of its values (`unittype="angle"`).
    pub unittype: Option<String>,
    /// The unit of its default (`unit="degree"`).
    pub unit: Option<String>,
}

/// One output of a node definition.
#[derive(Clone, Debug)]
pub struct DefOutput {
    /// Its name.
    pub name: String,
    /// Its type.
    pub ty: MxType,
}

/// A node definition.
#[derive(Clone, Debug)]
pub struct NodeDef {
    /// `ND_multiply_color3FA`.
    pub name: String,
    /// The node category it defines (`multiply`).
    pub node: String,
    /// Its version (`version="1.0.1"`), if it has one.
    pub version: Option<String>,
    /// Whether it is the category's default version.
    pub is_default_version: bool,
    /// Inputs, an inherited definition's first (overridden by name).
    pub inputs: Vec<DefInput>,
    /// Outputs.
    pub outputs: Vec<DefOutput>,
    /// The node graph implementing it, if one does (in [`Library::documents`]).
    pub graph: Option<(usize, ElementId)>,
}

impl NodeDef {
    /// The input `name`.
    pub fn input(&self, name: &str) -> Option<&DefInput> {
        self.inputs.iter().find(|i| i.name == name)
    }
    /// The output `name`.
    pub fn output(&self, name: &str) -> Option<&DefOutput> {
        self.outputs.iter().find(|o| o.name == name)
    }
    /// The type of a node using it: its output's, or `multioutput`.
    pub fn node_type(&self) -> MxType {
        match self.outputs.as_slice() {
            [one] => one.ty,
            _ => MxType::MultiOutput,
        }
    }
}

/// The files of the standard library bundled with the importer.
const STANDARD: &[(&str, &str)] = &[
    (
        "libraries/stdlib/stdlib_defs.mtlx",
        include_str!("../libraries/stdlib/stdlib_defs.mtlx"),
    ),
    (
        "libraries/stdlib/stdlib_ng.mtlx",
        include_str!("../libraries/stdlib/stdlib_ng.mtlx"),
    ),
    (
        "libraries/bxdf/open_pbr_surface.mtlx",
        include_str!("../libraries/bxdf/open_pbr_surface.mtlx"),
    ),
    (
        "libraries/bxdf/standard_surface.mtlx",
        include_str!("../libraries/bxdf/standard_surface.mtlx"),
    ),
    (
        "libraries/bxdf/translation/standard_surface_to_open_pbr.mtlx",
        include_str!("../libraries/bxdf/translation/standard_surface_to_open_pbr.mtlx"),
    ),
    (
        "libraries/bxdf/gltf_pbr.mtlx",
        include_str!("../libraries/bxdf/gltf_pbr.mtlx"),
    ),
    (
        "libraries/bxdf/usd_preview_surface.mtlx",
        include_str!("../libraries/bxdf/usd_preview_surface.mtlx"),
    ),
    (
        "libraries/poxel/gltf_pbr_to_open_pbr.mtlx",
        include_str!("../libraries/poxel/gltf_pbr_to_open_pbr.mtlx"),
    ),
    (
        "libraries/poxel/usd_preview_surface_to_open_pbr.mtlx",
        include_str!("../libraries/poxel/usd_preview_surface_to_open_pbr.mtlx"),
    ),
];

/// Node definitions by name and by category, over several documents.
#[derive(Clone, Debug, Default)]
pub struct Library {
    /// The documents the definitions come from.
    pub documents: Vec<Document>,
    defs: Vec<NodeDef>,
    by_name: HashMap<String, usize>,
    by_node: HashMap<String, Vec<usize>>,
}

impl Library {
    /// MaterialX's standard library (parsed once).
    pub fn standard() -> &'static Library {
        static STD: OnceLock<Library> = OnceLock::new();
        STD.get_or_init(|| {
            let docs = STANDARD
                .iter()
                .map(|(path, text)| {
                    Document::parse(Path::new(path), text).expect("the bundled library parses")
                })
                .collect();
            Library::from_documents(docs)
        })
    }

    /// The definitions of `documents`, and the graphs among them that implement them.
    pub fn from_documents(documents: Vec<Document>) -> Library {
        let mut lib = Library {
            documents,
            ..Library::default()
        };
        let mut inherits = Vec::new();
        let mut graphs = Vec::new();
        for (d, doc) in lib.documents.iter().enumerate() {
            for id in doc.children(doc.root()) {
                let e = doc.get(id);
                match e.category.as_str() {
                    "nodedef" => {
                        let def = read_nodedef(doc, id);
                        if let Some(parent) = e.attr("inherit") {
                            inherits.push((lib.defs.len(), parent.to_string()));
                        }
                        lib.by_name.insert(def.name.clone(), lib.defs.len());
                        lib.by_node
                            .entry(def.node.clone())
                            .or_default()
                            .push(lib.defs.len());
                        lib.defs.push(def);
                    }
                    "nodegraph" => {
                        if let Some(def) = e.attr("nodedef") {
                            graphs.push((def.to_string(), (d, id)));
                        }
                    }
                    "implementation" => {
                        if let (Some(def), Some(graph)) = (e.attr("nodedef"), e.attr("nodegraph")) {
                            if let Some(g) = doc.child_of(doc.root(), "nodegraph", graph) {
                                graphs.push((def.to_string(), (d, g)));
                            }
                        }
                    }
                    _ => {}
                }
            }
        }
        for (def, at) in graphs {
            if let Some(&i) = lib.by_name.get(&def) {
                lib.defs[i].graph.get_or_insert(at);
            }
        }
        // Inherited inputs first, the definition's own overriding them by name; an inherited
        // definition's graph implements the heir unless it has its own.
        for (i, parent) in inherits {
            if let Some(&p) = lib.by_name.get(&parent) {
                let base = lib.defs[p].clone();
                let def = &mut lib.defs[i];
                let own = std::mem::take(&mut def.inputs);
                def.inputs = base.inputs;
                for input in own {
                    match def.inputs.iter_mut().find(|b| b.name == input.name) {
                        Some(b) => *b = input,
                        None => def.inputs.push(input),
                    }
                }
                if def.outputs.is_empty() {
                    def.outputs = base.outputs;
                }
                if def.graph.is_none() {
                    def.graph = base.graph;
                }
            }
        }
        lib
    }

    /// The definition named `name`.
    pub fn get(&self, name: &str) -> Option<&NodeDef> {
        self.by_name.get(name).map(|&i| &self.defs[i])
    }

    /// The definitions of category `node`.
    pub fn of_category(&self, node: &str) -> impl Iterator<Item = &NodeDef> {
        self.by_node
            .get(node)
            .into_iter()
            .flatten()
            .map(|&i| &self.defs[i])
    }

    /// Every definition.
    pub fn defs(&self) -> &[NodeDef] {
        &self.defs
    }
}

fn read_nodedef(doc: &Document, id: ElementId) -> NodeDef {
    let e = doc.get(id);
    let mut def = NodeDef {
        name: e.name.clone(),
        node: e.attr("node").unwrap_or("").to_string(),
        version: e.attr("version").map(str::to_string),
        is_default_version: e.attr("isdefaultversion") == Some("true"),
        inputs: Vec::new(),
        outputs: Vec::new(),
        graph: None,
    };
    for c in doc.children(id) {
        let ce = doc.get(c);
        let ty = MxType::from_name(ce.attr("type").unwrap_or(""));
        match ce.category.as_str() {
            "input" => def.inputs.push(DefInput {
                name: ce.name.clone(),
                ty,
                value: ce.attr("value").map(str::to_string),
                default_geomprop: ce.attr("defaultgeomprop").map(str::to_string),
                uniform: ce.attr("uniform") == Some("true"),
                unittype: ce.attr("unittype").map(str::to_string),
                unit: ce.attr("unit").map(str::to_string),
            }),
            "output" => def.outputs.push(DefOutput {
                name: ce.name.clone(),
                ty,
            }),
            _ => {}
        }
    }
    def
}

/// What a node instance asks of its definition: its category, its type, the types of the
/// inputs it sets, an explicit `nodedef=` or `version=`.
#[derive(Clone, Debug)]
pub struct Signature<'a> {
    /// The category (`multiply`).
    pub category: &'a str,
    /// The node's type (`color3`, or `multioutput`).
    pub ty: MxType,
    /// Each input the node sets, with its type.
    pub inputs: Vec<(&'a str, MxType)>,
    /// `nodedef="ND_…"`, if given.
    pub nodedef: Option<&'a str>,
    /// `version="…"`, if given.
    pub version: Option<&'a str>,
}

/// The definition of a node with signature `sig` among `libraries` (searched in order):
/// the explicit `nodedef=`, else the one of its category whose output type is the node's and
/// that has every input the node sets with the node's type for it; of several, the version
/// asked for, else the default version, else the first.
pub fn resolve<'l>(libraries: &[&'l Library], sig: &Signature) -> Result<&'l NodeDef, String> {
    if let Some(name) = sig.nodedef {
        return libraries
            .iter()
            .find_map(|l| l.get(name))
            .ok_or_else(|| format!("no node definition `{name}`"));
    }
    let fits = |d: &NodeDef| {
        d.node_type() == sig.ty
            && sig
                .inputs
                .iter()
                .all(|(n, t)| d.input(n).is_some_and(|i| i.ty == *t))
    };
    let candidates: Vec<&NodeDef> = libraries
        .iter()
        .flat_map(|l| l.of_category(sig.category))
        .filter(|d| fits(d))
        .collect();
    let chosen = match sig.version {
        Some(v) => candidates
            .iter()
            .find(|d| d.version.as_deref() == Some(v))
            .copied(),
        None => candidates
            .iter()
            .find(|d| d.is_default_version)
            .or_else(|| candidates.first())
            .copied(),
    };
    chosen.ok_or_else(|| {
        let any = libraries
            .iter()
            .flat_map(|l| l.of_category(sig.category))
            .count();
        if any == 0 {
            format!(
                "`{}` has no definition in the bundled libraries (MaterialX's standard library \
                 and the OpenPBR, Standard Surface, glTF PBR and UsdPreviewSurface shaders) or \
                 in the document",
                sig.category
            )
        } else {
            let inputs: Vec<String> = sig
                .inputs
                .iter()
                .map(|(n, t)| format!("{n}: {}", crate::types::type_name(*t)))
                .collect();
            format!(
                "no definition of `{}` has type {}{}{}",
                sig.category,
                crate::types::type_name(sig.ty),
                if inputs.is_empty() {
                    ""
                } else {
                    " and inputs "
                },
                inputs.join(", "),
            ) + &sig
                .version
                .map(|v| format!(" at version {v}"))
                .unwrap_or_default()
        }
    })
}
