//! The frame's cost, estimated before it renders ([`Renderer::check_frame`]): its memory
//! (the tiles and rows held, each worker's packets) and its worst-case time.
//!
//! [`Renderer::frame_cost`] bounds the frame's time from the programs' weighted cost bounds
//! ([`poxel_vm::VerifiedProgram::weighted_cost_bound`], each op weighted by its cost measured
//! on the development machine, [`op_nanoseconds`](crate::shading::cost::op_nanoseconds)), the
//! number of samples, the worst-case number of secondary rays per camera sample under the ray
//! budget ([`RayBudget::worst_case_rays`](crate::budget::RayBudget::worst_case_rays)) and the
//! transparent layers a ray may pass. Packets are assumed full (they are for camera rays;
//! secondary rays spread over several materials fill them less), so the figure is a worst case
//! of the *work*, meant to catch frames that would take days, not to predict seconds. When
//! that worst case is above the threshold but camera rays alone are not, the size of the ray
//! trees is measured on a pilot of [`PILOT_SAMPLES`] camera samples
//! ([`Renderer::pilot_cost`]) and that estimate decides: the worst case assumes every
//! sample's tree is as large as the budget allows. Above
//! [`DEFAULT_MAX_FRAME_SECONDS`](crate::budget::DEFAULT_MAX_FRAME_SECONDS) the render is
//! refused ([`SceneError::FrameCost`]) unless
//! [`Limits::max_frame_seconds`](crate::budget::Limits::max_frame_seconds) is `None`
//! (`--force`); the same threshold applies to the radiosity solve's visibility rays
//! ([`crate::radiosity::check_time`]).

use super::samples::{camera_query, RAYS_PER_BATCH};
use super::tiles::held_bytes;
use crate::budget::time::parallelism;
use crate::error::SceneError;
use crate::geometry::RAY_NANOS;
use crate::renderer::Renderer;
use crate::shading::cost::{material_costs, worker_bytes, SHADING_NS};
use crate::shading::Worker;
use crate::units::Seconds;
use glam::Vec3;

/// The estimated cost of a frame, from [`Renderer::frame_cost`] or [`Renderer::check_frame`].
#[derive(Clone, Debug, PartialEq)]
pub struct FrameCost {
    /// Estimated wall-clock seconds.
    pub seconds: f64,
    /// Camera samples.
    pub samples: u64,
    /// Secondary rays per camera sample assumed: the worst case under the ray budget, or the
    /// mean of the pilot when [`FrameCost::piloted`].
    pub secondary_rays: f64,
    /// The ray trees' size was measured on pilot samples (see [`Renderer::check_frame`]).
    pub piloted: bool,
    /// The most expensive material and its worst-case nanoseconds per packet.
    pub costliest: (String, u64),
}

/// Camera samples of the pilot [`Renderer::check_frame`] traces when the worst case is over
/// the threshold: an 8 × 8 grid over the band.
pub const PILOT_SAMPLES: u32 = 64;

impl Renderer {
    /// The worst-case cost of rendering `rows` rows of `width` pixels at `spp` samples on
    /// `threads` threads (see the module documentation).
    pub fn frame_cost(&self, width: u32, rows: u32, spp: u32, threads: usize) -> FrameCost {
        let samples = width as u64 * rows as u64 * spp as u64;
        let m = material_costs(&self.materials);
        let secondary_rays = self
            .scene
            .limits
            .rays
            .worst_case_rays(m.branching, self.scene.settings.max_depth);
        let rays = samples as f64 * (1.0 + secondary_rays as f64);
        FrameCost {
            seconds: rays * m.per_ray_ns * 1e-9 / parallelism(threads),
            samples,
            secondary_rays: secondary_rays as f64,
            piloted: false,
            costliest: m.costliest,
        }
    }

