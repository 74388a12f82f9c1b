//! Lights as the shaders' light loop sees them: point, directional, quad area lights and
//! emissive meshes (MTL `Ke` or a scene material's `emission`), each sampled per shading point.
//!
//! A sample returns `Cl`, the irradiance it delivers at normal incidence (the light loop's
//! `Cl` field; a shader multiplies it by the cosine at the receiver): for a point light
//! `I / d²`; for an area light, `Le / pdf` with `pdf` the solid-angle density of the sampled
//! direction (the Monte Carlo estimate of its irradiance), zero from behind a one-sided
//! emitter.
//!
//! Area lights are sampled by one of two methods ([`LightSampling`], `[render]
//! light_sampling`):
//!
//! - **area**: a point uniform over the light's area; the density of its direction is
//!   `d² / (cos θ_light · A)`, so near or grazing lights give widely varying estimates;
//! - **solid-angle**: a direction uniform over the solid angle `Ω` the light subtends, where a
//!   closed form exists ([`spherical`]): spherical rectangles for rectangular quads, two
//!   spherical triangles for other parallelograms, a spherical triangle per emissive
//!   triangle, the visible cone for an emissive `sphere` object (the estimate is `Le · Ω`
//!   whatever the direction) — where the light is large seen from the point. A parallelogram
//!   or triangle is sampled by area from points where it is small ([`solid_angle_pays`]:
//!   Cycles' rule, its longest edge — for a parallelogram its longer diagonal — no longer
//!   than the point's distance to its plane), where area sampling's estimate varies over the
//!   light by at most about 4× (1.4× straight below) and costs a fraction of the spherical
//!   formulas; and so are lights too small for the formulas (below
//!   [`spherical::MIN_SOLID_ANGLE`]). Spheres keep their cone everywhere (it is cheap, and
//!   area sampling of the tessellation wastes its far side). The rule depends only on the
//!   point and the light, so [`Light::pdf_of_point`] applies the same one: the density of a
//!   point found by a bounce is the density of the method that would have sampled it there,
//!   as multiple importance sampling needs.
//!
//! A mesh light in solid-angle mode is a list of parts — its spheres, its pairs of triangles
//! that make a parallelogram (an OBJ quad: sampled as a quad light is, a rectangle by one
//! spherical rectangle) and its other triangles — and first chooses a part: with one part,
//! that one; with at most [`SOLID_ANGLE_CHOICE_MAX`] in proportion to each part's solid angle
//! from the shading point (so a box-shaped lamp is sampled uniformly over all it subtends,
//! never its back faces); with more by area (a solid angle for every part would cost as many
//! formulas per sample as the mesh has triangles).
//!
//! Spheres are rendered as their tessellation, whose vertices lie on the sphere: the cone of
//! the true sphere contains every direction that meets the tessellation, and a cone sample's
//! point on the true sphere is nearer than the tessellation's facet along its direction, so a
//! shadow ray towards it is never blocked by the lamp's own triangles. The estimate is the
//! true sphere's; the rendered tessellation delivers 0.05–0.08 % less at the default 64 rings
//! and 3–5 % less at 8 (the exact irradiance of its facets, in the test
//! `sphere_cone_agrees_with_area_sampling_of_the_tessellation`); with MIS, the directions
//! between the facets and the sphere are counted by light sampling's weight only, a bias
//! below that fraction.
//!
//! Each sample also carries the solid-angle density of its direction (the light loop's
//! `Lpdf`), which a path tracer needs to weigh light samples against the directions its BSDF
//! sampling finds the same light by (multiple importance sampling): `cos θ / π` for the
//! environment, `+∞` for point and directional lights (no sampled direction ever finds them).
//! [`Light::pdf_of_point`] gives the same density for a point a ray found on an emitter.

pub mod mesh;
pub mod spherical;
pub mod tree;

pub use mesh::{mesh_lights, SphereObject, EMITTER_BYTES};

use glam::{DVec3, Vec3};
use spherical::{RectangleFrame, SphereCone, SphericalRectangle, SphericalTriangle};

/// How area lights are sampled (see the module documentation).
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(try_from = "String")]
pub enum LightSampling {
    /// Points uniform over the light's area.
    Area,
    /// Directions uniform over the light's solid angle where a closed form exists.
    #[default]
    SolidAngle,
}

impl LightSampling {
    /// Every method.
    pub const ALL: [LightSampling; 2] = [LightSampling::Area, LightSampling::SolidAngle];

    /// The method's name in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            LightSampling::Area => "area",
            LightSampling::SolidAngle => "solid-angle",
        }
    }
}

