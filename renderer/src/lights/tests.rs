use super::*;

#[test]
fn point_light_falls_off_with_distance_squared() {
    let l = Light::Point {
        position: Vec3::new(0.0, 2.0, 0.0),
        intensity: Vec3::splat(8.0),
    };
    let s = l.sample(LightSampling::Area, Vec3::ZERO, Vec3::Y, [0.5; 3], 100.0);
    assert_eq!(s.l, Vec3::Y);
    assert_eq!(s.cl, Vec3::splat(2.0));
    assert_eq!(s.dist, 2.0);
}

#[test]
fn small_quad_light_matches_the_disk_form_factor() {
    // Irradiance from a Lambertian emitter of radiance Le seen as a small square straight
    // above at height h: E ≈ Le · π · F with F = R²/(1+R²) → Le · A / h² for small A.
    let (corner, edge_u, edge_v) = (
        Vec3::new(-0.005, 1.0, -0.005),
        Vec3::new(0.0, 0.0, 0.01),
        Vec3::new(0.01, 0.0, 0.0),
    );
    let l = Light::Quad {
        corner,
        edge_u,
        edge_v,
        normal: -Vec3::Y,
        area: 1e-4,
        radiance: Vec3::ONE,
        two_sided: false,
        shape: QuadShape::new(corner, edge_u, edge_v),
    };
    let s = l.sample(
        LightSampling::Area,
        Vec3::ZERO,
        Vec3::Y,
        [0.5, 0.5, 0.0],
        10.0,
    );
    assert!((s.cl.x - 1e-4).abs() < 1e-8, "{}", s.cl);
    // Area sampling's density in solid angle, d² / (cos · A), and Cl = Le / pdf.
    assert!((s.pdf - 1e4).abs() < 1e-2, "{}", s.pdf);
    let hit = EmitterHit {
        from: Vec3::ZERO,
        triangle: 0,
        dist: 1.0,
        cos: 1.0,
    };
    assert_eq!(l.pdf_of_point(LightSampling::Area, &hit), s.pdf);
    // From above the quad sees its back: nothing.
    assert_eq!(
        l.sample(
            LightSampling::Area,
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::Y,
            [0.5; 3],
            10.0
        )
        .cl,
        Vec3::ZERO
    );
}
