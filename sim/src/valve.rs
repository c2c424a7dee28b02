//! The valve scene of Sec. IV-B: a wheel with a handle on its rim, grasped by the end
//! effector and turned from its initial angle to the open (goal) angle.
//!
//! The geometry is that of the paper's recordings, read off the bundled demonstrations: the
//! observed handle poses of the eight demonstrations lie on a circle of radius 0.18 m about
//! an axis along the base frame's y axis through (0.59, -1.085, 0.26) m, and the grasp
//! orientation turns rigidly with the wheel (the frame of the 90 deg demonstration is the
//! goal frame turned by 90 deg about that axis, to a few degrees). Angle 0 is the open
//! position, where every demonstration ends.
//!
//! The contact rules: the handle is grasped when the tool comes within the grasp
//! tolerances of it; while grasped, the wheel turns with the tool (the handle follows the
//! tool's angle about the axis) until the tool pulls off the wheel along its axis by more
//! than the release distance, which releases it, or strays across the wheel's plane from
//! the rim by more than the slip distance, which loses it. Frame 1 of the task is the handle's pose at the initial
//! angle, frame 2 at the goal angle.

use nalgebra::{UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::SimError;
use crate::arm::{Arm, IkSettings, Joints, Pose};
use crate::demo::FramePose;
use crate::execute::Execution;
use crate::path::{Move, Segment, Step};
use crate::report::{Criterion, Report};
use crate::style::{Draw, Human, Jitter};
use taskc_runtime::quat::{self, Quat};

/// The wheel: its centre, axis, radius and the tool orientation that holds the handle at
/// angle 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Valve {
    pub centre: Vector3<f64>,
    /// Unit axis; angles turn about it by the right-hand rule.
    pub axis: Vector3<f64>,
    /// Unit direction from the centre to the handle at angle 0, perpendicular to the axis.
    pub zero: Vector3<f64>,
    pub radius: f64,
    pub grasp_at_zero: Quat,
}

impl Valve {
    /// The valve of the paper's recordings, in Baxter's base frame.
    pub fn baxter() -> Valve {
        Valve {
            centre: Vector3::new(0.59, -1.085, 0.26),
            axis: Vector3::y(),
            zero: Vector3::x(),
            radius: 0.18,
            grasp_at_zero: quat::normalize([0.7259, 0.6845, 0.0333, 0.0585]),
        }
    }

    /// The rotation of the wheel by `angle` (rad) about its axis.
    pub fn turn(&self, angle: f64) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(self.axis), angle)
    }

    /// The pose that grasps the handle when the wheel is at `angle`.
    pub fn handle(&self, angle: f64) -> Pose {
        let turn = self.turn(angle);
        let q = quat::from_unit(&turn);
        Pose {
            position: self.centre + turn * (self.zero * self.radius),
            orientation: quat::multiply(q, self.grasp_at_zero),
        }
    }

    /// The angle of `point` about the axis, in (-π, π].
    pub fn angle_of(&self, point: &Vector3<f64>) -> f64 {
        let offset = point - self.centre;
        let across = self.axis.cross(&self.zero);
        offset.dot(&across).atan2(offset.dot(&self.zero))
    }

    /// How far `point` is from the handle's circle (the rim at the point's own angle).
    pub fn distance_from_rim(&self, point: &Vector3<f64>) -> f64 {
        (point - self.handle(self.angle_of(point)).position).norm()
    }

    /// How far `point` is from the wheel's plane, along the axis (m).
    pub fn distance_from_plane(&self, point: &Vector3<f64>) -> f64 {
        (point - self.centre).dot(&self.axis).abs()
    }

    /// How far `point` is from the rim within the wheel's plane (m).
    pub fn distance_across_plane(&self, point: &Vector3<f64>) -> f64 {
        let offset = point - self.centre;
        let in_plane = offset - self.axis * offset.dot(&self.axis);
        (in_plane.norm() - self.radius).abs()
    }
}