impl std::fmt::Display for LightSampling {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for LightSampling {
    type Err = String;

    fn from_str(s: &str) -> Result<LightSampling, String> {
        LightSampling::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<String> = LightSampling::ALL
                    .iter()
                    .map(|m| format!("`{m}`"))
                    .collect();
                format!(
                    "unknown light sampling `{s}`; expected {}",
                    names.join(" or ")
                )
            })
    }
}

impl TryFrom<String> for LightSampling {
    type Error = String;

    fn try_from(s: String) -> Result<LightSampling, String> {
        s.parse()
    }
}

/// Mesh lights with at most this many parts choose a part by its solid angle from the
/// shading point in solid-angle mode; larger ones by area.
pub const SOLID_ANGLE_CHOICE_MAX: usize = 8;

/// An emissive triangle of a mesh light.
#[derive(Copy, Clone, Debug)]
pub struct EmitterTri {
    /// First vertex.
    pub v0: Vec3,
    /// Edge to the second vertex.
    pub e1: Vec3,
    /// Edge to the third vertex.
    pub e2: Vec3,
    /// Unit winding normal (the emitting side).
    pub normal: Vec3,
    /// Its index in the scene's triangles.
    pub triangle: u32,
}

/// What a part of a mesh light is.
#[derive(Copy, Clone, Debug, PartialEq)]
pub enum PartShape {
    /// One triangle, sampled as a spherical triangle.
    Triangle,
    /// Two triangles `(a, b, c)`, `(a, c, d)` that make the parallelogram `corner = a`,
    /// `edge_u = b − a`, `edge_v = d − a` (an OBJ quad, a `quad` object), sampled as a quad
    /// light is.
    Parallelogram {
        /// Corner.
        corner: Vec3,
        /// First edge.
        edge_u: Vec3,
        /// Second edge.
        edge_v: Vec3,
        /// Its [`QuadShape`]: an index into the mesh light's `quads`.
        quad: u32,
    },
    /// The tessellation of a sphere, sampled by its visible cone.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius.
        radius: f32,
    },
}

/// A part of a mesh light: a run of its triangles that solid-angle sampling treats as one
/// shape.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct EmitterPart {
    /// The shape.
    pub shape: PartShape,
    /// Its triangles: indices into the mesh light's `tris`.
    pub first: u32,
    /// One past its last triangle.
    pub end: u32,
}

/// A light.
#[derive(Clone, Debug)]
pub enum Light {
    /// A point light.
    Point {
        /// Position.
        position: Vec3,
        /// Intensity.
        intensity: Vec3,
    },
    /// A directional light.
    Directional {
        /// Unit direction towards the light (opposite to the travel direction).
        to_light: Vec3,
        /// Irradiance.
        irradiance: Vec3,
    },
    /// A uniform environment, sampled cosine-weighted about the shading normal; `Cl` is
    /// `π · Le / cos θ` so that `Cl · cos θ` is the irradiance estimate `π · Le`.
    Environment {
        /// Radiance.
        radiance: Vec3,
    },
    /// A parallelogram area light.
    Quad {
        /// Corner.
        corner: Vec3,
        /// First edge.
        edge_u: Vec3,
        /// Second edge.
        edge_v: Vec3,
        /// Unit normal (the emitting side).
        normal: Vec3,
        /// Area.
        area: f32,
        /// Radiance.
        radiance: Vec3,
        /// Emits on both sides.
        two_sided: bool,
        /// What its solid-angle sampling needs of it, computed once.
        shape: QuadShape,
    },
    /// The emissive triangles of one material.
    Mesh {
        /// The material they belong to.
        material: u32,
        /// The triangles (emitting towards their winding normal), in scene order.
        tris: Vec<EmitterTri>,
        /// Cumulative areas.
        cdf: Vec<f32>,
        /// Total area.
        area: f32,
        /// Radiance.
        radiance: Vec3,
        /// The triangles as loose triangles and spheres, in order.
        parts: Vec<EmitterPart>,
        /// The shapes of the parallelogram parts, in order.
        quads: Vec<QuadShape>,
    },
}

/// The size rule: solid-angle sampling pays for a light whose longest extent (squared,
/// `diameter2`) exceeds the distance `height` from the point to its plane (Cycles' rule for
/// triangles and rectangles). Beyond that height, area sampling's estimate `Le cos A / d²`
/// (∝ `1 / d³` on the light's plane) varies over the light by at most about 4× — the cubed
/// ratio of the farthest point's distance to the nearest's, worst at the boundary seen from
/// beside the light, 1.4× straight below — and costs far less; nearer, it varies without
/// bound (near an edge, at grazing angles), where the spherical formulas pay.
pub fn solid_angle_pays(diameter2: f64, height: f64) -> bool {
    diameter2 > height * height
}

