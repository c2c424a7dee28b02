//! The second phase: a checked task and its demonstrations become the runtime's
//! [`TrainingPlan`] and [`Program`]. This is where the data are read, so this is where the
//! data-dependent checks live (codes E02xx), each located in the task file or in the
//! demonstration file at fault.

pub mod data;
pub mod files;
mod scene;
pub mod settings;

use std::path::{Path, PathBuf};

use taskc_runtime::observations::Demonstration;
use taskc_runtime::plan::{
    DemoFile, Demonstrations, FORMAT_VERSION, Program, Role, TaskSpec, TrainingPlan,
};

use crate::check::{Compilation, LoadError, check_path};
use crate::errors::DataError;
use crate::source::{FileDiagnostic, FileId, Loader, SourceFile};
use crate::task::Task;

/// A task ready to execute: its plans and its demonstrations (all of them, by number).
#[derive(Clone, Debug)]
pub struct Lowered {
    pub plan: TrainingPlan,
    pub program: Program,
    pub demonstrations: Demonstrations,
    /// Every setting the file leaves out, with the value taken for it (`compile` prints
    /// them): `model.init = kbins (the left-right topology's)`.
    pub defaults: Vec<String>,
}

/// The outcome of compiling a task file: every file read and every diagnostic, and the
/// lowered task when there was no error.
#[derive(Debug)]
pub struct Compiled {
    pub compilation: Compilation,
    pub lowered: Option<Lowered>,
}

/// Checks the task file at `path`, then reads its demonstrations and lowers it.
/// Demonstrations are read from the file system, whatever `loader` reads task files from.
pub fn compile_path(path: &Path, loader: &dyn Loader) -> Result<Compiled, LoadError> {
    let mut compilation = check_path(path, loader)?;
    let lowered = match compilation.task.clone() {
        Some(task) => {
            let mut sink = Sink {
                files: &mut compilation.files,
                diagnostics: &mut compilation.diagnostics,
                task_file: task.file,
            };
            lower(&task, &mut sink)
        }
        None => None,
    };
    compilation.cap_diagnostics();
    Ok(Compiled {
        compilation,
        lowered,
    })
}

/// Where the lowering reports: diagnostics about the task file, and about demonstration
/// files, which it adds to the compilation's files so that they can be shown.
pub(crate) struct Sink<'c> {
    files: &'c mut Vec<SourceFile>,
    diagnostics: &'c mut Vec<FileDiagnostic>,
    task_file: FileId,
}

impl Sink<'_> {
    fn task(&mut self, error: DataError) {
        self.diagnostics.push(FileDiagnostic {
            file: self.task_file,
            diagnostic: error.into_diagnostic(),
        });
    }

    /// How many diagnostics there are: where [`Sink::task_at`] can insert later.
    fn mark(&self) -> usize {
        self.diagnostics.len()
    }

    /// Reports an error in the task file before the diagnostics reported since `mark`, so
    /// that the task file's come first, as the files do.
    fn task_at(&mut self, mark: usize, error: DataError) {
        self.diagnostics.insert(
            mark,
            FileDiagnostic {
                file: self.task_file,
                diagnostic: error.into_diagnostic(),
            },
        );
    }

    /// Where the task file gives `dt`; the `demos.files` pattern when it is not found.
    fn dt_span(&self, fallback: taskc_lang::Span) -> taskc_lang::Span {
        let file = &self.files[self.task_file.0];
        file.syntax
            .and_then(|syntax| {
                let parsed = taskc_lang::parse(&file.text, syntax);
                parsed.ast.get("dt").map(|entry| entry.value.span)
            })
            .unwrap_or(fallback)
    }

    /// Reports an error located in a demonstration file, read again for the purpose.
    fn in_file(&mut self, path: &Path, error: impl FnOnce(&str) -> DataError) {
        let text = taskc_runtime::input::read_text(path, taskc_runtime::caps::MAX_DEMO_FILE_BYTES)
            .unwrap_or_default();
        let diagnostic = error(&text).into_diagnostic();
        self.files.push(SourceFile {
            path: path.to_path_buf(),
            text,
            syntax: None,
        });
        self.diagnostics.push(FileDiagnostic {
            file: FileId(self.files.len() - 1),
            diagnostic,
        });
    }
}

