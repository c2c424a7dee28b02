//! The taskc compiler: what a task file means.
//!
//! It resolves names and units, checks every value against what the model, the planner and
//! the controller accept, and reports each problem as a located diagnostic. It is the only
//! crate that knows both the task language and the runtime.

#![forbid(unsafe_code)]

pub mod check;
pub mod errors;
pub mod lift;
pub mod lower;
pub mod source;
pub mod task;
pub mod units;

/// The most diagnostics reported for one file; past them, they are counted ("and 120 more"),
/// since nobody reads the 51st and rendering them all would cost more than the check.
pub const MAX_DIAGNOSTICS_PER_FILE: usize = 50;

pub use check::{Compilation, LoadError, check_path};
pub use lift::lift;
pub use lower::{Compiled, Lowered, compile_path};
pub use source::{FileDiagnostic, FileId, FsLoader, Loader, MemoryLoader, SourceFile};
