//! [`Wide`]: a 4-wide BVH with uncompressed child boxes and four-triangle leaves, both in
//! structure-of-arrays form, traversed four boxes or four triangles at a time with glam's
//! `Vec4` (SSE on x86_64, scalar or NEON elsewhere). Built by collapsing obvhs' binary BVH.
//!
//! Why not obvhs' CwBvh: its 8-wide nodes keep quantized child boxes that are converted to
//! floats one child at a time on every visit, which costs more than the box test itself on the
//! small and mid-size scenes the renderer mostly sees.
//!
//! The triangle test is obvhs' `RtTriangle::intersect` done in four lanes with the same
//! operations in the same order, so a hit's distance is bit for bit the one obvhs computes;
//! only the choice among exactly equal distances may differ.

use glam::{Vec3A, Vec4};
use obvhs::bvh2::Bvh2;
use obvhs::ray::Ray;
use obvhs::triangle::Triangle as ObvhsTriangle;

/// A child reference with this bit set is a leaf: bits 0–27 index [`Wide::leaves`], bits
/// 28–29 hold the triangle count minus one.
const LEAF: u32 = 0x8000_0000;
/// The unused child slot of a node with fewer than four children (its box is empty).
const EMPTY: u32 = u32::MAX;
/// Leaf indices fit below bit 28.
const LEAF_INDEX: u32 = 0x0fff_ffff;
/// Triangles in one leaf: one per SIMD lane.
const LEAF_SIZE: usize = 4;

/// obvhs skips boxes that end closer than this along the ray (`cwbvh::node::EPSILON`); the
/// same rule here keeps the two traversals' answers the same.
const BOX_TMIN: f32 = 0.0001;
/// A box's exit distance is multiplied by this (1 + 2γ₃, Ize 2013, as pbrt does) so that
/// rounding in the slab test cannot reject a ray that touches the box.
const ROBUST_FAR: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);
/// Boxes grow by this fraction of their largest coordinate plus [`PAD_ABSOLUTE`]: obvhs'
/// clamped inverse direction (`safe_inverse`) treats components below `f32::EPSILON` as
/// `f32::EPSILON`, which bends nearly parallel rays by a tiny amount; the pad covers it.
const PAD_RELATIVE: f32 = 1.0 / (1 << 20) as f32;
/// The absolute part of the box pad, in internal units (scenes are ~2048 across).
const PAD_ABSOLUTE: f32 = 1.0 / (1 << 12) as f32;

/// Traversal stack entries on the call stack for shallow trees (small scenes: less to clear
/// per ray) and for deep ones; deeper still use a heap stack (never seen on a PLOC tree,
/// whose depth grows with the logarithm of the triangle count).
const STACK_SMALL: usize = 32;
const STACK: usize = 128;

/// Four child boxes: `b[2·axis]` the minima and `b[2·axis + 1]` the maxima, one lane a child.
#[derive(Copy, Clone, Debug, PartialEq)]
#[repr(C, align(16))]
struct Node4 {
    b: [Vec4; 6],
    child: [u32; 4],
}

/// Up to four triangles in obvhs' `RtTriangle` layout, one lane each: `v0`, `e1 = v0 - v1`,
/// `e2 = v2 - v0`, `ng = e1 × e2`, each as x, y and z rows.
#[derive(Copy, Clone, Debug, PartialEq)]
#[repr(C, align(16))]
struct Tri4 {
    v0: [Vec4; 3],
    e1: [Vec4; 3],
    e2: [Vec4; 3],
    ng: [Vec4; 3],
    /// Primitive index (BVH primitive order) of each lane.
    prim: [u32; 4],
}

/// A ray prepared for four-lane tests: every component splatted.
struct Ray4 {
    o: [Vec4; 3],
    d: [Vec4; 3],
    inv: [Vec4; 3],
    /// Index into [`Node4::b`] of the near and far plane on each axis.
    near: [usize; 3],
    far: [usize; 3],
}

