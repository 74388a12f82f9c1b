//! The independent sampler: every pair a hash of (pixel, sample index, dimension id).

use super::mix64;

/// The pair of dimension id `id` of sample `index` of the pixel hashed as `pixel`: 32 uniform
/// bits each, independent of every other pair and sample.
pub(super) fn pair(pixel: u64, index: u32, id: u64) -> [u32; 2] {
    let bits = mix64(pixel ^ mix64(id ^ (index as u64).wrapping_mul(0xd1b5_4a32_d192_ed03)));
    [(bits >> 32) as u32, bits as u32]
}
