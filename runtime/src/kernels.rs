//! The innermost loops of EM. Some are written once per small fixed dimension as well as
//! for any dimension: with the size known at compile time the compiler unrolls and
//! vectorises them completely. Each kernel is also compiled for AVX2 with FMA and chosen at
//! run time when the processor has it, so the binary stays portable. Fixed and general
//! versions compute the same sums in the same order, so the choice never changes a bit.
//! Multiply-adds that are written `mul_add` are fused in every version, in hardware with
//! FMA and in software without it (slower, same bits).

/// Calls `$fixed` with the const `$d` bound to `$dim` when it is between 1 and 16, else
/// `$general`.
macro_rules! dispatch_dim {
    ($dim:expr, $d:ident => $fixed:expr, _ => $general:expr) => {
        match $dim {
            1 => {
                const $d: usize = 1;
                $fixed
            }
            2 => {
                const $d: usize = 2;
                $fixed
            }
            3 => {
                const $d: usize = 3;
                $fixed
            }
            4 => {
                const $d: usize = 4;
                $fixed
            }
            5 => {
                const $d: usize = 5;
                $fixed
            }
            6 => {
                const $d: usize = 6;
                $fixed
            }
            7 => {
                const $d: usize = 7;
                $fixed
            }
            8 => {
                const $d: usize = 8;
                $fixed
            }
            9 => {
                const $d: usize = 9;
                $fixed
            }
            10 => {
                const $d: usize = 10;
                $fixed
            }
            11 => {
                const $d: usize = 11;
                $fixed
            }
            12 => {
                const $d: usize = 12;
                $fixed
            }
            13 => {
                const $d: usize = 13;
                $fixed
            }
            14 => {
                const $d: usize = 14;
                $fixed
            }
            15 => {
                const $d: usize = 15;
                $fixed
            }
            16 => {
                const $d: usize = 16;
                $fixed
            }
            _ => $general,
        }
    };
}
pub(crate) use dispatch_dim;

/// Accumulators of the long sums below: eight independent chains, so that the additions
/// overlap instead of each waiting for the last (at D = 94 one chain is latency-bound).
const SUM_LANES: usize = 8;

/// `sum_d u_d v_d` with `(u_d, v_d) = factors(a_d, b_d)`, over eight partial sums of fused
/// multiply-adds and a plain tail; inlined into the kernels below so that each is
/// vectorised for its own target.
#[inline(always)]
fn lane_sum(a: &[f64], b: &[f64], factors: impl Fn(f64, f64) -> (f64, f64)) -> f64 {
    let (a_chunks, a_tail) = a.as_chunks::<SUM_LANES>();
    let (b_chunks, b_tail) = b.as_chunks::<SUM_LANES>();
    let mut lanes = [0.0; SUM_LANES];
    for (x, y) in a_chunks.iter().zip(b_chunks) {
        for l in 0..SUM_LANES {
            let (u, v) = factors(x[l], y[l]);
            lanes[l] = u.mul_add(v, lanes[l]);
        }
    }
    let tail: f64 = a_tail
        .iter()
        .zip(b_tail)
        .map(|(x, y)| {
            let (u, v) = factors(*x, *y);
            u * v
        })
        .sum();
    lanes.iter().sum::<f64>() + tail
}

/// `sum_d (a_d - b_d)^2`.
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    lane_sum(a, b, |x, y| (x - y, x - y))
}

/// `sum_d a_d b_d`.
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    lane_sum(a, b, |x, y| (x, y))
}

/// `sum_d |a_d|` and `sum_d a_d^2` together.
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn abs_and_square_sums(a: &[f64]) -> (f64, f64) {
    let (chunks, tail) = a.as_chunks::<SUM_LANES>();
    let (mut absolute, mut square) = ([0.0; SUM_LANES], [0.0; SUM_LANES]);
    for x in chunks {
        for l in 0..SUM_LANES {
            absolute[l] += x[l].abs();
            square[l] = x[l].mul_add(x[l], square[l]);
        }
    }
    (
        absolute.iter().sum::<f64>() + tail.iter().map(|x| x.abs()).sum::<f64>(),
        square.iter().sum::<f64>() + tail.iter().map(|x| x * x).sum::<f64>(),
    )
}

