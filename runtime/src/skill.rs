//! A skill end to end: training the TP semi-tied HSMM from a plan's demonstrations, and
//! reproducing it for a situation (frames and a start state, or an operator's motion so far)
//! with the program's controller. This is what `taskc train`, `run` and `eval` execute.
//!
//! Training follows the author's code: EM for the TP semi-tied GMM first, then Baum-Welch
//! for the HMM starting from the mixture, then the durations of the HSMM from the Viterbi
//! paths. A reproduction adapts the components to the frames (Eqs. 13-14), plans the state
//! sequence from the observed states (Eqs. 15-16) and tracks the step-wise reference with
//! LQT (Eqs. 17-19) from the last observed state.

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use crate::em::TrainingReport;
use crate::error::{Coded, PlanError, Subject, TrainError};
use crate::frames::{Frame, FramePoses, align_gaussian, align_point};
use crate::gaussian::Gaussian;
use crate::gmm::{self, TpGmm};
use crate::gmr::Regression;
use crate::hmm::{self, Hmm};
use crate::hsmm::{self, Hsmm, PlanningError, StatePlan};
use crate::layout::Layout;
use crate::lqt::riccati::Gains;
use crate::lqt::{DoubleIntegrator, LqtError, Reference, Tracking};
use crate::observations::{Demonstration, Observations};
use crate::plan::{Demonstrations, Program, Reproduce, Role, Solver, Temporal, TrainingPlan};
use crate::pog::{self, PogError};

mod command;
mod replan;

pub use command::Command;
pub use replan::Replanner;

/// A trained skill: what training learned and what it did.
#[derive(Clone, Debug, PartialEq)]
pub struct Skill {
    pub model: Learned,
    pub mixture_report: TrainingReport,
    /// Baum-Welch's report; `None` for `temporal = none`, which stops after the mixture.
    pub hmm_report: Option<TrainingReport>,
}

/// What training learned, by the task's temporal model.
#[derive(Clone, Debug, PartialEq)]
pub enum Learned {
    /// The TP semi-tied GMM itself (`temporal = none`).
    Mixture(TpGmm),
    /// The HMM after Baum-Welch (`temporal = hmm`).
    Hmm(Hmm),
    /// The HSMM: the HMM with explicit durations (`temporal = hsmm`).
    Hsmm(Hsmm),
}

impl Learned {
    pub fn temporal(&self) -> Temporal {
        match self {
            Learned::Mixture(_) => Temporal::None,
            Learned::Hmm(_) => Temporal::Hmm,
            Learned::Hsmm(_) => Temporal::Hsmm,
        }
    }

    /// The components reproductions adapt to the frames: the mixture's, or the HMM's
    /// emissions.
    pub fn emissions(&self) -> &TpGmm {
        match self {
            Learned::Mixture(mixture) => mixture,
            Learned::Hmm(hmm) => &hmm.emissions,
            Learned::Hsmm(hsmm) => &hsmm.hmm.emissions,
        }
    }

    fn emissions_mut(&mut self) -> &mut TpGmm {
        match self {
            Learned::Mixture(mixture) => mixture,
            Learned::Hmm(hmm) => &mut hmm.emissions,
            Learned::Hsmm(hsmm) => &mut hsmm.hmm.emissions,
        }
    }

    /// The HMM, of an HMM or an HSMM.
    pub fn hmm(&self) -> Option<&Hmm> {
        match self {
            Learned::Mixture(_) => None,
            Learned::Hmm(hmm) => Some(hmm),
            Learned::Hsmm(hsmm) => Some(&hsmm.hmm),
        }
    }

    pub fn hsmm(&self) -> Option<&Hsmm> {
        match self {
            Learned::Hsmm(hsmm) => Some(hsmm),
            _ => None,
        }
    }

    pub fn states(&self) -> usize {
        self.emissions().components()
    }

    /// The log-likelihood of `data` (every demonstration together) under the temporal
    /// model: the mixture's `sum_t ln sum_i pi_i prod_j N(xi_t^(j) | ...)` (the denominator
    /// of Eq. 12), the HMM's forward pass, or the HSMM's explicit-duration
    /// forward pass (Eq. 15 with the emissions). No regulariser's penalty enters it.
    pub fn log_likelihood(&self, data: &Observations) -> Result<f64, TrainError> {
        match self {
            Learned::Mixture(mixture) => mixture.log_likelihood(data),
            Learned::Hmm(hmm) => hmm::log_likelihood(hmm, data),
            Learned::Hsmm(hsmm) => hsmm::log_likelihood(hsmm, data),
        }
    }
}

