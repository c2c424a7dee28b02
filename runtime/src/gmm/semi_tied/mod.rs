//! The semi-tied covariance update of Sec. II-B: covariances `H diag_i H^T` that share one
//! basis `H = B^-1` per frame, fitted row by row (Eqs. 5-9, after Gales 1999).
//!
//! One sweep computes every component's diagonal factor from the current B (Eq. 9), then
//! updates each row `b_d` in closed form (Eq. 5) from the cofactor row `c_d` (Eq. 6) and
//! `G_d = sum_i n_i / diag_i[d] S_i` (Eq. 7). Every step maximises the EM auxiliary function
//! in its own variables, so the likelihood cannot decrease.
//!
//! The cofactor row of `B` is `|B|` times row d of `B^-T`, that is, `|B|` times column d of
//! `B^-1`. Eq. 5 is invariant to a positive scale of `c_d`, and `|B|` stays positive (it
//! starts at `b0^D` and each row update makes it `s c_d G_d^-1 c_d^T > 0`), so column d of
//! `B^-1` serves as `c_d`. `B^-1` is computed once per sweep and then kept current with a
//! Sherman-Morrison rank-one update after each row: O(D^2) per row instead of a fresh
//! O(D^3) inverse. EM may also start an iteration's first sweep from the inverse the last
//! iteration ended with ([`update_carried`]), refreshing it now and then.

use std::cell::OnceCell;

pub mod newton;

use nalgebra::{DMatrix, DVector};

/// A frame's shared basis and the components' diagonal factors.
#[derive(Clone, Debug, PartialEq)]
pub struct SemiTied {
    /// `B = H^-1`, one row per latent direction.
    pub b: DMatrix<f64>,
    /// `H = B^-1`: the shared synergistic directions (columns).
    pub h: DMatrix<f64>,
    /// `diag(B S_i B^T)` of every component (Eq. 9).
    pub diagonals: Vec<DVector<f64>>,
    /// `ln |det B|`, kept through the row updates by the matrix determinant lemma.
    pub log_abs_det_b: f64,
}

impl SemiTied {
    /// `H diag_i H^T` of Eq. 3: component i's covariance when fully tied.
    pub fn covariance(&self, component: usize) -> DMatrix<f64> {
        let scaled = &self.h * DMatrix::from_diagonal(&self.diagonals[component]);
        crate::gaussian::symmetrize(scaled * self.h.transpose())
    }
}

/// B became singular, or a `G_d` was not positive definite.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Singular;

/// One component's share of the update: its regularised sample covariance
/// `S_i = Y_i Y_i^T / n_i + ridge I` and weight `n_i`, and, when at hand, the weighted,
/// centred datapoints `Y_i` (D x m_i) that it came from. With few datapoints per component
/// (the whole-body model has about 7 per component in 94 dimensions) Eq. 9 is far cheaper
/// from `Y_i` than from `S_i`.
#[derive(Clone, Debug)]
pub struct Scatter {
    pub covariance: DMatrix<f64>,
    pub points: Option<DMatrix<f64>>,
    pub weight: f64,
    pub ridge: f64,
}

impl Scatter {
    /// A scatter known only by its covariance.
    pub fn from_covariance(covariance: DMatrix<f64>, weight: f64) -> Scatter {
        Scatter {
            covariance,
            points: None,
            weight,
            ridge: 0.0,
        }
    }
}

/// Runs `sweeps` sweeps of the row-by-row update on `b`.
pub fn update(b: DMatrix<f64>, scatters: &[Scatter], sweeps: usize) -> Result<SemiTied, Singular> {
    fit(b, None, scatters, sweeps)
}

/// [`update`] from the basis of the last EM iteration, starting its first sweep from the
/// inverse and determinant that the rank-one updates kept current instead of a fresh LU
/// factorisation. Rounding then accumulates over the iterations, so the caller refreshes
/// from time to time with [`update`].
pub fn update_carried(
    previous: &SemiTied,
    scatters: &[Scatter],
    sweeps: usize,
) -> Result<SemiTied, Singular> {
    let carried = (previous.h.clone(), previous.log_abs_det_b);
    fit(previous.b.clone(), Some(carried), scatters, sweeps)
}

