//! The parts of the plans that come from the task file alone: layout, frames, columns,
//! model and controller settings, the runtime's defaults filling what the file leaves out,
//! and the checks of those settings against the demonstrations' sizes.

use taskc_runtime::caps;
use taskc_runtime::layout::{self, Layout};
use taskc_runtime::observations::Demonstration;
use taskc_runtime::plan::{
    Bound, Columns, ControllerPlan, FramePlan, Init, Limits, ModelPlan, Solver, TaskSpec,
};

use crate::errors::DataError;
use crate::task::{self, ControlWeight, LimitTarget, Task};

/// The largest dense system the batch LQT may build: (T x 2n)^2 values, 512 MiB.
pub const MAX_BATCH_VALUES: usize = 1 << 26;
/// The most values the time-varying Riccati gains may hold (T x 3n^2).
pub const MAX_GAIN_VALUES: usize = 1 << 28;
/// A horizon longer than this many times the longest demonstration is out of proportion.
pub const HORIZON_RATIO: usize = 10;

pub fn layout(task: &Task) -> Layout {
    let blocks = task
        .blocks
        .iter()
        .map(|block| layout::Block {
            name: block.name.clone(),
            space: block.space,
        })
        .collect();
    Layout::new(blocks, task.derivatives).expect("a checked task has a valid layout")
}

pub fn frames(task: &Task) -> Vec<FramePlan> {
    task.frames
        .iter()
        .map(|frame| FramePlan {
            name: frame.name.clone(),
            kind: frame.kind,
            acts_on: frame.acts_on.clone(),
            source: frame.source.clone(),
        })
        .collect()
}

pub fn columns(task: &Task) -> Columns {
    let names =
        |columns: &[task::Column]| columns.iter().map(|column| column.name.clone()).collect();
    Columns {
        values: task
            .blocks
            .iter()
            .map(|block| names(&block.columns))
            .collect(),
        rates: task
            .blocks
            .iter()
            .map(|block| block.rate_columns.as_deref().map(names))
            .collect(),
        clocks: task
            .blocks
            .iter()
            .filter(|block| block.clock)
            .map(|block| block.name.clone())
            .collect(),
    }
}

/// The model plan: the runtime's defaults, overridden by the file; then K checked against
/// the training demonstrations' lengths.
pub fn model_plan(task: &Task, training_lengths: &[usize]) -> Result<ModelPlan, DataError> {
    let m = &task.model;
    let mut plan = ModelPlan::new(m.k);
    let em = &mut plan.em;
    set(&mut em.alpha, m.alpha);
    set(&mut em.seed, m.seed);
    set(&mut em.cov_reg, m.cov_reg);
    set(&mut em.min_iter, m.min_iter);
    set(&mut em.max_iter, m.max_iter);
    set(&mut em.tol, m.tol);
    set(&mut em.acceleration, m.acceleration);
    set(&mut em.b0, m.b0);
    set(&mut em.update, m.update);
    em.sweeps = m.sweeps.unwrap_or_else(|| em.update.default_sweeps());
    set(&mut plan.topology, m.topology);
    plan.em.init = m
        .init
        .unwrap_or_else(|| ModelPlan::default_init(plan.topology));
    set(&mut plan.duration_floor, m.duration_floor);
    set(&mut plan.spread, m.spread);
    plan.d_max = m.d_max.map(|(steps, _)| steps);
    check_lengths(task, training_lengths)?;
    check_components(task, &plan, training_lengths)?;
    if let Some((d_max, span)) = m.d_max {
        // The one bound of every d_max, written or defaulted (training clamps its default
        // to the same), so that every model training writes is one `run` reads.
        let longest = training_lengths.iter().copied().max().unwrap_or(0);
        let limit = taskc_runtime::hsmm::d_max_limit(longest);
        if d_max > limit {
            return Err(DataError::Absurd {
                span,
                key: "d_max",
                reason: format!(
                    "is {d_max} steps, longer than the longest training demonstration ({longest} steps)"
                ),
                help: format!(
                    "no state can last longer than a whole demonstration: give at most {limit} steps, or leave `d_max` out to take it from the durations"
                ),
            });
        }
    }
    Ok(plan)
}

