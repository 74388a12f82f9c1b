//! std's `open_pbr_surface` (compiler/std/openpbr.pxl) against closed forms: the smooth
//! conductor is the F82-tint-weighted mirror; the white furnace of the diffuse base conserves
//! energy (Lambert and the energy-preserving Oren–Nayar), and the specular and fuzz layers on
//! top lose a little and create none; a coat of weight 0 leaves the -O2 program and the pixels
//! exactly as they are without one; every exact level gives the same pixels; and a material
//! without a lit lobe, or a light below the horizon, costs no shadow ray.

mod common;

use common::{bits, load, prepare, small};
use poxel_optimizer::Level;
use poxel_renderer::film::Film;
use poxel_renderer::Renderer;

/// `[materials.NAME]` with `open_pbr_surface()` and the parameter block `params`.
fn material(name: &str, params: &str) -> String {
    shaded(name, "open_pbr_surface()", params)
}

/// `[materials.NAME]` with `shader` and the parameter block `params`.
fn shaded(name: &str, shader: &str, params: &str) -> String {
    format!("[materials.{name}]\nshader = \"{shader}\"\nparams = {{ {params} }}\n")
}

/// The F82-tint conductor Fresnel of the OpenPBR specification, in f64: Schlick's curve of
/// `f0` minus a·μ(1 − μ)⁶, a chosen so that the value at μ̄ = 1/7 is `tint` times Schlick's.
fn f82_tint(mu: f64, f0: f64, tint: f64) -> f64 {
    let schlick = |m: f64| f0 + (1.0 - f0) * (1.0 - m).powi(5);
    let mb = 1.0 / 7.0;
    let a = schlick(mb) * (1.0 - tint) / (mb * (1.0 - mb).powi(6));
    (schlick(mu) - a * mu * (1.0 - mu).powi(6)).clamp(0.0, 1.0)
}

/// Every pixel's colour.
fn pixels(film: &Film) -> &[[f32; 3]] {
    &film.pixels
}

#[test]
fn smooth_conductor_is_the_f82_tint_weighted_mirror() {
    // A gold plane seen by an orthographic camera at angle θ from its normal: every camera ray
    // meets it at cos θ and its mirror ray escapes to the background, so every pixel must be
    // F82(cos θ) · background, colour by colour.
    let f0 = [1.0, 0.766, 0.336];
    let tint = [0.995, 0.974, 0.747];
    let background = [0.6, 0.8, 1.1];
    for theta_deg in [0.0f64, 30.0, 60.0, 75.0, 85.0] {
        let t = theta_deg.to_radians();
        let text = format!(
            r#"
[render]
size = [8, 8]
spp = 1
background = [{}, {}, {}]
[camera]
type = "orthographic"
position = [0.0, {}, {}]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 0.0, 1.0]
height = 0.1
{}
[[objects]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
size = 100.0
material = "gold"
"#,
            background[0],
            background[1],
            background[2],
            5.0 * t.cos(),
            -5.0 * t.sin(),
            material(
                "gold",
                &format!(
                    "base_color = [{}, {}, {}], base_metalness = 1.0, specular_color = [{}, {}, {}], specular_roughness = 0.0",
                    f0[0], f0[1], f0[2], tint[0], tint[1], tint[2]
                )
            ),
        );
        let r = prepare(load(&text, "gold.toml"), Level::O2);
        let (film, _) = r.render(&small((8, 8), 1)).unwrap();
        for p in pixels(&film) {
            for c in 0..3 {
                let want = f82_tint(t.cos(), f0[c], tint[c]) * background[c];
                let got = p[c] as f64;
                assert!(
                    (got - want).abs() <= 2e-5 + 1e-4 * want,
                    "θ = {theta_deg}°, channel {c}: {got} against F82 · background = {want}"
                );
            }
        }
    }
    // The closed form is not trivially Schlick: at 82° the tint pulls gold's blue down.
    let mb = 1.0f64 / 7.0;
    assert!(f82_tint(mb, 0.336, 0.747) < 0.8 * f82_tint(mb, 0.336, 1.0));
}

