//! Uniform sampling of the solid angle a triangle, a rectangle or a sphere subtends from a
//! point: Arvo's spherical triangles (1995), Ureña, Fajardo and King's spherical rectangles
//! (2013) and the cone of directions that see a sphere (pbrt). Each region is built for one
//! point, says how large it is (its density is one over that) and maps two uniform numbers
//! to a direction of it, exactly uniformly.
//!
//! The formulas run in `f64`: they subtract angles near π from sums near π or 2π, so a small
//! solid angle keeps about `1e-16 / Ω` of relative precision there (in `f32`, `1e-7 / Ω`).
//! Regions below [`MIN_SOLID_ANGLE`] are not built; the callers sample those by area, which is
//! as good there (a small region's area density hardly varies over it).

use glam::DVec3;
use std::f64::consts::PI;

/// The smallest solid angle (steradians) sampled by the spherical formulas: their relative
/// precision is still about `1e-10` here, and below it the light is a speck whose area
/// sampling is uniform in solid angle to within the speck's angular size.
pub const MIN_SOLID_ANGLE: f64 = 1e-6;

/// The solid angle the triangle `v` subtends from `p` (Van Oosterom & Strackee 1983:
/// `tan(Ω/2) = |a·(b×c)| / (1 + a·b + b·c + c·a)` for the unit directions a, b, c), accurate
/// for small and large triangles alike; 0 for a degenerate one or from its plane.
pub fn triangle_solid_angle(p: DVec3, v: [DVec3; 3]) -> f64 {
    let [a, b, c] = v.map(|q| (q - p).normalize_or_zero());
    let num = a.dot(b.cross(c)).abs();
    let den = 1.0 + a.dot(b) + b.dot(c) + c.dot(a);
    2.0 * num.atan2(den)
}

/// The spherical triangle a triangle subtends from a point (Arvo 1995).
#[derive(Copy, Clone, Debug)]
pub struct SphericalTriangle {
    /// Unit directions to the three vertices.
    a: DVec3,
    b: DVec3,
    c: DVec3,
    /// The interior angle at `a`.
    alpha: f64,
    /// The solid angle (the spherical excess α + β + γ − π).
    area: f64,
}

/// The angle between unit vectors, accurate near 0 and π (unlike `acos` of their dot).
fn angle_between(v1: DVec3, v2: DVec3) -> f64 {
    if v1.dot(v2) < 0.0 {
        PI - 2.0 * ((v1 + v2).length() / 2.0).min(1.0).asin()
    } else {
        2.0 * ((v2 - v1).length() / 2.0).min(1.0).asin()
    }
}

/// `v` without its component along the unit vector `w`, normalized.
fn orthogonal_part(v: DVec3, w: DVec3) -> DVec3 {
    (v - w * v.dot(w)).normalize_or_zero()
}

impl SphericalTriangle {
    /// The spherical triangle of the triangle `v` seen from `p`, if its solid angle is at
    /// least [`MIN_SOLID_ANGLE`] (so not from the triangle's plane, nor for a degenerate one).
    pub fn new(p: DVec3, v: [DVec3; 3]) -> Option<SphericalTriangle> {
        let [a, b, c] = v.map(|q| (q - p).normalize_or_zero());
        // The great circles through each pair of vertices, by their normals.
        let n_ab = a.cross(b).normalize_or_zero();
        let n_bc = b.cross(c).normalize_or_zero();
        let n_ca = c.cross(a).normalize_or_zero();
        if [a, b, c, n_ab, n_bc, n_ca].contains(&DVec3::ZERO) {
            return None;
        }
        let alpha = angle_between(n_ab, -n_ca);
        let beta = angle_between(n_bc, -n_ab);
        let gamma = angle_between(n_ca, -n_bc);
        let area = alpha + beta + gamma - PI;
        (area.is_finite() && area >= MIN_SOLID_ANGLE).then_some(SphericalTriangle {
            a,
            b,
            c,
            alpha,
            area,
        })
    }

