//! Area-light sampling against closed forms: the irradiance a unit-radiance rectangle,
//! parallelogram, triangle and sphere deliver to a point (Howell's C-11 and Lambert's polygon
//! formula, `π Le (r/d)² cos θ`), by area and by solid angle, with solid angle's estimator
//! variance lower; the densities of directions integrate to one over the sphere of directions
//! and are the ones the samples carry; a sphere's cone samples are never shadowed by its own
//! tessellation, whose irradiance differs from the true sphere's negligibly at the default
//! rings.

use glam::{DVec3, Vec3};
use poxel_renderer::lights::{EmitterHit, Light, LightSampling, PartShape};
use poxel_renderer::scene::{self, Scene};
use std::f64::consts::PI;
use std::path::Path;

/// A deterministic uniform stream (xorshift64*).
struct Uniforms(u64);

impl Uniforms {
    /// The stream of `seed` (mixed by splitmix64's finalizer, so small seeds start well).
    fn new(seed: u64) -> Uniforms {
        let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        Uniforms((z ^ (z >> 31)) | 1)
    }

    fn next(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (x >> 40) as f32 / (1u64 << 24) as f32
    }

    fn three(&mut self) -> [f32; 3] {
        [self.next(), self.next(), self.next()]
    }
}

/// The irradiance a polygon of unit radiance wholly above the receiver's horizon delivers to
/// `p` with normal `n` (Lambert): `½ |Σ γ_i n·(v_i × v_{i+1}) / |v_i × v_{i+1}||`.
fn polygon_irradiance(p: DVec3, n: DVec3, verts: &[DVec3]) -> f64 {
    let mut sum = 0.0;
    for i in 0..verts.len() {
        let a = (verts[i] - p).normalize();
        let b = (verts[(i + 1) % verts.len()] - p).normalize();
        let gamma = a.dot(b).clamp(-1.0, 1.0).acos();
        sum += gamma * n.dot(a.cross(b).normalize());
    }
    0.5 * sum.abs()
}

/// Howell's C-11: the form factor from a differential area to a parallel rectangle `a × b`
/// at height `c` with one corner above it, times π (the irradiance of unit radiance).
fn howell_c11(a: f64, b: f64, c: f64) -> f64 {
    let (x, y) = (a / c, b / c);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    0.5 * (x / sx * (y / sx).atan() + y / sy * (x / sy).atan())
}

/// Mean and variance (per sample) of the irradiance estimate `Cl · max(n·l, 0)` (red) at `p`.
fn estimate(light: &Light, method: LightSampling, p: Vec3, n: Vec3, samples: usize) -> (f64, f64) {
    let mut u = Uniforms::new(1);
    let (mut sum, mut sum2) = (0.0f64, 0.0f64);
    for _ in 0..samples {
        let s = light.sample(method, p, n, u.three(), 1e6);
        assert!(
            s.cl.is_finite() && s.pdf.is_finite() && s.l.is_finite(),
            "{s:?}"
        );
        let e = (s.cl.x * n.dot(s.l).max(0.0)) as f64;
        sum += e;
        sum2 += e * e;
    }
    let mean = sum / samples as f64;
    (mean, sum2 / samples as f64 - mean * mean)
}

/// Checks both methods against `want` within 0.5 % and returns their variances
/// `(area, solid angle)`, solid angle's asserted lower.
fn both_within_half_a_percent(light: &Light, p: Vec3, n: Vec3, want: f64) -> (f64, f64) {
    let samples = 400_000;
    let mut variances = [0.0; 2];
    for (v, method) in variances.iter_mut().zip(LightSampling::ALL) {
        let (mean, var) = estimate(light, method, p, n, samples);
        let err = (mean / want - 1.0).abs();
        assert!(err < 0.005, "{method}: {mean} vs {want} ({err:.4})");
        *v = var;
    }
    eprintln!(
        "variance per sample from {p}: area {:.4e}, solid angle {:.4e}",
        variances[0], variances[1]
    );
    assert!(
        variances[1] < variances[0],
        "solid-angle variance {} not below area's {}",
        variances[1],
        variances[0]
    );
    (variances[0], variances[1])
}

