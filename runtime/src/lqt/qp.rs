//! LQT with box limits as a quadratic program, solved by OSQP (the `qp` feature).
//!
//! The sparse formulation keeps states and controls both as variables,
//! `z = [x_1, u_1, x_2, ..., u_T-1, x_T]`, the dynamics as equality constraints
//! (`x_1 = start`, `x_t+1 - A x_t - B u_t = 0`) and each finite limit as a row of `l <= z <=
//! u`. The objective is Eq. 17: `1/2 z^T P z + q^T z` with `P = blkdiag(2 Q_t, 2 R)` and
//! `q = [-2 Q_t mu_t; 0]`. An infeasible problem is an error, never a clamp: a start outside
//! the limits is refused before solving, and limits that contradict the dynamics come back
//! from OSQP as primal infeasibility.
//!
//! [`QpTracker`] keeps the solver between solves, so that a receding-horizon controller
//! that re-plans from a new start state starts OSQP from the last solution.

use std::borrow::Cow;

use nalgebra::{DMatrix, DVector};
use osqp::{CscMatrix, Problem, Settings, Status};

use crate::lqt::{Limits, LqtError, Solution, Tracking};

/// Limits that OSQP treats as absent.
const INFINITY: f64 = 1e30;

/// How far a returned solution may break a limit or the dynamics.
pub const TOLERANCE: f64 = 1e-5;

/// Column-major triplets, made into a CSC matrix.
struct Triplets {
    rows: usize,
    cols: usize,
    entries: Vec<(usize, usize, f64)>,
}

impl Triplets {
    fn push(&mut self, row: usize, col: usize, value: f64) {
        if value != 0.0 {
            self.entries.push((row, col, value));
        }
    }

    fn into_csc(mut self) -> CscMatrix<'static> {
        self.entries.sort_by_key(|&(row, col, _)| (col, row));
        let mut indptr = vec![0; self.cols + 1];
        for &(_, col, _) in &self.entries {
            indptr[col + 1] += 1;
        }
        for c in 0..self.cols {
            indptr[c + 1] += indptr[c];
        }
        CscMatrix {
            nrows: self.rows,
            ncols: self.cols,
            indptr: Cow::Owned(indptr),
            indices: Cow::Owned(self.entries.iter().map(|e| e.0).collect()),
            data: Cow::Owned(self.entries.iter().map(|e| e.2).collect()),
        }
    }
}

/// Where each part of `z` starts.
struct Layout {
    n: usize,
    horizon: usize,
}

/// Variables are interleaved in time, `[x_1, u_1, x_2, u_2, ..., x_T]`, so that the KKT
/// system OSQP factors is banded: each step couples only with its neighbours.
impl Layout {
    fn state(&self, t: usize) -> usize {
        t * 3 * self.n
    }

    fn control(&self, t: usize) -> usize {
        t * 3 * self.n + 2 * self.n
    }

    fn variables(&self) -> usize {
        self.state(self.horizon - 1) + 2 * self.n
    }
}

/// The solver's settings: tight tolerances with polishing, so that a solution whose limits
/// are inactive matches the unconstrained one closely.
fn settings() -> Settings {
    Settings::default()
        .verbose(false)
        .eps_abs(1e-6)
        .eps_rel(1e-6)
        .max_iter(40_000)
        .polish(true)
        .warm_start(true)
}

/// `P` and `q` of the objective.
fn objective(problem: &Tracking, layout: &Layout) -> (CscMatrix<'static>, Vec<f64>) {
    let (n, horizon) = (layout.n, layout.horizon);
    let variables = layout.variables();
    let mut p = Triplets {
        rows: variables,
        cols: variables,
        entries: Vec::new(),
    };
    let mut q = vec![0.0; variables];
    for t in 0..horizon {
        let (precision, mean) = (problem.reference.precision(t), problem.reference.mean(t));
        let at = layout.state(t);
        for c in 0..2 * n {
            for r in 0..=c {
                p.push(at + r, at + c, 2.0 * precision[(r, c)]);
            }
        }
        let linear = precision * mean * -2.0;
        q[at..at + 2 * n].copy_from_slice(linear.as_slice());
    }
    for t in 0..horizon - 1 {
        let at = layout.control(t);
        for c in 0..n {
            for r in 0..=c {
                p.push(at + r, at + c, 2.0 * problem.control_weight[(r, c)]);
            }
        }
    }
    (p.into_csc(), q)
}

