//! Built-in functions: math, vectors, noise, optics, conversions, constructors and the host
//! services. [`BUILTINS`] has one row per built-in: its name, its parameters as arity errors
//! show them, and how a call lowers — one IR opcode for the component-wise math, a function
//! of this file for the rest.

use super::{unify, Env, Lowered, Lowerer};
use crate::ast::{Arg, Ident};
use crate::diag::{Diagnostic, Span};
use crate::ir::{Inst, Opcode, Value};
use crate::types::Type;
use smallvec::SmallVec;

/// One built-in function.
pub struct Builtin {
    /// The name (it cannot be redefined as a shader).
    pub name: &'static str,
    /// The parameters, as arity errors show them: `(a, b)`.
    pub params: &'static str,
    lowering: Lowering,
}

/// What an `int` operand of a component-wise built-in gives.
#[derive(Copy, Clone, PartialEq, Eq)]
enum Ints {
    /// An `int` (`abs`, `floor`, `min`, …: exact on integers).
    Kept,
    /// A `float`.
    Float,
}

/// How a call of a built-in lowers.
#[derive(Copy, Clone)]
enum Lowering {
    /// One component-wise opcode over numbers or vectors with scalar broadcast, as many
    /// operands as the opcode takes.
    Map(Opcode, Ints),
    /// A function of this file.
    Special(fn(&mut Lowerer<'_, '_>, &Call<'_>) -> Option<Value>),
    /// A control shader (`each_light`), lowered with the shaders; as a value it is an arity
    /// error.
    Shader,
}

use Lowering::{Map, Special};

macro_rules! builtins {
    ($( $name:literal $params:literal => $lowering:expr; )*) => {
        /// Every built-in function.
        pub const BUILTINS: &[Builtin] = &[
            $( Builtin { name: $name, params: $params, lowering: $lowering }, )*
        ];
    };
}

builtins! {
    // Component-wise math: one opcode each.
    "abs" "(x)" => Map(Opcode::Abs, Ints::Kept);
    "sign" "(x)" => Map(Opcode::Sign, Ints::Kept);
    "floor" "(x)" => Map(Opcode::Floor, Ints::Kept);
    "ceil" "(x)" => Map(Opcode::Ceil, Ints::Kept);
    "fract" "(x)" => Map(Opcode::Fract, Ints::Float);
    "sqrt" "(x)" => Map(Opcode::Sqrt, Ints::Float);
    "sin" "(x)" => Map(Opcode::Sin, Ints::Float);
    "cos" "(x)" => Map(Opcode::Cos, Ints::Float);
    "tan" "(x)" => Map(Opcode::Tan, Ints::Float);
    "asin" "(x)" => Map(Opcode::Asin, Ints::Float);
    "acos" "(x)" => Map(Opcode::Acos, Ints::Float);
    "atan" "(x)" => Map(Opcode::Atan, Ints::Float);
    "exp" "(x)" => Map(Opcode::Exp, Ints::Float);
    "exp2" "(x)" => Map(Opcode::Exp2, Ints::Float);
    "log" "(x)" => Map(Opcode::Log, Ints::Float);
    "min" "(a, b)" => Map(Opcode::Min, Ints::Kept);
    "max" "(a, b)" => Map(Opcode::Max, Ints::Kept);
    "mod" "(a, b)" => Map(Opcode::Mod, Ints::Float);
    "pow" "(a, b)" => Map(Opcode::Pow, Ints::Float);
    "atan2" "(y, x)" => Map(Opcode::Atan2, Ints::Float);
    "step" "(edge, x)" => Map(Opcode::Step, Ints::Float);
    "mix" "(a, b, t)" => Map(Opcode::Mix, Ints::Float);
    "clamp" "(x, lo, hi)" => Map(Opcode::Clamp, Ints::Float);
    "smoothstep" "(e0, e1, x)" => Map(Opcode::Smoothstep, Ints::Float);
    // Vectors.
    "dot" "(a, b)" => Special(dot);
    "length" "(x)" => Special(length);
    "distance" "(a, b)" => Special(distance);
    "normalize" "(x)" => Special(normalize);
    "cross" "(a, b)" => Special(cross);
    "reflect" "(i, n)" => Special(reflect);
    "refract" "(i, n, eta)" => Special(refract);
    "faceforward" "(n, i, nref)" => Special(faceforward);
    // Noise.
    "noise" "(p)" => Special(noise);
    "fbm" "(p, octaves)" => Special(fbm);
    // MaterialX's noises, exactly as MaterialX computes them (`mx_noise.glsl`).
    "mx_noise" "(p)" => Special(mx_noise);
    "mx_noise3" "(p)" => Special(mx_noise);
    "mx_cellnoise" "(p)" => Special(mx_cellnoise);
    "mx_fractal" "(p, octaves, lacunarity, diminish)" => Special(mx_fractal);
    "mx_fractal3" "(p, octaves, lacunarity, diminish)" => Special(mx_fractal);
    "mx_worley" "(p, jitter, style[, metric])" => Special(mx_worley);
    "mx_worley3" "(p, jitter, style[, metric])" => Special(mx_worley);
    // Host services.
    "texture" "(file[, uv])" => Special(texture);
    "texture_alpha" "(file[, uv])" => Special(texture);
    "visible" "() or (p, l, dist)" => Special(visible);
    "trace" "(origin, direction)" => Special(trace);
    "bounce" "(origin, direction, normal, pdf)" => Special(bounce);
    "light_pdf" "()" => Special(light_pdf);
    "sample" "(dimension)" => Special(sample);
    "radiosity" "() or (p, n)" => Special(radiosity);
    "radiosity_indirect" "() or (p, n)" => Special(radiosity);
    // Optics and colour.
    "fresnel" "(cos_theta, eta)" => Special(fresnel);
    "schlick" "(cos_theta, f0)" => Special(schlick);
    "luminance" "(x)" => Special(luminance);
    // Choice, conversions, constructors.
    "select" "(cond, a, b)" => Special(select);
    "float" "(x)" => Special(convert);
    "int" "(x)" => Special(convert);
    "bool" "(x)" => Special(convert);
    "vec2" "(components…)" => Special(construct);
    "vec3" "(components…)" => Special(construct);
    "color" "(components…)" => Special(construct);
    "each_light" "(x)" => Lowering::Shader;
    "sample_lights" "(count, x)" => Lowering::Shader;
}

/// The built-in named `name`.
fn lookup(name: &str) -> Option<&'static Builtin> {
    BUILTINS.iter().find(|b| b.name == name)
}

/// True if `name` is a built-in function.
pub fn is_builtin(name: &str) -> bool {
    lookup(name).is_some()
}

/// The parameters of `name` as shown in arity errors.
fn signature(name: &str) -> &'static str {
    lookup(name).map_or("(x)", |b| b.params)
}

