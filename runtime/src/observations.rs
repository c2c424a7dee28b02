//! Training data seen from every frame: the third-order tensor `xi_t^(j)` of Sec. III, kept
//! as one D x N matrix per frame (one column per datapoint), with the lengths of the
//! demonstrations the columns come from so that nothing spans a demonstration boundary.

use nalgebra::DMatrix;

use crate::error::TrainError;
use crate::frames::{FramePoses, align_hemispheres, observe};
use crate::layout::Layout;

/// One demonstration: its trajectory in the world frame (D x T) and the poses of the P task
/// frames over it.
#[derive(Clone, Debug, PartialEq)]
pub struct Demonstration {
    pub trajectory: DMatrix<f64>,
    pub frames: Vec<FramePoses>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Observations {
    frames: Vec<DMatrix<f64>>,
    lengths: Vec<usize>,
}

impl Observations {
    /// Checks that every frame sees the same number of finite points of one dimension, and
    /// that the demonstration lengths add up to it.
    pub fn new(frames: Vec<DMatrix<f64>>, lengths: Vec<usize>) -> Result<Observations, TrainError> {
        let Some(first) = frames.first() else {
            return Err(TrainError::NoData);
        };
        let (dim, points) = first.shape();
        if points == 0 || dim == 0 {
            return Err(TrainError::NoData);
        }
        if frames.iter().any(|frame| frame.shape() != (dim, points))
            || lengths.iter().sum::<usize>() != points
        {
            return Err(TrainError::Shape { points, dim });
        }
        for (j, frame) in frames.iter().enumerate() {
            if let Some(index) = frame.iter().position(|value| !value.is_finite()) {
                return Err(TrainError::NonFiniteData {
                    frame: j,
                    point: index / dim,
                    coordinate: index % dim,
                });
            }
        }
        Ok(Observations { frames, lengths })
    }

    /// Sees every demonstration from each of its frames, then brings the quaternions of each
    /// frame's view into one hemisphere.
    pub fn from_demonstrations(
        layout: &Layout,
        demonstrations: &[Demonstration],
    ) -> Result<Observations, TrainError> {
        let Some(first) = demonstrations.first() else {
            return Err(TrainError::NoData);
        };
        let frame_count = first.frames.len();
        let mut frames = Vec::with_capacity(frame_count);
        for j in 0..frame_count {
            let mut views: Vec<DMatrix<f64>> = demonstrations
                .iter()
                .map(|demo| {
                    observe(
                        layout,
                        &demo.trajectory,
                        &demo.frames[j.min(demo.frames.len().saturating_sub(1))],
                    )
                })
                .collect();
            align_hemispheres(layout, &mut views);
            frames.push(concatenate(&views));
        }
        let lengths = demonstrations
            .iter()
            .map(|demo| demo.trajectory.ncols())
            .collect();
        Observations::new(frames, lengths)
    }

    pub fn frames(&self) -> &[DMatrix<f64>] {
        &self.frames
    }

    pub fn frame(&self, j: usize) -> &DMatrix<f64> {
        &self.frames[j]
    }

    pub fn lengths(&self) -> &[usize] {
        &self.lengths
    }

    pub fn dim(&self) -> usize {
        self.frames[0].nrows()
    }

    pub fn points(&self) -> usize {
        self.frames[0].ncols()
    }

    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// All frames' views stacked into one (P D) x N matrix, as k-means clusters them.
    pub fn stacked(&self) -> DMatrix<f64> {
        let dim = self.dim();
        let mut stacked = DMatrix::zeros(dim * self.frames.len(), self.points());
        for (j, frame) in self.frames.iter().enumerate() {
            stacked.rows_mut(j * dim, dim).copy_from(frame);
        }
        stacked
    }
}

/// Columns of several matrices side by side.
pub fn concatenate(parts: &[DMatrix<f64>]) -> DMatrix<f64> {
    let rows = parts.first().map_or(0, DMatrix::nrows);
    let cols = parts.iter().map(DMatrix::ncols).sum();
    let mut out = DMatrix::zeros(rows, cols);
    let mut at = 0;
    for part in parts {
        out.columns_mut(at, part.ncols()).copy_from(part);
        at += part.ncols();
    }
    out
}
