//! A 7-DOF arm with Baxter's kinematics: forward kinematics, the geometric Jacobian and
//! differential inverse kinematics that never commands a joint past its position or velocity
//! limit.
//!
//! Conventions: lengths in metres, angles in radians, quaternions `[w, x, y, z]` as in
//! [`crate::quat`]. Poses and velocities are expressed in the robot base frame, the frame of
//! the recorded demonstrations; the arm's kinematic chain starts at its mount in that frame.
//!
//! # How the inverse kinematics handles limits
//!
//! Every step solves the task `J dq = e` by damped least squares, `dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e`,
//! inside a box `lower <= dq <= upper` that keeps every joint within its position limits (and,
//! when tracking, within its velocity limit times the time step). When the solution leaves the
//! box, the joint that overshoots most is fixed at its bound, its contribution is removed from
//! the task and the remaining joints are solved again; this repeats until the step lies in the
//! box (at most 7 rounds). Unlike clamping the finished step, which changes the direction of
//! the motion, the remaining joints make up for the saturated one as far as they can. A small
//! optional secondary motion towards the middle of every joint's range is projected into the
//! null space of the free joints, so that the redundancy keeps the arm away from its limits
//! without disturbing the task.

use nalgebra::{
    Isometry3, Matrix6, Quaternion, SMatrix, SVector, Translation3, UnitQuaternion, Vector3,
    Vector6,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

use taskc_runtime::quat::{self, Quat};

/// Number of joints.
pub const DOF: usize = 7;

/// Joint angles (or joint steps, or joint velocities), in the order of [`JOINT_NAMES`].
pub type Joints = SVector<f64, DOF>;

/// The geometric Jacobian: rows 0..3 the linear velocity of the tool point, rows 3..6 the
/// angular velocity of the tool, both in the base frame, per unit velocity of each joint.
pub type Jacobian = SMatrix<f64, 6, DOF>;

/// Baxter's joint names, base to wrist, as in the recorded logs.
pub const JOINT_NAMES: [&str; DOF] = ["s0", "s1", "e0", "e1", "w0", "w1", "w2"];

/// One link in standard Denavit-Hartenberg form: joint angle `q` moves the next frame by
/// `Rz(q + offset) Tz(d) Tx(a) Rx(alpha)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhLink {
    pub d: f64,
    pub a: f64,
    pub alpha: f64,
    pub offset: f64,
}

impl DhLink {
    const fn new(d: f64, a: f64, alpha_deg: f64, offset_deg: f64) -> DhLink {
        DhLink {
            d,
            a,
            alpha: alpha_deg * std::f64::consts::PI / 180.0,
            offset: offset_deg * std::f64::consts::PI / 180.0,
        }
    }

    /// The transform from this link's input frame to its output frame at joint angle `q`.
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        let theta = q + self.offset;
        let (sin, cos) = theta.sin_cos();
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), self.alpha);
        Isometry3::from_parts(
            Translation3::new(self.a * cos, self.a * sin, self.d),
            rotation,
        )
    }
}

/// Baxter's published DH table, shoulder (s0) to wrist flange (w2). Fitting every `d`, `a` and
/// joint offset to the recorded valve logs moved none of them by more than 0.12 mm (or 0.3 mrad,
/// apart from w2's offset, which the tool position cannot see), so it is used as published.
pub const BAXTER_DH: [DhLink; DOF] = [
    DhLink::new(0.27035, 0.069, -90.0, 0.0),
    DhLink::new(0.0, 0.0, 90.0, 90.0),
    DhLink::new(0.36435, 0.069, -90.0, 0.0),
    DhLink::new(0.0, 0.0, 90.0, 0.0),
    DhLink::new(0.37429, 0.010, -90.0, 0.0),
    DhLink::new(0.0, 0.0, 90.0, 0.0),
    DhLink::new(0.229525, 0.0, 0.0, 0.0),
];

/// Baxter's joint position limits (rad), s0..w2. Every recorded valve log lies inside them.
/// W1's -1.5708 is the published figure, not π/2.
#[allow(clippy::approx_constant)]
pub const BAXTER_LOWER: [f64; DOF] = [-1.7017, -2.147, -3.0542, -0.05, -3.059, -1.5708, -3.059];
pub const BAXTER_UPPER: [f64; DOF] = [1.7017, 1.047, 3.0542, 2.618, 3.059, 2.094, 3.059];

