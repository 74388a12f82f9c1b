//! Parameter blocks through the embedding API: a generic program given a material's values
//! per packet gives the bits of the program specialized on them (at `-O0` to `-O2`); values stay for later runs
//! and through `clear`; bad names, types and specialized parameters are errors.

use poxel_embed::testing::TestHost;
use poxel_embed::{EmbedError, FieldType, Level, Request, Session, Shader, Value, Vm};

const SOURCE: &str = "\
material plastic = checker(6.0) >> shadowed(lambert() >> blinn_phong()) >> ambient();
material obj = mtl_material(ks: color(0.2)) >> mtl_illum();
";

fn session() -> Session {
    let mut s = Session::new();
    s.add_source("scene.pxl", SOURCE).unwrap();
    s
}

/// The input a renderer would give lane `lane` for component `c` of field `name`.
fn input(name: &str, lane: usize, c: usize) -> f32 {
    let t = lane as f32 / 16.0;
    match name {
        "N" | "Ng" => [0.3 * t - 0.15, 1.0, 0.1][c],
        "I" => [0.2, 0.9 - 0.3 * t, -0.1][c],
        "P" => [4.0 * t - 2.0, 0.25 * c as f32, 1.0 - t][c],
        "uv" => [t, 1.0 - 0.5 * t][c],
        "t" => 1.0 + t,
        "ray_pdf" => f32::INFINITY,
        _ => 0.1 + 0.05 * lane as f32 + 0.2 * c as f32,
    }
}

/// Shades 16 lanes of `shader` with the packet's parameters set to `values` (by
/// [`poxel_embed::ShaderPacket::set_param_value`]); gives every written field's values,
/// by field name.
fn shade(shader: &Shader, values: &[(&str, Value)]) -> Vec<(String, Vec<u32>)> {
    let mut packet = shader.packet(16).unwrap();
    for (name, value) in values {
        packet.set_param_value(name, value).unwrap();
    }
    fill(&mut packet);
    shader
        .run(&mut Vm::new(), &mut packet, &mut TestHost::two_lights())
        .unwrap();
    results(&packet)
}

fn fill(packet: &mut poxel_embed::ShaderPacket) {
    let fields = packet.shader().fields().to_vec();
    for f in fields.iter().filter(|f| f.read) {
        for lane in 0..16 {
            let v: Vec<f32> = (0..f.ty.components())
                .map(|c| input(&f.name, lane, c))
                .collect();
            packet.set(&f.name, lane, &v).unwrap();
        }
    }
}

fn results(packet: &poxel_embed::ShaderPacket) -> Vec<(String, Vec<u32>)> {
    let fields = packet.shader().fields().to_vec();
    fields
        .iter()
        .filter(|f| f.written)
        .map(|f| {
            let bits = (0..16)
                .flat_map(|lane| packet.get(&f.name, lane).unwrap())
                .map(f32::to_bits)
                .collect();
            (f.name.clone(), bits)
        })
        .collect()
}

/// The colour written, as bits.
fn colour(results: &[(String, Vec<u32>)]) -> &[u32] {
    &results.iter().find(|(n, _)| n == "C").expect("C written").1
}

/// Parameter sets for the two materials: each differs from the defaults and from the
/// others.
fn materials() -> Vec<(&'static str, Vec<(&'static str, Value)>)> {
    vec![
        ("plastic", vec![]),
        (
            "plastic",
            vec![
                ("a", Value::Vec3([0.9, 0.2, 0.1])),
                ("scale", Value::Float(2.5)),
            ],
        ),
        (
            "plastic",
            vec![
                ("b", Value::Vec3([0.0, 0.3, 0.7])),
                ("intensity", Value::Vec3([0.5, 0.5, 0.0])),
            ],
        ),
        ("obj", vec![("illum", Value::Int(1))]),
        (
            "obj",
            vec![
                ("illum", Value::Int(2)),
                ("specular", Value::Bool(true)),
                ("ns", Value::Float(80.0)),
            ],
        ),
        (
            "obj",
            vec![
                ("illum", Value::Int(0)),
                ("kd", Value::Vec3([0.1, 0.6, 0.2])),
            ],
        ),
    ]
}