/// What solid-angle sampling of a parallelogram needs of the light alone, built once with the
/// light (not per sample): its frame, whether it is a rectangle (one spherical rectangle,
/// else two spherical triangles) and its longer diagonal squared (for [`solid_angle_pays`]).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct QuadShape {
    /// The frame along its edges.
    pub frame: RectangleFrame,
    /// Its edges are perpendicular (to a millionth).
    pub rectangle: bool,
    /// Its longer diagonal, squared.
    pub diameter2: f64,
    /// Its area as area sampling weighs it: for a mesh light's part, the sum of its two
    /// triangles' areas (in `f32`, as they are summed elsewhere).
    pub area: f32,
}

impl QuadShape {
    /// The shape of `corner + s·edge_u + t·edge_v`.
    pub fn new(corner: Vec3, edge_u: Vec3, edge_v: Vec3) -> QuadShape {
        let (c, eu, ev) = (corner.as_dvec3(), edge_u.as_dvec3(), edge_v.as_dvec3());
        QuadShape {
            frame: RectangleFrame::new(c, eu, ev),
            rectangle: eu.dot(ev).abs() <= 1e-6 * eu.length() * ev.length(),
            diameter2: (eu + ev).length_squared().max((eu - ev).length_squared()),
            area: edge_u.cross(edge_v).length(),
        }
    }

    /// Solid-angle sampling pays from `p` ([`solid_angle_pays`]).
    fn large_from(&self, p: DVec3) -> bool {
        let f = &self.frame;
        solid_angle_pays(self.diameter2, f.z.dot(p - f.corner))
    }
}

/// A point a ray found on an emitter, as its light's density needs it.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct EmitterHit {
    /// The ray's origin.
    pub from: Vec3,
    /// The scene triangle it hit.
    pub triangle: u32,
    /// The distance to the hit.
    pub dist: f32,
    /// The cosine between the triangle's winding normal and the direction back to the
    /// origin (negative from behind).
    pub cos: f32,
}

/// One light sample as seen from a shading point.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction to the sampled point.
    pub l: Vec3,
    /// Irradiance at normal incidence (zero if the point sees the emitter's back).
    pub cl: Vec3,
    /// Distance to the sampled point.
    pub dist: f32,
    /// Solid-angle density of `l` (0 where `cl` is zero for want of a direction, `+∞` for
    /// lights no sampled direction can find).
    pub pdf: f32,
}

impl LightSample {
    /// No light: a light at the point itself or seen from behind.
    pub const NONE: LightSample = LightSample {
        l: Vec3::ZERO,
        cl: Vec3::ZERO,
        dist: 0.0,
        pdf: 0.0,
    };
}

impl Light {
    /// The solid-angle density with which [`Light::sample`] (by `method`) picks, from the
    /// ray's origin, the direction to the point `hit` found on this light (the density a ray
    /// that found the point by other means is weighed against). `+∞` for lights no ray can
    /// hit; for the environment, see [`Light::environment_pdf`]. From the side a one-sided
    /// emitter does not emit to, 0.
    pub fn pdf_of_point(&self, method: LightSampling, hit: &EmitterHit) -> f32 {
        match self {
            Light::Point { .. } | Light::Directional { .. } => f32::INFINITY,
            Light::Environment { .. } => 0.0,
            Light::Quad {
                area,
                two_sided,
                shape,
                ..
            } => {
                let cos = if *two_sided { hit.cos.abs() } else { hit.cos };
                if cos <= 0.0 {
                    return 0.0;
                }
                match method {
                    LightSampling::Area => area_pdf(hit.dist, cos, *area),
                    LightSampling::SolidAngle => {
                        match QuadRegion::new(hit.from.as_dvec3(), shape) {
                            Some(region) => (1.0 / region.solid_angle()) as f32,
                            None => area_pdf(hit.dist, cos, *area),
                        }
                    }
                }
            }
            Light::Mesh {
                tris,
                area,
                parts,
                quads,
                ..
            } => {
                if hit.cos <= 0.0 {
                    return 0.0;
                }
                match method {
                    LightSampling::Area => area_pdf(hit.dist, hit.cos, *area),
                    LightSampling::SolidAngle => {
                        let Ok(j) = tris.binary_search_by_key(&hit.triangle, |t| t.triangle) else {
                            return 0.0;
                        };
                        let k = parts.partition_point(|part| part.end as usize <= j);
                        let p = hit.from.as_dvec3();
                        let chance = self.part_chance(p, k);
                        if !tris[j].faces(p) && !matches!(parts[k].shape, PartShape::Sphere { .. })
                        {
                            // Never sampled from there (see `EmitterTri::faces`).
                            return 0.0;
                        }
                        let within = match parts[k].shape {
                            PartShape::Triangle => match spherical_triangle(p, &tris[j]) {
                                Some(region) => 1.0 / region.solid_angle(),
                                None => area_pdf(hit.dist, hit.cos, tris[j].area()) as f64,
                            },
                            PartShape::Sphere { center, radius } => {
                                match SphereCone::new(p, center.as_dvec3(), radius as f64) {
                                    Some(cone) => 1.0 / cone.solid_angle(),
                                    None => area_pdf(hit.dist, hit.cos, self.part_area(k)) as f64,
                                }
                            }
                            PartShape::Parallelogram { quad, .. } => {
                                match QuadRegion::new(p, &quads[quad as usize]) {
                                    Some(region) => 1.0 / region.solid_angle(),
                                    None => area_pdf(hit.dist, hit.cos, self.part_area(k)) as f64,
                                }
                            }
                        };
                        finite_f32(chance * within)
                    }
                }
            }
        }
    }

