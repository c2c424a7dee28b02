//! The recursive LQT solution (Eqs. 18-19 in discrete form): a backward Riccati recursion
//! with its feedforward term, then a forward rollout from `x_1`.
//!
//! With the cost-to-go `x^T P_t x - 2 x^T p_t + c`, starting from `P_T = Q_T`,
//! `p_T = Q_T mu_T`, each step back computes
//!
//! ```text
//! S_t = R + B^T P_t+1 B
//! K_t = S_t^-1 B^T P_t+1 A          k_t = S_t^-1 B^T p_t+1
//! P_t = Q_t + A^T P_t+1 (A - B K_t)  p_t = Q_t mu_t + (A - B K_t)^T p_t+1
//! ```
//!
//! and the optimal control is `u_t = -K_t x_t + k_t`, which is Eq. 18's
//! `K^p_t (mu^x_t - x_t) + K^v_t (mu^v_t - dx_t) + f_t` with `[K^p_t, K^v_t] = K_t` and
//! `f_t = k_t - K_t mu_t`. The recursion works on the n x n blocks of P (position and velocity
//! parts), where A and B are identities times powers of dt, so a step costs a few n x n
//! products instead of 2n x 2n ones. Up to 16 coordinates the blocks are arrays of the size
//! compiled for ([`fixed`]); larger layouts use dynamically sized blocks.

use nalgebra::allocator::Allocator;
mod fixed;

use nalgebra::{Const, DMatrix, DVector, DefaultAllocator, Dim, Dyn, OMatrix, OVector};

use crate::lqt::{LqtError, Solution, Tracking};

/// The feedback and feedforward of one step, in the form of Eq. 18: the control is
/// `stiffness (mu^x - x) + damping (mu^v - dx) + feedforward`.
#[derive(Clone, Debug, PartialEq)]
pub struct Gains {
    pub stiffness: DMatrix<f64>,
    pub damping: DMatrix<f64>,
    pub feedforward: DVector<f64>,
}

impl Gains {
    /// The control for state `x` at a step whose reference mean is `mean`.
    pub fn control(&self, x: &DVector<f64>, mean: &DVector<f64>) -> DVector<f64> {
        let n = self.feedforward.len();
        &self.stiffness * (mean.rows(0, n) - x.rows(0, n))
            + &self.damping * (mean.rows(n, n) - x.rows(n, n))
            + &self.feedforward
    }
}

/// Solves the tracking problem from `start` by the Riccati recursion; returns the motion and
/// the gains of every step t = 1..T-1.
pub fn solve(problem: &Tracking, start: &DVector<f64>) -> Result<(Solution, Vec<Gains>), LqtError> {
    problem.check()?;
    let n = problem.system.coordinates;
    if start.len() != 2 * n {
        return Err(LqtError::Shape {
            expected: 2 * n,
            found: start.len(),
        });
    }
    let start = start.as_slice();
    crate::kernels::dispatch_dim!(n, N => fixed::solve::<N>(problem, start).map(into_solution), _ => solve_any(problem, &DVector::from_column_slice(start)))
}

/// The arrays of [`fixed::solve`] as the public types.
fn into_solution<const N: usize>(motion: fixed::Motion<N>) -> (Solution, Vec<Gains>) {
    let n = N;
    let horizon = motion.positions.len();
    let states = DMatrix::from_fn(2 * n, horizon, |i, t| {
        if i < n {
            motion.positions[t][i]
        } else {
            motion.velocities[t][i - n]
        }
    });
    let controls = DMatrix::from_fn(n, horizon - 1, |i, t| motion.controls[t][i]);
    let block = |b: &fixed::Block<N>| DMatrix::from_fn(n, n, |i, j| b[i][j]);
    let gains = motion
        .gains
        .iter()
        .map(|gain| Gains {
            stiffness: block(&gain.stiffness),
            damping: block(&gain.damping),
            feedforward: DVector::from_column_slice(&gain.feedforward[..n]),
        })
        .collect();
    let solution = Solution {
        states,
        controls,
        cost: motion.cost,
    };
    (solution, gains)
}

/// The recursion on dynamically sized blocks, for layouts of more than 16 coordinates.
fn solve_any(problem: &Tracking, start: &DVector<f64>) -> Result<(Solution, Vec<Gains>), LqtError> {
    let n = problem.system.coordinates;
    let gains = backward::<Dyn>(problem, Dyn(n))?;
    let horizon = problem.reference.horizon();
    let mut states = DMatrix::zeros(2 * n, horizon);
    let mut controls = DMatrix::zeros(n, horizon - 1);
    let mut x = start.clone();
    states.set_column(0, &x);
    for (t, gain) in gains.iter().enumerate() {
        let u = gain.control(&x, problem.reference.mean(t));
        x = problem.system.step(&x, &u);
        controls.set_column(t, &u);
        states.set_column(t + 1, &x);
    }
    let cost = problem.cost(&states, &controls);
    Ok((
        Solution {
            states,
            controls,
            cost,
        },
        gains,
    ))
}

type Square<D> = OMatrix<f64, D, D>;

/// A symmetric 2n x 2n matrix by its blocks `[m11, m12; m12^T, m22]`.
struct Blocks<D: Dim>
where
    DefaultAllocator: Allocator<D, D>,
{
    m11: Square<D>,
    m12: Square<D>,
    m22: Square<D>,
}

