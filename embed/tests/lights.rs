//! Light loops and the light-loop bound: a host (or facts) with more lights than the
//! program's loops visit is an error, never a loop silently cut short.

use poxel_embed::testing::{TestHost, TestLight};
use poxel_embed::{
    EmbedError, Facts, Host, Level, Request, Session, Shader, Vm, DEFAULT_LIGHT_LOOP_BOUND,
    MAX_LIGHT_LOOP_BOUND,
};

fn session() -> Session {
    let mut s = Session::new();
    s.add_source(
        "lights.pxl",
        "material lit = shadowed(lambert());\nmaterial flat = constant();\n",
    )
    .unwrap();
    s
}

/// `n` equal lights straight above the origin.
fn lights(n: usize) -> TestHost {
    TestHost {
        lights: vec![
            TestLight {
                position: [0.0, 2.0, 0.0],
                intensity: [1.0; 3],
            };
            n
        ],
        ..TestHost::default()
    }
}

/// Shades 8 lanes facing up, white (where the program has those fields); the red channel of lane 0 (or the run's error).
fn shade(shader: &Shader, host: &mut dyn Host) -> Result<f32, EmbedError> {
    let mut packet = shader.packet(8)?;
    for lane in 0..8 {
        for (field, value) in [("N", [0.0, 1.0, 0.0]), ("kd", [1.0; 3])] {
            if shader.field(field).is_some() {
                packet.set(field, lane, &value)?;
            }
        }
    }
    shader.run(&mut Vm::new(), &mut packet, host)?;
    Ok(packet.get("C", 0)?[0])
}

/// `got` is `want` up to the rounding of a sum of some hundred terms.
fn close(got: f32, want: f32) {
    assert!((got - want).abs() <= want.abs() * 1e-5, "{got} != {want}");
}

#[test]
fn the_default_bound_is_64_and_a_host_with_more_lights_is_refused_before_the_run() {
    assert_eq!(DEFAULT_LIGHT_LOOP_BOUND, 64);
    let mut s = session();
    let lit = s.compile("lit", &Request::new(Level::O2)).unwrap();
    assert_eq!(lit.light_loop_bound(), Some(64));
    let one = shade(&lit, &mut lights(1)).unwrap();
    assert!(one > 0.0);
    close(shade(&lit, &mut lights(64)).unwrap(), 64.0 * one);
    for n in [65, 128, 200] {
        let e = shade(&lit, &mut lights(n)).unwrap_err();
        assert_eq!(
            e,
            EmbedError::TooManyLights {
                material: "lit".into(),
                count: n as u32,
                bound: 64,
                from_facts: false,
            }
        );
        assert!(e.to_string().contains("at most 64"), "{e}");
    }
    // The packet is as it was: nothing ran.
    let mut packet = lit.packet(8).unwrap();
    let before = packet.get("C", 0).unwrap();
    assert!(lit
        .run(&mut Vm::new(), &mut packet, &mut lights(128))
        .is_err());
    assert_eq!(packet.get("C", 0).unwrap(), before);
}

#[test]
fn a_bound_that_covers_the_lights_visits_them_all() {
    let mut s = session();
    s.set_light_loop_bound(200).unwrap();
    let lit = s.compile("lit", &Request::new(Level::O2)).unwrap();
    assert_eq!(lit.light_loop_bound(), Some(200));
    let one = shade(&lit, &mut lights(1)).unwrap();
    close(shade(&lit, &mut lights(128)).unwrap(), 128.0 * one);
    close(shade(&lit, &mut lights(200)).unwrap(), 200.0 * one);
}

#[test]
fn a_program_without_a_light_loop_takes_any_count() {
    let mut s = session();
    let flat = s.compile("flat", &Request::new(Level::O2)).unwrap();
    assert_eq!(flat.light_loop_bound(), None);
    assert_eq!(shade(&flat, &mut lights(1000)).unwrap(), 1.0);
}

/// A host whose light count is within the bound when asked first, above it later.
struct Growing {
    inner: TestHost,
    asked: u32,
}

impl Host for Growing {
    fn light_count(&mut self) -> u32 {
        self.asked += 1;
        if self.asked == 1 {
            2
        } else {
            100
        }
    }
}

#[test]
fn a_host_whose_count_grows_during_the_run_is_reported_after_it() {
    let mut s = session();
    let lit = s.compile("lit", &Request::new(Level::O0)).unwrap();
    let mut host = Growing {
        inner: lights(2),
        asked: 0,
    };
    let e = shade(&lit, &mut host).unwrap_err();
    assert!(
        matches!(
            e,
            EmbedError::TooManyLights {
                count: 100,
                bound: 64,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(host.asked >= 2 && host.inner.lights.len() == 2);
}

#[test]
fn facts_with_more_lights_than_the_bound_do_not_compile() {
    let mut s = session();
    let facts = Facts {
        light_count: Some(100),
        ..Facts::default()
    };
    let request = Request {
        facts: facts.clone(),
        ..Request::new(Level::O2)
    };
    let e = s.compile("lit", &request).unwrap_err();
    assert!(
        matches!(
            e,
            EmbedError::TooManyLights {
                count: 100,
                bound: 64,
                from_facts: true,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string().starts_with("the facts give 100 lights"),
        "{e}"
    );
    // A material without a light loop does not care.
    assert!(s.compile("flat", &request).is_ok());
    // Nor does a bound that covers them.
    s.set_light_loop_bound(100).unwrap();
    let lit = s.compile("lit", &request).unwrap();
    let one = {
        let mut s = session();
        shade(
            &s.compile("lit", &Request::new(Level::O2)).unwrap(),
            &mut lights(1),
        )
        .unwrap()
    };
    close(shade(&lit, &mut lights(100)).unwrap(), 100.0 * one);
}

#[test]
fn the_bound_is_at_most_what_the_vm_takes_and_the_largest_compiles() {
    assert_eq!(MAX_LIGHT_LOOP_BOUND, 65536);
    let mut s = session();
    for lights in [65537, 2_097_151, 4_194_304, u32::MAX] {
        let e = s.set_light_loop_bound(lights).unwrap_err();
        assert_eq!(e, EmbedError::LightLoopBound { lights });
        assert!(e.to_string().contains("above 65536"), "{e}");
    }
    // Refused bounds leave the session as it was.
    let lit = s.compile("lit", &Request::new(Level::O2)).unwrap();
    assert_eq!(lit.light_loop_bound(), Some(DEFAULT_LIGHT_LOOP_BOUND));
    s.set_light_loop_bound(MAX_LIGHT_LOOP_BOUND).unwrap();
    let lit = s.compile("lit", &Request::new(Level::O2)).unwrap();
    assert_eq!(lit.light_loop_bound(), Some(65536));
}

/// 1200 statements run up to 65537 × 61 times: a worst case the VM refuses to run.
fn too_costly() -> String {
    let mut text = String::from("shader heavy() {\n");
    for i in 0..1200 {
        text.push_str(&format!("    C += C * {i}.5;\n"));
    }
    text + "}\nmaterial costly = each_light(while C.x < 1e30 max 60 do heavy());\n"
}

#[test]
fn a_program_the_verifier_refuses_is_a_verify_error_with_the_reason() {
    let mut s = Session::new();
    s.add_source("costly.pxl", &too_costly()).unwrap();
    s.set_light_loop_bound(MAX_LIGHT_LOOP_BOUND).unwrap();
    let e = s.compile("costly", &Request::new(Level::O0)).unwrap_err();
    assert!(matches!(e, EmbedError::Verify(_)), "{e:?}");
    assert!(e.to_string().contains("does not verify"), "{e}");
}
