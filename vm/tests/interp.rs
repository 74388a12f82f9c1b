//! The interpreter against references: every arithmetic, vector, comparison and mask op over
//! random and extreme inputs; masks through nested `if` and bounded loops; packet widths and
//! instruction sets giving identical bits.

use poxel_vm::asm::Assembler;
use poxel_vm::testing::Lambert;
use poxel_vm::{verify, FieldType, Isa, Op, Packet, Reg, RegType, Shape, TestHost, TestLight, Vm};

/// Extreme values every op is run on, plus a deterministic random stream.
fn inputs(n: usize, seed: u64) -> Vec<f32> {
    let extremes = [
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.5,
        f32::MIN_POSITIVE,
        -f32::MIN_POSITIVE,
        1e-40,
        -1e-40,
        1e-45,
        1e38,
        -1e38,
        f32::MAX,
        f32::MIN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        1e-38,
        3.0,
        -7.25,
    ];
    let mut v: Vec<f32> = extremes.to_vec();
    let mut s = seed;
    while v.len() < n {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let bits = (s >> 32) as u32;
        // Half random bit patterns (every magnitude), half moderate values.
        let x = if s & 1 == 0 {
            f32::from_bits(bits)
        } else {
            (bits as f32 / u32::MAX as f32 - 0.5) * 200.0
        };
        v.push(x);
    }
    v
}

/// Builds the op under test: gets the assembler and the three input registers, returns the
/// first output register and the number of outputs.
type Builder<'a> = dyn Fn(&mut Assembler, Reg, Reg, Reg) -> (Reg, usize) + 'a;

/// Runs a program with float inputs `a`, `b`, `c` (one register each) and float output
/// registers `out` (count `n_out`), lane by lane over `xs`, at `width`, with `isa`.
fn run_scalar_op(build: &Builder, xs: &[[f32; 3]], width: usize, isa: Isa) -> Vec<Vec<f32>> {
    let mut a = Assembler::new();
    let ra = a.field("a", FieldType::Float);
    let rb = a.field("b", FieldType::Float);
    let rc = a.field("c", FieldType::Float);
    let (out, n_out) = build(&mut a, ra, rb, rc);
    let p = verify(a.finish()).expect("verifies");
    let mut packet = Packet::new(&p, width).unwrap();
    let mut vm = Vm::with_isa(isa);
    let mut results = Vec::new();
    for chunk in xs.chunks(width) {
        packet.set_len(chunk.len()).unwrap();
        for (lane, x) in chunk.iter().enumerate() {
            packet.lanes_mut(ra)[lane] = x[0];
            packet.lanes_mut(rb)[lane] = x[1];
            packet.lanes_mut(rc)[lane] = x[2];
        }
        vm.run(&p, &mut packet, &mut TestHost::default());
        for lane in 0..chunk.len() {
            results.push(
                (0..n_out)
                    .map(|k| packet.lanes(Reg(out.0 + k as u16))[lane])
                    .collect(),
            );
        }
    }
    results
}

fn triples(seed: u64) -> Vec<[f32; 3]> {
    let a = inputs(600, seed);
    let b = inputs(600, seed ^ 0x9e37);
    let c = inputs(600, seed ^ 0x51ed);
    let mut v = Vec::new();
    for i in 0..a.len() {
        v.push([a[i], b[(i * 7) % b.len()], c[(i * 13) % c.len()]]);
    }
    // Every pair of extremes too.
    for x in inputs(20, 1) {
        for y in inputs(20, 1) {
            v.push([x, y, 0.5]);
        }
    }
    v
}

/// Same bits, treating every NaN as equal.
fn same(x: f32, y: f32) -> bool {
    x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan())
}

