//! [`Film`]: the rendered pixels (linear radiance), and writing them as PNG (clamped to
//! [0, 1], sRGB-encoded, 8 bits) or OpenEXR (linear 32-bit float RGB).
//!
//! Files are written to a temporary file next to the target and renamed into place, so a
//! failed or interrupted render never leaves a partial image.
//!
//! # Tiles for render farms
//!
//! `poxel render --tile I/N` renders horizontal band `I` (0-based) of `N` — rows
//! `⌊I·H/N⌋ .. ⌊(I+1)·H/N⌋` — and writes just those rows. `poxel merge -o OUT TILE…` stacks
//! bands top to bottom in the order given; since every pixel is computed independently of
//! the others, the result is byte-identical to a single render. With a Slurm job array:
//!
//! ```text
//! #SBATCH --array=0-7
//! poxel render scene.toml --tile $SLURM_ARRAY_TASK_ID/8 -o band_$SLURM_ARRAY_TASK_ID.png
//! # afterwards:
//! poxel merge -o frame.png band_{0..7}.png
//! ```
//!
//! or with GNU parallel: `parallel poxel render scene.toml --tile {}/8 -o band_{}.png ::: {0..7}`.

use crate::error::SceneError;
use crate::texture::linear_to_srgb;
use glam::Vec3;
use image::{ImageBuffer, ImageFormat, Rgb};
use std::io::Write;
use std::path::{Path, PathBuf};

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
    /// Linear RGB radiance, row by row.
    pub pixels: Vec<[f32; 3]>,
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
}

impl Film {
    /// A black film of `rows` rows from `y0`.
    pub fn new(width: u32, height: u32, y0: u32, rows: u32) -> Film {
        Film {
            width,
            height,
            y0,
            rows,
            pixels: vec![[0.0; 3]; (width * rows) as usize],
        }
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
        self.pixels
            .iter()
            .flat_map(|p| {
                p.map(|c| {
                    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
                    (linear_to_srgb(c) * 255.0 + 0.5) as u8
                })
            })
            .collect()
    }

    /// Encodes the film (just its rows) in `format`.
    pub fn encode(&self, format: Format) -> Result<Vec<u8>, String> {
        let mut bytes = std::io::Cursor::new(Vec::new());
        match format {
            Format::Png => {
                let img: ImageBuffer<Rgb<u8>, _> =
                    ImageBuffer::from_raw(self.width, self.rows, self.to_srgb8())
                        .ok_or("pixel buffer size mismatch")?;
                img.write_to(&mut bytes, ImageFormat::Png)
                    .map_err(|e| e.to_string())?;
            }
            Format::Exr => {
                let data: Vec<f32> = self.pixels.iter().flatten().copied().collect();
                let img: ImageBuffer<Rgb<f32>, _> =
                    ImageBuffer::from_raw(self.width, self.rows, data)
                        .ok_or("pixel buffer size mismatch")?;
                img.write_to(&mut bytes, ImageFormat::OpenExr)
                    .map_err(|e| e.to_string())?;
            }
        }
        Ok(bytes.into_inner())
    }

    /// Writes the film to `path` (format from the extension), atomically.
    pub fn write(&self, path: &Path) -> Result<(), SceneError> {
        let format = Format::of(path)?;
        let bytes = self.encode(format).map_err(|message| SceneError::Output {
            path: path.to_path_buf(),
            message,
        })?;
        write_atomically(path, &bytes)
    }
}

/// Writes `bytes` to a temporary file beside `path`, then renames it over `path`.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), SceneError> {
    let err = |message: String| SceneError::Output {
        path: path.to_path_buf(),
        message,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(err(format!("directory {} does not exist", dir.display())));
    }
    let name = path
        .file_name()
        .ok_or_else(|| err("not a file name".into()))?
        .to_string_lossy()
        .into_owned();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(e.to_string()));
    }
    Ok(())
}

/// Stacks tile images (bands from `--tile I/N`, top to bottom in the order given) into one
/// image at `out`. The tiles must have the same width and the format of `out`.
pub fn merge(tiles: &[PathBuf], out: &Path) -> Result<(), SceneError> {
    let format = Format::of(out)?;
    if tiles.is_empty() {
        return Err(SceneError::Output {
            path: out.to_path_buf(),
            message: "no tiles to merge".into(),
        });
    }
    let mut width = None;
    let mut rows = 0u32;
    let mut rgb8: Vec<u8> = Vec::new();
    let mut rgbf: Vec<f32> = Vec::new();
    for t in tiles {
        let terr = |message: String| SceneError::Texture {
            path: t.clone(),
            message,
        };
        if Format::of(t)? != format {
            return Err(terr(format!(
                "a tile's format must match the output's ({})",
                out.display()
            )));
        }
        let img = image::ImageReader::open(t)
            .map_err(|e| SceneError::read(t, e))?
            .with_guessed_format()
            .map_err(|e| SceneError::read(t, e))?
            .decode()
            .map_err(|e| terr(e.to_string()))?;
        if *width.get_or_insert(img.width()) != img.width() {
            return Err(terr(format!(
                "width {} differs from the first tile's {}",
                img.width(),
                width.unwrap_or(0)
            )));
        }
        rows += img.height();
        match format {
            Format::Png => rgb8.extend_from_slice(img.to_rgb8().as_raw()),
            Format::Exr => rgbf.extend_from_slice(img.to_rgb32f().as_raw()),
        }
    }
    let width = width.unwrap_or(0);
    let mut bytes = std::io::Cursor::new(Vec::new());
    let oerr = |e: image::ImageError| SceneError::Output {
        path: out.to_path_buf(),
        message: e.to_string(),
    };
    match format {
        Format::Png => ImageBuffer::<Rgb<u8>, _>::from_raw(width, rows, rgb8)
            .expect("sizes add up")
            .write_to(&mut bytes, ImageFormat::Png)
            .map_err(oerr)?,
        Format::Exr => ImageBuffer::<Rgb<f32>, _>::from_raw(width, rows, rgbf)
            .expect("sizes add up")
            .write_to(&mut bytes, ImageFormat::OpenExr)
            .map_err(oerr)?,
    }
    write_atomically(out, &bytes.into_inner())
}
