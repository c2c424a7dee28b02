//! Dense linear algebra for the hot loops of EM.
//!
//! The models hold nalgebra matrices. Products, Cholesky factorisations and triangular
//! inverses of the larger ones go through faer on the same column-major storage (no copies),
//! which blocks them for the cache and runs them several times faster than nalgebra's
//! generic loops; both libraries are column-major, so a matrix is a view in either. Small
//! solves that run once per row of B are written out here on slices, where allocating a
//! matrix would cost more than the arithmetic.

use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::{Accum, MatMut, MatRef, Par};
use nalgebra::DMatrix;

fn view(matrix: &DMatrix<f64>) -> MatRef<'_, f64> {
    MatRef::from_column_major_slice(matrix.as_slice(), matrix.nrows(), matrix.ncols())
}

fn view_mut(matrix: &mut DMatrix<f64>) -> MatMut<'_, f64> {
    let (rows, cols) = matrix.shape();
    MatMut::from_column_major_slice_mut(matrix.as_mut_slice(), rows, cols)
}

/// Whether a factor of a matrix is transposed in a product.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    Plain,
    Transposed,
}

/// `out = alpha op(a) op(b) + beta out` (with `beta` 0 or 1).
pub fn gemm(
    out: &mut DMatrix<f64>,
    alpha: f64,
    a: &DMatrix<f64>,
    a_op: Op,
    b: &DMatrix<f64>,
    b_op: Op,
    accumulate: bool,
) {
    let a = match a_op {
        Op::Plain => view(a),
        Op::Transposed => view(a).transpose(),
    };
    let b = match b_op {
        Op::Plain => view(b),
        Op::Transposed => view(b).transpose(),
    };
    let accum = if accumulate {
        Accum::Add
    } else {
        Accum::Replace
    };
    faer::linalg::matmul::matmul(view_mut(out), accum, a, b, alpha, Par::Seq);
}

/// `op(a) op(b)` as a new matrix.
pub fn product(a: &DMatrix<f64>, a_op: Op, b: &DMatrix<f64>, b_op: Op) -> DMatrix<f64> {
    let rows = if a_op == Op::Plain {
        a.nrows()
    } else {
        a.ncols()
    };
    let cols = if b_op == Op::Plain {
        b.ncols()
    } else {
        b.nrows()
    };
    let mut out = DMatrix::zeros(rows, cols);
    gemm(&mut out, 1.0, a, a_op, b, b_op, false);
    out
}

/// The lower Cholesky factor L of a symmetric positive definite matrix (`A = L L^T`, upper
/// triangle zero), or `None` when the matrix is not positive definite.
pub fn cholesky(a: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let mut factor = a.clone();
    let mut memory = faer::dyn_stack::MemBuffer::new(cholesky_in_place_scratch::<f64>(
        n,
        Par::Seq,
        Default::default(),
    ));
    let stack = faer::dyn_stack::MemStack::new(&mut memory);
    cholesky_in_place(
        view_mut(&mut factor),
        Default::default(),
        Par::Seq,
        stack,
        Default::default(),
    )
    .ok()?;
    for c in 1..n {
        for r in 0..c {
            factor[(r, c)] = 0.0;
        }
    }
    factor
        .diagonal()
        .iter()
        .all(|d| *d > 0.0 && d.is_finite())
        .then_some(factor)
}

/// The inverse of a lower triangular matrix with a non-zero diagonal.
pub fn invert_lower(l: &DMatrix<f64>) -> DMatrix<f64> {
    let n = l.nrows();
    let mut inverse = DMatrix::zeros(n, n);
    faer::linalg::triangular_inverse::invert_lower_triangular(
        view_mut(&mut inverse),
        view(l),
        Par::Seq,
    );
    for c in 1..n {
        for r in 0..c {
            inverse[(r, c)] = 0.0;
        }
    }
    inverse
}

