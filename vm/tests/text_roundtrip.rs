//! The text format: printing then parsing gives the same program (constants bit for bit),
//! printing a parsed text is stable, and bad text gives errors naming the line and what was
//! expected.

mod common;

use poxel_vm::text::{parse_program, TextError};
use poxel_vm::{FieldSlot, FieldType, Kind, Op, ParamSlot, Program, Reg, RegType, Shape};
use proptest::prelude::*;

/// `a == b`, comparing constants by their bits (NaN != NaN under `==`).
fn same(a: &Program, b: &Program) -> bool {
    a.code == b.code
        && a.regs == b.regs
        && a.fields == b.fields
        && a.textures == b.textures
        && a.consts.len() == b.consts.len()
        && a.consts
            .iter()
            .zip(&b.consts)
            .all(|(x, y)| x.0 == y.0 && x.1.to_bits() == y.1.to_bits())
}

#[track_caller]
fn round_trip(p: &Program) {
    let text = p.to_string();
    let back: Program = text
        .parse()
        .unwrap_or_else(|e| panic!("{e}\n--- text:\n{text}"));
    assert!(
        same(p, &back),
        "round trip changed the program:\n{text}\n---\n{back}"
    );
    assert_eq!(back.to_string(), text, "printing is not stable");
}

#[track_caller]
fn parse_error(text: &str) -> TextError {
    match parse_program(text) {
        Ok(p) => panic!("parsed:\n{p}"),
        Err(e) => e,
    }
}

#[track_caller]
fn fails(text: &str, line: usize, contains: &str) {
    let e = parse_error(text);
    assert_eq!(e.line, line, "{e}");
    assert!(
        e.message.contains(contains),
        "`{}` lacks `{contains}`",
        e.message
    );
    assert!(e.to_string().starts_with(&format!("line {line}: ")), "{e}");
}

#[test]
fn prints_the_documented_form() {
    let p = Program {
        prologue: Vec::new(),
        code: vec![
            Op::Add {
                s: Shape::new(3).with_broadcast(1),
                d: Reg(6),
                a: Reg(0),
                b: Reg(4),
            },
            Op::Lt {
                d: Reg(12),
                a: Reg(0),
                b: Reg(4),
            },
            Op::If {
                m: Reg(12),
                else_pc: 3,
            },
            Op::EndIf {},
            Op::Texture {
                d: Reg(6),
                tex: 0,
                uv: Reg(0),
                width: Reg(4),
            },
        ],
        regs: [vec![RegType::Float; 12], vec![RegType::Mask; 2]].concat(),
        fields: vec![
            FieldSlot {
                name: "P".into(),
                ty: FieldType::Vec3,
                reg: Reg(0),
                read: true,
                written: false,
            },
            FieldSlot {
                name: "my field".into(),
                ty: FieldType::Float,
                reg: Reg(3),
                read: false,
                written: true,
            },
        ],
        consts: vec![(Reg(4), 0.5), (Reg(5), f32::from_bits(0x7fc0_0001))],
        textures: vec!["tex/wood \"2\".png".into()],
        params: vec![
            ParamSlot {
                name: "base_color".into(),
                ty: FieldType::Color,
                reg: Reg(7),
                value: vec![0.8, 0.5, 0.25],
            },
            ParamSlot {
                name: "thin walled".into(),
                ty: FieldType::Bool,
                reg: Reg(13),
                value: vec![1.0],
            },
        ],
    };
    let expected = "\
.poxel 1
.regs 14
.mask r12 r13
.field P vec3 r0 read
.field \"my field\" float r3 write
.const r4 0.5
.const r5 0x7fc00001
.param base_color color r7 0.8 0.5 0.25
.param \"thin walled\" bool r13 1.0
.texture t0 \"tex/wood \\\"2\\\".png\"
   0: add.3 r6, r0, r4.x
   1: lt r12, r0, r4
   2: if r12, @3
   3: endif
   4: tex r6, t0, r0, r4
";
    assert_eq!(p.to_string(), expected);
    round_trip(&p);
}

