//! [`Renderer::render_rows`]: the frame (or one horizontal band of it, `--tile I/N`) split into
//! 16×16 tiles, rendered in order by every thread of the pool (at most a few rows of tiles
//! ahead of the oldest unfinished one) and handed over row by row as each row of tiles
//! completes; [`Renderer::render`] collects the rows into a [`Film`].
//!
//! Every number a camera sample's ray tree draws is a pure function of pixel, sample index,
//! samples per pixel, seed and what it is for ([`RaySampler`]), and every pixel sums its
//! samples in sample order, so a pixel's value depends only on the pixel: a band rendered
//! alone is bit-identical to the same rows of the full frame.

use crate::budget::FrameCost;
use crate::camera::Camera;
use crate::film::{Band, Film, ImageLayout};
use crate::sampling::{RaySampler, SamplerKind};
use crate::shade::{per_material, RayQuery, Worker, WorkerStats};
use crate::{Renderer, SceneError};
use glam::Vec3;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Condvar, Mutex, MutexGuard};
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
    /// Worker threads (default: rayon's count, one per core unless `RAYON_NUM_THREADS` says).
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
    /// From the start of rendering to the first finished row (with `load`: the time to the
    /// first pixel).
    pub first_row: f64,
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
    /// How the radiosity solve ended, when the scene has one.
    pub radiosity: Option<RadiosityStats>,
    /// What became of the materials' parameters (`--specialize`), when the render was made
    /// by [`crate::prepare::Prepared::render_rows`].
    pub specialization: Option<SpecializationStats>,
}

/// What `--specialize` did, for `--stats`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SpecializationStats {
    /// `none`, `all` or `hot`.
    pub strategy: String,
    /// Distinct programs the materials started the render with.
    pub programs: usize,
    /// Seconds compiling before the render.
    pub compile_seconds: f64,
    /// Materials specialized during the render (`hot`).
    pub specialized: usize,
    /// Seconds the background compiles took (`hot`).
    pub background_seconds: f64,
    /// Seconds from the start of rendering to the first specialized program swapped in
    /// (`hot`; 0 if none was).
    pub first_swap: f64,
}

/// How the radiosity solve ended ([`crate::radiosity::Solution`]), for `--stats`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RadiosityStats {
    /// Shots taken.
    pub shots: usize,
    /// The unshot power left, relative to the emitted power.
    pub residual: f32,
    /// The residual the solve was asked to reach.
    pub tolerance: f32,
    /// Why it stopped.
    pub stop: crate::radiosity::Stop,
}

impl RadiosityStats {
    /// What `solution` reports of its solve.
    pub fn of(solution: &crate::radiosity::Solution) -> RadiosityStats {
        RadiosityStats {
            shots: solution.shots,
            residual: solution.residual,
            tolerance: solution.tolerance,
            stop: solution.stop,
        }
    }
}

/// What a render covers: the frame, its samples per pixel and the rows rendered (all of them,
/// or band `tile` of `--tile I/N`), checked to be in range.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct FramePlan {
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// First row rendered.
    pub y0: u32,
    /// One past the last row rendered.
    pub y1: u32,
    /// The band (index, count), when only one is rendered.
    pub tile: Option<(u32, u32)>,
}

impl FramePlan {
    /// The layout of the image file these rows make.
    pub fn layout(&self) -> ImageLayout {
        ImageLayout {
            width: self.width,
            rows: self.y1 - self.y0,
            band: self
                .tile
                .and_then(|(i, n)| Band::new(i, n, self.width, self.height)),
        }
    }
}

/// How far ahead of the oldest unfinished row of tiles the threads may go, in rows of tiles
/// (and at least [`AHEAD_TILES_PER_THREAD`] tiles per thread): memory holds that many rows of
/// tiles, never the frame.
pub(crate) const AHEAD_ROWS: usize = 2;
/// See [`AHEAD_ROWS`].
pub(crate) const AHEAD_TILES_PER_THREAD: usize = 4;

/// The stack of each thread that shades. Shading recurses once per ray depth (a `trace` in a
/// shader shades the rays it asks for before it returns), and unoptimized builds keep large
/// frames: at `max_depth` 64 a debug build needs about 24 MiB (measured with two mirrors and
/// with two glass panes), a release build under 1 MiB. Only the pages used are committed.
pub const SHADING_STACK_BYTES: usize = 64 << 20;

