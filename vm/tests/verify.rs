//! The verifier: one crafted program per rejection reason, the fixed limits on both sides,
//! definite assignment, and property tests on random bytecode (rejected, or runs without
//! panicking and deterministically).

mod common;

use poxel_vm::testing::Recorder;
use poxel_vm::verify::{Reason, MAX_COST, MAX_LOOP_ITERATIONS, MAX_NESTING_DEPTH, MAX_REGISTERS};
use poxel_vm::{verify, FieldType, Op, Packet, Program, Reg, RegType, TestHost, TestLight, Vm};
use proptest::prelude::*;

/// Registers: r0-r2 `P` (read), r3-r5 `C` (written only), r6 and r7 constants, r8-r13 float
/// temporaries, r14 the `flag` field (read), r15 a mask temporary.
const LAYOUT: &str = "\
.regs 16
.mask r14 r15
.field P vec3 r0 read
.field C color r3 write
.field flag bool r14 read
.const r6 0.5
.const r7 2.0
.texture t0 \"a.png\"
";

fn program(code: &str) -> Program {
    format!("{LAYOUT}{code}")
        .parse()
        .expect("test program parses")
}

/// Asserts that `code` (after [`LAYOUT`]) is rejected at `op` for `reason`.
#[track_caller]
fn rejects(code: &str, op: Option<usize>, reason: Reason) {
    rejects_program(program(code), op, reason);
}

#[track_caller]
fn rejects_program(p: Program, op: Option<usize>, reason: Reason) {
    match verify(p.clone()) {
        Ok(_) => panic!("accepted:\n{p}"),
        Err(e) => {
            assert_eq!((e.op, &e.reason), (op, &reason), "{e}\n{p}");
            // The message names the op and the reason.
            let text = e.to_string();
            match op {
                Some(i) => assert!(text.starts_with(&format!("op {i}: ")), "{text}"),
                None => assert!(text.starts_with("program: "), "{text}"),
            }
        }
    }
}

#[track_caller]
fn accepts(code: &str) -> poxel_vm::VerifiedProgram {
    let p = program(code);
    verify(p.clone()).unwrap_or_else(|e| panic!("{e}\n{p}"))
}

// ---- register file, fields, constants ---------------------------------------------------

#[test]
fn register_count_limit() {
    let p = Program {
        regs: vec![RegType::Float; MAX_REGISTERS],
        ..Program::default()
    };
    assert!(verify(p).is_ok());
    let p = Program {
        regs: vec![RegType::Float; MAX_REGISTERS + 1],
        ..Program::default()
    };
    rejects_program(
        p,
        None,
        Reason::TooManyRegisters {
            count: MAX_REGISTERS + 1,
        },
    );
}

#[test]
fn field_out_of_range() {
    let mut p = program("");
    p.fields[0].reg = Reg(14); // vec3 at r14..r17, past r15
    rejects_program(p, None, Reason::FieldOutOfRange { field: "P".into() });
}

#[test]
fn field_class() {
    let mut p = program("");
    p.fields[2].ty = FieldType::Float; // `flag` on the mask register r14
    rejects_program(
        p,
        None,
        Reason::FieldClass {
            field: "flag".into(),
            reg: 14,
            expected: RegType::Float,
        },
    );
    let mut p = program("");
    p.regs[4] = RegType::Mask; // the middle component of `C`
    rejects_program(
        p,
        None,
        Reason::FieldClass {
            field: "C".into(),
            reg: 4,
            expected: RegType::Float,
        },
    );
}

#[test]
fn duplicate_field() {
    let mut p = program("");
    p.fields[1].name = "P".into();
    rejects_program(p, None, Reason::DuplicateField { field: "P".into() });
}

#[test]
fn fields_overlap() {
    let mut p = program("");
    p.fields[1].reg = Reg(2);
    rejects_program(
        p,
        None,
        Reason::FieldsOverlap {
            first: "P".into(),
            second: "C".into(),
            reg: 2,
        },
    );
}

