//! MaterialX's noise nodes (`noise2d/3d`, `fractal2d/3d`, `cellnoise2d/3d`,
//! `worleynoise2d/3d`) as their GLSL implementations compute them, on the language's MaterialX
//! noise built-ins (`mx_noise`, `mx_noise3`, `mx_cellnoise`, `mx_fractal`, `mx_fractal3`,
//! `mx_worley`, `mx_worley3`), which are MaterialX's `mx_noise.glsl` bit for bit. [`NOISE`] has
//! one row per category, in the shape of [`crate::nodes`]' table (which searches this one
//! too); each quotes the `mx_*.glsl` line it follows. The colour and float-amplitude (`FA`)
//! definitions are MaterialX node graphs over these; 4-component definitions are refused
//! (poxel holds no 4-component value).

use crate::nodes::{Native, NodeCx};
use crate::types::MxType;
use poxel_compiler::builder::{call, float, E};

/// The position input of a 2-D (`texcoord`) or 3-D (`position`) noise node.
fn position(cx: &NodeCx) -> &'static str {
    if cx.def.input("texcoord").is_some() {
        "texcoord"
    } else {
        "position"
    }
}

fn one(e: E) -> Result<Vec<E>, String> {
    Ok(vec![e])
}

fn no_vector4() -> Result<Vec<E>, String> {
    Err("poxel holds no 4-component value".into())
}

/// `noise2d`/`noise3d`: `value * amplitude + pivot`, with `value` one channel of
/// `mx_perlin_noise_float` or the channels of `mx_perlin_noise_vec3` (`value.xy` for vector2).
fn noise(cx: &mut NodeCx) -> Result<Vec<E>, String> {
    let p = cx.input(position(cx))?;
    let value = match cx.out_type() {
        MxType::Float => call("mx_noise", [p]),
        MxType::Vector2 => call("mx_noise3", [p]).swizzle("xy"),
        MxType::Vector3 => call("mx_noise3", [p]),
        _ => return no_vector4(),
    };
    one(value * cx.input("amplitude")? + cx.input("pivot")?)
}

/// `fractal2d`/`fractal3d`: `value * amplitude`, `value` of `mx_fractal*_noise_float`/`_vec3`
/// (`octaves`, `lacunarity`, `diminish`); vector2 is `mx_fractal*_noise_vec2`, two float
/// fractals, the second at `p + vec2(19, 193)` (2-D) or `p + vec3(19, 193, 17)` (3-D).
fn fractal(cx: &mut NodeCx) -> Result<Vec<E>, String> {
    let name = position(cx);
    let rest = || -> Result<[E; 3], String> {
        Ok([
            cx.input("octaves")?,
            cx.input("lacunarity")?,
            cx.input("diminish")?,
        ])
    };
    let [octaves, lacunarity, diminish] = rest()?;
    let value = match cx.out_type() {
        MxType::Float => call(
            "mx_fractal",
            [cx.input(name)?, octaves, lacunarity, diminish],
        ),
        MxType::Vector3 => call(
            "mx_fractal3",
            [cx.input(name)?, octaves, lacunarity, diminish],
        ),
        MxType::Vector2 => {
            // The inputs are locals or literals already; the position may be an expression.
            let p = cx.shared(name)?;
            let shift = if name == "texcoord" {
                call("vec2", [float(19.0), float(193.0)])
            } else {
                call("vec3", [float(19.0), float(193.0), float(17.0)])
            };
            let at = |p: E| {
                call(
                    "mx_fractal",
                    [p, octaves.clone(), lacunarity.clone(), diminish.clone()],
                )
            };
            call("vec2", [at(p.clone()), at(p + shift)])
        }
        _ => return no_vector4(),
    };
    one(value * cx.input("amplitude")?)
}

/// `worleynoise2d`/`worleynoise3d`: `mx_worley_noise_float/vec2/vec3(p, jitter, style, 0)`
/// (metric 0, Euclidean; vector2 is the first two channels of vec3's).
fn worley(cx: &mut NodeCx) -> Result<Vec<E>, String> {
    let args = [
        cx.input(position(cx))?,
        cx.input("jitter")?,
        cx.input("style")?,
    ];
    match cx.out_type() {
        MxType::Float => one(call("mx_worley", args)),
        MxType::Vector2 => one(call("mx_worley3", args).swizzle("xy")),
        MxType::Vector3 => one(call("mx_worley3", args)),
        _ => no_vector4(),
    }
}

/// The noise categories, with their implementations.
pub(crate) const NOISE: &[(&str, Native)] = &[
    // mx_noise2d_*: `result = value * amplitude + pivot` (value = mx_perlin_noise_*(texcoord)).
    ("noise2d", noise),
    // mx_noise3d_*: the same of `position`.
    ("noise3d", noise),
    // mx_fractal2d_*: `result = value * amplitude` (value = mx_fractal2d_noise_*(texcoord,
    // octaves, lacunarity, diminish)).
    ("fractal2d", fractal),
    ("fractal3d", fractal),
    // mx_cellnoise2d_float: `result = mx_cell_noise_float(texcoord)`.
    ("cellnoise2d", |cx| {
        one(call("mx_cellnoise", [cx.input("texcoord")?]))
    }),
    ("cellnoise3d", |cx| {
        one(call("mx_cellnoise", [cx.input("position")?]))
    }),
    // mx_worleynoise2d_*: `result = mx_worley_noise_*(texcoord, jitter, style, 0)`.
    ("worleynoise2d", worley),
    ("worleynoise3d", worley),
];
