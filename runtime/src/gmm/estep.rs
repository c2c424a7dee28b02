//! The E-step: log-densities of every datapoint under every component, summed over frames
//! in the log domain (the product of Eq. 12), and the responsibilities `h_ti`.
//!
//! A frame's components are evaluated one of two ways. Fully tied (alpha = 1) they share B,
//! so each datapoint is projected once, `z = B x`, and each component costs D operations:
//! `(x - mu)^T B^T diag^-1 B (x - mu) = sum_d (z_d - (B mu)_d)^2 / diag_d`. Otherwise each
//! component has its own Cholesky factor `Sigma = L L^T` and whitener `P = L^-1`, and the
//! Mahalanobis distance is `|P (x - mu)|^2`.
//!
//! With full covariances, most pairs of a datapoint and a far component do not matter, and
//! the E-step skips them without changing the result beyond double precision. Two cheap
//! lower bounds of the Mahalanobis distance give an upper bound of each pair's log joint
//! density: `|d|^2 / lambda_max(Sigma)`, and the first rows of `P d`, which involve only the
//! first coordinates of d because P is lower triangular (their squares are part of the
//! sum). A pair is skipped when its bound is more than [`MARGIN`] below the exact value of
//! the datapoint's most likely component; its responsibility would be below `e^-60` (about
//! 1e-26) of the largest, which [`responsibilities`] sets to zero anyway.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::dense::Op;
use crate::error::TrainError;
use crate::gaussian::LN_2PI;
use crate::gmm::TpGmm;
use crate::observations::Observations;

/// Responsibilities below `e^-MARGIN` of a datapoint's largest are taken as zero.
pub const MARGIN: f64 = 60.0;

/// Rows of `P d` that the bound of a pair computes.
const PREFIX_ROWS: usize = 8;

/// One frame of a fully tied model: `B`, each component's `B mu_i` and `1 / diag_i`.
struct TiedFrame {
    b: DMatrix<f64>,
    /// `B mu_i` of every component, D values each, one after the other.
    projected_means: Vec<f64>,
    /// `1 / diag_i`, laid out the same way.
    inverse_diagonals: Vec<f64>,
}

/// A component's whitener `L^-1`, log-determinant and spread bound.
type Whitened = (DMatrix<f64>, f64, f64);

/// One frame of a model with full covariances.
struct FullFrame {
    means: Vec<DVector<f64>>,
    /// `P_i = L_i^-1`, lower triangular.
    whiteners: Vec<DMatrix<f64>>,
    /// An upper bound of the largest eigenvalue of each covariance.
    spreads: Vec<f64>,
}

enum Frames {
    Tied(Vec<TiedFrame>),
    Full(Vec<FullFrame>),
}

/// A model prepared for evaluation.
pub struct Evaluator {
    frames: Frames,
    /// `-1/2 sum_j (D ln 2 pi + ln |Sigma_ij|)` of each component.
    log_norms: Vec<f64>,
    /// `sum_j tr(Sigma_ij^-1)` of each component, for the regulariser's penalty.
    precision_traces: Vec<f64>,
    parallel: bool,
}

