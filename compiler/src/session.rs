//! [`Session`]: the standard library plus user files, parsed and checked, ready to lower.

use crate::ast::{Item, ShaderBody, ShaderDecl};
use crate::diag::{Diagnostic, Diagnostics, SourceMap, Span};
use crate::ir::Function;
use crate::lower::{Lowerer, Mode, Override, OverrideValue, Symbols};
use crate::types::Type;
use crate::Value;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// One parsed and checked file.
#[derive(Debug, Clone)]
struct Unit {
    name: String,
    items: Vec<Item>,
    std: bool,
}

/// Counts from lowering one material, for `poxel compile --emit stats`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LowerStats {
    /// Shader calls inlined.
    pub shaders_inlined: usize,
    /// Shaders dropped because the condition choosing them was a compile-time constant.
    pub shaders_removed: usize,
}

/// The standard library (always loaded) and the user files added to it, checked. Cloning
/// is cheap next to loading the library again.
#[derive(Debug, Clone)]
pub struct Session {
    sources: SourceMap,
    units: Vec<std::sync::Arc<Unit>>,
    loaded: HashSet<PathBuf>,
    check_textures: bool,
}

impl Default for Session {
    fn default() -> Session {
        Session::new()
    }
}

impl Session {
    /// A session with the standard library loaded.
    pub fn new() -> Session {
        let mut s = Session {
            sources: SourceMap::default(),
            units: Vec::new(),
            loaded: HashSet::new(),
            check_textures: false,
        };
        for (name, text) in crate::stdlib::FILES {
            if let Err(d) = s.add_unit(name, text, None, true) {
                // The library is part of the compiler; tests keep it free of errors.
                panic!("the standard library does not compile:\n{d}");
            }
        }
        s
    }

    /// Adds the file at `path` and, first, the files it imports.
    pub fn add_file(&mut self, path: &Path) -> Result<(), Diagnostics> {
        let mark = self.units.len();
        let mut errs = Vec::new();
        self.load_path(path, None, &mut errs);
        self.finish_add(mark, errs)
    }

    /// Adds source text under the name `name` (imports resolve relative to `name`'s folder).
    pub fn add_source(&mut self, name: &str, text: &str) -> Result<(), Diagnostics> {
        let mark = self.units.len();
        let dir = Path::new(name).parent().map(Path::to_path_buf);
        let r = self.add_unit(name, text, dir, false);
        match r {
            Ok(()) => Ok(()),
            Err(d) => {
                self.units.truncate(mark);
                Err(d)
            }
        }
    }

    fn finish_add(&mut self, mark: usize, errs: Vec<Diagnostic>) -> Result<(), Diagnostics> {
        if errs.is_empty() {
            Ok(())
        } else {
            let d = Diagnostics::new(errs, &self.sources);
            self.units.truncate(mark);
            Err(d)
        }
    }

