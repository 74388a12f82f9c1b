//! Embedding poxel in another renderer, through the compile-to-run API of `poxel-embed`.
//!
//! This "renderer" knows nothing of poxel's: two analytic spheres seen by a pinhole camera,
//! one point light of its own with shadow rays against its spheres, an image of linear RGB
//! floats. It compiles a material made of standard-library shaders from `.pxl` source, fills
//! a packet with its own samples — only the fields the program reads, by name — runs it with
//! its own [`Host`] and reads the colour back. `examples/c/render.c` is the same renderer in
//! C through the C API; `capi/tests/c_example.rs` checks that both give the same bits.
//!
//! `cargo run --release --example embed [-- WIDTH HEIGHT REPEAT]` prints the image as
//! characters and the time per sample: shading (packets filled, run and read back) and in
//! all (camera rays included).

// Shared with `capi/tests/c_example.rs` as a module, where `main` is not called.
#![allow(dead_code)]

use poxel_embed::{Host, LaneMask, Level, Request, Session, Shader, Value, Vec3Lanes};
use poxel_embed::{Vec3LanesMut, Vm};

/// The material: a checkerboard, Lambert plus Blinn–Phong with shadows, a little ambient.
pub const SOURCE: &str =
    "material plastic = checker(6.0) >> shadowed(lambert() >> blinn_phong()) >> ambient();";
/// The material's name in [`SOURCE`].
pub const MATERIAL: &str = "plastic";
/// Parameter values the example compiles with: the checker's first colour.
pub fn params() -> Vec<(String, Value)> {
    vec![("a".to_string(), Value::Vec3([0.9, 0.35, 0.2]))]
}

/// The spheres: (centre, radius).
pub const SPHERES: [([f32; 3], f32); 2] = [([0.0, 0.0, 4.0], 1.2), ([1.1, 1.0, 2.8], 0.35)];
/// The point light's position.
pub const LIGHT_POSITION: [f32; 3] = [-3.0, 4.0, 0.0];
/// The point light's intensity (radiance arriving at distance 1).
pub const LIGHT_INTENSITY: [f32; 3] = [120.0, 120.0, 120.0];
/// The packet width the renderer shades with.
pub const WIDTH: usize = 64;

/// The nearest `t > 1e-4` where the ray `o + t·d` meets sphere `s`.
fn intersect_sphere(o: [f32; 3], d: [f32; 3], s: usize) -> Option<f32> {
    let (c, r) = SPHERES[s];
    let oc = [o[0] - c[0], o[1] - c[1], o[2] - c[2]];
    let b = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
    let cc = (oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2]) - r * r;
    let disc = b * b - cc;
    if disc < 0.0 {
        return None;
    }
    let root = disc.sqrt();
    let near = -b - root;
    if near > 1e-4 {
        return Some(near);
    }
    let far = -b + root;
    (far > 1e-4).then_some(far)
}

/// The nearest sphere the ray meets: (t, sphere).
fn intersect(o: [f32; 3], d: [f32; 3]) -> Option<(f32, usize)> {
    let mut best: Option<(f32, usize)> = None;
    for s in 0..SPHERES.len() {
        if let Some(t) = intersect_sphere(o, d, s) {
            if best.is_none_or(|(bt, _)| t < bt) {
                best = Some((t, s));
            }
        }
    }
    best
}

/// What the renderer knows at a hit: the values of the fields it can fill.
struct Hit {
    pixel: usize,
    p: [f32; 3],
    n: [f32; 3],
    i: [f32; 3],
    uv: [f32; 2],
    t: f32,
}

/// The fields this renderer can fill.
#[derive(Copy, Clone)]
enum Known {
    P,
    N,
    I,
    Uv,
    T,
    Eye,
    Kd,
    Ks,
    Roughness,
    Ior,
    Opacity,
    RayPdf,
}

