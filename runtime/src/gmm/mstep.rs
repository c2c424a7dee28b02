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
use crate::gmm::estep::{LowRank, map_indices};
use crate::gmm::semi_tied::{self, Scatter, SemiTied};
use crate::gmm::{EmSettings, FrameGaussians, TpGmm};
use crate::observations::Observations;
use crate::plan::BasisUpdate;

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
    let (mut model, factors) = m_step_factored(data, gamma, settings, previous, iteration)?;
    if let Some(factors) = &factors {
        compose_from_factors(&mut model, factors);
    }
    Ok(model)
}

/// Frames' covariances as [`LowRank`] factors, `factors[j][i]` for frame j and component i.
pub type Factors = Vec<Vec<LowRank>>;

/// [`m_step`], but when the covariances are full (alpha = 0), regularised, and each made of
/// at most `D / LOW_RANK` datapoints, it gives them as factors and leaves
/// the model's covariances empty (see [`compose_from_factors`]): the E-step is cheaper from
/// the factors (see [`crate::gmm::estep`]), and the covariances are needed only once
/// training ends.
pub fn m_step_factored(
    data: &Observations,
    gamma: &DMatrix<f64>,
    settings: &EmSettings,
    previous: Option<&TpGmm>,
    iteration: usize,
) -> Result<(TpGmm, Option<Factors>), TrainError> {
    let (k, n) = gamma.shape();
    let (weights, active) = supports(gamma);
    if let Some(i) = weights.iter().position(|&w| w.is_nan() || w <= MIN_WEIGHT) {
        return Err(TrainError::EmptyComponent {
            component: i + 1,
            iteration,
        });
    }
    let priors: Vec<f64> = weights.iter().map(|w| w / n as f64).collect();
    let frame_count = data.frame_count();
    let components_in_parallel = settings.parallel && frame_count == 1;
    let ridge = settings.cov_reg;
    let dim = data.frame(0).nrows();
    // Full covariances of few datapoints each go to the E-step as factors.
    let factored = settings.alpha == 0.0
        && ridge > 0.0
        && dim > DIRECT_DIM
        && active.iter().all(|points| points.len() * LOW_RANK <= dim);
    if factored {
        // Every frame's means and weighted, centred datapoints Y_i (D x m_i).
        let centred: Vec<Vec<(DVector<f64>, DMatrix<f64>)>> = (0..frame_count)
            .map(|j| {
                map_indices(k, components_in_parallel, |i| {
                    centred_points(data.frame(j), gamma, i, &active[i], weights[i])
                })
            })
            .collect();
        return Ok(factored_model(centred, priors, &weights, settings));
    }
    // Frames are independent given the responsibilities: each is one task when parallel.
    let frames: Vec<Result<FrameGaussians, TrainError>> =
        map_indices(frame_count, settings.parallel && frame_count > 1, |j| {
            let (means, scatters): (Vec<_>, Vec<_>) = map_indices(k, components_in_parallel, |i| {
                scatter(data.frame(j), gamma, i, &active[i], weights[i], ridge)
            })
            .into_iter()
            .unzip();
            tie(j, means, scatters, settings, previous, iteration)
        });
    let model = TpGmm {
        alpha: settings.alpha,
        priors,
        frames: frames.into_iter().collect::<Result<Vec<_>, _>>()?,
    };
    Ok((model, None))
}

/// A covariance is taken by its factor when its datapoints are at most this share of the
/// dimensions (1 / 4): below, the E-step's O(D m) a pair beats the O(D^3 / 3) a component of
/// factorising and inverting the covariance and the O(D^2 / 2) a pair of whitening with it.
pub const LOW_RANK: usize = 4;

/// The model of [`m_step_factored`]'s factored route: means, priors and factors, no
/// covariances.
fn factored_model(
    centred: Vec<Vec<(DVector<f64>, DMatrix<f64>)>>,
    priors: Vec<f64>,
    weights: &[f64],
    settings: &EmSettings,
) -> (TpGmm, Option<Factors>) {
    let mut frames = Vec::with_capacity(centred.len());
    let mut factors = Vec::with_capacity(centred.len());
    for frame in centred {
        let (means, points): (Vec<_>, Vec<_>) = frame.into_iter().unzip();
        frames.push(FrameGaussians {
            means,
            covariances: Vec::new(),
            semi_tied: None,
            spread: Vec::new(),
        });
        factors.push(
            points
                .into_iter()
                .zip(weights)
                .map(|(points, &weight)| LowRank {
                    points,
                    weight,
                    ridge: settings.cov_reg,
                })
                .collect(),
        );
    }
    let model = TpGmm {
        alpha: settings.alpha,
        priors,
        frames,
    };
    (model, Some(factors))
}