fn fit(
    mut b: DMatrix<f64>,
    mut carried: Option<(DMatrix<f64>, f64)>,
    scatters: &[Scatter],
    sweeps: usize,
) -> Result<SemiTied, Singular> {
    let dim = b.nrows();
    let total: f64 = scatters.iter().map(|scatter| scatter.weight).sum();
    let packed = packed_covariances(scatters);
    // Eq. 9 needs the covariances side by side only when the datapoints are too many.
    let stacked = OnceCell::new();
    let diagonals_of = |b: &DMatrix<f64>| {
        diagonals_from_points(b, scatters).unwrap_or_else(|| {
            diagonals_from_covariances(b, stacked.get_or_init(|| stacked_covariances(scatters)))
        })
    };
    let mut b_inverse = DMatrix::zeros(dim, dim);
    let mut log_abs_det_b = 0.0;
    let mut row = vec![0.0; dim];
    for _ in 0..sweeps {
        // Only the first sweep may start from a carried inverse: a fresh one at the start
        // of every other sweep keeps rounding from accumulating.
        (b_inverse, log_abs_det_b) = match carried.take() {
            Some(carried) => carried,
            None => inverse(&b)?,
        };
        let diagonals = diagonals_of(&b);
        // Column d holds G_d of Eq. 7, packed: sum_i n_i / diag_i[d] S_i for every d at once.
        let weights = DMatrix::from_fn(dim, scatters.len(), |d, i| {
            scatters[i].weight / diagonals[i][d]
        });
        // The G_d depend on B only through the diagonals of the sweep's start, so they are
        // all factorised before the rows change.
        let mut g = GMatrices::new(&packed, &weights)?;
        for d in 0..dim {
            row.copy_from_slice(b_inverse.column(d).as_slice());
            g.solve(d, &mut row)?;
            // c_d G_d^-1 c_d^T, with c_d the column of B^-1 that `row` was solved from.
            let quadratic = crate::kernels::dot(&row, b_inverse.column(d).as_slice());
            if !(quadratic > 0.0 && quadratic.is_finite()) {
                return Err(Singular);
            }
            let scale = (total / quadratic).sqrt();
            row.iter_mut().for_each(|v| *v *= scale);
            log_abs_det_b += replace_row(&mut b, &mut b_inverse, d, &row)?;
        }
    }
    let diagonals = diagonals_of(&b);
    Ok(SemiTied {
        b,
        h: b_inverse,
        diagonals,
        log_abs_det_b,
    })
}

/// `B^-1` and `ln |det B|` by LU factorisation.
fn inverse(b: &DMatrix<f64>) -> Result<(DMatrix<f64>, f64), Singular> {
    let lu = b.clone().lu();
    let log_abs_det = lu.u().diagonal().iter().map(|u| u.abs().ln()).sum();
    Ok((lu.try_inverse().ok_or(Singular)?, log_abs_det))
}

/// Up to this dimension the `G_d` are factorised together, interleaved (see
/// [`crate::dense::CholeskyBatch`]); above it, each through faer when its row comes, while
/// it is in the cache: all D factors of the whole-body model would take 6.6 MB.
const SMALL_DIM: usize = 32;

/// Every `G_d` of a sweep (Eq. 7): factorised together, or packed and factorised one by
/// one.
enum GMatrices {
    Batch(crate::dense::CholeskyBatch),
    Each(DMatrix<f64>, crate::dense::Factoriser),
}

impl GMatrices {
    /// From the packed covariances (`D (D + 1) / 2 x K`) and the weights `n_i / diag_i[d]`
    /// (D x K): `G_d = sum_i weights[d, i] S_i`.
    fn new(packed: &DMatrix<f64>, weights: &DMatrix<f64>) -> Result<GMatrices, Singular> {
        use crate::dense::Op;
        let dim = weights.nrows();
        if dim <= SMALL_DIM {
            // D x D(D+1)/2: entry e of every G_d together, as the batch wants them.
            let by_entry = crate::dense::product(weights, Op::Plain, packed, Op::Transposed);
            let batch =
                crate::dense::CholeskyBatch::new(by_entry.data.into(), dim, dim).ok_or(Singular)?;
            return Ok(GMatrices::Batch(batch));
        }
        Ok(GMatrices::Each(
            crate::dense::product(packed, Op::Plain, weights, Op::Transposed),
            crate::dense::Factoriser::new(dim),
        ))
    }

    /// `G_d x = rhs`, into `rhs`.
    fn solve(&mut self, d: usize, rhs: &mut [f64]) -> Result<(), Singular> {
        match self {
            GMatrices::Batch(batch) => batch.solve(d, rhs),
            GMatrices::Each(packed, factoriser) => {
                if !factoriser.factorise_packed(packed.column(d).as_slice()) {
                    return Err(Singular);
                }
                factoriser.solve(rhs);
            }
        }
        Ok(())
    }
}

