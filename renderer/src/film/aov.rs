//! AOVs (arbitrary output variables): what the camera rays' first hits were, beside the
//! image — for denoisers (albedo and normal, as OIDN and OptiX take them) and compositing
//! (depth, position, material id).
//!
//! Chosen by `[render] aovs = ["albedo", "normal"]` or `poxel render --aov albedo,normal`.
//! Per pixel:
//!
//! | AOV | EXR channels | value |
//! |---|---|---|
//! | `albedo` | `albedo.R`, `albedo.G`, `albedo.B` | the material's `kd` (diffuse colour; std's `open_pbr_surface` writes its lobes' reflectance there) after its shader ran, the mean over the pixel's samples (a miss counts 0) |
//! | `normal` | `N.X`, `N.Y`, `N.Z` | the world-space shading normal `N` after the shader (a normal or bump map included), facing the camera, the mean over the samples (a miss counts 0; not renormalized) |
//! | `depth` | `Z` | the distance of the hit along the camera's view axis (Cycles' `Depth` pass, not the distance along the ray), the mean over the samples that hit; `+inf` where none did |
//! | `position` | `P.X`, `P.Y`, `P.Z` | the world-space hit point, the mean over the samples that hit; 0 where none did |
//! | `material_id` | `material_id` | the index of the hit material in the scene's material list ([`crate::Scene::materials`]) at sample 0 of the pixel (an average of ids means nothing; Cycles' `IndexMA` also takes one sample), `-1` for a miss |
//!
//! In an EXR the AOVs are channels of the one image part beside the image's `R`, `G`, `B`
//! (the `layer.channel` names that multi-layer readers group); a PNG image gets one PNG per
//! AOV beside it, `NAME.albedo.png` and so on ([`layer_path`]), 8-bit previews
//! ([`preview_row`]) — the EXR holds the values.

use std::path::{Path, PathBuf};

/// One AOV (see the [module documentation](self)).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum Aov {
    /// The material's diffuse colour `kd` at the first hit.
    Albedo,
    /// The shading normal at the first hit, world space.
    Normal,
    /// The first hit's distance along the view axis.
    Depth,
    /// The first hit's world-space position.
    Position,
    /// The first hit's material index.
    MaterialId,
}

impl Aov {
    /// Every AOV, in the order their values are kept per pixel.
    pub const ALL: [Aov; 5] = [
        Aov::Albedo,
        Aov::Normal,
        Aov::Depth,
        Aov::Position,
        Aov::MaterialId,
    ];

    /// The name in scene files, on the command line and in layer file names.
    pub fn name(self) -> &'static str {
        match self {
            Aov::Albedo => "albedo",
            Aov::Normal => "normal",
            Aov::Depth => "depth",
            Aov::Position => "position",
            Aov::MaterialId => "material_id",
        }
    }

    /// Its EXR channels, one per component.
    pub fn channels(self) -> &'static [&'static str] {
        match self {
            Aov::Albedo => &["albedo.R", "albedo.G", "albedo.B"],
            Aov::Normal => &["N.X", "N.Y", "N.Z"],
            Aov::Depth => &["Z"],
            Aov::Position => &["P.X", "P.Y", "P.Z"],
            Aov::MaterialId => &["material_id"],
        }
    }

    /// The AOV named `name`, or a message naming them all (and the nearest, for a typo).
    pub fn from_name(name: &str) -> Result<Aov, String> {
        let name = name.trim();
        if let Some(aov) = Aov::ALL.into_iter().find(|a| a.name() == name) {
            return Ok(aov);
        }
        let names: Vec<&str> = Aov::ALL.iter().map(|a| a.name()).collect();
        let hint = poxel_compiler::lower::closest(name, &names)
            .map(|c| format!(" (did you mean `{c}`?)"))
            .unwrap_or_default();
        Err(format!(
            "unknown AOV `{name}`{hint}; the AOVs are {}",
            names.join(", ")
        ))
    }
}

/// A set of AOVs; empty by default (nothing beyond the image is computed).
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct AovSet(u8);

impl AovSet {
    /// No AOV.
    pub const NONE: AovSet = AovSet(0);

    /// The set with `aov` added.
    pub fn with(self, aov: Aov) -> AovSet {
        AovSet(self.0 | 1 << aov as u8)
    }

    /// Whether `aov` is in the set.
    pub fn contains(self, aov: Aov) -> bool {
        self.0 & 1 << aov as u8 != 0
    }

    /// Whether the set is empty.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The AOVs of the set, in [`Aov::ALL`] order.
    pub fn iter(self) -> impl Iterator<Item = Aov> {
        Aov::ALL.into_iter().filter(move |&a| self.contains(a))
    }

