//! Budgets that keep accepted input from exhausting the machine: memory, estimated before it
//! is allocated and held against a limit (`poxel render --memory-limit SIZE`); the frame's
//! worst-case time, estimated before rendering and refused above a threshold unless forced
//! (`--force`); and the number of worker threads.
//!
//! # Memory
//!
//! Every stage that allocates in proportion to its input asks its [`MemoryBudget`] first: the
//! scene loader for each object's triangles (with the BVH they will need), OBJ parsing for
//! tobj's working memory, textures at their stored size with mips (and the decoder's buffer,
//! whose limit [`image::Limits`] is set from what is left), the BVH build, radiosity patches,
//! the film of the band being rendered with the renderer's working memory, and the `--vary`
//! caches. What stays allocated is *held*; working memory is only *checked* (it is freed
//! before the next stage). Over the limit is an error before anything is allocated
//! ([`SceneError::MemoryLimit`]), with the estimate and the limit.
//!
//! The estimates are upper bounds from sizes in this crate and per-item figures measured on
//! the libraries (tobj, obvhs, image): the measurements are next to the constants.
//!
//! The default limit ([`machine_memory_limit`]) is three quarters of the machine's memory
//! (`MemTotal` in `/proc/meminfo`), at most what is available now (`MemAvailable`) and at
//! most a cgroup memory limit if one is set; where `/proc/meminfo` cannot be read it is
//! [`FALLBACK_MEMORY_LIMIT`].
//!
//! # Frame time
//!
//! [`Renderer::frame_cost`] bounds the frame's time from the programs' weighted cost bounds
//! ([`poxel_vm::VerifiedProgram::weighted_cost_bound`], each op weighted by its cost measured
//! on the development machine, [`op_nanoseconds`]), the number of samples, the worst-case
//! number of secondary rays per camera sample under the ray budget
//! ([`crate::shade::RayBudget::worst_case_rays`]) and the transparent layers a ray may pass.
//! Packets are assumed full (they are for camera rays; secondary rays spread over several
//! materials fill them less), so the figure is a worst case of the *work*, meant to catch
//! frames that would take days, not to predict seconds. When that worst case is above the
//! threshold but camera rays alone are not, the size of the ray trees is measured on a pilot
//! of [`PILOT_SAMPLES`] camera samples ([`Renderer::pilot_cost`]) and that estimate decides:
//! the worst case assumes every sample's tree is as large as the budget allows. Above
//! [`DEFAULT_MAX_FRAME_SECONDS`] the render is refused ([`SceneError::FrameCost`]) unless
//! [`Limits::max_frame_seconds`] is `None` (`--force`); the same threshold applies to the
//! radiosity solve's visibility rays ([`check_radiosity_time`]).

use crate::error::SceneError;
use crate::shade::RayBudget;
use crate::Renderer;
use poxel_vm::Op;
use std::fmt;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// The limit when the machine's memory cannot be read (no `/proc/meminfo`): 4 GiB.
pub const FALLBACK_MEMORY_LIMIT: u64 = 4 << 30;
/// What the program itself takes before any scene (code, the compiled standard library, thread
/// stacks): a render of the Cornell box peaks at 15 MiB resident in all.
pub const PROGRAM_BYTES: u64 = 32 << 20;
/// Frames whose worst-case time is estimated above this many seconds (one hour) are refused
/// unless forced.
pub const DEFAULT_MAX_FRAME_SECONDS: f64 = 3600.0;
/// At most this many worker threads per core (`--threads`): more only adds start-up time and
/// memory (each thread keeps its own packets).
pub const MAX_THREADS_PER_CORE: usize = 4;

/// What a render may use: memory, frame time and secondary rays.
#[derive(Clone, Debug)]
pub struct Limits {
    /// The memory limit and what is held of it.
    pub memory: MemoryBudget,
    /// Refuse frames estimated to take longer than this (seconds); `None` renders them anyway
    /// (`--force`).
    pub max_frame_seconds: Option<f64>,
    /// Secondary rays per camera sample.
    pub rays: RayBudget,
}

impl Default for Limits {
    /// The machine's default memory limit, [`DEFAULT_MAX_FRAME_SECONDS`] and the default
    /// ray budget.
    fn default() -> Limits {
        Limits::with_memory(machine_memory_limit())
    }
}

