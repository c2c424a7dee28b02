//! Typed errors of the runtime. Each message says what went wrong and what to change.
//!
//! Every error a user can meet has a stable code ([`Coded::code`]: E03xx training, E04xx
//! reproduction, control and QP, E05xx the simulator, each documented in docs/errors.md) and
//! says which setting of the task it is about ([`Coded::subject`]). The compiler lifts it
//! into a diagnostic located on that key of the task file; this crate knows no task file.

use thiserror::Error;

pub use crate::frames::FrameError;
pub use crate::layout::LayoutError;

/// The setting of a task an error is about, as `section.key` of the task file (`key` is
/// `None` for the section as a whole). The compiler finds where the file writes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Subject {
    pub section: &'static str,
    pub key: Option<&'static str>,
}

impl Subject {
    pub const fn key(section: &'static str, key: &'static str) -> Subject {
        Subject {
            section,
            key: Some(key),
        }
    }

    pub const fn section(section: &'static str) -> Subject {
        Subject { section, key: None }
    }
}

/// Every code the runtime's errors carry: E03xx training, E04xx reproduction, control and
/// QP. The simulator's E05xx are `taskc_sim::CODES`.
pub const CODES: &[&str] = &[
    "E0301", "E0302", "E0303", "E0304", "E0305", "E0306", "E0307", "E0308", "E0309", "E0310",
    "E0311", "E0312", "E0313", "E0401", "E0402", "E0403", "E0404", "E0405", "E0406", "E0407",
    "E0408", "E0409", "E0410", "E0411", "E0412", "E0413", "E0414", "E0415", "E0416", "E0417",
    "E0418", "E0419",
];

/// An error with a stable code and the setting it is about.
pub trait Coded: std::error::Error {
    /// The stable code, such as `E0307`.
    fn code(&self) -> &'static str;
    /// The setting of the task the error is about.
    fn subject(&self) -> Subject;
}

/// Settings a model cannot be trained with.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum SettingsError {
    #[error("K must be at least 1")]
    NoComponents,
    #[error("K = {0} is more than the {max} components taskc trains", max = crate::caps::MAX_COMPONENTS)]
    TooManyComponents(usize),
    #[error("the tying factor alpha must lie in [0, 1], not {0}")]
    Alpha(f64),
    #[error("the covariance regulariser must be finite and at least 0, not {0}")]
    Regulariser(f64),
    #[error("the initial scale b0 of B must be above 0, not {0}")]
    InitialScale(f64),
    #[error("sweeps over B must be at least 1")]
    Sweeps,
    #[error("the tolerance must be above 0, not {0}")]
    Tolerance(f64),
    #[error(
        "max_iter ({max}) must be at least 1, at least min_iter ({min}) and at most {}",
        crate::caps::MAX_ITERATIONS
    )]
    Iterations { min: usize, max: usize },
    #[error("the duration floor must be finite and at least 0 steps, not {0}")]
    DurationFloor(f64),
    #[error("the spread must be between 0 and {max}, not {0}", max = crate::caps::MAX_SPREAD)]
    Spread(f64),
}