/// A call of a built-in with its arguments lowered.
struct Call<'c> {
    name: &'c str,
    /// The file name `texture` and `texture_alpha` take first (`Some(None)`: a string
    /// parameter not known while checking).
    file: Option<Option<String>>,
    /// The value arguments and where they were written.
    args: &'c [(Value, Span)],
    /// The whole call.
    span: Span,
}

impl Call<'_> {
    fn arg(&self, i: usize) -> Value {
        self.args[i].0
    }
    fn n(&self) -> usize {
        self.args.len()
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
        let builtin = lookup(name)?;
        if let Some(a) = args.iter().find_map(|a| a.name.as_ref()) {
            self.push_error(
                Diagnostic::error(
                    a.span,
                    format!("built-in `{name}` takes positional arguments"),
                    "named argument",
                )
                .with_help(format!("call it as `{name}{}`", builtin.params)),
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
        let call = Call {
            name,
            file,
            args: &vals,
            span,
        };
        let value = match builtin.lowering {
            Map(op, ints) => self.map(op, ints, &call),
            Special(lower) => lower(self, &call),
            Lowering::Shader => {
                self.arity(name, span, call.n());
                None
            }
        };
        Some(value.map_or(Lowered::Error, Lowered::Val))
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

    /// True if `call` has `k` arguments; reports an arity error if not.
    fn want(&mut self, call: &Call, k: usize) -> bool {
        if call.n() != k {
            self.arity(call.name, call.span, call.n());
            false
        } else {
            true
        }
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

    /// [`Self::expect_type`] for argument `i` of `call`, named after the built-in.
    fn expect_arg(
        &mut self,
        call: &Call,
        i: usize,
        ok: impl Fn(Type) -> bool,
        expected: &str,
    ) -> bool {
        let (v, s) = call.args[i];
        self.expect_type(v, s, call.name, ok, expected)
    }

    /// A component-wise built-in: one operand must be a number or vector; several get their
    /// common type.
    fn map(&mut self, op: Opcode, ints: Ints, call: &Call) -> Option<Value> {
        if !self.want(call, op.arity()) {
            return None;
        }
        let t = if op.arity() == 1 {
            if !self.expect_arg(call, 0, Type::is_numeric, "a number or vector") {
                return None;
            }
            self.f.ty(call.arg(0))
        } else {
            self.common(call.name, call.args)?
        };
        let rt = if t == Type::Int && ints == Ints::Float {
            Type::Float
        } else {
            t
        };
        let args: SmallVec<[Value; 3]> = call.args.iter().map(|a| a.0).collect();
        Some(self.op(op, rt, &args))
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

    /// Exact dielectric Fresnel reflectance for unpolarized light (Walter et al. 2007, eq. 22):
    /// `c = |cos θ|`, `g² = η² − 1 + c²` (total internal reflection where negative, giving 1),
    /// `F = ½ ((g−c)/(g+c))² (1 + ((c(g+c)−1)/(c(g−c)+1))²)`.
    fn fresnel(&mut self, cos: Value, eta: Value) -> Value {
        let c = self.op(Opcode::Abs, Type::Float, &[cos]);
        let one = self.cf(1.0);
        let zero = self.cf(0.0);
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

// ---- vectors ---------------------------------------------------------------------------------

fn vec3ish(t: Type) -> bool {
    matches!(t, Type::Vec3 | Type::Color)
}

fn dot(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 2) {
        return None;
    }
    let t = l.common(call.name, call.args)?;
    let (a, b) = (call.arg(0), call.arg(1));
    Some(if t.is_scalar() {
        l.op(Opcode::Mul, Type::Float, &[a, b])
    } else {
        l.op(Opcode::Dot, Type::Float, &[a, b])
    })
}

fn distance(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 2) {
        return None;
    }
    let t = l.common(call.name, call.args)?;
    let d = l.op(Opcode::Sub, t, &[call.arg(0), call.arg(1)]);
    Some(l.op(Opcode::Length, Type::Float, &[d]))
}

fn length(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 1) || !l.expect_arg(call, 0, Type::is_numeric, "a vector") {
        return None;
    }
    Some(l.op(Opcode::Length, Type::Float, &[call.arg(0)]))
}

fn normalize(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 1) || !l.expect_arg(call, 0, Type::is_numeric, "a vector") {
        return None;
    }
    let t = l.f.ty(call.arg(0));
    Some(l.op(Opcode::Normalize, t, &[call.arg(0)]))
}

fn cross(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 2) {
        return None;
    }
    for i in 0..2 {
        if !l.expect_arg(call, i, vec3ish, "a `vec3`") {
            return None;
        }
    }
    let rt = l.f.ty(call.arg(0));
    Some(l.op(Opcode::Cross, rt, &[call.arg(0), call.arg(1)]))
}

fn reflect(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 2) {
        return None;
    }
    let rt = l.common(call.name, call.args)?;
    Some(l.op(Opcode::Reflect, rt, &[call.arg(0), call.arg(1)]))
}