fn blocks<D: Dim>(matrix: &DMatrix<f64>, d: D) -> Blocks<D>
where
    DefaultAllocator: Allocator<D, D>,
{
    let n = d.value();
    let block =
        |r: usize, c: usize| Square::<D>::from_fn_generic(d, d, |i, j| matrix[(r + i, c + j)]);
    Blocks {
        m11: block(0, 0),
        m12: block(0, n),
        m22: block(n, n),
    }
}

fn halves<D: Dim>(vector: &DVector<f64>, d: D) -> (OVector<f64, D>, OVector<f64, D>)
where
    DefaultAllocator: Allocator<D>,
{
    let n = d.value();
    (
        OVector::<f64, D>::from_fn_generic(d, Const::<1>, |i, _| vector[i]),
        OVector::<f64, D>::from_fn_generic(d, Const::<1>, |i, _| vector[n + i]),
    )
}

/// A reference target by blocks: `Q`, `Q mu` (position and velocity halves), and `mu`.
type Target<D> = (
    Blocks<D>,
    OVector<f64, D>,
    OVector<f64, D>,
    OVector<f64, D>,
    OVector<f64, D>,
);

/// The backward pass on n x n blocks.
fn backward<D: Dim>(problem: &Tracking, d: D) -> Result<Vec<Gains>, LqtError>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    let dt = problem.system.dt;
    let (half_dt2, dt2) = (0.5 * dt * dt, dt * dt);
    let reference = &problem.reference;
    let horizon = reference.horizon();
    // The reference's targets, by blocks, with Q mu, computed once per target.
    let targets: Vec<Target<D>> = reference
        .precisions
        .iter()
        .zip(&reference.means)
        .map(|(precision, mean)| {
            let q = blocks(precision, d);
            let (mu1, mu2) = halves(mean, d);
            let qmu1 = &q.m11 * &mu1 + &q.m12 * &mu2;
            let qmu2 = q.m12.tr_mul(&mu1) + &q.m22 * &mu2;
            (q, qmu1, qmu2, mu1, mu2)
        })
        .collect();
    let r = Square::<D>::from_fn_generic(d, d, |i, j| problem.control_weight[(i, j)]);
    let last = &targets[reference.sequence[horizon - 1]];
    let (mut p, mut p1, mut p2) = (
        Blocks {
            m11: last.0.m11.clone(),
            m12: last.0.m12.clone(),
            m22: last.0.m22.clone(),
        },
        last.1.clone(),
        last.2.clone(),
    );
    let mut gains = Vec::with_capacity(horizon - 1);
    for t in (0..horizon - 1).rev() {
        // P B = [g1; g2] and B^T P B, B^T P A = [g1^T, dt g1^T + g2^T], B^T p.
        let g1 = &p.m11 * half_dt2 + &p.m12 * dt;
        let g2 = p.m12.transpose() * half_dt2 + &p.m22 * dt;
        let s = &r + &g1 * half_dt2 + &g2 * dt;
        let s = (&s + s.transpose()) * 0.5;
        // S^-1 once, from its Cholesky factor: three solves would each cost as much, and
        // fixed-size products are cheaper than triangular solves.
        let s_inverse = s.cholesky().ok_or(LqtError::ControlWeight)?.inverse();
        let bp = &p1 * half_dt2 + &p2 * dt;
        let k_position = &s_inverse * g1.transpose();
        let k_velocity = &s_inverse * (g1.transpose() * dt + g2.transpose());
        let k = &s_inverse * &bp;
        // A^T P B = [h1; h2] = [g1; dt g1 + g2].
        let h2 = &g1 * dt + &g2;
        let (target, qmu1, qmu2, mu1, mu2) = &targets[reference.sequence[t]];
        let m11 = &target.m11 + &p.m11 - &g1 * &k_position;
        let m12 = &target.m12 + &p.m11 * dt + &p.m12 - &g1 * &k_velocity;
        let m22 = &target.m22 + &p.m11 * dt2 + (&p.m12 + p.m12.transpose()) * dt + &p.m22
            - &h2 * &k_velocity;
        let next_p1 = qmu1 + &p1 - k_position.tr_mul(&bp);
        let next_p2 = qmu2 + &p1 * dt + &p2 - k_velocity.tr_mul(&bp);
        // u = -K x + k = K (mu - x) + (k - K mu).
        let feedforward = &k - &k_position * mu1 - &k_velocity * mu2;
        gains.push(Gains {
            stiffness: to_dynamic(&k_position),
            damping: to_dynamic(&k_velocity),
            feedforward: DVector::from_iterator(d.value(), feedforward.iter().copied()),
        });
        p = Blocks {
            m11: (&m11 + m11.transpose()) * 0.5,
            m12,
            m22: (&m22 + m22.transpose()) * 0.5,
        };
        p1 = next_p1;
        p2 = next_p2;
    }
    gains.reverse();
    Ok(gains)
}

fn to_dynamic<D: Dim>(matrix: &Square<D>) -> DMatrix<f64>
where
    DefaultAllocator: Allocator<D, D>,
{
    DMatrix::from_column_slice(matrix.nrows(), matrix.ncols(), matrix.as_slice())
}
