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
//!
//! During training with full covariances, a component of few datapoints has a covariance of
//! low rank plus the regulariser, `Sigma = r I + U U^T` with `U = Y / sqrt(n)` of m < D
//! columns (Eq. 8). The E-step then works in m dimensions ([`LowRank`]): with
//! `C = r I_m + U^T U = R R^T`, `|Sigma| = r^(D - m) |C|`,
//! `tr(Sigma^-1) = (D - m) / r + tr(C^-1)` and
//! `d^T Sigma^-1 d = (|d|^2 - |R^-1 U^T d|^2) / r` (Woodbury), which costs O(D m) a pair and
//! O(D m^2) a component instead of the O(D^3) factorisation and inversion of Sigma. The
//! whole-body model (K = 75, D = 94, 500 datapoints) has 6 or 7 datapoints a component.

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

/// A covariance `ridge I + Y Y^T / weight` given by the M-step's weighted, centred
/// datapoints Y (D x m) of one component (Eq. 8), for the E-step that follows it. The
/// identities of the module documentation hold for any m; they pay for m well below D.
#[derive(Clone, Debug)]
pub struct LowRank {
    pub points: DMatrix<f64>,
    pub weight: f64,
    pub ridge: f64,
}

/// One frame of a model whose covariances are all [`LowRank`].
struct LowRankFrame {
    means: Vec<DVector<f64>>,
    /// `U_i = Y_i / sqrt(n_i)`, D x m_i.
    bases: Vec<DMatrix<f64>>,
    /// `R_i^-1`, with `R_i R_i^T = r_i I + U_i^T U_i` (m_i x m_i, lower triangular).
    whiteners: Vec<DMatrix<f64>>,
    ridges: Vec<f64>,
    /// An upper bound of the largest eigenvalue of each covariance: that of `C_i`.
    spreads: Vec<f64>,
}

enum Frames {
    Tied(Vec<TiedFrame>),
    Full(Vec<FullFrame>),
    LowRank(Vec<LowRankFrame>),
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

