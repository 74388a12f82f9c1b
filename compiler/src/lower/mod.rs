//! Name resolution, type checking and inlining: the AST of a material (or a shader) becomes
//! one IR [`Function`].
//!
//! One walker does both jobs. In [`Mode::Check`] it visits every shader once with its
//! parameters bound to placeholders, reporting errors without inlining callees; in
//! [`Mode::Lower`] it inlines every call, binds shader-typed arguments as closures (an
//! expression plus the environment of the call), and drops the branch of a composite `if`
//! whose condition is a compile-time constant (counted in `shaders_removed`).

use crate::ast::*;
use crate::diag::{Diagnostic, Span};
use crate::ir::{Block, Function, Inst, Opcode, ShaderId, Stmt as IrStmt, Storage, Value};
use crate::types::Type;

mod body;
pub(crate) mod builtins;
use smallvec::{smallvec, SmallVec};
use std::collections::HashMap;
use std::rc::Rc;

/// The most lights one `each_light` visits unless the embedder says otherwise
/// ([`crate::Session::set_light_loop_bound`]; the renderer sets its scene's light count).
pub const MAX_LIGHTS: u32 = 64;
/// The two light loops: every light in turn (`each_light`), or a number of lights drawn by
/// importance (`sample_lights`).
#[derive(Copy, Clone)]
enum LightLoop {
    Every,
    Drawn(u32),
}

/// The most lights one `sample_lights` draws per shading point.
pub const MAX_LIGHT_DRAWS: i64 = 256;
/// The largest bound a `while … max N` may give.
pub const MAX_LOOP_BOUND: i64 = 65536;
/// The deepest chain of shader calls inlined into one another.
pub const MAX_INLINE_DEPTH: usize = 64;
/// The most iterations nested loops may multiply to (the VM's cost bound is 2^32 op runs).
pub const MAX_NESTED_ITERATIONS: u64 = 1 << 22;
/// The most IR values one material may inline into (calls that double per level grow
/// exponentially; this stops them early).
pub const MAX_IR_VALUES: usize = 200_000;

/// Whether the walker checks or lowers.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Check one declaration; callees are not inlined.
    Check,
    /// Inline everything into one function.
    Lower,
}

pub use crate::symbols::Symbols;

/// A shader expression with the environment it was written in.
pub struct Closure<'a> {
    expr: Option<&'a Expr>,
    env: Env<'a>,
}

/// What a name is bound to.
#[derive(Clone)]
pub enum Binding<'a> {
    /// An immutable value.
    Val(Value),
    /// A mutable local.
    Var(crate::ir::VarId),
    /// A file name (`None` while checking: not known yet).
    Str(Option<String>),
    /// A shader.
    Shader(Rc<Closure<'a>>),
    /// Bound to something that failed to check.
    Error,
}

/// Names in scope: a persistent map, so a closure or a nested scope takes a copy in constant
/// time (a copy of a hash map per `if` or per shader argument made lowering quadratic).
pub type Env<'a> = rpds::HashTrieMap<String, Binding<'a>>;

/// The result of an expression.
#[derive(Clone)]
pub enum Lowered<'a> {
    /// A value.
    Val(Value),
    /// A string.
    Str(Option<String>),
    /// A shader, not yet run.
    Shader(Rc<Closure<'a>>),
    /// An error was reported.
    Error,
}

/// An override of a top-level parameter, already converted to a constant.
pub struct Override {
    /// The parameter name.
    pub name: String,
    /// Its value, as the scene or the command line gave it.
    pub value: crate::Value,
    /// Set when some top-level shader used it.
    pub used: std::cell::Cell<bool>,
}

/// The walker.
pub struct Lowerer<'a, 's> {
    syms: &'s Symbols<'a>,
    /// The function being built.
    pub f: Function,
    blocks: Vec<Block>,
    /// Errors found.
    pub errors: Vec<Diagnostic>,
    mode: Mode,
    depth: usize,
    /// Shader calls inlined.
    pub inlined: usize,
    /// Shaders dropped because a condition was constant.
    pub removed: usize,
    /// The shader instance whose code is being lowered (the provenance of what is emitted).
    shader: Option<ShaderId>,
    overrides: Option<&'s [Override]>,
    /// The index in `overrides` of each overridden name.
    override_index: HashMap<&'s str, usize>,
    /// The next expression is wanted as a value: a name that is both a built-in and a
    /// shader (`radiosity`) means the built-in.
    prefer_value: std::cell::Cell<bool>,
    /// User fields used so far (the span of the definition's name, which tells a user's
    /// field from the std field it shadows) and the variables holding them, in order of
    /// first use.
    user_vars: Vec<(Span, crate::ir::VarId)>,
    /// The index in `user_vars` of each user field used, by its definition's name span.
    user_var_index: HashMap<Span, usize>,
    /// The errors reported, by span and message (each is reported once).
    reported: std::collections::HashSet<(Span, String)>,
    /// The bound of the light loop (see [`crate::Session::set_light_loop_bound`]).
    light_loop_bound: u32,
    /// The size limit was hit (reported once).
    too_large: bool,
    /// The run-time parameters made so far of each shader parameter name (the instance
    /// number of the next one, see [`Function::param`]).
    param_instances: HashMap<String, u32>,
    /// The product of the bounds (+1) of the loops being lowered.
    loop_iterations: u64,
    /// Where each string literal was first written (texture names resolve against the
    /// folder of that file).
    pub(crate) string_spans: HashMap<String, Span>,
    /// When set, texture files must exist; relative names resolve against the folder of the
    /// file that wrote them. `sources` names the files.
    texture_files: Option<&'s crate::diag::SourceMap>,
}