/// Baxter's joint velocity limits (rad/s), s0..w2, as published for the robot and quoted in
/// the project's issue.
pub const BAXTER_VELOCITY: [f64; DOF] = [2.0, 2.0, 2.0, 2.0, 4.0, 4.0, 4.0];

/// Joint position limits `lower <= q <= upper` and speed limits `|dq/dt| <= velocity`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    pub lower: Joints,
    pub upper: Joints,
    pub velocity: Joints,
}

impl JointLimits {
    pub fn baxter() -> JointLimits {
        JointLimits {
            lower: Joints::from(BAXTER_LOWER),
            upper: Joints::from(BAXTER_UPPER),
            velocity: Joints::from(BAXTER_VELOCITY),
        }
    }

    /// The middle of every joint's range, where the secondary motion pulls the arm.
    pub fn middle(&self) -> Joints {
        (self.lower + self.upper) / 2.0
    }

    /// `q` with every joint moved into its range.
    pub fn clamp(&self, q: &Joints) -> Joints {
        Joints::from_fn(|i, _| q[i].clamp(self.lower[i], self.upper[i]))
    }

    /// Ok when every joint of `q` lies within its range; the first joint outside otherwise
    /// (also for a joint that is not a number).
    pub fn check(&self, q: &Joints) -> Result<(), IkError> {
        for i in 0..DOF {
            if !(self.lower[i] <= q[i] && q[i] <= self.upper[i]) {
                return Err(IkError::OutsideLimits {
                    joint: JOINT_NAMES[i],
                    value: q[i],
                    lower: self.lower[i],
                    upper: self.upper[i],
                });
            }
        }
        Ok(())
    }
}

/// The pose of the tool: position (m) and unit quaternion `[w, x, y, z]`, in the base frame.
/// `q` and `-q` are the same orientation; the sign [`Arm::forward`] returns is unspecified.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub position: Vector3<f64>,
    pub orientation: Quat,
}

impl Pose {
    pub fn from_isometry(isometry: &Isometry3<f64>) -> Pose {
        Pose {
            position: isometry.translation.vector,
            orientation: quat::from_unit(&isometry.rotation),
        }
    }

    /// The pose as a rigid transform; an error when it is not finite or its quaternion has no
    /// direction (a target given as an unnormalised quaternion is normalised).
    pub fn to_isometry(&self) -> Result<Isometry3<f64>, IkError> {
        let [w, x, y, z] = self.orientation;
        let finite = self
            .position
            .iter()
            .chain(&self.orientation)
            .all(|v| v.is_finite());
        let norm = (w * w + x * x + y * y + z * z).sqrt();
        if !finite || norm < 1e-9 {
            return Err(IkError::InvalidTarget);
        }
        let rotation = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        Ok(Isometry3::from_parts(self.position.into(), rotation))
    }
}

/// Why the inverse kinematics gave no configuration.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IkError {
    #[error(
        "the pose is unreachable: after {iterations} iterations the closest attempt left the \
         tool {position_error:.4} m and {angle_error:.4} rad from it; move the target into \
         the workspace, or give a seed closer to a solution or more restarts"
    )]
    Unreachable {
        position_error: f64,
        angle_error: f64,
        iterations: usize,
    },
    #[error("joint {joint} is at {value} rad, outside its limits [{lower}, {upper}]")]
    OutsideLimits {
        joint: &'static str,
        value: f64,
        lower: f64,
        upper: f64,
    },
    #[error("the target pose is not finite or its quaternion is zero")]
    InvalidTarget,
    #[error("invalid inverse kinematics settings: {0}")]
    InvalidSettings(&'static str),
}

/// Settings of [`Arm::solve`], the inverse kinematics of one pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSettings {
    /// Iteration budget of each descent.
    pub max_iterations: usize,
    /// Descents from random configurations tried after the one from the seed fails; a pose
    /// that none of them reaches is reported unreachable.
    pub restarts: usize,
    /// Seed of the random restart configurations, so that a solve is reproducible.
    pub restart_seed: u64,
    /// Reached when the tool point is this close to the target (m) ...
    pub position_tolerance: f64,
    /// ... and its orientation this close (rad).
    pub angle_tolerance: f64,
    /// λ of the damped least squares, in the units of the task (m, rad). It bounds the joint
    /// step near singularities; small values converge faster near the solution.
    pub damping: f64,
    /// Largest change of any joint in one iteration (rad): keeps each step in the region where
    /// the linearisation holds.
    pub max_step: f64,
    /// Fraction of the distance to the middle of the joint ranges moved per iteration in the
    /// null space of the task (0 = off, the default: with damping the null space is only
    /// approximate, and the pull slows the final convergence).
    pub centering: f64,
}

