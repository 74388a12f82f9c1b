//! [`Renderer::render_rows`]: the frame (or one horizontal band of it, `--tile I/N`) split into
//! 16×16 tiles, rendered in order by every thread of the pool (at most a few rows of tiles
//! ahead of the oldest unfinished one) and handed over row by row as each row of tiles
//! completes; [`Renderer::render`] collects the rows into a [`Film`].

use super::cost::FrameCost;
use super::pool::in_pool;
use super::stats::{subtract, Stats};
use super::tiles::{
    tile_rect, Next, StopOnPanic, Tile, TileQueue, AHEAD_ROWS, AHEAD_TILES_PER_THREAD, TILE,
};
use super::{FramePlan, RenderOptions};
use crate::budget::check_threads;
use crate::error::SceneError;
use crate::film::Film;
use crate::renderer::Renderer;
use crate::shading::{Worker, WorkerStats};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

impl Renderer {
    /// Renders the frame, or band `opts.tile` of it, into memory (with the AOVs of
    /// [`Renderer::aovs`] in [`Film::aovs`]).
    pub fn render(&self, opts: &RenderOptions) -> Result<(Film, Stats), SceneError> {
        let plan = self.plan(opts)?;
        let mut film = self.film_for(&plan)?;
        let stats = self.render_rows(opts, film.row_sink())?;
        Ok((film, stats))
    }

    /// A black film for the rows of `plan`, with room for its AOVs, checked against the
    /// memory limit first.
    pub fn film_for(&self, plan: &FramePlan) -> Result<Film, SceneError> {
        let pixels = plan.width as u64 * (plan.y1 - plan.y0) as u64;
        let per_pixel = 12 + 4 * plan.aovs.components() as u64;
        self.scene.limits.memory.check(
            &self.scene.path,
            &format!("an in-memory film of {pixels} pixels"),
            pixels * per_pixel,
        )?;
        let mut film = Film::new(plan.width, plan.height, plan.y0, plan.y1 - plan.y0);
        film.tile = plan.tile;
        film.aovs = plan.aovs;
        film.aov_values = Vec::with_capacity(pixels as usize * plan.aovs.components());
        Ok(film)
    }

    /// Renders the frame, or band `opts.tile` of it, handing each finished row to `sink`, top
    /// to bottom, as soon as its row of 16×16 tiles is done. Threads take tiles in order (row
    /// by row, left to right) and may run at most a few rows of tiles ahead of the oldest
    /// unfinished one, so memory holds those rows, never the frame, and no thread waits for
    /// the others at the end of a row. `sink` takes each row's radiance and its AOV values
    /// (the components of [`Renderer::aovs`] per pixel, in [`AovSet::iter`] order; empty
    /// without AOVs). An error from `sink` stops the render.
    ///
    /// [`AovSet::iter`]: crate::film::AovSet::iter
    pub fn render_rows(
        &self,
        opts: &RenderOptions,
        mut sink: impl FnMut(&[[f32; 3]], &[f32]) -> Result<(), SceneError> + Send,
    ) -> Result<Stats, SceneError> {
        let plan = self.plan(opts)?;
        let FramePlan {
            width, spp, y0, y1, ..
        } = plan;
        let bad = |m: String| SceneError::invalid(&self.scene.path, "render options", m);
        let threads = match opts.threads {
            Some(n) => check_threads(n).map_err(bad)?,
            None => rayon::current_num_threads(),
        };
        let camera = self.scene.camera.with_size(width, plan.height);
        let tiles_per_row = width.div_ceil(TILE) as usize;
        let tile_rows = (y1 - y0).div_ceil(TILE) as usize;
        let total = tiles_per_row * tile_rows;
        let rect = |i: usize| tile_rect(width, (y0, y1), i);
        let done = AtomicU64::new(0);
        let stopped = || opts.stop.as_ref().is_some_and(|s| s.is_stopped());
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
                        if stopped() {
                            queue.stop();
                            break;
                        }
                        queue.finish(i, render(i, &mut worker));
                    }
                });
                let _stop = StopOnPanic(&queue);
                let mut worker = Worker::default();
                let mut stats = WorkerStats::default();
                let mut row = vec![[0.0f32; 3]; width as usize];
                let nc = self.aovs.components();
                let mut aov_row = vec![0.0f32; width as usize * nc];
                for r in 0..tile_rows {
                    let first = r * tiles_per_row;
                    let tiles = loop {
                        match queue.next_row(first, tiles_per_row) {
                            Next::Row(tiles) => break tiles,
                            Next::Claimed(_) if stopped() => {
                                queue.stop();
                                return Err(SceneError::Stopped {
                                    path: self.scene.path.clone(),
                                });
                            }
                            Next::Claimed(i) => queue.finish(i, render(i, &mut worker)),
                            // The stop flag, or a thread panicked (the scope passes the
                            // panic on).
                            Next::Stopped if stopped() => {
                                return Err(SceneError::Stopped {
                                    path: self.scene.path.clone(),
                                })
                            }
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
                                .zip(&pixels.radiance[from..from + w])
                            {
                                *dst = src.to_array();
                            }
                            aov_row[x0 as usize * nc..x1 as usize * nc]
                                .copy_from_slice(&pixels.aovs[from * nc..(from + w) * nc]);
                        }
                        first_row.get_or_insert_with(|| start.elapsed().as_secs_f64());
                        if let Err(e) = sink(&row, &aov_row) {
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
        Ok(self.stats_of(&cost, render_seconds, first_row, &stats))
    }
}
