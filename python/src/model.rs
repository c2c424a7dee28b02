//! `taskc.Model` (a trained skill: its components per frame, its temporal model, adaptation
//! and reproduction) and `taskc.Trajectory` (a reproduction as arrays).

use std::path::PathBuf;
use std::sync::Arc;

use nalgebra::{DMatrix, DVector};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray2};
use pyo3::prelude::*;
use taskc_compiler::lower::settings::reproduction_horizon_problem;
use taskc_runtime::Coded;
use taskc_runtime::data::{CsvTable, frames_of, states_of};
use taskc_runtime::error::TrainError;
use taskc_runtime::frames::{Frame, FramePoses};
use taskc_runtime::gmm::TpGmm;
use taskc_runtime::layout::Layout;
use taskc_runtime::model_file::ModelFile;
use taskc_runtime::observations::Observations;
use taskc_runtime::plan::{Program, Solver};
use taskc_runtime::skill::{self, Learned, Reproduction, Situation, Skill, situation_of};
use taskc_runtime::{pog, trajectory};
use taskc_sim::scene::Scene;

use crate::errors::{self, ModelError, RunError};
use crate::task::{Compiled, Task};
use crate::worker::{interruptible, released};

/// A trained skill, from `Task.train` or `Model.load`.
#[pyclass(module = "taskc", frozen)]
pub struct Model {
    skill: Arc<Skill>,
    task: Option<Arc<Compiled>>,
    task_name: String,
    layout: Layout,
    frame_names: Vec<String>,
}

impl Model {
    pub fn new(skill: Skill, task: Option<Arc<Compiled>>) -> Model {
        let compiled = task.as_ref().expect("a trained model has its task");
        let spec = &compiled.lowered.plan.spec;
        Model {
            skill: Arc::new(skill),
            task_name: spec.task.clone(),
            layout: spec.layout.clone(),
            frame_names: spec.frame_names(),
            task,
        }
    }

    fn emissions(&self) -> &TpGmm {
        self.skill.model.emissions()
    }

    fn frame_index(&self, frame: &Bound<'_, PyAny>) -> PyResult<usize> {
        if let Ok(index) = frame.extract::<usize>() {
            if index < self.frame_names.len() {
                return Ok(index);
            }
            return Err(errors::data(
                frame.py(),
                "E0602",
                format!(
                    "frame {index}: the model has frames 0 to {}",
                    self.frame_names.len() - 1
                ),
            ));
        }
        if frame.is_instance_of::<pyo3::types::PyInt>() {
            return Err(errors::data(
                frame.py(),
                "E0602",
                format!(
                    "frame {frame}: the model has frames 0 to {}",
                    self.frame_names.len() - 1
                ),
            ));
        }
        let name: String = frame.extract()?;
        self.frame_names
            .iter()
            .position(|n| *n == name)
            .ok_or_else(|| {
                errors::data(
                    frame.py(),
                    "E0602",
                    format!(
                        "the model has no frame `{name}`; its frames are {}",
                        self.frame_names.join(", ")
                    ),
                )
            })
    }

    fn compiled(&self, py: Python<'_>, what: &str) -> PyResult<&Arc<Compiled>> {
        self.task.as_ref().ok_or_else(|| {
            errors::data(
                py,
                "E0603",
                format!("{what} needs the task: load the model with `Model.load(path, task)`"),
            )
        })
    }
}

fn matrix_rows(m: &DMatrix<f64>) -> Array2<f64> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(r, c)| m[(r, c)])
}

fn vectors(rows: &[DVector<f64>]) -> Array2<f64> {
    let d = rows.first().map_or(0, |v| v.len());
    Array2::from_shape_fn((rows.len(), d), |(i, j)| rows[i][j])
}

fn stack(matrices: &[DMatrix<f64>]) -> Array3<f64> {
    let d = matrices.first().map_or(0, |m| m.nrows());
    Array3::from_shape_fn((matrices.len(), d, d), |(i, r, c)| matrices[i][(r, c)])
}

