//! Takeover trials, the paper's teleoperation under a communication loss: the teacher
//! demonstrates an unseen situation and is followed up to a random step; there the link
//! drops, taskc recognises the phase from the motion so far (the forward variable on the
//! observed part, as `taskc run --takeover` does), plans the rest and the simulated arm
//! executes it; the scene's check judges the whole motion.
//!
//! The phase recognised is a state of the model; the teacher's is the move it was in
//! ([`taskc_sim::teacher::Demonstration::phases`]). A state stands for the teacher's phase
//! it coincides with most often in hindsight: over every trial's whole demonstration, the
//! Viterbi path of the model's HMM against the teacher's phases. Recognition is right when
//! the state at the switch stands for the teacher's phase at the switch. States and moves
//! need not align (three states may share the valve's turn, a short hold have none), so
//! that agreement is bounded by the hindsight path's own (`segmentation`); `hindsight` is
//! how often the state at the switch is the one the whole demonstration gives that step.

use std::path::PathBuf;

use taskc_runtime::data::{self, CsvTable};
use taskc_runtime::hmm;
use taskc_runtime::observations::{self, Observations};
use taskc_runtime::plan::Program;
use taskc_runtime::skill::{self, Learned, RunError, situation_of};
use taskc_sim::arm::Arm;
use taskc_sim::execute::execute;
use taskc_sim::report::Report;
use taskc_sim::scene::{Scene, tool_poses};
use taskc_sim::teacher;

use crate::EvalError;
use crate::scene_run::{TrialRange, parallel_trials, run_scene, trial_rng};

/// The takeover trials of one tying factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TakeoverRates {
    /// The share of trials whose whole motion passed the scene's check.
    pub success: f64,
    /// The share of trials that switched mid-motion (after the first step and before the
    /// last) in which the state recognised at the switch stands for the teacher's phase.
    pub recognition: f64,
    /// The share of every step of every trial's demonstration at which the hindsight state
    /// stands for the teacher's phase: what `recognition` can reach.
    pub segmentation: f64,
    /// The share of switches mid-motion at which the state recognised is the hindsight
    /// state of that step.
    pub hindsight: f64,
}

/// One takeover trial: the step the teacher stopped at (0: taskc from the start; the
/// demonstration's length: the teacher to the end), the scene's verdict, and at a switch
/// mid-motion the state recognised and the teacher's phase; with the hindsight pairs
/// (Viterbi state, teacher's phase) of every step of the demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct TakeoverTrial {
    pub switch: usize,
    pub report: Report,
    pub recognised: Option<(usize, usize)>,
    pub hindsight: Vec<(usize, usize)>,
}

/// Salt of the takeover trials' streams (see [`trial_rng`]).
const TAKEOVER: u64 = 0x7a4e;

/// The teacher's demonstration of `scene` (variability from `seed`, the program's horizon
/// in rows) and the same as the task reads it: the rows of its demonstration file read
/// through the task's columns, so that its states (rates included) are what its recording
/// gives (the file's text holds the same numbers, written in their round-trip form).
fn teacher_demonstration(
    program: &Program,
    scene: &Scene,
    arm: &Arm,
    seed: u64,
) -> Result<(teacher::Demonstration, observations::Demonstration), EvalError> {
    let shown = teacher::demonstrate(arm, scene, seed, program.controller.horizon)?;
    let table = CsvTable {
        path: PathBuf::from("<teacher>"),
        header: taskc_sim::demo::header(&shown.frames),
        rows: taskc_sim::demo::to_rows(&shown.poses, &shown.joints, program.spec.dt, &shown.frames),
    };
    let seen = data::demonstration(&table, &program.spec)?;
    Ok((shown, seen))
}

/// The most likely state of every step of `demo` in hindsight: the Viterbi path of the
/// model's HMM.
fn hindsight(
    program: &Program,
    model: &Learned,
    demo: &observations::Demonstration,
) -> Result<Vec<usize>, EvalError> {
    let hmm = model
        .hmm()
        .ok_or(RunError::Takeover(program.controller.reproduce.name()))?;
    let data = Observations::from_demonstrations(&program.spec.layout, std::slice::from_ref(demo))?;
    Ok(hmm::labels(hmm, &data)?)
}

/// What a takeover trial shows before taskc takes over, the same for every tying factor:
/// the situation, the teacher's demonstration (as recorded and as the task reads it) and
/// the step the link drops at.
pub struct Shown {
    pub scene: Scene,
    pub demonstration: teacher::Demonstration,
    pub seen: observations::Demonstration,
    pub switch: usize,
}

impl Shown {
    /// The teacher (variability from `seed`) demonstrating `scene`, to be followed for its
    /// first `switch` steps.
    pub fn new(
        program: &Program,
        scene: &Scene,
        arm: &Arm,
        seed: u64,
        switch: usize,
    ) -> Result<Shown, EvalError> {
        let (demonstration, seen) = teacher_demonstration(program, scene, arm, seed)?;
        Ok(Shown {
            scene: scene.clone(),
            demonstration,
            seen,
            switch,
        })
    }
}

/// A takeover trial in `scene`: the teacher (variability from `seed`) is followed for its
/// first `switch` steps, then taskc plans and the arm executes the rest.
pub fn takeover_trial(
    program: &Program,
    model: &Learned,
    scene: &Scene,
    arm: &Arm,
    seed: u64,
    switch: usize,
) -> Result<TakeoverTrial, EvalError> {
    take_over(
        program,
        model,
        arm,
        &Shown::new(program, scene, arm, seed, switch)?,
    )
}

