//! The figures, one module each, and [`Scene`]: what a task, its model and a situation give
//! them to draw.

pub mod correlation;
pub mod durations;
pub mod frames;
pub mod model;
pub mod reproduction;
pub mod states;
pub mod sweep;
pub mod table;

use nalgebra::DMatrix;
use taskc_runtime::frames::Frame;
use taskc_runtime::layout::Space;
use taskc_runtime::observations::Demonstration;
use taskc_runtime::plan::TaskSpec;
use taskc_runtime::skill::Reproduction;

use crate::PlotError;

/// A figure `taskc plot` draws; its name is the file's (`frames.svg`) and `--what`'s.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kind {
    Frames,
    Model,
    Reproduction,
    States,
    Durations,
    Correlation,
    Sweep,
    Table,
}

impl Kind {
    pub const ALL: [Kind; 8] = [
        Kind::Frames,
        Kind::Model,
        Kind::Reproduction,
        Kind::States,
        Kind::Durations,
        Kind::Correlation,
        Kind::Sweep,
        Kind::Table,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Kind::Frames => "frames",
            Kind::Model => "model",
            Kind::Reproduction => "reproduction",
            Kind::States => "states",
            Kind::Durations => "durations",
            Kind::Correlation => "correlation",
            Kind::Sweep => "sweep",
            Kind::Table => "table",
        }
    }

    pub fn from_name(name: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|kind| kind.name() == name)
    }

    /// What the figure shows, for the report's headings.
    pub fn title(self) -> &'static str {
        match self {
            Kind::Frames => "The components in each frame (Fig. 6)",
            Kind::Model => {
                "The components adapted to the situation by the product of Gaussians (Eq. 14; Figs. 2, 5)"
            }
            Kind::Reproduction => "The reproduction of the situation (Figs. 5, 8)",
            Kind::States => {
                "The rescaled forward variable and the planned states (Eqs. 15-16; Fig. 7 right)"
            }
            Kind::Durations => "The states and their duration distributions (Fig. 7 left)",
            Kind::Correlation => {
                "The correlation of the components' covariances, M_c (Eq. 11; Fig. 4)"
            }
            Kind::Sweep => "MSE and covariance parameters against K (Fig. 3)",
            Kind::Table => "Table I: train and test MSE per alpha, beside the paper's",
        }
    }
}

/// A drawn figure.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    pub kind: Kind,
    pub svg: String,
}

/// A situation reproduced: its name, the frames at its first step (with their names), the
/// reproduction, and the demonstration it comes from, if any.
pub struct Situation<'a> {
    pub label: String,
    pub frames: Vec<(String, Frame)>,
    pub reproduction: &'a Reproduction,
    pub demonstration: Option<&'a Demonstration>,
}

/// What the figures of a task draw from.
pub struct Scene<'a> {
    pub spec: &'a TaskSpec,
    /// The training demonstrations.
    pub training: Vec<&'a Demonstration>,
    /// The two coordinates of 2-D views, as indices of a datapoint's values.
    pub dims: [usize; 2],
}

impl Scene<'_> {
    /// The names of a datapoint's values, in order (`position.x`, ..., `orientation.w`).
    pub fn value_names(&self) -> Vec<String> {
        value_names(self.spec)
    }

    fn dim_names(&self) -> [String; 2] {
        let names = self.value_names();
        self.dims.map(|d| names.get(d).cloned().unwrap_or_default())
    }
}

/// The names of a datapoint's values, in order.
pub fn value_names(spec: &TaskSpec) -> Vec<String> {
    spec.columns
        .value_names(&spec.layout)
        .into_iter()
        .flatten()
        .collect()
}

/// The coordinates of 2-D views: the names given, or the first two coordinates of the
/// first block that is neither an input nor a quaternion (the first two position
/// coordinates), or of a second one if that block has one coordinate.
pub fn dims(spec: &TaskSpec, given: Option<&[String]>) -> Result<[usize; 2], PlotError> {
    let names = value_names(spec);
    if let Some(given) = given {
        let [a, b] = given else {
            return Err(PlotError::Dims(format!(
                "--dims takes two coordinates, e.g. --dims {}, not {}",
                default_pair(spec, &names).join(","),
                given.len()
            )));
        };
        let find = |name: &String| {
            names.iter().position(|n| n == name).ok_or_else(|| {
                PlotError::Dims(format!(
                    "--dims: the layout has no coordinate `{name}`; it has {}",
                    names.join(", ")
                ))
            })
        };
        let pair = [find(a)?, find(b)?];
        if pair[0] == pair[1] {
            return Err(PlotError::Dims(format!(
                "--dims names `{a}` twice: a 2-D view needs two coordinates"
            )));
        }
        return Ok(pair);
    }
    let candidates = plotted_coordinates(spec);
    match candidates.as_slice() {
        [a, b, ..] => Ok([*a, *b]),
        _ => Err(PlotError::Dims(format!(
            "the layout has fewer than two coordinates to draw in a plane ({}); 2-D views need two",
            names.join(", ")
        ))),
    }
}

fn default_pair(spec: &TaskSpec, names: &[String]) -> Vec<String> {
    plotted_coordinates(spec)
        .into_iter()
        .take(2)
        .filter_map(|i| names.get(i).cloned())
        .collect()
}

/// The value coordinates of the blocks that are neither inputs nor quaternions, in order.
pub fn plotted_coordinates(spec: &TaskSpec) -> Vec<usize> {
    let mut out = Vec::new();
    let mut offset = 0;
    for block in spec.layout.blocks() {
        let dim = block.space.dim();
        let input = spec.inputs.contains(&block.name);
        if !input && block.space != Space::Quaternion {
            out.extend(offset..offset + dim);
        }
        offset += dim;
    }
    out
}

/// The rows `dims` of a trajectory as points.
fn path(trajectory: &DMatrix<f64>, dims: [usize; 2]) -> Vec<(f64, f64)> {
    trajectory
        .column_iter()
        .map(|column| (column[dims[0]], column[dims[1]]))
        .collect()
}