/// Runs `work` in a pool made for it, of `threads` threads (default: rayon's count, one per
/// core), each with a [`SHADING_STACK_BYTES`] stack; the calling thread only waits, so its
/// stack does not matter. Everything that shades (tiles, the cost pilot, re-shading) runs here.
pub(crate) fn in_pool<T: Send>(
    threads: Option<usize>,
    work: impl FnOnce() -> T + Send,
) -> Result<T, String> {
    let n = threads.unwrap_or_else(rayon::current_num_threads).max(1);
    Ok(rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .stack_size(SHADING_STACK_BYTES)
        .build()
        .map_err(|e| format!("cannot start {n} threads: {e}"))?
        .install(work))
}

impl Renderer {
    /// The image size and samples per pixel a render with `opts` uses.
    pub fn frame_settings(&self, opts: &RenderOptions) -> (u32, u32, u32) {
        let s = &self.scene.settings;
        let (w, h) = opts.size.unwrap_or((s.width, s.height));
        (w, h, opts.spp.unwrap_or(s.spp))
    }

    /// What a render with `opts` covers, or why it cannot be made (a size, sample count or
    /// tile out of range).
    pub fn plan(&self, opts: &RenderOptions) -> Result<FramePlan, SceneError> {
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
        Ok(FramePlan {
            width,
            height,
            spp,
            y0,
            y1,
            tile: opts.tile,
        })
    }

    /// Renders the frame, or band `opts.tile` of it, into memory.
    pub fn render(&self, opts: &RenderOptions) -> Result<(Film, Stats), SceneError> {
        let plan = self.plan(opts)?;
        let pixels = plan.width as u64 * (plan.y1 - plan.y0) as u64;
        self.scene.limits.memory.check(
            &self.scene.path,
            &format!("an in-memory film of {pixels} pixels"),
            pixels * 12,
        )?;
        let mut film = Film::new(plan.width, plan.height, plan.y0, plan.y1 - plan.y0);
        film.tile = plan.tile;
        let mut at = 0;
        let stats = self.render_rows(opts, |row| {
            film.pixels[at..at + row.len()].copy_from_slice(row);
            at += row.len();
            Ok(())
        })?;
        Ok((film, stats))
    }

    /// Renders the frame, or band `opts.tile` of it, handing each finished row to `sink`, top
    /// to bottom, as soon as its row of 16×16 tiles is done. Threads take tiles in order (row
    /// by row, left to right) and may run at most a few rows of tiles ahead of the oldest
    /// unfinished one, so memory holds those rows, never the frame, and no thread waits for
    /// the others at the end of a row. An error from `sink` stops the render.
    pub fn render_rows(
        &self,
        opts: &RenderOptions,
        mut sink: impl FnMut(&[[f32; 3]]) -> Result<(), SceneError> + Send,
    ) -> Result<Stats, SceneError> {
        let plan = self.plan(opts)?;
        let FramePlan {
            width, spp, y0, y1, ..
        } = plan;
        let bad = |m: String| SceneError::invalid(&self.scene.path, "render options", m);
        let threads = match opts.threads {
            Some(n) => crate::budget::check_threads(n).map_err(bad)?,
            None => rayon::current_num_threads(),
        };
        let camera = self.scene.camera.with_size(width, plan.height);
        let tiles_per_row = width.div_ceil(TILE) as usize;
        let tile_rows = (y1 - y0).div_ceil(TILE) as usize;
        let total = tiles_per_row * tile_rows;
        let rect = |i: usize| tile_rect(width, (y0, y1), i);
        let done = AtomicU64::new(0);
        let render = |i: usize, worker: &mut Worker| -> Tile {
            let before = worker.stats.clone();
            let pixels = self.render_tile(worker, &camera, spp, rect(i));
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(p) = &opts.progress {
                p(n, total as u64);
            }
            let mut delta = worker.stats.clone();
            subtract(&mut delta, &before);
            (pixels, delta)
        };
        let work = || -> Result<(FrameCost, f64, f64, WorkerStats), SceneError> {
            // In the pool, as the cost pilot shades.
            let cost = self.check_frame(width, plan.height, (y0, y1), spp, threads)?;
            let start = Instant::now();
            let mut first_row = None;
            let ahead = (AHEAD_ROWS * tiles_per_row)
                .max(AHEAD_TILES_PER_THREAD * rayon::current_num_threads());
            let queue = TileQueue::new(total, ahead);
            let stats = rayon::scope(|scope| {
                // Every thread of the pool renders tiles; this one also hands rows to `sink`
                // (and renders tiles while the next row of tiles is unfinished).
                scope.spawn_broadcast(|_, _| {
                    // A panicking tile stops the queue, so nobody waits for it forever.
                    let _stop = StopOnPanic(&queue);
                    let mut worker = Worker::default();
                    while let Some(i) = queue.claim() {
                        queue.finish(i, render(i, &mut worker));
                    }
                });
                let _stop = StopOnPanic(&queue);
                let mut worker = Worker::default();
                let mut stats = WorkerStats::default();
                let mut row = vec![[0.0f32; 3]; width as usize];
                for r in 0..tile_rows {
                    let first = r * tiles_per_row;
                    let tiles = loop {
                        match queue.next_row(first, tiles_per_row) {
                            Next::Row(tiles) => break tiles,
                            Next::Claimed(i) => queue.finish(i, render(i, &mut worker)),
                            // A thread panicked; the scope passes the panic on.
                            Next::Stopped => return Ok(stats),
                        }
                    };
                    let (_, ty0, _, ty1) = rect(first);
                    for y in ty0..ty1 {
                        for (k, (pixels, _)) in tiles.iter().enumerate() {
                            let (x0, _, x1, _) = rect(first + k);
                            let w = (x1 - x0) as usize;
                            let from = (y - ty0) as usize * w;
                            for (dst, src) in row[x0 as usize..x1 as usize]
                                .iter_mut()
                                .zip(&pixels[from..from + w])
                            {
                                *dst = src.to_array();
                            }
                        }
                        first_row.get_or_insert_with(|| start.elapsed().as_secs_f64());
                        if let Err(e) = sink(&row) {
                            queue.stop();
                            return Err(e);
                        }
                    }
                    for (_, s) in &tiles {
                        stats.merge(s);
                    }
                }
                Ok(stats)
            })?;
            let first_row = first_row.unwrap_or(0.0);
            Ok((cost, start.elapsed().as_secs_f64(), first_row, stats))
        };
        let bad = |m: String| SceneError::invalid(&self.scene.path, "render options", m);
        let (cost, render_seconds, first_row, stats) =
            in_pool(opts.threads, work).map_err(bad)??;
        Ok(Stats {
            seconds: Seconds {
                load: 0.0,
                bvh: self.prepare_seconds.bvh,
                radiosity: self.prepare_seconds.radiosity,
                render: render_seconds,
                render_bound: cost.seconds,
                shade: stats.shade.as_secs_f64(),
                first_row,
            },
            rays: stats.rays,
            shading_samples: stats.samples.iter().sum(),
            materials: per_material(&self.materials, &stats.samples),
            nonfinite: stats.nonfinite.iter().sum(),
            nonfinite_materials: per_material(&self.materials, &stats.nonfinite),
            memory_bound: self.scene.limits.memory.peak(),
            radiosity: self.radiosity.as_ref().map(RadiosityStats::of),
            specialization: None,
        })
    }

