//! Initialisations of a mixture: seeded k-means (k-means++ seeding, then Lloyd iterations)
//! and k-bins (every demonstration cut into K equal time bins, as PbDlib's
//! `init_GMM_kbins`).

use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A hard assignment of points to K clusters.
#[derive(Clone, Debug, PartialEq)]
pub struct Clustering {
    /// The cluster of each point.
    pub labels: Vec<usize>,
    /// One column per cluster.
    pub centroids: DMatrix<f64>,
    /// Lloyd iterations run.
    pub iterations: usize,
}

/// `|a - b|^2`, summed in four interleaved lanes: one running sum would chain every
/// addition on the one before and leave the vector units idle.
#[inline(always)]
fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    let mut lanes = [0.0; 4];
    let (a_chunks, b_chunks) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = a_chunks
        .remainder()
        .iter()
        .zip(b_chunks.remainder())
        .map(|(x, y)| (x - y) * (x - y))
        .sum();
    for (x, y) in a_chunks.zip(b_chunks) {
        for lane in 0..4 {
            let d = x[lane] - y[lane];
            lanes[lane] += d * d;
        }
    }
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]) + tail
}

/// k-means on the columns of `points` (D x N), deterministic from `seed`.
///
/// Seeding is k-means++: the first centre is drawn uniformly, each next one with
/// probability proportional to the squared distance to the nearest centre so far. Lloyd
/// iterations then run until no label changes or `max_iter` is reached. A cluster left
/// empty takes the point farthest from its own centroid, so every cluster ends non-empty
/// when there are at least K distinct points. Ties go to the lowest cluster index.
///
/// `k` must be between 1 and the number of points.
pub fn kmeans(points: &DMatrix<f64>, k: usize, seed: u64, max_iter: usize) -> Clustering {
    let n = points.ncols();
    assert!(
        k >= 1 && k <= n,
        "kmeans needs 1 <= k <= points (callers check this)"
    );
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut centroids = seed_centres(points, k, &mut rng);
    let mut labels = vec![usize::MAX; n];
    let mut iterations = 0;
    while iterations < max_iter {
        iterations += 1;
        let changed = assign(points, &centroids, &mut labels);
        fill_empty_clusters(points, &mut centroids, &mut labels);
        update_centroids(points, &labels, &mut centroids);
        if !changed {
            break;
        }
    }
    Clustering {
        labels,
        centroids,
        iterations,
    }
}

fn seed_centres(points: &DMatrix<f64>, k: usize, rng: &mut ChaCha8Rng) -> DMatrix<f64> {
    let n = points.ncols();
    let mut centroids = DMatrix::zeros(points.nrows(), k);
    let first = rng.random_range(0..n);
    centroids.set_column(0, &points.column(first));
    let mut nearest: Vec<f64> = (0..n)
        .map(|t| squared_distance(points.column(t).as_slice(), points.column(first).as_slice()))
        .collect();
    for c in 1..k {
        let total: f64 = nearest.iter().sum();
        let chosen = if total > 0.0 {
            let mut target = rng.random::<f64>() * total;
            let mut chosen = n - 1;
            for (t, weight) in nearest.iter().enumerate() {
                if target < *weight {
                    chosen = t;
                    break;
                }
                target -= weight;
            }
            chosen
        } else {
            // Every point sits on a centre already: any choice is as good.
            rng.random_range(0..n)
        };
        centroids.set_column(c, &points.column(chosen));
        for (t, best) in nearest.iter_mut().enumerate() {
            let d = squared_distance(
                points.column(t).as_slice(),
                points.column(chosen).as_slice(),
            );
            *best = best.min(d);
        }
    }
    centroids
}

/// Gives each point its nearest centroid; returns whether any label changed.
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn assign(points: &DMatrix<f64>, centroids: &DMatrix<f64>, labels: &mut [usize]) -> bool {
    let mut changed = false;
    for (t, label) in labels.iter_mut().enumerate() {
        let point = points.column(t);
        let mut best = (f64::INFINITY, 0);
        for c in 0..centroids.ncols() {
            let d = squared_distance(point.as_slice(), centroids.column(c).as_slice());
            if d < best.0 {
                best = (d, c);
            }
        }
        if *label != best.1 {
            *label = best.1;
            changed = true;
        }
    }
    changed
}

