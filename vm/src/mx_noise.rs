//! MaterialX's noise functions, operation for operation as MaterialX 1.39 computes them
//! (`libraries/stdlib/genglsl/lib/mx_noise.glsl`, itself OSL's `oslnoise.h`), in `f32`:
//! signed Perlin noise with the Jenkins lookup3 integer hash (`mx_bjmix`/`mx_bjfinal`) and
//! MaterialX's scale factors (0.6616 in 2-D, 0.9820 in 3-D), cell noise, fractal noise and
//! Worley noise. Every function follows the GLSL's order of operations and never contracts
//! `a * b + c` into an FMA, so the values are MaterialX's own (`vm/tests/mx_noise.rs` compares
//! them bit for bit with MaterialX's library compiled as C++, `tools/mx_noise_oracle/`).
//!
//! Cell coordinates are `int(floor(x))` as in GLSL; where GLSL leaves the conversion undefined
//! (NaN, beyond ±2^31) it saturates as Rust's `as i32` does: NaN counts as cell 0, ±∞ and
//! huge values as the extreme cells. So Perlin and fractal noise give NaN for a NaN coordinate
//! and NaN or ±∞ for an infinite one (or one past ±2^31, where an octave's position lands:
//! the position in the cell is then huge), cell noise a value of `[0, 1]` for every input, and
//! Worley noise finds no cell for a NaN coordinate (its distances stay at the GLSL's initial
//! 1e6).
//!
//! The lane functions (`*_lanes`) are bit-identical to the one-point functions.

// Indexed loops over equal-length slices are the form LLVM vectorizes most reliably.
#![allow(clippy::needless_range_loop)]

use crate::math::floor_core;

/// The most octaves [`fractal`] sums (MaterialX has no bound; 16 octaves of lacunarity 2 reach
/// features 2^-15 of the base size, far below a pixel).
pub const MAX_OCTAVES: usize = 16;

/// The initial "distance" of a Worley search (`1e6f` in the GLSL), what it returns when no
/// cell is nearer.
pub const WORLEY_FAR: f32 = 1e6;

// ---- the hash ---------------------------------------------------------------------------------

/// `mx_bjmix`: lookup3's `mix` of three words.
#[inline(always)]
fn bjmix(mut a: u32, mut b: u32, mut c: u32) -> (u32, u32, u32) {
    a = a.wrapping_sub(c);
    a ^= c.rotate_left(4);
    c = c.wrapping_add(b);
    b = b.wrapping_sub(a);
    b ^= a.rotate_left(6);
    a = a.wrapping_add(c);
    c = c.wrapping_sub(b);
    c ^= b.rotate_left(8);
    b = b.wrapping_add(a);
    a = a.wrapping_sub(c);
    a ^= c.rotate_left(16);
    c = c.wrapping_add(b);
    b = b.wrapping_sub(a);
    b ^= a.rotate_left(19);
    a = a.wrapping_add(c);
    c = c.wrapping_sub(b);
    c ^= b.rotate_left(4);
    b = b.wrapping_add(a);
    (a, b, c)
}

/// `mx_bjfinal`: lookup3's `final` mix, the hash of three words.
#[inline(always)]
fn bjfinal(mut a: u32, mut b: u32, mut c: u32) -> u32 {
    c ^= b;
    c = c.wrapping_sub(b.rotate_left(14));
    a ^= c;
    a = a.wrapping_sub(c.rotate_left(11));
    b ^= a;
    b = b.wrapping_sub(a.rotate_left(25));
    c ^= b;
    c = c.wrapping_sub(b.rotate_left(16));
    a ^= c;
    a = a.wrapping_sub(c.rotate_left(4));
    b ^= a;
    b = b.wrapping_sub(a.rotate_left(14));
    c ^= b;
    c = c.wrapping_sub(b.rotate_left(24));
    c
}

/// lookup3's initial value for `len` words: `0xdeadbeef + (len << 2) + 13`.
#[inline(always)]
const fn seed(len: u32) -> u32 {
    0xdead_beef_u32.wrapping_add(len << 2).wrapping_add(13)
}

/// `mx_hash_int(x)`.
#[inline(always)]
fn hash1(x: i32) -> u32 {
    let s = seed(1);
    bjfinal(s.wrapping_add(x as u32), s, s)
}