    /// The mean radiance of each pixel of the tile `x0..x1 × y0..y1`, row by row.
    fn render_tile(
        &self,
        worker: &mut Worker,
        camera: &Camera,
        spp: u32,
        rect: (u32, u32, u32, u32),
    ) -> Vec<Vec3> {
        let (x0, y0, x1, y1) = rect;
        let mut acc = vec![Vec3::ZERO; ((x1 - x0) * (y1 - y0)) as usize];
        self.shade_tile(worker, camera, spp, rect, |_, radiance| {
            accumulate(&mut acc, radiance)
        });
        mean(acc, spp)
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
        (x0, y0, x1, y1): (u32, u32, u32, u32),
        mut batch: impl FnMut(&mut Worker, &[Vec3]),
    ) {
        let npix = ((x1 - x0) * (y1 - y0)) as usize;
        let per_batch = (RAYS_PER_BATCH / npix).max(1) as u32;
        let mut queries = Vec::with_capacity(npix * per_batch as usize);
        let mut radiance = Vec::new();
        let (seed, sampler) = (self.scene.settings.seed, self.sampler);
        let mut s0 = 0;
        while s0 < spp {
            let s1 = (s0 + per_batch).min(spp);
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

/// Tile `i` (row by row, left to right) of the rows `y0..y1` of a frame `width` wide.
pub(crate) fn tile_rect(width: u32, (y0, y1): (u32, u32), i: usize) -> (u32, u32, u32, u32) {
    let tiles_per_row = width.div_ceil(TILE) as usize;
    let (tx, ty) = (
        (i % tiles_per_row) as u32 * TILE,
        y0 + (i / tiles_per_row) as u32 * TILE,
    );
    (tx, ty, (tx + TILE).min(width), (ty + TILE).min(y1))
}

/// Every tile of the rows `y0..y1` of a frame `width` wide, in order.
pub(crate) fn tile_rects(width: u32, (y0, y1): (u32, u32)) -> Vec<(u32, u32, u32, u32)> {
    let count = width.div_ceil(TILE) as usize * (y1 - y0).div_ceil(TILE) as usize;
    (0..count).map(|i| tile_rect(width, (y0, y1), i)).collect()
}

/// Rows `[start, end)` of band `i` of `n` in an image `height` rows tall.
pub fn band(i: u32, n: u32, height: u32) -> (u32, u32) {
    let at = |k: u32| (k as u64 * height as u64 / n as u64) as u32;
    (at(i), at(i + 1))
}

/// A rendered tile: its pixels, row by row, and the counters it added.
type Tile = (Vec<Vec3>, WorkerStats);

/// The tiles of a render, handed out in order to the threads, collected until their row of
/// tiles is complete.
struct TileQueue {
    state: Mutex<QueueState>,
    changed: Condvar,
    total: usize,
    ahead: usize,
}

struct QueueState {
    /// The next tile to hand out.
    next: usize,
    /// Tiles from here on wait until the rows before them are taken.
    limit: usize,
    /// Finished tiles not yet taken.
    finished: BTreeMap<usize, Tile>,
    /// The consumer gave up: hand out nothing more.
    stopped: bool,
}

/// What [`TileQueue::next_row`] gives the consumer.
enum Next {
    /// The finished tiles of the row, left to right.
    Row(Vec<Tile>),
    /// The row is unfinished: render this tile meanwhile.
    Claimed(usize),
    /// The queue was stopped.
    Stopped,
}

/// Stops the queue if the thread unwinds.
struct StopOnPanic<'a>(&'a TileQueue);

impl Drop for StopOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.stop();
        }
    }
}

