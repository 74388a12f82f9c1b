//! The stratified sampler: the unit square of each dimension pair split into `nx × ny = spp`
//! strata, one jittered point per stratum, the strata of each pair (and pixel) visited in
//! their own random order so that pairs are not correlated with each other (pbrt's
//! `StratifiedSampler`).

use super::mix64;

/// The columns of the strata of `spp` samples: the largest divisor of `spp` not above its
/// square root (the rows are `spp / columns`; a prime `spp` gets one column).
pub(super) fn columns(spp: u32) -> u32 {
    let mut nx = spp.max(1).isqrt();
    while !spp.is_multiple_of(nx) {
        nx -= 1;
    }
    nx
}

/// The pair of sample `index` of `spp` (strata `columns × spp / columns`) in the dimension
/// hashed (with pixel and seed) as `key`: each of the `spp` strata holds the point of exactly
/// one sample index in `0..spp`.
pub(super) fn pair(key: u64, index: u32, spp: u32, columns: u32) -> [u32; 2] {
    let stratum = permute(index % spp, spp, key as u32);
    let jitter = mix64(key ^ (index as u64).wrapping_mul(0xd1b5_4a32_d192_ed03));
    let rows = spp / columns;
    let at = |cell: u32, cells: u32, bits: u32| -> u32 {
        // (cell + jitter) / cells as a 32-bit fraction, below 1.
        (((cell as u64) << 32 | bits as u64) / cells as u64) as u32
    };
    [
        at(stratum % columns, columns, (jitter >> 32) as u32),
        at(stratum / columns, rows, jitter as u32),
    ]
}

/// Element `i` of a random permutation of `0..n` chosen by `seed` (Kensler 2013, "Correlated
/// Multi-Jittered Sampling": a hash that is a bijection on the next power of two, walked
/// until it lands below `n`; each step is invertible on the masked bits).
pub(super) fn permute(mut i: u32, n: u32, seed: u32) -> u32 {
    debug_assert!(i < n);
    let w = n.next_power_of_two().wrapping_sub(1);
    loop {
        i ^= seed;
        i = i.wrapping_mul(0xe170_893d);
        i ^= seed >> 16;
        i ^= (i & w) >> 4;
        i ^= seed >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= seed >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | seed >> 27);
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            return (i.wrapping_add(seed)) % n;
        }
    }
}
