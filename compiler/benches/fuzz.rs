//! The long fuzz run (the CI property tests run a few thousand cases): 100 000 random and
//! mutated sources through the whole compiler; any panic fails. `cargo bench -p
//! poxel-compiler --bench fuzz [-- CASES]`.

use poxel_compiler::{codegen, Session};
use std::time::Instant;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const TOKENS: &[&str] = &[
    "shader ",
    "material ",
    "let ",
    "if ",
    " then ",
    " else ",
    "while ",
    " max 4 ",
    " do ",
    "(",
    ")",
    "{",
    "}",
    ",",
    ";",
    ":",
    ".",
    "=",
    "+=",
    ">>",
    "+",
    "*",
    "<",
    "1",
    "2.5",
    "\"t.png\"",
    "C",
    "kd",
    "N",
    "uv",
    "x",
    "lambert()",
    "shadowed(",
    "mirror(",
    "float",
    "color(",
    "each_light(",
    "\n",
];

fn main() {
    let cases: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(100_000);
    let seeds: Vec<String> = poxel_compiler::stdlib::FILES
        .iter()
        .map(|(_, t)| t.replace("shader ", "shader u_"))
        .chain([
            "material m = shadowed(lambert() >> phong(exponent: 20.0)) >> mirror(0.1);".to_string(),
            "material m = mtl_material(kd: color(0.5)) >> mtl_texture(\"a.png\") >> mtl_illum(4);"
                .to_string(),
        ])
        .collect();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let start = Instant::now();
    let (mut accepted, mut programs) = (0, 0);
    let base = Session::new();
    for _ in 0..cases {
        let mut b = seeds[rng.below(seeds.len())].as_bytes().to_vec();
        for _ in 0..1 + rng.below(5) {
            let len = b.len().max(1);
            let at = rng.below(len);
            match rng.below(4) {
                0 => {
                    let end = (at + rng.below(40)).min(b.len());
                    if at < end {
                        b.drain(at..end);
                    }
                }
                1 => {
                    let t = TOKENS[rng.below(TOKENS.len())];
                    b.splice(at..at, t.bytes());
                }
                2 if !b.is_empty() => {
                    let i = at.min(b.len() - 1);
                    b[i] = rng.next() as u8;
                }
                _ => {
                    let end = (at + rng.below(100)).min(b.len());
                    let piece = b[at.min(end)..end].to_vec();
                    b.splice(at..at, piece);
                }
            }
        }
        let mut s = base.clone();
        if s.add_bytes("fuzz.pxl", &b).is_ok() {
            accepted += 1;
            let names: Vec<String> = s
                .user_files()
                .flat_map(|(_, items)| items.iter())
                .filter_map(|i| match i {
                    poxel_compiler::ast::Item::Material { name, .. } => Some(name.name.clone()),
                    poxel_compiler::ast::Item::Shader(d) => Some(d.name.name.clone()),
                    _ => None,
                })
                .collect();
            for n in names {
                if let Ok(f) = s.lower(&n, &[]) {
                    if let Err(e) = poxel_vm::verify(codegen(&f)) {
                        panic!(
                            "invalid program for {n}: {e}\n{f}\nsource:\n{}",
                            String::from_utf8_lossy(&b)
                        );
                    }
                    programs += 1;
                }
            }
        }
    }
    println!(
        "fuzz: {cases} cases, {accepted} accepted, {programs} programs verified, {:.1} s, no panic",
        start.elapsed().as_secs_f64()
    );
}