#[track_caller]
fn check_binary(name: &str, op: fn(Shape, Reg, Reg, Reg) -> Op, reference: fn(f32, f32) -> f32) {
    let xs = triples(name.len() as u64);
    let got = run_scalar_op(
        &|a, x, y, _| {
            let d = a.temp();
            a.push(op(Shape::SCALAR, d, x, y));
            (d, 1)
        },
        &xs,
        64,
        Isa::Auto,
    );
    for (x, g) in xs.iter().zip(&got) {
        let want = reference(x[0], x[1]);
        assert!(
            same(g[0], want),
            "{name}({:e}, {:e}) = {:e}, want {:e}",
            x[0],
            x[1],
            g[0],
            want
        );
    }
}

#[test]
fn arithmetic_is_correctly_rounded() {
    // f32 results of +, -, *, / computed in f64 and rounded once are the correctly rounded
    // results (double rounding is innocuous for these with 53 ≥ 2·24 + 2 bits).
    check_binary(
        "add",
        |s, d, a, b| Op::Add { s, d, a, b },
        |a, b| (a as f64 + b as f64) as f32,
    );
    check_binary(
        "sub",
        |s, d, a, b| Op::Sub { s, d, a, b },
        |a, b| (a as f64 - b as f64) as f32,
    );
    check_binary(
        "mul",
        |s, d, a, b| Op::Mul { s, d, a, b },
        |a, b| (a as f64 * b as f64) as f32,
    );
    check_binary(
        "div",
        |s, d, a, b| Op::Div { s, d, a, b },
        |a, b| (a as f64 / b as f64) as f32,
    );
}

#[test]
fn min_max_step_follow_their_documented_nan_rules() {
    let min = |a: f32, b: f32| {
        if a.is_nan() {
            b
        } else if b.is_nan() || a < b {
            a
        } else {
            b
        }
    };
    let max = |a: f32, b: f32| {
        if a.is_nan() {
            b
        } else if b.is_nan() || a > b {
            a
        } else {
            b
        }
    };
    // The two zeros compare equal, so either may come back: compare numerically there.
    let xs = triples(3);
    let got = run_scalar_op(
        &|a, x, y, _| {
            let d = a.regs(3, RegType::Float);
            a.push(Op::Min {
                s: Shape::SCALAR,
                d,
                a: x,
                b: y,
            });
            a.push(Op::Max {
                s: Shape::SCALAR,
                d: Reg(d.0 + 1),
                a: x,
                b: y,
            });
            a.push(Op::Step {
                s: Shape::SCALAR,
                d: Reg(d.0 + 2),
                edge: x,
                x: y,
            });
            (d, 3)
        },
        &xs,
        32,
        Isa::Auto,
    );
    for (x, g) in xs.iter().zip(&got) {
        let (m, mx) = (min(x[0], x[1]), max(x[0], x[1]));
        assert!(
            same(g[0], m) || (g[0] == 0.0 && m == 0.0),
            "min{x:?} = {}",
            g[0]
        );
        assert!(
            same(g[1], mx) || (g[1] == 0.0 && mx == 0.0),
            "max{x:?} = {}",
            g[1]
        );
        let step = if x[1] < x[0] { 0.0 } else { 1.0 };
        assert_eq!(g[2], step, "step{x:?}");
    }
}

#[test]
fn ternary_ops_match_their_definitions() {
    let xs = triples(5);
    let got = run_scalar_op(
        &|a, x, y, z| {
            let d = a.regs(4, RegType::Float);
            a.push(Op::Mad {
                s: Shape::SCALAR,
                d,
                a: x,
                b: y,
                c: z,
            });
            a.push(Op::Mix {
                s: Shape::SCALAR,
                d: Reg(d.0 + 1),
                a: x,
                b: y,
                t: z,
            });
            a.push(Op::Clamp {
                s: Shape::SCALAR,
                d: Reg(d.0 + 2),
                x,
                lo: y,
                hi: z,
            });
            a.push(Op::Fma {
                s: Shape::SCALAR,
                d: Reg(d.0 + 3),
                a: x,
                b: y,
                c: z,
            });
            (d, 4)
        },
        &xs,
        16,
        Isa::Auto,
    );
    for (x, g) in xs.iter().zip(&got) {
        let [a, b, c] = *x;
        assert!(same(g[0], a * b + c), "mad{x:?}");
        assert!(same(g[1], a * (1.0 - c) + b * c), "mix{x:?}");
        assert!(same(g[2], a.max(b).min(c)), "clamp{x:?}");
        assert!(same(g[3], a.mul_add(b, c)), "fma{x:?}");
    }
}

