//! The stress test's host: finite answers to every service that are pure functions of the
//! call's inputs (so `-O0` and `-O2`, which may make different calls, see the same values),
//! and point lights sampled without overflow at any distance.

use super::Rng;
use poxel_vm::host::{LaneMask, Vec3Lanes, Vec3LanesMut};
use poxel_vm::Host;

/// Two point lights, random finite textures, visibility, traced radiance and radiosity.
pub struct StressHost {
    seed: u64,
    lights: [([f32; 3], f32); 2],
}

/// A value in [0, 1) determined by `seed` and the bits of `inputs`, every NaN counting as
/// the same value (the optimizer may change which NaN comes out, never whether one does).
fn hashed(seed: u64, inputs: &[f32]) -> f32 {
    let mut rng = Rng::new(inputs.iter().fold(seed, |h, x| {
        let bits = if x.is_nan() {
            f32::NAN.to_bits()
        } else {
            x.to_bits()
        };
        (h ^ bits as u64).wrapping_mul(0x100_0000_01b3)
    }));
    rng.unit()
}

impl StressHost {
    /// A host drawing from `seed`. (`_nonfinite` inputs come from the packet, not the host.)
    pub fn new(seed: u64, _nonfinite: bool) -> StressHost {
        StressHost {
            seed,
            lights: [([2.0, 3.0, 1.0], 10.0), ([-1e3, 5e2, 2e3], 4e6)],
        }
    }
}

impl Host for StressHost {
    fn texture(
        &mut self,
        tex: u32,
        _active: LaneMask,
        uv: [&[f32]; 2],
        width: &[f32],
        out: [&mut [f32]; 4],
    ) {
        for (c, o) in out.into_iter().enumerate() {
            for (i, x) in o.iter_mut().enumerate() {
                *x = hashed(
                    self.seed,
                    &[tex as f32, c as f32, uv[0][i], uv[1][i], width[i]],
                );
            }
        }
    }

    fn visible(&mut self, _active: LaneMask, p: Vec3Lanes, l: Vec3Lanes, dist: &[f32]) -> LaneMask {
        let mut out = LaneMask::NONE;
        for i in 0..dist.len() {
            let inputs = [
                p[0][i], p[1][i], p[2][i], l[0][i], l[1][i], l[2][i], dist[i],
            ];
            out.set(i, hashed(self.seed, &inputs) < 0.5);
        }
        out
    }

    fn trace(&mut self, _active: LaneMask, o: Vec3Lanes, dir: Vec3Lanes, out: Vec3LanesMut) {
        for (c, v) in out.into_iter().enumerate() {
            for (i, x) in v.iter_mut().enumerate() {
                let inputs = [
                    c as f32, o[0][i], o[1][i], o[2][i], dir[0][i], dir[1][i], dir[2][i],
                ];
                *x = hashed(self.seed, &inputs) * 4.0;
            }
        }
    }

    fn radiosity(&mut self, _active: LaneMask, p: Vec3Lanes, n: Vec3Lanes, out: Vec3LanesMut) {
        for (c, v) in out.into_iter().enumerate() {
            for (i, x) in v.iter_mut().enumerate() {
                let inputs = [
                    c as f32, p[0][i], p[1][i], p[2][i], n[0][i], n[1][i], n[2][i],
                ];
                *x = hashed(self.seed, &inputs);
            }
        }
    }

    fn light_count(&mut self) -> u32 {
        self.lights.len() as u32
    }

    fn light_sample(
        &mut self,
        _active: LaneMask,
        index: &[f32],
        p: Vec3Lanes,
        _n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        let [lx, ly, lz] = l;
        let [cr, cg, cb] = cl;
        for i in 0..index.len() {
            let (pos, intensity) = self.lights[(index[i].max(0.0) as usize).min(1)];
            // Differences in f64: no overflow for |P| up to f32::MAX.
            let d = [0, 1, 2].map(|c| pos[c] as f64 - p[c][i] as f64);
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let ok = len.is_finite() && len > 0.0;
            let unit = d.map(|x| if ok { (x / len) as f32 } else { 0.0 });
            (lx[i], ly[i], lz[i]) = (unit[0], unit[1], unit[2]);
            let e = if ok {
                (intensity as f64 / (len * len)).min(f32::MAX as f64) as f32
            } else {
                0.0
            };
            (cr[i], cg[i], cb[i]) = (e, e, e);
            dist[i] = if ok {
                len.min(f32::MAX as f64) as f32
            } else {
                0.0
            };
            // Point lights: no sampled direction finds them.
            pdf[i] = f32::INFINITY;
        }
    }

    fn bounce(
        &mut self,
        _active: LaneMask,
        o: Vec3Lanes,
        dir: Vec3Lanes,
        n: Vec3Lanes,
        pdf: &[f32],
        out: Vec3LanesMut,
    ) {
        for (c, v) in out.into_iter().enumerate() {
            for (i, x) in v.iter_mut().enumerate() {
                let inputs = [
                    c as f32, o[0][i], o[1][i], o[2][i], dir[0][i], dir[1][i], dir[2][i], n[0][i],
                    n[1][i], n[2][i], pdf[i],
                ];
                *x = hashed(self.seed, &inputs) * 4.0;
            }
        }
    }

    /// A constant: the call has no inputs to hash.
    fn light_pdf(&mut self, _active: LaneMask, out: &mut [f32]) {
        out.fill(2.0);
    }

    fn sample(&mut self, _active: LaneMask, dim: &[f32], out: Vec3LanesMut) {
        for (c, v) in out.into_iter().enumerate() {
            for (i, x) in v.iter_mut().enumerate() {
                *x = hashed(self.seed, &[dim[i], c as f32]);
            }
        }
    }

    fn radiosity_indirect(
        &mut self,
        _active: LaneMask,
        p: Vec3Lanes,
        n: Vec3Lanes,
        out: Vec3LanesMut,
    ) {
        for (c, v) in out.into_iter().enumerate() {
            for (i, x) in v.iter_mut().enumerate() {
                let inputs = [
                    c as f32 + 3.0,
                    p[0][i],
                    p[1][i],
                    p[2][i],
                    n[0][i],
                    n[1][i],
                    n[2][i],
                ];
                *x = hashed(self.seed, &inputs) * 0.5;
            }
        }
    }
}
