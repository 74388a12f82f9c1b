//! `math::pow_lanes_uniform` (one exponent for every lane, what the interpreter runs when a
//! `pow` exponent is the same in every lane) against `math::pow_lanes` with that exponent in
//! every lane: bit for bit, on the SSE2 baseline and the AVX2 build. Which NaN comes out is
//! not compared (any NaN equals any NaN): the VM does not specify NaN payloads, and LLVM may
//! commute `b * ln a` differently in different loops (docs/optimizer.md, *Exactness*).

use poxel_vm::math;

const LANES: usize = 64;

type General = fn(&[f32; LANES], &[f32; LANES], &mut [f32; LANES]);
type Uniform = fn(&[f32; LANES], f32, &mut [f32; LANES]);

fn general_baseline(a: &[f32; LANES], b: &[f32; LANES], out: &mut [f32; LANES]) {
    math::pow_lanes(a, b, out)
}

fn uniform_baseline(a: &[f32; LANES], b: f32, out: &mut [f32; LANES]) {
    math::pow_lanes_uniform(a, b, out)
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::LANES;
    use poxel_vm::math;

    /// # Safety
    /// The CPU must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn general(a: &[f32; LANES], b: &[f32; LANES], out: &mut [f32; LANES]) {
        math::pow_lanes(a, b, out)
    }

    /// # Safety
    /// The CPU must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn uniform(a: &[f32; LANES], b: f32, out: &mut [f32; LANES]) {
        math::pow_lanes_uniform(a, b, out)
    }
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

/// The kernel pairs to compare: (general, uniform), baseline and (when the CPU has it) AVX2.
fn kernels() -> Vec<(&'static str, General, Uniform)> {
    let mut k: Vec<(&'static str, General, Uniform)> =
        vec![("baseline", general_baseline, uniform_baseline)];
    #[cfg(target_arch = "x86_64")]
    if avx2_available() {
        fn general(a: &[f32; LANES], b: &[f32; LANES], out: &mut [f32; LANES]) {
            // Safety: only listed when the CPU has AVX2 and FMA.
            unsafe { avx2::general(a, b, out) }
        }
        fn uniform(a: &[f32; LANES], b: f32, out: &mut [f32; LANES]) {
            // Safety: as above.
            unsafe { avx2::uniform(a, b, out) }
        }
        k.push(("avx2", general, uniform));
    }
    k
}

/// Compares, for every kernel pair, the uniform kernel against the general one of the same
/// instruction set, and every general kernel against the first, over the bases with bits
/// `offset + (block * 64 + lane) * stride` for `block` in `blocks`. Panics at the first
/// difference.
fn compare(
    kernels: &[(&'static str, General, Uniform)],
    b: f32,
    blocks: impl Iterator<Item = u64>,
    offset: u32,
    stride: u32,
) {
    let bs = [b; LANES];
    let mut a = [0.0f32; LANES];
    let mut first = [0.0f32; LANES];
    let mut general_out = [0.0f32; LANES];
    let mut uniform_out = [0.0f32; LANES];
    for block in blocks {
        for (i, x) in a.iter_mut().enumerate() {
            let k = (block * LANES as u64 + i as u64) as u32;
            *x = f32::from_bits(offset.wrapping_add(k.wrapping_mul(stride)));
        }
        for (k, (name, general, uniform)) in kernels.iter().enumerate() {
            general(&a, &bs, &mut general_out);
            uniform(&a, b, &mut uniform_out);
            if k == 0 {
                first = general_out;
            }
            for i in 0..LANES {
                let (u, g, f) = (uniform_out[i], general_out[i], first[i]);
                assert!(
                    same(u, g) && same(g, f),
                    "pow({:e} = {:#x}, {b:e}) by {name}: uniform {u:e} ({:#x}), general {g:e} \
                     ({:#x}), first instruction set {f:e} ({:#x})",
                    a[i],
                    a[i].to_bits(),
                    u.to_bits(),
                    g.to_bits(),
                    f.to_bits(),
                );
            }
        }
    }
}

/// The same bits, or both NaN.
fn same(x: f32, y: f32) -> bool {
    x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan())
}

/// Exponents the shaders use, every special class (zeros, NaN, infinities, ±1, odd, even,
/// integral beyond 2^24, non-integral, tiny, huge) and a few random bit patterns.
fn exponents() -> Vec<f32> {
    let mut v = vec![
        32.0,
        60.0,
        0.25,
        2.0,
        -1.0,
        0.5,
        200.0,
        10.0,
        0.0,
        -0.0,
        f32::NAN,
        -f32::NAN,
        f32::from_bits(0x7f80_0001),
        f32::INFINITY,
        f32::NEG_INFINITY,
        1.0,
        3.0,
        -3.0,
        -2.0,
        5.0,
        16_777_215.0,
        16_777_216.0,
        16_777_218.0,
        8_388_609.0,
        -8_388_609.0,
        1e30,
        -1e30,
        f32::MAX,
        f32::MIN_POSITIVE,
        1e-45,
        -1e-45,
        2.2,
        1.0 / 2.2,
        -0.5,
        -1.5,
        100.5,
    ];
    let mut s = 0x2545_f491_4f6c_dd1du64;
    for _ in 0..12 {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        v.push(f32::from_bits(s as u32));
    }
    v
}

/// Every exponent over a sample of 2^20 bases spread across all bit patterns (an odd stride
/// visits every sign, exponent and many mantissas), plus the first 2^16 patterns of each sign
/// (zeros and subnormals) and the specials.
#[test]
fn uniform_exponent_matches_general_pow_sampled() {
    let kernels = kernels();
    for b in exponents() {
        compare(&kernels, b, 0..(1 << 20) / LANES as u64, 0, 4093);
        // Zeros, subnormals and the smallest normals of both signs.
        compare(&kernels, b, 0..(1 << 16) / LANES as u64, 0, 1);
        compare(&kernels, b, 0..(1 << 16) / LANES as u64, 0x8000_0000, 1);
        for special in [
            1.0f32,
            -1.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
        ] {
            // The 64 patterns around the special value.
            compare(&kernels, b, 0..1, special.to_bits().wrapping_sub(32), 1);
        }
    }
}

/// Every one of the 2^32 bases for the exponents in `POXEL_POW_EXPONENTS` (comma-separated;
/// default: 32, 60, 0.25, 2, -1, 0.5, 200, 10), uniform against general on the AVX2 build
/// (the baseline too with `POXEL_POW_BASELINE=1`, about three times slower). Release build:
/// about 30 s per exponent on AVX2.
#[test]
#[ignore = "exhaustive over all 2^32 bases: run by hand in release"]
fn uniform_exponent_matches_general_pow_exhaustive() {
    let list = std::env::var("POXEL_POW_EXPONENTS")
        .unwrap_or_else(|_| "32,60,0.25,2,-1,0.5,200,10".to_string());
    let mut kernels = kernels();
    if std::env::var("POXEL_POW_BASELINE").is_err() && kernels.len() > 1 {
        kernels.remove(0);
    }
    for b in list
        .split(',')
        .map(|s| s.trim().parse::<f32>().expect("an exponent"))
    {
        let start = std::time::Instant::now();
        compare(&kernels, b, 0..(1u64 << 32) / LANES as u64, 0, 1);
        let names: Vec<_> = kernels.iter().map(|k| k.0).collect();
        eprintln!(
            "pow(·, {b}): all 2^32 bases identical ({names:?}) in {:.1?}",
            start.elapsed()
        );
    }
}