#[test]
fn unary_ops_match_their_definitions() {
    let xs = triples(11);
    let got = run_scalar_op(
        &|a, x, _, _| {
            let d = a.regs(5, RegType::Float);
            a.push(Op::Neg {
                s: Shape::SCALAR,
                d,
                a: x,
            });
            a.push(Op::Abs {
                s: Shape::SCALAR,
                d: Reg(d.0 + 1),
                a: x,
            });
            a.push(Op::Sign {
                s: Shape::SCALAR,
                d: Reg(d.0 + 2),
                a: x,
            });
            a.push(Op::Sqrt {
                s: Shape::SCALAR,
                d: Reg(d.0 + 3),
                a: x,
            });
            a.push(Op::Floor {
                s: Shape::SCALAR,
                d: Reg(d.0 + 4),
                a: x,
            });
            (d, 5)
        },
        &xs,
        64,
        Isa::Auto,
    );
    for (x, g) in xs.iter().zip(&got) {
        let a = x[0];
        assert_eq!(g[0].to_bits(), (-a).to_bits(), "neg {a}");
        assert_eq!(g[1].to_bits(), a.abs().to_bits(), "abs {a}");
        let sign = if a > 0.0 {
            1.0
        } else if a < 0.0 {
            -1.0
        } else {
            a
        };
        assert!(same(g[2], sign), "sign {a}");
        assert!(same(g[3], (a as f64).sqrt() as f32), "sqrt {a}");
        assert!(same(g[4], a.floor()), "floor {a}");
    }
}

#[test]
fn comparisons_and_masks_follow_ieee() {
    let xs = triples(17);
    let got = run_scalar_op(
        &|a, x, y, _| {
            let m = a.regs(8, RegType::Mask);
            let f = a.regs(8, RegType::Float);
            a.push(Op::Lt { d: m, a: x, b: y });
            a.push(Op::Le {
                d: Reg(m.0 + 1),
                a: x,
                b: y,
            });
            a.push(Op::Gt {
                d: Reg(m.0 + 2),
                a: x,
                b: y,
            });
            a.push(Op::Ge {
                d: Reg(m.0 + 3),
                a: x,
                b: y,
            });
            a.push(Op::Eq {
                d: Reg(m.0 + 4),
                a: x,
                b: y,
            });
            a.push(Op::Ne {
                d: Reg(m.0 + 5),
                a: x,
                b: y,
            });
            a.push(Op::Xor {
                d: Reg(m.0 + 6),
                a: m,
                b: Reg(m.0 + 4),
            });
            a.push(Op::FloatToMask {
                d: Reg(m.0 + 7),
                a: x,
            });
            for k in 0..8 {
                a.push(Op::MaskToFloat {
                    d: Reg(f.0 + k),
                    m: Reg(m.0 + k),
                });
            }
            (f, 8)
        },
        &xs,
        8,
        Isa::Auto,
    );
    for (x, g) in xs.iter().zip(&got) {
        let [a, b, _] = *x;
        let want = [
            a < b,
            a <= b,
            a > b,
            a >= b,
            a == b,
            a != b,
            (a < b) != (a == b),
            a != 0.0,
        ];
        for k in 0..8 {
            assert_eq!(g[k], want[k] as u32 as f32, "comparison {k} of {a} {b}");
        }
    }
}