/// `mx_hash_int(x, y)`.
#[inline(always)]
fn hash2(x: i32, y: i32) -> u32 {
    let s = seed(2);
    bjfinal(s.wrapping_add(x as u32), s.wrapping_add(y as u32), s)
}

/// `mx_hash_int(x, y, z)`.
#[inline(always)]
fn hash3(x: i32, y: i32, z: i32) -> u32 {
    let s = seed(3);
    bjfinal(
        s.wrapping_add(x as u32),
        s.wrapping_add(y as u32),
        s.wrapping_add(z as u32),
    )
}

/// `mx_bits_to_01`: `float(bits) / float(0xffffffff)` (the divisor rounds to 2^32).
#[inline(always)]
fn bits_to_01(bits: u32) -> f32 {
    bits as f32 / u32::MAX as f32
}

// ---- lattice, gradients, interpolation ------------------------------------------------------

/// `mx_floor`: `int(floor(x))`, saturating (NaN gives 0).
#[inline(always)]
fn floor_int(x: f32) -> i32 {
    floor_core(x) as i32
}

/// `mx_floorfrac`: the cell and `x - float(cell)`.
#[inline(always)]
fn floorfrac(x: f32) -> (i32, f32) {
    let i = floor_int(x);
    (i, x - i as f32)
}

/// `mx_negate_if`.
#[inline(always)]
fn negate_if(v: f32, b: bool) -> f32 {
    if b {
        -v
    } else {
        v
    }
}

/// `mx_gradient_float(hash, x, y)`: one of the 8 directions (±1, ±2), (±2, ±1).
#[inline(always)]
fn gradient2(hash: u32, x: f32, y: f32) -> f32 {
    let h = hash & 7;
    let u = if h < 4 { x } else { y };
    let v = 2.0 * if h < 4 { y } else { x };
    negate_if(u, h & 1 != 0) + negate_if(v, h & 2 != 0)
}

/// `mx_gradient_float(hash, x, y, z)`: Perlin's cube-edge directions.
#[inline(always)]
fn gradient3(hash: u32, x: f32, y: f32, z: f32) -> f32 {
    let h = hash & 15;
    let u = if h < 8 { x } else { y };
    let v = if h < 4 {
        y
    } else if h == 12 || h == 14 {
        x
    } else {
        z
    };
    negate_if(u, h & 1 != 0) + negate_if(v, h & 2 != 0)
}

/// `mx_gradient_scale2d`.
const SCALE_2D: f32 = 0.6616;
/// `mx_gradient_scale3d`.
const SCALE_3D: f32 = 0.9820;

/// `mx_fade`: 6t⁵ − 15t⁴ + 10t³ as the GLSL writes it.
#[inline(always)]
fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// `mx_bilerp`.
#[inline(always)]
fn bilerp(v: [f32; 4], s: f32, t: f32) -> f32 {
    let s1 = 1.0 - s;
    (1.0 - t) * (v[0] * s1 + v[1] * s) + t * (v[2] * s1 + v[3] * s)
}

/// `mx_trilerp`.
#[inline(always)]
fn trilerp(v: [f32; 8], s: f32, t: f32, r: f32) -> f32 {
    let s1 = 1.0 - s;
    let t1 = 1.0 - t;
    let r1 = 1.0 - r;
    r1 * (t1 * (v[0] * s1 + v[1] * s) + t * (v[2] * s1 + v[3] * s))
        + r * (t1 * (v[4] * s1 + v[5] * s) + t * (v[6] * s1 + v[7] * s))
}

// ---- Perlin noise -----------------------------------------------------------------------------

/// `mx_perlin_noise_float(vec2)`, written out corner by corner (straight-line code, which the
/// lane loops vectorize).
#[inline(always)]
fn perlin2(x: f32, y: f32) -> f32 {
    let (ix, fx) = floorfrac(x);
    let (iy, fy) = floorfrac(y);
    let (u, v) = (fade(fx), fade(fy));
    let (jx, jy) = (ix.wrapping_add(1), iy.wrapping_add(1));
    let (gx, gy) = (fx - 1.0, fy - 1.0);
    let g = [
        gradient2(hash2(ix, iy), fx, fy),
        gradient2(hash2(jx, iy), gx, fy),
        gradient2(hash2(ix, jy), fx, gy),
        gradient2(hash2(jx, jy), gx, gy),
    ];
    SCALE_2D * bilerp(g, u, v)
}