/// A plan whose parts do not fit together: what a hand-built plan can get wrong that the
/// compiler never writes.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum PlanError {
    #[error(transparent)]
    Settings(#[from] SettingsError),
    #[error("the plan is of format {found}, and this taskc reads format {expected}")]
    Version { found: u32, expected: u32 },
    #[error("the time step must be a positive number of seconds, not {0}")]
    TimeStep(f64),
    #[error("the plan has {0} frames, more than the {max} taskc takes", max = crate::caps::MAX_FRAMES)]
    TooManyFrames(usize),
    #[error("frame `{0}` appears twice")]
    DuplicateFrame(String),
    #[error("frame `{frame}`: {error}")]
    Frame { frame: String, error: FrameError },
    #[error("frame `{frame}` is of kind {}, but its constant value is a {}", kind.name(), written.name())]
    FrameSourceKind {
        frame: String,
        kind: crate::frames::FrameKind,
        written: crate::frames::FrameKind,
    },
    #[error("frame `{frame}` acts on block `{block}`, which the state does not have")]
    FrameBlock { frame: String, block: String },
    #[error(
        "frame `{frame}` acts on `{input}`, an input: frames act on outputs, and inputs pass through"
    )]
    FrameOnInput { frame: String, input: String },
    #[error("input `{block}`: {reason}")]
    Input { block: String, reason: String },
    #[error(
        "`reproduce = {0}` regresses the outputs on the task's inputs, and the task has none: declare one (`input = [time]`), or use `reproduce = lqt`"
    )]
    NoInputs(&'static str),
    #[error(
        "`reproduce = lqt` tracks the state sequence a temporal model plans, and `temporal = none` has none: use `reproduce = gmr` or `gmr_lqt`, or another temporal model"
    )]
    NoTemporalModel,
    #[error("block `{block}` has {found} columns, but its space has {expected} coordinates")]
    Columns {
        block: String,
        found: usize,
        expected: usize,
    },
    #[error("demonstration {0} appears twice in the plan")]
    DuplicateDemonstration(usize),
    #[error("no demonstration trains the model: give at least one the role `train`")]
    NoTraining,
    #[error("demonstration {0} is not one of the plan's")]
    UnknownDemonstration(usize),
    #[error("the plan lists demonstration {0}, but it was not given")]
    MissingDemonstration(usize),
    #[error("demonstration {number} has {steps} steps, but the plan says its file has {rows} rows")]
    DemonstrationLength {
        number: usize,
        rows: usize,
        steps: usize,
    },
    #[error("the horizon must be 2 to {max} steps, not {0}", max = crate::caps::MAX_STEPS)]
    Horizon(usize),
    #[error("the plan has {found} {what} values, but the layout has {expected} coordinates")]
    Coordinates {
        what: &'static str,
        found: usize,
        expected: usize,
    },
    #[error("every control weight must be a positive number, not {0}")]
    ControlWeight(f64),
    #[error("q_reg must be finite and at least 0, not {0}")]
    QReg(f64),
}

#[derive(Clone, Debug, PartialEq, Error)]
pub enum TrainError {
    #[error(transparent)]
    Settings(#[from] SettingsError),
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error("there is no training data")]
    NoData,
    #[error(
        "the frames' data have different shapes: every frame must see the same {points} points of dimension {dim}"
    )]
    Shape { points: usize, dim: usize },
    #[error(
        "K = {k} needs at least {k} datapoints, but there are {points}: reduce K or add demonstrations"
    )]
    TooFewPoints { k: usize, points: usize },
    #[error(
        "a demonstration is shorter ({length} points) than K = {k}: k-bins cannot give every component a bin; reduce K or use kmeans"
    )]
    ShortDemonstration { length: usize, k: usize },
    #[error(
        "datapoint {point} of frame {frame} has a value that is not finite (coordinate {coordinate})"
    )]
    NonFiniteData {
        frame: usize,
        point: usize,
        coordinate: usize,
    },
    #[error(
        "component {component} lost all support at iteration {iteration}: reduce K or change the initialisation"
    )]
    EmptyComponent { component: usize, iteration: usize },
    #[error(
        "the covariance of component {component} in frame {frame} is not positive definite after regularisation: increase cov_reg (now {cov_reg}) or reduce K"
    )]
    NotPositiveDefinite {
        component: usize,
        frame: usize,
        cov_reg: f64,
    },
    #[error(
        "the semi-tied basis B of frame {frame} became singular: increase cov_reg or lower alpha"
    )]
    SingularBasis { frame: usize },
    #[error(
        "the log-likelihood is not finite at iteration {iteration}: the data may be degenerate; increase cov_reg"
    )]
    NonFiniteLikelihood { iteration: usize },
    #[error(
        "d_max = {d_max} steps is outside 1 to {limit}: no state can last longer than the longest training demonstration ({longest} steps) nor longer than {max} steps; give at most {limit}, or leave `d_max` out to take it from the durations",
        max = crate::caps::MAX_D_MAX
    )]
    DMax {
        d_max: usize,
        longest: usize,
        limit: usize,
    },
}

