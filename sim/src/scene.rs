//! A scene of the simulator as a program's scene plan describes it, the defaults a task
//! file's `scene` section starts from, and where a layout keeps the tool's pose.
//!
//! The scene's frames are the task's frames in order (for the valve frame 1 the handle at the
//! initial angle and frame 2 at the goal angle, Sec. IV-B; for the pick-and-place the object
//! and the obstacle, Sec. IV-C), and the tool pose is read from the layout's first 3-D
//! Euclidean block (position) and its first quaternion block (orientation).

use nalgebra::{DMatrix, UnitQuaternion, Vector3};
use taskc_runtime::layout::{Layout, Segment, Space};
use taskc_runtime::plan::ScenePlan;
use taskc_runtime::quat;

use crate::SimError;
use crate::arm::{Arm, Joints, Pose};
use crate::demo::FramePose;
use crate::execute::Execution;
use crate::pick_place::PickPlaceScene;
use crate::report::Report;
use crate::valve::{Valve, ValveScene};

/// The kinds of scene the simulator has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Valve,
    PickPlace,
}

/// The scene of a kind with every parameter at the bundled default (the recorded valve, or
/// the paper's pick-and-place table), seed 0: what a task file's `scene` section starts from.
/// This is the one place the defaults live; the compiler reads them here.
pub fn defaults(kind: Kind) -> ScenePlan {
    match kind {
        Kind::Valve => {
            let valve = Valve::baxter();
            ScenePlan::Valve {
                center: valve.centre.into(),
                axis: valve.axis.into(),
                radius: valve.radius,
                initial_angle: std::f64::consts::FRAC_PI_2,
                goal_angle: 0.0,
                seed: 0,
            }
        }
        Kind::PickPlace => {
            let scene = PickPlaceScene::new();
            ScenePlan::PickPlace {
                object: scene.object.into(),
                object_yaw: scene.object_yaw,
                obstacle: scene.obstacle.into(),
                obstacle_size: scene.obstacle_size.into(),
                target: scene.target.into(),
                seed: 0,
            }
        }
    }
}

/// A scene of the simulator, as a program's scene plan describes it.
#[derive(Debug, Clone, PartialEq)]
pub enum Scene {
    Valve(ValveScene),
    PickPlace(PickPlaceScene),
}

/// Why a scene cannot start from another initial angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InitialAngleError {
    /// The scene is the pick-and-place, which has no valve.
    NoValve,
    /// The angle (degrees) is not a number.
    NotFinite(f64),
}

impl InitialAngleError {
    /// The message, naming the setting as the caller calls it (`--initial-angle`,
    /// `initial_angle`).
    pub fn message(&self, setting: &str) -> String {
        match self {
            InitialAngleError::NoValve => format!(
                "{setting} sets the valve's angle, but this task's scene is the pick-and-place"
            ),
            InitialAngleError::NotFinite(degrees) => {
                format!("{setting} is {degrees}, but must be a number of degrees")
            }
        }
    }
}

impl Scene {
    /// The scene with the valve at `degrees` instead of its own initial angle.
    pub fn with_initial_angle(mut self, degrees: f64) -> Result<Scene, InitialAngleError> {
        let Scene::Valve(valve) = &mut self else {
            return Err(InitialAngleError::NoValve);
        };
        if !degrees.is_finite() {
            return Err(InitialAngleError::NotFinite(degrees));
        }
        valve.initial_angle = degrees.to_radians();
        Ok(self)
    }

    pub fn from_plan(plan: &ScenePlan) -> Scene {
        match plan {
            ScenePlan::Valve {
                center,
                axis,
                radius,
                initial_angle,
                goal_angle,
                ..
            } => Scene::Valve(valve_scene(
                center,
                axis,
                *radius,
                *initial_angle,
                *goal_angle,
            )),
            ScenePlan::PickPlace {
                object,
                object_yaw,
                obstacle,
                obstacle_size,
                target,
                ..
            } => Scene::PickPlace(PickPlaceScene {
                object: Vector3::from(*object),
                object_yaw: *object_yaw,
                obstacle: Vector3::from(*obstacle),
                obstacle_size: Vector3::from(*obstacle_size),
                target: Vector3::from(*target),
                ..PickPlaceScene::new()
            }),
        }
    }

    pub fn frames(&self) -> Vec<FramePose> {
        match self {
            Scene::Valve(scene) => scene.frames(),
            Scene::PickPlace(scene) => scene.frames(),
        }
    }

    pub fn home(&self) -> &Joints {
        match self {
            Scene::Valve(scene) => &scene.home,
            Scene::PickPlace(scene) => &scene.home,
        }
    }

    pub fn check(&self, execution: &Execution, arm: &Arm) -> Report {
        match self {
            Scene::Valve(scene) => scene.check(execution, arm),
            Scene::PickPlace(scene) => scene.check(execution),
        }
    }

    /// One line on the situation.
    pub fn describe(&self) -> String {
        match self {
            Scene::Valve(scene) => format!(
                "valve from {} deg to {} deg",
                scene.initial_angle.to_degrees(),
                scene.goal_angle.to_degrees()
            ),
            Scene::PickPlace(scene) => format!(
                "pick and place: object at ({:.3}, {:.3}) m turned {:.1} deg, obstacle {:.3} m high",
                scene.object.x,
                scene.object.y,
                scene.object_yaw.to_degrees(),
                scene.obstacle_size.z
            ),
        }
    }
}

/// The valve scene of a plan's parameters. A wheel whose axis differs from the recorded one
/// is grasped the same way relative to its axis.
fn valve_scene(
    center: &[f64; 3],
    axis: &[f64; 3],
    radius: f64,
    initial_angle: f64,
    goal_angle: f64,
) -> ValveScene {
    let recorded = Valve::baxter();
    let axis = Vector3::from(*axis).normalize();
    let tilt = UnitQuaternion::rotation_between(&recorded.axis, &axis)
        .unwrap_or_else(UnitQuaternion::identity);
    let q = quat::from_unit(&tilt);
    let valve = Valve {
        centre: Vector3::from(*center),
        axis,
        zero: tilt * recorded.zero,
        radius,
        grasp_at_zero: quat::multiply(q, recorded.grasp_at_zero),
    };
    ValveScene {
        valve,
        goal_angle,
        ..ValveScene::new(initial_angle)
    }
}

/// Where the layout keeps the tool's position and orientation values.
pub fn tool_segments(layout: &Layout) -> Result<(Segment, Segment), SimError> {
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
