//! Table I (Sec. IV-B): every tying factor trained on the training demonstrations, every
//! demonstration reproduced from its own frames and first state, the mean squared errors,
//! the covariance parameter counts, the training times, and with `trials` the success rates
//! in the task's scene.

use taskc_runtime::error::PlanError;
use taskc_runtime::error::TrainError;
use taskc_runtime::frames::align_point;
use taskc_runtime::layout::Layout;
use taskc_runtime::model_file::{ModelFile, ModelFileError};
use taskc_runtime::observations::Demonstration;
use taskc_runtime::plan::{Demonstrations, Program, Role, TaskSpec, TrainingPlan};
use taskc_runtime::skill::{self, Reproduction, RunError, Skill, situation_of};
use taskc_sim::SimError;
use thiserror::Error;

use crate::scene_run::{self, Trials};
use crate::takeover;

/// One row of an evaluation.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EvalRow {
    pub alpha: f64,
    pub train_mse: f64,
    pub test_mse: f64,
    pub cov_params: usize,
    pub train_seconds: f64,
    pub iterations: usize,
    /// With trials in a scene: the share of random situations inside the demonstrated
    /// range that succeeded, and beyond it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub success_inside: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub success_beyond: Option<f64>,
    /// With takeover trials: the share that succeeded, and the share of switches
    /// mid-motion at which the phase was recognised.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub success_takeover: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub takeover_recognition: Option<f64>,
    /// What `takeover_recognition` can reach: the hindsight path's agreement with the
    /// teacher's phases over every step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub takeover_segmentation: Option<f64>,
    /// The share of switches at which the state recognised is the hindsight state.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub takeover_hindsight: Option<f64>,
    /// Eq. 11's `M_c` of every frame (`taskc eval --correlation` prints them).
    #[serde(skip)]
    pub correlation: Vec<nalgebra::DMatrix<f64>>,
}

/// One row of Table I of Tanwani & Calinon (RA-L 2016).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperRow {
    pub alpha: f64,
    pub train_mse: f64,
    pub test_mse: f64,
    pub cov_params: usize,
    /// Training time in seconds (MATLAB, their machine).
    pub train_seconds: f64,
}

const fn paper_row(
    alpha: f64,
    train_mse: f64,
    test_mse: f64,
    cov_params: usize,
    train_seconds: f64,
) -> PaperRow {
    PaperRow {
        alpha,
        train_mse,
        test_mse,
        cov_params,
        train_seconds,
    }
}

/// The paper's Table I for its two tasks (`valve`, `pick_place`); empty for any other.
pub fn paper_table(task: &str) -> &'static [PaperRow] {
    const VALVE: [PaperRow; 3] = [
        paper_row(0.0, 0.0021, 0.0146, 1470, 2.45),
        paper_row(0.5, 0.0038, 0.0119, 1470, 5.40),
        paper_row(1.0, 0.0040, 0.0119, 588, 9.78),
    ];
    const PICK_PLACE: [PaperRow; 3] = [
        paper_row(0.0, 0.0023, 0.0138, 1470, 2.21),
        paper_row(0.5, 0.0028, 0.0129, 1470, 4.73),
        paper_row(1.0, 0.0033, 0.0127, 588, 10.21),
    ];
    match task {
        "valve" => &VALVE,
        "pick_place" => &PICK_PLACE,
        _ => &[],
    }
}

/// The mean squared error of a reproduction against its demonstration, as the author
/// defines it: the mean over time steps and over the layout's values (positions and
/// quaternion coefficients, not rates). Each reproduced quaternion is compared in the
/// demonstration's hemisphere, since `q` and `-q` are one orientation.
pub fn mse(spec: &TaskSpec, demonstration: &Demonstration, reproduction: &Reproduction) -> f64 {
    let layout = &spec.layout;
    let n = layout.value_dim();
    // Inputs (time) are given, not reproduced: the error is over the outputs.
    let (inputs, _) = spec.input_coordinates();
    let steps = demonstration
        .trajectory
        .ncols()
        .min(reproduction.states.ncols());
    let mut sum = 0.0;
    for t in 0..steps {
        let demo: Vec<f64> = demonstration
            .trajectory
            .column(t)
            .iter()
            .copied()
            .take(n)
            .collect();
        let mut reproduced: Vec<f64> = reproduction
            .states
            .column(t)
            .iter()
            .copied()
            .take(n)
            .collect();
        let values_only = Layout::new(layout.blocks().to_vec(), 0).expect("valid layout");
        align_point(&values_only, &mut reproduced, &demo);
        sum += demo
            .iter()
            .zip(&reproduced)
            .enumerate()
            .filter(|(i, _)| !inputs.contains(i))
            .map(|(_, (a, b))| (a - b) * (a - b))
            .sum::<f64>();
    }
    sum / ((n - inputs.len()) * steps) as f64
}

