//! [`Session`]: the standard library plus user files, parsed and checked, ready to lower.

use crate::ast::{Ident, Item, ShaderBody, ShaderDecl, TypeName};
use crate::diag::{Diagnostic, Diagnostics, SourceMap, Span};
use crate::ir::Function;
use crate::lower::{Lowerer, Mode, Override};
use crate::symbols::{definition, ItemRef, Kind, SymbolTable, Symbols, Unit};
use crate::types::Type;
use crate::Value;
use std::collections::{HashMap, HashSet};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Where the text given to [`Session::add_material_expr`] comes from, for diagnostics.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ExprOrigin {
    /// The text stands alone: diagnostics show it as a file named `<material NAME>`.
    Standalone,
    /// The text is exactly the bytes from `start` of file `file` (registered with
    /// [`Session::add_context_file`]; e.g. a TOML string without escapes): diagnostics show
    /// that file, at the true line and column.
    At {
        /// The file, as [`Session::add_context_file`] returned it.
        file: u32,
        /// The byte offset of the text's first byte in that file.
        start: usize,
    },
    /// The text was decoded from the bytes `range` of file `file` (a string with escapes,
    /// so positions inside it do not map to the file): diagnostics point at `range` and say
    /// where in the decoded text the error is.
    DecodedFrom {
        /// The file, as [`Session::add_context_file`] returned it.
        file: u32,
        /// The bytes of the string (with its quotes) in that file.
        range: Range<usize>,
    },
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
    units: Vec<Arc<Unit>>,
    /// The definitions of `units`, extended as units are added.
    table: SymbolTable,
    loaded: HashSet<PathBuf>,
    check_textures: bool,
    light_loop_bound: u32,
    /// The warnings of the units added (a user definition shadowing a std one), with the
    /// unit each belongs to.
    warnings: Vec<(u32, Diagnostic)>,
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
            table: SymbolTable::default(),
            loaded: HashSet::new(),
            check_textures: false,
            light_loop_bound: crate::lower::MAX_LIGHTS,
            warnings: Vec::new(),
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
        if r.is_err() {
            self.remove_units_from(mark);
        }
        r
    }

    /// Drops units `mark..`, their definitions and their warnings.
    fn remove_units_from(&mut self, mark: usize) {
        self.table.forget_units(mark, &self.units);
        self.units.truncate(mark);
        self.warnings.retain(|(u, _)| (*u as usize) < mark);
    }

    /// The warnings of every file added so far, in the order found: each user shader or
    /// field that shadows a std one of its name (the user's definition is used by its file
    /// and the files added after it; the standard library keeps using its own).
    pub fn warnings(&self) -> Diagnostics {
        Diagnostics::new(
            self.warnings.iter().map(|(_, d)| d.clone()).collect(),
            &self.sources,
        )
    }

    /// Registers a file that is not source (a scene file) so that material expressions
    /// taken from it ([`ExprOrigin::At`], [`ExprOrigin::DecodedFrom`]) can point into it.
    /// Returns its file index.
    pub fn add_context_file(&mut self, name: &str, text: &str) -> u32 {
        self.sources.add(name, text)
    }

    /// Defines the material `material` as the shader expression `text`: exactly one
    /// expression, nothing before or after it (so no item can be added this way). `material`
    /// need not be an identifier (a scene's material name such as `box.obj:wall` is fine);
    /// an existing material of that name is an error. `origin` says where diagnostics point.
    pub fn add_material_expr(
        &mut self,
        material: &str,
        text: &str,
        origin: ExprOrigin,
    ) -> Result<(), Diagnostics> {
        let mark = self.units.len();
        let unit_name = format!("<material {material}>");
        // Spans of the expression: in the context file at the text's place, or in a file of
        // the text's own (mapped back to the string's place for rendering).
        let (file, base) = match origin {
            ExprOrigin::At { file, start }
                if self.sources.files.get(file as usize).is_some_and(|f| {
                    f.text.get(start..start.saturating_add(text.len())) == Some(text)
                }) =>
            {
                (file, start)
            }
            ExprOrigin::DecodedFrom { file, range }
                if (file as usize) < self.sources.files.len() =>
            {
                let id = self.sources.add(&unit_name, text);
                self.sources.map_to(id, file, range);
                (id, 0)
            }
            _ => (self.sources.add(&unit_name, text), 0),
        };
        let mut errs = Vec::new();
        let toks = crate::lexer::lex_at(file, text, base, &mut errs);
        let body = crate::parser::parse_expr(&toks, &mut errs);
        let Some(body) = body.filter(|_| errs.is_empty()) else {
            return Err(Diagnostics::new(errs, &self.sources));
        };
        let name = Ident {
            name: material.to_string(),
            span: body.span,
        };
        let items = vec![Item::Material { name, body }];
        let r = self.push_unit(unit_name, file, items, false, errs);
        if r.is_err() {
            self.remove_units_from(mark);
        }
        r
    }

    /// Sets the bound of the light loop `each_light` lowers to: the most lights it visits.
    /// An embedder sets it to its scene's light count (default [`crate::lower::MAX_LIGHTS`]);
    /// 0 is taken as 1. Lowering reports a bound that nested loops multiply beyond the VM's
    /// limits.
    pub fn set_light_loop_bound(&mut self, lights: u32) {
        self.light_loop_bound = lights.max(1);
    }

    /// The bound set by [`Session::set_light_loop_bound`].
    pub fn light_loop_bound(&self) -> u32 {
        self.light_loop_bound
    }

    fn finish_add(&mut self, mark: usize, errs: Vec<Diagnostic>) -> Result<(), Diagnostics> {
        if errs.is_empty() {
            Ok(())
        } else {
            let d = Diagnostics::new(errs, &self.sources);
            self.remove_units_from(mark);
            Err(d)
        }
    }

    fn load_path(&mut self, path: &Path, from: Option<Span>, errs: &mut Vec<Diagnostic>) {
        let key = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        if self.loaded.contains(&key) {
            return;
        }
        let bytes = match crate::input::read_regular_file(path, crate::input::MAX_SOURCE_BYTES) {
            Ok(b) => b,
            Err(e) => {
                let msg = e.to_string();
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
        self.push_unit(name.to_string(), file, items, std, errs)
    }

    /// Appends a parsed unit whose spans point into `file`, defines its names and checks
    /// it; on errors (`errs` and those found) it is dropped again.
    fn push_unit(
        &mut self,
        name: String,
        file: u32,
        items: Vec<Item>,
        std: bool,
        mut errs: Vec<Diagnostic>,
    ) -> Result<(), Diagnostics> {
        let idx = self.units.len();
        // A user definition of a std name shadows it (a warning); any other definition of
        // an earlier unit's name is reported below.
        let mut earlier: Vec<Option<Earlier>> = Vec::with_capacity(items.len());
        for (i, item) in items.iter().enumerate() {
            let mut prev = None;
            if let Some((kind, n)) = definition(item) {
                prev = self
                    .table
                    .get(kind, n, idx as u32)
                    .filter(|r| (r.unit as usize) < idx);
                self.table.define(
                    kind,
                    n,
                    ItemRef {
                        unit: idx as u32,
                        item: i as u32,
                    },
                );
            }
            earlier.push(prev.map(|r| Earlier {
                span: self.name_span(r),
                std: self.units[r.unit as usize].std,
            }));
        }
        self.units.push(Arc::new(Unit {
            name,
            items,
            std,
            file,
        }));
        self.table.enter_unit(idx as u32, file);
        errs.extend(self.check_unit(idx, &earlier));
        if errs.is_empty() {
            let unit = self.units[idx].clone();
            for (i, (item, prev)) in unit.items.iter().zip(&earlier).enumerate() {
                if let (Some(prev), Some((kind, n)), false) = (prev, definition(item), std) {
                    let at = self.name_span(ItemRef {
                        unit: idx as u32,
                        item: i as u32,
                    });
                    let place = self.place(prev.span);
                    (self.warnings).push((idx as u32, shadows(kind, n, at, prev.span, &place)));
                }
            }
            Ok(())
        } else {
            self.remove_units_from(idx);
            Err(Diagnostics::new(errs, &self.sources))
        }
    }

    /// `FILE:LINE:COLUMN` of the start of `span`.
    fn place(&self, span: Span) -> String {
        let (line, col) = self.sources.line_col(span.file, span.start);
        let file = self.sources.files.get(span.file as usize);
        format!("{}:{line}:{col}", file.map_or("?", |f| f.name.as_str()))
    }

    /// The span of the name a definition defines.
    fn name_span(&self, at: ItemRef) -> Span {
        match &self.units[at.unit as usize].items[at.item as usize] {
            Item::Shader(d) => d.name.span,
            Item::Field { name, .. } | Item::Material { name, .. } => name.span,
            Item::Import { span, .. } => *span,
        }
    }

    fn symbols(&self) -> Symbols<'_> {
        Symbols::new(&self.units, &self.table)
    }

    /// Checks unit `idx` (already defined in the table) against everything before it:
    /// duplicates, recursion, types. `earlier[i]` is the definition in an earlier unit of the
    /// name item `i` defines.
    fn check_unit(&self, idx: usize, earlier: &[Option<Earlier>]) -> Vec<Diagnostic> {
        let unit = &self.units[idx];
        let syms = self.symbols();
        let mut errs = check_names(unit, earlier);
        errs.extend(recursion(&unit.items, &syms));
        if !errs.is_empty() {
            // Duplicates or cycles make the rest unreliable; report what we have.
            return errs;
        }
        for item in &unit.items {
            errs.extend(self.check_item(item, &syms));
        }
        errs
    }

    /// Type-checks one item: a shader's body, a material's expression, a field's default.
    fn check_item(&self, item: &Item, syms: &Symbols<'_>) -> Vec<Diagnostic> {
        match item {
            Item::Shader(d) => {
                let mut l = Lowerer::new(syms, Mode::Check, &d.name.name);
                l.set_light_loop_bound(self.light_loop_bound);
                l.check_decl(d);
                l.errors
            }
            Item::Material { name, body } => {
                let mut l = Lowerer::new(syms, Mode::Check, &name.name);
                l.set_light_loop_bound(self.light_loop_bound);
                l.run_top(body, &Default::default());
                l.errors
            }
            Item::Field { ty, default, .. } => {
                let Some(t) = Type::from_name(&ty.name.name) else {
                    return Vec::new();
                };
                let mut l = Lowerer::new(syms, Mode::Check, "field");
                let mut errs = Vec::new();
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
                errs
            }
            Item::Import { .. } => Vec::new(),
        }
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
        self.symbols().has_shader(name, Span::NOWHERE)
    }

    /// True if a `material` named `name` is defined.
    pub fn has_material(&self, name: &str) -> bool {
        self.symbols().material(name).is_some()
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
                value: v.clone(),
                used: std::cell::Cell::new(false),
            })
            .collect();
        let mut l = Lowerer::new(&syms, Mode::Lower, name);
        l.set_light_loop_bound(self.light_loop_bound);
        if self.check_textures {
            l.check_textures(&self.sources);
        }
        l.set_overrides(&ovs);
        if let Some(body) = syms.material(name) {
            l.run_top(body, &Default::default());
        } else if let Some(decl) = syms.shader(name, Span::NOWHERE) {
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
            let mut names: Vec<&str> = syms.material_names().collect();
            names.extend(syms.shader_names());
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

/// An earlier unit's definition of a name a new unit defines.
#[derive(Copy, Clone, Debug)]
struct Earlier {
    /// The span of its name.
    span: Span,
    /// It is the standard library's (a user definition shadows it).
    std: bool,
}

/// The names `unit` defines: no built-in redefined, no duplicate within the unit or of an
/// earlier unit's (`earlier[i]`, for item `i`; a user's definition of a std shader or field
/// shadows it instead), no parameter given twice, fields of field types.
fn check_names(unit: &Unit, earlier: &[Option<Earlier>]) -> Vec<Diagnostic> {
    let mut errs = Vec::new();
    // The earlier definition that makes item `i` a duplicate.
    let clash = |i: &Option<Earlier>| i.filter(|e| !e.std || unit.std).map(|e| e.span);
    // The latest definition of each name in this unit, for duplicates within it.
    let mut seen: HashMap<&str, Span> = HashMap::new();
    let mut seen_fields: HashMap<&str, Span> = HashMap::new();
    let mut seen_materials: HashMap<&str, Span> = HashMap::new();
    for (item, earlier) in unit.items.iter().zip(earlier.iter().map(clash)) {
        match item {
            Item::Shader(d) => {
                let n = d.name.name.as_str();
                if crate::lower::builtins::is_builtin(n) && !unit.std {
                    errs.push(
                        Diagnostic::error(
                            d.name.span,
                            format!("`{n}` is a built-in function"),
                            "cannot be redefined",
                        )
                        .with_help("choose another name for the shader"),
                    );
                } else if let Some(prev) = seen.get(n).or(earlier.as_ref()) {
                    errs.push(duplicate("shader", n, d.name.span, *prev));
                }
                seen.insert(n, d.name.span);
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
                } else if let Some(prev) = seen_fields.get(n).or(earlier.as_ref()) {
                    errs.push(duplicate("field", n, name.span, *prev));
                }
                seen_fields.insert(n, name.span);
                errs.extend(check_field_type(ty));
            }
            Item::Material { name, .. } => {
                let n = name.name.as_str();
                if let Some(prev) = seen_materials.get(n).or(earlier.as_ref()) {
                    errs.push(duplicate("material", n, name.span, *prev));
                }
                seen_materials.insert(n, name.span);
            }
            Item::Import { .. } => {}
        }
    }
    errs
}

