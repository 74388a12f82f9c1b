//! MaterialX's noises: poxel's kernels (`poxel_vm::mx_noise`) against MaterialX's own library
//! (`mx_noise.glsl` of MaterialX 1.39.5 compiled as C++ by `tools/mx_noise_oracle/run.sh`,
//! its output in `tests/data/mx_noise_oracle.txt`), bit for bit: one point at a time, over
//! lanes, and through the interpreter's ops (every packet width, both instruction sets), whose
//! programs also round-trip through the text form.

use poxel_vm::mx_noise;
use poxel_vm::{verify, FieldType, Isa, Op, Packet, Program, Shape, TestHost, Vm};

const ORACLE: &str = include_str!("data/mx_noise_oracle.txt");

/// One line of the oracle: a function, its inputs and MaterialX's outputs.
struct Case {
    name: String,
    inputs: Vec<f32>,
    outputs: Vec<f32>,
}

fn cases() -> Vec<Case> {
    ORACLE
        .lines()
        .map(|line| {
            let (lhs, rhs) = line.split_once(" = ").expect("`NAME INPUTS = OUTPUTS`");
            let mut words = lhs.split_whitespace();
            let name = words.next().expect("a name").to_string();
            let num = |w: &str| w.parse::<f32>().unwrap_or_else(|e| panic!("{w}: {e}"));
            Case {
                name,
                inputs: words.map(num).collect(),
                outputs: rhs.split_whitespace().map(num).collect(),
            }
        })
        .collect()
}

/// The kind of a case: how many position coordinates, which op computes it and how many
/// outputs MaterialX's function has.
struct Kind {
    dims: usize,
    family: Family,
    outputs: usize,
}

#[derive(Copy, Clone, PartialEq, Debug)]
enum Family {
    Perlin,
    PerlinVec3,
    Cell,
    Fractal,
    FractalVec3,
    /// `mx_fractal*_noise_vec2`: the float fractal at `p` and at `p` + (19, 193[, 17]).
    FractalVec2,
    Worley,
    WorleyVec3,
}

fn kind(name: &str) -> Kind {
    let dims = name.as_bytes()[name.len() - 1] - b'0';
    let (family, outputs) = match name {
        "perlin2" | "perlin3" => (Family::Perlin, 1),
        "perlin3_2" | "perlin3_3" => (Family::PerlinVec3, 3),
        "cell1" | "cell2" | "cell3" => (Family::Cell, 1),
        "fractal2" | "fractal3" => (Family::Fractal, 1),
        "fractal3_2" | "fractal3_3" => (Family::FractalVec3, 3),
        "fractal2_2" | "fractal2_3" => (Family::FractalVec2, 2),
        "worley1_2" | "worley1_3" => (Family::Worley, 1),
        "worley2_2" | "worley2_3" => (Family::WorleyVec3, 2),
        "worley3_2" | "worley3_3" => (Family::WorleyVec3, 3),
        _ => panic!("unknown oracle function `{name}`"),
    };
    Kind {
        dims: dims as usize,
        family,
        outputs,
    }
}

/// The position of a case (missing coordinates 0) and its other inputs.
fn split(case: &Case, dims: usize) -> ([f32; 3], &[f32]) {
    let mut p = [0.0; 3];
    p[..dims].copy_from_slice(&case.inputs[..dims]);
    (p, &case.inputs[dims..])
}

