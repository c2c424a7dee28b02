//! Takeover trials on the simulated valve: the ends of the switch (taskc from the start, the
//! teacher to the end), the phase bookkeeping, and results that do not depend on the number
//! of threads.

use std::path::Path;

use taskc_compiler::{FsLoader, Lowered, compile_path};
use taskc_eval::run_scene;
use taskc_eval::scene_run::TrialRange;
use taskc_eval::takeover::{TakeoverTrial, phase_of_states, shows, takeover_rates, takeover_trial};
use taskc_runtime::observations::Demonstration;
use taskc_runtime::plan::Role;
use taskc_runtime::skill::{self, Learned};
use taskc_sim::Arm;
use taskc_sim::execute::execute;
use taskc_sim::report::Report;
use taskc_sim::scene::Scene;
use taskc_sim::teacher;
use taskc_sim::valve::ValveScene;

fn valve_sim() -> (Lowered, Learned) {
    let task = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tasks/valve_sim.task");
    let lowered = compile_path(&task, &FsLoader)
        .expect("bundled task")
        .lowered
        .expect("the task lowers");
    let model = skill::train(&lowered.plan, &lowered.demonstrations, None)
        .expect("training runs")
        .model;
    (lowered, model)
}

/// Every criterion of `a` measures within `tolerance` of `b`'s.
fn assert_criteria_within(a: &Report, b: &Report, tolerance: f64) {
    for (a, b) in a.criteria.iter().zip(&b.criteria) {
        let (name, x, y) = (a.name, a.value, b.value);
        assert!((x - y).abs() < tolerance, "{name}: {x} vs {y}");
    }
}

fn scene() -> Scene {
    Scene::Valve(ValveScene::new(70f64.to_radians()))
}

/// Switching before the first step is the reproduction from the start; after one step,
/// with the teacher's first state (the arm at home, at rest) observed, it is the same
/// motion to within the rates the teacher's recording gives its first row.
#[test]
fn a_takeover_at_the_start_is_a_reproduction_from_the_start() {
    let (lowered, model) = valve_sim();
    let (program, arm, scene) = (&lowered.program, Arm::baxter_right(), scene());
    let start = run_scene(program, &model, &scene, &arm, program.controller.horizon).unwrap();
    let at_zero = takeover_trial(program, &model, &scene, &arm, 3, 0).unwrap();
    assert_eq!(at_zero.report, start.report);
    assert_eq!(at_zero.recognised, None);
    let at_one = takeover_trial(program, &model, &scene, &arm, 3, 1).unwrap();
    assert_eq!(at_one.report.success(), start.report.success());
    assert_criteria_within(&at_one.report, &start.report, 1e-3);
    // The teacher starts at rest at home: the first phase, the first state.
    assert_eq!(at_one.recognised, Some((0, 0)));
}

/// Switching at the last step executes nothing of taskc's: the result is the teacher's
/// own demonstration executed by the arm.
#[test]
fn a_takeover_at_the_end_is_the_teachers_motion() {
    let (lowered, model) = valve_sim();
    let (program, arm, scene) = (&lowered.program, Arm::baxter_right(), scene());
    let horizon = program.controller.horizon;
    let trial = takeover_trial(program, &model, &scene, &arm, 3, horizon).unwrap();
    let shown = teacher::demonstrate(&arm, &scene, 3, horizon).unwrap();
    let execution = execute(&arm, scene.home(), &shown.poses, program.spec.dt).unwrap();
    let teachers = scene.check(&execution, &arm);
    assert!(teachers.success(), "{teachers}");
    assert_eq!(trial.report.success(), teachers.success());
    assert_criteria_within(&trial.report, &teachers, 1e-9);
    assert_eq!(trial.recognised, None);
    assert_eq!(trial.hindsight.len(), horizon);
}