impl Evaluator {
    pub fn new(model: &TpGmm, parallel: bool) -> Result<Evaluator, TrainError> {
        let k = model.priors.len();
        let tied = model.alpha == 1.0 && model.frames.iter().all(|frame| frame.semi_tied.is_some());
        let mut log_norms = vec![0.0; k];
        let mut precision_traces = vec![0.0; k];
        let frames = if tied {
            let mut frames = Vec::with_capacity(model.frames.len());
            for frame in &model.frames {
                let semi_tied = frame.semi_tied.as_ref().expect("checked above");
                let dim = semi_tied.b.nrows() as f64;
                let log_det_b = semi_tied.log_abs_det_b;
                let mut inverse_diagonals = Vec::with_capacity(k * semi_tied.b.nrows());
                // tr(Sigma_i^-1) = tr(B^T diag_i^-1 B) = sum_d |b_d|^2 / diag_i[d].
                let row_norms = row_norms(&semi_tied.b);
                for (i, diagonal) in semi_tied.diagonals.iter().enumerate() {
                    let log_det = diagonal.iter().map(|v| v.ln()).sum::<f64>() - 2.0 * log_det_b;
                    log_norms[i] -= 0.5 * (dim * LN_2PI + log_det);
                    let start = inverse_diagonals.len();
                    inverse_diagonals.extend(diagonal.iter().map(|v| 1.0 / v));
                    precision_traces[i] += inverse_diagonals[start..]
                        .iter()
                        .zip(&row_norms)
                        .map(|(inverse, norm)| inverse * norm)
                        .sum::<f64>();
                }
                let means = DMatrix::from_fn(semi_tied.b.nrows(), k, |d, i| frame.means[i][d]);
                frames.push(TiedFrame {
                    projected_means: crate::dense::product(
                        &semi_tied.b,
                        Op::Plain,
                        &means,
                        Op::Plain,
                    )
                    .data
                    .into(),
                    b: semi_tied.b.clone(),
                    inverse_diagonals,
                });
            }
            Frames::Tied(frames)
        } else {
            let mut frames = Vec::with_capacity(model.frames.len());
            for (j, frame) in model.frames.iter().enumerate() {
                let dim = frame.means[0].len();
                let factors: Vec<Result<Whitened, TrainError>> = map_indices(k, parallel, |i| {
                    let covariance = &frame.covariances[i];
                    let not_pd = TrainError::NotPositiveDefinite {
                        component: i + 1,
                        frame: j + 1,
                        cov_reg: f64::NAN,
                    };
                    let l = crate::dense::cholesky(covariance).ok_or(not_pd.clone())?;
                    let log_det = 2.0 * l.diagonal().iter().map(|d| d.ln()).sum::<f64>();
                    let whitener = crate::dense::invert_lower(&l);
                    if !log_det.is_finite() || whitener.iter().any(|v| !v.is_finite()) {
                        return Err(not_pd);
                    }
                    Ok((whitener, log_det, spread_bound(covariance)))
                });
                let mut whiteners = Vec::with_capacity(k);
                let mut spreads = Vec::with_capacity(k);
                for (i, factor) in factors.into_iter().enumerate() {
                    let (whitener, log_det, spread) = factor?;
                    log_norms[i] -= 0.5 * (dim as f64 * LN_2PI + log_det);
                    precision_traces[i] += whitener.norm_squared();
                    whiteners.push(whitener);
                    spreads.push(spread);
                }
                frames.push(FullFrame {
                    means: frame.means.clone(),
                    whiteners,
                    spreads,
                });
            }
            Frames::Full(frames)
        };
        Ok(Evaluator {
            frames,
            log_norms,
            precision_traces,
            parallel,
        })
    }

    pub fn components(&self) -> usize {
        self.log_norms.len()
    }

    /// The regulariser's penalty of each component, `-(cov_reg / 2) sum_j tr(Sigma_ij^-1)`:
    /// the log of the factor every datapoint's joint density with the component is
    /// multiplied by (see [`crate::gmm::mstep`]).
    pub fn penalties(&self, cov_reg: f64) -> Vec<f64> {
        self.precision_traces
            .iter()
            .map(|trace| -0.5 * cov_reg * trace)
            .collect()
    }

    /// `sum_j ln N(x_t^(j) | mu_i^(j), Sigma_i^(j))` for every component i (rows) and
    /// datapoint t (columns), exactly: the emissions of an HMM.
    pub fn log_densities(&self, data: &Observations) -> DMatrix<f64> {
        let n = data.points();
        match &self.frames {
            Frames::Tied(frames) => self.tied_values(frames, data, &self.log_norms),
            Frames::Full(frames) => {
                let rows: Vec<Vec<f64>> = map_indices(self.components(), self.parallel, |i| {
                    let all: Vec<usize> = (0..n).collect();
                    full_values(frames, data, i, &all, self.log_norms[i])
                });
                from_rows(&rows, n)
            }
        }
    }