#[test]
fn const_checks() {
    let mut p = program("");
    p.consts.push((Reg(16), 1.0));
    rejects_program(p, None, Reason::ConstOutOfRange { reg: 16 });
    let mut p = program("");
    p.consts.push((Reg(15), 1.0));
    rejects_program(p, None, Reason::ConstClass { reg: 15 });
    let mut p = program("");
    p.consts.push((Reg(7), 1.0));
    rejects_program(p, None, Reason::DuplicateConst { reg: 7 });
    let mut p = program("");
    p.consts.push((Reg(4), 1.0));
    rejects_program(
        p,
        None,
        Reason::ConstIsField {
            reg: 4,
            field: "C".into(),
        },
    );
}

// ---- shapes ------------------------------------------------------------------------------

#[test]
fn shape_count() {
    rejects("add.0 r8, r6, r7", Some(0), Reason::ShapeCount { n: 0 });
    rejects("add.5 r8, r6, r7", Some(0), Reason::ShapeCount { n: 5 });
    rejects("mov.7 r8, r0", Some(0), Reason::ShapeCount { n: 7 });
    // Ops without a shape ignore it: nothing to check.
    accepts("cross r8, r0, r0");
    for n in 1..=4 {
        accepts(&format!("mov.{n} r8, r0.x"));
    }
}

#[test]
fn noise_takes_at_most_three_components() {
    rejects(
        "noise.4 r8, r8\n",
        Some(0),
        Reason::ShapeTooWide { n: 4, max: 3 },
    );
    rejects(
        "mov.4 r8, r6.x\nfbm.4 r12, r8, r6",
        Some(1),
        Reason::ShapeTooWide { n: 4, max: 3 },
    );
    accepts("noise.3 r8, r0\nfbm.2 r9, r0, r7\nnoise.1 r10, r6");
}

#[test]
fn stray_broadcast_bits() {
    // `mov` has one float source: bit 4 (source 1) does not exist.
    rejects(
        "mov.s11 r8, r0",
        Some(0),
        Reason::StrayBroadcast { source: 1 },
    );
    // `mad` has three: bit 6 is source 3.
    rejects(
        "mad.s41 r8, r0, r0, r0",
        Some(0),
        Reason::StrayBroadcast { source: 3 },
    );
    rejects(
        "add.s81 r8, r0, r0",
        Some(0),
        Reason::StrayBroadcast { source: 4 },
    );
    accepts("mad.3 r8, r0.x, r6.x, r7.x");
}

// ---- registers ---------------------------------------------------------------------------

#[test]
fn every_register_of_an_operand_is_range_checked() {
    let out = |operand, reg, width| Reason::RegisterOutOfRange {
        operand,
        reg,
        width,
        count: 16,
    };
    rejects("add.3 r14, r0, r0", Some(0), out(1, 14, 3));
    rejects("add.2 r8, r0, r15", Some(0), out(3, 15, 2));
    rejects("add.1 r8, r0, r16", Some(0), out(3, 16, 1));
    rejects("cross r8, r0, r14", Some(0), out(3, 14, 3));
    rejects("refract r14, r0, r0, r6", Some(0), out(1, 14, 3));
    rejects("tex r13, t0, r0, r6", Some(0), out(1, 13, 4));
    rejects("tex r8, t0, r15, r6", Some(0), out(3, 15, 2));
    rejects("visible r15, r0, r14, r6", Some(0), out(3, 14, 3));
    rejects("light r8, r11, r16, r4, r6, r0, r0", Some(0), out(3, 16, 1));
    rejects("if r16, @1\nendif", Some(0), out(1, 16, 1));
    // A broadcast source is one register.
    accepts("mov.1 r13, r6\nadd.3 r8, r0, r13.x");
    rejects("mov.1 r13, r6\nadd.3 r8, r0, r14", Some(1), out(3, 14, 3));
}

#[test]
fn register_classes() {
    let float = |reg| Reason::RegisterClass {
        reg,
        expected: RegType::Float,
    };
    let mask = |reg| Reason::RegisterClass {
        reg,
        expected: RegType::Mask,
    };
    rejects("add.1 r8, r14, r6", Some(0), float(14));
    rejects("add.3 r8, r12, r0", Some(0), float(14)); // the third register of r12..r14
    rejects("mov.1 r15, r6", Some(0), float(15));
    rejects("and r15, r14, r6", Some(0), mask(6));
    rejects("lt r8, r6, r7", Some(0), mask(8));
    rejects("sel.1 r8, r6, r6, r7", Some(0), mask(6));
    rejects("if r0, @1\nendif", Some(0), mask(0));
    rejects("m2f r8, r9", Some(0), mask(9));
    rejects("f2m r15, r14", Some(0), float(14));
    rejects("visible r8, r0, r0, r6", Some(0), mask(8));
}

