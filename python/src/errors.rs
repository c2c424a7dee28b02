//! The package's exceptions. Every error carries the stable code of docs/errors.md in
//! `.code` (None for an error without one, such as a file that cannot be read), and a
//! task-file error every diagnostic as a `Diagnostic` in `.diagnostics`; `str()` is the
//! report the command line prints.

use std::path::Path;

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};
use taskc_compiler::Compilation;
use taskc_lang::{RenderStyle, Severity, line_col, render};
use taskc_runtime::Coded;

create_exception!(
    taskc,
    Error,
    PyException,
    "Every error of taskc; `.code` is its code."
);
create_exception!(
    taskc,
    TaskError,
    Error,
    "A task file with errors; `.diagnostics` lists them."
);
create_exception!(
    taskc,
    ModelError,
    Error,
    "A model file that cannot be read or does not fit the task."
);
create_exception!(taskc, TrainError, Error, "Training failed.");
create_exception!(taskc, RunError, Error, "A reproduction failed.");

/// `taskc.DataError`: data or arguments given from Python that cannot be used. It is a
/// `taskc.Error` and a `ValueError` (what NumPy and scikit-learn users catch), so it is made
/// at import with both bases, which `create_exception!` cannot give.
static DATA_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// Makes `taskc.DataError`; called once, from the module's initialisation.
pub fn data_error_type(py: Python<'_>) -> PyResult<&Bound<'_, PyType>> {
    DATA_ERROR
        .get_or_try_init(py, || {
            let bases = PyTuple::new(py, [py.get_type::<Error>(), py.get_type::<PyValueError>()])?;
            let namespace = PyDict::new(py);
            namespace.set_item("__module__", "taskc")?;
            namespace.set_item(
                "__doc__",
                "Data or arguments given from Python (arrays, frames, states, numbers) that \
                 cannot be used; also a ValueError. `.code` is its code.",
            )?;
            let made = py
                .get_type::<PyType>()
                .call1(("DataError", bases, namespace))?;
            Ok(made.cast_into::<PyType>()?.unbind())
        })
        .map(|made| made.bind(py))
}

/// A `DataError` with its code (docs/errors.md) and message.
pub fn data(py: Python<'_>, code: &str, message: impl Into<String>) -> PyErr {
    let kind = match data_error_type(py) {
        Ok(kind) => kind.clone(),
        Err(error) => return error,
    };
    let error = PyErr::from_type(kind, message.into());
    let _ = error.value(py).setattr("code", code);
    let _ = error
        .value(py)
        .setattr("diagnostics", Vec::<Diagnostic>::new());
    error
}

/// A runtime data error (a frame or state given as arrays) as a `DataError`.
pub fn data_of(py: Python<'_>, error: &taskc_runtime::data::DataError) -> PyErr {
    data(py, error.code(), error.to_string())
}

/// One diagnostic of a task file: 1-based line and column.
#[pyclass(module = "taskc", frozen, get_all)]
#[derive(Clone)]
pub struct Diagnostic {
    pub code: String,
    pub severity: String,
    pub file: String,
    pub line: usize,
    pub column: usize,
    pub end_line: usize,
    pub end_column: usize,
    pub message: String,
    pub help: Option<String>,
}

#[pymethods]
impl Diagnostic {
    fn __repr__(&self) -> String {
        format!(
            "Diagnostic({} at {}:{}:{}: {})",
            self.code, self.file, self.line, self.column, self.message
        )
    }
}

/// An exception of type `T` with `message`, `.code` set.
pub fn coded<T: pyo3::type_object::PyTypeInfo>(
    py: Python<'_>,
    code: Option<&str>,
    message: String,
) -> PyErr {
    let error = PyErr::from_type(py.get_type::<T>(), message);
    let _ = error.value(py).setattr("code", code);
    let _ = error
        .value(py)
        .setattr("diagnostics", Vec::<Diagnostic>::new());
    error
}

/// The diagnostics of a compilation as a `TaskError`.
pub fn task_error(py: Python<'_>, compilation: &Compilation) -> PyErr {
    let mut report = String::new();
    let mut diagnostics = Vec::new();
    for item in &compilation.diagnostics {
        let file = compilation.file(item.file);
        let name = file.path.display().to_string();
        report.push_str(&render(
            &item.diagnostic,
            &name,
            &file.text,
            RenderStyle::Plain,
        ));
        diagnostics.push(diagnostic_of(&item.diagnostic, &file.path, &file.text));
    }
    if diagnostics.is_empty() {
        report = "the file is a library of constants, not a task".to_string();
    }
    let code = diagnostics.first().map(|d| d.code.clone());
    let error = coded::<TaskError>(py, code.as_deref(), report.trim_end().to_string());
    let _ = error.value(py).setattr("diagnostics", diagnostics);
    error
}

pub fn diagnostic_of(diagnostic: &taskc_lang::Diagnostic, path: &Path, source: &str) -> Diagnostic {
    let span = diagnostic.primary_span();
    let (line, column) = line_col(source, span.start);
    let (end_line, end_column) = line_col(source, span.end);
    Diagnostic {
        code: diagnostic.code.to_string(),
        severity: match diagnostic.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        }
        .to_string(),
        file: path.display().to_string(),
        line,
        column,
        end_line,
        end_column,
        message: diagnostic.message.clone(),
        help: diagnostic.help.clone(),
    }
}

/// A runtime error as exception `T`, located on the task file's key it is about when there
/// is a compilation to show it in (as the command line does).
pub fn runtime<T: pyo3::type_object::PyTypeInfo>(
    py: Python<'_>,
    error: &dyn Coded,
    compilation: Option<&Compilation>,
) -> PyErr {
    let message = match compilation {
        Some(compilation) => {
            let lifted = taskc_compiler::lift(error, compilation);
            let file = compilation.file(lifted.file);
            let name = file.path.display().to_string();
            let report = render(&lifted.diagnostic, &name, &file.text, RenderStyle::Plain);
            let located = diagnostic_of(&lifted.diagnostic, &file.path, &file.text);
            let exception = coded::<T>(py, Some(error.code()), report.trim_end().to_string());
            let _ = exception.value(py).setattr("diagnostics", vec![located]);
            return exception;
        }
        None => format!("[{}] {error}", error.code()),
    };
    coded::<T>(py, Some(error.code()), message)
}