    /// `constants[i] - 1/2 sum_j (tied Mahalanobis distance)` for every component and
    /// datapoint. Each frame's datapoints are projected once, `(B X)^T`, with each latent
    /// coordinate contiguous over the datapoints (see [`project`]).
    fn tied_values(
        &self,
        frames: &[TiedFrame],
        data: &Observations,
        constants: &[f64],
    ) -> DMatrix<f64> {
        let (k, n) = (self.components(), data.points());
        let distances = |j: usize, out: &mut [f64]| {
            let frame = &frames[j];
            let z = project(data.frame(j), &frame.b);
            crate::kernels::tied_distances(
                out,
                &z,
                n,
                &frame.projected_means,
                &frame.inverse_diagonals,
            );
        };
        let mut out = DMatrix::from_fn(k, n, |i, _| constants[i]);
        if self.parallel && frames.len() > 1 {
            // Each frame's distances are one task; they are added in frame order, as the
            // sequential loop does.
            let parts: Vec<Vec<f64>> = map_indices(frames.len(), true, |j| {
                let mut part = vec![0.0; k * n];
                distances(j, &mut part);
                part
            });
            for part in parts {
                for (value, distance) in out.as_mut_slice().iter_mut().zip(part) {
                    *value += distance;
                }
            }
        } else {
            for j in 0..frames.len() {
                distances(j, out.as_mut_slice());
            }
        }
        out
    }

    /// `ln pi_i + sum_j ln N(...)` for every component and datapoint, with the pairs that
    /// provably do not matter left at `-inf` (see the module documentation).
    pub fn log_joint(&self, data: &Observations, log_priors: &[f64]) -> DMatrix<f64> {
        match &self.frames {
            Frames::Tied(frames) => {
                let constants: Vec<f64> = self
                    .log_norms
                    .iter()
                    .zip(log_priors)
                    .map(|(a, b)| a + b)
                    .collect();
                self.tied_values(frames, data, &constants)
            }
            Frames::Full(frames) => self.pruned_log_joint(frames, data, log_priors),
        }
    }

    fn pruned_log_joint(
        &self,
        frames: &[FullFrame],
        data: &Observations,
        log_priors: &[f64],
    ) -> DMatrix<f64> {
        let (k, n) = (self.components(), data.points());
        let constants: Vec<f64> = (0..k).map(|i| log_priors[i] + self.log_norms[i]).collect();
        // Upper bounds of every pair's log joint density.
        let bounds: Vec<Vec<f64>> = map_indices(k, self.parallel, |i| {
            let mut row = vec![constants[i]; n];
            for (frame, x) in frames.iter().zip(data.frames()) {
                subtract_distance_bounds(
                    &mut row,
                    x,
                    &frame.means[i],
                    &frame.whiteners[i],
                    frame.spreads[i],
                );
            }
            row
        });
        let mut out = DMatrix::from_element(k, n, f64::NEG_INFINITY);
        // First, the component of best bound of each datapoint, exactly.
        let first: Vec<usize> = (0..n)
            .map(|t| {
                (0..k)
                    .max_by(|&a, &b| bounds[a][t].total_cmp(&bounds[b][t]))
                    .unwrap_or(0)
            })
            .collect();
        let chosen: Vec<Vec<usize>> = (0..k)
            .map(|i| (0..n).filter(|&t| first[t] == i).collect())
            .collect();
        self.fill(frames, data, &constants, &chosen, &mut out);
        let best: Vec<f64> = (0..n).map(|t| out[(first[t], t)]).collect();
        // Then every other pair whose bound comes within the margin of that value.
        let candidates: Vec<Vec<usize>> = (0..k)
            .map(|i| {
                (0..n)
                    .filter(|&t| first[t] != i && bounds[i][t] >= best[t] - MARGIN)
                    .collect()
            })
            .collect();
        self.fill(frames, data, &constants, &candidates, &mut out);
        out
    }

    /// Exact values for the datapoints `columns[i]` of each component i.
    fn fill(
        &self,
        frames: &[FullFrame],
        data: &Observations,
        constants: &[f64],
        columns: &[Vec<usize>],
        out: &mut DMatrix<f64>,
    ) {
        let values: Vec<Vec<f64>> = map_indices(self.components(), self.parallel, |i| {
            if columns[i].is_empty() {
                Vec::new()
            } else {
                full_values(frames, data, i, &columns[i], constants[i])
            }
        });
        for (i, row) in values.iter().enumerate() {
            for (&t, &value) in columns[i].iter().zip(row) {
                out[(i, t)] = value;
            }
        }
    }
}

