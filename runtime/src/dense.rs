//! Dense linear algebra for the hot loops of EM.
//!
//! The models hold nalgebra matrices. Products, Cholesky factorisations and triangular
//! inverses of the larger ones go through faer on the same column-major storage (no copies),
//! which blocks them for the cache and runs them several times faster than nalgebra's
//! generic loops; both libraries are column-major, so a matrix is a view in either.
//! Products with few rows go through [`crate::kernels::narrow_product`] instead, which
//! keeps to 256-bit vectors. Small solves that run once per row of B are written out here
//! on slices, where allocating a matrix would cost more than the arithmetic.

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

/// Up to this many rows in a plain left factor, [`product`] uses
/// [`crate::kernels::narrow_product`] instead of faer.
pub const NARROW_ROWS: usize = 16;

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
    if a_op == Op::Plain && (1..=NARROW_ROWS).contains(&rows) {
        let strides = match b_op {
            Op::Plain => (1, b.nrows()),
            Op::Transposed => (b.nrows(), 1),
        };
        let (out_slice, a, b) = (out.as_mut_slice(), a.as_slice(), b.as_slice());
        crate::kernels::dispatch_dim!(rows, M => crate::kernels::narrow_product::<M>(out_slice, a, b, strides),
            _ => crate::kernels::narrow_product_any(out_slice, a, b, strides, rows));
    } else {
        gemm(&mut out, 1.0, a, a_op, b, b_op, false);
    }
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

/// Cholesky factorisations of many symmetric positive definite matrices of one size, one
/// after the other in one buffer. The semi-tied update factorises D matrices of size D per
/// sweep (Eq. 5); at the whole-body size (D = 94) a fresh matrix and scratch for each cost
/// as much as the factorisation.
pub struct Factoriser {
    factor: DMatrix<f64>,
    memory: faer::dyn_stack::MemBuffer,
}

impl Factoriser {
    pub fn new(n: usize) -> Factoriser {
        Factoriser {
            factor: DMatrix::zeros(n, n),
            memory: faer::dyn_stack::MemBuffer::new(cholesky_in_place_scratch::<f64>(
                n,
                Par::Seq,
                Default::default(),
            )),
        }
    }

    /// Factorises the matrix whose lower triangle is `packed`, column by column (column c
    /// holds rows c to n - 1). False when it is not positive definite.
    pub fn factorise_packed(&mut self, packed: &[f64]) -> bool {
        let n = self.factor.nrows();
        debug_assert_eq!(packed.len(), n * (n + 1) / 2);
        // Only the lower triangle is read by the factorisation and the solves, so the
        // upper one may keep the last matrix's values.
        let mut at = 0;
        for (c, column) in self.factor.as_mut_slice().chunks_exact_mut(n).enumerate() {
            column[c..].copy_from_slice(&packed[at..at + n - c]);
            at += n - c;
        }
        let stack = faer::dyn_stack::MemStack::new(&mut self.memory);
        let factored = cholesky_in_place(
            view_mut(&mut self.factor),
            Default::default(),
            Par::Seq,
            stack,
            Default::default(),
        );
        factored.is_ok()
            && self
                .factor
                .diagonal()
                .iter()
                .all(|d| *d > 0.0 && d.is_finite())
    }