/// What a training stage reports as it goes: the stage, the iteration, the objective.
pub type Progress<'a> = &'a mut dyn FnMut(&str, usize, f64);

/// Trains the skill on the training demonstrations of `plan` (`demonstrations` holds all of
/// them, by number), optionally with another tying factor than the plan's. The plan is
/// checked first ([`TrainingPlan::check`]), and the demonstrations matched to its files
/// ([`TrainingPlan::with_role`]).
pub fn train(
    plan: &TrainingPlan,
    demonstrations: &Demonstrations,
    alpha: Option<f64>,
) -> Result<Skill, TrainError> {
    train_with(plan, demonstrations, alpha, &mut |_, _, _| {})
}

/// [`train`], reporting progress.
pub fn train_with(
    plan: &TrainingPlan,
    demonstrations: &Demonstrations,
    alpha: Option<f64>,
    progress: Progress<'_>,
) -> Result<Skill, TrainError> {
    plan.check()?;
    let training: Vec<Demonstration> = plan
        .with_role(demonstrations, Role::Train)?
        .into_iter()
        .map(|(_, demo)| demo.clone())
        .collect();
    let data = Observations::from_demonstrations(&plan.spec.layout, &training)?;
    let mut settings = plan.model.em.clone();
    if let Some(alpha) = alpha {
        settings.alpha = alpha;
    }
    let (mixture, mixture_report) =
        gmm::train_reporting(&data, &settings, &mut |iteration, objective| {
            progress("mixture", iteration, objective)
        })?;
    if plan.spec.temporal == Temporal::None {
        let mut mixture = mixture;
        crate::spread::widen(
            &mut mixture,
            &data,
            &training,
            &plan.spec.layout,
            plan.model.spread,
        )?;
        return Ok(Skill {
            model: Learned::Mixture(mixture),
            mixture_report,
            hmm_report: None,
        });
    }
    let start = hmm::hmm_from(&data, mixture, plan.model.topology)?;
    let (trained, hmm_report) =
        hmm::train_from_reporting(&data, &settings, start, &mut |iteration, objective| {
            progress("hsmm", iteration, objective)
        })?;
    let mut model = match plan.spec.temporal {
        Temporal::Hmm => Learned::Hmm(trained),
        _ => Learned::Hsmm(Hsmm::from_hmm(
            trained,
            &data,
            plan.model.duration_floor,
            plan.model.d_max,
        )?),
    };
    crate::spread::widen(
        model.emissions_mut(),
        &data,
        &training,
        &plan.spec.layout,
        plan.model.spread,
    )?;
    Ok(Skill {
        model,
        mixture_report,
        hmm_report: Some(hmm_report),
    })
}

#[derive(Clone, Debug, PartialEq, Error)]
pub enum RunError {
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error(transparent)]
    Planning(#[from] PlanningError),
    #[error(transparent)]
    Pog(#[from] PogError),
    #[error(transparent)]
    Lqt(#[from] LqtError),
    #[error("the model has {model} frames but the situation gives {given}")]
    Frames { model: usize, given: usize },
    #[error("a state has {found} values, but the layout has {expected}")]
    State { expected: usize, found: usize },
    #[error("value {} of the state at step {step} is not a finite number", index + 1)]
    NotFinite { step: usize, index: usize },
    #[error("step {step} has no command: the reproduction commands steps {first} to {last}")]
    Step {
        step: usize,
        first: usize,
        last: usize,
    },
    #[error(
        "the horizon ({horizon} steps) must be longer than the observed motion ({observed} steps)"
    )]
    Horizon { horizon: usize, observed: usize },
    #[error(
        "the QP solver is not in this build of taskc: rebuild with `cargo build --release --features qp` (it needs cmake)"
    )]
    QpUnavailable,
    #[error(
        "the model was trained with `temporal = {}`, and the task names `temporal = {}`: train it again",
        model.name(),
        task.name()
    )]
    Temporal { model: Temporal, task: Temporal },
    #[error(
        "a takeover continues a planned state sequence from the operator's motion, and `reproduce = {0}` regresses on the inputs from the start: give one observed state, or use `reproduce = lqt`"
    )]
    Takeover(&'static str),
    #[error(
        "the regression of component {0}'s outputs on the inputs failed: its input covariance is not positive definite"
    )]
    Regression(usize),
}

