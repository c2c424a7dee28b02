//! The Riccati recursion of [`super`] for a compile-time number of coordinates N, on
//! row-major `[[f64; N]; N]` blocks, with the rollout and the cost in the same arrays.
//!
//! The dynamically sized path allocates every temporary and every vector of the rollout;
//! here nothing is allocated per step and every loop has a length known at compile time.
//! The recursion is the same as [`super`]'s, with `S^-1` applied by triangular solves of the
//! Cholesky factor instead of an explicit inverse. (Measured at the valve size, 7
//! coordinates and T = 200: fusing the element-wise loops, or padding the rows to 8 for
//! whole vector registers, made it slower, not faster.)

// Index loops mirror the formulas (rows i, columns j, sums over k) and keep the bounds
// visible to the compiler.
#![allow(clippy::needless_range_loop)]

use crate::lqt::{LqtError, Tracking};

/// An N x N block, row-major: `m[i][j]` is row i, column j.
pub(super) type Block<const N: usize> = [[f64; N]; N];
pub(super) type Vector<const N: usize> = [f64; N];

/// The gains of one step in arrays: `u = stiffness (mu1 - x) + damping (mu2 - dx) + feedforward`.
pub(super) struct StepGains<const N: usize> {
    pub stiffness: Block<N>,
    pub damping: Block<N>,
    pub feedforward: Vector<N>,
}

/// A reference target by blocks: `Q = [q11, q12; q12^T, q22]`, `Q mu` by halves and `mu`.
struct Target<const N: usize> {
    q11: Block<N>,
    q12: Block<N>,
    q22: Block<N>,
    qmu1: Vector<N>,
    qmu2: Vector<N>,
    mu1: Vector<N>,
    mu2: Vector<N>,
}

/// The result of [`solve`]: states `[x; dx]` per step, controls, gains and the cost.
pub(super) struct Motion<const N: usize> {
    pub positions: Vec<Vector<N>>,
    pub velocities: Vec<Vector<N>>,
    pub controls: Vec<Vector<N>>,
    pub gains: Vec<StepGains<N>>,
    pub cost: f64,
}

/// Backward recursion, rollout from `start` (2N values) and cost of Eq. 17.
pub(super) fn solve<const N: usize>(
    problem: &Tracking,
    start: &[f64],
) -> Result<Motion<N>, LqtError> {
    let targets: Vec<Target<N>> = (0..problem.reference.means.len())
        .map(|i| target(problem, i))
        .collect();
    let control_weight: Block<N> = from_fn(|i, j| problem.control_weight[(i, j)]);
    let sequence = &problem.reference.sequence;
    let gains = backward(&targets, sequence, &control_weight, problem.system.dt)
        .ok_or(LqtError::ControlWeight)?;
    Ok(rollout(
        &targets,
        sequence,
        &control_weight,
        problem.system.dt,
        gains,
        start,
    ))
}

fn target<const N: usize>(problem: &Tracking, index: usize) -> Target<N> {
    let precision = &problem.reference.precisions[index];
    let mean = &problem.reference.means[index];
    let q11 = from_fn(|i, j| precision[(i, j)]);
    let q12 = from_fn(|i, j| precision[(i, N + j)]);
    let q22 = from_fn(|i, j| precision[(N + i, N + j)]);
    let mu1: Vector<N> = vector_fn(|i| mean[i]);
    let mu2: Vector<N> = vector_fn(|i| mean[N + i]);
    let qmu1 = add(&mul_vec(&q11, &mu1), &mul_vec(&q12, &mu2));
    let qmu2 = add(&tr_mul_vec(&q12, &mu1), &mul_vec(&q22, &mu2));
    Target {
        q11,
        q12,
        q22,
        qmu1,
        qmu2,
        mu1,
        mu2,
    }
}