impl TileQueue {
    fn new(total: usize, ahead: usize) -> TileQueue {
        TileQueue {
            state: Mutex::new(QueueState {
                next: 0,
                limit: ahead.min(total),
                finished: BTreeMap::new(),
                stopped: false,
            }),
            changed: Condvar::new(),
            total,
            ahead,
        }
    }

    fn lock(&self) -> MutexGuard<'_, QueueState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn wait<'a>(&self, s: MutexGuard<'a, QueueState>) -> MutexGuard<'a, QueueState> {
        self.changed.wait(s).unwrap_or_else(|e| e.into_inner())
    }

    /// The next tile to render; `None` once all are handed out or the queue stopped. Waits
    /// while the next tile is too far ahead.
    fn claim(&self) -> Option<usize> {
        let mut s = self.lock();
        loop {
            if s.stopped || s.next >= self.total {
                return None;
            }
            if s.next < s.limit {
                s.next += 1;
                return Some(s.next - 1);
            }
            s = self.wait(s);
        }
    }

    fn finish(&self, i: usize, tile: Tile) {
        self.lock().finished.insert(i, tile);
        self.changed.notify_all();
    }

    /// Tiles `first .. first + count` once all are finished (letting the threads run further
    /// ahead), or a tile for the caller to render meanwhile; waits if there is none.
    fn next_row(&self, first: usize, count: usize) -> Next {
        let end = (first + count).min(self.total);
        let mut s = self.lock();
        loop {
            if s.stopped {
                return Next::Stopped;
            }
            if (first..end).all(|i| s.finished.contains_key(&i)) {
                let row = (first..end)
                    .map(|i| s.finished.remove(&i).expect("finished"))
                    .collect();
                s.limit = (end + self.ahead).min(self.total);
                drop(s);
                self.changed.notify_all();
                return Next::Row(row);
            }
            if s.next < s.limit {
                s.next += 1;
                return Next::Claimed(s.next - 1);
            }
            // Every tile of the row is handed out: another thread is finishing it.
            s = self.wait(s);
        }
    }

    /// Hands out no more tiles.
    fn stop(&self) {
        self.lock().stopped = true;
        self.changed.notify_all();
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    const FRAME: usize = 64 << 10;

    /// Recurses `depth` levels deep, each level holding a `FRAME`-byte array on the stack.
    fn recurse(depth: usize) -> u8 {
        let frame = std::hint::black_box([depth as u8; FRAME]);
        if depth == 0 {
            frame[0]
        } else {
            recurse(depth - 1).wrapping_add(frame[FRAME - 1])
        }
    }

    #[test]
    fn pool_threads_have_the_shading_stack() {
        // Half the shading stack: far more than a thread's default 2 MiB (an overflow aborts).
        let depth = SHADING_STACK_BYTES / 2 / FRAME;
        let expected = (1..=depth).fold(0u8, |sum, d| sum.wrapping_add(d as u8));
        for threads in [Some(1), Some(2), None] {
            assert_eq!(in_pool(threads, || recurse(depth)), Ok(expected));
        }
    }
}
