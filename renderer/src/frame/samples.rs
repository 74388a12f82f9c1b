//! The camera samples of a tile: each pixel's samples shaded in batches
//! ([`Renderer::shade_tile`]), sample-major so every pixel meets its samples in increasing
//! order, and summed into the pixel's mean.

use crate::camera::Camera;
use crate::film::{Aov, AovSet};
use crate::renderer::Renderer;
use crate::sampling::{RaySampler, SamplerKind};
use crate::shading::{FirstHit, RayQuery, Worker};
use glam::Vec3;
use std::ops::Range;

/// About how many camera rays are shaded together (per tile, per batch of samples).
pub(crate) const RAYS_PER_BATCH: usize = 4096;

impl Renderer {
    /// The mean radiance of each pixel of the tile `x0..x1 × y0..y1`, row by row, and the
    /// values of the renderer's AOVs ([`Renderer::aovs`]; empty without).
    pub(super) fn render_tile(
        &self,
        worker: &mut Worker,
        camera: &Camera,
        spp: u32,
        rect: (u32, u32, u32, u32),
    ) -> TilePixels {
        let (x0, y0, x1, y1) = rect;
        let mut sums = TileSums::new(((x1 - x0) * (y1 - y0)) as usize, self.aovs);
        self.add_samples(worker, camera, spp, rect, 0..spp, &mut sums);
        sums.pixels(self.aovs, spp)
    }

    /// Adds samples `samples` (of `spp`) of each pixel of the tile `x0..x1 × y0..y1` to the
    /// pixel's sums in `sums` (row by row; the first hits too if `sums` has room for them),
    /// in increasing sample order: summing `0..a` into zeros, then `a..b` into those sums, is
    /// the same additions in the same order as summing `0..b` at once, bit for bit.
    pub(super) fn add_samples(
        &self,
        worker: &mut Worker,
        camera: &Camera,
        spp: u32,
        rect: (u32, u32, u32, u32),
        samples: Range<u32>,
        sums: &mut TileSums,
    ) {
        let TileSums { radiance, hits } = sums;
        if hits.is_empty() {
            worker.first_hits = None;
            self.shade_samples(worker, camera, spp, rect, samples, |_, batch| {
                accumulate(radiance, batch)
            });
            return;
        }
        worker.first_hits.get_or_insert_with(Vec::new);
        let npix = radiance.len();
        let mut s0 = samples.start;
        self.shade_samples(worker, camera, spp, rect, samples, |worker, batch| {
            accumulate(radiance, batch);
            let first = worker.first_hits.as_deref().unwrap_or_default();
            for (k, f) in first.iter().enumerate() {
                hits[k % npix].add(f, s0 + (k / npix) as u32);
            }
            s0 += (batch.len() / npix) as u32;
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
    pub(super) fn shade_samples(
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

/// A tile's pixels' sums of samples, row by row: radiance, and the first hits when the
/// renderer has AOVs (else `hits` is empty).
#[derive(Clone, Debug)]
pub(crate) struct TileSums {
    radiance: Vec<Vec3>,
    hits: Vec<HitSum>,
}

impl TileSums {
    /// Zero sums for `pixels` pixels, with room for the first hits if `aovs` is not empty.
    pub(crate) fn new(pixels: usize, aovs: AovSet) -> TileSums {
        let hits = if aovs.is_empty() { 0 } else { pixels };
        TileSums {
            radiance: vec![Vec3::ZERO; pixels],
            hits: vec![HitSum::default(); hits],
        }
    }

    /// The bytes one pixel's sums take with or without AOVs (for memory checks).
    pub(crate) fn bytes_per_pixel(aovs: AovSet) -> u64 {
        let hits = if aovs.is_empty() {
            0
        } else {
            size_of::<HitSum>()
        };
        (size_of::<Vec3>() + hits) as u64
    }

    /// The pixels of sums of `spp` samples: means, and the values of the AOVs of `aovs`.
    pub(crate) fn pixels(&self, aovs: AovSet, spp: u32) -> TilePixels {
        TilePixels {
            radiance: mean(&self.radiance, spp),
            aovs: (self.hits.iter())
                .flat_map(|h| h.values(aovs, spp))
                .collect(),
        }
    }
}

/// A rendered tile's pixels: mean radiance, row by row, and the AOVs' values per pixel
/// ([`crate::film::aov`]; empty without AOVs).
pub(crate) struct TilePixels {
    pub(crate) radiance: Vec<Vec3>,
    pub(crate) aovs: Vec<f32>,
}

/// A pixel's first hits summed over its samples, for the AOVs.
#[derive(Copy, Clone, Debug, Default)]
struct HitSum {
    albedo: Vec3,
    normal: Vec3,
    position: Vec3,
    /// The positions and depths of the samples that hit, and how many did.
    depth: f32,
    hits: u32,
    /// Sample 0's material (-1 for a miss).
    material: f32,
}

impl HitSum {
    /// Adds sample `s`'s first hit.
    fn add(&mut self, f: &FirstHit, s: u32) {
        self.albedo += f.albedo;
        self.normal += f.normal;
        if f.depth.is_finite() {
            self.position += f.position;
            self.depth += f.depth;
            self.hits += 1;
        }
        if s == 0 {
            self.material = f.material as f32;
        }
    }

    /// The values of the AOVs of `set` of a pixel of `spp` samples, in [`AovSet::iter`]
    /// order: the means (albedo and normal over all samples, a miss counting 0; depth and
    /// position over the samples that hit, `+inf` and 0 if none did) and sample 0's material.
    fn values(&self, set: AovSet, spp: u32) -> impl Iterator<Item = f32> + '_ {
        let inv = 1.0 / spp as f32;
        set.iter().flat_map(move |aov| {
            let v: [f32; 3] = match aov {
                Aov::Albedo => (self.albedo * inv).to_array(),
                Aov::Normal => (self.normal * inv).to_array(),
                Aov::Position if self.hits == 0 => [0.0; 3],
                Aov::Position => (self.position / self.hits as f32).to_array(),
                Aov::Depth if self.hits == 0 => [f32::INFINITY; 3],
                Aov::Depth => [self.depth / self.hits as f32; 3],
                Aov::MaterialId => [self.material; 3],
            };
            v.into_iter().take(aov.channels().len())
        })
    }
}

/// Per-pixel sums of `spp` samples as means.
pub(crate) fn mean(acc: &[Vec3], spp: u32) -> Vec<Vec3> {
    let inv = 1.0 / spp as f32;
    acc.iter().map(|&a| a * inv).collect()
}