/// A table of named columns from Python (`header`, `rows`: one row per step) as the CSV
/// table the runtime reads frames and states from.
fn table(
    py: Python<'_>,
    name: &str,
    header: Vec<String>,
    rows: PyReadonlyArray2<'_, f64>,
) -> PyResult<CsvTable> {
    let rows = rows.as_array();
    if rows.ncols() != header.len() {
        return Err(errors::data(
            py,
            "E0601",
            format!(
                "{name}: {} columns of values for {} names",
                rows.ncols(),
                header.len()
            ),
        ));
    }
    if rows.nrows() == 0 {
        return Err(errors::data(py, "E0601", format!("{name}: no rows")));
    }
    let path = PathBuf::from(format!("<{name}>"));
    // A file's values are checked as they are parsed; these never were.
    for (r, row) in rows.outer_iter().enumerate() {
        if let Some(c) = row.iter().position(|v| !v.is_finite()) {
            let error = taskc_runtime::data::DataError::NotFinite {
                path,
                row: r + 1,
                column: header[c].clone(),
            };
            return Err(errors::data_of(py, &error));
        }
    }
    Ok(CsvTable {
        path,
        header,
        rows: rows.outer_iter().map(|row| row.to_vec()).collect(),
    })
}

#[pymethods]
impl Model {
    /// Reads a model file (as `taskc train` writes it). With `task` (a `Task` or a task
    /// file's path) it is checked against the task, and can reproduce.
    #[staticmethod]
    #[pyo3(signature = (path, task=None))]
    fn load(py: Python<'_>, path: PathBuf, task: Option<&Bound<'_, PyAny>>) -> PyResult<Model> {
        let text =
            taskc_runtime::input::read_text(&path, taskc_runtime::caps::MAX_MODEL_FILE_BYTES)
                .map_err(|error| {
                    errors::coded::<ModelError>(
                        py,
                        None,
                        format!("cannot read the model {}: {error}", path.display()),
                    )
                })?;
        let located = |error: taskc_runtime::model_file::ModelFileError| {
            let mut err = errors::runtime::<ModelError>(py, &error, None);
            err = errors::coded::<ModelError>(
                py,
                Some(taskc_runtime::Coded::code(&error)),
                format!("{}: {err}", path.display()),
            );
            err
        };
        let compiled = match task {
            None => None,
            Some(task) => Some(match task.cast::<Task>() {
                Ok(task) => Arc::clone(&task.get().inner),
                Err(_) => {
                    let path: PathBuf = task.extract()?;
                    let loaded = Task::load_path(py, path)?;
                    loaded.inner
                }
            }),
        };
        match compiled {
            Some(compiled) => {
                let spec = &compiled.lowered.plan.spec;
                let skill = ModelFile::read(
                    &text,
                    &spec.task,
                    &compiled.lowered.program.spec.layout,
                    &spec.frame_names(),
                )
                .map_err(located)?;
                Ok(Model::new(skill, Some(compiled)))
            }
            None => {
                let file = ModelFile::from_json(&text).map_err(located)?;
                let skill = file.to_skill().map_err(located)?;
                Ok(Model {
                    skill: Arc::new(skill),
                    task: None,
                    task_name: file.task,
                    layout: file.layout,
                    frame_names: file.frames,
                })
            }
        }
    }

