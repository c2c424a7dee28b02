//! Times the parts of one EM iteration on the valve data (development aid):
//! `cargo run --release -p taskc-runtime --example em_parts`.
#[path = "../tests/common/mod.rs"]
mod common;
use std::time::Instant;
use taskc_runtime::gmm::{em_iteration, expectation, initial_model, m_step};
use taskc_runtime::plan::EmSettings;

fn time<T>(reps: usize, mut f: impl FnMut() -> T) -> f64 {
    let started = Instant::now();
    for _ in 0..reps {
        std::hint::black_box(f());
    }
    started.elapsed().as_secs_f64() / reps as f64 * 1e6
}

fn main() {
    let data = common::valve_training();
    let mut settings = EmSettings::new(7);
    settings.seed = 1;
    let mut model = initial_model(&data, &settings).unwrap();
    for iteration in 0..5 {
        model = em_iteration(&data, &model, &settings, iteration).unwrap().0;
    }
    let reps: usize = std::env::var("REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(500);
    {
        use taskc_runtime::gmm::semi_tied::{Scatter, diagonals, update};
        let mut zero = settings.clone();
        zero.alpha = 0.0;
        let gamma = expectation(&data, &model, &settings, 5)
            .unwrap()
            .responsibilities;
        let plain = m_step(&data, &gamma, &zero, Some(&model), 6).unwrap();
        let scatters: Vec<Scatter> = plain.frames[0]
            .covariances
            .iter()
            .zip(&plain.priors)
            .map(|(c, p)| Scatter::from_covariance(c.clone(), p * 800.0))
            .collect();
        let b = model.frames[0].semi_tied.as_ref().unwrap().b.clone();
        let d = time(reps, || diagonals(&b, &scatters));
        let u = time(reps, || update(b.clone(), &scatters, 1).unwrap());
        let lu = time(reps, || b.clone().lu().try_inverse());
        println!("per frame: diagonals {d:.1} us, update {u:.1} us, lu inverse {lu:.1} us");
    }
    if std::env::var_os("ONLY_SEMI").is_some() {
        let gamma = expectation(&data, &model, &settings, 5)
            .unwrap()
            .responsibilities;
        println!(
            "{:.1}",
            time(reps, || m_step(&data, &gamma, &settings, Some(&model), 6)
                .unwrap())
        );
        return;
    }
    if std::env::var_os("ONLY_MOMENTS").is_some() {
        let gamma = expectation(&data, &model, &settings, 5)
            .unwrap()
            .responsibilities;
        let mut moments_only = settings.clone();
        moments_only.alpha = 0.0;
        println!(
            "{:.1}",
            time(reps, || m_step(
                &data,
                &gamma,
                &moments_only,
                Some(&model),
                6
            )
            .unwrap())
        );
        return;
    }
    let e = time(reps, || expectation(&data, &model, &settings, 5).unwrap());
    let new = time(reps, || {
        taskc_runtime::gmm::Evaluator::new(&model, false).unwrap()
    });
    let evaluator = taskc_runtime::gmm::Evaluator::new(&model, false).unwrap();
    let log_priors: Vec<f64> = model.priors.iter().map(|p| p.ln()).collect();
    let joint_time = time(reps, || evaluator.log_joint(&data, &log_priors));
    let joint = evaluator.log_joint(&data, &log_priors);
    let resp = time(reps, || {
        taskc_runtime::gmm::responsibilities(&joint).unwrap()
    });
    println!("evaluator {new:.1} us, joint {joint_time:.1} us, responsibilities {resp:.1} us");
    let gamma = expectation(&data, &model, &settings, 5)
        .unwrap()
        .responsibilities;
    let m = time(reps, || {
        m_step(&data, &gamma, &settings, Some(&model), 6).unwrap()
    });
    let mut moments_only = settings.clone();
    moments_only.alpha = 0.0;
    let moments = time(reps, || {
        m_step(&data, &gamma, &moments_only, Some(&model), 6).unwrap()
    });
    let active = gamma.iter().filter(|h| **h > 0.0).count();
    println!(
        "E-step {e:.1} us, M-step {m:.1} us (moments {moments:.1} us, semi-tied {:.1} us), {active} active pairs",
        m - moments
    );
}
