//! Frames: what a render covers ([`FramePlan`]), its cost checked first ([`cost`]), its tiles
//! ([`tiles`]) rendered by the threads of a pool ([`pool`]) from their camera samples
//! (`samples.rs`) and handed over row by row ([`render`]), and what it did ([`stats`]).
//!
//! Every number a camera sample's ray tree draws is a pure function of pixel, sample index,
//! samples per pixel, seed and what it is for
//! ([`RaySampler`](crate::sampling::RaySampler)), and every pixel sums its samples in sample
//! order, so a pixel's value depends only on the pixel: a band rendered alone is
//! bit-identical to the same rows of the full frame.

pub mod cost;
pub mod pool;
pub mod progressive;
pub mod render;
pub(crate) mod samples;
pub mod stats;
mod stop;
pub mod tiles;

pub use cost::FrameCost;
pub use progressive::{Ended, PassDone, Passes, Progressed};
pub use stats::{ProgressiveStats, RadiosityStats, SpecializationStats, Stats};
pub use stop::StopFlag;

use crate::error::SceneError;
use crate::film::{band, AovSet, Band, ImageLayout, MAX_IMAGE_SIDE};
use crate::renderer::Renderer;
use crate::scene::MAX_SPP;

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
    /// Called with (tiles done, tiles in total) as tiles finish (in a progressive render:
    /// of the pass being rendered).
    pub progress: Option<Box<dyn Fn(u64, u64) + Send + Sync>>,
    /// Stops the render early when set ([`StopFlag`]: checked before each tile).
    pub stop: Option<StopFlag>,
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
    /// The AOVs computed beside the image (the renderer's, [`Renderer::aovs`]).
    pub aovs: AovSet,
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
            aovs: self.aovs,
            alpha: false,
        }
    }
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
        if width == 0 || height == 0 || width > MAX_IMAGE_SIDE {
            return Err(bad(format!("image size {width}x{height} is out of range")));
        }
        if height > MAX_IMAGE_SIDE || spp == 0 || spp > MAX_SPP {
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
            aovs: self.aovs,
        })
    }
}
