//! The samplers: where every random number of a render comes from.
//!
//! A number is a pure function of the camera sample — pixel, sample index, samples per pixel,
//! the scene's seed — and of a *dimension id*, so a pixel's value does not depend on which
//! other pixels are rendered, in which tile or on which thread. The dimension id names what
//! the number is for: the pixel position, a dimension `d` of the shaders' `sample(d)`, the
//! point on light `i` in the `k`-th light loop, the `k`-th light choice, the ray budget's
//! roulette. Each ray of a camera sample's tree has a *path* id (the camera ray's is fixed, a
//! child's is derived from its parent's and its ordinal among the parent's children), and the
//! dimension ids are derived from it: a child's dimensions differ from its parent's and its
//! siblings', and the same path position has the same dimension ids in every sample of a
//! pixel, so a sampler that correlates samples across the sample index stratifies bounces
//! too.
//!
//! Numbers come in pairs: a dimension id names a pair `(u, v)`, which is what the samplers
//! stratify ([`SamplerKind`]); the shaders' dimensions `2j` and `2j + 1` are pair `j`.

mod independent;
pub mod mis;
mod sobol;
mod stratified;

pub use sobol::GENERATORS;

use serde::Deserialize;
use std::fmt;
use std::str::FromStr;

/// The samplers, chosen by `[render] sampler` and `poxel render --sampler`.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SamplerKind {
    /// Uniform random numbers, independent across dimensions and samples.
    Independent,
    /// Jittered strata per dimension pair (`nx × ny = spp`), the strata of each pair visited
    /// in their own random order (pbrt's `StratifiedSampler`).
    Stratified,
    /// Each dimension pair the first two dimensions of Sobol's sequence (a (0, 2)-sequence),
    /// Owen-scrambled by a hash of pixel, seed and dimension id, with the sample index
    /// shuffled per dimension id (pbrt-v4's padded Sobol sampler with Burley's hash-based
    /// Owen scrambling). The most accurate per sample (`docs/bench.md`), so the default.
    #[default]
    Sobol,
}

impl SamplerKind {
    /// Every sampler.
    pub const ALL: [SamplerKind; 3] = [
        SamplerKind::Independent,
        SamplerKind::Stratified,
        SamplerKind::Sobol,
    ];

    /// The name in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Independent => "independent",
            SamplerKind::Stratified => "stratified",
            SamplerKind::Sobol => "sobol",
        }
    }
}

impl fmt::Display for SamplerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A sampler name that is none of [`SamplerKind::ALL`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown sampler `{0}`; the samplers are independent, stratified, sobol")]
pub struct UnknownSampler(pub String);

impl FromStr for SamplerKind {
    type Err = UnknownSampler;

    fn from_str(s: &str) -> Result<SamplerKind, UnknownSampler> {
        SamplerKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownSampler(s.to_string()))
    }
}

/// What a dimension id is for (its first component; see [`RaySampler`]).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
#[repr(u64)]
enum Domain {
    /// The image-plane position of a camera ray.
    Pixel = 1,
    /// A pair of the shaders' `sample(d)` dimensions.
    Shader,
    /// A pair of the numbers of a point on a light.
    LightPoint,
    /// A pair of light choices.
    LightChoice,
    /// A pair of the ray budget's roulette numbers (one per child).
    Roulette,
    /// A pair of the numbers of a point on a light drawn by `sample_lights`.
    DrawnLightPoint,
}

/// Which child of a ray a secondary ray is.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Child {
    /// The `n`-th ray the shaders asked for at the parent's hit (`trace`, `bounce`), counted
    /// from 0 per hit whether or not it was traced.
    Spawn(u32),
    /// The continuation behind a partly transparent surface.
    Behind,
}

/// One camera sample: what, besides the dimension id, every number of its ray tree depends
/// on.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
struct CameraSample {
    /// The hash of pixel and seed.
    pixel: u64,
    /// The sample index.
    index: u32,
    /// The sample index's bits reversed (the Sobol sampler works in that order).
    reversed_index: u32,
    /// Samples per pixel.
    spp: u32,
    /// Columns of the stratified sampler's strata (a divisor of `spp`; the rows are
    /// `spp / strata_x`).
    strata_x: u32,
    kind: SamplerKind,
}

/// The sampler of one ray: its camera sample and its path id.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct RaySampler {
    sample: CameraSample,
    path: u64,
}

/// The path id of camera rays.
const CAMERA_PATH: u64 = 0x6a09_e667_f3bc_c908;

impl RaySampler {
    /// The camera ray of sample `index` of `spp` of pixel `(x, y)` with sampler `kind` and
    /// the scene seed `seed`.
    pub fn camera(kind: SamplerKind, (x, y): (u32, u32), index: u32, spp: u32, seed: u64) -> Self {
        let spp = spp.max(1);
        RaySampler {
            sample: CameraSample {
                pixel: mix64(mix64(((y as u64) << 32) | x as u64) ^ mix64(seed ^ 0x5eed)),
                index,
                reversed_index: index.reverse_bits(),
                spp,
                strata_x: stratified::columns(spp),
                kind,
            },
            path: CAMERA_PATH,
        }
    }

    /// The sampler of this ray's child `child`.
    pub fn child(&self, child: Child) -> RaySampler {
        let ordinal = match child {
            Child::Spawn(n) => n as u64,
            Child::Behind => 1 << 32,
        };
        RaySampler {
            path: mix64(self.path.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ mix64(ordinal)),
            ..*self
        }
    }

    /// The offset in `[0, 1)²` of the camera ray within its pixel.
    pub fn pixel_offset(&self) -> [f32; 2] {
        self.pair(Domain::Pixel, 0, 0)
    }

