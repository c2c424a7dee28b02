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
//! O(D^3) inverse.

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

/// Runs `sweeps` sweeps of the row-by-row update on `b`, for sample covariances `s` (already
/// regularised) with weights `n` (the components' total responsibilities).
pub fn update(mut b: DMatrix<f64>, s: &[DMatrix<f64>], n: &[f64], sweeps: usize) -> Result<SemiTied, Singular> {
    let dim = b.nrows();
    let total: f64 = n.iter().sum();
    let mut b_inverse = DMatrix::zeros(dim, dim);
    let mut log_abs_det_b = 0.0;
    let mut g = vec![0.0; dim * dim];
    let mut row = vec![0.0; dim];
    for _ in 0..sweeps {
        // A fresh inverse at the start of each sweep keeps rounding from accumulating.
        let lu = b.clone().lu();
        log_abs_det_b = lu.u().diagonal().iter().map(|u| u.abs().ln()).sum();
        b_inverse = lu.try_inverse().ok_or(Singular)?;
        let diagonals = diagonals(&b, s);
        for d in 0..dim {
            weighted_sum(&mut g, s, n, &diagonals, d);
            row.copy_from_slice(b_inverse.column(d).as_slice());
            if !crate::dense::cholesky_solve(&mut g, dim, &mut row) {
                return Err(Singular);
            }
            // c_d G_d^-1 c_d^T, with c_d the column of B^-1 that `row` was solved from.
            let quadratic: f64 = row.iter().zip(b_inverse.column(d).iter()).map(|(a, c)| a * c).sum();
            if !(quadratic > 0.0 && quadratic.is_finite()) {
                return Err(Singular);
            }
            let scale = (total / quadratic).sqrt();
            row.iter_mut().for_each(|v| *v *= scale);
            log_abs_det_b += replace_row(&mut b, &mut b_inverse, d, &row)?;
        }
    }
    let diagonals = diagonals(&b, s);
    Ok(SemiTied { b, h: b_inverse, diagonals, log_abs_det_b })
}

/// `diag(B S_i B^T)` for every component (Eq. 9): `b_d S_i b_d^T` for each row d.
pub fn diagonals(b: &DMatrix<f64>, s: &[DMatrix<f64>]) -> Vec<DVector<f64>> {
    let dim = b.nrows();
    let rows: Vec<Vec<f64>> = (0..dim).map(|d| b.row(d).iter().copied().collect()).collect();
    let mut product = vec![0.0; dim];
    s.iter()
        .map(|s_i| {
            let columns = s_i.as_slice();
            DVector::from_iterator(
                dim,
                rows.iter().map(|b_d| {
                    product.iter_mut().for_each(|p| *p = 0.0);
                    for (column, &weight) in columns.chunks_exact(dim).zip(b_d) {
                        for (p, value) in product.iter_mut().zip(column) {
                            *p += weight * value;
                        }
                    }
                    product.iter().zip(b_d).map(|(p, b)| p * b).sum::<f64>()
                }),
            )
        })
        .collect()
}

/// `G_d = sum_i n_i / diag_i[d] S_i` (Eq. 7), into `g`.
fn weighted_sum(g: &mut [f64], s: &[DMatrix<f64>], n: &[f64], diagonals: &[DVector<f64>], d: usize) {
    g.iter_mut().for_each(|v| *v = 0.0);
    for ((s_i, &n_i), diagonal) in s.iter().zip(n).zip(diagonals) {
        let weight = n_i / diagonal[d];
        for (g, s) in g.iter_mut().zip(s_i.as_slice()) {
            *g += weight * s;
        }
    }
}

/// Sets row d of B to `row` and updates `B^-1` to match (Sherman-Morrison):
/// `B' = B + e_d delta^T`, `B'^-1 = B^-1 - (B^-1 e_d)(delta^T B^-1) / (1 + delta^T B^-1 e_d)`.
/// Returns `ln |1 + delta^T B^-1 e_d|`, the change of `ln |det B|` (matrix determinant lemma).
fn replace_row(b: &mut DMatrix<f64>, b_inverse: &mut DMatrix<f64>, d: usize, row: &[f64]) -> Result<f64, Singular> {
    let dim = b.nrows();
    let delta = DVector::from_iterator(dim, (0..dim).map(|e| row[e] - b[(d, e)]));
    let u: DVector<f64> = b_inverse.column(d).into_owned();
    let v = b_inverse.tr_mul(&delta);
    let denominator = 1.0 + delta.dot(&u);
    if !(denominator.abs() > f64::EPSILON) {
        return Err(Singular);
    }
    b_inverse.ger(-1.0 / denominator, &u, &v, 1.0);
    for (e, value) in row.iter().enumerate() {
        b[(d, e)] = *value;
    }
    Ok(denominator.abs().ln())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gaussian::tests::random_spd;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The auxiliary function the update maximises, up to constants:
    /// `sum_i n_i (ln |B|^2 - ln |diag_i| - tr(diag_i^-1 B S_i B^T))`.
    fn auxiliary(b: &DMatrix<f64>, diagonals: &[DVector<f64>], s: &[DMatrix<f64>], n: &[f64]) -> f64 {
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
        let mut previous = auxiliary(&b, &diagonals(&b, &s), &s, &n);
        for _ in 0..20 {
            let fitted = update(b.clone(), &s, &n, 1).unwrap();
            let value = auxiliary(&fitted.b, &fitted.diagonals, &s, &n);
            assert!(value >= previous - 1e-9 * previous.abs(), "{value} < {previous}");
            previous = value;
            // The rank-one updates kept B^-1 and ln |det B| exact.
            assert!((&fitted.h * &fitted.b - DMatrix::identity(6, 6)).norm() < 1e-9);
            let log_det = fitted.b.clone().lu().determinant().abs().ln();
            assert!((fitted.log_abs_det_b - log_det).abs() < 1e-9);
            b = fitted.b;
        }
    }

    #[test]
    fn the_tied_covariances_are_diagonal_in_the_basis() {
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        let s: Vec<DMatrix<f64>> = (0..3).map(|_| random_spd(5, &mut rng)).collect();
        let fitted = update(DMatrix::identity(5, 5) * 0.1, &s, &[1.0, 2.0, 3.0], 10).unwrap();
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
    fn one_component_is_fitted_exactly() {
        // Any single covariance is semi-tied: with one component, H diag H^T converges to S.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let s = vec![random_spd(4, &mut rng)];
        let fitted = update(DMatrix::identity(4, 4) * 0.1, &s, &[50.0], 500).unwrap();
        assert!((fitted.covariance(0) - &s[0]).norm() < 1e-8 * s[0].norm());
    }
}