#[test]
fn constants_round_trip_bit_for_bit() {
    let values = [
        0.0,
        -0.0,
        1.0,
        0.1,
        -1.5e-7,
        f32::MIN_POSITIVE,
        1e-45,
        -1e-45,
        f32::MAX,
        f32::MIN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        -f32::NAN,
        f32::from_bits(0x7fc0_0001),
        f32::from_bits(0x7f80_0001), // signalling NaN
        f32::from_bits(0xffff_ffff),
    ];
    let p = Program {
        regs: vec![RegType::Float; values.len()],
        consts: values
            .iter()
            .enumerate()
            .map(|(i, &v)| (Reg(i as u16), v))
            .collect(),
        ..Program::default()
    };
    round_trip(&p);
    let text = p.to_string();
    for line in [
        ".const r1 -0.0",
        ".const r10 inf",
        ".const r11 -inf",
        ".const r12 NaN",
        ".const r13 0xffc00000",
        ".const r14 0x7fc00001",
        ".const r15 0x7f800001",
    ] {
        assert!(text.lines().any(|l| l == line), "no `{line}` in\n{text}");
    }
}

#[test]
fn names_and_paths_with_any_characters_round_trip() {
    let names = [
        "",
        "plain_123",
        "with space",
        "quote\"d",
        "back\\slash",
        "semi;colon",
        "tab\tand\nnewline\r",
        "\u{0}\u{1b}\u{7f}\u{85}",
        "ünïcødé",
        "\u{2028}sep",
        "read",
    ];
    let p = Program {
        regs: vec![RegType::Float; names.len()],
        fields: names
            .iter()
            .enumerate()
            .map(|(i, n)| FieldSlot {
                name: n.to_string(),
                ty: FieldType::Float,
                reg: Reg(i as u16),
                read: i % 2 == 0,
                written: i % 3 == 0,
            })
            .collect(),
        textures: names.iter().map(|n| n.to_string()).collect(),
        ..Program::default()
    };
    round_trip(&p);
}

#[test]
fn stray_broadcast_bits_use_the_raw_shape() {
    let op = Op::Add {
        s: Shape(0x80 | 0x08 | 2),
        d: Reg(1),
        a: Reg(2),
        b: Reg(3),
    };
    let p = Program {
        code: vec![op],
        ..Program::default()
    };
    assert!(
        p.to_string().contains("   0: add.s8a r1, r2.x, r3\n"),
        "{p}"
    );
    round_trip(&p);
}

#[test]
fn parses_hand_written_text() {
    let text = "
        ; no header, no indices, comments and blank lines
        .regs 4 ; four registers
        .mask r3
        .const r0 2   ; integers are floats too

        mul.1 r1, r0, r0.x
        lt   r3, r0, r1
        if r3,@4
          neg.1 r1,r1
        endif
    ";
    let p: Program = text.parse().unwrap();
    assert_eq!(
        p.regs,
        [
            RegType::Float,
            RegType::Float,
            RegType::Float,
            RegType::Mask
        ]
    );
    assert_eq!(p.consts, [(Reg(0), 2.0)]);
    assert_eq!(p.code.len(), 5);
    assert_eq!(
        p.code[0],
        Op::Mul {
            s: Shape::SCALAR.with_broadcast(1),
            d: Reg(1),
            a: Reg(0),
            b: Reg(0)
        }
    );
    assert_eq!(
        p.code[2],
        Op::If {
            m: Reg(3),
            else_pc: 4
        }
    );
    // The canonical form parses to the same program.
    round_trip(&p);
    // The module documentation's example parses.
    let doc = "\
.poxel 1
.regs 14
.mask r12 r13
.field P vec3 r0 read
.field \"my field\" float r3 write
.const r4 0.5
.const r5 0x7fc00001
.texture t0 \"tex/wood \\\"2\\\".png\" ; a comment after a string
   0: add.3 r6, r0, r4.x
   1: lt r12, r0, r4
";
    let p: Program = doc.parse().unwrap();
    assert_eq!(p.textures, ["tex/wood \"2\".png"]);
    assert_eq!(p.fields[1].name, "my field");
    assert!(p.fields[1].written && !p.fields[1].read);
    assert_eq!(p.consts[1].1.to_bits(), 0x7fc0_0001);
}

