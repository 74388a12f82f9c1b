//! Error metrics of an image against a reference: RMSE, relative MSE, max absolute error, PSNR.

/// Errors of one image against a reference, over every channel of every pixel.
#[derive(Copy, Clone, Debug, PartialEq, serde::Serialize)]
pub struct ErrorMetrics {
    /// Root mean squared error.
    pub rmse: f64,
    /// Mean of `(x - r)² / (r² + 0.01)` (relative MSE with pbrt's ε, robust near black).
    pub rel_mse: f64,
    /// Largest `|x - r|`.
    pub max_abs: f64,
    /// `10·log10(1 / MSE)` with peak 1 (linear radiance); infinite when the images agree.
    pub psnr: f64,
}

/// The ε of the relative MSE.
pub const REL_MSE_EPSILON: f64 = 0.01;

/// Compares `image` with `reference` (same length, linear values). Non-finite values count as
/// the largest error so they cannot hide.
pub fn compare(image: &[f32], reference: &[f32]) -> ErrorMetrics {
    assert_eq!(image.len(), reference.len(), "images of different sizes");
    if image.is_empty() {
        return ErrorMetrics {
            rmse: 0.0,
            rel_mse: 0.0,
            max_abs: 0.0,
            psnr: f64::INFINITY,
        };
    }
    let (mut se, mut rel, mut max_abs) = (0.0f64, 0.0f64, 0.0f64);
    for (&x, &r) in image.iter().zip(reference) {
        let (x, r) = (x as f64, r as f64);
        let d = if x.is_finite() && r.is_finite() {
            x - r
        } else {
            f64::INFINITY
        };
        se += d * d;
        rel += d * d / (r * r + REL_MSE_EPSILON);
        max_abs = max_abs.max(d.abs());
    }
    let n = image.len() as f64;
    let mse = se / n;
    ErrorMetrics {
        rmse: mse.sqrt(),
        rel_mse: rel / n,
        max_abs,
        psnr: if mse == 0.0 {
            f64::INFINITY
        } else {
            -10.0 * mse.log10()
        },
    }
}

/// Indices of the points on the Pareto front of (time, error): no other point is at least as
/// fast and at least as accurate and better in one of the two. Sorted by time.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut front: Vec<usize> = (0..points.len())
        .filter(|&i| {
            let (ti, ei) = points[i];
            !points
                .iter()
                .enumerate()
                .any(|(j, &(tj, ej))| j != i && tj <= ti && ej <= ei && (tj < ti || ej < ei))
        })
        .collect();
    front.sort_by(|&a, &b| points[a].0.total_cmp(&points[b].0));
    front
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_hand_computed_images() {
        // Differences 0, 0.5, -1, 0.5: MSE = (0 + 0.25 + 1 + 0.25) / 4 = 0.375.
        let reference = [0.0, 1.0, 2.0, 0.5];
        let image = [0.0, 1.5, 1.0, 1.0];
        let m = compare(&image, &reference);
        assert!((m.rmse - 0.375f64.sqrt()).abs() < 1e-12);
        assert_eq!(m.max_abs, 1.0);
        assert!((m.psnr - (-10.0 * 0.375f64.log10())).abs() < 1e-12);
        let rel = (0.0 / 0.01 + 0.25 / 1.01 + 1.0 / 4.01 + 0.25 / 0.26) / 4.0;
        assert!((m.rel_mse - rel).abs() < 1e-12);
    }

    #[test]
    fn identical_images_have_zero_error_and_infinite_psnr() {
        let a = [0.25f32, 0.5, 0.75];
        let m = compare(&a, &a);
        assert_eq!((m.rmse, m.rel_mse, m.max_abs), (0.0, 0.0, 0.0));
        assert!(m.psnr.is_infinite());
    }

    #[test]
    fn non_finite_pixels_are_the_largest_error() {
        let m = compare(&[f32::NAN, 0.0], &[0.0, 0.0]);
        assert!(m.rmse.is_infinite() && m.max_abs.is_infinite());
    }

    #[test]
    fn pareto_front_keeps_only_undominated_points() {
        let pts = [(1.0, 0.5), (2.0, 0.1), (1.5, 0.6), (3.0, 0.1), (0.5, 0.9)];
        assert_eq!(pareto_front(&pts), vec![4, 0, 1]);
    }
}
