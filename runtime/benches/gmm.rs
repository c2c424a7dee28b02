//! EM for the TP semi-tied GMM at the sizes of the paper's experiments (issue targets in
//! parentheses, with the peers the issue timed on its machine; `benches/peers/em_peers.py`
//! times the same peers on the machine at hand):
//!
//! - one EM iteration at the valve size, P = 2, N = 800, D = 14, K = 7, alpha = 1, on the
//!   real demonstrations 1-4 (<= 0.3 ms; plain NumPy 6.2 ms);
//! - the mixture's EM alone on the valve data, alpha = 1, with the runtime's default
//!   settings (`EmSettings::new(7)`: a k-means start, 51 iterations), not the task's: the
//!   training the task file asks for (88 mixture iterations from a time-based start, then
//!   Baum-Welch and the durations) is `benches/eval.rs`'s `valve, train alpha 1`;
//! - one EM iteration at the whole-body size, N = 500, D = 94, K = 75, on synthetic motion
//!   (`synthetic::latent_motion`, 6 synergies, seed 7): alpha = 0 (<= 24 ms; scikit-learn
//!   48 ms) and alpha = 1 (<= 1.5 x the alpha = 0 time; NumPy 593 ms).
//!
//! Each case runs single-threaded and with the E- and M-steps spread over rayon
//! (`parallel`, 2 cores here).

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use taskc_runtime::gmm::{em_iteration, initial_model, train};
use taskc_runtime::observations::Observations;
use taskc_runtime::plan::{EmSettings, Init};

fn valve_settings(parallel: bool) -> EmSettings {
    let mut settings = EmSettings::new(7);
    settings.seed = 1;
    settings.parallel = parallel;
    settings
}

fn dance_settings(alpha: f64, parallel: bool) -> EmSettings {
    let mut settings = EmSettings::new(75);
    settings.alpha = alpha;
    settings.init = Init::KBins;
    settings.cov_reg = 1e-8;
    settings.parallel = parallel;
    settings
}

fn dance() -> Observations {
    Observations::new(
        vec![taskc_runtime::synthetic::latent_motion(500, 94, 6, 7)],
        vec![500],
    )
    .unwrap()
}

fn bench(c: &mut Criterion) {
    let valve = common::valve_training();
    let dance = dance();
    for (mode, parallel) in [("sequential", false), ("parallel", true)] {
        let settings = valve_settings(parallel);
        // The iteration is timed where training spends it: from a model a few iterations in,
        // one of the seven in eight that start from the carried inverse of B.
        let mut model = initial_model(&valve, &settings).unwrap();
        for iteration in 0..5 {
            model = em_iteration(&valve, &model, &settings, iteration)
                .unwrap()
                .0;
        }
        c.bench_function(&format!("em_iteration/valve_alpha1/{mode}"), |b| {
            b.iter(|| em_iteration(black_box(&valve), black_box(&model), &settings, 5).unwrap())
        });
        c.bench_function(&format!("mixture_em_defaults/valve_alpha1/{mode}"), |b| {
            b.iter(|| train(black_box(&valve), &settings).unwrap())
        });
        for alpha in [0.0, 1.0] {
            let settings = dance_settings(alpha, parallel);
            let mut model = initial_model(&dance, &settings).unwrap();
            for iteration in 0..3 {
                model = em_iteration(&dance, &model, &settings, iteration)
                    .unwrap()
                    .0;
            }
            c.bench_function(&format!("em_iteration/dance_alpha{alpha}/{mode}"), |b| {
                b.iter(|| em_iteration(black_box(&dance), black_box(&model), &settings, 3).unwrap())
            });
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