/// An observed state must be a datapoint of the layout, every value finite: a NaN would
/// pass through the forward variable and the controller into every command.
pub fn check_state(layout: &Layout, point: &DVector<f64>, step: usize) -> Result<(), RunError> {
    if point.len() != layout.dim() {
        return Err(RunError::State {
            expected: layout.dim(),
            found: point.len(),
        });
    }
    match point.iter().position(|value| !value.is_finite()) {
        Some(index) => Err(RunError::NotFinite { step, index }),
        None => Ok(()),
    }
}

/// A situation to reproduce the skill in: the frames' poses (one per step of the horizon
/// for frames that move, else constant) and the motion so far, at least the current state
/// (each a datapoint of the layout).
#[derive(Clone, Debug)]
pub struct Situation {
    pub frames: Vec<FramePoses>,
    pub observed: Vec<DVector<f64>>,
}

/// A reproduction: the motion (`[positions; velocities]` at every step, 2n x T, observed
/// steps included), the HSMM plan, and the controller's gains over the planned steps.
#[derive(Clone, Debug, PartialEq)]
pub struct Reproduction {
    pub states: DMatrix<f64>,
    pub plan: StatePlan,
    pub gains: Vec<Gains>,
    /// The reference mean `[mu^x; mu^v]` tracked at each step from the last observed one on.
    pub targets: Vec<DVector<f64>>,
    /// Steps given by the situation (the operator's) before the controller took over.
    pub observed: usize,
}

/// The LQT state `[x; dx]` (2n) of a datapoint (n or 2n values).
fn lqt_state(layout: &Layout, point: &DVector<f64>) -> DVector<f64> {
    let n = layout.value_dim();
    let mut state = DVector::zeros(2 * n);
    state
        .rows_mut(0, point.len().min(2 * n))
        .copy_from(&point.rows(0, point.len().min(2 * n)));
    state
}

/// Where a reproduction starts when nothing says: at the mean of the most likely first
/// state (the most probable component of a mixture), adapted to the frames' first poses,
/// at rest (as the author's code does).
pub fn default_start(
    program: &Program,
    model: &Learned,
    frames: &[FramePoses],
) -> Result<DVector<f64>, RunError> {
    let emissions = model.emissions();
    if frames.len() != emissions.frames.len() {
        return Err(RunError::Frames {
            model: emissions.frames.len(),
            given: frames.len(),
        });
    }
    let first: Vec<Frame> = frames.iter().map(|poses| poses.at(0).clone()).collect();
    let components = pog::adapt(emissions, &program.spec.layout, &first)?;
    let weights = model.hmm().map_or(&emissions.priors, |hmm| &hmm.initial);
    let state = (0..model.states())
        .max_by(|&a, &b| weights[a].total_cmp(&weights[b]).then(b.cmp(&a)))
        .unwrap_or(0);
    let n = program.spec.layout.value_dim();
    let mut start = DVector::zeros(program.spec.layout.dim());
    start
        .rows_mut(0, n)
        .copy_from(&components[state].mean.rows(0, n));
    // A product of Gaussians averages quaternions: bring the mean back to unit norm.
    for segment in program.spec.layout.quaternions() {
        let o = segment.offset;
        let unit = crate::quat::normalize([start[o], start[o + 1], start[o + 2], start[o + 3]]);
        start.rows_mut(o, 4).copy_from_slice(&unit);
    }
    Ok(start)
}

/// What [`reproduce`] checks before it plans: the program, the model's temporal model
/// against the task's, the planning work of the horizon, the frames and the states.
fn check_situation(
    program: &Program,
    model: &Learned,
    situation: &Situation,
    horizon: usize,
) -> Result<(), RunError> {
    program.check()?;
    if model.temporal() != program.spec.temporal {
        return Err(RunError::Temporal {
            model: model.temporal(),
            task: program.spec.temporal,
        });
    }
    if let Some(hsmm) = model.hsmm() {
        hsmm.check_planning(horizon)?;
    }
    let emissions = model.emissions();
    if situation.frames.len() != emissions.frames.len() {
        return Err(RunError::Frames {
            model: emissions.frames.len(),
            given: situation.frames.len(),
        });
    }
    let observed = situation.observed.len();
    if observed == 0 || horizon <= observed {
        return Err(RunError::Horizon { horizon, observed });
    }
    for (step, point) in situation.observed.iter().enumerate() {
        check_state(&program.spec.layout, point, step)?;
    }
    Ok(())
}