#[test]
fn writes_to_constants() {
    rejects("mov.1 r6, r0", Some(0), Reason::WriteToConstant { reg: 6 });
    rejects("mov.3 r5, r0", Some(0), Reason::WriteToConstant { reg: 6 });
    rejects("nlights r7", Some(0), Reason::WriteToConstant { reg: 7 });
    rejects(
        "light r8, r11, r7, r4, r6, r0, r0",
        Some(0),
        Reason::WriteToConstant { reg: 7 },
    );
}

#[test]
fn texture_slot() {
    rejects(
        "tex r8, t1, r0, r6",
        Some(0),
        Reason::TextureOutOfRange { slot: 1, count: 1 },
    );
    accepts("tex r8, t0, r0, r6");
}

// ---- overlap -----------------------------------------------------------------------------

#[test]
fn destination_and_source_overlap() {
    let overlap = |dst, src| Reason::SourceOverlapsDestination { dst, src };
    let init = "mov.3 r8, r0\nmov.3 r11, r0\n";
    rejects(&format!("{init}add.3 r9, r8, r0"), Some(2), overlap(9, 8));
    rejects(&format!("{init}add.3 r8, r0, r9"), Some(2), overlap(8, 9));
    rejects(&format!("{init}add.3 r8, r0, r9.x"), Some(2), overlap(8, 9));
    rejects(&format!("{init}neg.2 r8, r8.x"), Some(2), overlap(8, 8));
    rejects(
        &format!("{init}mix.3 r9, r0, r0, r10"),
        Some(2),
        overlap(9, 10),
    );
    rejects(
        &format!("{init}faceforward.3 r9, r8, r0, r0"),
        Some(2),
        overlap(9, 8),
    );
    // Same first register, one component, or disjoint: fine.
    accepts(&format!(
        "{init}add.3 r8, r8, r8\nneg.1 r8, r8.x\nmad.3 r8, r11, r0.x, r8"
    ));
    // These read every source before writing.
    accepts(&format!(
        "{init}cross r9, r8, r10\nnorm.3 r9, r8\nreflect.3 r9, r8, r10\nrefract r9, r8, r10, r9\n\
         faceforward.3 r9, r0, r8, r10\ndot.3 r9, r8, r8\nlen.3 r9, r8\nnoise.3 r9, r8"
    ));
}

#[test]
fn light_destinations_must_not_overlap() {
    rejects(
        "light r8, r10, r13, r4, r6, r0, r0",
        Some(0),
        Reason::DestinationsOverlap {
            first: 8,
            second: 10,
        },
    );
    rejects(
        "light r8, r11, r10, r4, r6, r0, r0",
        Some(0),
        Reason::DestinationsOverlap {
            first: 8,
            second: 10,
        },
    );
    accepts("light r8, r11, r3, r4, r6, r0, r0");
}

// ---- control flow ------------------------------------------------------------------------

#[test]
fn if_else_targets() {
    let wrong = |operand, found, expected| Reason::WrongTarget {
        operand,
        found,
        expected,
    };
    accepts("if r14, @2\nmov.1 r8, r6\nelse @4\nmov.1 r8, r7\nendif\nmov.1 r9, r8");
    accepts("if r14, @1\nendif");
    rejects("if r14, @2\nendif", Some(0), wrong("else_pc", 2, 1));
    rejects(
        "if r14, @3\nelse @2\nendif",
        Some(0),
        wrong("else_pc", 3, 1),
    );
    rejects(
        "if r14, @2\nelse @2\nendif",
        Some(0),
        wrong("else_pc", 2, 1),
    );
    rejects("if r14, @1\nelse @3\nendif", Some(1), wrong("end_pc", 3, 2));
    rejects("if r14, @1\nelse @1\nendif", Some(1), wrong("end_pc", 1, 2));
}