/// A unit sphere of `params` in a uniform environment of radiance 1 (light and background),
/// seen whole by an orthographic camera: the mean of the pixels well inside its disc (the rim
/// excluded, where a pixel mixes sphere and background).
fn furnace(params: &str, spp: u32) -> f64 {
    furnace_of("open_pbr_surface()", params, spp)
}

/// [`furnace`] with `shader` (`open_pbr_surface()` or `path_open_pbr()`).
fn furnace_of(shader: &str, params: &str, spp: u32) -> f64 {
    let text = format!(
        r#"
[render]
background = [1.0, 1.0, 1.0]
[camera]
type = "orthographic"
position = [0.0, 0.0, -5.0]
look_at = [0.0, 0.0, 0.0]
height = 2.0
[[lights]]
type = "environment"
radiance = [1.0, 1.0, 1.0]
{}
[[objects]]
type = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
rings = 96
material = "m"
"#,
        shaded("m", shader, params)
    );
    let n = 48usize;
    let r = prepare(load(&text, "furnace.toml"), Level::O2);
    let (film, stats) = r.render(&small((n as u32, n as u32), spp)).unwrap();
    assert_eq!(stats.nonfinite, 0);
    let (mut sum, mut count) = (0.0f64, 0usize);
    for y in 0..n {
        for x in 0..n {
            let (u, v) = (
                (x as f64 + 0.5) / n as f64 * 2.0 - 1.0,
                (y as f64 + 0.5) / n as f64 * 2.0 - 1.0,
            );
            if u * u + v * v < 0.93 * 0.93 {
                let p = film.get(x as u32, y as u32);
                sum += (p[0] + p[1] + p[2]) as f64 / 3.0;
                count += 1;
            }
        }
    }
    sum / count as f64
}

#[test]
fn white_furnace_of_the_diffuse_base_returns_the_environment() {
    // Albedo 1 and no specular layer: Lambert (base_diffuse_roughness 0) and the
    // energy-preserving Oren–Nayar at full roughness both reflect all that arrives.
    for rough in [0.0, 0.5, 1.0] {
        let m = furnace(
            &format!("base_color = [1.0, 1.0, 1.0], specular_weight = 0.0, base_diffuse_roughness = {rough}"),
            16,
        );
        assert!(
            (m - 1.0).abs() < 0.01,
            "diffuse roughness {rough}: {m}, expected 1 (the environment's radiance)"
        );
    }
    // A grey base shows its albedo.
    let m = furnace("base_color = [0.5, 0.5, 0.5], specular_weight = 0.0", 16);
    assert!((m - 0.5).abs() < 0.005, "albedo 0.5: {m}");
}

#[test]
fn white_furnace_with_the_layers_on_creates_no_energy() {
    // The white dielectric at roughness 0.5 over the white diffuse base: the base gets
    // 1 − F(μv) (albedo scaling), the specular lobe is single-scattering GGX, so the total
    // may lose the lobe's multiple scattering and what the rough lobe reflects below F, but
    // must never exceed 1. The floors are docs/openpbr.md's (measured: 0.990, 0.979, 0.974,
    // 0.997).
    let cases = [
        ("specular", "base_color = [1.0, 1.0, 1.0], specular_roughness = 0.5", 0.98),
        (
            "specular, rough diffuse",
            "base_color = [1.0, 1.0, 1.0], specular_roughness = 0.5, base_diffuse_roughness = 1.0",
            0.97,
        ),
        // Fuzz over the white base: the fuzz albedo fit errs high, the base loses a little.
        (
            "fuzz",
            "base_color = [1.0, 1.0, 1.0], specular_weight = 0.0, fuzz_weight = 1.0, fuzz_roughness = 0.5",
            0.96,
        ),
        // A rough clear coat over it all.
        (
            "coat",
            "base_color = [1.0, 1.0, 1.0], specular_roughness = 0.5, coat_weight = 1.0, coat_roughness = 0.3, coat_darkening = 0.0",
            0.98,
        ),
    ];
    for (name, params, floor) in cases {
        let m = furnace(params, 64);
        assert!(
            m <= 1.005 && m >= floor,
            "{name}: {m}, expected within [{floor}, 1]"
        );
    }
}