/// The takeover trial of `shown` with `model`.
pub fn take_over(
    program: &Program,
    model: &Learned,
    arm: &Arm,
    shown: &Shown,
) -> Result<TakeoverTrial, EvalError> {
    let horizon = program.controller.horizon;
    let Shown {
        scene,
        demonstration,
        seen,
        switch,
    } = shown;
    let switch = *switch;
    let labels = hindsight(program, model, seen)?;
    let hindsight = labels
        .iter()
        .copied()
        .zip(demonstration.phases.iter().copied())
        .collect();
    let (report, recognised) = if switch == 0 {
        (run_scene(program, model, scene, arm, horizon)?.report, None)
    } else if switch >= horizon {
        let poses = tool_poses(&program.spec.layout, &seen.trajectory)?;
        let execution = execute(arm, scene.home(), &poses, program.spec.dt)?;
        (scene.check(&execution, arm), None)
    } else {
        let situation = situation_of(seen, switch);
        let reproduction = skill::reproduce(program, model, &situation, horizon)?;
        let poses = tool_poses(&program.spec.layout, &reproduction.states)?;
        let execution = execute(arm, scene.home(), &poses, program.spec.dt)?;
        let state = reproduction.plan.states[switch - 1];
        (
            scene.check(&execution, arm),
            Some((state, demonstration.phases[switch - 1])),
        )
    };
    Ok(TakeoverTrial {
        switch,
        report,
        recognised,
        hindsight,
    })
}

/// The shows of `trials` takeover trials in situations drawn inside `range`, each switching
/// at a step drawn uniformly from 0 to the horizon, each from its own stream of `seed`, made
/// in parallel. Drawn once, they serve every tying factor.
pub fn shows(
    program: &Program,
    range: &TrialRange,
    trials: usize,
    seed: u64,
) -> Vec<Result<Shown, EvalError>> {
    use rand::RngExt;
    let arm = Arm::baxter_right();
    let horizon = program.controller.horizon;
    parallel_trials(trials, 0, &mut |_| {}, |index| {
        let mut rng = trial_rng(seed ^ TAKEOVER, index);
        let scene = range.draw(&mut rng, false);
        let teacher_seed = rng.random::<u64>();
        let switch = rng.random_range(0..=horizon);
        Shown::new(program, &scene, &arm, teacher_seed, switch)
    })
}

/// The takeover trials of `shows` ([`shows`]) with `model`, run in parallel. A trial that
/// cannot be executed (the teacher's demonstration included) counts as a failure.
pub fn takeover_rates(
    program: &Program,
    model: &Learned,
    shows: &[Result<Shown, EvalError>],
    done_before: usize,
    on_trial: &mut dyn FnMut(usize),
) -> Result<TakeoverRates, EvalError> {
    if model.hmm().is_none() {
        return Err(RunError::Takeover(program.controller.reproduce.name()).into());
    }
    let arm = Arm::baxter_right();
    let trials = shows.len();
    let results = parallel_trials(trials, done_before, on_trial, |index| {
        let shown = shows[index].as_ref().ok()?;
        take_over(program, model, &arm, shown).ok()
    });
    let done: Vec<&TakeoverTrial> = results.iter().flatten().collect();
    let stands_for = phase_of_states(model.states(), &done);
    let successes = done.iter().filter(|trial| trial.report.success()).count();
    let share = |hits: usize, of: usize| hits as f64 / of.max(1) as f64;
    let switched: Vec<&TakeoverTrial> = done
        .iter()
        .copied()
        .filter(|trial| trial.recognised.is_some())
        .collect();
    let right = switched
        .iter()
        .filter_map(|trial| trial.recognised)
        .filter(|&(state, phase)| stands_for[state] == Some(phase))
        .count();
    let steps: Vec<(usize, usize)> = done
        .iter()
        .flat_map(|trial| trial.hindsight.clone())
        .collect();
    let agreeing = steps
        .iter()
        .filter(|&&(state, phase)| stands_for[state] == Some(phase))
        .count();
    let as_hindsight = switched
        .iter()
        .filter(|trial| {
            let state = trial.recognised.map(|(state, _)| state);
            state == trial.hindsight.get(trial.switch - 1).map(|&(s, _)| s)
        })
        .count();
    Ok(TakeoverRates {
        success: share(successes, trials),
        recognition: share(right, switched.len()),
        segmentation: share(agreeing, steps.len()),
        hindsight: share(as_hindsight, switched.len()),
    })
}

/// The teacher's phase each of `states` states stands for: the one it coincides with most
/// often in the trials' hindsight (the lower phase on a tie); `None` for a state never on a
/// Viterbi path.
pub fn phase_of_states(states: usize, trials: &[&TakeoverTrial]) -> Vec<Option<usize>> {
    let phases = trials
        .iter()
        .flat_map(|trial| trial.hindsight.iter().map(|&(_, phase)| phase + 1))
        .max()
        .unwrap_or(0);
    let mut counts = vec![vec![0usize; phases]; states];
    for &(state, phase) in trials.iter().flat_map(|trial| &trial.hindsight) {
        if state < states {
            counts[state][phase] += 1;
        }
    }
    counts
        .iter()
        .map(|row| {
            let best = row.iter().copied().max().unwrap_or(0);
            (best > 0).then(|| row.iter().position(|&count| count == best).unwrap_or(0))
        })
        .collect()
}