impl Limits {
    /// The default limits with a memory limit of `bytes`, of which [`PROGRAM_BYTES`] are held
    /// for the program itself.
    pub fn with_memory(bytes: u64) -> Limits {
        let mut memory = MemoryBudget::new(bytes);
        memory.held = PROGRAM_BYTES.min(bytes);
        Limits {
            memory,
            max_frame_seconds: Some(DEFAULT_MAX_FRAME_SECONDS),
            rays: RayBudget::default(),
        }
    }
}

/// A memory limit and the estimated bytes held against it.
#[derive(Debug)]
pub struct MemoryBudget {
    limit: u64,
    held: u64,
    /// The largest item held, for messages.
    largest: Option<(String, u64)>,
    /// The largest estimate checked so far (held plus working memory).
    peak: AtomicU64,
}

impl Clone for MemoryBudget {
    fn clone(&self) -> MemoryBudget {
        MemoryBudget {
            limit: self.limit,
            held: self.held,
            largest: self.largest.clone(),
            peak: AtomicU64::new(self.peak()),
        }
    }
}

impl MemoryBudget {
    /// A budget of `limit` bytes with nothing held.
    pub fn new(limit: u64) -> MemoryBudget {
        MemoryBudget {
            limit,
            held: 0,
            largest: None,
            peak: AtomicU64::new(0),
        }
    }

    /// The limit in bytes.
    pub fn limit(&self) -> u64 {
        self.limit
    }

    /// The bytes held so far.
    pub fn held(&self) -> u64 {
        self.held
    }

    /// The largest estimate that passed a check so far: the estimated peak of the stages
    /// checked (what `--stats` reports as `memory_bound`).
    pub fn peak(&self) -> u64 {
        self.peak.load(Ordering::Relaxed)
    }

    /// The bytes still free.
    pub fn remaining(&self) -> u64 {
        self.limit.saturating_sub(self.held)
    }

    /// Checks that `bytes` more for `what` fit beside what is held, without holding them
    /// (working memory). The error names `path` (the file the item comes from) and `what`.
    pub fn check(&self, path: &Path, what: &str, bytes: u64) -> Result<(), SceneError> {
        let needed = self.held.saturating_add(bytes);
        if needed <= self.limit {
            self.peak.fetch_max(needed, Ordering::Relaxed);
            return Ok(());
        }
        let mut what = format!("{what}: {}", Size(bytes));
        if let Some((largest, size)) = &self.largest {
            if *size > bytes / 4 {
                what.push_str(&format!("; already held: {largest}: {}", Size(*size)));
            }
        }
        Err(SceneError::MemoryLimit {
            path: path.to_path_buf(),
            needed,
            limit: self.limit,
            what,
        })
    }

    /// [`MemoryBudget::check`], then holds the bytes.
    pub fn hold(&mut self, path: &Path, what: &str, bytes: u64) -> Result<(), SceneError> {
        self.check(path, what, bytes)?;
        self.held += bytes;
        if self.largest.as_ref().is_none_or(|(_, b)| bytes > *b) {
            self.largest = Some((what.to_string(), bytes));
        }
        Ok(())
    }
}

/// A byte count shown as `7.2 GiB`, `512.0 MiB`, `640 B`.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Size(pub u64);

impl fmt::Display for Size {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const UNITS: [&str; 6] = ["KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
        if self.0 < 1024 {
            return write!(f, "{} B", self.0);
        }
        let mut x = self.0 as f64 / 1024.0;
        let mut unit = 0;
        while x >= 1024.0 && unit + 1 < UNITS.len() {
            x /= 1024.0;
            unit += 1;
        }
        write!(f, "{x:.1} {}", UNITS[unit])
    }
}

/// Parses a memory size: a number of bytes with an optional binary unit `K`, `M`, `G` or `T`
/// (also written `KB`/`KiB`, any case), e.g. `8G`, `512M`, `1.5G`, `1000000`. At least 1 MiB,
/// at most 1 EiB.
pub fn parse_size(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let digits = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(digits);
    let number: f64 = number
        .parse()
        .map_err(|_| format!("`{text}`: expected a size such as 8G or 512M"))?;
    let shift = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 0,
        "k" | "kb" | "kib" => 10,
        "m" | "mb" | "mib" => 20,
        "g" | "gb" | "gib" => 30,
        "t" | "tb" | "tib" => 40,
        _ => {
            return Err(format!(
                "`{text}`: unknown unit `{unit}` (use K, M, G or T)"
            ))
        }
    };
    let bytes = number * (1u64 << shift) as f64;
    if !(bytes >= (1u64 << 20) as f64 && bytes <= (1u64 << 60) as f64) {
        return Err(format!("`{text}`: must be between 1M and 1024P"));
    }
    Ok(bytes as u64)
}

