//! The light hierarchy behind `sample_lights`: a bounding volume hierarchy over every
//! emitter of the scene — each point light, quad light and emissive triangle of a mesh light
//! — whose nodes bound the emitters' positions, power and emission directions (pbrt-v4's
//! light BVH, after Conty Estevez & Kulla 2018, "Importance Sampling of Many Lights with
//! Adaptive Tree Splitting"). A draw descends from the root choosing each child with
//! probability proportional to its importance at the shading point (power over squared
//! distance, times the bounds of the emission and incidence cosines), so it costs a descent
//! of the tree — `O(log N)` for `N` emitters — and draws near, bright, facing emitters more
//! often. Directional and environment lights, which have no position, are drawn uniformly
//! beside the tree.
//!
//! The importance of a node is an upper-bound heuristic, never zero where one of its
//! emitters can light the point (the angles are conservative), so the estimator
//! `Cl / pmf` is unbiased; where every emitter's importance is zero nothing can be lit.

use super::{Light, LightSample, LightSampling, PartShape};
use crate::budget::MemoryBudget;
use crate::error::SceneError;
use glam::Vec3;
use std::f64::consts::PI;
use std::path::Path;

/// What the tree draws: a whole light, or one part of a mesh light (a triangle, a
/// parallelogram or a sphere's tessellation).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Emitter {
    /// Index of the light in the scene's lights.
    pub light: u32,
    /// The part of a [`Light::Mesh`] (0 for other lights).
    pub part: u32,
}

/// Bounds of a set of emitters: where they are, how much they emit and in which directions.
#[derive(Copy, Clone, Debug, PartialEq)]
struct LightBounds {
    lo: Vec3,
    hi: Vec3,
    /// Emitted power (of the brightest colour channel).
    phi: f64,
    /// The axis of the cone bounding the emitters' normals.
    axis: Vec3,
    /// The half-angle of the normals' cone.
    theta_o: f64,
    /// The angle beyond the normals within which they emit (π/2 for Lambertian).
    theta_e: f64,
    /// Some emitter emits on both sides of its surface.
    two_sided: bool,
}

/// A node of the tree: a leaf holds one emitter; an interior node's first child follows it,
/// its second is at `second`.
#[derive(Copy, Clone, Debug)]
struct Node {
    bounds: NodeBounds,
    kind: NodeKind,
}

/// [`LightBounds`] as the descent reads them: the bounding sphere of the box and the sines
/// precomputed.
#[derive(Copy, Clone, Debug)]
struct NodeBounds {
    centre: Vec3,
    radius: f32,
    phi: f64,
    axis: Vec3,
    cos_o: f32,
    sin_o: f32,
    cos_e: f32,
    two_sided: bool,
}

impl From<LightBounds> for NodeBounds {
    fn from(b: LightBounds) -> NodeBounds {
        NodeBounds {
            centre: (b.lo + b.hi) * 0.5,
            radius: (b.hi - b.lo).length() * 0.5,
            phi: b.phi,
            axis: b.axis,
            cos_o: b.theta_o.cos() as f32,
            sin_o: b.theta_o.sin() as f32,
            cos_e: b.theta_e.cos() as f32,
            two_sided: b.two_sided,
        }
    }
}

