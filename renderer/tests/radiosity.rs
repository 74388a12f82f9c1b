//! Radiosity against closed forms: form factors of Howell's catalogue (Siegel & Howell,
//! *Thermal Radiation Heat Transfer*: C-11 parallel opposed rectangles, C-14 perpendicular
//! rectangles sharing an edge, the differential area to a coaxial disk, F = R²/(1+R²)) within
//! 1 %, reciprocity and closure, and B = E/(1−ρ) in a closed uniform enclosure.

mod common;

use glam::Vec3;
use poxel_optimizer::Level;
use poxel_renderer::geometry::Geometry;
use poxel_renderer::geometry::Triangle;
use poxel_renderer::radiosity::{
    point_to_patch_form_factor, Part, Patch, Patches, Solution, Stop, BACK, FRONT,
};

fn patch(a: Vec3, b: Vec3, c: Vec3) -> Patch {
    let n = (b - a).cross(c - a);
    Patch {
        v: [a, b, c],
        centre: (a + b + c) / 3.0,
        normal: n.normalize(),
        area: 0.5 * n.length(),
        rho: Vec3::ZERO,
        emission: Vec3::ZERO,
        vertices: [0; 3],
        shoots: true,
    }
}

/// The rectangle `corner + s·u + t·v` as two patches.
fn rect(corner: Vec3, u: Vec3, v: Vec3) -> [Patch; 2] {
    [
        patch(corner, corner + u, corner + u + v),
        patch(corner, corner + u + v, corner + v),
    ]
}

/// The area-averaged form factor from rectangle `from` to rectangle `to`, integrating the
/// receiver on an n×n grid of points (each a point-to-area estimate with 256 shooter samples).
fn rect_form_factor(from: (Vec3, Vec3, Vec3), to: &[Patch; 2], n: u32) -> f32 {
    let (c, u, v) = from;
    let normal = u.cross(v).normalize();
    let mut sum = 0.0;
    for i in 0..n {
        for j in 0..n {
            let p = c + u * ((i as f32 + 0.5) / n as f32) + v * ((j as f32 + 0.5) / n as f32);
            for (k, t) in to.iter().enumerate() {
                sum += point_to_patch_form_factor(
                    None,
                    p,
                    normal,
                    t,
                    256,
                    (i * n + j) as u64 * 2 + k as u64,
                );
            }
        }
    }
    sum / (n * n) as f32
}

#[test]
fn parallel_rectangles_c11() {
    // X = a/c, Y = b/c at distance c = 1.
    for (x, y, want) in [
        (0.5f32, 0.5f32, 0.06859f32),
        (1.0, 1.0, 0.19982),
        (2.0, 2.0, 0.41525),
        (1.0, 2.0, 0.28588),
    ] {
        let to = rect(
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(x, 0.0, 0.0),
            Vec3::new(0.0, 0.0, y),
        );
        let f = rect_form_factor(
            (Vec3::ZERO, Vec3::new(0.0, 0.0, y), Vec3::new(x, 0.0, 0.0)),
            &to,
            24,
        );
        assert!((f - want).abs() / want < 0.01, "X={x} Y={y}: {f} vs {want}");
    }
}

#[test]
fn perpendicular_rectangles_c14() {
    // Shared edge of length l = 1 along z; emitter of width W in x, receiver of height H in y.
    for (w, h, want) in [
        (0.5f32, 0.5f32, 0.24064f32),
        (1.0, 1.0, 0.20004),
        (2.0, 2.0, 0.14930),
        (1.0, 2.0, 0.23285),
        (2.0, 1.0, 0.11643),
    ] {
        let to = rect(Vec3::ZERO, Vec3::new(0.0, h, 0.0), Vec3::new(0.0, 0.0, 1.0));
        let f = rect_form_factor(
            (Vec3::ZERO, Vec3::new(w, 0.0, 0.0), Vec3::new(0.0, 0.0, 1.0)),
            &to,
            32,
        );
        assert!((f - want).abs() / want < 0.01, "W={w} H={h}: {f} vs {want}");
    }
}