    /// Writes the model file (atomically; a FIFO or device is written into, never replaced).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let file = ModelFile::from_skill(
            &self.task_name,
            &self.layout,
            &self.frame_names,
            &self.skill,
        );
        taskc_runtime::output::write(&path, file.to_json().as_bytes())
            .map_err(|error| errors::coded::<ModelError>(py, None, error.to_string()))
    }

    /// K, the number of components (states).
    #[getter]
    fn k(&self) -> usize {
        self.emissions().components()
    }

    /// D, a datapoint's dimension.
    #[getter]
    fn dim(&self) -> usize {
        self.emissions().dim()
    }

    #[getter]
    fn alpha(&self) -> f64 {
        self.emissions().alpha
    }

    /// `none`, `hmm` or `hsmm`.
    #[getter]
    fn temporal(&self) -> &'static str {
        self.skill.model.temporal().name()
    }

    #[getter]
    fn frames(&self) -> Vec<String> {
        self.frame_names.clone()
    }

    #[getter]
    fn task(&self) -> String {
        self.task_name.clone()
    }

    /// The mixing weights `pi_i` (K,).
    fn priors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from(self.emissions().priors.clone()).into_pyarray(py)
    }

    /// `mu_i^(j)` of frame `frame` (a name or an index), K x D.
    fn means<'py>(
        &self,
        py: Python<'py>,
        frame: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let j = self.frame_index(frame)?;
        Ok(vectors(&self.emissions().frames[j].means).into_pyarray(py))
    }

    /// `Sigma_i^(j)` of frame `frame` (Eq. 10), K x D x D.
    fn covariances<'py>(
        &self,
        py: Python<'py>,
        frame: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let j = self.frame_index(frame)?;
        Ok(stack(&self.emissions().frames[j].covariances).into_pyarray(py))
    }

    /// The semi-tied factors of frame `frame`: `(H, diagonals)`, the shared directions as
    /// columns (D x D) and each component's diagonal (K x D), so that `Sigma_i = H
    /// diag(diagonals[i]) H^T` at alpha = 1 (Eq. 9); None for alpha = 0.
    #[allow(clippy::type_complexity)]
    fn semi_tied<'py>(
        &self,
        py: Python<'py>,
        frame: &Bound<'py, PyAny>,
    ) -> PyResult<Option<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)>> {
        let j = self.frame_index(frame)?;
        Ok(self.emissions().frames[j]
            .semi_tied
            .as_ref()
            .map(|factors| {
                (
                    matrix_rows(&factors.h).into_pyarray(py),
                    vectors(&factors.diagonals).into_pyarray(py),
                )
            }))
    }

    /// Each state's duration `(mean, std)` in steps (K x 2), or None without an HSMM.
    fn durations<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.skill.model.hsmm().map(|hsmm| {
            let d = &hsmm.durations;
            Array2::from_shape_fn(
                (d.len(), 2),
                |(i, c)| if c == 0 { d[i].mean } else { d[i].std },
            )
            .into_pyarray(py)
        })
    }

    /// The initial state probabilities (K,) of the HMM or HSMM; None for a mixture.
    fn initial<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.skill
            .model
            .hmm()
            .map(|hmm| Array1::from(hmm.initial.clone()).into_pyarray(py))
    }

    /// The transitions between states (K x K, row to column): the HSMM's, without
    /// self-transitions, or the HMM's; None for a mixture.
    fn transitions<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        match &self.skill.model {
            Learned::Hsmm(hsmm) => Some(matrix_rows(&hsmm.transitions).into_pyarray(py)),
            Learned::Hmm(hmm) => Some(matrix_rows(&hmm.transitions).into_pyarray(py)),
            Learned::Mixture(_) => None,
        }
    }

    /// The components adapted to the frames (Eq. 14): `(means K x D, covariances K x D x
    /// D)`. The frames come as the columns of a frames file (`header`, one row; the
    /// package's `adapt` builds them from arrays).
    #[allow(clippy::type_complexity)]
    fn adapt_rows<'py>(
        &self,
        py: Python<'py>,
        header: Vec<String>,
        rows: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray3<f64>>)> {
        let compiled = self.compiled(py, "adapt")?;
        let spec = &compiled.lowered.program.spec;
        let frames = frames_of(&table(py, "frames", header, rows)?, spec)
            .map_err(|e| errors::data_of(py, &e))?;
        let first: Vec<Frame> = frames.iter().map(|poses| poses.at(0).clone()).collect();
        let adapted = pog::adapt(self.emissions(), &spec.layout, &first)
            .map_err(|error| errors::runtime::<RunError>(py, &error, None))?;
        let means: Vec<DVector<f64>> = adapted.iter().map(|g| g.mean.clone()).collect();
        let covariances: Vec<DMatrix<f64>> = adapted.iter().map(|g| g.covariance.clone()).collect();
        Ok((
            vectors(&means).into_pyarray(py),
            stack(&covariances).into_pyarray(py),
        ))
    }

    /// Reproduces the skill (the package's `reproduce` builds the arguments): in the
    /// situation of demonstration `demo` (its first `takeover` steps observed, default 1),
    /// or of the frames given as columns (`header`, `rows`) from `start` (state columns:
    /// one row, or the motion so far) or the model's default start; over `horizon` steps
    /// (default the demonstration's length, else the task's horizon); with `solver`
    /// (`riccati`, `batch`, `qp`) instead of the task's.
    #[pyo3(signature = (demo=None, takeover=None, frames=None, start=None, horizon=None, solver=None))]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn reproduce_with(
        &self,
        py: Python<'_>,
        demo: Option<usize>,
        takeover: Option<usize>,
        frames: Option<(Vec<String>, PyReadonlyArray2<'_, f64>)>,
        start: Option<(Vec<String>, PyReadonlyArray2<'_, f64>)>,
        horizon: Option<usize>,
        solver: Option<String>,
    ) -> PyResult<Trajectory> {
        let compiled = Arc::clone(self.compiled(py, "reproduce")?);
        let lowered = &compiled.lowered;
        let program = with_solver(py, &lowered.program, solver)?;
        let (situation, length) = match (demo, frames) {
            (Some(number), None) => {
                let count = lowered.demonstrations.len();
                let demo = lowered.demonstrations.get(&number).ok_or_else(|| {
                    errors::data(
                        py,
                        "E0603",
                        format!("demo {number}: the task has demonstrations 1 to {count}"),
                    )
                })?;
                let steps = takeover.unwrap_or(1);
                let length = demo.trajectory.ncols();
                if steps == 0 || steps >= length {
                    return Err(errors::data(
                        py,
                        "E0603",
                        format!(
                            "takeover {steps}: the operator's motion must be 1 to {} steps of the demonstration's {length}",
                            length - 1
                        ),
                    ));
                }
                (situation_of(demo, steps), Some(length))
            }
            (None, Some((header, rows))) => {
                if takeover.is_some() {
                    return Err(errors::data(
                        py,
                        "E0603",
                        "takeover takes the first steps of `demo`; with frames, give the motion so far as `start`",
                    ));
                }
                let spec = &program.spec;
                let frames: Vec<FramePoses> = frames_of(&table(py, "frames", header, rows)?, spec)
                    .map_err(|e| errors::data_of(py, &e))?;
                let observed = match start {
                    Some((header, rows)) => states_of(&table(py, "start", header, rows)?, spec)
                        .map_err(|e| errors::data_of(py, &e))?,
                    None => vec![
                        skill::default_start(&program, &self.skill.model, &frames).map_err(
                            |e| errors::runtime::<RunError>(py, &e, Some(&compiled.compilation)),
                        )?,
                    ],
                };
                (Situation { frames, observed }, None)
            }
            (Some(_), Some(_)) => {
                return Err(errors::data(
                    py,
                    "E0603",
                    "give the situation as `demo` or as `frames`, not both",
                ));
            }
            (None, None) => {
                return Err(errors::data(
                    py,
                    "E0603",
                    "give the situation: `demo=N` or `frames=...`",
                ));
            }
        };
        let horizon = horizon.or(length).unwrap_or(program.controller.horizon);
        if let Some(problem) = reproduction_horizon_problem(horizon, &compiled.lowered, &program) {
            return Err(errors::data(py, problem.code(), problem.message()));
        }
        let reproduction = if is_quick(&program, &self.skill.model, horizon) {
            released(py, || {
                skill::reproduce(&program, &self.skill.model, &situation, horizon)
            })
        } else {
            let skill = Arc::clone(&self.skill);
            let shared = Arc::new(program.clone());
            interruptible(py, move || {
                skill::reproduce(&shared, &skill.model, &situation, horizon)
            })?
        }
        .map_err(|error| errors::runtime::<RunError>(py, &error, Some(&compiled.compilation)))?;
        Ok(Trajectory::of(&program, &reproduction))
    }

    /// For python/benches/bench.py: the seconds of each of `repeats` calls of
    /// `skill::reproduce` in demonstration `demo`'s situation, timed in Rust on this thread:
    /// what `reproduce(demo=demo)` does, without Python's side of it.
    fn _time_reproduce(&self, py: Python<'_>, demo: usize, repeats: usize) -> PyResult<Vec<f64>> {
        let compiled = self.compiled(py, "_time_reproduce")?;
        let lowered = &compiled.lowered;
        let demo = lowered.demonstrations.get(&demo).ok_or_else(|| {
            errors::data(
                py,
                "E0603",
                format!("demo {demo}: the task has no such demonstration"),
            )
        })?;
        let situation = situation_of(demo, 1);
        let horizon = demo.trajectory.ncols();
        released(py, || {
            (0..repeats)
                .map(|_| {
                    let started = std::time::Instant::now();
                    let reproduction =
                        skill::reproduce(&lowered.program, &self.skill.model, &situation, horizon);
                    let seconds = started.elapsed().as_secs_f64();
                    std::hint::black_box(reproduction).map(|_| seconds)
                })
                .collect::<Result<Vec<f64>, _>>()
        })
        .map_err(|error| errors::runtime::<RunError>(py, &error, None))
    }

    /// Reproduces the skill in the task's scene, executes it on the simulated arm and checks
    /// it (`taskc run --sim`): `(report, trajectory, joints, dt)` with the report as the
    /// JSON text of `taskc run --sim --format json`, and the arm's joint angles (N x 7,
    /// rad) at the execution's finer steps of `dt` seconds.
    #[pyo3(signature = (initial_angle=None, horizon=None, solver=None))]
    #[allow(clippy::type_complexity)]
    fn simulate_json<'py>(
        &self,
        py: Python<'py>,
        initial_angle: Option<f64>,
        horizon: Option<usize>,
        solver: Option<String>,
    ) -> PyResult<(String, Trajectory, Bound<'py, PyArray2<f64>>, f64)> {
        let compiled = Arc::clone(self.compiled(py, "simulate")?);
        let program = with_solver(py, &compiled.lowered.program, solver)?;
        let scene = scene_of(py, &program, initial_angle)?;
        let horizon = horizon.unwrap_or(program.controller.horizon);
        if let Some(problem) = reproduction_horizon_problem(horizon, &compiled.lowered, &program) {
            return Err(errors::data(py, problem.code(), problem.message()));
        }
        let skill = Arc::clone(&self.skill);
        let program = Arc::new(program);
        let shared = Arc::clone(&program);
        let run = interruptible(py, move || {
            let arm = taskc_sim::Arm::baxter_right();
            taskc_eval::run_scene(&shared, &skill.model, &scene, &arm, horizon)
                .map(|run| (run, scene.describe()))
        })?
        .map_err(|error| errors::runtime::<RunError>(py, &error, Some(&compiled.compilation)))?;
        let (run, described) = run;
        let report = run.report.summary(described, horizon);
        let joints = &run.execution.joints;
        let dof = joints.first().map_or(0, |q| q.len());
        let angles = Array2::from_shape_fn((joints.len(), dof), |(t, j)| joints[t][j]);
        Ok((
            serde_json::to_string(&report).expect("a report is plain data"),
            Trajectory::of(&program, &run.reproduction),
            angles.into_pyarray(py),
            run.execution.dt,
        ))
    }

    /// The log-likelihood of demonstrations `numbers` of `task` (default all of them) under
    /// the model's temporal model (`Learned::log_likelihood`), and their number of
    /// datapoints. The task must have the model's layout and frames.
    #[pyo3(signature = (task, numbers=None))]
    fn log_likelihood_of(
        &self,
        py: Python<'_>,
        task: &Task,
        numbers: Option<Vec<usize>>,
    ) -> PyResult<(f64, usize)> {
        let compiled = Arc::clone(&task.inner);
        let spec = &compiled.lowered.plan.spec;
        if spec.layout != self.layout || spec.frame_names() != self.frame_names {
            return Err(errors::data(
                py,
                "E0602",
                format!(
                    "the data have the layout and frames of task `{}` ({} values; frames {}), the model those of `{}` ({} values; frames {})",
                    spec.task,
                    spec.layout.dim(),
                    spec.frame_names().join(", "),
                    self.task_name,
                    self.layout.dim(),
                    self.frame_names.join(", ")
                ),
            ));
        }
        let all = &compiled.lowered.demonstrations;
        let numbers = numbers.unwrap_or_else(|| all.keys().copied().collect());
        let mut demos = Vec::with_capacity(numbers.len());
        for number in &numbers {
            let demo = all.get(number).ok_or_else(|| {
                errors::data(
                    py,
                    "E0603",
                    format!(
                        "demo {number}: the task has demonstrations 1 to {}",
                        all.len()
                    ),
                )
            })?;
            demos.push(demo.clone());
        }
        let skill = Arc::clone(&self.skill);
        let layout = self.layout.clone();
        let scored = interruptible(py, move || {
            let data = Observations::from_demonstrations(&layout, &demos)?;
            let total = skill.model.log_likelihood(&data)?;
            Ok::<_, TrainError>((total, data.points()))
        })?;
        scored.map_err(|error| errors::data(py, error.code(), error.to_string()))
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(task={:?}, K={}, D={}, alpha={}, temporal={})",
            self.task_name,
            self.k(),
            self.dim(),
            self.alpha(),
            self.temporal()
        )
    }
}

