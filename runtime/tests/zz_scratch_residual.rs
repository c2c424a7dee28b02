mod common;
use taskc_runtime::gmm::{self, EmSettings, Init};
#[test]
fn residuals() {
    let data = common::valve_training();
    for alpha in [0.5, 1.0] {
        let mut s = EmSettings::new(7);
        s.alpha = alpha; s.init = Init::KBins; s.seed = 1;
        let (model, _) = gmm::train(&data, &s).unwrap();
        for f in &model.frames {
            let t = f.semi_tied.as_ref().unwrap();
            let p = &t.h * &t.b; let sc = t.h.abs() * t.b.abs();
            let mut worst: f64 = 0.0;
            for r in 0..p.nrows() { for c in 0..p.ncols() { let id = if r==c {1.0} else {0.0}; worst = worst.max((p[(r,c)]-id).abs()/sc[(r,c)]); } }
            let ld: f64 = t.b.clone().lu().u().diagonal().iter().map(|u| u.abs().ln()).sum();
            eprintln!("alpha {alpha}: rel residual {worst:e}, logdet diff {:e}, cond {:e}", (ld - t.log_abs_det_b).abs(), t.b.norm() * t.h.norm());
        }
    }
}
