//! Streaming image writers: rows go to the file as they are handed over, top to bottom, so
//! memory holds a row (PNG) or one 16-row block (EXR), never the image.
//!
//! The bytes depend only on the pixels and the [`ImageLayout`]: PNG through the `png` crate
//! (8-bit sRGB RGB, balanced deflate, no time chunk); EXR through the `exr` crate (one layer,
//! channels B, G, R as 32-bit floats, ZIP compression in 16-scanline blocks written in
//! increasing order, no time or software attributes; AOVs as further channels of the one part,
//! [`super::aov`]). An image with alpha ([`ImageLayout::alpha`], a baked four-component
//! output) adds an EXR channel A, or makes the PNG 8-bit RGBA (alpha clamped to [0, 1], not
//! sRGB-encoded). A band of `--tile I/N` adds its
//! [`Band`] as a PNG `tEXt` chunk or an EXR string attribute.

use super::aov::AovSet;
use super::band::{self, Band};
use super::target::OutputTarget;
use super::temp::TempOutput;
use super::{srgb8, Format};
use crate::error::SceneError;
use exr::block::chunk::Chunk;
use exr::block::writer::ChunksWriter;
use exr::block::{BlockIndex, UncompressedBlock};
use exr::meta::attribute::{AttributeValue, ChannelDescription, LineOrder, SampleType, Text};
use exr::meta::header::Header;
use exr::meta::BlockDescription;
use exr::prelude::{SmallVec, Vec2};
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

/// Scanlines per EXR block with ZIP compression.
const EXR_BLOCK_LINES: usize = 16;

/// The shape of an image file.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct ImageLayout {
    /// Pixels per row.
    pub width: u32,
    /// Rows in the file.
    pub rows: u32,
    /// The band of a frame the file holds (`--tile I/N`); `None` for a whole frame.
    pub band: Option<Band>,
    /// The AOVs beside the image: channels of an EXR ([`RowWriter::layered_row`] hands
    /// over their values); a PNG takes none (its AOVs are files of their own).
    pub aovs: AovSet,
    /// Whether each pixel has an alpha value beside its colour ([`RowWriter::alpha_row`]
    /// hands them over): an EXR channel A, a PNG's fourth channel.
    pub alpha: bool,
}

/// Where the rows of an image being written go, top to bottom.
pub trait RowWriter: Send {
    /// Appends a row of linear radiance (`width` pixels; PNG encodes it as clamped sRGB).
    fn linear_row(&mut self, row: &[[f32; 3]]) -> Result<(), SceneError>;
    /// Appends a row of linear radiance and the values of the layout's AOVs
    /// ([`ImageLayout::aovs`]: their components per pixel, in [`AovSet::iter`] order). EXR
    /// only, when the layout has AOVs.
    fn layered_row(&mut self, row: &[[f32; 3]], aovs: &[f32]) -> Result<(), SceneError>;
    /// Appends a row already encoded as 8-bit sRGB RGB (`3·width` bytes, as decoded from a
    /// PNG band). PNG only.
    fn srgb8_row(&mut self, row: &[u8]) -> Result<(), SceneError>;
    /// Appends a row of linear colour and each pixel's alpha, when the layout has alpha
    /// ([`ImageLayout::alpha`]; then the only way rows go in).
    fn alpha_row(&mut self, row: &[[f32; 3]], alpha: &[f32]) -> Result<(), SceneError>;
}

/// Writes an image of `layout` to `target`: `fill` hands over the rows, they are encoded as
/// they come into a temporary file beside the target, which replaces the target once the
/// last row is written and the file is on disk. On any error the temporary file is removed
/// and the target is left as it was.
pub fn write_image(
    target: &OutputTarget,
    layout: ImageLayout,
    fill: impl FnOnce(&mut dyn RowWriter) -> Result<(), SceneError>,
) -> Result<(), SceneError> {
    let mut temp = TempOutput::create(target.dir(), target.file())?;
    let mut out = BufWriter::new(temp.file());
    encode(&mut out, target.format, layout, &target.path, fill)?;
    drop(out);
    temp.persist()
}

