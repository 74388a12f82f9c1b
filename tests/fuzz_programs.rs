//! The program-text fuzzer (`program_fuzz`), 20 000 cases: mutated programs through
//! parse, verify and run never panic, and every verified one runs deterministically.

mod program_fuzz;

use program_fuzz::{corpus, run_case, Rng, Tally};

#[test]
fn mutated_programs_are_rejected_or_run_deterministically() {
    let corpus = corpus();
    assert!(corpus.len() >= 40, "{} seed programs", corpus.len());
    let mut rng = Rng(0x005e_ed0f_f022);
    let mut tally = Tally::default();
    for _ in 0..20_000 {
        run_case(&corpus, &mut rng, &mut tally);
    }
    // The mutations reach every outcome, so each path is exercised.
    assert!(tally.syntax_errors > 1000, "{tally:?}");
    assert!(tally.rejected > 1000, "{tally:?}");
    assert!(tally.ran > 1000, "{tally:?}");
}
