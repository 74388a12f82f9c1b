//! Lane math kernels: accurate and fast (`fast_*`) versions of the shading language's built-ins.
//!
//! Every function comes as a scalar `NAME(x)` and a lane loop `NAME_lanes(x, out)` that the
//! interpreter inlines into its packet loop. The two give bit-identical results, and so do the
//! SSE2 baseline and the AVX2 build of the interpreter: the kernels use only plain IEEE-754 operations
//! (no fused multiply-add, no libm calls, no reassociation), and every lane runs the same
//! branch-free instruction sequence (per-lane choices are selects or bit masks, float→int conversions
//! are done with "magic number" additions and `to_bits`, never with saturating `as` casts, which
//! would stop LLVM from vectorizing).
//!
//! **Accurate kernels** compute in `f64` internally (range reduction and polynomials), then round once
//! to `f32`; they are within 1 ulp of the correctly rounded result (measured maxima in
//! `docs/math.md`) for **all** finite `f32` inputs. Arguments the vector path cannot reduce (`sin`,
//! `cos`, `tan` with |x| ≥ 2^20; `modulo` with |a/b| ≥ 2^29) are patched afterwards by a scalar
//! pass that runs only when some lane needs it.
//!
//! **Fast kernels** (`fast_*`) are `f32` polynomials with fewer terms, for the optimizer's `-O3`;
//! each documents its measured error.
//!
//! ```
//! use poxel_vm::math;
//! let x = [0.5f32, -2.0, 1e30, f32::NAN, 0.0, 3.0, -0.0, 100.0];
//! let mut out = [0.0f32; 8];
//! math::sin_lanes(&x, &mut out);
//! for (lane, &v) in x.iter().enumerate() {
//!     // The lane loop and the scalar function agree bit for bit.
//!     assert_eq!(out[lane].to_bits(), math::sin(v).to_bits());
//! }
//! assert_eq!(math::sin(0.5), 0.5f64.sin() as f32); // correctly rounded here
//! assert_eq!(math::pow(-2.0, 3.0), -8.0);
//! assert_eq!(math::modulo(-1.0, 3.0), 2.0);
//! ```
// Indexed loops over equal-length slices are the form LLVM vectorizes most reliably.
#![allow(clippy::excessive_precision, clippy::needless_range_loop)]

use core::f64::consts::{FRAC_2_PI, FRAC_PI_2, LOG2_E, PI};

// ---------------------------------------------------------------------------------------------
// Building blocks
// ---------------------------------------------------------------------------------------------

/// 1.5·2^23: adding it to an `f32` of magnitude < 2^22 rounds to an integer that sits in the low
/// mantissa bits.
const ROUND_F32: f32 = 12_582_912.0;
/// 1.5·2^52, the same trick for `f64` (magnitude < 2^51).
const ROUND_F64: f64 = 6_755_399_441_055_744.0;
/// 2^23: every `f32` at least this large is an integer.
const F32_INTEGRAL: f32 = 8_388_608.0;
/// 2^52: every `f64` at least this large is an integer.
const F64_INTEGRAL: f64 = 4_503_599_627_370_496.0;

/// `floor` without SSE4.1 rounding instructions: round |x| to an integer with the 2^23 trick,
/// restore the sign, step down where rounding went up.
#[inline(always)]
fn floor_f32(x: f32) -> f32 {
    let a = x.abs();
    let rounded = (a + F32_INTEGRAL) - F32_INTEGRAL;
    let signed = f32::from_bits(rounded.to_bits() | (x.to_bits() & 0x8000_0000));
    let stepped = if signed > x { signed - 1.0 } else { signed };
    // |x| ≥ 2^23 is already integral; NaN fails the comparison and is returned as is.
    if a < F32_INTEGRAL {
        stepped
    } else {
        x
    }
}

/// `f64` floor by the same trick (used by `modulo`).
#[inline(always)]
fn floor_f64(x: f64) -> f64 {
    let a = x.abs();
    let rounded = (a + F64_INTEGRAL) - F64_INTEGRAL;
    let signed = f64::from_bits(rounded.to_bits() | (x.to_bits() & (1 << 63)));
    let stepped = if signed > x { signed - 1.0 } else { signed };
    if a < F64_INTEGRAL {
        stepped
    } else {
        x
    }
}

/// Floor usable by other kernels of the crate (noise).
#[inline(always)]
pub(crate) fn floor_core(x: f32) -> f32 {
    floor_f32(x)
}

/// Polynomial evaluation by Horner's rule, highest coefficient first (`f64`).
#[inline(always)]
fn horner64<const N: usize>(x: f64, c: &[f64; N]) -> f64 {
    let mut acc = c[0];
    for &k in &c[1..] {
        acc = acc * x + k;
    }
    acc
}

/// Polynomial evaluation by Horner's rule, highest coefficient first (`f32`).
#[inline(always)]
fn horner32<const N: usize>(x: f32, c: &[f32; N]) -> f32 {
    let mut acc = c[0];
    for &k in &c[1..] {
        acc = acc * x + k;
    }
    acc
}

/// Choose `b` where the bit of `mask` is set (all-ones or all-zeros), else `a`.
#[inline(always)]
fn blend64(a: f64, b: f64, mask: u64) -> f64 {
    f64::from_bits((a.to_bits() & !mask) | (b.to_bits() & mask))
}

// Polynomial coefficients: Chebyshev fits (mpmath `chebyfit`, 50 digits), highest degree first.

