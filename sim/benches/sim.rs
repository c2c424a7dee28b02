//! The simulator (issue target in parentheses): executing one 200-step trajectory of each
//! scene, 0.1 s apart, through the arm's differential inverse kinematics (interpolated to
//! 2,000 tracking steps of 10 ms) with the scene's contact rules and success check
//! (<= 5 ms).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use taskc_sim::arm::Arm;
use taskc_sim::execute::execute;
use taskc_sim::pick_place::{self, PickPlaceScene};
use taskc_sim::teacher::{demonstrate_pick_place, demonstrate_valve};
use taskc_sim::valve::{ValveScene, Variation};

fn bench(c: &mut Criterion) {
    let arm = Arm::baxter_right();
    let scene = ValveScene::new(135f64.to_radians());
    let demonstration = demonstrate_valve(&arm, &scene, &Variation::none(), 200).unwrap();
    c.bench_function("sim/valve_execute_and_check/t200", |b| {
        b.iter(|| {
            let execution = execute(&arm, &scene.home, black_box(&demonstration.poses), 0.1)
                .expect("the teacher's motion executes");
            scene.check(&execution, &arm)
        })
    });
    let scene = PickPlaceScene::new().with_height(0.14);
    let variation = pick_place::Variation::none();
    let demonstration = demonstrate_pick_place(&arm, &scene, &variation, 200).unwrap();
    c.bench_function("sim/pick_place_execute_and_check/t200", |b| {
        b.iter(|| {
            let execution = execute(&arm, &scene.home, black_box(&demonstration.poses), 0.1)
                .expect("the teacher's motion executes");
            scene.check(&execution)
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
