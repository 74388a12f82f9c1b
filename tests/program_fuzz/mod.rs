//! The program-text fuzzer behind `poxel verify` and `poxel disasm`: texts mutated from real
//! programs (every std shader and material compiled at -O0 and -O2, printed in the VM's text
//! format) go through the path the commands take — parse with lines, verify — and every
//! program the verifier accepts runs on the VM twice, from fresh packets, with extreme inputs.
//!
//! A case fails if anything panics, if a verified program's two runs differ in any bit, or if
//! the canonical text of a parsed program does not parse back to the same program.
//! `tests/fuzz_programs.rs` runs 20 000 cases in CI; `cargo bench --bench
//! fuzz_programs [-- CASES]` runs as many as asked.

use poxel_compiler::Session;
use poxel_optimizer::{Level, Options};
use poxel_vm::text::parse_program_with_lines;
use poxel_vm::{verify, FieldType, Op, Packet, TestHost, TestLight, Vm};

/// Programs whose worst case is above this many op runs per packet parse and verify but are
/// not run (a verified program may legally take 2^32 op runs; the fuzzer has more cases to do).
pub const MAX_RUN_COST: u64 = 200_000;

/// xorshift64: the fuzzer's own deterministic random numbers.
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 bits.
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    /// Uniform in `0..n` (0 for `n == 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// The seed texts: every std shader whose parameters all have defaults, at -O0 and -O2.
pub fn corpus() -> Vec<String> {
    let session = Session::new();
    let mut out = Vec::new();
    for (name, _) in session.std_shaders() {
        for level in [Level::O0, Level::O2] {
            if let Ok(c) = poxel_optimizer::compile(&session, &name, &[], &Options::level(level)) {
                out.push(c.program.to_string());
            }
        }
    }
    out
}

/// Numbers a mutation writes into a program: boundaries of the verifier's limits and of f32.
const NUMBERS: &[&str] = &[
    "0",
    "1",
    "2",
    "3",
    "7",
    "63",
    "64",
    "65535",
    "65536",
    "65537",
    "4294967295",
    "-1",
    "1e38",
    "inf",
    "-0.0",
    "NaN",
    "0x7fc00001",
    "1e-45",
];

/// One random edit of `text`.
fn mutate(text: &str, rng: &mut Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    if lines.is_empty() {
        return String::from(".regs 1");
    }
    let i = rng.below(lines.len());
    match rng.below(9) {
        0 => {
            lines.remove(i);
        }
        1 => {
            let l = lines[i].clone();
            lines.insert(rng.below(lines.len() + 1), l);
        }
        2 => {
            let j = rng.below(lines.len());
            lines.swap(i, j);
        }
        3..=5 => {
            // Replace one number (a register, a label, a loop bound, a constant).
            let line = &lines[i];
            let spans: Vec<(usize, usize)> = number_spans(line);
            if let Some(&(a, b)) = spans.get(rng.below(spans.len())) {
                let n = if rng.below(2) == 0 {
                    NUMBERS[rng.below(NUMBERS.len())].to_string()
                } else {
                    let old: i64 = line[a..b].parse().unwrap_or(0);
                    (old + rng.below(5) as i64 - 2).max(0).to_string()
                };
                lines[i] = format!("{}{n}{}", &line[..a], &line[b..]);
            }
        }
        6 => {
            // Another mnemonic in the same place.
            let m = Op::MNEMONICS[rng.below(Op::MNEMONICS.len())];
            let line = lines[i].clone();
            if let Some((head, rest)) = line.split_once(": ") {
                let (op, tail) = rest.split_once([' ', '.']).unwrap_or((rest, ""));
                let sep = &rest[op.len()..(op.len() + 1).min(rest.len())];
                lines[i] = format!("{head}: {m}{sep}{tail}");
            }
        }
        7 => {
            // A directive or op line out of place.
            let extra = [
                ".regs 3",
                ".mask r0",
                ".field C color r0 write",
                ".const r1 0.5",
                ".texture t0 \"x.png\"",
                "endif",
                "else @0",
                "endloop @0",
                "loop 2, @0",
                "loopif r0, @0",
                ".poxel 1",
                "\"",
                "\u{0}",
                "9999999999999999999: mov.1 r0, r0",
            ];
            lines.insert(i, extra[rng.below(extra.len())].to_string());
        }
        _ => {
            // Cut the text short: after a whole line, or anywhere (on a character boundary).
            if rng.below(2) == 0 {
                lines.truncate(i);
                return lines.join("\n");
            }
            let joined = lines.join("\n");
            let mut cut = rng.below(joined.len() + 1);
            while !joined.is_char_boundary(cut) {
                cut -= 1;
            }
            return joined[..cut].to_string();
        }
    }
    lines.join("\n")
}

