//! Progressive rendering ([`Renderer::render_progressive`]): the frame rendered in whole
//! passes of samples — every pixel's samples `0..1`, then `1..2`, `2..4`, `4..8`, … (each pass
//! doubles the samples, at most [`MAX_PASS_SAMPLES`] a pass) — until the samples per pixel,
//! a time limit, a pass limit or a [`StopFlag`](super::StopFlag) end it. The result is the
//! image of the samples reached.
//!
//! # The same bytes as a render of that many samples
//!
//! Each pixel keeps the sum of its samples across passes, and a pass adds its samples to it in
//! increasing order (`Renderer::add_samples`), so after passes reaching `N` samples the sum
//! is the same additions in the same order as a render of `N` samples makes in one go; the
//! film is that sum times `1 / N`, the render's own mean. The first hits the AOVs average are
//! summed the same way beside the radiance, so the AOVs have the bytes of `--spp N`'s too. A sample is a pure function of
//! pixel, sample index, seed — and, for the stratified sampler only, of the samples per pixel
//! (its strata are `spp` cells). So with the Sobol and independent samplers an image that
//! reached `N` samples progressively has the bytes of `--spp N`; the stratified sampler's
//! samples depend on the total, which a progressive render does not know in advance, and it
//! is refused ([`SceneError::Invalid`]).
//!
//! # Memory
//!
//! The sums of every pixel of the frame (or band) are held across passes, and a pass writes
//! its tiles' new sums beside them, kept only once the whole pass is done (a pass stopped
//! halfway is dropped, leaving the passes before it intact): two sums per pixel, 24 bytes
//! (120 with AOVs: the first hits' sums), checked against the memory limit before anything
//! is allocated. Rows cannot be streamed to
//! the file as they finish, as [`Renderer::render_rows`] does: huge frames that need the
//! streaming render take `--spp`.

use super::cost::FrameCost;
use super::pool::in_pool;
use super::samples::TileSums;
pub use super::stats::Ended;
use super::stats::{ProgressiveStats, Stats};
use super::tiles::tile_rects;
use super::{FramePlan, RenderOptions};
use crate::budget::check_threads;
use crate::error::SceneError;
use crate::film::Film;
use crate::renderer::Renderer;
use crate::sampling::SamplerKind;
use crate::shading::{Worker, WorkerStats};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The most samples per pixel one pass adds: passes double the samples reached until they
/// are this large, so a pass dropped by a stop loses at most this many samples a pixel, and
/// the last pass of a time limit overshoots it by at most one such pass (less: its size is
/// fitted to the time left).
pub const MAX_PASS_SAMPLES: u32 = 64;

/// The longest time limit taken: 30 days. Beyond that a limit is more likely a typo (or a
/// unit mistake) than a request.
pub const MAX_TIME_LIMIT: Duration = Duration::from_secs(30 * 24 * 3600);

/// When a progressive render ends, besides its samples per pixel (the maximum) and its
/// [`RenderOptions::stop`] flag.
#[derive(Default)]
pub struct Passes {
    /// Start no pass that is expected to end after this much rendering time (measured from the
    /// start of the first pass; loading and preparing do not count). The first pass (one
    /// sample per pixel) is always rendered. `None`: no time limit. At most
    /// [`MAX_TIME_LIMIT`], and more than zero ([`check_time_limit`]).
    pub time_limit: Option<Duration>,
    /// Stop after this many passes: a render that ends at a known number of samples without
    /// depending on time (tests, previews). `None`: no limit.
    pub max_passes: Option<u32>,
    /// Called after each finished pass.
    pub on_pass: Option<OnPass>,
}

/// What [`Passes::on_pass`] calls after each finished pass (on a thread of the render's pool).
pub type OnPass = Box<dyn Fn(&PassDone) + Send + Sync>;

/// A pass that finished (for [`Passes::on_pass`]).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct PassDone {
    /// Passes finished so far (1 for the first).
    pub passes: u32,
    /// Samples per pixel reached.
    pub samples: u32,
    /// Seconds since the first pass started.
    pub seconds: f64,
}

/// The result of a progressive render.
#[derive(Debug)]
pub struct Progressed {
    /// The image of the samples reached: each pixel's mean of samples `0..reached.samples`.
    pub film: Film,
    /// The samples reached, the passes and why the render ended (also in
    /// `stats.progressive`).
    pub reached: ProgressiveStats,
    /// What the render did (including the work of a dropped pass).
    pub stats: Stats,
}

/// An error message unless `limit` is a time limit a progressive render takes: more than zero
/// seconds and at most [`MAX_TIME_LIMIT`] (finite, not NaN).
pub fn check_time_limit(seconds: f64) -> Result<Duration, String> {
    if seconds.is_nan() || seconds <= 0.0 {
        return Err(format!(
            "{seconds} s: the time limit must be more than 0 seconds"
        ));
    }
    if seconds > MAX_TIME_LIMIT.as_secs_f64() {
        return Err(format!(
            "{seconds} s: the time limit must be at most {} s (30 days)",
            MAX_TIME_LIMIT.as_secs()
        ));
    }
    Ok(Duration::from_secs_f64(seconds))
}

