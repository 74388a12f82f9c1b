//! The independent sampler: every pair a hash of (pixel, sample index, dimension id).

use super::mix64;

/// The pair of sample `index` in the dimension hashed (with pixel and seed) as `key`: 32
/// uniform bits each, independent of every other pair and sample.
#[inline]
pub(super) fn pair(key: u64, index: u32) -> [u32; 2] {
    let bits = mix64(key ^ (index as u64).wrapping_mul(0xd1b5_4a32_d192_ed03));
    [(bits >> 32) as u32, bits as u32]
}