impl<'a, 's> Lowerer<'a, 's> {
    /// A walker building a function named `name`.
    pub fn new(syms: &'s Symbols<'a>, mode: Mode, name: &str) -> Lowerer<'a, 's> {
        Lowerer {
            syms,
            f: Function::new(name),
            blocks: vec![Vec::new()],
            errors: Vec::new(),
            mode,
            depth: 0,
            inlined: 0,
            removed: 0,
            shader: None,
            overrides: None,
            override_index: HashMap::new(),
            prefer_value: std::cell::Cell::new(false),
            user_vars: Vec::new(),
            user_var_index: HashMap::new(),
            reported: Default::default(),
            light_loop_bound: MAX_LIGHTS,
            too_large: false,
            param_instances: HashMap::new(),
            loop_iterations: 1,
            string_spans: HashMap::new(),
            texture_files: None,
        }
    }

    /// Makes lowering report texture files that do not exist (names of `sources`' files
    /// give the folders relative names resolve against).
    pub fn check_textures(&mut self, sources: &'s crate::diag::SourceMap) {
        self.texture_files = Some(sources);
    }

    /// Reports `file` if texture checking is on and it does not exist.
    pub(crate) fn check_texture_file(&mut self, file: &str, call: Span) {
        let (Some(sources), Mode::Lower) = (self.texture_files, self.mode) else {
            return;
        };
        let span = self.string_spans.get(file).copied().unwrap_or(call);
        let path = std::path::Path::new(file);
        let resolved = if path.is_absolute() {
            path.to_path_buf()
        } else {
            let dir = sources
                .files
                .get(span.file as usize)
                .and_then(|f| {
                    std::path::Path::new(&f.name)
                        .parent()
                        .map(|p| p.to_path_buf())
                })
                .unwrap_or_default();
            dir.join(path)
        };
        if !resolved.is_file() {
            self.error(
                Diagnostic::error(
                    span,
                    format!("texture file `{}` not found", resolved.display()),
                    "no such file",
                )
                .with_help("texture paths are relative to the file that names them"),
            );
        }
    }

    /// Sets the most lights `each_light` visits (at least 1).
    pub fn set_light_loop_bound(&mut self, lights: u32) {
        self.light_loop_bound = lights.max(1);
    }

    /// Sets the overrides applied to the top-level shader calls of the next [`Self::run_top`].
    pub fn set_overrides(&mut self, o: &'s [Override]) {
        self.overrides = Some(o);
        // The first override of a name is the one used.
        self.override_index = o
            .iter()
            .enumerate()
            .rev()
            .map(|(i, o)| (o.name.as_str(), i))
            .collect();
    }

    /// Finishes: the body is the outermost block; user fields read get their defaults first.
    pub fn finish(mut self) -> (Function, Vec<Diagnostic>) {
        let body = self.blocks.pop().unwrap_or_default();
        // User fields start from their declared defaults at the top of the program.
        let user = std::mem::take(&mut self.user_vars);
        self.blocks.push(Vec::new());
        for (def, var) in user {
            if let Some((ty, default)) = self.syms.field_defined_at(def) {
                let env = Env::new();
                if let Some(v) = self.value_of(default, &env, ty) {
                    self.store_to(Storage::Var(var), v);
                }
            }
        }
        let mut prologue = self.blocks.pop().unwrap_or_default();
        prologue.extend(body);
        self.f.body = prologue;
        crate::ir::renumber(&mut self.f);
        (self.f, self.errors)
    }

    // ---- emission ----------------------------------------------------------------------------

    fn push(&mut self, s: IrStmt) {
        if let Some(b) = self.blocks.last_mut() {
            b.push(s);
        }
    }

    /// Emits a value computed by the current shader instance.
    pub fn emit(&mut self, ty: Type, inst: Inst) -> Value {
        let v = self.f.add_value_of(ty, inst, self.shader);
        self.push(IrStmt::Def(v));
        v
    }

    /// Emits a store on behalf of the current shader instance.
    fn store_to(&mut self, s: Storage, v: Value) {
        self.push(IrStmt::Store(s, v, self.shader));
    }

    /// Runs `body` as the code of a new instance of the shader `name`.
    fn as_instance(&mut self, name: &str, body: impl FnOnce(&mut Self)) {
        let outer = self.shader;
        self.shader = Some(self.f.shader_instance(name));
        body(self);
        self.shader = outer;
    }

    /// A float constant.
    pub fn cf(&mut self, x: f32) -> Value {
        self.emit(Type::Float, Inst::Const(smallvec![x]))
    }

    /// A constant of type `ty`.
    pub fn cconst(&mut self, ty: Type, c: &[f32]) -> Value {
        self.emit(ty, Inst::Const(c.iter().copied().collect()))
    }

    /// The constant bool of `v`, if it is one.
    fn const_bool(&self, v: Value) -> Option<bool> {
        match &self.f.value(v).inst {
            Inst::Const(c) if self.f.ty(v) == Type::Bool => Some(c[0] != 0.0),
            _ => None,
        }
    }

    /// The components of `v` if it is computed from constants alone (a constant, or a
    /// construction, swizzle or pure op of such), folded exactly as the optimizer folds;
    /// `None` otherwise or beyond a small depth. `seen` remembers each value's answer, so a
    /// value used many times (`color(x)` repeats `x`) is folded once.
    fn constant_components(
        &self,
        v: Value,
        depth: usize,
        seen: &mut HashMap<Value, Option<SmallVec<[f32; 4]>>>,
    ) -> Option<SmallVec<[f32; 4]>> {
        if let Some(known) = seen.get(&v) {
            return known.clone();
        }
        if depth > 16 {
            return None;
        }
        let d = self.f.value(v);
        let folded = match &d.inst {
            Inst::Const(c) => Some(c.clone()),
            Inst::Swizzle(a, comps) => self
                .constant_components(*a, depth + 1, seen)
                .and_then(|a| comps.iter().map(|&k| a.get(k as usize).copied()).collect()),
            Inst::Construct(parts) => {
                let mut out = SmallVec::new();
                for p in parts {
                    match self.constant_components(*p, depth + 1, seen) {
                        Some(c) => out.extend(c),
                        None => {
                            seen.insert(v, None);
                            return None;
                        }
                    }
                }
                Some(out)
            }
            Inst::Op(op, args) => {
                let k: Option<SmallVec<[SmallVec<[f32; 4]>; 3]>> = args
                    .iter()
                    .map(|a| self.constant_components(*a, depth + 1, seen))
                    .collect();
                k.and_then(|k| {
                    let refs: SmallVec<[&[f32]; 3]> = k.iter().map(|c| c.as_slice()).collect();
                    crate::ir::eval::eval_op(*op, &refs, d.ty.width())
                        .map(|c| c.into_iter().collect())
                })
            }
            _ => None,
        };
        seen.insert(v, folded.clone());
        folded
    }