/// The weighted mean of the datapoints `(t, h)` of `weights` (columns of `points`) over
/// `total`, into `mean`, and their rows `sqrt(h) (x_t - mean)`, into `rows`, in order.
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn centred_rows<const D: usize>(
    mean: &mut [f64],
    rows: &mut [f64],
    points: &[f64],
    weights: impl Iterator<Item = (usize, f64)> + Clone,
    total: f64,
) {
    let columns: &[[f64; D]] = points.as_chunks::<D>().0;
    let mut sum = [0.0; D];
    for (t, h) in weights.clone() {
        let x = &columns[t];
        for d in 0..D {
            sum[d] = h.mul_add(x[d], sum[d]);
        }
    }
    for value in &mut sum {
        *value /= total;
    }
    for (row, (t, h)) in rows.as_chunks_mut::<D>().0.iter_mut().zip(weights) {
        let (x, root) = (&columns[t], h.sqrt());
        for d in 0..D {
            row[d] = root * (x[d] - sum[d]);
        }
    }
    mean.copy_from_slice(&sum);
}

/// [`centred_rows`] for any dimension, adding in the same order.
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn centred_rows_any(
    mean: &mut [f64],
    rows: &mut [f64],
    points: &[f64],
    weights: impl Iterator<Item = (usize, f64)> + Clone,
    total: f64,
) {
    let dim = mean.len();
    mean.iter_mut().for_each(|m| *m = 0.0);
    for (t, h) in weights.clone() {
        for (m, v) in mean.iter_mut().zip(&points[t * dim..(t + 1) * dim]) {
            *m = h.mul_add(*v, *m);
        }
    }
    mean.iter_mut().for_each(|m| *m /= total);
    for (row, (t, h)) in rows.chunks_exact_mut(dim).zip(weights) {
        let root = h.sqrt();
        for ((y, v), m) in row
            .iter_mut()
            .zip(&points[t * dim..(t + 1) * dim])
            .zip(mean.iter())
        {
            *y = root * (v - m);
        }
    }
}

/// `gram += W^T W` for the rows of `w` (m rows of D values, row-major): the sample
/// covariance's sum of outer products once each row holds `sqrt(h_t) (x_t - mean)`.
///
/// The loop runs over two output columns at a time, keeping their sums in registers while
/// every row streams past; summing row by row into a D x D block in memory instead costs a
/// load and a store per multiply-add. Only rows from the column's aligned block of four
/// down are summed (the lower triangle, with a few entries above it), then mirrored.
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn gram<const D: usize>(gram: &mut [f64], w: &[f64]) {
    let rows: &[[f64; D]] = w.as_chunks::<D>().0;
    let mut out = [[0.0; D]; D];
    let mut c = 0;
    while c < D {
        let start = c & !3;
        let mut first = [0.0; D];
        let mut second = [0.0; D];
        let paired = c + 1 < D;
        for row in rows {
            let (a, b) = (row[c], if paired { row[c + 1] } else { 0.0 });
            for r in start..D {
                first[r] = a.mul_add(row[r], first[r]);
                second[r] = b.mul_add(row[r], second[r]);
            }
        }
        out[c] = first;
        if paired {
            out[c + 1] = second;
        }
        c += 2;
    }
    for c in 0..D {
        for r in 0..D {
            // Column c holds rows from (c & !3); above that, take the mirrored entry.
            let value = if r >= (c & !3) { out[c][r] } else { out[r][c] };
            gram[c * D + r] += value;
        }
    }
}

