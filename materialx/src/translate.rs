//! Node graphs to poxel expressions: each node output the importer evaluates becomes one
//! `let` of the material's shader, in dependency order; a node is translated by its
//! definition's node graph when MaterialX defines it by one (expanded with the node's inputs
//! bound to the graph's interface), else by poxel's implementation of the node
//! ([`crate::nodes`]).

use crate::document::{Document, ElementId};
use crate::error::{Place, Problem};
use crate::library::{resolve, DefInput, Library, NodeDef, Signature};
use crate::nodes;
use crate::types::{parse_value, type_name, MxType};
use poxel_compiler::builder::{call, field, float, string, E};
use std::collections::{HashMap, HashSet};
use std::path::Path;
use std::rc::Rc;

/// How deep node graphs may nest as they are expanded (a graph-defined node inside the graph
/// of another, …), and how many expansions one material may need: guards against a document
/// whose definitions refer to each other.
pub const MAX_DEPTH: usize = 64;
/// The most `let`s one material's shader may hold.
pub const MAX_LETS: usize = 1 << 16;

/// A value in a graph: its MaterialX type and the poxel expression holding it (for strings
/// and file names, also the text); a four-component value is two expressions, its first
/// three components and its fourth ([`crate::types`]).
#[derive(Clone, Debug)]
pub struct Val {
    /// The MaterialX type.
    pub ty: MxType,
    /// The expression (a local, a literal or a field); of a `color4` or `vector4`, its first
    /// three components (a `color` or `vec3`).
    pub e: E,
    /// The fourth component of a `color4` or `vector4` (a `float`); `None` for other types.
    pub w: Option<E>,
    /// The text of a value written in the document (a string, a file name, a number): what
    /// uniform inputs are read from.
    pub text: Option<String>,
    /// The colour space of a file name (its `colorspace`, or the nearest enclosing one).
    pub colorspace: Option<String>,
}

impl Val {
    /// A number or vector computed in the graph.
    pub fn number(ty: MxType, e: E) -> Val {
        Val::written(ty, e, None)
    }

    /// A value with the text it was written as (`None`: computed).
    pub fn written(ty: MxType, e: E, text: Option<String>) -> Val {
        Val {
            ty,
            e,
            w: None,
            text,
            colorspace: None,
        }
    }

    /// A four-component value computed in the graph: its first three components `e` and
    /// its fourth `w`.
    pub fn four(ty: MxType, e: E, w: E) -> Val {
        Val {
            w: Some(w),
            ..Val::number(ty, e)
        }
    }

    /// A value parsed from `text` ([`parse_value`]), with its text.
    fn parsed(ty: MxType, (e, w): (E, Option<E>), text: &str) -> Val {
        Val {
            w,
            ..Val::written(ty, e, Some(text.trim().to_string()))
        }
    }

    /// The first three components of a four-component value, as a value of their own; any
    /// other value as it is.
    pub fn first_three(&self) -> Val {
        match self.ty.first_three() {
            Some(ty) => Val::number(ty, self.e.clone()),
            None => self.clone(),
        }
    }

    /// The fourth component of a four-component value, as a `float`; any other value as it
    /// is.
    pub fn fourth(&self) -> Val {
        match &self.w {
            Some(w) => Val::number(MxType::Float, w.clone()),
            None => self.clone(),
        }
    }
}

/// A node's outputs by name, in its definition's order.
type Outputs = Rc<Vec<(String, Val)>>;

/// Where names in a graph are looked up: the graph's element (a node graph, or the document
/// root) and what its interface names (`interfacename=`) are bound to.
#[derive(Clone)]
pub(crate) struct Scope<'a> {
    key: usize,
    doc: &'a Document,
    graph: ElementId,
    interface: Interface<'a>,
    path: String,
    depth: usize,
    /// The node of the imported document this scope expands (a definition's graph, or
    /// graphs within it), where messages about its insides point.
    origin: Option<Place>,
}

impl Scope<'_> {
    /// Where element `id` of the scope's document is, or, inside a definition's graph, the
    /// node of the imported document that graph expands.
    pub fn place(&self, id: ElementId) -> Place {
        self.origin.clone().unwrap_or_else(|| self.doc.place(id))
    }
}

