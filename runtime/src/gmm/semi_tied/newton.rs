//! Lines 6-13 of Alg. 1, "repeat ... until B converges", by quasi-Newton steps.
//!
//! With every diagonal factor at its optimum for B (Eq. 9), the auxiliary function of B is,
//! per unit of weight, `-L(B) - D / 2` up to a constant, with
//!
//! `L(B) = sum_i w_i (1/2) sum_d ln diag_i[d] - ln |det B|`, `w_i = n_i / sum_j n_j`:
//!
//! the weighted criterion of the joint diagonalisation of the `S_i` (Pham, 2001). The row
//! updates of Eq. 5 descend it one row at a time, exactly; with many dimensions and few
//! datapoints per component they creep (the whole-body model, D = 94, still gains in the
//! second decimal of the objective after hundreds of sweeps). Here B moves as a whole,
//! `B <- (I + t E) B`. E solves the Newton equations of L in that relative form, with the
//! Hessian taken as if every `B S_i B^T` were diagonal (Ablin, Cardoso and Gramfort, ESANN
//! 2019), which decouples them into one 2 x 2 system per pair d != e:
//!
//! `[Gamma_de 1; 1 Gamma_ed] [E_de; E_ed] = -[G_de; G_ed]`, where
//! `G_de = sum_i w_i (B S_i B^T)_de / diag_i[d] - delta_de` is the relative gradient and
//! `Gamma_de = sum_i w_i diag_i[e] / diag_i[d]`.
//!
//! `Gamma_de Gamma_ed >= 1` by Cauchy-Schwarz, with equality only when every component has
//! the same ratio `diag_i[e] / diag_i[d]`; the system is shifted to keep it positive
//! definite, so E always points downhill, and t is halved until L falls (Armijo). The
//! diagonal of E is zero: L does not change when a row of B is scaled.

use std::ops::Range;

use nalgebra::DMatrix;

use super::{Scatter, SemiTied, Singular};
use crate::dense::{Op, product};

/// When the descent stops: after `max_steps` steps, or once a step lowers L, the auxiliary
/// function per unit of weight, by less than `tol`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stop {
    pub tol: f64,
    pub max_steps: usize,
}

/// The smallest determinant of a pair's 2 x 2 system.
const MIN_DETERMINANT: f64 = 1e-6;

/// Halvings of the step before a direction is given up as lost in rounding.
const HALVINGS: usize = 40;

/// Armijo's constant: a step must lower L by this share of what the slope promises.
const SUFFICIENT_DECREASE: f64 = 1e-4;

/// The B that minimises L from `b`, its inverse and every component's diagonal factor.
pub fn maximise(b: DMatrix<f64>, scatters: &[Scatter], stop: Stop) -> Result<SemiTied, Singular> {
    let moments = Moments::new(scatters);
    let total: f64 = scatters.iter().map(|scatter| scatter.weight).sum();
    let weights: Vec<f64> = scatters.iter().map(|s| s.weight / total).collect();
    let mut current = Point::at(b, &moments, scatters, &weights).ok_or(Singular)?;
    for _ in 0..stop.max_steps {
        let gradient = moments.gradient(&current, scatters, &weights);
        let direction = direction(&gradient, &current.diagonals, &weights);
        let slope = gradient.dot(&direction);
        // No descent direction (or a NaN slope): B is as good as these steps make it.
        if slope.is_nan() || slope >= 0.0 {
            break;
        }
        let Some(next) = line_search(&current, &direction, slope, &moments, scatters, &weights)
        else {
            break;
        };
        let decrease = current.loss - next.loss;
        current = next;
        if decrease < stop.tol {
            break;
        }
    }
    let (h, log_abs_det_b) = super::inverse(&current.b)?;
    let diagonals = current
        .diagonals
        .column_iter()
        .map(|column| column.into_owned())
        .collect();
    Ok(SemiTied {
        b: current.b,
        h,
        diagonals,
        log_abs_det_b,
    })
}

/// The components' second moments in the form the products want: the weighted, centred
/// datapoints side by side when every component has them and they are fewer than the
/// covariances' columns (as for [`super::diagonals`]), else the covariances side by side.
enum Moments {
    /// `[Y_1 ... Y_K]` and the columns of each component.
    Points(DMatrix<f64>, Vec<Range<usize>>),
    /// `[S_1 ... S_K]`.
    Covariances(DMatrix<f64>),
}