fn faceforward(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 3) {
        return None;
    }
    let rt = l.common(call.name, call.args)?;
    let args = [call.arg(0), call.arg(1), call.arg(2)];
    Some(l.op(Opcode::Faceforward, rt, &args))
}

fn refract(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 3) {
        return None;
    }
    for i in 0..2 {
        if !l.expect_arg(call, i, |t| t == Type::Vec3, "a `vec3`") {
            return None;
        }
    }
    if !l.expect_arg(call, 2, |t| t.is_scalar(), "a `float` ratio") {
        return None;
    }
    let args = [call.arg(0), call.arg(1), call.arg(2)];
    Some(l.op(Opcode::Refract, Type::Vec3, &args))
}

// ---- noise -----------------------------------------------------------------------------------

/// A noise position: a float, vec2 or vec3.
fn position(t: Type) -> bool {
    matches!(t, Type::Float | Type::Int | Type::Vec2 | Type::Vec3)
}

fn noise(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 1) || !l.expect_arg(call, 0, position, "a float, vec2 or vec3 position") {
        return None;
    }
    Some(l.op(Opcode::Noise, Type::Float, &[call.arg(0)]))
}

fn fbm(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 2)
        || !l.expect_arg(call, 0, position, "a float, vec2 or vec3 position")
        || !l.expect_arg(call, 1, |t| t.is_scalar(), "a number of octaves")
    {
        return None;
    }
    Some(l.op(Opcode::Fbm, Type::Float, &[call.arg(0), call.arg(1)]))
}

