//! Multivariate Gaussians: log-densities through a Cholesky factor, marginals, conditioning,
//! and the log-sum-exp that keeps mixtures in the log domain.

use nalgebra::{Cholesky, DMatrix, DVector, Dyn};

/// ln(2 pi).
pub const LN_2PI: f64 = 1.837_877_066_409_345_3;

/// `ln(sum(exp(values)))` without overflow or underflow; `-inf` for an empty slice or when
/// every value is `-inf`.
pub fn log_sum_exp(values: &[f64]) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY || !max.is_finite() {
        return max;
    }
    // Terms whose exponential rounds to zero are skipped: the sum is the same to the bit,
    // and a mixture's far components cost no `exp`.
    let sum: f64 = values
        .iter()
        .filter(|&&value| value - max > EXP_UNDERFLOW)
        .map(|value| (value - max).exp())
        .sum();
    max + sum.ln()
}

/// Below this, `exp` rounds to zero in double precision (the smallest subnormal is
/// `e^-744.4`).
pub const EXP_UNDERFLOW: f64 = -746.0;

/// The Cholesky factor `L` of a covariance (`Sigma = L L^T`) with its log-determinant.
#[derive(Clone, Debug)]
pub struct Factor {
    cholesky: Cholesky<f64, Dyn>,
    log_det: f64,
}

impl Factor {
    /// `None` when the matrix is not symmetric positive definite.
    pub fn new(covariance: DMatrix<f64>) -> Option<Factor> {
        let cholesky = covariance.cholesky()?;
        let log_det = 2.0
            * cholesky
                .l_dirty()
                .diagonal()
                .iter()
                .map(|d| d.ln())
                .sum::<f64>();
        log_det.is_finite().then_some(Factor { cholesky, log_det })
    }

    pub fn log_det(&self) -> f64 {
        self.log_det
    }

    pub fn dim(&self) -> usize {
        self.cholesky.l_dirty().nrows()
    }

    /// `diff^T Sigma^-1 diff = |L^-1 diff|^2`, by forward substitution.
    pub fn mahalanobis(&self, diff: &DVector<f64>) -> f64 {
        let mut y = diff.clone();
        self.cholesky.l_dirty().solve_lower_triangular_mut(&mut y);
        y.norm_squared()
    }

    /// `ln N(x | mean, Sigma)`.
    pub fn log_density(&self, mean: &DVector<f64>, x: &DVector<f64>) -> f64 {
        -0.5 * (self.dim() as f64 * LN_2PI + self.log_det + self.mahalanobis(&(x - mean)))
    }

    /// `Sigma^-1 b`.
    pub fn solve(&self, b: &DVector<f64>) -> DVector<f64> {
        self.cholesky.solve(b)
    }

    /// `Sigma^-1 B` for a matrix of right-hand sides.
    pub fn solve_matrix(&self, b: &DMatrix<f64>) -> DMatrix<f64> {
        self.cholesky.solve(b)
    }

