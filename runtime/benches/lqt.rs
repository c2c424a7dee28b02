//! LQT at the valve size, T = 200 steps, 7 coordinates (D = 14), a step-wise reference of 7
//! targets of about 29 steps each, as an HSMM plan gives (issue targets in parentheses):
//! Riccati recursion and rollout (<= 0.2 ms), the batch solution for comparison, and with
//! the `qp` feature the QP-constrained LQT with position and velocity limits that bind
//! (<= 10 ms).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use taskc_runtime::gaussian::Gaussian;
use taskc_runtime::lqt::{DoubleIntegrator, Reference, Tracking, batch, riccati};

fn valve_like() -> (Tracking, DVector<f64>) {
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
    let problem = Tracking {
        system: DoubleIntegrator {
            coordinates: n,
            dt: 0.1,
        },
        reference,
        control_weight: DMatrix::identity(n, n) * 9.0,
    };
    (problem, DVector::zeros(2 * n))
}

fn bench(c: &mut Criterion) {
    let (problem, start) = valve_like();
    c.bench_function("lqt/riccati_rollout/t200_d14", |b| {
        b.iter(|| riccati::solve(black_box(&problem), &start).unwrap())
    });
    c.bench_function("lqt/batch/t200_d14", |b| {
        b.iter(|| batch::solve(black_box(&problem), &start).unwrap())
    });
    #[cfg(feature = "qp")]
    {
        use taskc_runtime::lqt::Limits;
        use taskc_runtime::lqt::qp::{QpTracker, solve};
        let (free, _) = riccati::solve(&problem, &start).unwrap();
        let fastest = free.states.rows(7, 7).amax();
        let mut limits = Limits::none(7);
        limits.velocity = vec![(-0.6 * fastest, 0.6 * fastest); 7];
        limits.position = vec![(-0.45, 0.45); 7];
        let constrained = solve(&problem, &start, &limits).unwrap();
        assert!(constrained.cost > free.cost * 1.001, "the limits bind");
        c.bench_function("lqt/qp/t200_d14_limits_active", |b| {
            b.iter(|| solve(black_box(&problem), &start, &limits).unwrap())
        });
        let mut tracker = QpTracker::new(&problem, &start, &limits).unwrap();
        tracker.solve().unwrap();
        let mut moved = start.clone();
        c.bench_function("lqt/qp/t200_d14_warm_resolve", |b| {
            b.iter(|| {
                moved[0] = if moved[0] == 0.0 { 0.001 } else { 0.0 };
                tracker.resolve(black_box(&moved)).unwrap()
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