/// Solves `A x = b` for a symmetric positive definite `A` (n x n, column-major; only its
/// lower triangle is read), overwriting `a` with its Cholesky factor and `b` with `x`.
/// Returns `false` when `A` is not positive definite.
pub fn cholesky_solve(a: &mut [f64], n: usize, b: &mut [f64]) -> bool {
    crate::kernels::dispatch_dim!(n, N => cholesky_solve_fixed::<N>(a, b), _ => cholesky_solve_any(a, n, b))
}

/// [`cholesky_solve`] for a size known at compile time, so that its short loops unroll.
fn cholesky_solve_fixed<const N: usize>(a: &mut [f64], b: &mut [f64]) -> bool {
    cholesky_solve_any(a, N, b)
}

#[inline(always)]
fn cholesky_solve_any(a: &mut [f64], n: usize, b: &mut [f64]) -> bool {
    // Right-looking: after each column is scaled, the trailing lower triangle takes a rank-one
    // update, column by column, so the inner loops run down contiguous columns.
    for j in 0..n {
        let pivot = a[j + j * n];
        if !(pivot > 0.0 && pivot.is_finite()) {
            return false;
        }
        let root = pivot.sqrt();
        for i in j..n {
            a[i + j * n] /= root;
        }
        for k in j + 1..n {
            let factor = a[k + j * n];
            let (left, right) = a.split_at_mut(k * n);
            let source = &left[j * n + k..j * n + n];
            for (target, value) in right[k..n].iter_mut().zip(source) {
                *target -= value * factor;
            }
        }
    }
    // L y = b by columns, then L^T x = y, where row j of L^T is column j of L.
    for j in 0..n {
        b[j] /= a[j + j * n];
        let value = b[j];
        for (target, l) in b[j + 1..n].iter_mut().zip(&a[j * n + j + 1..j * n + n]) {
            *target -= l * value;
        }
    }
    for j in (0..n).rev() {
        let dot: f64 = a[j * n + j + 1..j * n + n]
            .iter()
            .zip(&b[j + 1..n])
            .map(|(l, x)| l * x)
            .sum();
        b[j] = (b[j] - dot) / a[j + j * n];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gaussian::tests::random_spd;
    use nalgebra::DVector;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn solves_like_nalgebra() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for n in [1, 2, 5, 14, 40] {
            let a = random_spd(n, &mut rng);
            let b = DVector::from_fn(n, |_, _| rng.random_range(-1.0..1.0));
            let expected = a.clone().cholesky().unwrap().solve(&b);
            let mut factor = a.as_slice().to_vec();
            let mut x = b.as_slice().to_vec();
            assert!(cholesky_solve(&mut factor, n, &mut x));
            for i in 0..n {
                assert!((x[i] - expected[i]).abs() < 1e-10 * expected.amax().max(1.0));
            }
        }
    }

    #[test]
    fn faer_kernels_agree_with_nalgebra() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        for n in [1, 3, 14, 40, 94] {
            let a = random_spd(n, &mut rng);
            let l = cholesky(&a).unwrap();
            let expected = a.clone().cholesky().unwrap().l();
            assert!((&l - &expected).amax() < 1e-10 * expected.amax());
            let inverse = invert_lower(&l);
            assert!((&inverse * &l - DMatrix::identity(n, n)).amax() < 1e-9);
            let b = DMatrix::from_fn(n, 5, |_, _| rng.random_range(-1.0..1.0));
            assert!((product(&a, Op::Plain, &b, Op::Plain) - &a * &b).amax() < 1e-12 * n as f64);
            assert!(
                (product(&b, Op::Transposed, &a, Op::Plain) - b.transpose() * &a).amax()
                    < 1e-12 * n as f64
            );
            assert!(
                (product(&a, Op::Plain, &a, Op::Transposed) - &a * a.transpose()).amax()
                    < 1e-11 * n as f64
            );
        }
        let indefinite = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(cholesky(&indefinite).is_none());
    }

    #[test]
    fn refuses_an_indefinite_matrix() {
        let mut a = vec![1.0, 2.0, 2.0, 1.0];
        let mut b = vec![1.0, 1.0];
        assert!(!cholesky_solve(&mut a, 2, &mut b));
    }
}
