//! Linear quadratic tracking (Sec. III-B): a smooth, dynamically feasible motion that follows
//! the step-wise reference `N(mu^_t, Sigma^_t)` of the HSMM plan, with stiffness and damping
//! that follow the reference's precision.
//!
//! # The system and the cost
//!
//! Each coordinate of the layout (positions and quaternion coefficients alike) is a unit
//! mass, a double integrator whose control is its acceleration. The paper writes the
//! continuous Eq. 19; the problem solved here is its exact discretisation with the task's
//! time step, a constant acceleration over each step:
//!
//! ```text
//! x_t+1 = A x_t + B u_t,   A = [I, dt I; 0, I],   B = [dt^2/2 I; dt I],   x = [position; velocity]
//! ```
//!
//! and the cost of Eq. 17 over the horizon T, with the T - 1 controls that lead from x_1:
//! `sum_{t=1..T} (x_t - mu_t)^T Q_t (x_t - mu_t) + sum_{t=1..T-1} u_t^T R u_t`, where
//! `Q_t = (Sigma^_t + lambda I)^-1` (lambda a named regulariser; the author's code uses
//! 2e-3). Three solvers minimise it: the backward Riccati recursion with feedforward
//! ([`riccati`]), the lifted batch least squares ([`batch`]), the independent reference the
//! tests hold Riccati to, and with the `qp` feature a quadratic program with box limits
//! solved by OSQP ([`qp`]).
//!
//! # Quaternions
//!
//! Tracking the four quaternion coefficients as independent coordinates is the paper's
//! choice: the reference is a Gaussian over `[x; dx]` with the quaternion among the
//! coordinates, and LQT in that space needs no special treatment. The price is that the
//! tracked quaternion leaves the unit sphere between references (it cuts the chord instead
//! of following the arc), so it must be renormalised before it is used as an orientation
//! ([`renormalise_quaternions`]); for large rotations within one step of the reference an
//! error-state or Lie-group LQT would be more faithful.

pub mod batch;
#[cfg(feature = "qp")]
pub mod qp;
pub mod riccati;

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use crate::gaussian::Gaussian;
use crate::layout::Layout;
pub use crate::plan::{Bound, Limits};

#[derive(Clone, Debug, PartialEq, Error)]
pub enum LqtError {
    #[error("reference {index}: Sigma + lambda I is not positive definite; increase q_reg")]
    NotPositiveDefinite { index: usize },
    #[error("the control weight R must be symmetric positive definite")]
    ControlWeight,
    #[error("the reference has {found} coordinates, but the system has {expected}")]
    Shape { expected: usize, found: usize },
    #[error("the horizon must be at least 2 steps")]
    Horizon,
    #[error("limit on coordinate {coordinate} ({what}): min {min} is above max {max}")]
    EmptyLimit {
        coordinate: usize,
        what: &'static str,
        min: f64,
        max: f64,
    },
    #[error(
        "the start state is outside the limits: coordinate {coordinate} ({what}) is {value}, limits [{min}, {max}]"
    )]
    StartOutsideLimits {
        coordinate: usize,
        what: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    #[error(
        "the limits cannot all hold over the horizon with these dynamics: loosen them or lengthen the horizon"
    )]
    Infeasible,
    #[error(
        "the QP solver stopped without a solution ({0}); loosen the limits or raise the iteration limit"
    )]
    Solver(String),
}