#[test]
fn loop_targets() {
    let wrong = |operand, found, expected| Reason::WrongTarget {
        operand,
        found,
        expected,
    };
    accepts("loop 3, @2\nloopif r14, @2\nendloop @1");
    rejects(
        "loop 3, @3\nloopif r14, @2\nendloop @1",
        Some(0),
        wrong("end_pc", 3, 2),
    );
    rejects(
        "loop 3, @2\nloopif r14, @2\nendloop @0",
        Some(2),
        wrong("head_pc", 0, 1),
    );
    rejects(
        "loop 3, @2\nloopif r14, @2\nendloop @2",
        Some(2),
        wrong("head_pc", 2, 1),
    );
    rejects(
        "loop 3, @2\nloopif r14, @1\nendloop @1",
        Some(1),
        wrong("end_pc", 1, 2),
    );
    rejects(
        "loop 3, @2\nloopif r14, @5\nendloop @1",
        Some(1),
        wrong("end_pc", 5, 2),
    );
}

#[test]
fn unopened_and_mismatched_structures() {
    let unopened = |closer| Reason::Unopened { closer };
    rejects("else @1\nendif", Some(0), unopened("else"));
    rejects("endif", Some(0), unopened("endif"));
    rejects("loopif r14, @1", Some(0), unopened("loopif"));
    rejects(
        "if r14, @2\nloopif r14, @2\nendif",
        Some(1),
        unopened("loopif"),
    );
    rejects("endloop @0", Some(0), unopened("endloop"));
    rejects(
        "loop 1, @2\nloopif r14, @2\nendif",
        Some(2),
        Reason::WrongClose {
            closer: "endif",
            open: "loop",
            at: 0,
        },
    );
    rejects(
        "loop 1, @3\nloopif r14, @3\nelse @3\nendloop @1",
        Some(2),
        Reason::WrongClose {
            closer: "else",
            open: "loop",
            at: 0,
        },
    );
    rejects(
        "if r14, @1\nendloop @1",
        Some(1),
        Reason::WrongClose {
            closer: "endloop",
            open: "if",
            at: 0,
        },
    );
    rejects(
        "if r14, @1\nelse @3\nelse @3\nendif",
        Some(2),
        Reason::SecondElse { first: 1 },
    );
    rejects(
        "mov.1 r8, r6\nif r14, @2",
        Some(1),
        Reason::Unclosed { open: "if" },
    );
    rejects(
        "loop 2, @9\nloopif r14, @9\nif r14, @3\nendif",
        Some(0),
        Reason::Unclosed { open: "loop" },
    );
}

#[test]
fn loop_needs_exactly_one_top_level_loopif() {
    rejects("loop 3, @1\nendloop @1", Some(0), Reason::LoopWithoutLoopIf);
    rejects(
        "loop 3, @3\nloopif r14, @3\nloopif r14, @3\nendloop @1",
        Some(2),
        Reason::SecondLoopIf { first: 1 },
    );
    rejects(
        "loop 3, @4\nif r14, @3\nloopif r14, @4\nendif\nendloop @1",
        Some(2),
        Reason::LoopIfInsideIf { if_at: 1 },
    );
    rejects(
        "loop 3, @5\nif r14, @3\nelse @4\nloopif r14, @5\nendif\nendloop @1",
        Some(3),
        Reason::LoopIfInsideIf { if_at: 1 },
    );
    // An inner loop's loopif belongs to the inner loop; the outer one still needs its own.
    rejects(
        "loop 3, @4\nloop 2, @3\nloopif r14, @3\nendloop @2\nendloop @1",
        Some(0),
        Reason::LoopWithoutLoopIf,
    );
    accepts(
        "loop 3, @7\nloop 2, @3\nloopif r14, @3\nendloop @2\nif r14, @5\nendif\nloopif r14, @7\nendloop @1",
    );
}

#[test]
fn loop_bound_limit() {
    let at_limit = format!("loop {MAX_LOOP_ITERATIONS}, @2\nloopif r14, @2\nendloop @1");
    accepts(&at_limit);
    rejects(
        &format!(
            "loop {}, @2\nloopif r14, @2\nendloop @1",
            MAX_LOOP_ITERATIONS + 1
        ),
        Some(0),
        Reason::LoopBoundTooLarge {
            max: MAX_LOOP_ITERATIONS + 1,
        },
    );
    rejects(
        &format!("loop {}, @2\nloopif r14, @2\nendloop @1", u32::MAX),
        Some(0),
        Reason::LoopBoundTooLarge { max: u32::MAX },
    );
}

