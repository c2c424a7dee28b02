//! Measures of a model: the covariance parameter counts of Sec. II-D, the correlation of
//! mixture components (Eq. 11), BIC, and the mean squared error of a reproduction.

use nalgebra::DMatrix;

#[cfg(feature = "learn")]
use crate::gmm::TpGmm;

/// Parameters of the K covariance matrices in P frames of dimension D (Sec. II-D): semi-tied
/// (alpha = 1) `P (D^2 + K D)` (one H per frame and K diagonals), otherwise full
/// `P K D (D + 1) / 2`. A model with 0 < alpha < 1 keeps every full covariance, so it counts
/// as full (Table I: 1470 for alpha = 0 and 0.5, 588 for alpha = 1).
pub fn covariance_parameters(frames: usize, components: usize, dim: usize, alpha: f64) -> usize {
    if alpha == 1.0 {
        frames * (dim * dim + components * dim)
    } else {
        frames * components * dim * (dim + 1) / 2
    }
}

/// [`covariance_parameters`] counted from a trained model's own arrays rather than from the
/// formula: per frame, the entries of `H` and of every diagonal factor when the model is
/// semi-tied (alpha = 1), else the entries on and above the diagonal of every covariance.
#[cfg(feature = "learn")]
pub fn stored_covariance_parameters(model: &TpGmm) -> usize {
    model
        .frames
        .iter()
        .map(|frame| match &frame.semi_tied {
            Some(tied) if model.alpha == 1.0 => {
                tied.h.len() + tied.diagonals.iter().map(|d| d.len()).sum::<usize>()
            }
            _ => frame
                .covariances
                .iter()
                .map(|c| c.nrows() * (c.nrows() + 1) / 2)
                .sum(),
        })
        .sum()
}

/// The mean magnitude of the entries off the diagonal of a correlation matrix ([`correlation_matrix`]),
/// the one number Fig. 4 is read by: how alike the components' covariances are. NaN
/// entries (a constant covariance) are left out; NaN when no entry is left.
pub fn mean_off_diagonal(matrix: &DMatrix<f64>) -> f64 {
    let mut sum = 0.0;
    let mut count = 0usize;
    for i in 0..matrix.nrows() {
        for j in 0..matrix.ncols() {
            if i != j && matrix[(i, j)].is_finite() {
                sum += matrix[(i, j)].abs();
                count += 1;
            }
        }
    }
    if count == 0 {
        f64::NAN
    } else {
        sum / count as f64
    }
}

/// Free parameters of the whole mixture: K - 1 priors, P K D means, and the covariances.
pub fn model_parameters(frames: usize, components: usize, dim: usize, alpha: f64) -> usize {
    components - 1
        + frames * components * dim
        + covariance_parameters(frames, components, dim, alpha)
}

/// Bayesian information criterion `-2 ln L + n_params ln N` (lower is better).
pub fn bic(log_likelihood: f64, points: usize, parameters: usize) -> f64 {
    -2.0 * log_likelihood + parameters as f64 * (points as f64).ln()
}

/// `M_c` of Eq. 11: the Pearson correlation between `vec(Sigma_i)` and `vec(Sigma_j)` for
/// every pair of components. A constant covariance (all entries equal) has no defined
/// correlation; its row and column are NaN.
pub fn correlation_matrix(covariances: &[DMatrix<f64>]) -> DMatrix<f64> {
    let centred: Vec<Vec<f64>> = covariances
        .iter()
        .map(|covariance| {
            let values = covariance.as_slice();
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            values.iter().map(|v| v - mean).collect()
        })
        .collect();
    let norms: Vec<f64> = centred
        .iter()
        .map(|v| v.iter().map(|x| x * x).sum::<f64>().sqrt())
        .collect();
    let k = covariances.len();
    DMatrix::from_fn(k, k, |i, j| {
        let dot: f64 = centred[i].iter().zip(&centred[j]).map(|(a, b)| a * b).sum();
        dot / (norms[i] * norms[j])
    })
}

