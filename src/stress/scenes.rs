//! Stress scenes: one room at scales 1e-4 … 1e6 with a sliver triangle, a mirror and a glass
//! sphere, a directional and a quad light; and one scene whose material yields NaN, which must be
//! contained (replaced, counted) and never reach the image.

use super::{Finding, Report};
use poxel_optimizer::Level;
use poxel_renderer::prepare::{CompileOptions, Prepared};
use poxel_renderer::{scene, RenderOptions};
use std::path::Path;

/// The scales every stress scene is rendered at.
pub const SCALES: [f32; 6] = [1e-4, 1e-2, 1.0, 1e2, 1e4, 1e6];

/// The room at scale `s`: every length multiplied by `s` (the lights are scale-free).
fn room(s: f32) -> String {
    let v = |x: f32, y: f32, z: f32| format!("[{:?}, {:?}, {:?}]", x * s, y * s, z * s);
    format!(
        r#"
[render]
size = [24, 24]
spp = 1
max_depth = 4

[camera]
position = {eye}
look_at = {at}
fov = 50.0

[[lights]]
type = "directional"
direction = [-0.3, -1.0, -0.4]
irradiance = [2.0, 2.0, 2.0]

[[lights]]
type = "quad"
corner = {qc}
edge_u = {qu}
edge_v = {qv}
radiance = [8.0, 8.0, 8.0]

[materials.wall]
shader = "shadowed(lambert()) >> ambient(color(0.02))"
kd = [0.7, 0.7, 0.7]

[materials.shiny]
shader = "shadowed(cook_torrance()) >> mirror(0.5)"
kd = [0.5, 0.4, 0.3]
roughness = 0.3

[materials.clear]
shader = "glass(1.5)"

[materials.thin]
shader = "shadowed(phong(exponent: 80.0)) >> checker(scale: 16.0)"

[[objects]]
type = "box"
min = {bmin}
max = {bmax}
material = "wall"

[[objects]]
type = "sphere"
center = {s1}
radius = {r:?}
material = "shiny"

[[objects]]
type = "sphere"
center = {s2}
radius = {r:?}
material = "clear"

[[objects]]
type = "obj"
file = "sliver.obj"
material = "thin"
transform = {{ scale = {s:?} }}
"#,
        eye = v(0.0, 1.0, 3.5),
        at = v(0.0, 1.0, 0.0),
        qc = v(-0.3, 1.99, -0.3),
        qu = v(0.6, 0.0, 0.0),
        qv = v(0.0, 0.0, 0.6),
        bmin = v(-2.0, 0.0, -2.0),
        bmax = v(2.0, 2.0, 2.0),
        s1 = v(-0.6, 0.5, 0.0),
        s2 = v(0.6, 0.5, 0.3),
        r = 0.45 * s,
    )
}

/// A triangle 1 long and 1e-6 wide, and a degenerate (zero-area) one.
const SLIVER_OBJ: &str =
    "v -1 0.2 0.5\nv 1 0.2 0.5\nv 0 0.200001 0.5\nv 0 1 0\nv 0 1 0\nv 0.5 1 0\n\
                          f 1 2 3\nf 4 5 6\n";

/// A material whose result is NaN for every sample.
const NAN_SCENE: &str = r#"
shaders = ["nan.pxl"]

[render]
size = [16, 16]
spp = 1

[camera]
position = [0.0, 0.0, 3.0]
look_at = [0.0, 0.0, 0.0]

[[lights]]
type = "point"
position = [0.0, 2.0, 2.0]
intensity = [10.0, 10.0, 10.0]

[materials.broken]
shader = "nan_source()"

[materials.fine]
shader = "shadowed(lambert())"

[[objects]]
type = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "broken"

[[objects]]
type = "plane"
point = [0.0, -1.0, 0.0]
normal = [0.0, 1.0, 0.0]
size = 10.0
material = "fine"
"#;

const NAN_SHADER: &str = "shader nan_source() { C = color(sqrt(-1.0 - kd.x)); }\n";