impl NodeBounds {
    /// The importance of the bounded emitters for the point `p` with normal `n` (zero
    /// for none): power over the squared distance to the bounds' centre (at least the
    /// bounding sphere's radius, pbrt-v4's clamp), times bounds of the cosines at the
    /// emitters and at the point, each widened by the angle under which the bounding sphere
    /// is seen.
    #[inline]
    fn importance(&self, p: Vec3, n: Vec3) -> f64 {
        let dv = p - self.centre;
        let dist2 = dv.length_squared();
        let inside = dist2 <= self.radius * self.radius;
        let inv_dist = if dist2 > 0.0 {
            dist2.sqrt().recip()
        } else {
            0.0
        };
        let wi = dv * inv_dist;
        // The half-angle θb under which the bounding sphere is seen (everything, inside).
        let (cos_b, sin_b) = if inside {
            (-1.0, 0.0)
        } else {
            let sin_b = (self.radius * inv_dist).min(1.0);
            ((1.0 - sin_b * sin_b).max(0.0).sqrt(), sin_b)
        };
        // θ' = max(0, θw − θo − θb): the smallest angle between an emitter's normal cone
        // and a direction from the bounds to p.
        let cos_p = if self.cos_o <= -1.0 || inside {
            1.0
        } else {
            let mut cos_w = self.axis.dot(wi);
            if self.two_sided {
                cos_w = cos_w.abs();
            }
            let (cos_x, sin_x) = angle_minus((cos_w, sin_of32(cos_w)), (self.cos_o, self.sin_o));
            angle_minus((cos_x, sin_x), (cos_b, sin_b)).0
        };
        if cos_p <= self.cos_e {
            return 0.0;
        }
        let mut cosines = cos_p;
        if n != Vec3::ZERO && !inside {
            let cos_i = wi.dot(n).abs().min(1.0);
            cosines *= angle_minus((cos_i, sin_of32(cos_i)), (cos_b, sin_b))
                .0
                .max(0.0);
        }
        let d2 = f64::from(dist2.max(self.radius)).max(1e-30);
        (self.phi * f64::from(cosines) / d2).max(0.0)
    }
}

/// `sin θ` from `cos θ` for θ in [0, π].
fn sin_of32(cos: f32) -> f32 {
    (1.0 - cos * cos).max(0.0).sqrt()
}

#[derive(Copy, Clone, Debug)]
enum NodeKind {
    Leaf { emitter: u32 },
    Interior { second: u32 },
}

/// The light hierarchy of a scene.
#[derive(Clone, Debug, Default)]
pub struct LightTree {
    nodes: Vec<Node>,
    emitters: Vec<Emitter>,
    /// Per emitter, the path from the root to its leaf: bit `d` set where the descent takes
    /// the second child at depth `d`.
    trails: Vec<u64>,
    /// Directional and environment lights, drawn uniformly beside the tree.
    infinite: Vec<u32>,
}

/// The deepest the tree grows: deeper splits divide by count, so the tree stays balanced
/// where the cost heuristic would not (and a trail fits in 64 bits).
const MAX_DEPTH: usize = 60;
/// Buckets per axis of the binned split.
const BUCKETS: usize = 12;
/// Bytes the tree keeps per emitter, and the working set of its build per emitter (for the
/// memory budget).
pub const BYTES_PER_EMITTER: u64 = 2 * std::mem::size_of::<Node>() as u64
    + (std::mem::size_of::<Emitter>() + 8) as u64
    + std::mem::size_of::<Item>() as u64;

/// An emitter during the build.
#[derive(Copy, Clone, Debug)]
struct Item {
    bounds: LightBounds,
    centroid: Vec3,
    emitter: Emitter,
}