/// `mx_perlin_noise_float(vec3)`.
#[inline(always)]
fn perlin3(x: f32, y: f32, z: f32) -> f32 {
    let (ix, fx) = floorfrac(x);
    let (iy, fy) = floorfrac(y);
    let (iz, fz) = floorfrac(z);
    let (u, v, w) = (fade(fx), fade(fy), fade(fz));
    let (jx, jy, jz) = (ix.wrapping_add(1), iy.wrapping_add(1), iz.wrapping_add(1));
    let (gx, gy, gz) = (fx - 1.0, fy - 1.0, fz - 1.0);
    let g = [
        gradient3(hash3(ix, iy, iz), fx, fy, fz),
        gradient3(hash3(jx, iy, iz), gx, fy, fz),
        gradient3(hash3(ix, jy, iz), fx, gy, fz),
        gradient3(hash3(jx, jy, iz), gx, gy, fz),
        gradient3(hash3(ix, iy, jz), fx, fy, gz),
        gradient3(hash3(jx, iy, jz), gx, fy, gz),
        gradient3(hash3(ix, jy, jz), fx, gy, gz),
        gradient3(hash3(jx, jy, jz), gx, gy, gz),
    ];
    SCALE_3D * trilerp(g, u, v, w)
}

/// Channel `c` (0, 1, 2) of `mx_hash_vec3`: byte `c` of the hash (three 8-bit hashes from
/// one).
#[inline(always)]
fn byte(h: u32, c: u32) -> u32 {
    (h >> (8 * c)) & 0xff
}

/// Channel `c` of `mx_perlin_noise_vec3(vec2)`: the three channels come from the three low
/// bytes of one hash (`mx_hash_vec3`; `mx_bilerp` of vectors is the scalar one per
/// component).
#[inline(always)]
fn perlin_vec3_2(x: f32, y: f32, c: u32) -> f32 {
    let (ix, fx) = floorfrac(x);
    let (iy, fy) = floorfrac(y);
    let (u, v) = (fade(fx), fade(fy));
    let (jx, jy) = (ix.wrapping_add(1), iy.wrapping_add(1));
    let (gx, gy) = (fx - 1.0, fy - 1.0);
    let g = [
        gradient2(byte(hash2(ix, iy), c), fx, fy),
        gradient2(byte(hash2(jx, iy), c), gx, fy),
        gradient2(byte(hash2(ix, jy), c), fx, gy),
        gradient2(byte(hash2(jx, jy), c), gx, gy),
    ];
    SCALE_2D * bilerp(g, u, v)
}

/// Channel `c` of `mx_perlin_noise_vec3(vec3)`.
#[inline(always)]
fn perlin_vec3_3(x: f32, y: f32, z: f32, c: u32) -> f32 {
    let (ix, fx) = floorfrac(x);
    let (iy, fy) = floorfrac(y);
    let (iz, fz) = floorfrac(z);
    let (u, v, w) = (fade(fx), fade(fy), fade(fz));
    let (jx, jy, jz) = (ix.wrapping_add(1), iy.wrapping_add(1), iz.wrapping_add(1));
    let (gx, gy, gz) = (fx - 1.0, fy - 1.0, fz - 1.0);
    let g = [
        gradient3(byte(hash3(ix, iy, iz), c), fx, fy, fz),
        gradient3(byte(hash3(jx, iy, iz), c), gx, fy, fz),
        gradient3(byte(hash3(ix, jy, iz), c), fx, gy, fz),
        gradient3(byte(hash3(jx, jy, iz), c), gx, gy, fz),
        gradient3(byte(hash3(ix, iy, jz), c), fx, fy, gz),
        gradient3(byte(hash3(jx, iy, jz), c), gx, fy, gz),
        gradient3(byte(hash3(ix, jy, jz), c), fx, gy, gz),
        gradient3(byte(hash3(jx, jy, jz), c), gx, gy, gz),
    ];
    SCALE_3D * trilerp(g, u, v, w)
}

// ---- cell noise -------------------------------------------------------------------------------

/// `mx_cell_noise_float(float)`.
#[inline(always)]
fn cell1(x: f32) -> f32 {
    bits_to_01(hash1(floor_int(x)))
}

