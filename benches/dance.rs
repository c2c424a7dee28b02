//! The whole-body task (Sec. IV-A) as `taskc train`, `taskc eval` and `taskc run` run it:
//! compiled from tasks/dance.task with its bundled demonstrations (D = 94, K = 75, N = 500).
//!
//! - `train alpha 1`: the task's own EM settings, to convergence or its `max_iter`
//!   (target: 1 s on one core);
//! - `train alpha 0`: full covariances, the peer of scikit-learn's `GaussianMixture` fit
//!   with the same iteration count in `benches/peers/dance_peers.py` (target: 10x faster);
//! - `gmr 500 steps`: one reproduction by Gaussian mixture regression on time, the
//!   regression prepared and run over the 500 steps of the test take (target: 5 ms).

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use taskc_compiler::{FsLoader, Lowered, compile_path};
use taskc_runtime::skill::{self, situation_of};

fn lowered() -> Lowered {
    compile_path(Path::new("tasks/dance.task"), &FsLoader)
        .expect("bundled task")
        .lowered
        .expect("the dance task lowers")
}

fn dance(c: &mut Criterion) {
    let task = lowered();
    let mut group = c.benchmark_group("dance");
    group.sample_size(10);
    for alpha in [1.0, 0.0] {
        let trained = skill::train(&task.plan, &task.demonstrations, Some(alpha)).unwrap();
        println!(
            "alpha {alpha}: {} EM iterations, {}",
            trained.mixture_report.iterations,
            trained.mixture_report.termination.name()
        );
        group.bench_function(format!("train alpha {alpha}"), |b| {
            b.iter(|| skill::train(&task.plan, &task.demonstrations, Some(alpha)).unwrap())
        });
    }
    let trained = skill::train(&task.plan, &task.demonstrations, Some(1.0)).unwrap();
    let test = &task.demonstrations[&2];
    let situation = situation_of(test, 1);
    let steps = test.trajectory.ncols();
    group.bench_function("gmr 500 steps", |b| {
        b.iter(|| skill::reproduce(&task.program, &trained.model, &situation, steps).unwrap())
    });
    group.finish();
}

criterion_group!(benches, dance);
criterion_main!(benches);
