//! The M-step, shared by the mixture and the hidden (semi-)Markov models: priors, means and
//! covariances of every component in every frame from responsibilities (Alg. 1, lines 4-14,
//! repeated for each of the P frames as Sec. III prescribes).
//!
//! The regulariser adds `cov_reg` to the diagonal of every sample covariance (Eq. 8), as
//! the author's code does. It is the exact M-step of a penalised objective: every
//! datapoint's joint density with component i is multiplied by
//! `exp(-(cov_reg / 2) tr(Sigma_i^-1))`, summed over the frames, and the E-step includes that
//! factor in the responsibilities (see [`crate::gmm::expectation`]). EM then provably
//! increases `sum_t ln sum_i pi_i exp(-(cov_reg / 2) tr(Sigma_i^-1)) N(xi_t | mu_i, Sigma_i)`,
//! which training reports as its objective; the semi-tied update works on the regularised
//! covariances.
//!
//! The penalty is per datapoint so that the ridge is the same for every component. A fixed
//! prior on each covariance instead (a ridge `c / n_i`) grows as a component's share `n_i`
//! shrinks, and EM then gains by emptying the smallest component: on the pick-and-place
//! demonstrations it did, for every K (EXPERIMENTS.md).

use nalgebra::{DMatrix, DVector};

use crate::dense::Op;
use crate::error::TrainError;
use crate::gmm::estep::map_indices;
use crate::gmm::semi_tied::{self, Scatter, SemiTied};
use crate::gmm::{EmSettings, FrameGaussians, TpGmm};
use crate::observations::Observations;

/// A component with less total responsibility than this has lost its support.
pub const MIN_WEIGHT: f64 = 1e-8;

/// The parameters that maximise the (penalised) EM auxiliary function for the
/// responsibilities `gamma` (K x N). `previous` holds the last iteration's semi-tied bases to
/// start from; without them B starts at `b0 I`.
pub fn m_step(
    data: &Observations,
    gamma: &DMatrix<f64>,
    settings: &EmSettings,
    previous: Option<&TpGmm>,
    iteration: usize,
) -> Result<TpGmm, TrainError> {
    let (k, n) = gamma.shape();
    let (weights, active) = supports(gamma);
    if let Some(i) = weights.iter().position(|&w| w.is_nan() || w <= MIN_WEIGHT) {
        return Err(TrainError::EmptyComponent {
            component: i + 1,
            iteration,
        });
    }
    let priors: Vec<f64> = weights.iter().map(|w| w / n as f64).collect();
    // Frames are independent given the responsibilities: each is one task when parallel.
    let frame_count = data.frame_count();
    let frames: Vec<Result<FrameGaussians, TrainError>> =
        map_indices(frame_count, settings.parallel && frame_count > 1, |j| {
            let x = data.frame(j);
            let components_in_parallel = settings.parallel && frame_count == 1;
            let moments: Vec<(DVector<f64>, Scatter)> =
                map_indices(k, components_in_parallel, |i| {
                    let (mean, mut covariance, points) =
                        weighted_moments(x, gamma, i, &active[i], weights[i]);
                    let ridge = settings.cov_reg;
                    for d in 0..covariance.nrows() {
                        covariance[(d, d)] += ridge;
                    }
                    (
                        mean,
                        Scatter {
                            covariance,
                            points,
                            weight: weights[i],
                            ridge,
                        },
                    )
                });
            let (means, scatters): (Vec<_>, Vec<_>) = moments.into_iter().unzip();
            tie(j, means, scatters, settings, previous, iteration)
        });
    let frames = frames.into_iter().collect::<Result<Vec<_>, _>>()?;
    Ok(TpGmm {
        alpha: settings.alpha,
        priors,
        frames,
    })
}

/// Each component's total responsibility `n_i` and the datapoints it holds (those with a
/// responsibility above zero), in one pass down the columns of `gamma` (K x N).
fn supports(gamma: &DMatrix<f64>) -> (Vec<f64>, Vec<Vec<usize>>) {
    let k = gamma.nrows();
    let mut weights = vec![0.0; k];
    let mut active = vec![Vec::new(); k];
    for (t, column) in gamma.as_slice().chunks_exact(k).enumerate() {
        for (i, &h) in column.iter().enumerate() {
            weights[i] += h;
            if h > 0.0 {
                active[i].push(t);
            }
        }
    }
    (weights, active)
}

/// The semi-tied update starts from the inverse of B that the last iteration's rank-one
/// updates kept current, except every this many iterations, when it is computed afresh so
/// that rounding cannot accumulate (see [`semi_tied::update_carried`]).
pub const FRESH_INVERSE_EVERY: usize = 8;

