//! The pick-and-place scene of Sec. IV-C: an object on a table, an obstacle box between it
//! and a target cross; the tool picks the object by suction, carries it over the box and
//! places it on the cross.
//!
//! The task frames are those of the paper: frame 1 the object's pose (its position and yaw),
//! frame 2 the obstacle (`A = I`, `b` the centre of its top face), so that the height of the
//! box moves the part of the motion that passes over it.
//!
//! The contact rules: the suction cup picks the object when the tool comes within the grasp
//! tolerance of it, pointing down; the object then moves with the tool until the tool, having
//! lifted it, comes back down to within the release height of the table, where it is put
//! down. The success check: picked, the whole path clear of the box by the tool's radius
//! (the object hangs at the tool), and the object placed within 2 cm of the target.

use nalgebra::{UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::SimError;
use crate::arm::{Arm, IkSettings, Joints, Pose};
use crate::demo::FramePose;
use crate::execute::Execution;
use crate::path::{Move, Segment, Step};
use crate::report::{Criterion, Report};
use crate::style::{Draw, Human, Jitter, Spread};
use taskc_runtime::quat::{self, Quat};

/// How long the teacher keeps the tool still on the object and on the target (s): the
/// suction cup needs the time to seal and to let go, and a learned skill needs the pause
/// to come all the way down.
pub const HOLD: f64 = 2.0;

/// The height above the object and above the target (m) from which the teacher comes
/// down slowly.
pub const APPROACH: f64 = 0.05;

/// One pick-and-place situation (metres, radians, Baxter's base frame).
#[derive(Debug, Clone, PartialEq)]
pub struct PickPlaceScene {
    /// The object's centre on the table, and its yaw.
    pub object: Vector3<f64>,
    pub object_yaw: f64,
    /// The centre of the obstacle box's top face, and its size `[x, y, z]`.
    pub obstacle: Vector3<f64>,
    pub obstacle_size: Vector3<f64>,
    /// Where the object should be put down.
    pub target: Vector3<f64>,
    pub home: Joints,
    pub tolerances: Tolerances,
}

/// Tolerances of the contact rules and the success check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// The suction cup holds the object when the tool is this close to it (m) ...
    pub grasp_distance: f64,
    /// ... and points down to within this angle (rad).
    pub grasp_angle: f64,
    /// A carried object is put down when the tool comes this close to the table height (m),
    /// after lifting it by at least `lift`.
    pub release_height: f64,
    pub lift: f64,
    /// The tool's radius: the path must keep this far from the box (m).
    pub tool_radius: f64,
    /// Success: the object ends this close to the target (m), and the motion this close to
    /// the commanded one (m).
    pub placed: f64,
    pub tracking: f64,
}

impl Default for Tolerances {
    fn default() -> Tolerances {
        Tolerances {
            grasp_distance: 0.02,
            grasp_angle: 20f64.to_radians(),
            release_height: 0.01,
            lift: 0.05,
            tool_radius: 0.03,
            placed: 0.02,
            tracking: 0.01,
        }
    }
}

/// The arm's home for this scene: the tool 0.37 m above the table over the object's
/// nominal place, pointing down, every joint well inside its limits (found by the arm's
/// inverse kinematics).
pub const PICK_PLACE_HOME: [f64; 7] = [
    0.560887, -1.609473, 0.157480, 1.783757, 0.009851, 1.399566, -0.070931,
];

/// The paper's protocol: the obstacle's height (m) in demonstrations 1 to 8, moved up in
/// successive demonstrations, and small changes of the object's pose.
pub const PAPER_HEIGHTS: [f64; 8] = [0.06, 0.08, 0.10, 0.12, 0.14, 0.16, 0.18, 0.20];

/// The object's offset on the table `[x, y]` (m) and yaw (deg) in demonstrations 1 to 8 of
/// the paper's protocol, which does not list them. The odd (training) demonstrations take
/// four corners of the ±4 cm, ±30 deg range with no correlation between the three, the even
/// (test) ones lie inside it: testing interpolates in the object's pose, and in the height
/// of every box but the last (20 cm, beyond the 18 cm of demonstration 7).
pub const PAPER_OBJECTS: [[f64; 3]; 8] = [
    [-0.04, -0.04, -30.0],
    [0.02, -0.01, -15.0],
    [0.04, 0.04, -30.0],
    [-0.01, 0.02, 20.0],
    [0.04, -0.04, 30.0],
    [-0.02, -0.02, 5.0],
    [-0.04, 0.04, 30.0],
    [0.01, 0.03, -10.0],
];

/// How far the object is moved from its nominal pose in the demonstrations and in
/// `eval --trials`: ±4 cm on the table in x and y, ±30 deg of yaw.
pub const OBJECT_SHIFT: f64 = 0.04;
pub const OBJECT_TURN_DEG: f64 = 30.0;