    /// [`Evaluator::new`] for a model with full covariances whose every covariance is
    /// `factors[j][i]` (frame j, component i), as the M-step that made them gives them.
    pub fn with_factors(
        model: &TpGmm,
        factors: &[Vec<LowRank>],
        parallel: bool,
    ) -> Result<Evaluator, TrainError> {
        let k = model.priors.len();
        let mut log_norms = vec![0.0; k];
        let mut precision_traces = vec![0.0; k];
        let mut frames = Vec::with_capacity(model.frames.len());
        for (j, (frame, factors)) in model.frames.iter().zip(factors).enumerate() {
            let dim = frame.means[0].len();
            let prepared: Vec<Result<Factored, TrainError>> =
                map_indices(k, parallel, |i| prepared_low_rank(&factors[i], i, j));
            let mut bases = Vec::with_capacity(k);
            let mut whiteners = Vec::with_capacity(k);
            let mut spreads = Vec::with_capacity(k);
            for (i, prepared) in prepared.into_iter().enumerate() {
                let factored = prepared?;
                log_norms[i] -= 0.5 * (dim as f64 * LN_2PI + factored.log_det);
                precision_traces[i] += factored.trace;
                bases.push(factored.basis);
                whiteners.push(factored.whitener);
                spreads.push(factored.spread);
            }
            frames.push(LowRankFrame {
                means: frame.means.clone(),
                bases,
                whiteners,
                ridges: factors.iter().map(|factor| factor.ridge).collect(),
                spreads,
            });
        }
        Ok(Evaluator {
            frames: Frames::LowRank(frames),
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
            Frames::LowRank(frames) => {
                let all: Vec<usize> = (0..n).collect();
                let rows: Vec<Vec<f64>> = map_indices(self.components(), self.parallel, |i| {
                    low_rank_values(frames, data, i, &all, self.log_norms[i])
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
            Frames::LowRank(frames) => self.pruned(
                data.points(),
                log_priors,
                |i, row| {
                    for (frame, x) in frames.iter().zip(data.frames()) {
                        subtract_spread_bounds(row, x, &frame.means[i], frame.spreads[i]);
                    }
                },
                |i, columns, constant| low_rank_values(frames, data, i, columns, constant),
            ),
        }
    }

    fn pruned_log_joint(
        &self,
        frames: &[FullFrame],
        data: &Observations,
        log_priors: &[f64],
    ) -> DMatrix<f64> {
        self.pruned(
            data.points(),
            log_priors,
            |i, row| {
                for (frame, x) in frames.iter().zip(data.frames()) {
                    subtract_distance_bounds(
                        row,
                        x,
                        &frame.means[i],
                        &frame.whiteners[i],
                        frame.spreads[i],
                    );
                }
            },
            |i, columns, constant| full_values(frames, data, i, columns, constant),
        )
    }

    /// `ln pi_i + sum_j ln N(...)` for every component and datapoint, with the pairs that
    /// provably do not matter left at `-inf`: `bound(i, row)` subtracts lower bounds of
    /// component i's halved distances from `row`, `exact(i, columns, constant)` gives its
    /// exact values at the datapoints `columns`.
    fn pruned(
        &self,
        n: usize,
        log_priors: &[f64],
        bound: impl Fn(usize, &mut [f64]) + Sync + Send,
        exact: impl Fn(usize, &[usize], f64) -> Vec<f64> + Sync + Send,
    ) -> DMatrix<f64> {
        let k = self.components();
        let constants: Vec<f64> = (0..k).map(|i| log_priors[i] + self.log_norms[i]).collect();
        // Upper bounds of every pair's log joint density.
        let bounds: Vec<Vec<f64>> = map_indices(k, self.parallel, |i| {
            let mut row = vec![constants[i]; n];
            bound(i, &mut row);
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
        self.fill(&exact, &constants, &chosen, &mut out);
        let best: Vec<f64> = (0..n).map(|t| out[(first[t], t)]).collect();
        // Then every other pair whose bound comes within the margin of that value.
        let candidates: Vec<Vec<usize>> = (0..k)
            .map(|i| {
                (0..n)
                    .filter(|&t| first[t] != i && bounds[i][t] >= best[t] - MARGIN)
                    .collect()
            })
            .collect();
        self.fill(&exact, &constants, &candidates, &mut out);
        out
    }

    /// Exact values for the datapoints `columns[i]` of each component i, by `exact`.
    fn fill(
        &self,
        exact: &(impl Fn(usize, &[usize], f64) -> Vec<f64> + Sync + Send),
        constants: &[f64],
        columns: &[Vec<usize>],
        out: &mut DMatrix<f64>,
    ) {
        let values: Vec<Vec<f64>> = map_indices(self.components(), self.parallel, |i| {
            if columns[i].is_empty() {
                Vec::new()
            } else {
                exact(i, &columns[i], constants[i])
            }
        });
        for (i, row) in values.iter().enumerate() {
            for (&t, &value) in columns[i].iter().zip(row) {
                out[(i, t)] = value;
            }
        }
    }
}

/// What the E-step needs of a covariance given by its factor (see [`LowRankFrame`]).
struct Factored {
    basis: DMatrix<f64>,
    whitener: DMatrix<f64>,
    /// `ln |Sigma|`.
    log_det: f64,
    /// `tr(Sigma^-1)`.
    trace: f64,
    spread: f64,
}

/// Component i's covariance in frame j from its factor, through
/// `C = r I_m + U^T U = R R^T` (see the module documentation).
fn prepared_low_rank(factor: &LowRank, i: usize, j: usize) -> Result<Factored, TrainError> {
    let not_pd = TrainError::NotPositiveDefinite {
        component: i + 1,
        frame: j + 1,
        cov_reg: f64::NAN,
    };
    let (dim, rank) = factor.points.shape();
    let basis = &factor.points / factor.weight.sqrt();
    let mut inner = crate::dense::product(&basis, Op::Transposed, &basis, Op::Plain);
    for d in 0..rank {
        inner[(d, d)] += factor.ridge;
    }
    let inner = crate::gaussian::symmetrize(inner);
    let l = crate::dense::cholesky(&inner).ok_or(not_pd.clone())?;
    let whitener = crate::dense::invert_lower(&l);
    let free = dim as f64 - rank as f64;
    let log_det = free * factor.ridge.ln() + 2.0 * l.diagonal().iter().map(|d| d.ln()).sum::<f64>();
    let trace = free / factor.ridge + whitener.norm_squared();
    if !(log_det.is_finite() && trace.is_finite()) {
        return Err(not_pd);
    }
    // Sigma's eigenvalues are C's and r, which is one of C's bounds' terms.
    let spread = spread_bound(&inner).max(factor.ridge);
    Ok(Factored {
        basis,
        whitener,
        log_det,
        trace,
        spread,
    })
}

/// Component i's values at the datapoints `columns`, through its factors:
/// `constant - 1/2 sum_j (|d|^2 - |R^-1 U^T d|^2) / r` with `d = x_t - mu_i` in frame j.
fn low_rank_values(
    frames: &[LowRankFrame],
    data: &Observations,
    i: usize,
    columns: &[usize],
    constant: f64,
) -> Vec<f64> {
    let mut values = vec![constant; columns.len()];
    for (frame, x) in frames.iter().zip(data.frames()) {
        let centred = centred_columns(x, &frame.means[i], columns);
        let projected = crate::dense::product(&frame.bases[i], Op::Transposed, &centred, Op::Plain);
        let whitened = crate::dense::product(&frame.whiteners[i], Op::Plain, &projected, Op::Plain);
        let ridge = frame.ridges[i];
        let pairs = centred.column_iter().zip(whitened.column_iter());
        for (value, (d, w)) in values.iter_mut().zip(pairs) {
            let (d, w) = (d.as_slice(), w.as_slice());
            let (d, w) = (crate::kernels::dot(d, d), crate::kernels::dot(w, w));
            // The difference is r d^T Sigma^-1 d > 0; rounding may only take it to zero.
            *value -= 0.5 * ((d - w) / ridge).max(0.0);
        }
    }
    values
}

/// `row[t] -= 1/2 |x_t - mean|^2 / spread`: a lower bound of each halved Mahalanobis
/// distance, `spread` bounding the covariance's largest eigenvalue.
fn subtract_spread_bounds(row: &mut [f64], x: &DMatrix<f64>, mean: &DVector<f64>, spread: f64) {
    let dim = mean.len();
    for (value, point) in row.iter_mut().zip(x.as_slice().chunks_exact(dim)) {
        *value -= 0.5 * crate::kernels::squared_distance(point, mean.as_slice()) / spread;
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
        let centred = centred_columns(x, &frame.means[i], columns);
        let whitened = crate::dense::product(&frame.whiteners[i], Op::Plain, &centred, Op::Plain);
        for (value, column) in values.iter_mut().zip(whitened.column_iter()) {
            *value -= 0.5 * column.norm_squared();
        }
    }
    values
}

/// `x_t - mean` for the datapoints `columns` of `x`, one column each.
fn centred_columns(x: &DMatrix<f64>, mean: &DVector<f64>, columns: &[usize]) -> DMatrix<f64> {
    let dim = x.nrows();
    let mut centred = DMatrix::zeros(dim, columns.len());
    for (out, &t) in centred.as_mut_slice().chunks_exact_mut(dim).zip(columns) {
        let point = &x.as_slice()[t * dim..(t + 1) * dim];
        for ((out, p), m) in out.iter_mut().zip(point).zip(mean.iter()) {
            *out = p - m;
        }
    }
    centred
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

    /// A two-frame model of full covariances `r I + Y_i Y_i^T / n_i` with few datapoints,
    /// and the factors that give them.
    fn low_rank_model() -> (TpGmm, Vec<Vec<LowRank>>, Observations) {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
        let (dim, k, n) = (30, 3, 40);
        let mut frames = Vec::new();
        let mut factors = Vec::new();
        let mut data = Vec::new();
        for _ in 0..2 {
            let mut means = Vec::new();
            let mut covariances = Vec::new();
            let mut frame_factors = Vec::new();
            for i in 0..k {
                let points = DMatrix::from_fn(dim, 3 + i, |_, _| rng.random_range(-1.0..1.0));
                let (weight, ridge) = (2.5 + i as f64, 1e-3 * (i + 1) as f64);
                let covariance =
                    &points * points.transpose() / weight + DMatrix::identity(dim, dim) * ridge;
                covariances.push(crate::gaussian::symmetrize(covariance));
                means.push(DVector::from_fn(dim, |_, _| rng.random_range(-0.5..0.5)));
                frame_factors.push(LowRank {
                    points,
                    weight,
                    ridge,
                });
            }
            frames.push(crate::gmm::FrameGaussians {
                means,
                covariances,
                semi_tied: None,
                spread: Vec::new(),
            });
            factors.push(frame_factors);
            data.push(DMatrix::from_fn(dim, n, |_, _| rng.random_range(-1.0..1.0)));
        }
        let model = TpGmm {
            alpha: 0.0,
            priors: vec![0.2, 0.3, 0.5],
            frames,
        };
        (model, factors, Observations::new(data, vec![n]).unwrap())
    }

    #[test]
    fn the_factored_e_step_equals_the_dense_one() {
        let (model, factors, data) = low_rank_model();
        let dense = Evaluator::new(&model, false).unwrap();
        let factored = Evaluator::with_factors(&model, &factors, false).unwrap();
        // ln |Sigma| and tr(Sigma^-1) through C = r I + U^T U against the Cholesky factor.
        for (a, b) in dense.log_norms.iter().zip(&factored.log_norms) {
            assert!((a - b).abs() < 1e-10 * a.abs(), "{a} {b}");
        }
        for (a, b) in dense
            .precision_traces
            .iter()
            .zip(&factored.precision_traces)
        {
            assert!((a - b).abs() < 1e-10 * a, "{a} {b}");
        }
        // Every datapoint's density under every component (Woodbury against whitening).
        let (a, b) = (dense.log_densities(&data), factored.log_densities(&data));
        assert!((&a - &b).amax() < 1e-9 * a.amax(), "{}", (&a - &b).amax());
        // The joint densities: the pairs the dense E-step computes agree, and the others
        // are negligible by its margin.
        let log_priors = [0.2f64.ln(), 0.3f64.ln(), 0.5f64.ln()];
        let (a, b) = (
            dense.log_joint(&data, &log_priors),
            factored.log_joint(&data, &log_priors),
        );
        for (x, y) in a.iter().zip(b.iter()) {
            if x.is_finite() {
                assert!((x - y).abs() < 1e-9 * x.abs());
            }
        }
        let (ra, ta) = responsibilities(&a).unwrap();
        let (rb, tb) = responsibilities(&b).unwrap();
        assert!((&ra - &rb).amax() < 1e-12 && (ta - tb).abs() < 1e-9 * ta.abs());
    }
}