/// Eq. 10: full covariances for alpha = 0; otherwise the semi-tied update, blended with the
/// sample covariances for 0 < alpha < 1. For alpha = 1 the covariances are left to be
/// composed when training ends, since the E-step works from B and the diagonals alone.
fn tie(
    j: usize,
    means: Vec<DVector<f64>>,
    scatters: Vec<Scatter>,
    settings: &EmSettings,
    previous: Option<&TpGmm>,
    iteration: usize,
) -> Result<FrameGaussians, TrainError> {
    if settings.alpha == 0.0 {
        let covariances = scatters
            .into_iter()
            .map(|scatter| scatter.covariance)
            .collect();
        return Ok(FrameGaussians {
            means,
            covariances,
            semi_tied: None,
        });
    }
    let dim = means[0].len();
    let previous = previous.and_then(|model| model.frames[j].semi_tied.as_ref());
    let fitted = match previous {
        None => semi_tied::update(
            DMatrix::identity(dim, dim) * settings.b0,
            &scatters,
            settings.sweeps,
        ),
        Some(previous) if iteration.is_multiple_of(FRESH_INVERSE_EVERY) => {
            semi_tied::update(previous.b.clone(), &scatters, settings.sweeps)
        }
        Some(previous) => semi_tied::update_carried(previous, &scatters, settings.sweeps),
    };
    let semi_tied = fitted.map_err(|_| TrainError::SingularBasis { frame: j + 1 })?;
    let covariances = if settings.alpha < 1.0 {
        let samples: Vec<DMatrix<f64>> = scatters
            .into_iter()
            .map(|scatter| scatter.covariance)
            .collect();
        blend(&semi_tied, &samples, settings.alpha)
    } else {
        Vec::new()
    };
    Ok(FrameGaussians {
        means,
        covariances,
        semi_tied: Some(semi_tied),
    })
}

/// `alpha H diag_i H^T + (1 - alpha) S_i` for every component (Eq. 10).
pub fn blend(semi_tied: &SemiTied, samples: &[DMatrix<f64>], alpha: f64) -> Vec<DMatrix<f64>> {
    samples
        .iter()
        .enumerate()
        .map(|(i, sample)| semi_tied.covariance(i) * alpha + sample * (1.0 - alpha))
        .collect()
}

/// Below this dimension the covariance's outer products are summed by a kernel of fixed
/// size; above it, by one matrix product.
const DIRECT_DIM: usize = 16;

/// The weighted mean and sample covariance (Eq. 8) of component i over the datapoints
/// `active` (those with a responsibility above zero).
fn weighted_moments(
    x: &DMatrix<f64>,
    gamma: &DMatrix<f64>,
    i: usize,
    active: &[usize],
    weight: f64,
) -> (DVector<f64>, DMatrix<f64>, Option<DMatrix<f64>>) {
    let dim = x.nrows();
    let k = gamma.nrows();
    let (points, responsibilities) = (x.as_slice(), gamma.as_slice());
    let mut mean = vec![0.0; dim];
    // Rows `sqrt(h_t) (x_t - mean)`: the covariance is their Gram matrix over the weight.
    let mut rows = vec![0.0; active.len() * dim];
    let weighted = active.iter().map(|&t| (t, responsibilities[t * k + i]));
    crate::kernels::dispatch_dim!(dim, D => crate::kernels::centred_rows::<D>(&mut mean, &mut rows, points, weighted, weight),
        _ => crate::kernels::centred_rows_any(&mut mean, &mut rows, points, weighted, weight));
    // The rows, read as the columns of a D x m matrix Y: S = Y Y^T / n.
    let points = DMatrix::from_vec(dim, active.len(), rows);
    let mut covariance = DMatrix::zeros(dim, dim);
    if dim <= DIRECT_DIM {
        crate::kernels::dispatch_dim!(dim, D => crate::kernels::gram::<D>(covariance.as_mut_slice(), points.as_slice()),
            _ => crate::kernels::gram_any(covariance.as_mut_slice(), points.as_slice(), dim));
        covariance /= weight;
    } else {
        crate::dense::gemm(
            &mut covariance,
            1.0 / weight,
            &points,
            Op::Plain,
            &points,
            Op::Transposed,
            false,
        );
    }
    // The datapoints are kept where Eq. 9 may be cheaper from them (see `semi_tied`).
    let points = (dim > DIRECT_DIM).then_some(points);
    (
        DVector::from_vec(mean),
        crate::gaussian::symmetrize(covariance),
        points,
    )
}