/// `mx_cell_noise_float(vec2)`.
#[inline(always)]
fn cell2(x: f32, y: f32) -> f32 {
    bits_to_01(hash2(floor_int(x), floor_int(y)))
}

/// `mx_cell_noise_float(vec3)`.
#[inline(always)]
fn cell3(x: f32, y: f32, z: f32) -> f32 {
    bits_to_01(hash3(floor_int(x), floor_int(y), floor_int(z)))
}

/// `mx_cell_noise_vec3(vec2)`: `hash(ix, iy, 0)`, `hash(ix, iy, 1)`, `hash(ix, iy, 2)`.
#[inline(always)]
fn cell_vec3_2(x: f32, y: f32) -> [f32; 3] {
    let (ix, iy) = (floor_int(x), floor_int(y));
    [0, 1, 2].map(|c| bits_to_01(hash3(ix, iy, c)))
}

/// `mx_cell_noise_vec3(vec3)`: one `mx_bjmix` of the cell (as for four words), then three
/// finals with the first word counted up.
#[inline(always)]
fn cell_vec3_3(x: f32, y: f32, z: f32) -> [f32; 3] {
    let s = seed(4);
    let (a, b, c) = bjmix(
        s.wrapping_add(floor_int(x) as u32),
        s.wrapping_add(floor_int(y) as u32),
        s.wrapping_add(floor_int(z) as u32),
    );
    [0, 1, 2].map(|k| bits_to_01(bjfinal(a.wrapping_add(k), b, c)))
}

// ---- Worley noise -----------------------------------------------------------------------------

/// `mx_worley_distance`'s metric of the difference `d` between a feature point and the
/// position: 2 Manhattan, 3 Chebyshev, else (0 Euclidean, 1 its square) the squared length
/// (`dot(diff, diff)`). All three are computed and one chosen, so that lanes of different
/// metrics vectorize; each is the GLSL's expression.
#[inline(always)]
fn metric_of<const D: usize>(d: [f32; D], metric: f32) -> f32 {
    let mut manhattan = d[0].abs();
    let mut chebyshev = d[0].abs();
    let mut squared = d[0] * d[0];
    for &x in &d[1..] {
        manhattan += x.abs();
        // GLSL's max(a, b).
        chebyshev = if chebyshev < x.abs() {
            x.abs()
        } else {
            chebyshev
        };
        squared += x * x;
    }
    if metric == 2.0 {
        manhattan
    } else if metric == 3.0 {
        chebyshev
    } else {
        squared
    }
}

/// `(v - 0.5) * jitter + 0.5`, the GLSL's `off -= 0.5; off *= jitter; off += 0.5`.
#[inline(always)]
fn jittered(v: f32, jitter: f32) -> f32 {
    (v - 0.5) * jitter + 0.5
}

/// `mx_cell_noise_vec3` of a 2-D or 3-D position.
#[inline(always)]
fn cell_vec3_of<const D: usize>(q: [f32; D]) -> [f32; 3] {
    if D == 2 {
        cell_vec3_2(q[0], q[1])
    } else {
        cell_vec3_3(q[0], q[1], q[D - 1])
    }
}

/// `mx_cell_noise_float` of a 2-D or 3-D position.
#[inline(always)]
fn cell_of<const D: usize>(q: [f32; D]) -> f32 {
    if D == 2 {
        cell2(q[0], q[1])
    } else {
        cell3(q[0], q[1], q[D - 1])
    }
}

/// Lanes per block of the Worley lane functions (their scratch size).
const WORLEY_BLOCK: usize = 64;