impl Coded for SettingsError {
    fn code(&self) -> &'static str {
        "E0301"
    }

    fn subject(&self) -> Subject {
        let key = match self {
            SettingsError::NoComponents | SettingsError::TooManyComponents(_) => "k",
            SettingsError::Alpha(_) => "alpha",
            SettingsError::Regulariser(_) => "cov_reg",
            SettingsError::InitialScale(_) => "b0",
            SettingsError::Sweeps => "sweeps",
            SettingsError::Tolerance(_) => "tol",
            SettingsError::Iterations { .. } => "max_iter",
            SettingsError::DurationFloor(_) => "duration_floor",
            SettingsError::Spread(_) => "spread",
        };
        Subject::key("model", key)
    }
}

impl Coded for PlanError {
    fn code(&self) -> &'static str {
        match self {
            PlanError::Settings(error) => error.code(),
            PlanError::UnknownDemonstration(_)
            | PlanError::MissingDemonstration(_)
            | PlanError::DemonstrationLength { .. }
            | PlanError::DuplicateDemonstration(_)
            | PlanError::NoTraining => "E0303",
            _ => "E0302",
        }
    }

    fn subject(&self) -> Subject {
        match self {
            PlanError::Settings(error) => error.subject(),
            PlanError::TimeStep(_) => Subject::key("task", "dt"),
            PlanError::TooManyFrames(_)
            | PlanError::DuplicateFrame(_)
            | PlanError::Frame { .. }
            | PlanError::FrameSourceKind { .. }
            | PlanError::FrameBlock { .. }
            | PlanError::FrameOnInput { .. } => Subject::section("frame"),
            PlanError::Input { .. } => Subject::key("task", "input"),
            PlanError::NoInputs(_) => Subject::key("controller", "reproduce"),
            PlanError::NoTemporalModel => Subject::key("model", "temporal"),
            PlanError::Columns { .. } => Subject::section("state"),
            PlanError::UnknownDemonstration(_)
            | PlanError::MissingDemonstration(_)
            | PlanError::DemonstrationLength { .. }
            | PlanError::DuplicateDemonstration(_)
            | PlanError::NoTraining => Subject::key("demos", "files"),
            PlanError::Horizon(_) => Subject::key("controller", "horizon"),
            PlanError::ControlWeight(_) => Subject::key("controller", "r"),
            PlanError::QReg(_) => Subject::key("controller", "q_reg"),
            PlanError::Coordinates { what, .. } if what.starts_with("control_weight") => {
                Subject::key("controller", "r")
            }
            PlanError::Coordinates { .. } => Subject::section("controller"),
            PlanError::Version { .. } => Subject::section("task"),
        }
    }
}

impl Coded for TrainError {
    fn code(&self) -> &'static str {
        match self {
            TrainError::Settings(error) => error.code(),
            TrainError::Plan(error) => error.code(),
            TrainError::NoData | TrainError::Shape { .. } => "E0304",
            TrainError::NonFiniteData { .. } => "E0305",
            TrainError::TooFewPoints { .. } => "E0306",
            TrainError::ShortDemonstration { .. } => "E0307",
            TrainError::EmptyComponent { .. } => "E0308",
            TrainError::NotPositiveDefinite { .. } => "E0309",
            TrainError::SingularBasis { .. } => "E0310",
            TrainError::NonFiniteLikelihood { .. } => "E0311",
            TrainError::DMax { .. } => "E0312",
        }
    }

    fn subject(&self) -> Subject {
        match self {
            TrainError::Settings(error) => error.subject(),
            TrainError::Plan(error) => error.subject(),
            TrainError::NoData | TrainError::Shape { .. } | TrainError::NonFiniteData { .. } => {
                Subject::key("demos", "files")
            }
            TrainError::TooFewPoints { .. } | TrainError::EmptyComponent { .. } => {
                Subject::key("model", "k")
            }
            TrainError::ShortDemonstration { .. } => Subject::key("model", "init"),
            TrainError::NotPositiveDefinite { .. } | TrainError::NonFiniteLikelihood { .. } => {
                Subject::key("model", "cov_reg")
            }
            TrainError::SingularBasis { .. } => Subject::key("model", "alpha"),
            TrainError::DMax { .. } => Subject::key("model", "d_max"),
        }
    }
}
