//! The Owen-scrambled Sobol sampler with padding: every dimension pair is the first two
//! dimensions of Sobol's sequence, a (0, 2)-sequence in base 2 — each aligned block of `2^m`
//! indices puts one point in every elementary interval of area `2^-m` — with the sample index
//! shuffled and both coordinates Owen-scrambled by hashes of (pixel, seed, dimension id)
//! (pbrt-v4's `PaddedSobolSampler`; Burley 2020, "Practical Hash-based Owen Scrambling").
//! The shuffle is itself an Owen scrambling of the index in reversed bit order, so it
//! permutes the indices `0..2^m` onto one aligned block: the first `2^m` samples of a pixel
//! keep the (0, m, 2)-net property in every pair, whatever the number of dimensions.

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

/// The Laine–Karras permutation of `v` in reversed bit order (bit 0 the first binary digit):
/// each bit is flipped by a hash of `seed` and the bits below it — multiplying by an even
/// number, or adding, changes a bit only as a function of the lower ones, multiplying by an
/// odd number keeps the bit itself — so, read as a reversed fraction, aligned intervals map
/// onto aligned intervals of the same size: Owen scrambling (Burley 2020, "Practical
/// Hash-based Owen Scrambling"; the constants are those of pbrt-v4's `FastOwenScrambler`).
#[inline]
fn laine_karras(mut v: u32, seed: u32) -> u32 {
    v ^= v.wrapping_mul(0x3d20_adea);
    v = v.wrapping_add(seed);
    v = v.wrapping_mul((seed >> 16) | 1);
    v ^= v.wrapping_mul(0x0552_6c56);
    v ^= v.wrapping_mul(0x53a2_2864);
    v
}

/// Hash-based Owen scrambling of the fraction `v` (bit 31 first): [`laine_karras`] in the
/// reversed order (the definition [`pair`] is tested against).
#[cfg(test)]
pub(super) fn owen_scramble(v: u32, seed: u32) -> u32 {
    laine_karras(v.reverse_bits(), seed).reverse_bits()
}

/// Dimension 1 of Sobol's sequence in reversed bit order, by bytes: `REVERSED_BYTES[k][b]` is
/// `sobol(R(x), 1)` reversed for `x = b << 8k` (`R` the bit reversal), so the dimension of an
/// index given reversed comes out reversed — ready for [`laine_karras`] — in four lookups,
/// with neither reversal.
static REVERSED_BYTES: [[u32; 256]; 4] = reversed_bytes();

const fn reversed_bytes() -> [[u32; 256]; 4] {
    let mut t = [[0; 256]; 4];
    let mut k = 0;
    while k < 4 {
        let mut b = 0;
        while b < 256 {
            t[k][b] = sobol(((b as u32) << (8 * k)).reverse_bits(), 1).reverse_bits();
            b += 1;
        }
        k += 1;
    }
    t
}

/// `sobol(R(x), 1)` reversed, for `x` an index's bits reversed.
#[inline]
pub(super) fn reversed_sobol1(x: u32) -> u32 {
    let [b0, b1, b2, b3] = x.to_le_bytes();
    REVERSED_BYTES[0][b0 as usize]
        ^ REVERSED_BYTES[1][b1 as usize]
        ^ REVERSED_BYTES[2][b2 as usize]
        ^ REVERSED_BYTES[3][b3 as usize]
}

/// The pair of sample `index` (given as `index.reverse_bits()`) in the dimension hashed with
/// pixel and seed as `key`: the index shuffled by an Owen scrambling (seed: `key`'s low
/// half), then dimensions 0 and 1 of Sobol's point of the shuffled index, each
/// Owen-scrambled (seeds: `key`'s high half and the high half of `key` times an odd
/// constant). Equal to
/// `[owen(sobol(i, 0), s₁), owen(sobol(i, 1), s₂)]` with `i = owen(index, s₀)`, computed in
/// reversed bit order to need two reversals, not six: the shuffled index reversed is
/// dimension 0's unscrambled point, and dimension 1 is tabulated in that order.
#[inline]
pub(super) fn pair(key: u64, reversed_index: u32) -> [u32; 2] {
    let shuffled = laine_karras(reversed_index, key as u32);
    let u = laine_karras(shuffled.reverse_bits(), (key >> 32) as u32);
    let v = laine_karras(
        reversed_sobol1(shuffled),
        (key.wrapping_mul(0xd1b5_4a32_d192_ed03) >> 32) as u32,
    );
    // One 64-bit reversal reverses both: `u` lands in the high half, `v` in the low one.
    let both = (((v as u64) << 32) | u as u64).reverse_bits();
    [(both >> 32) as u32, both as u32]
}

/// The first number of [`pair`] alone (dimension 0 of the same point), for a draw that needs
/// one more number after whole pairs: half the work.
#[inline]
pub(super) fn first(key: u64, reversed_index: u32) -> u32 {
    let shuffled = laine_karras(reversed_index, key as u32);
    laine_karras(shuffled.reverse_bits(), (key >> 32) as u32).reverse_bits()
}
