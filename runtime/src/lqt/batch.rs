//! The batch (lifted) LQT solution, the independent reference of the Riccati recursion:
//! stacking the states `X = S_x x_1 + S_u U` over the horizon turns Eq. 17 into one least
//! squares problem, `U = (S_u^T Q S_u + R)^-1 S_u^T Q (M - S_x x_1)`, solved by Cholesky.
//! Its size grows with the horizon (T n controls at once), so it suits checks and short
//! horizons; the Riccati recursion is linear in T.

use nalgebra::{DMatrix, DVector};

use crate::dense::{Op, product};
use crate::lqt::{LqtError, Solution, Tracking};

/// Solves the tracking problem from `start` in one least squares solve.
pub fn solve(problem: &Tracking, start: &DVector<f64>) -> Result<Solution, LqtError> {
    problem.check()?;
    let system = &problem.system;
    let (n, horizon) = (system.coordinates, problem.reference.horizon());
    let state_dim = 2 * n;
    if start.len() != state_dim {
        return Err(LqtError::Shape {
            expected: state_dim,
            found: start.len(),
        });
    }
    let (a, b) = (system.a(), system.b());
    // Powers of A: x_t = A^t x_1 + sum_{s < t} A^(t - 1 - s) B u_s (steps from 0).
    let mut powers = vec![DMatrix::identity(state_dim, state_dim)];
    for _ in 1..horizon {
        let next = &a * powers.last().expect("one power at least");
        powers.push(next);
    }
    let controls_dim = n * (horizon - 1);
    let mut s_x = DMatrix::zeros(state_dim * horizon, state_dim);
    let mut s_u = DMatrix::zeros(state_dim * horizon, controls_dim);
    for t in 0..horizon {
        s_x.view_mut((t * state_dim, 0), (state_dim, state_dim))
            .copy_from(&powers[t]);
        for s in 0..t {
            let block = &powers[t - 1 - s] * &b;
            s_u.view_mut((t * state_dim, s * n), (state_dim, n))
                .copy_from(&block);
        }
    }
    // Q S_u and Q (M - S_x x_1), block by block: Q is block diagonal.
    let mut q_s_u = DMatrix::zeros(state_dim * horizon, controls_dim);
    let mut q_error = DVector::zeros(state_dim * horizon);
    let free = s_x * start;
    for t in 0..horizon {
        let rows = t * state_dim;
        let q = problem.reference.precision(t);
        let block = product(
            q,
            Op::Plain,
            &s_u.rows(rows, state_dim).into_owned(),
            Op::Plain,
        );
        q_s_u.rows_mut(rows, state_dim).copy_from(&block);
        let error = problem.reference.mean(t) - free.rows(rows, state_dim);
        q_error.rows_mut(rows, state_dim).copy_from(&(q * error));
    }
    let mut normal = product(&s_u, Op::Transposed, &q_s_u, Op::Plain);
    for s in 0..horizon - 1 {
        let mut block = normal.view_mut((s * n, s * n), (n, n));
        block += &problem.control_weight;
    }
    let right = s_u.tr_mul(&q_error);
    let factor = crate::dense::cholesky(&crate::gaussian::symmetrize(normal))
        .ok_or(LqtError::ControlWeight)?;
    let mut u = right;
    if !factor.solve_lower_triangular_mut(&mut u) || !factor.tr_solve_lower_triangular_mut(&mut u) {
        return Err(LqtError::ControlWeight);
    }
    let controls = DMatrix::from_column_slice(n, horizon - 1, u.as_slice());
    let mut states = DMatrix::zeros(state_dim, horizon);
    let mut x = start.clone();
    states.set_column(0, &x);
    for t in 0..horizon - 1 {
        x = system.step(&x, &controls.column(t).into_owned());
        states.set_column(t + 1, &x);
    }
    let cost = problem.cost(&states, &controls);
    Ok(Solution {
        states,
        controls,
        cost,
    })
}
