//! Executing a tool trajectory on the simulated arm: the inverse kinematics of its first
//! pose from the scene's home configuration, then differential inverse kinematics along
//! the rest, at a rate fine enough for the linearisation (at most 10 ms per step).

use crate::SimError;
use crate::arm::{Arm, IkSettings, Joints, Pose, TrackSettings};
use crate::path;

/// The longest step the tracking takes (s); coarser trajectories are interpolated.
pub const TRACKING_STEP: f64 = 0.01;

/// What the arm did: joints and tool poses at every tracking step, and how far the tool
/// strayed from the commanded trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Execution {
    pub dt: f64,
    pub joints: Vec<Joints>,
    pub poses: Vec<Pose>,
    pub worst_position_error: f64,
    pub worst_angle_error: f64,
}

/// Executes `poses`, sampled every `dt` seconds, starting from the configuration nearest
/// `seed` that reaches the first pose.
pub fn execute(arm: &Arm, seed: &Joints, poses: &[Pose], dt: f64) -> Result<Execution, SimError> {
    if poses.is_empty() || !(dt > 0.0 && dt.is_finite()) {
        return Err(SimError::EmptyTrajectory);
    }
    let start = arm.solve(&poses[0], seed, &IkSettings::default())?.joints;
    let factor = (dt / TRACKING_STEP).ceil().max(1.0) as usize;
    let fine = path::resample(poses, (poses.len() - 1) * factor + 1);
    let step = dt / factor as f64;
    let settings = TrackSettings {
        dt: step,
        ..TrackSettings::default()
    };
    let tracking = arm.track(&fine[1..], &start, &settings)?;
    let mut joints = Vec::with_capacity(fine.len());
    joints.push(start);
    joints.extend(tracking.joints);
    let mut executed = Vec::with_capacity(fine.len());
    executed.push(arm.forward(&start));
    executed.extend(tracking.poses);
    Ok(Execution {
        dt: step,
        joints,
        poses: executed,
        worst_position_error: tracking.position_errors.iter().copied().fold(0.0, f64::max),
        worst_angle_error: tracking.angle_errors.iter().copied().fold(0.0, f64::max),
    })
}