const LAMP: &str = r#"
[render]
size = [4, 4]
[camera]
position = [0.0, 0.0, -4.0]
look_at = [0.0, 0.0, 0.0]
[materials.lamp]
shader = "emission()"
emission = [1.0, 1.0, 1.0]
"#;

fn load(objects: &str) -> Scene {
    scene::load_str(Path::new("lamp.toml"), &format!("{LAMP}{objects}"))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A rectangle 1 × 0.6 at height 1, its corner above the receiver (Howell C-11), emitting
/// down; and from a point near it off its corner, where area sampling varies most.
#[test]
fn rectangle_irradiance_matches_howell_c11_with_lower_variance_by_solid_angle() {
    let (a, b, c) = (1.0, 0.6, 1.0);
    let light = Light::quad(
        Vec3::new(0.0, c, 0.0),
        Vec3::new(a, 0.0, 0.0),
        Vec3::new(0.0, 0.0, b),
        Vec3::ONE,
        false,
    );
    let verts = [
        DVec3::new(0.0, c as f64, 0.0),
        DVec3::new(a as f64, c as f64, 0.0),
        DVec3::new(a as f64, c as f64, b as f64),
        DVec3::new(0.0, c as f64, b as f64),
    ];
    let want = howell_c11(a as f64, b as f64, c as f64);
    // The polygon formula is the same closed form.
    let lambert = polygon_irradiance(DVec3::ZERO, DVec3::Y, &verts);
    assert!((lambert / want - 1.0).abs() < 1e-9, "{lambert} vs {want}");
    // Measured variance per sample: area 1.69e-2, solid angle 9.9e-4 (17× lower).
    let (area, solid) = both_within_half_a_percent(&light, Vec3::ZERO, Vec3::Y, want);
    assert!(solid * 10.0 < area, "{area} vs {solid}");
    // Near the light, off its corner: measured area 0.289, solid angle 7.3e-3 (39×).
    let p = Vec3::new(-0.1, 0.8, -0.1);
    let want = polygon_irradiance(p.as_dvec3(), DVec3::Y, &verts);
    let (area, solid) = both_within_half_a_percent(&light, p, Vec3::Y, want);
    assert!(solid * 20.0 < area, "{area} vs {solid}");
    // Two-sided: the same from above, and by two spherical triangles when not a rectangle.
    let two = Light::quad(
        Vec3::new(0.0, c, 0.0),
        Vec3::new(a, 0.0, 0.0),
        Vec3::new(0.0, 0.0, b),
        Vec3::ONE,
        true,
    );
    let above = Vec3::new(0.3, 2.0, 0.2);
    let want = polygon_irradiance(above.as_dvec3(), -DVec3::Y, &verts);
    both_within_half_a_percent(&two, above, -Vec3::Y, want);
}

#[test]
fn parallelogram_irradiance_matches_the_polygon_formula() {
    let (corner, eu, ev) = (
        Vec3::new(-0.4, 1.0, -0.2),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.5, 0.0, 0.8),
    );
    let light = Light::quad(corner, eu, ev, Vec3::ONE, false);
    let verts = [corner, corner + eu, corner + eu + ev, corner + ev].map(|v| v.as_dvec3());
    let p = Vec3::new(0.1, 0.2, 0.0);
    let want = polygon_irradiance(p.as_dvec3(), DVec3::Y, &verts);
    both_within_half_a_percent(&light, p, Vec3::Y, want);
}

#[test]
fn triangle_irradiance_matches_the_polygon_formula() {
    let s = load(
        "[[objects]]\ntype = \"quad\"\ncorner = [0.0, 1.0, 0.0]\nedge_u = [1.0, 0.0, 0.0]\nedge_v = [0.0, 0.0, 0.7]\nmaterial = \"lamp\"\n",
    );
    // One of the quad object's two triangles: the mesh light of only that one.
    let Light::Mesh { tris, .. } = &s.lights[0] else {
        panic!("{:?}", s.lights)
    };
    let t = tris[0];
    let light = single_triangle_light(&s, 0);
    let verts = [t.v0, t.v0 + t.e1, t.v0 + t.e2].map(|v| v.as_dvec3());
    for p in [Vec3::new(0.3, 0.0, 0.1), Vec3::new(0.9, 0.85, 0.05)] {
        let want = polygon_irradiance(p.as_dvec3(), DVec3::Y, &verts);
        // Measured: area 4.9e-3, solid angle 3.0e-4; near it 9.2 and 0.23.
        let (area, solid) = both_within_half_a_percent(&light, p, Vec3::Y, want);
        assert!(solid * 10.0 < area, "{area} vs {solid}");
    }
}

