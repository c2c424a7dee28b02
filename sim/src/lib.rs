//! The bundled simulator (`taskc-sim`).
//!
//! It lets a compiled skill be executed and checked without a robot: the reproduced
//! end-effector trajectory is turned into joint motion of a model of the robot that recorded
//! the demonstrations, so that what is executed is bounded by what that robot can do.
//!
//! It knows nothing of learning or evaluation: `taskc-eval` reproduces a skill with the
//! runtime and hands the motion to [`execute`] and a [`scene`]'s check.
//!
//! - [`arm`]: Baxter's right arm ([`arm::Arm::baxter_right`]), calibrated against the
//!   recorded valve demonstrations, with forward kinematics, the geometric Jacobian and
//!   limit-respecting differential inverse kinematics;
//! - [`execute`]: a tool trajectory run through the arm's inverse kinematics;
//! - [`valve`]: the valve scene of Sec. IV-B, its contact rules, success check and teacher;
//! - [`pick_place`]: the pick-and-place scene of Sec. IV-C, likewise;
//! - [`teacher`]: scripted demonstrations with human-like variability, written by [`demo`];
//! - [`scene`]: a scene as a program's plan describes it, and the scenes' defaults;
//! - [`dance`]: the whole-body motion generator of Sec. IV-A's experiment;
//! - [`path`]: minimum-jerk segments and resampling; [`report`]: success reports.

#![forbid(unsafe_code)]

pub mod arm;
pub mod calibration;
pub mod dance;
pub mod demo;
pub mod execute;
pub mod path;
pub mod pick_place;
pub mod report;
pub mod scene;
pub mod style;
pub mod teacher;
pub mod valve;

pub use arm::{
    Arm, DOF, DhLink, IkError, IkSettings, IkSolution, JOINT_NAMES, Jacobian, JointLimits, Joints,
    Pose, TrackSettings, Tracking,
};

use thiserror::Error;

/// Every code the simulator's errors carry.
pub const CODES: &[&str] = &[
    "E0501", "E0502", "E0503", "E0504", "E0505", "E0506", "E0507",
];

/// Why the simulator could not execute or demonstrate a motion.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    #[error("the arm cannot execute the trajectory: {0}")]
    Kinematics(#[from] IkError),
    #[error("the trajectory is empty or its time step is not a positive number")]
    EmptyTrajectory,
    #[error(
        "the teacher's demonstration left its path by {worst:.4} m (limit {limit} m): the scene puts the motion beyond the arm"
    )]
    Infeasible { worst: f64, limit: f64 },
    #[error(
        "the scene drives a tool pose: the layout needs a 3-D position block (R3) and a quaternion block (quat)"
    )]
    Layout,
    #[error(
        "the task has {task} frames, but the scene gives {scene} (the handle at the initial and at the goal angle)"
    )]
    Frames { task: usize, scene: usize },
    #[error("the scene's geometry gives no valid frame pose: check its axis and radius")]
    Scene,
    #[error("{what} must be {expected}, not {found}")]
    Setting {
        what: &'static str,
        expected: &'static str,
        found: String,
    },
}

impl taskc_runtime::Coded for SimError {
    fn code(&self) -> &'static str {
        match self {
            SimError::Kinematics(_) => "E0501",
            SimError::EmptyTrajectory => "E0502",
            SimError::Infeasible { .. } => "E0503",
            SimError::Layout => "E0504",
            SimError::Frames { .. } => "E0505",
            SimError::Scene => "E0506",
            SimError::Setting { .. } => "E0507",
        }
    }

    fn subject(&self) -> taskc_runtime::Subject {
        use taskc_runtime::Subject;
        match self {
            SimError::Layout => Subject::section("state"),
            SimError::Frames { .. } => Subject::section("frame"),
            SimError::Setting { .. } => Subject::key("demos", "files"),
            _ => Subject::section("scene"),
        }
    }
}