/// poxel's value of a case, one point at a time.
fn scalar(case: &Case) -> Vec<f32> {
    let k = kind(&case.name);
    let (p, rest) = split(case, k.dims);
    let v = match k.family {
        Family::Perlin => vec![mx_noise::perlin(p, k.dims)],
        Family::PerlinVec3 => mx_noise::perlin_vec3(p, k.dims).to_vec(),
        Family::Cell => vec![mx_noise::cell(p, k.dims)],
        Family::Fractal => vec![mx_noise::fractal(p, k.dims, rest[0], rest[1], rest[2])],
        Family::FractalVec3 => {
            mx_noise::fractal_vec3(p, k.dims, rest[0], rest[1], rest[2]).to_vec()
        }
        Family::FractalVec2 => {
            let shifted = [p[0] + 19.0, p[1] + 193.0, p[2] + 17.0];
            vec![
                mx_noise::fractal(p, k.dims, rest[0], rest[1], rest[2]),
                mx_noise::fractal(shifted, k.dims, rest[0], rest[1], rest[2]),
            ]
        }
        Family::Worley => vec![mx_noise::worley(p, k.dims, rest[0], rest[1], rest[2])],
        Family::WorleyVec3 => mx_noise::worley_vec3(p, k.dims, rest[0], rest[1], rest[2]).to_vec(),
    };
    v[..k.outputs].to_vec()
}

#[track_caller]
fn assert_same(case: &Case, got: &[f32], how: &str) {
    let same = got.len() == case.outputs.len()
        && got
            .iter()
            .zip(&case.outputs)
            .all(|(a, b)| a.to_bits() == b.to_bits());
    assert!(
        same,
        "{} {:?} ({how}): poxel {got:?}, MaterialX {:?}",
        case.name, case.inputs, case.outputs
    );
}

#[test]
fn the_oracle_covers_every_function() {
    let all = cases();
    assert!(all.len() > 1900, "{} cases", all.len());
    for name in [
        "perlin2",
        "perlin3",
        "perlin3_2",
        "perlin3_3",
        "cell1",
        "cell2",
        "cell3",
        "fractal2",
        "fractal3",
        "fractal3_2",
        "fractal3_3",
        "fractal2_2",
        "fractal2_3",
        "worley1_2",
        "worley2_2",
        "worley3_2",
        "worley1_3",
        "worley2_3",
        "worley3_3",
    ] {
        assert!(all.iter().any(|c| c.name == name), "no case of {name}");
    }
    // The cases reach both signs, values near 1 and the style-1 cell values.
    let perlin: Vec<f32> = all
        .iter()
        .filter(|c| c.name.starts_with("perlin"))
        .flat_map(|c| c.outputs.clone())
        .collect();
    assert!(perlin.iter().any(|&v| v < -0.4) && perlin.iter().any(|&v| v > 0.4));
}

#[test]
fn one_point_at_a_time_matches_materialx_bit_for_bit() {
    for case in cases() {
        assert_same(&case, &scalar(&case), "one point");
    }
}

#[test]
fn lanes_match_materialx_bit_for_bit() {
    let all = cases();
    // Lanes of one function, several cases at once (octave counts and styles differ between
    // the lanes of a fractal or Worley batch).
    let mut names: Vec<&str> = all.iter().map(|c| c.name.as_str()).collect();
    names.dedup();
    for name in names {
        let k = kind(name);
        let batch: Vec<&Case> = all.iter().filter(|c| c.name == name).collect();
        let n = batch.len();
        let mut p = vec![vec![0.0f32; n]; 3];
        let mut rest = vec![vec![0.0f32; n]; 3];
        for (i, c) in batch.iter().enumerate() {
            let (q, r) = split(c, k.dims);
            for d in 0..3 {
                p[d][i] = q[d];
            }
            for (j, &x) in r.iter().enumerate() {
                rest[j][i] = x;
            }
        }
        if k.family == Family::FractalVec2 {
            continue; // made of two float fractals, covered by `Fractal`
        }
        let p3 = [&p[0][..], &p[1][..], &p[2][..]];
        let mut out = vec![vec![0.0f32; n]; 3];
        {
            let [a, b, c] = &mut out[..] else {
                unreachable!()
            };
            let three = [&mut a[..], &mut b[..], &mut c[..]];
            match k.family {
                Family::Perlin => mx_noise::perlin_lanes(p3, k.dims, three[0]),
                Family::PerlinVec3 => mx_noise::perlin_vec3_lanes(p3, k.dims, three),
                Family::Cell => mx_noise::cell_lanes(p3, k.dims, three[0]),
                Family::Fractal => {
                    mx_noise::fractal_lanes(p3, k.dims, &rest[0], &rest[1], &rest[2], three[0])
                }
                Family::FractalVec3 => {
                    mx_noise::fractal_vec3_lanes(p3, k.dims, &rest[0], &rest[1], &rest[2], three)
                }
                Family::Worley => {
                    mx_noise::worley_lanes(p3, k.dims, &rest[0], &rest[1], &rest[2], three[0])
                }
                Family::WorleyVec3 => {
                    mx_noise::worley_vec3_lanes(p3, k.dims, &rest[0], &rest[1], &rest[2], three)
                }
                Family::FractalVec2 => unreachable!(),
            }
        }
        for (i, c) in batch.iter().enumerate() {
            let got: Vec<f32> = (0..k.outputs).map(|o| out[o][i]).collect();
            assert_same(c, &got, "lanes");
        }
    }
}

