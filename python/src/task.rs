//! `taskc.Task`: a task file compiled with its demonstrations; training and Table I.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use serde_json::json;
use taskc_compiler::{Compilation, FsLoader, Lowered, compile_path};
use taskc_runtime::Coded;
use taskc_runtime::frames::FrameKind;
use taskc_runtime::plan::FrameSource;
use taskc_runtime::skill::{self, Skill};

use crate::errors::{self, TaskError, TrainError};
use crate::model::Model;
use crate::worker::interruptible;

/// What a task keeps: the files it was compiled from (to locate runtime errors in) and the
/// lowered plans with the demonstrations.
pub struct Compiled {
    pub path: PathBuf,
    pub compilation: Compilation,
    pub lowered: Lowered,
}

/// A task file compiled with its demonstrations: `Task.load(path)`.
#[pyclass(module = "taskc", frozen)]
pub struct Task {
    pub inner: Arc<Compiled>,
}

impl Task {
    pub fn load_path(py: Python<'_>, path: PathBuf) -> PyResult<Task> {
        let compiled = compile_path(&path, &FsLoader).map_err(|error| {
            errors::coded::<TaskError>(py, None, format!("{}: {error}", path.display()))
        })?;
        match compiled.lowered {
            Some(lowered) => Ok(Task {
                inner: Arc::new(Compiled {
                    path,
                    compilation: compiled.compilation,
                    lowered,
                }),
            }),
            None => Err(errors::task_error(py, &compiled.compilation)),
        }
    }
}

