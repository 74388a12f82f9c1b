//! Gradient noise (improved-Perlin style) in 1, 2 and 3 dimensions, and fbm.
//!
//! The lattice gradients come from an integer hash of the cell coordinates instead of a
//! permutation table, so the lane loops need no gathers and vectorize. Lattice coordinates wrap
//! with period 2^22 in every axis (invisible in practice: at that magnitude an `f32` has a
//! resolution of 0.5), which keeps the hash input exact and the result finite for every finite
//! input, including 1e30. Coordinates of ±∞ behave like lattice points (finite result); a NaN
//! coordinate gives NaN.
//!
//! Properties (tested in `vm/tests/math_noise.rs`):
//! - zero at every lattice point, C² continuous (quintic fade), deterministic;
//! - range: 1-D and 2-D are bounded by [−1, 1] by construction (gradient magnitudes ≤ 2 in 1-D;
//!   length-√2 gradients in 2-D); 3-D uses the 12 edge gradients of improved Perlin noise and
//!   reaches about ±1.03 (hill-climbed maximum 1.029; tests assert ≤ 1.04; see `docs/math.md`).
//! - [`noise`] and [`fbm`] are bit-identical to their lane versions.

// Indexed loops over equal-length slices are the form LLVM vectorizes most reliably.
#![allow(clippy::needless_range_loop)]

use crate::math::floor_core;

/// Lattice period (2^22) in every axis.
pub const LATTICE_PERIOD: f32 = 4_194_304.0;
const LATTICE_MASK: u32 = (1 << 22) - 1;
/// 2^23: `f32` values at least this large are integers.
const F32_INTEGRAL: f32 = 8_388_608.0;
/// fbm never sums more octaves than this.
pub const MAX_OCTAVES: usize = 16;

/// Cell index (wrapped to [0, 2^22)) and the position inside the cell, in [0, 1].
#[inline(always)]
fn lattice(x: f32) -> (u32, f32) {
    let cell = floor_core(x);
    // ±∞ − ±∞ is NaN: treat infinities as lattice points; NaN stays NaN.
    let frac = if x.abs() == f32::INFINITY {
        0.0
    } else {
        x - cell
    };
    // Exact: cell is an integer, the wrapped value an integer below 2^22.
    let wrapped = cell - LATTICE_PERIOD * floor_core(cell * (1.0 / LATTICE_PERIOD));
    let wrapped = if (0.0..LATTICE_PERIOD).contains(&wrapped) {
        wrapped
    } else {
        0.0
    };
    // The integer value of `wrapped` without a saturating float→int cast.
    let index = (wrapped + F32_INTEGRAL).to_bits() & 0x7f_ffff;
    (index, frac)
}

/// The next lattice index, wrapping with the period.
#[inline(always)]
fn next(index: u32) -> u32 {
    index.wrapping_add(1) & LATTICE_MASK
}

/// Hash of a lattice point: a multiplicative combination then the "lowbias32" finalizer
/// (Chris Wellons' hash-prospector), whose high bits select the gradient.
#[inline(always)]
fn hash(x: u32, y: u32, z: u32) -> u32 {
    let mut h = x
        .wrapping_mul(0x8da6_b343)
        .wrapping_add(y.wrapping_mul(0xd816_3841))
        .wrapping_add(z.wrapping_mul(0xcb1a_b31f));
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846c_a68b);
    h ^= h >> 16;
    h
}

/// Flip the sign of `v` when `bit` (already in position 31) is set.
#[inline(always)]
fn flip(v: f32, bit: u32) -> f32 {
    f32::from_bits(v.to_bits() ^ bit)
}

/// 1-D gradient: slope ±(1 + h mod 16)/8 ∈ ±[1/8, 2].
#[inline(always)]
fn grad1(h: u32, x: f32) -> f32 {
    let g = h >> 27;
    let magnitude = (f32::from_bits(0x4b00_0000 | (g & 15)) - F32_INTEGRAL + 1.0) * 0.125;
    flip(magnitude * x, (g & 16) << 27)
}

/// 2-D gradient: one of 8 directions of length √2 (the diagonals and the axes).
#[inline(always)]
fn grad2(h: u32, x: f32, y: f32) -> f32 {
    let g = h >> 29;
    let sx = flip(x, (g & 1) << 31);
    let sy = flip(y, (g & 2) << 30);
    let diagonal = sx + sy;
    let axis = core::f32::consts::SQRT_2
        * if g & 2 == 0 {
            sx
        } else {
            flip(y, (g & 1) << 31)
        };
    if g & 4 == 0 {
        diagonal
    } else {
        axis
    }
}

/// 3-D gradient: Perlin's 12 cube-edge directions (16 codes, 4 repeated), without branches.
#[inline(always)]
fn grad3(h: u32, x: f32, y: f32, z: f32) -> f32 {
    let g = h >> 28;
    let u = if g & 8 == 0 { x } else { y };
    let v = if g & 12 == 0 {
        y
    } else if g & 13 == 12 {
        x
    } else {
        z
    };
    flip(u, (g & 1) << 31) + flip(v, (g & 2) << 30)
}

/// Quintic fade 6t⁵ − 15t⁴ + 10t³.
#[inline(always)]
fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

#[inline(always)]
fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + t * (b - a)
}

#[inline(always)]
fn noise1(x: f32) -> f32 {
    let (ix, fx) = lattice(x);
    let n0 = grad1(hash(ix, 0, 0), fx);
    let n1 = grad1(hash(next(ix), 0, 0), fx - 1.0);
    lerp(n0, n1, fade(fx))
}