/// Reproduces the skill for `situation` over `horizon` steps, as the program's
/// `reproduce` says: LQT on the temporal model's plan, or regression on the inputs.
pub fn reproduce(
    program: &Program,
    model: &Learned,
    situation: &Situation,
    horizon: usize,
) -> Result<Reproduction, RunError> {
    check_situation(program, model, situation, horizon)?;
    let layout = &program.spec.layout;
    let emissions = model.emissions();
    let observed = situation.observed.len();
    match program.controller.reproduce {
        Reproduce::Lqt => {
            let adapted = Adapted::new(emissions, layout, situation, horizon)?;
            track_plan(program, model, &adapted, situation, horizon)
        }
        regression => {
            if observed > 1 {
                return Err(RunError::Takeover(regression.name()));
            }
            regress_inputs(program, emissions, situation, horizon)
        }
    }
}

/// The components adapted to the frames at each step, each brought to the hemisphere of
/// the current state's quaternions. Frames are adapted to once per pose they hold: once for
/// frames that do not move, and once per change for frames that move now and then (an
/// object moved during a served motion).
struct Adapted {
    sets: Vec<Vec<Gaussian>>,
    /// The set of each step (empty: the one set serves every step).
    steps: Vec<usize>,
    /// The current state: the last observed one.
    current: Vec<f64>,
}

impl Adapted {
    fn new(
        model: &TpGmm,
        layout: &Layout,
        situation: &Situation,
        horizon: usize,
    ) -> Result<Adapted, RunError> {
        let frames_at = |t: usize| -> Vec<Frame> {
            situation
                .frames
                .iter()
                .map(|poses| poses.at(t).clone())
                .collect()
        };
        let constant = situation
            .frames
            .iter()
            .all(|poses| matches!(poses, FramePoses::Constant(_)));
        let mut held = frames_at(0);
        let mut sets = vec![pog::adapt(model, layout, &held)?];
        let mut steps = Vec::new();
        // The steps after the first and before the current one are never read: the forward
        // variable weighs the observed steps by the frames' first poses, and tracking starts
        // at the current step. They are given the first step's set.
        let now = situation.observed.len().saturating_sub(1);
        if !constant {
            steps.push(0);
            for t in 1..horizon {
                if t < now {
                    steps.push(0);
                    continue;
                }
                // Compared in place: a clone per step would cost more than the comparison.
                let same = situation
                    .frames
                    .iter()
                    .zip(&held)
                    .all(|(poses, frame)| poses.at(t) == frame);
                if !same {
                    held = frames_at(t);
                    sets.push(pog::adapt(model, layout, &held)?);
                }
                steps.push(sets.len() - 1);
            }
        }
        let current = situation.observed[situation.observed.len() - 1]
            .as_slice()
            .to_vec();
        align_sets(&mut sets, layout, &current);
        Ok(Adapted {
            sets,
            steps,
            current,
        })
    }

    /// The index in `sets` of step `t`'s components.
    fn set_of(&self, t: usize) -> usize {
        self.steps.get(t).copied().unwrap_or(0)
    }

    fn at(&self, t: usize) -> &Vec<Gaussian> {
        &self.sets[self.set_of(t)]
    }
}

/// Every component of `sets` brought to the hemisphere of `current`'s quaternions.
fn align_sets(sets: &mut [Vec<Gaussian>], layout: &Layout, current: &[f64]) {
    for gaussian in sets.iter_mut().flatten() {
        align_gaussian(
            layout,
            &mut gaussian.mean,
            &mut gaussian.covariance,
            current,
        );
    }
}

/// LQT tracking the state sequence the HSMM or HMM plans from the observed states.
fn track_plan(
    program: &Program,
    model: &Learned,
    adapted: &Adapted,
    situation: &Situation,
    horizon: usize,
) -> Result<Reproduction, RunError> {
    let layout = &program.spec.layout;
    let aligned_observations = aligned_to(layout, &situation.observed, &adapted.current);
    let plan = match model {
        Learned::Hsmm(hsmm) => {
            hsmm::plan(layout, hsmm, adapted.at(0), &aligned_observations, horizon)
        }
        Learned::Hmm(hmm) => {
            hsmm::plan_hmm(layout, hmm, adapted.at(0), &aligned_observations, horizon)
        }
        Learned::Mixture(_) => return Err(PlanError::NoTemporalModel.into()),
    };
    track_planned(program, adapted, plan, &aligned_observations, horizon)
}