impl Ray4 {
    #[inline(always)]
    fn new(ray: &Ray) -> Ray4 {
        let s = |v: Vec3A| [Vec4::splat(v.x), Vec4::splat(v.y), Vec4::splat(v.z)];
        let neg = [
            ray.direction.x < 0.0,
            ray.direction.y < 0.0,
            ray.direction.z < 0.0,
        ];
        Ray4 {
            o: s(ray.origin),
            d: s(ray.direction),
            inv: s(ray.inv_direction),
            near: [0, 2, 4].map(|i| i + neg[i / 2] as usize),
            far: [0, 2, 4].map(|i| i + 1 - neg[i / 2] as usize),
        }
    }
}

impl Node4 {
    /// The mask of children whose box the ray enters before `tmax`, and the entry distances.
    #[inline(always)]
    fn hit(&self, r: &Ray4, tmax: f32) -> (u32, Vec4) {
        let t = |i: usize, axis: usize| (self.b[i] - r.o[axis]) * r.inv[axis];
        let near = t(r.near[0], 0)
            .max(t(r.near[1], 1))
            .max(t(r.near[2], 2))
            .max(Vec4::splat(BOX_TMIN));
        let far = (t(r.far[0], 0).min(t(r.far[1], 1)).min(t(r.far[2], 2)) * ROBUST_FAR)
            .min(Vec4::splat(tmax));
        (near.cmple(far).bitmask(), near)
    }
}

impl Tri4 {
    /// The mask of lanes (of the first `lanes`) hit at `0 <= t < tmax`, and their distances:
    /// obvhs' `RtTriangle::intersect`, lane by lane.
    #[inline(always)]
    fn hit(&self, r: &Ray4, lanes: u32, tmax: f32) -> (u32, Vec4) {
        let [dx, dy, dz] = r.d;
        let cx = self.v0[0] - r.o[0];
        let cy = self.v0[1] - r.o[1];
        let cz = self.v0[2] - r.o[2];
        // r = d × c
        let rx = dy * cz - dz * cy;
        let ry = dz * cx - dx * cz;
        let rz = dx * cy - dy * cx;
        let [nx, ny, nz] = self.ng;
        let inv_det = Vec4::ONE / (nx * dx + ny * dy + nz * dz);
        let u = (rx * self.e2[0] + ry * self.e2[1] + rz * self.e2[2]) * inv_det;
        let v = (rx * self.e1[0] + ry * self.e1[1] + rz * self.e1[2]) * inv_det;
        let w = Vec4::ONE - u - v;
        let t = (nx * cx + ny * cy + nz * cz) * inv_det;
        // Sign bits, not `< 0`: obvhs rejects -0.0 too.
        let negative = u.is_negative_bitmask() | v.is_negative_bitmask() | w.is_negative_bitmask();
        let mask = inv_det.cmpne(Vec4::ZERO).bitmask()
            & !negative
            & t.cmpge(Vec4::ZERO).bitmask()
            & t.cmplt(Vec4::splat(tmax)).bitmask()
            & ((1 << lanes) - 1);
        (mask, t)
    }
}

/// The 4-wide BVH: nodes (the root first) and leaves.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Wide {
    nodes: Vec<Node4>,
    leaves: Vec<Tri4>,
    /// Stack entries a traversal can need: three per level of inner nodes, plus four.
    stack_need: usize,
}

/// An axis-aligned box under construction.
#[derive(Copy, Clone)]
struct Bounds {
    lo: Vec3A,
    hi: Vec3A,
}

impl Bounds {
    const EMPTY: Bounds = Bounds {
        lo: Vec3A::splat(f32::INFINITY),
        hi: Vec3A::splat(f32::NEG_INFINITY),
    };

    fn of_triangle(t: &ObvhsTriangle) -> Bounds {
        Bounds {
            lo: t.v0.min(t.v1).min(t.v2),
            hi: t.v0.max(t.v1).max(t.v2),
        }
    }