    /// The cost of the band `y0..y1` of a `width × height` frame at `spp` with the ray trees'
    /// size measured: [`PILOT_SAMPLES`] camera samples on a grid over the band are traced and
    /// shaded as the render would (their results are dropped), and the frame is estimated
    /// from their shadings and rays per sample, each shading at the costliest material's
    /// worst case. It shades on the calling thread, which needs a deep stack in debug builds
    /// ([`SHADING_STACK_BYTES`](super::pool::SHADING_STACK_BYTES); `Renderer::render_rows` calls
    /// it in its pool).
    pub fn pilot_cost(
        &self,
        width: u32,
        height: u32,
        (y0, y1): (u32, u32),
        spp: u32,
        threads: usize,
    ) -> FrameCost {
        let camera = self.scene.camera.with_size(width, height);
        let side = (PILOT_SAMPLES as f64).sqrt() as u32;
        let seed = self.scene.settings.seed;
        let mut queries = Vec::with_capacity((side * side) as usize);
        for j in 0..side {
            for i in 0..side {
                let x = ((2 * i + 1) as u64 * width as u64 / (2 * side) as u64) as u32;
                let y = y0 + ((2 * j + 1) as u64 * (y1 - y0) as u64 / (2 * side) as u64) as u32;
                let s = (j * side + i) % spp;
                let pixel = (x, y);
                let q = camera_query(&camera, pixel, s, spp, self.sampler, seed);
                queries.push(q);
            }
        }
        let mut worker = Worker::default();
        let mut radiance = vec![Vec3::ZERO; queries.len()];
        self.shade_rays(&mut worker, &queries, 0, &mut radiance);
        let n = queries.len() as f64;
        let shadings = worker.stats.samples.iter().sum::<u64>() as f64 / n;
        let rays = worker.stats.rays as f64 / n;
        let m = material_costs(&self.materials);
        let samples = width as u64 * (y1 - y0) as u64 * spp as u64;
        let per_sample =
            shadings * (m.costliest.1 as f64 / 64.0 + SHADING_NS as f64) + rays * RAY_NANOS as f64;
        FrameCost {
            seconds: samples as f64 * per_sample * 1e-9 / parallelism(threads),
            samples,
            secondary_rays: (rays - 1.0).max(0.0),
            piloted: true,
            costliest: m.costliest,
        }
    }

    /// Checks a render of rows `y0..y1` of a `width × height` frame at `spp` on `threads`
    /// threads against the limits, and returns its estimated cost. Memory: the film and the
    /// renderer's working memory. Time: the worst case ([`Renderer::frame_cost`]); if that
    /// is over [`Limits::max_frame_seconds`](crate::budget::Limits::max_frame_seconds) but
    /// camera rays alone are not, the ray trees are measured on a pilot
    /// ([`Renderer::pilot_cost`]) and that estimate decides.
    pub fn check_frame(
        &self,
        width: u32,
        height: u32,
        (y0, y1): (u32, u32),
        spp: u32,
        threads: usize,
    ) -> Result<FrameCost, SceneError> {
        let limits = &self.scene.limits;
        let path = &self.scene.path;
        let rows = y1 - y0;
        limits.memory.check(
            path,
            &format!("the film of {width}x{rows} pixels and the render's working memory"),
            self.render_bytes(width, rows, threads),
        )?;
        let worst = self.frame_cost(width, rows, spp, threads);
        let Some(max) = limits.max_frame_seconds else {
            return Ok(worst);
        };
        if worst.seconds <= max {
            return Ok(worst);
        }
        let camera_only = worst.seconds / (1.0 + worst.secondary_rays);
        let cost = if camera_only > max {
            worst
        } else {
            self.pilot_cost(width, height, (y0, y1), spp, threads)
        };
        if cost.seconds > max {
            return Err(SceneError::FrameCost {
                path: path.clone(),
                seconds: cost.seconds,
                limit: max,
                what: format!(
                    "{} camera samples{}, material `{}` up to {} per packet of 64",
                    cost.samples,
                    match (cost.secondary_rays > 0.0, cost.piloted) {
                        (false, _) => String::new(),
                        (true, true) => format!(
                            ", about {:.0} secondary rays each (measured)",
                            cost.secondary_rays
                        ),
                        (true, false) => {
                            format!(", up to {:.0} secondary rays each", cost.secondary_rays)
                        }
                    },
                    cost.costliest.0,
                    Seconds(cost.costliest.1 as f64 * 1e-9)
                ),
            });
        }
        Ok(cost)
    }

    /// What a render of `rows` rows of `width` pixels on `threads` threads holds at once
    /// besides the prepared scene, as `Renderer::render_rows` streams it: the tiles and rows it
    /// holds ([`held_bytes`]) and each thread's worker ([`worker_bytes`]). The film of an
    /// in-memory `Renderer::render` is checked apart.
    pub fn render_bytes(&self, width: u32, rows: u32, threads: usize) -> u64 {
        let materials = &self.materials;
        let worker = worker_bytes(
            materials,
            self.scene.settings.max_depth,
            self.packet_width,
            RAYS_PER_BATCH,
        );
        let aovs = self.aovs.components();
        held_bytes(width, rows, threads, materials.len(), aovs) + threads as u64 * worker
    }
}