/// The observed points with their quaternions in the hemisphere of `current`'s.
fn aligned_to(layout: &Layout, observed: &[DVector<f64>], current: &[f64]) -> Vec<DVector<f64>> {
    observed
        .iter()
        .map(|point| {
            let mut point = point.clone();
            align_point(layout, point.as_mut_slice(), current);
            point
        })
        .collect()
}

/// LQT on `plan` from the last of the `observed` points (aligned to `adapted`'s current
/// state): the reference from the last observed step on is the planned states' components
/// (at the step's frames when they move).
fn track_planned(
    program: &Program,
    adapted: &Adapted,
    plan: StatePlan,
    observed: &[DVector<f64>],
    horizon: usize,
) -> Result<Reproduction, RunError> {
    let layout = &program.spec.layout;
    let steps = observed.len();
    let (mut targets, sequence) =
        step_targets(&plan.states[steps - 1..], |t| adapted.at(steps - 1 + t));
    chain_hemispheres(layout, &mut targets, &adapted.current);
    let tracked = track(program, &targets, sequence, observed, horizon)?;
    Ok(Reproduction {
        states: tracked.states,
        plan,
        gains: tracked.gains,
        targets: tracked.targets,
        observed: steps,
    })
}

/// What LQT gives: the states over the whole horizon, the gains and the targets tracked.
struct Tracked {
    states: DMatrix<f64>,
    gains: Vec<Gains>,
    targets: Vec<DVector<f64>>,
}

/// LQT from the last observed state through `targets` (Gaussians over the layout's
/// coordinates, tracked in `sequence`). With inputs, only the outputs are controlled: the
/// targets are their marginals, and the inputs of every step are their own values.
fn track(
    program: &Program,
    targets: &[Gaussian],
    sequence: Vec<usize>,
    observations: &[DVector<f64>],
    horizon: usize,
) -> Result<Tracked, RunError> {
    let layout = &program.spec.layout;
    let observed = observations.len();
    let outputs = Outputs::of(program);
    let n = outputs.coordinates.len();
    let targets: Vec<Gaussian> = match &outputs.selection {
        None => targets.to_vec(),
        Some(selection) => targets.iter().map(|g| g.marginal(selection)).collect(),
    };
    let reference = Reference::from_gaussians(&targets, sequence, program.controller.q_reg, n)?;
    let weights: Vec<f64> = outputs
        .coordinates
        .iter()
        .map(|&i| program.controller.control_weight[i])
        .collect();
    let tracking = Tracking {
        system: DoubleIntegrator {
            coordinates: n,
            dt: program.spec.dt,
        },
        reference,
        control_weight: DMatrix::from_diagonal(&DVector::from_vec(weights)),
    };
    let start = outputs.lqt_state(layout, &observations[observed - 1]);
    let tracked_targets = tracking
        .reference
        .sequence
        .iter()
        .map(|&i| tracking.reference.means[i].clone())
        .collect();
    let (solution, gains) = match program.controller.solver {
        Solver::Riccati => crate::lqt::riccati::solve(&tracking, &start)?,
        Solver::Batch => (crate::lqt::batch::solve(&tracking, &start)?, Vec::new()),
        Solver::Qp => (
            solve_qp(&tracking, &start, &outputs.limits(program))?,
            Vec::new(),
        ),
    };
    let remaining = horizon - observed + 1;
    let mut controlled = DMatrix::zeros(2 * n, horizon);
    for (t, point) in observations.iter().enumerate().take(observed - 1) {
        controlled.set_column(t, &outputs.lqt_state(layout, point));
    }
    // The controller's quaternions are brought back to unit norm; the observed steps,
    // including the start, are kept exactly as given.
    let mut moved = solution.states.columns(1, remaining - 1).into_owned();
    crate::lqt::renormalise_quaternions(&outputs.layout, &mut moved);
    controlled.set_column(observed - 1, &start);
    controlled
        .columns_mut(observed, remaining - 1)
        .copy_from(&moved);
    Ok(Tracked {
        states: outputs.with_inputs(program, &controlled, &observations[0]),
        gains,
        targets: tracked_targets,
    })
}

