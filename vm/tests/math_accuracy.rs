//! Accuracy of the lane math kernels against an `f64` reference (std's `f64` functions), exact
//! special values, and bit-identity of scalar, lane, SSE2 and AVX2 versions.
//!
//! `cargo test -p poxel-vm --test math_accuracy -- --ignored --nocapture` runs the dense sweep
//! that produced the table in `docs/math.md`.

use poxel_vm::math;

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

/// SplitMix64: a tiny deterministic generator.
struct Rng(u64);
impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f32 {
        (lo + (hi - lo) * self.unit()) as f32
    }
    /// Any finite f32, log-uniform over magnitudes (random bit pattern).
    fn finite_bits(&mut self) -> f32 {
        loop {
            let x = f32::from_bits(self.next_u64() as u32);
            if x.is_finite() {
                return x;
            }
        }
    }
}

/// Spacing of f32 values at the magnitude of `w` (2^-149 in the subnormal range).
fn f32_ulp_at(w: f64) -> f64 {
    let a = w.abs();
    if a < f32::MIN_POSITIVE as f64 {
        return 2f64.powi(-149);
    }
    let e = ((a.to_bits() >> 52) as i32) - 1023;
    2f64.powi(e - 23)
}

/// Error of `got` in f32 ulps of the exact value `want` (0.5 = correctly rounded at worst).
fn ulp_error(got: f32, want: f64) -> f64 {
    if want.is_nan() || got.is_nan() {
        return if want.is_nan() && got.is_nan() {
            0.0
        } else {
            f64::INFINITY
        };
    }
    let rounded = want as f32;
    if rounded.is_infinite() || got.is_infinite() {
        return if got == rounded { 0.0 } else { f64::INFINITY };
    }
    (got as f64 - want).abs() / f32_ulp_at(want)
}

/// The named extreme inputs every test includes.
fn extremes() -> Vec<f32> {
    let mut v = vec![
        0.0,
        f32::from_bits(1),
        f32::from_bits(0x007f_ffff),
        f32::MIN_POSITIVE,
        1e-38,
        1e-30,
        1e-10,
        1e-5,
        0.5,
        1.0,
        2.0,
        10.0,
        88.72283,
        88.72284,
        -87.33654,
        103.9,
        104.0,
        1e5,
        1048575.9,
        1048576.0,
        1e10,
        1e30,
        1e38,
        f32::MAX,
        f32::INFINITY,
    ];
    for x in v.clone() {
        v.push(-x);
    }
    v.push(f32::NAN);
    v.push(-f32::NAN);
    // Near multiples of π/2 (and their neighbours), in the vector range and beyond.
    for k in (1..200).chain([1000, 12345, 100_000, 654_321, 1 << 20, 1 << 24, 1 << 30]) {
        let c = (k as f64 * std::f64::consts::FRAC_PI_2) as f32;
        for d in -3i32..=3 {
            let x = f32::from_bits((c.to_bits() as i32 + d) as u32);
            v.push(x);
            v.push(-x);
        }
    }
    // Values near 1 (for log, pow, asin, acos).
    for d in 1..=4u32 {
        v.push(f32::from_bits(1f32.to_bits() - d));
        v.push(f32::from_bits(1f32.to_bits() + d));
    }
    v
}

/// Random test inputs: all-bit-pattern, uniform over `range`, and the extremes.
fn inputs(seed: u64, n: usize, range: (f64, f64)) -> Vec<f32> {
    let mut rng = Rng(seed);
    let mut v = extremes();
    for _ in 0..n {
        v.push(rng.finite_bits());
        v.push(rng.uniform(range.0, range.1));
    }
    v
}

struct Worst {
    ulps: f64,
    input: (f32, f32),
    got: f32,
    want: f64,
}

fn worst_unary(f: fn(f32) -> f32, reference: fn(f64) -> f64, xs: &[f32]) -> Worst {
    let mut w = Worst {
        ulps: 0.0,
        input: (0.0, 0.0),
        got: 0.0,
        want: 0.0,
    };
    for &x in xs {
        let (got, want) = (f(x), reference(x as f64));
        let e = ulp_error(got, want);
        if e > w.ulps || e.is_nan() {
            w = Worst {
                ulps: e,
                input: (x, 0.0),
                got,
                want,
            };
        }
    }
    w
}