    /// A top-level parameter bound to a constant becomes a run-time parameter of the
    /// function (its value the material's), so nothing folds on its value before the
    /// optimizer's `specialize_params` (-O2) binds it.
    fn parameterize(&mut self, name: &str, ty: Type, b: Binding<'a>) -> Binding<'a> {
        let Binding::Val(v) = b else { return b };
        if self.mode != Mode::Lower || !ty.is_parameter() || self.f.ty(v) != ty {
            return b;
        }
        match self.constant_components(v, 0, &mut HashMap::new()) {
            Some(mut c) if c.len() == ty.width() => {
                if ty == Type::Bool {
                    c[0] = if crate::ir::eval::truth(c[0]) {
                        1.0
                    } else {
                        0.0
                    };
                }
                let instance = self.param_instances.entry(name.to_string()).or_insert(0);
                let id = self.f.param(name, *instance, ty, &c);
                *instance += 1;
                Binding::Val(self.emit(ty, Inst::Param(id)))
            }
            _ => b,
        }
    }

    fn const_scalar(&self, v: Value) -> Option<f32> {
        match &self.f.value(v).inst {
            Inst::Const(c) if c.len() == 1 => Some(c[0]),
            _ => None,
        }
    }

    /// Emits `op` over `args` with result type `ty`. While lowering, comparisons and boolean
    /// logic over constants fold (exactly, with the evaluator the optimizer folds with), so
    /// conditions on constant parameters pick a branch.
    pub fn op(&mut self, op: Opcode, ty: Type, args: &[Value]) -> Value {
        use Opcode as O;
        let decides_branches = matches!(
            op,
            O::Lt | O::Le | O::Gt | O::Ge | O::Eq | O::Ne | O::And | O::Or | O::Xor | O::Not
        );
        if self.mode == Mode::Lower && decides_branches {
            let k: Option<SmallVec<[f32; 3]>> =
                args.iter().map(|a| self.const_scalar(*a)).collect();
            let folded = k.and_then(|k| {
                let refs: SmallVec<[&[f32]; 3]> = k.iter().map(std::slice::from_ref).collect();
                crate::ir::eval::eval_op(op, &refs, 1)
            });
            if let Some(b) = folded {
                return self.cconst(Type::Bool, &b);
            }
        }
        self.emit(ty, Inst::Op(op, args.iter().copied().collect()))
    }

    fn load(&mut self, s: Storage) -> Value {
        let ty = self.f.storage_ty(s);
        self.emit(ty, Inst::Load(s))
    }

    /// Loads the built-in field `name`.
    fn load_field(&mut self, name: &str) -> Value {
        self.load_field_at(name, Span::NOWHERE)
    }

    /// Loads the field the name `name` written at `at` denotes.
    fn load_field_at(&mut self, name: &str, at: Span) -> Value {
        let s = self.field_storage(name, at);
        self.load(s)
    }

    /// Where the field the name `name` written at `at` denotes lives: a built-in field's
    /// registers, or for a user field a variable that starts at the field's default (user
    /// fields live for one run of the program; the renderer never sees them). A user's
    /// field that shadows a std field is another variable than the std one.
    pub(crate) fn field_storage(&mut self, name: &str, at: Span) -> Storage {
        if let Some(b) = poxel_vm::builtin_field(name) {
            return Storage::Field(self.f.field(name, Type::of_field(b.ty)));
        }
        let (ty, def) = self
            .syms
            .field(name, at)
            .map_or((Type::Float, Span::NOWHERE), |f| (f.0, f.2));
        if let Some(&i) = self.user_var_index.get(&def) {
            return Storage::Var(self.user_vars[i].1);
        }
        let v = self.f.var(name, ty);
        self.user_var_index.insert(def, self.user_vars.len());
        self.user_vars.push((def, v));
        Storage::Var(v)
    }

    fn store_field(&mut self, name: &str, v: Value) {
        let ty = poxel_vm::builtin_field(name)
            .map(|b| Type::of_field(b.ty))
            .unwrap_or(Type::Float);
        let id = self.f.field(name, ty);
        self.store_to(Storage::Field(id), v);
    }

    fn swizzle(&mut self, v: Value, ty: Type, comps: &[u8]) -> Value {
        self.emit(ty, Inst::Swizzle(v, comps.iter().copied().collect()))
    }

    /// Runs `f` in a new block and returns the block.
    fn block(&mut self, f: impl FnOnce(&mut Self)) -> Block {
        self.blocks.push(Vec::new());
        f(self);
        self.blocks.pop().unwrap_or_default()
    }

    fn error(&mut self, d: Diagnostic) {
        // One error per span and message is enough (a closure checked twice reports once).
        if self.reported.insert((d.span, d.message.clone())) {
            self.errors.push(d);
        }
    }

    // ---- types -------------------------------------------------------------------------------

    /// Converts `v` (type `from`) to `to`, or `None` if it cannot be.
    pub fn coerce(&mut self, v: Value, to: Type) -> Option<Value> {
        let from = self.f.ty(v);
        if from == to || from == Type::Error || to == Type::Error {
            return Some(v);
        }
        match (from, to) {
            (Type::Int, Type::Float) => Some(self.swizzle(v, Type::Float, &[0])),
            (Type::Int | Type::Float, Type::Vec2 | Type::Vec3 | Type::Color) => {
                let v = if from == Type::Int {
                    self.swizzle(v, Type::Float, &[0])
                } else {
                    v
                };
                let n = to.width();
                Some(self.emit(to, Inst::Construct((0..n).map(|_| v).collect())))
            }
            _ => None,
        }
    }

    fn mismatch(&mut self, span: Span, expected: Type, found: Type, what: &str) {
        if found == Type::Error || expected == Type::Error {
            return;
        }
        let mut d = Diagnostic::error(
            span,
            format!("mismatched types: {what} expects `{expected}`, found `{found}`"),
            format!("this is a `{found}`"),
        );
        d = match (expected, found) {
            (Type::Color, Type::Vec3) => d.with_help("convert with `color(…)`"),
            (Type::Vec3, Type::Color) => d.with_help("convert with `vec3(…)`"),
            (Type::Int, Type::Float) => d.with_help("convert with `int(…)` (rounds towards zero)"),
            (Type::Bool, _) => d.with_help("compare it, e.g. `x > 0.0`"),
            _ => d,
        };
        self.error(d);
    }

    /// Lowers `e` as a value of type `ty` (with conversions), reporting mismatches.
    pub fn value_of(&mut self, e: &'a Expr, env: &Env<'a>, ty: Type) -> Option<Value> {
        self.prefer_value.set(true);
        match self.expr(e, env) {
            Lowered::Val(v) => {
                let found = self.f.ty(v);
                match self.coerce(v, ty) {
                    Some(v) => Some(v),
                    None => {
                        self.mismatch(e.span, ty, found, "this");
                        None
                    }
                }
            }
            Lowered::Error => None,
            Lowered::Str(_) => {
                self.mismatch(e.span, ty, Type::Str, "this");
                None
            }
            Lowered::Shader(_) => {
                self.shader_as_value(e.span);
                None
            }
        }
    }

    fn shader_as_value(&mut self, span: Span) {
        self.error(
            Diagnostic::error(span, "a shader is used as a value", "this is a shader")
                .with_help("shaders run in sequence with `>>` or as statements; values are numbers, vectors, colours and booleans"),
        );
    }

    /// Lowers `e` as any value (numeric or bool).
    pub fn any_value(&mut self, e: &'a Expr, env: &Env<'a>) -> Option<Value> {
        self.prefer_value.set(true);
        match self.expr(e, env) {
            Lowered::Val(v) => Some(v),
            Lowered::Error => None,
            Lowered::Str(_) => {
                self.error(
                    Diagnostic::error(e.span, "a string is used as a value", "this is a string")
                        .with_help("strings name files, e.g. `texture(\"wood.png\", uv)`"),
                );
                None
            }
            Lowered::Shader(_) => {
                self.shader_as_value(e.span);
                None
            }
        }
    }

    // ---- shaders -----------------------------------------------------------------------------

    /// Lowers a material or composite body: runs `e` as a shader.
    pub fn run_top(&mut self, e: &'a Expr, env: &Env<'a>) {
        self.run_expr(e, env);
    }

    /// Runs the shader `decl` with all parameters defaulted (or overridden).
    pub fn run_decl(&mut self, decl: &'a ShaderDecl, span: Span) {
        let env = Env::new();
        self.call_shader(decl, &[], span, &env, true);
    }

    /// Checks `decl`: its defaults and body, with parameters as placeholders.
    pub fn check_decl(&mut self, decl: &'a ShaderDecl) {
        let mut env = Env::new();
        for p in &decl.params {
            let ty = self.param_type(&p.ty);
            if let Some(d) = &p.default {
                self.bind_param(p, ty, d, &env, d.span);
            }
            let b = self.placeholder(ty);
            env.insert_mut(p.name.name.clone(), b);
        }
        self.run_body(decl, &env);
    }

    fn placeholder(&mut self, ty: Option<Type>) -> Binding<'a> {
        match ty {
            Some(Type::Shader) => Binding::Shader(Rc::new(Closure {
                expr: None,
                env: Env::new(),
            })),
            Some(Type::Str) => Binding::Str(None),
            Some(t) => {
                let zeros = vec![0.0; t.width()];
                Binding::Val(self.cconst(t, &zeros))
            }
            None => Binding::Error,
        }
    }