fn fill_empty_clusters(points: &DMatrix<f64>, centroids: &mut DMatrix<f64>, labels: &mut [usize]) {
    let k = centroids.ncols();
    let mut counts = vec![0usize; k];
    for &label in labels.iter() {
        counts[label] += 1;
    }
    for empty in 0..k {
        if counts[empty] > 0 {
            continue;
        }
        // The point farthest from its own centroid, among clusters that can spare one.
        let mut farthest: Option<(f64, usize)> = None;
        for (t, &label) in labels.iter().enumerate() {
            if counts[label] < 2 {
                continue;
            }
            let d = squared_distance(
                points.column(t).as_slice(),
                centroids.column(label).as_slice(),
            );
            if farthest.is_none_or(|(best, _)| d > best) {
                farthest = Some((d, t));
            }
        }
        if let Some((_, t)) = farthest {
            counts[labels[t]] -= 1;
            counts[empty] += 1;
            labels[t] = empty;
            centroids.set_column(empty, &points.column(t));
        }
    }
}

fn update_centroids(points: &DMatrix<f64>, labels: &[usize], centroids: &mut DMatrix<f64>) {
    let k = centroids.ncols();
    let mut sums = DMatrix::zeros(points.nrows(), k);
    let mut counts = vec![0usize; k];
    for (t, &label) in labels.iter().enumerate() {
        let mut column = sums.column_mut(label);
        column += points.column(t);
        counts[label] += 1;
    }
    for (c, &count) in counts.iter().enumerate() {
        if count > 0 {
            centroids.set_column(c, &(sums.column(c) / count as f64));
        }
    }
}

/// k-bins: the points of each demonstration (given by their lengths, in order) are cut into
/// K bins of equal duration; bin i of every demonstration belongs to cluster i.
pub fn kbins(lengths: &[usize], k: usize) -> Vec<usize> {
    let mut labels = Vec::with_capacity(lengths.iter().sum());
    for &length in lengths {
        for t in 0..length {
            labels.push((t * k / length.max(1)).min(k - 1));
        }
    }
    labels
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn blobs() -> DMatrix<f64> {
        // Three tight blobs far apart, 10 points each, interleaved.
        let centres = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]];
        DMatrix::from_fn(2, 30, |r, t| {
            centres[t % 3][r] + 0.01 * ((t * 7 + r * 3) % 5) as f64
        })
    }

    #[test]
    fn separated_blobs_are_found() {
        let points = blobs();
        let clustering = kmeans(&points, 3, 11, 100);
        for t in 0..30 {
            assert_eq!(clustering.labels[t], clustering.labels[t % 3], "point {t}");
        }
        let distinct: std::collections::BTreeSet<_> = clustering.labels.iter().collect();
        assert_eq!(distinct.len(), 3);
    }

    proptest! {
        #[test]
        fn lloyd_fixed_point_and_determinism(
            values in proptest::collection::vec(-5.0..5.0f64, 3 * 40),
            k in 1..6usize,
            seed in any::<u64>(),
        ) {
            let points = DMatrix::from_vec(3, 40, values);
            let clustering = kmeans(&points, k, seed, 1000);
            prop_assert_eq!(&clustering, &kmeans(&points, k, seed, 1000));
            let mut counts = vec![0; k];
            for (t, &label) in clustering.labels.iter().enumerate() {
                counts[label] += 1;
                // Every point is at its nearest centroid (ties allowed).
                let own = squared_distance(points.column(t).as_slice(), clustering.centroids.column(label).as_slice());
                for c in 0..k {
                    let other = squared_distance(points.column(t).as_slice(), clustering.centroids.column(c).as_slice());
                    prop_assert!(own <= other + 1e-12);
                }
            }
            prop_assert!(counts.iter().all(|&count| count > 0), "no cluster is empty: {:?}", counts);
        }
    }

    #[test]
    fn duplicate_points_still_fill_every_cluster() {
        let mut points = DMatrix::zeros(2, 8);
        points[(0, 7)] = 1.0;
        points[(1, 6)] = 1.0;
        let clustering = kmeans(&points, 3, 1, 50);
        let mut counts = [0; 3];
        for &label in &clustering.labels {
            counts[label] += 1;
        }
        assert!(counts.iter().all(|&c| c > 0), "{counts:?}");
    }

    #[test]
    fn kbins_cuts_each_demonstration_in_equal_bins() {
        assert_eq!(kbins(&[6, 4], 2), [0, 0, 0, 1, 1, 1, 0, 0, 1, 1]);
        assert_eq!(kbins(&[7], 3), [0, 0, 0, 1, 1, 2, 2]);
        let labels = kbins(&[200; 4], 7);
        let mut counts = [0; 7];
        for &label in &labels {
            counts[label] += 1;
        }
        assert!(
            counts.iter().all(|&c| c == 4 * 28 || c == 4 * 29),
            "{counts:?}"
        );
    }
}
