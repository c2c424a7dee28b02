//! Times the parts of one EM iteration at the whole-body size (development aid).
use std::time::Instant;
use taskc_runtime::gmm::{Evaluator, mstep, responsibilities, train};
use taskc_runtime::observations::Observations;
use taskc_runtime::plan::EmSettings;

fn main() {
    let alpha: f64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(0.0);
    let parallel = std::env::args().nth(2).as_deref() == Some("par");
    let data = taskc_runtime::synthetic::latent_motion(500, 94, 6, 7);
    let data = Observations::new(vec![data], vec![500]).unwrap();
    let mut settings = EmSettings::new(75);
    settings.alpha = alpha;
    settings.max_iter = 10;
    settings.min_iter = 10;
    settings.cov_reg = std::env::args()
        .nth(3)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1e-3);
    settings.parallel = parallel;
    settings.init = taskc_runtime::plan::Init::KBins;
    let (model, _) = train(&data, &settings).unwrap();
    let reps = 5;
    let t = Instant::now();
    let mut evaluator = None;
    for _ in 0..reps {
        evaluator = Some(Evaluator::new(&model, parallel).unwrap());
    }
    let e_new = t.elapsed().as_secs_f64() / reps as f64;
    let evaluator = evaluator.unwrap();
    let log_priors: Vec<f64> = model.priors.iter().map(|p| p.ln()).collect();
    let t = Instant::now();
    let mut joint = None;
    for _ in 0..reps {
        joint = Some(evaluator.log_joint(&data, &log_priors));
    }
    let e_joint = t.elapsed().as_secs_f64() / reps as f64;
    let joint = joint.unwrap();
    let finite = joint.iter().filter(|v| v.is_finite()).count();
    let t = Instant::now();
    let mut gamma = None;
    for _ in 0..reps {
        gamma = Some(responsibilities(&joint).unwrap().0);
    }
    let e_resp = t.elapsed().as_secs_f64() / reps as f64;
    let gamma = gamma.unwrap();
    let active = gamma.iter().filter(|v| **v > 0.0).count();
    let t = Instant::now();
    for _ in 0..reps {
        std::hint::black_box(mstep::m_step(&data, &gamma, &settings, Some(&model), 1).unwrap());
    }
    let m = t.elapsed().as_secs_f64() / reps as f64;
    println!(
        "alpha {alpha}: evaluator {:.2} ms, log_joint {:.2} ms ({finite} pairs evaluated), responsibilities {:.2} ms, m_step {:.2} ms ({active} active), total {:.2} ms",
        e_new * 1e3,
        e_joint * 1e3,
        e_resp * 1e3,
        m * 1e3,
        (e_new + e_joint + e_resp + m) * 1e3
    );
}