fn lower(task: &Task, sink: &mut Sink<'_>) -> Option<Lowered> {
    let paths = files::find(&task.path, &task.demos)
        .and_then(|found| files::number(&task.demos, found))
        .map_err(|errors| errors.into_iter().for_each(|error| sink.task(error)))
        .ok()?;
    let roles = split(task, paths.len())
        .map_err(|errors| errors.into_iter().for_each(|error| sink.task(error)))
        .ok()?;
    let spec = TaskSpec {
        version: FORMAT_VERSION,
        task: task.name.clone(),
        dt: task.dt,
        layout: settings::layout(task),
        frames: settings::frames(task),
        columns: settings::columns(task),
        inputs: task.inputs.clone(),
        temporal: task.model.temporal.unwrap_or_default(),
    };
    let demonstrations = data::read_all(task, &paths, &spec, sink)?;
    let lengths: Vec<usize> = demonstrations
        .iter()
        .map(|demo| demo.trajectory.ncols())
        .collect();
    let training: Vec<usize> = lengths
        .iter()
        .zip(&roles)
        .filter(|(_, role)| **role == Role::Train)
        .map(|(length, _)| *length)
        .collect();
    let model = settings::model_plan(task, &training)
        .map_err(|error| sink.task(error))
        .ok()?;
    let training_demos: Vec<&Demonstration> = demonstrations
        .iter()
        .zip(&roles)
        .filter(|(_, role)| **role == Role::Train)
        .map(|(demo, _)| demo)
        .collect();
    let controller = settings::controller_plan(task, &spec, &training_demos, &lengths)
        .map_err(|error| sink.task(error))
        .ok()?;
    let demos = paths
        .into_iter()
        .zip(&roles)
        .zip(&lengths)
        .enumerate()
        // The files are in the order of their numbers, which are 1 to N.
        .map(|(index, ((path, role), rows))| DemoFile {
            number: index + 1,
            path: portable(path),
            role: *role,
            rows: *rows,
        })
        .collect();
    let plan = TrainingPlan {
        spec: spec.clone(),
        demonstrations: demos,
        model,
    };
    let program = Program {
        spec,
        controller,
        scene: scene::lower(task.scene.as_ref()),
    };
    // The files are numbered 1 to N in order, so the demonstrations are too.
    let demonstrations = (1..).zip(demonstrations).collect();
    let defaults = settings::defaults(task, &plan, &program);
    Some(Lowered {
        plan,
        program,
        demonstrations,
        defaults,
    })
}

/// Paths with `/` on every platform, so that plans compare across machines.
fn portable(path: PathBuf) -> PathBuf {
    PathBuf::from(path.to_string_lossy().replace('\\', "/"))
}

/// The role of each of `count` demonstrations, numbered 1 to `count` by their file names
/// (see [`files`]): those in `test` test; those in `train` train, or when `train` is left
/// out, every one not in `test`. With `train` given, a demonstration in neither list is not
/// used.
fn split(task: &Task, count: usize) -> Result<Vec<Role>, Vec<DataError>> {
    let demos = &task.demos;
    let mut errors = Vec::new();
    let lists = [
        ("train", demos.train.as_deref().unwrap_or(&[])),
        ("test", &demos.test[..]),
    ];
    for (list, indices) in lists {
        for index in indices.iter().filter(|index| index.number > count) {
            errors.push(DataError::SplitOutOfRange {
                span: index.span,
                list,
                number: index.number,
                count,
            });
        }
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    let in_list = |indices: &[crate::task::Index], number: usize| {
        indices.iter().any(|index| index.number == number)
    };
    let roles: Vec<Role> = (1..=count)
        .map(|number| match &demos.train {
            Some(train) if in_list(train, number) => Role::Train,
            Some(_) if in_list(&demos.test, number) => Role::Test,
            Some(_) => Role::Unused,
            None if in_list(&demos.test, number) => Role::Test,
            None => Role::Train,
        })
        .collect();
    if !roles.contains(&Role::Train) {
        let span = demos.test.first().map_or(demos.files_span, |first| {
            let last = demos.test.last().expect("not empty");
            taskc_lang::Span::new(first.span.start, last.span.end)
        });
        return Err(vec![DataError::NoTraining { span, count }]);
    }
    Ok(roles)
}