impl crate::error::Coded for LqtError {
    fn code(&self) -> &'static str {
        match self {
            LqtError::NotPositiveDefinite { .. } => "E0408",
            LqtError::ControlWeight => "E0409",
            LqtError::Shape { .. } | LqtError::Horizon => "E0410",
            LqtError::EmptyLimit { .. } => "E0411",
            LqtError::StartOutsideLimits { .. } => "E0412",
            LqtError::Infeasible => "E0413",
            LqtError::Solver(_) => "E0414",
        }
    }

    fn subject(&self) -> crate::error::Subject {
        use crate::error::Subject;
        match self {
            LqtError::NotPositiveDefinite { .. } => Subject::key("controller", "q_reg"),
            LqtError::ControlWeight => Subject::key("controller", "r"),
            LqtError::Shape { .. } => Subject::section("state"),
            LqtError::Horizon => Subject::key("controller", "horizon"),
            LqtError::EmptyLimit { what, .. } | LqtError::StartOutsideLimits { what, .. } => {
                Subject::key("controller", limits_key(what))
            }
            LqtError::Infeasible | LqtError::Solver(_) => Subject::section("controller"),
        }
    }
}

/// The task-file key of the limits on positions, velocities or controls.
fn limits_key(what: &str) -> &'static str {
    match what {
        "velocity" => "rate_limits",
        "control" => "control_limits",
        _ => "limits",
    }
}

/// The discrete double integrator of `coordinates` unit masses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DoubleIntegrator {
    pub coordinates: usize,
    pub dt: f64,
}

impl DoubleIntegrator {
    /// The size of the state `[position; velocity]`.
    pub fn state_dim(&self) -> usize {
        2 * self.coordinates
    }

    pub fn a(&self) -> DMatrix<f64> {
        let n = self.coordinates;
        let mut a = DMatrix::identity(2 * n, 2 * n);
        for i in 0..n {
            a[(i, n + i)] = self.dt;
        }
        a
    }

    pub fn b(&self) -> DMatrix<f64> {
        let n = self.coordinates;
        let mut b = DMatrix::zeros(2 * n, n);
        for i in 0..n {
            b[(i, i)] = 0.5 * self.dt * self.dt;
            b[(n + i, i)] = self.dt;
        }
        b
    }

    /// `A x + B u`, without forming A or B.
    pub fn step(&self, x: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        let n = self.coordinates;
        let mut next = x.clone();
        for i in 0..n {
            next[i] += self.dt * x[n + i] + 0.5 * self.dt * self.dt * u[i];
            next[n + i] += self.dt * u[i];
        }
        next
    }
}

/// A step-wise reference: targets `(mu, Q)` and which one applies at each step, so that a
/// plan that dwells on K states needs K precisions, not one per step.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    pub means: Vec<DVector<f64>>,
    pub precisions: Vec<DMatrix<f64>>,
    /// The target of every step t = 1..T.
    pub sequence: Vec<usize>,
}

impl Reference {
    /// Targets from Gaussians over the state (`[position; velocity]`, 2n coordinates) or over
    /// positions alone (n coordinates: the velocities are then left free), with
    /// `Q = (Sigma + lambda I)^-1` computed by Cholesky.
    pub fn from_gaussians(
        gaussians: &[Gaussian],
        sequence: Vec<usize>,
        lambda: f64,
        coordinates: usize,
    ) -> Result<Reference, LqtError> {
        let state_dim = 2 * coordinates;
        let mut means = Vec::with_capacity(gaussians.len());
        let mut precisions = Vec::with_capacity(gaussians.len());
        for (index, gaussian) in gaussians.iter().enumerate() {
            let dim = gaussian.mean.len();
            if dim != state_dim && dim != coordinates {
                return Err(LqtError::Shape {
                    expected: state_dim,
                    found: dim,
                });
            }
            let regularised = &gaussian.covariance + DMatrix::identity(dim, dim) * lambda;
            let precision = crate::gaussian::Factor::new(regularised)
                .ok_or(LqtError::NotPositiveDefinite { index })?
                .inverse();
            let mut mean = DVector::zeros(state_dim);
            mean.rows_mut(0, dim).copy_from(&gaussian.mean);
            let mut padded = DMatrix::zeros(state_dim, state_dim);
            padded
                .view_mut((0, 0), (dim, dim))
                .copy_from(&crate::gaussian::symmetrize(precision));
            means.push(mean);
            precisions.push(padded);
        }
        Ok(Reference {
            means,
            precisions,
            sequence,
        })
    }

