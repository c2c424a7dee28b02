//! Gaussian mixture regression: the distribution of some coordinates given the others,
//! under a mixture (the paper reproduces the whole-body motion from time this way, Fig. 3;
//! the equations are those of Calinon's TP-GMM tutorial, Eqs. 12-13 there, applied to the
//! product of Gaussians over the frames of Eq. 14 here).
//!
//! For input coordinates I with value x and output coordinates O, each component gives the
//! Gaussian conditional `N(mu_O|I(x), Sigma_O|I)` with weight `h_i(x) ∝ pi_i N(x | mu_I,
//! Sigma_II)`; the regression is their moment-matched mean and covariance:
//! `mu = sum_i h_i mu_i(x)`, `Sigma = sum_i h_i (Sigma_i + mu_i(x) mu_i(x)^T) - mu mu^T`.

use nalgebra::{DMatrix, DVector};

use crate::gaussian::{EXP_UNDERFLOW, Factor, Gaussian, LN_2PI, log_sum_exp, symmetrize};

/// A responsibility below which [`Regression::at`] leaves a component out. Its share of
/// the mean and of the covariance is then below 1e-18 of the component's own spread and
/// distance to the mean: far below the rounding of any recorded data. With time as the
/// input, most components of a long motion are that far from any one instant, and skipping
/// them makes a step cost a few components instead of all K (D = 94, K = 75: 3 ms a step
/// with all of them).
const NEGLIGIBLE: f64 = 1e-18;

/// The regression of `output` on `input` under a mixture, prepared once for many inputs:
/// each component's input marginal, its gain `Sigma_OI Sigma_II^-1` and its conditional
/// covariance, which does not depend on the input. [`regress`] is the same computation
/// from scratch, and the tests hold this one to it.
#[derive(Clone, Debug)]
pub struct Regression {
    components: Vec<Conditional>,
}

#[derive(Clone, Debug)]
struct Conditional {
    input_mean: DVector<f64>,
    /// `Sigma_II^-1`, and `ln pi_i - (d ln 2 pi + ln |Sigma_II|) / 2`: the input density's
    /// terms that do not depend on the input.
    input_precision: DMatrix<f64>,
    log_weight: f64,
    output_mean: DVector<f64>,
    gain: DMatrix<f64>,
    /// `Sigma_OO - Sigma_OI Sigma_II^-1 Sigma_IO`, unless prepared for means only.
    covariance: Option<DMatrix<f64>>,
}

impl Regression {
    /// `Err(i)` (1-based) when component i's input block is not positive definite.
    pub fn new(
        priors: &[f64],
        components: &[Gaussian],
        input: &[usize],
        output: &[usize],
    ) -> Result<Regression, usize> {
        Regression::prepare(priors, parts(components), input, output, true)
    }

    /// [`Regression::new`] for [`Regression::mean_into`] alone: without the conditional
    /// covariances, which at D = 94 cost more to prepare than 500 steps of means.
    pub fn means_only(
        priors: &[f64],
        components: &[Gaussian],
        input: &[usize],
        output: &[usize],
    ) -> Result<Regression, usize> {
        Regression::prepare(priors, parts(components), input, output, false)
    }

    /// [`Regression::means_only`] from means and covariances held apart, as a model's
    /// frame holds them: a model seen through an identity frame needs no copy of them.
    pub fn means_only_of(
        priors: &[f64],
        means: &[DVector<f64>],
        covariances: &[DMatrix<f64>],
        input: &[usize],
        output: &[usize],
    ) -> Result<Regression, usize> {
        let component = |i: usize| (&means[i], &covariances[i]);
        Regression::prepare(priors, component, input, output, false)
    }

