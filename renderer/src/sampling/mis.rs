//! Multiple importance sampling: the weight of one strategy's sample against another's.

/// The power heuristic (β = 2) weight of a strategy of density `a` against one of density
/// `b`: `a² / (a² + b²)`, 1 when `a` is infinite or `b` is 0 (and `a` is not), 0 when `a` is 0.
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    if a == 0.0 {
        return 0.0;
    }
    let r = b / a;
    1.0 / (1.0 + r * r)
}
