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

pub use controller::{Bound, ControllerPlan, Limits, Reproduce, Solver};
pub use model::{
    ALPHA_RANGE, Acceleration, BasisUpdate, EmSettings, Init, ModelPlan, Temporal, Topology,
};
pub use scene::ScenePlan;

use nalgebra::{DMatrix, DVector};

use crate::error::{FrameError, PlanError};
use crate::frames::{Frame, FrameKind, Pose, Transform};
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

/// Where a frame's value comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "from")]
pub enum FrameSource {
    /// The kind's columns of every demonstration (`PREFIX.p.x` .. `PREFIX.q.z` for a pose,
    /// see [`FrameKind::columns`]); `varying` allows the value to change from row to row.
    Columns {
        prefix: String,
        varying: bool,
    },
    /// A constant pose (kind `pose`).
    Pose {
        pose: Pose,
    },
    /// A constant planar pose (kind `pose2`): metres and radians.
    Pose2 {
        position: [f64; 2],
        theta: f64,
    },
    /// A constant affine map (kind `affine`): `a` row by row, and `b`.
    Affine {
        a: Vec<Vec<f64>>,
        b: Vec<f64>,
    },
    Identity,
}

impl FrameSource {
    /// The kind a constant source is written for; `None` for columns and the identity,
    /// which suit every kind.
    pub fn kind(&self) -> Option<FrameKind> {
        match self {
            FrameSource::Pose { .. } => Some(FrameKind::Pose),
            FrameSource::Pose2 { .. } => Some(FrameKind::Pose2),
            FrameSource::Affine { .. } => Some(FrameKind::Affine),
            FrameSource::Columns { .. } | FrameSource::Identity => None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FramePlan {
    pub name: String,
    #[serde(default)]
    pub kind: FrameKind,
    /// The blocks the frame acts on, by name; empty: every block its kind can act on. The
    /// compiler always writes them out.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub acts_on: Vec<String>,
    #[serde(flatten)]
    pub source: FrameSource,
}

impl FramePlan {
    /// The indices of the blocks named in `acts_on` (`None` when it is empty: the kind's
    /// default), or the first name the layout lacks.
    pub fn block_indices(&self, layout: &Layout) -> Result<Option<Vec<usize>>, String> {
        if self.acts_on.is_empty() {
            return Ok(None);
        }
        self.acts_on
            .iter()
            .map(|name| {
                layout
                    .blocks()
                    .iter()
                    .position(|block| &block.name == name)
                    .ok_or_else(|| name.clone())
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }

    /// The number of values the frame acts on in `layout` (an affine frame's `d`).
    pub fn values_acted_on(&self, layout: &Layout) -> usize {
        let blocks = layout.blocks();
        match self.block_indices(layout) {
            Ok(Some(list)) => list.iter().map(|&i| blocks[i].space.dim()).sum(),
            _ => blocks
                .iter()
                .filter(|block| self.kind.can_act_on(block.space))
                .map(|block| block.space.dim())
                .sum(),
        }
    }

    /// The frame's columns in a demonstration file, when it is read from columns.
    pub fn columns(&self, layout: &Layout) -> Option<Vec<String>> {
        match &self.source {
            FrameSource::Columns { prefix, .. } => {
                Some(self.kind.columns(prefix, self.values_acted_on(layout)))
            }
            _ => None,
        }
    }

    /// The frame fits the layout: the blocks it names exist, its kind can act on them, it
    /// acts on at least one, and a constant value is of its kind and size.
    pub fn check(&self, layout: &Layout) -> Result<(), PlanError> {
        let fail = |error: FrameError| PlanError::Frame {
            frame: self.name.clone(),
            error,
        };
        if let Some(kind) = self.source.kind()
            && kind != self.kind
        {
            return Err(PlanError::FrameSourceKind {
                frame: self.name.clone(),
                kind: self.kind,
                written: kind,
            });
        }
        if matches!(self.source, FrameSource::Identity) {
            return Ok(());
        }
        let indices = self
            .block_indices(layout)
            .map_err(|block| PlanError::FrameBlock {
                frame: self.name.clone(),
                block,
            })?;
        let frame = match self.constant() {
            Some(transform) => Frame::with(transform.map_err(fail)?, indices),
            None => Frame::with(self.placeholder(layout), indices),
        };
        frame.check(layout).map_err(fail)
    }

    /// The transform of a constant source; `None` for columns and the identity.
    pub fn constant(&self) -> Option<Result<Transform, FrameError>> {
        match &self.source {
            FrameSource::Pose { pose } => Some(Ok(Transform::Pose(*pose))),
            FrameSource::Pose2 { position, theta } => Some(Transform::pose2(*position, *theta)),
            FrameSource::Affine { a, b } => Some(affine_of(a, b)),
            FrameSource::Columns { .. } | FrameSource::Identity => None,
        }
    }

    /// An identity of the frame's kind and size, to check a frame read from columns.
    fn placeholder(&self, layout: &Layout) -> Transform {
        match self.kind {
            FrameKind::Pose => Transform::Pose(Pose::IDENTITY),
            FrameKind::Pose2 => Transform::Pose2 {
                position: [0.0; 2],
                theta: 0.0,
            },
            FrameKind::Affine => {
                let d = self.values_acted_on(layout).max(1);
                Transform::affine(DMatrix::identity(d, d), DVector::zeros(d))
                    .expect("the identity is invertible")
            }
        }
    }
}

/// An affine transform from `a` written row by row and `b`.
pub fn affine_of(a: &[Vec<f64>], b: &[f64]) -> Result<Transform, FrameError> {
    let rows = a.len();
    let cols = a.first().map_or(0, Vec::len);
    if a.iter().any(|row| row.len() != cols) {
        return Err(FrameError::AffineShape {
            rows,
            cols: a.iter().map(Vec::len).max().unwrap_or(0),
            offsets: b.len(),
        });
    }
    let matrix = DMatrix::from_fn(rows, cols, |r, c| a[r][c]);
    Transform::affine(matrix, DVector::from_column_slice(b))
}

/// The demonstration columns of each block, in layout order: how a demonstration file maps
/// onto the layout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Columns {
    /// Empty for a block that is a clock.
    pub values: Vec<Vec<String>>,
    /// `None`: the rates are computed by central differences.
    pub rates: Vec<Option<Vec<String>>>,
    /// Input blocks read from no column: the value of row k is `k dt`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub clocks: Vec<String>,
}

impl Columns {
    /// The column names of each block's values, a clock named by its block (`time`): the
    /// names a trajectory file writes.
    pub fn value_names(&self, layout: &Layout) -> Vec<Vec<String>> {
        self.values
            .iter()
            .zip(layout.blocks())
            .map(|(names, block)| {
                if names.is_empty() && self.clocks.contains(&block.name) {
                    vec![block.name.clone()]
                } else {
                    names.clone()
                }
            })
            .collect()
    }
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
    /// The blocks that are inputs (time-like `R1` blocks): given, never acted on by a frame
    /// nor controlled; the regression conditions on them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inputs: Vec<String>,
    #[serde(default)]
    pub temporal: Temporal,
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
        self.check_inputs()?;
        for frame in &self.frames {
            frame.check(&self.layout)?;
            if let Some(input) = self.input_acted_on(frame) {
                return Err(PlanError::FrameOnInput {
                    frame: frame.name.clone(),
                    input,
                });
            }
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
            if self.columns.clocks.contains(&block.name) && values.is_empty() {
                continue;
            }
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

    /// The inputs are distinct `R1` blocks of the layout, not all of them, in a layout
    /// without derivatives; every clock is an input.
    fn check_inputs(&self) -> Result<(), PlanError> {
        let blocks = self.layout.blocks();
        let mut seen = HashSet::new();
        for name in &self.inputs {
            let block = blocks
                .iter()
                .find(|block| &block.name == name)
                .ok_or_else(|| PlanError::Input {
                    block: name.clone(),
                    reason: "the state has no such block".into(),
                })?;
            let reason = if block.space != crate::layout::Space::Euclidean(1) {
                "an input is a time-like R1 block"
            } else if !seen.insert(name) {
                "it is listed twice"
            } else if self.layout.derivatives() > 0 {
                "inputs need `derivatives = 0`: an input's rate is not a quantity to learn"
            } else {
                continue;
            };
            return Err(PlanError::Input {
                block: name.clone(),
                reason: reason.into(),
            });
        }
        if !self.inputs.is_empty() && self.inputs.len() == blocks.len() {
            return Err(PlanError::Input {
                block: self.inputs[0].clone(),
                reason: "every block is an input, and nothing is left to reproduce".into(),
            });
        }
        if let Some(clock) = self
            .columns
            .clocks
            .iter()
            .find(|c| !self.inputs.contains(c))
        {
            return Err(PlanError::Input {
                block: clock.clone(),
                reason: "a clock must be an input".into(),
            });
        }
        Ok(())
    }

    /// An input block `frame` would act on.
    fn input_acted_on(&self, frame: &FramePlan) -> Option<String> {
        if matches!(frame.source, FrameSource::Identity) {
            return None;
        }
        let blocks = self.layout.blocks();
        let acted: Vec<usize> = match frame.block_indices(&self.layout) {
            Ok(Some(list)) => list,
            _ => (0..blocks.len())
                .filter(|&i| frame.kind.can_act_on(blocks[i].space))
                .collect(),
        };
        acted
            .into_iter()
            .map(|i| &blocks[i].name)
            .find(|name| self.inputs.contains(name))
            .cloned()
    }

    /// The layout indices of the input coordinates and of the others (the outputs), in
    /// order. Inputs are `R1` blocks, so a block's index among the values is its offset.
    pub fn input_coordinates(&self) -> (Vec<usize>, Vec<usize>) {
        let mut inputs = Vec::new();
        let mut outputs = Vec::new();
        for segment in self.layout.segments() {
            let block = &self.layout.blocks()[segment.block];
            let range = segment.offset..segment.offset + segment.space.dim();
            if self.inputs.contains(&block.name) {
                inputs.extend(range);
            } else {
                outputs.extend(range);
            }
        }
        (inputs, outputs)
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
    /// The spec and the controller are consistent, and the reproduction fits the task: a
    /// regression needs inputs, and tracking a planned state sequence a temporal model.
    pub fn check(&self) -> Result<(), PlanError> {
        self.spec.check()?;
        self.controller.check(self.spec.layout.value_dim())?;
        let reproduce = self.controller.reproduce;
        if reproduce.regresses() && self.spec.inputs.is_empty() {
            return Err(PlanError::NoInputs(reproduce.name()));
        }
        if reproduce == Reproduce::Lqt && self.spec.temporal == Temporal::None {
            return Err(PlanError::NoTemporalModel);
        }
        Ok(())
    }
}