    fn load_path(&mut self, path: &Path, from: Option<Span>, errs: &mut Vec<Diagnostic>) {
        let key = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        if self.loaded.contains(&key) {
            return;
        }
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(e) => {
                let msg = format!("cannot read `{}`: {e}", path.display());
                match from {
                    Some(span) => errs.push(
                        Diagnostic::error(span, msg, "imported here")
                            .with_help("import paths are relative to the importing file"),
                    ),
                    None => errs.push(Diagnostic::error(Span::NOWHERE, msg, "")),
                }
                return;
            }
        };
        self.loaded.insert(key.clone());
        let name = path.display().to_string();
        let dir = path.parent().map(Path::to_path_buf);
        if !self.add_bytes_inner(&name, bytes, dir, errs) {
            self.loaded.remove(&key);
        }
    }

    /// Adds a file's raw bytes under `name` (reported, not added, if not UTF-8).
    pub fn add_bytes(&mut self, name: &str, bytes: &[u8]) -> Result<(), Diagnostics> {
        let mark = self.units.len();
        let mut errs = Vec::new();
        let dir = Path::new(name).parent().map(Path::to_path_buf);
        self.add_bytes_inner(name, bytes.to_vec(), dir, &mut errs);
        self.finish_add(mark, errs)
    }

    fn add_bytes_inner(
        &mut self,
        name: &str,
        bytes: Vec<u8>,
        dir: Option<PathBuf>,
        errs: &mut Vec<Diagnostic>,
    ) -> bool {
        let text = match String::from_utf8(bytes) {
            Ok(t) => t,
            Err(e) => {
                let valid = e.utf8_error().valid_up_to();
                let lossy = String::from_utf8_lossy(e.as_bytes()).into_owned();
                let id = self.sources.add(name, &lossy);
                // The replacement character may be longer than the bad byte; point at it.
                let start = String::from_utf8_lossy(&e.as_bytes()[..valid]).len();
                errs.push(
                    Diagnostic::error(
                        Span::new(id, start, start + char::REPLACEMENT_CHARACTER.len_utf8()),
                        "the file is not valid UTF-8",
                        "invalid byte here",
                    )
                    .with_help("save the file as UTF-8"),
                );
                return false;
            }
        };
        match self.add_unit(name, &text, dir, false) {
            Ok(()) => true,
            Err(d) => {
                errs.extend(d.items);
                false
            }
        }
    }

    fn add_unit(
        &mut self,
        name: &str,
        text: &str,
        dir: Option<PathBuf>,
        std: bool,
    ) -> Result<(), Diagnostics> {
        let file = self.sources.add(name, text);
        let mut errs = Vec::new();
        let toks = crate::lexer::lex(file, text, &mut errs);
        let items = crate::parser::parse(&toks, &mut errs);
        // Imports first, so their shaders are visible here.
        for item in &items {
            if let Item::Import { path, span } = item {
                let p = match &dir {
                    Some(d) => d.join(path),
                    None => PathBuf::from(path),
                };
                let mut ierrs = Vec::new();
                self.load_path(&p, Some(*span), &mut ierrs);
                errs.extend(ierrs);
            }
        }
        let unit = Unit {
            name: name.to_string(),
            items,
            std,
        };
        self.units.push(std::sync::Arc::new(unit));
        let idx = self.units.len() - 1;
        errs.extend(self.check_unit(idx));
        if errs.is_empty() {
            Ok(())
        } else {
            self.units.truncate(idx);
            Err(Diagnostics::new(errs, &self.sources))
        }
    }

    fn symbols(&self) -> Symbols<'_> {
        let mut s = Symbols::default();
        for u in &self.units {
            for item in &u.items {
                match item {
                    Item::Shader(d) => {
                        s.shaders.entry(d.name.name.as_str()).or_insert(d);
                    }
                    Item::Field { name, ty, default } => {
                        if let Some(t) = Type::from_name(&ty.name.name) {
                            s.fields
                                .entry(name.name.as_str())
                                .or_insert((t, default, name.span));
                        }
                    }
                    Item::Material { name, body } => {
                        s.materials.entry(name.name.as_str()).or_insert(body);
                    }
                    Item::Import { .. } => {}
                }
            }
        }
        s
    }

    /// Checks unit `idx` against everything before it: duplicates, recursion, types.
    fn check_unit(&self, idx: usize) -> Vec<Diagnostic> {
        let mut errs = Vec::new();
        let unit = &self.units[idx];
        // Earlier definitions, for duplicate checks.
        let mut seen: HashMap<&str, Span> = HashMap::new();
        let mut seen_fields: HashMap<&str, Span> = HashMap::new();
        let mut seen_materials: HashMap<&str, Span> = HashMap::new();
        for u in &self.units[..idx] {
            for item in &u.items {
                match item {
                    Item::Shader(d) => {
                        seen.insert(&d.name.name, d.name.span);
                    }
                    Item::Field { name, .. } => {
                        seen_fields.insert(&name.name, name.span);
                    }
                    Item::Material { name, .. } => {
                        seen_materials.insert(&name.name, name.span);
                    }
                    _ => {}
                }
            }
        }
        let mut syms = self.symbols();
        for item in &unit.items {
            match item {
                Item::Shader(d) => {
                    let n = d.name.name.as_str();
                    if crate::builtins::is_builtin(n) && !unit.std {
                        errs.push(
                            Diagnostic::error(
                                d.name.span,
                                format!("`{n}` is a built-in function"),
                                "cannot be redefined",
                            )
                            .with_help("choose another name for the shader"),
                        );
                    } else if let Some(prev) = seen.get(n) {
                        errs.push(duplicate("shader", n, d.name.span, *prev));
                    }
                    seen.insert(n, d.name.span);
                    // Point lookups at this declaration even if an earlier one had the name.
                    syms.shaders.insert(n, d);
                    let mut params: HashMap<&str, Span> = HashMap::new();
                    for p in &d.params {
                        if let Some(prev) = params.insert(&p.name.name, p.name.span) {
                            errs.push(duplicate("parameter", &p.name.name, p.name.span, prev));
                        }
                    }
                }
                Item::Field { name, ty, .. } => {
                    let n = name.name.as_str();
                    if poxel_vm::builtin_field(n).is_some() {
                        errs.push(
                            Diagnostic::error(
                                name.span,
                                format!("`{n}` is a built-in field"),
                                "already defined",
                            )
                            .with_help("user fields need new names"),
                        );
                    } else if let Some(prev) = seen_fields.get(n) {
                        errs.push(duplicate("field", n, name.span, *prev));
                    }
                    seen_fields.insert(n, name.span);
                    match Type::from_name(&ty.name.name) {
                        Some(
                            Type::Float
                            | Type::Int
                            | Type::Bool
                            | Type::Vec2
                            | Type::Vec3
                            | Type::Color,
                        ) => {}
                        _ => errs.push(
                            Diagnostic::error(
                                ty.name.span,
                                format!("a field cannot have type `{}`", ty.name.name),
                                "not a field type",
                            )
                            .with_help("fields are float, int, bool, vec2, vec3 or color"),
                        ),
                    }
                }
                Item::Material { name, .. } => {
                    let n = name.name.as_str();
                    if let Some(prev) = seen_materials.get(n) {
                        errs.push(duplicate("material", n, name.span, *prev));
                    }
                    seen_materials.insert(n, name.span);
                }
                Item::Import { .. } => {}
            }
        }
        errs.extend(recursion(&unit.items, &syms));
        if !errs.is_empty() {
            // Duplicates or cycles make the rest unreliable; report what we have.
            return errs;
        }
        for item in &unit.items {
            match item {
                Item::Shader(d) => {
                    let mut l = Lowerer::new(&syms, Mode::Check, &d.name.name);
                    l.check_decl(d);
                    errs.extend(l.errors);
                }
                Item::Material { name, body } => {
                    let mut l = Lowerer::new(&syms, Mode::Check, &name.name);
                    l.run_top(body, &Default::default());
                    errs.extend(l.errors);
                }
                Item::Field { ty, default, .. } => {
                    if let Some(t) = Type::from_name(&ty.name.name) {
                        let mut l = Lowerer::new(&syms, Mode::Check, "field");
                        if let Some(v) = l.value_of(default, &Default::default(), t) {
                            let is_const = matches!(
                                l.f.value(v).inst,
                                crate::ir::Inst::Const(_) | crate::ir::Inst::Construct(_)
                            );
                            if !is_const {
                                errs.push(
                                    Diagnostic::error(
                                        default.span,
                                        "a field's default must be a constant",
                                        "not a constant",
                                    )
                                    .with_help("write a literal such as `0.0` or `color(1.0)`"),
                                );
                            }
                        }
                        errs.extend(l.errors);
                    }
                }
                Item::Import { .. } => {}
            }
        }
        errs
    }

    /// Adds the items built with [`crate::builder`] under the name `name`, as if they were a
    /// file (printed as source, so diagnostics can show lines).
    pub fn add_graph(
        &mut self,
        name: &str,
        graph: &crate::builder::Graph,
    ) -> Result<(), Diagnostics> {
        self.add_source(name, &graph.to_string())
    }

    /// When on, [`Session::lower`] reports texture files that do not exist (a relative name
    /// resolves against the folder of the file that wrote it), so a scene fails at load
    /// instead of rendering black. Off by default.
    pub fn set_check_textures(&mut self, on: bool) {
        self.check_textures = on;
    }

    /// The names of every `material`, in definition order.
    pub fn materials(&self) -> Vec<String> {
        self.units
            .iter()
            .flat_map(|u| u.items.iter())
            .filter_map(|i| match i {
                Item::Material { name, .. } => Some(name.name.clone()),
                _ => None,
            })
            .collect()
    }

    /// True if a shader named `name` is defined (std or user).
    pub fn has_shader(&self, name: &str) -> bool {
        self.units
            .iter()
            .flat_map(|u| u.items.iter())
            .any(|i| matches!(i, Item::Shader(d) if d.name.name == name))
    }

    /// The user files added, with their items (for `--emit ast` and listing what a file
    /// defines).
    pub fn user_files(&self) -> impl Iterator<Item = (&str, &[Item])> {
        self.units
            .iter()
            .filter(|u| !u.std)
            .map(|u| (u.name.as_str(), u.items.as_slice()))
    }

    /// The std shaders with their parameter lists, as written (`name(p: type = default)`).
    pub fn std_shaders(&self) -> Vec<(String, Vec<(String, String)>)> {
        self.units
            .iter()
            .filter(|u| u.std)
            .flat_map(|u| u.items.iter())
            .filter_map(|i| match i {
                Item::Shader(d) => Some((
                    d.name.name.clone(),
                    d.params
                        .iter()
                        .map(|p| (p.name.name.clone(), p.ty.name.name.clone()))
                        .collect(),
                )),
                _ => None,
            })
            .collect()
    }

    /// Inlines the material (or any shader whose parameters all have defaults) `name` into
    /// one IR function; `overrides` replace the top-level shader parameters by name.
    pub fn lower(
        &self,
        name: &str,
        overrides: &[(String, Value)],
    ) -> Result<Function, Diagnostics> {
        self.lower_with_stats(name, overrides).map(|(f, _)| f)
    }

    /// [`Session::lower`] with counts of inlined and removed shaders.
    pub fn lower_with_stats(
        &self,
        name: &str,
        overrides: &[(String, Value)],
    ) -> Result<(Function, LowerStats), Diagnostics> {
        let syms = self.symbols();
        let ovs: Vec<Override> = overrides
            .iter()
            .map(|(n, v)| Override {
                name: n.clone(),
                value: match v {
                    Value::Float(x) => OverrideValue::Num(Type::Float, [*x].into_iter().collect()),
                    Value::Int(i) => {
                        OverrideValue::Num(Type::Int, [*i as f32].into_iter().collect())
                    }
                    Value::Bool(b) => {
                        OverrideValue::Num(Type::Bool, [*b as u8 as f32].into_iter().collect())
                    }
                    Value::Vec2(v) => OverrideValue::Num(Type::Vec2, v.iter().copied().collect()),
                    Value::Vec3(v) => OverrideValue::Num(Type::Vec3, v.iter().copied().collect()),
                    Value::Str(s) => OverrideValue::Str(s.clone()),
                },
                used: std::cell::Cell::new(false),
            })
            .collect();
        let mut l = Lowerer::new(&syms, Mode::Lower, name);
        if self.check_textures {
            l.check_textures(&self.sources);
        }
        l.set_overrides(&ovs);
        if let Some(body) = syms.materials.get(name) {
            l.run_top(body, &Default::default());
        } else if let Some(decl) = syms.shaders.get(name) {
            if let Some(p) = decl
                .params
                .iter()
                .find(|p| p.default.is_none() && !ovs.iter().any(|o| o.name == p.name.name))
            {
                return Err(Diagnostics::new(
                    vec![Diagnostic::error(
                        p.name.span,
                        format!("shader `{name}` cannot be compiled on its own: parameter `{}` has no default", p.name.name),
                        "no default",
                    )
                    .with_help("use it in a material, or give the parameter a default")],
                    &self.sources,
                ));
            }
            l.run_decl(decl, decl.name.span);
        } else {
            let mut names: Vec<&str> = syms.materials.keys().copied().collect();
            names.extend(syms.shaders.keys().copied());
            let mut msg = format!("no material or shader named `{name}`");
            if let Some(c) = crate::lower::closest(name, &names) {
                msg.push_str(&format!(" (did you mean `{c}`?)"));
            }
            return Err(Diagnostics::message(msg));
        }
        let (inlined, removed) = (l.inlined, l.removed);
        let (f, mut errs) = l.finish();
        for o in &ovs {
            if !o.used.get() {
                errs.push(Diagnostic::error(
                    Span::NOWHERE,
                    format!(
                        "`{name}` has no top-level parameter `{}` to override",
                        o.name
                    ),
                    "",
                ));
            }
        }
        if errs.is_empty() {
            Ok((
                f,
                LowerStats {
                    shaders_inlined: inlined,
                    shaders_removed: removed,
                },
            ))
        } else {
            Err(Diagnostics::new(errs, &self.sources))
        }
    }

    /// Every file read from disk into the session (the files added and what they import),
    /// canonical paths, sorted.
    pub fn files_read(&self) -> Vec<PathBuf> {
        let mut files: Vec<PathBuf> = self.loaded.iter().cloned().collect();
        files.sort();
        files
    }

    /// The source map (every file seen, for rendering diagnostics).
    pub fn sources(&self) -> &SourceMap {
        &self.sources
    }
}

