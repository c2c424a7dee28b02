//! The taskc runtime: what a compiled task executes.
//!
//! This crate never sees a task file or its diagnostics: a Rust user can build the plans it
//! executes by hand. Its errors are typed values that say what to change, each with a stable
//! code and the setting it is about ([`error::Coded`]). Equation numbers in the
//! documentation are those of Tanwani & Calinon, RA-L 2016.
//!
//! Train and reproduce a skill from a plan built by hand:
//!
//! ```
//! use nalgebra::{DMatrix, DVector};
//! use taskc_runtime::frames::{Frame, FrameKind, FramePoses, Pose};
//! use taskc_runtime::layout::{Block, Layout, Space};
//! use taskc_runtime::plan::*;
//! use taskc_runtime::{Demonstration, Situation, skill};
//!
//! // A 1-D position with its velocity, one frame at the origin, three demonstrations of
//! // a rise from 0 to 1 that differ a little in speed, each ending at rest.
//! let layout = Layout::new(vec![Block { name: "x".into(), space: Space::Euclidean(1) }], 1)?;
//! let spec = TaskSpec {
//!     version: FORMAT_VERSION,
//!     task: "rise".into(),
//!     dt: 0.1,
//!     layout,
//!     frames: vec![FramePlan { name: "origin".into(), kind: FrameKind::Pose, acts_on: vec![], source: FrameSource::Identity }],
//!     columns: Columns { values: vec![vec!["x".into()]], rates: vec![None], clocks: vec![] },
//!     inputs: vec![],
//!     temporal: Temporal::Hsmm,
//! };
//! let mut demonstrations = Demonstrations::new();
//! let mut files = Vec::new();
//! for number in 1..=3 {
//!     let (rise, steps) = (12 + 2 * number, 25);
//!     let s = |t: usize| (t as f64 / rise as f64).min(1.0);
//!     let trajectory = DMatrix::from_fn(2, steps, |row, t| match row {
//!         0 => s(t) * s(t) * (3.0 - 2.0 * s(t)),
//!         _ => 6.0 * s(t) * (1.0 - s(t)) / (rise as f64 * 0.1),
//!     });
//!     let frames = vec![FramePoses::Constant(Frame::new(Pose::IDENTITY))];
//!     demonstrations.insert(number, Demonstration { trajectory, frames });
//!     let path = format!("demo_{number}.csv").into();
//!     files.push(DemoFile { number, path, role: Role::Train, rows: steps });
//! }
//! let mut model = ModelPlan::new(4);
//! model.em.init = Init::KBins;
//! let plan = TrainingPlan { spec: spec.clone(), demonstrations: files, model };
//! let trained = skill::train(&plan, &demonstrations, None)?;
//! assert_eq!(trained.model.states(), 4);
//!
//! // Reproduce from rest at 0 over 40 steps with the default controller.
//! let program = Program { spec, controller: ControllerPlan::new(1, 40), scene: None };
//! let situation = Situation {
//!     frames: vec![FramePoses::Constant(Frame::new(Pose::IDENTITY))],
//!     observed: vec![DVector::from_vec(vec![0.0, 0.0])],
//! };
//! let motion = skill::reproduce(&program, &trained.model, &situation, 40)?;
//! let end = motion.states[(0, 39)];
//! assert!((end - 1.0).abs() < 0.05, "the motion ends near 1, at {end}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod caps;
pub mod data;
pub mod error;
pub mod frames;
pub mod gaussian;
pub mod gmr;
pub mod input;
pub mod kmeans;
pub mod layout;
pub mod metrics;
pub mod observations;
pub mod output;
pub mod plan;
pub mod quat;
pub mod synthetic;

#[cfg(feature = "learn")]
pub mod dense;
#[cfg(feature = "learn")]
pub mod em;
#[cfg(feature = "learn")]
pub mod gmm;
#[cfg(feature = "learn")]
pub mod hmm;
#[cfg(feature = "learn")]
pub mod hsmm;
#[cfg(feature = "learn")]
pub mod kernels;
#[cfg(feature = "learn")]
pub mod lqt;
#[cfg(feature = "learn")]
pub mod model_file;
#[cfg(feature = "learn")]
pub mod pog;
#[cfg(feature = "learn")]
pub mod skill;
#[cfg(feature = "learn")]
pub mod spread;
#[cfg(feature = "learn")]
pub mod trajectory;

pub use error::{Coded, PlanError, Subject, TrainError};
pub use frames::{Frame, FramePoses, Pose};
pub use layout::{Block, Layout, Space};
pub use observations::Demonstration;
pub use plan::{ControllerPlan, Demonstrations, ModelPlan, Program, TaskSpec, TrainingPlan};

#[cfg(feature = "learn")]
pub use hsmm::Hsmm;
#[cfg(feature = "learn")]
pub use model_file::ModelFile;
#[cfg(feature = "learn")]
pub use skill::{Reproduction, RunError, Situation, Skill};
