//! The camera samples of a tile: each pixel's samples shaded in batches
//! ([`Renderer::shade_tile`]), sample-major so every pixel meets its samples in increasing
//! order, and summed into the pixel's mean.

use crate::camera::Camera;
use crate::renderer::Renderer;
use crate::sampling::{RaySampler, SamplerKind};
use crate::shading::{RayQuery, Worker};
use glam::Vec3;
use std::ops::Range;

/// About how many camera rays are shaded together (per tile, per batch of samples).
pub(crate) const RAYS_PER_BATCH: usize = 4096;

impl Renderer {
    /// The mean radiance of each pixel of the tile `x0..x1 × y0..y1`, row by row.
    pub(super) fn render_tile(
        &self,
        worker: &mut Worker,
        camera: &Camera,
        spp: u32,
        rect: (u32, u32, u32, u32),
    ) -> Vec<Vec3> {
        let (x0, y0, x1, y1) = rect;
        let mut acc = vec![Vec3::ZERO; ((x1 - x0) * (y1 - y0)) as usize];
        self.add_samples(worker, camera, spp, rect, 0..spp, &mut acc);
        mean(acc, spp)
    }

    /// Adds samples `samples` (of `spp`) of each pixel of the tile `x0..x1 × y0..y1` to the
    /// pixel's sum in `acc` (row by row), in increasing sample order: summing `0..a` into
    /// zeros, then `a..b` into those sums, is the same additions in the same order as summing
    /// `0..b` at once, bit for bit.
    pub(super) fn add_samples(
        &self,
        worker: &mut Worker,
        camera: &Camera,
        spp: u32,
        rect: (u32, u32, u32, u32),
        samples: Range<u32>,
        acc: &mut [Vec3],
    ) {
        self.shade_samples(worker, camera, spp, rect, samples, |_, radiance| {
            accumulate(acc, radiance)
        });
    }

    /// Shades the `spp` camera samples of each pixel of the tile `x0..x1 × y0..y1` in batches
    /// of about [`RAYS_PER_BATCH`] rays and hands each batch's radiance to `batch`. A batch
    /// holds whole samples, sample-major: every pixel's sample `s`, row by row, then sample
    /// `s + 1`, so each pixel meets its samples in increasing order.
    pub(crate) fn shade_tile(
        &self,
        worker: &mut Worker,
        camera: &Camera,
        spp: u32,
        rect: (u32, u32, u32, u32),
        batch: impl FnMut(&mut Worker, &[Vec3]),
    ) {
        self.shade_samples(worker, camera, spp, rect, 0..spp, batch)
    }

    /// [`Renderer::shade_tile`] for the samples `samples` of `spp` only (batches from
    /// `samples.start`).
    fn shade_samples(
        &self,
        worker: &mut Worker,
        camera: &Camera,
        spp: u32,
        (x0, y0, x1, y1): (u32, u32, u32, u32),
        samples: Range<u32>,
        mut batch: impl FnMut(&mut Worker, &[Vec3]),
    ) {
        let npix = ((x1 - x0) * (y1 - y0)) as usize;
        let per_batch = (RAYS_PER_BATCH / npix).max(1) as u32;
        let mut queries = Vec::with_capacity(npix * per_batch as usize);
        let mut radiance = Vec::new();
        let (seed, sampler) = (self.scene.settings.seed, self.sampler);
        let mut s0 = samples.start;
        while s0 < samples.end {
            let s1 = (s0 + per_batch).min(samples.end);
            queries.clear();
            for s in s0..s1 {
                for y in y0..y1 {
                    for x in x0..x1 {
                        queries.push(camera_query(camera, (x, y), s, spp, sampler, seed));
                    }
                }
            }
            radiance.clear();
            radiance.resize(queries.len(), Vec3::ZERO);
            self.shade_rays(worker, &queries, 0, &mut radiance);
            batch(worker, &radiance);
            s0 = s1;
        }
    }
}

/// The camera ray of sample `s` of `spp` of pixel `(x, y)`, with its sampler.
pub(crate) fn camera_query(
    camera: &Camera,
    (x, y): (u32, u32),
    s: u32,
    spp: u32,
    kind: SamplerKind,
    seed: u64,
) -> RayQuery {
    let sampler = RaySampler::camera(kind, (x, y), s, spp, seed);
    let [jx, jy] = sampler.pixel_offset();
    RayQuery::new(camera.ray(x as f32 + jx, y as f32 + jy), sampler)
}

/// Adds a batch's radiance (whole samples of a tile's pixels, sample-major) into the tile's
/// per-pixel sums `acc`.
pub(crate) fn accumulate(acc: &mut [Vec3], radiance: &[Vec3]) {
    for chunk in radiance.chunks(acc.len()) {
        for (a, c) in acc.iter_mut().zip(chunk) {
            *a += *c;
        }
    }
}

/// Per-pixel sums of `spp` samples as means.
pub(crate) fn mean(acc: Vec<Vec3>, spp: u32) -> Vec<Vec3> {
    let inv = 1.0 / spp as f32;
    acc.into_iter().map(|a| a * inv).collect()
}