    /// The density with which the environment light samples direction `dir` from a point
    /// with normal `n`: `cos θ / π` (0 below the horizon).
    pub fn environment_pdf(n: Vec3, dir: Vec3) -> f32 {
        let n = n.normalize_or_zero();
        let cos = n.dot(dir);
        if cos > 1e-6 {
            cos / std::f32::consts::PI
        } else {
            0.0
        }
    }

    /// A directional light whose light travels along the unit vector `direction`.
    pub fn directional(direction: Vec3, irradiance: Vec3) -> Light {
        Light::Directional {
            to_light: -direction,
            irradiance,
        }
    }

    /// The parallelogram `corner + s·edge_u + t·edge_v` (of non-zero area), emitting
    /// `radiance` towards `cross(edge_u, edge_v)`, or both ways if `two_sided`.
    pub fn quad(
        corner: Vec3,
        edge_u: Vec3,
        edge_v: Vec3,
        radiance: Vec3,
        two_sided: bool,
    ) -> Light {
        let n = edge_u.cross(edge_v);
        Light::Quad {
            corner,
            edge_u,
            edge_v,
            normal: n.normalize(),
            area: n.length(),
            radiance,
            two_sided,
            shape: QuadShape::new(corner, edge_u, edge_v),
        }
    }

    /// Samples the light by `method` from `p` (shading normal `n`) with three uniform
    /// numbers. `far` is a distance beyond the whole scene (for directional and environment
    /// lights).
    pub fn sample(
        &self,
        method: LightSampling,
        p: Vec3,
        n: Vec3,
        u: [f32; 3],
        far: f32,
    ) -> LightSample {
        let towards = |q: Vec3| unit_towards(p, q);
        match self {
            Light::Point {
                position,
                intensity,
            } => {
                let (l, dist) = towards(*position);
                let cl = if dist > 0.0 {
                    *intensity / (dist * dist)
                } else {
                    Vec3::ZERO
                };
                LightSample {
                    l,
                    cl,
                    dist,
                    pdf: f32::INFINITY,
                }
            }
            Light::Directional {
                to_light,
                irradiance,
            } => LightSample {
                l: *to_light,
                cl: *irradiance,
                dist: far,
                pdf: f32::INFINITY,
            },
            Light::Environment { radiance } => {
                let n = n.normalize_or_zero();
                if n == Vec3::ZERO || !n.is_finite() {
                    return LightSample {
                        dist: far,
                        ..LightSample::NONE
                    };
                }
                // Cosine-weighted direction (Malley's method) in the frame of n.
                let (t, b) = n.any_orthonormal_pair();
                let r = u[0].sqrt();
                let phi = 2.0 * std::f32::consts::PI * u[1];
                let (x, y) = (r * phi.cos(), r * phi.sin());
                let z = (1.0 - u[0]).max(0.0).sqrt();
                let l = (t * x + b * y + n * z).normalize();
                let cos = n.dot(l);
                let (cl, pdf) = if cos > 1e-6 {
                    (
                        *radiance * (std::f32::consts::PI / cos),
                        cos / std::f32::consts::PI,
                    )
                } else {
                    (Vec3::ZERO, 0.0)
                };
                LightSample {
                    l,
                    cl,
                    dist: far,
                    pdf,
                }
            }
            Light::Quad {
                corner,
                edge_u,
                edge_v,
                normal,
                area,
                radiance,
                two_sided,
                shape,
            } => {
                let facing = normal.dot(p - *corner);
                if method == LightSampling::SolidAngle && (*two_sided || facing > 0.0) {
                    let pd = p.as_dvec3();
                    if let Some(region) = QuadRegion::new(pd, shape) {
                        return match region.sample(pd, u) {
                            Some((dir, dist)) => {
                                solid_angle_sample(dir, dist, region.solid_angle(), *radiance)
                            }
                            None => LightSample::NONE,
                        };
                    }
                }
                let q = *corner + *edge_u * u[0] + *edge_v * u[1];
                let (l, dist) = towards(q);
                let mut cos = -normal.dot(l);
                if *two_sided {
                    cos = cos.abs();
                }
                area_sample(l, dist, cos, *area, *radiance)
            }
            Light::Mesh {
                tris,
                cdf,
                area,
                radiance,
                ..
            } => match method {
                LightSampling::Area => {
                    let target = u[2] * area;
                    let i = cdf.partition_point(|&c| c <= target).min(tris.len() - 1);
                    let t = tris[i];
                    let q = t.uniform_point([u[0], u[1]]);
                    let (l, dist) = towards(q);
                    area_sample(l, dist, -t.normal.dot(l), *area, *radiance)
                }
                LightSampling::SolidAngle => {
                    let pd = p.as_dvec3();
                    let Some((k, chance, u2)) = self.choose_part(pd, u[2]) else {
                        return LightSample::NONE;
                    };
                    let s = self.sample_part(k, method, p, [u[0], u[1], u2]);
                    LightSample {
                        cl: s.cl / chance as f32,
                        pdf: finite_f32(s.pdf as f64 * chance),
                        ..s
                    }
                }
            },
        }
    }