/// The coordinates a controller moves: every value coordinate, or the outputs of a task
/// with inputs.
struct Outputs {
    /// Value coordinates of the layout that are outputs, in order.
    coordinates: Vec<usize>,
    /// `Some` when there are inputs to leave out.
    selection: Option<Vec<usize>>,
    /// The outputs' blocks with first derivatives: the LQT state's layout.
    layout: Layout,
}

impl Outputs {
    fn of(program: &Program) -> Outputs {
        let spec = &program.spec;
        let blocks: Vec<_> = spec
            .layout
            .blocks()
            .iter()
            .filter(|block| !spec.inputs.contains(&block.name))
            .cloned()
            .collect();
        let layout = Layout::new(blocks, 1).expect("the outputs of a valid layout are one");
        if spec.inputs.is_empty() {
            let n = spec.layout.value_dim();
            return Outputs {
                coordinates: (0..n).collect(),
                selection: None,
                layout,
            };
        }
        let (_, outputs) = spec.input_coordinates();
        Outputs {
            coordinates: outputs.clone(),
            selection: Some(outputs),
            layout,
        }
    }

    /// The LQT state `[x; dx]` of the outputs of a datapoint (rates zero where the layout
    /// has none).
    fn lqt_state(&self, layout: &Layout, point: &DVector<f64>) -> DVector<f64> {
        match &self.selection {
            None => lqt_state(layout, point),
            Some(selection) => {
                let n = selection.len();
                let mut state = DVector::zeros(2 * n);
                for (k, &i) in selection.iter().enumerate() {
                    state[k] = point[i];
                }
                state
            }
        }
    }

    /// The box limits of the output coordinates.
    fn limits(&self, program: &Program) -> crate::plan::Limits {
        let limits = &program.controller.limits;
        let pick = |bounds: &Vec<crate::plan::Bound>| -> Vec<crate::plan::Bound> {
            self.coordinates.iter().map(|&i| bounds[i]).collect()
        };
        crate::plan::Limits {
            position: pick(&limits.position),
            velocity: pick(&limits.velocity),
            control: pick(&limits.control),
        }
    }

    /// `[x; dx]` over every value coordinate from the outputs' (2n_out x T): each input
    /// advances by `dt` a step from its value in `first` (its rate is 1).
    fn with_inputs(
        &self,
        program: &Program,
        controlled: &DMatrix<f64>,
        first: &DVector<f64>,
    ) -> DMatrix<f64> {
        let Some(selection) = &self.selection else {
            return controlled.clone();
        };
        let spec = &program.spec;
        let n = spec.layout.value_dim();
        let horizon = controlled.ncols();
        let mut states = DMatrix::zeros(2 * n, horizon);
        let (inputs, _) = spec.input_coordinates();
        let m = selection.len();
        for t in 0..horizon {
            for (k, &i) in selection.iter().enumerate() {
                states[(i, t)] = controlled[(k, t)];
                states[(n + i, t)] = controlled[(m + k, t)];
            }
            for &i in &inputs {
                states[(i, t)] = first[i] + t as f64 * spec.dt;
                states[(n + i, t)] = 1.0;
            }
        }
        states
    }
}

/// The regressions of a reproduction by GMR (one per pose the frames hold) and the
/// regression of each step. A model of one frame that is the identity,
/// without quaternions to align, is regressed from its own components; otherwise from the
/// components adapted to the frames (Eq. 14).
fn regressions(
    program: &Program,
    model: &TpGmm,
    situation: &Situation,
    horizon: usize,
    tracking: bool,
) -> Result<(Vec<Regression>, Vec<usize>), RunError> {
    let layout = &program.spec.layout;
    let (inputs, outputs) = program.spec.input_coordinates();
    if let [FramePoses::Constant(frame)] = situation.frames.as_slice()
        && !tracking
        && layout.quaternions().next().is_none()
        && frame.is_identity(layout)
    {
        let own = &model.frames[0];
        let regression = Regression::means_only_of(
            &model.priors,
            &own.means,
            &own.covariances,
            &inputs,
            &outputs,
        )
        .map_err(RunError::Regression)?;
        return Ok((vec![regression], vec![0; horizon]));
    }
    let adapted = Adapted::new(model, layout, situation, horizon)?;
    let build = |set: &Vec<Gaussian>| {
        let prepare = if tracking {
            Regression::new
        } else {
            Regression::means_only
        };
        prepare(&model.priors, set, &inputs, &outputs).map_err(RunError::Regression)
    };
    let regressions = adapted.sets.iter().map(build).collect::<Result<_, _>>()?;
    let steps = (0..horizon).map(|t| adapted.set_of(t)).collect();
    Ok((regressions, steps))
}