/// A field's type must be a value type.
fn check_field_type(ty: &TypeName) -> Option<Diagnostic> {
    match Type::from_name(&ty.name.name) {
        Some(Type::Float | Type::Int | Type::Bool | Type::Vec2 | Type::Vec3 | Type::Color) => None,
        _ => Some(
            Diagnostic::error(
                ty.name.span,
                format!("a field cannot have type `{}`", ty.name.name),
                "not a field type",
            )
            .with_help("fields are float, int, bool, vec2, vec3 or color"),
        ),
    }
}

/// The warning that the user's definition at `at` shadows the std definition at `std`
/// (`std_place` its file, line and column).
fn shadows(kind: Kind, name: &str, at: Span, std: Span, std_place: &str) -> Diagnostic {
    let what = match kind {
        Kind::Shader => "shader",
        Kind::Field => "field",
        Kind::Material => "material",
    };
    Diagnostic::warning(
        at,
        format!("{what} `{name}` shadows the standard library's `{name}`"),
        "used in this file and the files added after it",
    )
    .with_secondary(
        std,
        "the standard library's, which the library itself keeps using",
    )
    .with_note(format!(
        "the standard library's `{name}` is at {std_place}; rename the {what} to use both"
    ))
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
                .filter(|&(n, at)| {
                    !params.contains(n)
                        && syms.has_shader(n, at)
                        && !crate::lower::builtins::is_builtin(n)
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