#[pymethods]
impl Task {
    /// Checks and compiles the task at `path` and reads its demonstrations; raises
    /// `TaskError` with every diagnostic.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Task> {
        Task::load_path(py, path)
    }

    /// The task's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.lowered.plan.spec.task.clone()
    }

    /// The time step in seconds.
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.lowered.plan.spec.dt
    }

    /// The names of a datapoint's values, in layout order (as a trajectory file's columns).
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.inner
            .lowered
            .program
            .spec
            .columns
            .value_names(&self.inner.lowered.program.spec.layout)
            .into_iter()
            .flatten()
            .collect()
    }

    /// The names of the rates' columns where the demonstrations have them (empty for a
    /// block whose rates are computed): a start state may give them after the values.
    #[getter]
    fn rate_columns(&self) -> Vec<String> {
        self.inner
            .lowered
            .program
            .spec
            .columns
            .rates
            .iter()
            .flatten()
            .flatten()
            .cloned()
            .collect()
    }

    /// The demonstrations' numbers.
    #[getter]
    fn demonstrations(&self) -> Vec<usize> {
        self.inner.lowered.demonstrations.keys().copied().collect()
    }

    /// The frames a situation needs, in order: `(name, kind, columns)` with kind `pose`,
    /// `pose2` or `affine`; a frame the task fixes (identity or constant) has no columns.
    fn frames(&self) -> Vec<(String, String, Vec<String>)> {
        let spec = &self.inner.lowered.program.spec;
        spec.frames
            .iter()
            .map(|frame| {
                let columns = match &frame.source {
                    FrameSource::Columns { prefix, .. } => {
                        let dim = frame_dim(frame, &spec.layout);
                        frame.kind.columns(prefix, dim)
                    }
                    _ => Vec::new(),
                };
                (frame.name.clone(), frame.kind.name().to_string(), columns)
            })
            .collect()
    }

    /// The warnings of the task file (errors were raised by `load`).
    fn check(&self) -> Vec<errors::Diagnostic> {
        let compilation = &self.inner.compilation;
        compilation
            .diagnostics
            .iter()
            .map(|item| {
                let file = compilation.file(item.file);
                crate::errors::diagnostic_of(&item.diagnostic, &file.path, &file.text)
            })
            .collect()
    }

    /// The training plan and reproduction program as JSON text: what `taskc compile
    /// --format json` prints.
    fn compile_json(&self) -> String {
        let lowered = &self.inner.lowered;
        let value = json!({
            "plan": lowered.plan,
            "program": lowered.program,
            "defaults": lowered.defaults,
        });
        serde_json::to_string_pretty(&value).expect("plans are plain data") + "\n"
    }

    /// Trains the skill on the training split (with another tying factor if `alpha` is
    /// given). The interpreter is released while it runs; Ctrl-C raises KeyboardInterrupt.
    #[pyo3(signature = (alpha=None, progress=false))]
    fn train(&self, py: Python<'_>, alpha: Option<f64>, progress: bool) -> PyResult<Model> {
        let inner = Arc::clone(&self.inner);
        let skill = interruptible(py, move || {
            let lowered = &inner.lowered;
            let mut report = |stage: &str, iteration: usize, objective: f64| {
                if progress {
                    eprint!("\r{stage}: iteration {iteration}, objective {objective:.6}    ");
                }
            };
            let result =
                skill::train_with(&lowered.plan, &lowered.demonstrations, alpha, &mut report);
            if progress {
                eprintln!();
            }
            result
        })?;
        let skill: Skill = skill.map_err(|error| {
            errors::runtime::<TrainError>(py, &error, Some(&self.inner.compilation))
        })?;
        Ok(Model::new(skill, Some(Arc::clone(&self.inner))))
    }

    /// For python/benches/bench.py: the seconds of each of `repeats` calls of `skill::train`
    /// at `alpha`, timed in Rust on this thread: what `train(alpha)` does without Python's
    /// side of it (the worker thread, the model object).
    fn _time_train(&self, py: Python<'_>, alpha: f64, repeats: usize) -> PyResult<Vec<f64>> {
        let lowered = &self.inner.lowered;
        py.detach(|| {
            (0..repeats)
                .map(|_| {
                    let started = std::time::Instant::now();
                    let skill = skill::train(&lowered.plan, &lowered.demonstrations, Some(alpha));
                    let seconds = started.elapsed().as_secs_f64();
                    std::hint::black_box(skill).map(|_| seconds)
                })
                .collect::<Result<Vec<f64>, _>>()
        })
        .map_err(|error| errors::runtime::<TrainError>(py, &error, Some(&self.inner.compilation)))
    }

    /// Table I as JSON text: for each alpha, train on the train split and reproduce every
    /// demonstration; the rows of `taskc eval --format json`.
    #[pyo3(signature = (alphas=vec![0.0, 0.5, 1.0]))]
    fn eval_json(&self, py: Python<'_>, alphas: Vec<f64>) -> PyResult<String> {
        if let Some(alpha) = alphas
            .iter()
            .find(|alpha| !taskc_runtime::plan::ALPHA_RANGE.contains(*alpha))
        {
            return Err(errors::data(
                py,
                "E0603",
                format!("alphas has {alpha}, but a tying factor is between 0 and 1"),
            ));
        }
        let inner = Arc::clone(&self.inner);
        let rows = interruptible(py, move || {
            let lowered = &inner.lowered;
            taskc_eval::evaluate(
                &lowered.plan,
                &lowered.program,
                &lowered.demonstrations,
                &alphas,
                taskc_eval::Trials::default(),
            )
        })?;
        let rows: Vec<serde_json::Value> = rows
            .iter()
            .map(|(alpha, row)| match row {
                Ok(row) => serde_json::to_value(row).expect("rows are plain data"),
                Err(error) => {
                    json!({ "alpha": alpha, "code": error.code(), "error": error.to_string() })
                }
            })
            .collect();
        let value = json!({ "task": self.inner.lowered.plan.spec.task, "rows": rows });
        Ok(serde_json::to_string_pretty(&value).expect("rows are plain data") + "\n")
    }

    fn __repr__(&self) -> String {
        format!("Task({:?}, {})", self.name(), self.inner.path.display())
    }
}

/// The columns a frame of kind `kind` (`pose`, `pose2`, `affine`) named `prefix` is read
/// from, over `dim` coordinates for an affine one; None for an unknown kind. The array route
/// writes its frames under these names.
#[pyfunction]
pub fn frame_columns(kind: &str, prefix: &str, dim: usize) -> Option<Vec<String>> {
    FrameKind::ALL
        .into_iter()
        .find(|known| known.name() == kind)
        .map(|known| known.columns(prefix, dim))
}

/// The coordinates an affine frame acts on: the sum of its blocks' dimensions.
pub fn frame_dim(
    frame: &taskc_runtime::plan::FramePlan,
    layout: &taskc_runtime::layout::Layout,
) -> usize {
    match frame.kind {
        FrameKind::Affine => layout
            .blocks()
            .iter()
            .filter(|block| frame.acts_on.contains(&block.name))
            .map(|block| block.space.dim())
            .sum(),
        _ => 0,
    }
}
