//! Poxel's implementations of the MaterialX nodes MaterialX implements in shading-language
//! code (its `genglsl`/`genosl` sources) rather than by a node graph: `NATIVE` has one row
//! per node category, each translating the node's inputs as its GLSL implementation computes
//! them (the source line it follows is quoted). The categories MaterialX defines by a node
//! graph (`place2d`, `tiledimage`, `ramp4`, …) are not here: their graphs are expanded
//! (`translate.rs`).
//!
//! Four-component values (`color4`, `vector4`) are two expressions each, their first three
//! components and their fourth ([`crate::types`]). A [`Native::Channelwise`] row computes
//! every component alike, as GLSL's vector operators do, and is run once on the first three
//! components and once on the fourth; a [`Native::Whole`] row reads four-component inputs
//! with [`NodeCx::input4`] and gives each four-component output as two expressions.

use crate::document::ElementId;
use crate::library::NodeDef;
use crate::translate::{Scope, Translator, Val};
use crate::types::MxType;
use poxel_compiler::builder::{call, field, float, E};
use std::collections::HashMap;

/// What a native implementation sees of a node: its definition and its inputs' values.
pub struct NodeCx<'t, 'a> {
    /// The resolved definition.
    pub def: &'a NodeDef,
    /// Every input with a type poxel holds, given or defaulted (in a channel-wise run, one
    /// part of each four-component input).
    pub values: &'t HashMap<String, Val>,
    /// The types of the outputs, in the definition's order, as the implementation computes
    /// them (in a channel-wise run, the part's: `color3` or `float` for a `color4`).
    pub outputs: Vec<MxType>,
    pub(crate) translator: &'t mut Translator<'a>,
    pub(crate) scope: &'t Scope<'a>,
    pub(crate) node: ElementId,
}

impl NodeCx<'_, '_> {
    /// The expression of input `name` (not a four-component one: [`NodeCx::input4`]).
    pub fn input(&self, name: &str) -> Result<E, String> {
        let v = self.value(name)?;
        match v.w {
            None => Ok(v.e.clone()),
            Some(_) => Err(format!(
                "input `{name}` is a {}, which this implementation does not read",
                crate::types::type_name(v.ty)
            )),
        }
    }

    fn value(&self, name: &str) -> Result<&Val, String> {
        self.values
            .get(name)
            .ok_or_else(|| format!("the definition has no input `{name}` poxel can hold"))
    }

    /// The first three components and the fourth of four-component input `name`.
    pub fn input4(&self, name: &str) -> Result<(E, E), String> {
        let v = self.value(name)?;
        match &v.w {
            Some(w) => Ok((v.e.clone(), w.clone())),
            None => Err(format!(
                "input `{name}` is a {}, not a four-component value",
                crate::types::type_name(v.ty)
            )),
        }
    }

    /// [`NodeCx::input4`], each part bound to a local.
    pub fn shared4(&mut self, name: &str) -> Result<(E, E), String> {
        let (e, w) = self.input4(name)?;
        Ok((self.translator.bind(e), self.translator.bind(w)))
    }

    /// The type of input `name`.
    pub fn input_type(&self, name: &str) -> Option<MxType> {
        self.values.get(name).map(|v| v.ty)
    }

    /// The type of the node's (first) output, as the implementation computes it.
    pub fn out_type(&self) -> MxType {
        self.outputs.first().copied().unwrap_or(MxType::Other)
    }

    /// Input `name`, bound to a local when it is used more than once.
    pub fn shared(&mut self, name: &str) -> Result<E, String> {
        let e = self.input(name)?;
        Ok(self.translator.bind(e))
    }

    /// The text of input `name` when it is written in the document (a string, a file name,
    /// or a literal number): uniform inputs are read from it.
    pub fn text(&self, name: &str) -> Option<&str> {
        self.values.get(name).and_then(|v| v.text.as_deref())
    }

    /// Warns once, at the node, that `what` is accepted but not honoured.
    pub fn ignored(&mut self, what: &str) {
        let place = self.scope.place(self.node);
        self.translator.warn(&place, what.to_string());
    }
}

/// A native implementation's function: the node's outputs, in the definition's order, a
/// four-component output as two expressions (its first three components, then its fourth).
pub type NativeFn = fn(&mut NodeCx) -> Result<Vec<E>, String>;

/// A native implementation, and how it treats four-component values.
#[derive(Copy, Clone)]
pub enum Native {
    /// Computes each component alike (GLSL's `+`, `abs`, `mix`, `?:` of vectors): a node with
    /// four-component values runs it once on their first three components and once on the
    /// fourth, every other input the same both times.
    Channelwise(NativeFn),
    /// Computes the node as a whole, reading four-component inputs with [`NodeCx::input4`].
    Whole(NativeFn),
}

impl Native {
    /// The function.
    pub fn function(self) -> NativeFn {
        match self {
            Native::Channelwise(f) | Native::Whole(f) => f,
        }
    }
}

use Native::{Channelwise, Whole};

/// The implementation of nodes of category `node`, if poxel has one.
pub fn native(node: &str) -> Option<Native> {
    NATIVE
        .iter()
        .chain(crate::noise::NOISE)
        .find(|(n, _)| *n == node)
        .map(|(_, f)| *f)
}