/// `mx_worley_noise_float` (`C` = 1) or `mx_worley_noise_vec3` (`C` = 3) of `D`-dimensional
/// positions over lanes. The search runs cell by cell for all the lanes of a block, in the
/// GLSL's loop order (x outermost), each lane keeping its three smallest distances and the
/// offset of the nearest feature point (`minpos`). The GLSL's `if (dist < sqdist.x) … else
/// if (dist < sqdist.y) … else if (dist < sqdist.z)` chain is written as selects: the
/// distances stay sorted (they start equal, and each insertion keeps the order), so `dist <
/// sqdist.x` implies the other two tests, and a NaN distance changes nothing.
#[inline(always)]
fn worley_blocks<const D: usize, const C: usize>(
    p: [&[f32]; 3],
    jitter: &[f32],
    style: &[f32],
    metric: &[f32],
    out: [&mut [f32]; C],
) {
    let n = out[0].len();
    let (jitter, style, metric) = (&jitter[..n], &style[..n], &metric[..n]);
    let mut start = 0;
    while start < n {
        let len = WORLEY_BLOCK.min(n - start);
        let lanes = start..start + len;
        let mut cell = [[0i32; WORLEY_BLOCK]; D];
        let mut local = [[0.0f32; WORLEY_BLOCK]; D];
        for d in 0..D {
            let src = &p[d][lanes.clone()];
            for i in 0..len {
                (cell[d][i], local[d][i]) = floorfrac(src[i]);
            }
        }
        let (jitter, metric, style) = (
            &jitter[lanes.clone()],
            &metric[lanes.clone()],
            &style[lanes.clone()],
        );
        let mut dist = [[WORLEY_FAR; WORLEY_BLOCK]; 3];
        let mut nearest = [[0.0f32; WORLEY_BLOCK]; D];
        for o in 0..3usize.pow(D as u32) {
            // The neighbour's offset, -1..=1 per axis, the first axis the outermost loop.
            let off: [i32; D] =
                core::array::from_fn(|d| (o / 3usize.pow((D - 1 - d) as u32) % 3) as i32 - 1);
            for i in 0..len {
                // mx_worley_cell_position: the cell noise at vec(off + cell), jittered, as an
                // offset from the position's cell.
                let q: [f32; D] = core::array::from_fn(|d| off[d].wrapping_add(cell[d][i]) as f32);
                let noise = cell_vec3_of(q);
                let diff: [f32; D] = core::array::from_fn(|d| {
                    (off[d] as f32 + jittered(noise[d], jitter[i])) - local[d][i]
                });
                let x = metric_of(diff, metric[i]);
                let [s0, s1, s2] = [dist[0][i], dist[1][i], dist[2][i]];
                let (lt0, lt1, lt2) = (x < s0, x < s1, x < s2);
                dist[2][i] = if lt1 {
                    s1
                } else if lt2 {
                    x
                } else {
                    s2
                };
                dist[1][i] = if lt0 {
                    s0
                } else if lt1 {
                    x
                } else {
                    s1
                };
                dist[0][i] = if lt0 { x } else { s0 };
                for d in 0..D {
                    nearest[d][i] = if lt0 { diff[d] } else { nearest[d][i] };
                }
            }
        }
        for i in 0..len {
            // Style 1: the cell noise at `minpos + p`; else the distances, square roots for
            // metric 0.
            let at: [f32; D] = core::array::from_fn(|d| nearest[d][i] + p[d][start + i]);
            let solid = style[i] == 1.0;
            let root = metric[i] == 0.0;
            let distance = |c: usize| {
                if root {
                    dist[c][i].sqrt()
                } else {
                    dist[c][i]
                }
            };
            if C == 1 {
                out[0][start + i] = if solid { cell_of(at) } else { distance(0) };
            } else {
                let v = cell_vec3_of(at);
                for c in 0..C {
                    out[c][start + i] = if solid { v[c] } else { distance(c) };
                }
            }
        }
        start += len;
    }
}

// ---- lane functions ---------------------------------------------------------------------------

/// Dimensions of a position: 2 or 3 (anything else counts as the nearest).
#[inline(always)]
fn planar(dims: usize) -> bool {
    dims <= 2
}

/// `mx_perlin_noise_float` over lanes: `out[i]` is the noise at `(p[0][i], p[1][i])` for
/// `dims` 2 (or less), at `(p[0][i], p[1][i], p[2][i])` for 3 (or more). Only the slices used
/// are read; each must be at least as long as `out`.
#[inline(always)]
pub fn perlin_lanes(p: [&[f32]; 3], dims: usize, out: &mut [f32]) {
    let n = out.len();
    if planar(dims) {
        let (x, y) = (&p[0][..n], &p[1][..n]);
        for i in 0..n {
            out[i] = perlin2(x[i], y[i]);
        }
    } else {
        let (x, y, z) = (&p[0][..n], &p[1][..n], &p[2][..n]);
        for i in 0..n {
            out[i] = perlin3(x[i], y[i], z[i]);
        }
    }
}

