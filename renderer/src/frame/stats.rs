//! What a render did ([`Stats`], for `--stats`): time per stage, rays, samples per material,
//! non-finite results, the memory estimate, how radiosity and specialization went.

use super::cost::FrameCost;
use crate::radiosity::{Solution, Stop};
use crate::renderer::Renderer;
use crate::shading::per_material;
use crate::shading::WorkerStats;
use serde::Serialize;
use std::collections::BTreeMap;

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
    /// The frame's estimated worst-case render time ([`super::cost`]).
    pub render_bound: f64,
    /// Inside the VM, summed over threads (includes the host services it calls).
    pub shade: f64,
    /// From the start of rendering to the first finished row (with `load`: the time to the
    /// first pixel); in a progressive render, to the first finished pass.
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
    /// ([`crate::budget::memory`]).
    pub memory_bound: u64,
    /// How the radiosity solve ended, when the scene has one.
    pub radiosity: Option<RadiosityStats>,
    /// What became of the materials' parameters (`--specialize`), when the render was made
    /// by `Prepared::render_rows` ([`crate::prepare`]).
    pub specialization: Option<SpecializationStats>,
    /// How a progressive render went ([`super::progressive`]); `None` for a render of all its
    /// samples at once.
    pub progressive: Option<ProgressiveStats>,
}

/// Why a progressive render ended.
#[derive(Copy, Clone, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Ended {
    /// Every sample per pixel was rendered.
    AllSamples,
    /// The time limit was reached ([`Passes::time_limit`](super::Passes::time_limit)).
    TimeLimit,
    /// The pass limit was reached ([`Passes::max_passes`](super::Passes::max_passes)).
    PassLimit,
    /// The [`StopFlag`](super::StopFlag) was set; the pass in flight was dropped.
    Stopped,
}

/// How a progressive render went, for `--stats`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ProgressiveStats {
    /// Samples per pixel reached: the image has the bytes of a render of this many.
    pub samples: u32,
    /// Passes finished.
    pub passes: u32,
    /// Why it ended.
    pub ended: Ended,
    /// The time limit in seconds, if there was one.
    pub time_limit: Option<f64>,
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

/// How the radiosity solve ended ([`Solution`]), for `--stats`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RadiosityStats {
    /// Shots taken.
    pub shots: usize,
    /// The unshot power left, relative to the emitted power.
    pub residual: f32,
    /// The residual the solve was asked to reach.
    pub tolerance: f32,
    /// Why it stopped.
    pub stop: Stop,
}

impl RadiosityStats {
    /// What `solution` reports of its solve.
    pub fn of(solution: &Solution) -> RadiosityStats {
        RadiosityStats {
            shots: solution.shots,
            residual: solution.residual,
            tolerance: solution.tolerance,
            stop: solution.stop,
        }
    }
}

impl Renderer {
    /// The [`Stats`] of a render with estimated cost `cost`, `render` seconds of rendering,
    /// `first_row` seconds to its first finished row (or pass) and the workers' counters.
    pub(super) fn stats_of(
        &self,
        cost: &FrameCost,
        render: f64,
        first_row: f64,
        stats: &WorkerStats,
    ) -> Stats {
        Stats {
            seconds: Seconds {
                load: 0.0,
                bvh: self.prepare_seconds.bvh,
                radiosity: self.prepare_seconds.radiosity,
                render,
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
            progressive: None,
        }
    }
}

/// `a - b`, counter by counter (`b` counted before `a`, by the same worker).
pub(super) fn subtract(a: &mut WorkerStats, b: &WorkerStats) {
    a.rays -= b.rays;
    a.shade -= b.shade;
    for (x, y) in a.samples.iter_mut().zip(&b.samples) {
        *x -= y;
    }
    for (x, y) in a.nonfinite.iter_mut().zip(&b.nonfinite) {
        *x -= y;
    }
}