/// The scene of the coat and level tests: spheres of `shader` with the parameter blocks
/// `mats` under a quad light and a dim environment, a floor.
fn spheres(shader: &str, mats: &[String]) -> String {
    let mut text = String::from(
        r#"
[render]
max_depth = 3
background = [0.1, 0.1, 0.12]
[camera]
position = [0.0, 1.5, -4.0]
look_at = [0.0, 0.2, 0.0]
fov = 45.0
[[lights]]
type = "quad"
corner = [-1.0, 3.0, -1.0]
edge_u = [0.0, 0.0, 1.5]
edge_v = [1.5, 0.0, 0.0]
radiance = [5.0, 5.0, 5.0]
[[lights]]
type = "environment"
radiance = [0.1, 0.1, 0.12]
[materials.floor]
shader = "open_pbr_surface()"
params = { base_color = [0.4, 0.4, 0.4] }
[[objects]]
type = "plane"
point = [0.0, -0.5, 0.0]
normal = [0.0, 1.0, 0.0]
size = 20.0
material = "floor"
"#,
    );
    for (i, m) in mats.iter().enumerate() {
        text += &shaded(&format!("m{i}"), shader, m);
        text += &format!(
            "[[objects]]\ntype = \"sphere\"\ncenter = [{}, 0.0, 0.0]\nradius = 0.45\nrings = 24\nmaterial = \"m{i}\"\n",
            (i as f64 - (mats.len() as f64 - 1.0) / 2.0) * 1.0
        );
    }
    text
}

fn render(r: &Renderer) -> Film {
    r.render(&small((40, 24), 2)).unwrap().0
}

#[test]
fn a_coat_of_weight_zero_changes_nothing() {
    // The car paint base with coat_weight 0 and three different coats on it: at -O2 the
    // three compile to the same program as no coat at all, with fewer ops than with the coat
    // at weight 0.5, and render the same pixels.
    let base = "base_color = [0.7, 0.1, 0.1], base_metalness = 0.4, specular_roughness = 0.4";
    let coats = [
        String::new(),
        ", coat_weight = 0.0, coat_ior = 1.3, coat_roughness = 0.7, coat_color = [1.0, 0.0, 0.0]"
            .to_string(),
        ", coat_weight = 0.0, coat_ior = 2.2, coat_roughness = 0.0, coat_darkening = 0.0"
            .to_string(),
        ", coat_weight = 0.0, coat_ior = 1.5, coat_roughness = 0.2, coat_color = [0.2, 0.9, 0.3]"
            .to_string(),
    ];
    let mats: Vec<String> = coats.iter().map(|c| format!("{base}{c}")).collect();
    let r = prepare(
        load(&spheres("open_pbr_surface()", &mats), "coat.toml"),
        Level::O2,
    );
    let program = |i: usize| {
        let m = r
            .materials
            .iter()
            .find(|m| m.name == format!("m{i}"))
            .unwrap();
        m.program.program().clone()
    };
    let plain = program(0);
    for i in 1..coats.len() {
        assert_eq!(
            program(i).to_string(),
            plain.to_string(),
            "coat {i} of weight 0 changed the -O2 program"
        );
    }
    // The pixels of each material on the same sphere: one scene per coat, each sphere m0.
    let reference = bits(&render(&prepare(
        load(&spheres("open_pbr_surface()", &mats[..1]), "coat.toml"),
        Level::O2,
    )));
    for m in &mats[1..] {
        let film = render(&prepare(
            load(
                &spheres("open_pbr_surface()", std::slice::from_ref(m)),
                "coat.toml",
            ),
            Level::O2,
        ));
        assert_eq!(bits(&film), reference, "{m}");
    }
    // With the coat on, its lobe costs ops (the mirror coat: a traced ray, its Fresnel,
    // the darkening; the rough coat: its GGX lobe in the light loop).
    for coat in ["coat_roughness = 0.0", "coat_roughness = 0.3"] {
        let coated = format!("{base}, coat_weight = 0.5, {coat}");
        let rc = prepare(
            load(&spheres("open_pbr_surface()", &[coated]), "coat.toml"),
            Level::O2,
        );
        let ops = rc
            .materials
            .iter()
            .find(|m| m.name == "m0")
            .unwrap()
            .program
            .program()
            .code
            .len();
        assert!(
            ops > plain.code.len() + 20,
            "{coat}: {ops} ops with the coat, {} without",
            plain.code.len()
        );
    }
}

