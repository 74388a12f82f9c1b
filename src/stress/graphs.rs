//! Random shader graphs over the standard library, and poxels drawn from extreme classes.

use super::Rng;

/// The classes of poxel inputs the stress test draws from. All but [`Class::NonFinite`] are
/// finite, and must give finite results.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Class {
    /// Ordinary values, as a camera hit would give.
    Ordinary,
    /// The view or light direction perpendicular to the normal (or nearly).
    Grazing,
    /// Zero-length normals, directions and tangents.
    ZeroVectors,
    /// Vectors with subnormal components.
    DenormalVectors,
    /// Positions and distances of magnitude 1e30.
    HugeCoordinates,
    /// Positions and distances of magnitude 1e-30.
    TinyCoordinates,
    /// Texture coordinates far outside [0, 1] (±1e7 … ±1e30).
    FarUv,
    /// NaN and ±Inf among the inputs: results may be non-finite, but must be contained.
    NonFinite,
}

impl Class {
    /// Every class, in order.
    pub const ALL: [Class; 8] = [
        Class::Ordinary,
        Class::Grazing,
        Class::ZeroVectors,
        Class::DenormalVectors,
        Class::HugeCoordinates,
        Class::TinyCoordinates,
        Class::FarUv,
        Class::NonFinite,
    ];

    /// The class's name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Class::Ordinary => "ordinary",
            Class::Grazing => "grazing",
            Class::ZeroVectors => "zero_vectors",
            Class::DenormalVectors => "denormal_vectors",
            Class::HugeCoordinates => "huge_coordinates",
            Class::TinyCoordinates => "tiny_coordinates",
            Class::FarUv => "far_uv",
            Class::NonFinite => "nonfinite_inputs",
        }
    }
}

/// A parameter value in its meaningful range `[lo, hi]`, sometimes exactly at an end. The
/// extremes are in the poxels; scene parameters are validated when a scene loads.
fn param(rng: &mut Rng, lo: f32, hi: f32) -> String {
    let v = match rng.below(8) {
        0 => lo,
        1 => hi,
        _ => lo + (hi - lo) * rng.unit(),
    };
    format!("{v:?}")
}

fn colour(rng: &mut Rng) -> String {
    let c = |rng: &mut Rng| format!("{:?}", rng.unit());
    format!("color({}, {}, {})", c(rng), c(rng), c(rng))
}

/// A local illumination model.
fn model(rng: &mut Rng) -> String {
    match rng.below(5) {
        0 => "lambert()".into(),
        1 => format!("phong(exponent: {})", param(rng, 0.0, 1000.0)),
        2 => "blinn_phong()".into(),
        3 => "cook_torrance()".into(),
        _ => format!("lambert() >> phong(exponent: {})", param(rng, 0.0, 64.0)),
    }
}

/// Lighting: a model in a light loop, with or without shadows, maybe behind a LOD choice.
fn lighting(rng: &mut Rng, depth: u32) -> String {
    match rng.below(if depth > 0 { 4 } else { 3 }) {
        0 => format!("shadowed({})", model(rng)),
        1 => format!("unshadowed({})", model(rng)),
        2 => format!("ambient({})", colour(rng)),
        _ => format!(
            "lod(near: {}, far: {}, distance: {})",
            lighting(rng, depth - 1),
            lighting(rng, depth - 1),
            param(rng, 0.1, 100.0)
        ),
    }
}

/// Shaders that run before lighting: coordinate warps, procedural and texture patterns, bumps.
fn prefix(rng: &mut Rng) -> String {
    match rng.below(10) {
        0 => format!("tile_uv(n: {})", param(rng, 0.0, 64.0)),
        1 => format!(
            "scale_uv(u: {}, v: {})",
            param(rng, -8.0, 8.0),
            param(rng, -8.0, 8.0)
        ),
        2 => format!("rotate_uv(angle: {})", param(rng, -7.0, 7.0)),
        3 => format!("checker(scale: {})", param(rng, 0.0, 1024.0)),
        4 => format!(
            "marble(scale: {}, turbulence: {})",
            param(rng, 0.5, 8.0),
            param(rng, 0.0, 8.0)
        ),
        5 => format!(
            "wood(scale: {}, rings: {})",
            param(rng, 0.5, 8.0),
            param(rng, 1.0, 16.0)
        ),
        6 => "texture_map(\"stress.png\")".into(),
        7 => format!("bump(\"stress.png\", scale: {})", param(rng, 0.0, 10.0)),
        8 => "normal_map(\"stress.png\")".into(),
        _ => format!(
            "mtl_material(kd: {}, ns: {})",
            colour(rng),
            param(rng, 0.0, 1000.0)
        ),
    }
}

