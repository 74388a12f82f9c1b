//! [`Film`]: rendered pixels (linear radiance), and the image files they go to: PNG
//! (clamped to [0, 1], sRGB-encoded, 8 bits) or OpenEXR (linear 32-bit float RGB).
//!
//! # Output files
//!
//! - **Checked first.** [`OutputTarget::prepare`] checks an output path before any work: the
//!   extension, the kind of file already there (not a directory, device, FIFO or read-only
//!   file), and the directory, which is created if missing and must accept a new file.
//!   [`OutputTarget::refuse_inputs`] then compares it by file identity (device and inode, or
//!   the canonical path) with every input of the render, [`crate::Scene::inputs`], so no
//!   render overwrites its own scene, mesh, texture or shader.
//! - **Never half written.** Rows are encoded into a temporary file created exclusively (an
//!   unpredictable name, `O_EXCL`) beside the target, which is renamed over the target only
//!   once complete and on disk; an error removes it and leaves the old file as it was. A
//!   symbolic link at the output path is replaced by the file, so what it pointed to is never
//!   written.
//!   [`remove_temporary_files`] removes those still open, for a signal handler.
//! - **Streamed.** [`write_image`] takes rows as they are produced: the renderer hands over
//!   each row of tiles as it finishes (`Renderer::render_rows` in [`crate::frame`]), so
//!   memory holds a few rows of tiles, not the frame; [`merge`] reads one band and one row
//!   at a time.
//!   [`Film`] keeps the pixels in memory for callers that want them.
//! - **Reproducible.** The bytes depend only on the pixels: fixed compression, blocks in
//!   increasing order, no time stamps (see [`writer`]).
//!
//! # Tiles for render farms
//!
//! `poxel render --tile I/N` renders horizontal band `I` (0-based) of `N` — rows
//! `⌊I·H/N⌋ .. ⌊(I+1)·H/N⌋` — and writes just those rows, with a [`Band`] record in the file
//! (a PNG `tEXt` chunk `poxel-band`, an EXR string attribute `poxelBand`) naming the index,
//! the count, the frame size and the rows. `poxel merge -o OUT BAND…` reads those records,
//! orders the bands itself and refuses a duplicate, a missing band, bands of different frames
//! and files of another format or without the record; since every pixel is computed
//! independently of the others, the merged file is byte-identical to a single render of the
//! frame (it carries no band record). With a Slurm job array:
//!
//! ```text
//! #SBATCH --array=0-7
//! poxel render scene.toml --tile $SLURM_ARRAY_TASK_ID/8 -o bands/$SLURM_ARRAY_TASK_ID.png
//! # afterwards, in any order:
//! poxel merge -o frame.png bands/*.png
//! ```
//!
//! or with GNU parallel: `parallel poxel render scene.toml --tile {}/8 -o bands/{}.png ::: {0..7}`.

pub mod aov;
mod band;
mod merge;
mod target;
mod temp;
pub mod writer;

pub use aov::{Aov, AovSet};
pub use band::{band, Band};
pub use merge::merge;
pub use target::{check_replaceable, OutputTarget};
pub use temp::remove_temporary_files;
pub use writer::{write_image, ImageLayout, RowWriter};

use crate::colour::linear_to_srgb;
use crate::error::SceneError;
use glam::Vec3;
use std::io::Write;
use std::path::{Path, PathBuf};
use temp::TempOutput;

/// The largest image side a film, a band record or a render takes: beyond it a size is more
/// likely a typo than a request.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// Rendered pixels: rows `y0 .. y0 + rows` of a `width × height` frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// First row held.
    pub y0: u32,
    /// Rows held.
    pub rows: u32,
    /// The band (index, count) of `--tile I/N` these rows are, written into the file; `None`
    /// for a whole frame.
    pub tile: Option<(u32, u32)>,
    /// Linear RGB radiance, row by row.
    pub pixels: Vec<[f32; 3]>,
    /// The AOVs held beside the image ([`aov`]; none by default).
    pub aovs: AovSet,
    /// Their values: per pixel, row by row, the components of each AOV of [`Film::aovs`] in
    /// [`AovSet::iter`] order ([`AovSet::components`] a pixel).
    pub aov_values: Vec<f32>,
}

/// The output formats.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Format {
    /// PNG, 8-bit sRGB.
    Png,
    /// OpenEXR, linear float.
    Exr,
}

impl Format {
    /// The format a file name asks for.
    pub fn of(path: &Path) -> Result<Format, SceneError> {
        match path
            .extension()
            .map(|e| e.to_string_lossy().to_lowercase())
            .as_deref()
        {
            Some("png") => Ok(Format::Png),
            Some("exr") => Ok(Format::Exr),
            _ => Err(SceneError::Output {
                path: path.to_path_buf(),
                message: "the output must end in .png or .exr".into(),
            }),
        }
    }

    /// `PNG` or `EXR`.
    pub fn name(self) -> &'static str {
        match self {
            Format::Png => "PNG",
            Format::Exr => "EXR",
        }
    }
}

/// The 8-bit sRGB encoding of a linear value (clamped to [0, 1]; NaN → 0).
pub fn srgb8(c: f32) -> u8 {
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    (linear_to_srgb(c) * 255.0 + 0.5) as u8
}

impl Film {
    /// A black film of `rows` rows from `y0`.
    pub fn new(width: u32, height: u32, y0: u32, rows: u32) -> Film {
        Film {
            width,
            height,
            y0,
            rows,
            tile: None,
            pixels: vec![[0.0; 3]; width as usize * rows as usize],
            aovs: AovSet::NONE,
            aov_values: Vec::new(),
        }
    }

