//! The scripted demonstrator: a scene's via-point path, varied like a person's (timing of
//! each segment within ±15 %, a few millimetres and degrees at the grasp), executed through
//! the arm's inverse kinematics so that every demonstration is one the arm can perform,
//! recorded as the tool poses the arm reached, and resampled to the task's number of steps.

use std::path::{Path, PathBuf};

use crate::SimError;
use crate::arm::{Arm, Joints, Pose, TrackSettings};
use crate::demo::{self, FramePose};
use crate::execute::TRACKING_STEP;
use crate::path::{self, Move};
use crate::pick_place::{self, ObjectRanges, PAPER_HEIGHTS, PAPER_OBJECTS, PickPlaceScene};
use crate::scene::Scene;
use crate::valve::{PAPER_ANGLES, ValveScene, Variation};

/// How a teacher varies its demonstrations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Style {
    /// Each segment's duration within ±this fraction of nominal.
    pub timing: f64,
    /// Noise of the grasp point, per axis.
    pub millimetres: f64,
    pub degrees: f64,
}

impl Default for Style {
    fn default() -> Style {
        Style {
            timing: 0.15,
            millimetres: 2.0,
            degrees: 2.0,
        }
    }
}

/// A recorded demonstration: the tool poses and the arm's joints (`steps` rows each), the
/// task frames, and at each row the teacher's phase: the index of the move it was in (for
/// the valve rest, reach, approach, grasp, turn, hold, release, return, rest).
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

/// The tool poses and joints of the moves performed from `start`, every [`TRACKING_STEP`]
/// seconds; an error when a tracked path leaves its commanded poses by more than
/// [`FEASIBILITY`].
pub fn perform(arm: &Arm, start: &Joints, moves: &[Move]) -> Result<Performance, SimError> {
    let mut q = *start;
    let mut poses = vec![arm.forward(&q)];
    let mut configurations = vec![q];
    let mut phases = vec![0];
    let settings = TrackSettings {
        dt: TRACKING_STEP,
        ..TrackSettings::default()
    };
    for (phase, step) in moves.iter().enumerate() {
        match step {
            Move::Joints(to, duration) => {
                let from = q;
                let steps = (duration / TRACKING_STEP).round().max(1.0) as usize;
                for k in 1..=steps {
                    let s = path::min_jerk(k as f64 / steps as f64);
                    q = from + (to - from) * s;
                    poses.push(arm.forward(&q));
                    configurations.push(q);
                }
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
        phases.resize(poses.len(), phase);
    }
    Ok(Performance {
        poses,
        joints: configurations,
        phases,
    })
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
    record(arm, &scene.home, &moves, scene.frames(), steps)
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
    record(arm, &scene.home, &moves, scene.frames(), steps)
}

/// One demonstration of `scene` in the default style, its variability drawn from `seed`:
/// what `sim demos` writes for a situation (the teacher of takeover trials).
pub fn demonstrate(
    arm: &Arm,
    scene: &Scene,
    seed: u64,
    steps: usize,
) -> Result<Demonstration, SimError> {
    let style = Style::default();
    match scene {
        Scene::Valve(valve) => {
            let variation = Variation::random(seed, style.timing, style.millimetres, style.degrees);
            demonstrate_valve(arm, valve, &variation, steps)
        }
        Scene::PickPlace(pick_place) => {
            let variation = pick_place::Variation::random(seed, style.timing, style.millimetres);
            demonstrate_pick_place(arm, pick_place, &variation, steps)
        }
    }
}

/// The moves performed from `home` and recorded as `steps` rows with the task frames.
fn record(
    arm: &Arm,
    home: &Joints,
    moves: &[Move],
    frames: Vec<FramePose>,
    steps: usize,
) -> Result<Demonstration, SimError> {
    let performed = perform(arm, home, moves)?;
    Ok(Demonstration {
        poses: path::resample(&performed.poses, steps),
        joints: path::resample_joints(&performed.joints, steps),
        frames,
        phases: path::resample_labels(&performed.phases, steps),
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

/// Writes `count` pick-and-place demonstrations `demo_1.csv` .. into `dir`, like
/// [`write_valve_demos`].
pub fn write_pick_place_demos(
    dir: &Path,
    count: usize,
    paper: bool,
    seed: u64,
    steps: usize,
    dt: f64,
) -> Result<Vec<PathBuf>, WriteError> {
    let arm = Arm::baxter_right();
    let style = Style::default();
    let scenes = pick_place_scenes(count, paper, seed);
    write_demos(dir, dt, count, |i| {
        let variation = pick_place::Variation::random(
            seed.wrapping_add(i as u64),
            style.timing,
            style.millimetres,
        );
        demonstrate_pick_place(&arm, &scenes[i], &variation, steps)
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

/// Writes `count` valve demonstrations `demo_1.csv` .. into `dir`, `steps` rows each, every
/// `dt` seconds; demonstration i's variability is drawn from `seed + i`. Returns the files.
pub fn write_valve_demos(
    dir: &Path,
    count: usize,
    paper: bool,
    seed: u64,
    steps: usize,
    dt: f64,
) -> Result<Vec<PathBuf>, WriteError> {
    let arm = Arm::baxter_right();
    let style = Style::default();
    let angles = valve_angles(count, paper, seed);
    write_demos(dir, dt, count, |i| {
        let variation = Variation::random(
            seed.wrapping_add(i as u64),
            style.timing,
            style.millimetres,
            style.degrees,
        );
        demonstrate_valve(&arm, &ValveScene::new(angles[i]), &variation, steps)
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
