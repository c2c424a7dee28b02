//! The demonstrator: a scene's via-point path, varied by a teacher (the human-like one or
//! the scripted one, see [`crate::style`]), executed through the arm's inverse kinematics so
//! that every demonstration is one the arm can perform, recorded as the tool poses the arm
//! reached (with the teacher's jitter), and resampled to the task's number of steps.

use std::path::{Path, PathBuf};

use crate::SimError;
use crate::arm::{Arm, Joints, Pose, TrackSettings};
use crate::demo::{self, FramePose};
use crate::execute::TRACKING_STEP;
use crate::path::{self, Move, Step};
use crate::pick_place::{self, ObjectRanges, PAPER_HEIGHTS, PAPER_OBJECTS, PickPlaceScene};
use crate::scene::Scene;
use crate::style::{
    HUMAN, Jitter, SCRIPTED_DEGREES, SCRIPTED_MILLIMETRES, SCRIPTED_TIMING, Teacher,
};
use crate::valve::{PAPER_ANGLES, ValveScene, Variation};

/// The variation of valve demonstration `seed` by `teacher`.
pub fn valve_variation(teacher: Teacher, seed: u64) -> Variation {
    match teacher {
        Teacher::Human => Variation::human(seed, &HUMAN),
        Teacher::Scripted => Variation::random(
            seed,
            SCRIPTED_TIMING,
            SCRIPTED_MILLIMETRES,
            SCRIPTED_DEGREES,
        ),
    }
}

/// The variation of pick-and-place demonstration `seed` by `teacher`.
pub fn pick_place_variation(teacher: Teacher, seed: u64) -> pick_place::Variation {
    match teacher {
        Teacher::Human => pick_place::Variation::human(seed, &HUMAN),
        Teacher::Scripted => {
            pick_place::Variation::random(seed, SCRIPTED_TIMING, SCRIPTED_MILLIMETRES)
        }
    }
}

/// The valve teacher's phases, as [`Demonstration::phases`] numbers them. A human-like
/// demonstration that flows from the reach into the approach, or from the release into the
/// return, labels the whole move with the first.
pub const VALVE_PHASES: [&str; 9] = [
    "rest", "reach", "approach", "grasp", "turn", "hold", "release", "return", "rest",
];

/// A recorded demonstration: the tool poses and the arm's joints (`steps` rows each), the
/// task frames, and at each row the teacher's phase (for the valve [`VALVE_PHASES`], for the
/// pick-and-place the index of its move).
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    pub poses: Vec<Pose>,
    pub joints: Vec<Joints>,
    pub frames: Vec<FramePose>,
    pub phases: Vec<usize>,
}

/// What performing the moves gave: the tool poses and joints every [`TRACKING_STEP`]
/// seconds, and the index of the move each sample belongs to (the first, the start, to 0).
pub struct Performance {
    pub poses: Vec<Pose>,
    pub joints: Vec<Joints>,
    pub phases: Vec<usize>,
}

/// How far the executed demonstration may leave the teacher's path (m).
pub const FEASIBILITY: f64 = 0.005;

/// The tool poses and joints of the steps performed from `start`, every [`TRACKING_STEP`]
/// seconds, each sample labelled with its step's phase; an error when a tracked path leaves
/// its commanded poses by more than [`FEASIBILITY`].
pub fn perform(arm: &Arm, start: &Joints, steps: &[Step]) -> Result<Performance, SimError> {
    let mut q = *start;
    let mut poses = vec![arm.forward(&q)];
    let mut configurations = vec![q];
    let mut phases = vec![steps.first().map_or(0, |step| step.phase)];
    let settings = TrackSettings {
        dt: TRACKING_STEP,
        ..TrackSettings::default()
    };
    for step in steps {
        match &step.motion {
            Move::Joints(to, duration) => {
                q = through_joints(
                    arm,
                    &q,
                    std::slice::from_ref(to),
                    *duration,
                    &mut poses,
                    &mut configurations,
                );
            }
            Move::Via(targets, duration) => {
                q = through_joints(arm, &q, targets, *duration, &mut poses, &mut configurations);
            }
            Move::Path(segment) => {
                let commanded = path::sample(std::slice::from_ref(segment), TRACKING_STEP);
                let tracking = arm.track(&commanded[1..], &q, &settings)?;
                let worst = tracking.position_errors.iter().copied().fold(0.0, f64::max);
                if worst > FEASIBILITY {
                    return Err(SimError::Infeasible {
                        worst,
                        limit: FEASIBILITY,
                    });
                }
                if let Some(last) = tracking.joints.last() {
                    q = *last;
                }
                poses.extend(tracking.poses);
                configurations.extend(tracking.joints);
            }
        }
        phases.resize(poses.len(), step.phase);
    }
    Ok(Performance {
        poses,
        joints: configurations,
        phases,
    })
}