    /// The type a parameter declares, reporting unknown types.
    pub fn param_type(&mut self, t: &TypeName) -> Option<Type> {
        match Type::from_name(&t.name.name) {
            Some(ty) if !matches!(ty, Type::Vec4 | Type::Light | Type::Error) => Some(ty),
            _ => {
                self.error(
                    Diagnostic::error(
                        t.name.span,
                        format!("unknown type `{}`", t.name.name),
                        "not a type",
                    )
                    .with_help("types are float, int, bool, vec2, vec3, color, string and shader"),
                );
                None
            }
        }
    }

    fn run_body(&mut self, decl: &'a ShaderDecl, env: &Env<'a>) {
        match &decl.body {
            ShaderBody::Block(stmts) => {
                let mut env = env.clone();
                self.stmts(stmts, &mut env);
            }
            ShaderBody::Composite(e) => self.run_expr(e, env),
        }
    }

    fn run_closure(&mut self, c: &Rc<Closure<'a>>) {
        if let Some(e) = c.expr {
            let env = c.env.clone();
            self.run_shader_expr(e, &env);
        }
    }

    /// Runs `e`, which must be a shader.
    fn run_expr(&mut self, e: &'a Expr, env: &Env<'a>) {
        match self.expr(e, env) {
            Lowered::Shader(c) => self.run_closure(&c),
            Lowered::Error => {}
            Lowered::Val(v) => {
                let ty = self.f.ty(v);
                self.value_as_shader(e.span, ty);
            }
            Lowered::Str(_) => self.value_as_shader(e.span, Type::Str),
        }
    }

