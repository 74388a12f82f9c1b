//! Poxel's implementations of the MaterialX nodes MaterialX implements in shading-language
//! code (its `genglsl`/`genosl` sources) rather than by a node graph: `NATIVE` has one row
//! per node category, each translating the node's inputs as its GLSL implementation computes
//! them (the source line it follows is quoted). The categories MaterialX defines by a node
//! graph (`place2d`, `tiledimage`, `ramp4`, …) are not here: their graphs are expanded
//! (`translate.rs`).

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
    /// Every input with a type poxel holds, given or defaulted.
    pub values: &'t HashMap<String, Val>,
    pub(crate) translator: &'t mut Translator<'a>,
    pub(crate) scope: &'t Scope<'a>,
    pub(crate) node: ElementId,
}

impl NodeCx<'_, '_> {
    /// The expression of input `name`.
    pub fn input(&self, name: &str) -> Result<E, String> {
        self.values
            .get(name)
            .map(|v| v.e.clone())
            .ok_or_else(|| format!("the definition has no input `{name}` poxel can hold"))
    }

    /// The type of input `name`.
    pub fn input_type(&self, name: &str) -> Option<MxType> {
        self.values.get(name).map(|v| v.ty)
    }

    /// The type of the node's (first) output.
    pub fn out_type(&self) -> MxType {
        self.def.outputs.first().map_or(MxType::Other, |o| o.ty)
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

/// A native implementation: the node's outputs, in the definition's order.
pub type Native = fn(&mut NodeCx) -> Result<Vec<E>, String>;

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
    let default = cx.shared("default")?;
    let name = file
        .as_ref()
        .and_then(|f| f.text.clone())
        .unwrap_or_default();
    if name.is_empty() {
        cx.ignored("`image` without a file: its default value is used");
        return one(default);
    }
    if !std::path::Path::new(&name).is_file() {
        cx.ignored(&format!(
            "image file `{name}` cannot be read (not a regular file): its default value is used"
        ));
        return one(default);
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
    let lookup = cx.translator.bind(call(
        "texture",
        [
            poxel_compiler::builder::string(&format!("{prefix}{name}")),
            call("vec2", [u, v]),
        ],
    ));
    let value = match cx.out_type() {
        MxType::Color3 => lookup,
        MxType::Float => lookup.swizzle("r"),
        MxType::Vector2 => call("vec2", [lookup.clone().swizzle("r"), lookup.swizzle("g")]),
        MxType::Vector3 => call(
            "vec3",
            [
                lookup.clone().swizzle("r"),
                lookup.clone().swizzle("g"),
                lookup.swizzle("b"),
            ],
        ),
        _ => return Err("poxel holds no 4-component value".into()),
    };
    let inside = match (inside_u, inside_v) {
        (Some(a), Some(b)) => Some(a.and(b)),
        (a, b) => a.or(b),
    };
    one(match inside {
        Some(inside) => call("select", [inside, value, default]),
        None => value,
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

/// mx_rgbtohsv (Foley & van Dam, as OSL's opcolor): hue in [0, 1), saturation, value.
fn rgbtohsv(cx: &mut NodeCx) -> Result<Vec<E>, String> {
    let c = cx.shared("in")?;
    let t = &mut *cx.translator;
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
    one(call("color", [h, s, maxcomp]))
}

/// mx_hsvtorgb: the colour of hue, saturation and value (grey below saturation 0.0001).
fn hsvtorgb(cx: &mut NodeCx) -> Result<Vec<E>, String> {
    let c = cx.shared("in")?;
    let t = &mut *cx.translator;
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
    one(select(s.lt(float(0.0001)), rgb(&v, &v, &v), out))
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
    ("absval", |cx| unary(cx, "abs")),
    ("sign", |cx| unary(cx, "sign")),
    ("floor", |cx| match cx.out_type() {
        MxType::Integer => one(call("int", [call("floor", [cx.input("in")?])])),
        _ => unary(cx, "floor"),
    }),
    ("ceil", |cx| match cx.out_type() {
        MxType::Integer => one(call("int", [call("ceil", [cx.input("in")?])])),
        _ => unary(cx, "ceil"),
    }),
    // `round({{in}})`: halves away from zero, as GLSL implementations and OSL round.
    ("round", |cx| {
        let x = cx.shared("in")?;
        let r = call("sign", [x.clone()]) * call("floor", [call("abs", [x]) + float(0.5)]);
        match cx.out_type() {
            MxType::Integer => one(call("int", [r])),
            _ => one(r),
        }
    }),
    ("fract", |cx| unary(cx, "fract")),
    ("sqrt", |cx| unary(cx, "sqrt")),
    ("exp", |cx| unary(cx, "exp")),
    ("ln", |cx| unary(cx, "log")),
    ("sin", |cx| unary(cx, "sin")),
    ("cos", |cx| unary(cx, "cos")),
    ("tan", |cx| unary(cx, "tan")),
    ("asin", |cx| unary(cx, "asin")),
    ("acos", |cx| unary(cx, "acos")),
    // `mx_atan({{iny}}, {{inx}})`.
    ("atan2", |cx| {
        one(call("atan2", [cx.input("iny")?, cx.input("inx")?]))
    }),
    // `{{in1}} + {{in2}}` and the other arithmetic (a float in2 is broadcast).
    ("add", |cx| one(cx.input("in1")? + cx.input("in2")?)),
    ("subtract", |cx| one(cx.input("in1")? - cx.input("in2")?)),
    ("multiply", |cx| one(cx.input("in1")? * cx.input("in2")?)),
    ("divide", |cx| one(cx.input("in1")? / cx.input("in2")?)),
    // `mx_mod({{in1}}, {{in2}})`: x − y·floor(x/y).
    ("modulo", |cx| binary(cx, "mod")),
    ("power", |cx| binary(cx, "pow")),
    ("min", |cx| binary(cx, "min")),
    ("max", |cx| binary(cx, "max")),
    ("clamp", |cx| {
        one(call(
            "clamp",
            [cx.input("in")?, cx.input("low")?, cx.input("high")?],
        ))
    }),
    // `mix({{bg}}, {{fg}}, {{mix}})`.
    ("mix", |cx| {
        one(call(
            "mix",
            [cx.input("bg")?, cx.input("fg")?, cx.input("mix")?],
        ))
    }),
    // `{{amount}} - {{in}}`.
    ("invert", |cx| one(cx.input("amount")? - cx.input("in")?)),
    // `{{outlow}} + ({{in}} - {{inlow}}) * ({{outhigh}} - {{outlow}}) / ({{inhigh}} - {{inlow}})`.
    ("remap", |cx| {
        let outlow = cx.shared("outlow")?;
        let inlow = cx.shared("inlow")?;
        one(outlow.clone()
            + (cx.input("in")? - inlow.clone()) * (cx.input("outhigh")? - outlow)
                / (cx.input("inhigh")? - inlow))
    }),
    // mx_smoothstep_float: 1 at or above high, 0 at or below low, else smoothstep.
    ("smoothstep", |cx| {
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
    ("dotproduct", |cx| binary(cx, "dot")),
    ("crossproduct", |cx| binary(cx, "cross")),
    ("magnitude", |cx| unary(cx, "length")),
    ("normalize", |cx| unary(cx, "normalize")),
    // `{{in}}`.
    ("dot", |cx| one(cx.input("in")?)),
    ("constant", |cx| one(cx.input("value")?)),
    // `float({{in}})` of a boolean or integer.
    ("convert", |cx| match cx.input_type("in") {
        Some(MxType::Boolean) => one(call("select", [cx.input("in")?, float(1.0), float(0.0)])),
        Some(MxType::Integer) => one(call("float", [cx.input("in")?])),
        _ => Err("this conversion is not implemented".into()),
    }),
    ("combine2", |cx| match cx.out_type() {
        MxType::Vector2 => one(call("vec2", [cx.input("in1")?, cx.input("in2")?])),
        _ => Err("poxel holds no 4-component value".into()),
    }),
    ("combine3", |cx| {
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
    // `{{in}}[{{index}}]`: the component the index names (a uniform; out of range gives the
    // last, as GLSL leaves it undefined).
    ("extract", |cx| {
        let ty = cx.input_type("in").unwrap_or(MxType::Other);
        let n = ty.components();
        if !(2..=3).contains(&n) {
            return Err("poxel holds no such vector".into());
        }
        let v = cx.shared("in")?;
        let index = cx.shared("index")?;
        let mut e = component(v.clone(), ty, n - 1);
        for i in (0..n - 1).rev() {
            e = call(
                "select",
                [
                    index.clone().equals(poxel_compiler::builder::int(i as i64)),
                    component(v.clone(), ty, i),
                    e,
                ],
            );
        }
        one(e)
    }),
    // `({{value1}} > {{value2}}) ? {{in1}} : {{in2}}` and the other comparisons.
    ("ifgreater", |cx| {
        let c = cx.input("value1")?.gt(cx.input("value2")?);
        conditional(cx, c)
    }),
    ("ifgreatereq", |cx| {
        let c = cx.input("value1")?.ge(cx.input("value2")?);
        conditional(cx, c)
    }),
    ("ifequal", |cx| {
        let (a, b) = (cx.shared("value1")?, cx.shared("value2")?);
        let c = if cx.input_type("value1") == Some(MxType::Boolean) {
            a.clone().and(b.clone()).or((!a).and(!b))
        } else {
            a.equals(b)
        };
        conditional(cx, c)
    }),
    ("and", |cx| one(cx.input("in1")?.and(cx.input("in2")?))),
    ("or", |cx| one(cx.input("in1")?.or(cx.input("in2")?))),
    ("not", |cx| one(!cx.input("in")?)),
    // `({{mix}}*({{bg}} + {{fg}})) + ((1.0-{{mix}})*{{bg}})` and the other compositing.
    ("plus", |cx| {
        let b = cx.input("bg")? + cx.input("fg")?;
        composite(cx, b)
    }),
    ("minus", |cx| {
        let b = cx.input("bg")? - cx.input("fg")?;
        composite(cx, b)
    }),
    ("difference", |cx| {
        let b = call("abs", [cx.input("bg")? - cx.input("fg")?]);
        composite(cx, b)
    }),
    ("screen", |cx| {
        let one_ = || float(1.0);
        let b = one_() - (one_() - cx.input("fg")?) * (one_() - cx.input("bg")?);
        composite(cx, b)
    }),
    // mx_luminance_color3: `vec3(dot(_in, lumacoeffs))`.
    ("luminance", |cx| match cx.out_type() {
        MxType::Color3 => one(call(
            "color",
            [call(
                "dot",
                [
                    call("vec3", [cx.input("in")?]),
                    call("vec3", [cx.input("lumacoeffs")?]),
                ],
            )],
        )),
        _ => Err("poxel holds no 4-component value".into()),
    }),
    // mx_ramplr: `mix(valuel, valuer, clamp(texcoord.x, 0.0, 1.0))`.
    ("ramplr", |cx| {
        let t = call(
            "clamp",
            [cx.input("texcoord")?.swizzle("x"), float(0.0), float(1.0)],
        );
        one(call("mix", [cx.input("valuel")?, cx.input("valuer")?, t]))
    }),
    // mx_ramptb: `mix(valueb, valuet, clamp(texcoord.y, 0.0, 1.0))`.
    ("ramptb", |cx| {
        let t = call(
            "clamp",
            [cx.input("texcoord")?.swizzle("y"), float(0.0), float(1.0)],
        );
        one(call("mix", [cx.input("valueb")?, cx.input("valuet")?, t]))
    }),
    // mx_rotate_vector2: `vec2(ca*_in.x + sa*_in.y, -sa*_in.x + ca*_in.y)`, amount in degrees.
    ("rotate2d", |cx| {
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
    // mx_rotate_vector3: `_in * c + cross(_in, axis) * s + axis * dot(axis, _in) * oc`.
    ("rotate3d", |cx| {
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
    ("image", image),
    ("rgbtohsv", rgbtohsv),
    ("hsvtorgb", hsvtorgb),
    ("normalmap", normalmap),
    ("position", |cx| spatial(cx, field("P"))),
    ("normal", |cx| spatial(cx, field("N"))),
    ("tangent", |cx| {
        spatial(cx, call("normalize", [field("dPdu")]))
    }),
    ("bitangent", |cx| {
        spatial(cx, call("normalize", [field("dPdv")]))
    }),
    ("texcoord", |cx| {
        if !matches!(cx.text("index"), None | Some("0")) {
            cx.ignored("texcoord `index` other than 0: poxel has one set of texture coordinates");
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
];