/// From `from` through `targets` on straight lines in joint space in `duration` seconds,
/// one minimum-jerk progress over the joint-space length, sampled every [`TRACKING_STEP`]
/// into `poses` and `joints`; returns the last configuration.
fn through_joints(
    arm: &Arm,
    from: &Joints,
    targets: &[Joints],
    duration: f64,
    poses: &mut Vec<Pose>,
    joints: &mut Vec<Joints>,
) -> Joints {
    let mut corners = vec![*from];
    corners.extend_from_slice(targets);
    let lengths = path::cumulative(&corners, |a, b| (a - b).norm());
    let steps = (duration / TRACKING_STEP).round().max(1.0) as usize;
    let mut q = *from;
    for k in 1..=steps {
        let (i, fraction) = path::locate(&lengths, path::min_jerk(k as f64 / steps as f64));
        let next = corners[(i + 1).min(corners.len() - 1)];
        q = corners[i] + (next - corners[i]) * fraction;
        poses.push(arm.forward(&q));
        joints.push(q);
    }
    q
}

/// One demonstration of the valve scene, resampled to `steps` rows.
pub fn demonstrate_valve(
    arm: &Arm,
    scene: &ValveScene,
    variation: &Variation,
    steps: usize,
) -> Result<Demonstration, SimError> {
    check_steps(steps)?;
    let moves = scene.teacher_moves(arm, variation)?;
    let rests = [0, VALVE_PHASES.len() - 1];
    record(
        arm,
        &scene.home,
        &moves,
        scene.frames(),
        steps,
        &variation.jitter,
        &rests,
    )
}

/// One demonstration of the pick-and-place scene, resampled to `steps` rows.
pub fn demonstrate_pick_place(
    arm: &Arm,
    scene: &PickPlaceScene,
    variation: &pick_place::Variation,
    steps: usize,
) -> Result<Demonstration, SimError> {
    check_steps(steps)?;
    let moves = scene.teacher_moves(arm, variation)?;
    record(
        arm,
        &scene.home,
        &moves,
        scene.frames(),
        steps,
        &variation.jitter,
        &[0],
    )
}

/// One demonstration of `scene` by the default teacher, its variability drawn from `seed`:
/// what `sim demos` writes for a situation (the teacher of takeover trials).
pub fn demonstrate(
    arm: &Arm,
    scene: &Scene,
    seed: u64,
    steps: usize,
) -> Result<Demonstration, SimError> {
    let teacher = Teacher::default();
    match scene {
        Scene::Valve(valve) => {
            demonstrate_valve(arm, valve, &valve_variation(teacher, seed), steps)
        }
        Scene::PickPlace(pick_place) => {
            demonstrate_pick_place(arm, pick_place, &pick_place_variation(teacher, seed), steps)
        }
    }
}

/// The steps performed from `home` and recorded as `steps` rows with the task frames and
/// the jitter (less in the phases `rests`).
fn record(
    arm: &Arm,
    home: &Joints,
    moves: &[Step],
    frames: Vec<FramePose>,
    steps: usize,
    jitter: &Jitter,
    rests: &[usize],
) -> Result<Demonstration, SimError> {
    let performed = perform(arm, home, moves)?;
    let mut poses = path::resample(&performed.poses, steps);
    let phases = path::resample_labels(&performed.phases, steps);
    let resting: Vec<bool> = phases.iter().map(|phase| rests.contains(phase)).collect();
    jitter.apply(&mut poses, &resting);
    Ok(Demonstration {
        poses,
        joints: path::resample_joints(&performed.joints, steps),
        frames,
        phases,
    })
}

fn check_steps(steps: usize) -> Result<(), SimError> {
    if steps < 2 {
        return Err(SimError::Setting {
            what: "the number of steps",
            expected: "at least 2",
            found: steps.to_string(),
        });
    }
    Ok(())
}