/// Shaders that run after lighting: ray tracing, emission, radiosity, invisibility.
fn suffix(rng: &mut Rng) -> String {
    match rng.below(7) {
        0 => format!("mirror(k: {})", param(rng, 0.0, 1.0)),
        1 => format!("glass(eta: {})", param(rng, 1.0, 3.0)),
        2 => "emission()".into(),
        3 => "radiosity()".into(),
        4 => "specular_reflection()".into(),
        5 => "invisible()".into(),
        _ => format!("mtl_illum({})", rng.below(8)),
    }
}

/// A random shader graph: a sequence of prefixes, lighting and suffixes.
pub fn random_graph(rng: &mut Rng) -> String {
    let mut parts = Vec::new();
    for _ in 0..rng.below(3) {
        parts.push(prefix(rng));
    }
    parts.push(lighting(rng, 2));
    for _ in 0..rng.below(3) {
        parts.push(suffix(rng));
    }
    parts.join(" >> ")
}

/// A random unit-ish vector.
fn direction(rng: &mut Rng) -> [f32; 3] {
    let v = [rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5];
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-6);
    v.map(|x| x / len)
}

/// The value of field `name` (its components) for one lane of class `class`.
pub fn field_value(rng: &mut Rng, class: Class, name: &str, components: usize) -> [f32; 3] {
    let mut v = match name {
        "N" | "Ng" | "I" | "L" | "dPdu" | "dPdv" => direction(rng),
        "P" | "eye" => [
            rng.unit() * 4.0 - 2.0,
            rng.unit() * 4.0 - 2.0,
            rng.unit() * 4.0 - 2.0,
        ],
        "uv" => [rng.unit(), rng.unit(), 0.0],
        "duvdx" | "duvdy" => [rng.unit() * 0.01, rng.unit() * 0.01, 0.0],
        "t" | "Ldist" => [rng.unit() * 10.0 + 0.1; 3],
        "roughness" => [rng.unit(); 3],
        "ior" => [1.0 + rng.unit() * 1.5; 3],
        "opacity" => [1.0; 3],
        "light" | "depth" => [rng.below(3) as f32; 3],
        _ => [rng.unit(), rng.unit(), rng.unit()],
    };
    match (class, name) {
        (Class::Grazing, "I" | "L") => {
            // Perpendicular to N = (0, 0, 1), or a hair towards it.
            let a = rng.unit() * std::f32::consts::TAU;
            v = [a.cos(), a.sin(), [0.0, 1e-7, -1e-7][rng.below(3)]];
        }
        (Class::Grazing, "N" | "Ng") => v = [0.0, 0.0, 1.0],
        (Class::ZeroVectors, "N" | "Ng" | "I" | "L" | "dPdu" | "dPdv") => v = [0.0; 3],
        (Class::DenormalVectors, "N" | "Ng" | "I" | "L" | "dPdu" | "dPdv") => {
            v = v.map(|x| x * 1e-39);
        }
        (Class::HugeCoordinates, "P" | "eye" | "t" | "Ldist") => v = v.map(|x| x * 1e30),
        (Class::TinyCoordinates, "P" | "eye" | "t" | "Ldist") => v = v.map(|x| x * 1e-30),
        (Class::FarUv, "uv") => {
            let scale = [1e7, 1e15, 1e30][rng.below(3)];
            v = v.map(|x| (x - 0.5) * scale);
        }
        (Class::NonFinite, _) if rng.below(3) == 0 => {
            v[rng.below(components.max(1))] =
                [f32::NAN, f32::INFINITY, f32::NEG_INFINITY][rng.below(3)];
        }
        _ => {}
    }
    v
}
