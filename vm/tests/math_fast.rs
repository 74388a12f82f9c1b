//! Measured error of the fast (`-O3`) approximations against an `f64` reference; the bounds
//! asserted here are the ones documented on each function and in `docs/math.md`.

use poxel_vm::math;

struct Rng(u64);
impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f32 {
        let unit = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        (lo + (hi - lo) * unit) as f32
    }
}

/// Max absolute error of `f` against `reference` over n uniform samples in [lo, hi].
fn max_abs(f: fn(f32) -> f32, reference: fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> f64 {
    let mut rng = Rng(lo.to_bits() ^ hi.to_bits());
    (0..n)
        .map(|_| rng.uniform(lo, hi))
        .map(|x| (f(x) as f64 - reference(x as f64)).abs())
        .fold(0.0, f64::max)
}

/// Max relative error over n uniform samples in [lo, hi].
fn max_rel(f: fn(f32) -> f32, reference: fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> f64 {
    let mut rng = Rng(lo.to_bits() ^ hi.to_bits() ^ 1);
    (0..n)
        .map(|_| rng.uniform(lo, hi))
        .map(|x| {
            let want = reference(x as f64);
            ((f(x) as f64 - want) / want).abs()
        })
        .fold(0.0, f64::max)
}

const N: usize = 400_000;

#[test]
fn fast_sin_cos_absolute_error() {
    for (name, f, reference) in [
        (
            "fast_sin",
            math::fast_sin as fn(f32) -> f32,
            f64::sin as fn(f64) -> f64,
        ),
        ("fast_cos", math::fast_cos, f64::cos),
    ] {
        let near = max_abs(f, reference, -100.0, 100.0, N);
        let far = max_abs(f, reference, -1e4, 1e4, N);
        println!("{name}: max abs {near:.3e} on |x| ≤ 100, {far:.3e} on |x| ≤ 1e4");
        assert!(near <= 1.5e-7, "{name} {near:e}");
        assert!(far <= 2e-7, "{name} {far:e}");
        // Always within [−1, 1], even where the reduction has lost all accuracy.
        let mut rng = Rng(5);
        for _ in 0..10_000 {
            let x = f32::from_bits(rng.next_u64() as u32);
            let y = f(x);
            assert!(
                !x.is_finite() || (-1.0..=1.0).contains(&y),
                "{name}({x:e}) = {y}"
            );
        }
        assert!(f(f32::INFINITY).is_nan() && f(f32::NAN).is_nan());
    }
}

#[test]
fn fast_exp_relative_error() {
    let normal = max_rel(math::fast_exp, f64::exp, -87.3, 88.7, N);
    let small = max_rel(math::fast_exp, f64::exp, -10.0, 10.0, N);
    println!("fast_exp: max rel {normal:.3e} on [-87.3, 88.7], {small:.3e} on [-10, 10]");
    assert!(normal <= 1.3e-7, "{normal:e}");
    assert_eq!(math::fast_exp(0.0), 1.0);
    assert_eq!(math::fast_exp(89.0), f32::INFINITY);
    assert_eq!(math::fast_exp(f32::INFINITY), f32::INFINITY);
    assert_eq!(math::fast_exp(-f32::INFINITY), 0.0);
    assert_eq!(math::fast_exp(-104.0), 0.0);
    assert!(math::fast_exp(f32::NAN).is_nan());
    // Subnormal results keep the relative error until the final rounding to the subnormal grid.
    let x = -100.0f32;
    let want = (x as f64).exp();
    assert!((math::fast_exp(x) as f64 - want).abs() <= 2f64.powi(-149));
}

#[test]
fn fast_log_error() {
    let near_one = max_abs(math::fast_log, f64::ln, 0.5, 2.0, N);
    let wide = max_rel(math::fast_log, f64::ln, 2.0, 1e30, N);
    let tiny = max_rel(math::fast_log, f64::ln, 1e-38, 0.5, N);
    println!("fast_log: max abs {near_one:.3e} on [0.5, 2]; max rel {wide:.3e} on [2, 1e30], {tiny:.3e} on [1e-38, 0.5]");
    assert!(near_one <= 7e-8, "{near_one:e}");
    assert!(wide <= 1.3e-7 && tiny <= 1.3e-7, "{wide:e} {tiny:e}");
    // Subnormal inputs.
    let d = f32::from_bits(12345);
    assert!(((math::fast_log(d) as f64 - (d as f64).ln()) / (d as f64).ln()).abs() < 2.5e-7);
    assert_eq!(math::fast_log(0.0), f32::NEG_INFINITY);
    assert_eq!(math::fast_log(f32::INFINITY), f32::INFINITY);
    assert!(math::fast_log(-1.0).is_nan() && math::fast_log(f32::NAN).is_nan());
}

#[test]
fn fast_pow_relative_error() {
    let mut rng = Rng(17);
    let (mut worst, mut worst_vs_bound): (f64, f64) = (0.0, 0.0);
    for _ in 0..N {
        let a = 10f64.powf(rng.uniform(-3.0, 3.0) as f64) as f32;
        let b = rng.uniform(-8.0, 8.0);
        let want = (a as f64).powf(b as f64);
        if want.abs() < f32::MIN_POSITIVE as f64 || want > f32::MAX as f64 {
            continue;
        }
        let got = math::fast_pow(a, b) as f64;
        let rel = ((got - want) / want).abs();
        worst = worst.max(rel);
        // The documented bound: 3e-7 + 1.5e-7·|b·ln a|.
        let bound = 3e-7 + 1.5e-7 * (b as f64 * (a as f64).ln()).abs();
        worst_vs_bound = worst_vs_bound.max(rel / bound);
    }
    println!("fast_pow: max rel {worst:.3e} for a in [1e-3, 1e3], b in [-8, 8]; {worst_vs_bound:.3} of the bound");
    assert!(worst <= 4.5e-6, "{worst:e}");
    assert!(worst_vs_bound <= 1.0, "{worst_vs_bound}");
    assert_eq!(math::fast_pow(-2.0, 3.0), -8.0);
}