/// The teacher's phases are its moves in order, each lasting about as long as the move; a
/// human-like demonstration may flow from the reach into the approach and from the release
/// into the return, which then carry the first one's label.
#[test]
fn the_teachers_phases_follow_its_moves() {
    let arm = Arm::baxter_right();
    let shown = teacher::demonstrate(&arm, &scene(), 3, 200).unwrap();
    assert_eq!(shown.phases.len(), 200);
    assert_eq!(shown.phases[0], 0);
    assert!(shown.phases.windows(2).all(|w| w[1] >= w[0]));
    // Of the nine phases (rest, reach, approach, grasp, turn, hold, release, return, rest)
    // only the approach and the return can be taken in by the move before.
    for phase in [0, 1, 4, 6, 8] {
        assert!(shown.phases.contains(&phase), "{phase}: {:?}", shown.phases);
    }
    assert_eq!(*shown.phases.last().unwrap(), 8);
    let turn = shown.phases.iter().filter(|&&p| p == 4).count();
    let rest = shown.phases.iter().filter(|&&p| p == 0).count();
    assert!(turn > 3 * rest, "turn {turn} steps, first rest {rest}");
}

/// A state stands for the phase it shares most steps with; a state on no path for none.
#[test]
fn a_state_stands_for_the_phase_it_shares_most_steps_with() {
    let trial = |hindsight: Vec<(usize, usize)>| TakeoverTrial {
        switch: 0,
        report: Report { criteria: vec![] },
        recognised: None,
        hindsight,
    };
    let a = trial(vec![(0, 0), (0, 0), (0, 1), (1, 1), (1, 2), (1, 2)]);
    let b = trial(vec![(0, 1), (1, 2), (1, 1)]);
    // State 0: phase 0 twice, phase 1 twice: the lower. State 1: phase 2 three times.
    assert_eq!(phase_of_states(3, &[&a, &b]), vec![Some(0), Some(2), None]);
}

/// The trials draw from streams of their own: one thread or two give the same rates.
#[test]
fn takeover_rates_do_not_depend_on_the_number_of_threads() {
    let (lowered, model) = valve_sim();
    let training: Vec<&Demonstration> = lowered
        .plan
        .with_role(&lowered.demonstrations, Role::Train)
        .unwrap()
        .into_iter()
        .map(|(_, demo)| demo)
        .collect();
    let range = TrialRange::of(lowered.program.scene.as_ref().unwrap(), &training).unwrap();
    let rates = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            takeover_rates(
                &lowered.program,
                &model,
                &shows(&lowered.program, &range, 12, 7),
                0,
                &mut |_| {},
            )
            .unwrap()
        })
    };
    let one = rates(1);
    assert_eq!(one, rates(2));
    assert!(one.success >= 0.9, "{one:?}");
    assert!(one.hindsight >= 0.8, "{one:?}");
}

/// Table I's rows share the takeover trials' teacher demonstrations across the tying
/// factors: each row equals the one its tying factor gives alone.
#[test]
fn shared_teacher_demonstrations_give_each_alphas_own_rates() {
    let (lowered, _) = valve_sim();
    let trials = taskc_eval::Trials {
        count: 6,
        takeover: true,
    };
    let alphas = [0.0, 1.0];
    let together = taskc_eval::evaluate(
        &lowered.plan,
        &lowered.program,
        &lowered.demonstrations,
        &alphas,
        trials,
    );
    for (alpha, row) in together {
        let alone = taskc_eval::evaluate_alpha(
            &lowered.plan,
            &lowered.program,
            &lowered.demonstrations,
            alpha,
            trials,
            &mut |_| {},
        )
        .unwrap();
        let row = row.unwrap();
        assert_eq!(row.success_takeover, alone.success_takeover, "{alpha}");
        assert_eq!(row.takeover_recognition, alone.takeover_recognition);
        assert_eq!(row.takeover_segmentation, alone.takeover_segmentation);
        assert_eq!(row.takeover_hindsight, alone.takeover_hindsight);
        assert!(row.success_takeover.is_some());
    }
}