/// The default memory limit: three quarters of `MemTotal`, at most `MemAvailable` and at most
/// a cgroup limit (v2 `memory.max` or v1 `memory.limit_in_bytes`); [`FALLBACK_MEMORY_LIMIT`]
/// where `/proc/meminfo` cannot be read.
pub fn machine_memory_limit() -> u64 {
    let Ok(info) = std::fs::read_to_string("/proc/meminfo") else {
        return FALLBACK_MEMORY_LIMIT;
    };
    let field = |name: &str| -> Option<u64> {
        let line = info.lines().find(|l| l.starts_with(name))?;
        let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kib.saturating_mul(1024))
    };
    let Some(total) = field("MemTotal:") else {
        return FALLBACK_MEMORY_LIMIT;
    };
    let mut limit = total / 4 * 3;
    if let Some(available) = field("MemAvailable:") {
        limit = limit.min(available);
    }
    for cgroup in [
        "/sys/fs/cgroup/memory.max",
        "/sys/fs/cgroup/memory/memory.limit_in_bytes",
    ] {
        let value = std::fs::read_to_string(cgroup).ok();
        if let Some(bytes) = value.and_then(|v| v.trim().parse::<u64>().ok()) {
            limit = limit.min(bytes / 4 * 3);
        }
    }
    limit.max(1 << 20)
}

/// The working memory and the kept memory (bytes) of the radiosity solution of a scene of
/// `triangles` triangles. The solver coarsens its patches to at most
/// [`MAX_PATCHES`](crate::radiosity::MAX_PATCHES) but keeps one per triangle at least, and
/// has up to three grid vertices per patch. Kept: the patches with their radiance, the
/// vertex radiance, two words per triangle. Working: the unshot power and gains, the
/// form-factor cache (or one row), and the vertex interpolation's hash map and keys.
pub fn radiosity_bytes(triangles: u64) -> (u64, u64) {
    use crate::radiosity::{Patch, MAX_CACHED_FORM_FACTORS, MAX_PATCHES};
    let patches = triangles.max(MAX_PATCHES as u64);
    let vertices = patches.saturating_mul(3);
    let patch = std::mem::size_of::<Patch>() as u64 + 12;
    // Per patch and per vertex, two sides of total and indirect radiance.
    let kept = patches
        .saturating_mul(patch + 36)
        .saturating_add(vertices.saturating_mul(48))
        .saturating_add(triangles.saturating_mul(8));
    // Two receiver sides per form-factor entry.
    let cache = patches
        .saturating_mul(patches)
        .min(MAX_CACHED_FORM_FACTORS as u64)
        .max(patches)
        .saturating_mul(8);
    // A hash map entry of the interpolation (48-byte key, 16-byte value, control byte,
    // load factor 7/8, doubling) and an optional key per vertex.
    let working = cache
        .saturating_add(patches.saturating_mul(48))
        .saturating_add(vertices.saturating_mul(2 * (2 * 80 + 56)));
    (working, kept)
}

/// Checks the radiosity solve's worst-case time against [`Limits::max_frame_seconds`]: its
/// visibility rays are at most `render.radiosity.max_rays`, and at most `rays` per form factor:
/// one row of form factors per patch when the whole matrix fits the cache (each row is
/// computed once), else one row per shot (at most 4 per patch), at `RAY_NS` each on every
/// core.
pub fn check_radiosity_time(scene: &crate::Scene) -> Result<(), SceneError> {
    use crate::radiosity::{MAX_CACHED_FORM_FACTORS, MAX_PATCHES, MAX_SHOTS};
    let Some(max) = scene.limits.max_frame_seconds else {
        return Ok(());
    };
    let settings = &scene.settings.radiosity;
    let patches = (scene.triangles.len() as u64).max(MAX_PATCHES as u64);
    let pairs = patches.saturating_mul(patches);
    let rows = if pairs <= MAX_CACHED_FORM_FACTORS as u64 {
        patches
    } else {
        patches.saturating_mul(4).min(MAX_SHOTS as u64)
    };
    let rays = rows
        .saturating_mul(patches)
        .saturating_mul(settings.rays as u64)
        .min(settings.max_rays);
    let seconds = rays as f64 * RAY_NS as f64 * 1e-9 / parallelism(usize::MAX);
    if seconds > max {
        return Err(SceneError::FrameCost {
            path: scene.path.clone(),
            seconds,
            limit: max,
            what: format!(
                "the radiosity solve: up to {rays} visibility rays (render.radiosity.rays per \
                 pair of patches, at most render.radiosity.max_rays)"
            ),
        });
    }
    Ok(())
}

