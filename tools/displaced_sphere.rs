//! Writes a displaced sphere of at least N triangles as an OBJ file, and beside it a scene
//! that puts it in McGuire's Cornell box (path-traced, `path_lambert()`), for measuring
//! loading, BVH building and rendering at scale (docs/bench.md, "Scale"). Nothing it writes
//! belongs in the repository.
//!
//! ```text
//! cargo run --release -p poxel-renderer --example displaced_sphere -- 1000000 /tmp/sphere
//! poxel render /tmp/sphere/displaced_sphere.toml --spp 16 -o /tmp/sphere.png
//! ```
//!
//! The sphere is a latitude–longitude grid (`rings` bands of `2·rings` cells, a fan at each
//! pole), its radius displaced by a few sine waves of position, so the surface has detail
//! at every scale and no two triangles are coplanar. Vertices carry smooth normals (`vn`)
//! of the displaced surface, as a scanned or sculpted mesh would.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The sphere's centre and radius, in the box (which spans −1…1 × 0…2 × −1…1).
const CENTRE: [f64; 3] = [0.0, 0.75, 0.0];
const RADIUS: f64 = 0.55;

/// The fewest triangles asked for: the smallest grid (2 rings, two fans of 4).
const MIN_TRIANGLES: u64 = 8;
/// The most: about 0.9 GiB of OBJ, within the scene loader's 1 GiB limit
/// (`poxel_renderer::scene::MAX_OBJ_BYTES`).
const MAX_TRIANGLES: u64 = 12_000_000;

/// The displaced radius in direction `(x, y, z)` (unit).
fn radius(x: f64, y: f64, z: f64) -> f64 {
    let bumps = 0.06 * (9.0 * x + 1.0).sin() * (7.0 * y).cos() * (8.0 * z + 2.0).sin()
        + 0.025 * (31.0 * x).sin() * (29.0 * y + 1.0).sin() * (37.0 * z).cos()
        + 0.004 * (97.0 * (x + y)).sin() * (89.0 * z).cos();
    RADIUS * (1.0 + bumps)
}

/// The unit direction of grid vertex `(i, j)`: ring `i` of `rings` (0 and `rings` are the
/// poles), segment `j` of `segs`.
fn direction(i: u32, j: u32, rings: u32, segs: u32) -> [f64; 3] {
    let theta = std::f64::consts::PI * i as f64 / rings as f64;
    let phi = std::f64::consts::TAU * j as f64 / segs as f64;
    [
        theta.sin() * phi.cos(),
        theta.cos(),
        theta.sin() * phi.sin(),
    ]
}

fn point(dir: [f64; 3]) -> [f64; 3] {
    let r = radius(dir[0], dir[1], dir[2]);
    [
        CENTRE[0] + dir[0] * r,
        CENTRE[1] + dir[1] * r,
        CENTRE[2] + dir[2] * r,
    ]
}