    /// Solves `A x = rhs` for the matrix last factorised, into `rhs`.
    pub fn solve(&self, rhs: &mut [f64]) {
        let n = rhs.len();
        let l = view(&self.factor);
        let mut x = MatMut::from_column_major_slice_mut(rhs, n, 1);
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(l, x.as_mut(), Par::Seq);
        faer::linalg::triangular_solve::solve_upper_triangular_in_place(
            l.transpose(),
            x.as_mut(),
            Par::Seq,
        );
    }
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

/// The Cholesky factors of many small symmetric positive definite matrices at once.
///
/// Matrix m's lower-triangle entry `(i, j)` (`i >= j`) is at `(i (i + 1) / 2 + j) lanes + m`:
/// the matrices are interleaved entry by entry, so each step of the factorisation is one
/// loop over the matrices that the compiler vectorises, and no step waits for the previous
/// matrix. The semi-tied update factorises its D matrices `G_d` this way before the row
/// updates need them (Eq. 5).
#[derive(Clone, Debug)]
pub struct CholeskyBatch {
    n: usize,
    lanes: usize,
    /// The factors `L`, laid out as the matrices were.
    factors: Vec<f64>,
}

impl CholeskyBatch {
    /// Factorises `lanes` matrices of size n from `packed` (laid out as described above),
    /// or `None` when one is not positive definite.
    pub fn new(mut packed: Vec<f64>, n: usize, lanes: usize) -> Option<CholeskyBatch> {
        debug_assert_eq!(packed.len(), n * (n + 1) / 2 * lanes);
        if !factorise_batch(&mut packed, n, lanes) {
            return None;
        }
        Some(CholeskyBatch {
            n,
            lanes,
            factors: packed,
        })
    }

