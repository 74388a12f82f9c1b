//! Every std shader compiled, verified and run on the VM against hand-computed values.

mod common;
use common::*;
use poxel_compiler::Value;
use poxel_vm::TestHost;
use std::f64::consts::PI;

const KD: [f32; 3] = [0.5, 0.4, 0.2];

#[test]
fn ambient_reflects_kd() {
    let r = run(
        "material m = ambient(color(0.1, 0.2, 0.3));",
        "m",
        &[("kd", &KD)],
        &mut TestHost::default(),
    );
    close(r.get("C"), [0.05, 0.08, 0.06], 1e-6);
}

/// Light at (1, 1, 0) seen from the origin with N = +y: L = (1,1,0)/√2, d² = 2.
fn lit_host() -> TestHost {
    one_light([1.0, 1.0, 0.0], [2.0, 4.0, 6.0])
}
const N_UP: [f32; 3] = [0.0, 1.0, 0.0];

#[test]
fn lambert_is_kd_over_pi_times_irradiance() {
    let r = run(
        "material m = unshadowed(lambert());",
        "m",
        &[("N", &N_UP), ("kd", &KD)],
        &mut lit_host(),
    );
    let cos = 1.0 / 2f64.sqrt();
    let cl = [1.0, 2.0, 3.0]; // intensity / d²
    let want = [0, 1, 2].map(|k| KD[k] as f64 / PI * cl[k] * cos);
    close(r.get("C"), want, 1e-6);
}

#[test]
fn phong_adds_normalized_lobe() {
    let ks = [0.3f32, 0.3, 0.3];
    let i = norm([-1.0, 1.0, 0.0]); // the mirror direction of L: the lobe peaks
    let r = run(
        "material m = unshadowed(phong(exponent: 20.0));",
        "m",
        &[("N", &N_UP), ("kd", &KD), ("ks", &ks), ("I", &f(i))],
        &mut lit_host(),
    );
    let cos = 1.0 / 2f64.sqrt();
    let lobe = 22.0 / (2.0 * PI); // cos(R, I) = 1
    let cl = [1.0, 2.0, 3.0];
    let want = [0, 1, 2].map(|k| (KD[k] as f64 / PI + 0.3 * lobe) * cl[k] * cos);
    close(r.get("C"), want, 1e-5);
}

#[test]
fn blinn_phong_with_exponent_and_from_roughness() {
    let ks = [0.5f32, 0.5, 0.5];
    let i = [0.0f32, 1.0, 0.0];
    let h = norm([1.0, 1.0 + 2f64.sqrt(), 0.0]); // L + I unnormalized: (1/√2, 1/√2 + 1, 0)
    let n_h = h[1];
    for (src, n) in [
        (
            "material m = unshadowed(blinn_phong(exponent: 16.0));",
            16.0,
        ),
        // roughness 0.5: n = 2 / 0.0625 - 2 = 30
        ("material m = unshadowed(blinn_phong());", 30.0),
    ] {
        let r = run(
            src,
            "m",
            &[("N", &N_UP), ("ks", &ks), ("I", &i), ("roughness", &[0.5])],
            &mut lit_host(),
        );
        let cos = 1.0 / 2f64.sqrt();
        let lobe = (n + 8.0) / (8.0 * PI) * n_h.powf(n);
        let cl = [1.0, 2.0, 3.0];
        let want = [0, 1, 2].map(|k| 0.5 * lobe * cl[k] * cos);
        close(r.get("C"), want, 1e-5);
    }
}

/// An independent f64 implementation of the Cook–Torrance shader's formula.
fn cook_torrance_ref(n: [f64; 3], l: [f64; 3], v: [f64; 3], rough: f64, ks: f64, kd: f64) -> f64 {
    let a = rough * rough;
    let a2 = a * a;
    let h = norm([l[0] + v[0], l[1] + v[1], l[2] + v[2]]);
    let (nl, nv, nh, vh) = (dot(n, l), dot(n, v), dot(n, h), dot(v, h));
    let d = a2 / (PI * (nh * nh * (a2 - 1.0) + 1.0).powi(2));
    let vis =
        0.5 / (nl * (nv * nv * (1.0 - a2) + a2).sqrt() + nv * (nl * nl * (1.0 - a2) + a2).sqrt());
    let fr = ks + (1.0 - ks) * (1.0 - vh).powi(5);
    (kd / PI + d * vis * fr) * nl
}