fn nested_ifs(depth: usize) -> Program {
    let mut p = program("");
    for i in 0..depth {
        p.code.push(Op::If {
            m: Reg(14),
            else_pc: (2 * depth - 1 - i) as u32,
        });
    }
    p.code.extend(std::iter::repeat_n(Op::EndIf {}, depth));
    p
}

#[test]
fn nesting_limit() {
    let v = verify(nested_ifs(MAX_NESTING_DEPTH)).unwrap();
    assert_eq!(v.max_depth(), MAX_NESTING_DEPTH);
    rejects_program(
        nested_ifs(MAX_NESTING_DEPTH + 1),
        Some(MAX_NESTING_DEPTH),
        Reason::NestingTooDeep,
    );
    // And the VM runs the deepest allowed nesting.
    let mut packet = Packet::new(&v, 8).unwrap();
    packet.lanes_mut(Reg(14)).fill(f32::from_bits(u32::MAX));
    Vm::new().run(&v, &mut packet, &mut TestHost::default());
}

#[test]
fn max_depth_counts_if_and_loop_frames() {
    assert_eq!(accepts("").max_depth(), 0);
    assert_eq!(
        accepts("if r14, @1\nendif\nif r14, @3\nendif").max_depth(),
        1
    );
    let v = accepts(
        "loop 2, @7\nloopif r14, @7\nif r14, @6\nloop 1, @5\nloopif r14, @5\nendloop @4\nendif\n\
         endloop @1",
    );
    assert_eq!(v.max_depth(), 3);
}

#[test]
fn cost_bound_is_the_sum_of_loop_multipliers() {
    // 0 mov (1) | 1 loop 3 (1) | 2 mov, 3 loopif, 4 mov, 5 endloop: 4 each | 6 mov (1)
    let v = accepts(
        "mov.1 r8, r6\nloop 3, @5\nadd.1 r8, r8, r6\nloopif r14, @5\nadd.1 r8, r8, r6\nendloop @2\nmov.1 r9, r8",
    );
    assert_eq!(v.cost_bound(), 1 + 1 + 4 * 4 + 1);
    // Nested: the inner body runs (2 + 1) * (4 + 1) times.
    let v = accepts(
        "loop 2, @6\nloopif r14, @6\nloop 4, @5\nloopif r14, @5\nmov.1 r8, r6\nendloop @3\nendloop @1",
    );
    // loop(1) + outer body: loopif, loop, endloop(6) at 3 each; inner: loopif, mov, endloop at 15.
    assert_eq!(v.cost_bound(), 1 + 3 * 3 + 15 * 3);
}

#[test]
fn weighted_cost_bound_weights_each_op_by_its_loop_multiplier() {
    let v = accepts(
        "loop 2, @6\nloopif r14, @6\nloop 4, @5\nloopif r14, @5\nmov.1 r8, r6\nendloop @3\nendloop @1",
    );
    assert_eq!(v.weighted_cost_bound(|_| 1), v.cost_bound());
    // Only the `mov` in the inner body, weighted 7: it runs (2 + 1) * (4 + 1) times.
    let movs = v.weighted_cost_bound(|op| if matches!(op, Op::Mov { .. }) { 7 } else { 0 });
    assert_eq!(movs, 7 * 15);
    assert_eq!(v.weighted_cost_bound(|_| u64::MAX), u64::MAX);
}

