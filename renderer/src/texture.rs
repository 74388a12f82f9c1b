//! Textures through `image`: decoded once, colour textures converted from sRGB to linear,
//! a mip chain built by 2×2 box filtering, and trilinear lookups whose level follows the
//! filter footprint the shader passes (derived from the ray differentials `duvdx`/`duvdy`).
//!
//! Texture coordinates follow OBJ/OpenGL: `(0, 0)` is the bottom-left of the image; lookups
//! repeat outside `[0, 1)`.
//!
//! Which images are data, not colour: 8-bit images whose file name contains `normal`, `bump`,
//! `height`, `disp` or `rough` (case-insensitive), or whose name is given with a `linear:`
//! prefix, are used as stored; all other 8-bit images are decoded from sRGB. Float images
//! (EXR, HDR) are always linear.

use crate::error::SceneError;
use std::path::{Path, PathBuf};

/// One mip level, RGBA linear floats, row 0 at the top.
#[derive(Clone, Debug)]
struct Level {
    width: usize,
    height: usize,
    texels: Vec<[f32; 4]>,
}

/// A loaded texture with its mip chain.
#[derive(Clone, Debug)]
pub struct Texture {
    /// The file.
    pub path: PathBuf,
    levels: Vec<Level>,
}

/// Checks that `path` exists and its header decodes (used for MTL references, which fall
/// back gracefully).
pub fn check_image(path: &Path) -> Result<(), SceneError> {
    let err = |message: String| SceneError::Texture {
        path: path.to_path_buf(),
        message,
    };
    if !path.is_file() {
        return Err(err("the file does not exist".into()));
    }
    image::ImageReader::open(path)
        .map_err(|e| err(e.to_string()))?
        .with_guessed_format()
        .map_err(|e| err(e.to_string()))?
        .into_dimensions()
        .map_err(|e| err(e.to_string()))?;
    Ok(())
}

/// Splits an optional `linear:` prefix off a texture name.
pub fn strip_linear_prefix(name: &str) -> (&str, bool) {
    match name.strip_prefix("linear:") {
        Some(rest) => (rest, true),
        None => (name, false),
    }
}

fn looks_like_data(path: &Path) -> bool {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    ["normal", "bump", "height", "disp", "rough"]
        .iter()
        .any(|w| name.contains(w))
}

/// sRGB electro-optical transfer function (decoding).
#[inline]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// sRGB encoding of a linear value in `[0, 1]`.
#[inline]
pub fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

impl Texture {
    /// Loads and decodes `path`; `linear` forces data (no sRGB decoding).
    pub fn load(path: &Path, linear: bool) -> Result<Texture, SceneError> {
        let err = |message: String| SceneError::Texture {
            path: path.to_path_buf(),
            message,
        };
        if !path.is_file() {
            return Err(err("the file does not exist".into()));
        }
        let img = image::ImageReader::open(path)
            .map_err(|e| err(e.to_string()))?
            .with_guessed_format()
            .map_err(|e| err(e.to_string()))?
            .decode()
            .map_err(|e| err(e.to_string()))?;
        let is_float = matches!(
            img.color(),
            image::ColorType::Rgb32F | image::ColorType::Rgba32F
        );
        let decode_srgb = !is_float && !linear && !looks_like_data(path);
        let rgba = img.to_rgba32f();
        let (w, h) = (rgba.width() as usize, rgba.height() as usize);
        if w == 0 || h == 0 {
            return Err(err("the image is empty".into()));
        }
        let texels = rgba
            .pixels()
            .map(|p| {
                let mut t = p.0;
                if decode_srgb {
                    for c in &mut t[..3] {
                        *c = srgb_to_linear(*c);
                    }
                }
                t
            })
            .collect();
        Ok(Texture::from_level(
            path.to_path_buf(),
            Level {
                width: w,
                height: h,
                texels,
            },
        ))
    }

    /// A texture from linear RGBA texels (row 0 at the top), for tests and procedural images.
    /// Panics if `texels.len() != width * height` (a programming error, not input).
    pub fn from_texels(width: usize, height: usize, texels: Vec<[f32; 4]>) -> Texture {
        assert_eq!(texels.len(), width * height);
        Texture::from_level(
            PathBuf::from("<memory>"),
            Level {
                width,
                height,
                texels,
            },
        )
    }

