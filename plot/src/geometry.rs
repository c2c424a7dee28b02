//! The numbers behind the pictures: contours of Gaussians, axis ranges, orientation angles.

use std::ops::Range;

use nalgebra::{DMatrix, DVector};

/// Points around the `sigmas`-standard-deviation contour of the Gaussian `(mean, covariance)`
/// of two coordinates, closed (the first point repeated last): `mean + sigmas L u` for unit
/// vectors u, where `covariance = L L^T` by its eigen-decomposition in closed form. `None`
/// when the covariance is not symmetric positive definite or not finite.
pub fn ellipse(
    mean: [f64; 2],
    covariance: [[f64; 2]; 2],
    sigmas: f64,
    points: usize,
) -> Option<Vec<(f64, f64)>> {
    let [[a, b], [c, d]] = covariance;
    let b = (b + c) / 2.0;
    if ![a, b, d, mean[0], mean[1]].iter().all(|v| v.is_finite()) {
        return None;
    }
    // Eigenvalues of [a b; b d]: the mean of the diagonal plus or minus the radius.
    let half_trace = (a + d) / 2.0;
    let radius = (((a - d) / 2.0).powi(2) + b * b).sqrt();
    let (large, small) = (half_trace + radius, half_trace - radius);
    // Not positive definite (or NaN): no contour.
    if small.is_nan() || small <= 0.0 {
        return None;
    }
    // The large eigenvalue's eigenvector.
    let angle = 0.5 * (2.0 * b).atan2(a - d);
    let (sin, cos) = angle.sin_cos();
    let (ra, rb) = (sigmas * large.sqrt(), sigmas * small.sqrt());
    let contour = (0..=points)
        .map(|n| {
            let theta = std::f64::consts::TAU * (n % points) as f64 / points as f64;
            let (u, v) = (ra * theta.cos(), rb * theta.sin());
            (mean[0] + cos * u - sin * v, mean[1] + sin * u + cos * v)
        })
        .collect();
    Some(contour)
}

/// The 2 x 2 block of `covariance` at rows and columns `dims`.
pub fn block(covariance: &DMatrix<f64>, dims: [usize; 2]) -> [[f64; 2]; 2] {
    let [i, j] = dims;
    [
        [covariance[(i, i)], covariance[(i, j)]],
        [covariance[(j, i)], covariance[(j, j)]],
    ]
}

/// The two coordinates `dims` of a point.
pub fn pick(point: &DVector<f64>, dims: [usize; 2]) -> [f64; 2] {
    [point[dims[0]], point[dims[1]]]
}

/// The range of the finite values, widened by 5 % on each side (by 1, or a tenth of the
/// value, when they are all equal); `None` when none is finite.
pub fn span(values: impl IntoIterator<Item = f64>) -> Option<Range<f64>> {
    let (low, high) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(low, high), v| {
            (low.min(v), high.max(v))
        });
    if low > high {
        return None;
    }
    let pad = if high > low {
        0.05 * (high - low)
    } else {
        (0.1 * low.abs()).max(1.0)
    };
    Some(low - pad..high + pad)
}

/// The angle between two orientations given as unit quaternions (w, x, y, z), in degrees:
/// `2 acos |<p, q>|`, the same for `q` and `-q`.
pub fn angle_between(p: &[f64], q: &[f64]) -> f64 {
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let dot: f64 = p.iter().zip(q).map(|(a, b)| a * b).sum();
    let cosine = (dot.abs() / (norm(p) * norm(q))).min(1.0);
    2.0 * cosine.acos().to_degrees()
}

/// A normal density at `x`.
pub fn normal_density(x: f64, mean: f64, std: f64) -> f64 {
    let z = (x - mean) / std;
    (-0.5 * z * z).exp() / (std * (std::f64::consts::TAU).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every contour point lies at Mahalanobis distance `sigmas`, with the inverse written
    /// out by the 2 x 2 formula (independent of the eigen-decomposition).
    #[test]
    fn contour_points_lie_at_the_given_mahalanobis_distance() {
        let covariance = [[2.0, 0.7], [0.7, 0.5]];
        let mean = [1.0, -2.0];
        let det = 2.0 * 0.5 - 0.7 * 0.7;
        let inverse = [[0.5 / det, -0.7 / det], [-0.7 / det, 2.0 / det]];
        for sigmas in [1.0, 2.0] {
            let contour = ellipse(mean, covariance, sigmas, 48).unwrap();
            assert_eq!(contour.len(), 49);
            assert_eq!(contour[0], contour[48]);
            for (x, y) in contour {
                let (u, v) = (x - mean[0], y - mean[1]);
                let distance = u * (inverse[0][0] * u + inverse[0][1] * v)
                    + v * (inverse[1][0] * u + inverse[1][1] * v);
                assert!((distance.sqrt() - sigmas).abs() < 1e-12, "{distance}");
            }
        }
    }

    /// The contour's extent along x is `sigmas * sqrt(Sigma_xx)` (the support function of
    /// an ellipse), checked on a dense contour.
    #[test]
    fn the_contour_reaches_sigma_along_each_axis() {
        let contour = ellipse([0.0, 0.0], [[4.0, -1.5], [-1.5, 1.0]], 2.0, 4000).unwrap();
        let reach = contour.iter().map(|p| p.0).fold(f64::MIN, f64::max);
        assert!((reach - 2.0 * 2.0).abs() < 1e-5, "{reach}");
        let reach = contour.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        assert!((reach - 2.0).abs() < 1e-5, "{reach}");
    }

    #[test]
    fn singular_or_non_finite_covariances_have_no_contour() {
        assert!(ellipse([0.0, 0.0], [[1.0, 1.0], [1.0, 1.0]], 1.0, 8).is_none());
        assert!(ellipse([0.0, 0.0], [[-1.0, 0.0], [0.0, 1.0]], 1.0, 8).is_none());
        assert!(ellipse([f64::NAN, 0.0], [[1.0, 0.0], [0.0, 1.0]], 1.0, 8).is_none());
    }

    #[test]
    fn spans_pad_and_skip_what_is_not_finite() {
        assert_eq!(span([0.0, 10.0, f64::NAN]), Some(-0.5..10.5));
        assert_eq!(span([3.0]), Some(2.0..4.0));
        assert_eq!(span([f64::INFINITY]), None);
    }

    /// A rotation by theta about z is the quaternion (cos theta/2, 0, 0, sin theta/2).
    #[test]
    fn angles_between_orientations_match_rotations_about_an_axis() {
        let q = |degrees: f64| {
            let half = degrees.to_radians() / 2.0;
            [half.cos(), 0.0, 0.0, half.sin()]
        };
        assert!((angle_between(&q(10.0), &q(70.0)) - 60.0).abs() < 1e-9);
        let negated: Vec<f64> = q(70.0).iter().map(|v| -v).collect();
        assert!((angle_between(&q(10.0), &negated) - 60.0).abs() < 1e-9);
    }

    /// The density integrates to one (trapezoid rule over ten standard deviations).
    #[test]
    fn the_normal_density_integrates_to_one() {
        let step = 1e-3;
        let total: f64 = (-5000..=5000)
            .map(|n| normal_density(3.0 + n as f64 * step * 2.0, 3.0, 2.0) * step * 2.0)
            .sum();
        assert!((total - 1.0).abs() < 1e-6, "{total}");
    }
}