    fn value_as_shader(&mut self, span: Span, ty: Type) {
        if ty == Type::Error {
            return;
        }
        self.error(
            Diagnostic::error(span, "expected a shader, found a value", format!("this is a `{ty}`, not a shader"))
                .with_help("call a shader, e.g. `lambert()`, or assign the value in a shader body: `shader s() { C = …; }`"),
        );
    }

    /// True if `e` denotes a shader (decided by its form and the names it uses).
    fn is_shader_expr(&self, e: &Expr, env: &Env<'a>) -> bool {
        match &e.kind {
            ExprKind::Seq(_)
            | ExprKind::While { .. }
            | ExprKind::EachLight(_)
            | ExprKind::SampleLights { .. } => true,
            ExprKind::If(_, t, _) => self.is_shader_expr(t, env),
            ExprKind::Name(n) => match env.get(n) {
                Some(Binding::Shader(_)) => true,
                Some(_) => false,
                None => !self.is_field(n, e.span) && self.syms.has_shader(n, e.span),
            },
            ExprKind::Call { callee, .. } => {
                !env.contains_key(&callee.name)
                    && self.syms.has_shader(&callee.name, callee.span)
                    && !(self.prefer_value.get()
                        && crate::lower::builtins::is_builtin(&callee.name))
            }
            _ => false,
        }
    }

    /// True if the name `n` written at `at` denotes a field.
    fn is_field(&self, n: &str, at: Span) -> bool {
        poxel_vm::builtin_field(n).is_some() || self.syms.has_field(n, at)
    }

    /// Runs a shader expression (already known to be one).
    fn run_shader_expr(&mut self, e: &'a Expr, env: &Env<'a>) {
        match &e.kind {
            ExprKind::Seq(parts) => {
                for part in parts {
                    self.run_expr(part, env);
                }
            }
            ExprKind::If(c, t, o) => {
                let Some(cond) = self.value_of(c, env, Type::Bool) else {
                    // Still check the branches.
                    let _ = self.block(|s| {
                        s.run_expr(t, env);
                        if let Some(o) = o {
                            s.run_expr(o, env);
                        }
                    });
                    return;
                };
                if self.mode == Mode::Lower {
                    if let Some(b) = self.const_bool(cond) {
                        if b {
                            self.run_expr(t, env);
                            self.removed += o.as_ref().map_or(0, |o| count_shaders(o));
                        } else {
                            self.removed += count_shaders(t);
                            if let Some(o) = o {
                                self.run_expr(o, env);
                            }
                        }
                        return;
                    }
                }
                let then = self.block(|s| s.run_expr(t, env));
                let otherwise = self.block(|s| {
                    if let Some(o) = o {
                        s.run_expr(o, env)
                    }
                });
                self.push(IrStmt::If {
                    cond,
                    then,
                    otherwise,
                });
            }
            ExprKind::While { cond, max, body } => {
                let bound = match max {
                    None => {
                        self.error(
                            Diagnostic::error(e.span, "unbounded loop", "this `while` has no bound")
                                .with_help("give the most iterations it may run: `while cond max 16 do shader`")
                                .with_note("every loop must be bounded so that every render terminates"),
                        );
                        1
                    }
                    Some((n, span)) if *n < 1 || *n > MAX_LOOP_BOUND => {
                        self.error(Diagnostic::error(
                            *span,
                            "loop bound out of range",
                            format!("must be between 1 and {MAX_LOOP_BOUND}"),
                        ));
                        1
                    }
                    Some((n, _)) => *n as u32,
                };
                let mut cv = None;
                let header = self.block(|s| cv = s.value_of(cond, env, Type::Bool));
                let outer = self.enter_loop(bound, e.span);
                let body = self.block(|s| s.run_expr(body, env));
                self.loop_iterations = outer;
                if let Some(cond) = cv {
                    self.push(IrStmt::Loop {
                        max: bound,
                        header,
                        cond,
                        body,
                    });
                }
            }
            ExprKind::EachLight(body) => self.each_light(e.span, |s| s.run_expr(body, env)),
            ExprKind::SampleLights { count, body } => {
                let count = match *count {
                    (n, _) if (1..=MAX_LIGHT_DRAWS).contains(&n) => n as u32,
                    (_, span) => {
                        self.error(Diagnostic::error(
                            span,
                            "light count out of range",
                            format!("`sample_lights` draws between 1 and {MAX_LIGHT_DRAWS} lights per shading point"),
                        ));
                        1
                    }
                };
                self.sample_lights(e.span, count, |s| s.run_expr(body, env))
            }
            ExprKind::Name(n) => match env.get(n) {
                Some(Binding::Shader(c)) => {
                    let c = c.clone();
                    self.run_closure(&c)
                }
                _ => {
                    if let Some(decl) = self.syms.shader(n, e.span) {
                        let top = self.overrides.is_some() && self.depth == 0;
                        self.call_shader(decl, &[], e.span, env, top);
                    }
                }
            },
            ExprKind::Call { callee, args } => {
                if let Some(decl) = self.syms.shader(&callee.name, callee.span) {
                    let top = self.overrides.is_some() && self.depth == 0;
                    self.call_shader(decl, args, e.span, env, top);
                }
            }
            _ => {}
        }
    }

    /// `each_light(body)`: a bounded loop over the lights that sets `L`, `Cl`, `Ldist`,
    /// `Lpdf` and `light` before each run of the body.
    pub fn each_light(&mut self, span: Span, body: impl FnOnce(&mut Self)) {
        let caller = self.shader;
        self.as_instance("each_light", |s| {
            s.light_loop(span, caller, LightLoop::Every, body)
        });
    }

    /// `sample_lights(count, body)`: `count` runs of the body, each with a light drawn by
    /// importance (`lightpick`): `L` and `Ldist` as in `each_light`, `Cl` divided by `count`
    /// times the probability of the draw and `Lpdf` multiplied by it (the density of the
    /// `count` draws together, for multiple importance sampling), `light` = -1.
    pub fn sample_lights(&mut self, span: Span, count: u32, body: impl FnOnce(&mut Self)) {
        let caller = self.shader;
        self.as_instance("sample_lights", |s| {
            s.light_loop(span, caller, LightLoop::Drawn(count), body)
        });
    }