/// (sin √z − √z) / z^{3/2} on z ∈ [0, (π/4)²]; absolute error 2.8e-14.
const SIN_P: [f64; 5] = [
    -2.4805636241834762e-08,
    2.755599092956532e-06,
    -0.00019841266916985966,
    0.008333333331079223,
    -0.16666666666663885,
];
/// (cos √z − 1 + z/2) / z² on z ∈ [0, (π/4)²]; absolute error 2.3e-12.
const COS_Q: [f64; 4] = [
    -2.730095920390147e-07,
    2.480060037715673e-05,
    -0.001388888767201679,
    0.0416666666643212,
];
/// (e^r − 1 − r) / r² on r ∈ [−ln2/2, ln2/2]; absolute error 7.3e-15.
const EXP_E: [f64; 9] = [
    2.761379555451986e-07,
    2.7625102005388108e-06,
    2.4801536409064087e-05,
    0.0001984120875699232,
    0.0013888888905871347,
    0.008333333353717156,
    0.041666666666651364,
    0.16666666666648303,
    0.5,
];
/// (atanh √w / √w − 1) / w on w ∈ [0, ((√2−1)/(√2+1))²]; absolute error 3.6e-12.
const LOG_W: [f64; 5] = [
    0.09681326857101004,
    0.11095700415154251,
    0.14285877267957245,
    0.19999999398668794,
    0.3333333333368754,
];
/// (atan √z − √z) / z^{3/2} on z ∈ [0, 1]; absolute error 1.6e-12.
const ATAN_A: [f64; 14] = [
    0.0002420321329492996,
    -0.0019608268978377713,
    0.0074572473304224075,
    -0.01798369324520612,
    0.03165803796192987,
    -0.04494995162541376,
    0.05606687035291111,
    -0.06595124596280294,
    0.07679381276430296,
    -0.09089368031943441,
    0.11110999508742127,
    -0.14285710020067355,
    0.19999999935142282,
    -0.3333333333316827,
];
/// (asin √z − √z) / z^{3/2} on z ∈ [0, 1/4]; absolute error 9.2e-13.
const ASIN_S: [f64; 9] = [
    0.02834674523183333,
    0.001067506315036312,
    0.01686409027396012,
    0.016902683886393575,
    0.022412417726695433,
    0.030379945210024933,
    0.044642906474584965,
    0.07499999953429712,
    0.16666666666738633,
];

// ---------------------------------------------------------------------------------------------
// Trigonometry (f64 internally)
// ---------------------------------------------------------------------------------------------

/// π/2 split in three: the first two have 33 significant bits, so k·PIO2_1 and k·PIO2_2 are exact
/// for |k| < 2^20 (Cody–Waite reduction).
const PIO2_1: f64 = 1.5707963267341256;
const PIO2_2: f64 = 6.077100506303966e-11;
const PIO2_3: f64 = 2.0222662487959506e-21;
/// Below this magnitude the vector path reduces exactly enough; above it the scalar
/// Payne–Hanek reduction takes over.
const TRIG_VECTOR_LIMIT: f32 = 1_048_576.0;