    pub fn horizon(&self) -> usize {
        self.sequence.len()
    }

    pub fn mean(&self, t: usize) -> &DVector<f64> {
        &self.means[self.sequence[t]]
    }

    pub fn precision(&self, t: usize) -> &DMatrix<f64> {
        &self.precisions[self.sequence[t]]
    }
}

/// A tracking problem: the system, the reference over the horizon, and the control weight R.
#[derive(Clone, Debug, PartialEq)]
pub struct Tracking {
    pub system: DoubleIntegrator,
    pub reference: Reference,
    /// R, n x n, symmetric positive definite.
    pub control_weight: DMatrix<f64>,
}

impl Tracking {
    pub fn check(&self) -> Result<(), LqtError> {
        let n = self.system.coordinates;
        if self.reference.horizon() < 2 {
            return Err(LqtError::Horizon);
        }
        if let Some(mean) = self.reference.means.iter().find(|mean| mean.len() != 2 * n) {
            return Err(LqtError::Shape {
                expected: 2 * n,
                found: mean.len(),
            });
        }
        if self.control_weight.shape() != (n, n) || self.control_weight.clone().cholesky().is_none()
        {
            return Err(LqtError::ControlWeight);
        }
        Ok(())
    }

    /// The cost of Eq. 17 of a trajectory (2n x T) and its controls (n x T - 1).
    pub fn cost(&self, states: &DMatrix<f64>, controls: &DMatrix<f64>) -> f64 {
        let mut cost = 0.0;
        for t in 0..self.reference.horizon() {
            let error = states.column(t) - self.reference.mean(t);
            cost += (error.transpose() * self.reference.precision(t) * &error)[0];
        }
        for u in controls.column_iter() {
            cost += (u.transpose() * &self.control_weight * u)[0];
        }
        cost
    }
}

/// A tracked motion: the states `[position; velocity]` at every step (2n x T) and the
/// controls between them (n x T - 1).
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    pub states: DMatrix<f64>,
    pub controls: DMatrix<f64>,
    pub cost: f64,
}

/// Every `min <= max` of `limits` (the plan's box limits on the positions, velocities and
/// controls), and the start state within those on positions and velocities.
pub fn check_limits(limits: &Limits, start: &DVector<f64>) -> Result<(), LqtError> {
    let n = limits.position.len();
    for (what, bounds) in limits.kinds() {
        for (coordinate, bound) in bounds.iter().enumerate() {
            let (min, max) = bound.pair();
            if min.is_nan() || max.is_nan() || min > max {
                return Err(LqtError::EmptyLimit {
                    coordinate,
                    what,
                    min,
                    max,
                });
            }
        }
    }
    for (what, bounds, offset) in [
        ("position", &limits.position, 0),
        ("velocity", &limits.velocity, n),
    ] {
        for (coordinate, bound) in bounds.iter().enumerate() {
            let (min, max) = bound.pair();
            let value = start[offset + coordinate];
            if value < min || value > max {
                return Err(LqtError::StartOutsideLimits {
                    coordinate,
                    what,
                    value,
                    min,
                    max,
                });
            }
        }
    }
    Ok(())
}

/// Each quaternion block of every state (2n x T, positions first as in the layout's values)
/// scaled back to unit norm, with its rate scaled alike; a zero quaternion becomes the
/// identity.
pub fn renormalise_quaternions(layout: &Layout, states: &mut DMatrix<f64>) {
    for segment in layout.quaternions() {
        let rate = layout.rate_offset(segment);
        for mut column in states.column_iter_mut() {
            let q = [0, 1, 2, 3].map(|i| column[segment.offset + i]);
            let norm = crate::quat::norm(q);
            let unit = crate::quat::normalize(q);
            for i in 0..4 {
                column[segment.offset + i] = unit[i];
                if let Some(rate) = rate
                    && norm > 0.0
                {
                    column[rate + i] /= norm;
                }
            }
        }
    }
}
