//! [`RayBudget`]: how many secondary rays one camera sample's ray tree may trace. `max_depth`
//! bounds a tree's depth, not its size; beyond [`RayBudget::split`] rays the shading path
//! ([`crate::shading`], which documents the scheme) turns `trace` into Russian roulette on the
//! branching, and beyond [`RayBudget::max`] `trace` returns black.

/// The secondary rays one camera sample's ray tree may trace (see the module documentation).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct RayBudget {
    /// Secondary rays per tree traced as asked; beyond, Russian roulette on the branching.
    pub split: u32,
    /// Secondary rays per tree at most; beyond, `trace` returns black.
    pub max: u32,
}

impl Default for RayBudget {
    /// 1024 rays traced as asked (a binary tree such as `glass()`'s is traced in full to
    /// depth 9), 16 384 at most.
    fn default() -> RayBudget {
        RayBudget {
            split: 1 << 10,
            max: 1 << 14,
        }
    }
}

impl RayBudget {
    /// The probability with which a `trace` is traced when its tree has traced `traced`
    /// secondary rays, from a program that may call `trace` up to `traces` times per run.
    pub fn survival(&self, traced: u32, traces: u64) -> f32 {
        if traced < self.split || traces <= 1 {
            1.0
        } else {
            1.0 / traces as f32
        }
    }

    /// The most secondary rays one camera sample may trace when each shading calls `trace` at
    /// most `branching` times and trees are at most `max_depth` deep: `Σ_{d=1..max_depth}
    /// branching^d`, at most [`RayBudget::max`].
    pub fn worst_case_rays(&self, branching: u64, max_depth: u32) -> u64 {
        let cap = self.max as u64;
        let (mut total, mut level) = (0u64, 1u64);
        for _ in 0..max_depth {
            level = level.saturating_mul(branching);
            total = total.saturating_add(level);
            if total >= cap || level == 0 {
                break;
            }
        }
        total.min(cap)
    }
}
