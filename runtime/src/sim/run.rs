//! A trained skill executed in its scene: the scene gives the situation (the task frames and
//! the tool at home, at rest), the skill reproduces a motion, the arm executes it and the
//! scene checks it.
//!
//! The scene's frames are the task's frames in order (frame 1 the handle at the initial
//! angle, frame 2 at the goal angle, Sec. IV-B), and the tool pose is read from the layout's
//! first 3-D Euclidean block (position) and its first quaternion block (orientation).

use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};

use crate::frames::{self, Frame, FramePoses};
use crate::hsmm::Hsmm;
use crate::layout::{Layout, Segment, Space};
use crate::plan::{Program, ScenePlan};
use crate::quat;
use crate::sim::SimError;
use crate::sim::arm::{Arm, Pose};
use crate::sim::execute::{Execution, execute};
use crate::sim::report::Report;
use crate::sim::valve::{Valve, ValveScene};
use crate::skill::{self, Reproduction, Situation};

/// A reproduction executed in the scene, and the scene's verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneRun {
    pub reproduction: Reproduction,
    pub execution: Execution,
    pub report: Report,
}

/// The valve scene a program's scene plan describes. A wheel whose axis differs from the
/// recorded one is grasped the same way relative to its axis.
pub fn valve_scene(plan: &ScenePlan) -> ValveScene {
    let ScenePlan::Valve {
        center,
        axis,
        radius,
        initial_angle,
        goal_angle,
        ..
    } = plan;
    let recorded = Valve::baxter();
    let axis = Vector3::from(*axis).normalize();
    let tilt = UnitQuaternion::rotation_between(&recorded.axis, &axis)
        .unwrap_or_else(UnitQuaternion::identity);
    let q = tilt.quaternion();
    let valve = Valve {
        centre: Vector3::from(*center),
        axis,
        zero: tilt * recorded.zero,
        radius: *radius,
        grasp_at_zero: quat::multiply([q.w, q.i, q.j, q.k], recorded.grasp_at_zero),
    };
    ValveScene {
        valve,
        goal_angle: *goal_angle,
        ..ValveScene::new(*initial_angle)
    }
}

/// Where the layout keeps the tool's position and orientation values.
fn tool_segments(layout: &Layout) -> Result<(Segment, Segment), SimError> {
    let segments = layout.segments();
    let find = |space: Space| {
        segments
            .iter()
            .find(|s| s.space == space && s.order == 0)
            .cloned()
    };
    match (find(Space::Euclidean(3)), find(Space::Quaternion)) {
        (Some(position), Some(orientation)) => Ok((position, orientation)),
        _ => Err(SimError::Layout),
    }
}

/// The situation of the scene: its frames and the tool at home, at rest.
pub fn situation(program: &Program, scene: &ValveScene, arm: &Arm) -> Result<Situation, SimError> {
    let (position, orientation) = tool_segments(&program.layout)?;
    if program.frames.len() != 2 {
        return Err(SimError::Frames {
            task: program.frames.len(),
            scene: 2,
        });
    }
    let frames = scene
        .frames()
        .iter()
        .map(|frame| {
            let p = frame.pose.position;
            frames::Pose::new([p.x, p.y, p.z], frame.pose.orientation)
                .map(|pose| FramePoses::Constant(Frame::new(pose)))
                .map_err(|_| SimError::Scene)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let home = scene.home_pose(arm);
    let mut start = DVector::zeros(program.layout.dim());
    start.rows_mut(position.offset, 3).copy_from(&home.position);
    for (i, value) in home.orientation.iter().enumerate() {
        start[orientation.offset + i] = *value;
    }
    Ok(Situation {
        frames,
        observed: vec![start],
    })
}

/// The tool poses of reproduced states (2n x T), quaternions renormalised.
pub fn tool_poses(layout: &Layout, states: &DMatrix<f64>) -> Result<Vec<Pose>, SimError> {
    let (position, orientation) = tool_segments(layout)?;
    Ok(states
        .column_iter()
        .map(|column| Pose {
            position: Vector3::new(
                column[position.offset],
                column[position.offset + 1],
                column[position.offset + 2],
            ),
            orientation: quat::normalize(std::array::from_fn(|i| column[orientation.offset + i])),
        })
        .collect())
}

/// Reproduces the skill in the valve scene over `horizon` steps, executes it and checks it.
pub fn run_valve(
    program: &Program,
    hsmm: &Hsmm,
    scene: &ValveScene,
    arm: &Arm,
    horizon: usize,
) -> Result<SceneRun, SimError> {
    let situation = situation(program, scene, arm)?;
    let reproduction = skill::reproduce(program, hsmm, &situation, horizon)
        .map_err(|error| SimError::Reproduction(error.to_string()))?;
    let poses = tool_poses(&program.layout, &reproduction.states)?;
    let execution = execute(arm, &scene.home, &poses, program.dt)?;
    let report = scene.check(&execution, arm);
    Ok(SceneRun {
        reproduction,
        execution,
        report,
    })
}

/// Success rates over random valve situations the skill was not shown: inside the range
/// of initial angles of the training demonstrations, and beyond it (up to 45 deg past
/// either end, half on each side).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuccessRates {
    pub inside: f64,
    pub beyond: f64,
    /// The training demonstrations' range of initial angles (rad).
    pub range: (f64, f64),
}

/// How far past the demonstrated range the "beyond" trials go (rad).
pub const BEYOND: f64 = std::f64::consts::FRAC_PI_4;

/// `trials` situations inside and `trials` beyond the range of initial angles of the
/// `training` demonstrations (read from their first frame, the handle at the start), drawn
/// from `seed`; a situation that cannot even be executed counts as a failure.
pub fn success_rates(
    program: &Program,
    hsmm: &Hsmm,
    plan: &ScenePlan,
    training: &[&crate::observations::Demonstration],
    trials: usize,
    seed: u64,
) -> Result<SuccessRates, SimError> {
    use rand::{RngExt, SeedableRng};
    let scene = valve_scene(plan);
    let angles: Vec<f64> = training
        .iter()
        .filter_map(|demo| demo.frames.first())
        .map(|frame| {
            scene
                .valve
                .angle_of(&Vector3::from(frame.at(0).pose.position))
        })
        .collect();
    let (low, high) = angles
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &a| {
            (lo.min(a), hi.max(a))
        });
    if angles.is_empty() || low.is_nan() || high.is_nan() {
        return Err(SimError::Setting {
            what: "the training demonstrations",
            expected: "at least one with frames",
            found: "none".into(),
        });
    }
    let arm = Arm::baxter_right();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut rate = |draw: &mut dyn FnMut(&mut rand_chacha::ChaCha8Rng) -> f64| {
        let mut successes = 0;
        for _ in 0..trials {
            let trial = ValveScene {
                initial_angle: draw(&mut rng),
                ..scene.clone()
            };
            let run = run_valve(program, hsmm, &trial, &arm, program.controller.horizon);
            successes += usize::from(run.is_ok_and(|run| run.report.success()));
        }
        successes as f64 / trials.max(1) as f64
    };
    let inside = rate(&mut |rng| rng.random_range(low..=high));
    let beyond = rate(&mut |rng| {
        let past = rng.random_range(0.0..BEYOND);
        if rng.random::<bool>() {
            high + past
        } else {
            low - past
        }
    });
    Ok(SuccessRates {
        inside,
        beyond,
        range: (low, high),
    })
}