    /// The conditionals of the components `component(0) ..`, one per prior, each a mean and
    /// a covariance.
    fn prepare<'a>(
        priors: &[f64],
        component: impl Fn(usize) -> (&'a DVector<f64>, &'a DMatrix<f64>),
        input: &[usize],
        output: &[usize],
        with_covariance: bool,
    ) -> Result<Regression, usize> {
        let mut conditionals = Vec::with_capacity(priors.len());
        for (i, prior) in priors.iter().enumerate() {
            let (mean, covariance) = component(i);
            let block = |rows: &[usize], columns: &[usize]| {
                DMatrix::from_fn(rows.len(), columns.len(), |r, c| {
                    covariance[(rows[r], columns[c])]
                })
            };
            let factor = Factor::new(block(input, input)).ok_or(i + 1)?;
            let cross = block(input, output);
            // Sigma_II^-1 Sigma_IO, whose transpose is the gain Sigma_OI Sigma_II^-1.
            let solved = factor.solve_matrix(&cross);
            let conditional_covariance = with_covariance
                .then(|| symmetrize(block(output, output) - solved.transpose() * &cross));
            let log_weight = prior.ln() - 0.5 * (input.len() as f64 * LN_2PI + factor.log_det());
            let pick =
                |dims: &[usize]| DVector::from_iterator(dims.len(), dims.iter().map(|&d| mean[d]));
            conditionals.push(Conditional {
                input_mean: pick(input),
                input_precision: symmetrize(factor.inverse()),
                log_weight,
                output_mean: pick(output),
                gain: solved.transpose(),
                covariance: conditional_covariance,
            });
        }
        Ok(Regression {
            components: conditionals,
        })
    }

    /// The regression at input `x`, and the responsibilities `h_i(x)`. Written without a
    /// temporary per component: a reproduction calls it at every step.
    ///
    /// # Panics
    /// When prepared for means only ([`Regression::means_only`], [`Regression::means_only_of`]).
    pub fn at(&self, x: &DVector<f64>) -> (Gaussian, Vec<f64>) {
        let weights = self.responsibilities(x);
        let dim = self.output_dim();
        let mut diff = DVector::zeros(x.len());
        let mut mean = DVector::zeros(dim);
        let mut second = DMatrix::zeros(dim, dim);
        let mut conditional = DVector::zeros(dim);
        for (c, &h) in self.components.iter().zip(&weights) {
            if h < NEGLIGIBLE {
                continue;
            }
            c.conditional_mean(x, &mut diff, &mut conditional);
            mean.axpy(h, &conditional, 1.0);
            // h (Sigma_c + m_c m_c^T), the component's share of the second moment.
            let covariance = c
                .covariance
                .as_ref()
                .expect("a regression with covariances prepared by Regression::new");
            for (total, value) in second.as_mut_slice().iter_mut().zip(covariance.as_slice()) {
                *total += h * value;
            }
            second.ger(h, &conditional, &conditional, 1.0);
        }
        second.ger(-1.0, &mean, &mean, 1.0);
        (Gaussian::new(mean, symmetrize(second)), weights)
    }

    /// The mean of [`Regression::at`] alone, and the responsibilities: what a reproduction
    /// by regression follows, without the D x D covariance that only a tracking controller
    /// needs.
    pub fn mean_at(&self, x: &DVector<f64>) -> (DVector<f64>, Vec<f64>) {
        let mut weights = Vec::with_capacity(self.components.len());
        let mut mean = DVector::zeros(self.output_dim());
        self.mean_into(x.as_slice(), &mut weights, mean.as_mut_slice());
        (mean, weights)
    }

    /// [`Regression::mean_at`] into buffers the caller keeps between steps, so that a
    /// reproduction allocates nothing per step: `weights` is refilled with the
    /// responsibilities and `mean` (the output's length) overwritten.
    pub fn mean_into(&self, x: &[f64], weights: &mut Vec<f64>, mean: &mut [f64]) {
        self.fill_responsibilities(x, weights);
        mean.fill(0.0);
        for (c, &h) in self.components.iter().zip(weights.iter()) {
            if h < NEGLIGIBLE {
                continue;
            }
            // h (mu_O + Sigma_OI Sigma_II^-1 (x - mu_I)), column by column of the gain, the
            // first column in the same pass as the mean.
            // Every slice is cut to the output's length first, so that the loops carry no
            // bounds checks and vectorise.
            let dim = mean.len();
            let output_mean = &c.output_mean.as_slice()[..dim];
            let mut columns = c.gain.as_slice().chunks_exact(dim.max(1));
            match (x.first(), columns.next()) {
                (Some(&x0), Some(first)) => {
                    let (step, first) = (h * (x0 - c.input_mean[0]), &first[..dim]);
                    for d in 0..dim {
                        mean[d] += h * output_mean[d] + step * first[d];
                    }
                }
                _ => {
                    for d in 0..dim {
                        mean[d] += h * output_mean[d];
                    }
                }
            }
            for (s, gain) in columns.enumerate() {
                let (step, gain) = (h * (x[s + 1] - c.input_mean[s + 1]), &gain[..dim]);
                for d in 0..dim {
                    mean[d] += step * gain[d];
                }
            }
        }
    }

    fn output_dim(&self) -> usize {
        self.components.first().map_or(0, |c| c.output_mean.len())
    }

    /// `h_i(x)`: the components' input densities times their priors, normalised.
    fn responsibilities(&self, x: &DVector<f64>) -> Vec<f64> {
        let mut weights = Vec::with_capacity(self.components.len());
        self.fill_responsibilities(x.as_slice(), &mut weights);
        weights
    }

    fn fill_responsibilities(&self, x: &[f64], weights: &mut Vec<f64>) {
        weights.clear();
        for c in &self.components {
            let mut distance = 0.0;
            for (r, x_r) in x.iter().enumerate() {
                let row: f64 = x
                    .iter()
                    .enumerate()
                    .map(|(s, x_s)| c.input_precision[(r, s)] * (x_s - c.input_mean[s]))
                    .sum();
                distance += (x_r - c.input_mean[r]) * row;
            }
            weights.push(c.log_weight - 0.5 * distance);
        }
        let total = log_sum_exp(weights);
        for w in weights.iter_mut() {
            // Below EXP_UNDERFLOW, exp is 0; computing it would only take the slow path
            // that sets errno, for most components at most steps.
            *w = if total.is_finite() && *w - total > EXP_UNDERFLOW {
                (*w - total).exp()
            } else {
                0.0
            };
        }
    }
}