impl Default for IkSettings {
    fn default() -> IkSettings {
        IkSettings {
            max_iterations: 300,
            restarts: 20,
            restart_seed: 0,
            position_tolerance: 1e-5,
            angle_tolerance: 1e-4,
            damping: 0.002,
            max_step: 0.2,
            centering: 0.0,
        }
    }
}

impl IkSettings {
    fn validate(&self) -> Result<(), IkError> {
        if !(self.position_tolerance > 0.0 && self.angle_tolerance > 0.0) {
            return Err(IkError::InvalidSettings("tolerances must be above 0"));
        }
        validate_common(self.damping, self.centering)?;
        if !(self.max_step > 0.0 && self.max_step.is_finite()) {
            return Err(IkError::InvalidSettings(
                "max_step must be finite and above 0",
            ));
        }
        Ok(())
    }
}

/// Settings of [`Arm::track`], the differential inverse kinematics along a pose trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackSettings {
    /// Time between consecutive target poses (s): with the velocity limits it bounds how far
    /// each joint may move per sample.
    pub dt: f64,
    /// λ of the damped least squares (m, rad).
    pub damping: f64,
    /// Rate (1/s) at which the null-space motion pulls towards the middle of the joint ranges.
    pub centering: f64,
}

impl Default for TrackSettings {
    fn default() -> TrackSettings {
        TrackSettings {
            dt: 0.01,
            damping: 0.01,
            centering: 0.5,
        }
    }
}

impl TrackSettings {
    fn validate(&self) -> Result<(), IkError> {
        if !(self.dt > 0.0 && self.dt.is_finite()) {
            return Err(IkError::InvalidSettings("dt must be finite and above 0"));
        }
        validate_common(self.damping, self.centering * self.dt)
    }
}

/// The damping must be strictly positive: it keeps `J Jᵀ + λ² I` invertible at singularities.
fn validate_common(damping: f64, centering: f64) -> Result<(), IkError> {
    if !(damping > 0.0 && damping.is_finite()) {
        return Err(IkError::InvalidSettings(
            "damping must be finite and above 0",
        ));
    }
    if !(0.0..=1.0).contains(&centering) {
        return Err(IkError::InvalidSettings(
            "centering must be at least 0 and move at most the whole way per step",
        ));
    }
    Ok(())
}

/// A configuration that reaches a pose, and how closely.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    pub joints: Joints,
    pub position_error: f64,
    pub angle_error: f64,
    /// Iterations of all descents together.
    pub iterations: usize,
    /// Descents from random configurations it took (0 = reached from the seed).
    pub restarts: usize,
}

/// The joint trajectory that follows a pose trajectory: `joints[k]` is the configuration after
/// the step towards target `k`, and the errors are the distances to that target then.
#[derive(Debug, Clone, PartialEq)]
pub struct Tracking {
    pub joints: Vec<Joints>,
    /// The tool's pose at each of `joints`.
    pub poses: Vec<Pose>,
    pub position_errors: Vec<f64>,
    pub angle_errors: Vec<f64>,
}

/// A 7-DOF serial arm on a mount, with a tool point beyond its wrist flange.
#[derive(Debug, Clone, PartialEq)]
pub struct Arm {
    pub links: [DhLink; DOF],
    /// The pose of the first joint's frame (s0's axis is its z axis) in the base frame.
    pub mount: Isometry3<f64>,
    /// Distance of the tool point from the wrist flange, along the flange's z axis (m).
    pub tool_length: f64,
    pub limits: JointLimits,
}

impl Arm {
    /// An arm with Baxter's links and limits on the given mount and tool.
    pub fn baxter(mount: Isometry3<f64>, tool_length: f64) -> Arm {
        Arm {
            links: BAXTER_DH,
            mount,
            tool_length,
            limits: JointLimits::baxter(),
        }
    }

