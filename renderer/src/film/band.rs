//! [`Band`]: which part of which frame a `--tile I/N` file holds, as written into the file.

use super::MAX_IMAGE_SIDE;

/// Rows `[start, end)` of band `i` of `n` in an image `height` rows tall.
pub fn band(i: u32, n: u32, height: u32) -> (u32, u32) {
    let at = |k: u32| (k as u64 * height as u64 / n as u64) as u32;
    (at(i), at(i + 1))
}

/// Band `index` of `count` of a `width × height` frame: rows `y0 .. y1`
/// (`⌊index·height/count⌋ .. ⌊(index+1)·height/count⌋`).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Band {
    /// 0-based band index.
    pub index: u32,
    /// Bands in the frame.
    pub count: u32,
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// First row of the band.
    pub y0: u32,
    /// One past its last row.
    pub y1: u32,
}

/// The PNG `tEXt` keyword holding a band's description.
pub const PNG_KEYWORD: &str = "poxel-band";
/// The EXR header attribute (type `string`) holding a band's description.
pub const EXR_ATTRIBUTE: &str = "poxelBand";

impl Band {
    /// Band `index` of `count` of a `width × height` frame, or `None` if that band does not
    /// exist (`index ≥ count`, more bands than rows, a side out of range).
    pub fn new(index: u32, count: u32, width: u32, height: u32) -> Option<Band> {
        let sides = 1..=MAX_IMAGE_SIDE;
        if !(sides.contains(&width) && sides.contains(&height)) || count == 0 {
            return None;
        }
        if index >= count || count > height {
            return None;
        }
        let (y0, y1) = band(index, count, height);
        Some(Band {
            index,
            count,
            width,
            height,
            y0,
            y1,
        })
    }

    /// Rows in the band.
    pub fn rows(&self) -> u32 {
        self.y1 - self.y0
    }

    /// The text stored in the file: `band 3/8 of 640x480 rows 180..240`.
    pub fn to_text(&self) -> String {
        format!(
            "band {}/{} of {}x{} rows {}..{}",
            self.index, self.count, self.width, self.height, self.y0, self.y1
        )
    }

    /// Parses [`Band::to_text`]; `None` unless the text is exactly a consistent band.
    pub fn parse(text: &str) -> Option<Band> {
        let rest = text.strip_prefix("band ")?;
        let (tile, rest) = rest.split_once(" of ")?;
        let (size, rows) = rest.split_once(" rows ")?;
        let (index, count) = tile.split_once('/')?;
        let (width, height) = size.split_once('x')?;
        let (y0, y1) = rows.split_once("..")?;
        let number = |s: &str| -> Option<u32> {
            // Only plain decimal digits, so the text has one spelling.
            if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
                return None;
            }
            s.parse().ok()
        };
        let band = Band::new(
            number(index)?,
            number(count)?,
            number(width)?,
            number(height)?,
        )?;
        (band.y0 == number(y0)? && band.y1 == number(y1)? && band.to_text() == text).then_some(band)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_round_trips_and_rejects_inconsistent_bands() {
        let b = Band::new(3, 8, 640, 480).unwrap();
        assert_eq!(b.to_text(), "band 3/8 of 640x480 rows 180..240");
        assert_eq!(Band::parse(&b.to_text()), Some(b));
        for bad in [
            "band 3/8 of 640x480 rows 180..241",
            "band 8/8 of 640x480 rows 480..480",
            "band 0/0 of 640x480 rows 0..0",
            "band 0/1 of 0x480 rows 0..480",
            "band 0/1 of 640x99999 rows 0..99999",
            "band +3/8 of 640x480 rows 180..240",
            "band 03/8 of 640x480 rows 180..240",
            "band 3/8 of 640x480 rows 180..240 ",
            "band 0/2 of 4x1 rows 0..0",
            "",
        ] {
            assert_eq!(Band::parse(bad), None, "{bad:?}");
        }
    }
}
