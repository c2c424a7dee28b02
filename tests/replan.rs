//! The replanning loop of a control loop (`skill::Replanner`): each plan equals the fresh
//! reproduction of the same motion so far, and what cannot be observed is refused.

use std::path::Path;

use taskc_compiler::{FsLoader, Lowered, compile_path};
use taskc_runtime::skill::{self, Learned, Replanner, RunError};

fn valve() -> (Lowered, Learned) {
    let lowered = compile_path(Path::new("tasks/valve.task"), &FsLoader)
        .expect("bundled task")
        .lowered
        .expect("the task lowers");
    let model = skill::train(&lowered.plan, &lowered.demonstrations, None)
        .expect("training runs")
        .model;
    (lowered, model)
}

/// Fed demonstration 5 step by step, the replanner plans what `reproduce` plans from the
/// same first steps: the same states, the same forward variable, the same motion.
#[test]
fn each_plan_is_the_fresh_reproduction_of_the_motion_so_far() {
    let (lowered, model) = valve();
    let demo = &lowered.demonstrations[&5];
    let horizon = demo.trajectory.ncols();
    let program = &lowered.program;
    let mut replanner =
        Replanner::new(program, &model, skill::situation_of(demo, 1), horizon).unwrap();
    for t in 1..horizon {
        if [1, 2, 37, 120, horizon - 1].contains(&t) {
            let fresh =
                skill::reproduce(program, &model, &skill::situation_of(demo, t), horizon).unwrap();
            let planned = replanner.plan().unwrap();
            assert_eq!(planned.plan.states, fresh.plan.states, "step {t}");
            assert_eq!(planned.observed, t);
            let occupancy = (&planned.plan.occupancy - &fresh.plan.occupancy).amax();
            let states = (&planned.states - &fresh.states).amax();
            assert!(
                occupancy < 1e-12 && states < 1e-12,
                "step {t}: {occupancy} {states}"
            );
        }
        if t + 1 < horizon {
            replanner
                .observe(demo.trajectory.column(t).into_owned())
                .unwrap();
        }
    }
}

/// A state of the wrong length, or one more than the horizon leaves room to plan for, is
/// refused with the error `reproduce` gives, and the replanner goes on.
#[test]
fn what_cannot_be_observed_is_refused() {
    let (lowered, model) = valve();
    let demo = &lowered.demonstrations[&5];
    let program = &lowered.program;
    let mut replanner = Replanner::new(program, &model, skill::situation_of(demo, 1), 3).unwrap();
    let short = demo.trajectory.column(0).rows(0, 3).into_owned();
    assert!(matches!(
        replanner.observe(short),
        Err(RunError::State {
            expected: 14,
            found: 3
        })
    ));
    replanner
        .observe(demo.trajectory.column(1).into_owned())
        .unwrap();
    assert!(matches!(
        replanner.observe(demo.trajectory.column(2).into_owned()),
        Err(RunError::Horizon { .. })
    ));
    assert_eq!(replanner.observed(), 2);
    assert!(replanner.plan().is_ok());
}

/// The frames' poses between the first step and the current one are never read: the
/// observed steps are weighed by the first poses and tracking starts at the current step.
/// A situation whose frames wander over those steps reproduces exactly as one whose frames
/// hold still there, and one whose frames move after the current step does not.
#[test]
fn frames_between_the_first_and_the_current_step_are_not_read() {
    use taskc_runtime::frames::{Frame, FramePoses, Pose};
    let (lowered, model) = valve();
    let demo = &lowered.demonstrations[&5];
    let horizon = demo.trajectory.ncols();
    let program = &lowered.program;
    let observed = 40;
    let held = skill::situation_of(demo, observed);
    let first: Vec<Frame> = held
        .frames
        .iter()
        .map(|poses| poses.at(0).clone())
        .collect();
    let elsewhere = |t: usize| -> Frame {
        let pose = Pose::new(
            [0.01 * t as f64, -0.02, 0.03 * (t % 3) as f64],
            [1.0, 0.0, 0.0, 0.0],
        );
        Frame::new(pose.unwrap())
    };
    let wandering = |until: usize| -> Vec<FramePoses> {
        first
            .iter()
            .map(|frame| {
                FramePoses::Varying(
                    (0..horizon)
                        .map(|t| {
                            if t > 0 && t < until {
                                elsewhere(t)
                            } else {
                                frame.clone()
                            }
                        })
                        .collect(),
                )
            })
            .collect()
    };
    let reproduce = |frames: Vec<FramePoses>| {
        let situation = skill::Situation {
            frames,
            observed: held.observed.clone(),
        };
        skill::reproduce(program, &model, &situation, horizon).unwrap()
    };
    let still = skill::reproduce(program, &model, &held, horizon).unwrap();
    assert_eq!(reproduce(wandering(observed - 1)), still);
    assert_ne!(reproduce(wandering(observed + 5)).states, still.states);
}