#[test]
fn cook_torrance_ggx_smith_schlick() {
    let v = norm([-0.3, 1.0, 0.2]);
    for rough in [0.3f32, 0.6, 1.0] {
        let r = run(
            "material m = unshadowed(cook_torrance());",
            "m",
            &[
                ("N", &N_UP),
                ("kd", &[0.2, 0.2, 0.2]),
                ("ks", &[0.04, 0.04, 0.04]),
                ("I", &f(v)),
                ("roughness", &[rough]),
            ],
            &mut lit_host(),
        );
        let l = norm([1.0, 1.0, 0.0]);
        let x = cook_torrance_ref([0.0, 1.0, 0.0], l, v, rough as f64, 0.04, 0.2);
        close(r.get("C"), [x * 1.0, x * 2.0, x * 3.0], 1e-4);
    }
}

#[test]
fn shadowed_skips_occluded_lights() {
    let mut host = lit_host();
    host.occluder_y = Some(0.5);
    let r = run(
        "material m = shadowed(lambert());",
        "m",
        &[("N", &N_UP), ("kd", &KD)],
        &mut host,
    );
    assert_eq!(r.get("C"), [0.0; 3]);
    assert!(host.calls[1] > 0, "a shadow ray was cast");
}

#[test]
fn emission_and_constant() {
    let r = run(
        "material m = emission() >> constant();",
        "m",
        &[("emission", &[1.0, 2.0, 3.0]), ("kd", &KD)],
        &mut TestHost::default(),
    );
    close(r.get("C"), [1.5, 2.4, 3.2], 1e-6);
}

#[test]
fn mirror_traces_the_reflected_direction() {
    // TestHost::trace returns the direction as the colour.
    let i = norm([0.0, 1.0, 1.0]);
    let r = run(
        "material m = mirror(0.5);",
        "m",
        &[("N", &N_UP), ("I", &f(i))],
        &mut TestHost::default(),
    );
    let s = 0.5 / 2f64.sqrt();
    close(r.get("C"), [0.0, s, -s], 1e-6);
    let r = run(
        "material m = specular_reflection();",
        "m",
        &[("N", &N_UP), ("I", &f(i)), ("ks", &[1.0, 0.5, 0.0])],
        &mut TestHost::default(),
    );
    close(r.get("C"), [0.0, 0.5 / 2f64.sqrt(), -0.0], 1e-6);
}

#[test]
fn fresnel_matches_the_reference_table() {
    // Unpolarized Fresnel reflectance of a dielectric of IOR 1.5 seen from outside: the
    // Fresnel equations at these angles, to the digits given.
    let table = [
        (0.0, 0.04),
        (30.0, 0.04152),
        (45.0, 0.05024),
        (60.0, 0.08919),
        (70.0, 0.17104),
        (80.0, 0.387704354691473),
        (85.0, 0.61280),
        (89.0, 0.90419),
    ];
    for (deg, want) in table {
        let c = f64::to_radians(deg).cos();
        let src = format!("shader t() {{ C = color(fresnel({c:?}, 1.5)); }}");
        let r = run(&src, "t", &[], &mut TestHost::default());
        let got = r.get("C")[0] as f64;
        assert!((got - want).abs() < 2e-5, "θ = {deg}: {got} vs {want}");
    }
    // Grazing incidence: F = 1, also on a matched interface where the formula is 0/0 (the
    // limit of every eta > 1); at normal incidence a matched interface reflects nothing.
    let r = run(
        "shader t() { C = color(fresnel(0.0, 1.5), fresnel(0.0, 1.0), fresnel(1.0, 1.0)); }",
        "t",
        &[],
        &mut TestHost::default(),
    );
    assert_eq!(r.get("C"), [1.0, 1.0, 0.0]);
    // Brewster: Rp = 0, so F = Rs / 2; total internal reflection from inside beyond 41.81°.
    let r = run(
        "shader t() { C = color(fresnel(cos(50.0 * PI / 180.0), 1.0 / 1.5)); }",
        "t",
        &[],
        &mut TestHost::default(),
    );
    assert_eq!(r.get("C")[0], 1.0);
    let r = run(
        "shader t() { C = color(fresnel(cos(40.0 * PI / 180.0), 1.0 / 1.5)); }",
        "t",
        &[],
        &mut TestHost::default(),
    );
    assert!(r.get("C")[0] < 1.0);
}