fn worst_binary(
    f: fn(f32, f32) -> f32,
    reference: fn(f64, f64) -> f64,
    pairs: &[(f32, f32)],
) -> Worst {
    let mut w = Worst {
        ulps: 0.0,
        input: (0.0, 0.0),
        got: 0.0,
        want: 0.0,
    };
    for &(a, b) in pairs {
        let (got, want) = (f(a, b), reference(a as f64, b as f64));
        let e = ulp_error(got, want);
        if e > w.ulps || e.is_nan() {
            w = Worst {
                ulps: e,
                input: (a, b),
                got,
                want,
            };
        }
    }
    w
}

fn assert_within(name: &str, w: &Worst, bound: f64) {
    assert!(
        w.ulps <= bound,
        "{name}: {} ulp > {bound} at {:?} (bits {:#x}, {:#x}): got {:e} want {:e}",
        w.ulps,
        w.input,
        w.input.0.to_bits(),
        w.input.1.to_bits(),
        w.got,
        w.want
    );
}

/// The claimed bound for every accurate kernel (the requirement is 2 ulp).
const ACCURATE_ULPS: f64 = 1.0;

// ---------------------------------------------------------------------------------------------
// Accuracy against f64
// ---------------------------------------------------------------------------------------------

type Unary = (&'static str, fn(f32) -> f32, fn(f64) -> f64, (f64, f64));

fn accurate_unary() -> Vec<Unary> {
    vec![
        ("sin", math::sin, f64::sin, (-10.0, 10.0)),
        ("cos", math::cos, f64::cos, (-10.0, 10.0)),
        ("tan", math::tan, f64::tan, (-10.0, 10.0)),
        ("asin", math::asin, f64::asin, (-1.0, 1.0)),
        ("acos", math::acos, f64::acos, (-1.0, 1.0)),
        ("atan", math::atan, f64::atan, (-4.0, 4.0)),
        ("exp", math::exp, f64::exp, (-104.0, 89.0)),
        ("exp2", math::exp2, f64::exp2, (-151.0, 128.0)),
        ("log", math::log, f64::ln, (0.0, 4.0)),
    ]
}

#[test]
fn accurate_unary_within_one_ulp() {
    for (i, (name, f, reference, range)) in accurate_unary().into_iter().enumerate() {
        let xs = inputs(100 + i as u64, 1 << 17, range);
        let w = worst_unary(f, reference, &xs);
        println!("{name}: max {:.6} ulp at {:e}", w.ulps, w.input.0);
        assert_within(name, &w, ACCURATE_ULPS);
    }
}

#[test]
fn trig_wide_ranges_within_one_ulp() {
    // Uniform over growing magnitudes: the vector Cody–Waite path up to 2^20, Payne–Hanek above.
    let mut rng = Rng(7);
    for &limit in &[1e3, 1e6, 1e9, 1e20, 3e38] {
        let xs: Vec<f32> = (0..40_000).map(|_| rng.uniform(-limit, limit)).collect();
        for (name, f, reference) in [
            (
                "sin",
                math::sin as fn(f32) -> f32,
                f64::sin as fn(f64) -> f64,
            ),
            ("cos", math::cos, f64::cos),
            ("tan", math::tan, f64::tan),
        ] {
            assert_within(name, &worst_unary(f, reference, &xs), ACCURATE_ULPS);
        }
    }
}

fn pow_pairs(seed: u64, n: usize) -> Vec<(f32, f32)> {
    let mut rng = Rng(seed);
    let ex = extremes();
    let mut v = Vec::new();
    for &a in &ex {
        for &b in &[
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.0,
            3.0,
            -3.0,
            1e-3,
            1e10,
            f32::INFINITY,
        ] {
            v.push((a, b));
            v.push((b, a));
        }
    }
    for _ in 0..n {
        // Results in and around the f32 range.
        v.push((rng.uniform(0.0, 10.0), rng.uniform(-40.0, 40.0)));
        v.push((rng.uniform(0.99, 1.01), rng.uniform(-8000.0, 8000.0)));
        let a = rng.finite_bits().abs();
        let limit = 100.0 / (a as f64).ln().abs().max(1e-30);
        v.push((a, rng.uniform(-limit, limit)));
        // Negative bases with integral exponents.
        v.push((-rng.uniform(0.0, 20.0), (rng.next_u64() % 61) as f32 - 30.0));
        v.push((rng.finite_bits(), rng.finite_bits()));
    }
    v
}

#[test]
fn pow_within_one_ulp() {
    let w = worst_binary(math::pow, f64::powf, &pow_pairs(3, 60_000));
    println!("pow: max {:.6} ulp at {:?}", w.ulps, w.input);
    assert_within("pow", &w, ACCURATE_ULPS);
}

#[test]
fn atan2_within_one_ulp() {
    let mut rng = Rng(11);
    let ex = extremes();
    let mut v: Vec<(f32, f32)> = Vec::new();
    for &y in &ex {
        for &x in &[
            0.0,
            -0.0,
            1.0,
            -1.0,
            1e-40,
            -1e30,
            f32::INFINITY,
            -f32::INFINITY,
        ] {
            v.push((y, x));
            v.push((x, y));
        }
    }
    for _ in 0..100_000 {
        v.push((rng.uniform(-10.0, 10.0), rng.uniform(-10.0, 10.0)));
        v.push((rng.finite_bits(), rng.finite_bits()));
    }
    let w = worst_binary(math::atan2, f64::atan2, &v);
    println!("atan2: max {:.6} ulp at {:?}", w.ulps, w.input);
    assert_within("atan2", &w, ACCURATE_ULPS);
}

// ---------------------------------------------------------------------------------------------
// Exact functions
// ---------------------------------------------------------------------------------------------

/// The exact floored remainder rounded once to f32 (+0 for a zero remainder).
fn modulo_reference(a: f32, b: f32) -> f32 {
    let (ad, bd) = (a as f64, b as f64);
    if a.is_nan() || b.is_nan() || a.is_infinite() || b == 0.0 {
        return f32::NAN;
    }
    if b.is_infinite() {
        return if a == 0.0 {
            0.0
        } else if (a < 0.0) == (b < 0.0) {
            a
        } else {
            b
        };
    }
    let r = ad % bd; // exact
    if r == 0.0 {
        0.0
    } else if (r < 0.0) != (bd < 0.0) {
        // Either exact in f64, or |r| is below 2^-29·|b| and any rounding lands on b.
        (r + bd) as f32
    } else {
        r as f32
    }
}

fn same_bits_or_nan(got: f32, want: f32) -> bool {
    (got.is_nan() && want.is_nan()) || got.to_bits() == want.to_bits()
}

#[test]
fn floor_ceil_fract_exact() {
    for x in inputs(5, 1 << 17, (-1e3, 1e3)) {
        let xd = x as f64;
        assert!(
            same_bits_or_nan(math::floor(x), xd.floor() as f32),
            "floor {x:e}"
        );
        assert!(
            same_bits_or_nan(math::ceil(x), xd.ceil() as f32),
            "ceil {x:e}"
        );
        let fract = ((xd - xd.floor()) as f32).min(0.99999994);
        let fract = if x.is_finite() { fract } else { f32::NAN };
        assert!(same_bits_or_nan(math::fract(x), fract), "fract {x:e}");
        let f = math::fract(x);
        assert!(f.is_nan() || (0.0..1.0).contains(&f), "fract {x:e} = {f}");
    }
    assert_eq!(math::floor(-0.5), -1.0);
    assert_eq!(math::floor(-0.0).to_bits(), (-0.0f32).to_bits());
    assert_eq!(math::ceil(-0.5).to_bits(), (-0.0f32).to_bits());
    assert_eq!(math::floor(2.5), 2.0);
    assert_eq!(math::floor(-2.5), -3.0);
    assert_eq!(math::floor(8388607.5), 8388607.0);
    assert_eq!(math::floor(-8388607.5), -8388608.0);
    assert_eq!(math::fract(-1e-10), 0.99999994);
    assert_eq!(math::fract(-0.25), 0.75);
}

#[test]
fn modulo_exact() {
    let mut rng = Rng(9);
    let ex = extremes();
    let mut pairs = Vec::new();
    for &a in &ex {
        for &b in &ex {
            pairs.push((a, b));
        }
    }
    for _ in 0..100_000 {
        pairs.push((rng.uniform(-100.0, 100.0), rng.uniform(-10.0, 10.0)));
        pairs.push((rng.finite_bits(), rng.finite_bits()));
        pairs.push((rng.uniform(-1e9, 1e9), rng.uniform(-3.0, 3.0)));
    }
    for (a, b) in pairs {
        let (got, want) = (math::modulo(a, b), modulo_reference(a, b));
        assert!(
            same_bits_or_nan(got, want),
            "mod({a:e}, {b:e}) = {got:e}, want {want:e}"
        );
        if got.is_finite() && b.is_finite() && got != 0.0 {
            assert_eq!(got < 0.0, b < 0.0, "mod({a:e}, {b:e}) has the sign of b");
            assert!(got.abs() <= b.abs());
        }
    }
    assert_eq!(math::modulo(-1.0, 3.0), 2.0);
    assert_eq!(math::modulo(1.0, -3.0), -2.0);
    assert_eq!(math::modulo(7.5, 2.0), 1.5);
    assert_eq!(math::modulo(-4.0, 2.0).to_bits(), 0);
    assert!(math::modulo(1.0, 0.0).is_nan());
}

// ---------------------------------------------------------------------------------------------
// Special values
// ---------------------------------------------------------------------------------------------

fn bits_eq(got: f32, want: f32) -> bool {
    same_bits_or_nan(got, want)
}

/// (name, function, input, exact expected output).
type SpecialCase = (&'static str, fn(f32) -> f32, f32, f32);

#[test]
fn special_values_exact() {
    let (inf, nan) = (f32::INFINITY, f32::NAN);
    let unary: [SpecialCase; 55] = [
        ("sin", math::sin, 0.0, 0.0),
        ("sin", math::sin, -0.0, -0.0),
        ("sin", math::sin, inf, nan),
        ("sin", math::sin, -inf, nan),
        ("sin", math::sin, nan, nan),
        ("cos", math::cos, -0.0, 1.0),
        ("cos", math::cos, inf, nan),
        ("cos", math::cos, nan, nan),
        ("tan", math::tan, -0.0, -0.0),
        ("tan", math::tan, inf, nan),
        ("tan", math::tan, nan, nan),
        ("asin", math::asin, -0.0, -0.0),
        ("asin", math::asin, 1.0, std::f32::consts::FRAC_PI_2),
        ("asin", math::asin, 1.0000001, nan),
        ("asin", math::asin, -inf, nan),
        ("asin", math::asin, nan, nan),
        ("acos", math::acos, 1.0, 0.0),
        ("acos", math::acos, -1.0, std::f32::consts::PI),
        ("acos", math::acos, -1.0000001, nan),
        ("acos", math::acos, inf, nan),
        ("acos", math::acos, nan, nan),
        ("atan", math::atan, -0.0, -0.0),
        ("atan", math::atan, inf, std::f32::consts::FRAC_PI_2),
        ("atan", math::atan, -inf, -std::f32::consts::FRAC_PI_2),
        ("atan", math::atan, nan, nan),
        ("exp", math::exp, 0.0, 1.0),
        ("exp", math::exp, -0.0, 1.0),
        ("exp", math::exp, 88.8, inf),
        ("exp", math::exp, -104.0, 0.0),
        ("exp", math::exp, inf, inf),
        ("exp", math::exp, -inf, 0.0),
        ("exp", math::exp, nan, nan),
        ("exp2", math::exp2, 0.0, 1.0),
        ("exp2", math::exp2, -0.0, 1.0),
        ("exp2", math::exp2, 10.0, 1024.0),
        ("exp2", math::exp2, -1.0, 0.5),
        ("exp2", math::exp2, -149.0, 1e-45),
        ("exp2", math::exp2, 127.0, 1.7014118e38),
        ("exp2", math::exp2, 128.0, inf),
        ("exp2", math::exp2, -151.0, 0.0),
        ("exp2", math::exp2, inf, inf),
        ("exp2", math::exp2, -inf, 0.0),
        ("exp2", math::exp2, nan, nan),
        ("log", math::log, 0.0, -inf),
        ("log", math::log, -0.0, -inf),
        ("log", math::log, 1.0, 0.0),
        ("log", math::log, -1.0, nan),
        ("log", math::log, inf, inf),
        ("log", math::log, -inf, nan),
        ("log", math::log, nan, nan),
        ("floor", math::floor, -inf, -inf),
        ("floor", math::floor, nan, nan),
        ("ceil", math::ceil, inf, inf),
        ("fract", math::fract, inf, nan),
        ("fract", math::fract, nan, nan),
    ];
    for (name, f, x, want) in unary {
        assert!(
            bits_eq(f(x), want),
            "{name}({x:e}) = {:e}, want {want:e}",
            f(x)
        );
    }
}

#[test]
fn pow_c99_special_cases() {
    let (inf, nan) = (f32::INFINITY, f32::NAN);
    let cases: [(f32, f32, f32); 40] = [
        (nan, 0.0, 1.0),
        (nan, -0.0, 1.0),
        (inf, 0.0, 1.0),
        (1.0, nan, 1.0),
        (1.0, inf, 1.0),
        (1.0, -inf, 1.0),
        (-1.0, inf, 1.0),
        (-1.0, -inf, 1.0),
        (-2.0, 0.5, nan),
        (-2.0, 3.0, -8.0),
        (-2.0, 2.0, 4.0),
        (-2.0, -1.0, -0.5),
        (-2.0, 1e10, inf),
        (-0.5, 1e10, 0.0),
        (0.0, -1.0, inf),
        (-0.0, -1.0, -inf),
        (-0.0, -2.0, inf),
        (-0.0, -0.5, inf),
        (0.0, -inf, inf),
        (-0.0, -inf, inf),
        (0.0, 3.0, 0.0),
        (-0.0, 3.0, -0.0),
        (-0.0, 2.0, 0.0),
        (-0.0, 0.5, 0.0),
        (0.5, -inf, inf),
        (2.0, -inf, 0.0),
        (0.5, inf, 0.0),
        (2.0, inf, inf),
        (-inf, -3.0, -0.0),
        (-inf, -2.0, 0.0),
        (-inf, -0.5, 0.0),
        (-inf, 3.0, -inf),
        (-inf, 2.0, inf),
        (-inf, 0.5, inf),
        (inf, -1.0, 0.0),
        (inf, 1.0, inf),
        (nan, 1.0, nan),
        (2.0, nan, nan),
        (2.0, 10.0, 1024.0),
        (10.0, -2.0, 0.01),
    ];
    for (a, b, want) in cases {
        let got = math::pow(a, b);
        assert!(
            bits_eq(got, want),
            "pow({a:e}, {b:e}) = {got:e}, want {want:e}"
        );
        let fast = math::fast_pow(a, b);
        let same_class = (fast.is_nan() && want.is_nan())
            || (fast == want && fast.is_sign_negative() == want.is_sign_negative())
            || (want.is_finite() && want != 0.0 && ((fast - want) / want).abs() < 1e-5);
        assert!(
            same_class,
            "fast_pow({a:e}, {b:e}) = {fast:e}, want {want:e}"
        );
    }
}

#[test]
fn atan2_c99_special_cases() {
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    let (inf, nan) = (f32::INFINITY, f32::NAN);
    let cases: [(f32, f32, f32); 20] = [
        (0.0, 0.0, 0.0),
        (-0.0, 0.0, -0.0),
        (0.0, -0.0, PI),
        (-0.0, -0.0, -PI),
        (0.0, -1.0, PI),
        (-0.0, -1.0, -PI),
        (0.0, 1.0, 0.0),
        (-0.0, 1.0, -0.0),
        (1.0, 0.0, FRAC_PI_2),
        (-1.0, -0.0, -FRAC_PI_2),
        (1.0, -inf, PI),
        (-1.0, -inf, -PI),
        (1.0, inf, 0.0),
        (-1.0, inf, -0.0),
        (inf, 5.0, FRAC_PI_2),
        (-inf, -5.0, -FRAC_PI_2),
        (inf, -inf, 3.0 * FRAC_PI_4),
        (-inf, inf, -FRAC_PI_4),
        (nan, 1.0, nan),
        (1.0, nan, nan),
    ];
    for (y, x, want) in cases {
        let got = math::atan2(y, x);
        assert!(
            bits_eq(got, want),
            "atan2({y:e}, {x:e}) = {got:e}, want {want:e}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Lanes == scalar, SSE2 == AVX2
// ---------------------------------------------------------------------------------------------

const LANES: usize = 64;

macro_rules! lane_kernels {
    ($($scalar:ident $lanes:ident;)*) => {
        /// Baseline (SSE2) lane kernels, monomorphic over 64 lanes.
        mod baseline_unary {
            use poxel_vm::math;
            $(pub fn $lanes(x: &[f32; super::LANES], out: &mut [f32; super::LANES]) {
                math::$lanes(x, out)
            })*
        }
        #[cfg(target_arch = "x86_64")]
        mod avx2_unary {
            use poxel_vm::math;
            $(
            /// # Safety
            /// The CPU must support AVX2 and FMA.
            #[target_feature(enable = "avx2,fma")]
            pub unsafe fn $lanes(x: &[f32; super::LANES], out: &mut [f32; super::LANES]) {
                math::$lanes(x, out)
            })*
        }
        fn unary_table() -> Vec<(&'static str, fn(f32) -> f32,
            fn(&[f32; LANES], &mut [f32; LANES]), Option<unsafe fn(&[f32; LANES], &mut [f32; LANES])>)> {
            vec![$((
                stringify!($scalar),
                math::$scalar as fn(f32) -> f32,
                baseline_unary::$lanes as fn(&[f32; LANES], &mut [f32; LANES]),
                avx2_unary_fn(stringify!($lanes)),
            )),*]
        }
        #[cfg(target_arch = "x86_64")]
        fn avx2_unary_fn(name: &str) -> Option<unsafe fn(&[f32; LANES], &mut [f32; LANES])> {
            if !(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")) {
                return None;
            }
            match name {
                $(stringify!($lanes) => Some(avx2_unary::$lanes as unsafe fn(&[f32; LANES], &mut [f32; LANES])),)*
                _ => None,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        fn avx2_unary_fn(_: &str) -> Option<unsafe fn(&[f32; LANES], &mut [f32; LANES])> {
            None
        }
    };
}

lane_kernels! {
    floor floor_lanes; ceil ceil_lanes; fract fract_lanes;
    sin sin_lanes; cos cos_lanes; tan tan_lanes;
    asin asin_lanes; acos acos_lanes; atan atan_lanes;
    exp exp_lanes; exp2 exp2_lanes; log log_lanes;
    fast_sin fast_sin_lanes; fast_cos fast_cos_lanes; fast_exp fast_exp_lanes; fast_log fast_log_lanes;
}

macro_rules! binary_lane_kernels {
    ($($scalar:ident $lanes:ident;)*) => {
        mod baseline_binary {
            use poxel_vm::math;
            $(pub fn $lanes(a: &[f32; super::LANES], b: &[f32; super::LANES], out: &mut [f32; super::LANES]) {
                math::$lanes(a, b, out)
            })*
        }
        #[cfg(target_arch = "x86_64")]
        mod avx2_binary {
            use poxel_vm::math;
            $(
            /// # Safety
            /// The CPU must support AVX2 and FMA.
            #[target_feature(enable = "avx2,fma")]
            pub unsafe fn $lanes(a: &[f32; super::LANES], b: &[f32; super::LANES], out: &mut [f32; super::LANES]) {
                math::$lanes(a, b, out)
            })*
        }
        type BinaryLanes = fn(&[f32; LANES], &[f32; LANES], &mut [f32; LANES]);
        type BinaryLanesAvx2 = unsafe fn(&[f32; LANES], &[f32; LANES], &mut [f32; LANES]);
        fn binary_table() -> Vec<(&'static str, fn(f32, f32) -> f32, BinaryLanes, Option<BinaryLanesAvx2>)> {
            let avx2 = cfg!(target_arch = "x86_64") && avx2_available();
            vec![$((
                stringify!($scalar),
                math::$scalar as fn(f32, f32) -> f32,
                baseline_binary::$lanes as BinaryLanes,
                if avx2 { avx2_binary_fn(stringify!($lanes)) } else { None },
            )),*]
        }
        #[cfg(target_arch = "x86_64")]
        fn avx2_binary_fn(name: &str) -> Option<BinaryLanesAvx2> {
            match name {
                $(stringify!($lanes) => Some(avx2_binary::$lanes as BinaryLanesAvx2),)*
                _ => None,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        fn avx2_binary_fn(_: &str) -> Option<BinaryLanesAvx2> {
            None
        }
    };
}

binary_lane_kernels! {
    pow pow_lanes; fast_pow fast_pow_lanes; atan2 atan2_lanes; modulo modulo_lanes;
}

fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Packets mixing ordinary values with lanes that need the scalar fix-up pass.
fn mixed_packets(seed: u64, count: usize) -> Vec<[f32; LANES]> {
    let mut rng = Rng(seed);
    let ex = extremes();
    (0..count)
        .map(|p| {
            let mut packet = [0.0; LANES];
            for lane in &mut packet {
                *lane = match (p + rng.next_u64() as usize) % 4 {
                    0 => ex[(rng.next_u64() % ex.len() as u64) as usize],
                    1 => rng.finite_bits(),
                    _ => rng.uniform(-10.0, 10.0),
                };
            }
            packet
        })
        .collect()
}

#[test]
fn lanes_match_scalar_and_avx2_matches_baseline() {
    let packets = mixed_packets(21, 400);
    for (name, scalar, baseline, avx2) in unary_table() {
        for x in &packets {
            let mut out = [0.0; LANES];
            baseline(x, &mut out);
            for i in 0..LANES {
                assert_eq!(
                    out[i].to_bits(),
                    scalar(x[i]).to_bits(),
                    "{name}_lanes vs {name} at {:e}",
                    x[i]
                );
            }
            if let Some(avx2) = avx2 {
                let mut wide = [0.0; LANES];
                // Safety: `avx2_unary_fn` returns a kernel only when the CPU has AVX2 and FMA.
                unsafe { avx2(x, &mut wide) };
                for i in 0..LANES {
                    assert_eq!(
                        wide[i].to_bits(),
                        out[i].to_bits(),
                        "{name} AVX2 at {:e}",
                        x[i]
                    );
                }
            }
        }
    }
    for (name, scalar, baseline, avx2) in binary_table() {
        for pair in packets.chunks(2) {
            let (a, b) = (&pair[0], &pair[1]);
            let mut out = [0.0; LANES];
            baseline(a, b, &mut out);
            for i in 0..LANES {
                assert_eq!(
                    out[i].to_bits(),
                    scalar(a[i], b[i]).to_bits(),
                    "{name}_lanes vs {name} at ({:e}, {:e})",
                    a[i],
                    b[i]
                );
            }
            if let Some(avx2) = avx2 {
                let mut wide = [0.0; LANES];
                // Safety: only returned when the CPU has AVX2 and FMA.
                unsafe { avx2(a, b, &mut wide) };
                for i in 0..LANES {
                    assert_eq!(
                        wide[i].to_bits(),
                        out[i].to_bits(),
                        "{name} AVX2 at ({:e}, {:e})",
                        a[i],
                        b[i]
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Dense sweep for docs/math.md (ignored by default)
// ---------------------------------------------------------------------------------------------

/// Every `stride`-th f32 bit pattern (both signs), plus the extremes.
fn sweep(stride: u32) -> Vec<f32> {
    let mut v: Vec<f32> = (0..=u32::MAX / stride)
        .map(|i| f32::from_bits(i * stride))
        .filter(|x| !x.is_nan())
        .collect();
    v.extend(extremes());
    v
}

#[test]
#[ignore = "dense sweep that prints the accuracy table of docs/math.md (≈1 min in release)"]
fn print_accuracy_table() {
    let xs = sweep(97);
    println!("| function | inputs | max ulp | at |");
    for (name, f, reference, _) in accurate_unary() {
        let w = worst_unary(f, reference, &xs);
        println!(
            "| {name} | {} | {:.6} | {:e} |",
            xs.len(),
            w.ulps,
            w.input.0
        );
    }
    let mut rng = Rng(99);
    let near: Vec<f32> = (0..4_000_000).map(|_| rng.uniform(-1e6, 1e6)).collect();
    for (name, f, reference, _) in accurate_unary().into_iter().take(3) {
        let w = worst_unary(f, reference, &near);
        println!(
            "| {name} |x|<1e6 | {} | {:.6} | {:e} |",
            near.len(),
            w.ulps,
            w.input.0
        );
    }
    let pairs = pow_pairs(1234, 2_000_000);
    let w = worst_binary(math::pow, f64::powf, &pairs);
    println!("| pow | {} | {:.6} | {:?} |", pairs.len(), w.ulps, w.input);
    let pairs: Vec<(f32, f32)> = (0..10_000_000)
        .map(|i| {
            if i % 2 == 0 {
                (rng.finite_bits(), rng.finite_bits())
            } else {
                (rng.uniform(-10.0, 10.0), rng.uniform(-10.0, 10.0))
            }
        })
        .collect();
    let w = worst_binary(math::atan2, f64::atan2, &pairs);
    println!(
        "| atan2 | {} | {:.6} | {:?} |",
        pairs.len(),
        w.ulps,
        w.input
    );
}

/// Nanoseconds per call of `f` (a 64-lane kernel), best of several runs.
fn time_per_call(mut f: impl FnMut()) -> f64 {
    let reps = 20_000;
    (0..5)
        .map(|_| {
            let start = std::time::Instant::now();
            for _ in 0..reps {
                f();
            }
            start.elapsed().as_nanos() as f64 / reps as f64
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
#[ignore = "prints rough ns per 64-lane call (SSE2 baseline and AVX2) to check vectorization; asserts nothing"]
fn print_lane_timings() {
    let mut rng = Rng(1);
    let mut x = [0.0f32; LANES];
    let mut y = [0.0f32; LANES];
    for i in 0..LANES {
        x[i] = rng.uniform(0.1, 10.0);
        y[i] = rng.uniform(-3.0, 3.0);
    }
    println!("| kernel | SSE2 ns/64 lanes | AVX2 ns/64 lanes |");
    for (name, _, baseline, avx2) in unary_table() {
        let mut out = [0.0; LANES];
        let base = time_per_call(|| baseline(std::hint::black_box(&x), &mut out));
        let wide = avx2.map(|k| {
            // Safety: only returned when the CPU has AVX2 and FMA.
            time_per_call(|| unsafe { k(std::hint::black_box(&x), &mut out) })
        });
        std::hint::black_box(out);
        println!("| {name} | {base:.1} | {:.1} |", wide.unwrap_or(f64::NAN));
    }
    for (name, _, baseline, avx2) in binary_table() {
        let mut out = [0.0; LANES];
        let base = time_per_call(|| baseline(std::hint::black_box(&x), &y, &mut out));
        let wide = avx2.map(|k| {
            // Safety: only returned when the CPU has AVX2 and FMA.
            time_per_call(|| unsafe { k(std::hint::black_box(&x), &y, &mut out) })
        });
        std::hint::black_box(out);
        println!("| {name} | {base:.1} | {:.1} |", wide.unwrap_or(f64::NAN));
    }
    for b in [32.0f32, 0.25] {
        let mut out = [0.0; LANES];
        let base = time_per_call(|| math::pow_lanes_uniform(std::hint::black_box(&x), b, &mut out));
        let wide = avx2_pow_uniform().map(|k| {
            // Safety: only returned when the CPU has AVX2 and FMA.
            time_per_call(|| unsafe { k(std::hint::black_box(&x), b, &mut out) })
        });
        println!(
            "| pow, one exponent ({b}) | {base:.1} | {:.1} |",
            wide.unwrap_or(f64::NAN)
        );
    }
    let mut out = [0.0; LANES];
    let libm = time_per_call(|| {
        let x = std::hint::black_box(&x);
        for i in 0..LANES {
            out[i] = x[i].sin();
        }
        std::hint::black_box(&mut out);
    });
    println!("| std f32::sin loop (libm) | {libm:.1} | |");
}

/// `math::pow_lanes_uniform` compiled for AVX2+FMA, when the CPU has them.
#[allow(clippy::type_complexity)]
fn avx2_pow_uniform() -> Option<unsafe fn(&[f32; LANES], f32, &mut [f32; LANES])> {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2,fma")]
        unsafe fn k(a: &[f32; LANES], b: f32, out: &mut [f32; LANES]) {
            math::pow_lanes_uniform(a, b, out)
        }
        if avx2_available() {
            return Some(k);
        }
    }
    None
}

/// Every f32 bit pattern through the 64-lane kernels of the functions named in
/// `POXEL_MATH_EXHAUSTIVE` (comma-separated, e.g. `exp,log`); prints the max ulp.
#[test]
#[ignore = "exhaustive over all 2^32 inputs: about a minute per function in release"]
fn exhaustive_unary() {
    let wanted = std::env::var("POXEL_MATH_EXHAUSTIVE").unwrap_or_default();
    let lanes: Vec<_> = unary_table();
    for (name, f, reference, _) in accurate_unary() {
        if !wanted.split(',').any(|w| w == name) {
            continue;
        }
        let kernel = lanes.iter().find(|k| k.0 == name).expect("kernel").2;
        let start = std::time::Instant::now();
        let (mut worst, mut at) = (0.0f64, 0.0f32);
        let mut x = [0.0f32; LANES];
        let mut out = [0.0f32; LANES];
        for block in 0..(1u64 << 32) / LANES as u64 {
            for (i, v) in x.iter_mut().enumerate() {
                *v = f32::from_bits((block as u32).wrapping_mul(LANES as u32) + i as u32);
            }
            kernel(&x, &mut out);
            for i in 0..LANES {
                let e = ulp_error(out[i], reference(x[i] as f64));
                if e > worst {
                    (worst, at) = (e, x[i]);
                }
            }
        }
        assert_eq!(f(at).to_bits(), {
            let mut one = [at; LANES];
            kernel(&[at; LANES], &mut one);
            one[0].to_bits()
        });
        println!(
            "| {name} | all 2^32 | {worst:.6} | {at:e} | {:.0} s |",
            start.elapsed().as_secs_f64()
        );
    }
}
