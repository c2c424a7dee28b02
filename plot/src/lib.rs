//! taskc's pictures (`taskc-plot`): the model in each frame (Fig. 6), the components adapted
//! to a situation (Figs. 2 and 5), the reproduction (Figs. 5 and 8), the forward variable
//! (Fig. 7 right), the durations (Fig. 7 left), the correlation of Eq. 11 (Fig. 4), a sweep
//! over K and alpha (Fig. 3) and Table I, each a standalone SVG drawn by plotters' SVG
//! backend (no system libraries, text left to the viewer's fonts).
//!
//! The figures take the runtime's types and plain rows; reading task files, model files and
//! JSON is the command line's. Every figure is drawn for grey-scale print: each role has its
//! own grey and line width ([`style::Role`]), series are told apart by markers as well.

#![forbid(unsafe_code)]

mod canvas;
pub mod figures;
pub mod geometry;
pub mod report;
mod request;
pub mod style;

pub use figures::sweep::SweepPoint;
pub use figures::table::TableRow;
pub use figures::{Figure, Kind, Scene, dims};
pub use request::{Given, Request};

use taskc_runtime::skill::RunError;

/// Why a figure cannot be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The figure does not apply to this task or model.
    #[error("the `{figure}` figure does not apply: {why}")]
    NotApplicable { figure: &'static str, why: String },
    /// `--dims` names coordinates the layout does not have, or not two of them.
    #[error("{0}")]
    Dims(String),
    /// Nothing finite to draw, or inputs that do not fit together.
    #[error("the `{figure}` figure has nothing to draw: {why}")]
    Empty { figure: &'static str, why: String },
    /// The reproduction a figure shows failed.
    #[error("reproducing the situation failed: {0}")]
    Run(#[from] RunError),
    /// plotters refused to draw (a bug, not the user's: reported with what it said).
    #[error("drawing failed: {0}")]
    Draw(String),
}
