//! Textures through `image`: decoded once, colour textures converted from sRGB to linear,
//! a mip chain built by 2×2 box filtering, and trilinear lookups whose level follows the
//! filter footprint the shader passes (derived from the ray differentials `duvdx`/`duvdy`).
//!
//! Texture coordinates follow OBJ/OpenGL: `(0, 0)` is the bottom-left of the image; lookups
//! repeat outside `[0, 1)`.
//!
//! Which images are data, not colour: 8-bit images whose file name contains `normal`, `bump`,
//! `height`, `disp` or `rough` (case-insensitive), or whose name is given with a `linear:`
//! prefix, are used as stored; all other 8-bit images are decoded from sRGB, and a name
//! given with an `srgb:` prefix always is (MaterialX's `srgb_texture`, whatever the file is
//! called). Float images (EXR, HDR) are always linear.

use crate::budget::MemoryBudget;
use crate::colour::srgb_to_linear;
use crate::error::SceneError;
use std::path::{Path, PathBuf};

/// The channels a texture stores, and how they expand to RGBA (as `image` converts them:
/// grey replicated to red, green and blue, alpha 1 where there is none).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
enum Layout {
    /// One grey channel.
    Gray,
    /// Grey and alpha.
    GrayAlpha,
    /// Red, green, blue.
    Rgb,
    /// Red, green, blue, alpha.
    Rgba,
}

impl Layout {
    fn channels(self) -> usize {
        match self {
            Layout::Gray => 1,
            Layout::GrayAlpha => 2,
            Layout::Rgb => 3,
            Layout::Rgba => 4,
        }
    }

    fn has_alpha(self) -> bool {
        matches!(self, Layout::GrayAlpha | Layout::Rgba)
    }

    fn is_gray(self) -> bool {
        matches!(self, Layout::Gray | Layout::GrayAlpha)
    }

    #[inline(always)]
    fn expand(self, t: [f32; 4]) -> [f32; 4] {
        match self {
            Layout::Gray => [t[0], t[0], t[0], 1.0],
            Layout::GrayAlpha => [t[0], t[0], t[0], t[1]],
            Layout::Rgb => [t[0], t[1], t[2], 1.0],
            Layout::Rgba => t,
        }
    }
}

/// The texels of one level, `channels` values per texel, row 0 at the top.
#[derive(Clone, Debug)]
enum Texels {
    /// 8-bit values as decoded; a value `v` means `table[v]` in a colour channel and
    /// `v / 255` in alpha (what converting to floats and decoding sRGB gives).
    U8(Vec<u8>),
    /// Linear floats.
    F32(Vec<f32>),
}

/// One mip level.
#[derive(Clone, Debug)]
struct Level {
    width: usize,
    height: usize,
    texels: Texels,
}

/// A loaded texture with its mip chain. 8-bit images keep their decoded bytes as the finest
/// level (no float copy); the coarser levels are linear floats; both keep only the channels
/// the image has.
#[derive(Clone, Debug)]
pub struct Texture {
    /// The file.
    pub path: PathBuf,
    layout: Layout,
    /// The linear value of each 8-bit colour value, and of each 8-bit alpha value.
    table: Box<[f32; 256]>,
    alpha: Box<[f32; 256]>,
    levels: Vec<Level>,
}

/// An 8-bit value as a float in `[0, 1]`, exactly as `image` converts it to RGBA floats: grey
/// images go through its colour expansion (times the reciprocal), colour images through a
/// per-channel cast (a division). Pinned by `compact_storage_samples_exactly_as_rgba_floats`.
#[inline]
fn unorm8(v: u8, gray: bool) -> f32 {
    if gray {
        v as f32 * (1.0 / u8::MAX as f32)
    } else {
        (v as f32 / u8::MAX as f32).clamp(0.0, 1.0)
    }
}

/// [`unorm8`] for 16-bit values.
#[inline]
fn unorm16(v: u16, gray: bool) -> f32 {
    if gray {
        v as f32 * (1.0 / u16::MAX as f32)
    } else {
        (v as f32 / u16::MAX as f32).clamp(0.0, 1.0)
    }
}