/// Tolerances of the contact rules and the success check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// The tool grasps the handle within this distance (m) ...
    pub grasp_distance: f64,
    /// ... and this orientation error (rad).
    pub grasp_angle: f64,
    /// A grasped handle is released when the tool pulls off it along the axis by more than
    /// this (m) ...
    pub release_distance: f64,
    /// ... or slips off it when the tool strays across the wheel's plane further than this
    /// from the rim (m): the grasp is compliant, as the robot's arm was.
    pub slip_distance: f64,
    /// Success: the wheel ends within this angle of the goal (rad) ...
    pub goal_angle: f64,
    /// ... and the tool ends within this distance of home (m).
    pub home_distance: f64,
    /// The executed path may leave the commanded one by at most this much (m).
    pub tracking: f64,
}

impl Default for Tolerances {
    fn default() -> Tolerances {
        Tolerances {
            grasp_distance: 0.02,
            grasp_angle: 20f64.to_radians(),
            release_distance: 0.04,
            slip_distance: 0.06,
            goal_angle: 5f64.to_radians(),
            home_distance: 0.03,
            tracking: 0.01,
        }
    }
}

/// One valve situation: the wheel at its initial angle, the goal angle, the arm's home.
#[derive(Debug, Clone, PartialEq)]
pub struct ValveScene {
    pub valve: Valve,
    pub initial_angle: f64,
    pub goal_angle: f64,
    /// The arm's joints at home, where every motion starts and should end.
    pub home: Joints,
    pub tolerances: Tolerances,
}

/// The arm's home: a configuration that puts the tool at the first row of bundled
/// demonstration 1, where the recorded motions start (the raw joint logs begin later, at the
/// handle), found by the arm's inverse kinematics from the first logged configuration.
pub const BAXTER_HOME: [f64; 7] = [
    0.745548, -0.692183, -0.178694, 2.194318, 1.472894, -1.348253, -2.036801,
];

/// The paper's protocol: initial angles (deg) of demonstrations 1 to 8.
pub const PAPER_ANGLES: [f64; 8] = [180.0, 135.0, 90.0, 45.0, 157.5, 112.5, 67.5, 22.5];

impl ValveScene {
    /// The recorded valve at `initial_angle` (rad), to be opened to angle 0.
    pub fn new(initial_angle: f64) -> ValveScene {
        ValveScene {
            valve: Valve::baxter(),
            initial_angle,
            goal_angle: 0.0,
            home: Joints::from(BAXTER_HOME),
            tolerances: Tolerances::default(),
        }
    }

    /// The task frames: the handle at the initial angle and at the goal angle.
    pub fn frames(&self) -> Vec<FramePose> {
        vec![
            FramePose {
                name: "valve_start".into(),
                pose: self.valve.handle(self.initial_angle),
            },
            FramePose {
                name: "valve_goal".into(),
                pose: self.valve.handle(self.goal_angle),
            },
        ]
    }

    /// The tool's pose at home.
    pub fn home_pose(&self, arm: &Arm) -> Pose {
        arm.forward(&self.home)
    }

    /// The teacher's demonstration: from home to a point before the handle, onto the
    /// handle, around the axis to the goal angle, away from the rim and home, each move
    /// timed by the variation's factor, the grasp point and the points before and after it
    /// moved by its offsets, with or without a stop at those points and within the turn.
    /// The approach comes along the axis from the robot's side.
    ///
    /// The move from home to the point before the handle is made in joint space, as a
    /// robot's point-to-point moves are: the straight line between two configurations never
    /// leaves the joint limits, while a straight line in Cartesian space with the shorter
    /// rotation can ask the wrist to turn past its limit.
    pub fn teacher_moves(&self, arm: &Arm, variation: &Variation) -> Result<Vec<Step>, SimError> {
        let grasp = variation.apply(&self.valve.handle(self.initial_angle));
        let approach = 0.08 * self.valve.axis;
        let before = offset(&grasp, approach + variation.before);
        let turn = self.goal_angle - self.initial_angle;
        let turned = rotate_about(&self.valve, &grasp, turn);
        let after = offset(&turned, approach + self.pull_off(&turned, &variation.after));
        // Home is a position: the hand goes back with the wrist as the turn left it, as the
        // recorded demonstrations do; unwinding a half turn on the way would leave the
        // direction of the unwinding to the reproduction's interpolation of quaternions.
        let back = Pose {
            position: self.home_pose(arm).position,
            orientation: after.orientation,
        };
        let timing = |i: usize, seconds: f64| seconds * variation.timing[i];
        let mut steps = vec![Step::new(0, Move::Joints(self.home, timing(0, 0.5)))];
        steps.extend(self.reach(arm, variation, &before, &grasp)?);
        steps.push(Step::new(
            3,
            Move::Path(Segment::hold(grasp, timing(3, 1.5))),
        ));
        steps.extend(self.turn(variation, &grasp, turn));
        steps.push(Step::new(
            5,
            Move::Path(Segment::hold(turned, timing(5, 1.0))),
        ));
        steps.extend(retreat(variation, [turned, after, back]));
        steps.push(Step::new(
            8,
            Move::Path(Segment::hold(back, timing(8, 0.5))),
        ));
        Ok(steps)
    }