fn duplicate(what: &str, name: &str, span: Span, prev: Span) -> Diagnostic {
    Diagnostic::error(
        span,
        format!("{what} `{name}` is defined twice"),
        "defined again here",
    )
    .with_secondary(prev, "first defined here")
    .with_help(format!("rename one of them or remove the duplicate {what}"))
}

/// Reports cycles among the shaders of `items` (a shader that reaches itself by calls).
fn recursion(items: &[Item], syms: &Symbols<'_>) -> Vec<Diagnostic> {
    let decls: Vec<&ShaderDecl> = items
        .iter()
        .filter_map(|i| match i {
            Item::Shader(d) => Some(d),
            _ => None,
        })
        .collect();
    let index: HashMap<&str, usize> = decls
        .iter()
        .enumerate()
        .map(|(i, d)| (d.name.name.as_str(), i))
        .collect();
    let mut edges: Vec<Vec<(usize, Span)>> = Vec::with_capacity(decls.len());
    for d in &decls {
        let mut refs = Vec::new();
        for p in &d.params {
            if let Some(e) = &p.default {
                crate::lower::shader_refs(e, &mut refs);
            }
        }
        match &d.body {
            ShaderBody::Block(b) => crate::lower::stmt_refs(b, &mut refs),
            ShaderBody::Composite(e) => crate::lower::shader_refs(e, &mut refs),
        }
        let params: HashSet<&str> = d.params.iter().map(|p| p.name.name.as_str()).collect();
        edges.push(
            refs.into_iter()
                .filter(|(n, _)| {
                    !params.contains(n)
                        && syms.shaders.contains_key(n)
                        && !crate::builtins::is_builtin(n)
                })
                .filter_map(|(n, s)| index.get(n).map(|&i| (i, s)))
                .collect(),
        );
    }
    // Depth-first search; a back edge closes a cycle.
    let mut state = vec![0u8; decls.len()];
    let mut errs = Vec::new();
    fn dfs(
        i: usize,
        edges: &[Vec<(usize, Span)>],
        state: &mut [u8],
        stack: &mut Vec<usize>,
        decls: &[&ShaderDecl],
        errs: &mut Vec<Diagnostic>,
    ) {
        state[i] = 1;
        stack.push(i);
        for &(j, span) in &edges[i] {
            if state[j] == 1 {
                let pos = stack.iter().position(|&k| k == j).unwrap_or(0);
                let chain: Vec<&str> = stack[pos..]
                    .iter()
                    .chain(std::iter::once(&j))
                    .map(|&k| decls[k].name.name.as_str())
                    .collect();
                errs.push(
                    Diagnostic::error(
                        span,
                        format!("recursive shader definition: {}", chain.join(" → ")),
                        format!("`{}` is used inside its own definition", decls[j].name.name),
                    )
                    .with_secondary(decls[j].name.span, "defined here")
                    .with_note("shaders are inlined, so they cannot call themselves")
                    .with_help("use `while cond max N do …` for repetition"),
                );
            } else if state[j] == 0 {
                dfs(j, edges, state, stack, decls, errs);
            }
        }
        stack.pop();
        state[i] = 2;
    }
    let mut stack = Vec::new();
    for i in 0..decls.len() {
        if state[i] == 0 {
            dfs(i, &edges, &mut state, &mut stack, &decls, &mut errs);
        }
    }
    errs
}