    /// Baxter's right arm, with the mount and tool that reproduce the recorded valve logs.
    ///
    /// The mount (translation and roll/pitch/yaw, `R = Rz(yaw) Ry(pitch) Rx(roll)`) and the tool
    /// length were identified by Levenberg-Marquardt least squares of the forward kinematics
    /// against the recorded tool positions of all 26,209 rows of the raw valve logs
    /// (`raw_demo_{1..8}_part{1,2}.csv`). The residual is 0.0066 mm mean, 0.018 mm max; the
    /// recorded orientations then agree to 0.004 deg without any tool rotation. Fitting the yaw
    /// alone leaves 0.53 mm mean (0.83 mm max) and 0.29 deg, so the small pitch (-0.29 deg) and
    /// roll (-0.02 deg) are kept. Freeing the tool's lateral offset changed nothing (< 0.03 mm).
    pub fn baxter_right() -> Arm {
        let rotation = UnitQuaternion::from_euler_angles(-0.000_423_3, -0.005_047_1, -0.787_475_4);
        let translation = Translation3::new(0.063_593_5, -0.259_362_7, 0.119_682_6);
        Arm::baxter(Isometry3::from_parts(translation, rotation), 0.204_047_0)
    }

    /// The frame of every joint (its axis is the frame's z axis) and the tool's frame, in the
    /// base frame.
    fn chain(&self, q: &Joints) -> ([Isometry3<f64>; DOF], Isometry3<f64>) {
        let mut frame = self.mount;
        let mut joints = [Isometry3::identity(); DOF];
        for (i, link) in self.links.iter().enumerate() {
            joints[i] = frame;
            frame *= link.transform(q[i]);
        }
        (
            joints,
            frame * Translation3::new(0.0, 0.0, self.tool_length),
        )
    }

    /// The tool's pose in the base frame.
    pub fn tool_frame(&self, q: &Joints) -> Isometry3<f64> {
        self.chain(q).1
    }

    /// Forward kinematics: the tool's pose at joint angles `q`.
    pub fn forward(&self, q: &Joints) -> Pose {
        Pose::from_isometry(&self.tool_frame(q))
    }

    /// The geometric Jacobian at `q` (see [`Jacobian`]): revolute joint i adds the angular
    /// velocity `z_i` and moves the tool point by `z_i × (p_tool - p_i)`.
    pub fn jacobian(&self, q: &Joints) -> Jacobian {
        let (joints, tool) = self.chain(q);
        jacobian_of(&joints, &tool)
    }

    /// The inverse kinematics of one pose: iterates limit-respecting damped least squares
    /// steps from `seed` (which must lie within the joint limits). A descent that stalls in a
    /// local minimum (typically with joints against their limits) is restarted from
    /// configurations drawn at random within the limits, deterministically from
    /// `settings.restart_seed`. The result never leaves the limits; a pose not reached within
    /// the tolerances by any attempt is an [`IkError::Unreachable`] with the error of the
    /// closest attempt, never an approximation.
    pub fn solve(
        &self,
        target: &Pose,
        seed: &Joints,
        settings: &IkSettings,
    ) -> Result<IkSolution, IkError> {
        settings.validate()?;
        let target = target.to_isometry()?;
        self.limits.check(seed)?;
        let mut rng = ChaCha8Rng::seed_from_u64(settings.restart_seed);
        let mut start = *seed;
        let mut iterations = 0;
        let mut closest: Option<Descent> = None;
        for restarts in 0..=settings.restarts {
            let descent = self.descend(&target, &start, settings);
            iterations += descent.iterations;
            if descent.reached(settings) {
                return Ok(IkSolution {
                    joints: descent.joints,
                    position_error: descent.position_error,
                    angle_error: descent.angle_error,
                    iterations,
                    restarts,
                });
            }
            if closest
                .as_ref()
                .is_none_or(|c| descent.distance() < c.distance())
            {
                closest = Some(descent);
            }
            start = self.random_joints(&mut rng);
        }
        let (position_error, angle_error) = closest
            .map(|c| (c.position_error, c.angle_error))
            .unwrap_or((f64::NAN, f64::NAN));
        Err(IkError::Unreachable {
            position_error,
            angle_error,
            iterations,
        })
    }