/// `|b_d|^2` of every row of B, summed down its columns (column-major).
fn row_norms(b: &DMatrix<f64>) -> Vec<f64> {
    let mut norms = vec![0.0; b.nrows()];
    for column in b.column_iter() {
        for (norm, value) in norms.iter_mut().zip(column.iter()) {
            *norm += value * value;
        }
    }
    norms
}

/// `(B X)^T` of the datapoints X (D x n), as a column-major n x D matrix: each latent
/// coordinate contiguous over the datapoints. Up to 16 dimensions by a kernel of 256-bit
/// vectors (see [`crate::kernels::narrow_product`] for why not faer), above by faer.
fn project(x: &DMatrix<f64>, b: &DMatrix<f64>) -> Vec<f64> {
    let dim = x.nrows();
    if dim > crate::dense::NARROW_ROWS {
        return crate::dense::product(x, Op::Transposed, b, Op::Transposed)
            .data
            .into();
    }
    let mut z = vec![0.0; x.len()];
    let (b, points) = (b.as_slice(), x.as_slice());
    crate::kernels::dispatch_dim!(dim, D => crate::kernels::project::<D>(&mut z, b, points),
        _ => crate::kernels::project_any(&mut z, b, points, dim));
    z
}

/// `row[t] -= 1/2 lb_t`, where `lb_t` is a lower bound of the Mahalanobis distance of
/// datapoint t: the larger of `|d|^2 / spread` and the sum of squares of the first rows of
/// `P d`, with `d = x_t - mean`.
fn subtract_distance_bounds(
    row: &mut [f64],
    x: &DMatrix<f64>,
    mean: &DVector<f64>,
    whitener: &DMatrix<f64>,
    spread: f64,
) {
    let dim = mean.len();
    let prefix = dim.min(PREFIX_ROWS);
    // The leading rows of P over their first `prefix` columns (P is lower triangular, so
    // the rest of those rows is zero), column by column: `P d` for them is then a sum of
    // columns, each row's sum in the order of the coordinates.
    let mut leading = [[0.0; PREFIX_ROWS]; PREFIX_ROWS];
    for (e, column) in leading.iter_mut().enumerate().take(prefix) {
        for (r, value) in column.iter_mut().enumerate().take(prefix).skip(e) {
            *value = whitener[(r, e)];
        }
    }
    let mean = mean.as_slice();
    for (value, point) in row.iter_mut().zip(x.as_slice().chunks_exact(dim)) {
        let distance = crate::kernels::squared_distance(point, mean);
        let mut head = [0.0; PREFIX_ROWS];
        for ((h, v), m) in head.iter_mut().zip(point).zip(mean) {
            *h = v - m;
        }
        let mut y = [0.0; PREFIX_ROWS];
        for (column, d) in leading.iter().zip(&head) {
            for (y, p) in y.iter_mut().zip(column) {
                *y += p * d;
            }
        }
        let whitened: f64 = y.iter().map(|y| y * y).sum();
        *value -= 0.5 * whitened.max(distance / spread);
    }
}

/// Component i's values at the datapoints `columns`, with full covariances.
fn full_values(
    frames: &[FullFrame],
    data: &Observations,
    i: usize,
    columns: &[usize],
    constant: f64,
) -> Vec<f64> {
    let mut values = vec![constant; columns.len()];
    for (frame, x) in frames.iter().zip(data.frames()) {
        let mean = &frame.means[i];
        let mut centred = DMatrix::zeros(x.nrows(), columns.len());
        for (c, &t) in columns.iter().enumerate() {
            let mut column = centred.column_mut(c);
            column.copy_from(&x.column(t));
            column -= mean;
        }
        let whitened = crate::dense::product(&frame.whiteners[i], Op::Plain, &centred, Op::Plain);
        for (value, column) in values.iter_mut().zip(whitened.column_iter()) {
            *value -= 0.5 * column.norm_squared();
        }
    }
    values
}