    /// A sink for `Renderer::render_rows` that fills the film's rows (radiance and AOV values)
    /// in order, top to bottom.
    pub fn row_sink(
        &mut self,
    ) -> impl FnMut(&[[f32; 3]], &[f32]) -> Result<(), SceneError> + Send + '_ {
        let mut at = 0;
        move |row, aovs| {
            self.pixels[at..at + row.len()].copy_from_slice(row);
            at += row.len();
            self.aov_values.extend_from_slice(aovs);
            Ok(())
        }
    }

    /// The values of AOV `aov` of pixel `(x, y)` (frame coordinates), if the film holds it.
    pub fn aov(&self, aov: Aov, x: u32, y: u32) -> Option<&[f32]> {
        if !self.aovs.contains(aov) {
            return None;
        }
        let n = self.aovs.components();
        let offset: usize = (self.aovs.iter())
            .take_while(|&a| a != aov)
            .map(|a| a.channels().len())
            .sum();
        let i = ((y - self.y0) * self.width + x) as usize * n + offset;
        Some(&self.aov_values[i..i + aov.channels().len()])
    }

    /// Writes AOV `aov` as its 8-bit preview PNG ([`aov::preview_row`]) to `target`,
    /// atomically (with the band record of a band).
    pub fn write_aov_preview(&self, aov: Aov, target: &OutputTarget) -> Result<(), SceneError> {
        let n = self.aovs.components();
        let k = aov.channels().len();
        let offset: usize = (self.aovs.iter())
            .take_while(|&a| a != aov)
            .map(|a| a.channels().len())
            .sum();
        let values: Vec<f32> = self
            .aov_values
            .chunks(n.max(1))
            .flat_map(|px| px[offset..offset + k].iter().copied())
            .collect();
        let range = aov::preview_range(aov, &values);
        let layout = ImageLayout {
            aovs: AovSet::NONE,
            ..self.layout()
        };
        let mut bytes = Vec::new();
        write_image(target, layout, |rows| {
            for row in values.chunks(self.width.max(1) as usize * k) {
                aov::preview_row(aov, row, &range, &mut bytes);
                rows.srgb8_row(&bytes)?;
            }
            Ok(())
        })
    }

    /// Sets pixel `(x, y)` (frame coordinates).
    pub fn set(&mut self, x: u32, y: u32, c: Vec3) {
        let i = ((y - self.y0) * self.width + x) as usize;
        self.pixels[i] = c.to_array();
    }

    /// Pixel `(x, y)` (frame coordinates).
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        self.pixels[((y - self.y0) * self.width + x) as usize]
    }

    /// The 8-bit sRGB encoding of the pixels (values clamped to [0, 1]; NaN → 0).
    pub fn to_srgb8(&self) -> Vec<u8> {
        self.pixels.iter().flat_map(|p| p.map(srgb8)).collect()
    }

    /// The file layout of these rows (with the band record when [`Film::tile`] is set).
    pub fn layout(&self) -> ImageLayout {
        ImageLayout {
            width: self.width,
            rows: self.rows,
            band: self
                .tile
                .and_then(|(i, n)| Band::new(i, n, self.width, self.height)),
            aovs: self.aovs,
            alpha: false,
        }
    }

    /// The layout of the image file of this film in `format`: a PNG holds no AOV channels
    /// (its AOVs are preview files of their own, [`Film::write_aov_preview`]).
    fn layout_for(&self, format: Format) -> ImageLayout {
        let mut layout = self.layout();
        if format == Format::Png {
            layout.aovs = AovSet::NONE;
        }
        layout
    }

    fn fill(&self, layout: ImageLayout, rows: &mut dyn RowWriter) -> Result<(), SceneError> {
        let w = self.width.max(1) as usize;
        if layout.aovs.is_empty() {
            return self
                .pixels
                .chunks(w)
                .try_for_each(|row| rows.linear_row(row));
        }
        let n = self.aovs.components();
        self.pixels
            .chunks(w)
            .zip(self.aov_values.chunks(w * n))
            .try_for_each(|(row, aovs)| rows.layered_row(row, aovs))
    }

    /// The file [`Film::write`] writes, in memory.
    pub fn encode(&self, format: Format) -> Result<Vec<u8>, SceneError> {
        let mut bytes = std::io::Cursor::new(Vec::new());
        let layout = self.layout_for(format);
        writer::encode(&mut bytes, format, layout, Path::new("<memory>"), |rows| {
            self.fill(layout, rows)
        })?;
        Ok(bytes.into_inner())
    }

    /// Writes the film to `path` (format from the extension; directories created), atomically.
    pub fn write(&self, path: &Path) -> Result<(), SceneError> {
        self.write_to(&OutputTarget::prepare(path)?)
    }

    /// Writes the film to a checked output, atomically (an EXR with the film's AOVs as
    /// channels; a PNG the image only).
    pub fn write_to(&self, target: &OutputTarget) -> Result<(), SceneError> {
        let layout = self.layout_for(target.format);
        write_image(target, layout, |rows| self.fill(layout, rows))
    }
}

/// Writes `bytes` to a temporary file beside `path` (whose directory must exist), then
/// renames it over `path`.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), SceneError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(SceneError::Output {
            path: path.to_path_buf(),
            message: format!("directory {} does not exist", dir.display()),
        });
    }
    let mut temp = TempOutput::create(&dir, path)?;
    temp.file()
        .write_all(bytes)
        .map_err(|source| SceneError::Write {
            path: path.to_path_buf(),
            source,
        })?;
    temp.persist()
}
