//! Synthetic high-dimensional motion for benchmarks and tests, deterministic from a seed.
//!
//! `latent_motion` stands in for the paper's whole-body recording (Sec. IV-A: time plus the
//! 3-D positions of 31 joints, D = 94, 500 datapoints): a few latent oscillators (synergies)
//! mixed into every coordinate, plus millimetre noise. Each coordinate is
//! `sum_k W[c][k] s_k(t) + noise`, where `s_k(t) = sin(2 pi f_k t + phase_k)` with
//! frequencies between 0.2 and 1.5 Hz, the mixing weights W uniform in [-0.3, 0.3] m, and
//! Gaussian-like noise (the mean of four uniforms) of 1 mm standard deviation. The first
//! coordinate is time in seconds, over 11 s.

use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `dim` x `points`: row 0 is time, the others mixed oscillators.
pub fn latent_motion(points: usize, dim: usize, synergies: usize, seed: u64) -> DMatrix<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let frequencies: Vec<f64> = (0..synergies).map(|_| rng.random_range(0.2..1.5)).collect();
    let phases: Vec<f64> = (0..synergies)
        .map(|_| rng.random_range(0.0..std::f64::consts::TAU))
        .collect();
    let weights = DMatrix::from_fn(dim, synergies, |_, _| rng.random_range(-0.3..0.3));
    let duration = 11.0;
    let mut data = DMatrix::zeros(dim, points);
    for t in 0..points {
        let time = duration * t as f64 / (points.max(2) - 1) as f64;
        data[(0, t)] = time;
        let latent: Vec<f64> = (0..synergies)
            .map(|k| (std::f64::consts::TAU * frequencies[k] * time + phases[k]).sin())
            .collect();
        for c in 1..dim {
            let noise: f64 =
                (0..4).map(|_| rng.random_range(-1.0..1.0)).sum::<f64>() * 0.5 * 1e-3 * 3f64.sqrt();
            data[(c, t)] = (0..synergies)
                .map(|k| weights[(c, k)] * latent[k])
                .sum::<f64>()
                + noise;
        }
    }
    data
}