/// The mesh light of scene `s`'s triangle `k` alone.
fn single_triangle_light(s: &Scene, k: usize) -> Light {
    let mut triangles = s.triangles.clone();
    triangles.retain(|t| t.p == s.triangles[k].p);
    let mut memory = poxel_renderer::budget::MemoryBudget::new(1 << 20);
    let lights = poxel_renderer::lights::mesh_lights(
        &Scene::emission(&s.materials),
        &triangles,
        &[],
        &mut memory,
        Path::new("t"),
    )
    .unwrap();
    lights.into_iter().next().unwrap()
}

/// An emissive sphere of radius 0.5 at distance 3, seen whole from a receiver tilted by 30°:
/// `E = π Le (r/d)² cos θ`. Area sampling samples the tessellation, solid-angle sampling the
/// sphere's cone; both within 0.5 % of the sphere's closed form.
#[test]
fn sphere_irradiance_matches_the_closed_form() {
    let s = load(
        r#"
[[objects]]
type = "sphere"
center = [0.0, 3.0, 0.0]
radius = 0.5
material = "lamp"
"#,
    );
    let light = &s.lights[0];
    let theta = 30f32.to_radians();
    let n = Vec3::new(theta.sin(), theta.cos(), 0.0);
    let want = PI * (0.5f64 / 3.0).powi(2) * (theta as f64).cos();
    let (area, solid) = both_within_half_a_percent(light, Vec3::ZERO, n, want);
    // Area sampling wastes the far side: measured variance 1.44e-2 against 1.35e-5.
    assert!(solid * 100.0 < area, "{area} vs {solid}");
}

/// The exact irradiance of the tessellation (every front facet of a convex polyhedron is
/// visible: Lambert's formula per facet) against the true sphere's, at the default 64 rings
/// and at 8: the bias of sampling the sphere instead of what is rendered.
#[test]
fn sphere_cone_agrees_with_area_sampling_of_the_tessellation() {
    for (rings, bound) in [(64, 1e-3), (8, 0.06)] {
        let s = load(&format!(
            "[[objects]]\ntype = \"sphere\"\ncenter = [0.0, 3.0, 0.0]\nradius = 0.5\nmaterial = \"lamp\"\nrings = {rings}\n"
        ));
        let Light::Mesh { tris, .. } = &s.lights[0] else {
            panic!()
        };
        for (p, n) in [
            (DVec3::ZERO, DVec3::Y),
            (DVec3::new(1.0, 2.9, 0.3), DVec3::new(-1.0, 0.0, 0.0)),
        ] {
            let c = DVec3::new(0.0, 3.0, 0.0);
            let exact: f64 = tris
                .iter()
                .filter(|t| t.normal.as_dvec3().dot(p - t.v0.as_dvec3()) > 0.0)
                .map(|t| {
                    let v = [t.v0, t.v0 + t.e1, t.v0 + t.e2].map(|v| v.as_dvec3());
                    polygon_irradiance(p, n, &v)
                })
                .sum();
            let d = (c - p).length();
            let cos = n.dot((c - p) / d);
            let sphere = PI * (0.5 / d).powi(2) * cos;
            let bias = 1.0 - exact / sphere;
            eprintln!("rings {rings}: tessellation/sphere − 1 = {:.2e}", -bias);
            assert!(bias > 0.0 && bias < bound, "rings {rings}: {bias}");
        }
    }
}

