//! A trained skill executed in its scene: the scene gives the situation (the task frames and
//! the tool at home, at rest), the skill reproduces a motion, the arm executes it and the
//! scene checks it; and the success rates over random situations.

use nalgebra::{DVector, Vector3};
use taskc_runtime::frames::{self, Frame, FramePoses};
use taskc_runtime::observations::Demonstration;
use taskc_runtime::plan::{Program, ScenePlan};
use taskc_runtime::skill::Learned;
use taskc_runtime::skill::{self, Reproduction, Situation};
use taskc_sim::SimError;
use taskc_sim::arm::Arm;
use taskc_sim::execute::{Execution, execute};
use taskc_sim::pick_place::ObjectRanges;
use taskc_sim::report::Report;
use taskc_sim::scene::{Scene, tool_poses, tool_segments};
use taskc_sim::valve::ValveScene;

use crate::EvalError;

/// A reproduction executed in the scene, and the scene's verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneRun {
    pub reproduction: Reproduction,
    pub execution: Execution,
    pub report: Report,
}

/// The situation of the scene: its frames and the tool at home, at rest.
pub fn situation(program: &Program, scene: &Scene, arm: &Arm) -> Result<Situation, SimError> {
    let (position, orientation) = tool_segments(&program.spec.layout)?;
    let scene_frames = scene.frames();
    if program.spec.frames.len() != scene_frames.len() {
        return Err(SimError::Frames {
            task: program.spec.frames.len(),
            scene: scene_frames.len(),
        });
    }
    let frames = scene_frames
        .iter()
        .map(|frame| {
            let p = frame.pose.position;
            frames::Pose::new([p.x, p.y, p.z], frame.pose.orientation)
                .map(|pose| FramePoses::Constant(Frame::new(pose)))
                .map_err(|_| SimError::Scene)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let home = arm.forward(scene.home());
    let mut start = DVector::zeros(program.spec.layout.dim());
    start.rows_mut(position.offset, 3).copy_from(&home.position);
    for (i, value) in home.orientation.iter().enumerate() {
        start[orientation.offset + i] = *value;
    }
    Ok(Situation {
        frames,
        observed: vec![start],
    })
}

/// Reproduces the skill in the scene over `horizon` steps, executes it and checks it.
pub fn run_scene(
    program: &Program,
    model: &Learned,
    scene: &Scene,
    arm: &Arm,
    horizon: usize,
) -> Result<SceneRun, EvalError> {
    let situation = situation(program, scene, arm)?;
    let reproduction = skill::reproduce(program, model, &situation, horizon)?;
    let poses = tool_poses(&program.spec.layout, &reproduction.states)?;
    let execution = execute(arm, scene.home(), &poses, program.spec.dt)?;
    let report = scene.check(&execution, arm);
    Ok(SceneRun {
        reproduction,
        execution,
        report,
    })
}

/// Success rates over random situations the skill was not shown: inside the range of the
/// training demonstrations' situations, and beyond it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuccessRates {
    pub inside: f64,
    pub beyond: f64,
    /// The training demonstrations' range of the varied quantity: the valve's initial angle
    /// (rad), or the obstacle's height (m).
    pub range: (f64, f64),
}

/// How far past the demonstrated range the "beyond" trials go: 45 deg of valve angle, 6 cm
/// of obstacle height (half of them on each side).
pub const BEYOND_ANGLE: f64 = std::f64::consts::FRAC_PI_4;
pub const BEYOND_HEIGHT: f64 = 0.06;

/// `trials` situations inside and `trials` beyond the range of the `training`
/// demonstrations, drawn from `seed`: for the valve its initial angle (read from frame 1,
/// the handle at the start); for the pick-and-place the obstacle's height (frame 2's height
/// above frame 1's, the box's top above the table), with the object moved and turned within
/// the training demonstrations' range of its pose (frame 1) in both cases. A situation that
/// cannot even be executed counts as a failure.
pub fn success_rates(
    program: &Program,
    model: &Learned,
    plan: &ScenePlan,
    training: &[&Demonstration],
    trials: usize,
    seed: u64,
    on_trial: &mut dyn FnMut(usize),
) -> Result<SuccessRates, SimError> {
    use rand::{RngExt, SeedableRng};
    let scene = Scene::from_plan(plan);
    let situations: Vec<(f64, [f64; 3])> = training
        .iter()
        .filter_map(|demo| demonstrated(&scene, demo))
        .collect();
    let values: Vec<f64> = situations.iter().map(|(value, _)| *value).collect();
    let offsets: Vec<[f64; 3]> = situations.iter().map(|(_, offset)| *offset).collect();
    let (low, high) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &a| {
            (lo.min(a), hi.max(a))
        });
    if values.is_empty() || low.is_nan() || high.is_nan() {
        return Err(SimError::Setting {
            what: "the training demonstrations",
            expected: "at least one with the scene's frames",
            found: "none".into(),
        });
    }
    let objects = ObjectRanges::spanning(&offsets);
    let arm = Arm::baxter_right();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let beyond_by = match scene {
        Scene::Valve(_) => BEYOND_ANGLE,
        Scene::PickPlace(_) => BEYOND_HEIGHT,
    };
    let mut done = 0;
    let mut rate = |beyond: bool| {
        let mut successes = 0;
        for _ in 0..trials {
            done += 1;
            on_trial(done);
            let value = if beyond {
                let past = rng.random_range(0.0..beyond_by);
                if rng.random::<bool>() {
                    high + past
                } else {
                    low - past
                }
            } else {
                rng.random_range(low..=high)
            };
            let trial = match &scene {
                Scene::Valve(valve) => Scene::Valve(ValveScene {
                    initial_angle: value,
                    ..valve.clone()
                }),
                Scene::PickPlace(nominal) => Scene::PickPlace(
                    nominal
                        .with_height(value.max(0.01))
                        .moved(&mut rng, &objects),
                ),
            };
            let run = run_scene(program, model, &trial, &arm, program.controller.horizon);
            successes += usize::from(run.is_ok_and(|run| run.report.success()));
        }
        successes as f64 / trials.max(1) as f64
    };
    let inside = rate(false);
    let beyond = rate(true);
    Ok(SuccessRates {
        inside,
        beyond,
        range: (low, high),
    })
}

/// The situation a demonstration shows, read from its frames' first poses: the varied
/// quantity (the valve's initial angle, or the obstacle's height above the table) and the
/// object's offset `[x, y, yaw]` from the scene's (zero for the valve).
fn demonstrated(scene: &Scene, demo: &Demonstration) -> Option<(f64, [f64; 3])> {
    let pose = |i: usize| demo.frames.get(i).and_then(|frame| frame.at(0).pose());
    match scene {
        Scene::Valve(valve) => {
            let handle = Vector3::from(pose(0)?.position());
            Some((valve.valve.angle_of(&handle), [0.0; 3]))
        }
        Scene::PickPlace(nominal) => {
            let (object, obstacle) = (pose(0)?, pose(1)?);
            let [w, _, _, z] = object.quat();
            let offset = [
                object.position()[0] - nominal.object.x,
                object.position()[1] - nominal.object.y,
                wrapped(2.0 * z.atan2(w) - nominal.object_yaw),
            ];
            Some((obstacle.position()[2] - object.position()[2], offset))
        }
    }
}

/// An angle in (-pi, pi].
fn wrapped(angle: f64) -> f64 {
    angle.sin().atan2(angle.cos())
}