fn run_vec3(
    build: impl Fn(&mut Assembler, Reg, Reg) -> Reg,
    a3: [f32; 3],
    b3: [f32; 3],
) -> [f32; 3] {
    let mut a = Assembler::new();
    let ra = a.field("a", FieldType::Vec3);
    let rb = a.field("b", FieldType::Vec3);
    let out = build(&mut a, ra, rb);
    let p = verify(a.finish()).unwrap();
    let mut packet = Packet::new(&p, 8).unwrap();
    for c in 0..3 {
        packet.lanes_mut(Reg(ra.0 + c as u16))[0] = a3[c];
        packet.lanes_mut(Reg(rb.0 + c as u16))[0] = b3[c];
    }
    Vm::new().run(&p, &mut packet, &mut TestHost::default());
    [0, 1, 2].map(|c| packet.lanes(Reg(out.0 + c))[0])
}

#[test]
fn normalize_and_length_survive_extreme_magnitudes() {
    let norm = |v| {
        run_vec3(
            |a, x, _| {
                let d = a.regs(3, RegType::Float);
                a.push(Op::Normalize {
                    s: Shape::VEC3,
                    d,
                    a: x,
                });
                d
            },
            v,
            [0.0; 3],
        )
    };
    let len = |v| {
        run_vec3(
            |a, x, _| {
                let d = a.regs(3, RegType::Float);
                a.push(Op::Length {
                    s: Shape::VEC3,
                    d,
                    a: x,
                });
                d
            },
            v,
            [0.0; 3],
        )[0]
    };
    assert_eq!(norm([0.0, 0.0, 0.0]), [0.0, 0.0, 0.0]);
    let big = norm([3e30, 0.0, 4e30]);
    assert!(
        (big[0] - 0.6).abs() < 1e-7 && big[1] == 0.0 && (big[2] - 0.8).abs() < 1e-7,
        "{big:?}"
    );
    assert_eq!(norm([3e-40, 0.0, 4e-40])[1], 0.0);
    let tiny = norm([3e-40, 0.0, 4e-40]);
    assert!(
        (tiny[0] - 0.6).abs() < 1e-6 && (tiny[2] - 0.8).abs() < 1e-6,
        "{tiny:?}"
    );
    assert!(norm([f32::NAN, 1.0, 0.0]).iter().all(|x| x.is_nan()));
    assert_eq!(len([3e30, 4e30, 0.0]), 5e30);
    assert!((len([3e-40, 4e-40, 0.0]) - 5e-40).abs() <= 1e-45);
    assert_eq!(len([0.0, 0.0, 0.0]), 0.0);
    assert_eq!(len([f32::INFINITY, 1.0, 0.0]), f32::INFINITY);
    assert_eq!(len([3.0, 4.0, 0.0]), 5.0);
}