#[test]
fn coaxial_disk() {
    // A differential area under a disk of radius r at height h = 1: F = R²/(1+R²).
    let r = 1.0f32;
    let segments = 256;
    let mut f = 0.0;
    for k in 0..segments {
        let a0 = k as f32 / segments as f32 * std::f32::consts::TAU;
        let a1 = (k + 1) as f32 / segments as f32 * std::f32::consts::TAU;
        let p = patch(
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(r * a0.cos(), 1.0, r * a0.sin()),
            Vec3::new(r * a1.cos(), 1.0, r * a1.sin()),
        );
        f += point_to_patch_form_factor(None, Vec3::ZERO, Vec3::Y, &p, 64, k as u64);
    }
    // The polygon is slightly smaller than the disk: compare with its own area's radius.
    let polygon_area =
        0.5 * segments as f32 * r * r * (std::f32::consts::TAU / segments as f32).sin();
    let r2 = polygon_area / std::f32::consts::PI;
    let want = r2 / (1.0 + r2);
    assert!((f - want).abs() / want < 0.01, "{f} vs {want}");
}

#[test]
fn reciprocity_and_closure() {
    // Unit cube: the floor sees the ceiling with 0.19982 and each wall with 0.20004.
    let floor = (
        Vec3::ZERO,
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 0.0),
    );
    let faces = [
        rect(Vec3::new(0.0, 1.0, 0.0), Vec3::X, Vec3::Z),
        rect(Vec3::ZERO, Vec3::Y, Vec3::Z),
        rect(Vec3::new(1.0, 0.0, 0.0), Vec3::Y, Vec3::Z),
        rect(Vec3::ZERO, Vec3::X, Vec3::Y),
        rect(Vec3::new(0.0, 0.0, 1.0), Vec3::X, Vec3::Y),
    ];
    let total: f32 = faces.iter().map(|f| rect_form_factor(floor, f, 16)).sum();
    assert!((total - 1.0).abs() < 0.01, "closure: {total}");
    // Reciprocity between a 1×1 and a 2×1 rectangle facing each other at distance 1.
    let small = (Vec3::ZERO, Vec3::Z, Vec3::X);
    let big = rect(Vec3::new(0.0, 1.0, 0.0), Vec3::new(2.0, 0.0, 0.0), Vec3::Z);
    let f_sb = rect_form_factor(small, &big, 24);
    let small_as_patches = rect(Vec3::ZERO, Vec3::X, Vec3::Z);
    let f_bs = rect_form_factor(
        (Vec3::new(0.0, 1.0, 0.0), Vec3::Z, Vec3::new(2.0, 0.0, 0.0)),
        &small_as_patches,
        24,
    );
    assert!(
        (f_sb * 1.0 - f_bs * 2.0).abs() < 0.01 * f_sb,
        "{f_sb} vs {f_bs}"
    );
}

/// The six faces of the cube `0..s`, wound inwards, as scene triangles of material 0.
fn closed_cube(s: f32) -> Vec<Triangle> {
    let q = |c: Vec3, u: Vec3, v: Vec3| {
        [
            Triangle {
                p: [c, c + u + v, c + u],
                n: None,
                uv: None,
                material: 0,
            },
            Triangle {
                p: [c, c + v, c + u + v],
                n: None,
                uv: None,
                material: 0,
            },
        ]
    };
    let (x, y, z) = (Vec3::X * s, Vec3::Y * s, Vec3::Z * s);
    [
        q(Vec3::ZERO, x, z),
        q(y, z, x),
        q(Vec3::ZERO, z, y),
        q(x, y, z),
        q(Vec3::ZERO, y, x),
        q(z, x, y),
    ]
    .into_iter()
    .flatten()
    .collect()
}

#[test]
fn closed_uniform_enclosure_converges_to_e_over_one_minus_rho() {
    let tris = closed_cube(2.0);
    let geometry = Geometry::build(&tris);
    let rho = 0.5;
    let e = Vec3::new(1.0, 0.5, 0.25);
    let patches = Patches::build(&tris, 0.5, &[Vec3::splat(rho)], &[e]);
    let sol = Solution::shoot(patches, Some(&geometry), 16, 1e-3, u64::MAX, 0.5);
    let want = e / (1.0 - rho);
    let mut worst = 0.0f32;
    // The cube is wound inwards: the inside is every face's front side, and nothing lights
    // the outside.
    for l in &sol.radiance {
        worst = worst.max(((l[FRONT] - want) / want).abs().max_element());
        assert_eq!(l[BACK], Vec3::ZERO);
    }
    assert!(
        worst < 0.02,
        "worst relative error {worst} after {} shots",
        sol.shots
    );
    // Interpolated lookups agree at any point of any face.
    for (t, (b1, b2)) in [(0u32, (0.2f32, 0.3f32)), (5, (0.9, 0.05)), (11, (0.0, 0.0))] {
        let l = sol.lookup(t, b1, b2, FRONT, Part::All);
        assert!(
            ((l - want) / want).abs().max_element() < 0.03,
            "{l} vs {want}"
        );
    }
}

