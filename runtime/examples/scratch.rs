#[path = "../tests/common/mod.rs"]
mod common;
use taskc_runtime::gmm::{EmSettings, em_iteration, initial_model};
fn main() {
    let data = common::valve_training();
    let mut settings = EmSettings::new(7);
    settings.seed = 1;
    let mut model = initial_model(&data, &settings).unwrap();
    for iteration in 0..5 {
        model = em_iteration(&data, &model, &settings, iteration).unwrap().0;
    }
    for _ in 0..20000 {
        std::hint::black_box(em_iteration(&data, &model, &settings, 5).unwrap());
    }
}
