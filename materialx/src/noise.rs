//! MaterialX's noise nodes (`noise2d/3d`, `fractal2d/3d`, `cellnoise2d/3d`,
//! `worleynoise2d/3d`) as their GLSL implementations compute them, on the language's MaterialX
//! noise built-ins (`mx_noise`, `mx_noise3`, `mx_cellnoise`, `mx_fractal`, `mx_fractal3`,
//! `mx_worley`, `mx_worley3`), which are MaterialX's `mx_noise.glsl` bit for bit. [`NOISE`] has
//! one row per category, in the shape of [`crate::nodes`]' table (which searches this one
//! too); each quotes the `mx_*.glsl` line it follows. The colour and float-amplitude (`FA`)
//! definitions are MaterialX node graphs over these.

use crate::nodes::Native::Whole;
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

fn no_such() -> Result<Vec<E>, String> {
    Err("no such noise".into())
}

/// The shift of the fourth component's noise of a vector4 noise from the position `name`:
/// `vec2(19, 73)` (2-D) or `vec3(19, 73, 29)` (3-D) for `noise`, `vec2(19, 193)` or
/// `vec3(19, 193, 17)` for `fractal`.
fn shift(name: &str, y: f64, z: f64) -> E {
    if name == "texcoord" {
        call("vec2", [float(19.0), float(y)])
    } else {
        call("vec3", [float(19.0), float(y), float(z)])
    }
}

/// `value * amplitude` of a vector4 `(xyz, w)` and a vector4 amplitude.
fn times_amplitude4(cx: &mut NodeCx, xyz: E, w: E) -> Result<(E, E), String> {
    let (a, aw) = cx.input4("amplitude")?;
    Ok((xyz * a, w * aw))
}

/// `noise2d`/`noise3d`: `value * amplitude + pivot`, with `value` one channel of
/// `mx_perlin_noise_float` or the channels of `mx_perlin_noise_vec3` (`value.xy` for
/// vector2); vector4 is `vec4(mx_perlin_noise_vec3(p), mx_perlin_noise_float(p + vec2(19,
/// 73)))` (3-D: `p + vec3(19, 73, 29)`).
fn noise(cx: &mut NodeCx) -> Result<Vec<E>, String> {
    let name = position(cx);
    let value = match cx.out_type() {
        MxType::Float => call("mx_noise", [cx.input(name)?]),
        MxType::Vector2 => call("mx_noise3", [cx.input(name)?]).swizzle("xy"),
        MxType::Vector3 => call("mx_noise3", [cx.input(name)?]),
        MxType::Vector4 => {
            let p = cx.shared(name)?;
            let xyz = call("mx_noise3", [p.clone()]);
            let w = call("mx_noise", [p + shift(name, 73.0, 29.0)]);
            let (xyz, w) = times_amplitude4(cx, xyz, w)?;
            let pivot = cx.shared("pivot")?;
            return Ok(vec![xyz + pivot.clone(), w + pivot]);
        }
        _ => return no_such(),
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
    let fractal = |f: &str, p: E| {
        call(
            f,
            [p, octaves.clone(), lacunarity.clone(), diminish.clone()],
        )
    };
    let value = match cx.out_type() {
        MxType::Float => fractal("mx_fractal", cx.input(name)?),
        MxType::Vector3 => fractal("mx_fractal3", cx.input(name)?),
        MxType::Vector2 => {
            // The inputs are locals or literals already; the position may be an expression.
            let p = cx.shared(name)?;
            call(
                "vec2",
                [
                    fractal("mx_fractal", p.clone()),
                    fractal("mx_fractal", p + shift(name, 193.0, 17.0)),
                ],
            )
        }
        // mx_fractal*_noise_vec4: `vec4(mx_fractal*_noise_vec3(p, …),
        // mx_fractal*_noise_float(p + vec2(19, 193), …))`.
        MxType::Vector4 => {
            let p = cx.shared(name)?;
            let xyz = fractal("mx_fractal3", p.clone());
            let w = fractal("mx_fractal", p + shift(name, 193.0, 17.0));
            let (xyz, w) = times_amplitude4(cx, xyz, w)?;
            return Ok(vec![xyz, w]);
        }
        _ => return no_such(),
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
        _ => no_such(),
    }
}

/// The noise categories, with their implementations.
pub(crate) const NOISE: &[(&str, Native)] = &[
    // mx_noise2d_*: `result = value * amplitude + pivot` (value = mx_perlin_noise_*(texcoord)).
    ("noise2d", Whole(noise)),
    // mx_noise3d_*: the same of `position`.
    ("noise3d", Whole(noise)),
    // mx_fractal2d_*: `result = value * amplitude` (value = mx_fractal2d_noise_*(texcoord,
    // octaves, lacunarity, diminish)).
    ("fractal2d", Whole(fractal)),
    ("fractal3d", Whole(fractal)),
    // mx_cellnoise2d_float: `result = mx_cell_noise_float(texcoord)`.
    (
        "cellnoise2d",
        Whole(|cx| one(call("mx_cellnoise", [cx.input("texcoord")?]))),
    ),
    (
        "cellnoise3d",
        Whole(|cx| one(call("mx_cellnoise", [cx.input("position")?]))),
    ),
    // mx_worleynoise2d_*: `result = mx_worley_noise_*(texcoord, jitter, style, 0)`.
    ("worleynoise2d", Whole(worley)),
    ("worleynoise3d", Whole(worley)),
];
