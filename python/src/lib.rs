//! The native part of the Python package `taskc`: tasks, models and reproductions over the
//! Rust crates, NumPy arrays in and out. `pysrc/taskc/__init__.py` is the package users
//! import; it re-exports these and turns the frames users give into rows of frame columns.

#![forbid(unsafe_code)]

mod errors;
mod model;
mod task;
mod worker;

use pyo3::prelude::*;

#[pymodule]
fn _taskc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    // Every error has a code and diagnostics, even one raised without them.
    let base = py.get_type::<errors::Error>();
    base.setattr("code", py.None())?;
    base.setattr("diagnostics", pyo3::types::PyTuple::empty(py))?;
    m.add("Error", py.get_type::<errors::Error>())?;
    m.add("TaskError", py.get_type::<errors::TaskError>())?;
    m.add("ModelError", py.get_type::<errors::ModelError>())?;
    m.add("TrainError", py.get_type::<errors::TrainError>())?;
    m.add("RunError", py.get_type::<errors::RunError>())?;
    m.add("DataError", errors::data_error_type(py)?)?;
    m.add_function(wrap_pyfunction!(task::frame_columns, m)?)?;
    m.add_class::<errors::Diagnostic>()?;
    m.add_class::<task::Task>()?;
    m.add_class::<model::Model>()?;
    m.add_class::<model::Trajectory>()?;
    Ok(())
}
