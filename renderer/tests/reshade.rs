//! Re-shading (`--vary`): every frame equals, bit for bit, a full render with that parameter
//! override; parameters that cannot be split give a clear error; scenes with secondary rays
//! fall back to full renders.

mod common;

use common::*;
use poxel_compiler::Value;
use poxel_optimizer::Level;
use poxel_renderer::film::Film;
use poxel_renderer::prepare::CompileOptions;
use poxel_renderer::reshade::{
    parse_values, render_varying, render_varying_into, Frame, FrameKind, FrameSink,
    FullRenderReason, Method, Varied,
};
use poxel_renderer::{Scene, SceneError};

/// A full render of `scene` with `material.param = value`, compiled at `level`.
fn full(scene: &Scene, material: &str, param: &str, value: &Value, level: Level) -> Film {
    let mi = scene
        .materials
        .iter()
        .position(|m| m.name == material)
        .expect("material exists");
    let mut s = scene.clone();
    s.materials[mi].set_override(param, value.clone());
    let r = prepare(s, level);
    r.render(&small((48, 32), 2)).unwrap().0
}

fn vary(scene: &Scene, material: &str, param: &str, values: &str, level: Level) -> Varied {
    let values = parse_values(values).unwrap();
    render_varying(
        scene.clone(),
        &CompileOptions::level(level),
        material,
        param,
        &values,
        &small((48, 32), 2),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn assert_frames_equal_full_renders(
    scene: &Scene,
    material: &str,
    param: &str,
    varied: &Varied,
    level: Level,
) {
    assert!(varied.frames.len() >= 2);
    let mut distinct = 0;
    for (k, frame) in varied.frames.iter().enumerate() {
        let reference = full(scene, material, param, &frame.value, level);
        assert_eq!(frame.film.width, reference.width);
        for (i, (a, b)) in frame.film.pixels.iter().zip(&reference.pixels).enumerate() {
            let bits = |p: &[f32; 3]| p.map(f32::to_bits);
            assert_eq!(
                bits(a),
                bits(b),
                "frame {k} ({:?}), pixel {i}: re-shaded {a:?}, full render {b:?}",
                frame.value
            );
        }
        if k > 0 && frame.film.pixels != varied.frames[0].film.pixels {
            distinct += 1;
        }
    }
    // The parameter has a visible effect, so the comparison is not trivially true.
    assert!(distinct > 0, "every frame is the same image");
}

/// The measured Cornell box lit directly plus an ambient term (`white.intensity`).
const CORNELL_AMBIENT: &str = r#"
[camera]
position = [278.0, 273.0, -800.0]
look_at = [278.0, 273.0, 0.0]
fov = 39.31

[materials.white]
shader = "shadowed(lambert()) >> ambient(color(0.02))"
kd = [0.725, 0.71, 0.68]
[materials.red]
shader = "shadowed(lambert())"
kd = [0.63, 0.065, 0.05]
[materials.green]
shader = "shadowed(lambert())"
kd = [0.14, 0.45, 0.091]
[materials.light]
shader = "emission()"
emission = [17.0, 12.0, 4.0]

[[objects]]
type = "obj"
file = "cornell_original_mm/cornell_box.obj"
materials = { white = "white", red = "red", green = "green", light = "light", blue = "white" }
"#;

#[test]
fn cornell_ambient_intensity_frames_equal_full_renders() {
    let path = common::examples_dir().join("cornell_ambient.toml");
    let s = common::load(CORNELL_AMBIENT, path.to_str().unwrap());
    // A plain number for a colour parameter means a grey.
    let v = vary(&s, "white", "intensity", "0,0.02,0.3", Level::O2);
    assert!(
        matches!(v.method, Method::Reshaded { samples, .. } if samples > 0),
        "{:?}",
        v.method
    );
    assert_eq!(v.frames[2].value, Value::Vec3([0.3; 3]));
    assert_frames_equal_full_renders(&s, "white", "intensity", &v, Level::O2);
}

#[test]
fn phong_exponent_and_marble_vein_frames_equal_full_renders() {
    let s = example("reshade.toml");
    let v = vary(&s, "glossy", "ns", "5,20.0,320", Level::O2);
    // The glossy material writes `opacity` (MTL `d` = 1): opaque, so every frame re-shades.
    let Method::Reshaded { full_frames, .. } = &v.method else {
        panic!("{:?}", v.method)
    };
    assert!(full_frames.is_empty(), "{full_frames:?}");
    assert_frames_equal_full_renders(&s, "glossy", "ns", &v, Level::O2);
    let v = vary(&s, "marble", "vein", "0.05:0.05:0.3,0.4:0.1:0.1", Level::O2);
    assert!(
        matches!(v.method, Method::Reshaded { .. }),
        "{:?}",
        v.method
    );
    assert_frames_equal_full_renders(&s, "marble", "vein", &v, Level::O2);
}

#[test]
fn frames_at_o0_equal_full_renders_at_o0() {
    // The split is optimized at -O2 at least; -O2 is exact, so -O0 references agree.
    let s = example("reshade.toml");
    let v = vary(&s, "glossy", "ns", "8,60", Level::O0);
    assert_frames_equal_full_renders(&s, "glossy", "ns", &v, Level::O0);
}

#[test]
fn a_parameter_that_selects_code_is_a_run_time_choice() {
    // `illum` picks the illumination model; it is a run-time parameter like any number, so
    // it splits: the choice lands in the per-frame part. That part holds each model's light
    // loop with its shadow rays, so the re-shader renders each frame in full instead, and
    // each frame equals a full render.
    let s = example("reshade.toml");
    let v = vary(&s, "glossy", "illum", "1,2", Level::O2);
    assert!(
        matches!(
            v.method,
            Method::FullRenders {
                reason: poxel_renderer::reshade::FullRenderReason::VariantCallsServices
            }
        ),
        "{:?}",
        v.method
    );
    assert_frames_equal_full_renders(&s, "glossy", "illum", &v, Level::O2);
}

#[test]
fn bad_requests_give_clear_errors() {
    let s = example("reshade.toml");
    let opts = CompileOptions::level(Level::O2);
    let run = |m: &str, p: &str, v: &str| {
        render_varying(
            s.clone(),
            &opts,
            m,
            p,
            &parse_values(v).unwrap(),
            &small((8, 8), 1),
        )
        .err()
        .expect("an error")
        .to_string()
    };
    let e = run("nosuch", "ns", "1,2");
    assert!(
        e.contains("no material `nosuch`") && e.contains("glossy"),
        "{e}"
    );
    let e = run("glossy", "shininess", "1,2");
    assert!(e.contains("cannot vary `shininess`"), "{e}");
    let e = run("glossy", "ns", "3,3");
    assert!(e.contains("at least two distinct values"), "{e}");
    assert!(parse_values("1,x").is_err());
    assert!(parse_values("1:2").is_err());
    assert_eq!(
        parse_values("2, 0.5,1:2:3").unwrap(),
        vec![
            Value::Int(2),
            Value::Float(0.5),
            Value::Vec3([1.0, 2.0, 3.0])
        ]
    );
}

#[test]
fn scenes_with_secondary_rays_fall_back_to_full_renders() {
    // spheres.toml has a mirror and a glass sphere: the varied wall is also seen in them.
    let s = example("spheres.toml");
    let name = s
        .materials
        .iter()
        .find(|m| m.name.ends_with("leftWall"))
        .expect("the left wall")
        .name
        .clone();
    let v = vary(&s, &name, "kd", "0.1:0.1:0.8,0.8:0.1:0.1", Level::O2);
    match &v.method {
        Method::FullRenders {
            reason: FullRenderReason::Traces(m),
        } => assert!(m.ends_with("Sphere"), "{m}"),
        m => panic!("{m:?}"),
    }
    assert_frames_equal_full_renders(&s, &name, "kd", &v, Level::O2);
}

#[test]
fn transparency_seen_by_camera_rays_falls_back_to_full_renders() {
    // invisible.toml: camera rays pass through an invisible and a half-transparent sphere.
    let s = example("invisible.toml");
    let v = vary(&s, "ground", "scale", "2.0,8.0", Level::O2);
    match &v.method {
        Method::FullRenders {
            reason: FullRenderReason::Transparency,
        } => {}
        m => panic!("{m:?}"),
    }
    assert_frames_equal_full_renders(&s, "ground", "scale", &v, Level::O2);
}

#[test]
fn a_value_that_makes_the_material_transparent_is_rendered_in_full() {
    // MTL `d` is the opacity: at 1 the frame re-shades, at 0.5 the ordinary path must trace
    // behind the sphere, so that frame is a full render.
    let s = example("reshade.toml");
    let v = vary(&s, "glossy", "d", "1.0,0.5", Level::O2);
    match &v.method {
        Method::Reshaded { full_frames, .. } => assert_eq!(full_frames, &[1]),
        m => panic!("{m:?}"),
    }
    assert_frames_equal_full_renders(&s, "glossy", "d", &v, Level::O2);
}

/// What a [`FrameSink`] was told, in order.
#[derive(Debug, PartialEq)]
enum Event {
    Inputs,
    Warnings(Vec<String>),
    Method,
    Frame(usize, FrameKind),
}

struct Recorder {
    events: Vec<Event>,
    inputs: Vec<std::path::PathBuf>,
    /// The frame whose delivery fails.
    fail_at: Option<usize>,
}

impl FrameSink for Recorder {
    fn inputs(&mut self, inputs: &[std::path::PathBuf]) -> Result<(), SceneError> {
        self.events.push(Event::Inputs);
        self.inputs = inputs.to_vec();
        Ok(())
    }
    fn warnings(&mut self, warnings: &[String]) {
        self.events.push(Event::Warnings(warnings.to_vec()));
    }
    fn method(&mut self, _: &Method) {
        self.events.push(Event::Method);
    }
    fn frame(&mut self, k: usize, frame: Frame) -> Result<(), SceneError> {
        self.events.push(Event::Frame(k, frame.kind));
        if self.fail_at == Some(k) {
            return Err(SceneError::invalid("out.png", "frame", "disk full"));
        }
        Ok(())
    }
}

#[test]
fn frames_are_delivered_one_by_one_after_the_inputs_are_known() {
    let s = example("reshade.toml");
    let values = parse_values("5,20,80").unwrap();
    let vary = |fail_at| {
        let mut sink = Recorder {
            events: Vec::new(),
            inputs: Vec::new(),
            fail_at,
        };
        let r = render_varying_into(
            s.clone(),
            &CompileOptions::level(Level::O2),
            "glossy",
            "ns",
            &values,
            &small((16, 12), 1),
            &mut sink,
        );
        (r, sink)
    };
    let (r, sink) = vary(None);
    r.unwrap();
    assert_eq!(
        sink.events,
        [
            Event::Inputs,
            Event::Method,
            Event::Frame(0, FrameKind::Reshaded),
            Event::Frame(1, FrameKind::Reshaded),
            Event::Frame(2, FrameKind::Reshaded),
        ]
    );
    assert!(sink.inputs.contains(&s.path));
    // A failed delivery stops the frames after it; those before it were delivered.
    let (r, sink) = vary(Some(1));
    assert!(r.unwrap_err().to_string().contains("disk full"));
    assert_eq!(
        sink.events.last(),
        Some(&Event::Frame(1, FrameKind::Reshaded))
    );
    assert_eq!(sink.events.len(), 4);
}

#[test]
fn frames_count_their_non_finite_samples_as_a_full_render_does() {
    // `root(x)` is √x: NaN for x < 0. The varied material's count is the frame's own; the
    // other material's NaN samples (fixed at -1) are in every frame.
    let dir = scratch();
    std::fs::write(
        dir.path().join("root.pxl"),
        "shader root(x: float = 1.0) {\n    C += color(sqrt(x));\n}\n",
    )
    .unwrap();
    let text = r#"
shaders = ["root.pxl"]
[camera]
position = [0.0, 0.0, -3.0]
look_at = [0.0, 0.0, 0.0]
fov = 60.0
[materials.v]
shader = "root()"
[materials.fixed]
shader = "root(-1.0)"
[[objects]]
type = "quad"
corner = [-2.0, -2.0, 0.0]
edge_u = [2.0, 0.0, 0.0]
edge_v = [0.0, 4.0, 0.0]
material = "v"
[[objects]]
type = "quad"
corner = [0.0, -2.0, 0.0]
edge_u = [2.0, 0.0, 0.0]
edge_v = [0.0, 4.0, 0.0]
material = "fixed"
"#;
    // Re-shaded, and (with a mirror in the scene) rendered in full.
    let mirrored = format!(
        "{text}[materials.m]\nshader = \"mirror()\"\n[[objects]]\ntype = \"quad\"\n\
         corner = [-2.0, -2.0, 1.0]\nedge_u = [4.0, 0.0, 0.0]\nedge_v = [0.0, 0.5, 0.0]\n\
         material = \"m\"\n"
    );
    for (name, text, reshaded) in [
        ("root.toml", text, true),
        ("mirror.toml", &*mirrored, false),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let s = poxel_renderer::scene::load(&path).unwrap();
        let v = vary(&s, "v", "x", "-1,4", Level::O2);
        assert_eq!(
            matches!(v.method, Method::Reshaded { .. }),
            reshaded,
            "{:?}",
            v.method
        );
        for frame in &v.frames {
            let reference = {
                let mut scene = s.clone();
                let v = scene.materials.iter().position(|m| m.name == "v").unwrap();
                scene.materials[v].set_override("x", frame.value.clone());
                let r = prepare(scene, Level::O2);
                r.render(&small((48, 32), 2)).unwrap().1.nonfinite_materials
            };
            assert_eq!(frame.nonfinite, reference, "{:?}", frame.value);
        }
        assert!(v.frames[0].nonfinite["v"] > 0 && v.frames[0].nonfinite["fixed"] > 0);
        assert!(!v.frames[1].nonfinite.contains_key("v"));
        assert_eq!(
            v.frames[1].nonfinite["fixed"],
            v.frames[0].nonfinite["fixed"]
        );
    }
}

#[test]
fn values_beyond_what_a_scene_takes_are_refused() {
    for bad in ["1e30", "3e38", "0:0:1e8", "-1.5e7", "nan", "inf"] {
        let e = parse_values(bad).unwrap_err();
        assert!(e.contains(bad) || bad == "0:0:1e8", "{bad}: {e}");
    }
    assert_eq!(parse_values("1e7").unwrap(), vec![Value::Float(1e7)]);
}