/// The largest `--threads` accepted on this machine: [`MAX_THREADS_PER_CORE`] per core.
pub fn max_threads() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    cores * MAX_THREADS_PER_CORE
}

/// Checks a requested thread count: at least 1, at most [`max_threads`].
pub fn check_threads(threads: usize) -> Result<usize, String> {
    let max = max_threads();
    if threads == 0 {
        return Err("--threads must be at least 1".into());
    }
    if threads > max {
        return Err(format!(
            "--threads {threads} is more than {max} ({MAX_THREADS_PER_CORE} per core on this \
             machine)"
        ));
    }
    Ok(threads)
}

/// Nanoseconds one op costs over a full packet of 64 lanes, measured on the development
/// machine (`cargo bench --bench vm -- op_cost`: 21 ns for `add`, 142 for `sin`, 155 for
/// `exp`, 548 for `pow` with a different exponent per lane, 800 for 3-d `noise`, 970 for one
/// 3-d `fbm` octave), for the frame estimate. Host services count their per-lane work (a
/// texture lookup, a shadow ray, the BVH query of a secondary ray; the shading of the
/// secondary ray is counted separately). `program` is the op's program (an `fbm` whose
/// octave count is a constant costs that many octaves, otherwise 16, the interpreter's
/// clamp).
pub fn op_nanoseconds(program: &poxel_vm::Program, op: &Op) -> u64 {
    let n = |s: &poxel_vm::Shape| s.n() as u64;
    match op {
        Op::Noise { s, .. } => NOISE_NS * n(s),
        Op::Fbm { s, octaves, .. } => {
            let constant = program.consts.iter().find(|(r, _)| r == octaves);
            let octaves = constant.map_or(16.0, |&(_, v)| v.clamp(0.0, 16.0).ceil()) as u64;
            octaves.max(1) * NOISE_NS * n(s)
        }
        Op::Pow { s, .. } => POW_NS * n(s),
        Op::Atan2 { s, .. }
        | Op::Sin { s, .. }
        | Op::Cos { s, .. }
        | Op::Tan { s, .. }
        | Op::Asin { s, .. }
        | Op::Acos { s, .. }
        | Op::Atan { s, .. }
        | Op::Exp { s, .. }
        | Op::Exp2 { s, .. }
        | Op::Log { s, .. } => TRANSCENDENTAL_NS * n(s),
        Op::Texture { .. } => TEXTURE_NS,
        Op::Visible { .. } | Op::Trace { .. } | Op::Bounce { .. } => RAY_NS * 64,
        Op::LightSample { .. } => LIGHT_SAMPLE_NS,
        Op::LightPick { .. } => LIGHT_PICK_NS,
        Op::Radiosity { .. } | Op::RadiosityIndirect { .. } => RADIOSITY_NS,
        _ => PLAIN_NS,
    }
}

