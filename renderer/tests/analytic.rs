//! Whole-image checks against closed forms (each stated with its test), with hand-assembled
//! programs: pbrt-v4's white furnace, the Lambert sphere's phase curve, a point light inside a
//! sphere, single-scatter GGX albedo.

mod common;

use common::*;
use poxel_optimizer::Level;
use poxel_renderer::RenderOptions;

/// White furnace: a Lambertian sphere of albedo ρ in a uniform environment of radiance 1 shows
/// ρ in every pixel it covers (and the background 1); with ρ = 1 it vanishes.
#[test]
fn white_furnace() {
    for rho in [1.0f32, 0.5] {
        let text = format!(
            r#"
            [render]
            size = [32, 32]
            spp = 16
            background = [1.0, 1.0, 1.0]
            [camera]
            position = [0.0, 0.0, -4.0]
            look_at = [0.0, 0.0, 0.0]
            fov = 40.0
            [[lights]]
            type = "environment"
            radiance = [1.0, 1.0, 1.0]
            [materials.white]
            shader = "lambert"
            kd = [{rho}, {rho}, {rho}]
            [[objects]]
            type = "sphere"
            center = [0.0, 0.0, 0.0]
            radius = 1.0
            material = "white"
            "#
        );
        let r = renderer_with(load(&text, "furnace.toml"), |_| lambert(true));
        let (film, stats) = r.render(&RenderOptions::default()).unwrap();
        assert_eq!(stats.nonfinite, 0);
        // The centre pixel sees the sphere; the corner the background.
        let mut sum = 0.0;
        let mut n = 0;
        for y in 12..20 {
            for x in 12..20 {
                let p = film.get(x, y);
                sum += p[0] + p[1] + p[2];
                n += 3;
            }
        }
        let mean = sum / n as f32;
        assert!((mean - rho).abs() < 0.025, "rho {rho}: mean {mean}");
        assert_eq!(film.get(0, 0), [1.0; 3]);
    }
}

/// I(α) = 2/(3π)·[sin α + (π−α)·cos α]: the image of a Lambertian unit sphere (ρ = 1) under a
/// directional light of irradiance 1 at angle α to the view, orthographic, summed times the
/// pixel area.
#[test]
fn lambert_sphere_closed_form() {
    for (alpha_deg, want) in [
        (0.0f32, 0.66667f32),
        (30.0, 0.58723),
        (60.0, 0.40600),
        (90.0, 0.21221),
    ] {
        let a = alpha_deg.to_radians();
        // The camera looks along +z; the light comes from the viewer's side, tilted by α.
        let dir = [a.sin(), 0.0, a.cos()];
        let text = format!(
            r#"
            [render]
            size = [160, 160]
            spp = 4
            [camera]
            type = "orthographic"
            position = [0.0, 0.0, -5.0]
            look_at = [0.0, 0.0, 0.0]
            height = 2.2
            [[lights]]
            type = "directional"
            direction = [{}, {}, {}]
            irradiance = [1.0, 1.0, 1.0]
            [materials.white]
            shader = "lambert"
            kd = [1.0, 1.0, 1.0]
            [[objects]]
            type = "sphere"
            center = [0.0, 0.0, 0.0]
            radius = 1.0
            material = "white"
            rings = 256
            "#,
            dir[0], dir[1], dir[2]
        );
        let r = renderer_with(load(&text, "sphere.toml"), |_| lambert(false));
        let (film, _) = r.render(&RenderOptions::default()).unwrap();
        let area = r.scene.camera.pixel_area().unwrap();
        let sum: f64 = film.pixels.iter().map(|p| p[0] as f64).sum::<f64>() * area as f64;
        let rel = (sum as f32 - want).abs() / want;
        assert!(rel < 0.01, "α = {alpha_deg}°: {sum} vs {want}");
    }
}

/// Inside a closed sphere of Lambertian ρ = 0.5 with a point light of intensity π at the
/// centre, direct lighting gives E = π / r² on the wall, so radiance ρ/π · E = 0.5 for r = 1.
/// (With the interreflections the radiance is 1 everywhere: they sum to a factor
/// 1/(1−ρ) = 2; direct lighting alone must give exactly half of it.)
#[test]
fn point_light_inside_a_sphere() {
    let text = r#"
        [render]
        size = [24, 24]
        spp = 1
        [camera]
        position = [0.0, 0.0, 0.0]
        look_at = [0.0, 0.0, 1.0]
        fov = 90.0
        [[lights]]
        type = "point"
        position = [0.0, 0.0, 0.0]
        intensity = [3.14159265, 3.14159265, 3.14159265]
        [materials.grey]
        shader = "lambert"
        kd = [0.5, 0.5, 0.5]
        [[objects]]
        type = "sphere"
        center = [0.0, 0.0, 0.0]
        radius = 1.0
        material = "grey"
        rings = 128
    "#;
    let r = renderer_with(load(text, "inside.toml"), |_| lambert(true));
    let (film, _) = r.render(&RenderOptions::default()).unwrap();
    for p in &film.pixels {
        assert!((p[0] - 0.5).abs() < 0.005, "{p:?}");
    }
}

/// Single-scatter GGX (F = 1, height-correlated Smith) loses energy: in a uniform environment
/// of radiance 1, std's `cook_torrance` with kd = 0 and ks = 1 shows its directional albedo,
/// E(0°) = 0.6878 for α = 0.5 and 0.3069 for α = 1 (computed independently by numerical
/// integration), never more than 1.
#[test]
fn ggx_directional_albedo_in_a_furnace() {
    for (alpha, want) in [(0.5f32, 0.6878f32), (1.0, 0.3069)] {
        let text = format!(
            r#"
            [render]
            size = [8, 8]
            spp = 256
            [camera]
            type = "orthographic"
            position = [0.0, 0.0, -5.0]
            look_at = [0.0, 0.0, 0.0]
            height = 0.2
            [[lights]]
            type = "environment"
            radiance = [1.0, 1.0, 1.0]
            [materials.metal]
            shader = "shadowed(cook_torrance())"
            kd = [0.0, 0.0, 0.0]
            ks = [1.0, 1.0, 1.0]
            roughness = {}
            [[objects]]
            type = "sphere"
            center = [0.0, 0.0, 0.0]
            radius = 1.0
            material = "metal"
            rings = 128
            "#,
            alpha.sqrt()
        );
        let s = load(&text, "ggx.toml");
        let r = prepare(s, Level::O0);
        let (film, stats) = r.render(&RenderOptions::default()).unwrap();
        assert_eq!(stats.nonfinite, 0);
        let mean: f32 = film.pixels.iter().map(|p| p[0]).sum::<f32>() / film.pixels.len() as f32;
        assert!(mean <= 1.0);
        assert!(
            (mean - want).abs() / want < 0.03,
            "α = {alpha}: {mean} vs {want}"
        );
    }
}