/// The constraint rows: the start, the dynamics, then every finite limit. Returns the
/// matrix and the bounds, with the start's rows first (they change between solves).
fn constraints(
    problem: &Tracking,
    layout: &Layout,
    start: &DVector<f64>,
    limits: &Limits,
) -> (CscMatrix<'static>, Vec<f64>, Vec<f64>) {
    let (n, horizon, dt) = (layout.n, layout.horizon, problem.system.dt);
    let mut a = Triplets {
        rows: 0,
        cols: layout.variables(),
        entries: Vec::new(),
    };
    let (mut lower, mut upper) = (Vec::new(), Vec::new());
    let mut row = 0;
    for i in 0..2 * n {
        a.push(row, layout.state(0) + i, 1.0);
        lower.push(start[i]);
        upper.push(start[i]);
        row += 1;
    }
    for t in 0..horizon - 1 {
        let (x, next, u) = (layout.state(t), layout.state(t + 1), layout.control(t));
        for i in 0..n {
            // position: x'_i - x_i - dt v_i - dt^2/2 u_i = 0
            a.push(row, next + i, 1.0);
            a.push(row, x + i, -1.0);
            a.push(row, x + n + i, -dt);
            a.push(row, u + i, -0.5 * dt * dt);
            lower.push(0.0);
            upper.push(0.0);
            row += 1;
            // velocity: v'_i - v_i - dt u_i = 0
            a.push(row, next + n + i, 1.0);
            a.push(row, x + n + i, -1.0);
            a.push(row, u + i, -dt);
            lower.push(0.0);
            upper.push(0.0);
            row += 1;
        }
    }
    let mut bound = |a: &mut Triplets, column: usize, (min, max): (f64, f64)| {
        if min.is_finite() || max.is_finite() {
            a.push(row, column, 1.0);
            lower.push(if min.is_finite() { min } else { -INFINITY });
            upper.push(if max.is_finite() { max } else { INFINITY });
            row += 1;
        }
    };
    for t in 1..horizon {
        for i in 0..n {
            bound(&mut a, layout.state(t) + i, limits.position[i]);
            bound(&mut a, layout.state(t) + n + i, limits.velocity[i]);
        }
    }
    for t in 0..horizon - 1 {
        for i in 0..n {
            bound(&mut a, layout.control(t) + i, limits.control[i]);
        }
    }
    a.rows = row;
    (a.into_csc(), lower, upper)
}

/// A QP-constrained LQT problem kept between solves.
pub struct QpTracker {
    problem: Problem,
    tracking: Tracking,
    layout: Layout,
    limits: Limits,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// OSQP iterations of the last solve.
    pub iterations: u32,
}

impl QpTracker {
    pub fn new(
        tracking: &Tracking,
        start: &DVector<f64>,
        limits: &Limits,
    ) -> Result<QpTracker, LqtError> {
        tracking.check()?;
        let n = tracking.system.coordinates;
        if start.len() != 2 * n {
            return Err(LqtError::Shape {
                expected: 2 * n,
                found: start.len(),
            });
        }
        if [&limits.position, &limits.velocity, &limits.control]
            .iter()
            .any(|bounds| bounds.len() != n)
        {
            return Err(LqtError::Shape {
                expected: n,
                found: limits.position.len(),
            });
        }
        limits.check(start)?;
        let layout = Layout {
            n,
            horizon: tracking.reference.horizon(),
        };
        let (p, q) = objective(tracking, &layout);
        let (a, lower, upper) = constraints(tracking, &layout, start, limits);
        let problem = Problem::new(&p, &q, &a, &lower, &upper, &settings())
            .map_err(|error| LqtError::Solver(error.to_string()))?;
        Ok(QpTracker {
            problem,
            tracking: tracking.clone(),
            layout,
            limits: limits.clone(),
            lower,
            upper,
            iterations: 0,
        })
    }