    /// Values per pixel: the components of every AOV of the set.
    pub fn components(self) -> usize {
        self.iter().map(|a| a.channels().len()).sum()
    }

    /// The set of a comma-separated list (`albedo,normal`), or a message for an unknown name.
    pub fn parse_list(list: &str) -> Result<AovSet, String> {
        list.split(',').try_fold(
            AovSet::NONE,
            |set, name| Ok(set.with(Aov::from_name(name)?)),
        )
    }

    /// The set of `names`, or a message for an unknown name.
    pub fn of_names<S: AsRef<str>>(names: &[S]) -> Result<AovSet, String> {
        names.iter().try_fold(AovSet::NONE, |set, name| {
            Ok(set.with(Aov::from_name(name.as_ref())?))
        })
    }
}

/// The file a PNG image's AOV `aov` is written to: `out.png` → `out.albedo.png`, beside it
/// (built from the name's own bytes, which need not be UTF-8).
pub fn layer_path(image: &Path, aov: Aov) -> PathBuf {
    let mut name = image.file_stem().unwrap_or_default().to_os_string();
    name.push(".");
    name.push(aov.name());
    if let Some(ext) = image.extension() {
        name.push(".");
        name.push(ext);
    }
    image.with_file_name(name)
}

/// The range of an AOV's values over a frame, for its 8-bit preview.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct PreviewRange {
    /// Per component, the smallest finite value.
    pub min: [f32; 3],
    /// Per component, the largest.
    pub max: [f32; 3],
}

/// The 8-bit RGB preview of one row of AOV `aov` (`values`: its components per pixel):
/// albedo as the image is (clamped, sRGB); a normal as normal maps store it (`0.5 + 0.5·n`,
/// linear); depth as grey from black (the nearest hit of the frame) to white (the farthest,
/// and misses); position each axis from black to full over the frame's range;
/// a material id as a colour of its own (misses black). `range` is the frame's, for depth
/// and position.
pub fn preview_row(aov: Aov, values: &[f32], range: &PreviewRange, out: &mut Vec<u8>) {
    out.clear();
    let n = aov.channels().len();
    let scale = |v: f32, c: usize| -> u8 {
        let (lo, hi) = (range.min[c], range.max[c]);
        let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.0 };
        (t.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
    };
    for px in values.chunks(n) {
        let rgb: [u8; 3] = match aov {
            Aov::Albedo => [px[0], px[1], px[2]].map(super::srgb8),
            Aov::Normal => {
                [px[0], px[1], px[2]].map(|c| ((0.5 + 0.5 * c).clamp(0.0, 1.0) * 255.0 + 0.5) as u8)
            }
            Aov::Depth if px[0].is_finite() => [scale(px[0], 0); 3],
            Aov::Depth => [255; 3],
            Aov::Position => [scale(px[0], 0), scale(px[1], 1), scale(px[2], 2)],
            Aov::MaterialId if px[0] < 0.0 => [0; 3],
            Aov::MaterialId => {
                // A colour per id: a hash's bytes, kept away from black.
                let h = (px[0] as u32 + 1).wrapping_mul(0x9e37_79b9);
                [h >> 24, h >> 16, h >> 8].map(|b| 64 + (b as u8 & 0xbf))
            }
        };
        out.extend_from_slice(&rgb);
    }
}

/// The [`PreviewRange`] of AOV `aov` over `values` (its components per pixel): the smallest
/// and largest finite value of each component.
pub fn preview_range(aov: Aov, values: &[f32]) -> PreviewRange {
    let n = aov.channels().len();
    let mut range = PreviewRange {
        min: [f32::INFINITY; 3],
        max: [f32::NEG_INFINITY; 3],
    };
    for px in values.chunks(n) {
        for (c, &v) in px.iter().enumerate() {
            if v.is_finite() {
                range.min[c] = range.min[c].min(v);
                range.max[c] = range.max[c].max(v);
            }
        }
    }
    range
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_and_typos_get_a_suggestion() {
        let set = AovSet::parse_list("albedo, normal,depth").unwrap();
        assert_eq!(
            set.iter().collect::<Vec<_>>(),
            [Aov::Albedo, Aov::Normal, Aov::Depth]
        );
        assert_eq!(set.components(), 7);
        let e = AovSet::parse_list("albedo,normals").unwrap_err();
        assert!(
            e.contains("unknown AOV `normals` (did you mean `normal`?)"),
            "{e}"
        );
        assert!(
            e.contains("albedo, normal, depth, position, material_id"),
            "{e}"
        );
        assert!(AovSet::parse_list("").is_err());
        assert_eq!(
            layer_path(Path::new("out/a.png"), Aov::MaterialId),
            PathBuf::from("out/a.material_id.png")
        );
    }
}