/// The recursion of [`super`]'s module comment, step by step from the last target back;
/// `None` when `S_t` is not positive definite (R is not).
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn backward<const N: usize>(
    targets: &[Target<N>],
    sequence: &[usize],
    r: &Block<N>,
    dt: f64,
) -> Option<Vec<StepGains<N>>> {
    let (half_dt2, dt2) = (0.5 * dt * dt, dt * dt);
    let horizon = sequence.len();
    let last = &targets[sequence[horizon - 1]];
    let (mut p11, mut p12, mut p22) = (last.q11, last.q12, last.q22);
    let (mut p1, mut p2) = (last.qmu1, last.qmu2);
    let mut gains = Vec::with_capacity(horizon - 1);
    for t in (0..horizon - 1).rev() {
        // P B = [g1; g2], S = R + B^T P B, B^T p.
        let p21 = transpose(&p12);
        let g1 = combine(&p11, half_dt2, &p12, dt);
        let g2 = combine(&p21, half_dt2, &p22, dt);
        let s = symmetric(&combine3(r, 1.0, &g1, half_dt2, &g2, dt));
        let bp = axpby(&p1, half_dt2, &p2, dt);
        let factor = cholesky(&s)?;
        // K_p = S^-1 g1^T, K_v = S^-1 (dt g1^T + g2^T) = dt K_p + S^-1 g2^T, k = S^-1 B^T p.
        let k_position = solve_block(&factor, transpose(&g1));
        let k_velocity = combine(&k_position, dt, &solve_block(&factor, transpose(&g2)), 1.0);
        let k = solve_vector(&factor, bp);
        // A^T P B = [g1; dt g1 + g2].
        let h2 = combine(&g1, dt, &g2, 1.0);
        let target = &targets[sequence[t]];
        let m11 = sub(&add_block(&target.q11, &p11), &mul(&g1, &k_position));
        let m12 = sub(
            &combine3(&target.q12, 1.0, &p11, dt, &p12, 1.0),
            &mul(&g1, &k_velocity),
        );
        let cross = add_block(&p12, &p21);
        let m22 = sub(
            &combine3(
                &combine(&target.q22, 1.0, &p11, dt2),
                1.0,
                &cross,
                dt,
                &p22,
                1.0,
            ),
            &mul(&h2, &k_velocity),
        );
        let next_p1 = sub_vec(&add(&target.qmu1, &p1), &tr_mul_vec(&k_position, &bp));
        let next_p2 = sub_vec(
            &add(&target.qmu2, &axpby(&p1, dt, &p2, 1.0)),
            &tr_mul_vec(&k_velocity, &bp),
        );
        // u = -K x + k = K (mu - x) + (k - K mu).
        let feedforward = sub_vec(
            &sub_vec(&k, &mul_vec(&k_position, &target.mu1)),
            &mul_vec(&k_velocity, &target.mu2),
        );
        gains.push(StepGains {
            stiffness: k_position,
            damping: k_velocity,
            feedforward,
        });
        (p11, p12, p22) = (symmetric(&m11), m12, symmetric(&m22));
        (p1, p2) = (next_p1, next_p2);
    }
    gains.reverse();
    Some(gains)
}

