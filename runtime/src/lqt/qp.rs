//! LQT with box limits as a quadratic program, solved by OSQP (the `qp` feature).
//!
//! The sparse formulation keeps the states as variables, `z = [x_1, x_2, ..., x_T]` with
//! `x_t = [p_t; v_t]`. The controls are not variables of their own: the double integrator's
//! velocity row `v_t+1 = v_t + dt u_t` gives each control exactly as
//! `u_t = (v_t+1 - v_t) / dt`, and its position row becomes `p_t+1 = p_t + dt/2 (v_t +
//! v_t+1)`, the only equality constraints beside `x_1 = start`. This is the same discrete
//! problem as the one with controls as variables, on a KKT system of about half the size,
//! which OSQP factors and solves with about half the work. The objective is Eq. 17,
//! `1/2 z^T P z + q^T z`, with `2 Q_t` on each state, the control cost
//! `(v_t+1 - v_t)^T R (v_t+1 - v_t) / dt^2` coupling neighbouring velocities, and
//! `q = -2 Q_t mu_t`. Each finite limit is a row of `l <= A z <= u`: on a state entry, or on
//! `(v_t+1 - v_t) / dt` for a control. An infeasible problem is an error, never a clamp: a
//! start outside the limits is refused before solving, and limits that contradict the
//! dynamics come back from OSQP as primal infeasibility.
//!
//! [`QpTracker`] keeps the solver between solves, so that a
//! receding-horizon controller that re-plans from a new start state starts OSQP from the
//! last solution.

use std::borrow::Cow;

use nalgebra::{DMatrix, DVector};
use osqp::{CscMatrix, PolishStatus, Problem, Settings, Status};

use crate::lqt::{Limits, LqtError, Solution, Tracking};

/// Limits that OSQP treats as absent.
const INFINITY: f64 = 1e30;

/// How far a returned solution may break a limit or the dynamics.
pub const TOLERANCE: f64 = 1e-5;

/// The tolerance of the first, quick solve (OSQP's `eps_abs` and `eps_rel`).
const LOOSE: f64 = 1e-4;

/// The tolerance ADMM goes on to when the quick solve's polishing falls short.
const TIGHT: f64 = 1e-6;

/// The primal and dual residuals (unscaled, infinity norm) a polished quick solve must reach
/// to be taken: those of an exact solution of the polished active set, well below [`TIGHT`].
const ACCEPT: f64 = 1e-7;

/// Matrix entries by row and column, made into a CSC matrix; entries pushed twice at one
/// place are summed.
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
        let mut summed: Vec<(usize, usize, f64)> = Vec::with_capacity(self.entries.len());
        for (row, col, value) in self.entries {
            match summed.last_mut() {
                Some(last) if (last.0, last.1) == (row, col) => last.2 += value,
                _ => summed.push((row, col, value)),
            }
        }
        let mut indptr = vec![0; self.cols + 1];
        for &(_, col, _) in &summed {
            indptr[col + 1] += 1;
        }
        for c in 0..self.cols {
            indptr[c + 1] += indptr[c];
        }
        CscMatrix {
            nrows: self.rows,
            ncols: self.cols,
            indptr: Cow::Owned(indptr),
            indices: Cow::Owned(summed.iter().map(|e| e.0).collect()),
            data: Cow::Owned(summed.iter().map(|e| e.2).collect()),
        }
    }
}

/// Where each state's positions and velocities are in `z`: step by step, so that the KKT
/// system OSQP factors is banded, each step coupling only with its neighbours.
struct Layout {
    n: usize,
    horizon: usize,
}

impl Layout {
    fn position(&self, t: usize) -> usize {
        t * 2 * self.n
    }

    fn velocity(&self, t: usize) -> usize {
        t * 2 * self.n + self.n
    }

    fn variables(&self) -> usize {
        self.horizon * 2 * self.n
    }

    /// The motion `z` holds: its states, and the controls that the velocities imply.
    fn motion(&self, z: &[f64], dt: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let (n, horizon) = (self.n, self.horizon);
        let states = DMatrix::from_fn(2 * n, horizon, |i, t| z[self.position(t) + i]);
        let controls = DMatrix::from_fn(n, horizon - 1, |i, t| {
            (z[self.velocity(t + 1) + i] - z[self.velocity(t) + i]) / dt
        });
        (states, controls)
    }
}

/// The solver's settings. Termination is checked every 5 iterations rather than OSQP's
/// default 25: a check costs a fraction of an iteration here, and the quick solve of
/// [`QpTracker::solve`] often ends within 50.
fn settings() -> Settings {
    Settings::default()
        .verbose(false)
        .max_iter(40_000)
        .check_termination(Some(5))
        .polish(true)
        .warm_start(true)
}

