//! [`Renderer::render`]: the frame (or one horizontal band of it, `--tile I/N`) split into
//! 16×16 tiles rendered in parallel with rayon.
//!
//! Every camera sample draws from its own random stream ([`Rng::for_sample`]) and every pixel
//! sums its samples in sample order, so a pixel's value depends only on the pixel: a band
//! rendered alone is bit-identical to the same rows of the full frame.

use crate::film::Film;
use crate::sampling::{stratified, Rng};
use crate::shade::{per_material, RayQuery, Worker, WorkerStats};
use crate::{Renderer, SceneError};
use glam::Vec3;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// Side of the square tiles the frame is split into for the threads.
pub const TILE: u32 = 16;
/// About how many camera rays are shaded together (per tile, per batch of samples).
pub(crate) const RAYS_PER_BATCH: usize = 4096;

/// Overrides and execution settings for a render.
#[derive(Default)]
pub struct RenderOptions {
    /// Image size instead of the scene's.
    pub size: Option<(u32, u32)>,
    /// Samples per pixel instead of the scene's.
    pub spp: Option<u32>,
    /// Worker threads (default: rayon's choice, one per core).
    pub threads: Option<usize>,
    /// Render only band `index` (0-based) of `count` horizontal bands.
    pub tile: Option<(u32, u32)>,
    /// Called with (tiles done, tiles in total) as tiles finish.
    pub progress: Option<Box<dyn Fn(u64, u64) + Send + Sync>>,
}

/// Seconds per stage.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Seconds {
    /// Loading the scene and compiling its materials.
    pub load: f64,
    /// Building the BVH.
    pub bvh: f64,
    /// Solving radiosity.
    pub radiosity: f64,
    /// Rendering (wall clock).
    pub render: f64,
    /// The frame's estimated worst-case render time (`crate::budget`).
    pub render_bound: f64,
    /// Inside the VM, summed over threads (includes the host services it calls).
    pub shade: f64,
}

/// What a render did, for `--stats`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Stats {
    /// Time per stage.
    pub seconds: Seconds,
    /// Rays traced (camera, shadow, secondary, behind transparent surfaces).
    pub rays: u64,
    /// Samples the VM shaded.
    pub shading_samples: u64,
    /// Shaded samples per material.
    pub materials: BTreeMap<String, u64>,
    /// Samples whose result was NaN or infinite (replaced by black).
    pub nonfinite: u64,
    /// Those samples per material.
    pub nonfinite_materials: BTreeMap<String, u64>,
    /// The estimated peak memory of loading, preparing and rendering, in bytes
    /// (`crate::budget`).
    pub memory_bound: u64,
}

impl Renderer {
    /// The image size and samples per pixel a render with `opts` uses.
    pub fn frame_settings(&self, opts: &RenderOptions) -> (u32, u32, u32) {
        let s = &self.scene.settings;
        let (w, h) = opts.size.unwrap_or((s.width, s.height));
        (w, h, opts.spp.unwrap_or(s.spp))
    }