#[inline(always)]
fn noise2(x: f32, y: f32) -> f32 {
    let (ix, fx) = lattice(x);
    let (iy, fy) = lattice(y);
    let (jx, jy) = (next(ix), next(iy));
    let (gx, gy) = (fx - 1.0, fy - 1.0);
    let n00 = grad2(hash(ix, iy, 0), fx, fy);
    let n10 = grad2(hash(jx, iy, 0), gx, fy);
    let n01 = grad2(hash(ix, jy, 0), fx, gy);
    let n11 = grad2(hash(jx, jy, 0), gx, gy);
    let u = fade(fx);
    lerp(lerp(n00, n10, u), lerp(n01, n11, u), fade(fy))
}

#[inline(always)]
fn noise3(x: f32, y: f32, z: f32) -> f32 {
    let (ix, fx) = lattice(x);
    let (iy, fy) = lattice(y);
    let (iz, fz) = lattice(z);
    let (jx, jy, jz) = (next(ix), next(iy), next(iz));
    let (gx, gy, gz) = (fx - 1.0, fy - 1.0, fz - 1.0);
    let n000 = grad3(hash(ix, iy, iz), fx, fy, fz);
    let n100 = grad3(hash(jx, iy, iz), gx, fy, fz);
    let n010 = grad3(hash(ix, jy, iz), fx, gy, fz);
    let n110 = grad3(hash(jx, jy, iz), gx, gy, fz);
    let n001 = grad3(hash(ix, iy, jz), fx, fy, gz);
    let n101 = grad3(hash(jx, iy, jz), gx, fy, gz);
    let n011 = grad3(hash(ix, jy, jz), fx, gy, gz);
    let n111 = grad3(hash(jx, jy, jz), gx, gy, gz);
    let (u, v, w) = (fade(fx), fade(fy), fade(fz));
    let y0 = lerp(lerp(n000, n100, u), lerp(n010, n110, u), v);
    let y1 = lerp(lerp(n001, n101, u), lerp(n011, n111, u), v);
    lerp(y0, y1, w)
}

/// Gradient noise over lanes: `out[i] = noise([p[0][i], p[1][i], p[2][i]], dims)`.
/// `dims` is clamped to 1..=3; only the first `dims` coordinate slices are read (the others may
/// be empty). Each used slice must be at least as long as `out`.
#[inline(always)]
pub fn noise_lanes(p: [&[f32]; 3], dims: usize, out: &mut [f32]) {
    let n = out.len();
    match dims {
        0 | 1 => {
            let x = &p[0][..n];
            for i in 0..n {
                out[i] = noise1(x[i]);
            }
        }
        2 => {
            let (x, y) = (&p[0][..n], &p[1][..n]);
            for i in 0..n {
                out[i] = noise2(x[i], y[i]);
            }
        }
        _ => {
            let (x, y, z) = (&p[0][..n], &p[1][..n], &p[2][..n]);
            for i in 0..n {
                out[i] = noise3(x[i], y[i], z[i]);
            }
        }
    }
}

/// Lanes processed per block of [`fbm_lanes`] (its scratch size).
const FBM_BLOCK: usize = 64;

/// Fractal Brownian motion over lanes: Σ_{o < n} 2^−(o+1) · noise(2^o · p), with
/// n = trunc(clamp(`octaves[i]`, 0, 16)) per lane (NaN octaves count as 0; zero octaves give +0).
/// Lacunarity 2 and gain 1/2, so the result stays within the noise range. `dims` as in
/// [`noise_lanes`]; `octaves` must be at least as long as `out`.
#[inline(always)]
pub fn fbm_lanes(p: [&[f32]; 3], dims: usize, octaves: &[f32], out: &mut [f32]) {
    let dims = dims.clamp(1, 3);
    let n = out.len();
    let octaves = &octaves[..n];
    for (block, out) in out.chunks_mut(FBM_BLOCK).enumerate() {
        let start = block * FBM_BLOCK;
        let len = out.len();
        let mut count = [0.0f32; FBM_BLOCK];
        let mut most = 0.0f32;
        for i in 0..len {
            let o = octaves[start + i];
            let o = if o > MAX_OCTAVES as f32 {
                MAX_OCTAVES as f32
            } else if o > 0.0 {
                o
            } else {
                0.0
            };
            count[i] = floor_core(o);
            most = if count[i] > most { count[i] } else { most };
            out[i] = 0.0;
        }
        let mut scaled = [[0.0f32; FBM_BLOCK]; 3];
        let mut value = [0.0f32; FBM_BLOCK];
        let (mut frequency, mut amplitude) = (1.0f32, 0.5f32);
        let mut octave = 0.0f32;
        while octave < most {
            for d in 0..dims {
                let src = &p[d][start..start + len];
                for i in 0..len {
                    scaled[d][i] = src[i] * frequency;
                }
            }
            noise_lanes(
                [&scaled[0][..len], &scaled[1][..len], &scaled[2][..len]],
                dims,
                &mut value[..len],
            );
            for i in 0..len {
                out[i] = if octave < count[i] {
                    out[i] + amplitude * value[i]
                } else {
                    out[i]
                };
            }
            frequency *= 2.0;
            amplitude *= 0.5;
            octave += 1.0;
        }
    }
}

/// Gradient noise at one point; bit-identical to [`noise_lanes`]. Only the first `dims`
/// coordinates are used (`dims` clamped to 1..=3).
pub fn noise(p: [f32; 3], dims: usize) -> f32 {
    let mut out = [0.0];
    noise_lanes([&p[0..1], &p[1..2], &p[2..3]], dims, &mut out);
    out[0]
}

/// fbm at one point; bit-identical to [`fbm_lanes`].
pub fn fbm(p: [f32; 3], dims: usize, octaves: f32) -> f32 {
    let mut out = [0.0];
    fbm_lanes([&p[0..1], &p[1..2], &p[2..3]], dims, &[octaves], &mut out);
    out[0]
}