/// Table I: [`evaluate_alpha`] for each tying factor. A tying factor that fails (training
/// loses a component, a reproduction fails) gives its error in its place, so that the
/// others are still measured.
pub fn evaluate(
    plan: &TrainingPlan,
    program: &Program,
    demonstrations: &Demonstrations,
    alphas: &[f64],
    trials: Trials,
) -> Vec<(f64, Result<EvalRow, EvalError>)> {
    evaluate_with(plan, program, demonstrations, alphas, trials, &mut |_| {})
}

/// [`evaluate`], telling `progress` of every step done: one per training, one per trial.
pub fn evaluate_with(
    plan: &TrainingPlan,
    program: &Program,
    demonstrations: &Demonstrations,
    alphas: &[f64],
    trials: Trials,
    progress: &mut dyn FnMut(&str),
) -> Vec<(f64, Result<EvalRow, EvalError>)> {
    // The takeover trials' teacher demonstrations do not depend on the tying factor: drawn
    // once, on the first training's range, for all.
    let mut shows = None;
    alphas
        .iter()
        .map(|&alpha| {
            let row = evaluate_one(
                plan,
                program,
                demonstrations,
                alpha,
                trials,
                progress,
                &mut shows,
            );
            (alpha, row)
        })
        .collect()
}

/// One row of Table I: train on the training demonstrations with tying factor `alpha`,
/// reproduce every demonstration of both splits from its own frames and first state over
/// its own length, and report the mean squared errors (averaged over demonstrations), the
/// covariance parameter count, the training time and the EM iterations; with `trials`, also
/// the success rates in the task's scene.
pub fn evaluate_alpha(
    plan: &TrainingPlan,
    program: &Program,
    demonstrations: &Demonstrations,
    alpha: f64,
    trials: Trials,
    progress: &mut dyn FnMut(&str),
) -> Result<EvalRow, EvalError> {
    evaluate_one(
        plan,
        program,
        demonstrations,
        alpha,
        trials,
        progress,
        &mut None,
    )
}

/// The shows of the takeover trials, once drawn.
type Shows = Option<Vec<Result<takeover::Shown, EvalError>>>;

/// [`evaluate_alpha`] with the takeover trials' shows drawn into `shows` if not yet there.
fn evaluate_one(
    plan: &TrainingPlan,
    program: &Program,
    demonstrations: &Demonstrations,
    alpha: f64,
    trials: Trials,
    progress: &mut dyn FnMut(&str),
    shows: &mut Shows,
) -> Result<EvalRow, EvalError> {
    let measured = train_and_measure(plan, program, demonstrations, alpha)?;
    progress(&format!("alpha {alpha}: trained"));
    let skill = &measured.skill;
    let training = plan.with_role(demonstrations, Role::Train)?;
    let training: Vec<&Demonstration> = training.iter().map(|&(_, demo)| demo).collect();
    let steps = trials.steps();
    let mut on_trial = |done: usize| progress(&format!("alpha {alpha}: trial {done} of {steps}"));
    let (rates, takeover) = match &program.scene {
        Some(scene) if trials.count > 0 => {
            let seed = scene.seed();
            let range = scene_run::TrialRange::of(scene, &training)?;
            let rates = scene_run::success_rates(
                program,
                &skill.model,
                &range,
                trials.count,
                seed,
                &mut on_trial,
            );
            let takeover = trials
                .takeover
                .then(|| {
                    let shown = shows.get_or_insert_with(|| {
                        takeover::shows(program, &range, trials.count, seed)
                    });
                    takeover::takeover_rates(
                        program,
                        &skill.model,
                        shown,
                        2 * trials.count,
                        &mut on_trial,
                    )
                })
                .transpose()?;
            (Some(rates), takeover)
        }
        _ => (None, None),
    };
    Ok(EvalRow {
        alpha,
        train_mse: measured.train_mse,
        test_mse: measured.test_mse,
        cov_params: taskc_runtime::metrics::stored_covariance_parameters(skill.model.emissions()),
        train_seconds: measured.train_seconds,
        iterations: measured.iterations(),
        success_inside: rates.map(|r| r.inside),
        success_beyond: rates.map(|r| r.beyond),
        success_takeover: takeover.map(|t| t.success),
        takeover_recognition: takeover.map(|t| t.recognition),
        takeover_segmentation: takeover.map(|t| t.segmentation),
        takeover_hindsight: takeover.map(|t| t.hindsight),
        correlation: crate::sweep::correlations(skill),
    })
}