/// The texels of the mip levels below a `width × height` level of `channels` floats each.
fn mip_values(mut width: usize, mut height: usize, channels: usize) -> u64 {
    let mut total = 0u64;
    while width > 1 || height > 1 {
        width = (width / 2).max(1);
        height = (height / 2).max(1);
        total = total.saturating_add((width * height * channels) as u64);
    }
    total
}

/// The largest image file read as a texture: 2 GiB (what it decodes to is held against the
/// memory budget apart).
pub const MAX_TEXTURE_FILE_BYTES: u64 = 2 << 30;

/// A reader of the image at `path`, which must be a regular file (never a directory, device
/// or FIFO) of at most [`MAX_TEXTURE_FILE_BYTES`], its format guessed from its first bytes.
fn open_image(
    path: &Path,
) -> Result<image::ImageReader<std::io::BufReader<std::fs::File>>, SceneError> {
    let err = |message: String| SceneError::Texture {
        path: path.to_path_buf(),
        message,
    };
    let (file, _) = poxel_compiler::input::open_regular_file(path, MAX_TEXTURE_FILE_BYTES)
        .map_err(|e| err(e.to_string()))?;
    image::ImageReader::new(std::io::BufReader::new(file))
        .with_guessed_format()
        .map_err(|e| err(e.to_string()))
}

