//! Built-in functions: math, vectors, noise, constructors and the host services.

use super::{unify, Env, Lowered, Lowerer};
use crate::ast::{Arg, Ident};
use crate::diag::{Diagnostic, Span};
use crate::ir::{Inst, Opcode, Value};
use crate::types::Type;
use smallvec::SmallVec;

/// The names of every built-in function (they cannot be redefined as shaders).
pub const BUILTINS: &[&str] = &[
    "abs",
    "sign",
    "floor",
    "ceil",
    "fract",
    "sqrt",
    "sin",
    "cos",
    "tan",
    "asin",
    "acos",
    "atan",
    "exp",
    "log",
    "min",
    "max",
    "mod",
    "pow",
    "atan2",
    "step",
    "mix",
    "clamp",
    "smoothstep",
    "dot",
    "length",
    "distance",
    "normalize",
    "cross",
    "reflect",
    "refract",
    "faceforward",
    "noise",
    "fbm",
    "texture",
    "texture_alpha",
    "visible",
    "trace",
    "radiosity",
    "fresnel",
    "schlick",
    "luminance",
    "select",
    "float",
    "int",
    "bool",
    "vec2",
    "vec3",
    "color",
    "each_light",
];

/// True if `name` is a built-in function.
pub fn is_builtin(name: &str) -> bool {
    BUILTINS.contains(&name)
}

const UNARY: &[(&str, Opcode)] = &[
    ("abs", Opcode::Abs),
    ("sign", Opcode::Sign),
    ("floor", Opcode::Floor),
    ("ceil", Opcode::Ceil),
    ("fract", Opcode::Fract),
    ("sqrt", Opcode::Sqrt),
    ("sin", Opcode::Sin),
    ("cos", Opcode::Cos),
    ("tan", Opcode::Tan),
    ("asin", Opcode::Asin),
    ("acos", Opcode::Acos),
    ("atan", Opcode::Atan),
    ("exp", Opcode::Exp),
    ("log", Opcode::Log),
];

const BINARY: &[(&str, Opcode)] = &[
    ("min", Opcode::Min),
    ("max", Opcode::Max),
    ("mod", Opcode::Mod),
    ("pow", Opcode::Pow),
    ("atan2", Opcode::Atan2),
    ("step", Opcode::Step),
];

/// `(name, parameter list)` as shown in arity errors.
fn signature(name: &str) -> &'static str {
    match name {
        "min" | "max" | "mod" | "pow" => "(a, b)",
        "atan2" => "(y, x)",
        "step" => "(edge, x)",
        "mix" => "(a, b, t)",
        "clamp" => "(x, lo, hi)",
        "smoothstep" => "(e0, e1, x)",
        "dot" | "cross" | "distance" => "(a, b)",
        "reflect" => "(i, n)",
        "refract" => "(i, n, eta)",
        "faceforward" => "(n, i, nref)",
        "noise" => "(p)",
        "fbm" => "(p, octaves)",
        "texture" | "texture_alpha" => "(file[, uv])",
        "visible" => "() or (p, l, dist)",
        "trace" => "(origin, direction)",
        "radiosity" => "() or (p, n)",
        "fresnel" => "(cos_theta, eta)",
        "schlick" => "(cos_theta, f0)",
        "select" => "(cond, a, b)",
        "float" | "int" | "bool" | "luminance" => "(x)",
        "vec2" | "vec3" | "color" => "(components…)",
        _ => "(x)",
    }
}