    /// The solid angle, in steradians.
    pub fn solid_angle(&self) -> f64 {
        self.area
    }

    /// The unit direction of `u` (two uniform numbers): uniform over the triangle's solid angle.
    pub fn sample(&self, u: [f64; 2]) -> DVec3 {
        let (a, b, c) = (self.a, self.b, self.c);
        // The sub-triangle a, b, c′ of area u₀·A: c′ on the arc from a to c.
        let area_u = u[0] * self.area;
        let (sin_alpha, cos_alpha) = self.alpha.sin_cos();
        // Arvo's s, t: sine and cosine of Â − α (computed directly, not as π + Â − α, which
        // would lose Â's digits); u′ = t − cos α, v′ = s + sin α · cos c; q = cos of the arc
        // from a to c′.
        let (s, t) = (area_u - self.alpha).sin_cos();
        let cos_c = a.dot(b);
        let u_ = t - cos_alpha;
        let v_ = s + sin_alpha * cos_c;
        let q = ((v_ * t - u_ * s) * cos_alpha - v_) / ((v_ * s + u_ * t) * sin_alpha);
        let q = if q.is_nan() { 1.0 } else { q.clamp(-1.0, 1.0) };
        let c_prime = a * q + orthogonal_part(c, a) * (1.0 - q * q).max(0.0).sqrt();
        // Then uniform along the arc from b to c′ by the cosine.
        let z = 1.0 - u[1] * (1.0 - c_prime.dot(b));
        let z = z.clamp(-1.0, 1.0);
        (b * z + orthogonal_part(c_prime, b) * (1.0 - z * z).max(0.0).sqrt()).normalize_or_zero()
    }
}

/// The spherical rectangle a rectangle subtends from a point (Ureña, Fajardo & King 2013),
/// in the rectangle's frame: `x`, `y` along its edges, `z` away from the point.
#[derive(Copy, Clone, Debug)]
pub struct SphericalRectangle {
    o: DVec3,
    x: DVec3,
    y: DVec3,
    z: DVec3,
    z0: f64,
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    b0: f64,
    b1: f64,
    k: f64,
    area: f64,
}

impl SphericalRectangle {
    /// The spherical rectangle of `corner + s·ex + t·ey` (`ex ⊥ ey`, s, t in [0, 1]) seen from
    /// `o`, from either side, if its solid angle is at least [`MIN_SOLID_ANGLE`].
    pub fn new(o: DVec3, corner: DVec3, ex: DVec3, ey: DVec3) -> Option<SphericalRectangle> {
        let (exl, eyl) = (ex.length(), ey.length());
        let (x, y) = (ex / exl, ey / eyl);
        let mut z = x.cross(y);
        let d = corner - o;
        let mut z0 = d.dot(z);
        // The frame's z points from o towards the rectangle's plane (z0 < 0 in it).
        if z0 > 0.0 {
            z = -z;
            z0 = -z0;
        }
        let (x0, y0) = (d.dot(x), d.dot(y));
        let (x1, y1) = (x0 + exl, y0 + eyl);
        // The planes through o and each edge have the normals n0 = (0, z0, −y0) / r0,
        // n1 = (−z0, 0, x1) / r1, n2 = (0, −z0, y1) / r2, n3 = (z0, 0, −x0) / r3; the interior
        // angles are acos(−nᵢ·nⱼ) of neighbours, whose dots reduce to one product each.
        let r0 = (z0 * z0 + y0 * y0).sqrt();
        let r1 = (z0 * z0 + x1 * x1).sqrt();
        let r2 = (z0 * z0 + y1 * y1).sqrt();
        let r3 = (z0 * z0 + x0 * x0).sqrt();
        if z0 == 0.0 || !(r0 > 0.0 && r1 > 0.0 && r2 > 0.0 && r3 > 0.0) {
            return None;
        }
        let angle = |c: f64| c.clamp(-1.0, 1.0).acos();
        let g0 = angle(x1 * y0 / (r0 * r1));
        let g1 = angle(-x1 * y1 / (r1 * r2));
        let g2 = angle(x0 * y1 / (r2 * r3));
        let g3 = angle(-x0 * y0 / (r3 * r0));
        let (b0, b1) = (-y0 / r0, y1 / r2);
        let k = 2.0 * PI - g2 - g3;
        let area = g0 + g1 - k;
        let ok = area.is_finite() && area >= MIN_SOLID_ANGLE && x.is_finite() && y.is_finite();
        ok.then_some(SphericalRectangle {
            o,
            x,
            y,
            z,
            z0,
            x0,
            x1,
            y0,
            y1,
            b0,
            b1,
            k,
            area,
        })
    }