/// Demonstrations within the longest motion taskc plans over, and a duration floor within
/// the longest of them.
fn check_lengths(task: &Task, lengths: &[usize]) -> Result<(), DataError> {
    let longest = lengths.iter().copied().max().unwrap_or(0);
    if longest > caps::MAX_STEPS {
        return Err(DataError::Resource {
            span: task.demos.files_span,
            what: format!(
                "a training demonstration has {longest} rows, more than the {max_steps} steps taskc plans over", max_steps = caps::MAX_STEPS
            ),
            help: "downsample the recordings (and raise `dt` to match), or cut them into demonstrations".to_string(),
        });
    }
    if let Some(floor) = task.model.duration_floor
        && floor > longest as f64
    {
        return Err(DataError::Absurd {
            span: task.model.duration_floor_span.unwrap_or(task.model.k_span),
            key: "duration_floor",
            reason: format!(
                "is {floor} steps, longer than the longest training demonstration ({longest} steps)"
            ),
            help: format!(
                "the floor widens every state's duration: keep it well below a demonstration's length, at most {longest} steps"
            ),
        });
    }
    Ok(())
}

fn set<T: Copy>(slot: &mut T, value: Option<T>) {
    if let Some(value) = value {
        *slot = value;
    }
}

fn check_components(task: &Task, plan: &ModelPlan, lengths: &[usize]) -> Result<(), DataError> {
    let (k, span) = (plan.em.k, task.model.k_span);
    let points: usize = lengths.iter().sum();
    if k > points {
        return Err(DataError::TooManyComponents {
            span,
            k,
            reason: format!("the training demonstrations have {points} datapoints in all"),
            help: format!("use at most {points} components, or train on more demonstrations"),
        });
    }
    if plan.em.init == Init::KBins
        && let Some(shortest) = lengths.iter().copied().min()
        && shortest < k
    {
        return Err(DataError::TooManyComponents {
            span,
            k,
            reason: format!(
                "`init = kbins` cuts every demonstration into K bins, and the shortest has {shortest} steps"
            ),
            help: format!("use at most {shortest} components, or `init = kmeans`"),
        });
    }
    let bytes = caps::training_bytes(task.frames.len(), k, points, task.dimension());
    if bytes > caps::MAX_TRAINING_BYTES {
        return Err(DataError::Resource {
            span,
            what: format!(
                "training K = {k} components on {points} datapoints of dimension {} in {} frames needs about {} of memory",
                task.dimension(),
                task.frames.len(),
                gibibytes(bytes)
            ),
            help: format!(
                "taskc trains within {}: reduce `k`, downsample the demonstrations, or use fewer frames",
                gibibytes(caps::MAX_TRAINING_BYTES)
            ),
        });
    }
    Ok(())
}

fn gibibytes(bytes: u64) -> String {
    format!("{:.1} GiB", bytes as f64 / f64::from(1u32 << 30))
}

/// The controller plan: defaults, overridden by the file, with the horizon checked against
/// the demonstrations. The horizon defaults to the mean length of the training
/// demonstrations.
pub fn controller_plan(
    task: &Task,
    spec: &TaskSpec,
    training: &[&Demonstration],
    all_lengths: &[usize],
) -> Result<ControllerPlan, DataError> {
    let layout = &spec.layout;
    let n = layout.value_dim();
    let lengths: Vec<usize> = training
        .iter()
        .map(|demo| demo.trajectory.ncols())
        .collect();
    let mean = lengths.iter().sum::<usize>() as f64 / lengths.len().max(1) as f64;
    let horizon = task
        .controller
        .horizon
        .map_or((mean.round() as usize).max(2), |(steps, _)| steps);
    let mut plan = ControllerPlan::new(n, horizon);
    plan.control_weight = match &task.controller.r {
        Some(weight) => control_weight(task, weight),
        None => vec![ControllerPlan::default_control_weight(task.dt, spread(spec, training)); n],
    };
    set(&mut plan.q_reg, task.controller.q_reg);
    set(&mut plan.solver, task.controller.solver);
    set(&mut plan.reproduce, task.controller.reproduce);
    plan.limits = limits(task, layout);
    check_horizon(task, &plan, n, all_lengths)?;
    Ok(plan)
}

/// The mean variance, over the reproduced value coordinates (inputs left out), of the
/// training demonstrations: the data's scale for the default control weight.
fn spread(spec: &TaskSpec, training: &[&Demonstration]) -> f64 {
    let (_, outputs) = spec.input_coordinates();
    let points: usize = training.iter().map(|demo| demo.trajectory.ncols()).sum();
    if points < 2 || outputs.is_empty() {
        return 1.0;
    }
    let mut total = 0.0;
    for &i in &outputs {
        let values: Vec<f64> = training
            .iter()
            .flat_map(|demo| (0..demo.trajectory.ncols()).map(move |t| demo.trajectory[(i, t)]))
            .collect();
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        let squares: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
        total += squares / (values.len() - 1) as f64;
    }
    total / outputs.len() as f64
}