    /// Solves `A_m x = b` for matrix m, into `b`.
    pub fn solve(&self, m: usize, b: &mut [f64]) {
        let (n, lanes) = (self.n, self.lanes);
        let at = |i: usize, j: usize| self.factors[(i * (i + 1) / 2 + j) * lanes + m];
        // L y = b, then L^T x = y.
        for i in 0..n {
            let dot: f64 = (0..i).map(|j| at(i, j) * b[j]).sum();
            b[i] = (b[i] - dot) / at(i, i);
        }
        for i in (0..n).rev() {
            let dot: f64 = (i + 1..n).map(|j| at(j, i) * b[j]).sum();
            b[i] = (b[i] - dot) / at(i, i);
        }
    }
}

/// Cholesky-Banachiewicz, row by row, on interleaved matrices (see [`CholeskyBatch`]).
fn factorise_batch(a: &mut [f64], n: usize, lanes: usize) -> bool {
    crate::kernels::dispatch_dim!(lanes, L => factorise_lanes::<L>(a, n), _ => factorise_any(a, n, lanes))
}

/// [`factorise_batch`] for a number of matrices known at compile time: each entry of all
/// of them is one fixed-size array, so the loops over the matrices unroll completely.
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn factorise_lanes<const L: usize>(a: &mut [f64], n: usize) -> bool {
    let entries = a.as_chunks_mut::<L>().0;
    for i in 0..n {
        let row_i = i * (i + 1) / 2;
        for j in 0..=i {
            let row_j = j * (j + 1) / 2;
            let mut sum = entries[row_i + j];
            for k in 0..j {
                let (x, y) = (&entries[row_i + k], &entries[row_j + k]);
                for m in 0..L {
                    sum[m] = (-x[m]).mul_add(y[m], sum[m]);
                }
            }
            if i == j {
                if !sum.iter().all(|s| *s > 0.0 && s.is_finite()) {
                    return false;
                }
                entries[row_i + j] = sum.map(f64::sqrt);
            } else {
                let diagonal = entries[row_j + j];
                entries[row_i + j] = std::array::from_fn(|m| sum[m] / diagonal[m]);
            }
        }
    }
    true
}

/// [`factorise_batch`] for any number of matrices, with the same operations.
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn factorise_any(a: &mut [f64], n: usize, lanes: usize) -> bool {
    let mut sum = vec![0.0; lanes];
    for i in 0..n {
        let row_i = i * (i + 1) / 2;
        for j in 0..=i {
            let row_j = j * (j + 1) / 2;
            sum.copy_from_slice(&a[(row_i + j) * lanes..(row_i + j + 1) * lanes]);
            for k in 0..j {
                let l_ik = &a[(row_i + k) * lanes..(row_i + k + 1) * lanes];
                let l_jk = &a[(row_j + k) * lanes..(row_j + k + 1) * lanes];
                for ((s, x), y) in sum.iter_mut().zip(l_ik).zip(l_jk) {
                    *s = (-x).mul_add(*y, *s);
                }
            }
            let out_at = (row_i + j) * lanes;
            if i == j {
                if !sum.iter().all(|s| *s > 0.0 && s.is_finite()) {
                    return false;
                }
                for (out, s) in a[out_at..out_at + lanes].iter_mut().zip(&sum) {
                    *out = s.sqrt();
                }
            } else {
                let diagonal_at = (row_j + j) * lanes;
                for m in 0..lanes {
                    a[out_at + m] = sum[m] / a[diagonal_at + m];
                }
            }
        }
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
    fn batched_cholesky_solves_like_nalgebra() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for (n, lanes) in [(1, 1), (2, 3), (5, 4), (14, 14), (20, 7)] {
            let matrices: Vec<DMatrix<f64>> = (0..lanes).map(|_| random_spd(n, &mut rng)).collect();
            let mut packed = vec![0.0; n * (n + 1) / 2 * lanes];
            for (m, a) in matrices.iter().enumerate() {
                for i in 0..n {
                    for j in 0..=i {
                        packed[(i * (i + 1) / 2 + j) * lanes + m] = a[(i, j)];
                    }
                }
            }
            let batch = CholeskyBatch::new(packed, n, lanes).unwrap();
            for (m, a) in matrices.iter().enumerate() {
                let b = DVector::from_fn(n, |_, _| rng.random_range(-1.0..1.0));
                let expected = a.clone().cholesky().unwrap().solve(&b);
                let mut x = b.as_slice().to_vec();
                batch.solve(m, &mut x);
                for i in 0..n {
                    assert!((x[i] - expected[i]).abs() < 1e-10 * expected.amax().max(1.0));
                }
            }
        }
        // One matrix of the batch not positive definite: no factors.
        let mut packed = vec![1.0, 1.0, 0.0, 0.5, 2.0, 1.0];
        assert!(CholeskyBatch::new(packed.clone(), 2, 2).is_some());
        packed[5] = -1.0;
        assert!(CholeskyBatch::new(packed, 2, 2).is_none());
    }

    #[test]
    fn faer_and_narrow_kernels_agree_with_nalgebra() {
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
    fn a_reused_factoriser_solves_like_nalgebra() {
        // Three matrices through each buffer, so that a stale upper triangle would show.
        let mut rng = ChaCha8Rng::seed_from_u64(15);
        for n in [1, 5, 40, 94] {
            let mut factoriser = Factoriser::new(n);
            for _ in 0..3 {
                let a = random_spd(n, &mut rng);
                let packed: Vec<f64> = (0..n)
                    .flat_map(|c| (c..n).map(move |r| (r, c)))
                    .map(|(r, c)| a[(r, c)])
                    .collect();
                assert!(factoriser.factorise_packed(&packed));
                let b = DVector::from_fn(n, |_, _| rng.random_range(-1.0..1.0));
                let expected = a.clone().cholesky().unwrap().solve(&b);
                let mut x = b.as_slice().to_vec();
                factoriser.solve(&mut x);
                for i in 0..n {
                    assert!(
                        (x[i] - expected[i]).abs() < 1e-9 * expected.amax().max(1.0),
                        "{n}"
                    );
                }
            }
        }
        // [[1, 2], [2, 1]] is indefinite.
        assert!(!Factoriser::new(2).factorise_packed(&[1.0, 2.0, 1.0]));
    }

    #[test]
    fn fixed_and_general_batch_factorisations_agree_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for lanes in [1, 3, 14, 16] {
            let n = 6;
            let mut packed = vec![0.0; n * (n + 1) / 2 * lanes];
            for m in 0..lanes {
                let a = random_spd(n, &mut rng);
                for i in 0..n {
                    for j in 0..=i {
                        packed[(i * (i + 1) / 2 + j) * lanes + m] = a[(i, j)];
                    }
                }
            }
            let mut general = packed.clone();
            assert!(factorise_batch(&mut packed, n, lanes));
            assert!(factorise_any(&mut general, n, lanes));
            assert_eq!(packed, general, "{lanes} matrices");
        }
    }

    #[test]
    fn refuses_an_indefinite_matrix() {
        // [[1, 2], [2, 1]], packed lower: 1; 2, 1.
        assert!(CholeskyBatch::new(vec![1.0, 2.0, 1.0], 2, 1).is_none());
    }
}