/// A position of MaterialX's 2-D and 3-D noises: a vec2 or vec3.
fn planar_or_solid(t: Type) -> bool {
    matches!(t, Type::Vec2 | Type::Vec3)
}

/// `mx_noise(p)` (`mx_perlin_noise_float`) and `mx_noise3(p)` (`mx_perlin_noise_vec3`).
fn mx_noise(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 1) || !l.expect_arg(call, 0, planar_or_solid, "a vec2 or vec3 position") {
        return None;
    }
    Some(if call.name == "mx_noise3" {
        l.op(Opcode::MxNoise3, Type::Vec3, &[call.arg(0)])
    } else {
        l.op(Opcode::MxNoise, Type::Float, &[call.arg(0)])
    })
}

/// `mx_cellnoise(p)` (`mx_cell_noise_float`) of a float, vec2 or vec3.
fn mx_cellnoise(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 1) || !l.expect_arg(call, 0, position, "a float, vec2 or vec3 position") {
        return None;
    }
    Some(l.op(Opcode::MxCell, Type::Float, &[call.arg(0)]))
}

/// `mx_fractal(p, octaves, lacunarity, diminish)` (`mx_fractal2d/3d_noise_float`) and
/// `mx_fractal3` (`…_vec3`).
fn mx_fractal(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 4) || !l.expect_arg(call, 0, planar_or_solid, "a vec2 or vec3 position") {
        return None;
    }
    for (i, what) in [
        (1, "a number of octaves"),
        (2, "a `float` lacunarity"),
        (3, "a `float` diminish"),
    ] {
        if !l.expect_arg(call, i, |t| t.is_scalar(), what) {
            return None;
        }
    }
    let args = [call.arg(0), call.arg(1), call.arg(2), call.arg(3)];
    Some(if call.name == "mx_fractal3" {
        l.op(Opcode::MxFractal3, Type::Vec3, &args)
    } else {
        l.op(Opcode::MxFractal, Type::Float, &args)
    })
}

/// `mx_worley(p, jitter, style[, metric])` (`mx_worley_noise_float`) and `mx_worley3`
/// (`mx_worley_noise_vec3`; `mx_worley_noise_vec2` is its `.xy`). The metric defaults to 0
/// (Euclidean), as MaterialX's nodes pass it.
fn mx_worley(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !(3..=4).contains(&call.n()) {
        l.arity(call.name, call.span, call.n());
        return None;
    }
    if !l.expect_arg(call, 0, planar_or_solid, "a vec2 or vec3 position") {
        return None;
    }
    for (i, what) in [
        (1, "a `float` jitter"),
        (2, "an `int` style"),
        (3, "an `int` metric"),
    ] {
        if i < call.n() && !l.expect_arg(call, i, |t| t.is_scalar(), what) {
            return None;
        }
    }
    let metric = if call.n() == 4 {
        call.arg(3)
    } else {
        l.cf(0.0)
    };
    let args = [call.arg(0), call.arg(1), call.arg(2), metric];
    Some(if call.name == "mx_worley3" {
        l.op(Opcode::MxWorley3, Type::Vec3, &args)
    } else {
        l.op(Opcode::MxWorley, Type::Float, &args)
    })
}

// ---- host services ---------------------------------------------------------------------------

/// `texture(file[, uv])` (colour) and `texture_alpha(file[, uv])`.
fn texture(l: &mut Lowerer, call: &Call) -> Option<Value> {
    let uv = match call.n() {
        0 => l.load_field("uv"),
        1 => {
            if !l.expect_arg(call, 0, |t| t == Type::Vec2, "`vec2` coordinates") {
                return None;
            }
            call.arg(0)
        }
        n => {
            l.arity(call.name, call.span, n + 1);
            return None;
        }
    };
    // The filter footprint: the larger of the uv steps between neighbouring pixels.
    let dx = l.load_field("duvdx");
    let dy = l.load_field("duvdy");
    let lx = l.op(Opcode::Length, Type::Float, &[dx]);
    let ly = l.op(Opcode::Length, Type::Float, &[dy]);
    let width = l.op(Opcode::Max, Type::Float, &[lx, ly]);
    let slot = match call.file.clone().flatten() {
        Some(f) => {
            l.check_texture_file(&f, call.span);
            l.f.texture(&f)
        }
        None => l.f.texture("<parameter>"),
    };
    let t = l.emit(Type::Vec4, Inst::Texture(slot, uv, width));
    Some(if call.name == "texture" {
        l.emit(
            Type::Color,
            Inst::Swizzle(t, SmallVec::from_slice(&[0, 1, 2])),
        )
    } else {
        l.emit(Type::Float, Inst::Swizzle(t, SmallVec::from_slice(&[3])))
    })
}