#[test]
fn one_generic_program_gives_the_bits_of_each_specialized_one() {
    let mut s = session();
    for level in [Level::O0, Level::O1, Level::O2, Level::O3] {
        let plastic = s
            .compile("plastic", &Request::new(level).generic(true))
            .unwrap();
        let obj = s
            .compile("obj", &Request::new(level).generic(true))
            .unwrap();
        assert!(!plastic.is_specialized() && !obj.is_specialized());
        let mut distinct = Vec::new();
        for (material, values) in materials() {
            let generic = if material == "plastic" {
                &plastic
            } else {
                &obj
            };
            let mut request = Request::new(level);
            for (name, value) in &values {
                // Every value set here is a run-time parameter of the generic program.
                assert!(generic.param_slot(name).is_some(), "{material}.{name}");
                request.set_param(name, value.clone());
            }
            let specialized = s.compile(material, &request).unwrap();
            assert_eq!(specialized.is_specialized(), level >= Level::O2);
            let from_generic = shade(generic, &values);
            let from_specialized = shade(&specialized, &[]);
            // Every field the specialized program writes, the generic one writes the same:
            // the same bits up to -O2 (exact levels); at -O3, whose approximations may round
            // a run-time parameter's arithmetic otherwise than its folded constant, within
            // the error budget.
            for (name, bits) in &from_specialized {
                let other = from_generic.iter().find(|(n, _)| n == name).unwrap();
                let what = format!("{material} {values:?} at {level:?}: `{name}`");
                if level <= Level::O2 {
                    assert_eq!(&other.1, bits, "{what}");
                } else {
                    for (a, b) in other.1.iter().zip(bits) {
                        let (a, b) = (f32::from_bits(*a), f32::from_bits(*b));
                        let close = a == b || (a - b).abs() <= 1e-4 * b.abs().max(1.0);
                        assert!(close, "{what}: {a} {b}");
                    }
                }
            }
            distinct.push(colour(&from_generic).to_vec());
        }
        // The values matter: each material shades differently.
        for (i, a) in distinct.iter().enumerate() {
            for (j, b) in distinct.iter().enumerate().skip(i + 1) {
                assert_ne!(a, b, "materials {i} and {j} alike at {level:?}");
            }
        }
    }
}

#[test]
fn a_specialized_program_has_no_parameters_left_and_says_so() {
    let mut s = session();
    let shader = s.compile("plastic", &Request::new(Level::O2)).unwrap();
    assert!(shader.is_specialized());
    assert!(shader.param_slots().is_empty());
    let names: Vec<&str> = shader
        .material_params()
        .iter()
        .map(|(n, _)| n.as_str())
        .collect();
    for name in ["scale", "a", "b", "intensity"] {
        assert!(names.contains(&name), "{names:?}");
    }
    let mut packet = shader.packet(8).unwrap();
    let e = packet.set_param("scale", &[2.0]).unwrap_err();
    assert!(matches!(&e, EmbedError::Specialized { name, .. } if name == "scale"));
    let text = e.to_string();
    assert!(
        text.contains("compiled specialized") && text.contains("request a generic program"),
        "{text}"
    );
    assert!(matches!(
        packet.param("scale"),
        Err(EmbedError::Specialized { .. })
    ));
    // A name the material never had is another error, even here.
    let e = packet.set_param("nope", &[2.0]).unwrap_err();
    assert!(matches!(&e, EmbedError::NoParam { name, .. } if name == "nope"));
}

