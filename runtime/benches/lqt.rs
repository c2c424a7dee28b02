//! LQT at the valve size, T = 200 steps, 7 coordinates (D = 14), a step-wise reference of 7
//! targets of about 29 steps each, as an HSMM plan gives (issue targets in parentheses):
//! Riccati recursion and rollout (<= 0.2 ms), the batch solution for comparison, and with
//! the `qp` feature the QP-constrained LQT with position and velocity limits that bind
//! (<= 10 ms).

#[path = "../tests/common/tracking.rs"]
mod tracking;

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use taskc_runtime::lqt::{batch, riccati};
use tracking::valve_like;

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
        use taskc_runtime::lqt::qp::{QpTracker, solve};
        use taskc_runtime::lqt::{Bound, Limits};
        let (free, _) = riccati::solve(&problem, &start).unwrap();
        let fastest = free.states.rows(7, 7).amax();
        let mut limits = Limits::none(7);
        limits.velocity = vec![Bound::between(-0.6 * fastest, 0.6 * fastest); 7];
        limits.position = vec![Bound::between(-0.45, 0.45); 7];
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