/// The first of `tris` (scene indices and geometry of a mesh light) a ray meets, and where.
fn first_hit(light: &Light, o: DVec3, d: DVec3) -> Option<(u32, f64, f64)> {
    let Light::Mesh { tris, parts, .. } = light else {
        panic!()
    };
    // A sphere's tessellation lies inside its sphere: rays that miss the sphere miss it.
    if let Some(PartShape::Sphere { center, radius }) = parts.first().map(|p| p.shape) {
        let oc = o - center.as_dvec3();
        let b = oc.dot(d);
        if b * b - oc.length_squared() + (radius as f64).powi(2) < 0.0 {
            return None;
        }
    }
    let mut best: Option<(u32, f64, f64)> = None;
    for t in tris {
        let (e1, e2) = (t.e1.as_dvec3(), t.e2.as_dvec3());
        let pv = d.cross(e2);
        let det = e1.dot(pv);
        if det.abs() < 1e-14 {
            continue;
        }
        let s = o - t.v0.as_dvec3();
        let b1 = s.dot(pv) / det;
        let q = s.cross(e1);
        let b2 = d.dot(q) / det;
        let dist = e2.dot(q) / det;
        let inside = b1 >= 0.0 && b2 >= 0.0 && b1 + b2 <= 1.0 && dist > 0.0;
        if inside && best.is_none_or(|b| dist < b.1) {
            best = Some((t.triangle, dist, -t.normal.as_dvec3().dot(d)));
        }
    }
    best
}

/// A ray from `o` along `d` meets the quad light where (distance, cosine at its normal).
fn quad_hit(light: &Light, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
    let Light::Quad {
        corner,
        edge_u,
        edge_v,
        normal,
        ..
    } = light
    else {
        panic!()
    };
    let (c, eu, ev, n) = (
        corner.as_dvec3(),
        edge_u.as_dvec3(),
        edge_v.as_dvec3(),
        normal.as_dvec3(),
    );
    let dist = n.dot(c - o) / n.dot(d);
    if dist.is_nan() || dist <= 0.0 {
        return None;
    }
    let q = o + d * dist - c;
    // Coordinates in the (possibly skew) edge basis.
    let (uu, uv, vv) = (eu.dot(eu), eu.dot(ev), ev.dot(ev));
    let (qu, qv) = (q.dot(eu), q.dot(ev));
    let det = uu * vv - uv * uv;
    let s = (qu * vv - qv * uv) / det;
    let t = (qv * uu - qu * uv) / det;
    ((0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t)).then_some((dist, -n.dot(d)))
}