    fn union(self, o: Bounds) -> Bounds {
        Bounds {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }

    /// The box grown by the pad (see [`PAD_RELATIVE`]).
    fn padded(self) -> Bounds {
        let m = self.lo.abs().max(self.hi.abs()).max_element();
        let pad = Vec3A::splat(m * PAD_RELATIVE + PAD_ABSOLUTE);
        Bounds {
            lo: self.lo - pad,
            hi: self.hi + pad,
        }
    }
}

/// What [`Wide::from_bvh2`] works with.
struct Collapse<'a> {
    bvh2: &'a Bvh2,
    /// Triangles in input order (`bvh2.primitive_indices` values index them).
    tris: &'a [ObvhsTriangle],
    /// Primitives below each Bvh2 node.
    counts: Vec<u32>,
    wide: Wide,
}

impl Collapse<'_> {
    /// Primitives below Bvh2 node `i`, filling `counts` (iteratively: trees can be deep).
    fn count_all(&mut self) {
        let nodes = &self.bvh2.nodes;
        let mut order = Vec::with_capacity(nodes.len());
        let mut stack = vec![0u32];
        while let Some(i) = stack.pop() {
            order.push(i);
            let n = &nodes[i as usize];
            if n.prim_count == 0 {
                stack.push(n.first_index);
                stack.push(n.first_index + 1);
            }
        }
        for &i in order.iter().rev() {
            let n = &nodes[i as usize];
            self.counts[i as usize] = if n.prim_count == 0 {
                self.counts[n.first_index as usize] + self.counts[n.first_index as usize + 1]
            } else {
                n.prim_count
            };
        }
    }

    /// The primitives (positions in BVH primitive order) below Bvh2 node `i`.
    fn prims(&self, i: u32, out: &mut Vec<u32>) {
        let mut stack = vec![i];
        while let Some(i) = stack.pop() {
            let n = &self.bvh2.nodes[i as usize];
            if n.prim_count == 0 {
                stack.push(n.first_index + 1);
                stack.push(n.first_index);
            } else {
                out.extend(n.first_index..n.first_index + n.prim_count);
            }
        }
    }

    fn tri(&self, prim: u32) -> &ObvhsTriangle {
        &self.tris[self.bvh2.primitive_indices[prim as usize] as usize]
    }

    /// A leaf of up to four primitives: its reference and box.
    fn leaf(&mut self, prims: &[u32]) -> (u32, Bounds) {
        debug_assert!(!prims.is_empty() && prims.len() <= LEAF_SIZE);
        let z = [Vec4::ZERO; 3];
        let mut leaf = Tri4 {
            v0: z,
            e1: z,
            e2: z,
            ng: z,
            prim: [0; 4],
        };
        let mut b = Bounds::EMPTY;
        for (lane, &p) in prims.iter().enumerate() {
            let t = *self.tri(p);
            b = b.union(Bounds::of_triangle(&t));
            let rt = obvhs::rt_triangle::RtTriangle::from(&t);
            for axis in 0..3 {
                leaf.v0[axis][lane] = rt.v0[axis];
                leaf.e1[axis][lane] = rt.e1[axis];
                leaf.e2[axis][lane] = rt.e2[axis];
                leaf.ng[axis][lane] = rt.ng[axis];
            }
            leaf.prim[lane] = p;
        }
        let index = self.wide.leaves.len() as u32;
        assert!(index <= LEAF_INDEX, "too many BVH leaves");
        self.wide.leaves.push(leaf);
        (LEAF | ((prims.len() as u32 - 1) << 28) | index, b)
    }

    /// A subtree over `prims` (more than four), for Bvh2 leaves larger than ours: split in
    /// order, four ways.
    fn chunks(&mut self, prims: &[u32], depth: usize) -> (u32, Bounds) {
        if prims.len() <= LEAF_SIZE {
            return self.leaf(prims);
        }
        let step = prims.len().div_ceil(4);
        let parts: Vec<&[u32]> = prims.chunks(step).collect();
        self.node_from(parts.len(), depth, |c, k, depth| c.chunks(parts[k], depth))
    }

    /// A node with `n` children made by `make(collapse, k, depth)`; its reference and box.
    fn node_from(
        &mut self,
        n: usize,
        depth: usize,
        mut make: impl FnMut(&mut Self, usize, usize) -> (u32, Bounds),
    ) -> (u32, Bounds) {
        let index = self.wide.nodes.len();
        let empty = Bounds::EMPTY;
        self.wide.nodes.push(Node4 {
            b: [
                Vec4::splat(empty.lo.x),
                Vec4::splat(empty.hi.x),
                Vec4::splat(empty.lo.y),
                Vec4::splat(empty.hi.y),
                Vec4::splat(empty.lo.z),
                Vec4::splat(empty.hi.z),
            ],
            child: [EMPTY; 4],
        });
        self.wide.stack_need = self.wide.stack_need.max(3 * depth + 4);
        let mut all = Bounds::EMPTY;
        for k in 0..n {
            let (child, b) = make(self, k, depth + 1);
            all = all.union(b);
            let p = b.padded();
            let node = &mut self.wide.nodes[index];
            node.child[k] = child;
            for axis in 0..3 {
                node.b[2 * axis][k] = p.lo[axis];
                node.b[2 * axis + 1][k] = p.hi[axis];
            }
        }
        (index as u32, all)
    }

    /// The wide subtree of Bvh2 node `i`.
    fn subtree(&mut self, i: u32, depth: usize) -> (u32, Bounds) {
        let n = self.bvh2.nodes[i as usize];
        if self.counts[i as usize] as usize <= LEAF_SIZE {
            let mut prims = Vec::with_capacity(LEAF_SIZE);
            self.prims(i, &mut prims);
            return self.leaf(&prims);
        }
        if n.prim_count != 0 {
            let prims: Vec<u32> = (n.first_index..n.first_index + n.prim_count).collect();
            return self.chunks(&prims, depth);
        }
        // Open the largest inner children until there are four (the usual collapse).
        let mut kids = vec![n.first_index, n.first_index + 1];
        while kids.len() < 4 {
            let open = kids
                .iter()
                .enumerate()
                .filter(|&(_, &k)| {
                    let kn = &self.bvh2.nodes[k as usize];
                    kn.prim_count == 0 && self.counts[k as usize] as usize > LEAF_SIZE
                })
                .max_by(|a, b| {
                    let area = |k: u32| self.bvh2.nodes[k as usize].aabb.half_area();
                    area(*a.1).total_cmp(&area(*b.1))
                })
                .map(|(pos, _)| pos);
            let Some(pos) = open else { break };
            let k = kids[pos];
            let first = self.bvh2.nodes[k as usize].first_index;
            kids[pos] = first;
            kids.insert(pos + 1, first + 1);
        }
        self.node_from(kids.len(), depth, |c, k, depth| c.subtree(kids[k], depth))
    }
}