#[test]
fn generic_changes_nothing_at_o0_and_o1() {
    let mut s = session();
    for level in [Level::O0, Level::O1] {
        let a = s.compile("plastic", &Request::new(level)).unwrap();
        let b = s
            .compile("plastic", &Request::new(level).generic(true))
            .unwrap();
        assert!(!a.is_specialized() && !b.is_specialized());
        assert_eq!(a.program().program(), b.program().program());
        assert!(!a.param_slots().is_empty());
    }
    // At -O2 they differ: the generic program keeps its parameters.
    let a = s.compile("plastic", &Request::new(Level::O2)).unwrap();
    let b = s
        .compile("plastic", &Request::new(Level::O2).generic(true))
        .unwrap();
    assert_ne!(a.program().program(), b.program().program());
    assert!(!b.param_slots().is_empty());
}

#[test]
fn request_values_are_the_generic_programs_initial_values() {
    let mut s = session();
    let request = Request::new(Level::O2)
        .generic(true)
        .param("scale", Value::Float(3.0))
        .param("a", Value::Vec3([0.5, 0.25, 0.125]));
    let shader = s.compile("plastic", &request).unwrap();
    assert_eq!(shader.param_slot("scale").unwrap().value, vec![3.0]);
    assert_eq!(shader.param_slot("a").unwrap().ty, FieldType::Color);
    let packet = shader.packet(8).unwrap();
    assert_eq!(packet.param("a").unwrap(), vec![0.5, 0.25, 0.125]);
    assert_eq!(shader.param_block().values().len(), 1 + 3 + 3 + 3);
    // The same bits as a packet of the default program given those values.
    let default = s
        .compile("plastic", &Request::new(Level::O2).generic(true))
        .unwrap();
    let given = shade(
        &default,
        &[
            ("scale", Value::Float(3.0)),
            ("a", Value::Vec3([0.5, 0.25, 0.125])),
        ],
    );
    assert_eq!(colour(&shade(&shader, &[])), colour(&given));
}

#[test]
fn values_stay_for_later_runs_and_through_clear_until_reset() {
    let mut s = session();
    let shader = s
        .compile("plastic", &Request::new(Level::O2).generic(true))
        .unwrap();
    let red = [0.9, 0.1, 0.1];
    let own = shade(&shader, &[]);
    let with_red = shade(&shader, &[("a", Value::Vec3(red))]);
    assert_ne!(colour(&own), colour(&with_red));

    let mut packet = shader.packet(16).unwrap();
    packet.set_param("a", &red).unwrap();
    let mut vm = Vm::new();
    for _ in 0..2 {
        fill(&mut packet);
        shader
            .run(&mut vm, &mut packet, &mut TestHost::two_lights())
            .unwrap();
        assert_eq!(colour(&results(&packet)), colour(&with_red));
        packet.clear();
        assert_eq!(packet.param("a").unwrap(), red.to_vec());
    }
    // Another packet of the same shader keeps the shader's values.
    assert_eq!(
        shader.packet(16).unwrap().param("a").unwrap(),
        shader.param_slot("a").unwrap().value
    );
    packet.reset_params();
    assert_eq!(
        packet.param("a").unwrap(),
        shader.param_slot("a").unwrap().value
    );
    fill(&mut packet);
    shader
        .run(&mut vm, &mut packet, &mut TestHost::two_lights())
        .unwrap();
    assert_eq!(colour(&results(&packet)), colour(&own));
    // A clone carries its values with it.
    packet.set_param("a", &red).unwrap();
    let copy = packet.clone();
    assert_eq!(copy.param("a").unwrap(), red.to_vec());
}