/// Component i's mean and covariance, as [`Regression::prepare`] reads them.
fn parts<'a>(
    components: &'a [Gaussian],
) -> impl Fn(usize) -> (&'a DVector<f64>, &'a DMatrix<f64>) + 'a {
    |i| (&components[i].mean, &components[i].covariance)
}

impl Conditional {
    /// `mu_O + Sigma_OI Sigma_II^-1 (x - mu_I)` into `out`, with `diff` as scratch.
    fn conditional_mean(&self, x: &DVector<f64>, diff: &mut DVector<f64>, out: &mut DVector<f64>) {
        diff.copy_from(x);
        *diff -= &self.input_mean;
        out.copy_from(&self.output_mean);
        out.gemv(1.0, &self.gain, diff, 1.0);
    }
}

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
    fn the_prepared_regression_equals_the_one_from_scratch() {
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let components: Vec<Gaussian> = (0..3)
            .map(|_| {
                Gaussian::new(
                    DVector::from_fn(5, |_, _| rng.random_range(-1.0..1.0)),
                    random_spd(5, &mut rng),
                )
            })
            .collect();
        let priors = [0.2, 0.5, 0.3];
        let (input, output) = ([3, 0], [1, 2, 4]);
        let prepared = Regression::new(&priors, &components, &input, &output).unwrap();
        for _ in 0..5 {
            let x = DVector::from_fn(2, |_, _| rng.random_range(-1.0..1.0));
            let (fast, h) = prepared.at(&x);
            let (mean_only, h_again) = prepared.mean_at(&x);
            // The same sums in another order: equal to the last bits.
            assert_eq!(h_again, h);
            assert!(
                (&mean_only - &fast.mean).amax() < 1e-14,
                "one mean, two paths"
            );
            let means = Regression::means_only(&priors, &components, &input, &output).unwrap();
            assert_eq!(means.mean_at(&x), (mean_only.clone(), h.clone()));
            let slow = regress(&priors, &components, &input, &output, &x).unwrap();
            assert!((fast.mean - slow.mean).amax() < 1e-12);
            assert!((fast.covariance - slow.covariance).amax() < 1e-12);
            assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    /// Two components in closed form: the responsibilities are the priors times the 1-D input
    /// densities, normalised, and the mean is their blend of the two conditional lines.
    #[test]
    fn two_components_match_the_closed_form() {
        let component = |mu: [f64; 2], var_t: f64, cov: f64, var_y: f64| {
            Gaussian::new(
                DVector::from_vec(mu.to_vec()),
                DMatrix::from_row_slice(2, 2, &[var_t, cov, cov, var_y]),
            )
        };
        let components = [
            component([0.0, 1.0], 1.0, 0.5, 2.0),
            component([2.0, -1.0], 0.5, -0.2, 1.0),
        ];
        let priors = [0.4, 0.6];
        let t = 0.7;
        let density = |mu: f64, var: f64| {
            (-(t - mu).powi(2) / (2.0 * var)).exp() / (2.0 * std::f64::consts::PI * var).sqrt()
        };
        let w = [priors[0] * density(0.0, 1.0), priors[1] * density(2.0, 0.5)];
        let h = [w[0] / (w[0] + w[1]), w[1] / (w[0] + w[1])];
        let lines = [1.0 + 0.5 / 1.0 * (t - 0.0), -1.0 + -0.2 / 0.5 * (t - 2.0)];
        let variances = [2.0 - 0.25 / 1.0, 1.0 - 0.04 / 0.5];
        let mean = h[0] * lines[0] + h[1] * lines[1];
        let variance = h[0] * (variances[0] + lines[0] * lines[0])
            + h[1] * (variances[1] + lines[1] * lines[1])
            - mean * mean;
        let prepared = Regression::new(&priors, &components, &[0], &[1]).unwrap();
        let (regressed, responsibilities) = prepared.at(&DVector::from_vec(vec![t]));
        assert!((regressed.mean[0] - mean).abs() < 1e-12);
        assert!((regressed.covariance[(0, 0)] - variance).abs() < 1e-12);
        assert!((responsibilities[0] - h[0]).abs() < 1e-12);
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
