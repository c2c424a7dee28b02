//! Times the parts of one EM iteration on the valve data (development aid).
#[path = "../tests/common/mod.rs"]
mod common;
use std::time::Instant;
use taskc_runtime::gmm::{EmSettings, Evaluator, mstep, responsibilities, train};

fn main() {
    let data = common::valve_training();
    let alpha: f64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(1.0);
    let mut settings = EmSettings::new(7);
    settings.alpha = alpha;
    settings.seed = 1;
    let (model, _) = train(&data, &settings).unwrap();
    let reps: usize = std::env::args().nth(2).and_then(|a| a.parse().ok()).unwrap_or(200);
    let t = Instant::now();
    let mut evaluator = None;
    for _ in 0..reps { evaluator = Some(Evaluator::new(&model, false).unwrap()); }
    let e_new = t.elapsed().as_secs_f64() / reps as f64;
    let evaluator = evaluator.unwrap();
    let log_priors: Vec<f64> = model.priors.iter().map(|p| p.ln()).collect();
    let t = Instant::now();
    let mut joint = None;
    for _ in 0..reps { joint = Some(evaluator.log_joint(&data, &log_priors)); }
    let e_joint = t.elapsed().as_secs_f64() / reps as f64;
    let joint = joint.unwrap();
    let t = Instant::now();
    let mut gamma = None;
    for _ in 0..reps { gamma = Some(responsibilities(&joint).unwrap().0); }
    let e_resp = t.elapsed().as_secs_f64() / reps as f64;
    let gamma = gamma.unwrap();
    let t = Instant::now();
    for _ in 0..reps { std::hint::black_box(mstep::m_step(&data, &gamma, &settings, Some(&model), 1).unwrap()); }
    let m = t.elapsed().as_secs_f64() / reps as f64;
    println!("evaluator {:.1} us, log_joint {:.1} us, responsibilities {:.1} us, m_step {:.1} us", e_new * 1e6, e_joint * 1e6, e_resp * 1e6, m * 1e6);
}