/// The upper triangles of the components' covariances, one column each
/// (`D (D + 1) / 2 x K`), so that every `G_d` comes from one matrix product.
/// Up to [`SMALL_DIM`] the upper triangle column by column, as [`crate::dense::CholeskyBatch`]
/// wants it; above, the lower triangle column by column, as [`crate::dense::Factoriser`] does.
fn packed_covariances(scatters: &[Scatter]) -> DMatrix<f64> {
    let dim = scatters[0].covariance.nrows();
    let entries = dim * (dim + 1) / 2;
    let mut packed = DMatrix::zeros(entries, scatters.len());
    let columns = packed.as_mut_slice().chunks_exact_mut(entries);
    for (scatter, out) in scatters.iter().zip(columns) {
        let mut out = out.iter_mut();
        let covariance = &scatter.covariance;
        for c in 0..dim {
            let column = &covariance.as_slice()[c * dim..(c + 1) * dim];
            let part = if dim <= SMALL_DIM {
                &column[..=c]
            } else {
                &column[c..]
            };
            // The part first: `zip` stops on it without taking one more from `out`.
            for (&entry, value) in part.iter().zip(out.by_ref()) {
                *value = entry;
            }
        }
    }
    packed
}

/// The components' covariances side by side, `[S_1 ... S_K]` (D x D K).
fn stacked_covariances(scatters: &[Scatter]) -> DMatrix<f64> {
    let dim = scatters[0].covariance.nrows();
    let mut stacked = DMatrix::zeros(dim, dim * scatters.len());
    for (i, scatter) in scatters.iter().enumerate() {
        stacked
            .columns_mut(i * dim, dim)
            .copy_from(&scatter.covariance);
    }
    stacked
}

/// `diag(B S_i B^T)` for every component (Eq. 9): `b_d S_i b_d^T` for each row d.
pub fn diagonals(b: &DMatrix<f64>, scatters: &[Scatter]) -> Vec<DVector<f64>> {
    diagonals_from_points(b, scatters)
        .unwrap_or_else(|| diagonals_from_covariances(b, &stacked_covariances(scatters)))
}

/// [`diagonals`] from the datapoints, `|(B Y_i)_d|^2 / n_i + ridge |b_d|^2`, when every
/// component has them and they are fewer than the covariances' columns; else `None`.
fn diagonals_from_points(b: &DMatrix<f64>, scatters: &[Scatter]) -> Option<Vec<DVector<f64>>> {
    let dim = b.nrows();
    let points: Vec<&DMatrix<f64>> = scatters
        .iter()
        .map(|scatter| scatter.points.as_ref())
        .collect::<Option<_>>()?;
    let rows: usize = points.iter().map(|y| y.ncols()).sum();
    if rows >= scatters.len() * dim {
        return None;
    }
    let row_norms: Vec<f64> = (0..dim).map(|d| b.row(d).norm_squared()).collect();
    let diagonals = scatters
        .iter()
        .zip(points)
        .map(|(scatter, y)| {
            let projected =
                crate::dense::product(b, crate::dense::Op::Plain, y, crate::dense::Op::Plain);
            DVector::from_fn(dim, |d, _| {
                projected.row(d).norm_squared() / scatter.weight + scatter.ridge * row_norms[d]
            })
        })
        .collect();
    Some(diagonals)
}

/// [`diagonals`] from one product `B [S_1 ... S_K]` of the covariances side by side.
fn diagonals_from_covariances(b: &DMatrix<f64>, stacked: &DMatrix<f64>) -> Vec<DVector<f64>> {
    let dim = b.nrows();
    let components = stacked.ncols() / dim.max(1);
    // `(B S_i)[d, e] B[d, e]` summed over e, column by column so that the sums run across
    // the rows d together instead of one long chain per row.
    let bs = crate::dense::product(b, crate::dense::Op::Plain, stacked, crate::dense::Op::Plain);
    // Both are column-major: column e of B, and of component i's block of B S, as slices.
    let b_columns: Vec<&[f64]> = b.as_slice().chunks_exact(dim).collect();
    let bs_columns: Vec<&[f64]> = bs.as_slice().chunks_exact(dim).collect();
    (0..components)
        .map(|i| {
            let mut diagonal = vec![0.0; dim];
            for (e, b_column) in b_columns.iter().enumerate() {
                let bs_column = bs_columns[i * dim + e];
                for ((value, x), y) in diagonal.iter_mut().zip(bs_column).zip(*b_column) {
                    *value += x * y;
                }
            }
            DVector::from_vec(diagonal)
        })
        .collect()
}