/// The samples of the next pass after `reached` of `max`: as many as reached so far (the
/// first pass one), at most [`MAX_PASS_SAMPLES`] and what is left.
pub fn pass_samples(reached: u32, max: u32) -> u32 {
    reached.clamp(1, MAX_PASS_SAMPLES).min(max - reached)
}

/// An error message unless `sampler` can render progressively: its samples must not depend
/// on the samples per pixel (Sobol and independent; not stratified, whose strata are `spp`
/// cells).
pub fn check_sampler(sampler: SamplerKind) -> Result<(), String> {
    if sampler == SamplerKind::Stratified {
        return Err(format!(
            "a progressive render (a time limit) needs a sampler whose samples do not depend \
             on the samples per pixel: sobol (the default) or independent, not {sampler}"
        ));
    }
    Ok(())
}

impl Renderer {
    /// Renders the frame, or band `opts.tile` of it, in passes (see the [module
    /// documentation](self)), up to the samples per pixel of `opts` (or the scene), ending
    /// early as `passes` and `opts.stop` say. The image has the bytes of a render of the
    /// samples reached. Errors: the stratified sampler, the memory of the sums, the first
    /// pass's estimated time ([`Renderer::check_frame`], for one sample per pixel with a time
    /// limit, else for them all), and [`SceneError::Stopped`] if stopped before the first
    /// pass finished.
    pub fn render_progressive(
        &self,
        opts: &RenderOptions,
        passes: &Passes,
    ) -> Result<Progressed, SceneError> {
        let plan = self.plan(opts)?;
        let FramePlan {
            width,
            height,
            spp,
            y0,
            y1,
            ..
        } = plan;
        let bad = |m: String| SceneError::invalid(&self.scene.path, "render options", m);
        check_sampler(self.sampler).map_err(bad)?;
        if let Some(limit) = passes.time_limit {
            check_time_limit(limit.as_secs_f64()).map_err(bad)?;
        }
        if passes.max_passes == Some(0) {
            return Err(bad("a progressive render needs at least one pass".into()));
        }
        if let Some(n) = opts.threads {
            check_threads(n).map_err(bad)?;
        }
        let pixels = width as u64 * (y1 - y0) as u64;
        self.scene.limits.memory.check(
            &self.scene.path,
            &format!(
                "the sample sums of a progressive render of {pixels} pixels (the passes \
                 finished and the pass in flight)"
            ),
            pixels * 2 * TileSums::bytes_per_pixel(self.aovs),
        )?;
        let camera = self.scene.camera.with_size(width, height);
        let rects = tile_rects(width, (y0, y1));
        let work = || -> Result<_, SceneError> {
            let threads = rayon::current_num_threads();
            // With a time limit the render takes about that long whatever the samples per
            // pixel; only the first pass must be done whatever the time.
            let first = if passes.time_limit.is_some() { 1 } else { spp };
            let mut cost = self.check_frame(width, height, (y0, y1), first, threads)?;
            if let Some(limit) = passes.time_limit {
                let all = self.frame_cost(width, y1 - y0, spp, threads).seconds;
                cost.seconds = all.min(limit.as_secs_f64() + cost.seconds);
            }
            let start = Instant::now();
            let workers: Vec<Mutex<Worker>> = (0..threads)
                .map(|_| Mutex::new(Worker::default()))
                .collect();
            let mut sums: Vec<TileSums> = rects
                .iter()
                .map(|&(x0, ty0, x1, ty1)| {
                    TileSums::new(((x1 - x0) * (ty1 - ty0)) as usize, self.aovs)
                })
                .collect();
            let (mut reached, mut done, mut first_pass) = (0u32, 0u32, 0.0);
            let mut last_pass_rate: Option<f64> = None;
            let ended = loop {
                if reached == spp {
                    break Ended::AllSamples;
                }
                if passes.max_passes.is_some_and(|m| done >= m) {
                    break Ended::PassLimit;
                }
                let mut count = pass_samples(reached, spp);
                if let (Some(limit), Some(rate)) = (passes.time_limit, last_pass_rate) {
                    // As many samples as the last pass's pace fits in the time left.
                    let left = limit.as_secs_f64() - start.elapsed().as_secs_f64();
                    let fit = (left / rate).floor().clamp(0.0, u32::MAX as f64) as u32;
                    count = count.min(fit);
                    if count == 0 {
                        break Ended::TimeLimit;
                    }
                }
                let pass_start = Instant::now();
                let samples = reached..reached + count;
                let Some(next) =
                    self.render_pass(opts, &workers, &camera, spp, &rects, &sums, samples)
                else {
                    break Ended::Stopped;
                };
                sums = next;
                reached += count;
                done += 1;
                let seconds = start.elapsed().as_secs_f64();
                if done == 1 {
                    first_pass = seconds;
                }
                last_pass_rate = Some(pass_start.elapsed().as_secs_f64() / count as f64);
                if let Some(on_pass) = &passes.on_pass {
                    on_pass(&PassDone {
                        passes: done,
                        samples: reached,
                        seconds,
                    });
                }
            };
            let mut stats = WorkerStats::default();
            for w in workers {
                stats.merge(&w.into_inner().unwrap_or_else(|e| e.into_inner()).stats);
            }
            Ok(Run {
                cost,
                seconds: start.elapsed().as_secs_f64(),
                first_pass,
                stats,
                sums,
                reached,
                done,
                ended,
            })
        };
        let Run {
            cost,
            seconds,
            first_pass,
            stats,
            sums,
            reached,
            done,
            ended,
        } = in_pool(opts.threads, work).map_err(bad)??;
        if reached == 0 {
            return Err(SceneError::Stopped {
                path: self.scene.path.clone(),
            });
        }
        let mut film = Film::new(width, height, y0, y1 - y0);
        film.tile = plan.tile;
        film.aovs = self.aovs;
        let nc = self.aovs.components();
        film.aov_values = vec![0.0; pixels as usize * nc];
        for (&(x0, ty0, x1, _), tile) in rects.iter().zip(sums) {
            let w = (x1 - x0) as usize;
            let pixels = tile.pixels(self.aovs, reached);
            for (k, row) in pixels.radiance.chunks(w).enumerate() {
                let at = ((ty0 - y0) as usize + k) * width as usize + x0 as usize;
                for (dst, src) in film.pixels[at..at + w].iter_mut().zip(row) {
                    *dst = src.to_array();
                }
                film.aov_values[at * nc..(at + w) * nc]
                    .copy_from_slice(&pixels.aovs[k * w * nc..(k + 1) * w * nc]);
            }
        }
        let progress = ProgressiveStats {
            samples: reached,
            passes: done,
            ended,
            time_limit: passes.time_limit.map(|t| t.as_secs_f64()),
        };
        let mut stats = self.stats_of(&cost, seconds, first_pass, &stats);
        stats.progressive = Some(progress.clone());
        Ok(Progressed {
            film,
            reached: progress,
            stats,
        })
    }