impl Wide {
    /// Collapses `bvh2` (built over `tris`) into a 4-wide BVH; primitives are referred to by
    /// their position in `bvh2.primitive_indices`.
    pub fn from_bvh2(bvh2: &Bvh2, tris: &[ObvhsTriangle]) -> Wide {
        let mut c = Collapse {
            bvh2,
            tris,
            counts: vec![0; bvh2.nodes.len()],
            wide: Wide::default(),
        };
        if bvh2.nodes.is_empty() || bvh2.primitive_indices.is_empty() {
            return c.wide;
        }
        c.count_all();
        // The root is always an inner node (a leaf root goes below a one-child node).
        c.node_from(1, 0, |c, _, depth| c.subtree(0, depth));
        c.wide
    }

    /// Heap bytes of the nodes and leaves.
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(&self.nodes[..]) + std::mem::size_of_val(&self.leaves[..])
    }

    /// The closest hit along `ray` at `0 <= t < ray.tmax`: its primitive (BVH primitive
    /// order) and distance.
    // Not inlined: one copy of the traversal, and profiles show its cost apart.
    #[inline(never)]
    pub fn closest_hit(&self, ray: &Ray) -> Option<(u32, f32)> {
        if self.nodes.is_empty() {
            return None;
        }
        if self.stack_need <= STACK_SMALL {
            self.closest_with(ray, &mut [(0, 0.0); STACK_SMALL])
        } else if self.stack_need <= STACK {
            self.closest_with(ray, &mut [(0, 0.0); STACK])
        } else {
            self.closest_with(ray, &mut vec![(0, 0.0); self.stack_need])
        }
    }

    /// True if nothing lies along `ray` at `0 <= t < ray.tmax`.
    #[inline(never)]
    pub fn unoccluded(&self, ray: &Ray) -> bool {
        if self.nodes.is_empty() {
            return true;
        }
        if self.stack_need <= STACK_SMALL {
            self.unoccluded_with(ray, &mut [0; STACK_SMALL])
        } else if self.stack_need <= STACK {
            self.unoccluded_with(ray, &mut [0; STACK])
        } else {
            self.unoccluded_with(ray, &mut vec![0; self.stack_need])
        }
    }

    #[inline(always)]
    fn closest_with(&self, ray: &Ray, stack: &mut [(u32, f32)]) -> Option<(u32, f32)> {
        let r = Ray4::new(ray);
        let mut tmax = ray.tmax;
        let mut best = None;
        let mut sp = 0;
        let mut cur = 0u32;
        loop {
            if cur & LEAF == 0 {
                let node = &self.nodes[cur as usize];
                let (mut mask, near) = node.hit(&r, tmax);
                if mask != 0 {
                    let near = near.to_array();
                    // The hit children nearest first: sort (at most four) by entry distance
                    // and push all but the nearest, farthest first.
                    let mut hits = [(0u32, 0f32); 4];
                    let mut n = 0;
                    while mask != 0 {
                        let k = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        let mut j = n;
                        while j > 0 && hits[j - 1].1 < near[k] {
                            hits[j] = hits[j - 1];
                            j -= 1;
                        }
                        hits[j] = (node.child[k], near[k]);
                        n += 1;
                    }
                    for &h in &hits[..n - 1] {
                        stack[sp] = h;
                        sp += 1;
                    }
                    cur = hits[n - 1].0;
                    continue;
                }
            } else {
                let leaf = &self.leaves[(cur & LEAF_INDEX) as usize];
                let (mask, t) = leaf.hit(&r, ((cur >> 28) & 3) + 1, tmax);
                if mask != 0 {
                    let t = t.to_array();
                    let mut m = mask;
                    while m != 0 {
                        let k = m.trailing_zeros() as usize;
                        m &= m - 1;
                        if t[k] < tmax {
                            tmax = t[k];
                            best = Some((leaf.prim[k], t[k]));
                        }
                    }
                }
            }
            // Next: the nearest pending child still in front of the closest hit.
            loop {
                if sp == 0 {
                    return best;
                }
                sp -= 1;
                let (c, t) = stack[sp];
                if t <= tmax {
                    cur = c;
                    break;
                }
            }
        }
    }

    #[inline(always)]
    fn unoccluded_with(&self, ray: &Ray, stack: &mut [u32]) -> bool {
        let r = Ray4::new(ray);
        let tmax = ray.tmax;
        let mut sp = 0;
        let mut cur = 0u32;
        loop {
            if cur & LEAF == 0 {
                let node = &self.nodes[cur as usize];
                let (mut mask, _) = node.hit(&r, tmax);
                // Any order does for occlusion: push every hit child.
                while mask != 0 {
                    let k = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    stack[sp] = node.child[k];
                    sp += 1;
                }
            } else {
                let leaf = &self.leaves[(cur & LEAF_INDEX) as usize];
                if leaf.hit(&r, ((cur >> 28) & 3) + 1, tmax).0 != 0 {
                    return false;
                }
            }
            if sp == 0 {
                return true;
            }
            sp -= 1;
            cur = stack[sp];
        }
    }
}