/// An arithmetic, move, mask or control op over a packet.
const PLAIN_NS: u64 = 25;
/// `exp`, `exp2`, `log`, the trigonometric functions, per component.
const TRANSCENDENTAL_NS: u64 = 200;
/// `pow`, per component.
const POW_NS: u64 = 600;
/// One noise octave, per dimension.
const NOISE_NS: u64 = 350;
/// A trilinear texture lookup in every lane.
const TEXTURE_NS: u64 = 4_000;
/// A light sample in every lane.
const LIGHT_SAMPLE_NS: u64 = 2_000;
/// A light drawn from the light hierarchy and sampled, in every lane: a descent of the tree
/// (two importance evaluations per level, some twenty levels for a million emitters).
const LIGHT_PICK_NS: u64 = 200_000;
/// A radiosity lookup in every lane.
const RADIOSITY_NS: u64 = 1_500;
/// One ray through the BVH (closest hit or occlusion).
const RAY_NS: u64 = 400;
/// The renderer's own work per shaded sample: the surface at the hit, filling the packet's
/// fields, sorting by material, reading the result back. With [`RAY_NS`] calibrated on the
/// example scenes (`poxel render … --stats`: 430 ns per ray in the Cornell box on two
/// threads, everything included), so that the estimate stays above the real time.
const SHADING_NS: u64 = 400;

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
        let m = self.material_costs();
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

    /// What the estimates need to know of the materials.
    fn material_costs(&self) -> MaterialCosts {
        // The most expensive material (ns per packet), and the most expensive and most tracing
        // of those that may let rays through.
        let mut costliest = (String::new(), 0u64);
        let (mut traces, mut layer_traces, mut layer_ns) = (0u64, 0u64, 0u64);
        let mut transparent = false;
        for m in &self.materials {
            let program = m.program.program();
            let ns = m
                .program
                .weighted_cost_bound(|op| op_nanoseconds(program, op));
            if ns > costliest.1 {
                costliest = (m.name.clone(), ns);
            }
            traces = traces.max(m.traces);
            if m.may_be_transparent {
                transparent = true;
                layer_traces = layer_traces.max(m.traces);
                layer_ns = layer_ns.max(ns);
            }
        }
        // A ray is shaded at up to MAX_LAYERS transparent surfaces, then at the surface that
        // stops it; each of those shadings may trace.
        let layers = if transparent {
            crate::shade::MAX_LAYERS as u64
        } else {
            0
        };
        // Per ray: its share of full packets, the BVH queries of the ray and its layers.
        let per_ray_ns = (costliest.1 + layers * layer_ns) as f64 / 64.0
            + (1 + layers) as f64 * (RAY_NS + SHADING_NS) as f64;
        MaterialCosts {
            per_ray_ns,
            branching: traces.saturating_add(layers.saturating_mul(layer_traces)),
            costliest,
        }
    }

    /// The cost of the band `y0..y1` of a `width × height` frame at `spp` with the ray trees'
    /// size measured: [`PILOT_SAMPLES`] camera samples on a grid over the band are traced and
    /// shaded as the render would (their results are dropped), and the frame is estimated
    /// from their shadings and rays per sample, each shading at the costliest material's
    /// worst case. It shades on the calling thread, which needs a deep stack in debug builds
    /// ([`crate::render::SHADING_STACK_BYTES`]; [`Renderer::render_rows`] calls it in its pool).
    pub fn pilot_cost(
        &self,
        width: u32,
        height: u32,
        (y0, y1): (u32, u32),
        spp: u32,
        threads: usize,
    ) -> FrameCost {
        use crate::shade::Worker;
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
                let q = crate::render::camera_query(&camera, pixel, s, spp, self.sampler, seed);
                queries.push(q);
            }
        }
        let mut worker = Worker::default();
        let mut radiance = vec![glam::Vec3::ZERO; queries.len()];
        self.shade_rays(&mut worker, &queries, 0, &mut radiance);
        let n = queries.len() as f64;
        let shadings = worker.stats.samples.iter().sum::<u64>() as f64 / n;
        let rays = worker.stats.rays as f64 / n;
        let m = self.material_costs();
        let samples = width as u64 * (y1 - y0) as u64 * spp as u64;
        let per_sample =
            shadings * (m.costliest.1 as f64 / 64.0 + SHADING_NS as f64) + rays * RAY_NS as f64;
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
    /// is over [`Limits::max_frame_seconds`] but camera rays alone are not, the ray trees are
    /// measured on a pilot ([`Renderer::pilot_cost`]) and that estimate decides.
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

    /// What a render of `rows` rows of `width` pixels holds at once besides the prepared
    /// scene, as [`Renderer::render_rows`] streams it: the finished tiles waiting for their row
    /// (at most the rows of tiles the threads may run ahead, plus the row being assembled; 12
    /// bytes per pixel and each tile's counters), the row handed to the sink and the encoder's
    /// block of 16 rows (12 bytes per pixel each, EXR), and per thread the packets of every ray
    /// depth, the ray-budget counters and the per-call material buckets. The film of an
    /// in-memory [`Renderer::render`] is checked apart.
    pub fn render_bytes(&self, width: u32, rows: u32, threads: usize) -> u64 {
        let tile = crate::render::TILE as u64;
        let tiles_per_row = (width as u64).div_ceil(tile);
        let tile_rows = (rows as u64).div_ceil(tile);
        let held_tiles = ((crate::render::AHEAD_ROWS as u64 + 1) * tiles_per_row
            + crate::render::AHEAD_TILES_PER_THREAD as u64 * threads as u64)
            .min(tiles_per_row * tile_rows);
        let nmat = self.materials.len() as u64;
        let levels = self.scene.settings.max_depth as u64 + 2;
        let registers = self
            .materials
            .iter()
            .map(|m| m.program.program().regs.len() as u64)
            .max()
            .unwrap_or(0);
        // A worker keeps a packet of every width up to the full one at each depth
        // (`shade::narrowest_width`).
        let pooled_lanes: u64 = poxel_vm::WIDTHS
            .iter()
            .filter(|&&w| w <= self.packet_width)
            .map(|&w| w as u64)
            .sum();
        let packets = levels * registers * pooled_lanes * 4;
        let batch = crate::render::RAYS_PER_BATCH as u64;
        let counters = batch * 4;
        let scratch = batch * 256 + levels * (nmat * 48 + self.packet_width as u64 * 512);
        let per_thread = packets + counters + scratch;
        let rows_held = width as u64 * 12 * (1 + 16);
        held_tiles * (tile * tile * 12 + nmat * 16 + 128) + rows_held + threads as u64 * per_thread
    }
}