/// The forward pass `x_t+1 = A x_t + B u_t` under the gains, and the cost of Eq. 17 of the
/// motion, from the targets' blocks: `e^T Q e = e1^T q11 e1 + 2 e1^T q12 e2 + e2^T q22 e2`.
// multiversion: the safe function dispatches once to an AVX2+FMA clone after a runtime
// CPU check; the `unsafe` it generates is the macro's, none is written here.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn rollout<const N: usize>(
    targets: &[Target<N>],
    sequence: &[usize],
    r: &Block<N>,
    dt: f64,
    gains: Vec<StepGains<N>>,
    start: &[f64],
) -> Motion<N> {
    let horizon = sequence.len();
    let mut x: Vector<N> = vector_fn(|i| start[i]);
    let mut v: Vector<N> = vector_fn(|i| start[N + i]);
    let mut motion = Motion {
        positions: Vec::with_capacity(horizon),
        velocities: Vec::with_capacity(horizon),
        controls: Vec::with_capacity(horizon - 1),
        gains: Vec::new(),
        cost: 0.0,
    };
    let mut cost = 0.0;
    for t in 0..horizon {
        let target = &targets[sequence[t]];
        let e1 = sub_vec(&x, &target.mu1);
        let e2 = sub_vec(&v, &target.mu2);
        cost += dot(&e1, &mul_vec(&target.q11, &e1))
            + 2.0 * dot(&e1, &mul_vec(&target.q12, &e2))
            + dot(&e2, &mul_vec(&target.q22, &e2));
        motion.positions.push(x);
        motion.velocities.push(v);
        let Some(gain) = gains.get(t) else { break };
        let u = add(
            &add(
                &mul_vec(&gain.stiffness, &sub_vec(&target.mu1, &x)),
                &mul_vec(&gain.damping, &sub_vec(&target.mu2, &v)),
            ),
            &gain.feedforward,
        );
        cost += dot(&u, &mul_vec(r, &u));
        for i in 0..N {
            x[i] += dt * v[i] + 0.5 * dt * dt * u[i];
            v[i] += dt * u[i];
        }
        motion.controls.push(u);
    }
    motion.gains = gains;
    motion.cost = cost;
    motion
}

/// The block whose entry (i, j) is `f(i, j)`; inlined so that the closures of the
/// element-wise operations below vectorise in place.
#[inline(always)]
pub(super) fn from_fn<const N: usize>(f: impl Fn(usize, usize) -> f64) -> Block<N> {
    let mut block = [[0.0; N]; N];
    for (i, row) in block.iter_mut().enumerate() {
        for (j, value) in row.iter_mut().enumerate() {
            *value = f(i, j);
        }
    }
    block
}

/// The vector whose entry i is `f(i)`.
#[inline(always)]
fn vector_fn<const N: usize>(f: impl Fn(usize) -> f64) -> Vector<N> {
    let mut vector = [0.0; N];
    for (i, value) in vector.iter_mut().enumerate() {
        *value = f(i);
    }
    vector
}

/// `(a + a^T) / 2`: keeps the recursion's P exactly symmetric.
#[inline(always)]
fn symmetric<const N: usize>(a: &Block<N>) -> Block<N> {
    from_fn(|i, j| 0.5 * (a[i][j] + a[j][i]))
}

#[inline(always)]
fn transpose<const N: usize>(a: &Block<N>) -> Block<N> {
    from_fn(|i, j| a[j][i])
}

#[inline(always)]
fn combine<const N: usize>(a: &Block<N>, x: f64, b: &Block<N>, y: f64) -> Block<N> {
    from_fn(|i, j| x * a[i][j] + y * b[i][j])
}

#[inline(always)]
fn combine3<const N: usize>(
    a: &Block<N>,
    x: f64,
    b: &Block<N>,
    y: f64,
    c: &Block<N>,
    z: f64,
) -> Block<N> {
    from_fn(|i, j| x * a[i][j] + y * b[i][j] + z * c[i][j])
}

#[inline(always)]
fn add_block<const N: usize>(a: &Block<N>, b: &Block<N>) -> Block<N> {
    from_fn(|i, j| a[i][j] + b[i][j])
}

#[inline(always)]
fn sub<const N: usize>(a: &Block<N>, b: &Block<N>) -> Block<N> {
    from_fn(|i, j| a[i][j] - b[i][j])
}

/// `a b`, accumulating rows of `b` so that the inner loop runs along contiguous memory.
#[inline(always)]
fn mul<const N: usize>(a: &Block<N>, b: &Block<N>) -> Block<N> {
    let mut c = [[0.0; N]; N];
    for i in 0..N {
        for k in 0..N {
            let scale = a[i][k];
            for j in 0..N {
                c[i][j] += scale * b[k][j];
            }
        }
    }
    c
}