/// Lights of every kind, with a point to see them from.
fn lights_to_check() -> Vec<(&'static str, Light, Vec3)> {
    let quad = |eu: Vec3, ev: Vec3, two_sided| {
        Light::quad(Vec3::new(-0.5, 1.0, -0.3), eu, ev, Vec3::ONE, two_sided)
    };
    let mut out = vec![
        (
            "rectangle",
            quad(Vec3::X, Vec3::Z * 0.8, false),
            Vec3::new(0.2, 0.1, 0.0),
        ),
        (
            "two-sided parallelogram",
            quad(Vec3::X, Vec3::new(0.4, 0.0, 0.8), true),
            Vec3::new(0.2, 1.6, 0.0),
        ),
    ];
    // A quad object: two triangles that make one parallelogram part.
    let two_triangles = load(
        "[[objects]]\ntype = \"quad\"\ncorner = [-0.5, 1.0, -0.3]\nedge_u = [1.0, 0.0, 0.0]\nedge_v = [0.0, 0.0, 0.8]\nmaterial = \"lamp\"\n",
    );
    out.push((
        "quad mesh",
        two_triangles.lights[0].clone(),
        Vec3::new(0.2, 0.1, 0.0),
    ));
    // Two triangles of no parallelogram: two parts chosen by their solid angles.
    let loose = load(
        "[[objects]]\ntype = \"quad\"\ncorner = [-0.5, 1.0, -0.3]\nedge_u = [1.0, 0.0, 0.0]\nedge_v = [0.0, 0.0, 0.8]\nmaterial = \"lamp\"\n[[objects]]\ntype = \"quad\"\ncorner = [0.2, 0.7, 0.4]\nedge_u = [0.0, 0.0, 0.5]\nedge_v = [0.4, 0.3, 0.0]\nmaterial = \"lamp\"\n",
    );
    let mut triangles = loose.triangles.clone();
    triangles.swap(1, 2);
    triangles.truncate(2);
    let mut memory = poxel_renderer::budget::MemoryBudget::new(1 << 20);
    let lights = poxel_renderer::lights::mesh_lights(
        &Scene::emission(&loose.materials),
        &triangles,
        &[],
        &mut memory,
        Path::new("t"),
    )
    .unwrap();
    let Light::Mesh { parts, .. } = &lights[0] else {
        panic!()
    };
    assert!(parts.iter().all(|p| p.shape == PartShape::Triangle) && parts.len() == 2);
    out.push((
        "two loose triangles",
        lights[0].clone(),
        Vec3::new(-0.3, 0.85, 0.1),
    ));
    // A box: six parallelogram parts, chosen by solid angle (the three facing away get none).
    let one_box = "[[objects]]\ntype = \"box\"\nmin = [-0.3, 0.8, -0.2]\nmax = [0.4, 1.1, 0.3]\nmaterial = \"lamp\"\n";
    let boxed = load(one_box);
    let Light::Mesh { parts, .. } = &boxed.lights[0] else {
        panic!()
    };
    assert_eq!(parts.len(), 6, "{parts:?}");
    out.push((
        "box mesh",
        boxed.lights[0].clone(),
        Vec3::new(0.6, 0.1, 0.5),
    ));
    // Two boxes: twelve parts, more than a solid-angle choice takes, so chosen by area.
    let two_boxes = load(&format!(
        "{one_box}[[objects]]\ntype = \"box\"\nmin = [0.5, 0.8, -0.2]\nmax = [0.7, 1.3, 0.1]\nmaterial = \"lamp\"\n"
    ));
    out.push((
        "two boxes",
        two_boxes.lights[0].clone(),
        Vec3::new(0.6, 0.1, 0.5),
    ));
    let sphere = load(
        "[[objects]]\ntype = \"sphere\"\ncenter = [0.0, 1.0, 0.0]\nradius = 0.4\nmaterial = \"lamp\"\nrings = 32\n",
    );
    out.push((
        "sphere",
        sphere.lights[0].clone(),
        Vec3::new(0.3, -0.2, 0.1),
    ));
    out
}

/// Where a ray from `p` along `d` meets the light: the hit as `pdf_of_point` takes it.
fn hit_of(light: &Light, p: Vec3, d: DVec3) -> Option<EmitterHit> {
    let o = p.as_dvec3();
    let (triangle, dist, cos) = match light {
        Light::Quad { .. } => {
            let (dist, cos) = quad_hit(light, o, d)?;
            (0, dist, cos)
        }
        _ => first_hit(light, o, d)?,
    };
    Some(EmitterHit {
        from: p,
        triangle,
        dist: dist as f32,
        cos: cos as f32,
    })
}

/// ∫ pdf(ω) dω over the sphere of directions (Monte Carlo with uniform directions) is the
/// chance that a sample is not empty: 1 where every sample finds the light, the front-facing
/// share of the area where area sampling (or a choice of parts by area) also picks back faces
/// (of a box, of a sphere's tessellation) — for every light kind and method.
#[test]
fn densities_integrate_to_the_chance_of_a_sample() {
    for (name, light, p) in lights_to_check() {
        for method in LightSampling::ALL {
            let mut u = Uniforms::new(7);
            let n = 1_000_000;
            let mut sum = 0.0f64;
            for _ in 0..n {
                let z = 1.0 - 2.0 * u.next() as f64;
                let phi = 2.0 * PI * u.next() as f64;
                let r = (1.0 - z * z).max(0.0).sqrt();
                let d = DVec3::new(r * phi.cos(), z, r * phi.sin());
                if let Some(hit) = hit_of(&light, p, d) {
                    sum += light.pdf_of_point(method, &hit) as f64;
                }
            }
            let integral = sum * 4.0 * PI / n as f64;
            let found = (0..n)
                .filter(|_| light.sample(method, p, Vec3::Y, u.three(), 1e6).pdf > 0.0)
                .count() as f64
                / n as f64;
            eprintln!("{name}, {method}: ∫ pdf = {integral:.4}, non-empty samples {found:.4}");
            assert!(
                (integral - found).abs() < 0.02,
                "{name}, {method}: ∫ pdf = {integral}, non-empty samples {found}"
            );
            if method == LightSampling::SolidAngle && name != "two boxes" {
                assert_eq!(found, 1.0, "{name}");
            }
        }
    }
}