/// Encodes an image of `layout` in `format` into `out` (see [`write_image`]); `path` names the
/// file in errors. Flushes `out`.
pub fn encode<W: Write + Seek + Send>(
    out: &mut W,
    format: Format,
    layout: ImageLayout,
    path: &Path,
    fill: impl FnOnce(&mut dyn RowWriter) -> Result<(), SceneError>,
) -> Result<(), SceneError> {
    if let Some(b) = layout.band {
        debug_assert!(b.width == layout.width && b.rows() == layout.rows);
    }
    if layout.alpha && !layout.aovs.is_empty() {
        return Err(shape_error(
            path,
            "an image with alpha takes no AOV channels".into(),
        ));
    }
    if format == Format::Png && !layout.aovs.is_empty() {
        return Err(shape_error(
            path,
            "a PNG image has no AOV channels (its AOVs are files of their own)".into(),
        ));
    }
    match format {
        Format::Png => encode_png(&mut *out, layout, path, fill)?,
        Format::Exr => encode_exr(&mut *out, layout, path, fill)?,
    }
    out.flush().map_err(|source| SceneError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// The error for a row count or width that does not fit the layout (a caller's bug, reported
/// rather than written as a wrong image).
fn shape_error(path: &Path, message: String) -> SceneError {
    SceneError::Output {
        path: path.to_path_buf(),
        message,
    }
}

fn png_error(path: &Path, e: png::EncodingError) -> SceneError {
    match e {
        png::EncodingError::IoError(source) => SceneError::Write {
            path: path.to_path_buf(),
            source,
        },
        e => SceneError::Output {
            path: path.to_path_buf(),
            message: e.to_string(),
        },
    }
}

fn exr_error(path: &Path, e: exr::error::Error) -> SceneError {
    match e {
        exr::error::Error::Io(source) => SceneError::Write {
            path: path.to_path_buf(),
            source,
        },
        e => SceneError::Output {
            path: path.to_path_buf(),
            message: e.to_string(),
        },
    }
}

/// Counts rows against the layout.
struct RowCount {
    width: usize,
    rows: u32,
    written: u32,
    path: PathBuf,
}

impl RowCount {
    fn take(&mut self, len: usize, per_pixel: usize) -> Result<(), SceneError> {
        if self.written == self.rows {
            return Err(shape_error(
                &self.path,
                format!("more than the image's {} rows were written", self.rows),
            ));
        }
        if len != self.width * per_pixel {
            return Err(shape_error(
                &self.path,
                format!("a row of {} values for width {}", len, self.width),
            ));
        }
        self.written += 1;
        Ok(())
    }

    fn finish(&self) -> Result<(), SceneError> {
        if self.written == self.rows {
            Ok(())
        } else {
            Err(shape_error(
                &self.path,
                format!(
                    "{} of the image's {} rows were written",
                    self.written, self.rows
                ),
            ))
        }
    }
}

struct PngRows<'a, W: Write> {
    stream: png::StreamWriter<'a, W>,
    count: RowCount,
    encoded: Vec<u8>,
    alpha: bool,
}

impl<W: Write> PngRows<'_, W> {
    /// Appends an encoded row of `per_pixel` bytes a pixel, which the layout must have.
    fn encoded_row(&mut self, row: &[u8], per_pixel: usize) -> Result<(), SceneError> {
        if per_pixel != if self.alpha { 4 } else { 3 } {
            return Err(shape_error(
                &self.count.path,
                format!(
                    "a row of {per_pixel} values a pixel for a PNG image {} alpha",
                    if self.alpha { "with" } else { "without" }
                ),
            ));
        }
        self.count.take(row.len(), per_pixel)?;
        self.stream
            .write_all(row)
            .map_err(|source| SceneError::Write {
                path: self.count.path.clone(),
                source,
            })
    }
}

impl<W: Write + Send> RowWriter for PngRows<'_, W> {
    fn linear_row(&mut self, row: &[[f32; 3]]) -> Result<(), SceneError> {
        self.encoded.clear();
        self.encoded.extend(row.iter().flat_map(|p| p.map(srgb8)));
        let encoded = std::mem::take(&mut self.encoded);
        let r = self.srgb8_row(&encoded);
        self.encoded = encoded;
        r
    }

    fn layered_row(&mut self, row: &[[f32; 3]], aovs: &[f32]) -> Result<(), SceneError> {
        if !aovs.is_empty() {
            return Err(shape_error(
                &self.count.path,
                "AOV values cannot go into a PNG image (its AOVs are files of their own)".into(),
            ));
        }
        self.linear_row(row)
    }

    fn srgb8_row(&mut self, row: &[u8]) -> Result<(), SceneError> {
        self.encoded_row(row, 3)
    }

    fn alpha_row(&mut self, row: &[[f32; 3]], alpha: &[f32]) -> Result<(), SceneError> {
        if alpha.len() != row.len() {
            return Err(alpha_error(&self.count.path, alpha.len(), row.len()));
        }
        self.encoded.clear();
        for (p, &a) in row.iter().zip(alpha) {
            self.encoded.extend(p.map(srgb8));
            self.encoded.push(unorm8(a));
        }
        let encoded = std::mem::take(&mut self.encoded);
        let r = self.encoded_row(&encoded, 4);
        self.encoded = encoded;
        r
    }
}

