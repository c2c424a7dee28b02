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
            1 => { const $d: usize = 1; $fixed }
            2 => { const $d: usize = 2; $fixed }
            3 => { const $d: usize = 3; $fixed }
            4 => { const $d: usize = 4; $fixed }
            5 => { const $d: usize = 5; $fixed }
            6 => { const $d: usize = 6; $fixed }
            7 => { const $d: usize = 7; $fixed }
            8 => { const $d: usize = 8; $fixed }
            9 => { const $d: usize = 9; $fixed }
            10 => { const $d: usize = 10; $fixed }
            11 => { const $d: usize = 11; $fixed }
            12 => { const $d: usize = 12; $fixed }
            13 => { const $d: usize = 13; $fixed }
            14 => { const $d: usize = 14; $fixed }
            15 => { const $d: usize = 15; $fixed }
            16 => { const $d: usize = 16; $fixed }
            _ => $general,
        }
    };
}
pub(crate) use dispatch_dim;

/// `gram += W^T W` for the rows of `w` (m rows of D values, row-major): the sample
/// covariance's sum of outer products once each row holds `sqrt(h_t) (x_t - mean)`.
///
/// The loop runs over one output column at a time, keeping that column's D sums in
/// registers while every row streams past; summing row by row into a D x D block in
/// memory instead costs a load and a store per multiply-add.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn gram<const D: usize>(gram: &mut [f64], w: &[f64]) {
    let rows: &[[f64; D]] = w.as_chunks::<D>().0;
    for (c, out) in gram.chunks_exact_mut(D).enumerate() {
        let mut column = [0.0; D];
        for row in rows {
            let scale = row[c];
            for r in 0..D {
                column[r] += scale * row[r];
            }
        }
        for (o, v) in out.iter_mut().zip(column) {
            *o += v;
        }
    }
}

/// [`gram`] for any dimension.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn gram_any(gram: &mut [f64], w: &[f64], dim: usize) {
    let mut column = vec![0.0; dim];
    for (c, out) in gram.chunks_exact_mut(dim).enumerate() {
        column.iter_mut().for_each(|v| *v = 0.0);
        for row in w.chunks_exact(dim) {
            let scale = row[c];
            for (v, x) in column.iter_mut().zip(row) {
                *v += scale * x;
            }
        }
        for (o, v) in out.iter_mut().zip(&column) {
            *o += v;
        }
    }
}

/// `row[t] -= 1/2 sum_d (z_dt - mean_d)^2 inverse_d`, where `z_by_dim` holds the values of
/// each dimension over all datapoints contiguously (dimension d at `d * row.len()`), so that
/// the loop runs over datapoints, vectorised, with no horizontal sums.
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
            let w: Vec<f64> = (0..dim * 9).map(|v| ((v * 37 % 11) as f64 - 5.0) * 0.37).collect();
            let mut fixed = vec![0.5; dim * dim];
            let mut general = vec![0.5; dim * dim];
            dispatch_dim!(dim, D => gram::<D>(&mut fixed, &w), _ => gram_any(&mut fixed, &w, dim));
            gram_any(&mut general, &w, dim);
            assert_eq!(fixed, general, "dimension {dim}");
            // Against the plain triple loop.
            for r in 0..dim {
                for c in 0..dim {
                    let expected: f64 = 0.5 + (0..9).map(|p| w[p * dim + r] * w[p * dim + c]).sum::<f64>();
                    assert!((fixed[c * dim + r] - expected).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn scaled_distances_are_weighted_squares() {
        let z = [1.0, 2.0, 3.0, 10.0, 20.0, 30.0];
        let mut row = [0.0; 3];
        scaled_distances(&mut row, &z, &[1.0, 10.0], &[2.0, 0.5]);
        assert_eq!(row, [0.0, -(1.0 + 25.0), -(4.0 + 100.0)]);
    }
}