/// Sets row d of B to `row` and updates `B^-1` to match (Sherman-Morrison):
/// `B' = B + e_d delta^T`, `B'^-1 = B^-1 - (B^-1 e_d)(delta^T B^-1) / (1 + delta^T B^-1 e_d)`.
/// Returns `ln |1 + delta^T B^-1 e_d|`, the change of `ln |det B|` (matrix determinant lemma).
fn replace_row(
    b: &mut DMatrix<f64>,
    b_inverse: &mut DMatrix<f64>,
    d: usize,
    row: &[f64],
) -> Result<f64, Singular> {
    let dim = b.nrows();
    let delta: Vec<f64> = (0..dim).map(|e| row[e] - b[(d, e)]).collect();
    let u: Vec<f64> = b_inverse.column(d).as_slice().to_vec();
    // v = delta^T B^-1, column by column of B^-1 (as slices: nalgebra's strided column
    // iterators cost more than the products here).
    let v: Vec<f64> = b_inverse
        .as_slice()
        .chunks_exact(dim)
        .map(|column| crate::kernels::dot(column, &delta))
        .collect();
    let denominator = 1.0 + crate::kernels::dot(&delta, &u);
    if denominator.is_nan() || denominator.abs() <= f64::EPSILON {
        return Err(Singular);
    }
    for (column, &v_c) in b_inverse.as_mut_slice().chunks_exact_mut(dim).zip(&v) {
        let scale = v_c / denominator;
        for (value, &u_r) in column.iter_mut().zip(&u) {
            *value -= u_r * scale;
        }
    }
    for (e, value) in row.iter().enumerate() {
        b[(d, e)] = *value;
    }
    Ok(denominator.abs().ln())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gaussian::tests::random_spd;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The auxiliary function the update maximises, up to constants:
    /// `sum_i n_i (ln |B|^2 - ln |diag_i| - tr(diag_i^-1 B S_i B^T))`.
    fn scatters(s: &[DMatrix<f64>], n: &[f64]) -> Vec<Scatter> {
        s.iter()
            .zip(n)
            .map(|(s, n)| Scatter::from_covariance(s.clone(), *n))
            .collect()
    }

    fn auxiliary(
        b: &DMatrix<f64>,
        diagonals: &[DVector<f64>],
        s: &[DMatrix<f64>],
        n: &[f64],
    ) -> f64 {
        let log_det_b = b.clone().lu().determinant().abs().ln();
        s.iter()
            .zip(n)
            .zip(diagonals)
            .map(|((s_i, n_i), diagonal)| {
                let bsb = b * s_i * b.transpose();
                let trace: f64 = (0..b.nrows()).map(|d| bsb[(d, d)] / diagonal[d]).sum();
                n_i * (2.0 * log_det_b - diagonal.iter().map(|v| v.ln()).sum::<f64>() - trace)
            })
            .sum()
    }

    #[test]
    fn each_sweep_increases_the_auxiliary_function_and_the_inverse_stays_exact() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let s: Vec<DMatrix<f64>> = (0..4).map(|_| random_spd(6, &mut rng)).collect();
        let n = [10.0, 20.0, 5.0, 40.0];
        let mut b = DMatrix::identity(6, 6) * 0.1;
        let mut previous = auxiliary(&b, &diagonals(&b, &scatters(&s, &n)), &s, &n);
        for _ in 0..20 {
            let fitted = update(b.clone(), &scatters(&s, &n), 1).unwrap();
            let value = auxiliary(&fitted.b, &fitted.diagonals, &s, &n);
            assert!(
                value >= previous - 1e-9 * previous.abs(),
                "{value} < {previous}"
            );
            previous = value;
            // The rank-one updates kept B^-1 and ln |det B| exact.
            assert!((&fitted.h * &fitted.b - DMatrix::identity(6, 6)).norm() < 1e-9);
            let log_det = fitted.b.clone().lu().determinant().abs().ln();
            assert!((fitted.log_abs_det_b - log_det).abs() < 1e-9);
            b = fitted.b;
        }
    }

    #[test]
    fn a_carried_inverse_stays_exact_and_fits_what_a_fresh_one_does() {
        // Seven updates in a row from the carried inverse, as between two refreshes in
        // training, against the same updates each from a fresh LU inverse.
        let mut rng = ChaCha8Rng::seed_from_u64(14);
        let s: Vec<DMatrix<f64>> = (0..5).map(|_| random_spd(8, &mut rng)).collect();
        let n = [10.0, 20.0, 5.0, 40.0, 7.0];
        let mut carried = update(DMatrix::identity(8, 8) * 0.1, &scatters(&s, &n), 1).unwrap();
        let mut fresh = carried.clone();
        for _ in 0..7 {
            carried = update_carried(&carried, &scatters(&s, &n), 1).unwrap();
            fresh = update(fresh.b, &scatters(&s, &n), 1).unwrap();
        }
        assert!((&carried.h * &carried.b - DMatrix::identity(8, 8)).amax() < 1e-10);
        let log_det = carried.b.clone().lu().determinant().abs().ln();
        assert!((carried.log_abs_det_b - log_det).abs() < 1e-10);
        assert!((&carried.b - &fresh.b).amax() < 1e-9 * fresh.b.amax());
        for (a, b) in carried.diagonals.iter().zip(&fresh.diagonals) {
            assert!((a - b).amax() < 1e-9 * b.amax());
        }
    }

    #[test]
    fn the_tied_covariances_are_diagonal_in_the_basis() {
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        let s: Vec<DMatrix<f64>> = (0..3).map(|_| random_spd(5, &mut rng)).collect();
        let fitted = update(
            DMatrix::identity(5, 5) * 0.1,
            &scatters(&s, &[1.0, 2.0, 3.0]),
            10,
        )
        .unwrap();
        for i in 0..3 {
            let sigma = fitted.covariance(i);
            let rotated = &fitted.b * sigma * fitted.b.transpose();
            let scale = rotated.diagonal().amax();
            for r in 0..5 {
                for c in 0..5 {
                    let expected = if r == c { fitted.diagonals[i][r] } else { 0.0 };
                    assert!((rotated[(r, c)] - expected).abs() <= 1e-9 * scale);
                }
            }
        }
    }

    #[test]
    fn diagonals_from_datapoints_equal_those_from_covariances() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let b = random_spd(6, &mut rng);
        let scatters: Vec<Scatter> = (0..3)
            .map(|i| {
                let y = DMatrix::from_fn(6, 2 + i, |_, _| rng.random_range(-1.0..1.0));
                let weight = 3.0 + i as f64;
                let ridge = 0.01 * (i + 1) as f64;
                let covariance = &y * y.transpose() / weight + DMatrix::identity(6, 6) * ridge;
                Scatter {
                    covariance,
                    points: Some(y),
                    weight,
                    ridge,
                }
            })
            .collect();
        let from_points = diagonals(&b, &scatters);
        let plain: Vec<Scatter> = scatters
            .iter()
            .map(|s| Scatter::from_covariance(s.covariance.clone(), s.weight))
            .collect();
        let from_covariances = diagonals(&b, &plain);
        for (a, c) in from_points.iter().zip(&from_covariances) {
            assert!((a - c).amax() < 1e-12 * c.amax());
        }
    }

    #[test]
    fn large_dimensions_take_the_faer_path_and_agree() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        let s: Vec<DMatrix<f64>> = (0..3).map(|_| random_spd(40, &mut rng)).collect();
        let n = [5.0, 7.0, 9.0];
        let fitted = update(DMatrix::identity(40, 40) * 0.1, &scatters(&s, &n), 2).unwrap();
        assert!((&fitted.h * &fitted.b - DMatrix::identity(40, 40)).amax() < 1e-8);
        let start = auxiliary(
            &(DMatrix::identity(40, 40) * 0.1),
            &diagonals(&(DMatrix::identity(40, 40) * 0.1), &scatters(&s, &n)),
            &s,
            &n,
        );
        assert!(auxiliary(&fitted.b, &fitted.diagonals, &s, &n) > start);
    }

    #[test]
    fn one_component_is_fitted_exactly() {
        // Any single covariance is semi-tied: with one component, H diag H^T converges to S.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let s = vec![random_spd(4, &mut rng)];
        let fitted = update(DMatrix::identity(4, 4) * 0.1, &scatters(&s, &[50.0]), 500).unwrap();
        assert!((fitted.covariance(0) - &s[0]).norm() < 1e-8 * s[0].norm());
    }
}
