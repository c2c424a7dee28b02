//! The temporal model (issue targets in parentheses, peers measured on this machine):
//!
//! - HSMM planning, K = 7, T = 200, d_max = 100, transitions and durations only (<= 0.1 ms;
//!   pbdlib-python's duration-only forward variable 3 ms);
//! - one Baum-Welch iteration on the valve demonstrations 1-4 (4 x 200 points, D = 14,
//!   P = 2, K = 7, alpha = 1) (<= 1 ms, and 20x faster than hmmlearn's full-covariance
//!   `GaussianHMM` on the same points in one frame, `benches/peers/hmm_peers.py`;
//!   pbdlib-python's HMM, 2-4 dimensions, 31-36 ms).

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::DMatrix;
use taskc_runtime::gmm::TpGmm;
use taskc_runtime::hmm::{self, Hmm};
use taskc_runtime::hsmm::{Duration, Hsmm, plan_from_emissions};
use taskc_runtime::plan::{EmSettings, Init, Topology};

fn valve_like_hsmm() -> Hsmm {
    let k = 7;
    let transitions = DMatrix::from_fn(k, k, |i, j| if j == i + 1 { 1.0 } else { 0.0 });
    let mut initial = vec![0.0; k];
    initial[0] = 1.0;
    Hsmm {
        hmm: Hmm {
            emissions: TpGmm {
                alpha: 1.0,
                priors: vec![1.0 / k as f64; k],
                frames: vec![],
            },
            initial,
            transitions: transitions.clone(),
        },
        transitions,
        durations: (0..k)
            .map(|i| Duration {
                mean: 20.0 + 3.0 * i as f64,
                std: 4.0,
            })
            .collect(),
        d_max: 100,
    }
}

fn bench(c: &mut Criterion) {
    let hsmm = valve_like_hsmm();
    let start = vec![(0..7).map(|i| -(i as f64)).collect::<Vec<f64>>()];
    c.bench_function("hsmm_plan/k7_t200_dmax100", |b| {
        b.iter(|| plan_from_emissions(black_box(&hsmm), &start, 200))
    });

    let data = common::valve_training();
    for (mode, parallel) in [("sequential", false), ("parallel", true)] {
        let mut settings = EmSettings::new(7);
        settings.init = Init::KBins;
        settings.parallel = parallel;
        let mut model = hmm::initial_hmm(&data, &settings, Topology::LeftRight).unwrap();
        for iteration in 0..5 {
            model = hmm::iteration(&data, &model, &settings, iteration)
                .unwrap()
                .0;
        }
        c.bench_function(&format!("baum_welch_iteration/valve_alpha1/{mode}"), |b| {
            b.iter(|| hmm::iteration(black_box(&data), black_box(&model), &settings, 5).unwrap())
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
