//! Gaussian mixture regression: the distribution of some coordinates given the others,
//! under a mixture (the paper reproduces the whole-body motion from time this way, Fig. 3).
//!
//! For input coordinates I with value x and output coordinates O, each component gives the
//! Gaussian conditional `N(mu_O|I(x), Sigma_O|I)` with weight `h_i(x) ∝ pi_i N(x | mu_I,
//! Sigma_II)`; the regression is their moment-matched mean and covariance:
//! `mu = sum_i h_i mu_i(x)`, `Sigma = sum_i h_i (Sigma_i + mu_i(x) mu_i(x)^T) - mu mu^T`.

use nalgebra::{DMatrix, DVector};

use crate::gaussian::{Gaussian, log_sum_exp, symmetrize};

/// The conditional distribution of `output` given `input = x`; `None` when a component's
/// input block is not positive definite.
pub fn regress(
    priors: &[f64],
    components: &[Gaussian],
    input: &[usize],
    output: &[usize],
    x: &DVector<f64>,
) -> Option<Gaussian> {
    let mut log_weights = Vec::with_capacity(components.len());
    let mut conditionals = Vec::with_capacity(components.len());
    for (prior, component) in priors.iter().zip(components) {
        log_weights.push(prior.ln() + component.marginal(input).log_density(x)?);
        conditionals.push(component.condition(input, output, x)?);
    }
    let total = log_sum_exp(&log_weights);
    let mut mean = DVector::zeros(output.len());
    let mut second = DMatrix::zeros(output.len(), output.len());
    for (log_weight, conditional) in log_weights.iter().zip(&conditionals) {
        let h = (log_weight - total).exp();
        mean.axpy(h, &conditional.mean, 1.0);
        second += (&conditional.covariance + &conditional.mean * conditional.mean.transpose()) * h;
    }
    let covariance = symmetrize(second - &mean * mean.transpose());
    Some(Gaussian::new(mean, covariance))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gaussian::tests::random_spd;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn one_component_is_plain_conditioning() {
        let mut rng = ChaCha8Rng::seed_from_u64(30);
        let gaussian = Gaussian::new(
            DVector::from_fn(4, |_, _| rng.random_range(-1.0..1.0)),
            random_spd(4, &mut rng),
        );
        let x = DVector::from_vec(vec![0.2]);
        let regressed = regress(
            &[1.0],
            std::slice::from_ref(&gaussian),
            &[0],
            &[1, 2, 3],
            &x,
        )
        .unwrap();
        let expected = gaussian.condition(&[0], &[1, 2, 3], &x).unwrap();
        assert!((regressed.mean - expected.mean).amax() < 1e-12);
        assert!((regressed.covariance - expected.covariance).amax() < 1e-12);
    }

    #[test]
    fn far_apart_components_each_answer_for_their_own_input() {
        // Two components along time with different slopes: y = 2t near t = 0, y = -t + 30 near t = 10.
        let make = |t: f64, y: f64, slope: f64| {
            Gaussian::new(
                DVector::from_vec(vec![t, y]),
                DMatrix::from_row_slice(2, 2, &[1.0, slope, slope, slope * slope + 0.01]),
            )
        };
        let components = [make(0.0, 0.0, 2.0), make(10.0, 20.0, -1.0)];
        let near_first = regress(
            &[0.5, 0.5],
            &components,
            &[0],
            &[1],
            &DVector::from_vec(vec![0.5]),
        )
        .unwrap();
        assert!((near_first.mean[0] - 1.0).abs() < 1e-6);
        let near_second = regress(
            &[0.5, 0.5],
            &components,
            &[0],
            &[1],
            &DVector::from_vec(vec![10.5]),
        )
        .unwrap();
        assert!((near_second.mean[0] - 19.5).abs() < 1e-6);
        // Half way, the mixture is uncertain between the two lines.
        let between = regress(
            &[0.5, 0.5],
            &components,
            &[0],
            &[1],
            &DVector::from_vec(vec![5.0]),
        )
        .unwrap();
        assert!(between.covariance[(0, 0)] > 1.0);
    }
}