    /// Shader dimensions `d`, `d + 1` and `d + 2` (`sample(d)`): the same `d` gives the same
    /// numbers on one ray, and dimension `d + 1` of a query at `d` is dimension `d + 1` of
    /// every other query.
    pub fn shader_dimensions(&self, d: u32) -> [f32; 3] {
        if d.is_multiple_of(2) {
            let [u, v] = self.pair(Domain::Shader, d / 2, 0);
            [u, v, self.first(Domain::Shader, d / 2 + 1, 0)]
        } else {
            let first = self.pair(Domain::Shader, d / 2, 0);
            let next = self.pair(Domain::Shader, d / 2 + 1, 0);
            [first[1], next[0], next[1]]
        }
    }

    /// The three numbers of the point on light `light` in the lane's light-loop call `call`
    /// (the first two one stratified pair: the point on a quad, disc or triangle; the third
    /// the triangle of a mesh light).
    pub fn light_point(&self, call: u32, light: u32) -> [f32; 3] {
        let [u, v] = self.pair(Domain::LightPoint, call, 2 * light as u64);
        [
            u,
            v,
            self.first(Domain::LightPoint, call, 2 * light as u64 + 1),
        ]
    }

    /// The three numbers of the point on the light drawn for slot `slot` of light-selection
    /// call `call` (as [`RaySampler::light_point`]'s, in their own dimensions).
    pub fn drawn_light_point(&self, call: u32, slot: u32) -> [f32; 3] {
        let [u, v] = self.pair(Domain::DrawnLightPoint, call, 2 * slot as u64);
        [
            u,
            v,
            self.first(Domain::DrawnLightPoint, call, 2 * slot as u64 + 1),
        ]
    }

    /// The number choosing the light of slot `slot` in light-selection call `call` (slots
    /// `2j` and `2j + 1` are one stratified pair).
    pub fn light_choice(&self, call: u32, slot: u32) -> f32 {
        self.pair(Domain::LightChoice, call, (slot / 2) as u64)[(slot % 2) as usize]
    }

    /// The ray budget's roulette number for the ray's child [`Child::Spawn`]`(n)`.
    pub fn roulette(&self, n: u32) -> f32 {
        self.pair(Domain::Roulette, n / 2, 0)[(n % 2) as usize]
    }

    /// The pair of dimension id `(path, domain, a, b)`: each sampler's pair of
    /// [`RaySampler::key`].
    #[inline(always)]
    fn pair(&self, domain: Domain, a: u32, b: u64) -> [f32; 2] {
        self.pair_of(self.key(domain, a, b))
    }

    /// The one hash of camera sample and dimension id `(path, domain, a, b)` (pixel and path
    /// are hashes already, so one more round of mixing keys the dimension). Inlined so that
    /// `mix64(b)` folds away for the constant `b` of most callers (`mix64(0) = 0`).
    #[inline(always)]
    fn key(&self, domain: Domain, a: u32, b: u64) -> u64 {
        let dimension = ((domain as u64) << 56 ^ (a as u64) << 24) ^ mix64(b);
        mix64(self.sample.pixel ^ self.path ^ dimension)
    }

    /// The first number of [`RaySampler::pair`]`(domain, a, b)`, computed alone where the
    /// sampler can (Sobol's dimension 0 needs neither the second dimension's table nor its
    /// scramble).
    #[inline(always)]
    fn first(&self, domain: Domain, a: u32, b: u64) -> f32 {
        let key = self.key(domain, a, b);
        match self.sample.kind {
            SamplerKind::Sobol => unit(sobol::first(key, self.sample.reversed_index)),
            _ => self.pair_of(key)[0],
        }
    }

    /// The pair of the dimension hashed with the camera sample as `key`.
    fn pair_of(&self, key: u64) -> [f32; 2] {
        let s = &self.sample;
        let [u, v] = match s.kind {
            SamplerKind::Independent => independent::pair(key, s.index),
            SamplerKind::Stratified => stratified::pair(key, s.index, s.spp, s.strata_x),
            SamplerKind::Sobol => sobol::pair(key, s.reversed_index),
        };
        [unit(u), unit(v)]
    }
}

/// Which light-loop call of a lane a light sample belongs to: the light loop visits lights in
/// increasing index order, so a light index not above the previous one starts the next call.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct LightCalls {
    /// Calls started so far.
    started: u32,
    /// The light index of the previous sample.
    last: u32,
}

impl LightCalls {
    /// The call (0-based) the sample of light `light` belongs to.
    pub fn call_of(&mut self, light: u32) -> u32 {
        if self.started == 0 || light <= self.last {
            self.started = self.started.saturating_add(1);
        }
        self.last = light;
        self.started - 1
    }
}

/// A sequential stream of uniform numbers (SplitMix64 of a counter), for tests and tools that
/// need many numbers from one seed; the renderer's own numbers come from [`RaySampler`].
#[derive(Copy, Clone, Debug)]
pub struct SplitMix(u64);

impl SplitMix {
    /// The stream of `seed`.
    pub fn new(seed: u64) -> SplitMix {
        SplitMix(mix64(seed))
    }

    /// The next uniform number in `[0, 1)` (24 random bits).
    pub fn next_f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        (mix64(self.0) >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// The SplitMix64 finalizer: a bijective 64-bit mix.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// `bits / 2³²` rounded down to 24 bits: a float in `[0, 1)`, exact.
#[inline]
fn unit(bits: u32) -> f32 {
    (bits >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

#[cfg(test)]
mod tests;