/// The diagonal of R, per coordinate of the layout's values.
fn control_weight(task: &Task, weight: &ControlWeight) -> Vec<f64> {
    let mut out = Vec::new();
    for block in &task.blocks {
        let value = match weight {
            ControlWeight::Uniform(value) => *value,
            ControlWeight::PerBlock(weights) => weights
                .iter()
                .find(|(name, _)| *name == block.name)
                .or(weights.first())
                .map_or(1.0, |(_, value)| *value),
        };
        out.extend(std::iter::repeat_n(value, block.space.dim()));
    }
    out
}

fn limits(task: &Task, layout: &Layout) -> Limits {
    let mut plan = Limits::none(layout.value_dim());
    let offsets: Vec<usize> = layout
        .segments()
        .iter()
        .filter(|segment| segment.order == 0)
        .map(|segment| segment.offset)
        .collect();
    for limit in &task.controller.limits {
        let Some(block) = task
            .blocks
            .iter()
            .position(|block| block.name == limit.block)
        else {
            continue;
        };
        let bounds = match limit.target {
            LimitTarget::Value => &mut plan.position,
            LimitTarget::Rate => &mut plan.velocity,
            LimitTarget::Control => &mut plan.control,
        };
        for (c, (min, max)) in limit.min.iter().zip(&limit.max).enumerate() {
            bounds[offsets[block] + c] = Bound::between(*min, *max);
        }
    }
    plan
}

fn check_horizon(
    task: &Task,
    plan: &ControllerPlan,
    n: usize,
    lengths: &[usize],
) -> Result<(), DataError> {
    let span = task
        .controller
        .horizon
        .map_or(task.demos.files_span, |(_, span)| span);
    let longest = lengths.iter().copied().max().unwrap_or(0);
    match horizon_problem(plan.horizon, plan.solver, n, longest, task.dt) {
        None => Ok(()),
        Some(HorizonProblem::Absurd { reason, help }) => Err(DataError::Absurd {
            span,
            key: "horizon",
            reason,
            help,
        }),
        Some(HorizonProblem::Resource { what, help }) => {
            Err(DataError::Resource { span, what, help })
        }
    }
}

/// What is wrong with a horizon: out of proportion to the demonstrations, or more work than
/// taskc allows.
pub enum HorizonProblem {
    Absurd { reason: String, help: String },
    Resource { what: String, help: String },
}

/// The checks of a horizon of `horizon` steps for a controller of `n` coordinates, against
/// the longest demonstration; shared by the task's horizon and `taskc run --horizon`.
pub fn horizon_problem(
    horizon: usize,
    solver: Solver,
    n: usize,
    longest: usize,
    dt: f64,
) -> Option<HorizonProblem> {
    if horizon < 2 {
        return Some(HorizonProblem::Absurd {
            reason: format!("is {horizon} step, and a reproduction needs at least two"),
            help: format!("a horizon near {longest} steps reproduces the whole skill"),
        });
    }
    if horizon > caps::MAX_STEPS {
        return Some(HorizonProblem::Resource {
            what: format!(
                "a horizon of {horizon} steps, more than the {max_steps} taskc plans over",
                max_steps = caps::MAX_STEPS
            ),
            help: "give a shorter horizon with --horizon".to_string(),
        });
    }
    if horizon > HORIZON_RATIO.saturating_mul(longest) {
        return Some(HorizonProblem::Absurd {
            reason: format!(
                "is {horizon} steps ({} s), more than {HORIZON_RATIO} times the longest demonstration ({longest} steps)",
                horizon as f64 * dt
            ),
            help: format!(
                "the model only knows what the demonstrations show: a horizon near {longest} steps reproduces the whole skill"
            ),
        });
    }
    let state = horizon.saturating_mul(2 * n);
    if solver == Solver::Batch && state.saturating_mul(state) > MAX_BATCH_VALUES {
        return Some(HorizonProblem::Resource {
            what: format!(
                "the batch LQT over {horizon} steps builds a dense {state} x {state} system"
            ),
            help:
                "use the Riccati solver, which gives the same motion in time linear in the horizon"
                    .to_string(),
        });
    }
    if horizon.saturating_mul(3 * n * n) > MAX_GAIN_VALUES {
        return Some(HorizonProblem::Resource {
            what: format!("the gains of {horizon} steps for {n} coordinates"),
            help: "shorten the horizon or the state".to_string(),
        });
    }
    None
}