impl Known {
    /// Which field `name` is (resolved once per field, not per lane), or `None` for a field
    /// this renderer does not know (left at zero).
    fn of(name: &str) -> Option<Known> {
        Some(match name {
            "P" => Known::P,
            "N" | "Ng" => Known::N,
            "I" => Known::I,
            "uv" => Known::Uv,
            "t" => Known::T,
            "eye" => Known::Eye,
            "kd" => Known::Kd,
            "ks" => Known::Ks,
            "roughness" => Known::Roughness,
            "ior" => Known::Ior,
            "opacity" => Known::Opacity,
            "ray_pdf" => Known::RayPdf,
            _ => return None,
        })
    }
}

impl Hit {
    /// Component `c` of field `f` at this hit.
    fn field(&self, f: Known, c: usize) -> f32 {
        let first = |x: f32| if c == 0 { x } else { 0.0 };
        match f {
            Known::P => self.p[c],
            Known::N => self.n[c],
            Known::I => self.i[c],
            Known::Uv => self.uv.get(c).copied().unwrap_or(0.0),
            Known::T => first(self.t),
            Known::Eye => 0.0,
            Known::Kd => 0.8,
            Known::Ks => 0.04,
            Known::Roughness => first(0.35),
            Known::Ior => first(1.5),
            Known::Opacity => first(1.0),
            Known::RayPdf => first(f32::INFINITY),
        }
    }
}

/// The camera ray through pixel `(x, y)` of a `width`×`height` image, and what it hits.
fn camera_hit(x: usize, y: usize, width: usize, height: usize) -> Option<Hit> {
    let aspect = width as f32 / height as f32;
    let sx = ((x as f32 + 0.5) / width as f32 * 2.0 - 1.0) * aspect;
    let sy = 1.0 - (y as f32 + 0.5) / height as f32 * 2.0;
    let sz = 1.5f32;
    let len = (sx * sx + sy * sy + sz * sz).sqrt();
    let d = [sx / len, sy / len, sz / len];
    let (t, s) = intersect([0.0; 3], d)?;
    let (c, r) = SPHERES[s];
    let p = [d[0] * t, d[1] * t, d[2] * t];
    let n = [(p[0] - c[0]) / r, (p[1] - c[1]) / r, (p[2] - c[2]) / r];
    Some(Hit {
        pixel: y * width + x,
        p,
        n,
        i: [-d[0], -d[1], -d[2]],
        uv: [0.5 + 0.5 * n[0], 0.5 + 0.5 * n[1]],
        t,
    })
}

/// The renderer's services: its point light and shadow rays against its spheres.
pub struct Lights;

impl Host for Lights {
    fn light_count(&mut self) -> u32 {
        1
    }

    fn light_sample(
        &mut self,
        active: LaneMask,
        _index: &[f32],
        p: Vec3Lanes,
        _n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        let [lx, ly, lz] = l;
        let [cr, cg, cb] = cl;
        for i in active {
            let d = [0, 1, 2].map(|c| LIGHT_POSITION[c] - p[c][i]);
            let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let len = len2.sqrt();
            (lx[i], ly[i], lz[i]) = (d[0] / len, d[1] / len, d[2] / len);
            (cr[i], cg[i], cb[i]) = (
                LIGHT_INTENSITY[0] / len2,
                LIGHT_INTENSITY[1] / len2,
                LIGHT_INTENSITY[2] / len2,
            );
            dist[i] = len;
            // A point light: no sampled direction finds it.
            pdf[i] = f32::INFINITY;
        }
    }

    fn visible(&mut self, active: LaneMask, p: Vec3Lanes, l: Vec3Lanes, dist: &[f32]) -> LaneMask {
        let mut out = LaneMask::NONE;
        for i in active {
            let d = [l[0][i], l[1][i], l[2][i]];
            let o = [0, 1, 2].map(|c| p[c][i] + d[c] * 1e-3);
            let blocked =
                (0..SPHERES.len()).any(|s| intersect_sphere(o, d, s).is_some_and(|t| t < dist[i]));
            out.set(i, !blocked);
        }
        out
    }
}

