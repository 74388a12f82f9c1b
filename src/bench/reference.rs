//! `poxel bench --reference IMAGE.exr`: a reference image from anywhere (another renderer's
//! converged render), linear RGB, instead of one rendered by the benchmark.

use image::{ImageFormat, ImageReader};
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

/// Bytes per pixel at the peak of reading a reference: the decoder's RGBA float image and
/// the RGB float image converted from it (the decoder's is dropped then).
pub const DECODE_BYTES_PER_PIXEL: u64 = (4 + 3) * std::mem::size_of::<f32>() as u64;

/// A reference file whose header has been read: an OpenEXR image of `width`×`height`.
#[derive(Clone, Debug)]
pub struct ReferenceFile {
    /// The file, as given.
    pub path: PathBuf,
    /// Its width in pixels.
    pub width: u32,
    /// Its height in pixels.
    pub height: u32,
}

/// An error naming the reference file.
fn error(path: &Path, message: impl std::fmt::Display) -> String {
    format!("--reference {}: {message}", path.display())
}

/// Opens `path` as an image reader, refusing what is not a regular OpenEXR file (a FIFO
/// would block, a device never end).
fn open(path: &Path) -> Result<ImageReader<BufReader<File>>, String> {
    let meta = std::fs::metadata(path).map_err(|e| error(path, e))?;
    if !meta.is_file() {
        return Err(error(path, "not a regular file"));
    }
    let reader = ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| error(path, e))?;
    if reader.format() != Some(ImageFormat::OpenExr) {
        return Err(error(
            path,
            "not an OpenEXR image (linear RGB .exr expected)",
        ));
    }
    Ok(reader)
}

impl ReferenceFile {
    /// Reads the header of the reference at `path`: what is not a readable OpenEXR file is an
    /// error naming it.
    pub fn open(path: &Path) -> Result<ReferenceFile, String> {
        let (width, height) = open(path)?.into_dimensions().map_err(|e| error(path, e))?;
        Ok(ReferenceFile {
            path: path.to_path_buf(),
            width,
            height,
        })
    }

    /// Checks that the reference is the frame's size.
    pub fn check_size(&self, width: u32, height: u32) -> Result<(), String> {
        if (self.width, self.height) != (width, height) {
            return Err(error(
                &self.path,
                format!(
                    "the reference is {}x{} but the benchmark renders {width}x{height} \
                     (set --size, or the scene's size, to the reference's)",
                    self.width, self.height
                ),
            ));
        }
        Ok(())
    }

    /// The reference's linear RGB pixels, row by row from the top (the layout of a
    /// rendered image); a pixel that is NaN or infinite is an error.
    pub fn pixels(&self) -> Result<Vec<f32>, String> {
        let mut reader = open(&self.path)?;
        // The size was checked against the frame and the memory limit: no other limit.
        let mut limits = image::Limits::no_limits();
        limits.max_image_width = Some(self.width);
        limits.max_image_height = Some(self.height);
        reader.limits(limits);
        let image = reader.decode().map_err(|e| error(&self.path, e))?;
        if (image.width(), image.height()) != (self.width, self.height) {
            return Err(error(&self.path, "the image changed while it was read"));
        }
        let pixels = image.into_rgb32f().into_raw();
        if let Some(i) = pixels.iter().position(|x| !x.is_finite()) {
            let p = i / 3;
            let (x, y) = (p % self.width as usize, p / self.width as usize);
            return Err(error(
                &self.path,
                format!(
                    "pixel ({x}, {y}) is not finite ({}); a reference must be",
                    pixels[i]
                ),
            ));
        }
        Ok(pixels)
    }
}
