//! The long program-text fuzz run: `cargo bench --bench fuzz_programs [-- CASES [SEED]]`
//! (default 100 000 cases). Any panic is a failure; the tally is printed.

#[path = "../tests/program_fuzz/mod.rs"]
mod program_fuzz;

use program_fuzz::{corpus, run_case, Rng, Tally};
use std::time::Instant;

fn main() {
    let numbers: Vec<u64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let cases = numbers.first().copied().unwrap_or(100_000);
    let seed = numbers.get(1).copied().unwrap_or(0x005e_ed0f_f022);
    let corpus = corpus();
    let mut rng = Rng(seed | 1);
    let mut tally = Tally::default();
    let start = Instant::now();
    for _ in 0..cases {
        run_case(&corpus, &mut rng, &mut tally);
    }
    println!(
        "{cases} cases from {} seed programs in {:.1} s: {tally:?}",
        corpus.len(),
        start.elapsed().as_secs_f64()
    );
}
