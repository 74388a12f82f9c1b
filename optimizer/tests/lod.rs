//! The `-O3` level-of-detail decision for fbm: octaves finer than the error budget are dropped,
//! and the error that adds stays within the budget.

use poxel_compiler::Session;
use poxel_optimizer::passes::approximate::fbm_octaves_within;
use poxel_optimizer::{compile, Level, Options};

#[test]
fn octaves_are_dropped_only_when_the_budget_allows() {
    // The default budget needs every octave up to the VM's 16.
    assert_eq!(fbm_octaves_within(5.0, 1e-5), None);
    assert_eq!(fbm_octaves_within(16.0, 1e-5), None);
    // 1.04 · (2^-4 − 2^-5) = 0.0325 ≤ 0.05 < 1.04 · (2^-3 − 2^-5).
    assert_eq!(fbm_octaves_within(5.0, 0.05), Some(4.0));
    assert_eq!(fbm_octaves_within(8.0, 0.01), Some(7.0));
    assert_eq!(fbm_octaves_within(0.0, 1.0), None);
    assert_eq!(fbm_octaves_within(f32::NAN, 1.0), None);
    // The VM clamps to 16 octaves; so does the decision.
    assert_eq!(
        fbm_octaves_within(40.0, 0.01),
        fbm_octaves_within(16.0, 0.01)
    );
}

#[test]
fn the_dropped_octaves_change_fbm_by_at_most_the_budget() {
    // Pseudo-random points over a wide range, in 1, 2 and 3 dimensions.
    let mut state = 0x9e37_79b9_u32;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        (state as f32 / u32::MAX as f32 - 0.5) * 200.0
    };
    for (n, budget) in [(5.0, 0.05), (8.0, 0.01), (16.0, 1e-3), (3.0, 0.3)] {
        let m = fbm_octaves_within(n, budget).expect("the budget allows dropping octaves");
        let mut worst = 0.0f32;
        for _ in 0..50_000 {
            let p = [next(), next(), next()];
            for dims in 1..=3 {
                let d = poxel_vm::noise::fbm(p, dims, n) - poxel_vm::noise::fbm(p, dims, m);
                worst = worst.max(d.abs());
            }
        }
        assert!(worst <= budget, "fbm({n}) vs fbm({m}): {worst} > {budget}");
    }
}

#[test]
fn o3_uses_fewer_octaves_only_within_a_loose_budget() {
    let mut s = Session::new();
    s.add_source("lod.pxl", "material m = marble() >> shadowed(lambert());")
        .unwrap();
    let fbm_octaves = |budget: f32| {
        let options = Options {
            error_budget: budget,
            ..Options::level(Level::O3)
        };
        let c = compile(&s, "m", &[], &options).unwrap();
        let text = c.program.to_string();
        // The octave count is the constant register read by the fbm op.
        let line = text
            .lines()
            .find(|l| l.contains(": fbm"))
            .expect("an fbm op");
        let reg = line.rsplit(", ").next().unwrap().trim().to_string();
        let konst = text
            .lines()
            .find(|l| l.starts_with(&format!(".const {reg} ")))
            .expect("the octave count is a constant");
        konst.rsplit(' ').next().unwrap().parse::<f32>().unwrap()
    };
    assert_eq!(fbm_octaves(1e-5), 5.0);
    assert_eq!(fbm_octaves(0.05), 4.0);
}