    /// The loop of [`Self::each_light`] and [`Self::sample_lights`]; `body` runs as the code
    /// of `caller`.
    fn light_loop(
        &mut self,
        span: Span,
        caller: Option<ShaderId>,
        kind: LightLoop,
        body: impl FnOnce(&mut Self),
    ) {
        let bound = match kind {
            LightLoop::Every => self.light_loop_bound,
            LightLoop::Drawn(count) => count,
        };
        let outer = self.enter_loop(bound, span);
        let n = match kind {
            LightLoop::Every => self.op(Opcode::LightCount, Type::Float, &[]),
            LightLoop::Drawn(count) => self.cconst(Type::Int, &[count as f32]),
        };
        let i = self.f.var("light_index", Type::Int);
        let zero = self.cconst(Type::Int, &[0.0]);
        self.store_to(Storage::Var(i), zero);
        let mut cond = None;
        let header = self.block(|s| {
            let iv = s.load(Storage::Var(i));
            cond = Some(s.op(Opcode::Lt, Type::Bool, &[iv, n]));
        });
        let body = self.block(|s| {
            let iv = s.load(Storage::Var(i));
            let p = s.load_field("P");
            let nn = s.load_field("N");
            let sample = match kind {
                LightLoop::Every => s.op(Opcode::LightSample, Type::Light, &[iv, p, nn]),
                LightLoop::Drawn(_) => s.op(Opcode::LightPick, Type::Light, &[iv, p, nn]),
            };
            let l = s.swizzle(sample, Type::Vec3, &[0, 1, 2]);
            let mut cl = s.swizzle(sample, Type::Color, &[3, 4, 5]);
            let dist = s.swizzle(sample, Type::Float, &[6]);
            let mut pdf = s.swizzle(sample, Type::Float, &[7]);
            let light = match kind {
                LightLoop::Every => iv,
                LightLoop::Drawn(count) => {
                    let share = s.cconst(Type::Float, &[1.0 / count as f32]);
                    cl = s.op(Opcode::Mul, Type::Color, &[cl, share]);
                    let draws = s.cconst(Type::Float, &[count as f32]);
                    pdf = s.op(Opcode::Mul, Type::Float, &[pdf, draws]);
                    s.cconst(Type::Int, &[-1.0])
                }
            };
            s.store_field("L", l);
            s.store_field("Cl", cl);
            s.store_field("Ldist", dist);
            s.store_field("Lpdf", pdf);
            s.store_field("light", light);
            let this = std::mem::replace(&mut s.shader, caller);
            body(s);
            s.shader = this;
            let iv = s.load(Storage::Var(i));
            let one = s.cconst(Type::Int, &[1.0]);
            let next = s.op(Opcode::Add, Type::Int, &[iv, one]);
            s.store_to(Storage::Var(i), next);
        });
        self.loop_iterations = outer;
        if let Some(cond) = cond {
            self.push(IrStmt::Loop {
                max: bound,
                header,
                cond,
                body,
            });
        }
    }

    /// Enters a loop of at most `bound` iterations; returns the enclosing loops' product to
    /// restore afterwards. Nested loops whose bounds multiply beyond
    /// [`MAX_NESTED_ITERATIONS`] are an error: the VM would refuse the program as too costly.
    fn enter_loop(&mut self, bound: u32, span: Span) -> u64 {
        let outer = self.loop_iterations;
        self.loop_iterations = outer.saturating_mul(bound as u64 + 1);
        if self.loop_iterations > MAX_NESTED_ITERATIONS && outer <= MAX_NESTED_ITERATIONS {
            self.error(
                Diagnostic::error(span, "nested loops may run too long", format!("up to {} iterations of this loop's body", self.loop_iterations))
                    .with_help(format!("the bounds of nested loops (each_light counts {}, the number of lights) may multiply to at most {MAX_NESTED_ITERATIONS}", self.light_loop_bound)),
            );
        }
        outer
    }

    /// Binds the arguments of a call to `decl` and, when lowering, inlines its body.
    fn call_shader(
        &mut self,
        decl: &'a ShaderDecl,
        args: &'a [Arg],
        span: Span,
        env: &Env<'a>,
        top: bool,
    ) {
        let (bound, mut ok) = self.match_arguments(decl, args);
        let mut callee_env = Env::new();
        for (i, p) in decl.params.iter().enumerate() {
            let ty = self.param_type(&p.ty);
            let Some(ty) = ty else {
                callee_env.insert_mut(p.name.name.clone(), Binding::Error);
                continue;
            };
            let ov = if top {
                let o = self.overrides.unwrap_or_default();
                self.override_index
                    .get(p.name.name.as_str())
                    .map(|&i| &o[i])
            } else {
                None
            };
            let b = if let Some(ov) = ov {
                self.override_binding(p, ty, ov)
            } else if let Some(a) = bound[i] {
                self.bind_param(p, Some(ty), &a.value, env, a.value.span)
            } else if let Some(d) = &p.default {
                let denv = callee_env.clone();
                self.bind_param(p, Some(ty), d, &denv, d.span)
            } else {
                self.error(
                    Diagnostic::error(
                        span,
                        format!("missing argument `{}` of `{}`", p.name.name, decl.name.name),
                        format!("`{}: {}` has no default", p.name.name, ty),
                    )
                    .with_secondary(p.name.span, "parameter declared here"),
                );
                ok = false;
                Binding::Error
            };
            let b = if top {
                self.parameterize(&p.name.name, ty, b)
            } else {
                b
            };
            callee_env.insert_mut(p.name.name.clone(), b);
        }
        if ok && self.mode == Mode::Lower {
            self.inline_call(decl, &callee_env, span);
        }
    }