    /// The solid angle, in steradians.
    pub fn solid_angle(&self) -> f64 {
        self.area
    }

    /// The point of the rectangle in the direction of `u`: directions uniform over its solid
    /// angle.
    pub fn sample(&self, u: [f64; 2]) -> DVec3 {
        // The x of the sampled direction's plane through o: the sub-rectangle left of it
        // has solid angle u₀·S.
        let au = u[0] * self.area + self.k;
        let (sin_au, cos_au) = au.sin_cos();
        let fu = (cos_au * self.b0 - self.b1) / sin_au;
        let cu = (1.0 / (fu * fu + self.b0 * self.b0).sqrt()).copysign(fu);
        let cu = cu.clamp(-1.0, 1.0);
        let xu = -(cu * self.z0) / (1.0 - cu * cu).max(0.0).sqrt();
        let xu = if xu.is_nan() { self.x1 } else { xu }.clamp(self.x0, self.x1);
        // Then y uniform in the sine of the elevation along that plane.
        let d = (xu * xu + self.z0 * self.z0).sqrt();
        let h0 = self.y0 / (d * d + self.y0 * self.y0).sqrt();
        let h1 = self.y1 / (d * d + self.y1 * self.y1).sqrt();
        let hv = h0 + u[1] * (h1 - h0);
        let hv2 = hv * hv;
        let yv = if hv2 < 1.0 - 1e-12 {
            (hv * d / (1.0 - hv2).sqrt()).clamp(self.y0, self.y1)
        } else {
            self.y1
        };
        self.o + self.x * xu + self.y * yv + self.z * self.z0
    }
}

/// The cone of directions from a point outside a sphere that meet it.
#[derive(Copy, Clone, Debug)]
pub struct SphereCone {
    /// Unit axis, towards the centre.
    axis: DVec3,
    /// Distance to the centre.
    dist: f64,
    radius: f64,
    /// `1 − cos θ_max`, accurate for small cones.
    one_minus_cos: f64,
}

impl SphereCone {
    /// The cone from `p` of the sphere at `center` of radius `radius`, if `p` is outside it
    /// and the cone's solid angle is at least [`MIN_SOLID_ANGLE`].
    pub fn new(p: DVec3, center: DVec3, radius: f64) -> Option<SphereCone> {
        let d = center - p;
        let dist = d.length();
        if !(dist > radius && radius > 0.0 && dist.is_finite()) {
            return None;
        }
        let sin2 = (radius / dist) * (radius / dist);
        // 1 − √(1 − s²) = s² / (1 + √(1 − s²)), without cancellation.
        let one_minus_cos = sin2 / (1.0 + (1.0 - sin2).max(0.0).sqrt());
        let cone = SphereCone {
            axis: d / dist,
            dist,
            radius,
            one_minus_cos,
        };
        (cone.solid_angle() >= MIN_SOLID_ANGLE).then_some(cone)
    }

    /// The solid angle, in steradians: `2π (1 − cos θ_max)`.
    pub fn solid_angle(&self) -> f64 {
        2.0 * PI * self.one_minus_cos
    }