    /// Solves from the start state given at construction or at the last [`resolve`].
    ///
    /// [`resolve`]: QpTracker::resolve
    pub fn solve(&mut self) -> Result<Solution, LqtError> {
        let (n, horizon) = (self.layout.n, self.layout.horizon);
        let status = self.problem.solve();
        self.iterations = status.iter();
        let z: Vec<f64> = match status {
            Status::Solved(solution) | Status::SolvedInaccurate(solution) => solution.x().to_vec(),
            Status::PrimalInfeasible(_) | Status::PrimalInfeasibleInaccurate(_) => {
                return Err(LqtError::Infeasible);
            }
            Status::MaxIterationsReached(_) => {
                return Err(LqtError::Solver("maximum iterations reached".into()));
            }
            Status::TimeLimitReached(_) => {
                return Err(LqtError::Solver("time limit reached".into()));
            }
            Status::DualInfeasible(_) | Status::DualInfeasibleInaccurate(_) => {
                return Err(LqtError::Solver("dual infeasible".into()));
            }
            _ => return Err(LqtError::Solver("the problem is not convex".into())),
        };
        let states = DMatrix::from_fn(2 * n, horizon, |i, t| z[self.layout.state(t) + i]);
        let controls = DMatrix::from_fn(n, horizon - 1, |i, t| z[self.layout.control(t) + i]);
        let cost = self.tracking.cost(&states, &controls);
        let solution = Solution {
            states,
            controls,
            cost,
        };
        self.verify(&solution)?;
        Ok(solution)
    }

    /// Re-solves from a new start state, starting OSQP from the last solution.
    pub fn resolve(&mut self, start: &DVector<f64>) -> Result<Solution, LqtError> {
        let n = self.layout.n;
        self.limits.check(start)?;
        for i in 0..2 * n {
            self.lower[i] = start[i];
            self.upper[i] = start[i];
        }
        self.problem.update_bounds(&self.lower, &self.upper);
        self.solve()
    }

    /// The solution keeps the dynamics and every limit, to [`TOLERANCE`].
    fn verify(&self, solution: &Solution) -> Result<(), LqtError> {
        let system = &self.tracking.system;
        for t in 0..self.layout.horizon - 1 {
            let predicted = system.step(
                &solution.states.column(t).into_owned(),
                &solution.controls.column(t).into_owned(),
            );
            if (predicted - solution.states.column(t + 1)).amax() > TOLERANCE {
                return Err(LqtError::Solver("the solution breaks the dynamics".into()));
            }
        }
        let n = self.layout.n;
        let outside =
            |value: f64, (min, max): (f64, f64)| value < min - TOLERANCE || value > max + TOLERANCE;
        for column in solution.states.column_iter() {
            for i in 0..n {
                if outside(column[i], self.limits.position[i])
                    || outside(column[n + i], self.limits.velocity[i])
                {
                    return Err(LqtError::Solver("the solution breaks a state limit".into()));
                }
            }
        }
        for column in solution.controls.column_iter() {
            if (0..n).any(|i| outside(column[i], self.limits.control[i])) {
                return Err(LqtError::Solver(
                    "the solution breaks a control limit".into(),
                ));
            }
        }
        Ok(())
    }
}

/// Solves the QP-constrained tracking problem once.
pub fn solve(
    tracking: &Tracking,
    start: &DVector<f64>,
    limits: &Limits,
) -> Result<Solution, LqtError> {
    QpTracker::new(tracking, start, limits)?.solve()
}
