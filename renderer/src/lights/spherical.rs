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
///
/// As for [`SphericalRectangle`], the interior angles enter as `e^{iα}` (the dot and the
/// cross product's length of the great circles' normals, accurate near 0 and π, where `acos`
/// of the dot is not); the excess `α + β + γ − π` is the argument of their product.
#[derive(Copy, Clone, Debug)]
pub struct SphericalTriangle {
    /// Unit directions to the three vertices.
    a: DVec3,
    b: DVec3,
    c: DVec3,
    /// Cosine and sine of the interior angle α at `a`.
    cos_alpha: f64,
    sin_alpha: f64,
    /// The solid angle (the spherical excess α + β + γ − π).
    area: f64,
}

/// The cosine and sine of the angle between unit vectors.
fn angle_between(v1: DVec3, v2: DVec3) -> (f64, f64) {
    (v1.dot(v2), v1.cross(v2).length())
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
        // e^{iA/2} = −i · e^{iα/2} e^{iβ/2} e^{iγ/2} for A in [0, 2π]: its sine is ≥ 0.
        let half = complex_mul(
            complex_mul(half_angle(alpha), half_angle(beta)),
            half_angle(gamma),
        );
        let area = 2.0 * (-half.0).max(0.0).atan2(half.1);
        (area.is_finite() && area >= MIN_SOLID_ANGLE).then_some(SphericalTriangle {
            a,
            b,
            c,
            cos_alpha: alpha.0,
            sin_alpha: alpha.1,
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
        let (sin_alpha, cos_alpha) = (self.sin_alpha, self.cos_alpha);
        // Arvo's s, t: sine and cosine of Â − α (by rotating e^{iÂ} back by α, not as
        // π + Â − α, which would lose Â's digits); u′ = t − cos α, v′ = s + sin α · cos c;
        // q = cos of the arc from a to c′.
        let (sin_u, cos_u) = sin_cos(u[0] * self.area);
        let s = sin_u * cos_alpha - cos_u * sin_alpha;
        let t = cos_u * cos_alpha + sin_u * sin_alpha;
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

/// What a spherical rectangle needs of its rectangle alone, computed once per light (not per
/// shading point): the corner, the unit vectors along the edges and their normal, the edges'
/// lengths.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct RectangleFrame {
    /// Corner.
    pub corner: DVec3,
    /// Unit vector along the first edge.
    pub x: DVec3,
    /// Unit vector along the second edge.
    pub y: DVec3,
    /// `x × y` normalized (the frame's z up to its sign, which each point chooses).
    pub z: DVec3,
    /// Length of the first edge.
    pub len_x: f64,
    /// Length of the second edge.
    pub len_y: f64,
}

impl RectangleFrame {
    /// The frame of `corner + s·ex + t·ey` (s, t in [0, 1]); `ex ⊥ ey` for a rectangle (a
    /// skew parallelogram keeps its edges' lengths and directions here, for its other uses).
    pub fn new(corner: DVec3, ex: DVec3, ey: DVec3) -> RectangleFrame {
        let (len_x, len_y) = (ex.length(), ey.length());
        let (x, y) = (ex / len_x, ey / len_y);
        RectangleFrame {
            corner,
            x,
            y,
            z: x.cross(y).normalize_or_zero(),
            len_x,
            len_y,
        }
    }
}

/// The spherical rectangle a rectangle subtends from a point (Ureña, Fajardo & King 2013),
/// in the rectangle's frame: `x`, `y` along its edges, `z` away from the point.
///
/// No inverse cosine: the four interior angles γᵢ enter only as `e^{iγᵢ}`, whose cosine
/// `−nᵢ·nⱼ` and sine `|nᵢ × nⱼ|` (of neighbouring edge planes' normals) are exact products of
/// the frame's coordinates; the solid angle `Σγᵢ − 2π` is then the argument of their product
/// (one `atan2`, of half-angles so that it lands in [0, 2π] unambiguously), and Ureña's
/// `k = 2π − γ₂ − γ₃` is kept as `e^{ik}` for the sampler's rotation.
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
    /// `cos k`, `sin k`.
    cos_k: f64,
    sin_k: f64,
    area: f64,
}

/// `(a + ib)(c + id)` of complex numbers as pairs.
fn complex_mul((a, b): (f64, f64), (c, d): (f64, f64)) -> (f64, f64) {
    (a * c - b * d, a * d + b * c)
}

/// A vector along the half-angle `e^{iγ/2}` of the angle γ in [0, π] with cosine `c` and sine
/// `s ≥ 0`: `(1 + c, s)` or, without cancellation for c < 0, the parallel `(s, 1 − c)`.
fn half_angle((c, s): (f64, f64)) -> (f64, f64) {
    if c >= 0.0 {
        (1.0 + c, s)
    } else {
        (s, 1.0 - c)
    }
}

impl SphericalRectangle {
    /// The spherical rectangle of `corner + s·ex + t·ey` (`ex ⊥ ey`, s, t in [0, 1]) seen from
    /// `o`, from either side, if its solid angle is at least [`MIN_SOLID_ANGLE`].
    pub fn new(o: DVec3, corner: DVec3, ex: DVec3, ey: DVec3) -> Option<SphericalRectangle> {
        SphericalRectangle::from_frame(o, &RectangleFrame::new(corner, ex, ey))
    }

    /// The spherical rectangle of the rectangle `frame` seen from `o`, from either side, if
    /// its solid angle is at least [`MIN_SOLID_ANGLE`].
    pub fn from_frame(o: DVec3, frame: &RectangleFrame) -> Option<SphericalRectangle> {
        let (x, y) = (frame.x, frame.y);
        let mut z = frame.z;
        let d = frame.corner - o;
        let mut z0 = d.dot(z);
        // The frame's z points from o towards the rectangle's plane (z0 < 0 in it).
        if z0 > 0.0 {
            z = -z;
            z0 = -z0;
        }
        let (x0, y0) = (d.dot(x), d.dot(y));
        let (x1, y1) = (x0 + frame.len_x, y0 + frame.len_y);
        // The planes through o and each edge have the normals n0 = (0, z0, −y0) / r0,
        // n1 = (−z0, 0, x1) / r1, n2 = (0, −z0, y1) / r2, n3 = (z0, 0, −x0) / r3; the interior
        // angle between neighbours has the cosine −nᵢ·nⱼ (one product each) and the sine
        // |nᵢ × nⱼ| = |z0| · (distance to their common vertex) / (rᵢ rⱼ).
        let zz = z0 * z0;
        let r0 = (zz + y0 * y0).sqrt();
        let r1 = (zz + x1 * x1).sqrt();
        let r2 = (zz + y1 * y1).sqrt();
        let r3 = (zz + x0 * x0).sqrt();
        if z0 == 0.0 || !(r0 > 0.0 && r1 > 0.0 && r2 > 0.0 && r3 > 0.0) {
            return None;
        }
        let az = z0.abs();
        let angle = |along: f64, across: f64, ri: f64, rj: f64| {
            let inv = 1.0 / (ri * rj);
            let vertex = (along * along + across * across + zz).sqrt();
            (along * across * inv, az * vertex * inv)
        };
        let g0 = angle(x1, y0, r0, r1);
        let g1 = angle(-x1, y1, r1, r2);
        let g2 = angle(x0, y1, r2, r3);
        let g3 = angle(-x0, y0, r3, r0);
        // e^{iS/2} = −Π e^{iγᵢ/2} for S = Σγᵢ − 2π in [0, 2π]: its sine is ≥ 0.
        let half = complex_mul(
            complex_mul(half_angle(g0), half_angle(g1)),
            complex_mul(half_angle(g2), half_angle(g3)),
        );
        let area = 2.0 * (-half.1).max(0.0).atan2(-half.0);
        // e^{ik} = conj(e^{iγ₂} e^{iγ₃}).
        let (cos_k, minus_sin_k) = complex_mul(g2, g3);
        let (b0, b1) = (-y0 / r0, y1 / r2);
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
            cos_k,
            sin_k: -minus_sin_k,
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
        // has solid angle u₀·S, at the angle au = k + u₀·S (its sine and cosine by rotating
        // e^{ik}).
        let (sin_t, cos_t) = sin_cos(u[0] * self.area);
        let cos_au = self.cos_k * cos_t - self.sin_k * sin_t;
        let sin_au = self.sin_k * cos_t + self.cos_k * sin_t;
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

/// π/2 in two parts: the first with 33 significant bits (so `q · PIO2_HI` is exact for the
/// small integers `q` of [`sin_cos`]), the second the rest (fdlibm's `pio2_1`, `pio2_1t`).
const PIO2_HI: f64 = 1.570_796_326_734_125_6;
const PIO2_LO: f64 = 6.077_100_506_506_192e-11;

/// `(sin θ, cos θ)` for the angles the samplers rotate by (|θ| up to a few π): reduced to
/// [−π/4, π/4] by quadrant, then Taylor series to r¹⁵ and r¹⁶, whose truncation error there
/// is below 5·10⁻¹⁷; in all within 4·10⁻¹⁶ of the correctly rounded values for |θ| ≤ 4π
/// (tested), and cheaper than libm's general `sin_cos`.
pub fn sin_cos(theta: f64) -> (f64, f64) {
    let q = (theta * std::f64::consts::FRAC_2_PI).round();
    let r = (theta - q * PIO2_HI) - q * PIO2_LO;
    let z = r * r;
    let s = r + r
        * z
        * (-1.0 / 6.0
            + z * (1.0 / 120.0
                + z * (-1.0 / 5040.0
                    + z * (1.0 / 362_880.0
                        + z * (-1.0 / 39_916_800.0
                            + z * (1.0 / 6_227_020_800.0 + z * (-1.0 / 1_307_674_368_000.0)))))));
    let c = 1.0 - 0.5 * z
        + z * z
            * (1.0 / 24.0
                + z * (-1.0 / 720.0
                    + z * (1.0 / 40_320.0
                        + z * (-1.0 / 3_628_800.0
                            + z * (1.0 / 479_001_600.0
                                + z * (-1.0 / 87_178_291_200.0
                                    + z * (1.0 / 20_922_789_888_000.0)))))));
    match (q as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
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
        let (sin_phi, cos_phi) = sin_cos(2.0 * PI * u[1]);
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

    /// The polynomial `sin_cos` against libm's over four turns, densely and at the quadrant
    /// boundaries its reduction switches at.
    #[test]
    fn sin_cos_is_within_4e_16_of_libm() {
        let mut worst: f64 = 0.0;
        let n = 1_000_000;
        let boundaries = (-16..=16).flat_map(|k| {
            let b = k as f64 * std::f64::consts::FRAC_PI_4;
            [b, b.next_up(), b.next_down()]
        });
        let dense = (0..=n).map(|i| -4.0 * PI + 8.0 * PI * i as f64 / n as f64);
        for theta in dense.chain(boundaries).chain([0.0, 1e-300, -1e-20, 1e-8]) {
            let (s, c) = sin_cos(theta);
            let err = (s - theta.sin()).abs().max((c - theta.cos()).abs());
            assert!(err <= 4e-16, "{theta}: ({s}, {c}) vs {:?}", theta.sin_cos());
            worst = worst.max(err);
        }
        eprintln!("sin_cos: largest error {worst:.2e}");
    }

    /// The solid angle without `acos` (the argument of the interior angles' product) agrees
    /// with Van Oosterom's formula for specks far away (relative 1e-8 at 1e-5 sr) and grazing
    /// views, with the sum of `atan(ab / (h √(a² + b² + h²)))` over the four corner rectangles
    /// for near hemispheres (2π minus 1e-5, where Van Oosterom's denominator cancels), and
    /// stays in [0, 2π].
    #[test]
    fn spherical_rectangle_solid_angle_holds_at_extremes() {
        let corner = DVec3::new(-0.5, 0.0, -0.4);
        let (ex, ey) = (DVec3::X, DVec3::Z * 0.8);
        let v = [corner, corner + ex, corner + ex + ey, corner + ey];
        let quad = |p: DVec3| {
            let (fx, fz, h) = (p.x - corner.x, p.z - corner.z, p.y.abs());
            if (0.0..=1.0).contains(&fx) && (0.0..=0.8).contains(&fz) && h < 1e-3 {
                // Straight above: the four rectangles with a corner below p.
                let part = |a: f64, b: f64| (a * b / (h * (a * a + b * b + h * h).sqrt())).atan();
                part(fx, fz) + part(1.0 - fx, fz) + part(fx, 0.8 - fz) + part(1.0 - fx, 0.8 - fz)
            } else {
                oosterom(p, [v[0], v[1], v[2]]) + oosterom(p, [v[0], v[2], v[3]])
            }
        };
        for (p, rel) in [
            (DVec3::new(0.0, 250.0, 0.0), 1e-8),
            (DVec3::new(30.0, -200.0, 90.0), 1e-8),
            (DVec3::new(0.0, 1e-6, 0.0), 1e-12),
            (DVec3::new(0.49, -1e-5, 0.39), 1e-12),
            (DVec3::new(3.0, 0.01, 0.0), 1e-9),
            (DVec3::new(0.2, 1e-4, 2.0), 1e-9),
            (DVec3::new(0.7, 0.3, 0.1), 1e-12),
        ] {
            let r = SphericalRectangle::new(p, corner, ex, ey).expect("large enough");
            let want = quad(p);
            let got = r.solid_angle();
            assert!(
                (got - want).abs() <= rel * want && (0.0..=2.0 * PI).contains(&got),
                "{p}: {got} vs {want}"
            );
            // And the spherical triangles of its halves (against Van Oosterom's, which holds
            // to 1e-10 near the hemisphere).
            let t = SphericalTriangle::new(p, [v[0], v[1], v[2]]).unwrap();
            let want = oosterom(p, [v[0], v[1], v[2]]);
            let rel = rel.max(1e-10);
            assert!(
                (t.solid_angle() - want).abs() <= rel * want,
                "{p}: {t:?} vs {want}"
            );
            for u in uniforms(1000) {
                let q = r.sample(u);
                assert!(q.is_finite() && q.y.abs() < 1e-9, "{p}: {q}");
                assert!(t.sample(u).is_finite());
            }
        }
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