    /// A unit direction of `u`, uniform over the cone, and the distance along it to the
    /// sphere's near side.
    pub fn sample(&self, u: [f64; 2]) -> (DVec3, f64) {
        // 1 − cos θ uniform in [0, 1 − cos θ_max].
        let w = u[0] * self.one_minus_cos;
        let cos = 1.0 - w;
        let sin = (w * (2.0 - w)).max(0.0).sqrt();
        let (sin_phi, cos_phi) = (2.0 * PI * u[1]).sin_cos();
        let (t, b) = self.axis.any_orthonormal_pair();
        let dir = (self.axis * cos + (t * cos_phi + b * sin_phi) * sin).normalize();
        // The near intersection: d cos θ − √(r² − d² sin² θ), the root's argument ≥ 0 inside
        // the cone (up to rounding at its edge).
        let perp = self.dist * sin;
        let root = ((self.radius - perp) * (self.radius + perp))
            .max(0.0)
            .sqrt();
        (dir, self.dist * cos - root)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic uniform numbers (a fixed-seed xorshift).
    fn uniforms(n: usize) -> Vec<[f64; 2]> {
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n).map(|_| [next(), next()]).collect()
    }

    use super::triangle_solid_angle as oosterom;

    #[test]
    fn triangle_solid_angle_matches_van_oosterom_from_near_and_far() {
        let v = [DVec3::ZERO, DVec3::X, DVec3::new(0.3, 1.0, 0.0)];
        for p in [
            DVec3::new(0.2, 0.2, 0.01),
            DVec3::new(0.2, 0.3, 1.0),
            DVec3::new(-3.0, 2.0, 0.5),
            DVec3::new(0.0, 0.0, 300.0),
        ] {
            let t = SphericalTriangle::new(p, v).unwrap();
            let want = oosterom(p, v);
            assert!(
                (t.solid_angle() - want).abs() <= 1e-9 * want,
                "{p}: {} vs {want}",
                t.solid_angle()
            );
        }
        // From the plane, or degenerate: none.
        assert!(SphericalTriangle::new(DVec3::new(5.0, 5.0, 0.0), v).is_none());
        let flat = [DVec3::ZERO, DVec3::X, DVec3::X * 2.0];
        assert!(SphericalTriangle::new(DVec3::Z, flat).is_none());
    }