#[test]
fn vector_ops_match_hand_computed_values() {
    let cross = run_vec3(
        |a, x, y| {
            let d = a.regs(3, RegType::Float);
            a.push(Op::Cross { d, a: x, b: y });
            d
        },
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
    );
    assert_eq!(cross, [0.0, 0.0, 1.0]);
    let dot = run_vec3(
        |a, x, y| {
            let d = a.regs(3, RegType::Float);
            a.push(Op::Dot {
                s: Shape::VEC3,
                d,
                a: x,
                b: y,
            });
            d
        },
        [1.0, 2.0, 3.0],
        [4.0, -5.0, 6.0],
    );
    assert_eq!(dot[0], 12.0);
    let reflect = run_vec3(
        |a, x, y| {
            let d = a.regs(3, RegType::Float);
            a.push(Op::Reflect {
                s: Shape::VEC3,
                d,
                i: x,
                n: y,
            });
            d
        },
        [1.0, -1.0, 0.0],
        [0.0, 1.0, 0.0],
    );
    assert_eq!(reflect, [1.0, 1.0, 0.0]);
    // Refraction into glass at 45°: sin θt = sin 45° / 1.5.
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let refract = |eta: f32| {
        run_vec3(
            |a, x, y| {
                let d = a.regs(3, RegType::Float);
                let e = a.constant(eta);
                a.push(Op::Refract {
                    d,
                    i: x,
                    n: y,
                    eta: e,
                });
                d
            },
            [s, -s, 0.0],
            [0.0, 1.0, 0.0],
        )
    };
    let t = refract(1.0 / 1.5);
    assert!((t[0] - s / 1.5).abs() < 1e-6, "{t:?}");
    assert!((t[0] * t[0] + t[1] * t[1] - 1.0).abs() < 1e-6);
    // From inside at 45° (> 41.8°): total internal reflection gives zero.
    assert_eq!(refract(1.5), [0.0, 0.0, 0.0]);
    let ff = run_vec3(
        |a, x, y| {
            let d = a.regs(3, RegType::Float);
            a.push(Op::Faceforward {
                s: Shape::VEC3,
                d,
                n: x,
                i: y,
                nref: x,
            });
            d
        },
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    );
    assert_eq!(ff, [-0.0, -1.0, -0.0]);
}

#[test]
fn broadcast_sources_repeat_one_register() {
    let v = run_vec3(
        |a, x, y| {
            let d = a.regs(3, RegType::Float);
            // d = x * y.x (y's first component for all three)
            a.push(Op::Mul {
                s: Shape::VEC3.with_broadcast(1),
                d,
                a: x,
                b: y,
            });
            d
        },
        [1.0, 2.0, 3.0],
        [10.0, 20.0, 30.0],
    );
    assert_eq!(v, [10.0, 20.0, 30.0]);
}

/// Per lane: `if x > 0 { if x > 5 { y = 1 } else { y = 2 } } else { y = 3 }`, then
/// `n = 0; while x < 10 (at most 4 times) { x = x + 1; n = n + 1 }`.
fn nested_program() -> (poxel_vm::VerifiedProgram, Reg, Reg, Reg) {
    let mut a = Assembler::new();
    let x = a.field("x", FieldType::Float);
    let y = a.field("y", FieldType::Float);
    let n = a.field("n", FieldType::Float);
    let zero = a.constant(0.0);
    let one = a.constant(1.0);
    let two = a.constant(2.0);
    let three = a.constant(3.0);
    let five = a.constant(5.0);
    let ten = a.constant(10.0);
    let m = a.regs(1, RegType::Mask);
    let s = Shape::SCALAR;
    a.push(Op::Gt {
        d: m,
        a: x,
        b: zero,
    });
    a.begin_if(m);
    {
        let inner = a.regs(1, RegType::Mask);
        a.push(Op::Gt {
            d: inner,
            a: x,
            b: five,
        });
        a.begin_if(inner);
        a.push(Op::Mov { s, d: y, a: one });
        a.begin_else();
        a.push(Op::Mov { s, d: y, a: two });
        a.end_if();
    }
    a.begin_else();
    a.push(Op::Mov { s, d: y, a: three });
    a.end_if();
    a.push(Op::Mov { s, d: n, a: zero });
    a.begin_loop(4);
    let c = a.regs(1, RegType::Mask);
    a.push(Op::Lt { d: c, a: x, b: ten });
    a.loop_if(c);
    a.push(Op::Add {
        s,
        d: x,
        a: x,
        b: one,
    });
    a.push(Op::Add {
        s,
        d: n,
        a: n,
        b: one,
    });
    a.end_loop();
    (verify(a.finish()).unwrap(), x, y, n)
}