#[test]
fn bad_parameter_values_are_errors_and_change_nothing() {
    let mut s = session();
    let shader = s
        .compile("obj", &Request::new(Level::O0).generic(true))
        .unwrap();
    let mut packet = shader.packet(8).unwrap();
    let before = packet.param("kd").unwrap();
    let cases: Vec<(&str, Vec<f32>, &str)> = vec![
        ("kd", vec![1.0, 2.0], "is a color (3 components); 2 given"),
        ("illum", vec![1.5], "is an int; 1.5 is not an integer"),
        ("illum", vec![3.0e7], "not an integer of at most 2^24"),
        ("illum", vec![f32::NAN], "not an integer"),
    ];
    for (name, value, needle) in cases {
        let e = packet.set_param(name, &value).unwrap_err();
        assert!(
            matches!(&e, EmbedError::ParamValue { name: n, .. } if n == name),
            "{e:?}"
        );
        assert!(e.to_string().contains(needle), "{e}");
    }
    let e = packet.set_param("kdd", &[1.0, 1.0, 1.0]).unwrap_err();
    let EmbedError::NoParam { known, .. } = &e else {
        panic!("{e:?}")
    };
    assert!(known.contains("kd") && known.contains("illum"), "{known}");
    let e = packet
        .set_param_value("kd", &Value::Float(1.0))
        .unwrap_err();
    assert!(
        e.to_string().contains("is a color; Float(1.0) given"),
        "{e}"
    );
    let e = packet
        .set_param_value("illum", &Value::Float(1.0))
        .unwrap_err();
    assert!(matches!(e, EmbedError::ParamValue { .. }), "{e:?}");
    assert_eq!(packet.param("kd").unwrap(), before);
    // Booleans: any non-zero is true, read back as 1.
    packet.set_param("specular", &[-3.0]).unwrap();
    assert_eq!(packet.param("specular").unwrap(), vec![1.0]);
    packet.set_param_value("illum", &Value::Int(3)).unwrap();
    assert_eq!(packet.param("illum").unwrap(), vec![3.0]);
}

#[test]
fn a_parameter_a_generic_program_does_not_read_is_checked_and_ignored() {
    let mut s = Session::new();
    // mtl_material sets `kd` after checker did: the checker's parameters are dead code.
    s.add_source(
        "dead.pxl",
        "material m = checker(4.0) >> mtl_material() >> constant();",
    )
    .unwrap();
    let shader = s
        .compile("m", &Request::new(Level::O2).generic(true))
        .unwrap();
    assert!(shader.material_params().iter().any(|(n, _)| n == "scale"));
    assert!(shader.param_slot("scale").is_none(), "compact dropped it");
    let own = shade(&shader, &[]);
    let mut packet = shader.packet(16).unwrap();
    packet.set_param("scale", &[2.0]).unwrap();
    assert!(matches!(
        packet.set_param("scale", &[2.0, 1.0]),
        Err(EmbedError::ParamValue { .. })
    ));
    assert!(matches!(
        packet.param("scale"),
        Err(EmbedError::NoParam { .. })
    ));
    fill(&mut packet);
    shader
        .run(&mut Vm::new(), &mut packet, &mut TestHost::two_lights())
        .unwrap();
    assert_eq!(results(&packet), own);
}

#[test]
fn generic_requests_of_one_graph_share_one_compiled_program() {
    let mut s = session();
    let generic = |scale: f32| {
        Request::new(Level::O2)
            .generic(true)
            .param("scale", Value::Float(scale))
    };
    let a = s.compile("plastic", &generic(2.0)).unwrap();
    let b = s.compile("plastic", &generic(5.0)).unwrap();
    // The same code and layout, each with its own values, each its own shader.
    assert_eq!(a.program().program().code, b.program().program().code);
    assert_eq!(a.param_slot("scale").unwrap().value, vec![2.0]);
    assert_eq!(b.param_slot("scale").unwrap().value, vec![5.0]);
    assert!(
        a.packet(8).unwrap().param("scale").unwrap()
            != b.packet(8).unwrap().param("scale").unwrap()
    );
    // Each equals its own fresh compile, bit for bit.
    let fresh = session().compile("plastic", &generic(5.0)).unwrap();
    assert_eq!(colour(&shade(&b, &[])), colour(&shade(&fresh, &[])));
    assert_eq!(b.program().program(), fresh.program().program());
    // A value of the wrong type is still refused (lowering checks it).
    let bad = Request::new(Level::O2)
        .generic(true)
        .param("scale", Value::Vec3([1.0; 3]));
    assert!(matches!(
        s.compile("plastic", &bad),
        Err(EmbedError::Compile(_))
    ));
    // The same request again is the same shader.
    let again = s.compile("plastic", &generic(5.0)).unwrap();
    assert_eq!(again.program().program(), b.program().program());
}