/// Gaussian mixture regression of the outputs on the inputs at every step (`gmr`), or LQT
/// tracking the regression's Gaussians (`gmr_lqt`). The inputs advance by `dt` a step from
/// their value in the first observed state.
fn regress_inputs(
    program: &Program,
    model: &TpGmm,
    situation: &Situation,
    horizon: usize,
) -> Result<Reproduction, RunError> {
    let spec = &program.spec;
    let (inputs, outputs) = spec.input_coordinates();
    let first = &situation.observed[0];
    // Only a tracking controller needs the regression's covariance.
    let tracking = program.controller.reproduce == Reproduce::GmrLqt;
    let (regressions, steps) = regressions(program, model, situation, horizon, tracking)?;
    let k = model.components();
    let mut occupancy = DMatrix::zeros(k, horizon);
    let mut states = Vec::with_capacity(horizon);
    let mut targets = Vec::new();
    let m = outputs.len();
    // The regression's means, then their rates by differences (below).
    let mut controlled = DMatrix::zeros(2 * m, horizon);
    let mut responsibilities = Vec::with_capacity(k);
    let mut x = DVector::zeros(inputs.len());
    for t in 0..horizon {
        for (value, &i) in x.iter_mut().zip(&inputs) {
            *value = first[i] + t as f64 * spec.dt;
        }
        let regression = &regressions[steps[t]];
        if tracking {
            let (gaussian, weights) = regression.at(&x);
            targets.push(gaussian);
            responsibilities = weights;
        } else {
            let mean = &mut controlled.as_mut_slice()[2 * m * t..2 * m * t + m];
            regression.mean_into(x.as_slice(), &mut responsibilities, mean);
        }
        states.push(crate::hsmm::argmax(&responsibilities));
        occupancy.column_mut(t).copy_from_slice(&responsibilities);
    }
    let plan = StatePlan { states, occupancy };
    let outputs_of = Outputs::of(program);
    if tracking {
        // One target per step: the regression at that step, from the observed state.
        let full: Vec<Gaussian> = targets.iter().map(|g| embed(g, &outputs, spec)).collect();
        let tracked = track(
            program,
            &full,
            (0..horizon).collect(),
            &situation.observed,
            horizon,
        )?;
        return Ok(Reproduction {
            states: tracked.states,
            plan,
            gains: tracked.gains,
            targets: tracked.targets,
            observed: 1,
        });
    }
    let means: Vec<DVector<f64>> = (0..horizon)
        .map(|t| DVector::from_column_slice(&controlled.as_slice()[2 * m * t..2 * m * t + m]))
        .collect();
    // The means' rates by differences, quaternions brought to unit norm.
    for c in 0..m {
        let series: Vec<f64> = (0..horizon).map(|t| controlled[(c, t)]).collect();
        for (t, rate) in crate::data::differentiate(&series, spec.dt)
            .into_iter()
            .enumerate()
        {
            controlled[(m + c, t)] = rate;
        }
    }
    crate::lqt::renormalise_quaternions(&outputs_of.layout, &mut controlled);
    Ok(Reproduction {
        states: outputs_of.with_inputs(program, &controlled, first),
        plan,
        gains: Vec::new(),
        targets: means,
        observed: 1,
    })
}

/// A Gaussian over the outputs as one over every value coordinate, for [`track`] to take
/// the outputs' marginal of: the inputs get a unit variance and no correlation, which the
/// marginal drops.
fn embed(gaussian: &Gaussian, outputs: &[usize], spec: &crate::plan::TaskSpec) -> Gaussian {
    let n = spec.layout.value_dim();
    let mut mean = DVector::zeros(n);
    let mut covariance = DMatrix::identity(n, n);
    for (a, &i) in outputs.iter().enumerate() {
        mean[i] = gaussian.mean[a];
        for (b, &j) in outputs.iter().enumerate() {
            covariance[(i, j)] = gaussian.covariance[(a, b)];
        }
    }
    Gaussian::new(mean, covariance)
}

