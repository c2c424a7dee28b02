//! The innermost loops of EM. Some are written once per small fixed dimension as well as
//! for any dimension: with the size known at compile time the compiler unrolls and
//! vectorises them completely. Each kernel is also compiled for AVX2 with FMA and chosen at
//! run time when the processor has it, so the binary stays portable. Fixed and general
//! versions compute the same sums in the same order, so the choice never changes a bit.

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

/// The weighted mean of the datapoints `(t, h)` of `weights` (columns of `points`) over
/// `total`, into `mean`, and their rows `sqrt(h) (x_t - mean)`, into `rows`, in order.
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
            sum[d] += h * x[d];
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
            *m += h * v;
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
                first[r] += a * row[r];
                second[r] += b * row[r];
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

/// [`gram`] for any dimension, adding in the same order.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn gram_any(gram: &mut [f64], w: &[f64], dim: usize) {
    let mut out = vec![0.0; dim * dim];
    for c in 0..dim {
        let start = c & !3;
        let column = &mut out[c * dim..(c + 1) * dim];
        for row in w.chunks_exact(dim) {
            let a = row[c];
            for r in start..dim {
                column[r] += a * row[r];
            }
        }
    }
    for c in 0..dim {
        for r in 0..dim {
            let value = if r >= (c & !3) {
                out[c * dim + r]
            } else {
                out[r * dim + c]
            };
            gram[c * dim + r] += value;
        }
    }
}

/// `row[t] -= 1/2 sum_d (z_dt - mean_d)^2 inverse_d`, where `z_by_dim` holds the values of
/// each dimension over all datapoints contiguously (dimension d at `d * row.len()`), so that
/// the loop runs over datapoints, vectorised, with no horizontal sums: a sum over d inside
/// the loop would make every addition wait for the one before it.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn scaled_distances(row: &mut [f64], z_by_dim: &[f64], mean: &[f64], inverse: &[f64]) {
    let n = row.len();
    for ((values, m), inv) in z_by_dim.chunks_exact(n).zip(mean).zip(inverse) {
        let half = 0.5 * inv;
        for (out, z) in row.iter_mut().zip(values) {
            let diff = z - m;
            *out -= half * diff * diff;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_and_general_gram_kernels_agree_bit_for_bit() {
        for dim in 1..=18 {
            let w: Vec<f64> = (0..dim * 9)
                .map(|v| ((v * 37 % 11) as f64 - 5.0) * 0.37)
                .collect();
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
            let points: Vec<f64> = (0..dim * 9)
                .map(|v| ((v * 37 % 11) as f64 - 5.0) * 0.37)
                .collect();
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
    fn scaled_distances_are_weighted_squares() {
        let z = [1.0, 2.0, 3.0, 10.0, 20.0, 30.0];
        let mut row = [0.0; 3];
        scaled_distances(&mut row, &z, &[1.0, 10.0], &[2.0, 0.5]);
        assert_eq!(row, [0.0, -(1.0 + 25.0), -(4.0 + 100.0)]);
        // Longer than a block, against the plain formula.
        let n = 21;
        let z: Vec<f64> = (0..3 * n).map(|v| (v % 5) as f64).collect();
        let mut row = vec![1.0; n];
        scaled_distances(&mut row, &z, &[0.5, 1.0, 2.0], &[1.0, 2.0, 4.0]);
        for t in 0..n {
            let expected = 1.0
                - (0..3)
                    .map(|d| 0.5 * [1.0, 2.0, 4.0][d] * (z[d * n + t] - [0.5, 1.0, 2.0][d]).powi(2))
                    .sum::<f64>();
            assert!((row[t] - expected).abs() < 1e-12);
        }
    }
}