/// Checks that `path` is an image file whose header decodes (used for MTL references, which
/// fall back gracefully).
pub fn check_image(path: &Path) -> Result<(), SceneError> {
    open_image(path)?
        .into_dimensions()
        .map_err(|e| SceneError::Texture {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    Ok(())
}

/// How the 8-bit values of a texture are decoded.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum Decode {
    /// From sRGB, unless the file name says data (`normal`, `bump`, …).
    ByName,
    /// As stored (`linear:` prefix).
    Linear,
    /// From sRGB whatever the name (`srgb:` prefix).
    Srgb,
}

/// The lookups of one host `texture` call: for each active lane below `lanes`, `texture`
/// sampled at the lane's `uv` with its footprint `width` into `out` (black and transparent
/// for a slot without a texture).
pub fn sample_lanes(
    texture: Option<&Texture>,
    active: poxel_vm::host::LaneMask,
    lanes: usize,
    uv: [&[f32]; 2],
    width: &[f32],
    out: [&mut [f32]; 4],
) {
    let [r, g, b, a] = out;
    for i in active.iter().take_while(|&i| i < lanes) {
        let v = texture.map_or([0.0; 4], |t| t.sample(uv[0][i], uv[1][i], width[i]));
        r[i] = v[0];
        g[i] = v[1];
        b[i] = v[2];
        a[i] = v[3];
    }
}

/// Splits an optional `linear:` or `srgb:` prefix off a texture name.
pub fn strip_decode_prefix(name: &str) -> (&str, Decode) {
    if let Some(rest) = name.strip_prefix("linear:") {
        (rest, Decode::Linear)
    } else if let Some(rest) = name.strip_prefix("srgb:") {
        (rest, Decode::Srgb)
    } else {
        (name, Decode::ByName)
    }
}

/// Where a texture name from a program points: absolute names as they are, relative ones
/// against the scene's directory; and how it is decoded (its prefix).
pub fn resolve(scene_dir: &Path, name: &str) -> (PathBuf, Decode) {
    let (name, linear) = strip_decode_prefix(name);
    let p = Path::new(name);
    let path = if p.is_absolute() {
        p.to_path_buf()
    } else {
        scene_dir.join(p)
    };
    (path, linear)
}

/// The textures of a renderer, each file (and way of decoding it) loaded once.
#[derive(Debug, Default)]
pub struct TextureSet {
    textures: Vec<Texture>,
    slots: std::collections::HashMap<(PathBuf, Decode), usize>,
}

impl TextureSet {
    /// The texture in `slot`.
    pub fn get(&self, slot: usize) -> Option<&Texture> {
        self.textures.get(slot)
    }

    /// The textures, by slot.
    pub fn iter(&self) -> impl Iterator<Item = &Texture> {
        self.textures.iter()
    }

    /// The slot of the texture a program of the scene in `scene_dir` names `name`
    /// ([`resolve`]), loaded ([`Texture::load`], within `memory`) the first time it is asked
    /// for.
    pub fn slot(
        &mut self,
        scene_dir: &Path,
        name: &str,
        memory: &mut MemoryBudget,
    ) -> Result<usize, SceneError> {
        let key = resolve(scene_dir, name);
        if let Some(&slot) = self.slots.get(&key) {
            return Ok(slot);
        }
        let texture = Texture::load(&key.0, key.1, memory)?;
        self.textures.push(texture);
        self.slots.insert(key, self.textures.len() - 1);
        Ok(self.textures.len() - 1)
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

impl Texture {
    /// Loads and decodes `path` as `decode` says. The decoded image,
    /// the stored texture and its mips are checked against `memory` from the image's header
    /// before decoding (the decoder's own limit is what is left of it), and the texture's
    /// memory is held.
    pub fn load(
        path: &Path,
        decode: Decode,
        memory: &mut MemoryBudget,
    ) -> Result<Texture, SceneError> {
        let err = |message: String| SceneError::Texture {
            path: path.to_path_buf(),
            message,
        };
        let mut reader = open_image(path)?;
        let mut limits = image::Limits::default();
        limits.max_alloc = Some(memory.remaining());
        reader.limits(limits);
        let decoder = reader.into_decoder().map_err(|e| err(e.to_string()))?;
        let (w, h) = image::ImageDecoder::dimensions(&decoder);
        let color = image::ImageDecoder::color_type(&decoder);
        let decoded = image::ImageDecoder::total_bytes(&decoder);
        let (w, h) = (w as usize, h as usize);
        if w == 0 || h == 0 {
            return Err(err("the image is empty".into()));
        }
        // What is stored: the decoded bytes themselves for 8-bit images, floats otherwise;
        // then the float mips. The decoded image is dropped before the mips are built.
        let channels = color.channel_count() as u64;
        let eight_bit = color.bytes_per_pixel() as u64 == channels;
        let texels = w as u64 * h as u64;
        let base = if eight_bit {
            decoded
        } else {
            texels * channels * 4
        };
        let mips = mip_values(w, h, channels as usize) * 4;
        let peak = if eight_bit {
            decoded + mips
        } else {
            (decoded + base).max(base + mips)
        };
        let what = format!("texture {w}x{h} {color:?} with its mips");
        memory.check(path, &what, peak)?;
        let img = image::DynamicImage::from_decoder(decoder).map_err(|e| err(e.to_string()))?;
        let texture = Texture::from_image(path, img, decode);
        memory.hold(
            path,
            &format!("texture {}", path.display()),
            texture.bytes(),
        )?;
        Ok(texture)
    }

    /// The texture of a decoded image (see [`Texture::load`]).
    fn from_image(path: &Path, img: image::DynamicImage, decode: Decode) -> Texture {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let is_float = matches!(
            img.color(),
            image::ColorType::Rgb32F | image::ColorType::Rgba32F
        );
        let decode_srgb = !is_float
            && match decode {
                Decode::ByName => !looks_like_data(path),
                Decode::Linear => false,
                Decode::Srgb => true,
            };
        let colour = |x: f32| if decode_srgb { srgb_to_linear(x) } else { x };
        let floats = |values: Vec<f32>, layout: Layout| -> (Layout, Texels) {
            let mut values = values;
            let ch = layout.channels();
            let colours = if layout.has_alpha() { ch - 1 } else { ch };
            for t in values.chunks_exact_mut(ch) {
                for c in &mut t[..colours] {
                    *c = colour(*c);
                }
            }
            (layout, Texels::F32(values))
        };
        use image::DynamicImage as D;
        let wide = |v: &[u16], gray| v.iter().map(|&x| unorm16(x, gray)).collect::<Vec<f32>>();
        let (layout, base) = match img {
            D::ImageLuma8(b) => (Layout::Gray, Texels::U8(b.into_raw())),
            D::ImageLumaA8(b) => (Layout::GrayAlpha, Texels::U8(b.into_raw())),
            D::ImageRgb8(b) => (Layout::Rgb, Texels::U8(b.into_raw())),
            D::ImageRgba8(b) => (Layout::Rgba, Texels::U8(b.into_raw())),
            D::ImageLuma16(b) => floats(wide(b.as_raw(), true), Layout::Gray),
            D::ImageLumaA16(b) => floats(wide(b.as_raw(), true), Layout::GrayAlpha),
            D::ImageRgb16(b) => floats(wide(b.as_raw(), false), Layout::Rgb),
            D::ImageRgba16(b) => floats(wide(b.as_raw(), false), Layout::Rgba),
            D::ImageRgb32F(b) => floats(b.into_raw(), Layout::Rgb),
            D::ImageRgba32F(b) => floats(b.into_raw(), Layout::Rgba),
            other => floats(other.into_rgba32f().into_raw(), Layout::Rgba),
        };
        let gray = layout.is_gray();
        let table = Box::new(std::array::from_fn(|v| colour(unorm8(v as u8, gray))));
        let alpha = Box::new(std::array::from_fn(|v| unorm8(v as u8, gray)));
        Texture::from_level(
            path.to_path_buf(),
            layout,
            [table, alpha],
            Level {
                width: w,
                height: h,
                texels: base,
            },
        )
    }

    /// A texture from linear RGBA texels (row 0 at the top), for tests and procedural images.
    /// Panics if `texels.len() != width * height` (a programming error, not input).
    pub fn from_texels(width: usize, height: usize, texels: Vec<[f32; 4]>) -> Texture {
        assert_eq!(texels.len(), width * height);
        // No 8-bit texels, so no tables are read.
        Texture::from_level(
            PathBuf::from("<memory>"),
            Layout::Rgba,
            [Box::new([0.0; 256]), Box::new([0.0; 256])],
            Level {
                width,
                height,
                texels: Texels::F32(texels.into_iter().flatten().collect()),
            },
        )
    }

    fn from_level(
        path: PathBuf,
        layout: Layout,
        [table, alpha]: [Box<[f32; 256]>; 2],
        base: Level,
    ) -> Texture {
        let mut t = Texture {
            path,
            layout,
            table,
            alpha,
            levels: vec![base],
        };
        let ch = layout.channels();
        while let Some(last) = t.levels.last() {
            if last.width == 1 && last.height == 1 {
                break;
            }
            let level = t.levels.len() - 1;
            let (w, h) = ((last.width / 2).max(1), (last.height / 2).max(1));
            let mut texels = Vec::with_capacity(w * h * ch);
            for y in 0..h {
                for x in 0..w {
                    let mut acc = [0.0f32; 4];
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let sx = (2 * x + dx).min(last.width - 1);
                        let sy = (2 * y + dy).min(last.height - 1);
                        let v = t.stored(level, sx, sy);
                        for c in 0..ch {
                            acc[c] += v[c];
                        }
                    }
                    texels.extend(acc[..ch].iter().map(|a| a * 0.25));
                }
            }
            t.levels.push(Level {
                width: w,
                height: h,
                texels: Texels::F32(texels),
            });
        }
        t
    }

    /// The stored channels of texel `(x, y)` of `level` as linear floats (the first
    /// `layout.channels()` entries).
    #[inline(always)]
    fn stored(&self, level: usize, x: usize, y: usize) -> [f32; 4] {
        let l = &self.levels[level];
        let ch = self.layout.channels();
        let i = (y * l.width + x) * ch;
        let mut out = [0.0; 4];
        match &l.texels {
            Texels::U8(v) => {
                for c in 0..ch {
                    out[c] = self.table[v[i + c] as usize];
                }
                if self.layout.has_alpha() {
                    out[ch - 1] = self.alpha[v[i + ch - 1] as usize];
                }
            }
            Texels::F32(v) => out[..ch].copy_from_slice(&v[i..i + ch]),
        }
        out
    }

    /// The bytes the texture holds.
    pub fn bytes(&self) -> u64 {
        let levels: u64 = self
            .levels
            .iter()
            .map(|l| match &l.texels {
                Texels::U8(v) => v.len() as u64,
                Texels::F32(v) => v.len() as u64 * 4,
            })
            .sum();
        levels + 2 * std::mem::size_of::<[f32; 256]>() as u64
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
        let t = |x: usize, y: usize| self.layout.expand(self.stored(level, x, y));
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

    /// Random 16-bit values, for images of every pixel type.
    fn noise(n: usize, seed: u64) -> Vec<u16> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 48) as u16
            })
            .collect()
    }

    #[test]
    fn compact_storage_samples_exactly_as_rgba_floats() {
        // Every pixel type, as sRGB colour and as data: the stored texture must sample the
        // same bits as the texture of the image converted to RGBA floats by `image` (the
        // layout before compact storage).
        use image::{DynamicImage as D, ImageBuffer};
        let (w, h) = (13u32, 7u32);
        let n = (w * h) as usize;
        let v = |ch: usize| noise(n * ch, ch as u64);
        let bytes = |ch: usize| v(ch).iter().map(|&x| (x >> 8) as u8).collect::<Vec<u8>>();
        let floats = |ch: usize| {
            v(ch)
                .iter()
                .map(|&x| x as f32 / 40000.0 - 0.2)
                .collect::<Vec<f32>>()
        };
        let images = [
            D::ImageLuma8(ImageBuffer::from_raw(w, h, bytes(1)).unwrap()),
            D::ImageLumaA8(ImageBuffer::from_raw(w, h, bytes(2)).unwrap()),
            D::ImageRgb8(ImageBuffer::from_raw(w, h, bytes(3)).unwrap()),
            D::ImageRgba8(ImageBuffer::from_raw(w, h, bytes(4)).unwrap()),
            D::ImageLuma16(ImageBuffer::from_raw(w, h, v(1)).unwrap()),
            D::ImageLumaA16(ImageBuffer::from_raw(w, h, v(2)).unwrap()),
            D::ImageRgb16(ImageBuffer::from_raw(w, h, v(3)).unwrap()),
            D::ImageRgba16(ImageBuffer::from_raw(w, h, v(4)).unwrap()),
            D::ImageRgb32F(ImageBuffer::from_raw(w, h, floats(3)).unwrap()),
            D::ImageRgba32F(ImageBuffer::from_raw(w, h, floats(4)).unwrap()),
        ];
        for img in images {
            for linear in [false, true] {
                let is_float = matches!(
                    img.color(),
                    image::ColorType::Rgb32F | image::ColorType::Rgba32F
                );
                let srgb = !linear && !is_float;
                let reference: Vec<[f32; 4]> = img
                    .to_rgba32f()
                    .pixels()
                    .map(|p| {
                        let mut t = p.0;
                        if srgb {
                            for c in &mut t[..3] {
                                *c = srgb_to_linear(*c);
                            }
                        }
                        t
                    })
                    .collect();
                let reference = Texture::from_texels(w as usize, h as usize, reference);
                let decode = if linear {
                    Decode::Linear
                } else {
                    Decode::ByName
                };
                let compact = Texture::from_image(Path::new("x.png"), img.clone(), decode);
                assert_eq!(compact.levels(), reference.levels());
                for k in 0..400 {
                    let (u, vv) = ((k % 20) as f32 / 19.0, (k / 20) as f32 / 19.0 + 0.013);
                    for width in [0.0, 0.05, 0.2, 0.7, 3.0] {
                        let a = compact.sample(u, vv, width);
                        let b = reference.sample(u, vv, width);
                        assert_eq!(
                            a.map(f32::to_bits),
                            b.map(f32::to_bits),
                            "{:?} linear {linear} at {u},{vv} width {width}",
                            img.color()
                        );
                    }
                }
                assert!(compact.bytes() <= reference.bytes());
            }
        }
    }

    #[test]
    fn missing_files_name_the_file() {
        let mut memory = MemoryBudget::new(1 << 30);
        let e = Texture::load(Path::new("/nonexistent/x.png"), Decode::ByName, &mut memory)
            .unwrap_err();
        assert!(e.to_string().contains("/nonexistent/x.png"), "{e}");
    }
}