/// The density a sample carries is the one `pdf_of_point` gives where its ray meets the
/// light; and a sphere's cone samples reach their point before any of the lamp's triangles.
#[test]
fn sampled_densities_are_the_densities_of_their_points() {
    for (name, light, p) in lights_to_check() {
        for method in LightSampling::ALL {
            let mut u = Uniforms::new(11);
            let mut checked = 0;
            for _ in 0..20_000 {
                let s = light.sample(method, p, Vec3::Y, u.three(), 1e6);
                if s.pdf == 0.0 {
                    continue;
                }
                let d = s.l.as_dvec3().normalize();
                let Some(hit) = hit_of(&light, p, d) else {
                    // Only the true sphere's rim outside the tessellation is missed.
                    assert_eq!(name, "sphere", "{method}: {s:?} meets nothing");
                    continue;
                };
                // Shadow rays stop at the sample: nothing of the lamp in front of it.
                assert!(
                    hit.dist >= s.dist * (1.0 - 1e-4),
                    "{name}, {method}: the lamp at {} before the sample at {}",
                    hit.dist,
                    s.dist
                );
                let pdf = light.pdf_of_point(method, &hit);
                assert!(
                    (pdf / s.pdf - 1.0).abs() < 2e-3,
                    "{name}, {method}: sampled {} vs {pdf}",
                    s.pdf
                );
                checked += 1;
            }
            assert!(checked > 5_000, "{name}, {method}: {checked}");
        }
    }
}

/// Degenerate and extreme places stay finite: on the light's plane, inside the sphere, a
/// light far away (solid angles below what the formulas take), at coordinates of 1e6.
#[test]
fn grazing_and_far_away_samples_stay_finite() {
    let rect = Light::quad(
        Vec3::new(-0.5, 1.0, -0.3),
        Vec3::X,
        Vec3::Z * 0.8,
        Vec3::ONE,
        true,
    );
    let sphere = load(
        "[[objects]]\ntype = \"sphere\"\ncenter = [0.0, 1.0, 0.0]\nradius = 0.4\nmaterial = \"lamp\"\nrings = 8\n",
    );
    let mut u = Uniforms::new(3);
    let points = [
        Vec3::new(2.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0 + 1e-7, 0.0),
        Vec3::new(1e6, -1e6, 3e5),
        Vec3::new(0.0, 1.1, 0.0),
        Vec3::new(0.0, 1.4, 0.0),
    ];
    for light in [&rect, &sphere.lights[0]] {
        for p in points {
            for method in LightSampling::ALL {
                for _ in 0..2000 {
                    let s = light.sample(method, p, Vec3::Y, u.three(), 1e6);
                    assert!(
                        s.l.is_finite()
                            && s.cl.is_finite()
                            && s.pdf.is_finite()
                            && s.dist.is_finite(),
                        "{p}, {method}: {s:?}"
                    );
                    assert!(s.cl.min_element() >= 0.0 && s.pdf >= 0.0, "{s:?}");
                }
            }
        }
    }
}

#[test]
fn the_method_is_a_render_setting() {
    let s = load("");
    assert_eq!(s.settings.light_sampling, LightSampling::SolidAngle);
    let text = LAMP.replace("size = [4, 4]", "size = [4, 4]\nlight_sampling = \"area\"");
    let s = scene::load_str(Path::new("l.toml"), &text).unwrap();
    assert_eq!(s.settings.light_sampling, LightSampling::Area);
    let text = LAMP.replace("size = [4, 4]", "size = [4, 4]\nlight_sampling = \"cone\"");
    let e = scene::load_str(Path::new("l.toml"), &text).unwrap_err();
    let message = e.to_string();
    assert!(
        message.contains("l.toml:4:")
            && message.contains("`cone`")
            && message.contains("`solid-angle`"),
        "{message}"
    );
}