impl HorizonProblem {
    /// The code of the task file's check of the same problem in `controller.horizon`.
    pub fn code(&self) -> &'static str {
        match self {
            HorizonProblem::Absurd { .. } => "E0209",
            HorizonProblem::Resource { .. } => "E0213",
        }
    }

    /// The problem as one sentence, for a horizon given to a reproduction.
    pub fn message(&self) -> String {
        match self {
            HorizonProblem::Absurd { reason, help } => format!("the horizon {reason}: {help}"),
            HorizonProblem::Resource { what, help } => {
                format!("this reproduction needs too much: {what}; {help}")
            }
        }
    }
}

/// The checks of [`horizon_problem`] for a reproduction of `program` over `horizon` steps
/// (as `taskc run --horizon` or Python's `reproduce(horizon=...)` asks), against the longest
/// of the task's demonstrations.
pub fn reproduction_horizon_problem(
    horizon: usize,
    lowered: &crate::Lowered,
    program: &taskc_runtime::plan::Program,
) -> Option<HorizonProblem> {
    let longest = lowered
        .demonstrations
        .values()
        .map(|demo| demo.trajectory.ncols())
        .max()
        .unwrap_or(0);
    horizon_problem(
        horizon,
        program.controller.solver,
        program.spec.layout.value_dim(),
        longest,
        program.spec.dt,
    )
}

/// The settings `task` leaves out, each with the value the plans took for it.
pub fn defaults(
    task: &Task,
    plan: &taskc_runtime::plan::TrainingPlan,
    program: &taskc_runtime::plan::Program,
) -> Vec<String> {
    let (m, em, c) = (&task.model, &plan.model.em, &task.controller);
    let mut out = Vec::new();
    let mut note = |missing: bool, text: String| {
        if missing {
            out.push(text);
        }
    };
    let topology = plan.model.topology.name();
    note(m.alpha.is_none(), format!("model.alpha = {}", em.alpha));
    note(
        m.init.is_none(),
        format!(
            "model.init = {} (the {topology} topology's)",
            em.init.name()
        ),
    );
    note(m.seed.is_none(), format!("model.seed = {}", em.seed));
    note(
        m.cov_reg.is_none(),
        format!("model.cov_reg = {:e}", em.cov_reg),
    );
    note(
        m.min_iter.is_none(),
        format!("model.em.min_iter = {}", em.min_iter),
    );
    note(
        m.max_iter.is_none(),
        format!("model.em.max_iter = {}", em.max_iter),
    );
    note(m.tol.is_none(), format!("model.em.tol = {:e}", em.tol));
    note(
        m.acceleration.is_none(),
        format!("model.em.acceleration = {}", em.acceleration.name()),
    );
    note(m.b0.is_none(), format!("model.semi_tied.b0 = {}", em.b0));
    note(
        m.update.is_none(),
        format!("model.semi_tied.update = {}", em.update.name()),
    );
    note(
        m.sweeps.is_none(),
        format!(
            "model.semi_tied.sweeps = {} (the {} update's)",
            em.sweeps,
            em.update.name()
        ),
    );
    note(
        plan.spec.temporal != taskc_runtime::plan::Temporal::None && m.topology.is_none(),
        format!("model.topology = {topology}"),
    );
    let hsmm = plan.spec.temporal == taskc_runtime::plan::Temporal::Hsmm;
    note(
        hsmm && m.d_max.is_none(),
        "model.hsmm.d_max = from the fitted durations".to_string(),
    );
    note(
        hsmm && m.duration_floor.is_none(),
        format!(
            "model.hsmm.duration_floor = {} steps",
            plan.model.duration_floor
        ),
    );
    let controller = &program.controller;
    // A regression without LQT has no controller settings to default.
    let controlled = controller.reproduce != taskc_runtime::plan::Reproduce::Gmr;
    note(
        c.horizon.is_none(),
        format!(
            "controller.horizon = {} steps (the training demonstrations' mean length)",
            controller.horizon
        ),
    );
    note(
        controlled && c.r.is_none(),
        format!(
            "controller.r = {:.3e} (the rule (10 dt)^4 / s^2, s^2 the training data's mean variance)",
            controller
                .control_weight
                .first()
                .copied()
                .unwrap_or_default()
        ),
    );
    note(
        controlled && c.q_reg.is_none(),
        format!("controller.q_reg = {:e}", controller.q_reg),
    );
    note(
        controlled && c.solver.is_none(),
        format!("controller.solver = {}", controller.solver.name()),
    );
    note(
        m.temporal.is_none(),
        format!("model.temporal = {}", plan.spec.temporal.name()),
    );
    note(
        c.reproduce.is_none(),
        format!("controller.reproduce = {}", controller.reproduce.name()),
    );
    out
}
