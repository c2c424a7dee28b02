//! A trained skill executed in its scene: the scene gives the situation (the task frames and
//! the tool at home, at rest), the skill reproduces a motion, the arm executes it and the
//! scene checks it; and the success rates over random situations.

use nalgebra::{DVector, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use taskc_runtime::frames::{self, Frame, FramePoses};
use taskc_runtime::observations::Demonstration;
use taskc_runtime::plan::{Program, ScenePlan};
use taskc_runtime::skill::Learned;
use taskc_runtime::skill::{self, Reproduction, Situation};
use taskc_sim::SimError;
use taskc_sim::arm::Arm;
use taskc_sim::execute::{Execution, execute};
use taskc_sim::pick_place::ObjectRanges;
use taskc_sim::report::Report;
use taskc_sim::scene::{Scene, tool_poses, tool_segments};
use taskc_sim::valve::ValveScene;

use crate::EvalError;

/// A reproduction executed in the scene, and the scene's verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneRun {
    pub reproduction: Reproduction,
    pub execution: Execution,
    pub report: Report,
}

/// The situation of the scene: its frames and the tool at home, at rest.
pub fn situation(program: &Program, scene: &Scene, arm: &Arm) -> Result<Situation, SimError> {
    let (position, orientation) = tool_segments(&program.spec.layout)?;
    let scene_frames = scene.frames();
    if program.spec.frames.len() != scene_frames.len() {
        return Err(SimError::Frames {
            task: program.spec.frames.len(),
            scene: scene_frames.len(),
        });
    }
    let frames = scene_frames
        .iter()
        .map(|frame| {
            let p = frame.pose.position;
            frames::Pose::new([p.x, p.y, p.z], frame.pose.orientation)
                .map(|pose| FramePoses::Constant(Frame::new(pose)))
                .map_err(|_| SimError::Scene)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let home = arm.forward(scene.home());
    let mut start = DVector::zeros(program.spec.layout.dim());
    start.rows_mut(position.offset, 3).copy_from(&home.position);
    for (i, value) in home.orientation.iter().enumerate() {
        start[orientation.offset + i] = *value;
    }
    Ok(Situation {
        frames,
        observed: vec![start],
    })
}

/// Reproduces the skill in the scene over `horizon` steps, executes it and checks it.
pub fn run_scene(
    program: &Program,
    model: &Learned,
    scene: &Scene,
    arm: &Arm,
    horizon: usize,
) -> Result<SceneRun, EvalError> {
    let situation = situation(program, scene, arm)?;
    let reproduction = skill::reproduce(program, model, &situation, horizon)?;
    let poses = tool_poses(&program.spec.layout, &reproduction.states)?;
    let execution = execute(arm, scene.home(), &poses, program.spec.dt)?;
    let report = scene.check(&execution, arm);
    Ok(SceneRun {
        reproduction,
        execution,
        report,
    })
}

/// Success rates over random situations the skill was not shown: inside the range of the
/// training demonstrations' situations, and beyond it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuccessRates {
    pub inside: f64,
    pub beyond: f64,
    /// The training demonstrations' range of the varied quantity: the valve's initial angle
    /// (rad), or the obstacle's height (m).
    pub range: (f64, f64),
}

/// How far past the demonstrated range the "beyond" trials go: 45 deg of valve angle, 6 cm
/// of obstacle height (half of them on each side).
pub const BEYOND_ANGLE: f64 = std::f64::consts::FRAC_PI_4;
pub const BEYOND_HEIGHT: f64 = 0.06;

/// What `taskc eval --trials N [--takeover]` runs for each tying factor: `count` situations
/// inside the demonstrated range and `count` beyond it, and with `takeover` `count`
/// takeover trials.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Trials {
    pub count: usize,
    pub takeover: bool,
}

impl Trials {
    /// The steps one tying factor's trials take, for a progress bar.
    pub fn steps(&self) -> usize {
        self.count * if self.takeover { 3 } else { 2 }
    }
}

/// The situations the training demonstrations show, which trials draw from: the range of
/// the varied quantity (the valve's initial angle, read from frame 1, the handle at the
/// start; or the obstacle's height, frame 2's height above frame 1's) and of the object's
/// pose (frame 1), which every trial moves and turns within.
#[derive(Debug, Clone)]
pub struct TrialRange {
    scene: Scene,
    low: f64,
    high: f64,
    objects: ObjectRanges,
}