#[test]
fn glass_weights_reflection_and_refraction_by_fresnel() {
    let th = 80f64.to_radians();
    let i = [th.sin(), th.cos(), 0.0];
    let r = run(
        "material m = glass(1.5);",
        "m",
        &[("N", &N_UP), ("I", &f(i))],
        &mut TestHost::default(),
    );
    let c = r.get("C");
    // Reflected (−sin, cos, 0); refracted at 41.0364° below: (−sin t, −cos t, 0).
    let f_ = 0.387704354691473;
    let t = 41.03641052520335f64.to_radians();
    let want = [
        -f_ * th.sin() - (1.0 - f_) * t.sin(),
        f_ * th.cos() - (1.0 - f_) * t.cos(),
        0.0,
    ];
    close(c, want, 2e-5);
    // The default eta is the `ior` field.
    let r = run(
        "material m = glass();",
        "m",
        &[("N", &N_UP), ("I", &f(i)), ("ior", &[1.5])],
        &mut TestHost::default(),
    );
    close(r.get("C"), want, 2e-5);
}

/// Leaving the glass (`backface`: the renderer flipped N towards the viewer inside the
/// object), the ratio of indices inverts: total internal reflection past 41.81°, and below it
/// the ray bends away from the normal (sin t = 1.5 sin i).
#[test]
fn glass_leaving_the_object_inverts_the_ratio_of_indices() {
    let inside = |deg: f64| {
        let th = deg.to_radians();
        let i = [th.sin(), th.cos(), 0.0];
        let r = run(
            "material m = glass(1.5);",
            "m",
            &[("N", &N_UP), ("I", &f(i)), ("backface", &[1.0])],
            &mut TestHost::default(),
        );
        (th, r.get("C"))
    };
    // 45° from inside: total internal reflection, C is the reflected direction.
    let (th, c) = inside(45.0);
    close(c, [-th.sin(), th.cos(), 0.0], 1e-6);
    // 30° from inside: exact Fresnel for n1 = 1.5, n2 = 1, refraction at asin(0.75).
    let (th, c) = inside(30.0);
    let t = (1.5 * th.sin()).asin();
    let (ci, ct) = (th.cos(), t.cos());
    let rs = (1.5 * ci - ct) / (1.5 * ci + ct);
    let rp = (ci - 1.5 * ct) / (ci + 1.5 * ct);
    let f_ = 0.5 * (rs * rs + rp * rp);
    let want = [
        -f_ * th.sin() - (1.0 - f_) * t.sin(),
        f_ * th.cos() - (1.0 - f_) * t.cos(),
        0.0,
    ];
    close(c, want, 2e-5);
}

#[test]
fn radiosity_adds_the_host_solution() {
    let mut host = TestHost {
        radiosity: [0.25, 0.5, 1.0],
        ..TestHost::default()
    };
    let r = run("material m = radiosity();", "m", &[("N", &N_UP)], &mut host);
    close(r.get("C"), [0.25, 0.5, 1.0], 0.0);
    assert_eq!(host.calls[3], 1);
}

#[test]
fn invisible_sets_opacity_zero() {
    let r = run(
        "material m = invisible();",
        "m",
        &[("opacity", &[1.0])],
        &mut TestHost::default(),
    );
    assert_eq!(r.get("opacity")[0], 0.0);
}

#[test]
fn lod_picks_by_distance_to_the_eye() {
    let src = "material m = lod(constant(), emission(), 5.0);";
    let near = run(
        src,
        "m",
        &[
            ("P", &[0.0, 0.0, 0.0]),
            ("eye", &[0.0, 0.0, 3.0]),
            ("kd", &KD),
            ("emission", &[9.0, 9.0, 9.0]),
        ],
        &mut TestHost::default(),
    );
    close(near.get("C"), [0.5, 0.4, 0.2], 1e-7);
    let far = run(
        src,
        "m",
        &[
            ("P", &[0.0, 0.0, 0.0]),
            ("eye", &[0.0, 0.0, 7.0]),
            ("kd", &KD),
            ("emission", &[9.0, 9.0, 9.0]),
        ],
        &mut TestHost::default(),
    );
    close(far.get("C"), [9.0, 9.0, 9.0], 0.0);
}

#[test]
fn texture_map_uses_uv_and_ray_differential_footprint() {
    // TestHost textures: rgba = (u, v, width, 1).
    let r = run(
        "material m = texture_map(\"wood.png\");",
        "m",
        &[
            ("uv", &[0.25, 0.75]),
            ("duvdx", &[0.03, 0.04]),
            ("duvdy", &[0.0, 0.01]),
        ],
        &mut TestHost::default(),
    );
    close(r.get("kd"), [0.25, 0.75, 0.05], 1e-6);
    assert_eq!(r.program.program().textures, vec!["wood.png".to_string()]);
}