    /// The argument given for each parameter of `decl` (positional, then named), and whether
    /// the arguments fit (too many, unknown or repeated names are reported).
    fn match_arguments(
        &mut self,
        decl: &'a ShaderDecl,
        args: &'a [Arg],
    ) -> (Vec<Option<&'a Arg>>, bool) {
        let mut bound: Vec<Option<&'a Arg>> = vec![None; decl.params.len()];
        // Named arguments find their parameter by a map (a scan per argument is quadratic).
        let by_name: HashMap<&str, usize> = if args.iter().any(|a| a.name.is_some()) {
            decl.params
                .iter()
                .enumerate()
                .map(|(i, p)| (p.name.name.as_str(), i))
                .rev()
                .collect()
        } else {
            HashMap::new()
        };
        let mut ok = true;
        let mut positional = 0;
        for a in args {
            match &a.name {
                None => {
                    if positional >= decl.params.len() {
                        self.error(
                            Diagnostic::error(
                                a.value.span,
                                format!(
                                    "too many arguments: `{}` takes {} parameter{}",
                                    decl.name.name,
                                    decl.params.len(),
                                    if decl.params.len() == 1 { "" } else { "s" }
                                ),
                                "unexpected argument",
                            )
                            .with_secondary(decl.name.span, "declared here"),
                        );
                        ok = false;
                    } else {
                        bound[positional] = Some(a);
                    }
                    positional += 1;
                }
                Some(n) => match by_name.get(n.name.as_str()).copied() {
                    None => {
                        let names: Vec<&str> =
                            decl.params.iter().map(|p| p.name.name.as_str()).collect();
                        self.error(
                            Diagnostic::error(
                                n.span,
                                format!("`{}` has no parameter `{}`", decl.name.name, n.name),
                                "unknown parameter",
                            )
                            .with_help(if names.is_empty() {
                                format!("`{}` takes no parameters", decl.name.name)
                            } else {
                                format!("its parameters are: {}", names.join(", "))
                            }),
                        );
                        ok = false;
                    }
                    Some(i) if bound[i].is_some() => {
                        self.error(Diagnostic::error(
                            n.span,
                            format!("parameter `{}` is given twice", n.name),
                            "given again here",
                        ));
                        ok = false;
                    }
                    Some(i) => bound[i] = Some(a),
                },
            }
        }
        (bound, ok)
    }

    /// The binding of a top-level parameter of type `ty` that the scene overrides with `ov`.
    fn override_binding(&mut self, p: &'a Param, ty: Type, ov: &Override) -> Binding<'a> {
        ov.used.set(true);
        match &ov.value {
            crate::Value::Str(s) => Binding::Str(Some(s.clone())),
            v => {
                if v.fits(ty) {
                    Binding::Val(self.cconst(ty, &v.components()))
                } else {
                    let t = v.ty();
                    self.error(
                        Diagnostic::error(
                            p.name.span,
                            format!(
                                "override of `{}` has the wrong type: expected `{ty}`, found `{t}`",
                                p.name.name
                            ),
                            "parameter declared here",
                        )
                        .with_help("scene overrides must match the parameter's type"),
                    );
                    Binding::Error
                }
            }
        }
    }

    /// Inlines the body of `decl` with its parameters bound in `callee_env`, unless the
    /// material is already too large or the calls nest too deeply.
    fn inline_call(&mut self, decl: &'a ShaderDecl, callee_env: &Env<'a>, span: Span) {
        if self.f.values.len() > MAX_IR_VALUES {
            if !self.too_large {
                self.too_large = true;
                self.error(
                    Diagnostic::error(
                        span,
                        "the material is too large after inlining",
                        format!("inlining this call exceeds {MAX_IR_VALUES} IR values"),
                    )
                    .with_help("a shader used twice per level doubles with every level; share work with `let` or loops"),
                );
            }
            return;
        }
        if self.depth >= MAX_INLINE_DEPTH {
            self.error(Diagnostic::error(
                span,
                "shader calls nested too deeply",
                format!("more than {MAX_INLINE_DEPTH} nested calls"),
            ));
            return;
        }
        self.depth += 1;
        self.inlined += 1;
        self.as_instance(&decl.name.name, |s| s.run_body(decl, callee_env));
        self.depth -= 1;
    }

    /// Evaluates the argument (or default) `e` for parameter `p` in `env`.
    fn bind_param(
        &mut self,
        p: &'a Param,
        ty: Option<Type>,
        e: &'a Expr,
        env: &Env<'a>,
        span: Span,
    ) -> Binding<'a> {
        let Some(ty) = ty else {
            return Binding::Error;
        };
        match ty {
            Type::Shader => match self.expr(e, env) {
                Lowered::Shader(c) => {
                    if self.mode == Mode::Check {
                        // Check the argument now: callees are not inlined while checking.
                        let _ = self.block(|s| s.run_closure(&c));
                    }
                    Binding::Shader(c)
                }
                Lowered::Error => Binding::Error,
                Lowered::Val(v) => {
                    let t = self.f.ty(v);
                    if t != Type::Error {
                        self.error(
                            Diagnostic::error(
                                span,
                                format!(
                                    "parameter `{}` expects a shader, found a value",
                                    p.name.name
                                ),
                                format!("this is a `{t}`"),
                            )
                            .with_secondary(p.name.span, "parameter declared here"),
                        );
                    }
                    Binding::Error
                }
                Lowered::Str(_) => {
                    self.error(Diagnostic::error(
                        span,
                        format!(
                            "parameter `{}` expects a shader, found a string",
                            p.name.name
                        ),
                        "this is a string",
                    ));
                    Binding::Error
                }
            },
            Type::Str => match self.expr(e, env) {
                Lowered::Str(s) => Binding::Str(s),
                Lowered::Error => Binding::Error,
                Lowered::Val(v) => {
                    let t = self.f.ty(v);
                    self.mismatch(span, Type::Str, t, &format!("parameter `{}`", p.name.name));
                    Binding::Error
                }
                Lowered::Shader(_) => {
                    self.shader_as_value(span);
                    Binding::Error
                }
            },
            _ => match self.expr(e, env) {
                Lowered::Val(v) => {
                    let found = self.f.ty(v);
                    match self.coerce(v, ty) {
                        Some(v) => Binding::Val(v),
                        None => {
                            self.mismatch(span, ty, found, &format!("parameter `{}`", p.name.name));
                            Binding::Error
                        }
                    }
                }
                Lowered::Error => Binding::Error,
                Lowered::Str(_) => {
                    self.mismatch(span, ty, Type::Str, &format!("parameter `{}`", p.name.name));
                    Binding::Error
                }
                Lowered::Shader(_) => {
                    self.shader_as_value(span);
                    Binding::Error
                }
            },
        }
    }
}