    /// Part `k` of a mesh light sampled by `method` from `p` with three uniform numbers (the
    /// third chooses a triangle within a part sampled by area), its density relative to the
    /// part alone: what a light hierarchy that draws parts calls.
    pub fn sample_part(
        &self,
        k: usize,
        method: LightSampling,
        p: Vec3,
        u: [f32; 3],
    ) -> LightSample {
        let Light::Mesh {
            tris,
            parts,
            radiance,
            quads,
            ..
        } = self
        else {
            return LightSample::NONE;
        };
        let u2 = u[2];
        if method == LightSampling::Area {
            return self.part_area_sample(k, p, [u[0], u[1]], u2);
        }
        let towards = |q: Vec3| unit_towards(p, q);
        let pd = p.as_dvec3();
        let part = parts[k];
        match part.shape {
            PartShape::Triangle => {
                let t = &tris[part.first as usize];
                if !t.faces(pd) {
                    return LightSample::NONE;
                }
                match spherical_triangle(pd, t) {
                    Some(region) => {
                        let dir = region.sample([u[0] as f64, u[1] as f64]);
                        match t.distance_along(pd, dir) {
                            Some(dist) => {
                                solid_angle_sample(dir, dist, region.solid_angle(), *radiance)
                            }
                            None => LightSample::NONE,
                        }
                    }
                    None => {
                        let (l, dist) = towards(t.uniform_point([u[0], u[1]]));
                        area_sample(l, dist, -t.normal.dot(l), t.area(), *radiance)
                    }
                }
            }
            PartShape::Sphere { center, radius } => {
                match SphereCone::new(pd, center.as_dvec3(), radius as f64) {
                    Some(cone) => {
                        let (dir, dist) = cone.sample([u[0] as f64, u[1] as f64]);
                        solid_angle_sample(dir, dist, cone.solid_angle(), *radiance)
                    }
                    // A speck or a point inside: by area.
                    None => self.part_area_sample(k, p, [u[0], u[1]], u2),
                }
            }
            PartShape::Parallelogram { quad, .. } => {
                if !tris[part.first as usize].faces(pd) {
                    return LightSample::NONE;
                }
                match QuadRegion::new(pd, &quads[quad as usize]) {
                    Some(region) => match region.sample(pd, [u[0], u[1], u2]) {
                        Some((dir, dist)) => {
                            solid_angle_sample(dir, dist, region.solid_angle(), *radiance)
                        }
                        None => LightSample::NONE,
                    },
                    None => self.part_area_sample(k, p, [u[0], u[1]], u2),
                }
            }
        }
    }