    /// `Sigma^-1`, from the factor.
    pub fn inverse(&self) -> DMatrix<f64> {
        self.cholesky.inverse()
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Gaussian {
    pub mean: DVector<f64>,
    pub covariance: DMatrix<f64>,
}

impl Gaussian {
    pub fn new(mean: DVector<f64>, covariance: DMatrix<f64>) -> Gaussian {
        Gaussian { mean, covariance }
    }

    /// `ln N(x | mean, Sigma)`; `None` when the covariance is not positive definite.
    pub fn log_density(&self, x: &DVector<f64>) -> Option<f64> {
        Factor::new(self.covariance.clone()).map(|factor| factor.log_density(&self.mean, x))
    }

    /// The marginal over the coordinates `dims`, in that order.
    pub fn marginal(&self, dims: &[usize]) -> Gaussian {
        Gaussian {
            mean: DVector::from_iterator(dims.len(), dims.iter().map(|&d| self.mean[d])),
            covariance: DMatrix::from_fn(dims.len(), dims.len(), |r, c| {
                self.covariance[(dims[r], dims[c])]
            }),
        }
    }

    /// The distribution of the coordinates `output` given the coordinates `input` equal `x`:
    /// mean `mu_O + Sigma_OI Sigma_II^-1 (x - mu_I)`, covariance
    /// `Sigma_OO - Sigma_OI Sigma_II^-1 Sigma_IO`. `None` when `Sigma_II` is not positive
    /// definite.
    pub fn condition(
        &self,
        input: &[usize],
        output: &[usize],
        x: &DVector<f64>,
    ) -> Option<Gaussian> {
        let block = |rows: &[usize], cols: &[usize]| {
            DMatrix::from_fn(rows.len(), cols.len(), |r, c| {
                self.covariance[(rows[r], cols[c])]
            })
        };
        let input_factor = Factor::new(block(input, input))?;
        let cross = block(output, input);
        let mu_in = DVector::from_iterator(input.len(), input.iter().map(|&d| self.mean[d]));
        let mu_out = DVector::from_iterator(output.len(), output.iter().map(|&d| self.mean[d]));
        // Sigma_II^-1 Sigma_IO, solved rather than inverted.
        let gain_t = input_factor.solve_matrix(&cross.transpose());
        let mean = mu_out + gain_t.transpose() * (x - mu_in);
        let covariance = block(output, output) - &cross * gain_t;
        Some(Gaussian {
            mean,
            covariance: symmetrize(covariance),
        })
    }
}

/// `(M + M^T) / 2`: removes the rounding asymmetry products leave in a covariance.
pub fn symmetrize(mut matrix: DMatrix<f64>) -> DMatrix<f64> {
    let n = matrix.nrows();
    // Tile by tile, so that the entries read across the columns stay in the cache: row by
    // row over a 94 x 94 covariance, each would be a new cache line.
    const TILE: usize = 16;
    for c0 in (0..n).step_by(TILE) {
        for r0 in (c0..n).step_by(TILE) {
            for c in c0..(c0 + TILE).min(n) {
                for r in r0.max(c + 1)..(r0 + TILE).min(n) {
                    let mean = (matrix[(r, c)] + matrix[(c, r)]) * 0.5;
                    matrix[(r, c)] = mean;
                    matrix[(c, r)] = mean;
                }
            }
        }
    }
    matrix
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A random symmetric positive definite matrix, well conditioned.
    pub fn random_spd(dim: usize, rng: &mut ChaCha8Rng) -> DMatrix<f64> {
        let m = DMatrix::from_fn(dim, dim, |_, _| rng.random_range(-1.0..1.0));
        &m * m.transpose() + DMatrix::identity(dim, dim) * 0.5
    }

    #[test]
    fn symmetrize_is_the_mean_with_the_transpose_across_tiles() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for n in [1, 2, 15, 16, 17, 33, 94] {
            let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            let expected = (&a + a.transpose()) * 0.5;
            assert_eq!(symmetrize(a), expected, "{n}");
        }
    }

    #[test]
    fn log_density_matches_the_explicit_formula() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for dim in [1, 2, 5, 14] {
            let covariance = random_spd(dim, &mut rng);
            let mean = DVector::from_fn(dim, |_, _| rng.random_range(-1.0..1.0));
            let x = DVector::from_fn(dim, |_, _| rng.random_range(-1.0..1.0));
            let gaussian = Gaussian::new(mean.clone(), covariance.clone());
            let diff = &x - &mean;
            let explicit = -0.5
                * (dim as f64 * LN_2PI
                    + covariance.determinant().ln()
                    + (diff.transpose() * covariance.clone().try_inverse().unwrap() * &diff)[0]);
            assert!((gaussian.log_density(&x).unwrap() - explicit).abs() < 1e-10);
        }
    }

    #[test]
    fn conditioning_matches_the_precision_matrix_form() {
        // The conditional covariance is the inverse of the output block of the precision
        // matrix; its mean satisfies Lambda_OO (m - mu_O) = -Lambda_OI (x - mu_I).
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let covariance = random_spd(6, &mut rng);
        let mean = DVector::from_fn(6, |_, _| rng.random_range(-1.0..1.0));
        let gaussian = Gaussian::new(mean.clone(), covariance.clone());
        let (input, output) = ([0, 2, 5], [1, 3, 4]);
        let x = DVector::from_vec(vec![0.3, -0.2, 0.7]);
        let conditioned = gaussian.condition(&input, &output, &x).unwrap();
        let precision = covariance.try_inverse().unwrap();
        let p = |rows: &[usize], cols: &[usize]| {
            DMatrix::from_fn(rows.len(), cols.len(), |r, c| precision[(rows[r], cols[c])])
        };
        let expected_cov = p(&output, &output).try_inverse().unwrap();
        assert!((conditioned.covariance - &expected_cov).norm() < 1e-10);
        let mu_in = DVector::from_iterator(3, input.iter().map(|&d| mean[d]));
        let mu_out = DVector::from_iterator(3, output.iter().map(|&d| mean[d]));
        let expected_mean = mu_out - expected_cov * p(&output, &input) * (x - mu_in);
        assert!((conditioned.mean - expected_mean).norm() < 1e-10);
    }

    #[test]
    fn log_sum_exp_is_stable() {
        assert!((log_sum_exp(&[0.0, 0.0]) - 2f64.ln()).abs() < 1e-15);
        assert!((log_sum_exp(&[-1000.0, -1000.0]) - (-1000.0 + 2f64.ln())).abs() < 1e-12);
        assert!((log_sum_exp(&[1000.0, 0.0]) - 1000.0).abs() < 1e-12);
        assert_eq!(
            log_sum_exp(&[f64::NEG_INFINITY, f64::NEG_INFINITY]),
            f64::NEG_INFINITY
        );
        assert_eq!(log_sum_exp(&[]), f64::NEG_INFINITY);
    }

    #[test]
    fn marginals_pick_coordinates() {
        let gaussian = Gaussian::new(
            DVector::from_vec(vec![1.0, 2.0, 3.0]),
            DMatrix::from_fn(3, 3, |r, c| (r * 3 + c) as f64),
        );
        let marginal = gaussian.marginal(&[2, 0]);
        assert_eq!(marginal.mean.as_slice(), [3.0, 1.0]);
        assert_eq!(marginal.covariance[(0, 1)], 6.0);
    }
}