/// `P` and `q` of the objective.
fn objective(problem: &Tracking, layout: &Layout) -> (CscMatrix<'static>, Vec<f64>) {
    let (n, horizon, dt) = (layout.n, layout.horizon, problem.system.dt);
    let variables = layout.variables();
    let mut p = Triplets {
        rows: variables,
        cols: variables,
        entries: Vec::new(),
    };
    let mut q = vec![0.0; variables];
    for t in 0..horizon {
        let (precision, mean) = (problem.reference.precision(t), problem.reference.mean(t));
        let at = layout.position(t);
        for c in 0..2 * n {
            for r in 0..=c {
                p.push(at + r, at + c, 2.0 * precision[(r, c)]);
            }
        }
        let linear = precision * mean * -2.0;
        q[at..at + 2 * n].copy_from_slice(linear.as_slice());
    }
    // (v' - v)^T R (v' - v) / dt^2 = [v; v']^T [R, -R; -R, R] [v; v'] / dt^2.
    let weight = &problem.control_weight * (2.0 / (dt * dt));
    for t in 0..horizon - 1 {
        let (v, next) = (layout.velocity(t), layout.velocity(t + 1));
        for c in 0..n {
            for r in 0..=c {
                p.push(v + r, v + c, weight[(r, c)]);
                p.push(next + r, next + c, weight[(r, c)]);
            }
            for r in 0..n {
                p.push(v + r, next + c, -weight[(r, c)]);
            }
        }
    }
    (p.into_csc(), q)
}

/// The constraint rows and their bounds, as they are pushed.
struct Rows {
    a: Triplets,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Rows {
    /// Starts a row with bounds `[min, max]`; returns its index.
    fn row(&mut self, min: f64, max: f64) -> usize {
        self.lower.push(min);
        self.upper.push(max);
        self.lower.len() - 1
    }

    /// A row for a limit, unless both its ends are infinite.
    fn limit(&mut self, (min, max): (f64, f64)) -> Option<usize> {
        let finite = |value: f64, infinity: f64| if value.is_finite() { value } else { infinity };
        (min.is_finite() || max.is_finite())
            .then(|| self.row(finite(min, -INFINITY), finite(max, INFINITY)))
    }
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
    let mut rows = Rows {
        a: Triplets {
            rows: 0,
            cols: layout.variables(),
            entries: Vec::new(),
        },
        lower: Vec::new(),
        upper: Vec::new(),
    };
    for i in 0..2 * n {
        let row = rows.row(start[i], start[i]);
        rows.a.push(row, layout.position(0) + i, 1.0);
    }
    for t in 0..horizon - 1 {
        let (p, v) = (layout.position(t), layout.velocity(t));
        let (next_p, next_v) = (layout.position(t + 1), layout.velocity(t + 1));
        for i in 0..n {
            // p'_i - p_i - dt/2 (v_i + v'_i) = 0
            let row = rows.row(0.0, 0.0);
            rows.a.push(row, next_p + i, 1.0);
            rows.a.push(row, p + i, -1.0);
            rows.a.push(row, v + i, -0.5 * dt);
            rows.a.push(row, next_v + i, -0.5 * dt);
        }
    }
    for t in 1..horizon {
        for i in 0..n {
            if let Some(row) = rows.limit(limits.position[i].pair()) {
                rows.a.push(row, layout.position(t) + i, 1.0);
            }
            if let Some(row) = rows.limit(limits.velocity[i].pair()) {
                rows.a.push(row, layout.velocity(t) + i, 1.0);
            }
        }
    }
    for t in 0..horizon - 1 {
        for i in 0..n {
            if let Some(row) = rows.limit(limits.control[i].pair()) {
                rows.a.push(row, layout.velocity(t + 1) + i, 1.0 / dt);
                rows.a.push(row, layout.velocity(t) + i, -1.0 / dt);
            }
        }
    }
    rows.a.rows = rows.lower.len();
    (rows.a.into_csc(), rows.lower, rows.upper)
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
        crate::lqt::check_limits(limits, start)?;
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
        let z = self.optimum()?;
        let (states, controls) = self.layout.motion(&z, self.tracking.system.dt);
        let cost = self.tracking.cost(&states, &controls);
        let solution = Solution {
            states,
            controls,
            cost,
        };
        self.verify(&solution)?;
        Ok(solution)
    }

    /// OSQP's solution, first at a loose tolerance, where polishing usually finds the exact
    /// optimum of the active limits in few iterations; only when that answer falls short of
    /// [`ACCEPT`] does ADMM go on, from where it stopped, to the tight tolerance.
    fn optimum(&mut self) -> Result<Vec<f64>, LqtError> {
        self.iterations = 0;
        let (quick, exact) = self.run(LOOSE)?;
        if exact {
            return Ok(quick);
        }
        Ok(self.run(TIGHT)?.0)
    }

    /// One OSQP solve to tolerance `eps`: the variables, and whether polishing made them the
    /// exact optimum of its active set.
    fn run(&mut self, eps: f64) -> Result<(Vec<f64>, bool), LqtError> {
        self.problem.update_eps_abs(eps);
        self.problem.update_eps_rel(eps);
        let status = self.problem.solve();
        self.iterations += status.iter();
        let solution = match status {
            Status::Solved(solution) | Status::SolvedInaccurate(solution) => solution,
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
        let exact = solution.polish_status() == PolishStatus::Successful
            && solution.pri_res() <= ACCEPT
            && solution.dua_res() <= ACCEPT;
        Ok((solution.x().to_vec(), exact))
    }

    /// Re-solves from a new start state, starting OSQP from the last solution.
    pub fn resolve(&mut self, start: &DVector<f64>) -> Result<Solution, LqtError> {
        let n = self.layout.n;
        crate::lqt::check_limits(&self.limits, start)?;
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
                if outside(column[i], self.limits.position[i].pair())
                    || outside(column[n + i], self.limits.velocity[i].pair())
                {
                    return Err(LqtError::Solver("the solution breaks a state limit".into()));
                }
            }
        }
        for column in solution.controls.column_iter() {
            if (0..n).any(|i| outside(column[i], self.limits.control[i].pair())) {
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
