//! Trains the TP semi-tied GMM on the bundled valve demonstrations and prints the report:
//! `cargo run --release -p taskc-runtime --example valve_train -- ALPHA [SWEEPS] [kmeans|kbins] [TOL]`.

#[path = "../tests/common/mod.rs"]
mod common;

use taskc_runtime::gmm::train;
use taskc_runtime::plan::{EmSettings, Init};

fn main() {
    let mut args = std::env::args().skip(1);
    let alpha: f64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1.0);
    let sweeps: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let init = if args.next().as_deref() == Some("kbins") {
        Init::KBins
    } else {
        Init::KMeans
    };
    let tol: f64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1e-4);
    let data = common::valve_training();
    let mut settings = EmSettings::new(7);
    settings.alpha = alpha;
    settings.sweeps = sweeps;
    settings.init = init;
    settings.seed = 1;
    settings.tol = tol;
    let started = std::time::Instant::now();
    let (_, report) = train(&data, &settings).unwrap();
    let elapsed = started.elapsed();
    println!(
        "alpha {alpha} sweeps {sweeps} {init:?}: {} iterations, {:?}, {:.3} ms",
        report.iterations,
        report.termination,
        elapsed.as_secs_f64() * 1e3
    );
    let shown: Vec<String> = report.objective.iter().map(|v| format!("{v:.4}")).collect();
    println!("objective {}", shown.join(" "));
}