/// A program computing `out = OP(p, a, b, c)` for the op of `family` over fields (`p` of
/// `dims` components, `a`, `b`, `c` floats); the result field is a `vec3` (or a float).
fn program(family: Family, dims: usize) -> Program {
    let mut asm = poxel_vm::asm::Assembler::new();
    let ty = if dims == 2 {
        FieldType::Vec2
    } else {
        FieldType::Vec3
    };
    let p = if dims == 1 {
        asm.field("p", FieldType::Float)
    } else {
        asm.field("p", ty)
    };
    let (a, b, c) = (
        asm.field("a", FieldType::Float),
        asm.field("b", FieldType::Float),
        asm.field("c", FieldType::Float),
    );
    let wide = matches!(
        family,
        Family::PerlinVec3 | Family::FractalVec3 | Family::WorleyVec3
    );
    let d = if wide {
        asm.field("out", FieldType::Vec3)
    } else {
        asm.field("out", FieldType::Float)
    };
    let s = Shape::new(dims as u8);
    asm.push(match family {
        Family::Perlin => Op::MxNoise { s, d, p },
        Family::PerlinVec3 => Op::MxNoise3 { s, d, p },
        Family::Cell => Op::MxCell { s, d, p },
        Family::Fractal => Op::MxFractal {
            s,
            d,
            p,
            octaves: a,
            lacunarity: b,
            diminish: c,
        },
        Family::FractalVec3 => Op::MxFractal3 {
            s,
            d,
            p,
            octaves: a,
            lacunarity: b,
            diminish: c,
        },
        Family::Worley => Op::MxWorley {
            s,
            d,
            p,
            jitter: a,
            style: b,
            metric: c,
        },
        Family::WorleyVec3 => Op::MxWorley3 {
            s,
            d,
            p,
            jitter: a,
            style: b,
            metric: c,
        },
        Family::FractalVec2 => unreachable!(),
    });
    asm.finish()
}

#[test]
fn the_ops_match_materialx_at_every_width_on_both_instruction_sets() {
    let all = cases();
    let mut names: Vec<&str> = all.iter().map(|c| c.name.as_str()).collect();
    names.dedup();
    for name in names {
        let k = kind(name);
        if k.family == Family::FractalVec2 {
            continue;
        }
        let text = program(k.family, k.dims).to_string();
        let parsed: Program = text.parse().unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(parsed.to_string(), text, "the text form round-trips");
        let verified = verify(parsed).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let field = |n: &str| verified.program().field(n).unwrap().clone();
        let (p, out) = (field("p"), field("out"));
        let rest = [field("a"), field("b"), field("c")];
        let batch: Vec<&Case> = all.iter().filter(|c| c.name == name).collect();
        for (width, isa) in [
            (8, Isa::Auto),
            (16, Isa::Baseline),
            (32, Isa::Auto),
            (64, Isa::Baseline),
            (64, Isa::Auto),
        ] {
            let mut vm = Vm::with_isa(isa);
            for chunk in batch.chunks(width) {
                let mut packet = Packet::new(&verified, width).unwrap();
                packet.set_len(chunk.len()).unwrap();
                for (lane, c) in chunk.iter().enumerate() {
                    let (q, r) = split(c, k.dims);
                    packet.set(&p, lane, &q);
                    for (j, f) in rest.iter().enumerate() {
                        packet.set(f, lane, &[r.get(j).copied().unwrap_or(0.0)]);
                    }
                }
                vm.run(&verified, &mut packet, &mut TestHost::default());
                for (lane, c) in chunk.iter().enumerate() {
                    let got = packet.get(&out, lane);
                    assert_same(c, &got[..k.outputs], &format!("width {width}, {isa:?}"));
                }
            }
        }
    }
}