/// An upper bound of the largest eigenvalue of a symmetric positive definite matrix: the
/// smaller of its Frobenius norm and its largest absolute row sum (Gershgorin).
fn spread_bound(covariance: &DMatrix<f64>) -> f64 {
    // The matrix is symmetric, so its row sums are its column sums, which are contiguous.
    let (mut gershgorin, mut frobenius) = (0.0, 0.0);
    for column in covariance
        .as_slice()
        .chunks_exact(covariance.nrows().max(1))
    {
        let (absolute, square) = crate::kernels::abs_and_square_sums(column);
        gershgorin = f64::max(gershgorin, absolute);
        frobenius += square;
    }
    frobenius.sqrt().min(gershgorin)
}

fn from_rows(rows: &[Vec<f64>], n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), n, |i, t| rows[i][t])
}

/// `f(0) .. f(count - 1)`, on the rayon pool when `parallel`; the order of the results,
/// and so every later sum, is the same either way.
pub(crate) fn map_indices<T: Send>(
    count: usize,
    parallel: bool,
    f: impl Fn(usize) -> T + Sync + Send,
) -> Vec<T> {
    if parallel {
        (0..count).into_par_iter().map(f).collect()
    } else {
        (0..count).map(f).collect()
    }
}

/// Normalises log joint densities (K x N) into responsibilities, and returns the total
/// log-likelihood `sum_t ln sum_i exp(value_ti)`. Responsibilities below `e^-MARGIN` of a
/// datapoint's largest are set to zero, so that the M-step can skip them; their share of
/// the sum is below double precision, so they are left out of it too.
pub fn responsibilities(log_joint: &DMatrix<f64>) -> Result<(DMatrix<f64>, f64), f64> {
    let (k, n) = log_joint.shape();
    let mut gamma = DMatrix::zeros(k, n);
    let mut total = 0.0;
    // The column sums lie in [1, K]: their logarithms are summed as one product.
    let mut sums = LogProduct::new();
    let columns = log_joint.as_slice().chunks_exact(k);
    for (column, out) in columns.zip(gamma.as_mut_slice().chunks_exact_mut(k)) {
        // A NaN is kept, so that it is reported rather than skipped.
        let max = column.iter().fold(f64::NEG_INFINITY, |max, &value| {
            if value > max || value.is_nan() {
                value
            } else {
                max
            }
        });
        if !max.is_finite() {
            return Err(max);
        }
        let mut sum = 0.0;
        for (value, h) in column.iter().zip(out.iter_mut()) {
            if *value >= max - MARGIN {
                *h = (value - max).exp();
                sum += *h;
            }
        }
        let scale = 1.0 / sum;
        for h in out.iter_mut() {
            *h *= scale;
        }
        total += max;
        sums.push(sum);
    }
    Ok((gamma, total + sums.ln()))
}

/// `ln prod_t s_t` of positive factors, with one logarithm per few hundred factors instead
/// of one each: the running product is folded into the sum of logarithms before it can
/// leave the range of doubles.
struct LogProduct {
    product: f64,
    logs: f64,
}

impl LogProduct {
    /// Factors this far from 1 are taken by their logarithm at once.
    const FAR: f64 = 1e100;

    fn new() -> LogProduct {
        LogProduct {
            product: 1.0,
            logs: 0.0,
        }
    }

    fn push(&mut self, factor: f64) {
        if !(1.0 / Self::FAR..=Self::FAR).contains(&factor) {
            self.logs += factor.ln();
            return;
        }
        self.product *= factor;
        if !(1.0 / Self::FAR..=Self::FAR).contains(&self.product) {
            self.logs += self.product.ln();
            self.product = 1.0;
        }
    }

    fn ln(&self) -> f64 {
        self.logs + self.product.ln()
    }
}