/// The categories poxel implements, for coverage lists.
pub fn native_categories() -> impl Iterator<Item = &'static str> {
    NATIVE.iter().chain(crate::noise::NOISE).map(|(n, _)| *n)
}

fn one(e: E) -> Result<Vec<E>, String> {
    Ok(vec![e])
}

/// `f(in)` for a built-in `f` of the language.
fn unary(cx: &mut NodeCx, f: &str) -> Result<Vec<E>, String> {
    one(call(f, [cx.input("in")?]))
}

/// `f(in1, in2)`.
fn binary(cx: &mut NodeCx, f: &str) -> Result<Vec<E>, String> {
    one(call(f, [cx.input("in1")?, cx.input("in2")?]))
}

/// `(mix * blended) + ((1 - mix) * bg)`, the compositing nodes' form.
fn composite(cx: &mut NodeCx, blended: E) -> Result<Vec<E>, String> {
    let mix = cx.shared("mix")?;
    one(mix.clone() * blended + (float(1.0) - mix) * cx.input("bg")?)
}

/// A comparison node: `cond ? in1 : in2`, or the condition itself for a boolean result.
fn conditional(cx: &mut NodeCx, cond: E) -> Result<Vec<E>, String> {
    if cx.def.input("in1").is_none() || cx.out_type() == MxType::Boolean {
        return one(cond);
    }
    one(call("select", [cond, cx.input("in1")?, cx.input("in2")?]))
}

fn component(v: E, ty: MxType, i: usize) -> E {
    let names = match ty {
        MxType::Color3 => ["r", "g", "b"],
        _ => ["x", "y", "z"],
    };
    v.swizzle(names[i])
}

/// The geometric property `name` (a `defaultgeomprop`), where poxel has it.
pub fn geomprop(name: &str) -> Option<Val> {
    let v = Val::number;
    Some(match name {
        "UV0" => v(MxType::Vector2, field("uv")),
        "Pobject" | "Pworld" => v(MxType::Vector3, field("P")),
        "Nobject" | "Nworld" => v(MxType::Vector3, field("N")),
        "Tobject" | "Tworld" => v(MxType::Vector3, call("normalize", [field("dPdu")])),
        "Bobject" | "Bworld" => v(MxType::Vector3, call("normalize", [field("dPdv")])),
        _ => return None,
    })
}

/// A geometric node with a `space` input: poxel holds world space only (object space is
/// world space for an object without transform).
fn spatial(cx: &mut NodeCx, world: E) -> Result<Vec<E>, String> {
    if cx.text("space").is_some_and(|s| s != "world") {
        cx.ignored("`space` other than world: poxel's geometry is in world space");
    }
    one(world)
}

/// An address mode of `image` (`uaddressmode`, `vaddressmode`): the coordinate as the
/// lookup (which repeats) takes it, and whether it is inside the image (for `constant`).
fn address(cx: &mut NodeCx, input: &str, c: E) -> Result<(E, Option<E>), String> {
    Ok(match cx.text(input).unwrap_or("periodic") {
        "periodic" => (c, None),
        "clamp" => (call("clamp", [c, float(0.0), float(1.0)]), None),
        // 1 − |mod(c, 2) − 1|: 0 → 0, 1 → 1, 2 → 0, reflected in between.
        "mirror" => (
            float(1.0) - call("abs", [call("mod", [c, float(2.0)]) - float(1.0)]),
            None,
        ),
        "constant" => {
            let c = cx.translator.bind(c);
            let inside = c.clone().ge(float(0.0)).and(c.clone().le(float(1.0)));
            (c, Some(inside))
        }
        other => {
            return Err(format!(
                "`{input}` `{other}` is not an address mode (constant, clamp, periodic, mirror)"
            ))
        }
    })
}