/// `mx_perlin_noise_vec3` over lanes, into the three component slices of `out` (of equal
/// length). `p` and `dims` as in [`perlin_lanes`].
#[inline(always)]
pub fn perlin_vec3_lanes(p: [&[f32]; 3], dims: usize, out: [&mut [f32]; 3]) {
    // One channel at a time: each loop is the float noise's, on another byte of the hash
    // (recomputing the hashes costs less than a loop that does not vectorize).
    for (c, o) in (0u32..).zip(out) {
        let n = o.len();
        if planar(dims) {
            let (x, y) = (&p[0][..n], &p[1][..n]);
            for i in 0..n {
                o[i] = perlin_vec3_2(x[i], y[i], c);
            }
        } else {
            let (x, y, z) = (&p[0][..n], &p[1][..n], &p[2][..n]);
            for i in 0..n {
                o[i] = perlin_vec3_3(x[i], y[i], z[i], c);
            }
        }
    }
}

/// `mx_cell_noise_float` over lanes, of `dims` 1, 2 or 3 coordinates (0 counts as 1, more than
/// 3 as 3). Only the slices used are read; each must be at least as long as `out`.
#[inline(always)]
pub fn cell_lanes(p: [&[f32]; 3], dims: usize, out: &mut [f32]) {
    let n = out.len();
    match dims {
        0 | 1 => {
            let x = &p[0][..n];
            for i in 0..n {
                out[i] = cell1(x[i]);
            }
        }
        2 => {
            let (x, y) = (&p[0][..n], &p[1][..n]);
            for i in 0..n {
                out[i] = cell2(x[i], y[i]);
            }
        }
        _ => {
            let (x, y, z) = (&p[0][..n], &p[1][..n], &p[2][..n]);
            for i in 0..n {
                out[i] = cell3(x[i], y[i], z[i]);
            }
        }
    }
}

/// Lanes processed per block of the fractal lane functions (their scratch size).
const FRACTAL_BLOCK: usize = 64;

/// The octaves a lane sums: the GLSL's `for (int i = 0; i < octaves; ++i)` for a count held
/// as a float, at most [`MAX_OCTAVES`] (NaN sums none).
#[inline(always)]
fn octave_count(octaves: f32) -> usize {
    (0..MAX_OCTAVES)
        .take_while(|&i| (i as f32) < octaves)
        .count()
}

/// The fractal sum over lanes, `C` channels: `result += amplitude * noise(p); amplitude *=
/// diminish; p *= lacunarity`, octave by octave for every lane of a block, each lane adding
/// only its own octaves (a lane that has stopped keeps its state, so each lane's value is
/// that of its own loop).
#[inline(always)]
fn fractal_blocks<const C: usize>(
    p: [&[f32]; 3],
    dims: usize,
    octaves: &[f32],
    lacunarity: &[f32],
    diminish: &[f32],
    out: [&mut [f32]; C],
) {
    let n = out[0].len();
    let dims = if planar(dims) { 2 } else { 3 };
    let mut start = 0;
    while start < n {
        let len = FRACTAL_BLOCK.min(n - start);
        let mut count = [0usize; FRACTAL_BLOCK];
        let mut most = 0;
        let mut pos = [[0.0f32; FRACTAL_BLOCK]; 3];
        let mut amplitude = [1.0f32; FRACTAL_BLOCK];
        let mut sum = [[0.0f32; FRACTAL_BLOCK]; C];
        for i in 0..len {
            count[i] = octave_count(octaves[start + i]);
            most = most.max(count[i]);
            for d in 0..dims {
                pos[d][i] = p[d][start + i];
            }
        }
        let mut value = [[0.0f32; FRACTAL_BLOCK]; 3];
        for octave in 0..most {
            let src = [&pos[0][..len], &pos[1][..len], &pos[2][..len]];
            let [v0, v1, v2] = &mut value;
            if C == 1 {
                perlin_lanes(src, dims, &mut v0[..len]);
            } else {
                perlin_vec3_lanes(src, dims, [&mut v0[..len], &mut v1[..len], &mut v2[..len]]);
            }
            for i in 0..len {
                if octave < count[i] {
                    for c in 0..C {
                        sum[c][i] += amplitude[i] * value[c][i];
                    }
                    amplitude[i] *= diminish[start + i];
                    for d in 0..dims {
                        pos[d][i] *= lacunarity[start + i];
                    }
                }
            }
        }
        for c in 0..C {
            out[c][start..start + len].copy_from_slice(&sum[c][..len]);
        }
        start += len;
    }
}

