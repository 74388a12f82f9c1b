//! Deterministic random numbers: every camera sample has its own stream, seeded by pixel,
//! sample index and the scene's seed only, so a pixel's value does not depend on which other
//! pixels are rendered, in which tile or on which thread.
//!
//! Two kinds of numbers come from here: a ray's stream ([`Rng`]), which the renderer draws from
//! in the order it needs numbers (light points, the ray budget's roulette), and the shaders'
//! sampler ([`sample_dimensions`]): dimension `k` of a ray is a pure function of the ray's
//! sampler key and `k`, so a shader that asks for the same dimension twice gets the same
//! number, and different dimensions are independent.

/// A small counter-based generator (SplitMix64): cheap to seed and to fork.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Rng(u64);

/// The SplitMix64 finalizer: a bijective 64-bit mix.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Rng {
    /// The stream of sample `sample` of pixel `(x, y)` for the scene seed `seed` (seed 0 gives
    /// the streams renders had before seeds existed).
    pub fn for_sample(x: u32, y: u32, sample: u32, seed: u64) -> Rng {
        let key = ((y as u64) << 32 | x as u64)
            ^ mix64(sample as u64 ^ 0x005e_ed0f_9011)
            ^ seed.wrapping_mul(0x9e37_79b9_7f4a_7c15);
        Rng(mix64(key))
    }

    /// A stream from an arbitrary seed.
    pub fn new(seed: u64) -> Rng {
        Rng(mix64(seed))
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix64(self.0)
    }

    /// A uniform float in `[0, 1)` (24 random bits).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    /// The sampler key of a ray whose stream starts here ([`sample_dimensions`]): fixed for
    /// the ray, whatever it later draws from its stream.
    pub fn key(&self) -> u64 {
        mix64(self.0 ^ 0x243f_6a88_85a3_08d3)
    }

    /// An independent stream derived from this one (for a secondary ray).
    pub fn fork(&mut self) -> Rng {
        Rng::new(self.next_u64())
    }
}

/// Dimensions `dim`, `dim + 1` and `dim + 2` of the ray with sampler key `key`: uniform
/// numbers in `[0, 1)` (24 bits each), independent across dimensions and keys.
pub fn sample_dimensions(key: u64, dim: u32) -> [f32; 3] {
    let base = mix64(key ^ 0x5a3c_0f1e_d2b4_9687);
    std::array::from_fn(|c| {
        let bits = mix64(base ^ (dim as u64 + c as u64).wrapping_mul(0xd1b5_4a32_d192_ed03));
        (bits >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    })
}

/// The image-plane offset in `[0, 1)²` of sample `s` of `spp`: the first `k²` samples
/// (`k = ⌊√spp⌋`) are jittered in a `k × k` grid, any remaining ones are uniform.
pub fn stratified(s: u32, spp: u32, rng: &mut Rng) -> (f32, f32) {
    let k = (spp as f64).sqrt().floor() as u32;
    let (jx, jy) = (rng.next_f32(), rng.next_f32());
    if s < k * k {
        let (cx, cy) = (s % k, s / k);
        ((cx as f32 + jx) / k as f32, (cy as f32 + jy) / k as f32)
    } else {
        (jx, jy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let mut a = Rng::for_sample(3, 4, 0, 0);
        let mut b = Rng::for_sample(3, 4, 0, 0);
        let mut c = Rng::for_sample(4, 3, 0, 0);
        let xs: Vec<f32> = (0..8).map(|_| a.next_f32()).collect();
        let ys: Vec<f32> = (0..8).map(|_| b.next_f32()).collect();
        let zs: Vec<f32> = (0..8).map(|_| c.next_f32()).collect();
        assert_eq!(xs, ys);
        assert_ne!(xs, zs);
        assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x)));
    }

    #[test]
    fn seeds_change_the_streams() {
        let mut a = Rng::for_sample(3, 4, 0, 0);
        let mut b = Rng::for_sample(3, 4, 0, 7);
        assert_ne!(a.next_u64(), b.next_u64());
    }

    #[test]
    fn sampler_dimensions_are_pure_uniform_and_overlap_consistently() {
        assert_eq!(sample_dimensions(5, 3), sample_dimensions(5, 3));
        // Dimension 4 is the second number of a query at 3 and the first of one at 4.
        assert_eq!(sample_dimensions(5, 3)[1], sample_dimensions(5, 4)[0]);
        assert_ne!(sample_dimensions(5, 3), sample_dimensions(6, 3));
        // The mean and variance of many dimensions are those of U(0, 1).
        let n = 30_000;
        let xs: Vec<f64> = (0..n)
            .flat_map(|k| sample_dimensions(k as u64, 11))
            .map(f64::from)
            .collect();
        assert!(xs.iter().all(|x| (0.0..1.0).contains(x)));
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!((mean - 0.5).abs() < 0.005, "{mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.002, "{var}");
    }

    #[test]
    fn stratified_samples_cover_every_cell() {
        let mut rng = Rng::new(1);
        let mut seen = [false; 16];
        for s in 0..16 {
            let (x, y) = stratified(s, 16, &mut rng);
            seen[(y * 4.0) as usize * 4 + (x * 4.0) as usize] = true;
        }
        assert!(seen.iter().all(|&b| b));
    }
}