/// `image`: a lookup of the file in its colour space (`srgb_texture` decoded from sRGB;
/// `lin_rec709` and `none` as stored); the `default` value where the file cannot be read
/// (with a warning naming it) and, with address mode `constant`, outside the image.
fn image(cx: &mut NodeCx) -> Result<Vec<E>, String> {
    let file = cx.values.get("file").cloned();
    let default = match cx.out_type().first_three() {
        Some(_) => {
            let (d, w) = cx.shared4("default")?;
            vec![d, w]
        }
        None => vec![cx.shared("default")?],
    };
    let name = file
        .as_ref()
        .and_then(|f| f.text.clone())
        .unwrap_or_default();
    if name.is_empty() {
        cx.ignored("`image` without a file: its default value is used");
        return Ok(default);
    }
    if !std::path::Path::new(&name).is_file() {
        cx.ignored(&format!(
            "image file `{name}` cannot be read (not a regular file): its default value is used"
        ));
        return Ok(default);
    }
    let prefix = match file.as_ref().and_then(|f| f.colorspace.as_deref()) {
        None | Some("" | "lin_rec709" | "none") => "linear:",
        Some("srgb_texture") => "srgb:",
        Some(other) => {
            return Err(format!(
                "colour space `{other}` of `{name}` is not supported (srgb_texture, lin_rec709 and none are)"
            ))
        }
    };
    for (input, normal) in [("filtertype", "linear"), ("layer", ""), ("framerange", "")] {
        if cx.text(input).is_some_and(|t| t != normal) {
            cx.ignored(&format!(
                "`{input}` of `image` is accepted but ignored (poxel filters trilinearly, one layer, one frame)"
            ));
        }
    }
    let uv = cx.shared("texcoord")?;
    let (u, inside_u) = address(cx, "uaddressmode", uv.clone().swizzle("x"))?;
    let (v, inside_v) = address(cx, "vaddressmode", uv.swizzle("y"))?;
    let file = poxel_compiler::builder::string(&format!("{prefix}{name}"));
    let at = call("vec2", [u, v]);
    let lookup = cx
        .translator
        .bind(call("texture", [file.clone(), at.clone()]));
    // `texture_alpha`: the file's alpha, 1 for a file without one (as MaterialX's loaders
    // expand it).
    let alpha = || call("texture_alpha", [file.clone(), at.clone()]);
    let xyz = |lookup: E| {
        call(
            "vec3",
            [
                lookup.clone().swizzle("r"),
                lookup.clone().swizzle("g"),
                lookup.swizzle("b"),
            ],
        )
    };
    let values = match cx.out_type() {
        MxType::Color3 => vec![lookup],
        MxType::Float => vec![lookup.swizzle("r")],
        MxType::Vector2 => vec![call(
            "vec2",
            [lookup.clone().swizzle("r"), lookup.swizzle("g")],
        )],
        MxType::Vector3 => vec![xyz(lookup)],
        MxType::Color4 => vec![lookup, alpha()],
        MxType::Vector4 => vec![xyz(lookup), alpha()],
        other => {
            return Err(format!(
                "an image of {} values",
                crate::types::type_name(other)
            ))
        }
    };
    let inside = match (inside_u, inside_v) {
        (Some(a), Some(b)) => Some(a.and(b)),
        (a, b) => a.or(b),
    };
    Ok(match inside {
        Some(inside) => values
            .into_iter()
            .zip(default)
            .map(|(value, default)| call("select", [inside.clone(), value, default]))
            .collect(),
        None => values,
    })
}

/// `cond ? a : b`.
fn select(cond: E, a: E, b: E) -> E {
    call("select", [cond, a, b])
}

/// The three channels of colour `c`, each bound to a local.
fn channels(t: &mut Translator, c: E) -> (E, E, E) {
    (
        t.bind(c.clone().swizzle("r")),
        t.bind(c.clone().swizzle("g")),
        t.bind(c.swizzle("b")),
    )
}

/// mx_rgbtohsv (Foley & van Dam, as OSL's opcolor) of colour `c`: hue in [0, 1),
/// saturation, value.
fn rgbtohsv(cx: &mut NodeCx, c: E) -> Result<E, String> {
    let t = &mut *cx.translator;
    let c = t.bind(c);
    let (r, g, b) = channels(t, c);
    let mincomp = t.bind(call(
        "min",
        [r.clone(), call("min", [g.clone(), b.clone()])],
    ));
    let maxcomp = t.bind(call(
        "max",
        [r.clone(), call("max", [g.clone(), b.clone()])],
    ));
    let delta = t.bind(maxcomp.clone() - mincomp);
    let s = t.bind(select(
        maxcomp.clone().gt(float(0.0)),
        delta.clone() / maxcomp.clone(),
        float(0.0),
    ));
    // `h *= (1.0f/6.0f)` after the sector's formula; `h += 1` below zero.
    let sector = select(
        r.clone().ge(maxcomp.clone()),
        (g.clone() - b.clone()) / delta.clone(),
        select(
            g.clone().ge(maxcomp.clone()),
            float(2.0) + (b - r.clone()) / delta.clone(),
            float(4.0) + (r - g) / delta,
        ),
    );
    let h = t.bind(sector * float(1.0 / 6.0));
    let h = select(
        s.clone().le(float(0.0)),
        float(0.0),
        select(h.clone().lt(float(0.0)), h.clone() + float(1.0), h),
    );
    Ok(call("color", [h, s, maxcomp]))
}

/// mx_hsvtorgb of `c`: the colour of hue, saturation and value (grey below saturation
/// 0.0001).
fn hsvtorgb(cx: &mut NodeCx, c: E) -> Result<E, String> {
    let t = &mut *cx.translator;
    let c = t.bind(c);
    let (h, s, v) = channels(t, c);
    // h = 6 (h − floor(h)) in [0, 6); hi = trunc(h), which is floor(h) there.
    let h6 = t.bind(float(6.0) * (h.clone() - call("floor", [h])));
    let hi = t.bind(call("floor", [h6.clone()]));
    let f = t.bind(h6 - hi.clone());
    let one_ = || float(1.0);
    let p = t.bind(v.clone() * (one_() - s.clone()));
    let q = t.bind(v.clone() * (one_() - s.clone() * f.clone()));
    let tt = t.bind(v.clone() * (one_() - s.clone() * (one_() - f)));
    let rgb = |a: &E, b: &E, c: &E| call("color", [a.clone(), b.clone(), c.clone()]);
    let mut out = rgb(&v, &p, &q);
    for (k, c) in [
        (4.0, rgb(&tt, &p, &v)),
        (3.0, rgb(&p, &q, &v)),
        (2.0, rgb(&p, &v, &tt)),
        (1.0, rgb(&q, &v, &p)),
        (0.0, rgb(&v, &tt, &p)),
    ] {
        out = select(hi.clone().equals(float(k)), c, out);
    }
    Ok(select(s.lt(float(0.0001)), rgb(&v, &v, &v), out))
}