impl<'a> Lowerer<'a, '_> {
    /// Lowers a call of a built-in, or `None` if `callee` is not one.
    pub fn builtin(
        &mut self,
        callee: &'a Ident,
        args: &'a [Arg],
        span: Span,
        env: &Env<'a>,
    ) -> Option<Lowered<'a>> {
        let name = callee.name.as_str();
        if !is_builtin(name) {
            return None;
        }
        if let Some(a) = args.iter().find_map(|a| a.name.as_ref()) {
            self.push_error(
                Diagnostic::error(
                    a.span,
                    format!("built-in `{name}` takes positional arguments"),
                    "named argument",
                )
                .with_help(format!("call it as `{name}{}`", signature(name))),
            );
            return Some(Lowered::Error);
        }
        // `texture` takes a string first; everything else takes values.
        let (file, rest) = if matches!(name, "texture" | "texture_alpha") {
            match args.first().map(|a| self.expr(&a.value, env)) {
                Some(Lowered::Str(s)) => (Some(s), &args[1..]),
                Some(Lowered::Error) => return Some(Lowered::Error),
                Some(_) => {
                    self.push_error(
                        Diagnostic::error(
                            args[0].value.span,
                            format!("`{name}` expects a file name first"),
                            "not a string",
                        )
                        .with_help(format!("write `{name}(\"file.png\", uv)`")),
                    );
                    return Some(Lowered::Error);
                }
                None => {
                    self.arity(name, span, 0);
                    return Some(Lowered::Error);
                }
            }
        } else {
            (None, args)
        };
        let mut vals = Vec::with_capacity(rest.len());
        for a in rest {
            match self.any_value(&a.value, env) {
                Some(v) => vals.push((v, a.value.span)),
                None => return Some(Lowered::Error),
            }
        }
        let r = self.builtin_values(name, file, &vals, span);
        Some(match r {
            Some(v) => Lowered::Val(v),
            None => Lowered::Error,
        })
    }

    fn push_error(&mut self, d: Diagnostic) {
        self.errors.push(d);
    }

    fn arity(&mut self, name: &str, span: Span, found: usize) {
        self.push_error(
            Diagnostic::error(
                span,
                format!("wrong number of arguments to `{name}`: found {found}"),
                "wrong arity",
            )
            .with_help(format!("`{name}` is called as `{name}{}`", signature(name))),
        );
    }

    fn expect_type(
        &mut self,
        v: Value,
        span: Span,
        what: &str,
        ok: impl Fn(Type) -> bool,
        expected: &str,
    ) -> bool {
        let t = self.f.ty(v);
        if t == Type::Error || ok(t) {
            return true;
        }
        self.push_error(Diagnostic::error(
            span,
            format!("mismatched types: {what} expects {expected}, found `{t}`"),
            format!("this is a `{t}`"),
        ));
        false
    }

    fn builtin_values(
        &mut self,
        name: &str,
        file: Option<Option<String>>,
        vals: &[(Value, Span)],
        span: Span,
    ) -> Option<Value> {
        let n = vals.len();
        let ty = |s: &Self, i: usize| s.f.ty(vals[i].0);
        let numeric = |t: Type| t.is_numeric();
        let want = |s: &mut Self, k: usize| -> bool {
            if n != k {
                s.arity(name, span, n);
                false
            } else {
                true
            }
        };
        if let Some((_, op)) = UNARY.iter().find(|(x, _)| *x == name) {
            if !want(self, 1)
                || !self.expect_type(vals[0].0, vals[0].1, name, numeric, "a number or vector")
            {
                return None;
            }
            let t = ty(self, 0);
            let keep_int = matches!(
                op,
                Opcode::Abs | Opcode::Sign | Opcode::Floor | Opcode::Ceil
            );
            let rt = if t == Type::Int && !keep_int {
                Type::Float
            } else {
                t
            };
            return Some(self.op(*op, rt, &[vals[0].0]));
        }
        if let Some((_, op)) = BINARY.iter().find(|(x, _)| *x == name) {
            if !want(self, 2) {
                return None;
            }
            let rt = self.common(name, vals)?;
            let rt = if rt == Type::Int && !matches!(op, Opcode::Min | Opcode::Max) {
                Type::Float
            } else {
                rt
            };
            return Some(self.op(*op, rt, &[vals[0].0, vals[1].0]));
        }
        let vec3ish = |t: Type| matches!(t, Type::Vec3 | Type::Color);
        match name {
            "mix" | "clamp" | "smoothstep" => {
                if !want(self, 3) {
                    return None;
                }
                let rt = self.common(name, vals)?;
                let rt = if rt == Type::Int { Type::Float } else { rt };
                let op = match name {
                    "mix" => Opcode::Mix,
                    "clamp" => Opcode::Clamp,
                    _ => Opcode::Smoothstep,
                };
                Some(self.op(op, rt, &[vals[0].0, vals[1].0, vals[2].0]))
            }
            "dot" | "distance" => {
                if !want(self, 2) {
                    return None;
                }
                let t = self.common(name, vals)?;
                if t.is_scalar() && name == "dot" {
                    return Some(self.op(Opcode::Mul, Type::Float, &[vals[0].0, vals[1].0]));
                }
                if name == "dot" {
                    Some(self.op(Opcode::Dot, Type::Float, &[vals[0].0, vals[1].0]))
                } else {
                    let d = self.op(Opcode::Sub, t, &[vals[0].0, vals[1].0]);
                    Some(self.op(Opcode::Length, Type::Float, &[d]))
                }
            }
            "length" | "normalize" => {
                if !want(self, 1)
                    || !self.expect_type(vals[0].0, vals[0].1, name, numeric, "a vector")
                {
                    return None;
                }
                let t = ty(self, 0);
                if name == "length" {
                    Some(self.op(Opcode::Length, Type::Float, &[vals[0].0]))
                } else {
                    Some(self.op(Opcode::Normalize, t, &[vals[0].0]))
                }
            }
            "cross" => {
                if !want(self, 2) {
                    return None;
                }
                for (v, s) in vals {
                    if !self.expect_type(*v, *s, "cross", vec3ish, "a `vec3`") {
                        return None;
                    }
                }
                let rt = ty(self, 0);
                Some(self.op(Opcode::Cross, rt, &[vals[0].0, vals[1].0]))
            }
            "reflect" => {
                if !want(self, 2) {
                    return None;
                }
                let rt = self.common(name, vals)?;
                Some(self.op(Opcode::Reflect, rt, &[vals[0].0, vals[1].0]))
            }
            "faceforward" => {
                if !want(self, 3) {
                    return None;
                }
                let rt = self.common(name, vals)?;
                Some(self.op(Opcode::Faceforward, rt, &[vals[0].0, vals[1].0, vals[2].0]))
            }
            "refract" => {
                if !want(self, 3) {
                    return None;
                }
                for (v, s) in &vals[..2] {
                    if !self.expect_type(*v, *s, "refract", |t| t == Type::Vec3, "a `vec3`") {
                        return None;
                    }
                }
                if !self.expect_type(
                    vals[2].0,
                    vals[2].1,
                    "refract",
                    |t| t.is_scalar(),
                    "a `float` ratio",
                ) {
                    return None;
                }
                Some(self.op(
                    Opcode::Refract,
                    Type::Vec3,
                    &[vals[0].0, vals[1].0, vals[2].0],
                ))
            }
            "noise" | "fbm" => {
                if !want(self, if name == "noise" { 1 } else { 2 }) {
                    return None;
                }
                let pos = |t: Type| matches!(t, Type::Float | Type::Int | Type::Vec2 | Type::Vec3);
                if !self.expect_type(
                    vals[0].0,
                    vals[0].1,
                    name,
                    pos,
                    "a float, vec2 or vec3 position",
                ) {
                    return None;
                }
                if name == "noise" {
                    Some(self.op(Opcode::Noise, Type::Float, &[vals[0].0]))
                } else {
                    if !self.expect_type(
                        vals[1].0,
                        vals[1].1,
                        "fbm",
                        |t| t.is_scalar(),
                        "a number of octaves",
                    ) {
                        return None;
                    }
                    Some(self.op(Opcode::Fbm, Type::Float, &[vals[0].0, vals[1].0]))
                }
            }
            "texture" | "texture_alpha" => {
                let uv = match n {
                    0 => self.load_field("uv"),
                    1 => {
                        if !self.expect_type(
                            vals[0].0,
                            vals[0].1,
                            name,
                            |t| t == Type::Vec2,
                            "`vec2` coordinates",
                        ) {
                            return None;
                        }
                        vals[0].0
                    }
                    _ => {
                        self.arity(name, span, n + 1);
                        return None;
                    }
                };
                // The filter footprint: the larger of the uv steps between neighbouring pixels.
                let dx = self.load_field("duvdx");
                let dy = self.load_field("duvdy");
                let lx = self.op(Opcode::Length, Type::Float, &[dx]);
                let ly = self.op(Opcode::Length, Type::Float, &[dy]);
                let width = self.op(Opcode::Max, Type::Float, &[lx, ly]);
                let slot = match file.flatten() {
                    Some(f) => {
                        self.check_texture_file(&f, span);
                        self.f.texture(&f)
                    }
                    None => self.f.texture("<parameter>"),
                };
                let t = self.emit(Type::Vec4, Inst::Texture(slot, uv, width));
                Some(if name == "texture" {
                    self.emit(
                        Type::Color,
                        Inst::Swizzle(t, SmallVec::from_slice(&[0, 1, 2])),
                    )
                } else {
                    self.emit(Type::Float, Inst::Swizzle(t, SmallVec::from_slice(&[3])))
                })
            }
            "visible" => {
                let (p, l, d) = match n {
                    0 => (
                        self.load_field("P"),
                        self.load_field("L"),
                        self.load_field("Ldist"),
                    ),
                    3 => {
                        for (v, s) in &vals[..2] {
                            if !self.expect_type(*v, *s, "visible", |t| t == Type::Vec3, "a `vec3`")
                            {
                                return None;
                            }
                        }
                        if !self.expect_type(
                            vals[2].0,
                            vals[2].1,
                            "visible",
                            |t| t.is_scalar(),
                            "a distance",
                        ) {
                            return None;
                        }
                        (vals[0].0, vals[1].0, vals[2].0)
                    }
                    _ => {
                        self.arity(name, span, n);
                        return None;
                    }
                };
                Some(self.op(Opcode::Visible, Type::Bool, &[p, l, d]))
            }
            "trace" => {
                if !want(self, 2) {
                    return None;
                }
                for (v, s) in vals {
                    if !self.expect_type(*v, *s, "trace", |t| t == Type::Vec3, "a `vec3`") {
                        return None;
                    }
                }
                Some(self.op(Opcode::Trace, Type::Color, &[vals[0].0, vals[1].0]))
            }
            "radiosity" => {
                let (p, nn) = match n {
                    0 => (self.load_field("P"), self.load_field("N")),
                    2 => {
                        for (v, s) in vals {
                            if !self.expect_type(
                                *v,
                                *s,
                                "radiosity",
                                |t| t == Type::Vec3,
                                "a `vec3`",
                            ) {
                                return None;
                            }
                        }
                        (vals[0].0, vals[1].0)
                    }
                    _ => {
                        self.arity(name, span, n);
                        return None;
                    }
                };
                Some(self.op(Opcode::Radiosity, Type::Color, &[p, nn]))
            }
            "fresnel" => {
                if !want(self, 2) {
                    return None;
                }
                for (v, s) in vals {
                    if !self.expect_type(*v, *s, "fresnel", |t| t.is_scalar(), "a `float`") {
                        return None;
                    }
                }
                Some(self.fresnel(vals[0].0, vals[1].0))
            }
            "schlick" => {
                if !want(self, 2) {
                    return None;
                }
                if !self.expect_type(
                    vals[0].0,
                    vals[0].1,
                    "schlick",
                    |t| t.is_scalar(),
                    "a `float` cosine",
                ) {
                    return None;
                }
                let f0 = vals[1].0;
                let t = self.f.ty(f0);
                if !self.expect_type(
                    f0,
                    vals[1].1,
                    "schlick",
                    |t| matches!(t, Type::Float | Type::Int | Type::Color),
                    "a `float` or `color` reflectance",
                ) {
                    return None;
                }
                let rt = if t == Type::Int { Type::Float } else { t };
                // f0 + (1 - f0) (1 - cos)^5
                let one = self.cf(1.0);
                let m = self.op(Opcode::Sub, Type::Float, &[one, vals[0].0]);
                let z = self_zero(self);
                let m = self.op(Opcode::Max, Type::Float, &[m, z]);
                let five = self.cf(5.0);
                let p = self.op(Opcode::Pow, Type::Float, &[m, five]);
                let inv = self.op(Opcode::Sub, rt, &[one, f0]);
                let s = self.op(Opcode::Mul, rt, &[inv, p]);
                Some(self.op(Opcode::Add, rt, &[f0, s]))
            }
            "luminance" => {
                if !want(self, 1)
                    || !self.expect_type(
                        vals[0].0,
                        vals[0].1,
                        name,
                        |t| t == Type::Color,
                        "a `color`",
                    )
                {
                    return None;
                }
                let w = self.cconst(Type::Color, &[0.2126, 0.7152, 0.0722]);
                Some(self.op(Opcode::Dot, Type::Float, &[vals[0].0, w]))
            }
            "select" => {
                if !want(self, 3)
                    || !self.expect_type(
                        vals[0].0,
                        vals[0].1,
                        name,
                        |t| t == Type::Bool,
                        "a `bool` condition",
                    )
                {
                    return None;
                }
                let rt = self.common(name, &vals[1..])?;
                if rt == Type::Bool {
                    // m ? a : b == (m && a) || (!m && b)
                    let a = self.op(Opcode::And, Type::Bool, &[vals[0].0, vals[1].0]);
                    let nm = self.op(Opcode::Not, Type::Bool, &[vals[0].0]);
                    let b = self.op(Opcode::And, Type::Bool, &[nm, vals[2].0]);
                    return Some(self.op(Opcode::Or, Type::Bool, &[a, b]));
                }
                Some(self.op(Opcode::Select, rt, &[vals[0].0, vals[1].0, vals[2].0]))
            }
            "float" | "int" | "bool" => {
                if !want(self, 1) {
                    return None;
                }
                let (v, s) = vals[0];
                let t = self.f.ty(v);
                if !t.is_scalar() && t != Type::Bool {
                    self.push_error(
                        Diagnostic::error(
                            s,
                            format!("`{name}(…)` converts a number or bool, found `{t}`"),
                            format!("this is a `{t}`"),
                        )
                        .with_help("take a component first, e.g. `v.x`"),
                    );
                    return None;
                }
                Some(match (name, t) {
                    ("bool", Type::Bool) => v,
                    ("bool", _) => self.op(Opcode::FloatToMask, Type::Bool, &[v]),
                    (_, Type::Bool) => {
                        let f = self.op(Opcode::MaskToFloat, Type::Float, &[v]);
                        if name == "int" {
                            self.emit(Type::Int, Inst::Swizzle(f, SmallVec::from_slice(&[0])))
                        } else {
                            f
                        }
                    }
                    ("float", _) => {
                        self.emit(Type::Float, Inst::Swizzle(v, SmallVec::from_slice(&[0])))
                    }
                    ("int", Type::Int) => v,
                    _ => {
                        // Towards zero: sign(x) * floor(|x|).
                        let a = self.op(Opcode::Abs, Type::Float, &[v]);
                        let fl = self.op(Opcode::Floor, Type::Float, &[a]);
                        let sg = self.op(Opcode::Sign, Type::Float, &[v]);
                        self.op(Opcode::Mul, Type::Int, &[sg, fl])
                    }
                })
            }
            "vec2" | "vec3" | "color" => {
                let rt = match name {
                    "vec2" => Type::Vec2,
                    "vec3" => Type::Vec3,
                    _ => Type::Color,
                };
                self.construct(rt, vals, span)
            }
            _ => {
                self.arity(name, span, n);
                None
            }
        }
    }

    /// The common type of the operands of a built-in.
    fn common(&mut self, name: &str, vals: &[(Value, Span)]) -> Option<Type> {
        let mut t = self.f.ty(vals[0].0);
        for (v, s) in vals {
            let vt = self.f.ty(*v);
            if !vt.is_numeric() && vt != Type::Error {
                self.push_error(Diagnostic::error(
                    *s,
                    format!("`{name}` expects numbers or vectors, found `{vt}`"),
                    format!("this is a `{vt}`"),
                ));
                return None;
            }
            match unify(t, vt) {
                Some(u) => t = u,
                None => {
                    let mut d = Diagnostic::error(
                        *s,
                        format!("mismatched types in `{name}`: `{t}` and `{vt}`"),
                        format!("this is a `{vt}`"),
                    );
                    if matches!(
                        (t, vt),
                        (Type::Vec3, Type::Color) | (Type::Color, Type::Vec3)
                    ) {
                        d = d.with_help("convert with `color(…)` or `vec3(…)`");
                    }
                    self.push_error(d);
                    return None;
                }
            }
        }
        Some(t)
    }

    fn construct(&mut self, rt: Type, vals: &[(Value, Span)], span: Span) -> Option<Value> {
        let want = rt.width();
        if vals.len() == 1 {
            let (v, s) = vals[0];
            let t = self.f.ty(v);
            if t.is_scalar() {
                return self.coerce(v, rt);
            }
            if t.width() == want && t.is_numeric() {
                return Some(self.emit(rt, Inst::Swizzle(v, (0..want as u8).collect())));
            }
            if t == Type::Error {
                return None;
            }
            self.push_error(
                Diagnostic::error(
                    s,
                    format!("cannot make a `{rt}` from a `{t}`"),
                    format!("this is a `{t}`"),
                )
                .with_help(format!(
                    "a `{rt}` takes one number, one {want}-component vector or {want} components"
                )),
            );
            return None;
        }
        let mut parts: SmallVec<[Value; 4]> = SmallVec::new();
        let mut total = 0;
        for (v, s) in vals {
            let t = self.f.ty(*v);
            if !t.is_numeric() {
                self.push_error(Diagnostic::error(
                    *s,
                    format!("cannot make a `{rt}` from a `{t}`"),
                    "not a number",
                ));
                return None;
            }
            total += t.width();
            if t.is_scalar() {
                parts.push(*v);
            } else {
                for k in 0..t.width() as u8 {
                    let c = self.emit(Type::Float, Inst::Swizzle(*v, SmallVec::from_slice(&[k])));
                    parts.push(c);
                }
            }
        }
        if total != want {
            self.push_error(
                Diagnostic::error(
                    span,
                    format!("a `{rt}` needs {want} components, found {total}"),
                    "wrong number of components",
                )
                .with_help(format!(
                    "give one number (all components) or {want} components"
                )),
            );
            return None;
        }
        Some(self.emit(rt, Inst::Construct(parts)))
    }

    /// Exact dielectric Fresnel reflectance for unpolarized light (Walter et al. 2007, eq. 22):
    /// `c = |cos θ|`, `g² = η² − 1 + c²` (total internal reflection where negative, giving 1),
    /// `F = ½ ((g−c)/(g+c))² (1 + ((c(g+c)−1)/(c(g−c)+1))²)`.
    fn fresnel(&mut self, cos: Value, eta: Value) -> Value {
        let c = self.op(Opcode::Abs, Type::Float, &[cos]);
        let one = self.cf(1.0);
        let zero = self_zero(self);
        let e2 = self.op(Opcode::Mul, Type::Float, &[eta, eta]);
        let e2m1 = self.op(Opcode::Sub, Type::Float, &[e2, one]);
        let c2 = self.op(Opcode::Mul, Type::Float, &[c, c]);
        let g2 = self.op(Opcode::Add, Type::Float, &[e2m1, c2]);
        let tir = self.op(Opcode::Lt, Type::Bool, &[g2, zero]);
        let g2p = self.op(Opcode::Max, Type::Float, &[g2, zero]);
        let g = self.op(Opcode::Sqrt, Type::Float, &[g2p]);
        let gmc = self.op(Opcode::Sub, Type::Float, &[g, c]);
        let gpc = self.op(Opcode::Add, Type::Float, &[g, c]);
        let a = self.op(Opcode::Div, Type::Float, &[gmc, gpc]);
        let cgpc = self.op(Opcode::Mul, Type::Float, &[c, gpc]);
        let num = self.op(Opcode::Sub, Type::Float, &[cgpc, one]);
        let cgmc = self.op(Opcode::Mul, Type::Float, &[c, gmc]);
        let den = self.op(Opcode::Add, Type::Float, &[cgmc, one]);
        let b = self.op(Opcode::Div, Type::Float, &[num, den]);
        let half = self.cf(0.5);
        let a2 = self.op(Opcode::Mul, Type::Float, &[a, a]);
        let b2 = self.op(Opcode::Mul, Type::Float, &[b, b]);
        let opb2 = self.op(Opcode::Add, Type::Float, &[one, b2]);
        let ha2 = self.op(Opcode::Mul, Type::Float, &[half, a2]);
        let f = self.op(Opcode::Mul, Type::Float, &[ha2, opb2]);
        // g + c = 0 only at grazing incidence on a matched interface (eta = 1, cos = 0), where
        // the formula is 0/0: take the grazing limit of every eta > 1, total reflection.
        let grazing = self.op(Opcode::Le, Type::Bool, &[gpc, zero]);
        let reflect_all = self.op(Opcode::Or, Type::Bool, &[tir, grazing]);
        self.op(Opcode::Select, Type::Float, &[reflect_all, one, f])
    }
}

fn self_zero(s: &mut Lowerer<'_, '_>) -> Value {
    s.cf(0.0)
}
