//! Typed errors of the runtime. Each message says what went wrong and what to change; the
//! compiler lifts them into located diagnostics, the command line prints them as they are.

use thiserror::Error;

#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub enum LayoutError {
    #[error("a state layout needs at least one block")]
    NoBlocks,
    #[error("the derivative order must be 0 or 1, not {0}")]
    DerivativeOrder(usize),
    #[error("block `{0}` has no coordinates")]
    EmptyBlock(String),
    #[error("block `{0}` appears twice in the layout")]
    DuplicateBlock(String),
    #[error("the layout has more than {} coordinates", crate::layout::MAX_DIM)]
    TooLarge,
}

#[derive(Clone, Debug, PartialEq, Error)]
pub enum FrameError {
    #[error("the frame quaternion [{0}, {1}, {2}, {3}] has norm {4:.6}, not 1: normalise it")]
    NotUnit(f64, f64, f64, f64, f64),
    #[error("the frame pose contains a value that is not finite")]
    NonFinite,
}

/// Settings a model cannot be trained with.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum SettingsError {
    #[error("K must be at least 1")]
    NoComponents,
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
    #[error("max_iter ({max}) must be at least 1 and at least min_iter ({min})")]
    Iterations { min: usize, max: usize },
}

#[derive(Clone, Debug, PartialEq, Error)]
pub enum TrainError {
    #[error(transparent)]
    Settings(#[from] SettingsError),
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
        max = crate::hsmm::MAX_D_MAX
    )]
    DMax {
        d_max: usize,
        longest: usize,
        limit: usize,
    },
}