    /// One descent from `start`: it ends when the target is reached, when the error has not
    /// shrunk by 1 % in [`STALL_ITERATIONS`] iterations, or after the iteration budget.
    fn descend(&self, target: &Isometry3<f64>, start: &Joints, settings: &IkSettings) -> Descent {
        let middle = self.limits.middle();
        let mut q = *start;
        let mut best = f64::INFINITY;
        let mut since_best = 0;
        let mut iteration = 0;
        loop {
            let error = pose_error(target, &self.tool_frame(&q));
            let (position_error, angle_error) = split_norms(&error);
            let descent = Descent {
                joints: q,
                position_error,
                angle_error,
                iterations: iteration,
            };
            let norm = error.norm();
            if norm < 0.99 * best {
                best = norm;
                since_best = 0;
            } else {
                since_best += 1;
            }
            if descent.reached(settings)
                || iteration == settings.max_iterations
                || since_best > STALL_ITERATIONS
            {
                return descent;
            }
            let lower = self.limits.lower - q;
            let upper = self.limits.upper - q;
            let secondary = (middle - q) * settings.centering;
            let step = bounded_step(
                &self.jacobian(&q),
                &error,
                (&lower, &upper),
                settings.damping,
                &secondary,
            );
            q = self.limits.clamp(&(q + shrink(step, settings.max_step)));
            iteration += 1;
        }
    }

    /// A configuration drawn uniformly within the joint limits.
    fn random_joints(&self, rng: &mut ChaCha8Rng) -> Joints {
        Joints::from_fn(|i, _| {
            let (lower, upper) = (self.limits.lower[i], self.limits.upper[i]);
            lower + (upper - lower) * rng.random::<f64>()
        })
    }

    /// Differential inverse kinematics along a pose trajectory sampled every `settings.dt`,
    /// starting at `start` (within the limits). Each sample takes one damped least squares
    /// step towards the next target, bounded so that no joint passes its position limit or
    /// moves faster than its velocity limit. Where the trajectory asks for more than the arm
    /// can do the arm lags behind, which the returned errors show; it is not an error.
    pub fn track(
        &self,
        targets: &[Pose],
        start: &Joints,
        settings: &TrackSettings,
    ) -> Result<Tracking, IkError> {
        settings.validate()?;
        self.limits.check(start)?;
        let targets: Vec<Isometry3<f64>> = targets
            .iter()
            .map(Pose::to_isometry)
            .collect::<Result<_, _>>()?;
        let middle = self.limits.middle();
        let reach = self.limits.velocity * settings.dt;
        let mut q = *start;
        let mut tracking = Tracking {
            joints: Vec::with_capacity(targets.len()),
            poses: Vec::with_capacity(targets.len()),
            position_errors: Vec::with_capacity(targets.len()),
            angle_errors: Vec::with_capacity(targets.len()),
        };
        // One pass down the chain per step: the frames at the new configuration give the
        // error reached for this target, the error towards the next and the next Jacobian.
        let (mut joints, mut tool) = self.chain(&q);
        for target in &targets {
            let error = pose_error(target, &tool);
            let lower = (self.limits.lower - q).sup(&-reach);
            let upper = (self.limits.upper - q).inf(&reach);
            let secondary = (middle - q) * (settings.centering * settings.dt);
            let step = bounded_step(
                &jacobian_of(&joints, &tool),
                &error,
                (&lower, &upper),
                settings.damping,
                &secondary,
            );
            q = self.limits.clamp(&(q + step));
            (joints, tool) = self.chain(&q);
            let (position_error, angle_error) = split_norms(&pose_error(target, &tool));
            tracking.joints.push(q);
            tracking.poses.push(Pose::from_isometry(&tool));
            tracking.position_errors.push(position_error);
            tracking.angle_errors.push(angle_error);
        }
        Ok(tracking)
    }
}

/// The geometric Jacobian from the joint frames and the tool frame of [`Arm::chain`].
fn jacobian_of(joints: &[Isometry3<f64>; DOF], tool: &Isometry3<f64>) -> Jacobian {
    let tip = tool.translation.vector;
    let mut jacobian = Jacobian::zeros();
    for (i, frame) in joints.iter().enumerate() {
        let axis = frame.rotation * Vector3::z();
        let linear = axis.cross(&(tip - frame.translation.vector));
        jacobian.fixed_view_mut::<3, 1>(0, i).copy_from(&linear);
        jacobian.fixed_view_mut::<3, 1>(3, i).copy_from(&axis);
    }
    jacobian
}

/// Iterations without a 1 % reduction of the pose error after which a descent is taken to be
/// stuck in a local minimum. Far from singularities a descent shrinks the error by much more
/// than that per iteration.
const STALL_ITERATIONS: usize = 30;

/// Where one descent of [`Arm::solve`] ended.
struct Descent {
    joints: Joints,
    position_error: f64,
    angle_error: f64,
    iterations: usize,
}