    /// The chance with which solid-angle sampling of a mesh light from `p` chooses part `k`.
    fn part_chance(&self, p: DVec3, k: usize) -> f64 {
        let Light::Mesh { parts, area, .. } = self else {
            return 0.0;
        };
        if parts.len() == 1 {
            1.0
        } else if parts.len() <= SOLID_ANGLE_CHOICE_MAX {
            let weights = self.part_weights(p);
            let total: f64 = weights.iter().sum();
            if total > 0.0 {
                weights[k] / total
            } else {
                0.0
            }
        } else {
            self.part_area(k) as f64 / *area as f64
        }
    }

    /// The area of part `k` of a mesh light (a parallelogram's as its shape keeps it).
    fn part_area(&self, k: usize) -> f32 {
        let Light::Mesh {
            tris, parts, quads, ..
        } = self
        else {
            return 0.0;
        };
        let part = parts[k];
        match part.shape {
            PartShape::Parallelogram { quad, .. } => quads[quad as usize].area,
            _ => tris[part.first as usize..part.end as usize]
                .iter()
                .map(EmitterTri::area)
                .sum(),
        }
    }

    /// Part `k` of a mesh light sampled by area from `p`: a triangle chosen by area with
    /// `choice`, a point uniform in it with `u`.
    fn part_area_sample(&self, k: usize, p: Vec3, u: [f32; 2], choice: f32) -> LightSample {
        let Light::Mesh {
            tris,
            cdf,
            parts,
            radiance,
            ..
        } = self
        else {
            return LightSample::NONE;
        };
        let (first, end) = (parts[k].first as usize, parts[k].end as usize);
        let before = if first == 0 { 0.0 } else { cdf[first - 1] };
        let target = before + choice * (cdf[end - 1] - before);
        let j = first
            + cdf[first..end]
                .partition_point(|&c| c <= target)
                .min(end - first - 1);
        let t = tris[j];
        let d = t.uniform_point(u) - p;
        let dist = d.length();
        if dist.is_nan() || dist <= 0.0 {
            return LightSample::NONE;
        }
        let l = d / dist;
        area_sample(l, dist, -t.normal.dot(l), self.part_area(k), *radiance)
    }

    /// What solid-angle sampling of a small mesh light weighs its parts by, seen from `p`:
    /// their solid angles (by Van Oosterom and Strackee's formula for triangles, cheaper than
    /// building their spherical triangles; a speck of a sphere by `π r² / d²`), 0 from behind.
    fn part_weights(&self, p: DVec3) -> [f64; SOLID_ANGLE_CHOICE_MAX] {
        let mut weights = [0.0; SOLID_ANGLE_CHOICE_MAX];
        let Light::Mesh { tris, parts, .. } = self else {
            return weights;
        };
        for (w, part) in weights.iter_mut().zip(parts) {
            *w = match part.shape {
                PartShape::Triangle => {
                    let t = &tris[part.first as usize];
                    if t.faces(p) {
                        t.solid_angle(p)
                    } else {
                        0.0
                    }
                }
                PartShape::Parallelogram { .. } => {
                    let run = &tris[part.first as usize..part.end as usize];
                    if run[0].faces(p) {
                        run.iter().map(|t| t.solid_angle(p)).sum()
                    } else {
                        0.0
                    }
                }
                PartShape::Sphere { center, radius } => {
                    let (c, r) = (center.as_dvec3(), radius as f64);
                    match SphereCone::new(p, c, r) {
                        Some(cone) => cone.solid_angle(),
                        None => {
                            let d2 = (c - p).length_squared();
                            if d2 > r * r {
                                std::f64::consts::PI * r * r / d2
                            } else {
                                0.0
                            }
                        }
                    }
                }
            };
            if !w.is_finite() {
                *w = 0.0;
            }
        }
        weights
    }