/// The work of a reproduction without the QP below which it runs on the caller's thread:
/// the HSMM plan's `K d_max T` plus the Riccati recursion's `T n^3` (the valve's, K = 7,
/// d_max = 100, T = 200, n = 14, is 0.7 million, 0.5 ms); 30 million is some 20 ms.
const QUICK_WORK: u64 = 30_000_000;

/// Whether a reproduction is bounded to a few milliseconds (see [`QUICK_WORK`]).
fn is_quick(program: &Program, model: &Learned, horizon: usize) -> bool {
    if program.controller.solver == Solver::Qp {
        return false;
    }
    let (t, n) = (horizon as u64, program.spec.layout.value_dim() as u64);
    let k = model.states() as u64;
    let d_max = model.hsmm().map_or(1, |hsmm| hsmm.d_max as u64);
    let solve = match program.controller.solver {
        Solver::Batch => t.saturating_mul(n).saturating_pow(3),
        _ => t.saturating_mul(n.saturating_pow(3)),
    };
    k.saturating_mul(d_max)
        .saturating_mul(t)
        .saturating_add(solve)
        <= QUICK_WORK
}

/// The task's program, with the solver named `solver` instead of its own if one is.
fn with_solver(py: Python<'_>, program: &Program, solver: Option<String>) -> PyResult<Program> {
    let mut program = program.clone();
    if let Some(name) = solver {
        program.controller.solver = Solver::ALL
            .into_iter()
            .find(|solver| solver.name() == name)
            .ok_or_else(|| {
                errors::data(
                    py,
                    "E0603",
                    format!("solver `{name}`: the solvers are riccati, batch and qp"),
                )
            })?;
    }
    Ok(program)
}