/// `visible()` (from `P` along `L` to `Ldist`) or `visible(p, l, dist)`.
fn visible(l: &mut Lowerer, call: &Call) -> Option<Value> {
    let (p, dir, d) = match call.n() {
        0 => (l.load_field("P"), l.load_field("L"), l.load_field("Ldist")),
        3 => {
            for i in 0..2 {
                if !l.expect_arg(call, i, |t| t == Type::Vec3, "a `vec3`") {
                    return None;
                }
            }
            if !l.expect_arg(call, 2, |t| t.is_scalar(), "a distance") {
                return None;
            }
            (call.arg(0), call.arg(1), call.arg(2))
        }
        n => {
            l.arity(call.name, call.span, n);
            return None;
        }
    };
    Some(l.op(Opcode::Visible, Type::Bool, &[p, dir, d]))
}

fn trace(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 2) {
        return None;
    }
    for i in 0..2 {
        if !l.expect_arg(call, i, |t| t == Type::Vec3, "a `vec3`") {
            return None;
        }
    }
    Some(l.op(Opcode::Trace, Type::Color, &[call.arg(0), call.arg(1)]))
}

/// `bounce(origin, direction, normal, pdf)`: a secondary ray along a direction the shader
/// sampled with solid-angle density `pdf` about `normal` (the host weights the light it finds
/// on emitters against light sampling).
fn bounce(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 4) {
        return None;
    }
    for i in 0..3 {
        if !l.expect_arg(call, i, |t| t == Type::Vec3, "a `vec3`") {
            return None;
        }
    }
    if !l.expect_arg(call, 3, |t| t.is_scalar(), "a `float` density") {
        return None;
    }
    let args = [call.arg(0), call.arg(1), call.arg(2), call.arg(3)];
    Some(l.op(Opcode::Bounce, Type::Color, &args))
}

/// `light_pdf()`: the density with which light sampling from the ray's origin picks the
/// shaded point.
fn light_pdf(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 0) {
        return None;
    }
    Some(l.op(Opcode::LightPdf, Type::Float, &[]))
}

/// `sample(dimension)`: dimensions `dimension` to `dimension + 2` of the sample, a `vec3` in
/// `[0, 1)³`.
fn sample(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 1) || !l.expect_arg(call, 0, |t| t.is_scalar(), "a number (the dimension)") {
        return None;
    }
    Some(l.op(Opcode::Sample, Type::Vec3, &[call.arg(0)]))
}

/// `radiosity()` and `radiosity_indirect()` (at `P`, `N`), or with `(p, n)`.
fn radiosity(l: &mut Lowerer, call: &Call) -> Option<Value> {
    let (p, n) = match call.n() {
        0 => (l.load_field("P"), l.load_field("N")),
        2 => {
            for i in 0..2 {
                if !l.expect_arg(call, i, |t| t == Type::Vec3, "a `vec3`") {
                    return None;
                }
            }
            (call.arg(0), call.arg(1))
        }
        n => {
            l.arity(call.name, call.span, n);
            return None;
        }
    };
    let op = if call.name == "radiosity_indirect" {
        Opcode::RadiosityIndirect
    } else {
        Opcode::Radiosity
    };
    Some(l.op(op, Type::Color, &[p, n]))
}

// ---- optics and colour -----------------------------------------------------------------------

fn fresnel(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 2) {
        return None;
    }
    for i in 0..2 {
        if !l.expect_arg(call, i, |t| t.is_scalar(), "a `float`") {
            return None;
        }
    }
    Some(l.fresnel(call.arg(0), call.arg(1)))
}

