use taskc_runtime::gmm::{EmSettings, Evaluator, mstep, responsibilities};
use taskc_runtime::observations::Observations;
use nalgebra::DMatrix;
fn main() {
    let data = taskc_runtime::synthetic::latent_motion(500, 94, 6, 7);
    let data = Observations::new(vec![data], vec![500]).unwrap();
    let mut settings = EmSettings::new(75);
    settings.alpha = 0.0;
    settings.cov_reg = 1e-2;
    let labels = taskc_runtime::kmeans::kmeans(&data.stacked(), 75, 0, 100).labels;
    let mut counts = vec![0; 75];
    for &l in &labels { counts[l] += 1; }
    println!("cluster sizes min {} max {} c37 {}", counts.iter().min().unwrap(), counts.iter().max().unwrap(), counts[36]);
    let gamma = DMatrix::from_fn(75, 500, |i, t| if labels[t] == i { 1.0 } else { 0.0 });
    let model = mstep::m_step(&data, &gamma, &settings, None, 0).unwrap();
    let ev = Evaluator::new(&model, false).unwrap();
    let lp: Vec<f64> = model.priors.iter().map(|p| p.ln()).collect();
    let pruned = ev.log_joint(&data, &lp);
    let mut full = ev.log_densities(&data);
    for i in 0..75 { for t in 0..500 { full[(i, t)] += lp[i]; } }
    let (g1, l1) = responsibilities(&pruned).unwrap();
    let (g2, l2) = responsibilities(&full).unwrap();
    println!("ll pruned {l1} full {l2}; max gamma diff {}", (&g1 - &g2).amax());
    println!("weights 37: pruned {} full {}", g1.row(36).sum(), g2.row(36).sum());
    let t = labels.iter().position(|&l| l == 36).unwrap();
    println!("point {t}: own value full {} ; max full {}", full[(36, t)], full.column(t).max());
}