#[test]
fn errors_name_the_line_and_what_was_expected() {
    fails(
        ".regs 2\nadd.1 r0, r1, r1\nad.1 r0, r1",
        3,
        "unknown op `ad`",
    );
    fails("add r0, r1, r1", 1, "needs a component count, e.g. `add.3`");
    fails("lt.1 r0, r1, r1", 1, "takes no component count");
    fails("add.8 r0, r1, r1", 1, "expected a component count 0 to 7");
    fails("add.sz r0, r1, r1", 1, "raw shape byte");
    fails(
        "add.1 r0, r1",
        1,
        "`add` takes 3 operands (FD, FS, FS), found 2",
    );
    fails("endif r1", 1, "`endif` takes 0 operands");
    fails(
        "add.1 r0, x1, r1",
        1,
        "operand 2 of `add`: expected a register like `r4` or `r4.x`, found `x1`",
    );
    fails(
        "add.1 r0.x, r1, r1",
        1,
        "operand 1 of `add`: expected a register like `r4`, found `r0.x`",
    );
    fails("mov.1 r0, r70000", 1, "found `r70000`");
    fails(
        "if r0, 3\nendif",
        1,
        "expected a jump target like `@12`, found `3`",
    );
    fails("loop -1, @1", 1, "expected an unsigned number, found `-1`");
    fails("tex r0, 0, r1, r2", 1, "expected a texture slot like `t0`");
    fails(
        "0: endif\n2: endif",
        2,
        "op index 2 out of sequence: expected 1",
    );
    fails("x: endif", 1, "expected an op index before `:`");
    fails(".mask r1", 1, "`.mask` before `.regs`");
    fails(
        ".regs 2\n.mask r2",
        2,
        "mask register r2 is outside the 2 registers",
    );
    fails(".regs 2\n.mask r1 r1", 2, "r1 is listed twice");
    fails(".regs 2\n.regs 3", 2, "`.regs` given twice");
    fails(".regs many", 1, "expected a register count, found `many`");
    fails(".regs 99999999999", 1, "at most");
    fails(".poxel 2", 1, "format version 2 is not supported");
    fails(".regs 1\n.poxel 1", 2, "must be the first line");
    fails(".fields P vec3 r0", 1, "unknown directive `.fields`");
    fails(".field P vec4 r0", 1, "unknown field type `vec4`");
    fails(".field P vec3 r0 read read", 1, "given twice");
    fails(
        ".field P vec3 r0 rw",
        1,
        "expected `read` or `write`, found `rw`",
    );
    fails(
        ".field P vec3",
        1,
        "expected `.field NAME TYPE rN [read] [write]`",
    );
    fails(".const r0 half", 1, "expected a number");
    fails(".const r0 0xzz", 1, "hex digits");
    fails(
        ".texture t1 \"a\"",
        1,
        "texture slot t1 out of order: expected t0",
    );
    fails(".texture t0 a.png", 1, "expected a quoted path");
    fails(".texture t0 \"a.png", 1, "unterminated string");
    fails(".texture t0 \"a\\q\"", 1, "unknown escape `\\q`");
    fails(".texture t0 \"\\u{110000}\"", 1, "is not a character");
    fails(
        ".texture t0 \"a\"b",
        1,
        "expected a space after a closing quote",
    );
}

/// Any op with any operand values that fit its fields (mostly invalid programs).
fn arbitrary_op(t: &mut common::Tape) -> Op {
    let m = t.pick(Op::MNEMONICS);
    let kinds = Op::signature(m).unwrap();
    let values: Vec<u32> = kinds
        .iter()
        .map(|k| match k {
            Kind::Shape => t.next() & 0xff,
            Kind::PC | Kind::IMM => t.next(),
            _ => t.next() & 0xffff,
        })
        .collect();
    Op::from_operands(m, &values).unwrap()
}

fn arbitrary_string(t: &mut common::Tape) -> String {
    let pool = [
        'a', 'Z', '0', '_', ' ', '"', '\\', ';', '\n', '\t', '\r', '\u{0}', 'é', '\u{2028}', ',',
        '.', '@', ':',
    ];
    (0..t.below(8)).map(|_| t.pick(&pool)).collect()
}