/// [`gram`] for any dimension, adding in the same order: each entry of the lower triangle
/// is summed over the rows of `w` in registers, eight entries of a column at a time, then
/// added to its two places. Summing into a D x D block in memory instead costs a load and a
/// store per multiply-add (at D = 94 and 7 rows, 62-100 against 22-38 us).
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn gram_any(gram: &mut [f64], w: &[f64], dim: usize) {
    const WIDTH: usize = 8;
    let mut add = |c: usize, r: usize, value: f64| {
        gram[c * dim + r] += value;
        if r != c {
            gram[r * dim + c] += value;
        }
    };
    for c in 0..dim {
        let mut r = c;
        while r + WIDTH <= dim {
            let mut sums = [0.0; WIDTH];
            for row in w.chunks_exact(dim) {
                let (a, part) = (row[c], &row[r..r + WIDTH]);
                for (sum, value) in sums.iter_mut().zip(part) {
                    *sum = a.mul_add(*value, *sum);
                }
            }
            for (offset, sum) in sums.into_iter().enumerate() {
                add(c, r + offset, sum);
            }
            r += WIDTH;
        }
        for r in r..dim {
            let sum = w
                .chunks_exact(dim)
                .fold(0.0, |sum, row| row[c].mul_add(row[r], sum));
            add(c, r, sum);
        }
    }
}

/// Datapoints evaluated together by [`tied_distances`]: one AVX2 register of doubles.
const LANES: usize = 4;

/// Components evaluated together by [`tied_distances`]: their sums for [`LANES`]
/// datapoints stay in registers while the datapoints' coordinates stream past once.
const GROUP: usize = 8;

/// `out[t K + i] -= 1/2 sum_d (z_dt - means[i D + d])^2 inverses[i D + d]` for every
/// component i of K and datapoint t of n (`out` is K x n, column-major), where `z_by_dim`
/// holds each dimension's values over the datapoints contiguously (dimension d at `d n`).
///
/// The loops run over blocks of [`LANES`] datapoints and groups of up to [`GROUP`]
/// components, summing over d in registers: each coordinate is loaded once per group
/// rather than once per component, and no sum waits for the one before it.
pub fn tied_distances(
    out: &mut [f64],
    z_by_dim: &[f64],
    n: usize,
    means: &[f64],
    inverses: &[f64],
) {
    let dim = z_by_dim.len() / n.max(1);
    let k = means.len() / dim.max(1);
    let mut first = 0;
    while first < k {
        let count = GROUP.min(k - first);
        let group = Group {
            first,
            k,
            dim,
            means: &means[first * dim..(first + count) * dim],
            inverses: &inverses[first * dim..(first + count) * dim],
        };
        match count {
            1 => distance_group::<1>(out, z_by_dim, n, &group),
            2 => distance_group::<2>(out, z_by_dim, n, &group),
            3 => distance_group::<3>(out, z_by_dim, n, &group),
            4 => distance_group::<4>(out, z_by_dim, n, &group),
            5 => distance_group::<5>(out, z_by_dim, n, &group),
            6 => distance_group::<6>(out, z_by_dim, n, &group),
            7 => distance_group::<7>(out, z_by_dim, n, &group),
            _ => distance_group::<GROUP>(out, z_by_dim, n, &group),
        }
        first += count;
    }
}

/// Components `first .. first + G` of K: their means and inverse diagonals, D each.
struct Group<'a> {
    first: usize,
    k: usize,
    dim: usize,
    means: &'a [f64],
    inverses: &'a [f64],
}

// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn distance_group<const G: usize>(out: &mut [f64], z_by_dim: &[f64], n: usize, group: &Group) {
    let (dim, k, first) = (group.dim, group.k, group.first);
    // The group's means and halved inverses by dimension, so that the innermost loops
    // run over fixed-size arrays.
    let by_dim = |values: &[f64], scale: f64| -> Vec<[f64; G]> {
        (0..dim)
            .map(|d| std::array::from_fn(|c| scale * values[c * dim + d]))
            .collect()
    };
    let (means, halves) = (by_dim(group.means, 1.0), by_dim(group.inverses, 0.5));
    let full = n / LANES * LANES;
    for t0 in (0..full).step_by(LANES) {
        let mut sums = [[0.0; LANES]; G];
        for ((mean, half), values) in means.iter().zip(&halves).zip(z_by_dim.chunks_exact(n)) {
            let z: &[f64; LANES] = values[t0..t0 + LANES]
                .try_into()
                .expect("a block of LANES values");
            for c in 0..G {
                for lane in 0..LANES {
                    let diff = z[lane] - mean[c];
                    sums[c][lane] += half[c] * diff * diff;
                }
            }
        }
        for lane in 0..LANES {
            let column = &mut out[(t0 + lane) * k + first..][..G];
            for c in 0..G {
                column[c] -= sums[c][lane];
            }
        }
    }
    for t in full..n {
        for c in 0..G {
            let mut sum = 0.0;
            for d in 0..dim {
                let diff = z_by_dim[d * n + t] - means[d][c];
                sum += halves[d][c] * diff * diff;
            }
            out[t * k + first + c] -= sum;
        }
    }
}

/// `z[d n + t] = sum_e B[d, e] X[e, t]` for the n datapoints of X (D x n, column-major) and
/// B (D x D, column-major): the datapoints projected into the basis and laid out by latent
/// coordinate, as [`tied_distances`] reads them.
///
/// The loops run over blocks of [`LANES`] datapoints, keeping the block's D sums in
/// registers while the columns of B stream past, so that every store writes one whole
/// register of a coordinate's row.
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn project<const D: usize>(z: &mut [f64], b: &[f64], points: &[f64]) {
    let n = points.len() / D;
    let columns: &[[f64; D]] = points.as_chunks::<D>().0;
    let b_columns: &[[f64; D]] = b.as_chunks::<D>().0;
    let full = n / LANES * LANES;
    for t0 in (0..full).step_by(LANES) {
        let mut sums = [[0.0; LANES]; D];
        for (e, b_column) in b_columns.iter().enumerate() {
            let x: [f64; LANES] = std::array::from_fn(|lane| columns[t0 + lane][e]);
            for d in 0..D {
                for lane in 0..LANES {
                    sums[d][lane] = b_column[d].mul_add(x[lane], sums[d][lane]);
                }
            }
        }
        for (d, sum) in sums.iter().enumerate() {
            z[d * n + t0..d * n + t0 + LANES].copy_from_slice(sum);
        }
    }
    for (t, x) in columns.iter().enumerate().skip(full) {
        for d in 0..D {
            let mut sum = 0.0;
            for (b_column, x_e) in b_columns.iter().zip(x) {
                sum = b_column[d].mul_add(*x_e, sum);
            }
            z[d * n + t] = sum;
        }
    }
}

/// [`project`] for any dimension, adding in the same order.
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn project_any(z: &mut [f64], b: &[f64], points: &[f64], dim: usize) {
    let n = points.len() / dim;
    for t in 0..n {
        let x = &points[t * dim..(t + 1) * dim];
        for d in 0..dim {
            let mut sum = 0.0;
            for (e, x_e) in x.iter().enumerate() {
                sum = b[e * dim + d].mul_add(*x_e, sum);
            }
            z[d * n + t] = sum;
        }
    }
}