    /// Renders the frame, or band `opts.tile` of it.
    pub fn render(&self, opts: &RenderOptions) -> Result<(Film, Stats), SceneError> {
        let (width, height, spp) = self.frame_settings(opts);
        let bad = |m: String| SceneError::invalid(&self.scene.path, "render options", m);
        if width == 0 || height == 0 || width > crate::scene::MAX_IMAGE_SIDE {
            return Err(bad(format!("image size {width}x{height} is out of range")));
        }
        if height > crate::scene::MAX_IMAGE_SIDE || spp == 0 || spp > crate::scene::MAX_SPP {
            return Err(bad(format!(
                "size {width}x{height} / spp {spp} out of range"
            )));
        }
        let (y0, y1) = match opts.tile {
            None => (0, height),
            Some((i, n)) => {
                if n == 0 || i >= n || n > height {
                    return Err(bad(format!(
                        "tile {i}/{n}: need 0 <= I < N <= image height ({height})"
                    )));
                }
                band(i, n, height)
            }
        };
        let threads = match opts.threads {
            Some(n) => crate::budget::check_threads(n).map_err(bad)?,
            None => rayon::current_num_threads(),
        };
        let cost = self.check_frame(width, height, (y0, y1), spp, threads)?;
        let camera = self.scene.camera.with_size(width, height);
        let mut tiles = Vec::new();
        for ty in (y0..y1).step_by(TILE as usize) {
            for tx in (0..width).step_by(TILE as usize) {
                tiles.push((tx, ty, (tx + TILE).min(width), (ty + TILE).min(y1)));
            }
        }
        let total = tiles.len() as u64;
        let done = AtomicU64::new(0);
        let start = Instant::now();
        let work = || {
            tiles
                .par_iter()
                .map_init(Worker::default, |worker, &(x0, ty0, x1, ty1)| {
                    let before = worker.stats.clone();
                    let pixels = self.render_tile(worker, &camera, spp, (x0, ty0, x1, ty1));
                    let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                    if let Some(p) = &opts.progress {
                        p(n, total);
                    }
                    let mut delta = worker.stats.clone();
                    subtract(&mut delta, &before);
                    (pixels, delta)
                })
                .collect::<Vec<_>>()
        };
        let results = match opts.threads {
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n.max(1))
                .build()
                .map_err(|e| bad(format!("cannot start {n} threads: {e}")))?
                .install(work),
            None => work(),
        };
        let mut film = Film::new(width, height, y0, y1 - y0);
        let mut stats = WorkerStats::default();
        for (&(x0, ty0, x1, ty1), (pixels, s)) in tiles.iter().zip(&results) {
            let mut k = 0;
            for y in ty0..ty1 {
                for x in x0..x1 {
                    film.set(x, y, pixels[k]);
                    k += 1;
                }
            }
            stats.merge(s);
        }
        let out = Stats {
            seconds: Seconds {
                load: 0.0,
                bvh: self.prepare_seconds.0,
                radiosity: self.prepare_seconds.1,
                render: start.elapsed().as_secs_f64(),
                render_bound: cost.seconds,
                shade: stats.shade.as_secs_f64(),
            },
            rays: stats.rays,
            shading_samples: stats.samples.iter().sum(),
            materials: per_material(&self.materials, &stats.samples),
            nonfinite: stats.nonfinite.iter().sum(),
            nonfinite_materials: per_material(&self.materials, &stats.nonfinite),
            memory_bound: self.scene.limits.memory.peak(),
        };
        Ok((film, out))
    }

    /// The mean radiance of each pixel of the tile `x0..x1 × y0..y1`, row by row.
    fn render_tile(
        &self,
        worker: &mut Worker,
        camera: &crate::camera::Camera,
        spp: u32,
        (x0, y0, x1, y1): (u32, u32, u32, u32),
    ) -> Vec<Vec3> {
        let npix = ((x1 - x0) * (y1 - y0)) as usize;
        let mut acc = vec![Vec3::ZERO; npix];
        let batch = (RAYS_PER_BATCH / npix).max(1) as u32;
        let mut queries = Vec::with_capacity(npix * batch as usize);
        let mut radiance = Vec::new();
        let mut s0 = 0;
        while s0 < spp {
            let s1 = (s0 + batch).min(spp);
            queries.clear();
            // Sample-major order: each pixel then adds its samples in increasing order.
            for s in s0..s1 {
                for y in y0..y1 {
                    for x in x0..x1 {
                        let mut rng = Rng::for_sample(x, y, s);
                        let (jx, jy) = stratified(s, spp, &mut rng);
                        queries.push(RayQuery {
                            ray: camera.ray(x as f32 + jx, y as f32 + jy),
                            rng,
                            layers: 0,
                        });
                    }
                }
            }
            radiance.clear();
            radiance.resize(queries.len(), Vec3::ZERO);
            self.shade_rays(worker, &queries, 0, &mut radiance);
            for chunk in radiance.chunks(npix) {
                for (a, c) in acc.iter_mut().zip(chunk) {
                    *a += *c;
                }
            }
            s0 = s1;
        }
        let inv = 1.0 / spp as f32;
        acc.into_iter().map(|a| a * inv).collect()
    }
}

/// Rows `[start, end)` of band `i` of `n` in an image `height` rows tall.
pub fn band(i: u32, n: u32, height: u32) -> (u32, u32) {
    let at = |k: u32| (k as u64 * height as u64 / n as u64) as u32;
    (at(i), at(i + 1))
}

fn subtract(a: &mut WorkerStats, b: &WorkerStats) {
    a.rays -= b.rays;
    a.shade -= b.shade;
    for (x, y) in a.samples.iter_mut().zip(&b.samples) {
        *x -= y;
    }
    for (x, y) in a.nonfinite.iter_mut().zip(&b.nonfinite) {
        *x -= y;
    }
}

/// A progress bar on stderr if stderr is a terminal (else `None`, so logs stay clean).
pub fn terminal_progress() -> Option<Box<dyn Fn(u64, u64) + Send + Sync>> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar =
        indicatif::ProgressBar::with_draw_target(None, indicatif::ProgressDrawTarget::stderr());
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} tiles {elapsed} (eta {eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Some(Box::new(move |done, total| {
        bar.set_length(total);
        bar.set_position(done);
        if done == total {
            bar.finish_and_clear();
        }
    }))
}