/// The task's scene, with the valve's initial angle `initial_angle` (degrees) if given.
fn scene_of(py: Python<'_>, program: &Program, initial_angle: Option<f64>) -> PyResult<Scene> {
    let Some(plan) = &program.scene else {
        return Err(errors::data(
            py,
            "E0603",
            format!(
                "task `{}` has no scene to simulate; add one, e.g. `scene {{ valve {{ initial_angle = 90 deg }} }}`",
                program.spec.task
            ),
        ));
    };
    let scene = Scene::from_plan(plan);
    match initial_angle {
        None => Ok(scene),
        Some(degrees) => scene
            .with_initial_angle(degrees)
            .map_err(|error| errors::data(py, "E0603", error.message("initial_angle"))),
    }
}

/// A reproduction: `array` (T x C, the columns of `taskc run`'s trajectory file, `t` and
/// `state` included), `columns` (their names), `states` (the planned state per step,
/// 1-based) and `forward` (T x K, the rescaled forward variable).
#[pyclass(module = "taskc", frozen)]
pub struct Trajectory {
    array: Array2<f64>,
    #[pyo3(get)]
    columns: Vec<String>,
    states: Array1<i64>,
    forward: Array2<f64>,
}

impl Trajectory {
    fn of(program: &Program, reproduction: &Reproduction) -> Trajectory {
        let columns = trajectory::header(program);
        let (rows, steps) = reproduction.states.shape();
        let array = Array2::from_shape_fn((steps, rows + 2), |(t, c)| match c {
            0 => t as f64 * program.spec.dt,
            c if c <= rows => reproduction.states[(c - 1, t)],
            _ => (reproduction.plan.states[t] + 1) as f64,
        });
        let states = Array1::from_iter(reproduction.plan.states.iter().map(|&s| s as i64 + 1));
        let shares = reproduction.plan.shares();
        let forward = Array2::from_shape_fn((steps, shares.nrows()), |(t, i)| shares[(i, t)]);
        Trajectory {
            array,
            columns,
            states,
            forward,
        }
    }
}

#[pymethods]
impl Trajectory {
    #[getter]
    fn array<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.array.clone().into_pyarray(py)
    }

    #[getter]
    fn states<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.states.clone().into_pyarray(py)
    }

    #[getter]
    fn forward<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.forward.clone().into_pyarray(py)
    }

    fn __len__(&self) -> usize {
        self.array.nrows()
    }

    fn __repr__(&self) -> String {
        format!(
            "Trajectory({} steps, columns {:?})",
            self.array.nrows(),
            self.columns
        )
    }
}