/// A skill trained with one setting and measured on both splits.
#[derive(Clone, Debug)]
pub struct Measured {
    /// The skill as `taskc run` would read it back from its model file.
    pub skill: Skill,
    pub train_seconds: f64,
    /// The mean squared error over the training demonstrations, each reproduced from its own
    /// frames and first state over its own length; NaN without any.
    pub train_mse: f64,
    /// The same over the test demonstrations.
    pub test_mse: f64,
}

impl Measured {
    /// EM iterations of the mixture and of Baum-Welch together.
    pub fn iterations(&self) -> usize {
        self.skill.mixture_report.iterations
            + self
                .skill
                .hmm_report
                .as_ref()
                .map_or(0, |report| report.iterations)
    }
}

/// Trains on the training demonstrations with tying factor `alpha` and reproduces every
/// demonstration of both splits from its own frames and first state over its own length.
pub fn train_and_measure(
    plan: &TrainingPlan,
    program: &Program,
    demonstrations: &Demonstrations,
    alpha: f64,
) -> Result<Measured, EvalError> {
    let started = std::time::Instant::now();
    let skill = skill::train(plan, demonstrations, Some(alpha))?;
    let train_seconds = started.elapsed().as_secs_f64();
    let skill = as_written(plan, &skill)?;
    let mut errors = [Vec::new(), Vec::new()];
    let training = plan.with_role(demonstrations, Role::Train)?;
    let testing = plan.with_role(demonstrations, Role::Test)?;
    for &(file, demo) in training.iter().chain(&testing) {
        let reproduction = skill::reproduce(
            program,
            &skill.model,
            &situation_of(demo, 1),
            demo.trajectory.ncols(),
        )?;
        let bucket = usize::from(file.role == Role::Test);
        errors[bucket].push(mse(&plan.spec, demo, &reproduction));
    }
    let mean = |values: &[f64]| {
        if values.is_empty() {
            f64::NAN
        } else {
            values.iter().sum::<f64>() / values.len() as f64
        }
    };
    Ok(Measured {
        skill,
        train_seconds,
        train_mse: mean(&errors[0]),
        test_mse: mean(&errors[1]),
    })
}

/// The skill as `taskc run` would read it back from its model file: written, read and
/// checked with the same checks, so that an evaluation never measures a model that `run`
/// would refuse. The file keeps every bit, so the skill is the same.
fn as_written(plan: &TrainingPlan, skill: &Skill) -> Result<Skill, ModelFileError> {
    let frames = plan.spec.frame_names();
    let file = ModelFile::from_skill(&plan.spec.task, &plan.spec.layout, &frames, skill);
    ModelFile::read(&file.to_json(), &plan.spec.task, &plan.spec.layout, &frames)
}

#[derive(Clone, Debug, PartialEq, Error)]
pub enum EvalError {
    #[error(transparent)]
    Train(#[from] TrainError),
    #[error("training gave a model that taskc cannot use: {0}")]
    Model(#[from] ModelFileError),
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Data(#[from] taskc_runtime::data::DataError),
}

impl taskc_runtime::Coded for EvalError {
    fn code(&self) -> &'static str {
        match self {
            EvalError::Train(error) => error.code(),
            EvalError::Model(error) => error.code(),
            EvalError::Plan(error) => error.code(),
            EvalError::Run(error) => error.code(),
            EvalError::Sim(error) => error.code(),
            EvalError::Data(error) => error.code(),
        }
    }

    fn subject(&self) -> taskc_runtime::Subject {
        match self {
            EvalError::Train(error) => error.subject(),
            EvalError::Model(error) => error.subject(),
            EvalError::Plan(error) => error.subject(),
            EvalError::Run(error) => error.subject(),
            EvalError::Sim(error) => error.subject(),
            EvalError::Data(_) => taskc_runtime::Subject::section("demos"),
        }
    }
}
