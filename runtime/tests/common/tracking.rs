//! The LQT problem of the controller benchmarks at the valve size: T = 200 steps, 7
//! coordinates (D = 14), a step-wise reference of 7 random targets of about 29 steps each,
//! as an HSMM plan gives, tracked from rest at the origin; and random precisions for other
//! problems.

#![allow(dead_code)]

use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use taskc_runtime::gaussian::Gaussian;
use taskc_runtime::lqt::{DoubleIntegrator, Reference, Tracking};

pub fn valve_like() -> (Tracking, DVector<f64>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let n = 7;
    let targets: Vec<Gaussian> = (0..7)
        .map(|_| {
            let m = DMatrix::from_fn(2 * n, 2 * n, |_, _| rng.random_range(-1.0..1.0));
            let covariance = (&m * m.transpose()) * 1e-3 + DMatrix::identity(2 * n, 2 * n) * 1e-4;
            let mut mean = DVector::from_fn(2 * n, |_, _| rng.random_range(-0.5..0.5));
            mean.rows_mut(n, n).fill(0.0);
            Gaussian::new(mean, covariance)
        })
        .collect();
    let sequence = (0..200).map(|t| (t * 7 / 200).min(6)).collect();
    let reference = Reference::from_gaussians(&targets, sequence, 2e-3, n).unwrap();
    let problem = tracking(reference, DMatrix::identity(n, n) * 9.0);
    (problem, DVector::zeros(2 * n))
}

/// `reference` tracked by the double integrator at 10 Hz, with as many coordinates as
/// `control_weight` has rows.
pub fn tracking(reference: Reference, control_weight: DMatrix<f64>) -> Tracking {
    Tracking {
        system: DoubleIntegrator {
            coordinates: control_weight.nrows(),
            dt: 0.1,
        },
        reference,
        control_weight,
    }
}

/// A random symmetric positive definite matrix, `(M M^T + 0.1 I) scale` with M uniform in
/// [-1, 1].
pub fn random_spd(dim: usize, rng: &mut ChaCha8Rng, scale: f64) -> DMatrix<f64> {
    let m = DMatrix::from_fn(dim, dim, |_, _| rng.random_range(-1.0..1.0));
    (&m * m.transpose() + DMatrix::identity(dim, dim) * 0.1) * scale
}