#[test]
fn uv_warps() {
    let r = run(
        "material m = tile_uv(4.0);",
        "m",
        &[("uv", &[0.3, 0.55])],
        &mut TestHost::default(),
    );
    let uv = r.get("uv");
    assert!(
        (uv[0] as f64 - 0.2).abs() < 1e-6 && (uv[1] as f64 - 0.2).abs() < 1e-6,
        "{uv:?}"
    );
    let r = run(
        "material m = scale_uv(2.0, 3.0);",
        "m",
        &[("uv", &[0.3, 0.5])],
        &mut TestHost::default(),
    );
    let uv = r.get("uv");
    assert_eq!([uv[0], uv[1]], [0.6, 1.5]);
    let r = run(
        "material m = rotate_uv(90.0);",
        "m",
        &[("uv", &[1.0, 0.5])],
        &mut TestHost::default(),
    );
    let uv = r.get("uv");
    // (0.5, 0) about the centre turned a quarter: (0, 0.5) → (0.5, 1.0).
    assert!(
        (uv[0] - 0.5).abs() < 1e-6 && (uv[1] - 1.0).abs() < 1e-6,
        "{uv:?}"
    );
}

#[test]
fn bump_tilts_the_normal_against_the_height_gradient() {
    // The test texture's red channel is u, so h = u, dh/du = 1, dh/dv = 0.
    let s = 0.5f64;
    let r = run(
        "material m = bump(\"h.png\", 0.5);",
        "m",
        &[
            ("uv", &[0.3, 0.3]),
            ("N", &N_UP),
            ("dPdu", &[1.0, 0.0, 0.0]),
            ("dPdv", &[0.0, 0.0, 1.0]),
        ],
        &mut TestHost::default(),
    );
    close(r.get("N"), norm([-s, 1.0, 0.0]), 2e-3);
}

#[test]
fn normal_map_uses_the_tangent_frame() {
    // rgb = (u, v, width) = (0.75, 0.5, 1): tangent-space normal (0.5, 0, 1).
    let r = run(
        "material m = normal_map(\"n.png\");",
        "m",
        &[
            ("uv", &[0.75, 0.5]),
            ("duvdx", &[1.0, 0.0]),
            ("N", &N_UP),
            ("dPdu", &[2.0, 0.5, 0.0]),
            ("dPdv", &[0.0, 0.0, 1.0]),
        ],
        &mut TestHost::default(),
    );
    // T = normalize(dPdu − N (N·dPdu)) = +x; B = cross(N, T) = −z, turned to +z (dPdv).
    close(r.get("N"), norm([0.5, 1.0, 0.0]), 1e-6);
}

#[test]
fn checker_alternates() {
    let a = run(
        "material m = checker(8.0, color(1.0), color(0.0));",
        "m",
        &[("uv", &[0.3, 0.1])],
        &mut TestHost::default(),
    );
    close(a.get("kd"), [1.0; 3], 0.0);
    let b = run(
        "material m = checker(8.0, color(1.0), color(0.0));",
        "m",
        &[("uv", &[0.2, 0.1])],
        &mut TestHost::default(),
    );
    close(b.get("kd"), [0.0; 3], 0.0);
}

#[test]
fn marble_and_wood_follow_their_formulas() {
    let p = [0.3f32, 0.7, -0.2];
    let smooth = |e0: f32, e1: f32, x: f32| {
        let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    };
    let r = run(
        "material m = marble();",
        "m",
        &[("P", &p)],
        &mut TestHost::default(),
    );
    let q = p.map(|x| x * 4.0);
    let t = 0.5 + 0.5 * poxel_vm::math::sin(q[0] + 4.0 * poxel_vm::noise::fbm(q, 3, 5.0));
    let s = smooth(0.0, 1.0, t);
    let (vein, base) = ([0.25f32, 0.22, 0.2], [0.9f32, 0.88, 0.85]);
    let want = [0, 1, 2].map(|k| (vein[k] * (1.0 - s) + base[k] * s) as f64);
    close(r.get("kd"), want, 1e-5);

    let r = run(
        "material m = wood();",
        "m",
        &[("P", &p)],
        &mut TestHost::default(),
    );
    let rr = (q[0] * q[0] + q[2] * q[2]).sqrt() * 8.0 + 2.0 * poxel_vm::noise::noise(q, 3);
    let s = smooth(0.3, 0.7, rr - rr.floor());
    let (light, dark) = ([0.75f32, 0.55, 0.3], [0.45f32, 0.28, 0.12]);
    let want = [0, 1, 2].map(|k| (light[k] * (1.0 - s) + dark[k] * s) as f64);
    close(r.get("kd"), want, 1e-4);
}