#[test]
fn cost_limit() {
    let big = MAX_LOOP_ITERATIONS;
    let two = format!(
        "loop {big}, @6\nloopif r14, @6\nloop {big}, @5\nloopif r14, @5\nmov.1 r8, r6\nendloop @3\nendloop @1"
    );
    let p = program(&two);
    let e = verify(p).unwrap_err();
    assert_eq!(e.op, None);
    let Reason::CostTooHigh { bound } = e.reason else {
        panic!("{e}")
    };
    let m = big as u64 + 1;
    assert_eq!(bound, 1 + 3 * m + 3 * m * m);
    assert!(bound > MAX_COST);
    // Just under the limit: the inner loop's three ops run m * (k + 1) times.
    let k = (MAX_COST - 1 - 3 * m) / (3 * m) - 1;
    let under = format!(
        "loop {big}, @6\nloopif r14, @6\nloop {k}, @5\nloopif r14, @5\nmov.1 r8, r6\nendloop @3\nendloop @1"
    );
    let v = accepts(&under);
    assert!(v.cost_bound() <= MAX_COST, "{}", v.cost_bound());
    let over = format!(
        "loop {big}, @6\nloopif r14, @6\nloop {}, @5\nloopif r14, @5\nmov.1 r8, r6\nendloop @3\nendloop @1",
        k + 1
    );
    let e = verify(program(&over)).unwrap_err();
    assert!(matches!(e.reason, Reason::CostTooHigh { .. }), "{e}");
}

// ---- definite assignment -----------------------------------------------------------------

#[test]
fn temporaries_must_be_written_before_read() {
    let uninit = |reg| Reason::UninitializedRead { reg };
    rejects("add.1 r8, r9, r6", Some(0), uninit(9));
    rejects("mov.1 r8, r6\nadd.3 r11, r8, r0", Some(1), uninit(9));
    rejects("mov.1 r8, r6\nadd.3 r9, r8.x, r13.x", Some(1), uninit(13));
    rejects("and r15, r15, r14", Some(0), uninit(15));
    rejects("if r15, @1\nendif", Some(0), uninit(15));
    rejects(
        "loop 1, @2\nloopif r15, @2\nendloop @1",
        Some(1),
        uninit(15),
    );
    // An op reads its sources before it writes its destination.
    rejects("add.1 r8, r8, r6", Some(0), uninit(8));
    accepts("mov.3 r8, r0\nadd.3 r8, r8, r0\nnot r15, r14\nand r15, r15, r14");
}

#[test]
fn written_only_fields_are_not_inputs() {
    rejects(
        "add.3 r3, r3, r0",
        Some(0),
        Reason::FieldNotMarkedRead {
            field: "C".into(),
            reg: 3,
        },
    );
    accepts("mov.3 r3, r0\nadd.3 r3, r3, r0");
    // Marked read, it is an input.
    let mut p = program("add.3 r3, r3, r0");
    p.fields[1].read = true;
    assert!(verify(p).is_ok());
}

#[test]
fn assignment_through_if() {
    let uninit = |reg| Reason::UninitializedRead { reg };
    // Only the then part writes r8.
    rejects(
        "if r14, @2\nmov.1 r8, r6\nendif\nmov.1 r9, r8",
        Some(3),
        uninit(8),
    );
    rejects(
        "if r14, @2\nmov.1 r8, r6\nelse @4\nmov.1 r9, r6\nendif\nmov.1 r10, r8",
        Some(5),
        uninit(8),
    );
    // Both parts write r8; inside the then part the write counts right away.
    accepts("if r14, @2\nmov.1 r8, r6\nelse @5\nmov.1 r8, r7\nmov.1 r9, r8\nendif\nmov.1 r10, r8");
    accepts("if r14, @3\nmov.1 r8, r6\nmov.1 r9, r8\nendif");
    // The else part starts from the state before the if.
    rejects(
        "if r14, @2\nmov.1 r8, r6\nelse @4\nmov.1 r9, r8\nendif",
        Some(3),
        uninit(8),
    );
    // Writes before the if count everywhere.
    accepts("mov.1 r8, r6\nif r14, @3\nmov.1 r9, r8\nelse @4\nendif\nmov.1 r9, r8");
}

