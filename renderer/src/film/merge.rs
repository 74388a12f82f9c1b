//! [`merge`]: bands written by `poxel render --tile I/N` stacked into the whole frame, one band
//! and one row at a time.
//!
//! Every band file names its place ([`Band`]); merge reads those first, orders the bands
//! itself and refuses a set that is not exactly bands `0 .. N` of one frame. The output holds
//! no band metadata, so it is the file a single render of the frame writes, byte for byte
//! (an EXR's AOV channels included: the bands must hold the same AOVs).

use super::aov::{Aov, AovSet};
use super::band::{self, Band};
use super::target::OutputTarget;
use super::writer::{exr_channels, write_image, ImageLayout, RowWriter, Source};
use super::Format;
use crate::error::SceneError;
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

/// Most bytes the PNG decoder may allocate for one band (a row of the widest image is 48 KiB;
/// the rest is text chunks and buffers).
const PNG_READ_LIMIT: usize = 32 << 20;

fn band_error(path: &Path, message: impl Into<String>) -> SceneError {
    SceneError::Band {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Opens `path` for reading, refusing what is not a regular file (a FIFO would block, a
/// device would never end).
fn open_regular(path: &Path) -> Result<BufReader<File>, SceneError> {
    let meta = std::fs::metadata(path).map_err(|e| SceneError::read(path, e))?;
    if !meta.is_file() {
        return Err(band_error(path, "not a regular file"));
    }
    let file = File::open(path).map_err(|e| SceneError::read(path, e))?;
    Ok(BufReader::new(file))
}

/// Checks the image size a band file declares against its band metadata.
fn check_size(path: &Path, band: &Band, width: usize, rows: usize) -> Result<(), SceneError> {
    if width != band.width as usize || rows != band.rows() as usize {
        return Err(band_error(
            path,
            format!(
                "the image is {width}x{rows} but its metadata says {} ({} rows)",
                band.to_text(),
                band.rows()
            ),
        ));
    }
    Ok(())
}

fn png_reader(path: &Path) -> Result<(png::Reader<BufReader<File>>, Band), SceneError> {
    let decoder = png::Decoder::new_with_limits(
        open_regular(path)?,
        png::Limits {
            bytes: PNG_READ_LIMIT,
        },
    );
    let reader = decoder
        .read_info()
        .map_err(|e| band_error(path, format!("not a readable PNG: {e}")))?;
    let info = reader.info();
    let band = info
        .uncompressed_latin1_text
        .iter()
        .find(|t| t.keyword == band::PNG_KEYWORD)
        .ok_or_else(|| no_band(path))?;
    let band =
        Band::parse(&band.text).ok_or_else(|| band_error(path, "its band metadata is invalid"))?;
    if info.color_type != png::ColorType::Rgb
        || info.bit_depth != png::BitDepth::Eight
        || info.interlaced
    {
        return Err(band_error(
            path,
            "not an 8-bit RGB non-interlaced PNG as `poxel render` writes",
        ));
    }
    check_size(path, &band, info.width as usize, info.height as usize)?;
    Ok((reader, band))
}

fn no_band(path: &Path) -> SceneError {
    band_error(
        path,
        "has no band metadata: only files written by `poxel render --tile I/N` can be merged",
    )
}

type ExrReader = exr::block::reader::Reader<BufReader<File>>;

fn exr_reader(path: &Path) -> Result<(ExrReader, Band, AovSet), SceneError> {
    use exr::meta::attribute::{AttributeValue, SampleType, Text};
    let reader = exr::block::read(open_regular(path)?, true)
        .map_err(|e| band_error(path, format!("not a readable EXR: {e}")))?;
    let [header] = reader.headers() else {
        return Err(band_error(path, "an EXR with more than one layer"));
    };
    let band = match header
        .own_attributes
        .other
        .get(&Text::from(band::EXR_ATTRIBUTE))
    {
        Some(AttributeValue::Text(t)) => Band::parse(&t.to_string())
            .ok_or_else(|| band_error(path, "its band metadata is invalid"))?,
        Some(_) => return Err(band_error(path, "its band metadata is invalid")),
        None => return Err(no_band(path)),
    };
    let channels: Vec<(String, SampleType, (usize, usize))> = header
        .channels
        .list
        .iter()
        .map(|c| {
            (
                c.name.to_string(),
                c.sample_type,
                (c.sampling.0, c.sampling.1),
            )
        })
        .collect();
    // The AOVs whose channels are all there; then the file must be exactly what a render
    // with them writes.
    let has = |name: &str| channels.iter().any(|(n, _, _)| n == name);
    let aovs = (Aov::ALL.into_iter())
        .filter(|a| a.channels().iter().all(|c| has(c)))
        .fold(AovSet::NONE, AovSet::with);
    let expected: Vec<_> = exr_channels(band_layout(band, aovs))
        .iter()
        .map(|(n, _)| (n.to_string(), SampleType::F32, (1, 1)))
        .collect();
    if channels != expected
        || header.deep
        || header.blocks != exr::meta::BlockDescription::ScanLines
        || header.own_attributes.layer_position != exr::math::Vec2(0, 0)
    {
        return Err(band_error(
            path,
            "not a float scanline EXR as `poxel render` writes (R, G, B and AOV channels)",
        ));
    }
    check_size(path, &band, header.layer_size.0, header.layer_size.1)?;
    Ok((reader, band, aovs))
}

/// The layout `poxel render --tile` writes band `band` in, with the AOVs `aovs` (a render's
/// bands have no alpha).
fn band_layout(band: Band, aovs: AovSet) -> ImageLayout {
    ImageLayout {
        width: band.width,
        rows: band.rows(),
        band: Some(band),
        aovs,
        alpha: false,
    }
}

/// A band file whose metadata has been read.
struct BandFile {
    path: PathBuf,
    band: Band,
    /// The AOV channels of an EXR band (none for PNG).
    aovs: AovSet,
}

/// The band a file holds and its AOVs (format from `format`, checked against the file's
/// content).
fn read_band(path: &Path, format: Format) -> Result<(Band, AovSet), SceneError> {
    Ok(match format {
        Format::Png => (png_reader(path)?.1, AovSet::NONE),
        Format::Exr => {
            let (_, band, aovs) = exr_reader(path)?;
            (band, aovs)
        }
    })
}

/// The names of the AOVs of `set`, comma-separated.
fn names(set: AovSet) -> String {
    set.iter().map(Aov::name).collect::<Vec<_>>().join(", ")
}

/// The error for a band file that changed since its metadata was read.
fn changed(path: &Path) -> SceneError {
    band_error(path, "the file changed while the bands were merged")
}

/// Reads the rows of `file` into `out`, one at a time.
fn copy_rows(file: &BandFile, format: Format, out: &mut dyn RowWriter) -> Result<(), SceneError> {
    let path = file.path.as_path();
    match format {
        Format::Png => {
            let (mut reader, band) = png_reader(path)?;
            if band != file.band {
                return Err(changed(path));
            }
            let decode = |e: png::DecodingError| band_error(path, format!("bad PNG data: {e}"));
            for _ in 0..band.rows() {
                let row = reader
                    .next_row()
                    .map_err(decode)?
                    .ok_or_else(|| band_error(path, "the image data ends early"))?;
                out.srgb8_row(row.data())?;
            }
            reader.finish().map_err(decode)
        }
        Format::Exr => {
            use exr::block::reader::ChunksReader;
            let (reader, band, aovs) = exr_reader(path)?;
            if band != file.band || aovs != file.aovs {
                return Err(changed(path));
            }
            let decode = |e: exr::error::Error| band_error(path, format!("bad EXR data: {e}"));
            let width = band.width as usize;
            let channels = exr_channels(band_layout(band, aovs));
            let line_bytes = width * 4 * channels.len();
            let n = aovs.components();
            let mut next_y = 0;
            let mut row = vec![[0.0f32; 3]; width];
            let mut aov_row = vec![0.0f32; width * n];
            for block in reader
                .all_chunks(true)
                .map_err(decode)?
                .sequential_decompressor(true)
            {
                let block = block.map_err(decode)?;
                let (x, y) = (block.index.pixel_position.0, block.index.pixel_position.1);
                let (w, lines) = (block.index.pixel_size.0, block.index.pixel_size.1);
                if x != 0 || w != width || y != next_y || block.data.len() != lines * line_bytes {
                    return Err(band_error(
                        path,
                        "its blocks are not whole rows in increasing order",
                    ));
                }
                for line in block.data.chunks_exact(line_bytes) {
                    // Each channel's plane in the file's order, to where its values go.
                    for (plane, &(_, source)) in line.chunks_exact(width * 4).zip(&channels) {
                        let values = plane
                            .chunks_exact(4)
                            .map(|b| f32::from_ne_bytes(b.try_into().expect("4 bytes")));
                        match source {
                            Source::Rgb(c) => {
                                row.iter_mut().zip(values).for_each(|(p, v)| p[c] = v)
                            }
                            Source::Aov(c) => (aov_row.chunks_exact_mut(n).zip(values))
                                .for_each(|(p, v)| p[c] = v),
                            // A band's layout has no alpha (`band_layout`): no `A` listed.
                            Source::Alpha => {}
                        }
                    }
                    out.layered_row(&row, &aov_row)?;
                }
                next_y += lines;
            }
            if next_y != band.rows() as usize {
                return Err(band_error(path, "the image data ends early"));
            }
            Ok(())
        }
    }
}

/// Stacks the bands `tiles` (any order) into the whole frame at `out`. Refuses, naming the
/// file: a format other than the output's, a file without band metadata, bands of different
/// frames or band counts, a duplicate, a missing band, and an output that is one of the
/// tiles. Memory holds one row and one decoded block, whatever the frame's size.
pub fn merge(tiles: &[PathBuf], out: &Path) -> Result<(), SceneError> {
    let target = OutputTarget::prepare(out)?;
    target.refuse_inputs(tiles.iter().map(PathBuf::as_path))?;
    if tiles.is_empty() {
        return Err(band_error(out, "no bands to merge"));
    }
    let mut files = Vec::with_capacity(tiles.len());
    for path in tiles {
        let format = Format::of(path)?;
        if format != target.format {
            return Err(band_error(
                path,
                format!(
                    "the band is {} but the output {} is {}",
                    format.name(),
                    target.path.display(),
                    target.format.name()
                ),
            ));
        }
        let (band, aovs) = read_band(path, format)?;
        files.push(BandFile {
            band,
            aovs,
            path: path.clone(),
        });
    }
    let first = files[0].band;
    for f in &files {
        if f.aovs != files[0].aovs {
            return Err(band_error(
                &f.path,
                format!(
                    "holds the AOVs [{}] but {} holds [{}]: bands of one render hold the same",
                    names(f.aovs),
                    files[0].path.display(),
                    names(files[0].aovs)
                ),
            ));
        }
        let b = f.band;
        if (b.count, b.width, b.height) != (first.count, first.width, first.height) {
            return Err(band_error(
                &f.path,
                format!(
                    "holds {} but {} holds {}: not bands of one frame",
                    b.to_text(),
                    files[0].path.display(),
                    first.to_text()
                ),
            ));
        }
    }
    files.sort_by_key(|f| f.band.index);
    for pair in files.windows(2) {
        if pair[0].band.index == pair[1].band.index {
            return Err(band_error(
                &pair[1].path,
                format!(
                    "holds band {}/{}, as {} does",
                    pair[1].band.index,
                    first.count,
                    pair[0].path.display()
                ),
            ));
        }
    }
    for (k, f) in files.iter().enumerate() {
        if f.band.index != k as u32 {
            return Err(band_error(
                &f.path,
                format!(
                    "holds band {}/{}, but band {k}/{} is missing",
                    f.band.index, first.count, first.count
                ),
            ));
        }
    }
    if files.len() != first.count as usize {
        let last = files.last().expect("at least one band");
        return Err(band_error(
            &last.path,
            format!(
                "holds band {}/{}, the last given; bands {}..{} are missing",
                last.band.index,
                first.count,
                files.len(),
                first.count
            ),
        ));
    }
    let layout = ImageLayout {
        width: first.width,
        rows: first.height,
        band: None,
        aovs: files[0].aovs,
        alpha: false,
    };
    write_image(&target, layout, |rows| {
        files
            .iter()
            .try_for_each(|f| copy_rows(f, target.format, rows))
    })
}