/// Fills in the covariances `ridge I + Y Y^T / n` that [`m_step_factored`] gave as factors.
pub fn compose_from_factors(model: &mut TpGmm, factors: &Factors) {
    for (frame, factors) in model.frames.iter_mut().zip(factors) {
        frame.covariances = factors
            .iter()
            .map(|factor| {
                let mut covariance = sample_covariance(&factor.points, factor.weight);
                for d in 0..covariance.nrows() {
                    covariance[(d, d)] += factor.ridge;
                }
                covariance
            })
            .collect();
    }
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
            spread: Vec::new(),
        });
    }
    let dim = means[0].len();
    let previous = previous.and_then(|model| model.frames[j].semi_tied.as_ref());
    let start = || DMatrix::identity(dim, dim) * settings.b0;
    let fitted = match (settings.update, previous) {
        (BasisUpdate::Newton, previous) => semi_tied::newton::maximise(
            previous.map_or_else(start, |previous| previous.b.clone()),
            &scatters,
            semi_tied::newton::Stop {
                // A step that gains a hundredth of EM's tolerance is not worth its cost.
                tol: settings.tol * 1e-2,
                max_steps: settings.sweeps,
            },
        ),
        (BasisUpdate::Rows, None) => semi_tied::update(start(), &scatters, settings.sweeps),
        (BasisUpdate::Rows, Some(previous)) if iteration.is_multiple_of(FRESH_INVERSE_EVERY) => {
            semi_tied::update(previous.b.clone(), &scatters, settings.sweeps)
        }
        (BasisUpdate::Rows, Some(previous)) => {
            semi_tied::update_carried(previous, &scatters, settings.sweeps)
        }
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
        spread: Vec::new(),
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
/// size; above it, by a kernel of any size while the datapoints are few, else by one matrix
/// product.
const DIRECT_DIM: usize = 16;

/// Up to this many datapoints a component's covariance at a dimension above
/// [`DIRECT_DIM`] is summed by [`crate::kernels::gram_any`], above by a matrix product and
/// [`crate::gaussian::symmetrize`]: at D = 94 the two take about as long at 10 to 12
/// datapoints, and the kernel half the time at 7 (the whole-body model's).
const FEW_POINTS: usize = 12;

/// The weighted mean (Eq. 8) of component i over the datapoints `active` (those with a
/// responsibility above zero), and those datapoints weighted and centred,
/// `sqrt(h_t) (x_t - mean)`, as the columns of a D x m matrix Y.
fn centred_points(
    x: &DMatrix<f64>,
    gamma: &DMatrix<f64>,
    i: usize,
    active: &[usize],
    weight: f64,
) -> (DVector<f64>, DMatrix<f64>) {
    let dim = x.nrows();
    let mut mean = vec![0.0; dim];
    let mut rows = vec![0.0; active.len() * dim];
    centre_into(&mut mean, &mut rows, x, gamma, i, active, weight);
    (
        DVector::from_vec(mean),
        DMatrix::from_vec(dim, active.len(), rows),
    )
}

/// [`centred_points`] into `mean` (D values) and `rows` (D per active datapoint).
fn centre_into(
    mean: &mut [f64],
    rows: &mut [f64],
    x: &DMatrix<f64>,
    gamma: &DMatrix<f64>,
    i: usize,
    active: &[usize],
    weight: f64,
) {
    let k = gamma.nrows();
    let (points, responsibilities) = (x.as_slice(), gamma.as_slice());
    let weighted = active.iter().map(|&t| (t, responsibilities[t * k + i]));
    crate::kernels::dispatch_dim!(mean.len(), D => crate::kernels::centred_rows::<D>(mean, rows, points, weighted, weight),
        _ => crate::kernels::centred_rows_any(mean, rows, points, weighted, weight));
}

/// Component i's weighted mean (Eq. 8) in one frame and its [`Scatter`]: the regularised
/// sample covariance, with the weighted, centred datapoints where Eq. 9 may be cheaper from
/// them (above [`DIRECT_DIM`]). Below, the datapoints are centred in a buffer each thread
/// reuses: a fresh one per component, freed at the end of every M-step, cost the valve's
/// training a fifth of its time in page faults and zeroing.
fn scatter(
    x: &DMatrix<f64>,
    gamma: &DMatrix<f64>,
    i: usize,
    active: &[usize],
    weight: f64,
    ridge: f64,
) -> (DVector<f64>, Scatter) {
    let dim = x.nrows();
    let (mean, mut covariance, points) = if dim > DIRECT_DIM {
        let (mean, points) = centred_points(x, gamma, i, active, weight);
        let covariance = sample_covariance(&points, weight);
        (mean, covariance, Some(points))
    } else {
        let (mean, covariance) = small_moments(x, gamma, i, active, weight);
        (mean, covariance, None)
    };
    for d in 0..dim {
        covariance[(d, d)] += ridge;
    }
    let scatter = Scatter {
        covariance,
        points,
        weight,
        ridge,
    };
    (mean, scatter)
}

thread_local! {
    /// The rows [`small_moments`] centres its datapoints in.
    static ROWS: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The weighted mean and sample covariance of component i at a dimension up to
/// [`DIRECT_DIM`], as [`centred_points`] and [`sample_covariance`] give them, without
/// keeping the centred datapoints.
fn small_moments(
    x: &DMatrix<f64>,
    gamma: &DMatrix<f64>,
    i: usize,
    active: &[usize],
    weight: f64,
) -> (DVector<f64>, DMatrix<f64>) {
    let dim = x.nrows();
    let mut mean = vec![0.0; dim];
    let covariance = ROWS.with_borrow_mut(|rows| {
        let len = active.len() * dim;
        if rows.len() < len {
            rows.resize(len, 0.0);
        }
        let rows = &mut rows[..len];
        centre_into(&mut mean, rows, x, gamma, i, active, weight);
        gram_over(rows, dim, weight)
    });
    (DVector::from_vec(mean), covariance)
}

/// `Y Y^T / weight` of the rows `y` (D values per datapoint) by the Gram kernels, which
/// mirror the lower triangle, so the result is symmetric as it stands.
fn gram_over(y: &[f64], dim: usize, weight: f64) -> DMatrix<f64> {
    let mut covariance = DMatrix::zeros(dim, dim);
    crate::kernels::dispatch_dim!(dim, D => crate::kernels::gram::<D>(covariance.as_mut_slice(), y),
        _ => crate::kernels::gram_any(covariance.as_mut_slice(), y, dim));
    covariance /= weight;
    covariance
}

/// The sample covariance `Y Y^T / n` of Eq. 8 from the weighted, centred datapoints Y
/// (see [`centred_points`]), exactly symmetric.
fn sample_covariance(points: &DMatrix<f64>, weight: f64) -> DMatrix<f64> {
    let dim = points.nrows();
    if dim <= DIRECT_DIM || points.ncols() <= FEW_POINTS {
        return gram_over(points.as_slice(), dim, weight);
    }
    let mut covariance = DMatrix::zeros(dim, dim);
    crate::dense::gemm(
        &mut covariance,
        1.0 / weight,
        points,
        Op::Plain,
        points,
        Op::Transposed,
        false,
    );
    crate::gaussian::symmetrize(covariance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// `sum_t h_t (x_t - m)(x_t - m)^T / n` and the mean, summed plainly.
    fn plain_moments(x: &DMatrix<f64>, h: &[f64]) -> (DVector<f64>, DMatrix<f64>) {
        let n: f64 = h.iter().sum();
        let mean = x
            .column_iter()
            .zip(h)
            .map(|(c, h)| c * *h)
            .sum::<DVector<f64>>()
            / n;
        let mut covariance = DMatrix::zeros(x.nrows(), x.nrows());
        for (column, h) in x.column_iter().zip(h) {
            let d = column - &mean;
            covariance += &d * d.transpose() * *h;
        }
        (mean, covariance / n)
    }

    #[test]
    fn moments_by_every_route_equal_the_plain_sums_and_are_symmetric() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        // Fixed-size kernel, the kernel of any size with few points, and the product.
        for (dim, points) in [(6, 10), (20, 5), (20, FEW_POINTS + 9)] {
            let x = DMatrix::from_fn(dim, points, |_, _| rng.random_range(-1.0..1.0));
            // Component 1 of two; its responsibilities, some zero.
            let gamma = DMatrix::from_fn(2, points, |i, t| {
                let h = if t % 4 == 0 {
                    0.0
                } else {
                    0.1 + (t % 7) as f64 / 7.0
                };
                if i == 1 { h } else { 1.0 - h }
            });
            let h: Vec<f64> = gamma.row(1).iter().copied().collect();
            let active: Vec<usize> = (0..points).filter(|&t| h[t] > 0.0).collect();
            let weight: f64 = h.iter().sum();
            let (mean, points) = centred_points(&x, &gamma, 1, &active, weight);
            let covariance = sample_covariance(&points, weight);
            let (plain_mean, plain_covariance) = plain_moments(&x, &h);
            assert!((&mean - plain_mean).amax() < 1e-14, "{dim} {points}");
            assert!(
                (&covariance - plain_covariance).amax() < 1e-14,
                "{dim} {points}"
            );
            assert_eq!(covariance, covariance.transpose(), "{dim} {points}");
        }
    }
}