    /// From home to the point before the handle (in joint space) and onto the handle:
    /// two moves with a stop between, or one through both.
    fn reach(
        &self,
        arm: &Arm,
        variation: &Variation,
        before: &Pose,
        grasp: &Pose,
    ) -> Result<Vec<Step>, SimError> {
        let timing = |i: usize, seconds: f64| seconds * variation.timing[i];
        let reach = arm
            .solve(before, &self.home, &IkSettings::default())?
            .joints;
        if variation.stop_before_grasp {
            return Ok(vec![
                Step::new(1, Move::Joints(reach, timing(1, 4.0))),
                Step::new(
                    2,
                    Move::Path(Segment::line(*before, *grasp, timing(2, 2.0))),
                ),
            ]);
        }
        let at_grasp = arm.solve(grasp, &reach, &IkSettings::default())?.joints;
        let seconds = timing(1, 4.0) + timing(2, 2.0);
        Ok(vec![Step::new(
            1,
            Move::Via(vec![reach, at_grasp], seconds),
        )])
    }

    /// The turn of the grasped handle about the axis by `turn`, in one move or with a stop
    /// within it.
    fn turn(&self, variation: &Variation, grasp: &Pose, turn: f64) -> Vec<Step> {
        let [base, per_half_turn] = variation.turn_seconds;
        let seconds =
            variation.timing[4] * (base + per_half_turn * turn.abs() / std::f64::consts::PI);
        let arc = |from: f64, to: f64, seconds: f64| {
            let (valve, grasp) = (self.valve.clone(), *grasp);
            let at = move |s: f64| rotate_about(&valve, &grasp, (from + s * (to - from)) * turn);
            Step::new(
                4,
                Move::Path(Segment {
                    duration: seconds,
                    at: Box::new(at),
                }),
            )
        };
        match variation.turn_stop {
            None => vec![arc(0.0, 1.0, seconds)],
            Some((at, pause)) => {
                let paused = rotate_about(&self.valve, grasp, at * turn);
                vec![
                    arc(0.0, at, seconds * at),
                    Step::new(4, Move::Path(Segment::hold(paused, pause))),
                    arc(at, 1.0, seconds * (1.0 - at)),
                ]
            }
        }
    }

    /// The offset `by` of the point the tool pulls off the wheel to, kept to the axis and
    /// the radius through `pose`: a sideways pull while the handle is still held would turn
    /// the wheel on.
    fn pull_off(&self, pose: &Pose, by: &Vector3<f64>) -> Vector3<f64> {
        let axis = self.valve.axis;
        let offset = pose.position - self.valve.centre;
        let radial = (offset - axis * offset.dot(&axis)).normalize();
        axis * by.dot(&axis) + radial * by.dot(&radial)
    }