/// A program with no structure at all: any ops, names, classes and constant bits.
fn arbitrary_program(t: &mut common::Tape) -> Program {
    let regs = t.below(40);
    let types = [
        FieldType::Float,
        FieldType::Int,
        FieldType::Bool,
        FieldType::Vec2,
        FieldType::Vec3,
        FieldType::Color,
    ];
    Program {
        prologue: Vec::new(),
        regs: (0..regs)
            .map(|_| {
                if t.chance(30) {
                    RegType::Mask
                } else {
                    RegType::Float
                }
            })
            .collect(),
        fields: (0..t.below(4))
            .map(|_| FieldSlot {
                name: arbitrary_string(t),
                ty: t.pick(&types),
                reg: Reg(t.next() as u16),
                read: t.chance(50),
                written: t.chance(50),
            })
            .collect(),
        consts: (0..t.below(5))
            .map(|_| (Reg(t.next() as u16), f32::from_bits(t.next())))
            .collect(),
        textures: (0..t.below(3)).map(|_| arbitrary_string(t)).collect(),
        params: (0..t.below(3))
            .map(|_| {
                let ty = t.pick(&types);
                ParamSlot {
                    name: arbitrary_string(t),
                    ty,
                    reg: Reg(t.next() as u16),
                    value: (0..ty.components())
                        .map(|_| f32::from_bits(t.next()))
                        .collect(),
                }
            })
            .collect(),
        code: (0..t.below(30)).map(|_| arbitrary_op(t)).collect(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// The verifier's random programs, valid and invalid alike, round-trip.
    #[test]
    fn generated_programs_round_trip(tape in proptest::collection::vec(any::<u32>(), 0..600)) {
        let p = common::program(&mut common::Tape::new(&tape));
        round_trip(&p);
    }

    /// So do programs with arbitrary ops, names and constant bits.
    #[test]
    fn arbitrary_programs_round_trip(tape in proptest::collection::vec(any::<u32>(), 0..400)) {
        let p = arbitrary_program(&mut common::Tape::new(&tape));
        round_trip(&p);
    }

    /// Every op prints as `Op`'s Display (or the raw-shape form) and parses back alone.
    #[test]
    fn every_op_round_trips(tape in proptest::collection::vec(any::<u32>(), 0..12)) {
        let op = arbitrary_op(&mut common::Tape::new(&tape));
        let p = Program { code: vec![op], ..Program::default() };
        round_trip(&p);
        let line = p.to_string().lines().last().unwrap().to_string();
        let body = line.split_once(": ").unwrap().1;
        let parsed: Program = body.parse().unwrap();
        prop_assert_eq!(parsed.code, vec![op]);
    }
}

#[test]
fn every_mnemonic_round_trips() {
    for m in Op::MNEMONICS {
        let kinds = Op::signature(m).unwrap();
        let values: Vec<u32> = kinds
            .iter()
            .enumerate()
            .map(|(i, k)| match k {
                Kind::Shape => 3,
                _ => i as u32 + 1,
            })
            .collect();
        let op = Op::from_operands(m, &values).unwrap();
        round_trip(&Program {
            code: vec![op],
            ..Program::default()
        });
    }
}

#[test]
fn register_count_limit_of_the_parser() {
    use poxel_vm::text::MAX_PARSED_REGISTERS;
    let p: Program = format!(".regs {MAX_PARSED_REGISTERS}").parse().unwrap();
    assert_eq!(p.regs.len(), MAX_PARSED_REGISTERS);
    fails(
        &format!(".regs {}", MAX_PARSED_REGISTERS + 1),
        1,
        &format!("at most {MAX_PARSED_REGISTERS}"),
    );
}

#[test]
fn mask_lines_hold_sixteen_registers() {
    let p = Program {
        regs: vec![RegType::Mask; 33],
        ..Program::default()
    };
    let text = p.to_string();
    let masks: Vec<&str> = text.lines().filter(|l| l.starts_with(".mask")).collect();
    assert_eq!(masks.len(), 3);
    assert_eq!(masks[0].split(' ').count(), 17);
    assert_eq!(masks[2], ".mask r32");
    round_trip(&p);
}
