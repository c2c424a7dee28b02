#[path = "../tests/common/mod.rs"]
mod common;
use std::time::Instant;
use taskc_runtime::gmm::{semi_tied, EmSettings, train};
fn main() {
    let data = common::valve_training();
    let mut settings = EmSettings::new(7);
    settings.seed = 1;
    settings.alpha = 0.0;
    let (model, _) = train(&data, &settings).unwrap();
    let s = &model.frames[0].covariances;
    let n: Vec<f64> = model.priors.iter().map(|p| p * 800.0).collect();
    let b = nalgebra::DMatrix::identity(14, 14) * 0.1;
    let reps = 2000;
    let t = Instant::now();
    for _ in 0..reps { std::hint::black_box(semi_tied::update(b.clone(), s, &n, 1).unwrap()); }
    println!("update {:.1} us", t.elapsed().as_secs_f64() / reps as f64 * 1e6);
    let t = Instant::now();
    for _ in 0..reps { std::hint::black_box(semi_tied::diagonals(&b, s)); }
    println!("diagonals {:.1} us", t.elapsed().as_secs_f64() / reps as f64 * 1e6);
    let t = Instant::now();
    for _ in 0..reps { std::hint::black_box(b.clone().lu().try_inverse()); }
    println!("inverse {:.1} us", t.elapsed().as_secs_f64() / reps as f64 * 1e6);
}