impl Moments {
    fn new(scatters: &[Scatter]) -> Moments {
        let dim = scatters[0].covariance.nrows();
        let points: Option<Vec<&DMatrix<f64>>> = scatters
            .iter()
            .map(|scatter| scatter.points.as_ref())
            .collect();
        match points {
            Some(points)
                if points.iter().map(|y| y.ncols()).sum::<usize>() < dim * points.len() =>
            {
                let mut blocks = Vec::with_capacity(points.len());
                let mut start = 0;
                for y in &points {
                    blocks.push(start..start + y.ncols());
                    start += y.ncols();
                }
                let mut side_by_side = DMatrix::zeros(dim, start);
                for (y, block) in points.iter().zip(&blocks) {
                    side_by_side
                        .columns_mut(block.start, block.len())
                        .copy_from(*y);
                }
                Moments::Points(side_by_side, blocks)
            }
            _ => Moments::Covariances(super::stacked_covariances(scatters)),
        }
    }

    fn matrix(&self) -> &DMatrix<f64> {
        match self {
            Moments::Points(y, _) => y,
            Moments::Covariances(stacked) => stacked,
        }
    }

    /// `diag(B S_i B^T)` of every component (Eq. 9), one column each, from `projected`, the
    /// product of B with [`Moments::matrix`].
    fn diagonals(
        &self,
        b: &DMatrix<f64>,
        projected: &DMatrix<f64>,
        scatters: &[Scatter],
    ) -> DMatrix<f64> {
        let dim = b.nrows();
        let columns: Vec<&[f64]> = projected.as_slice().chunks_exact(dim).collect();
        let mut diagonals = DMatrix::zeros(dim, scatters.len());
        match self {
            Moments::Points(_, blocks) => {
                let mut row_norms = vec![0.0; dim];
                for column in b.as_slice().chunks_exact(dim) {
                    for (norm, x) in row_norms.iter_mut().zip(column) {
                        *norm += x * x;
                    }
                }
                let outputs = diagonals.as_mut_slice().chunks_exact_mut(dim);
                for ((scatter, block), diagonal) in scatters.iter().zip(blocks).zip(outputs) {
                    for column in &columns[block.clone()] {
                        for (value, x) in diagonal.iter_mut().zip(*column) {
                            *value += x * x;
                        }
                    }
                    let inverse_weight = 1.0 / scatter.weight;
                    for (value, norm) in diagonal.iter_mut().zip(&row_norms) {
                        *value = *value * inverse_weight + scatter.ridge * norm;
                    }
                }
            }
            Moments::Covariances(_) => {
                // `(B S_i)[d, e] B[d, e]` summed over e.
                let b_columns: Vec<&[f64]> = b.as_slice().chunks_exact(dim).collect();
                let outputs = diagonals.as_mut_slice().chunks_exact_mut(dim);
                for (i, diagonal) in outputs.enumerate() {
                    for (e, b_column) in b_columns.iter().enumerate() {
                        for ((value, x), y) in
                            diagonal.iter_mut().zip(columns[i * dim + e]).zip(*b_column)
                        {
                            *value += x * y;
                        }
                    }
                }
            }
        }
        diagonals
    }

    /// The relative gradient `G = sum_i w_i diag_i^-1 B S_i B^T - I`.
    fn gradient(&self, point: &Point, scatters: &[Scatter], weights: &[f64]) -> DMatrix<f64> {
        let dim = point.b.nrows();
        let mut gradient = match self {
            Moments::Points(_, blocks) => {
                // sum_i diag(w_i / diag_i) (P_i P_i^T / n_i + r_i B B^T), P = B Y.
                let mut scaled = point.projected.clone();
                let mut ridge_weights = vec![0.0; dim];
                let diagonals = point.diagonals.as_slice().chunks_exact(dim);
                let mut factors = vec![0.0; dim];
                for (i, ((scatter, block), diagonal)) in
                    scatters.iter().zip(blocks).zip(diagonals).enumerate()
                {
                    for ((factor, sum), v) in
                        factors.iter_mut().zip(&mut ridge_weights).zip(diagonal)
                    {
                        *factor = weights[i] / v;
                        *sum += *factor * scatter.ridge;
                        *factor /= scatter.weight;
                    }
                    let columns = &mut scaled.as_mut_slice()[block.start * dim..block.end * dim];
                    for column in columns.chunks_exact_mut(dim) {
                        for (value, factor) in column.iter_mut().zip(&factors) {
                            *value *= factor;
                        }
                    }
                }
                let mut gradient = product(&scaled, Op::Plain, &point.projected, Op::Transposed);
                if ridge_weights.iter().any(|&w| w != 0.0) {
                    let gram = product(&point.b, Op::Plain, &point.b, Op::Transposed);
                    for ((value, g), d) in
                        gradient.iter_mut().zip(gram.iter()).zip((0..dim).cycle())
                    {
                        *value += ridge_weights[d] * g;
                    }
                }
                gradient
            }
            Moments::Covariances(_) => {
                // (sum_i diag(w_i / diag_i) B S_i) B^T.
                let mut sum = DMatrix::zeros(dim, dim);
                for (i, &weight) in weights.iter().enumerate() {
                    let block = point.projected.columns(i * dim, dim);
                    for (e, column) in block.column_iter().enumerate() {
                        for (d, value) in column.iter().enumerate() {
                            sum[(d, e)] += weight / point.diagonals[(d, i)] * value;
                        }
                    }
                }
                product(&sum, Op::Plain, &point.b, Op::Transposed)
            }
        };
        for d in 0..dim {
            gradient[(d, d)] -= 1.0;
        }
        gradient
    }
}