/// A colour node of input `in` computed by `f` on its colour: of a `color4`, on its first
/// three components, the fourth (alpha) passed through.
fn colour_and_alpha(
    cx: &mut NodeCx,
    f: fn(&mut NodeCx, E) -> Result<E, String>,
) -> Result<Vec<E>, String> {
    match cx.input_type("in") {
        Some(MxType::Color4) => {
            let (c, a) = cx.input4("in")?;
            Ok(vec![f(cx, c)?, a])
        }
        _ => {
            let c = cx.input("in")?;
            one(f(cx, c)?)
        }
    }
}

/// GLSL's `M_FLOAT_EPS` (mx_math.glsl).
const FLOAT_EPS: f64 = 1e-8;

/// A node computing each component of `fg` and `bg` (float or `color3`) with `mix` by
/// `f(fg, bg, mix)`, one component at a time.
fn per_component(cx: &mut NodeCx, f: fn(E, E, E) -> E) -> Result<Vec<E>, String> {
    let mix = cx.shared("mix")?;
    let (fg, bg) = (cx.shared("fg")?, cx.shared("bg")?);
    match cx.out_type() {
        MxType::Color3 => {
            let c = |v: &E, i| component(v.clone(), MxType::Color3, i);
            let channels = [0, 1, 2].map(|i| f(c(&fg, i), c(&bg, i), mix.clone()));
            one(call("color", channels))
        }
        _ => one(f(fg, bg, mix)),
    }
}

/// A compositing node of `color4`s `fg` and `bg` whose colour and alpha follow one formula,
/// `f(fg, bg, fg alpha, bg alpha, mix)` with `fg` and `bg` the part computed.
fn alpha_composite(cx: &mut NodeCx, f: fn(E, E, E, E, E) -> E) -> Result<Vec<E>, String> {
    let ((fg, fga), (bg, bga)) = (cx.shared4("fg")?, cx.shared4("bg")?);
    let mix = cx.shared("mix")?;
    Ok(vec![
        f(fg, bg, fga.clone(), bga.clone(), mix.clone()),
        f(fga.clone(), bga.clone(), fga, bga, mix),
    ])
}

/// mx_disjointover_color4: `fg + bg` while the alphas sum to at most 1, else `fg + bg·(1 −
/// fg.w)/bg.w` (0 where `abs(bg.w) < M_FLOAT_EPS`); alpha `min(fg.w + bg.w, 1)`; then
/// `result * mixval + (1.0 - mixval) * bg`.
fn disjointover(cx: &mut NodeCx) -> Result<Vec<E>, String> {
    let ((fg, fga), (bg, bga)) = (cx.shared4("fg")?, cx.shared4("bg")?);
    let mix = cx.shared("mix")?;
    let t = &mut *cx.translator;
    let summed = t.bind(fga.clone() + bga.clone());
    let x = (float(1.0) - fga) / bga.clone();
    let rgb = select(
        summed.clone().le(float(1.0)),
        fg.clone() + bg.clone(),
        select(
            call("abs", [bga.clone()]).lt(float(FLOAT_EPS)),
            call("color", [float(0.0)]),
            fg + bg.clone() * x,
        ),
    );
    let a = call("min", [summed, float(1.0)]);
    Ok(vec![
        rgb * mix.clone() + (float(1.0) - mix.clone()) * bg,
        a * mix.clone() + (float(1.0) - mix) * bga,
    ])
}

/// The length of the vector4 of first three components `v` and fourth `w` (locals):
/// `sqrt(dot(v, v) + w·w)`, GLSL's `length`.
fn length4(v: E, w: E) -> E {
    call("sqrt", [call("dot", [v.clone(), v]) + w.clone() * w])
}

/// mx_normalmap: a tangent-space normal (`in`, encoded in [0, 1]; zero means unperturbed)
/// scaled in its tangent directions and turned into world space.
fn normalmap(cx: &mut NodeCx) -> Result<Vec<E>, String> {
    let value = cx.shared("in")?;
    let scale = cx.shared("scale")?;
    let (sx, sy) = match cx.input_type("scale") {
        Some(MxType::Vector2) => (scale.clone().swizzle("x"), scale.swizzle("y")),
        _ => (scale.clone(), scale),
    };
    let t = &mut *cx.translator;
    let decoded = t.bind(call(
        "select",
        [
            call("dot", [value.clone(), value.clone()]).equals(float(0.0)),
            call("vec3", [float(0.0), float(0.0), float(1.0)]),
            value * float(2.0) - float(1.0),
        ],
    ));
    one(call(
        "normalize",
        [cx.input("tangent")? * decoded.clone().swizzle("x") * sx
            + cx.input("bitangent")? * decoded.clone().swizzle("y") * sy
            + cx.input("normal")? * decoded.swizzle("z")],
    ))
}

