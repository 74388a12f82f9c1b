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

/// Dimension `dim` (0 or 1) of Sobol's point number `index`, as a 32-bit fraction: the XOR of
/// the generator columns of the index's set bits.
pub(super) const fn sobol(index: u32, dim: usize) -> u32 {
    let mut v = 0;
    let mut j = 0;
    while j < 32 {
        if index >> j & 1 != 0 {
            v ^= GENERATORS[dim][j];
        }
        j += 1;
    }
    v
}

/// Dimension 1 of Sobol's sequence by bytes of the index: `BYTES[k][b]` is the XOR of the
/// columns `8k … 8k + 7` selected by the byte `b` (so a point costs four lookups, not a
/// branch per index bit).
static BYTES: [[u32; 256]; 4] = bytes();

const fn bytes() -> [[u32; 256]; 4] {
    let mut t = [[0; 256]; 4];
    let mut k = 0;
    while k < 4 {
        let mut b = 0;
        while b < 256 {
            t[k][b] = sobol((b as u32) << (8 * k), 1);
            b += 1;
        }
        k += 1;
    }
    t
}

/// Dimensions 0 and 1 of Sobol's point number `index` ([`sobol`], fast): dimension 0 is the
/// index's bits reversed.
#[inline]
pub(super) fn sobol_pair(index: u32) -> [u32; 2] {
    let [b0, b1, b2, b3] = index.to_le_bytes();
    let v = BYTES[0][b0 as usize]
        ^ BYTES[1][b1 as usize]
        ^ BYTES[2][b2 as usize]
        ^ BYTES[3][b3 as usize];
    [index.reverse_bits(), v]
}

/// The pair of dimension id `id` of sample `index` of the pixel hashed as `pixel`.
pub(super) fn pair(pixel: u64, index: u32, id: u64) -> [u32; 2] {
    let h = mix64(pixel ^ id);
    let shuffle = mix64(h ^ 0x7f4a_7c15_9e37_79b9) as u32;
    let [u, v] = sobol_pair(owen_scramble(index, shuffle));
    [
        owen_scramble(u, h as u32),
        owen_scramble(v, (h >> 32) as u32),
    ]
}