#[test]
fn cornell_ceiling_receives_interreflected_light() {
    let mut s =
        poxel_renderer::scene::load(&common::examples_dir().join("radiosity_room.toml")).unwrap();
    // Coarser than the example, to keep the test fast; the physics is the same.
    s.settings.radiosity.patch_size = 110.0;
    s.settings.radiosity.tolerance = 0.05;
    let g = Geometry::build(&s.triangles);
    let sol = Solution::solve(&s, &g).unwrap();
    // Some white patch high up (the ceiling) must be lit by the walls and floor.
    let lit = sol
        .patches
        .patches
        .iter()
        .zip(&sol.radiance)
        .filter(|(p, _)| p.centre.y > 548.0 && p.emission == Vec3::ZERO)
        .map(|(_, l)| l[0].x.max(l[1].x))
        .fold(0.0f32, f32::max);
    let floor = sol
        .patches
        .patches
        .iter()
        .zip(&sol.radiance)
        .filter(|(p, _)| p.centre.y < 1.0)
        .map(|(_, l)| l[0].x.max(l[1].x))
        .fold(0.0f32, f32::max);
    assert!(
        lit > 0.05,
        "floor {floor}, ceiling radiance {lit}, {} shots, residual {}",
        sol.shots,
        sol.residual
    );
}

#[test]
fn a_solve_reports_why_it_stopped() {
    let tris = closed_cube(2.0);
    let geometry = Geometry::build(&tris);
    let solve = |rho: f32, tolerance: f32, max_rays: u64| {
        let patches = Patches::build(&tris, 1.0, &[Vec3::splat(rho)], &[Vec3::ONE]);
        Solution::shoot(patches, Some(&geometry), 4, tolerance, max_rays, 1.0)
    };
    let sol = solve(0.5, 1e-3, u64::MAX);
    assert_eq!((sol.stop, sol.tolerance), (Stop::Converged, 1e-3));
    assert!(sol.residual < 1e-3, "{}", sol.residual);
    // The first shot spends the rays; nearly all the power is still unshot.
    let sol = solve(0.5, 1e-3, 1);
    assert_eq!((sol.stop, sol.shots), (Stop::MaxRays, 1));
    assert!(sol.residual > 0.5, "{}", sol.residual);
    // Walls that reflect almost everything keep the light bouncing past the shot limit.
    let sol = solve(0.99, 1e-9, u64::MAX);
    assert_eq!(sol.stop, Stop::MaxShots);
    assert!(sol.residual >= 1e-9, "{}", sol.residual);
}

/// The example radiosity room, coarse, its tolerance and what else `[render.radiosity]` holds
/// replaced by `settings`.
fn radiosity_room(settings: &str) -> poxel_renderer::Scene {
    let path = common::examples_dir().join("radiosity_room.toml");
    let text = std::fs::read_to_string(&path).unwrap().replace(
        "patch_size = 60.0\ntolerance = 0.001",
        &format!("patch_size = 200.0\n{settings}"),
    );
    poxel_renderer::scene::load_str(&path, &text).unwrap()
}

#[test]
fn a_solution_that_does_not_converge_is_a_warning_and_in_the_stats() {
    let r = common::prepare(
        radiosity_room("tolerance = 0.001\nmax_rays = 100"),
        Level::O2,
    );
    let warning = r.scene.warnings.last().expect("a warning");
    assert!(
        warning.contains("radiosity did not converge")
            && warning.contains("above `render.radiosity.tolerance` = 0.001")
            && warning.contains("`render.radiosity.max_rays` (100) was spent"),
        "{warning}"
    );
    let (_, stats) = r.render(&common::small((8, 8), 1)).unwrap();
    let rad = stats.radiosity.expect("radiosity stats");
    assert_eq!(rad.stop, Stop::MaxRays);
    assert!(rad.residual > rad.tolerance);
    assert!(warning.contains(&format!("{:.4} of the emitted power", rad.residual)));
    // Converged: no warning, and the stats say so.
    let r = common::prepare(radiosity_room("tolerance = 0.05"), Level::O2);
    assert!(r.scene.warnings.is_empty(), "{:?}", r.scene.warnings);
    let (_, stats) = r.render(&common::small((8, 8), 1)).unwrap();
    let rad = stats.radiosity.expect("radiosity stats");
    assert_eq!(rad.stop, Stop::Converged);
    assert!(rad.residual < 0.05);
}