/// Solid-angle sampling of a parallelogram or triangle pays only where the light is large
/// seen from the point (its longest extent above the distance to its plane): a small quad far
/// away is sampled by area (its samples carry the area density `d² / (cos A)`), a large one
/// near by solid angle (`1 / Ω` for every sample), a triangle likewise; either way the mean
/// irradiance is the closed form's, within 0.3 %.
#[test]
fn the_size_rule_picks_area_far_and_solid_angle_near_without_bias() {
    let small = Light::quad(
        Vec3::new(-0.05, 2.0, -0.04),
        Vec3::new(0.1, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 0.08),
        Vec3::ONE,
        false,
    );
    let large = Light::quad(
        Vec3::new(-1.0, 0.3, -0.75),
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 1.5),
        Vec3::ONE,
        false,
    );
    let skew = Light::quad(
        Vec3::new(-1.0, 0.3, -0.75),
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.6, 0.0, 1.5),
        Vec3::ONE,
        false,
    );
    let tri_scene = load(
        "[[objects]]\ntype = \"quad\"\ncorner = [0.0, 1.0, 0.0]\nedge_u = [1.0, 0.0, 0.0]\nedge_v = [0.0, 0.0, 0.7]\nmaterial = \"lamp\"\n",
    );
    let triangle = single_triangle_light(&tri_scene, 0);
    let verts = |light: &Light| -> Vec<DVec3> {
        match light {
            Light::Quad {
                corner,
                edge_u,
                edge_v,
                ..
            } => [
                *corner,
                *corner + *edge_u,
                *corner + *edge_u + *edge_v,
                *corner + *edge_v,
            ]
            .map(|v| v.as_dvec3())
            .to_vec(),
            Light::Mesh { tris, .. } => {
                let t = tris[0];
                [t.v0, t.v0 + t.e1, t.v0 + t.e2]
                    .map(|v| v.as_dvec3())
                    .to_vec()
            }
            _ => unreachable!(),
        }
    };
    // (light, point, sampled by solid angle there)
    let cases = [
        (&small, Vec3::new(0.3, 0.0, -0.2), false),
        (&small, Vec3::new(0.0, 1.95, 0.0), true),
        (&large, Vec3::new(0.2, 0.0, 0.1), true),
        (&large, Vec3::new(0.2, -3.0, 0.1), false),
        // Grazing, far to the side but near the plane: Cycles' rule says solid angle.
        (&large, Vec3::new(6.0, 0.25, 0.0), true),
        (&skew, Vec3::new(0.2, 0.0, 0.1), true),
        (&skew, Vec3::new(0.2, -5.0, 0.1), false),
        (&triangle, Vec3::new(0.3, 0.0, 0.1), true),
        (&triangle, Vec3::new(0.3, -2.0, 0.1), false),
    ];
    for (light, p, solid) in cases {
        let want = polygon_irradiance(p.as_dvec3(), DVec3::Y, &verts(light));
        let (mean, _) = estimate(light, LightSampling::SolidAngle, p, Vec3::Y, 400_000);
        assert!(
            (mean / want - 1.0).abs() < 3e-3,
            "{p}: {mean} vs {want} (solid angle {solid})"
        );
        // Which method sampled: solid angle's density is the same for every sample.
        let mut u = Uniforms::new(5);
        let pdfs: Vec<f32> = (0..64)
            .map(|_| {
                light
                    .sample(LightSampling::SolidAngle, p, Vec3::Y, u.three(), 1e6)
                    .pdf
            })
            .filter(|&pdf| pdf > 0.0)
            .collect();
        let constant = pdfs.iter().all(|&pdf| pdf == pdfs[0]);
        assert_eq!(constant, solid, "{p}: densities {:?}", &pdfs[..4]);
    }
}