impl TrialRange {
    pub fn of(plan: &ScenePlan, training: &[&Demonstration]) -> Result<TrialRange, SimError> {
        let scene = Scene::from_plan(plan);
        let situations: Vec<(f64, [f64; 3])> = training
            .iter()
            .filter_map(|demo| demonstrated(&scene, demo))
            .collect();
        let (low, high) = situations
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(a, _)| {
                (lo.min(a), hi.max(a))
            });
        if situations.is_empty() || low.is_nan() || high.is_nan() {
            return Err(SimError::Setting {
                what: "the training demonstrations",
                expected: "at least one with the scene's frames",
                found: "none".into(),
            });
        }
        let offsets: Vec<[f64; 3]> = situations.iter().map(|(_, offset)| *offset).collect();
        Ok(TrialRange {
            scene,
            low,
            high,
            objects: ObjectRanges::spanning(&offsets),
        })
    }

    pub fn range(&self) -> (f64, f64) {
        (self.low, self.high)
    }

    /// A situation drawn with `rng`: its varied quantity inside the range, or beyond it by
    /// up to [`BEYOND_ANGLE`] or [`BEYOND_HEIGHT`] on either side (even odds).
    pub fn draw(&self, rng: &mut ChaCha8Rng, beyond: bool) -> Scene {
        let beyond_by = match self.scene {
            Scene::Valve(_) => BEYOND_ANGLE,
            Scene::PickPlace(_) => BEYOND_HEIGHT,
        };
        let value = if beyond {
            let past = rng.random_range(0.0..beyond_by);
            if rng.random::<bool>() {
                self.high + past
            } else {
                self.low - past
            }
        } else {
            rng.random_range(self.low..=self.high)
        };
        match &self.scene {
            Scene::Valve(valve) => Scene::Valve(ValveScene {
                initial_angle: value,
                ..valve.clone()
            }),
            Scene::PickPlace(nominal) => Scene::PickPlace(
                nominal
                    .with_height(value.max(0.01))
                    .moved(rng, &self.objects),
            ),
        }
    }
}

/// The random stream of trial `index` of a set seeded with `seed`: its draws are the same
/// whichever thread runs it, and however many run, so that results do not depend on the
/// number of cores.
pub fn trial_rng(seed: u64, index: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64);
    rng
}

/// Trials run this many at a time between reports of progress.
const TRIAL_CHUNK: usize = 50;

/// `trial(i)` for every `i` in `0..count`, in parallel, in order; `on_trial` hears the
/// number done (after `done_before`) between chunks.
pub fn parallel_trials<T: Send>(
    count: usize,
    done_before: usize,
    on_trial: &mut dyn FnMut(usize),
    trial: impl Fn(usize) -> T + Sync,
) -> Vec<T> {
    let mut out = Vec::with_capacity(count);
    for start in (0..count).step_by(TRIAL_CHUNK) {
        let end = (start + TRIAL_CHUNK).min(count);
        out.par_extend((start..end).into_par_iter().map(&trial));
        on_trial(done_before + end);
    }
    out
}

/// Salts of the trial streams, so that the inside, beyond and takeover trials draw apart.
const INSIDE: u64 = 0x1d5e;
const BEYOND: u64 = 0xbe70;

/// `trials` situations inside and `trials` beyond `range`, each drawn from its own stream
/// of `seed`, run in parallel. A situation that cannot even be executed counts as a failure.
pub fn success_rates(
    program: &Program,
    model: &Learned,
    range: &TrialRange,
    trials: usize,
    seed: u64,
    on_trial: &mut dyn FnMut(usize),
) -> SuccessRates {
    let arm = Arm::baxter_right();
    let mut rate = |beyond: bool, done_before: usize| {
        let salt = if beyond { BEYOND } else { INSIDE };
        let successes = parallel_trials(trials, done_before, on_trial, |index| {
            let trial = range.draw(&mut trial_rng(seed ^ salt, index), beyond);
            let run = run_scene(program, model, &trial, &arm, program.controller.horizon);
            run.is_ok_and(|run| run.report.success())
        });
        successes.iter().filter(|&&success| success).count() as f64 / trials.max(1) as f64
    };
    let inside = rate(false, 0);
    let beyond = rate(true, trials);
    SuccessRates {
        inside,
        beyond,
        range: range.range(),
    }
}

/// The situation a demonstration shows, read from its frames' first poses: the varied
/// quantity (the valve's initial angle, or the obstacle's height above the table) and the
/// object's offset `[x, y, yaw]` from the scene's (zero for the valve).
fn demonstrated(scene: &Scene, demo: &Demonstration) -> Option<(f64, [f64; 3])> {
    let pose = |i: usize| demo.frames.get(i).and_then(|frame| frame.at(0).pose());
    match scene {
        Scene::Valve(valve) => {
            let handle = Vector3::from(pose(0)?.position());
            Some((valve.valve.angle_of(&handle), [0.0; 3]))
        }
        Scene::PickPlace(nominal) => {
            let (object, obstacle) = (pose(0)?, pose(1)?);
            let [w, _, _, z] = object.quat();
            let offset = [
                object.position()[0] - nominal.object.x,
                object.position()[1] - nominal.object.y,
                wrapped(2.0 * z.atan2(w) - nominal.object_yaw),
            ];
            Some((obstacle.position()[2] - object.position()[2], offset))
        }
    }
}

/// An angle in (-pi, pi].
fn wrapped(angle: f64) -> f64 {
    angle.sin().atan2(angle.cos())
}