impl LightTree {
    /// The hierarchy over `lights`, its memory held in `memory` first (errors name `path`).
    pub fn build(
        lights: &[Light],
        memory: &mut MemoryBudget,
        path: &Path,
    ) -> Result<LightTree, SceneError> {
        let count: u64 = lights
            .iter()
            .map(|l| match l {
                Light::Mesh { parts, .. } => parts.len() as u64,
                _ => 1,
            })
            .sum();
        memory.hold(
            path,
            &format!("the light tree over {count} emitters"),
            count.saturating_mul(BYTES_PER_EMITTER),
        )?;
        let mut tree = LightTree::default();
        let mut items = Vec::new();
        for (i, light) in lights.iter().enumerate() {
            let i = i as u32;
            match light {
                Light::Directional { .. } | Light::Environment { .. } => tree.infinite.push(i),
                Light::Point {
                    position,
                    intensity,
                } => {
                    let phi = 4.0 * PI * f64::from(intensity.max_element());
                    items.push(Item::new(
                        LightBounds {
                            lo: *position,
                            hi: *position,
                            phi,
                            axis: Vec3::Z,
                            theta_o: PI,
                            theta_e: PI / 2.0,
                            two_sided: false,
                        },
                        Emitter { light: i, part: 0 },
                    ));
                }
                Light::Quad {
                    corner,
                    edge_u,
                    edge_v,
                    normal,
                    area,
                    radiance,
                    two_sided,
                    ..
                } => {
                    let corners = [
                        *corner,
                        *corner + *edge_u,
                        *corner + *edge_v,
                        *corner + *edge_u + *edge_v,
                    ];
                    let sides = if *two_sided { 2.0 } else { 1.0 };
                    items.push(Item::new(
                        LightBounds {
                            lo: corners.iter().fold(Vec3::INFINITY, |a, c| a.min(*c)),
                            hi: corners.iter().fold(Vec3::NEG_INFINITY, |a, c| a.max(*c)),
                            phi: PI * sides * f64::from(radiance.max_element() * area),
                            axis: *normal,
                            theta_o: 0.0,
                            theta_e: PI / 2.0,
                            two_sided: *two_sided,
                        },
                        Emitter { light: i, part: 0 },
                    ));
                }
                Light::Mesh {
                    tris,
                    parts,
                    radiance,
                    ..
                } => {
                    let le = f64::from(radiance.max_element());
                    for (k, part) in parts.iter().enumerate() {
                        let run = &tris[part.first as usize..part.end as usize];
                        let area: f64 = run.iter().map(|t| f64::from(t.area())).sum();
                        let corners = run.iter().flat_map(|t| [t.v0, t.v0 + t.e1, t.v0 + t.e2]);
                        let (lo, hi) = corners
                            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), c| {
                                (lo.min(c), hi.max(c))
                            });
                        // A sphere's triangles face every way; a triangle or a parallelogram
                        // one way.
                        let theta_o = match part.shape {
                            PartShape::Sphere { .. } => PI,
                            PartShape::Triangle | PartShape::Parallelogram { .. } => 0.0,
                        };
                        items.push(Item::new(
                            LightBounds {
                                lo,
                                hi,
                                phi: PI * le * area,
                                axis: run[0].normal,
                                theta_o,
                                theta_e: PI / 2.0,
                                two_sided: false,
                            },
                            Emitter {
                                light: i,
                                part: k as u32,
                            },
                        ));
                    }
                }
            }
        }
        // Emitters that emit nothing are never drawn (they light nothing).
        items.retain(|it| it.bounds.phi > 0.0 && it.bounds.phi.is_finite());
        tree.nodes.reserve(2 * items.len());
        tree.emitters = items.iter().map(|it| it.emitter).collect();
        tree.trails = vec![0; items.len()];
        // Emitter indices are the items' order before the build reorders them.
        let mut indexed: Vec<(Item, u32)> = items
            .into_iter()
            .enumerate()
            .map(|(i, it)| (it, i as u32))
            .collect();
        if !indexed.is_empty() {
            tree.build_node(&mut indexed, 0, 0);
        }
        Ok(tree)
    }

    /// Builds the subtree over `items` at depth `depth` whose leaves' trails start with
    /// `trail`; returns its node index.
    fn build_node(&mut self, items: &mut [(Item, u32)], depth: usize, trail: u64) -> u32 {
        let at = self.nodes.len() as u32;
        if let [(item, index)] = items {
            self.nodes.push(Node {
                bounds: item.bounds.into(),
                kind: NodeKind::Leaf { emitter: *index },
            });
            self.trails[*index as usize] = trail;
            return at;
        }
        let bounds = items
            .iter()
            .map(|(it, _)| it.bounds)
            .reduce(LightBounds::union)
            .expect("a subtree has emitters");
        self.nodes.push(Node {
            bounds: bounds.into(),
            kind: NodeKind::Interior { second: 0 },
        });
        let mid = split(items, &bounds, depth);
        let (first, second) = items.split_at_mut(mid);
        self.build_node(first, depth + 1, trail);
        let second = self.build_node(second, depth + 1, trail | 1 << depth);
        self.nodes[at as usize].kind = NodeKind::Interior { second };
        at
    }

    /// True if the tree has nothing to draw.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty() && self.infinite.is_empty()
    }

    /// The number of emitters in the hierarchy (directional and environment lights aside).
    pub fn emitter_count(&self) -> usize {
        self.emitters.len()
    }

    /// The probability of drawing one of the directional and environment lights.
    fn infinite_probability(&self) -> f64 {
        let n = self.infinite.len();
        n as f64 / (n + usize::from(!self.nodes.is_empty())) as f64
    }

    /// Draws an emitter for the shading point `p` with normal `n` (zero if it has none) with
    /// the uniform number `u`; returns it with the probability of the draw, or `None` if no
    /// emitter can light the point.
    pub fn draw(&self, p: Vec3, n: Vec3, u: f32) -> Option<(Emitter, f64)> {
        let mut u = f64::from(u).clamp(0.0, 1.0);
        let p_infinite = self.infinite_probability();
        if u < p_infinite {
            let count = self.infinite.len();
            let i = ((u / p_infinite * count as f64) as usize).min(count - 1);
            let light = self.infinite[i];
            return Some((Emitter { light, part: 0 }, p_infinite / count as f64));
        }
        if self.nodes.is_empty() {
            return None;
        }
        u = remap(u, p_infinite, 1.0);
        let mut pmf = 1.0 - p_infinite;
        let mut node = 0usize;
        if matches!(self.nodes[0].kind, NodeKind::Leaf { .. })
            && self.nodes[0].bounds.importance(p, n) <= 0.0
        {
            return None;
        }
        loop {
            match self.nodes[node].kind {
                NodeKind::Leaf { emitter } => {
                    return Some((self.emitters[emitter as usize], pmf));
                }
                NodeKind::Interior { second } => {
                    let children = [node + 1, second as usize];
                    let [i0, i1] = children.map(|c| self.nodes[c].bounds.importance(p, n));
                    let total = i0 + i1;
                    if total.is_nan() || total <= 0.0 {
                        return None;
                    }
                    let p0 = i0 / total;
                    if u < p0 {
                        node = children[0];
                        u = remap(u, 0.0, p0);
                        pmf *= p0;
                    } else {
                        node = children[1];
                        u = remap(u, p0, 1.0);
                        pmf *= 1.0 - p0;
                    }
                }
            }
        }
    }

    /// The probability with which [`LightTree::draw`] draws emitter `emitter` (an index into
    /// the tree's emitters, see [`LightTree::emitter`]) for the point `p` with normal `n`.
    pub fn pmf(&self, p: Vec3, n: Vec3, emitter: usize) -> f64 {
        let trail = self.trails[emitter];
        let mut pmf = 1.0 - self.infinite_probability();
        let mut node = 0usize;
        for depth in 0.. {
            match self.nodes[node].kind {
                NodeKind::Leaf { .. } => {
                    return if depth == 0 && self.nodes[0].bounds.importance(p, n) <= 0.0 {
                        0.0
                    } else {
                        pmf
                    };
                }
                NodeKind::Interior { second } => {
                    let children = [node + 1, second as usize];
                    let [i0, i1] = children.map(|c| self.nodes[c].bounds.importance(p, n));
                    let total = i0 + i1;
                    if total.is_nan() || total <= 0.0 {
                        return 0.0;
                    }
                    let take_second = trail >> depth & 1 == 1;
                    node = children[usize::from(take_second)];
                    pmf *= if take_second { i1 / total } else { i0 / total };
                }
            }
        }
        unreachable!("a descent ends at a leaf")
    }

    /// Emitter `i` of the hierarchy (in the order [`LightTree::pmf`] indexes them).
    pub fn emitter(&self, i: usize) -> Emitter {
        self.emitters[i]
    }

    /// The probability of drawing infinite light `i` of the scene's lights, if it is one.
    pub fn infinite_pmf(&self, light: u32) -> Option<f64> {
        self.infinite
            .contains(&light)
            .then(|| self.infinite_probability() / self.infinite.len() as f64)
    }
}