/// Renders every stress scene, adding to `report`.
pub fn run(report: &mut Report) -> Result<(), String> {
    // The scene files go into a new directory of a random name that only this user can
    // enter (0700), removed when dropped: a name in the shared temporary directory that
    // another user can guess could be a directory or symbolic links planted there first,
    // and the scene files would be written through them.
    let dir = tempfile::Builder::new()
        .prefix("poxel-stress-")
        .tempdir()
        .map_err(|e| {
            format!(
                "cannot create a scratch directory in {}: {e}",
                std::env::temp_dir().display()
            )
        })?;
    run_in(dir.path(), report)
}

fn write(dir: &Path, name: &str, text: &str) -> Result<std::path::PathBuf, String> {
    let path = dir.join(name);
    std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

fn run_in(dir: &Path, report: &mut Report) -> Result<(), String> {
    write(dir, "sliver.obj", SLIVER_OBJ)?;
    for s in SCALES {
        let path = write(dir, &format!("room_{s:e}.toml"), &room(s))?;
        let name = format!("room at scale {s:e}");
        let (pixels, nonfinite) = render(&path)?;
        report.scenes += 1;
        if nonfinite > 0 {
            report.record(Finding {
                shader: name.clone(),
                field: "C".into(),
                class: "scene".into(),
                what: format!("{nonfinite} non-finite samples"),
            });
        }
        if pixels > 0 {
            report.record(Finding {
                shader: name,
                field: "image".into(),
                class: "scene".into(),
                what: format!("{pixels} non-finite pixels in the image"),
            });
        }
    }
    write(dir, "nan.pxl", NAN_SHADER)?;
    let path = write(dir, "nan.toml", NAN_SCENE)?;
    let (pixels, nonfinite) = render(&path)?;
    report.scenes += 1;
    report.contained += nonfinite;
    if nonfinite == 0 {
        return Err(
            "the NaN scene produced no non-finite sample: the containment check is void".into(),
        );
    }
    if pixels > 0 {
        report.record(Finding {
            shader: "nan_source()".into(),
            field: "image".into(),
            class: "nonfinite_inputs".into(),
            what: format!("{pixels} non-finite pixels reached the image"),
        });
    }
    Ok(())
}

/// Renders a scene at -O2; returns (non-finite pixels in the image, non-finite samples).
fn render(path: &Path) -> Result<(u64, u64), String> {
    let scene = scene::load(path).map_err(|e| e.to_string())?;
    let renderer = Prepared::new(scene, CompileOptions::level(Level::O2))
        .map_err(|e| e.to_string())?
        .renderer;
    let (film, stats) = renderer
        .render(&RenderOptions::default())
        .map_err(|e| e.to_string())?;
    let pixels = film
        .pixels
        .iter()
        .filter(|p| p.iter().any(|c| !c.is_finite()))
        .count() as u64;
    Ok((pixels, stats.nonfinite))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scenes used to go to `poxel-stress-<pid>` in the temporary directory, taken as it
    /// was if it existed, and written with `fs::write`, which follows symbolic links: another
    /// user could plant the directory with `nan.pxl` linking to a victim file, which then held
    /// shader text. A directory planted at that name must not be written through.
    #[cfg(unix)]
    #[test]
    fn a_directory_planted_at_the_guessable_name_is_not_written_through() {
        let planted = std::env::temp_dir().join(format!("poxel-stress-{}", std::process::id()));
        std::fs::create_dir_all(&planted).unwrap();
        let victim = tempfile::NamedTempFile::new().unwrap();
        std::fs::write(victim.path(), "precious").unwrap();
        let link = planted.join("nan.pxl");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(victim.path(), &link).unwrap();
        let mut report = Report::default();
        let result = run(&mut report);
        let victim_text = std::fs::read_to_string(victim.path()).unwrap();
        let _ = std::fs::remove_dir_all(&planted);
        result.unwrap();
        assert_eq!(victim_text, "precious");
        assert_eq!(report.scenes, SCALES.len() as u64 + 1);
    }
}