/// An alpha value as 8 bits: clamped to [0, 1] (NaN → 0), not sRGB-encoded.
fn unorm8(a: f32) -> u8 {
    let a = if a.is_nan() { 0.0 } else { a.clamp(0.0, 1.0) };
    (a * 255.0 + 0.5) as u8
}

fn alpha_error(path: &Path, alpha: usize, pixels: usize) -> SceneError {
    shape_error(
        path,
        format!("{alpha} alpha values for a row of {pixels} pixels"),
    )
}

fn encode_png<W: Write + Send>(
    out: W,
    layout: ImageLayout,
    path: &Path,
    fill: impl FnOnce(&mut dyn RowWriter) -> Result<(), SceneError>,
) -> Result<(), SceneError> {
    let mut encoder = png::Encoder::new(out, layout.width, layout.rows);
    encoder.set_color(if layout.alpha {
        png::ColorType::Rgba
    } else {
        png::ColorType::Rgb
    });
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Balanced);
    if let Some(b) = layout.band {
        encoder
            .add_text_chunk(band::PNG_KEYWORD.into(), b.to_text())
            .map_err(|e| png_error(path, e))?;
    }
    let mut writer = encoder.write_header().map_err(|e| png_error(path, e))?;
    {
        let stream = writer.stream_writer().map_err(|e| png_error(path, e))?;
        let mut rows = PngRows {
            stream,
            count: RowCount {
                width: layout.width as usize,
                rows: layout.rows,
                written: 0,
                path: path.to_path_buf(),
            },
            encoded: Vec::with_capacity(layout.width as usize * 4),
            alpha: layout.alpha,
        };
        fill(&mut rows)?;
        rows.count.finish()?;
        rows.stream.finish().map_err(|e| png_error(path, e))?;
    }
    writer.finish().map_err(|e| png_error(path, e))
}

/// The channels of an EXR file of `layout`, in the file's (alphabetical) order, each with
/// where its value comes from (merge reads bands back by it).
pub(super) fn exr_channels(layout: ImageLayout) -> Vec<(&'static str, Source)> {
    let mut channels = vec![
        ("R", Source::Rgb(0)),
        ("G", Source::Rgb(1)),
        ("B", Source::Rgb(2)),
    ];
    let aov_channels = layout
        .aovs
        .iter()
        .flat_map(|a| a.channels().iter().copied());
    channels.extend(aov_channels.enumerate().map(|(i, c)| (c, Source::Aov(i))));
    if layout.alpha {
        channels.push(("A", Source::Alpha));
    }
    channels.sort_by_key(|&(name, _)| name);
    channels
}

/// Where the value of an EXR channel comes from.
#[derive(Copy, Clone, Debug)]
pub(super) enum Source {
    /// A component of the radiance.
    Rgb(usize),
    /// A component of the pixel's AOV values.
    Aov(usize),
    /// The pixel's alpha.
    Alpha,
}

/// The header of every EXR file written.
fn exr_header(layout: ImageLayout) -> Header {
    let channels: SmallVec<[ChannelDescription; 5]> = exr_channels(layout)
        .into_iter()
        .map(|(c, _)| ChannelDescription::named(c, SampleType::F32))
        .collect();
    let size = Vec2(layout.width as usize, layout.rows as usize);
    let mut header = Header::new(Text::from("rgb"), size, channels).with_encoding(
        exr::compression::Compression::ZIP16,
        BlockDescription::ScanLines,
        LineOrder::Increasing,
    );
    header.own_attributes.layer_name = None;
    if let Some(b) = layout.band {
        header.own_attributes.other.insert(
            Text::from(band::EXR_ATTRIBUTE),
            AttributeValue::Text(Text::from(b.to_text().as_str())),
        );
    }
    header
}

struct ExrRows<'a, C: ChunksWriter> {
    chunks: &'a mut C,
    headers: &'a [Header],
    count: RowCount,
    /// The channels in the file's order, with their sources.
    channels: Vec<(&'static str, Source)>,
    /// AOV values per pixel.
    aov_components: usize,
    /// Whether the rows have alpha.
    alpha: bool,
    /// The block being filled: per line, each channel's samples in the file's channel order
    /// (B, G, R without AOVs), native endian.
    block: Vec<u8>,
    lines: usize,
}