/// What the frame estimates need of the materials.
struct MaterialCosts {
    /// Worst-case nanoseconds per traced ray: its shading and the shadings of the transparent
    /// layers it may pass, with their BVH queries.
    per_ray_ns: f64,
    /// The most secondary rays one ray's shadings may ask for.
    branching: u64,
    /// The most expensive material and its nanoseconds per packet.
    costliest: (String, u64),
}

/// The threads that run at once: `threads`, at most one per core.
fn parallelism(threads: usize) -> f64 {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    threads.clamp(1, cores) as f64
}

/// Seconds shown as `13.0 s`, `2.5 h`, `3.1 days`.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Seconds(pub f64);

impl fmt::Display for Seconds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = self.0;
        if s < 1e-3 {
            write!(f, "{:.1} µs", s * 1e6)
        } else if s < 1.0 {
            write!(f, "{:.1} ms", s * 1e3)
        } else if s < 3600.0 {
            write!(f, "{s:.1} s")
        } else if s < 86400.0 * 2.0 {
            write!(f, "{:.1} h", s / 3600.0)
        } else if s < 86400.0 * 1e4 {
            write!(f, "{:.1} days", s / 86400.0)
        } else {
            write!(f, "{:.1e} days", s / 86400.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_binary_units() {
        assert_eq!(parse_size("8G"), Ok(8 << 30));
        assert_eq!(parse_size("512M"), Ok(512 << 20));
        assert_eq!(parse_size("512mib"), Ok(512 << 20));
        assert_eq!(parse_size("1.5G"), Ok(3 << 29));
        assert_eq!(parse_size(" 2 GB "), Ok(2 << 30));
        assert_eq!(parse_size("1048576"), Ok(1 << 20));
        for bad in [
            "",
            "G",
            "8X",
            "-1G",
            "0",
            "1K",
            "nanG",
            "1e30",
            "99999999999T",
        ] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn sizes_display_in_binary_units() {
        assert_eq!(Size(640).to_string(), "640 B");
        assert_eq!(Size(3 << 29).to_string(), "1.5 GiB");
        assert_eq!(Size(512 << 20).to_string(), "512.0 MiB");
    }

    #[test]
    fn the_budget_holds_and_refuses_with_the_estimate() {
        let mut b = MemoryBudget::new(100 << 20);
        let path = Path::new("s.toml");
        b.hold(path, "triangles", 60 << 20).unwrap();
        b.check(path, "bvh", 40 << 20).unwrap();
        assert_eq!(b.held(), 60 << 20);
        let e = b.check(path, "texture t.png", 41 << 20).unwrap_err();
        let SceneError::MemoryLimit { needed, limit, .. } = &e else {
            panic!("{e}")
        };
        assert_eq!((*needed, *limit), (101 << 20, 100 << 20));
        let text = e.to_string();
        assert!(
            text.contains("101.0 MiB") && text.contains("100.0 MiB"),
            "{text}"
        );
        assert!(
            text.contains("texture t.png") && text.contains("triangles"),
            "{text}"
        );
    }

    #[test]
    fn thread_counts_are_bounded() {
        assert!(check_threads(0).is_err());
        assert_eq!(check_threads(1), Ok(1));
        assert!(check_threads(max_threads()).is_ok());
        assert!(check_threads(max_threads() + 1).is_err());
        assert!(check_threads(100_000).is_err());
    }

    #[test]
    fn the_machine_limit_is_positive() {
        assert!(machine_memory_limit() >= 1 << 20);
    }
}