    fn from_level(path: PathBuf, base: Level) -> Texture {
        let mut levels = vec![base];
        while let Some(last) = levels.last() {
            if last.width == 1 && last.height == 1 {
                break;
            }
            let (w, h) = ((last.width / 2).max(1), (last.height / 2).max(1));
            let mut texels = Vec::with_capacity(w * h);
            for y in 0..h {
                for x in 0..w {
                    let mut acc = [0.0f32; 4];
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let sx = (2 * x + dx).min(last.width - 1);
                        let sy = (2 * y + dy).min(last.height - 1);
                        let t = last.texels[sy * last.width + sx];
                        for c in 0..4 {
                            acc[c] += t[c];
                        }
                    }
                    texels.push(acc.map(|a| a * 0.25));
                }
            }
            levels.push(Level {
                width: w,
                height: h,
                texels,
            });
        }
        Texture { path, levels }
    }

    /// The number of mip levels.
    pub fn levels(&self) -> usize {
        self.levels.len()
    }

    /// Bilinear lookup in `level` (repeat wrapping).
    fn bilinear(&self, level: usize, u: f32, v: f32) -> [f32; 4] {
        let l = &self.levels[level];
        let x = u * l.width as f32 - 0.5;
        let y = (1.0 - v) * l.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let wrap = |i: f32, n: usize| -> usize { (i as i64).rem_euclid(n as i64) as usize };
        let (xa, xb) = (wrap(x0, l.width), wrap(x0 + 1.0, l.width));
        let (ya, yb) = (wrap(y0, l.height), wrap(y0 + 1.0, l.height));
        let t = |x: usize, y: usize| l.texels[y * l.width + x];
        let (a, b, c, d) = (t(xa, ya), t(xb, ya), t(xa, yb), t(xb, yb));
        let mut out = [0.0; 4];
        for k in 0..4 {
            let top = a[k] * (1.0 - fx) + b[k] * fx;
            let bottom = c[k] * (1.0 - fx) + d[k] * fx;
            out[k] = top * (1.0 - fy) + bottom * fy;
        }
        out
    }

    /// Trilinear lookup at `(u, v)` with a filter footprint of `width` in uv units.
    pub fn sample(&self, u: f32, v: f32, width: f32) -> [f32; 4] {
        if !(u.is_finite() && v.is_finite()) {
            return [0.0; 4];
        }
        // Keep the coordinates small so the texel arithmetic stays exact enough.
        let (u, v) = (u - u.floor(), v - v.floor());
        let base = &self.levels[0];
        let texels = width.abs() * base.width.max(base.height) as f32;
        let lod = if texels > 1.0 && texels.is_finite() {
            texels.log2().min((self.levels.len() - 1) as f32)
        } else if texels.is_finite() {
            0.0
        } else {
            (self.levels.len() - 1) as f32
        };
        let lo = lod.floor() as usize;
        let f = lod - lo as f32;
        let a = self.bilinear(lo, u, v);
        if f == 0.0 || lo + 1 >= self.levels.len() {
            return a;
        }
        let b = self.bilinear(lo + 1, u, v);
        let mut out = [0.0; 4];
        for k in 0..4 {
            out[k] = a[k] * (1.0 - f) + b[k] * f;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trips() {
        for i in 0..=255 {
            let c = i as f32 / 255.0;
            assert!((linear_to_srgb(srgb_to_linear(c)) - c).abs() < 1e-5);
        }
    }

    #[test]
    fn mip_chain_preserves_the_mean_and_wide_footprints_blur() {
        // A 4×4 checker of 0 and 1: the top level is 0.5; a point lookup at a texel centre is
        // exact; a footprint of the whole texture gives the mean.
        let texels = (0..16)
            .map(|i| {
                let v = ((i % 4 + i / 4) % 2) as f32;
                [v, v, v, 1.0]
            })
            .collect();
        let t = Texture::from_texels(4, 4, texels);
        assert_eq!(t.levels(), 3);
        let top = t.sample(0.3, 0.7, 10.0);
        assert!((top[0] - 0.5).abs() < 1e-6);
        let point = t.sample(0.125, 1.0 - 0.125, 0.0);
        assert!((point[0] - 0.0).abs() < 1e-6, "{point:?}");
        let point = t.sample(0.375, 1.0 - 0.125, 0.0);
        assert!((point[0] - 1.0).abs() < 1e-6, "{point:?}");
    }

    #[test]
    fn missing_files_name_the_file() {
        let e = Texture::load(Path::new("/nonexistent/x.png"), false).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/x.png"), "{e}");
    }
}
