//! A checked task: what a task file means, in SI units, with every name resolved.
//!
//! The concepts it shares with the runtime (spaces, frame sources, initialisation, topology,
//! solver) are the runtime's types. Settings the file leaves out stay `None`; the lowering
//! to a runtime plan fills them from the runtime's defaults, so that defaults live in one
//! place. Spans are kept where a later,
//! data-dependent check may need to point back into the file.

use std::path::PathBuf;

use taskc_lang::Span;
pub use taskc_runtime::frames::FrameKind;
pub use taskc_runtime::layout::Space;
pub use taskc_runtime::plan::{
    Acceleration, BasisUpdate, FrameSource, Init, Reproduce, Solver, Temporal, Topology,
};

use crate::source::FileId;

#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    /// The file the task was read from.
    pub file: FileId,
    pub path: PathBuf,
    pub name: String,
    /// Seconds.
    pub dt: f64,
    /// 0: positions only; 1: positions and first derivatives.
    pub derivatives: usize,
    pub blocks: Vec<Block>,
    /// The input blocks, in layout order, and where `input` is written.
    pub inputs: Vec<String>,
    pub inputs_span: Option<Span>,
    pub frames: Vec<Frame>,
    pub demos: Demos,
    pub model: Model,
    pub controller: Controller,
    pub scene: Option<Scene>,
}

impl Task {
    /// Dimension of one datapoint: the blocks' coordinates, times one plus the derivative
    /// order (valve: (3 + 4) x 2 = 14).
    pub fn dimension(&self) -> usize {
        self.blocks
            .iter()
            .map(|block| block.space.dim())
            .sum::<usize>()
            * (self.derivatives + 1)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    pub name: String,
    pub space: Space,
    pub span: Span,
    /// The columns of the block's coordinates in every demonstration.
    pub columns: Vec<Column>,
    /// The columns of its first derivative; `None` when they are to be computed.
    pub rate_columns: Option<Vec<Column>>,
    /// Read from no column: row k is `k dt` (`demos { clock = [...] }`).
    pub clock: bool,
}

/// A demonstration column, with where the task file names it (none for a default name).
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    pub name: String,
    pub span: Option<Span>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub name: String,
    pub span: Span,
    pub kind: FrameKind,
    /// The blocks the frame acts on, in layout order (empty for the identity).
    pub acts_on: Vec<String>,
    pub source: FrameSource,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Demos {
    pub files: String,
    pub files_span: Span,
    /// `None`: every demonstration not in `test`.
    pub train: Option<Vec<Index>>,
    pub test: Vec<Index>,
}

/// A 1-based demonstration number and where it is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Index {
    pub number: usize,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub k: usize,
    pub k_span: Span,
    pub alpha: Option<f64>,
    pub init: Option<Init>,
    pub seed: Option<u64>,
    pub cov_reg: Option<f64>,
    pub spread: Option<f64>,
    pub min_iter: Option<usize>,
    pub max_iter: Option<usize>,
    pub tol: Option<f64>,
    pub acceleration: Option<Acceleration>,
    pub b0: Option<f64>,
    pub update: Option<BasisUpdate>,
    pub sweeps: Option<usize>,
    pub topology: Option<Topology>,
    pub temporal: Option<Temporal>,
    /// Steps.
    pub d_max: Option<(usize, Span)>,
    /// Steps.
    pub duration_floor: Option<f64>,
    pub duration_floor_span: Option<taskc_lang::Span>,
}

#[derive(Clone, Debug, PartialEq, Default)]
pub struct Controller {
    /// Steps.
    pub horizon: Option<(usize, Span)>,
    pub r: Option<ControlWeight>,
    pub q_reg: Option<f64>,
    pub solver: Option<Solver>,
    pub reproduce: Option<Reproduce>,
    pub limits: Vec<Limit>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ControlWeight {
    /// The same weight on every coordinate: R = r I.
    Uniform(f64),
    /// One weight per block, in layout order; blocks not named get the first given weight.
    PerBlock(Vec<(String, f64)>),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitTarget {
    Value,
    Rate,
    Control,
}

/// Box limits on one block: one bound per coordinate, infinite where none is given. SI.
#[derive(Clone, Debug, PartialEq)]
pub struct Limit {
    pub block: String,
    pub target: LimitTarget,
    pub min: Vec<f64>,
    pub max: Vec<f64>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub seed: Option<u64>,
    pub kind: SceneKind,
}

#[derive(Clone, Debug, PartialEq)]
pub enum SceneKind {
    Valve(ValveScene),
    PickPlace(PickPlaceScene),
}

/// Metres and radians.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ValveScene {
    pub center: Option<[f64; 3]>,
    pub axis: Option<[f64; 3]>,
    pub radius: Option<f64>,
    pub initial_angle: Option<f64>,
    pub goal_angle: Option<f64>,
}

/// Metres and radians.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PickPlaceScene {
    pub object: Option<[f64; 3]>,
    pub object_yaw: Option<f64>,
    pub obstacle: Option<[f64; 3]>,
    pub obstacle_size: Option<[f64; 3]>,
    pub target: Option<[f64; 3]>,
}