/// `u` in `[lo, hi)` mapped onto `[0, 1)`.
fn remap(u: f64, lo: f64, hi: f64) -> f64 {
    ((u - lo) / (hi - lo)).clamp(0.0, 1.0 - f64::EPSILON)
}

/// Reorders `items` and returns where the second child's part starts: the binned split of
/// least cost (pbrt-v4's light BVH cost: power × the normals' cone measure × surface area,
/// across the extent), or halves by count where no bucket boundary separates the centroids
/// or the tree is too deep.
fn split(items: &mut [(Item, u32)], bounds: &LightBounds, depth: usize) -> usize {
    let (clo, chi) = items
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), (it, _)| {
            (lo.min(it.centroid), hi.max(it.centroid))
        });
    let extent = chi - clo;
    let by_count = |items: &mut [(Item, u32)]| {
        let axis = extent.max_position();
        let mid = items.len() / 2;
        items.select_nth_unstable_by(mid, |a, b| {
            a.0.centroid[axis].total_cmp(&b.0.centroid[axis])
        });
        mid
    };
    if depth >= MAX_DEPTH || extent.max_element().is_nan() || extent.max_element() <= 0.0 {
        return by_count(items);
    }
    let diagonal = bounds.hi - bounds.lo;
    let mut best: Option<(f64, usize, usize)> = None;
    for axis in 0..3 {
        if extent[axis].is_nan() || extent[axis] <= 0.0 {
            continue;
        }
        let bucket_of = |c: Vec3| {
            let b = ((c[axis] - clo[axis]) / extent[axis] * BUCKETS as f32) as usize;
            b.min(BUCKETS - 1)
        };
        let mut buckets: [Option<LightBounds>; BUCKETS] = [None; BUCKETS];
        for (it, _) in items.iter() {
            let b = &mut buckets[bucket_of(it.centroid)];
            *b = Some(b.map_or(it.bounds, |x| x.union(it.bounds)));
        }
        // Kr: splits across a thin axis are penalized (pbrt-v4).
        let kr = f64::from(diagonal.max_element() / diagonal[axis].max(f32::MIN_POSITIVE));
        for cut in 1..BUCKETS {
            let side = |range: std::ops::Range<usize>| {
                buckets[range]
                    .iter()
                    .flatten()
                    .copied()
                    .reduce(LightBounds::union)
            };
            let (Some(left), Some(right)) = (side(0..cut), side(cut..BUCKETS)) else {
                continue;
            };
            let cost = kr * (left.cost() + right.cost());
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, cut));
            }
        }
    }
    let Some((_, axis, cut)) = best else {
        return by_count(items);
    };
    let bucket_of = |c: Vec3| {
        let b = ((c[axis] - clo[axis]) / extent[axis] * BUCKETS as f32) as usize;
        b.min(BUCKETS - 1)
    };
    let mut mid = 0;
    for i in 0..items.len() {
        if bucket_of(items[i].0.centroid) < cut {
            items.swap(i, mid);
            mid += 1;
        }
    }
    if mid == 0 || mid == items.len() {
        by_count(items)
    } else {
        mid
    }
}

