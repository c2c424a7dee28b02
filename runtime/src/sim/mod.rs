//! The bundled simulator.
//!
//! It lets a compiled skill be executed and checked without a robot: the reproduced
//! end-effector trajectory is turned into joint motion of a model of the robot that recorded
//! the demonstrations, so that what is executed is bounded by what that robot can do.
//!
//! This first piece is the arm: Baxter's right arm ([`arm::Arm::baxter_right`]), calibrated
//! against the recorded valve demonstrations, with forward kinematics, the geometric Jacobian
//! and limit-respecting differential inverse kinematics.

pub mod arm;

pub use arm::{
    Arm, DOF, DhLink, IkError, IkSettings, IkSolution, JOINT_NAMES, Jacobian, JointLimits, Joints,
    Pose, TrackSettings, Tracking,
};