/// The density a bounce's hit gets from `pdf_of_point` is the sampler's at every height
/// across the size rule's boundary (where the method switches), for a quad light, a quad
/// mesh and a triangle: multiple importance sampling weighs the same density on both sides.
#[test]
fn hit_densities_follow_the_size_rule_across_its_boundary() {
    let quad = Light::quad(
        Vec3::new(-0.5, 1.0, -0.4),
        Vec3::X,
        Vec3::Z * 0.8,
        Vec3::ONE,
        false,
    );
    let mesh = load(
        "[[objects]]\ntype = \"quad\"\ncorner = [-0.5, 1.0, -0.4]\nedge_u = [1.0, 0.0, 0.0]\nedge_v = [0.0, 0.0, 0.8]\nmaterial = \"lamp\"\n",
    );
    let Light::Mesh { parts, .. } = &mesh.lights[0] else {
        panic!()
    };
    assert!(matches!(parts[0].shape, PartShape::Parallelogram { .. }));
    let triangle = single_triangle_light(&mesh, 0);
    // The diagonal is √1.64 ≈ 1.28, the triangle's longest edge the same.
    for light in [&quad, &mesh.lights[0], &triangle] {
        let mut u = Uniforms::new(9);
        for height in [0.2, 1.0, 1.25, 1.27, 1.29, 1.31, 1.5, 3.0] {
            let p = Vec3::new(0.1, 1.0 - height, 0.05);
            for _ in 0..2000 {
                let s = light.sample(LightSampling::SolidAngle, p, Vec3::Y, u.three(), 1e6);
                if s.pdf == 0.0 {
                    continue;
                }
                let hit = hit_of(light, p, s.l.as_dvec3().normalize()).expect("meets the light");
                let pdf = light.pdf_of_point(LightSampling::SolidAngle, &hit);
                assert!(
                    (pdf / s.pdf - 1.0).abs() < 2e-3,
                    "height {height}: sampled {} vs {pdf}",
                    s.pdf
                );
            }
        }
    }
}

/// Extremes stay finite and consistent: a speck far away, a huge light a hair away, grazing
/// points just off the plane, coordinates of 1e6; the density each sample carries is the one
/// its point gets.
#[test]
fn extreme_lights_sample_finite_consistent_densities() {
    let speck = Light::quad(
        Vec3::new(0.0, 1e4, 0.0),
        Vec3::X * 1e-3,
        Vec3::Z * 1e-3,
        Vec3::ONE,
        true,
    );
    let huge = Light::quad(
        Vec3::new(-1e4, 1e-3, -1e4),
        Vec3::X * 2e4,
        Vec3::Z * 2e4,
        Vec3::ONE,
        true,
    );
    let far = Light::quad(
        Vec3::new(1e6, 1e6, 1e6),
        Vec3::X * 3.0,
        Vec3::Z * 2.0,
        Vec3::ONE,
        true,
    );
    let points = [
        Vec3::ZERO,
        Vec3::new(0.0, -1e-6, 0.0),
        Vec3::new(3.0, 1e4 - 1e-6, 0.0),
        Vec3::new(1e6 + 1.0, 1e6 + 1e-3, 1e6 + 1.0),
        Vec3::new(1e6 + 10.0, 1e6 - 0.5, 1e6),
        Vec3::new(0.5, 1e-3 + 1e-7, 0.5),
    ];
    let mut u = Uniforms::new(13);
    for light in [&speck, &huge, &far] {
        for p in points {
            for _ in 0..500 {
                let s = light.sample(LightSampling::SolidAngle, p, Vec3::Y, u.three(), 1e6);
                assert!(
                    s.l.is_finite() && s.cl.is_finite() && s.pdf.is_finite() && s.dist.is_finite(),
                    "{p}: {s:?}"
                );
                assert!(s.cl.min_element() >= 0.0 && s.pdf >= 0.0, "{s:?}");
                if s.pdf == 0.0 || s.pdf == f32::MAX {
                    continue;
                }
                if let Some(hit) = hit_of(light, p, s.l.as_dvec3().normalize()) {
                    let pdf = light.pdf_of_point(LightSampling::SolidAngle, &hit);
                    assert!(
                        (pdf / s.pdf - 1.0).abs() < 1e-2,
                        "{p}: sampled {} vs {pdf}",
                        s.pdf
                    );
                }
            }
        }
    }
}