#[derive(Clone)]
enum Interface<'a> {
    /// The document's top level: no interface.
    None,
    /// A node graph of the document: its own `<input>`s, read in the enclosing scope.
    Inputs(Rc<Scope<'a>>),
    /// A definition's graph expanded for one node: that node's inputs.
    Bound(Rc<HashMap<String, Val>>),
}

/// The state of one material's translation.
pub(crate) struct Translator<'a> {
    libraries: [&'a Library; 2],
    /// The `let`s made so far, in order.
    pub lets: Vec<(String, E)>,
    /// Each node's outputs per scope (`None`: it had a problem).
    done: HashMap<(usize, ElementId), Option<Outputs>>,
    /// The scope of each node graph of the document, per enclosing scope.
    graph_scopes: HashMap<(usize, ElementId), usize>,
    active: HashSet<(usize, ElementId)>,
    /// What cannot be translated.
    pub problems: Vec<Problem>,
    /// Warnings, each once.
    pub warnings: Vec<String>,
    warned: HashSet<String>,
    next_scope: usize,
    prefix: String,
}

impl<'a> Translator<'a> {
    /// A translator resolving nodes against `own` (the document's definitions), then
    /// MaterialX's standard library; locals are named `prefix` + a number.
    pub fn new(own: &'a Library, prefix: &str) -> Translator<'a> {
        Translator {
            libraries: [own, Library::standard()],
            lets: Vec::new(),
            done: HashMap::new(),
            graph_scopes: HashMap::new(),
            active: HashSet::new(),
            problems: Vec::new(),
            warnings: Vec::new(),
            warned: HashSet::new(),
            next_scope: 0,
            prefix: prefix.to_string(),
        }
    }

    /// The top-level scope of `doc`.
    pub fn root_scope(&mut self, doc: &'a Document) -> Scope<'a> {
        self.scope(doc, doc.root(), Interface::None, String::new(), 0)
    }

    fn scope(
        &mut self,
        doc: &'a Document,
        graph: ElementId,
        interface: Interface<'a>,
        path: String,
        depth: usize,
    ) -> Scope<'a> {
        self.next_scope += 1;
        Scope {
            key: self.next_scope,
            doc,
            graph,
            interface,
            path,
            depth,
            origin: None,
        }
    }

    /// Records a problem at element `id` of `scope`'s document.
    pub fn problem(&mut self, scope: &Scope<'a>, id: ElementId, message: String) {
        let problem = Problem {
            place: scope.place(id),
            path: element_path(scope, id),
            message,
        };
        if !self.problems.contains(&problem) {
            self.problems.push(problem);
        }
    }

    /// Warns once with `message`.
    pub fn warn(&mut self, place: &Place, message: String) {
        let text = format!("{place}: {message}");
        if self.warned.insert(message) {
            self.warnings.push(text);
        }
    }

    /// Binds `e` to a new local and returns the local.
    pub fn bind(&mut self, e: E) -> E {
        let name = format!("{}{}", self.prefix, self.lets.len());
        self.lets.push((name.clone(), e));
        field(&name)
    }

    /// The value an `<input>` or `<output>` element of `scope` is connected to or holds, as
    /// type `ty`; `None` when it has neither a connection nor a value.
    pub fn connection(&mut self, scope: &Scope<'a>, id: ElementId, ty: MxType) -> Option<Val> {
        let doc = scope.doc;
        let e = doc.get(id);
        if let Some(node) = e.attr("nodename") {
            let output = e.attr("output");
            let Some(n) = doc.child(scope.graph, node) else {
                self.problem(scope, id, format!("no node `{node}` in this graph"));
                return Some(self.zero(ty));
            };
            return Some(self.node_output(scope, n, output, ty));
        }
        if let Some(graph) = e.attr("nodegraph") {
            let Some(g) = doc.child_of(doc.root(), "nodegraph", graph) else {
                self.problem(scope, id, format!("no node graph `{graph}`"));
                return Some(self.zero(ty));
            };
            let output = e.attr("output");
            return Some(self.graph_output(scope, g, output, ty, id));
        }
        if let Some(name) = e.attr("interfacename") {
            return Some(self.interface(scope, name, ty, id));
        }
        let text = e.attr("value")?;
        Some(self.literal(scope, id, ty, text))
    }

    /// A value written in the document at `id`: a number or vector, a string, or a file name
    /// (with the `fileprefix` that applies, made absolute against the directory of the file
    /// it is written in, and the colour space that applies).
    fn literal(&mut self, scope: &Scope<'a>, id: ElementId, ty: MxType, text: &str) -> Val {
        match ty {
            MxType::String => Val::written(ty, string(text), Some(text.to_string())),
            MxType::Filename => {
                let mut name = text.to_string();
                if let Some(prefix) = scope.doc.inherited(id, "fileprefix") {
                    name = format!("{prefix}{name}");
                }
                if !name.is_empty() && Path::new(&name).is_relative() {
                    name = scope.doc.dir_of(id).join(&name).display().to_string();
                }
                Val {
                    colorspace: scope.doc.inherited(id, "colorspace").map(str::to_string),
                    ..Val::written(ty, string(&name), Some(name))
                }
            }
            _ => match parse_value(ty, text) {
                Ok(parsed) => Val::parsed(ty, parsed, text),
                Err(m) => {
                    self.problem(scope, id, m);
                    self.zero(ty)
                }
            },
        }
    }

    /// A value of type `ty` standing in where none could be made (its problem recorded).
    pub fn zero(&self, ty: MxType) -> Val {
        if let Some(three) = ty.first_three() {
            let zero = three.splat(float(0.0)).expect("a three-component type");
            return Val::four(ty, zero, float(0.0));
        }
        let e = match ty {
            MxType::Integer => poxel_compiler::builder::int(0),
            MxType::Boolean => poxel_compiler::builder::boolean(false),
            MxType::String | MxType::Filename => poxel_compiler::builder::string(""),
            _ => ty.splat(float(0.0)).unwrap_or_else(|| float(0.0)),
        };
        Val::written(
            ty,
            e,
            matches!(ty, MxType::String | MxType::Filename).then(String::new),
        )
    }

    fn interface(&mut self, scope: &Scope<'a>, name: &str, ty: MxType, at: ElementId) -> Val {
        match &scope.interface {
            Interface::Bound(values) => match values.get(name) {
                Some(v) => v.clone(),
                None => {
                    self.problem(scope, at, format!("the interface has no input `{name}`"));
                    self.zero(ty)
                }
            },
            Interface::Inputs(outer) => {
                let outer = Rc::clone(outer);
                match scope.doc.child_of(scope.graph, "input", name) {
                    Some(input) => match self.connection(&outer, input, ty) {
                        Some(v) => v,
                        None => {
                            self.problem(
                                scope,
                                input,
                                format!("the graph's input `{name}` has no value"),
                            );
                            self.zero(ty)
                        }
                    },
                    None => {
                        self.problem(scope, at, format!("the graph has no input `{name}`"));
                        self.zero(ty)
                    }
                }
            }
            Interface::None => {
                self.problem(
                    scope,
                    at,
                    format!("`interfacename=\"{name}\"` outside a node graph"),
                );
                self.zero(ty)
            }
        }
    }

    /// Output element `output` of the document's node graph `graph`, as type `ty`.
    pub fn graph_output_of(
        &mut self,
        scope: &Scope<'a>,
        graph: ElementId,
        output: ElementId,
        ty: MxType,
    ) -> Val {
        let name = scope.doc.get(output).name.clone();
        self.graph_output(scope, graph, Some(&name), ty, output)
    }

    /// Output `output` (or the only one) of the document's node graph `graph`.
    fn graph_output(
        &mut self,
        scope: &Scope<'a>,
        graph: ElementId,
        output: Option<&str>,
        ty: MxType,
        at: ElementId,
    ) -> Val {
        let doc = scope.doc;
        let outputs: Vec<ElementId> = doc
            .children(graph)
            .into_iter()
            .filter(|&c| doc.get(c).category == "output")
            .collect();
        let chosen = match output {
            Some(name) => outputs.iter().copied().find(|&o| doc.get(o).name == name),
            None if outputs.len() == 1 => Some(outputs[0]),
            None => None,
        };
        let Some(out) = chosen else {
            let name = &doc.get(graph).name;
            self.problem(
                scope,
                at,
                match output {
                    Some(o) => format!("node graph `{name}` has no output `{o}`"),
                    None => {
                        format!("node graph `{name}` has several outputs: name one (`output=`)")
                    }
                },
            );
            return self.zero(ty);
        };
        // One scope per node graph (and enclosing scope), so its nodes are translated once.
        let interface = Interface::Inputs(Rc::new(scope.clone()));
        let path = doc.get(graph).name.clone();
        let inner_scope = match self.graph_scopes.get(&(scope.key, graph)) {
            Some(&key) => Scope {
                key,
                doc,
                graph,
                interface,
                path,
                depth: scope.depth + 1,
                origin: scope.origin.clone(),
            },
            None => {
                let mut s = self.scope(doc, graph, interface, path, scope.depth + 1);
                s.origin = scope.origin.clone();
                self.graph_scopes.insert((scope.key, graph), s.key);
                s
            }
        };
        let out_ty = MxType::from_name(doc.get(out).attr("type").unwrap_or(""));
        match self.connection(&inner_scope, out, out_ty) {
            Some(v) => self.convert(&inner_scope, out, v, ty),
            None => {
                self.problem(
                    &inner_scope,
                    out,
                    "the output is connected to nothing".into(),
                );
                self.zero(ty)
            }
        }
    }

    /// Output `output` (or the default one) of node `node` of `scope`, as type `ty`.
    pub fn node_output(
        &mut self,
        scope: &Scope<'a>,
        node: ElementId,
        output: Option<&str>,
        ty: MxType,
    ) -> Val {
        let outputs = self.node(scope, node);
        let Some(outputs) = outputs else {
            return self.zero(ty);
        };
        let chosen = match output {
            Some(name) => outputs.iter().find(|(n, _)| n == name),
            None => outputs.first(),
        };
        match chosen {
            Some((_, v)) => {
                let v = v.clone();
                self.convert(scope, node, v, ty)
            }
            None => {
                self.problem(
                    scope,
                    node,
                    format!("the node has no output `{}`", output.unwrap_or("out")),
                );
                self.zero(ty)
            }
        }
    }

    /// `v` as type `ty`: the same, or a value the language converts implicitly (an integer
    /// as a float); anything else is a problem.
    fn convert(&mut self, scope: &Scope<'a>, at: ElementId, v: Val, ty: MxType) -> Val {
        if v.ty == ty || ty == MxType::Other {
            return v;
        }
        if v.ty == MxType::Integer && ty == MxType::Float {
            return Val::number(ty, call("float", [v.e]));
        }
        self.problem(
            scope,
            at,
            format!(
                "a {} is connected where a {} is expected",
                type_name(v.ty),
                type_name(ty)
            ),
        );
        self.zero(ty)
    }

    /// Every output of node `node`, translated once per scope: `None` after a problem.
    fn node(&mut self, scope: &Scope<'a>, node: ElementId) -> Option<Outputs> {
        if let Some(done) = self.done.get(&(scope.key, node)) {
            return done.clone();
        }
        if !self.active.insert((scope.key, node)) {
            self.problem(scope, node, "the node depends on itself (a cycle)".into());
            return None;
        }
        let result = self.translate_node(scope, node).map(Rc::new);
        self.active.remove(&(scope.key, node));
        self.done.insert((scope.key, node), result.clone());
        result
    }

    fn translate_node(&mut self, scope: &Scope<'a>, node: ElementId) -> Option<Vec<(String, Val)>> {
        let doc = scope.doc;
        let e = doc.get(node);
        if scope.depth > MAX_DEPTH {
            self.problem(
                scope,
                node,
                format!("node graphs nest more than {MAX_DEPTH} deep"),
            );
            return None;
        }
        if self.lets.len() > MAX_LETS {
            self.problem(
                scope,
                node,
                format!("the material needs more than {MAX_LETS} values"),
            );
            return None;
        }
        let inputs: Vec<ElementId> = doc
            .children(node)
            .into_iter()
            .filter(|&c| doc.get(c).category == "input")
            .collect();
        let sig = Signature {
            category: &e.category,
            ty: MxType::from_name(e.attr("type").unwrap_or("")),
            inputs: inputs
                .iter()
                .map(|&i| {
                    let ie = doc.get(i);
                    (
                        ie.name.as_str(),
                        MxType::from_name(ie.attr("type").unwrap_or("")),
                    )
                })
                .collect(),
            nodedef: e.attr("nodedef"),
            version: e.attr("version"),
        };
        let def = match resolve(&self.libraries, &sig) {
            Ok(d) => d,
            Err(m) => {
                self.problem(scope, node, m);
                return None;
            }
        };
        for &i in &inputs {
            let name = &doc.get(i).name;
            if def.input(name).is_none() {
                self.problem(
                    scope,
                    i,
                    format!("`{}` ({}) has no input `{name}`", e.category, def.name),
                );
            }
        }
        let before = self.problems.len();
        let mut values = HashMap::new();
        for input in &def.inputs {
            let Some(ty) = input.ty.held().then_some(input.ty) else {
                // Inputs of types poxel does not hold (BSDFs, matrices, …) matter only
                // when the implementation reads them; it says so then.
                continue;
            };
            let given = inputs
                .iter()
                .copied()
                .find(|&i| doc.get(i).name == input.name);
            let v = match given.and_then(|i| self.connection(scope, i, ty)) {
                Some(v) => self.units(scope, given.expect("given"), input, v),
                None => self.default(scope, node, input),
            };
            values.insert(input.name.clone(), v);
        }
        if self.problems.len() > before {
            return None;
        }
        self.implement(scope, node, def, values)
    }

    /// An angle given in another unit than the definition's (`unit="radian"` on an input
    /// whose definition says `degree`), converted.
    fn units(&mut self, scope: &Scope<'a>, at: ElementId, def: &DefInput, v: Val) -> Val {
        let given = scope.doc.get(at).attr("unit");
        let (Some(from), Some(to)) = (given, def.unit.as_deref()) else {
            return v;
        };
        if from == to {
            return v;
        }
        let factor = match (def.unittype.as_deref(), from, to) {
            (Some("angle"), "radian", "degree") => 180.0 / std::f64::consts::PI,
            (Some("angle"), "degree", "radian") => std::f64::consts::PI / 180.0,
            _ => {
                self.warn(
                    &scope.doc.place(at),
                    format!(
                        "unit `{from}` of input `{}` is not converted to `{to}` (only angles are)",
                        def.name
                    ),
                );
                return v;
            }
        };
        Val::number(v.ty, self.bind(v.e * float(factor)))
    }

    /// The value of an input the node leaves unset: the definition's default value, or the
    /// geometric property it names.
    fn default(&mut self, scope: &Scope<'a>, node: ElementId, input: &DefInput) -> Val {
        if let Some(prop) = &input.default_geomprop {
            return match nodes::geomprop(prop) {
                Some(v) if v.ty == input.ty => v,
                _ => {
                    self.problem(
                        scope,
                        node,
                        format!(
                            "input `{}` defaults to geometric property `{prop}`, which poxel has not as a {}",
                            input.name,
                            type_name(input.ty)
                        ),
                    );
                    self.zero(input.ty)
                }
            };
        }
        match &input.value {
            Some(text) => {
                if matches!(input.ty, MxType::String | MxType::Filename) {
                    Val::written(input.ty, string(text), Some(text.clone()))
                } else {
                    match parse_value(input.ty, text) {
                        Ok(parsed) => Val::parsed(input.ty, parsed, text),
                        Err(m) => {
                            self.problem(
                                scope,
                                node,
                                format!("the definition's default of `{}`: {m}", input.name),
                            );
                            self.zero(input.ty)
                        }
                    }
                }
            }
            None => self.zero(input.ty),
        }
    }

    /// The outputs of `node` (definition `def`, inputs `values`): by the definition's node
    /// graph, else by poxel's own implementation.
    fn implement(
        &mut self,
        scope: &Scope<'a>,
        node: ElementId,
        def: &'a NodeDef,
        values: HashMap<String, Val>,
    ) -> Option<Vec<(String, Val)>> {
        if def.graph.is_some() {
            return self.expand(scope, node, def, values);
        }
        let Some(native) = nodes::native(&def.node) else {
            self.problem(
                scope,
                node,
                format!(
                    "`{}` ({}) is not supported: MaterialX implements it in shading-language code, poxel does not implement it yet",
                    def.node, def.name
                ),
            );
            return None;
        };
        match self.run_native(scope, node, def, native, &values) {
            Ok(outs) => Some(outs),
            Err(m) => {
                self.problem(scope, node, format!("`{}` ({}): {m}", def.node, def.name));
                None
            }
        }
    }

    /// The outputs of `node` by poxel's implementation `native`, each output bound to a
    /// local (a four-component output to two). A channel-wise implementation of a node with
    /// four-component values runs twice: on the first three components of each such value,
    /// then on the fourth.
    fn run_native(
        &mut self,
        scope: &Scope<'a>,
        node: ElementId,
        def: &'a NodeDef,
        native: nodes::Native,
        values: &HashMap<String, Val>,
    ) -> Result<Vec<(String, Val)>, String> {
        let four = def.outputs.iter().any(|o| o.ty.first_three().is_some())
            || values.values().any(|v| v.w.is_some());
        let run = |tr: &mut Self, values: &HashMap<String, Val>, outputs: Vec<MxType>| {
            let f = native.function();
            f(&mut nodes::NodeCx {
                def,
                values,
                outputs,
                translator: tr,
                scope,
                node,
            })
        };
        let types = |part: fn(MxType) -> MxType| def.outputs.iter().map(|o| part(o.ty)).collect();
        let parts: Vec<E> = match native {
            nodes::Native::Channelwise(_) if four => {
                if def.outputs.iter().any(|o| o.ty.first_three().is_none()) {
                    return Err("a channel-wise implementation needs four-component outputs".into());
                }
                let split = |part: fn(&Val) -> Val| -> HashMap<String, Val> {
                    values.iter().map(|(k, v)| (k.clone(), part(v))).collect()
                };
                let first = run(
                    self,
                    &split(Val::first_three),
                    types(|t| t.first_three().unwrap_or(t)),
                )?;
                let fourth = run(self, &split(Val::fourth), types(|_| MxType::Float))?;
                first
                    .into_iter()
                    .zip(fourth)
                    .flat_map(|(a, b)| [a, b])
                    .collect()
            }
            _ => run(self, values, types(|t| t))?,
        };
        let mut parts = parts.into_iter();
        let mut outs = Vec::new();
        for o in &def.outputs {
            let mut next = || {
                parts
                    .next()
                    .ok_or_else(|| format!("no value for output `{}`", o.name))
            };
            let e = next()?;
            let e = self.bind(e);
            let v = if o.ty.first_three().is_some() {
                let w = next()?;
                Val::four(o.ty, e, self.bind(w))
            } else {
                Val::number(o.ty, e)
            };
            outs.push((o.name.clone(), v));
        }
        Ok(outs)
    }

    /// The outputs of `node` by the graph implementing `def`, its interface bound to
    /// `values`.
    pub fn expand(
        &mut self,
        scope: &Scope<'a>,
        node: ElementId,
        def: &'a NodeDef,
        values: HashMap<String, Val>,
    ) -> Option<Vec<(String, Val)>> {
        let Some((d, graph)) = def.graph else {
            self.problem(scope, node, format!("{} has no node graph", def.name));
            return None;
        };
        let lib_doc = self
            .libraries
            .iter()
            .find(|l| l.defs().as_ptr_range().contains(&(def as *const NodeDef)))
            .map(|l| &l.documents[d])
            .expect("a definition's graph is in its library");
        let mut inner = self.scope(
            lib_doc,
            graph,
            Interface::Bound(Rc::new(values)),
            format!("{}/{}", element_path(scope, node), def.name),
            scope.depth + 1,
        );
        inner.origin = Some(scope.place(node));
        let mut out = Vec::new();
        for o in &def.outputs {
            let Some(oe) = lib_doc.child_of(graph, "output", &o.name) else {
                self.problem(
                    scope,
                    node,
                    format!("{}'s graph has no output `{}`", def.name, o.name),
                );
                return None;
            };
            let v = match self.connection(&inner, oe, o.ty) {
                Some(v) => v,
                None => self.zero(o.ty),
            };
            out.push((o.name.clone(), v));
        }
        Some(out)
    }
}

/// The path of element `id` in its document (`NG_marble1/noise1`), or in the definition
/// graph it was expanded in.
fn element_path(scope: &Scope, id: ElementId) -> String {
    let doc = scope.doc;
    let mut names = Vec::new();
    let mut at = Some(id);
    while let Some(i) = at {
        let e = doc.get(i);
        if i != doc.root() && !e.is_include_root && !e.name.is_empty() {
            names.push(e.name.clone());
        }
        at = e.parent;
    }
    names.reverse();
    let own = names.join("/");
    if scope.path.is_empty() || own.starts_with(&scope.path) {
        own
    } else {
        format!("{}: {own}", scope.path)
    }
}