#[test]
fn mtl_material_sets_the_material_fields() {
    let r = run(
        "material m = mtl_material(kd: color(0.1, 0.2, 0.3), ks: color(0.4), ns: 30.0, ni: 1.45, d: 0.5, ke: color(1.0, 0.0, 0.0));",
        "m",
        &[],
        &mut TestHost::default(),
    );
    close(r.get("kd"), [0.1, 0.2, 0.3], 1e-7);
    close(r.get("ks"), [0.4, 0.4, 0.4], 1e-7);
    assert!((r.get("roughness")[0] as f64 - (2.0f64 / 32.0).powf(0.25)).abs() < 1e-6);
    assert_eq!(r.get("ior")[0], 1.45);
    assert_eq!(r.get("opacity")[0], 0.5);
    close(r.get("emission"), [1.0, 0.0, 0.0], 0.0);
}

#[test]
fn mtl_texture_multiplies_kd() {
    let r = run(
        "material m = mtl_texture(\"kd.png\");",
        "m",
        &[("kd", &[0.5, 0.5, 0.5]), ("uv", &[0.5, 0.25])],
        &mut TestHost::default(),
    );
    close(r.get("kd"), [0.25, 0.125, 0.0], 1e-7);
}

#[test]
fn mtl_illum_models() {
    let src = "material m = mtl_material(kd: color(0.5), ks: color(0.25), ns: 30.0, ke: color(0.01)) >> mtl_illum(2);";
    let fields: &[(&str, &[f32])] = &[("N", &N_UP), ("I", &N_UP)];
    let cos = 1.0 / 2f64.sqrt();
    let lambert = 0.5 / PI * cos; // per unit Cl
    let h = norm([1.0, 1.0 + 2f64.sqrt(), 0.0]);
    let rough = (2.0f64 / 32.0).powf(0.25) as f32 as f64;
    let n = 2.0 / rough.powi(4) - 2.0;
    let blinn = 0.25 * (n + 8.0) / (8.0 * PI) * h[1].powf(n) * cos;
    for illum in 0..8 {
        let s = src.replace("mtl_illum(2)", &format!("mtl_illum({illum})"));
        let mut host = lit_host();
        let r = run(&s, "m", fields, &mut host);
        let c = r.get("C");
        let cl = [1.0, 2.0, 3.0];
        let want: [f64; 3] = match illum {
            0 => [0.51; 3],
            1 => [0, 1, 2].map(|k| lambert * cl[k] + 0.01),
            2 => [0, 1, 2].map(|k| (lambert + blinn) * cl[k] + 0.01),
            // + ks * trace(reflect(-I, N)) = 0.25 * (0, 1, 0)
            3 | 5 => [0, 1, 2]
                .map(|k| (lambert + blinn) * cl[k] + 0.01 + if k == 1 { 0.25 } else { 0.0 }),
            // + glass with ior 1.0 (MTL default Ni): F = 0, straight through: trace(-I) = (0, -1, 0)
            _ => [0, 1, 2]
                .map(|k| (lambert + blinn) * cl[k] + 0.01 + if k == 1 { -1.0 } else { 0.0 }),
        };
        close(c, want, 1e-4);
        // `illum` is a run-time parameter: the generic program keeps every model (the
        // optimizer's `specialize_params` removes the others, optimizer/tests/specialize.rs).
        let services = r.program.program().services();
        assert!(
            services.contains(poxel_vm::Services::TRACE),
            "illum {illum}: the generic program can trace"
        );
        // Without `specular` (Ks black) the highlight and the mirror term are left out.
        let diffuse = s.replace(
            &format!("mtl_illum({illum})"),
            &format!("mtl_illum({illum}, specular: false)"),
        );
        let r = run(&diffuse, "m", fields, &mut lit_host());
        let want_diffuse: [f64; 3] = match illum {
            0 => [0.51; 3],
            1..=3 | 5 => [0, 1, 2].map(|k| lambert * cl[k] + 0.01),
            _ => [0, 1, 2].map(|k| lambert * cl[k] + 0.01 + if k == 1 { -1.0 } else { 0.0 }),
        };
        close(r.get("C"), want_diffuse, 1e-4);
    }
}