/// The mean of the squared differences over the selected coordinates (rows) and every
/// column of two trajectories of the same shape.
pub fn mse(a: &DMatrix<f64>, b: &DMatrix<f64>, coordinates: &[usize]) -> f64 {
    let mut sum = 0.0;
    for (column_a, column_b) in a.column_iter().zip(b.column_iter()) {
        for &c in coordinates {
            let diff = column_a[c] - column_b[c];
            sum += diff * diff;
        }
    }
    sum / (coordinates.len() * a.ncols()) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_counts_of_the_paper() {
        // Valve: P = 2, K = 7, D = 14 (Table I).
        assert_eq!(covariance_parameters(2, 7, 14, 1.0), 588);
        assert_eq!(covariance_parameters(2, 7, 14, 0.0), 1470);
        assert_eq!(covariance_parameters(2, 7, 14, 0.5), 1470);
        // Whole body: P = 1, K = 75, D = 94 (Sec. IV-A).
        assert_eq!(covariance_parameters(1, 75, 94, 1.0), 15_886);
        assert_eq!(covariance_parameters(1, 75, 94, 0.0), 334_875);
        assert_eq!(model_parameters(2, 7, 14, 1.0), 6 + 196 + 588);
    }

    #[test]
    fn correlation_matrix_is_pearson_on_vectorised_covariances() {
        let a = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 3.0]);
        let b = &a * 2.0 + DMatrix::from_element(2, 2, 1.0);
        let c = DMatrix::from_row_slice(2, 2, &[3.0, 1.0, 1.0, 2.0]);
        let m = correlation_matrix(&[a.clone(), b, c]);
        assert!(
            (m[(0, 1)] - 1.0).abs() < 1e-12,
            "an affine image correlates perfectly"
        );
        assert!((m[(0, 0)] - 1.0).abs() < 1e-12);
        assert!((m[(0, 2)] - m[(2, 0)]).abs() < 1e-15);
        // vec(a) = [2, 1, 1, 3], vec(c) = [3, 1, 1, 2]: centred [0.25, -0.75, -0.75, 1.25] and
        // [1.25, -0.75, -0.75, 0.25], correlation (0.3125 + 0.5625 + 0.5625 + 0.3125) / 2.75.
        assert!((m[(0, 2)] - 1.75 / 2.75).abs() < 1e-12);
    }

    #[test]
    fn the_mean_off_diagonal_magnitude_skips_the_diagonal_and_undefined_entries() {
        let m = DMatrix::from_row_slice(
            3,
            3,
            &[1.0, -0.5, 0.25, -0.5, 1.0, f64::NAN, 0.25, f64::NAN, 1.0],
        );
        assert_eq!(mean_off_diagonal(&m), (0.5 + 0.25 + 0.5 + 0.25) / 4.0);
        assert!(mean_off_diagonal(&DMatrix::identity(1, 1)).is_nan());
    }

    #[test]
    fn bic_by_hand_on_a_one_dimensional_gaussian() {
        // Four points 0, 1, 2, 3: a single Gaussian's maximum-likelihood mean 1.5 and
        // variance 1.25; ln L = -N/2 (ln(2 pi sigma^2) + 1), and 2 parameters (no prior is
        // free with K = 1, one mean, one variance).
        let points = [0.0f64, 1.0, 2.0, 3.0];
        let variance = 1.25;
        let log_likelihood: f64 = points
            .iter()
            .map(|x| {
                -0.5 * (2.0 * std::f64::consts::PI * variance).ln()
                    - (x - 1.5).powi(2) / (2.0 * variance)
            })
            .sum();
        let closed = -2.0 * (-2.0 * ((2.0 * std::f64::consts::PI * 1.25).ln() + 1.0));
        assert_eq!(model_parameters(1, 1, 1, 0.0), 2);
        let by_hand = closed + 2.0 * 4f64.ln();
        assert!((bic(log_likelihood, 4, 2) - by_hand).abs() < 1e-12);
    }

    #[test]
    fn bic_and_mse() {
        assert_eq!(bic(-10.0, 100, 3), 20.0 + 3.0 * 100f64.ln());
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 5.0, 5.0]);
        let b = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 0.0]);
        assert_eq!(mse(&a, &b, &[0]), 0.5);
        assert_eq!(mse(&a, &b, &[0, 1]), (1.0 + 0.0 + 25.0 + 25.0) / 4.0);
    }
}