/// Ranges of the object's offset from its nominal pose (m, m, rad), for drawing situations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectRanges {
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub yaw: (f64, f64),
}

impl ObjectRanges {
    /// The whole range of the protocol.
    pub fn protocol() -> ObjectRanges {
        let turn = OBJECT_TURN_DEG.to_radians();
        ObjectRanges {
            x: (-OBJECT_SHIFT, OBJECT_SHIFT),
            y: (-OBJECT_SHIFT, OBJECT_SHIFT),
            yaw: (-turn, turn),
        }
    }

    /// The smallest ranges that hold every offset of `offsets` (`[x, y, yaw]`).
    pub fn spanning(offsets: &[[f64; 3]]) -> ObjectRanges {
        let span = |i: usize| {
            offsets
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), offset| {
                    (lo.min(offset[i]), hi.max(offset[i]))
                })
        };
        ObjectRanges {
            x: span(0),
            y: span(1),
            yaw: span(2),
        }
    }
}

impl PickPlaceScene {
    /// The scene of `tasks/pick_place.task`: the object in front of the robot on its right,
    /// the box beyond it and the cross beyond the box, on a table 0.12 m below the base
    /// frame's origin, all within the right arm's reach with the tool pointing down.
    pub fn new() -> PickPlaceScene {
        PickPlaceScene {
            object: Vector3::new(0.55, -0.3, -0.12),
            object_yaw: 0.0,
            obstacle: Vector3::new(0.55, -0.55, -0.02),
            obstacle_size: Vector3::new(0.2, 0.1, 0.1),
            target: Vector3::new(0.55, -0.8, -0.12),
            home: Joints::from(PICK_PLACE_HOME),
            tolerances: Tolerances::default(),
        }
    }

    /// The scene with a box of `height` standing on the table.
    pub fn with_height(&self, height: f64) -> PickPlaceScene {
        let table = self.object.z;
        PickPlaceScene {
            obstacle: Vector3::new(self.obstacle.x, self.obstacle.y, table + height),
            obstacle_size: Vector3::new(self.obstacle_size.x, self.obstacle_size.y, height),
            ..self.clone()
        }
    }

    /// The scene with the object moved by `[x, y]` (m) on the table and turned by `yaw`
    /// (rad) from this scene's pose.
    pub fn with_object(&self, offset: [f64; 3]) -> PickPlaceScene {
        let mut scene = self.clone();
        scene.object.x += offset[0];
        scene.object.y += offset[1];
        scene.object_yaw += offset[2];
        scene
    }

    /// The object's offset `[x, y, yaw]` from `nominal`'s.
    pub fn object_offset(&self, nominal: &PickPlaceScene) -> [f64; 3] {
        [
            self.object.x - nominal.object.x,
            self.object.y - nominal.object.y,
            self.object_yaw - nominal.object_yaw,
        ]
    }

    /// The scene with the object moved and turned within `ranges`, drawn from `rng`: the
    /// variation of the protocol (with [`ObjectRanges::protocol`]) and of `eval --trials`.
    pub fn moved(&self, rng: &mut ChaCha8Rng, ranges: &ObjectRanges) -> PickPlaceScene {
        let mut draw = |(low, high): (f64, f64)| {
            if low < high {
                rng.random_range(low..high)
            } else {
                low
            }
        };
        let offset = [draw(ranges.x), draw(ranges.y), draw(ranges.yaw)];
        self.with_object(offset)
    }