#[test]
fn every_exact_level_renders_the_same_pixels() {
    let sets = [
        "base_color = [1.0, 0.766, 0.336], base_metalness = 1.0, specular_color = [0.995, 0.974, 0.747], specular_roughness = 0.25",
        "specular_roughness = 0.0, specular_ior = 1.52, transmission_weight = 1.0, transmission_color = [0.8, 0.9, 1.0]",
        "base_color = [0.1, 0.3, 0.7], base_metalness = 0.4, coat_weight = 1.0, coat_roughness = 0.0",
        "base_color = [0.02, 0.02, 0.02], specular_roughness = 0.8, fuzz_weight = 1.0, fuzz_color = [0.4, 0.4, 0.4]",
        "base_color = [0.6, 0.4, 0.3], base_diffuse_roughness = 0.8, thin_film_weight = 1.0, thin_film_thickness = 0.4, specular_roughness = 0.2",
        "base_color = [0.2, 0.2, 0.2], emission_luminance = 2.0, emission_color = [1.0, 0.5, 0.2], geometry_opacity = 0.6",
    ];
    for (shader, pair) in ["open_pbr_surface()", "path_open_pbr()"]
        .iter()
        .flat_map(|s| sets.chunks(3).map(move |c| (*s, c)))
    {
        let mats: Vec<String> = pair.iter().map(|s| s.to_string()).collect();
        let text = spheres(shader, &mats);
        let o0 = bits(&render(&prepare(load(&text, "levels.toml"), Level::O0)));
        for level in [Level::O1, Level::O2] {
            let film = bits(&render(&prepare(load(&text, "levels.toml"), level)));
            assert!(
                film == o0,
                "{shader}: {level:?} differs from -O0 for {pair:?}"
            );
        }
        // The image is not black: the materials did something.
        assert!(o0.iter().any(|&b| f32::from_bits(b) > 0.05));
    }
}

#[test]
fn path_traced_variant_agrees_with_light_sampling_in_the_furnace() {
    // In the furnace every bounce off the convex sphere escapes to the environment, so
    // `path_open_pbr` (light samples weighted against the lobe mixture's directions, escaping
    // bounces against the environment light's samples) must give what light sampling alone
    // gives: both are unbiased only if the mixture's density is the one its directions are
    // drawn with. Rough gold, white plastic, a rough coat over red paint, velvet.
    let cases = [
        "base_color = [1.0, 0.766, 0.336], base_metalness = 1.0, specular_color = [0.995, 0.974, 0.747], specular_roughness = 0.3",
        "base_color = [1.0, 1.0, 1.0], specular_roughness = 0.5",
        "base_color = [0.7, 0.1, 0.1], specular_roughness = 0.6, coat_weight = 1.0, coat_roughness = 0.25",
        "base_color = [0.02, 0.02, 0.02], specular_roughness = 0.8, fuzz_weight = 1.0, fuzz_color = [0.4, 0.4, 0.4]",
    ];
    for params in cases {
        // Light sampling alone is the noisier estimator of glossy lobes: more samples.
        let direct = furnace_of("open_pbr_surface()", params, 256);
        let path = furnace_of("path_open_pbr()", params, 64);
        assert!(
            (path / direct - 1.0).abs() < 0.01,
            "{params}: path traced {path}, light sampling {direct}"
        );
    }
}