    /// The part solid-angle sampling of a mesh light chooses from `p` with the uniform
    /// number `u`: its index, its chance and a uniform number left for choosing within it.
    /// `None` if no part can light `p`.
    fn choose_part(&self, p: DVec3, u: f32) -> Option<(usize, f64, f32)> {
        let Light::Mesh {
            tris,
            cdf,
            area,
            parts,
            ..
        } = self
        else {
            return None;
        };
        if parts.len() == 1 {
            Some((0, 1.0, u))
        } else if parts.len() <= SOLID_ANGLE_CHOICE_MAX {
            let weights = self.part_weights(p);
            let total: f64 = weights.iter().sum();
            if !(total > 0.0 && total.is_finite()) {
                return None;
            }
            let target = u as f64 * total;
            let (mut before, mut chosen) = (0.0, None);
            for (k, &w) in weights.iter().enumerate().take(parts.len()) {
                if w > 0.0 {
                    chosen = Some((k, before));
                    if before + w > target {
                        break;
                    }
                }
                before += w;
            }
            let (k, before) = chosen?;
            let w = weights[k];
            let rest = ((target - before) / w).clamp(0.0, 1.0 - f64::EPSILON) as f32;
            Some((k, w / total, rest.min(1.0 - f32::EPSILON / 2.0)))
        } else {
            // By area: the triangle area sampling would choose, then its part.
            let target = u * area;
            let j = cdf.partition_point(|&c| c <= target).min(tris.len() - 1);
            let k = parts.partition_point(|part| part.end as usize <= j);
            let part = parts[k];
            let (first, end) = (part.first as usize, part.end as usize);
            let before = if first == 0 { 0.0 } else { cdf[first - 1] };
            let width = cdf[end - 1] - before;
            let rest = if width > 0.0 {
                ((target - before) / width).clamp(0.0, 1.0 - f32::EPSILON / 2.0)
            } else {
                0.5
            };
            Some((k, self.part_area(k) as f64 / *area as f64, rest))
        }
    }
}

impl EmitterTri {
    /// The solid angle the triangle subtends from `p`.
    fn solid_angle(&self, p: DVec3) -> f64 {
        let v0 = self.v0.as_dvec3();
        spherical::triangle_solid_angle(p, [v0, v0 + self.e1.as_dvec3(), v0 + self.e2.as_dvec3()])
    }

    /// The triangle's area.
    pub fn area(&self) -> f32 {
        0.5 * self.e1.cross(self.e2).length()
    }

    /// The point of two uniform numbers, uniform over the triangle (square-root
    /// parameterization).
    fn uniform_point(&self, u: [f32; 2]) -> Vec3 {
        let su = u[0].sqrt();
        let (b1, b2) = (su * (1.0 - u[1]), su * u[1]);
        self.v0 + self.e1 * b1 + self.e2 * b2
    }

    /// `p` is on the emitting side of the triangle's plane, above it by more than 10⁻⁶ rad
    /// as seen from the first vertex (a point of the lamp's own plane, such as a wall of an
    /// emitting room, would waste samples on grazing directions).
    fn faces(&self, p: DVec3) -> bool {
        let d = p - self.v0.as_dvec3();
        self.normal.as_dvec3().dot(d) > 1e-6 * d.length()
    }

    /// The distance from `p` along the unit direction `dir` to the triangle's plane, if it
    /// is ahead and finite.
    fn distance_along(&self, p: DVec3, dir: DVec3) -> Option<f64> {
        let n = self.normal.as_dvec3();
        let dist = n.dot(self.v0.as_dvec3() - p) / n.dot(dir);
        (dist > 0.0 && dist.is_finite()).then_some(dist)
    }
}

/// The spherical triangle of `t` seen from `p`, where solid-angle sampling pays
/// ([`solid_angle_pays`] by its longest edge) and the formulas hold.
fn spherical_triangle(p: DVec3, t: &EmitterTri) -> Option<SphericalTriangle> {
    let (v0, e1, e2) = (t.v0.as_dvec3(), t.e1.as_dvec3(), t.e2.as_dvec3());
    let longest2 = e1
        .length_squared()
        .max(e2.length_squared())
        .max((e2 - e1).length_squared());
    if !solid_angle_pays(longest2, t.normal.as_dvec3().dot(p - v0)) {
        return None;
    }
    SphericalTriangle::new(p, [v0, v0 + e1, v0 + e2])
}

/// The solid angle a parallelogram light subtends from a point, as solid-angle sampling
/// samples it: a spherical rectangle for a rectangle, else two spherical triangles (split at
/// the diagonal from the corner), one chosen by its share of the solid angle.
enum QuadRegion {
    Rectangle(SphericalRectangle),
    Triangles {
        halves: [SphericalTriangle; 2],
        normal: DVec3,
        corner: DVec3,
    },
}