/// B with what the step needs of it.
struct Point {
    b: DMatrix<f64>,
    /// B times [`Moments::matrix`].
    projected: DMatrix<f64>,
    /// `diag_i`, one column per component.
    diagonals: DMatrix<f64>,
    /// L(B).
    loss: f64,
}

impl Point {
    /// `None` when B is singular or a diagonal is not positive and finite.
    fn at(
        b: DMatrix<f64>,
        moments: &Moments,
        scatters: &[Scatter],
        weights: &[f64],
    ) -> Option<Point> {
        let lu = b.clone().lu();
        let log_abs_det: f64 = lu.u().diagonal().iter().map(|u| u.abs().ln()).sum();
        if !log_abs_det.is_finite() {
            return None;
        }
        let projected = product(&b, Op::Plain, moments.matrix(), Op::Plain);
        let diagonals = moments.diagonals(&b, &projected, scatters);
        if !diagonals.iter().all(|v| *v > 0.0 && v.is_finite()) {
            return None;
        }
        let log_diagonals: f64 = diagonals
            .column_iter()
            .zip(weights)
            .map(|(column, w)| w * column.iter().map(|v| v.ln()).sum::<f64>())
            .sum();
        let loss = 0.5 * log_diagonals - log_abs_det;
        loss.is_finite().then_some(Point {
            b,
            projected,
            diagonals,
            loss,
        })
    }
}

/// E of the module's 2 x 2 systems, from the gradient and the diagonals.
fn direction(gradient: &DMatrix<f64>, diagonals: &DMatrix<f64>, weights: &[f64]) -> DMatrix<f64> {
    let dim = gradient.nrows();
    // Gamma = A C^T with A[d, i] = w_i / diag_i[d] and C[e, i] = diag_i[e].
    let inverse_weighted =
        DMatrix::from_fn(dim, weights.len(), |d, i| weights[i] / diagonals[(d, i)]);
    let gamma = product(&inverse_weighted, Op::Plain, diagonals, Op::Transposed);
    let mut direction = DMatrix::zeros(dim, dim);
    for d in 0..dim {
        for e in d + 1..dim {
            let (mut a, mut b) = (gamma[(d, e)], gamma[(e, d)]);
            if a * b - 1.0 < MIN_DETERMINANT {
                // The shift s with (a + s)(b + s) - 1 = MIN_DETERMINANT.
                let s = (-(a + b) + ((a - b).powi(2) + 4.0 * (1.0 + MIN_DETERMINANT)).sqrt()) / 2.0;
                a += s;
                b += s;
            }
            let determinant = a * b - 1.0;
            let (g_de, g_ed) = (gradient[(d, e)], gradient[(e, d)]);
            direction[(d, e)] = (g_ed - b * g_de) / determinant;
            direction[(e, d)] = (g_de - a * g_ed) / determinant;
        }
    }
    direction
}