impl<C: ChunksWriter> ExrRows<'_, C> {
    fn write_block(&mut self) -> Result<(), SceneError> {
        let y0 = self.count.written as usize - self.lines;
        let block = UncompressedBlock {
            index: BlockIndex {
                layer: 0,
                pixel_position: Vec2(0, y0),
                pixel_size: Vec2(self.count.width, self.lines),
                level: Vec2(0, 0),
            },
            data: std::mem::take(&mut self.block),
        };
        let path = self.count.path.clone();
        let chunk: Chunk = block
            .compress_to_chunk(self.headers)
            .map_err(|e| exr_error(&path, e))?;
        self.chunks
            .write_chunk(y0 / EXR_BLOCK_LINES, chunk)
            .map_err(|e| exr_error(&path, e))?;
        self.lines = 0;
        Ok(())
    }
}

impl<C: ChunksWriter + Send> RowWriter for ExrRows<'_, C> {
    fn linear_row(&mut self, row: &[[f32; 3]]) -> Result<(), SceneError> {
        self.layered_row(row, &[])
    }

    fn layered_row(&mut self, row: &[[f32; 3]], aovs: &[f32]) -> Result<(), SceneError> {
        self.row(row, aovs, None)
    }

    fn srgb8_row(&mut self, _: &[u8]) -> Result<(), SceneError> {
        Err(shape_error(
            &self.count.path,
            "8-bit rows cannot go into an EXR file".into(),
        ))
    }

    fn alpha_row(&mut self, row: &[[f32; 3]], alpha: &[f32]) -> Result<(), SceneError> {
        self.row(row, &[], Some(alpha))
    }
}

impl<C: ChunksWriter> ExrRows<'_, C> {
    /// Appends a row: colour, AOV values, and alpha, which the layout must have.
    fn row(
        &mut self,
        row: &[[f32; 3]],
        aovs: &[f32],
        alpha: Option<&[f32]>,
    ) -> Result<(), SceneError> {
        if alpha.is_some() != self.alpha {
            return Err(shape_error(
                &self.count.path,
                format!(
                    "a row {} alpha for an EXR image {} alpha",
                    if alpha.is_some() { "with" } else { "without" },
                    if self.alpha { "with" } else { "without" }
                ),
            ));
        }
        if let Some(a) = alpha.filter(|a| a.len() != row.len()) {
            return Err(alpha_error(&self.count.path, a.len(), row.len()));
        }
        self.count.take(row.len(), 1)?;
        if aovs.len() != row.len() * self.aov_components {
            return Err(shape_error(
                &self.count.path,
                format!(
                    "{} AOV values for a row of {} pixels with {} AOV components each",
                    aovs.len(),
                    row.len(),
                    self.aov_components
                ),
            ));
        }
        let n = self.aov_components;
        for &(_, source) in &self.channels {
            match source {
                Source::Rgb(c) => {
                    for p in row {
                        self.block.extend_from_slice(&p[c].to_ne_bytes());
                    }
                }
                Source::Aov(c) => {
                    for px in aovs.chunks(n) {
                        self.block.extend_from_slice(&px[c].to_ne_bytes());
                    }
                }
                Source::Alpha => {
                    for a in alpha.unwrap_or_default() {
                        self.block.extend_from_slice(&a.to_ne_bytes());
                    }
                }
            }
        }
        self.lines += 1;
        if self.lines == EXR_BLOCK_LINES || self.count.written == self.count.rows {
            self.write_block()?;
        }
        Ok(())
    }
}

fn encode_exr<W: Write + Seek + Send>(
    out: W,
    layout: ImageLayout,
    path: &Path,
    fill: impl FnOnce(&mut dyn RowWriter) -> Result<(), SceneError>,
) -> Result<(), SceneError> {
    let headers: exr::meta::Headers = SmallVec::from_elem(exr_header(layout), 1);
    // The closure's own error, kept while the exr crate unwinds with `Aborted`.
    let mut failure = None;
    let result = exr::block::write(out, headers, true, |meta, chunks| {
        let mut rows = ExrRows {
            chunks,
            headers: &meta.headers,
            count: RowCount {
                width: layout.width as usize,
                rows: layout.rows,
                written: 0,
                path: path.to_path_buf(),
            },
            channels: exr_channels(layout),
            aov_components: layout.aovs.components(),
            alpha: layout.alpha,
            block: Vec::with_capacity(
                layout.width as usize
                    * 4
                    * (3 + layout.aovs.components() + usize::from(layout.alpha))
                    * EXR_BLOCK_LINES,
            ),
            lines: 0,
        };
        match fill(&mut rows).and_then(|()| rows.count.finish()) {
            Ok(()) => Ok(()),
            Err(e) => {
                failure = Some(e);
                Err(exr::error::Error::Aborted)
            }
        }
    });
    match (result, failure) {
        (_, Some(e)) => Err(e),
        (Err(e), None) => Err(exr_error(path, e)),
        (Ok(()), None) => Ok(()),
    }
}