impl QuadRegion {
    /// The region of the parallelogram `shape` from `p`, where solid-angle sampling pays
    /// ([`QuadShape::large_from`]) and the formulas hold.
    fn new(p: DVec3, shape: &QuadShape) -> Option<QuadRegion> {
        if !shape.large_from(p) {
            return None;
        }
        let f = &shape.frame;
        if shape.rectangle {
            SphericalRectangle::from_frame(p, f).map(QuadRegion::Rectangle)
        } else {
            let (c, eu, ev) = (f.corner, f.x * f.len_x, f.y * f.len_y);
            let far = c + eu + ev;
            let first = SphericalTriangle::new(p, [c, c + eu, far])?;
            let second = SphericalTriangle::new(p, [c, far, c + ev])?;
            Some(QuadRegion::Triangles {
                halves: [first, second],
                normal: f.z,
                corner: c,
            })
        }
    }

    fn solid_angle(&self) -> f64 {
        match self {
            QuadRegion::Rectangle(r) => r.solid_angle(),
            QuadRegion::Triangles { halves, .. } => {
                halves[0].solid_angle() + halves[1].solid_angle()
            }
        }
    }

    /// A unit direction from `p` uniform over the region, and the distance to the quad.
    fn sample(&self, p: DVec3, u: [f32; 3]) -> Option<(DVec3, f64)> {
        let (dir, dist) = match self {
            QuadRegion::Rectangle(r) => {
                let d = r.sample([u[0] as f64, u[1] as f64]) - p;
                let dist = d.length();
                (d / dist, dist)
            }
            QuadRegion::Triangles {
                halves,
                normal,
                corner,
            } => {
                let share = halves[0].solid_angle() / self.solid_angle();
                let half = if (u[2] as f64) < share { 0 } else { 1 };
                let dir = halves[half].sample([u[0] as f64, u[1] as f64]);
                (dir, normal.dot(*corner - p) / normal.dot(dir))
            }
        };
        (dist > 0.0 && dist.is_finite() && dir.is_finite()).then_some((dir, dist))
    }
}

/// A sample of a direction uniform over a solid angle `omega` at distance `dist`: `Cl =
/// Le · Ω`, density `1 / Ω`.
fn solid_angle_sample(dir: DVec3, dist: f64, omega: f64, radiance: Vec3) -> LightSample {
    let l = dir.as_vec3().normalize_or_zero();
    let dist = dist as f32;
    if l == Vec3::ZERO || !(dist > 0.0 && dist.is_finite()) {
        return LightSample::NONE;
    }
    LightSample {
        l,
        cl: radiance * omega as f32,
        dist,
        pdf: finite_f32(1.0 / omega),
    }
}

/// `x` in `f32`, at most `f32::MAX` (a density of a tiny solid angle stays finite).
fn finite_f32(x: f64) -> f32 {
    x.min(f32::MAX as f64) as f32
}

/// The unit direction from `p` to `q` and the distance (zero for `q = p`).
fn unit_towards(p: Vec3, q: Vec3) -> (Vec3, f32) {
    let d = q - p;
    let dist = d.length();
    if dist > 0.0 {
        (d / dist, dist)
    } else {
        (Vec3::ZERO, 0.0)
    }
}

fn area_sample(l: Vec3, dist: f32, cos: f32, area: f32, radiance: Vec3) -> LightSample {
    if cos > 0.0 && dist > 0.0 {
        LightSample {
            l,
            cl: radiance * (cos * area / (dist * dist)),
            dist,
            pdf: area_pdf(dist, cos, area),
        }
    } else {
        LightSample {
            l,
            dist,
            ..LightSample::NONE
        }
    }
}

/// The solid-angle density of a point chosen uniformly on an area `area`, seen at distance
/// `dist` under the cosine `cos` at the emitter: `d² / (cos · A)` (0 from behind).
fn area_pdf(dist: f32, cos: f32, area: f32) -> f32 {
    if cos > 0.0 && area > 0.0 {
        dist * dist / (cos * area)
    } else {
        0.0
    }
}

/// The index in `lights` (as [`mesh_lights`] appends them, after the scene's own lights and
/// in material order) of the mesh light of `material`'s surfaces, if it emits.
pub fn mesh_light_of(lights: &[Light], material: u32) -> Option<usize> {
    let first = lights.partition_point(|l| !matches!(l, Light::Mesh { .. }));
    let mesh = &lights[first..];
    let found = mesh.binary_search_by_key(&material, |l| match l {
        Light::Mesh { material, .. } => *material,
        _ => u32::MAX,
    });
    found.ok().map(|i| first + i)
}

/// The summed radiance of the environment lights among `lights`.
pub fn environment_radiance(lights: &[Light]) -> Vec3 {
    lights
        .iter()
        .map(|l| match l {
            Light::Environment { radiance } => *radiance,
            _ => Vec3::ZERO,
        })
        .sum()
}

#[cfg(test)]
mod tests;