/// Byte ranges of the decimal numbers in `line`.
fn number_spans(line: &str) -> Vec<(usize, usize)> {
    let b = line.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let start = i;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
            out.push((start, i));
        } else {
            i += 1;
        }
    }
    out
}

/// What the cases did.
#[derive(Debug, Default)]
pub struct Tally {
    /// Cases run.
    pub cases: u64,
    /// Texts with a syntax error.
    pub syntax_errors: u64,
    /// Texts that parsed but the verifier rejected.
    pub rejected: u64,
    /// Programs verified and run.
    pub ran: u64,
    /// Programs verified but too costly to run.
    pub too_costly: u64,
}

/// Runs one case: a corpus text mutated 1–3 times through parse, verify and (if verified)
/// two runs. Panics on a failure.
pub fn run_case(corpus: &[String], rng: &mut Rng, tally: &mut Tally) {
    tally.cases += 1;
    let mut text = corpus[rng.below(corpus.len())].clone();
    for _ in 0..1 + rng.below(3) {
        text = mutate(&text, rng);
    }
    let parsed = match parse_program_with_lines(&text) {
        Ok(p) => p,
        Err(e) => {
            assert!(e.line >= 1 && e.line <= text.lines().count().max(1), "{e}");
            tally.syntax_errors += 1;
            return;
        }
    };
    assert_eq!(parsed.op_lines.len(), parsed.program.code.len());
    assert_eq!(parsed.prologue_lines.len(), parsed.program.prologue.len());
    let canonical = parsed.program.to_string();
    let reparsed = parse_program_with_lines(&canonical).expect("canonical text parses");
    assert_eq!(
        reparsed.program.to_string(),
        canonical,
        "canonical text is a fixed point"
    );
    let verified = match verify(parsed.program.clone()) {
        Ok(v) => v,
        Err(e) => {
            if e.op.is_some() {
                assert!(
                    parsed.line_of_error(&e).is_some(),
                    "{e} names no op of the program"
                );
            }
            tally.rejected += 1;
            return;
        }
    };
    if verified.cost_bound() > MAX_RUN_COST {
        tally.too_costly += 1;
        return;
    }
    let width = [8, 16, 64][rng.below(3)];
    let seed = rng.next();
    let run = || {
        let mut inputs = Rng(seed | 1);
        let mut packet = Packet::new(&verified, width).expect("a supported width");
        let mut host = TestHost::default();
        for _ in 0..inputs.below(3) {
            host.lights.push(TestLight {
                position: [extreme(&mut inputs), 1.0, extreme(&mut inputs)],
                intensity: [1.0, extreme(&mut inputs).abs(), 0.5],
            });
        }
        for field in verified.program().fields.iter().filter(|f| f.read) {
            for lane in 0..width {
                let value: Vec<f32> = (0..field.ty.components())
                    .map(|_| match field.ty {
                        FieldType::Bool => {
                            f32::from_bits(if inputs.below(2) == 0 { 0 } else { u32::MAX })
                        }
                        _ => extreme(&mut inputs),
                    })
                    .collect();
                packet.set(field, lane, &value);
            }
        }
        Vm::new().run(&verified, &mut packet, &mut host);
        packet
            .registers()
            .iter()
            .map(|x| x.to_bits())
            .collect::<Vec<u32>>()
    };
    assert_eq!(run(), run(), "a verified program is deterministic");
    tally.ran += 1;
}

/// An input value: ordinary, tiny, huge, zero of either sign, or non-finite.
fn extreme(rng: &mut Rng) -> f32 {
    match rng.below(10) {
        0 => f32::NAN,
        1 => f32::INFINITY,
        2 => -0.0,
        3 => 1e-40,
        4 => 3e38,
        _ => (rng.next() >> 40) as f32 / (1u64 << 24) as f32 * 4.0 - 2.0,
    }
}