/// `f0 + (1 - f0) (1 - cos)^5`.
fn schlick(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 2) || !l.expect_arg(call, 0, |t| t.is_scalar(), "a `float` cosine") {
        return None;
    }
    let f0 = call.arg(1);
    let t = l.f.ty(f0);
    let reflectance = |t: Type| matches!(t, Type::Float | Type::Int | Type::Color);
    if !l.expect_arg(call, 1, reflectance, "a `float` or `color` reflectance") {
        return None;
    }
    let rt = if t == Type::Int { Type::Float } else { t };
    let one = l.cf(1.0);
    let m = l.op(Opcode::Sub, Type::Float, &[one, call.arg(0)]);
    let z = l.cf(0.0);
    let m = l.op(Opcode::Max, Type::Float, &[m, z]);
    let five = l.cf(5.0);
    let p = l.op(Opcode::Pow, Type::Float, &[m, five]);
    let inv = l.op(Opcode::Sub, rt, &[one, f0]);
    let s = l.op(Opcode::Mul, rt, &[inv, p]);
    Some(l.op(Opcode::Add, rt, &[f0, s]))
}

/// Rec. 709 luminance of a colour.
fn luminance(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 1) || !l.expect_arg(call, 0, |t| t == Type::Color, "a `color`") {
        return None;
    }
    let w = l.cconst(Type::Color, &[0.2126, 0.7152, 0.0722]);
    Some(l.op(Opcode::Dot, Type::Float, &[call.arg(0), w]))
}

// ---- choice, conversions, constructors -------------------------------------------------------

fn select(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 3) || !l.expect_arg(call, 0, |t| t == Type::Bool, "a `bool` condition") {
        return None;
    }
    let rt = l.common(call.name, &call.args[1..])?;
    let (m, a, b) = (call.arg(0), call.arg(1), call.arg(2));
    if rt == Type::Bool {
        // m ? a : b == (m && a) || (!m && b)
        let a = l.op(Opcode::And, Type::Bool, &[m, a]);
        let nm = l.op(Opcode::Not, Type::Bool, &[m]);
        let b = l.op(Opcode::And, Type::Bool, &[nm, b]);
        return Some(l.op(Opcode::Or, Type::Bool, &[a, b]));
    }
    Some(l.op(Opcode::Select, rt, &[m, a, b]))
}

/// `float(x)`, `int(x)` (towards zero) and `bool(x)` of a number or bool.
fn convert(l: &mut Lowerer, call: &Call) -> Option<Value> {
    if !l.want(call, 1) {
        return None;
    }
    let name = call.name;
    let (v, s) = call.args[0];
    let t = l.f.ty(v);
    if !t.is_scalar() && t != Type::Bool {
        l.push_error(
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
        ("bool", _) => l.op(Opcode::FloatToMask, Type::Bool, &[v]),
        (_, Type::Bool) => {
            let f = l.op(Opcode::MaskToFloat, Type::Float, &[v]);
            if name == "int" {
                l.emit(Type::Int, Inst::Swizzle(f, SmallVec::from_slice(&[0])))
            } else {
                f
            }
        }
        ("float", _) => l.emit(Type::Float, Inst::Swizzle(v, SmallVec::from_slice(&[0]))),
        ("int", Type::Int) => v,
        _ => {
            // Towards zero: sign(x) * floor(|x|).
            let a = l.op(Opcode::Abs, Type::Float, &[v]);
            let fl = l.op(Opcode::Floor, Type::Float, &[a]);
            let sg = l.op(Opcode::Sign, Type::Float, &[v]);
            l.op(Opcode::Mul, Type::Int, &[sg, fl])
        }
    })
}

/// `vec2(…)`, `vec3(…)`, `color(…)`: one number (every component), one vector of the width,
/// or the components.
fn construct(l: &mut Lowerer, call: &Call) -> Option<Value> {
    let rt = match call.name {
        "vec2" => Type::Vec2,
        "vec3" => Type::Vec3,
        _ => Type::Color,
    };
    let (vals, span) = (call.args, call.span);
    let want = rt.width();
    if vals.len() == 1 {
        let (v, s) = vals[0];
        let t = l.f.ty(v);
        if t.is_scalar() {
            return l.coerce(v, rt);
        }
        if t.width() == want && t.is_numeric() {
            return Some(l.emit(rt, Inst::Swizzle(v, (0..want as u8).collect())));
        }
        if t == Type::Error {
            return None;
        }
        l.push_error(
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
        let t = l.f.ty(*v);
        if !t.is_numeric() {
            l.push_error(Diagnostic::error(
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
                let c = l.emit(Type::Float, Inst::Swizzle(*v, SmallVec::from_slice(&[k])));
                parts.push(c);
            }
        }
    }
    if total != want {
        l.push_error(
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
    Some(l.emit(rt, Inst::Construct(parts)))
}