#[test]
fn assignment_through_loops() {
    let uninit = |reg| Reason::UninitializedRead { reg };
    // Written after the loopif: the body may never run.
    rejects(
        "loop 3, @3\nloopif r14, @3\nmov.1 r8, r6\nendloop @1\nmov.1 r9, r8",
        Some(4),
        uninit(8),
    );
    // Written before the loopif: it runs once for every lane that enters the loop.
    accepts("loop 3, @3\nmov.1 r8, r6\nloopif r14, @3\nendloop @1\nmov.1 r9, r8");
    // A value carried around the loop must exist at entry.
    rejects(
        "loop 3, @4\nadd.1 r9, r8, r6\nloopif r14, @4\nmov.1 r8, r6\nendloop @1",
        Some(1),
        uninit(8),
    );
    accepts("mov.1 r8, r6\nloop 3, @5\nadd.1 r9, r8, r6\nloopif r14, @5\nmov.1 r8, r9\nendloop @2");
    // Inside the body, writes count for later ops of the same iteration.
    accepts("loop 3, @4\nloopif r14, @4\nmov.1 r8, r6\nmov.1 r9, r8\nendloop @1");
}

// ---- running verified programs -----------------------------------------------------------

#[test]
fn a_bounded_loop_computes_and_ends() {
    // r8 = 0, r9 = 0; loop at most 10: m = r9 < P.x; loopif m; r8 += 2; r9 += 1.
    let v = accepts(
        "sub.1 r8, r6, r6\nsub.1 r9, r6, r6\nloop 10, @7\nlt r15, r9, r0\nloopif r15, @7\n\
         add.1 r8, r8, r7\nadd.1 r9, r9, r6\nendloop @3\nmov.1 r3, r8",
    );
    let mut packet = Packet::new(&v, 8).unwrap();
    let xs = [0.0, 1.0, 1.5, 2.0, 3.0, 100.0, -1.0, f32::NAN];
    packet.lanes_mut(Reg(0)).copy_from_slice(&xs);
    Vm::new().run(&v, &mut packet, &mut TestHost::default());
    // r9 counts by 0.5 while below x, at most 10 times (the bound): r8 = 2 * iterations.
    let expect = [0.0, 4.0, 6.0, 8.0, 12.0, 20.0, 0.0, 0.0];
    assert_eq!(packet.lanes(Reg(3)), &expect);
}

#[test]
fn short_vector_ops_on_the_last_registers_stay_in_bounds() {
    // `norm.1`/`reflect.1` on the last float registers: the interpreter must read one
    // component, not four (this panicked before interp's `vec` honoured the shape).
    let p: Program = ".regs 3\n.const r0 -3.0\nnorm.1 r2, r0\nreflect.1 r1, r0, r2\nnorm.2 r1, r1"
        .parse()
        .unwrap();
    let v = verify(p).unwrap();
    let mut packet = Packet::new(&v, 8).unwrap();
    Vm::new().run(&v, &mut packet, &mut TestHost::default());
    // norm.1 gives -1, reflect.1 gives -3 - 2 * 3 * -1 = 3, norm.2 normalizes (3, -1).
    let (x, y) = (packet.lanes(Reg(1))[0], packet.lanes(Reg(2))[0]);
    assert!((x - 3.0 / 10f32.sqrt()).abs() < 1e-6 && (y + 1.0 / 10f32.sqrt()).abs() < 1e-6);
}

/// Up to two random lights and maybe an occluder, logging every call's inputs.
fn test_host(t: &mut common::Tape) -> Recorder<TestHost> {
    let mut inner = TestHost::default();
    for _ in 0..t.below(3) {
        inner.lights.push(TestLight {
            position: [common::value(t), 1.0, common::value(t)],
            intensity: [1.0, 0.5, common::value(t)],
        });
    }
    if t.chance(50) {
        inner.occluder_y = Some(0.5);
    }
    Recorder::new(inner)
}

/// Outcome counts of [`check_program`], for the coverage test.
#[derive(Default, Debug)]
struct Outcomes {
    rejected: usize,
    ran: usize,
    /// Programs that ran with an `if`, a `loop`, a host call.
    with_if: usize,
    with_loop: usize,
    with_host: usize,
    ops: usize,
}