/// The normal of the displaced surface at `dir`, by central differences along the grid's
/// two tangent directions.
fn normal(dir: [f64; 3]) -> [f64; 3] {
    let h = 1e-5;
    let (x, y, z) = (dir[0], dir[1], dir[2]);
    // Two tangents of the unit sphere at dir (any two independent ones will do).
    let a = if y.abs() < 0.9 {
        [0.0, 1.0, 0.0]
    } else {
        [1.0, 0.0, 0.0]
    };
    let t1 = normalize(cross(a, dir));
    let t2 = cross(dir, t1);
    let at = |t: [f64; 3], s: f64| point(normalize([x + t[0] * s, y + t[1] * s, z + t[2] * s]));
    let d1 = sub(at(t1, h), at(t1, -h));
    let d2 = sub(at(t2, h), at(t2, -h));
    let n = normalize(cross(d1, d2));
    // Outwards.
    if n[0] * x + n[1] * y + n[2] * z < 0.0 {
        [-n[0], -n[1], -n[2]]
    } else {
        n
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalize(a: [f64; 3]) -> [f64; 3] {
    let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}

/// The rings of the smallest grid with at least `triangles` triangles: `2·segs` in the two
/// polar fans and `2·segs` in each of the `rings − 2` bands between, `segs = 2·rings`.
fn rings_for(triangles: u64) -> u32 {
    let mut rings = 2u32;
    while 4 * rings as u64 * (rings as u64 - 1) < triangles {
        rings += 1;
    }
    rings
}

/// Writes the OBJ: the two poles, then ring by ring; faces wound outwards (counter-clockwise
/// seen from outside). Returns the number of triangles.
fn write_obj(path: &Path, rings: u32) -> std::io::Result<u64> {
    let segs = 2 * rings;
    let mut out = BufWriter::with_capacity(1 << 20, std::fs::File::create(path)?);
    writeln!(
        out,
        "# A displaced sphere, {rings} rings x {segs} segments (tools/displaced_sphere.rs)"
    )?;
    writeln!(out, "o displaced_sphere")?;
    // Vertex k (1-based): 1 = north pole, 2 = south pole, then 3 + (i − 1)·segs + j.
    let vertex = |dir: [f64; 3], out: &mut BufWriter<std::fs::File>| {
        let p = point(dir);
        let n = normal(dir);
        writeln!(out, "v {:.7} {:.7} {:.7}", p[0], p[1], p[2])?;
        writeln!(out, "vn {:.5} {:.5} {:.5}", n[0], n[1], n[2])
    };
    vertex([0.0, 1.0, 0.0], &mut out)?;
    vertex([0.0, -1.0, 0.0], &mut out)?;
    for i in 1..rings {
        for j in 0..segs {
            vertex(direction(i, j, rings, segs), &mut out)?;
        }
    }
    let v = |i: u32, j: u32| match i {
        0 => 1,
        _ if i == rings => 2,
        _ => 3 + (i - 1) as u64 * segs as u64 + (j % segs) as u64,
    };
    let mut triangles = 0u64;
    let mut face = |a: u64, b: u64, c: u64, out: &mut BufWriter<std::fs::File>| {
        triangles += 1;
        writeln!(out, "f {a}//{a} {b}//{b} {c}//{c}")
    };
    for j in 0..segs {
        // Seen from outside, increasing j runs clockwise round the north pole's axis (+y),
        // so (pole, j + 1, j) is counter-clockwise.
        face(v(0, j), v(1, j + 1), v(1, j), &mut out)?;
        face(v(rings, j), v(rings - 1, j), v(rings - 1, j + 1), &mut out)?;
    }
    for i in 1..rings - 1 {
        for j in 0..segs {
            let (a, b, c, d) = (v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1));
            face(a, d, c, &mut out)?;
            face(a, c, b, &mut out)?;
        }
    }
    out.flush()?;
    Ok(triangles)
}

/// The scene: McGuire's empty Cornell box (red and green walls, the ceiling lamp) with the
/// sphere, path-traced.
fn write_scene(path: &Path, obj: &Path) -> std::io::Result<()> {
    let boxes = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples/scenes/mcguire_cornell/CornellBox-Empty-RG.obj");
    let boxes = boxes.canonicalize().unwrap_or(boxes);
    let text = format!(
        r#"# Written by tools/displaced_sphere.rs: a displaced sphere in McGuire's Cornell box.
[render]
size = [256, 256]
spp = 16
max_depth = 64

[camera]
position = [0.0, 1.0, 3.4]
look_at = [0.0, 1.0, 0.0]
fov = 39.3

[materials.white]
shader = "path_lambert()"
kd = [0.725, 0.71, 0.68]
[materials.red]
shader = "path_lambert()"
kd = [0.63, 0.065, 0.05]
[materials.green]
shader = "path_lambert()"
kd = [0.14, 0.45, 0.091]
[materials.light]
shader = "emission()"
kd = [0.0, 0.0, 0.0]
emission = [17.0, 12.0, 4.0]

[[objects]]
type = "obj"
file = {boxes:?}
materials = {{ leftWall = "red", rightWall = "green", floor = "white", ceiling = "white", backWall = "white", light = "light" }}

[[objects]]
type = "obj"
file = {obj:?}
material = "white"
"#,
        boxes = boxes.display().to_string(),
        obj = obj.display().to_string(),
    );
    std::fs::write(path, text)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: displaced_sphere TRIANGLES OUT_DIR (writes displaced_sphere.obj and .toml)";
    let (Some(n), Some(dir)) = (args.get(1), args.get(2)) else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let Ok(n) = n.replace('_', "").parse::<u64>() else {
        eprintln!("{usage}: TRIANGLES must be a whole number, not `{n}`");
        std::process::exit(2);
    };
    if !(MIN_TRIANGLES..=MAX_TRIANGLES).contains(&n) {
        eprintln!(
            "{usage}: TRIANGLES must be {MIN_TRIANGLES} to {MAX_TRIANGLES} (the renderer reads \
             OBJ files up to 1 GiB, about 76 bytes a triangle here), not {n}"
        );
        std::process::exit(2);
    }
    let dir = PathBuf::from(dir);
    let run = || -> std::io::Result<(u32, u64)> {
        std::fs::create_dir_all(&dir)?;
        let obj = dir.join("displaced_sphere.obj");
        let rings = rings_for(n);
        let triangles = write_obj(&obj, rings)?;
        write_scene(&dir.join("displaced_sphere.toml"), &obj.canonicalize()?)?;
        Ok((rings, triangles))
    };
    match run() {
        Ok((rings, triangles)) => println!(
            "{} : {triangles} triangles ({rings} rings); scene {}",
            dir.join("displaced_sphere.obj").display(),
            dir.join("displaced_sphere.toml").display()
        ),
        Err(e) => {
            eprintln!("displaced_sphere: {}: {e}", dir.display());
            std::process::exit(1);
        }
    }
}