/// `out = A B` for A with M rows (column-major, `inner` columns) and B with `cols` columns,
/// whose entry (l, c) is `b[l strides.0 + c strides.1]`; `out` is M x `cols`, column-major.
/// Each entry is summed over l in order.
///
/// This serves the small products of EM, which have a few rows. faer would run them with
/// 512-bit instructions where the processor has them, and on the Xeon these numbers come
/// from, the code that runs after even one such small product is slower for tens of
/// microseconds: one 14 x 98 product before the valve model's E-step made it 29 us slower,
/// in an EM iteration of 210 us. Keeping to 256-bit vectors took the valve training from
/// 11.5 to 10.1 ms.
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn narrow_product<const M: usize>(
    out: &mut [f64],
    a: &[f64],
    b: &[f64],
    strides: (usize, usize),
) {
    let a_columns: &[[f64; M]] = a.as_chunks::<M>().0;
    for (c, column) in out.as_chunks_mut::<M>().0.iter_mut().enumerate() {
        let mut sum = [0.0; M];
        for (l, a_column) in a_columns.iter().enumerate() {
            let factor = b[l * strides.0 + c * strides.1];
            for r in 0..M {
                sum[r] += a_column[r] * factor;
            }
        }
        *column = sum;
    }
}

/// [`narrow_product`] for any number of rows, adding in the same order.
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn narrow_product_any(
    out: &mut [f64],
    a: &[f64],
    b: &[f64],
    strides: (usize, usize),
    rows: usize,
) {
    for (c, column) in out.chunks_exact_mut(rows).enumerate() {
        column.iter_mut().for_each(|v| *v = 0.0);
        for (l, a_column) in a.chunks_exact(rows).enumerate() {
            let factor = b[l * strides.0 + c * strides.1];
            for (value, a_r) in column.iter_mut().zip(a_column) {
                *value += a_r * factor;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `len` values in [-1.85, 1.85], repeating every 11.
    fn values(len: usize) -> Vec<f64> {
        (0..len)
            .map(|v| ((v * 37 % 11) as f64 - 5.0) * 0.37)
            .collect()
    }

    /// `len` values in [-0.63, 0.63], repeating every 7.
    fn other_values(len: usize) -> Vec<f64> {
        (0..len)
            .map(|v| ((v * 13 % 7) as f64 - 3.0) * 0.21)
            .collect()
    }

    #[test]
    fn fixed_and_general_gram_kernels_agree_bit_for_bit() {
        for dim in 1..=18 {
            let w: Vec<f64> = values(dim * 9);
            let mut fixed = vec![0.5; dim * dim];
            let mut general = vec![0.5; dim * dim];
            dispatch_dim!(dim, D => gram::<D>(&mut fixed, &w), _ => gram_any(&mut fixed, &w, dim));
            gram_any(&mut general, &w, dim);
            assert_eq!(fixed, general, "dimension {dim}");
            // Against the plain triple loop.
            for r in 0..dim {
                for c in 0..dim {
                    let expected: f64 =
                        0.5 + (0..9).map(|p| w[p * dim + r] * w[p * dim + c]).sum::<f64>();
                    assert!((fixed[c * dim + r] - expected).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn fixed_and_general_centred_rows_agree_bit_for_bit() {
        for dim in 1..=18 {
            let points: Vec<f64> = values(dim * 9);
            let weights = [(1usize, 0.25), (4, 1.0), (7, 0.5)];
            let (mut mean_a, mut rows_a) = (vec![0.0; dim], vec![0.0; 3 * dim]);
            let (mut mean_b, mut rows_b) = (vec![0.0; dim], vec![0.0; 3 * dim]);
            dispatch_dim!(dim, D => centred_rows::<D>(&mut mean_a, &mut rows_a, &points, weights.iter().copied(), 1.75),
                _ => centred_rows_any(&mut mean_a, &mut rows_a, &points, weights.iter().copied(), 1.75));
            centred_rows_any(
                &mut mean_b,
                &mut rows_b,
                &points,
                weights.iter().copied(),
                1.75,
            );
            assert_eq!((mean_a, rows_a), (mean_b, rows_b), "dimension {dim}");
        }
    }

    #[test]
    fn tied_distances_are_weighted_squares() {
        // Every group size and a tail of datapoints beyond the last full block, against
        // the plain formula.
        for k in 1..=19 {
            let (n, dim) = (23, 3);
            let z: Vec<f64> = (0..dim * n).map(|v| (v % 5) as f64 * 0.7).collect();
            let means: Vec<f64> = (0..k * dim).map(|v| (v % 7) as f64 * 0.3).collect();
            let inverses: Vec<f64> = (0..k * dim).map(|v| 1.0 + (v % 3) as f64).collect();
            let mut out: Vec<f64> = (0..k * n).map(|v| v as f64).collect();
            tied_distances(&mut out, &z, n, &means, &inverses);
            for t in 0..n {
                for i in 0..k {
                    let sum: f64 = (0..dim)
                        .map(|d| {
                            0.5 * inverses[i * dim + d]
                                * (z[d * n + t] - means[i * dim + d]).powi(2)
                        })
                        .sum();
                    let expected = (t * k + i) as f64 - sum;
                    assert!(
                        (out[t * k + i] - expected).abs() < 1e-12,
                        "k {k}, t {t}, i {i}"
                    );
                }
            }
        }
    }

    #[test]
    fn fixed_and_general_projections_agree_bit_for_bit_and_with_the_product() {
        for dim in 1..=18 {
            // 11 datapoints: two blocks of four and a tail.
            let n = 11;
            let points: Vec<f64> = values(dim * n);
            let b: Vec<f64> = other_values(dim * dim);
            let mut fixed = vec![f64::NAN; dim * n];
            let mut general = vec![f64::NAN; dim * n];
            dispatch_dim!(dim, D => project::<D>(&mut fixed, &b, &points), _ => project_any(&mut fixed, &b, &points, dim));
            project_any(&mut general, &b, &points, dim);
            assert_eq!(fixed, general, "dimension {dim}");
            for t in 0..n {
                for d in 0..dim {
                    let expected: f64 =
                        (0..dim).map(|e| b[e * dim + d] * points[t * dim + e]).sum();
                    assert!((fixed[d * n + t] - expected).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn lane_sums_equal_plain_sums() {
        for dim in [0, 1, 7, 8, 9, 94] {
            let a: Vec<f64> = values(dim);
            let b: Vec<f64> = other_values(dim);
            let product: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!((dot(&a, &b) - product).abs() <= 1e-12 * product.abs().max(1.0));
            let distance: f64 = a.iter().zip(&b).map(|(x, y)| (x - y) * (x - y)).sum();
            assert!((squared_distance(&a, &b) - distance).abs() <= 1e-12 * distance.max(1.0));
            let (absolute, square) = abs_and_square_sums(&a);
            let expected: f64 = a.iter().map(|x| x.abs()).sum();
            assert!((absolute - expected).abs() <= 1e-12 * expected.max(1.0));
            let expected: f64 = a.iter().map(|x| x * x).sum();
            assert!((square - expected).abs() <= 1e-12 * expected.max(1.0));
        }
    }

    #[test]
    fn fixed_and_general_narrow_products_agree_bit_for_bit_and_with_the_product() {
        for rows in 1..=18 {
            let (inner, cols) = (5, 9);
            let a: Vec<f64> = values(rows * inner);
            let b: Vec<f64> = other_values(inner * cols);
            // B plain (inner x cols) and transposed (stored cols x inner).
            for strides in [(1, inner), (cols, 1)] {
                let mut fixed = vec![f64::NAN; rows * cols];
                let mut general = vec![f64::NAN; rows * cols];
                dispatch_dim!(rows, M => narrow_product::<M>(&mut fixed, &a, &b, strides),
                    _ => narrow_product_any(&mut fixed, &a, &b, strides, rows));
                narrow_product_any(&mut general, &a, &b, strides, rows);
                assert_eq!(fixed, general, "rows {rows}");
                for r in 0..rows {
                    for c in 0..cols {
                        let expected: f64 = (0..inner)
                            .map(|l| a[l * rows + r] * b[l * strides.0 + c * strides.1])
                            .sum();
                        assert!((fixed[c * rows + r] - expected).abs() < 1e-12);
                    }
                }
            }
        }
    }
}