    /// The tool pointing down, turned by `yaw` about the vertical. (Of the two ways to
    /// point down with the same yaw, this one leaves the last wrist joint mid-range.)
    pub fn down(yaw: f64) -> Quat {
        quat::from_unit(
            &(UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
                * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI)),
        )
    }

    /// The task frames: the object's pose, and the obstacle's top centre with no rotation.
    pub fn frames(&self) -> Vec<FramePose> {
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.object_yaw);
        let q = quat::from_unit(&yaw);
        vec![
            FramePose {
                name: "object".into(),
                pose: Pose {
                    position: self.object,
                    orientation: q,
                },
            },
            FramePose {
                name: "obstacle".into(),
                pose: Pose {
                    position: self.obstacle,
                    orientation: quat::IDENTITY,
                },
            },
        ]
    }

    pub fn home_pose(&self, arm: &Arm) -> Pose {
        arm.forward(&self.home)
    }

    /// The scripted demonstration: from home to above the object, down onto it, up above
    /// the box with a margin, across to above the target, down onto the cross and up again.
    /// The moves from home and across are made in joint space (see the valve's teacher):
    /// a straight line at the height of the highest boxes runs the wrist into its limits.
    pub fn teacher_moves(&self, arm: &Arm, variation: &Variation) -> Result<Vec<Step>, SimError> {
        let down = Self::down(self.object_yaw);
        let at = |p: Vector3<f64>| Pose {
            position: p,
            orientation: down,
        };
        let grasp = at(self.object + variation.grasp);
        let clearance = self.obstacle.z + 0.12 + variation.clearance;
        let above = |point: &Vector3<f64>, via: &Vector3<f64>| {
            at(Vector3::new(point.x + via.x, point.y + via.y, clearance))
        };
        let above_object = above(&grasp.position, &variation.via[0]);
        let place = at(self.target + variation.place);
        let above_target = above(&place.position, &variation.via[2]);
        let reach = arm
            .solve(&above_object, &self.home, &IkSettings::default())?
            .joints;
        // Over the box by way of the point above its centre, so that the joint-space moves
        // stay short and close to straight.
        let over = above(&self.obstacle, &variation.via[1]);
        let over = arm.solve(&over, &reach, &IkSettings::default())?.joints;
        let across = arm
            .solve(&above_target, &over, &IkSettings::default())?
            .joints;
        // The last few centimetres down to the object and to the target are a slow approach
        // from a point straight above them, as a careful operator does.
        let pre_grasp = at(grasp.position + Vector3::z() * APPROACH);
        let pre_place = at(place.position + Vector3::z() * APPROACH);
        let timing = |i: usize, seconds: f64| seconds * variation.timing[i];
        Ok(vec![
            Step::new(0, Move::Joints(self.home, timing(0, 0.5))),
            Step::new(1, Move::Joints(reach, timing(1, 3.0))),
            Step::new(
                2,
                Move::Path(Segment::line(above_object, pre_grasp, timing(2, 1.5))),
            ),
            Step::new(
                3,
                Move::Path(Segment::line(pre_grasp, grasp, timing(3, 1.5))),
            ),
            Step::new(4, Move::Path(Segment::hold(grasp, timing(4, HOLD)))),
            Step::new(
                5,
                Move::Path(Segment::line(grasp, above_object, timing(5, 2.0))),
            ),
            Step::new(6, Move::Joints(over, timing(6, 2.5))),
            Step::new(7, Move::Joints(across, timing(7, 2.5))),
            Step::new(
                8,
                Move::Path(Segment::line(above_target, pre_place, timing(8, 1.5))),
            ),
            Step::new(
                9,
                Move::Path(Segment::line(pre_place, place, timing(9, 1.5))),
            ),
            Step::new(10, Move::Path(Segment::hold(place, timing(10, HOLD)))),
            Step::new(
                11,
                Move::Path(Segment::line(place, above_target, timing(11, 1.5))),
            ),
        ])
    }

    /// Runs the contact rules along the executed tool poses.
    pub fn contact(&self, poses: &[Pose]) -> Contact {
        let tolerances = &self.tolerances;
        let down = Self::down(self.object_yaw);
        let table = self.object.z;
        let mut contact = Contact {
            object: self.object,
            picked_at: None,
            placed_at: None,
            closest_approach: f64::INFINITY,
            clearance: f64::INFINITY,
        };
        let mut highest = f64::NEG_INFINITY;
        for (k, pose) in poses.iter().enumerate() {
            let p = pose.position;
            contact.clearance = contact.clearance.min(self.box_distance(&p));
            match (contact.picked_at, contact.placed_at) {
                (None, _) => {
                    let distance = (p - contact.object).norm();
                    contact.closest_approach = contact.closest_approach.min(distance);
                    let angle = quat::angle_between(pose.orientation, down);
                    if distance <= tolerances.grasp_distance && angle <= tolerances.grasp_angle {
                        contact.picked_at = Some(k);
                    }
                }
                (Some(_), None) => {
                    contact.object = p;
                    highest = highest.max(p.z);
                    let lifted = highest - table >= tolerances.lift;
                    if lifted && p.z - table <= tolerances.release_height {
                        contact.placed_at = Some(k);
                    }
                }
                (Some(_), Some(_)) => {}
            }
        }
        contact
    }

    /// The distance from `point` to the obstacle box (0 inside it).
    pub fn box_distance(&self, point: &Vector3<f64>) -> f64 {
        let half = self.obstacle_size / 2.0;
        let centre = self.obstacle - Vector3::new(0.0, 0.0, half.z);
        let outside = (point - centre).abs() - half;
        outside.sup(&Vector3::zeros()).norm()
    }

    /// The success check of an executed motion, criterion by criterion.
    pub fn check(&self, execution: &Execution) -> Report {
        let tolerances = &self.tolerances;
        let contact = self.contact(&execution.poses);
        let picked = contact.picked_at.is_some();
        let placed = contact.placed_at.is_some();
        // A put-down object rests on the table, so only its horizontal miss counts; one
        // still hanging at the tool misses by its height above the target too.
        let mut miss = contact.object - self.target;
        if placed {
            miss.z = 0.0;
        }
        let miss = miss.norm();
        Report {
            criteria: vec![
                Criterion::at_most(
                    "tracked",
                    execution.worst_position_error,
                    tolerances.tracking,
                    "m",
                ),
                Criterion::within(
                    "picked",
                    picked,
                    contact.closest_approach,
                    tolerances.grasp_distance,
                    "m",
                ),
                Criterion::at_least(
                    "clear",
                    true,
                    contact.clearance,
                    tolerances.tool_radius,
                    "m",
                ),
                Criterion::within("placed", placed, miss, tolerances.placed, "m"),
            ],
        }
    }
}