/// Compiles the example's material at `level`.
pub fn compile(level: Level) -> Shader {
    let mut session = Session::new();
    session
        .add_source("embed.pxl", SOURCE)
        .expect("the example's source");
    let mut request = Request::new(level);
    for (name, value) in params() {
        request.set_param(&name, value);
    }
    session
        .compile(MATERIAL, &request)
        .expect("the example's material")
}

/// Renders the `width`×`height` image with `shader`: linear RGB, row by row from the top,
/// black where no sphere is hit.
pub fn render(shader: &Shader, width: usize, height: usize) -> Vec<f32> {
    render_timed(shader, width, height).0
}

/// [`render`], and the seconds spent shading (filling packets, running them, reading them
/// back: what goes through poxel), camera rays excluded.
pub fn render_timed(shader: &Shader, width: usize, height: usize) -> (Vec<f32>, f64) {
    let mut hits: Vec<Hit> = Vec::with_capacity(width * height);
    for y in 0..height {
        for x in 0..width {
            hits.extend(camera_hit(x, y, width, height));
        }
    }
    let start = std::time::Instant::now();
    let mut image = vec![0.0f32; width * height * 3];
    let mut packet = shader.packet(WIDTH).expect("a width of the VM");
    let mut vm = Vm::new();
    let mut lanes = [0.0f32; WIDTH];
    // Only the fields the program reads are filled (the rest of the packet is zero).
    let inputs: Vec<(&str, Known, usize)> = shader
        .fields()
        .iter()
        .filter(|f| f.read)
        .filter_map(|f| Some((f.name.as_str(), Known::of(&f.name)?, f.ty.components())))
        .collect();
    for chunk in hits.chunks(WIDTH) {
        packet.clear();
        packet.set_len(chunk.len()).expect("at most WIDTH lanes");
        for &(name, id, components) in &inputs {
            for c in 0..components {
                for (lane, hit) in chunk.iter().enumerate() {
                    lanes[lane] = hit.field(id, c);
                }
                packet
                    .set_lanes(name, c, &lanes[..chunk.len()])
                    .expect("a field of the program");
            }
        }
        shader
            .run(&mut vm, &mut packet, &mut Lights)
            .expect("the packet is the shader's");
        for c in 0..3 {
            packet
                .get_lanes("C", c, &mut lanes[..chunk.len()])
                .expect("the program writes C");
            for (lane, hit) in chunk.iter().enumerate() {
                image[hit.pixel * 3 + c] = lanes[lane];
            }
        }
    }
    (image, start.elapsed().as_secs_f64())
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("WIDTH HEIGHT REPEAT are numbers"))
        .collect();
    let (width, height, repeat) = match args[..] {
        [w, h, r] => (w, h, r.max(1)),
        _ => (64, 32, 20),
    };
    let shader = compile(Level::O2);
    let names: Vec<&str> = shader.services().names();
    let reads: Vec<&str> = shader
        .fields()
        .iter()
        .filter(|f| f.read)
        .map(|f| f.name.as_str())
        .collect();
    println!(
        "`{}` at -O2: {} ops; reads {reads:?}; services {names:?}",
        shader.material(),
        shader.program().program().code.len()
    );
    let start = std::time::Instant::now();
    let mut image = Vec::new();
    let mut shading = 0.0;
    for _ in 0..repeat {
        let (frame, seconds) = render_timed(&shader, width, height);
        (image, shading) = (frame, shading + seconds);
    }
    let seconds = start.elapsed().as_secs_f64();
    let ramp = b" .:-=+*#%@";
    for row in image.chunks(width * 3) {
        let line: String = row
            .chunks(3)
            .map(|rgb| {
                let v = (rgb[0] + rgb[1] + rgb[2]) / 3.0;
                ramp[((v.clamp(0.0, 1.0) * 9.0).round() as usize).min(9)] as char
            })
            .collect();
        println!("{line}");
    }
    let samples = (repeat * width * height) as f64;
    println!(
        "{:.1} ns per sample shading, {:.1} ns per sample in all ({width}x{height}, {repeat} frames)",
        shading * 1e9 / samples,
        seconds * 1e9 / samples
    );
}