/// `mx_fractal2d_noise_float` / `mx_fractal3d_noise_float` over lanes: the sum of
/// `octaves[i]` octaves (see [`fractal`]) of [`perlin_lanes`]' noise. `octaves`,
/// `lacunarity` and `diminish` must be at least as long as `out`; `p` and `dims` as in
/// [`perlin_lanes`].
#[inline(always)]
pub fn fractal_lanes(
    p: [&[f32]; 3],
    dims: usize,
    octaves: &[f32],
    lacunarity: &[f32],
    diminish: &[f32],
    out: &mut [f32],
) {
    fractal_blocks::<1>(p, dims, octaves, lacunarity, diminish, [out]);
}

/// `mx_fractal2d_noise_vec3` / `mx_fractal3d_noise_vec3` over lanes, into three component
/// slices of equal length; otherwise as [`fractal_lanes`].
#[inline(always)]
pub fn fractal_vec3_lanes(
    p: [&[f32]; 3],
    dims: usize,
    octaves: &[f32],
    lacunarity: &[f32],
    diminish: &[f32],
    out: [&mut [f32]; 3],
) {
    fractal_blocks::<3>(p, dims, octaves, lacunarity, diminish, out);
}

/// `mx_worley_noise_float(p, jitter, style, metric)` over lanes: the distance to the nearest
/// feature point (one per cell, at the cell's noise scaled by `jitter` about the cell's
/// centre) for `style` 0, the cell noise of the nearest point's cell for `style` 1; metric 0
/// Euclidean, 1 its square, 2 Manhattan, 3 Chebyshev. `jitter`, `style` and `metric` must
/// be at least as long as `out`; `p` and `dims` as in [`perlin_lanes`].
#[inline(always)]
pub fn worley_lanes(
    p: [&[f32]; 3],
    dims: usize,
    jitter: &[f32],
    style: &[f32],
    metric: &[f32],
    out: &mut [f32],
) {
    if planar(dims) {
        worley_blocks::<2, 1>(p, jitter, style, metric, [out]);
    } else {
        worley_blocks::<3, 1>(p, jitter, style, metric, [out]);
    }
}

/// `mx_worley_noise_vec3(p, jitter, style, metric)` over lanes, into three component slices
/// of equal length: the three smallest distances (`style` 0) or the three-channel cell noise
/// of the nearest point's cell (`style` 1). `mx_worley_noise_vec2` is the first two (the
/// same updates of the two nearest, the same cell noise). Otherwise as [`worley_lanes`].
#[inline(always)]
pub fn worley_vec3_lanes(
    p: [&[f32]; 3],
    dims: usize,
    jitter: &[f32],
    style: &[f32],
    metric: &[f32],
    out: [&mut [f32]; 3],
) {
    if planar(dims) {
        worley_blocks::<2, 3>(p, jitter, style, metric, out);
    } else {
        worley_blocks::<3, 3>(p, jitter, style, metric, out);
    }
}

// ---- one point --------------------------------------------------------------------------------

/// The slices of one point, for the lane functions.
fn one(p: &[f32; 3]) -> [&[f32]; 3] {
    [&p[0..1], &p[1..2], &p[2..3]]
}

/// `mx_perlin_noise_float` at one point of `dims` (2 or 3) coordinates; bit-identical to
/// [`perlin_lanes`].
pub fn perlin(p: [f32; 3], dims: usize) -> f32 {
    let mut out = [0.0];
    perlin_lanes(one(&p), dims, &mut out);
    out[0]
}

/// `mx_perlin_noise_vec3` at one point; bit-identical to [`perlin_vec3_lanes`].
pub fn perlin_vec3(p: [f32; 3], dims: usize) -> [f32; 3] {
    let mut out = [[0.0]; 3];
    let [a, b, c] = &mut out;
    perlin_vec3_lanes(one(&p), dims, [a, b, c]);
    out.map(|v| v[0])
}