/// Reduce x to r ∈ [−π/4, π/4] (slightly more at the rounding boundary) and a quadrant whose
/// value modulo 4 is in the low bits of the returned word. Valid for |x| < 2^20.
#[inline(always)]
fn reduce_pio2(x: f32) -> (f64, u64) {
    let xd = x as f64;
    let shifted = xd * FRAC_2_PI + ROUND_F64;
    let k = shifted - ROUND_F64;
    let r = ((xd - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    (r, shifted.to_bits())
}

/// The 256 leading fraction bits of 2/π, most significant word first.
const TWO_OVER_PI_BITS: [u64; 4] = [
    0xa2f9_836e_4e44_1529,
    0xfc27_57d1_f534_ddc0,
    0xdb62_9599_3c43_9041,
    0xfe51_63ab_debb_c561,
];

/// Payne–Hanek reduction for finite |x| ≥ 2^20: x·2/π modulo 4 in exact integer arithmetic.
/// Returns r ∈ [−π/4, π/4] and the quadrant in the low two bits.
#[cold]
#[inline(never)]
fn reduce_pio2_huge(x: f32) -> (f64, u64) {
    let bits = x.to_bits();
    let biased = (bits >> 23) & 0xff;
    let mantissa = u64::from((bits & 0x7f_ffff) | 0x80_0000);
    // |x| = mantissa · 2^exponent with exponent ∈ [−3, 104] here.
    let exponent = biased as i32 - 150;
    // product = mantissa · (2/π · 2^256), little-endian limbs.
    let mut product = [0u64; 5];
    let mut carry: u128 = 0;
    for (limb, &word) in product.iter_mut().zip(TWO_OVER_PI_BITS.iter().rev()) {
        let t = u128::from(mantissa) * u128::from(word) + carry;
        *limb = t as u64;
        carry = t >> 64;
    }
    product[4] = carry as u64;
    // |x|·2/π = product · 2^(exponent − 256); take the 64 bits whose top two are the units and
    // twos digits (the quadrant) and whose other 62 are the fraction.
    let offset = (194 - exponent) as usize;
    let (limb, shift) = (offset / 64, offset % 64);
    let window = if shift == 0 {
        product[limb]
    } else {
        (product[limb] >> shift) | (product[limb + 1] << (64 - shift))
    };
    // Round to the nearest quadrant; the remainder is a signed 62-bit fraction.
    let quadrant = window.wrapping_add(1 << 61) >> 62;
    let fraction = window.wrapping_sub(quadrant << 62) as i64;
    let r = fraction as f64 * (FRAC_PI_2 / 4_611_686_018_427_387_904.0);
    if x < 0.0 {
        (-r, quadrant.wrapping_neg())
    } else {
        (r, quadrant)
    }
}

#[inline(always)]
fn sin_poly(r: f64) -> f64 {
    let z = r * r;
    r + r * (z * horner64(z, &SIN_P))
}

#[inline(always)]
fn cos_poly(r: f64) -> f64 {
    let z = r * r;
    (1.0 - 0.5 * z) + (z * z) * horner64(z, &COS_Q)
}

/// sin from a reduced argument: quadrant 0: s, 1: c, 2: −s, 3: −c.
#[inline(always)]
fn sin_finish(x: f32, r: f64, quadrant: u64) -> f32 {
    let use_cos = 0u64.wrapping_sub(quadrant & 1);
    let v = blend64(sin_poly(r), cos_poly(r), use_cos);
    let v = f64::from_bits(v.to_bits() ^ ((quadrant & 2) << 62)) as f32;
    // The polynomial loses the sign of a zero argument.
    if x == 0.0 {
        x
    } else {
        v
    }
}

/// cos from a reduced argument: quadrant 0: c, 1: −s, 2: −c, 3: s.
#[inline(always)]
fn cos_finish(r: f64, quadrant: u64) -> f32 {
    let use_sin = 0u64.wrapping_sub(quadrant & 1);
    let v = blend64(cos_poly(r), sin_poly(r), use_sin);
    let negate = (quadrant.wrapping_add(1) & 2) << 62;
    f64::from_bits(v.to_bits() ^ negate) as f32
}

/// tan from a reduced argument: even quadrant s/c, odd −c/s.
#[inline(always)]
fn tan_finish(x: f32, r: f64, quadrant: u64) -> f32 {
    let odd = 0u64.wrapping_sub(quadrant & 1);
    let (s, c) = (sin_poly(r), cos_poly(r));
    let v = blend64(s, c, odd) / blend64(c, s, odd);
    let v = f64::from_bits(v.to_bits() ^ ((quadrant & 1) << 63)) as f32;
    if x == 0.0 {
        x
    } else {
        v
    }
}

#[inline(always)]
fn trig_needs_fixup(x: f32) -> bool {
    let a = x.abs();
    (TRIG_VECTOR_LIMIT..f32::INFINITY).contains(&a)
}

#[inline(always)]
fn sin_core(x: f32) -> f32 {
    let (r, q) = reduce_pio2(x);
    sin_finish(x, r, q)
}
#[inline(always)]
fn cos_core(x: f32) -> f32 {
    let (r, q) = reduce_pio2(x);
    cos_finish(r, q)
}
#[inline(always)]
fn tan_core(x: f32) -> f32 {
    let (r, q) = reduce_pio2(x);
    tan_finish(x, r, q)
}
#[cold]
#[inline(never)]
fn sin_huge(x: f32) -> f32 {
    let (r, q) = reduce_pio2_huge(x);
    sin_finish(x, r, q)
}
#[cold]
#[inline(never)]
fn cos_huge(x: f32) -> f32 {
    let (r, q) = reduce_pio2_huge(x);
    cos_finish(r, q)
}
#[cold]
#[inline(never)]
fn tan_huge(x: f32) -> f32 {
    let (r, q) = reduce_pio2_huge(x);
    tan_finish(x, r, q)
}

// ---------------------------------------------------------------------------------------------
// Inverse trigonometry (f64 internally)
// ---------------------------------------------------------------------------------------------

/// atan on t ∈ [0, 1].
#[inline(always)]
fn atan_unit(t: f64) -> f64 {
    let z = t * t;
    t + t * (z * horner64(z, &ATAN_A))
}

/// asin on t ∈ [0, 1/2].
#[inline(always)]
fn asin_half(t: f64) -> f64 {
    let z = t * t;
    t + t * (z * horner64(z, &ASIN_S))
}

#[inline(always)]
fn atan_core(x: f32) -> f32 {
    let a = (x as f64).abs();
    let invert = a > 1.0;
    // min/max rather than a select of 1/a: LLVM's SSE2 cost model leaves the select form scalar.
    // Same value: a/1 or 1/a exactly. (min/max turn NaN into 1; restored below.)
    let t = a.min(1.0) / a.max(1.0);
    let p = atan_unit(t);
    let v = if invert { FRAC_PI_2 - p } else { p };
    // v ≥ 0: OR-ing the sign bit is copysign.
    let v = f32::from_bits((v as f32).to_bits() | (x.to_bits() & 0x8000_0000));
    if x.is_nan() {
        x
    } else {
        v
    }
}

/// asin: |x| ≤ 1/2 directly; otherwise asin|x| = π/2 − 2·asin √((1−|x|)/2).
#[inline(always)]
fn asin_core(x: f32) -> f32 {
    let a = (x as f64).abs();
    let small = a <= 0.5;
    let t = if small { a } else { ((1.0 - a) * 0.5).sqrt() };
    let p = asin_half(t);
    let v = if small { p } else { FRAC_PI_2 - 2.0 * p };
    // |x| > 1 gives a NaN from the square root.
    f32::from_bits((v as f32).to_bits() | (x.to_bits() & 0x8000_0000))
}

/// acos: π/2 − asin x for |x| ≤ 1/2; 2·asin √((1−x)/2) above; π − 2·asin √((1+x)/2) below.
#[inline(always)]
fn acos_core(x: f32) -> f32 {
    let xd = x as f64;
    let a = xd.abs();
    let small = a <= 0.5;
    let t = if small { a } else { ((1.0 - a) * 0.5).sqrt() };
    let p = asin_half(t);
    let mid = FRAC_PI_2 - f64::from_bits(p.to_bits() | (xd.to_bits() & (1 << 63)));
    let tail = if xd > 0.0 { 2.0 * p } else { PI - 2.0 * p };
    (if small { mid } else { tail }) as f32
}

/// atan2 per C99 Annex F: the first-quadrant angle from the smaller/larger ratio, then reflected.
#[inline(always)]
fn atan2_core(y: f32, x: f32) -> f32 {
    let (ay, ax) = ((y as f64).abs(), (x as f64).abs());
    let steep = ay > ax;
    let t = if steep { ax / ay } else { ay / ax };
    // 0/0 (both zero) → 0; ∞/∞ → 1 (angle π/4); NaN inputs keep their NaN.
    let t = if ay == 0.0 && ax == 0.0 { 0.0 } else { t };
    let t = if ay == f64::INFINITY && ax == f64::INFINITY {
        1.0
    } else {
        t
    };
    let p = atan_unit(t);
    let base = if steep { FRAC_PI_2 - p } else { p };
    let angle = if x.is_sign_negative() {
        PI - base
    } else {
        base
    };
    f32::from_bits((angle as f32).to_bits() | (y.to_bits() & 0x8000_0000))
}

// ---------------------------------------------------------------------------------------------
// Exponential, logarithm, power (f64 internally)
// ---------------------------------------------------------------------------------------------

/// ln 2 split: LN2_HI has 32 significant bits, so k·LN2_HI is exact for |k| < 2^21.
const LN2_HI: f64 = 0.6931471806019545;
const LN2_LO: f64 = -4.2009150726810846e-11;

/// e^t for |t| ≤ 200 (or NaN), relative error below 2^-48.
#[inline(always)]
fn exp_f64(t: f64) -> f64 {
    let shifted = t * LOG2_E + ROUND_F64;
    let k = shifted - ROUND_F64;
    let r = (t - k * LN2_HI) - k * LN2_LO;
    let p = (1.0 + r) + (r * r) * horner64(r, &EXP_E);
    let k_bits = shifted.to_bits().wrapping_sub(ROUND_F64.to_bits());
    let scale = f64::from_bits(k_bits.wrapping_add(1023) << 52);
    p * scale
}

/// 2^t for |t| ≤ 200 (or NaN), relative error below 2^-48: the integral part of `t` scales
/// exactly (so 2^k is exact), the fraction goes through `exp`'s polynomial.
#[inline(always)]
fn exp2_f64(t: f64) -> f64 {
    let shifted = t + ROUND_F64;
    let k = shifted - ROUND_F64;
    let r = (t - k) * core::f64::consts::LN_2;
    let p = (1.0 + r) + (r * r) * horner64(r, &EXP_E);
    let k_bits = shifted.to_bits().wrapping_sub(ROUND_F64.to_bits());
    let scale = f64::from_bits(k_bits.wrapping_add(1023) << 52);
    p * scale
}

/// Clamp keeping NaN (the comparisons are false for it).
#[inline(always)]
fn clamp_keep_nan64(t: f64, lo: f64, hi: f64) -> f64 {
    if t < lo {
        lo
    } else if t > hi {
        hi
    } else {
        t
    }
}

#[inline(always)]
fn exp_core(x: f32) -> f32 {
    // e^±160 is far outside f32, and keeps the exponent construction in range.
    exp_f64(clamp_keep_nan64(x as f64, -160.0, 160.0)) as f32
}

#[inline(always)]
fn exp2_core(x: f32) -> f32 {
    // 2^±160 is far outside f32, and keeps the exponent construction in range.
    exp2_f64(clamp_keep_nan64(x as f64, -160.0, 160.0)) as f32
}

/// ln x for a positive, finite, normal `f64`; relative error below 2^-44.
#[inline(always)]
fn log_f64_positive(x: f64) -> f64 {
    let bits = x.to_bits();
    let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    let big = m > core::f64::consts::SQRT_2;
    let m = if big { m * 0.5 } else { m };
    // The biased exponent as a float without an int→float conversion.
    let e = f64::from_bits(0x4330_0000_0000_0000 | (bits >> 52)) - (F64_INTEGRAL + 1023.0);
    let e = if big { e + 1.0 } else { e };
    // ln m = 2·atanh s with s = (m−1)/(m+1), |s| ≤ 0.172.
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let w = s * s;
    let s2 = s + s;
    let ln_m = s2 + s2 * (w * horner64(w, &LOG_W));
    e * LN2_HI + (e * LN2_LO + ln_m)
}

#[inline(always)]
fn log_core(x: f32) -> f32 {
    let regular = x > 0.0 && x < f32::INFINITY;
    let v = log_f64_positive(if regular { x as f64 } else { 1.0 }) as f32;
    if regular {
        v
    } else if x == 0.0 {
        f32::NEG_INFINITY
    } else if x == f32::INFINITY {
        x
    } else {
        f32::NAN
    }
}

/// C99 special cases of pow around a magnitude |a|^b computed by `magnitude`.
#[inline(always)]
fn pow_finish(a: f32, b: f32, magnitude: f32) -> f32 {
    let b_integral = floor_f32(b) == b;
    let half = b * 0.5;
    let b_odd = b_integral && b.abs() < 16_777_216.0 && floor_f32(half) != half;
    let signed = if a.is_sign_negative() && b_odd {
        -magnitude
    } else {
        magnitude
    };
    if b == 0.0 || a == 1.0 || (a == -1.0 && b.abs() == f32::INFINITY) {
        1.0
    } else if a < 0.0 && a > f32::NEG_INFINITY && !b_integral {
        f32::NAN
    } else {
        signed
    }
}

#[inline(always)]
fn pow_core(a: f32, b: f32) -> f32 {
    pow_finish(a, b, pow_magnitude(a, b as f64))
}

/// |a|^b before the special cases, `b` already widened to `f64`.
#[inline(always)]
fn pow_magnitude(a: f32, b: f64) -> f32 {
    pow_magnitude_from(pow_log_product(a, b))
}

/// The first half of [`pow_magnitude`]: b · ln |a|, clamped (NaN kept).
#[inline(always)]
fn pow_log_product(a: f32, b: f64) -> f64 {
    let abs_a = (a as f64).abs();
    let regular = abs_a > 0.0 && abs_a < f64::INFINITY;
    let ln_a = log_f64_positive(if regular { abs_a } else { 1.0 });
    // ln 0 = −∞, ln ∞ = ∞, NaN stays NaN.
    let ln_a = if regular {
        ln_a
    } else if abs_a == 0.0 {
        f64::NEG_INFINITY
    } else {
        abs_a
    };
    clamp_keep_nan64(b * ln_a, -200.0, 200.0)
}

/// The second half of [`pow_magnitude`]: e^t rounded to `f32`.
#[inline(always)]
fn pow_magnitude_from(t: f64) -> f32 {
    exp_f64(t) as f32
}

/// [`pow`] over lanes with one exponent for every lane: `out[i] = pow(a[i], b)`,
/// bit-identical to [`pow_lanes`] with `b` in every lane; `out` must be at least as long as
/// `a`.
///
/// Shaders nearly always raise to a constant (`pow(x, 32)`), so what [`pow`] decides per lane
/// from the exponent — zero, NaN, integral, odd, infinite — is decided once here, and the lane
/// loop keeps only the choices that depend on `a`, each the same operation as in [`pow`].
#[inline(always)]
pub fn pow_lanes_uniform(a: &[f32], b: f32, out: &mut [f32]) {
    let out = &mut out[..a.len()];
    if b == 0.0 {
        // pow(x, ±0) = 1 for every x, NaN included.
        out.fill(1.0);
        return;
    }
    if b.is_nan() {
        // Rare: the general lane loop (1 where a = 1, else NaN).
        for i in 0..a.len() {
            out[i] = pow_core(a[i], b);
        }
        return;
    }
    // As in `pow_finish`.
    let b_integral = floor_f32(b) == b;
    let half = b * 0.5;
    let b_odd = b_integral && b.abs() < 16_777_216.0 && floor_f32(half) != half;
    let b_infinite = b.abs() == f32::INFINITY;
    let wide = b as f64;
    // Two passes over at most 64 lanes, logarithm then exponential: each lane is one long
    // dependency chain, and two shorter loops let the CPU overlap more lanes.
    for (a, out) in a.chunks(64).zip(out.chunks_mut(64)) {
        let mut products = [0.0f64; 64];
        let t = &mut products[..a.len()];
        for i in 0..a.len() {
            t[i] = pow_log_product(a[i], wide);
        }
        if !b_integral {
            // Negative finite bases give NaN; b is finite, so a = −1 is not special.
            for i in 0..a.len() {
                let m = pow_magnitude_from(t[i]);
                out[i] = if a[i] == 1.0 {
                    1.0
                } else if a[i] < 0.0 && a[i] > f32::NEG_INFINITY {
                    f32::NAN
                } else {
                    m
                };
            }
        } else if b_odd {
            // Finite odd b: the sign of a carries over; a = −1 is not special.
            for i in 0..a.len() {
                let m = pow_magnitude_from(t[i]);
                out[i] = if a[i] == 1.0 {
                    1.0
                } else if a[i].is_sign_negative() {
                    -m
                } else {
                    m
                };
            }
        } else if b_infinite {
            for i in 0..a.len() {
                let m = pow_magnitude_from(t[i]);
                out[i] = if a[i] == 1.0 || a[i] == -1.0 { 1.0 } else { m };
            }
        } else {
            // Even integral b: |a|^b whatever the sign of a.
            for i in 0..a.len() {
                let m = pow_magnitude_from(t[i]);
                out[i] = if a[i] == 1.0 { 1.0 } else { m };
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// floor, ceil, fract, modulo
// ---------------------------------------------------------------------------------------------

/// The largest `f32` below 1.
const ONE_MINUS_ULP: f32 = 0.99999994;

#[inline(always)]
fn ceil_core(x: f32) -> f32 {
    -floor_f32(-x)
}

#[inline(always)]
fn fract_core(x: f32) -> f32 {
    let r = x - floor_f32(x);
    if r > ONE_MINUS_ULP {
        ONE_MINUS_ULP
    } else {
        r
    }
}

/// 2^29: below this quotient magnitude b·⌊a/b⌋ is exact in f64.
const MODULO_VECTOR_LIMIT: f64 = 536_870_912.0;

// `!(x < limit)` is deliberate: it is also true for NaN.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
#[inline(always)]
fn modulo_needs_fixup(a: f32, b: f32) -> bool {
    // Huge quotients, b = 0, infinities and NaN all fail the comparison.
    let q = a as f64 / b as f64;
    !(q.abs() < MODULO_VECTOR_LIMIT) || b.abs() == f32::INFINITY
}

/// Floored remainder, exact before the final rounding, for |a/b| < 2^29.
#[inline(always)]
fn modulo_core(a: f32, b: f32) -> f32 {
    let (ad, bd) = (a as f64, b as f64);
    let q = floor_f64(ad / bd);
    // q has at most 29 bits, so b·q is exact and so is the difference.
    let r = ad - bd * q;
    // The quotient may have rounded up to an integer: the remainder then has the wrong sign.
    let r = if r != 0.0 && ((r < 0.0) != (bd < 0.0)) {
        r + bd
    } else {
        r
    };
    // A zero remainder is +0 (as a − b·⌊a/b⌋ gives).
    (if r == 0.0 { 0.0 } else { r }) as f32
}

#[cold]
#[inline(never)]
fn modulo_slow(a: f32, b: f32) -> f32 {
    if a.is_nan() || b.is_nan() || a.is_infinite() || b == 0.0 {
        f32::NAN
    } else if b.is_infinite() {
        // The limit of a − b·⌊a/b⌋: a itself when a has b's sign, else ±∞.
        if a == 0.0 {
            0.0
        } else if (a < 0.0) == (b < 0.0) {
            a
        } else {
            b
        }
    } else {
        // fmod is exact; one correctly rounded addition moves it to b's sign.
        let r = a % b;
        if r == 0.0 {
            0.0
        } else if (r < 0.0) != (b < 0.0) {
            r + b
        } else {
            r
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Fast approximations (f32 throughout)
// ---------------------------------------------------------------------------------------------

/// 1/π and π = PI_HI + PI_LO with PI_HI of 8 bits (k·PI_HI exact for |k| < 2^16).
const INV_PI_F: f32 = core::f32::consts::FRAC_1_PI;
const PI_HI_F: f32 = 3.140625;
const PI_LO_F: f32 = 0.0009676535846665502;
/// (sin √z − √z)/z^{3/2} on z ∈ [0, (π/2)²]; absolute error 7.0e-9 (mpmath chebyfit).
const FAST_SIN_P: [f32; 4] = [
    2.634756391811781e-06,
    -0.00019822739488631103,
    0.008333242135096938,
    -0.16666665963821187,
];
/// (e^r − 1 − r)/r² on r ∈ [−ln2/2, ln2/2]; absolute error 6.5e-8 (mpmath chebyfit).
const FAST_EXP_E: [f32; 5] = [
    0.001392617611993558,
    0.008363173074513711,
    0.041666554662050534,
    0.1666657702559799,
    0.5,
];
/// (ln(1+f) − f + f²/2)/f³ on f ∈ [√½−1, √2−1]; absolute error 1.1e-6.
const FAST_LOG_L: [f32; 7] = [
    0.09048784427322608,
    -0.14030892198395475,
    0.14703899165718667,
    -0.16602718852981876,
    0.19984223247260396,
    -0.25000702550677173,
    0.3333341539881215,
];
const LN2_HI_F: f32 = 0.693359375;
const LN2_LO_F: f32 = -0.00021219444170128554;

/// sin on r ∈ [−π/2, π/2], clamped to [−1, 1], with a sign flip.
#[inline(always)]
fn fast_sin_reduced(r: f32, negate: u32) -> f32 {
    let z = r * r;
    let s = r + r * (z * horner32(z, &FAST_SIN_P));
    let s = f32::from_bits(s.to_bits() ^ negate);
    // NaN passes through clamp.
    s.clamp(-1.0, 1.0)
}

#[inline(always)]
fn fast_sin_core(x: f32) -> f32 {
    let shifted = x * INV_PI_F + ROUND_F32;
    let k = shifted - ROUND_F32;
    let r = (x - k * PI_HI_F) - k * PI_LO_F;
    // sin(kπ + r) = (−1)^k sin r.
    fast_sin_reduced(r, shifted.to_bits() << 31)
}

#[inline(always)]
fn fast_cos_core(x: f32) -> f32 {
    // x = (q + ½)π + r, cos x = (−1)^(q+1) sin r.
    let shifted = (x * INV_PI_F - 0.5) + ROUND_F32;
    let h = (shifted - ROUND_F32) + 0.5;
    let r = (x - h * PI_HI_F) - h * PI_LO_F;
    fast_sin_reduced(r, (!shifted.to_bits()) << 31)
}

/// Clamp keeping NaN.
#[inline(always)]
fn clamp_keep_nan32(t: f32, lo: f32, hi: f32) -> f32 {
    if t < lo {
        lo
    } else if t > hi {
        hi
    } else {
        t
    }
}

#[inline(always)]
fn fast_exp_core(x: f32) -> f32 {
    // e^89 overflows and e^−104 underflows to zero; the clamp keeps 2^k constructible.
    let x = clamp_keep_nan32(x, -104.0, 89.0);
    let shifted = x * core::f32::consts::LOG2_E + ROUND_F32;
    let k = shifted - ROUND_F32;
    let r = (x - k * LN2_HI_F) - k * LN2_LO_F;
    let p = (1.0 + r) + (r * r) * horner32(r, &FAST_EXP_E);
    // Scale by 2^k in two halves so that k ∈ [−150, 129] never leaves the exponent range.
    let k_int = shifted.to_bits().wrapping_sub(ROUND_F32.to_bits()) as i32;
    let k1 = k_int >> 1;
    let k2 = k_int - k1;
    let s1 = f32::from_bits(((k1 + 127) as u32) << 23);
    let s2 = f32::from_bits(((k2 + 127) as u32) << 23);
    (p * s1) * s2
}

#[inline(always)]
fn fast_log_core(x: f32) -> f32 {
    let regular = x > 0.0 && x < f32::INFINITY;
    let subnormal = x < f32::MIN_POSITIVE;
    let xs = if subnormal { x * F32_INTEGRAL } else { x };
    let bits = xs.to_bits();
    let m = f32::from_bits((bits & 0x7f_ffff) | 0x3f80_0000);
    let big = m > core::f32::consts::SQRT_2;
    let m = if big { m * 0.5 } else { m };
    let biased = f32::from_bits(0x4b00_0000 | ((bits >> 23) & 0xff)) - (F32_INTEGRAL + 127.0);
    let e = biased + if big { 1.0 } else { 0.0 } - if subnormal { 23.0 } else { 0.0 };
    let f = m - 1.0;
    let p = f + (f * f) * (f * horner32(f, &FAST_LOG_L) - 0.5);
    let v = e * LN2_HI_F + (e * LN2_LO_F + p);
    if regular {
        v
    } else if x == 0.0 {
        f32::NEG_INFINITY
    } else if x == f32::INFINITY {
        x
    } else {
        f32::NAN
    }
}

#[inline(always)]
fn fast_pow_core(a: f32, b: f32) -> f32 {
    let magnitude = fast_exp_core(b * fast_log_core(a.abs()));
    pow_finish(a, b, magnitude)
}

// ---------------------------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------------------------

/// Any lane of `x` needs the scalar pass?
#[inline(always)]
fn any_lane(x: &[f32], needs: impl Fn(f32) -> bool) -> bool {
    let mut any = 0u32;
    for &v in x {
        any |= u32::from(needs(v));
    }
    any != 0
}

macro_rules! unary {
    ($($(#[$doc:meta])* $name:ident, $lanes:ident, $core:ident $(, $needs:ident, $slow:ident)?;)*) => {$(
        $(#[$doc])*
        #[inline]
        pub fn $name(x: f32) -> f32 {
            $(if $needs(x) { return $slow(x); })?
            $core(x)
        }
        #[doc = concat!("[`", stringify!($name), "`] over lanes: `out[i] = ", stringify!($name),
            "(x[i])`, bit-identical to the scalar function; `out` must be at least as long as `x`.")]
        #[inline(always)]
        pub fn $lanes(x: &[f32], out: &mut [f32]) {
            let out = &mut out[..x.len()];
            for i in 0..x.len() {
                out[i] = $core(x[i]);
            }
            $(if any_lane(x, $needs) {
                for i in 0..x.len() {
                    if $needs(x[i]) {
                        out[i] = $slow(x[i]);
                    }
                }
            })?
        }
    )*};
}

macro_rules! binary {
    ($($(#[$doc:meta])* $name:ident, $lanes:ident, $core:ident $(, $needs:ident, $slow:ident)?;)*) => {$(
        $(#[$doc])*
        #[inline]
        pub fn $name(a: f32, b: f32) -> f32 {
            $(if $needs(a, b) { return $slow(a, b); })?
            $core(a, b)
        }
        #[doc = concat!("[`", stringify!($name), "`] over lanes: `out[i] = ", stringify!($name),
            "(a[i], b[i])`, bit-identical to the scalar function; `b` and `out` must be at least \
            as long as `a`.")]
        #[inline(always)]
        pub fn $lanes(a: &[f32], b: &[f32], out: &mut [f32]) {
            let out = &mut out[..a.len()];
            let b = &b[..a.len()];
            for i in 0..a.len() {
                out[i] = $core(a[i], b[i]);
            }
            $({
                let mut any = 0u32;
                for i in 0..a.len() {
                    any |= u32::from($needs(a[i], b[i]));
                }
                if any != 0 {
                    for i in 0..a.len() {
                        if $needs(a[i], b[i]) {
                            out[i] = $slow(a[i], b[i]);
                        }
                    }
                }
            })?
        }
    )*};
}

unary! {
    /// Largest integer ≤ x; exact. ±0, ±∞ and NaN are returned unchanged; floor(−0.5) = −1.
    floor, floor_lanes, floor_f32;
    /// Smallest integer ≥ x; exact. ±0, ±∞ and NaN are returned unchanged; ceil(−0.5) = −0.
    ceil, ceil_lanes, ceil_core;
    /// x − floor(x), correctly rounded and then limited to the largest `f32` below 1 (for tiny
    /// negative x the exact value rounds to 1), so the result is always in [0, 1).
    /// fract(±∞) = NaN, fract(NaN) = NaN.
    fract, fract_lanes, fract_core;
    /// Sine, ≤ 1 ulp for every finite x (Payne–Hanek reduction beyond |x| ≥ 2^20).
    /// sin(±0) = ±0, sin(±∞) = NaN, sin(NaN) = NaN.
    sin, sin_lanes, sin_core, trig_needs_fixup, sin_huge;
    /// Cosine, ≤ 1 ulp for every finite x. cos(±0) = 1, cos(±∞) = NaN, cos(NaN) = NaN.
    cos, cos_lanes, cos_core, trig_needs_fixup, cos_huge;
    /// Tangent, ≤ 1 ulp for every finite x (no f32 is close enough to a pole to overflow).
    /// tan(±0) = ±0, tan(±∞) = NaN, tan(NaN) = NaN.
    tan, tan_lanes, tan_core, trig_needs_fixup, tan_huge;
    /// Arc sine in [−π/2, π/2], ≤ 1 ulp. asin(±0) = ±0; |x| > 1, ±∞ and NaN give NaN.
    asin, asin_lanes, asin_core;
    /// Arc cosine in [0, π], ≤ 1 ulp. acos(1) = +0; |x| > 1, ±∞ and NaN give NaN.
    acos, acos_lanes, acos_core;
    /// Arc tangent in [−π/2, π/2], ≤ 1 ulp. atan(±0) = ±0, atan(±∞) = ±π/2 (rounded),
    /// atan(NaN) = NaN.
    atan, atan_lanes, atan_core;
    /// e^x, ≤ 1 ulp including subnormal results. exp(±0) = 1, exp(x > 88.72…) = +∞,
    /// exp(x < −103.97…) = +0, exp(+∞) = +∞, exp(−∞) = +0, exp(NaN) = NaN.
    exp, exp_lanes, exp_core;
    /// 2^x, ≤ 1 ulp including subnormal results, exact at integers. exp2(±0) = 1,
    /// exp2(x ≥ 128) = +∞, exp2(x < −150) = +0, exp2(+∞) = +∞, exp2(−∞) = +0,
    /// exp2(NaN) = NaN.
    exp2, exp2_lanes, exp2_core;
    /// Natural logarithm, ≤ 1 ulp including subnormal x. log(±0) = −∞, log(1) = +0,
    /// log(x < 0) = NaN, log(+∞) = +∞, log(−∞) = NaN, log(NaN) = NaN.
    log, log_lanes, log_core;
    /// Fast sine: f32 reduction by π and a degree-9 polynomial, clamped to [−1, 1].
    /// Measured absolute error 1.3e-7 for |x| ≤ 100 and 1.5e-7 for |x| ≤ 10⁴ (tests assert
    /// 1.5e-7 and 2e-7); beyond, the reduction error grows like |x|·2e-11 (meaningless past
    /// |x| ≈ 2·10⁵, but always in [−1, 1]). fast_sin(±∞) = NaN, fast_sin(NaN) = NaN; the sign of a zero is not kept.
    fast_sin, fast_sin_lanes, fast_sin_core;
    /// Fast cosine, same method and error bounds as [`fast_sin`]. fast_cos(±∞) = NaN,
    /// fast_cos(NaN) = NaN.
    fast_cos, fast_cos_lanes, fast_cos_core;
    /// Fast e^x: f32 reduction by ln 2 and a degree-6 polynomial. Measured relative error
    /// 1.2e-7 (≈ 2 ulp) for normal results; subnormal results (x < −87.34) are computed with
    /// the same relative error before the final rounding. Overflow to +∞ for x > 88.72,
    /// +0 for x < −104; fast_exp(+∞) = +∞, fast_exp(−∞) = +0, fast_exp(NaN) = NaN.
    fast_exp, fast_exp_lanes, fast_exp_core;
    /// Fast natural logarithm: f32 exponent split and a degree-9 polynomial. Measured absolute
    /// error 6.3e-8 for x ∈ [0.5, 2], relative error 1.2e-7 elsewhere (subnormals included). Special values as
    /// [`log`]: ±0 → −∞, x < 0 → NaN, +∞ → +∞, NaN → NaN.
    fast_log, fast_log_lanes, fast_log_core;
}

binary! {
    /// a^b with the C99 special cases: pow(x, ±0) = 1 even for NaN x; pow(1, y) = 1 even for NaN y;
    /// pow(−1, ±∞) = 1; negative a with integral b gives ±|a|^b (negative for odd b), with
    /// non-integral finite b gives NaN; pow(±0, b<0) = ±∞ (sign only for odd b), pow(±0, b>0) =
    /// ±0; pow(x, −∞) = +∞ for |x| < 1, +0 for |x| > 1; pow(x, +∞) the reverse; pow(−∞, b)
    /// = pow(−0, −b); pow(+∞, b<0) = +0, pow(+∞, b>0) = +∞; any other NaN gives NaN.
    /// ≤ 1 ulp for all finite inputs, including subnormal and overflowing results.
    pow, pow_lanes, pow_core;
    /// Fast a^b = fast_exp(b · fast_log(|a|)) with the same special cases as [`pow`]. The relative
    /// error is below 3e-7 + 1.5e-7·|b·ln a| (measured max 3.8e-6 for a ∈ [1e-3, 1e3],
    /// b ∈ [−8, 8]): the f32 product b·ln a carries an absolute error that exp turns relative.
    fast_pow, fast_pow_lanes, fast_pow_core;
    /// atan2(a, b): the angle of the point (x = b, y = a) in [−π, π], ≤ 1 ulp, with the C99
    /// special cases: atan2(±0, +0) = ±0, atan2(±0, −0) = ±π, atan2(±0, b<0) = ±π,
    /// atan2(a≠0, ±0) = ±π/2, atan2(±a, −∞) = ±π and atan2(±a, +∞) = ±0 for finite a,
    /// atan2(±∞, finite) = ±π/2, atan2(±∞, −∞) = ±3π/4, atan2(±∞, +∞) = ±π/4; NaN gives NaN.
    atan2, atan2_lanes, atan2_core;
    /// GLSL `mod`: the floored remainder a − b·⌊a/b⌋ (sign of b), computed exactly and rounded
    /// once (so |result| ≤ |b|; it equals b only when the exact remainder rounds to it).
    /// A zero remainder is +0. b = 0, a = ±∞ or any NaN gives NaN; for finite a and b = ±∞ the
    /// result is a if a has b's sign (or is 0), else b (the limit of the formula).
    modulo, modulo_lanes, modulo_core, modulo_needs_fixup, modulo_slow;
}