#[test]
fn masks_through_nested_if_and_bounded_loops() {
    let (p, x, y, n) = nested_program();
    let xs = [-1.0, 0.0, 3.0, 6.0, 9.5, 12.0, f32::NAN, 7.0];
    for width in [8, 16, 32, 64] {
        let mut packet = Packet::new(&p, width).unwrap();
        packet.set_len(xs.len()).unwrap();
        packet.lanes_mut(x)[..xs.len()].copy_from_slice(&xs);
        Vm::new().run(&p, &mut packet, &mut TestHost::default());
        for (lane, &x0) in xs.iter().enumerate() {
            let want_y = if x0 > 0.0 {
                if x0 > 5.0 {
                    1.0
                } else {
                    2.0
                }
            } else {
                3.0
            };
            let mut xv = x0;
            let mut nv = 0.0;
            for _ in 0..4 {
                let below = xv < 10.0; // false for NaN, as in the VM
                if !below {
                    break;
                }
                xv += 1.0;
                nv += 1.0;
            }
            assert_eq!(packet.lanes(y)[lane], want_y, "y of lane {lane} ({x0})");
            assert_eq!(packet.lanes(n)[lane], nv, "n of lane {lane} ({x0})");
            assert!(same(packet.lanes(x)[lane], xv), "x of lane {lane}");
        }
    }
}

/// `if x > 0 { C = trace(...) }`: counts host calls to see that a branch no lane takes is
/// skipped.
#[test]
fn branches_no_lane_takes_are_skipped() {
    let mut a = Assembler::new();
    let x = a.field("x", FieldType::Float);
    let c = a.field("C", FieldType::Color);
    let zero = a.constant(0.0);
    let m = a.regs(1, RegType::Mask);
    a.push(Op::Gt {
        d: m,
        a: x,
        b: zero,
    });
    a.begin_if(m);
    a.push(Op::Trace { d: c, o: c, dir: c });
    a.end_if();
    let p = verify(a.finish()).unwrap();
    let mut packet = Packet::new(&p, 16).unwrap();
    let mut host = TestHost::default();
    packet.lanes_mut(x).fill(-1.0);
    Vm::new().run(&p, &mut packet, &mut host);
    assert_eq!(host.calls[2], 0, "no lane takes the branch");
    packet.lanes_mut(x)[5] = 1.0;
    Vm::new().run(&p, &mut packet, &mut host);
    assert_eq!(host.calls[2], 1);
}

/// A light loop with shadows on the test host: two lights, one behind an occluder.
#[test]
fn light_loop_with_visibility_sums_visible_lights() {
    let p = Lambert {
        max_lights: 16,
        kd: 1.0,
        shadowed: true,
    }
    .program();
    let field = |name| p.program().field(name).unwrap().reg;
    let (nrm, c) = (field("N"), field("C"));
    let mut host = TestHost {
        lights: vec![
            TestLight {
                position: [0.0, 2.0, 0.0],
                intensity: [4.0, 4.0, 4.0],
            },
            TestLight {
                position: [0.0, -2.0, 0.0],
                intensity: [8.0, 0.0, 0.0],
            },
        ],
        occluder_y: Some(-1.0),
        ..TestHost::default()
    };
    let mut packet = Packet::new(&p, 8).unwrap();
    for lane in 0..8 {
        packet.lanes_mut(Reg(nrm.0 + 1))[lane] = if lane % 2 == 0 { 1.0 } else { -1.0 };
    }
    Vm::new().run(&p, &mut packet, &mut host);
    for lane in 0..8 {
        let want = if lane % 2 == 0 {
            [1.0, 1.0, 1.0]
        } else {
            [0.0; 3]
        };
        let got = [0, 1, 2].map(|k| packet.lanes(Reg(c.0 + k))[lane]);
        assert_eq!(got, want, "lane {lane}");
    }
}