/// `mx_cell_noise_float` at one point of `dims` (1 to 3) coordinates; bit-identical to
/// [`cell_lanes`].
pub fn cell(p: [f32; 3], dims: usize) -> f32 {
    let mut out = [0.0];
    cell_lanes(one(&p), dims, &mut out);
    out[0]
}

/// `mx_fractal2d/3d_noise_float(p, octaves, lacunarity, diminish)` at one point: Σ over the
/// octaves `i` of `diminish^i · perlin(lacunarity^i · p)` as the GLSL's loop accumulates it
/// (the first octave weighted 1), the loop running while `i < octaves`, at most
/// [`MAX_OCTAVES`] times; bit-identical to [`fractal_lanes`].
pub fn fractal(p: [f32; 3], dims: usize, octaves: f32, lacunarity: f32, diminish: f32) -> f32 {
    let mut out = [0.0];
    fractal_lanes(
        one(&p),
        dims,
        &[octaves],
        &[lacunarity],
        &[diminish],
        &mut out,
    );
    out[0]
}

/// `mx_fractal2d/3d_noise_vec3` at one point; bit-identical to [`fractal_vec3_lanes`].
pub fn fractal_vec3(
    p: [f32; 3],
    dims: usize,
    octaves: f32,
    lacunarity: f32,
    diminish: f32,
) -> [f32; 3] {
    let mut out = [[0.0]; 3];
    let [a, b, c] = &mut out;
    fractal_vec3_lanes(
        one(&p),
        dims,
        &[octaves],
        &[lacunarity],
        &[diminish],
        [a, b, c],
    );
    out.map(|v| v[0])
}

/// `mx_worley_noise_float` at one point; bit-identical to [`worley_lanes`].
pub fn worley(p: [f32; 3], dims: usize, jitter: f32, style: f32, metric: f32) -> f32 {
    let mut out = [0.0];
    worley_lanes(one(&p), dims, &[jitter], &[style], &[metric], &mut out);
    out[0]
}

/// `mx_worley_noise_vec3` at one point; bit-identical to [`worley_vec3_lanes`].
pub fn worley_vec3(p: [f32; 3], dims: usize, jitter: f32, style: f32, metric: f32) -> [f32; 3] {
    let mut out = [[0.0]; 3];
    let [a, b, c] = &mut out;
    worley_vec3_lanes(one(&p), dims, &[jitter], &[style], &[metric], [a, b, c]);
    out.map(|v| v[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hash_is_lookup3s() {
        // lookup3's initial value for one word: 0xdeadbeef + (1 << 2) + 13.
        assert_eq!(seed(1), 0xdead_bf00);
        assert_eq!(hash1(0), bjfinal(seed(1), seed(1), seed(1)));
        // Rotations are circular.
        assert_eq!(0x8000_0001u32.rotate_left(4), 0x18);
    }

    #[test]
    fn noise_vanishes_on_the_lattice_and_cell_noise_is_constant_per_cell() {
        for &(x, y, z) in &[(0.0, 0.0, 0.0), (3.0, -7.0, 12.0), (-1.0, 1.0, -1.0)] {
            assert_eq!(perlin([x, y, 0.0], 2), 0.0);
            assert_eq!(perlin([x, y, z], 3), 0.0);
            assert_eq!(perlin_vec3([x, y, z], 3), [0.0; 3]);
        }
        assert_eq!(cell([2.1, 3.9, 0.0], 2), cell([2.9, 3.0, 0.0], 2));
        assert_ne!(cell([2.1, 3.9, 0.0], 2), cell([3.1, 3.9, 0.0], 2));
        let c = cell([-0.5, 0.25, 7.5], 3);
        assert!((0.0..=1.0).contains(&c));
    }

    #[test]
    fn octave_counts_follow_the_loop_test() {
        assert_eq!(octave_count(3.0), 3);
        assert_eq!(octave_count(0.0), 0);
        assert_eq!(octave_count(-2.0), 0);
        assert_eq!(octave_count(2.5), 3);
        assert_eq!(octave_count(f32::NAN), 0);
        assert_eq!(octave_count(1e9), MAX_OCTAVES);
        let p = [0.3, 1.7, -2.2];
        assert_eq!(fractal(p, 3, 1.0, 2.0, 0.5), perlin(p, 3));
        assert_eq!(fractal(p, 3, 0.0, 2.0, 0.5), 0.0);
    }
}