/// The common type of two operands: equal types, a scalar with a vector, int with float.
pub fn unify(a: Type, b: Type) -> Option<Type> {
    if a == Type::Error || b == Type::Error {
        return Some(Type::Error);
    }
    if a == b {
        return Some(a);
    }
    match (a, b) {
        (Type::Int, Type::Float) | (Type::Float, Type::Int) => Some(Type::Float),
        (s, v) | (v, s) if s.is_scalar() && v.is_numeric() && !v.is_scalar() => Some(v),
        _ => None,
    }
}

pub(crate) fn has_duplicates(c: &[u8]) -> bool {
    c.iter().enumerate().any(|(i, x)| c[..i].contains(x))
}

/// For each statement of `stmts`, whether it is a `let` whose name a later statement
/// assigns to before a `let` shadows it (such a `let` needs a variable), and the names the
/// block assigns to before shadowing them. One backward pass (a forward scan per `let` was
/// quadratic); nested blocks are scanned once per enclosing block, and blocks nest at most
/// [`crate::parser::MAX_NESTING`] deep.
pub(crate) fn reassigned_lets(stmts: &[Stmt]) -> (Vec<bool>, HashMap<&str, bool>) {
    let mut reassigned = vec![false; stmts.len()];
    // For the statements after the current one: does the first one deciding a name assign it
    // (true) or shadow it (false)?
    let mut later: HashMap<&str, bool> = HashMap::new();
    for (i, s) in stmts.iter().enumerate().rev() {
        match s {
            Stmt::Let { name, .. } => {
                reassigned[i] = later.get(name.name.as_str()) == Some(&true);
                later.insert(&name.name, false);
            }
            Stmt::Assign { target, .. } => {
                later.insert(&target.name, true);
            }
            Stmt::If {
                then, otherwise, ..
            } => {
                for block in [then, otherwise] {
                    for (n, assigned) in reassigned_lets(block).1 {
                        if assigned {
                            later.insert(n, true);
                        }
                    }
                }
            }
            Stmt::Expr(_) => {}
        }
    }
    (reassigned, later)
}

/// The number of shader calls written in `e` (for `shaders_removed`).
fn count_shaders(e: &Expr) -> usize {
    match &e.kind {
        ExprKind::Call { .. } | ExprKind::Name(_) => 1,
        ExprKind::Binary(_, a, b) => count_shaders(a) + count_shaders(b),
        ExprKind::Seq(parts) => parts.iter().map(count_shaders).sum(),
        ExprKind::If(_, t, o) => count_shaders(t) + o.as_ref().map_or(0, |o| count_shaders(o)),
        ExprKind::While { body, .. }
        | ExprKind::EachLight(body)
        | ExprKind::SampleLights { body, .. } => 1 + count_shaders(body),
        _ => 0,
    }
}

/// The candidate nearest to `n` by edit distance, if near enough to be a likely typo.
pub fn closest<'c>(n: &str, candidates: &[&'c str]) -> Option<&'c str> {
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let d = edit_distance(n, c);
        if d <= (n.chars().count() / 3).max(usize::from(n.len() > 1))
            && best.is_none_or(|(bd, bc)| d < bd || (d == bd && *c < bc))
        {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().take(64).collect();
    let b: Vec<char> = b.chars().take(64).collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(!ca.eq_ignore_ascii_case(cb));
            cur.push(sub.min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}

/// Collects the shader names `e` refers to (for recursion detection).
pub fn shader_refs<'e>(e: &'e Expr, out: &mut Vec<(&'e str, Span)>) {
    match &e.kind {
        ExprKind::Name(n) if poxel_vm::builtin_field(n).is_none() => out.push((n, e.span)),
        ExprKind::Call { callee, args } => {
            out.push((&callee.name, callee.span));
            for a in args {
                shader_refs(&a.value, out);
            }
        }
        ExprKind::Swizzle(x, _)
        | ExprKind::Neg(x)
        | ExprKind::Not(x)
        | ExprKind::EachLight(x)
        | ExprKind::SampleLights { body: x, .. } => shader_refs(x, out),
        ExprKind::Binary(_, a, b) => {
            shader_refs(a, out);
            shader_refs(b, out);
        }
        ExprKind::Seq(parts) => {
            for part in parts {
                shader_refs(part, out);
            }
        }
        ExprKind::If(c, t, o) => {
            shader_refs(c, out);
            shader_refs(t, out);
            if let Some(o) = o {
                shader_refs(o, out);
            }
        }
        ExprKind::While { cond, body, .. } => {
            shader_refs(cond, out);
            shader_refs(body, out);
        }
        _ => {}
    }
}

/// Collects the shader names a block refers to.
pub fn stmt_refs<'e>(stmts: &'e [Stmt], out: &mut Vec<(&'e str, Span)>) {
    for s in stmts {
        match s {
            Stmt::Let { value, .. } | Stmt::Assign { value, .. } => shader_refs(value, out),
            Stmt::If {
                cond,
                then,
                otherwise,
                ..
            } => {
                shader_refs(cond, out);
                stmt_refs(then, out);
                stmt_refs(otherwise, out);
            }
            Stmt::Expr(e) => shader_refs(e, out),
        }
    }
}