#[cfg(feature = "qp")]
fn solve_qp(
    tracking: &Tracking,
    start: &DVector<f64>,
    limits: &crate::plan::Limits,
) -> Result<crate::lqt::Solution, RunError> {
    Ok(crate::lqt::qp::solve(tracking, start, limits)?)
}

#[cfg(not(feature = "qp"))]
fn solve_qp(
    _: &Tracking,
    _: &DVector<f64>,
    _: &crate::plan::Limits,
) -> Result<crate::lqt::Solution, RunError> {
    Err(RunError::QpUnavailable)
}

/// Brings each target's quaternions into the hemisphere of the target before it (the first
/// into the current state's), in the order they are tracked. Aligning every target to the
/// start instead would flip those of a turn beyond 180 degrees and send the controller the
/// long way round between two consecutive targets.
fn chain_hemispheres(layout: &Layout, targets: &mut [Gaussian], current: &[f64]) {
    let mut reference = current.to_vec();
    for target in targets.iter_mut() {
        align_gaussian(layout, &mut target.mean, &mut target.covariance, &reference);
        reference = target.mean.as_slice().to_vec();
    }
}

/// The distinct (step, component) targets of a state sequence, each component's Gaussian
/// taken at the step it is first planned (components move only with moving frames).
fn step_targets<'c>(
    states: &[usize],
    components: impl Fn(usize) -> &'c Vec<Gaussian>,
) -> (Vec<Gaussian>, Vec<usize>) {
    let mut targets: Vec<(usize, usize, Gaussian)> = Vec::new();
    let mut sequence = Vec::with_capacity(states.len());
    for (t, &state) in states.iter().enumerate() {
        let index = match targets.iter().position(|(component, at, _)| {
            *component == state && (*at == t || same_set(&components, *at, t))
        }) {
            Some(index) => index,
            None => {
                targets.push((state, t, components(t)[state].clone()));
                targets.len() - 1
            }
        };
        sequence.push(index);
    }
    (
        targets
            .into_iter()
            .map(|(_, _, gaussian)| gaussian)
            .collect(),
        sequence,
    )
}

fn same_set<'c>(components: &impl Fn(usize) -> &'c Vec<Gaussian>, a: usize, b: usize) -> bool {
    std::ptr::eq(components(a), components(b))
}

/// The situation of a demonstration: its frames and its first state.
pub fn situation_of(demonstration: &Demonstration, observed: usize) -> Situation {
    let observed = observed.clamp(1, demonstration.trajectory.ncols());
    Situation {
        frames: demonstration.frames.clone(),
        observed: (0..observed)
            .map(|t| demonstration.trajectory.column(t).into_owned())
            .collect(),
    }
}

impl Coded for RunError {
    fn code(&self) -> &'static str {
        match self {
            RunError::Plan(error) => error.code(),
            RunError::Planning(error) => error.code(),
            RunError::Pog(error) => error.code(),
            RunError::Lqt(error) => error.code(),
            RunError::Frames { .. } => "E0401",
            RunError::State { .. } => "E0402",
            RunError::NotFinite { .. } => "E0418",
            RunError::Step { .. } => "E0419",
            RunError::Horizon { .. } => "E0403",
            RunError::QpUnavailable => "E0404",
            RunError::Temporal { .. } => "E0415",
            RunError::Takeover(_) => "E0416",
            RunError::Regression(_) => "E0417",
        }
    }

    fn subject(&self) -> Subject {
        match self {
            RunError::Plan(error) => error.subject(),
            RunError::Planning(error) => error.subject(),
            RunError::Pog(error) => error.subject(),
            RunError::Lqt(error) => error.subject(),
            RunError::Frames { .. } => Subject::section("frame"),
            RunError::State { .. } | RunError::NotFinite { .. } => Subject::section("state"),
            RunError::Step { .. } => Subject::key("controller", "horizon"),
            RunError::Horizon { .. } => Subject::key("controller", "horizon"),
            RunError::QpUnavailable => Subject::key("controller", "solver"),
            RunError::Temporal { .. } => Subject::key("model", "temporal"),
            RunError::Takeover(_) => Subject::key("controller", "reproduce"),
            RunError::Regression(_) => Subject::key("task", "input"),
        }
    }
}