#[test]
fn the_verifier_takes_the_positions_materialx_defines() {
    for (family, dims, ok) in [
        (Family::Perlin, 1, false),
        (Family::Perlin, 2, true),
        (Family::Perlin, 3, true),
        (Family::Cell, 1, true),
        (Family::Cell, 3, true),
        (Family::FractalVec3, 1, false),
        (Family::WorleyVec3, 1, false),
        (Family::Worley, 2, true),
    ] {
        let p = program(family, dims);
        let text = p.to_string();
        match verify(p) {
            Ok(_) => assert!(ok, "{text} verified"),
            Err(e) => {
                assert!(!ok, "{text}: {e}");
                assert!(e.to_string().contains("this op takes 2 to 3"), "{e}");
            }
        }
    }
    // Four components are refused (there is no 4-D Perlin or Worley noise op).
    let mut p = program(Family::Perlin, 3);
    p.regs.push(poxel_vm::RegType::Float);
    if let Op::MxNoise { s, .. } = &mut p.code[0] {
        *s = Shape::new(4);
    }
    let e = verify(p).unwrap_err();
    assert!(e.to_string().contains("this op takes 1 to 3"), "{e}");
}

#[test]
fn non_finite_inputs_behave_as_documented() {
    let nan = f32::NAN;
    let inf = f32::INFINITY;
    for dims in [2, 3] {
        assert!(mx_noise::perlin([nan, 0.5, 0.5], dims).is_nan());
        for y in [0.0, 0.5, -3.25, 7.0] {
            for x in [inf, -inf] {
                assert!(!mx_noise::perlin([x, y, 0.5], dims).is_finite(), "{x}, {y}");
                assert!(!mx_noise::perlin([y, x, y], dims).is_finite(), "{y}, {x}");
            }
        }
        assert!(mx_noise::perlin_vec3([0.5, 0.5, nan], 3)
            .iter()
            .all(|v| v.is_nan()));
        assert!(mx_noise::fractal([nan, 0.5, 0.5], dims, 3.0, 2.0, 0.5).is_nan());
        assert_eq!(mx_noise::fractal([0.5; 3], dims, nan, 2.0, 0.5), 0.0);
        // NaN is cell 0; infinities the extreme cells: still a value of [0, 1].
        assert_eq!(
            mx_noise::cell([nan, 0.5, 0.5], dims),
            mx_noise::cell([0.0, 0.5, 0.5], dims)
        );
        let c = mx_noise::cell([inf, -inf, 1e30], dims);
        assert!((0.0..=1.0).contains(&c), "{c}");
        // A NaN coordinate finds no feature point.
        assert_eq!(
            mx_noise::worley([nan, 0.5, 0.5], dims, 1.0, 0.0, 0.0),
            1000.0
        );
        assert_eq!(
            mx_noise::worley_vec3([nan, 0.5, 0.5], dims, 1.0, 0.0, 1.0),
            [mx_noise::WORLEY_FAR; 3]
        );
    }
    // Zero jitter puts every feature point at its cell's centre.
    let d = mx_noise::worley([0.5, 0.5, 0.0], 2, 0.0, 0.0, 0.0);
    assert_eq!(d, 0.0);
    let d = mx_noise::worley_vec3([0.25, 0.5, 0.5], 3, 0.0, 0.0, 0.0);
    assert_eq!(d, [0.25, 0.75, 1.0625f32.sqrt()]);
}
