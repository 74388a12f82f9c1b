//! Gradient noise and fbm (placeholder implementation; see the `math` helper's work).
#![allow(missing_docs)]

pub fn noise3(x: f32, y: f32, z: f32) -> f32 {
    (x * 12.9898 + y * 78.233 + z * 37.719).sin() * 0.5
}
#[inline(always)]
pub fn noise_lanes(p: [&[f32]; 3], dims: usize, out: &mut [f32]) {
    for i in 0..out.len() {
        let y = if dims > 1 { p[1][i] } else { 0.0 };
        let z = if dims > 2 { p[2][i] } else { 0.0 };
        out[i] = noise3(p[0][i], y, z);
    }
}
#[inline(always)]
pub fn fbm_lanes(p: [&[f32]; 3], dims: usize, octaves: &[f32], out: &mut [f32]) {
    for i in 0..out.len() {
        let y = if dims > 1 { p[1][i] } else { 0.0 };
        let z = if dims > 2 { p[2][i] } else { 0.0 };
        let n = octaves[i].clamp(0.0, 16.0) as u32;
        let (mut f, mut a, mut s) = (1.0f32, 0.5f32, 0.0f32);
        for _ in 0..n {
            s += a * noise3(p[0][i] * f, y * f, z * f);
            f *= 2.0;
            a *= 0.5;
        }
        out[i] = s;
    }
}