/// `open_pbr_surface` with a coat or base index at or below 0, near 0 or huge (MaterialX
/// allows [0, ∞)): every field it writes is finite, with and without transmission, with a
/// smooth (traced) and a rough coat, at normal incidence (n·v exactly 1) and at an angle. A
/// coat index of 0 made the darkening's `K = 1 − (1 − F0)/coat_ior²` 0/0, -1 made F0 divide
/// by zero, and at normal incidence the exact Fresnel of an index below about 1.7e-4 (the
/// coat's, or the base's modulated index for a `specular_ior` of 0) was 0/0.
#[test]
fn open_pbr_indices_out_of_range_give_finite_samples() {
    let extremes = [
        0.0f32, -0.0, -1.0, -1.6, 1e-7, -1e-7, 1e-30, 1e-4, 0.5, 1.0, 1e7, 3e38,
    ];
    // (coat_weight, coat_ior, specular_ior)
    let coats = extremes.map(|ior| (1.0, ior, 1.5));
    let bases = extremes.map(|ior| (0.0, 1.6, ior));
    let both = [(1.0, 0.0, 0.0), (0.5, 1e-7, 1e-7), (1.0, 3e38, 0.0)];
    let oblique = f(norm([1.0, 1.0, 0.0]));
    for (coat_weight, coat_ior, specular_ior) in coats.into_iter().chain(bases).chain(both) {
        for transmission in [0.0f32, 1.0] {
            for roughness in [0.0f32, 0.5] {
                for i in [N_UP, oblique] {
                    let params = [
                        ("coat_weight", coat_weight),
                        ("coat_ior", coat_ior),
                        ("specular_ior", specular_ior),
                        ("coat_roughness", roughness),
                        ("transmission_weight", transmission),
                    ]
                    .map(|(name, v)| (name.to_string(), Value::Float(v)));
                    let r = run_with(
                        "material m = open_pbr_surface();",
                        "m",
                        &params,
                        &[("N", &N_UP), ("Ng", &N_UP), ("I", &i)],
                        &mut lit_host(),
                    );
                    // Densities are +∞ for point lights by definition.
                    let written = (r.program.program().fields.iter())
                        .filter(|s| s.written && !["Lpdf", "ray_pdf"].contains(&s.name.as_str()));
                    for slot in written {
                        let v = r.packet.get(slot, 0);
                        assert!(
                            v.iter().all(|x| x.is_finite()),
                            "coat {coat_weight} of index {coat_ior:e}, specular_ior \
                             {specular_ior:e}, transmission {transmission}, coat roughness \
                             {roughness}, I {i:?}: {} = {v:?}",
                            slot.name
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn overrides_replace_top_level_parameters() {
    let r = run_with(
        "material m = ambient();",
        "m",
        &[("intensity".to_string(), Value::Vec3([1.0, 1.0, 0.0]))],
        &[("kd", &KD)],
        &mut TestHost::default(),
    );
    close(r.get("C"), [0.5, 0.4, 0.0], 1e-7);
}

#[test]
fn every_std_shader_compiles_on_its_own_or_in_a_material() {
    let s = poxel_compiler::Session::new();
    for (name, params) in s.std_shaders() {
        let src = match name.as_str() {
            "shadowed" | "unshadowed" | "sampled_shadowed" => {
                format!("material m = {name}(lambert());")
            }
            "lod" => "material m = lod(lambert(), ambient());".to_string(),
            "texture_map" | "bump" | "normal_map" | "mtl_texture" | "mtl_bump" => {
                format!("material m = {name}(\"t.png\");")
            }
            _ => {
                assert!(
                    params.is_empty()
                        || !params.iter().any(|(_, t)| t == "shader" || t == "string"),
                    "{name}"
                );
                format!("material m = {name}();")
            }
        };
        let mut s2 = poxel_compiler::Session::new();
        s2.add_source("t.pxl", &src)
            .unwrap_or_else(|d| panic!("{name}: {}", d.render(false)));
        let f = s2
            .lower("m", &[])
            .unwrap_or_else(|d| panic!("{name}: {}", d.render(false)));
        poxel_vm::verify(poxel_compiler::codegen(&f))
            .unwrap_or_else(|e| panic!("{name}: {e}\n{f}"));
    }
}