/// Every op on random inputs: the baseline and AVX2 builds and every packet width agree bit
/// for bit.
#[test]
fn isa_and_width_do_not_change_results() {
    let xs = triples(23);
    let build = |a: &mut Assembler, x: Reg, y: Reg, z: Reg| {
        let d = a.regs(24, RegType::Float);
        let s = Shape::SCALAR;
        let mut k = 0u16;
        let mut next = || {
            k += 1;
            Reg(d.0 + k - 1)
        };
        let ops = [
            Op::Sin { s, d: next(), a: x },
            Op::Cos { s, d: next(), a: x },
            Op::Tan { s, d: next(), a: x },
            Op::Exp { s, d: next(), a: x },
            Op::Log { s, d: next(), a: x },
            Op::Pow {
                s,
                d: next(),
                a: x,
                b: y,
            },
            Op::Atan2 {
                s,
                d: next(),
                a: x,
                b: y,
            },
            Op::Atan { s, d: next(), a: x },
            Op::Asin { s, d: next(), a: x },
            Op::Acos { s, d: next(), a: x },
            Op::Floor { s, d: next(), a: x },
            Op::Ceil { s, d: next(), a: x },
            Op::Fract { s, d: next(), a: x },
            Op::Mod {
                s,
                d: next(),
                a: x,
                b: y,
            },
            Op::Smoothstep {
                s,
                d: next(),
                e0: x,
                e1: y,
                x: z,
            },
            Op::Fma {
                s,
                d: next(),
                a: x,
                b: y,
                c: z,
            },
            Op::FastSin { s, d: next(), a: x },
            Op::FastExp { s, d: next(), a: x },
            Op::FastLog { s, d: next(), a: x },
            Op::FastPow {
                s,
                d: next(),
                a: x,
                b: y,
            },
            Op::Noise {
                s: Shape::new(3),
                d: next(),
                p: x,
            },
            Op::Fbm {
                s: Shape::new(2),
                d: next(),
                p: x,
                octaves: z,
            },
            Op::Div {
                s,
                d: next(),
                a: x,
                b: y,
            },
            Op::Sqrt { s, d: next(), a: x },
        ];
        for op in ops {
            a.push(op);
        }
        (d, 24)
    };
    let reference = run_scalar_op(&build, &xs, 64, Isa::Baseline);
    for (width, isa) in [
        (64, Isa::Auto),
        (8, Isa::Auto),
        (16, Isa::Baseline),
        (32, Isa::Auto),
    ] {
        let got = run_scalar_op(&build, &xs, width, isa);
        for (i, (g, r)) in got.iter().zip(&reference).enumerate() {
            for k in 0..24 {
                assert!(
                    same(g[k], r[k]),
                    "op {k} on {:?}: {} vs {} (width {width}, {isa:?})",
                    xs[i],
                    g[k],
                    r[k]
                );
            }
        }
    }
}

/// Dynamic optimization (skipping empty regions, unmasked stores) changes no result.
#[test]
fn dynamic_optimization_off_gives_the_same_results() {
    let (p, x, y, n) = nested_program();
    let xs = [
        -1.0,
        0.0,
        3.0,
        6.0,
        9.5,
        12.0,
        f32::NAN,
        7.0,
        100.0,
        -5.0,
        2.0,
    ];
    let run = |dynamic: bool, values: &[f32]| {
        let mut packet = Packet::new(&p, 16).unwrap();
        packet.set_len(values.len()).unwrap();
        packet.lanes_mut(x)[..values.len()].copy_from_slice(values);
        let mut vm = Vm::new();
        vm.set_dynamic(dynamic);
        vm.run(&p, &mut packet, &mut TestHost::default());
        let lanes = values.len();
        [x, y, n].map(|r| packet.lanes(r)[..lanes].to_vec())
    };
    // Mixed lanes, then packets where every lane or no lane takes the branches.
    for values in [&xs[..], &[7.0; 16][..], &[-3.0; 16][..]] {
        let (on, off) = (run(true, values), run(false, values));
        for k in 0..3 {
            for (a, b) in on[k].iter().zip(&off[k]) {
                assert!(same(*a, *b), "{values:?}: {a} vs {b}");
            }
        }
    }
}