/// Every category poxel implements natively, with its implementation.
const NATIVE: &[(&str, Native)] = &[
    // `abs({{in}})` and the other one-argument math.
    ("absval", Channelwise(|cx| unary(cx, "abs"))),
    ("sign", Channelwise(|cx| unary(cx, "sign"))),
    (
        "floor",
        Channelwise(|cx| match cx.out_type() {
            MxType::Integer => one(call("int", [call("floor", [cx.input("in")?])])),
            _ => unary(cx, "floor"),
        }),
    ),
    (
        "ceil",
        Channelwise(|cx| match cx.out_type() {
            MxType::Integer => one(call("int", [call("ceil", [cx.input("in")?])])),
            _ => unary(cx, "ceil"),
        }),
    ),
    // `round({{in}})`: halves away from zero, as GLSL implementations and OSL round.
    (
        "round",
        Channelwise(|cx| {
            let x = cx.shared("in")?;
            let r = call("sign", [x.clone()]) * call("floor", [call("abs", [x]) + float(0.5)]);
            match cx.out_type() {
                MxType::Integer => one(call("int", [r])),
                _ => one(r),
            }
        }),
    ),
    ("fract", Channelwise(|cx| unary(cx, "fract"))),
    ("sqrt", Channelwise(|cx| unary(cx, "sqrt"))),
    ("exp", Channelwise(|cx| unary(cx, "exp"))),
    ("ln", Channelwise(|cx| unary(cx, "log"))),
    ("sin", Channelwise(|cx| unary(cx, "sin"))),
    ("cos", Channelwise(|cx| unary(cx, "cos"))),
    ("tan", Channelwise(|cx| unary(cx, "tan"))),
    ("asin", Channelwise(|cx| unary(cx, "asin"))),
    ("acos", Channelwise(|cx| unary(cx, "acos"))),
    // `mx_atan({{iny}}, {{inx}})`.
    (
        "atan2",
        Channelwise(|cx| one(call("atan2", [cx.input("iny")?, cx.input("inx")?]))),
    ),
    // `{{in1}} + {{in2}}` and the other arithmetic (a float in2 is broadcast).
    (
        "add",
        Channelwise(|cx| one(cx.input("in1")? + cx.input("in2")?)),
    ),
    (
        "subtract",
        Channelwise(|cx| one(cx.input("in1")? - cx.input("in2")?)),
    ),
    (
        "multiply",
        Channelwise(|cx| one(cx.input("in1")? * cx.input("in2")?)),
    ),
    (
        "divide",
        Channelwise(|cx| one(cx.input("in1")? / cx.input("in2")?)),
    ),
    // `mx_mod({{in1}}, {{in2}})`: x − y·floor(x/y).
    ("modulo", Channelwise(|cx| binary(cx, "mod"))),
    // `pow({{in1}}, {{in2}})` (`vec4({{in2}})` of a float in2).
    ("power", Channelwise(|cx| binary(cx, "pow"))),
    ("min", Channelwise(|cx| binary(cx, "min"))),
    ("max", Channelwise(|cx| binary(cx, "max"))),
    (
        "clamp",
        Channelwise(|cx| {
            one(call(
                "clamp",
                [cx.input("in")?, cx.input("low")?, cx.input("high")?],
            ))
        }),
    ),
    // `mix({{bg}}, {{fg}}, {{mix}})`.
    (
        "mix",
        Channelwise(|cx| {
            one(call(
                "mix",
                [cx.input("bg")?, cx.input("fg")?, cx.input("mix")?],
            ))
        }),
    ),
    // `{{amount}} - {{in}}`.
    (
        "invert",
        Channelwise(|cx| one(cx.input("amount")? - cx.input("in")?)),
    ),
    // `{{outlow}} + ({{in}} - {{inlow}}) * ({{outhigh}} - {{outlow}}) / ({{inhigh}} - {{inlow}})`.
    (
        "remap",
        Channelwise(|cx| {
            let outlow = cx.shared("outlow")?;
            let inlow = cx.shared("inlow")?;
            one(outlow.clone()
                + (cx.input("in")? - inlow.clone()) * (cx.input("outhigh")? - outlow)
                    / (cx.input("inhigh")? - inlow))
        }),
    ),
    // mx_smoothstep_float: 1 at or above high, 0 at or below low, else smoothstep.
    (
        "smoothstep",
        Channelwise(|cx| {
            let x = cx.shared("in")?;
            let (low, high) = (cx.shared("low")?, cx.shared("high")?);
            let inner = call("smoothstep", [low.clone(), high.clone(), x.clone()]);
            one(call(
                "select",
                [
                    x.clone().ge(high),
                    float(1.0),
                    call("select", [x.le(low), float(0.0), inner]),
                ],
            ))
        }),
    ),
    // `dot({{in1}}, {{in2}})`; of vector4s, dot(in1.xyz, in2.xyz) + in1.w·in2.w.
    (
        "dotproduct",
        Whole(|cx| match cx.input_type("in1") {
            Some(MxType::Vector4) => {
                let ((a, aw), (b, bw)) = (cx.input4("in1")?, cx.input4("in2")?);
                one(call("dot", [a, b]) + aw * bw)
            }
            _ => binary(cx, "dot"),
        }),
    ),
    ("crossproduct", Whole(|cx| binary(cx, "cross"))),
    // `length({{in}})`; of a vector4, sqrt(dot(in.xyz, in.xyz) + in.w²).
    (
        "magnitude",
        Whole(|cx| match cx.input_type("in") {
            Some(MxType::Vector4) => {
                let (v, w) = cx.shared4("in")?;
                one(length4(v, w))
            }
            _ => unary(cx, "length"),
        }),
    ),
    // `normalize({{in}})`; of a vector4, in / length(in).
    (
        "normalize",
        Whole(|cx| match cx.input_type("in") {
            Some(MxType::Vector4) => {
                let (v, w) = cx.shared4("in")?;
                let length = cx.translator.bind(length4(v.clone(), w.clone()));
                Ok(vec![v / length.clone(), w / length])
            }
            _ => unary(cx, "normalize"),
        }),
    ),
    // `{{in}}`.
    ("dot", Channelwise(|cx| one(cx.input("in")?))),
    ("constant", Channelwise(|cx| one(cx.input("value")?))),
    // `float({{in}})` of a boolean or integer (the other conversions are node graphs).
    (
        "convert",
        Whole(|cx| match cx.input_type("in") {
            Some(MxType::Boolean) => one(call("select", [cx.input("in")?, float(1.0), float(0.0)])),
            Some(MxType::Integer) => one(call("float", [cx.input("in")?])),
            _ => Err("this conversion is not implemented".into()),
        }),
    ),
    // `vec4({{in1}}[0],{{in1}}[1],{{in1}}[2],{{in2}})` of a color3 or vector3 and a float,
    // `vec4({{in1}}[0],{{in1}}[1],{{in2}}[0],{{in2}}[1])` of two vector2s.
    (
        "combine2",
        Whole(|cx| match (cx.out_type(), cx.input_type("in1")) {
            (MxType::Vector2, _) => one(call("vec2", [cx.input("in1")?, cx.input("in2")?])),
            (MxType::Vector4, Some(MxType::Vector2)) => {
                let (a, b) = (cx.shared("in1")?, cx.shared("in2")?);
                let xyz = call(
                    "vec3",
                    [
                        a.clone().swizzle("x"),
                        a.swizzle("y"),
                        b.clone().swizzle("x"),
                    ],
                );
                Ok(vec![xyz, b.swizzle("y")])
            }
            _ => Ok(vec![cx.input("in1")?, cx.input("in2")?]),
        }),
    ),
    (
        "combine3",
        Whole(|cx| {
            let f = if cx.out_type() == MxType::Color3 {
                "color"
            } else {
                "vec3"
            };
            one(call(
                f,
                [cx.input("in1")?, cx.input("in2")?, cx.input("in3")?],
            ))
        }),
    ),
    // `vec4({{in1}},{{in2}},{{in3}},{{in4}})`.
    (
        "combine4",
        Whole(|cx| {
            let f = if cx.out_type() == MxType::Color4 {
                "color"
            } else {
                "vec3"
            };
            let xyz = call(f, [cx.input("in1")?, cx.input("in2")?, cx.input("in3")?]);
            Ok(vec![xyz, cx.input("in4")?])
        }),
    ),
    // `{{in}}[{{index}}]`: the component the index names (out of range gives the last, as
    // GLSL leaves it undefined).
    (
        "extract",
        Whole(|cx| {
            let ty = cx.input_type("in").unwrap_or(MxType::Other);
            let n = ty.components();
            if !(2..=4).contains(&n) {
                return Err("poxel holds no such vector".into());
            }
            let (v, w) = match ty.first_three() {
                Some(_) => {
                    let (v, w) = cx.shared4("in")?;
                    (v, Some(w))
                }
                None => (cx.shared("in")?, None),
            };
            let index = cx.shared("index")?;
            let three = ty.first_three().unwrap_or(ty);
            let last = n.min(3) - 1;
            let mut e = match w {
                Some(w) => w,
                None => component(v.clone(), three, last),
            };
            for i in (0..n - 1).rev() {
                e = call(
                    "select",
                    [
                        index.clone().equals(poxel_compiler::builder::int(i as i64)),
                        component(v.clone(), three, i),
                        e,
                    ],
                );
            }
            one(e)
        }),
    ),
    // `({{value1}} > {{value2}}) ? {{in1}} : {{in2}}` and the other comparisons.
    (
        "ifgreater",
        Channelwise(|cx| {
            let c = cx.input("value1")?.gt(cx.input("value2")?);
            conditional(cx, c)
        }),
    ),
    (
        "ifgreatereq",
        Channelwise(|cx| {
            let c = cx.input("value1")?.ge(cx.input("value2")?);
            conditional(cx, c)
        }),
    ),
    (
        "ifequal",
        Channelwise(|cx| {
            let (a, b) = (cx.shared("value1")?, cx.shared("value2")?);
            let c = if cx.input_type("value1") == Some(MxType::Boolean) {
                a.clone().and(b.clone()).or((!a).and(!b))
            } else {
                a.equals(b)
            };
            conditional(cx, c)
        }),
    ),
    (
        "and",
        Whole(|cx| one(cx.input("in1")?.and(cx.input("in2")?))),
    ),
    ("or", Whole(|cx| one(cx.input("in1")?.or(cx.input("in2")?)))),
    ("not", Whole(|cx| one(!cx.input("in")?))),
    // `({{mix}}*({{bg}} + {{fg}})) + ((1.0-{{mix}})*{{bg}})` and the other compositing.
    (
        "plus",
        Channelwise(|cx| {
            let b = cx.input("bg")? + cx.input("fg")?;
            composite(cx, b)
        }),
    ),
    (
        "minus",
        Channelwise(|cx| {
            let b = cx.input("bg")? - cx.input("fg")?;
            composite(cx, b)
        }),
    ),
    (
        "difference",
        Channelwise(|cx| {
            let b = call("abs", [cx.input("bg")? - cx.input("fg")?]);
            composite(cx, b)
        }),
    ),
    (
        "screen",
        Channelwise(|cx| {
            let one_ = || float(1.0);
            let b = one_() - (one_() - cx.input("fg")?) * (one_() - cx.input("bg")?);
            composite(cx, b)
        }),
    ),
    // mx_burn_float: `abs(fg) < M_FLOAT_EPS ? 0 : mixval*(1.0 - ((1.0 - bg) / fg)) +
    // ((1.0-mixval)*bg)`, per component.
    (
        "burn",
        Channelwise(|cx| {
            per_component(cx, |fg, bg, mix| {
                let one_ = || float(1.0);
                select(
                    call("abs", [fg.clone()]).lt(float(FLOAT_EPS)),
                    float(0.0),
                    mix.clone() * (one_() - (one_() - bg.clone()) / fg) + (one_() - mix) * bg,
                )
            })
        }),
    ),
    // mx_dodge_float: `abs(1.0 - fg) < M_FLOAT_EPS ? 0 : mixval*(bg / (1.0 - fg)) +
    // ((1.0-mixval)*bg)`, per component.
    (
        "dodge",
        Channelwise(|cx| {
            per_component(cx, |fg, bg, mix| {
                let one_ = || float(1.0);
                let inv = one_() - fg;
                select(
                    call("abs", [inv.clone()]).lt(float(FLOAT_EPS)),
                    float(0.0),
                    mix.clone() * (bg.clone() / inv) + (one_() - mix) * bg,
                )
            })
        }),
    ),
    // `{{in}} * {{mask}}`.
    (
        "inside",
        Channelwise(|cx| one(cx.input("in")? * cx.input("mask")?)),
    ),
    // `{{in}} * (1.0 - {{mask}})`.
    (
        "outside",
        Channelwise(|cx| one(cx.input("in")? * (float(1.0) - cx.input("mask")?))),
    ),
    // `({{fg}} + ({{bg}}*(1.0-{{fg}}[3]))) * {{mix}} + {{bg}} * (1.0-{{mix}})`.
    (
        "over",
        Whole(|cx| {
            alpha_composite(cx, |fg, bg, fga, _, mix| {
                (fg + bg.clone() * (float(1.0) - fga)) * mix.clone() + bg * (float(1.0) - mix)
            })
        }),
    ),
    // `({{fg}}*{{bg}}.a * {{mix}}) + ({{bg}} * (1.0-{{mix}}))`.
    (
        "in",
        Whole(|cx| {
            alpha_composite(cx, |fg, bg, _, bga, mix| {
                fg * bga * mix.clone() + bg * (float(1.0) - mix)
            })
        }),
    ),
    // `({{bg}}*{{fg}}.a * {{mix}}) + ({{bg}} * (1.0-{{mix}}))`.
    (
        "mask",
        Whole(|cx| {
            alpha_composite(cx, |_, bg, fga, _, mix| {
                bg.clone() * fga * mix.clone() + bg * (float(1.0) - mix)
            })
        }),
    ),
    // `({{fg}}*(1.0-{{bg}}.a) * {{mix}}) + ({{bg}} * (1.0-{{mix}}))`.
    (
        "out",
        Whole(|cx| {
            alpha_composite(cx, |fg, bg, _, bga, mix| {
                fg * (float(1.0) - bga) * mix.clone() + bg * (float(1.0) - mix)
            })
        }),
    ),
    // `vec4({{fg}}.xyz*{{fg}}.w + {{bg}}.xyz*(1.0-{{fg}}.w), {{fg}}.w + ({{bg}}.w*(1.0-{{fg}}.w)))
    // * {{mix}} + ({{bg}} * (1.0-{{mix}}))`.
    (
        "matte",
        Whole(|cx| {
            let ((fg, fga), (bg, bga)) = (cx.shared4("fg")?, cx.shared4("bg")?);
            let mix = cx.shared("mix")?;
            let one_ = || float(1.0);
            let rgb = (fg * fga.clone() + bg.clone() * (one_() - fga.clone())) * mix.clone()
                + bg * (one_() - mix.clone());
            let a =
                (fga.clone() + bga.clone() * (one_() - fga)) * mix.clone() + bga * (one_() - mix);
            Ok(vec![rgb, a])
        }),
    ),
    ("disjointover", Whole(disjointover)),
    // mx_premult_color4: `vec4(_in.rgb * _in.a, _in.a)`.
    (
        "premult",
        Whole(|cx| {
            let (c, a) = cx.shared4("in")?;
            Ok(vec![c * a.clone(), a])
        }),
    ),
    // mx_unpremult_color4: `vec4(_in.rgb / _in.a, _in.a)`.
    (
        "unpremult",
        Whole(|cx| {
            let (c, a) = cx.shared4("in")?;
            Ok(vec![c / a.clone(), a])
        }),
    ),
    // mx_luminance_color3: `vec3(dot(_in, lumacoeffs))`; mx_luminance_color4:
    // `vec4(vec3(dot(_in.rgb, lumacoeffs)), _in.a)`.
    (
        "luminance",
        Whole(|cx| {
            colour_and_alpha(cx, |cx, c| {
                Ok(call(
                    "color",
                    [call(
                        "dot",
                        [call("vec3", [c]), call("vec3", [cx.input("lumacoeffs")?])],
                    )],
                ))
            })
        }),
    ),
    // mx_ramplr: `mix(valuel, valuer, clamp(texcoord.x, 0.0, 1.0))`.
    (
        "ramplr",
        Channelwise(|cx| {
            let t = call(
                "clamp",
                [cx.input("texcoord")?.swizzle("x"), float(0.0), float(1.0)],
            );
            one(call("mix", [cx.input("valuel")?, cx.input("valuer")?, t]))
        }),
    ),
    // mx_ramptb: `mix(valueb, valuet, clamp(texcoord.y, 0.0, 1.0))`.
    (
        "ramptb",
        Channelwise(|cx| {
            let t = call(
                "clamp",
                [cx.input("texcoord")?.swizzle("y"), float(0.0), float(1.0)],
            );
            one(call("mix", [cx.input("valueb")?, cx.input("valuet")?, t]))
        }),
    ),
    // mx_rotate_vector2: `vec2(ca*_in.x + sa*_in.y, -sa*_in.x + ca*_in.y)`, amount in degrees.
    (
        "rotate2d",
        Whole(|cx| {
            let v = cx.shared("in")?;
            let a = cx
                .translator
                .bind(cx.input("amount")? * float(std::f64::consts::PI / 180.0));
            let (s, c) = (
                cx.translator.bind(call("sin", [a.clone()])),
                cx.translator.bind(call("cos", [a])),
            );
            let (x, y) = (v.clone().swizzle("x"), v.swizzle("y"));
            one(call(
                "vec2",
                [
                    c.clone() * x.clone() + s.clone() * y.clone(),
                    -s * x + c * y,
                ],
            ))
        }),
    ),
    // mx_rotate_vector3: `_in * c + cross(_in, axis) * s + axis * dot(axis, _in) * oc`.
    (
        "rotate3d",
        Whole(|cx| {
            let v = cx.shared("in")?;
            let axis = cx.translator.bind(call("normalize", [cx.input("axis")?]));
            let a = cx
                .translator
                .bind(cx.input("amount")? * float(std::f64::consts::PI / 180.0));
            let (s, c) = (
                cx.translator.bind(call("sin", [a.clone()])),
                cx.translator.bind(call("cos", [a])),
            );
            one(v.clone() * c.clone()
                + call("cross", [v.clone(), axis.clone()]) * s
                + axis.clone() * call("dot", [axis, v]) * (float(1.0) - c))
        }),
    ),
    ("image", Whole(image)),
    // mx_rgbtohsv_color4 / mx_hsvtorgb_color4: `vec4(mx_rgbtohsv(_in.rgb), _in.a)`.
    ("rgbtohsv", Whole(|cx| colour_and_alpha(cx, rgbtohsv))),
    ("hsvtorgb", Whole(|cx| colour_and_alpha(cx, hsvtorgb))),
    ("normalmap", Whole(normalmap)),
    ("position", Whole(|cx| spatial(cx, field("P")))),
    ("normal", Whole(|cx| spatial(cx, field("N")))),
    (
        "tangent",
        Whole(|cx| spatial(cx, call("normalize", [field("dPdu")]))),
    ),
    (
        "bitangent",
        Whole(|cx| spatial(cx, call("normalize", [field("dPdv")]))),
    ),
    (
        "texcoord",
        Whole(|cx| {
            if !matches!(cx.text("index"), None | Some("0")) {
                cx.ignored(
                    "texcoord `index` other than 0: poxel has one set of texture coordinates",
                );
            }
            match cx.out_type() {
                MxType::Vector2 => one(field("uv")),
                _ => one(call(
                    "vec3",
                    [
                        field("uv").swizzle("x"),
                        field("uv").swizzle("y"),
                        float(0.0),
                    ],
                )),
            }
        }),
    ),
];