impl Default for PickPlaceScene {
    fn default() -> PickPlaceScene {
        PickPlaceScene::new()
    }
}

/// What the contact rules saw along a motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// Where the object ends.
    pub object: Vector3<f64>,
    pub picked_at: Option<usize>,
    pub placed_at: Option<usize>,
    /// The tool's closest distance to the object before picking it (m).
    pub closest_approach: f64,
    /// The tool's closest distance to the box along the whole motion (m); the carried
    /// object is at the tool.
    pub clearance: f64,
}

/// The teacher's variability for one demonstration: a timing factor per move, the grasp and
/// place points' offsets, the offsets of the points above the object, the box and the
/// target (only their horizontal parts count), the clearance above the box and the
/// recording's jitter.
#[derive(Debug, Clone, PartialEq)]
pub struct Variation {
    pub timing: [f64; 12],
    pub grasp: Vector3<f64>,
    pub place: Vector3<f64>,
    pub via: [Vector3<f64>; 3],
    pub clearance: f64,
    pub jitter: Jitter,
}

impl Variation {
    pub fn none() -> Variation {
        Variation {
            timing: [1.0; 12],
            grasp: Vector3::zeros(),
            place: Vector3::zeros(),
            via: [Vector3::zeros(); 3],
            clearance: 0.0,
            jitter: Jitter::none(),
        }
    }

    /// The scripted teacher's: timing within ±`timing`, grasp and place points within
    /// `millimetres` horizontally, the clearance within ±1 cm, drawn uniformly from `seed`.
    pub fn random(seed: u64, timing: f64, millimetres: f64) -> Variation {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut spread = |scale: f64| scale * rng.random_range(-1.0..1.0);
        let mut horizontal = |scale: f64| Vector3::new(spread(scale), spread(scale), 0.0);
        Variation {
            grasp: horizontal(millimetres * 1e-3),
            place: horizontal(millimetres * 1e-3),
            timing: std::array::from_fn(|_| 1.0 + spread(timing)),
            clearance: spread(0.01),
            ..Variation::none()
        }
    }

    /// The human-like teacher's, with the valve recordings' statistics carried over move by
    /// move (no recordings of this scene are bundled): the first rest as the valve's, the
    /// moves through free space with the reach's spread of timing, the lifts with the
    /// retreat's, the stays on the object and the target at [`HOLD`] with the grasp's
    /// relative spread capped so that the cup still seals; the grasp and the place spread
    /// horizontally as the valve's grasp does in three dimensions, the points above them and
    /// the box as the valve's via points, and the valve's jitter.
    pub fn human(seed: u64, human: &Human) -> Variation {
        let mut draw = Draw::new(seed);
        let free = Spread {
            mean: 1.0,
            cv: human.go.cv,
        };
        let lift = Spread {
            mean: 1.0,
            cv: human.retreat.cv,
        };
        let hold = Spread {
            mean: 1.0,
            cv: HOLD_CV,
        };
        let timing = [
            draw.duration(&human.rest_start) / 0.5,
            draw.duration(&free),
            draw.duration(&free),
            draw.duration(&free),
            draw.duration(&hold),
            draw.duration(&lift),
            draw.duration(&free),
            draw.duration(&free),
            draw.duration(&free),
            draw.duration(&free),
            draw.duration(&hold),
            draw.duration(&lift),
        ];
        let across = Vector3::from(human.grasp_spread).norm() / 3f64.sqrt();
        let mut horizontal = |deviation: f64| {
            let offset = draw.normal3(deviation);
            Vector3::new(offset.x, offset.y, 0.0)
        };
        Variation {
            timing,
            grasp: horizontal(across),
            place: horizontal(across),
            via: [
                horizontal(human.via),
                horizontal(human.via),
                horizontal(human.via),
            ],
            clearance: draw.uniform(-0.01, 0.01),
            jitter: Jitter::human(seed, human),
        }
    }
}

/// The relative spread of the stays on the object and on the target.
pub const HOLD_CV: f64 = 0.2;