    /// Sampled directions fall inside the region, and the fraction inside a sub-region is
    /// its share of the solid angle (uniformity): checked on the triangle split at its
    /// centroid into three, whose solid angles are each a third only by chance, so their
    /// shares are compared with their own solid angles.
    #[test]
    fn spherical_triangle_samples_are_uniform_in_solid_angle() {
        let v = [
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.2),
            DVec3::new(0.2, 1.5, 0.0),
        ];
        let p = DVec3::new(0.0, 0.4, 0.6);
        let t = SphericalTriangle::new(p, v).unwrap();
        let g = (v[0] + v[1] + v[2]) / 3.0;
        let parts = [[v[0], v[1], g], [v[1], v[2], g], [v[2], v[0], g]];
        let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
        let mut counts = [0usize; 3];
        let samples = uniforms(200_000);
        for u in &samples {
            let d = t.sample(*u);
            assert!((d.length() - 1.0).abs() < 1e-12);
            // The point on the plane, then which part holds it (barycentric signs).
            let s = n.dot(v[0] - p) / n.dot(d);
            assert!(s > 0.0);
            let q = p + d * s;
            let inside = |tri: &[DVec3; 3]| {
                (0..3).all(|i| {
                    let (a, b) = (tri[i], tri[(i + 1) % 3]);
                    n.dot((b - a).cross(q - a)) >= -1e-9
                })
            };
            let k = parts.iter().position(inside).expect("inside the triangle");
            counts[k] += 1;
        }
        for (part, count) in parts.iter().zip(counts) {
            let share = oosterom(p, *part) / t.solid_angle();
            let got = count as f64 / samples.len() as f64;
            // 4.5 standard deviations of a binomial share.
            let sd = (share * (1.0 - share) / samples.len() as f64).sqrt();
            assert!((got - share).abs() < 4.5 * sd, "{got} vs {share}");
        }
    }

    #[test]
    fn spherical_rectangle_is_uniform_and_matches_its_two_triangles() {
        let corner = DVec3::new(-0.5, 1.0, -0.3);
        let (ex, ey) = (DVec3::new(1.2, 0.0, 0.0), DVec3::new(0.0, 0.0, 0.7));
        let v = [corner, corner + ex, corner + ex + ey, corner + ey];
        for p in [DVec3::new(0.1, 0.0, 0.2), DVec3::new(0.3, 2.5, -1.0)] {
            let r = SphericalRectangle::new(p, corner, ex, ey).unwrap();
            let want = oosterom(p, [v[0], v[1], v[2]]) + oosterom(p, [v[0], v[2], v[3]]);
            assert!((r.solid_angle() - want).abs() < 1e-9 * want);
            // Uniformity: the share of samples in the left half is that half's solid angle.
            let half = [
                corner,
                corner + ex * 0.5,
                corner + ex * 0.5 + ey,
                corner + ey,
            ];
            let left =
                oosterom(p, [half[0], half[1], half[2]]) + oosterom(p, [half[0], half[2], half[3]]);
            let share = left / want;
            let samples = uniforms(100_000);
            let mut count = 0;
            for u in &samples {
                let q = r.sample(*u);
                assert!((q.y - 1.0).abs() < 1e-9, "{q}");
                assert!((-0.5 - 1e-9..=0.7 + 1e-9).contains(&q.x), "{q}");
                assert!((-0.3 - 1e-9..=0.4 + 1e-9).contains(&q.z), "{q}");
                count += usize::from(q.x < 0.1);
            }
            let got = count as f64 / samples.len() as f64;
            let sd = (share * (1.0 - share) / samples.len() as f64).sqrt();
            assert!((got - share).abs() < 4.5 * sd, "{got} vs {share}");
        }
        // From its plane: none.
        assert!(SphericalRectangle::new(DVec3::new(3.0, 1.0, 0.0), corner, ex, ey).is_none());
    }

    #[test]
    fn sphere_cone_samples_hit_the_sphere_uniformly() {
        let (c, r) = (DVec3::new(0.0, 3.0, 0.0), 0.5);
        let p = DVec3::ZERO;
        let cone = SphereCone::new(p, c, r).unwrap();
        let cos_max = (1.0f64 - 0.25 / 9.0).sqrt();
        assert!((cone.solid_angle() - 2.0 * PI * (1.0 - cos_max)).abs() < 1e-12);
        let samples = uniforms(50_000);
        let mut within_half = 0;
        // The cone of half the solid angle: 1 − cos θ_h = (1 − cos θ_max) / 2.
        let cos_half = 1.0 - (1.0 - cos_max) / 2.0;
        for u in &samples {
            let (d, t) = cone.sample(*u);
            let q = p + d * t;
            assert!(((q - c).length() - r).abs() < 1e-9, "{q}");
            // The near side: the sphere's normal there faces p.
            assert!((q - c).dot(p - q) >= -1e-9);
            within_half += usize::from(d.dot(cone.axis) > cos_half);
        }
        let got = within_half as f64 / samples.len() as f64;
        assert!((got - 0.5).abs() < 4.5 * (0.25 / samples.len() as f64).sqrt());
        // Inside, or a speck: none.
        assert!(SphereCone::new(c + DVec3::X * 0.1, c, r).is_none());
        assert!(SphereCone::new(p, DVec3::Y * 1e6, 1e-3).is_none());
    }
}