#[test]
fn every_lobe_of_weight_zero_compiles_away() {
    // Each lobe's parameters varied with its weight at 0 (and the parameters the shader
    // ignores varied): at -O2 the program is the default material's; with the weight on it
    // grows. Both shaders.
    let off = [
        "fuzz_weight = 0.0, fuzz_color = [0.1, 0.9, 0.2], fuzz_roughness = 0.9",
        "thin_film_weight = 0.0, thin_film_thickness = 0.9, thin_film_ior = 2.0",
        "transmission_weight = 0.0, transmission_color = [0.2, 0.3, 0.4]",
        "emission_luminance = 0.0, emission_color = [1.0, 0.0, 0.0]",
        "subsurface_weight = 0.0, subsurface_color = [0.1, 0.2, 0.9]",
        "coat_weight = 0.0, coat_color = [0.5, 0.5, 0.1], coat_ior = 1.9",
        "specular_roughness_anisotropy = 0.8, coat_roughness_anisotropy = 0.5, transmission_depth = 2.0, transmission_scatter = [0.5, 0.5, 0.5], transmission_dispersion_scale = 1.0, subsurface_radius = 3.0, subsurface_radius_scale = [0.2, 0.4, 0.6], subsurface_scatter_anisotropy = 0.3, transmission_scatter_anisotropy = 0.4, transmission_dispersion_abbe_number = 40.0",
        "geometry_opacity = 1.0, geometry_thin_walled = false",
    ];
    let on = [
        "fuzz_weight = 0.5",
        "thin_film_weight = 0.5",
        "transmission_weight = 0.5",
        "emission_luminance = 1.0",
        "base_metalness = 0.5",
        "base_diffuse_roughness = 0.5",
        "geometry_opacity = 0.5",
    ];
    for shader in ["open_pbr_surface()", "path_open_pbr()"] {
        let mats: Vec<String> = std::iter::once("")
            .chain(off)
            .chain(on)
            .map(str::to_string)
            .collect();
        let r = prepare(load(&spheres(shader, &mats), "lobes.toml"), Level::O2);
        let program = |i: usize| {
            let name = format!("m{i}");
            let m = r.materials.iter().find(|m| m.name == name).unwrap();
            m.program.program().clone()
        };
        let default = program(0);
        for (i, params) in off.iter().enumerate() {
            assert_eq!(
                program(i + 1).to_string(),
                default.to_string(),
                "{shader}: {params} changed the -O2 program"
            );
        }
        for (i, params) in on.iter().enumerate() {
            let ops = program(1 + off.len() + i).code.len();
            assert!(
                ops > default.code.len(),
                "{shader}: {params}: {ops} ops, {} without",
                default.code.len()
            );
        }
    }
}

#[test]
fn no_shadow_ray_without_a_lit_lobe_or_below_the_horizon() {
    // An orthographic camera looks straight down at a plane: one point light above it (off
    // to the side, out of the mirror rays' way), one below it. 8×8 pixels, 1 spp: 64 camera
    // rays, then per sample one shadow ray for the light above if a lobe is lit, none for
    // the light below (N·L < 0), and one mirror ray if a lobe is traced. The generic programs
    // (O0) and the specialized ones (O2) trace the same rays.
    let scene = |params: &str| {
        format!(
            r#"
[render]
size = [8, 8]
spp = 1
background = [0.5, 0.5, 0.5]
[camera]
type = "orthographic"
position = [0.0, 5.0, 0.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 0.0, 1.0]
height = 0.1
[[lights]]
type = "point"
position = [3.0, 2.0, 0.0]
intensity = [5.0, 5.0, 5.0]
[[lights]]
type = "point"
position = [0.0, -2.0, 0.0]
intensity = [5.0, 5.0, 5.0]
{}
[[objects]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
size = 100.0
material = "m"
"#,
            material("m", params)
        )
    };
    let cases = [
        // A mirror: traced, nothing for the light loop.
        ("base_metalness = 1.0, specular_roughness = 0.0", 64 + 64),
        // Clear glass, thin-walled: the mirror ray and the transmitted one.
        (
            "transmission_weight = 1.0, specular_roughness = 0.0, geometry_thin_walled = true",
            64 + 2 * 64,
        ),
        // Plastic: one shadow ray, for the light above.
        (
            "base_color = [0.5, 0.2, 0.1], specular_roughness = 0.4",
            64 + 64,
        ),
        // A smooth plastic: the shadow ray (diffuse) and the mirror ray.
        (
            "base_color = [0.5, 0.2, 0.1], specular_roughness = 0.0",
            64 + 2 * 64,
        ),
    ];
    for (params, expected) in cases {
        for level in [Level::O0, Level::O2] {
            let r = prepare(load(&scene(params), "horizon.toml"), level);
            let (_, stats) = r.render(&small((8, 8), 1)).unwrap();
            assert_eq!(stats.rays, expected, "{params} at {level:?}");
        }
    }
}
