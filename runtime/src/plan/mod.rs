//! What a compiled task executes: the training plan (data, layout, frames, model settings)
//! and the reproduction program (controller). Both are plain, versioned serde types: the
//! compiler writes them from a task file, a Rust user can build them by hand, and
//! `taskc compile --format json` prints them.
//!
//! Every setting has one type, defined here or in the submodules, which the numerical code
//! reads as it is: there is no second copy to convert to. This module depends on nothing
//! numerical. Defaults live in [`ModelPlan::new`] and [`ControllerPlan::new`], and nowhere
//! else. Both plans share their [`TaskSpec`] (flattened into their JSON), so that they
//! cannot disagree on the layout, the frames or the columns.

mod controller;
mod display;
mod model;
mod scene;

use std::collections::{BTreeMap, HashSet};
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

pub use controller::{Bound, ControllerPlan, Limits, Solver};
pub use model::{ALPHA_RANGE, EmSettings, Init, ModelPlan, Topology};
pub use scene::ScenePlan;

use crate::error::PlanError;
use crate::frames::Pose;
use crate::layout::Layout;
use crate::observations::Demonstration;

/// The version of the plan format; a plan of another version is refused.
pub const FORMAT_VERSION: u32 = 1;

/// Whether a demonstration trains the model, tests it, or is left out (a task that lists
/// `train` and `test` and not every file).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    Train,
    Test,
    Unused,
}

impl Role {
    pub fn name(self) -> &'static str {
        match self {
            Role::Train => "train",
            Role::Test => "test",
            Role::Unused => "unused",
        }
    }
}

/// One demonstration file, numbered from 1 in the sorted order of the task's pattern. The
/// number is the demonstration's name: `train` and `test` lists and the demonstrations
/// handed to training refer to it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemoFile {
    pub number: usize,
    pub path: PathBuf,
    pub role: Role,
    /// Rows of the file (time steps).
    pub rows: usize,
}

/// Where a frame's pose comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "from")]
pub enum FrameSource {
    /// The columns `PREFIX.p.x` .. `PREFIX.q.z` of every demonstration; `varying` allows the
    /// pose to change from row to row.
    Columns {
        prefix: String,
        varying: bool,
    },
    /// A constant pose.
    Pose {
        pose: Pose,
    },
    Identity,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FramePlan {
    pub name: String,
    #[serde(flatten)]
    pub source: FrameSource,
}

/// The demonstration columns of each block, in layout order: how a demonstration file maps
/// onto the layout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Columns {
    pub values: Vec<Vec<String>>,
    /// `None`: the rates are computed by central differences.
    pub rates: Vec<Option<Vec<String>>>,
}

/// What both plans share: the task's name, its time step, the state layout, the frames and
/// how demonstrations are read.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskSpec {
    pub version: u32,
    pub task: String,
    /// Seconds.
    pub dt: f64,
    pub layout: Layout,
    pub frames: Vec<FramePlan>,
    pub columns: Columns,
}

impl TaskSpec {
    /// The version is this build's, the time step a positive number, there are at most
    /// [`crate::caps::MAX_FRAMES`] frames with distinct names, and the columns name every
    /// coordinate of every block.
    pub fn check(&self) -> Result<(), PlanError> {
        if self.version != FORMAT_VERSION {
            return Err(PlanError::Version {
                found: self.version,
                expected: FORMAT_VERSION,
            });
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(PlanError::TimeStep(self.dt));
        }
        if self.frames.len() > crate::caps::MAX_FRAMES {
            return Err(PlanError::TooManyFrames(self.frames.len()));
        }
        let mut names = HashSet::new();
        if let Some(frame) = self.frames.iter().find(|f| !names.insert(&f.name)) {
            return Err(PlanError::DuplicateFrame(frame.name.clone()));
        }
        let blocks = self.layout.blocks();
        if self.columns.values.len() != blocks.len() || self.columns.rates.len() != blocks.len() {
            return Err(PlanError::Columns {
                block: String::new(),
                found: self.columns.values.len(),
                expected: blocks.len(),
            });
        }
        for (block, (values, rates)) in blocks
            .iter()
            .zip(self.columns.values.iter().zip(&self.columns.rates))
        {
            let dim = block.space.dim();
            let wrong = values.len() != dim || rates.as_ref().is_some_and(|r| r.len() != dim);
            if wrong {
                return Err(PlanError::Columns {
                    block: block.name.clone(),
                    found: values.len(),
                    expected: dim,
                });
            }
        }
        Ok(())
    }

    pub fn frame_names(&self) -> Vec<String> {
        self.frames.iter().map(|frame| frame.name.clone()).collect()
    }
}

/// Everything training needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingPlan {
    #[serde(flatten)]
    pub spec: TaskSpec,
    pub demonstrations: Vec<DemoFile>,
    pub model: ModelPlan,
}

/// Demonstrations by their number in the plan.
pub type Demonstrations = BTreeMap<usize, Demonstration>;

impl TrainingPlan {
    pub fn numbers(&self, role: Role) -> Vec<usize> {
        self.demonstrations
            .iter()
            .filter(|demo| demo.role == role)
            .map(|demo| demo.number)
            .collect()
    }

    /// The plan is consistent: its spec and model settings are, demonstration numbers are
    /// distinct, and at least one demonstration trains.
    pub fn check(&self) -> Result<(), PlanError> {
        self.spec.check()?;
        self.model.check()?;
        let mut numbers = HashSet::new();
        if let Some(demo) = self
            .demonstrations
            .iter()
            .find(|d| !numbers.insert(d.number))
        {
            return Err(PlanError::DuplicateDemonstration(demo.number));
        }
        if self.numbers(Role::Train).is_empty() {
            return Err(PlanError::NoTraining);
        }
        Ok(())
    }

    /// Each demonstration file of `role` with its demonstration, matched by number; every
    /// demonstration given must be one of the plan's, with as many steps as its file has
    /// rows, and every file of the plan must have its demonstration.
    pub fn with_role<'d>(
        &self,
        demonstrations: &'d Demonstrations,
        role: Role,
    ) -> Result<Vec<(&DemoFile, &'d Demonstration)>, PlanError> {
        if let Some(&number) = demonstrations
            .keys()
            .find(|n| !self.demonstrations.iter().any(|d| d.number == **n))
        {
            return Err(PlanError::UnknownDemonstration(number));
        }
        let mut out = Vec::new();
        for file in &self.demonstrations {
            let demo = demonstrations
                .get(&file.number)
                .ok_or(PlanError::MissingDemonstration(file.number))?;
            if demo.trajectory.ncols() != file.rows {
                return Err(PlanError::DemonstrationLength {
                    number: file.number,
                    rows: file.rows,
                    steps: demo.trajectory.ncols(),
                });
            }
            if file.role == role {
                out.push((file, demo));
            }
        }
        Ok(out)
    }
}

/// Everything a reproduction needs besides the trained model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Program {
    #[serde(flatten)]
    pub spec: TaskSpec,
    pub controller: ControllerPlan,
    /// The simulator scene the skill can be executed in, when the task has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene: Option<ScenePlan>,
}

impl Program {
    pub fn check(&self) -> Result<(), PlanError> {
        self.spec.check()?;
        self.controller.check(self.spec.layout.value_dim())
    }
}