    /// The success check of an executed motion, criterion by criterion.
    pub fn check(&self, execution: &Execution, arm: &Arm) -> Report {
        let tolerances = &self.tolerances;
        let contact = self.contact(&execution.poses);
        let home = self.home_pose(arm).position;
        let end = execution.poses.last().map_or(home, |pose| pose.position);
        let turned_error = (contact.angle - self.goal_angle).abs();
        Report {
            criteria: vec![
                Criterion::at_most(
                    "tracked",
                    execution.worst_position_error,
                    tolerances.tracking,
                    "m",
                ),
                Criterion::within(
                    "grasped",
                    contact.grasped_at.is_some(),
                    contact.closest_approach,
                    tolerances.grasp_distance,
                    "m",
                ),
                Criterion::within(
                    "turned",
                    contact.grasped_at.is_some(),
                    turned_error.to_degrees(),
                    tolerances.goal_angle.to_degrees(),
                    "deg",
                ),
                Criterion::at_least(
                    "released",
                    contact.released_at.is_some(),
                    contact.final_rim_distance,
                    tolerances.release_distance,
                    "m",
                ),
                Criterion::at_most("home", (end - home).norm(), tolerances.home_distance, "m"),
            ],
        }
    }

    /// Runs the contact rules along the executed tool poses.
    pub fn contact(&self, poses: &[Pose]) -> Contact {
        let tolerances = &self.tolerances;
        let mut contact = Contact {
            angle: self.initial_angle,
            grasped_at: None,
            released_at: None,
            closest_approach: f64::INFINITY,
            final_rim_distance: 0.0,
        };
        for (k, pose) in poses.iter().enumerate() {
            let handle = self.valve.handle(contact.angle);
            let distance = (pose.position - handle.position).norm();
            match (contact.grasped_at, contact.released_at) {
                (None, _) => {
                    contact.closest_approach = contact.closest_approach.min(distance);
                    let angle = quat::angle_between(pose.orientation, handle.orientation);
                    if distance <= tolerances.grasp_distance && angle <= tolerances.grasp_angle {
                        contact.grasped_at = Some(k);
                    }
                }
                (Some(_), None) => {
                    contact.closest_approach = contact.closest_approach.min(distance);
                    let pulled = self.valve.distance_from_plane(&pose.position);
                    let slipped = self.valve.distance_across_plane(&pose.position);
                    if pulled > tolerances.release_distance || slipped > tolerances.slip_distance {
                        contact.released_at = Some(k);
                    } else {
                        let step = wrap(self.valve.angle_of(&pose.position) - contact.angle);
                        contact.angle += step;
                    }
                }
                (Some(_), Some(_)) => {}
            }
        }
        if let Some(last) = poses.last() {
            contact.final_rim_distance =
                (last.position - self.valve.handle(contact.angle).position).norm();
        }
        contact
    }
}

/// What the contact rules saw along a motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// The wheel's angle at the end (rad).
    pub angle: f64,
    /// The step at which the handle was grasped, and released.
    pub grasped_at: Option<usize>,
    pub released_at: Option<usize>,
    /// The tool's closest distance to the handle until it let go (m).
    pub closest_approach: f64,
    /// The tool's distance from the handle at the end (m).
    pub final_rim_distance: f64,
}

/// The teacher's variability for one demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct Variation {
    /// A factor of each move's nominal duration: rest, reach, approach, grasp, turn, hold,
    /// release, return, rest.
    pub timing: [f64; 9],
    /// The grasp point's offset from the handle, in the handle's frame (m) ...
    pub position: Vector3<f64>,
    /// ... and a small rotation vector (rad) applied to the grasp orientation in that frame.
    pub rotation: Vector3<f64>,
    /// The offset of the point before the handle, where the approach begins (m) ...
    pub before: Vector3<f64>,
    /// ... and of the point the tool pulls off the wheel to (only along the axis and the
    /// radius count).
    pub after: Vector3<f64>,
    /// Whether the hand stops between the reach and the approach, and between the release
    /// and the return (otherwise it flows through the point between).
    pub stop_before_grasp: bool,
    pub stop_after_release: bool,
    /// The turn's nominal duration: seconds, and seconds per half turn.
    pub turn_seconds: [f64; 2],
    /// A stop within the turn: at this fraction of it, for this many seconds.
    pub turn_stop: Option<(f64, f64)>,
    /// The recording's noise.
    pub jitter: Jitter,
}

impl Variation {
    /// None: every move at its nominal duration, the exact handle pose, a stop at every via
    /// point, no noise.
    pub fn none() -> Variation {
        Variation {
            timing: [1.0; 9],
            position: Vector3::zeros(),
            rotation: Vector3::zeros(),
            before: Vector3::zeros(),
            after: Vector3::zeros(),
            stop_before_grasp: true,
            stop_after_release: true,
            turn_seconds: [2.0, 5.0],
            turn_stop: None,
            jitter: Jitter::none(),
        }
    }