/// The pick-and-place situations of `count` demonstrations: with `paper`, the box's height
/// from [`PAPER_HEIGHTS`] and the object's pose from [`PAPER_OBJECTS`] in order (then
/// repeated); otherwise the height drawn within their range and the object moved within
/// ±4 cm and turned within ±30 deg.
pub fn pick_place_scenes(count: usize, paper: bool, seed: u64) -> Vec<PickPlaceScene> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x91c4_9ace);
    let nominal = PickPlaceScene::new();
    (0..count)
        .map(|i| {
            if paper {
                let [x, y, yaw] = PAPER_OBJECTS[i % PAPER_OBJECTS.len()];
                let height = PAPER_HEIGHTS[i % PAPER_HEIGHTS.len()];
                nominal
                    .with_height(height)
                    .with_object([x, y, yaw.to_radians()])
            } else {
                let height =
                    rng.random_range(PAPER_HEIGHTS[0]..=PAPER_HEIGHTS[PAPER_HEIGHTS.len() - 1]);
                nominal
                    .with_height(height)
                    .moved(&mut rng, &ObjectRanges::protocol())
            }
        })
        .collect()
}

/// Writes the set's pick-and-place demonstrations `demo_1.csv` .. into `dir`, like
/// [`write_valve_demos`].
pub fn write_pick_place_demos(dir: &Path, set: &DemoSet) -> Result<Vec<PathBuf>, WriteError> {
    let arm = Arm::baxter_right();
    let scenes = pick_place_scenes(set.count, set.paper, set.seed);
    write_demos(dir, set.dt, set.count, |i| {
        let variation = pick_place_variation(set.teacher, set.seed.wrapping_add(i as u64));
        demonstrate_pick_place(&arm, &scenes[i], &variation, set.steps)
    })
}

/// The valve situations of `count` demonstrations: with `paper`, the paper's initial
/// angles in order (then repeated); otherwise angles drawn uniformly in [0, 180] deg.
pub fn valve_angles(count: usize, paper: bool, seed: u64) -> Vec<f64> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_a261e);
    (0..count)
        .map(|i| {
            if paper {
                PAPER_ANGLES[i % PAPER_ANGLES.len()].to_radians()
            } else {
                rng.random_range(0.0..std::f64::consts::PI)
            }
        })
        .collect()
}

/// What a set of demonstrations is: how many, the paper's situations or drawn ones, the
/// seed, rows per demonstration and seconds between them, and who demonstrates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemoSet {
    pub count: usize,
    pub paper: bool,
    pub seed: u64,
    pub steps: usize,
    pub dt: f64,
    pub teacher: Teacher,
}

/// Writes the set's valve demonstrations `demo_1.csv` .. into `dir`; demonstration i's
/// variability is drawn from `seed + i`. Returns the files.
pub fn write_valve_demos(dir: &Path, set: &DemoSet) -> Result<Vec<PathBuf>, WriteError> {
    let arm = Arm::baxter_right();
    let angles = valve_angles(set.count, set.paper, set.seed);
    write_demos(dir, set.dt, set.count, |i| {
        let variation = valve_variation(set.teacher, set.seed.wrapping_add(i as u64));
        demonstrate_valve(&arm, &ValveScene::new(angles[i]), &variation, set.steps)
    })
}

/// Demonstrations `demonstrate(0)` .. `demonstrate(count - 1)` written as `demo_1.csv` ..
/// into `dir` (created if missing), rows `dt` seconds apart. The folder's previous
/// `demo_*.csv` files are replaced as one set (see [`taskc_runtime::output::write_folder`]).
fn write_demos(
    dir: &Path,
    dt: f64,
    count: usize,
    mut demonstrate: impl FnMut(usize) -> Result<Demonstration, SimError>,
) -> Result<Vec<PathBuf>, WriteError> {
    let mut files = Vec::with_capacity(count);
    for i in 0..count {
        let demonstration = demonstrate(i)?;
        let text = demo::to_csv(
            &demonstration.poses,
            &demonstration.joints,
            dt,
            &demonstration.frames,
        );
        files.push((format!("demo_{}.csv", i + 1), text.into_bytes()));
    }
    taskc_runtime::output::write_folder(dir, &files, &is_demo_file)
        .map_err(|error| WriteError::Io(error.path, error.reason))?;
    Ok(files.iter().map(|(name, _)| dir.join(name)).collect())
}

/// `demo_N.csv`: the files a set of demonstrations consists of.
pub fn is_demo_file(name: &str) -> bool {
    name.strip_prefix("demo_")
        .and_then(|rest| rest.strip_suffix(".csv"))
        .is_some_and(|number| !number.is_empty() && number.bytes().all(|b| b.is_ascii_digit()))
}

/// Why demonstrations could not be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WriteError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("cannot write {0}: {1}")]
    Io(PathBuf, String),
}
