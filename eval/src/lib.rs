//! The evaluation layer of taskc (`taskc-eval`): what measures a skill rather than executes
//! it. It sits above the runtime's [`taskc_runtime::skill`] (training and reproduction) and
//! the simulator [`taskc_sim`] (execution and the scenes' checks), which know nothing of it
//! nor of each other.
//!
//! - [`table`]: Table I, the errors, parameter counts and times of every tying factor;
//! - [`scene_run`]: a skill executed in its scene, and the success rates over situations it
//!   was not shown;
//! - [`takeover`]: the teacher followed up to a random step, taskc finishing the motion;
//! - [`sweep`]: model selection over K and alpha, with BIC and the correlation of Eq. 11.

#![forbid(unsafe_code)]

pub mod closed_loop;
pub mod scene_run;
pub mod sweep;
pub mod table;
pub mod takeover;

pub use scene_run::{SceneRun, SuccessRates, Trials, run_scene, success_rates};
pub use sweep::{SweepEntry, SweepRow, sweep};
pub use table::{
    EvalError, EvalRow, Measured, evaluate, evaluate_alpha, evaluate_with, train_and_measure,
};
