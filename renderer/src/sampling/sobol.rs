//! The Owen-scrambled Sobol sampler with padding: every dimension pair is the first two
//! dimensions of Sobol's sequence, a (0, 2)-sequence in base 2 — each aligned block of `2^m`
//! indices puts one point in every elementary interval of area `2^-m` — with the sample index
//! shuffled and both coordinates Owen-scrambled by hashes of (pixel, seed, dimension id)
//! (pbrt-v4's `PaddedSobolSampler`; Burley 2020, "Practical Hash-based Owen Scrambling").
//! The shuffle is itself an Owen scrambling of the index in reversed bit order, so it
//! permutes the indices `0..2^m` onto one aligned block: the first `2^m` samples of a pixel
//! keep the (0, m, 2)-net property in every pair, whatever the number of dimensions.

use super::{mix64, owen_scramble};

/// The generator matrices of Sobol's first two dimensions, column `j` the contribution of
/// bit `j` of the index (bit 31 of a column is the first binary digit): dimension 0 is van der
/// Corput's radical inverse (the identity in reversed order), dimension 1 comes from the
/// primitive polynomial `x + 1` with `m₁ = 1`, i.e. `v_j = v_{j−1} ⊕ (v_{j−1} >> 1)`
/// (Pascal's triangle mod 2).
pub const GENERATORS: [[u32; 32]; 2] = generators();

const fn generators() -> [[u32; 32]; 2] {
    let mut g = [[0; 32]; 2];
    let mut v = 1u32 << 31;
    let mut j = 0;
    while j < 32 {
        g[0][j] = 1 << (31 - j);
        g[1][j] = v;
        v ^= v >> 1;
        j += 1;
    }
    g
}

/// Dimension `dim` (0 or 1) of Sobol's point number `index`, as a 32-bit fraction.
#[inline]
pub(super) fn sobol(index: u32, dim: usize) -> u32 {
    let mut v = 0;
    let mut i = index;
    let mut j = 0;
    while i != 0 {
        if i & 1 != 0 {
            v ^= GENERATORS[dim][j];
        }
        i >>= 1;
        j += 1;
    }
    v
}

/// The pair of dimension id `id` of sample `index` of the pixel hashed as `pixel`.
pub(super) fn pair(pixel: u64, index: u32, id: u64) -> [u32; 2] {
    let h = mix64(pixel ^ id);
    let shuffle = mix64(h ^ 0x7f4a_7c15_9e37_79b9) as u32;
    let i = owen_scramble(index, shuffle);
    [
        owen_scramble(sobol(i, 0), h as u32),
        owen_scramble(sobol(i, 1), (h >> 32) as u32),
    ]
}