impl Item {
    fn new(bounds: LightBounds, emitter: Emitter) -> Item {
        Item {
            centroid: (bounds.lo + bounds.hi) * 0.5,
            bounds,
            emitter,
        }
    }
}

impl LightBounds {
    /// Bounds of both sets (pbrt-v4's `Union` of light bounds and direction cones).
    fn union(self, other: LightBounds) -> LightBounds {
        let (axis, theta_o) = cone_union((self.axis, self.theta_o), (other.axis, other.theta_o));
        LightBounds {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
            phi: self.phi + other.phi,
            axis,
            theta_o,
            theta_e: self.theta_e.max(other.theta_e),
            two_sided: self.two_sided || other.two_sided,
        }
    }

    /// The split cost of a child with these bounds: power × the solid-angle measure of its
    /// emission directions × its surface area (pbrt-v4's `EvaluateCost` without `Kr`).
    fn cost(&self) -> f64 {
        let (theta_o, theta_e) = (self.theta_o, self.theta_e);
        let cos_o = theta_o.cos();
        let theta_w = (theta_o + theta_e).min(PI);
        let sin_o = theta_o.sin();
        let m_omega = 2.0 * PI * (1.0 - cos_o)
            + PI / 2.0
                * (2.0 * theta_w * sin_o - (theta_o - 2.0 * theta_w).cos() - 2.0 * theta_o * sin_o
                    + cos_o);
        let d = (self.hi - self.lo).as_dvec3();
        let area = 2.0 * (d.x * d.y + d.y * d.z + d.z * d.x);
        self.phi * m_omega * area
    }
}