/// The total `sum_t ln sum_i exp(value_ti - penalty_i)` of log joint densities that
/// include a penalty per component, from their responsibilities `gamma` and penalised
/// total, without another exponential per pair: the column sums are
/// `exp(penalised_t) sum_i gamma_ti exp(-penalty_i)`.
pub fn without_penalties(gamma: &DMatrix<f64>, penalised: f64, penalties: &[f64]) -> f64 {
    let largest = penalties
        .iter()
        .map(|p| -p)
        .fold(f64::NEG_INFINITY, f64::max);
    if !largest.is_finite() {
        return penalised;
    }
    let factors: Vec<f64> = penalties.iter().map(|p| (-p - largest).exp()).collect();
    let k = penalties.len();
    let mut total = penalised;
    let mut sums = LogProduct::new();
    for column in gamma.as_slice().chunks_exact(k) {
        let sum: f64 = column.iter().zip(&factors).map(|(h, f)| h * f).sum();
        total += largest;
        if sum.is_normal() {
            sums.push(sum);
        } else {
            // The components this datapoint belongs to are penalised far less than the
            // least penalised one: shift by theirs instead.
            total += exact_column_sum(column, penalties);
        }
    }
    total + sums.ln()
}

/// `ln sum_i gamma_i exp(-penalty_i) - max_i(-penalty_i)` over the components with a
/// responsibility, shifted by their own largest `-penalty_i`.
fn exact_column_sum(column: &[f64], penalties: &[f64]) -> f64 {
    let held = || {
        column
            .iter()
            .zip(penalties)
            .filter(|(h, _)| **h > 0.0)
            .map(|(h, p)| (h, -p))
    };
    let shift = held().map(|(_, q)| q).fold(f64::NEG_INFINITY, f64::max);
    let largest = penalties
        .iter()
        .map(|p| -p)
        .fold(f64::NEG_INFINITY, f64::max);
    let sum: f64 = held().map(|(h, q)| h * (q - shift).exp()).sum();
    sum.ln() + shift - largest
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `sum_t ln sum_i exp(value_ti - penalty_i)` computed directly.
    fn direct(joint: &DMatrix<f64>, penalties: &[f64]) -> f64 {
        joint
            .column_iter()
            .map(|column| {
                let values: Vec<f64> = column.iter().zip(penalties).map(|(v, p)| v - p).collect();
                let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                max + values.iter().map(|v| (v - max).exp()).sum::<f64>().ln()
            })
            .sum()
    }

    #[test]
    fn the_likelihood_without_penalties_equals_the_direct_sum() {
        let penalties = [-0.5, -3.0, -12.0, 0.0];
        let joint = DMatrix::from_fn(4, 9, |i, t| -(((i * 3 + t * 5) % 7) as f64) - 2.0);
        let (gamma, penalised) = responsibilities(&joint).unwrap();
        let total = without_penalties(&gamma, penalised, &penalties);
        assert!((total - direct(&joint, &penalties)).abs() < 1e-12);
    }

    #[test]
    fn the_likelihood_without_penalties_survives_a_penalty_range_beyond_exp() {
        // Component 0 is penalised by 2000 nats more than component 1, and holds the
        // first datapoints: one global shift would underflow there.
        let penalties = [-2000.0, 0.0];
        let joint = DMatrix::from_fn(2, 4, |i, t| if (i == 0) == (t < 2) { 0.0 } else { -5000.0 });
        let (gamma, penalised) = responsibilities(&joint).unwrap();
        let total = without_penalties(&gamma, penalised, &penalties);
        assert!((total - direct(&joint, &penalties)).abs() < 1e-9);
    }

    #[test]
    fn a_log_product_equals_the_sum_of_logarithms() {
        // Factors that drive the running product past both ends of the range, and single
        // factors beyond it.
        let factors: Vec<f64> = (0..2000)
            .map(|t| match t % 7 {
                0 => 1e-150,
                1 => 1e120,
                _ => 1.0 + (t % 13) as f64 * 0.5,
            })
            .chain([1e-300, 1e300, f64::MIN_POSITIVE])
            .collect();
        let mut product = LogProduct::new();
        for &factor in &factors {
            product.push(factor);
        }
        let direct: f64 = factors.iter().map(|f| f.ln()).sum();
        assert!((product.ln() - direct).abs() < 1e-12 * direct.abs());
    }

    #[test]
    fn no_penalties_change_nothing() {
        let joint = DMatrix::from_fn(3, 5, |i, t| -((i + 2 * t) as f64));
        let (gamma, penalised) = responsibilities(&joint).unwrap();
        assert!((without_penalties(&gamma, penalised, &[0.0; 3]) - penalised).abs() < 1e-12);
    }
}
