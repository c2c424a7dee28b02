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
use crate::gmm;
use crate::hmm;
use crate::hsmm::{self, Hsmm, PlanningError, StatePlan};
use crate::layout::Layout;
use crate::lqt::riccati::Gains;
use crate::lqt::{DoubleIntegrator, LqtError, Reference, Tracking};
use crate::observations::{Demonstration, Observations};
use crate::plan::{Demonstrations, Program, Role, Solver, TrainingPlan};
use crate::pog::{self, PogError};

/// A trained skill: the HSMM and what training did.
#[derive(Clone, Debug, PartialEq)]
pub struct Skill {
    pub hsmm: Hsmm,
    pub mixture_report: TrainingReport,
    pub hmm_report: TrainingReport,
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
    let start = hmm::hmm_from(&data, mixture, plan.model.topology)?;
    let (trained, hmm_report) =
        hmm::train_from_reporting(&data, &settings, start, &mut |iteration, objective| {
            progress("hsmm", iteration, objective)
        })?;
    let hsmm = Hsmm::from_hmm(trained, &data, plan.model.duration_floor, plan.model.d_max)?;
    Ok(Skill {
        hsmm,
        mixture_report,
        hmm_report,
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
    #[error(
        "the horizon ({horizon} steps) must be longer than the observed motion ({observed} steps)"
    )]
    Horizon { horizon: usize, observed: usize },
    #[error(
        "the QP solver is not in this build of taskc: rebuild with `cargo build --release --features qp` (it needs cmake)"
    )]
    QpUnavailable,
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
/// state, adapted to the frames' first poses, at rest (as the author's code does).
pub fn default_start(
    program: &Program,
    hsmm: &Hsmm,
    frames: &[FramePoses],
) -> Result<DVector<f64>, RunError> {
    let model = &hsmm.hmm.emissions;
    if frames.len() != model.frames.len() {
        return Err(RunError::Frames {
            model: model.frames.len(),
            given: frames.len(),
        });
    }
    let first: Vec<Frame> = frames.iter().map(|poses| poses.at(0).clone()).collect();
    let components = pog::adapt(model, &program.spec.layout, &first)?;
    let state = (0..hsmm.states())
        .max_by(|&a, &b| {
            hsmm.hmm.initial[a]
                .total_cmp(&hsmm.hmm.initial[b])
                .then(b.cmp(&a))
        })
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

/// Reproduces the skill for `situation` over `horizon` steps.
pub fn reproduce(
    program: &Program,
    hsmm: &Hsmm,
    situation: &Situation,
    horizon: usize,
) -> Result<Reproduction, RunError> {
    program.check()?;
    hsmm.check_planning(horizon)?;
    let layout = &program.spec.layout;
    let model = &hsmm.hmm.emissions;
    if situation.frames.len() != model.frames.len() {
        return Err(RunError::Frames {
            model: model.frames.len(),
            given: situation.frames.len(),
        });
    }
    let observed = situation.observed.len();
    if observed == 0 || horizon <= observed {
        return Err(RunError::Horizon { horizon, observed });
    }
    if let Some(point) = situation
        .observed
        .iter()
        .find(|point| point.len() != layout.dim())
    {
        return Err(RunError::State {
            expected: layout.dim(),
            found: point.len(),
        });
    }
    // The components adapted to the frames at each step (once, for frames that do not move).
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
    let mut components_at = vec![pog::adapt(model, layout, &frames_at(0))?];
    if !constant {
        for t in 1..horizon {
            components_at.push(pog::adapt(model, layout, &frames_at(t))?);
        }
    }
    // Every component brought to the hemisphere of the current state's quaternions.
    let current = situation.observed[observed - 1].as_slice().to_vec();
    for set in &mut components_at {
        for gaussian in set.iter_mut() {
            align_gaussian(
                layout,
                &mut gaussian.mean,
                &mut gaussian.covariance,
                &current,
            );
        }
    }
    let components = |t: usize| &components_at[if constant { 0 } else { t }];
    let aligned_observations: Vec<DVector<f64>> = situation
        .observed
        .iter()
        .map(|point| {
            let mut point = point.clone();
            align_point(layout, point.as_mut_slice(), &current);
            point
        })
        .collect();
    let plan = hsmm::plan(hsmm, components(0), &aligned_observations, horizon);
    let remaining = horizon - observed + 1;
    // The reference from the last observed step on: targets are the planned states'
    // components (at the step's frames when they move).
    let (mut targets, sequence) = step_targets(&plan.states[observed - 1..], |t| {
        components(observed - 1 + t)
    });
    chain_hemispheres(layout, &mut targets, &current);
    let n = layout.value_dim();
    let reference = Reference::from_gaussians(&targets, sequence, program.controller.q_reg, n)?;
    let tracking = Tracking {
        system: DoubleIntegrator {
            coordinates: n,
            dt: program.spec.dt,
        },
        reference,
        control_weight: DMatrix::from_diagonal(&DVector::from_vec(
            program.controller.control_weight.clone(),
        )),
    };
    let start = lqt_state(layout, &aligned_observations[observed - 1]);
    let targets = tracking
        .reference
        .sequence
        .iter()
        .map(|&i| tracking.reference.means[i].clone())
        .collect();
    let (solution, gains) = match program.controller.solver {
        Solver::Riccati => crate::lqt::riccati::solve(&tracking, &start)?,
        Solver::Batch => (crate::lqt::batch::solve(&tracking, &start)?, Vec::new()),
        Solver::Qp => (solve_qp(&tracking, &start, program)?, Vec::new()),
    };
    let mut states = DMatrix::zeros(2 * n, horizon);
    for (t, point) in aligned_observations.iter().enumerate().take(observed - 1) {
        states.set_column(t, &lqt_state(layout, point));
    }
    // The controller's quaternions are brought back to unit norm; the observed steps,
    // including the start, are kept exactly as given.
    let mut controlled = solution.states.columns(1, remaining - 1).into_owned();
    crate::lqt::renormalise_quaternions(&value_layout(layout), &mut controlled);
    states.set_column(observed - 1, &start);
    states
        .columns_mut(observed, remaining - 1)
        .copy_from(&controlled);
    Ok(Reproduction {
        states,
        plan,
        gains,
        targets,
        observed,
    })
}

#[cfg(feature = "qp")]
fn solve_qp(
    tracking: &Tracking,
    start: &DVector<f64>,
    program: &Program,
) -> Result<crate::lqt::Solution, RunError> {
    Ok(crate::lqt::qp::solve(
        tracking,
        start,
        &program.controller.limits,
    )?)
}

#[cfg(not(feature = "qp"))]
fn solve_qp(_: &Tracking, _: &DVector<f64>, _: &Program) -> Result<crate::lqt::Solution, RunError> {
    Err(RunError::QpUnavailable)
}

/// The layout of LQT states: the blocks with first derivatives, whatever the model's order.
fn value_layout(layout: &Layout) -> Layout {
    Layout::new(layout.blocks().to_vec(), 1).expect("a valid layout stays valid with derivatives")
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
            RunError::Horizon { .. } => "E0403",
            RunError::QpUnavailable => "E0404",
        }
    }

    fn subject(&self) -> Subject {
        match self {
            RunError::Plan(error) => error.subject(),
            RunError::Planning(error) => error.subject(),
            RunError::Pog(error) => error.subject(),
            RunError::Lqt(error) => error.subject(),
            RunError::Frames { .. } => Subject::section("frame"),
            RunError::State { .. } => Subject::section("state"),
            RunError::Horizon { .. } => Subject::key("controller", "horizon"),
            RunError::QpUnavailable => Subject::key("controller", "solver"),
        }
    }
}