/// `(cos, sin)` of `max(0, a − b)` for angles in [0, π] given as `(cos, sin)`.
#[inline]
fn angle_minus((cos_a, sin_a): (f32, f32), (cos_b, sin_b): (f32, f32)) -> (f32, f32) {
    if cos_a > cos_b {
        (1.0, 0.0)
    } else {
        (cos_a * cos_b + sin_a * sin_b, sin_a * cos_b - cos_a * sin_b)
    }
}

/// The smallest cone `(axis, half-angle)` holding both cones (pbrt-v4's
/// `DirectionCone::Union`).
fn cone_union((wa, theta_a): (Vec3, f64), (wb, theta_b): (Vec3, f64)) -> (Vec3, f64) {
    let theta_d = f64::from(wa.dot(wb)).clamp(-1.0, 1.0).acos();
    if (theta_d + theta_b).min(PI) <= theta_a {
        return (wa, theta_a);
    }
    if (theta_d + theta_a).min(PI) <= theta_b {
        return (wb, theta_b);
    }
    let theta_o = (theta_a + theta_d + theta_b) / 2.0;
    if theta_o >= PI {
        return (wa, PI);
    }
    let axis = wa.cross(wb);
    if axis.length_squared() == 0.0 {
        return (wa, PI);
    }
    // Rotate wa towards wb by θo − θa about their common normal.
    let rotation = glam::Quat::from_axis_angle(axis.normalize(), (theta_o - theta_a) as f32);
    ((rotation * wa).normalize(), theta_o)
}