    /// The scripted teacher's: timing within ±`timing` of nominal, position noise of
    /// `millimetres` per axis and orientation noise of `degrees` per axis, drawn uniformly
    /// from `seed`.
    pub fn random(seed: u64, timing: f64, millimetres: f64, degrees: f64) -> Variation {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut spread = |scale: f64| scale * rng.random_range(-1.0..1.0);
        Variation {
            timing: std::array::from_fn(|_| 1.0 + spread(timing)),
            position: Vector3::from_fn(|_, _| spread(millimetres * 1e-3)),
            rotation: Vector3::from_fn(|_, _| spread(degrees.to_radians())),
            ..Variation::none()
        }
    }

    /// The human-like teacher's, drawn from `seed` with the statistics of `human`: each
    /// phase's duration, the grasp's bias and spread, the via points' spread, the stops and
    /// the recording's jitter.
    pub fn human(seed: u64, human: &Human) -> Variation {
        let mut draw = Draw::new(seed);
        let go = draw.duration(&human.go) / 6.0;
        let retreat = draw.duration(&human.retreat) / 6.0;
        let timing = [
            draw.duration(&human.rest_start) / 0.5,
            go,
            go,
            draw.duration(&human.grasp) / 1.5,
            draw.duration(&human.turn),
            draw.duration(&human.hold) / 1.0,
            retreat,
            retreat,
            draw.duration(&human.rest_end) / 0.5,
        ];
        let (position, rotation) = draw.grasp(human);
        Variation {
            timing,
            position,
            rotation,
            before: draw.normal3(human.via),
            after: draw.normal3(human.via),
            stop_before_grasp: draw.chance(human.stop_go),
            stop_after_release: draw.chance(human.stop_retreat),
            turn_seconds: human.turn_seconds,
            turn_stop: draw.chance(human.stop_turn).then(|| {
                (
                    draw.uniform(0.3, 0.7),
                    draw.uniform_of(human.turn_stop_seconds),
                )
            }),
            jitter: Jitter::human(seed, human),
        }
    }

    /// `pose` moved by this variation's grasp offset, in the pose's own frame.
    fn apply(&self, pose: &Pose) -> Pose {
        let noise = quat::from_unit(&UnitQuaternion::from_scaled_axis(self.rotation));
        Pose {
            position: pose.position + quat::rotation_matrix(pose.orientation) * self.position,
            orientation: quat::multiply(pose.orientation, noise),
        }
    }
}

/// Off the wheel from `turned` to `after` and home to `back`: two moves with a stop
/// between, or one through both.
fn retreat(variation: &Variation, [turned, after, back]: [Pose; 3]) -> Vec<Step> {
    let timing = |i: usize, seconds: f64| seconds * variation.timing[i];
    if variation.stop_after_release {
        return vec![
            Step::new(6, Move::Path(Segment::line(turned, after, timing(6, 2.0)))),
            Step::new(7, Move::Path(Segment::line(after, back, timing(7, 4.0)))),
        ];
    }
    let seconds = timing(6, 2.0) + timing(7, 4.0);
    vec![Step::new(
        6,
        Move::Path(Segment::polyline(vec![turned, after, back], seconds)),
    )]
}

/// `pose` turned with the wheel by `angle` about the valve's axis.
fn rotate_about(valve: &Valve, pose: &Pose, angle: f64) -> Pose {
    let turn = valve.turn(angle);
    let q = quat::from_unit(&turn);
    Pose {
        position: valve.centre + turn * (pose.position - valve.centre),
        orientation: quat::multiply(q, pose.orientation),
    }
}

fn offset(pose: &Pose, by: Vector3<f64>) -> Pose {
    Pose {
        position: pose.position + by,
        orientation: pose.orientation,
    }
}

/// `angle` into (-π, π].
fn wrap(angle: f64) -> f64 {
    let turned = angle.rem_euclid(std::f64::consts::TAU);
    if turned > std::f64::consts::PI {
        turned - std::f64::consts::TAU
    } else {
        turned
    }
}