#[inline(always)]
fn mul_vec<const N: usize>(a: &Block<N>, x: &Vector<N>) -> Vector<N> {
    vector_fn(|i| dot(&a[i], x))
}

/// `a^T x`.
#[inline(always)]
fn tr_mul_vec<const N: usize>(a: &Block<N>, x: &Vector<N>) -> Vector<N> {
    let mut y = [0.0; N];
    for k in 0..N {
        for j in 0..N {
            y[j] += a[k][j] * x[k];
        }
    }
    y
}

#[inline(always)]
fn dot<const N: usize>(a: &Vector<N>, b: &Vector<N>) -> f64 {
    let mut sum = 0.0;
    for i in 0..N {
        sum += a[i] * b[i];
    }
    sum
}

#[inline(always)]
fn add<const N: usize>(a: &Vector<N>, b: &Vector<N>) -> Vector<N> {
    vector_fn(|i| a[i] + b[i])
}

#[inline(always)]
fn axpby<const N: usize>(a: &Vector<N>, x: f64, b: &Vector<N>, y: f64) -> Vector<N> {
    vector_fn(|i| x * a[i] + y * b[i])
}

#[inline(always)]
fn sub_vec<const N: usize>(a: &Vector<N>, b: &Vector<N>) -> Vector<N> {
    vector_fn(|i| a[i] - b[i])
}

/// The lower Cholesky factor `L` of `S = L L^T`, with its diagonal inverted in place of the
/// diagonal (the solves only divide by it); `None` unless S is positive definite.
#[inline(always)]
fn cholesky<const N: usize>(s: &Block<N>) -> Option<Block<N>> {
    let mut l = [[0.0; N]; N];
    for j in 0..N {
        let mut diagonal = s[j][j];
        for k in 0..j {
            diagonal -= l[j][k] * l[j][k];
        }
        if !diagonal.is_finite() || diagonal <= 0.0 {
            return None;
        }
        let inverse = 1.0 / diagonal.sqrt();
        l[j][j] = inverse;
        for i in j + 1..N {
            let mut value = s[i][j];
            for k in 0..j {
                value -= l[i][k] * l[j][k];
            }
            l[i][j] = value * inverse;
        }
    }
    Some(l)
}

/// `S^-1 Y` from the factor of [`cholesky`]: `L Z = Y` then `L^T X = Z`, row by row, so that
/// every update runs along a whole row of Y.
#[inline(always)]
fn solve_block<const N: usize>(l: &Block<N>, mut y: Block<N>) -> Block<N> {
    for i in 0..N {
        for k in 0..i {
            let (done, rest) = y.split_at_mut(i);
            let scale = l[i][k];
            for j in 0..N {
                rest[0][j] -= scale * done[k][j];
            }
        }
        let inverse = l[i][i];
        y[i].iter_mut().for_each(|value| *value *= inverse);
    }
    for i in (0..N).rev() {
        for k in i + 1..N {
            let (head, tail) = y.split_at_mut(k);
            let scale = l[k][i];
            for j in 0..N {
                head[i][j] -= scale * tail[0][j];
            }
        }
        let inverse = l[i][i];
        y[i].iter_mut().for_each(|value| *value *= inverse);
    }
    y
}

/// `S^-1 y` from the factor of [`cholesky`].
#[inline(always)]
fn solve_vector<const N: usize>(l: &Block<N>, mut y: Vector<N>) -> Vector<N> {
    for i in 0..N {
        for k in 0..i {
            y[i] -= l[i][k] * y[k];
        }
        y[i] *= l[i][i];
    }
    for i in (0..N).rev() {
        for k in i + 1..N {
            y[i] -= l[k][i] * y[k];
        }
        y[i] *= l[i][i];
    }
    y
}