/// Samples emitter `e` of `lights` by `method` from `p` (normal `n`) with three uniform
/// numbers: the light's own sample, or for a part of a mesh light that part's (its density
/// relative to the part alone).
pub fn sample_emitter(
    lights: &[Light],
    e: Emitter,
    method: LightSampling,
    p: Vec3,
    n: Vec3,
    u: [f32; 3],
    far: f32,
) -> LightSample {
    match &lights[e.light as usize] {
        light @ Light::Mesh { .. } => light.sample_part(e.part as usize, method, p, u),
        light => light.sample(method, p, n, u, far),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lights::{EmitterPart, EmitterTri};
    use crate::sampling::SplitMix as Rng;

    fn tree(lights: &[Light]) -> LightTree {
        let mut memory = MemoryBudget::new(1 << 30);
        LightTree::build(lights, &mut memory, Path::new("t.toml")).unwrap()
    }

    fn point_lights(n: usize, rng: &mut Rng) -> Vec<Light> {
        (0..n)
            .map(|_| Light::Point {
                position: Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 10.0 - 5.0,
                intensity: Vec3::splat(0.1 + rng.next_f32()),
            })
            .collect()
    }

    /// A mesh light of `n` small triangles facing random ways over a 4 × 4 square.
    fn mesh_light(n: usize, rng: &mut Rng) -> Light {
        let mut tris = Vec::new();
        let mut cdf = Vec::new();
        let mut area = 0.0;
        for _ in 0..n {
            let v0 = Vec3::new(rng.next_f32() * 4.0 - 2.0, 3.0, rng.next_f32() * 4.0 - 2.0);
            let e1 = Vec3::new(0.05, 0.02 * (rng.next_f32() - 0.5), 0.0);
            let e2 = Vec3::new(0.0, 0.02 * (rng.next_f32() - 0.5), 0.05);
            // Most face down, some up.
            let (e1, e2) = if rng.next_f32() < 0.8 {
                (e1, e2)
            } else {
                (e2, e1)
            };
            let n = e1.cross(e2);
            area += 0.5 * n.length();
            cdf.push(area);
            tris.push(EmitterTri {
                v0,
                e1,
                e2,
                normal: n.normalize(),
                triangle: tris.len() as u32,
            });
        }
        let parts = (0..n as u32)
            .map(|i| EmitterPart {
                shape: PartShape::Triangle,
                first: i,
                end: i + 1,
            })
            .collect();
        Light::Mesh {
            material: 0,
            tris,
            cdf,
            area,
            radiance: Vec3::splat(2.0),
            parts,
            quads: Vec::new(),
        }
    }

    #[test]
    fn probabilities_of_all_emitters_sum_to_one_and_match_the_draws() {
        let mut rng = Rng::new(3);
        let mut lights = point_lights(40, &mut rng);
        lights.push(mesh_light(60, &mut rng));
        lights.push(Light::directional(-Vec3::Y, Vec3::ONE));
        let tree = tree(&lights);
        assert_eq!(tree.emitter_count(), 100);
        for k in 0..20 {
            let p = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 6.0 - 3.0;
            let n = if k % 2 == 0 { Vec3::Y } else { Vec3::ZERO };
            let total: f64 = (0..tree.emitter_count())
                .map(|e| tree.pmf(p, n, e))
                .sum::<f64>()
                + tree.infinite_pmf(lights.len() as u32 - 1).unwrap();
            // Below 1 only by subtrees whose bounds cannot light the point: a draw that
            // descends into one finds nothing.
            assert!(total <= 1.0 + 1e-9 && total > 0.5, "{total}");
            for i in (0..tree.emitter_count()).filter(|&i| tree.pmf(p, n, i) == 0.0) {
                for _ in 0..16 {
                    let u = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
                    let s =
                        sample_emitter(&lights, tree.emitter(i), LightSampling::Area, p, n, u, 1e3);
                    let lit = s.cl.x
                        * if n == Vec3::ZERO {
                            1.0
                        } else {
                            n.dot(s.l).abs()
                        };
                    assert_eq!(lit, 0.0, "emitter {i} lights {p} but is never drawn");
                }
            }
            // Every draw reports the probability `pmf` gives its emitter.
            for j in 0..50 {
                let u = (j as f32 + 0.5) / 50.0;
                let (e, pmf) = tree.draw(p, n, u).unwrap();
                if e.light as usize == lights.len() - 1 {
                    assert_eq!(Some(pmf), tree.infinite_pmf(e.light));
                    continue;
                }
                let index = (0..tree.emitter_count())
                    .find(|&i| tree.emitter(i) == e)
                    .unwrap();
                assert!((tree.pmf(p, n, index) - pmf).abs() <= 1e-12 * pmf, "{pmf}");
            }
        }
    }

    #[test]
    fn drawn_frequencies_follow_the_probabilities() {
        let mut rng = Rng::new(5);
        let lights = point_lights(8, &mut rng);
        let tree = tree(&lights);
        let (p, n) = (Vec3::new(0.5, -4.0, 0.2), Vec3::Y);
        let draws = 200_000;
        let mut counts = [0u32; 8];
        for _ in 0..draws {
            let (e, _) = tree.draw(p, n, rng.next_f32()).unwrap();
            counts[e.light as usize] += 1;
        }
        for (i, &c) in counts.iter().enumerate() {
            let index = (0..8).find(|&e| tree.emitter(e).light == i as u32).unwrap();
            let expected = tree.pmf(p, n, index) * draws as f64;
            // Five standard deviations of a binomial count.
            let sigma = expected.max(1.0).sqrt();
            assert!(
                (c as f64 - expected).abs() < 5.0 * sigma + 1.0,
                "light {i}: {c} vs {expected}"
            );
        }
    }

    /// The irradiance at `p` (normal `n`) from every light, exactly for point lights.
    fn irradiance(lights: &[Light], p: Vec3, n: Vec3) -> f64 {
        lights
            .iter()
            .map(|l| {
                let s = l.sample(LightSampling::Area, p, n, [0.5; 3], 1e3);
                f64::from(s.cl.x * n.dot(s.l).max(0.0))
            })
            .sum()
    }

    #[test]
    fn drawing_one_light_estimates_the_light_of_all() {
        let mut rng = Rng::new(9);
        let lights = point_lights(1000, &mut rng);
        let tree = tree(&lights);
        for p in [
            Vec3::ZERO,
            Vec3::new(4.0, -4.5, 1.0),
            Vec3::new(-2.0, 0.0, 6.0),
        ] {
            let n = Vec3::new(0.3, 1.0, -0.2).normalize();
            let exact = irradiance(&lights, p, n);
            let draws = 100_000;
            let mut sum = 0.0;
            let mut sum2 = 0.0;
            for _ in 0..draws {
                let u = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
                let x = match tree.draw(p, n, rng.next_f32()) {
                    Some((e, pmf)) => {
                        let s = sample_emitter(&lights, e, LightSampling::SolidAngle, p, n, u, 1e3);
                        f64::from(s.cl.x * n.dot(s.l).max(0.0)) / pmf
                    }
                    None => 0.0,
                };
                sum += x;
                sum2 += x * x;
            }
            let mean = sum / draws as f64;
            let sigma = ((sum2 / draws as f64 - mean * mean) / draws as f64).sqrt();
            assert!(
                (mean - exact).abs() < 5.0 * sigma,
                "{mean} vs {exact} ± {sigma}"
            );
            // Importance makes the estimate far better than a uniform choice of light would.
            let uniform: f64 = {
                let per: Vec<f64> = lights
                    .iter()
                    .map(|l| irradiance(std::slice::from_ref(l), p, n) * 1000.0)
                    .collect();
                let m = per.iter().sum::<f64>() / 1000.0;
                (per.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 1000.0 / draws as f64).sqrt()
            };
            assert!(sigma < uniform / 2.0, "{sigma} vs uniform {uniform}");
        }
    }

    #[test]
    fn a_mesh_of_many_triangles_is_estimated_without_bias() {
        let mut rng = Rng::new(11);
        let lights = vec![mesh_light(2000, &mut rng)];
        let tree = tree(&lights);
        let (p, n) = (Vec3::new(0.3, 0.0, -0.4), Vec3::Y);
        // Reference: every triangle sampled by area, many points each (the light's own sampler).
        let reference = {
            let mut sum = 0.0;
            let m = 400_000;
            for _ in 0..m {
                let u = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
                let s = lights[0].sample(LightSampling::Area, p, n, u, 1e3);
                sum += f64::from(s.cl.x * n.dot(s.l).max(0.0));
            }
            sum / m as f64
        };
        let draws = 400_000;
        let mut sum = 0.0;
        for _ in 0..draws {
            let u = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
            if let Some((e, pmf)) = tree.draw(p, n, rng.next_f32()) {
                let s = sample_emitter(&lights, e, LightSampling::SolidAngle, p, n, u, 1e3);
                sum += f64::from(s.cl.x * n.dot(s.l).max(0.0)) / pmf;
            }
        }
        let mean = sum / draws as f64;
        assert!(
            (mean / reference - 1.0).abs() < 0.01,
            "{mean} vs {reference}"
        );
    }

    #[test]
    fn nothing_is_drawn_where_nothing_can_light() {
        // A one-sided quad facing down: points above it see its back.
        let quad = Light::quad(Vec3::ZERO, Vec3::X, Vec3::Z, Vec3::ONE, false);
        let tree = tree(&[quad]);
        assert!(tree.draw(Vec3::new(0.5, 1.0, 0.5), Vec3::Y, 0.3).is_none());
        assert!(tree.draw(Vec3::new(0.5, -1.0, 0.5), Vec3::Y, 0.3).is_some());
        assert!(LightTree::default()
            .draw(Vec3::ZERO, Vec3::Y, 0.5)
            .is_none());
    }

    #[test]
    fn coincident_emitters_build_a_balanced_tree() {
        let lights: Vec<Light> = (0..20_000)
            .map(|_| Light::Point {
                position: Vec3::ONE,
                intensity: Vec3::ONE,
            })
            .collect();
        let tree = tree(&lights);
        assert_eq!(tree.emitter_count(), 20_000);
        let (e, pmf) = tree.draw(Vec3::ZERO, Vec3::Y, 0.77).unwrap();
        assert!((pmf * 20_000.0 - 1.0).abs() < 1e-9, "{pmf}");
        assert!(e.light < 20_000);
        // The trails fit: the deepest leaf is at most ⌈log2 N⌉ + 1 deep.
        assert!(tree.trails.iter().all(|t| t.leading_zeros() >= 64 - 16));
    }

    #[test]
    fn the_memory_limit_is_held_before_the_build() {
        let mut rng = Rng::new(1);
        let lights = point_lights(1000, &mut rng);
        let mut memory = MemoryBudget::new(1000 * BYTES_PER_EMITTER - 1);
        let e = LightTree::build(&lights, &mut memory, Path::new("t.toml")).unwrap_err();
        assert!(matches!(e, SceneError::MemoryLimit { .. }), "{e}");
    }
}