/// The first of `(I + t E) B`, t = 1, 1/2, 1/4, ..., that lowers L enough.
fn line_search(
    current: &Point,
    direction: &DMatrix<f64>,
    slope: f64,
    moments: &Moments,
    scatters: &[Scatter],
    weights: &[f64],
) -> Option<Point> {
    let change = product(direction, Op::Plain, &current.b, Op::Plain);
    let mut t = 1.0;
    for _ in 0..HALVINGS {
        let candidate = &current.b + &change * t;
        if let Some(point) = Point::at(candidate, moments, scatters, weights)
            && point.loss <= current.loss + SUFFICIENT_DECREASE * t * slope
        {
            return Some(point);
        }
        t *= 0.5;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gaussian::tests::random_spd;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn loss(fitted: &SemiTied, scatters: &[Scatter]) -> f64 {
        let total: f64 = scatters.iter().map(|s| s.weight).sum();
        let log_diagonals: f64 = fitted
            .diagonals
            .iter()
            .zip(scatters)
            .map(|(diagonal, s)| s.weight / total * diagonal.iter().map(|v| v.ln()).sum::<f64>())
            .sum();
        0.5 * log_diagonals - fitted.b.clone().lu().determinant().abs().ln()
    }

    fn random_scatters(dim: usize, points: &[usize], rng: &mut ChaCha8Rng) -> Vec<Scatter> {
        points
            .iter()
            .enumerate()
            .map(|(i, &m)| {
                let y = DMatrix::from_fn(dim, m, |_, _| rng.random_range(-1.0..1.0));
                let weight = 2.0 + i as f64;
                let ridge = 0.05;
                let covariance = &y * y.transpose() / weight + DMatrix::identity(dim, dim) * ridge;
                Scatter {
                    covariance,
                    points: Some(y),
                    weight,
                    ridge,
                }
            })
            .collect()
    }

    fn without_points(scatters: &[Scatter]) -> Vec<Scatter> {
        scatters
            .iter()
            .map(|s| Scatter::from_covariance(s.covariance.clone(), s.weight))
            .collect()
    }

    const TIGHT: Stop = Stop {
        tol: 0.0,
        max_steps: 200,
    };

    #[test]
    fn reaches_the_optimum_the_row_sweeps_converge_to() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let s: Vec<Scatter> = (0..4)
            .map(|i| Scatter::from_covariance(random_spd(6, &mut rng), 5.0 + i as f64))
            .collect();
        let start = DMatrix::identity(6, 6) * 0.1;
        let newton = maximise(start.clone(), &s, TIGHT).unwrap();
        let rows = super::super::update(start, &s, 3000).unwrap();
        assert!((loss(&newton, &s) - loss(&rows, &s)).abs() < 1e-10);
        // The covariances H diag_i H^T do not depend on the scale or order of B's rows.
        for i in 0..s.len() {
            let (a, b) = (newton.covariance(i), rows.covariance(i));
            assert!((&a - &b).amax() < 1e-6 * b.amax(), "{}", (&a - &b).amax());
        }
        // At the optimum the relative gradient vanishes (to the rounding of L near it).
        let moments = Moments::new(&s);
        let weights: Vec<f64> = s.iter().map(|x| x.weight / 26.0).collect();
        let point = Point::at(newton.b.clone(), &moments, &s, &weights).unwrap();
        let g = moments.gradient(&point, &s, &weights).amax();
        assert!(g < 1e-7, "{g}");
    }

    #[test]
    fn every_step_lowers_the_loss_and_the_factors_are_consistent() {
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let s = random_scatters(7, &[3, 2, 4, 2], &mut rng);
        let mut b = DMatrix::identity(7, 7) * 0.1;
        let mut previous = f64::INFINITY;
        for _ in 0..10 {
            let fitted = maximise(
                b,
                &s,
                Stop {
                    tol: 0.0,
                    max_steps: 1,
                },
            )
            .unwrap();
            let value = loss(&fitted, &s);
            assert!(value < previous, "{value} >= {previous}");
            previous = value;
            assert!((&fitted.h * &fitted.b - DMatrix::identity(7, 7)).amax() < 1e-9);
            let log_det = fitted.b.clone().lu().determinant().abs().ln();
            assert!((fitted.log_abs_det_b - log_det).abs() < 1e-9);
            let diagonals = super::super::diagonals(&fitted.b, &s);
            for (a, b) in fitted.diagonals.iter().zip(&diagonals) {
                assert!((a - b).amax() < 1e-12 * b.amax());
            }
            b = fitted.b;
        }
    }

    #[test]
    fn datapoints_and_covariances_give_the_same_steps() {
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let s = random_scatters(8, &[3, 2, 4], &mut rng);
        assert!(matches!(Moments::new(&s), Moments::Points(..)));
        let plain = without_points(&s);
        assert!(matches!(Moments::new(&plain), Moments::Covariances(_)));
        let stop = Stop {
            tol: 0.0,
            max_steps: 5,
        };
        let start = DMatrix::identity(8, 8) * 0.1;
        let a = maximise(start.clone(), &s, stop).unwrap();
        let b = maximise(start, &plain, stop).unwrap();
        assert!((&a.b - &b.b).amax() < 1e-9 * b.b.amax());
    }

    #[test]
    fn a_singular_start_is_refused() {
        let mut rng = ChaCha8Rng::seed_from_u64(24);
        let s = random_scatters(3, &[2, 2], &mut rng);
        assert_eq!(maximise(DMatrix::zeros(3, 3), &s, TIGHT), Err(Singular));
    }

    #[test]
    fn one_component_is_fitted_exactly() {
        let mut rng = ChaCha8Rng::seed_from_u64(25);
        let s = vec![Scatter::from_covariance(random_spd(5, &mut rng), 30.0)];
        let fitted = maximise(DMatrix::identity(5, 5), &s, TIGHT).unwrap();
        let sigma = fitted.covariance(0);
        assert!((&sigma - &s[0].covariance).amax() < 1e-9 * s[0].covariance.amax());
    }
}