    /// One pass: samples `samples` of `spp` added to a copy of every tile's `sums`, tiles
    /// handed out in order to the pool's threads. `None` if the stop flag was set before
    /// every tile was done (what was rendered is dropped).
    #[allow(clippy::too_many_arguments)]
    fn render_pass(
        &self,
        opts: &RenderOptions,
        workers: &[Mutex<Worker>],
        camera: &crate::camera::Camera,
        spp: u32,
        rects: &[(u32, u32, u32, u32)],
        sums: &[TileSums],
        samples: std::ops::Range<u32>,
    ) -> Option<Vec<TileSums>> {
        let stopped = || opts.stop.as_ref().is_some_and(|s| s.is_stopped());
        let next = AtomicUsize::new(0);
        // A thread that panicked: the others take no more tiles (the panic is passed on).
        let failed = AtomicBool::new(false);
        let results: Vec<Mutex<Option<TileSums>>> =
            rects.iter().map(|_| Mutex::new(None)).collect();
        let total = rects.len() as u64;
        let finished = std::sync::atomic::AtomicU64::new(0);
        rayon::broadcast(|ctx| {
            let mut worker = workers[ctx.index()]
                .lock()
                .unwrap_or_else(|e| e.into_inner());
            let guard = PanicFlag(&failed);
            loop {
                if stopped() || failed.load(Ordering::Relaxed) {
                    break;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(&rect) = rects.get(i) else { break };
                let mut acc = sums[i].clone();
                self.add_samples(&mut worker, camera, spp, rect, samples.clone(), &mut acc);
                *results[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(acc);
                let n = finished.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(p) = &opts.progress {
                    p(n, total);
                }
            }
            drop(guard);
        });
        results
            .into_iter()
            .map(|r| r.into_inner().unwrap_or_else(|e| e.into_inner()))
            .collect()
    }
}

/// What the passes of [`Renderer::render_progressive`] leave.
struct Run {
    cost: FrameCost,
    /// Seconds rendering, and to the end of the first pass.
    seconds: f64,
    first_pass: f64,
    stats: WorkerStats,
    /// Each tile's sums of samples `0..reached`.
    sums: Vec<TileSums>,
    reached: u32,
    /// Passes finished.
    done: u32,
    ended: Ended,
}

/// Sets its flag if the thread unwinds.
struct PanicFlag<'a>(&'a AtomicBool);

impl Drop for PanicFlag<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.store(true, Ordering::Relaxed);
        }
    }
}