/// Verifies `p`; if it passes, runs it twice on packets with the same inputs but different
/// leftovers in every register that is not an input, and checks that the input/output
/// fields and every host call agree (definite assignment makes results deterministic).
fn check_program(p: Program, t: &mut common::Tape, outcomes: &mut Outcomes) {
    let Ok(v) = verify(p) else {
        outcomes.rejected += 1;
        return;
    };
    outcomes.ran += 1;
    let p = v.program();
    outcomes.ops += p.code.len();
    outcomes.with_if += p.code.iter().any(|op| matches!(op, Op::If { .. })) as usize;
    outcomes.with_loop += p.code.iter().any(|op| matches!(op, Op::Loop { .. })) as usize;
    outcomes.with_host += (p.services() != poxel_vm::Services::NONE) as usize;
    let width = if t.chance(50) { 16 } else { 8 };
    let len = if t.chance(30) {
        t.below(width + 1)
    } else {
        width
    };
    let is_input = |r: usize| {
        p.consts.iter().any(|c| c.0.index() == r)
            || p.fields
                .iter()
                .any(|f| f.read && (f.reg.index()..f.reg.index() + f.ty.components()).contains(&r))
    };
    let inputs: Vec<Vec<f32>> = (0..p.regs.len())
        .map(|_| (0..width).map(|_| common::value(t)).collect())
        .collect();
    let seed = t.next();
    let mut vm = Vm::new();
    let mut results = Vec::new();
    for run in 0..2u32 {
        let mut packet = Packet::new(&v, width).unwrap();
        packet.set_len(len).unwrap();
        let mut garbage = seed ^ run.wrapping_mul(0x9e3779b9) ^ 1;
        for (r, lanes) in inputs.iter().enumerate() {
            let consts = p.consts.iter().any(|c| c.0.index() == r);
            if consts {
                continue; // filled by `bind`
            }
            for (lane, x) in packet.lanes_mut(Reg(r as u16)).iter_mut().enumerate() {
                *x = if is_input(r) {
                    lanes[lane]
                } else {
                    garbage ^= garbage << 13;
                    garbage ^= garbage >> 17;
                    garbage ^= garbage << 5;
                    f32::from_bits(garbage)
                };
            }
        }
        let mut host = test_host(&mut common::Tape::new(&[seed, seed >> 3, seed >> 7]));
        vm.run(&v, &mut packet, &mut host);
        let fields: Vec<Vec<u32>> = p
            .fields
            .iter()
            .filter(|f| f.read)
            .flat_map(|f| f.reg.index()..f.reg.index() + f.ty.components())
            .map(|r| {
                packet.lanes(Reg(r as u16))[..len]
                    .iter()
                    .map(|x| x.to_bits())
                    .collect()
            })
            .collect();
        results.push((fields, host.log));
    }
    assert_eq!(results[0], results[1], "results depend on leftovers:\n{p}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 5000, ..ProptestConfig::default() })]

    /// Random bytecode is rejected, or runs without panicking and deterministically.
    #[test]
    fn random_bytecode_is_rejected_or_runs(tape in proptest::collection::vec(any::<u32>(), 0..600)) {
        let mut t = common::Tape::new(&tape);
        let p = common::program(&mut t);
        check_program(p, &mut t, &mut Outcomes::default());
    }
}

/// The generator reaches both outcomes often (so the property test is not vacuous), and the
/// verifier's rejections cover many different reasons.
#[test]
fn random_programs_cover_both_outcomes() {
    let mut outcomes = Outcomes::default();
    let mut reasons = std::collections::BTreeSet::new();
    let mut state = 0x1234_5678_9abc_def0u64;
    // 2500 programs: enough for every outcome now that the table has the MaterialX noises.
    for _ in 0..2500 {
        let tape: Vec<u32> = (0..600)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (state >> 33) as u32
            })
            .collect();
        let mut t = common::Tape::new(&tape);
        let p = common::program(&mut t);
        if let Err(e) = verify(p.clone()) {
            reasons.insert(
                format!("{:?}", e.reason)
                    .split([' ', '{'])
                    .next()
                    .unwrap()
                    .to_string(),
            );
        }
        check_program(p, &mut t, &mut outcomes);
    }
    eprintln!("{outcomes:?} {} reasons", reasons.len());
    assert!(outcomes.ran > 600, "{outcomes:?}");
    assert!(
        outcomes.with_if > 150 && outcomes.with_loop > 150 && outcomes.with_host > 150,
        "{outcomes:?}"
    );
    assert!(outcomes.ops > 12 * outcomes.ran, "{outcomes:?}");
    assert!(outcomes.rejected > 300, "{outcomes:?}");
    assert!(reasons.len() >= 15, "{reasons:?}");
}