impl Descent {
    fn reached(&self, settings: &IkSettings) -> bool {
        self.position_error <= settings.position_tolerance
            && self.angle_error <= settings.angle_tolerance
    }

    /// Metres plus radians: only used to pick the closest failed attempt to report.
    fn distance(&self) -> f64 {
        self.position_error + self.angle_error
    }
}

/// The twist that moves `current` onto `target` in one unit of time: the position difference
/// and the rotation vector of `R_target R_currentᵀ`, both in the base frame, as the Jacobian's
/// rows are.
pub fn pose_error(target: &Isometry3<f64>, current: &Isometry3<f64>) -> Vector6<f64> {
    let position = target.translation.vector - current.translation.vector;
    let rotation = rotation_vector(&(target.rotation * current.rotation.inverse()));
    Vector6::new(
        position.x, position.y, position.z, rotation.x, rotation.y, rotation.z,
    )
}

/// Axis times angle, angle in [0, π]: the shorter of the two rotations `q` and `-q` stand for.
fn rotation_vector(rotation: &UnitQuaternion<f64>) -> Vector3<f64> {
    let q = rotation.quaternion();
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let sin_half = v.norm();
    if sin_half < 1e-12 {
        return v * 2.0;
    }
    v * (2.0 * sin_half.atan2(w) / sin_half)
}

/// The position error (m) and angle error (rad) of a pose error.
fn split_norms(error: &Vector6<f64>) -> (f64, f64) {
    (
        error.fixed_rows::<3>(0).norm(),
        error.fixed_rows::<3>(3).norm(),
    )
}

/// `step` scaled down uniformly so that no joint moves more than `max_step`: the direction is
/// kept, and the scaled step stays inside any box around 0 that held the original.
fn shrink(step: Joints, max_step: f64) -> Joints {
    let largest = step.amax();
    if largest > max_step {
        step * (max_step / largest)
    } else {
        step
    }
}

/// The joint step that best achieves the task step `task` within `lower <= dq <= upper`
/// (each interval must contain 0), with the `secondary` joint motion in the task's null space.
/// Joints that would leave the box are fixed at their bound one at a time, the one that
/// overshoots most first, and the rest re-solved for what is left of the task.
fn bounded_step(
    jacobian: &Jacobian,
    task: &Vector6<f64>,
    (lower, upper): (&Joints, &Joints),
    damping: f64,
    secondary: &Joints,
) -> Joints {
    let mut fixed = [false; DOF];
    let mut fixed_step = Joints::zeros();
    loop {
        let free = Joints::from_fn(|i, _| if fixed[i] { 0.0 } else { 1.0 });
        let free_jacobian = Jacobian::from_fn(|row, col| jacobian[(row, col)] * free[col]);
        let remaining = task - jacobian * fixed_step;
        let free_step = damped_solve(
            &free_jacobian,
            &remaining,
            damping,
            &secondary.component_mul(&free),
        );
        let step = fixed_step + free_step;
        match worst_violation(&step, lower, upper) {
            Some(i) if !fixed[i] => {
                fixed[i] = true;
                fixed_step[i] = step[i].clamp(lower[i], upper[i]);
            }
            _ => return Joints::from_fn(|i, _| step[i].clamp(lower[i], upper[i])),
        }
    }
}

/// The joint outside its bounds by the largest amount, if any.
fn worst_violation(step: &Joints, lower: &Joints, upper: &Joints) -> Option<usize> {
    let mut worst = None;
    let mut largest = 0.0;
    for i in 0..DOF {
        let excess = (lower[i] - step[i]).max(step[i] - upper[i]);
        if excess > largest {
            largest = excess;
            worst = Some(i);
        }
    }
    worst
}

/// Damped least squares with a null-space motion: `Jᵀ y + (z - Jᵀ A⁻¹ J z)` with
/// `A = J Jᵀ + λ² I` and `y = A⁻¹ e`. `A` is positive definite for λ > 0; were it not
/// numerically, no step is taken rather than a wild one.
fn damped_solve(
    jacobian: &Jacobian,
    task: &Vector6<f64>,
    damping: f64,
    secondary: &Joints,
) -> Joints {
    let gram = jacobian * jacobian.transpose() + Matrix6::identity() * (damping * damping);
    let Some(cholesky) = gram.cholesky() else {
        return Joints::zeros();
    };
    let primary = jacobian.transpose() * cholesky.solve(task);
    let projected = jacobian.transpose() * cholesky.solve(&(jacobian * secondary));
    primary + secondary - projected
}
