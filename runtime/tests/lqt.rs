//! The LQT solvers against each other and against what a tracking controller must do.

use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use taskc_runtime::gaussian::Gaussian;
use taskc_runtime::lqt::{LqtError, Reference, Tracking, batch, renormalise_quaternions, riccati};

#[path = "common/tracking.rs"]
mod tracking;

use tracking::{random_spd, tracking};

/// A random problem: `targets` random references visited in random order over `horizon`
/// steps; `cross` keeps the position-velocity cross terms of the precisions, otherwise they
/// are zeroed.
fn random_problem(
    seed: u64,
    n: usize,
    horizon: usize,
    targets: usize,
    cross: bool,
) -> (Tracking, DVector<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut precisions = Vec::new();
    let mut means = Vec::new();
    for _ in 0..targets {
        let mut q = random_spd(2 * n, &mut rng, 10.0);
        if !cross {
            for i in 0..n {
                for j in 0..n {
                    q[(i, n + j)] = 0.0;
                    q[(n + j, i)] = 0.0;
                }
            }
        }
        precisions.push(q);
        means.push(DVector::from_fn(2 * n, |_, _| rng.random_range(-1.0..1.0)));
    }
    let sequence = (0..horizon).map(|_| rng.random_range(0..targets)).collect();
    let r = random_spd(n, &mut rng, 0.1);
    let start = DVector::from_fn(2 * n, |_, _| rng.random_range(-1.0..1.0));
    let reference = Reference {
        means,
        precisions,
        sequence,
    };
    (tracking(reference, r), start)
}

fn relative(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax().max(1e-12)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn riccati_and_batch_agree(seed in any::<u64>(), n in 1..5usize, horizon in 2..25usize, cross in any::<bool>()) {
        let (problem, start) = random_problem(seed, n, horizon, 4, cross);
        let (recursive, _) = riccati::solve(&problem, &start).unwrap();
        let lifted = batch::solve(&problem, &start).unwrap();
        prop_assert!(relative(&recursive.controls, &lifted.controls) < 1e-8, "{}", relative(&recursive.controls, &lifted.controls));
        prop_assert!(relative(&recursive.states, &lifted.states) < 1e-8);
        prop_assert!((recursive.cost - lifted.cost).abs() <= 1e-8 * lifted.cost.abs().max(1.0));
    }
}

#[test]
fn riccati_and_batch_agree_at_the_valve_size() {
    // 7 coordinates (position and quaternion), a full precision with cross terms.
    for seed in 0..3 {
        let (problem, start) = random_problem(seed, 7, 60, 7, true);
        let (recursive, _) = riccati::solve(&problem, &start).unwrap();
        let lifted = batch::solve(&problem, &start).unwrap();
        assert!(relative(&recursive.controls, &lifted.controls) < 1e-8);
        assert!(relative(&recursive.states, &lifted.states) < 1e-8);
        assert!((recursive.cost - lifted.cost).abs() <= 1e-8 * lifted.cost.abs());
    }
}

#[test]
fn riccati_and_batch_agree_beyond_the_fixed_sizes() {
    // 16 coordinates are the largest compiled for their size; 17 take the dynamic blocks.
    for n in [16, 17] {
        let (problem, start) = random_problem(5, n, 12, 3, true);
        let (recursive, gains) = riccati::solve(&problem, &start).unwrap();
        let lifted = batch::solve(&problem, &start).unwrap();
        assert_eq!(gains.len(), 11);
        assert!(
            relative(&recursive.controls, &lifted.controls) < 1e-8,
            "n = {n}"
        );
        assert!(
            relative(&recursive.states, &lifted.states) < 1e-8,
            "n = {n}"
        );
        assert!(
            (recursive.cost - lifted.cost).abs() <= 1e-8 * lifted.cost.abs(),
            "n = {n}"
        );
    }
}

#[test]
fn the_gains_reproduce_the_rollout() {
    let (problem, start) = random_problem(4, 3, 30, 3, true);
    let (solution, gains) = riccati::solve(&problem, &start).unwrap();
    assert_eq!(gains.len(), 29);
    // A controller running the exported gains on the same system gets the same motion.
    let mut x = start.clone();
    for (t, gain) in gains.iter().enumerate() {
        let u = gain.control(&x, problem.reference.mean(t));
        assert!((&u - solution.controls.column(t)).amax() < 1e-12);
        x = problem.system.step(&x, &u);
    }
    assert!((&x - solution.states.column(29)).amax() < 1e-12);
}

#[test]
fn any_other_control_costs_more() {
    let (problem, start) = random_problem(5, 2, 20, 3, true);
    let (solution, _) = riccati::solve(&problem, &start).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for _ in 0..20 {
        let perturbed =
            &solution.controls + DMatrix::from_fn(2, 19, |_, _| rng.random_range(-0.01..0.01));
        let mut states = DMatrix::zeros(4, 20);
        let mut x = start.clone();
        states.set_column(0, &x);
        for t in 0..19 {
            x = problem.system.step(&x, &perturbed.column(t).into_owned());
            states.set_column(t + 1, &x);
        }
        assert!(problem.cost(&states, &perturbed) > solution.cost);
    }
}

#[test]
fn a_precise_constant_reference_is_reached_and_held() {
    let n = 3;
    let target = Gaussian::new(
        DVector::from_vec(vec![0.5, -0.2, 1.0, 0.0, 0.0, 0.0]),
        DMatrix::identity(6, 6) * 1e-4,
    );
    let reference = Reference::from_gaussians(&[target], vec![0; 200], 0.0, n).unwrap();
    let problem = tracking(reference, DMatrix::identity(n, n) * 9.0);
    let start = DVector::zeros(6);
    let (solution, _) = riccati::solve(&problem, &start).unwrap();
    for t in 100..200 {
        let x = solution.states.column(t);
        for i in 0..3 {
            assert!(
                (x[i] - [0.5, -0.2, 1.0][i]).abs() < 1e-3,
                "step {t}: {}",
                x[i]
            );
            assert!(x[3 + i].abs() < 1e-3);
        }
    }
    let end = solution.states.column(199);
    assert!((end[0] - 0.5).abs() < 1e-6 && end[3].abs() < 1e-6);
}

#[test]
fn position_only_references_leave_the_velocity_free() {
    let target = Gaussian::new(DVector::from_vec(vec![1.0]), DMatrix::identity(1, 1) * 0.01);
    let reference = Reference::from_gaussians(&[target], vec![0; 50], 2e-3, 1).unwrap();
    assert_eq!(reference.precisions[0][(1, 1)], 0.0);
    assert!((reference.precisions[0][(0, 0)] - 1.0 / 0.012).abs() < 1e-9);
}

#[test]
fn bad_problems_are_typed_errors() {
    let (mut problem, start) = random_problem(1, 2, 10, 2, true);
    problem.control_weight = DMatrix::zeros(2, 2);
    assert_eq!(
        riccati::solve(&problem, &start).unwrap_err(),
        LqtError::ControlWeight
    );
    let (mut problem, start) = random_problem(1, 2, 10, 2, true);
    problem.reference.sequence.truncate(1);
    assert_eq!(
        batch::solve(&problem, &start).unwrap_err(),
        LqtError::Horizon
    );
    let not_pd = Gaussian::new(DVector::zeros(4), DMatrix::from_element(4, 4, -1.0));
    assert_eq!(
        Reference::from_gaussians(&[not_pd], vec![0, 0], 0.0, 2).unwrap_err(),
        LqtError::NotPositiveDefinite { index: 0 }
    );
}

#[test]
fn quaternions_are_renormalised_with_their_rates() {
    use taskc_runtime::layout::{Block, Layout, Space};
    let layout = Layout::new(
        vec![Block {
            name: "q".into(),
            space: Space::Quaternion,
        }],
        1,
    )
    .unwrap();
    let mut states = DMatrix::from_column_slice(8, 1, &[2.0, 0.0, 0.0, 0.0, 0.4, 0.2, 0.0, 0.0]);
    renormalise_quaternions(&layout, &mut states);
    assert_eq!(
        states.column(0).as_slice(),
        [1.0, 0.0, 0.0, 0.0, 0.2, 0.1, 0.0, 0.0]
    );
}

#[cfg(feature = "qp")]
mod qp {
    use super::*;
    use taskc_runtime::lqt::qp::{QpTracker, TOLERANCE, solve};
    use taskc_runtime::lqt::{Bound, Limits};

    #[test]
    fn limits_that_never_bind_give_the_unconstrained_solution() {
        let (problem, start) = random_problem(11, 3, 40, 3, true);
        let (free, _) = riccati::solve(&problem, &start).unwrap();
        let mut limits = Limits::none(3);
        limits.position = vec![Bound::between(-100.0, 100.0); 3];
        limits.velocity = vec![Bound::between(-100.0, 100.0); 3];
        limits.control = vec![Bound::between(-1e4, 1e4); 3];
        let constrained = solve(&problem, &start, &limits).unwrap();
        assert!(
            (&constrained.states - &free.states).amax() < 1e-5,
            "{}",
            (&constrained.states - &free.states).amax()
        );
        assert!((constrained.cost - free.cost).abs() < 1e-5 * free.cost);
    }

    #[test]
    fn binding_limits_hold_and_cost_more() {
        let (problem, start) = random_problem(12, 3, 40, 3, true);
        let (free, _) = riccati::solve(&problem, &start).unwrap();
        // Tighten the velocity limits well inside what the free motion uses.
        let fastest = free.states.rows(3, 3).amax();
        let mut limits = Limits::none(3);
        limits.velocity = vec![Bound::between(-0.5 * fastest, 0.5 * fastest); 3];
        limits.position = vec![Bound::between(-1.5, 1.5); 3];
        let mut start = start;
        for i in 3..6 {
            start[i] = start[i].clamp(-0.5 * fastest, 0.5 * fastest);
        }
        let (free, _) = riccati::solve(&problem, &start).unwrap();
        let constrained = solve(&problem, &start, &limits).unwrap();
        for column in constrained.states.column_iter() {
            for i in 0..3 {
                assert!(column[i].abs() <= 1.5 + TOLERANCE);
                assert!(column[3 + i].abs() <= 0.5 * fastest + TOLERANCE);
            }
        }
        assert!(constrained.cost >= free.cost - 1e-9 * free.cost);
        assert!(constrained.cost > free.cost * 1.0001, "the limits bind");
    }

    #[test]
    fn infeasible_limits_are_errors() {
        let (problem, start) = random_problem(13, 2, 20, 2, false);
        let mut limits = Limits::none(2);
        limits.position = vec![
            Bound::between(start[0] + 1.0, start[0] + 2.0),
            Bound::between(-10.0, 10.0),
        ];
        assert!(matches!(
            solve(&problem, &start, &limits),
            Err(LqtError::StartOutsideLimits {
                coordinate: 0,
                what: "position",
                ..
            })
        ));
        // Inside the box at the start, moving fast towards its wall, with the acceleration too
        // small to stop in time.
        let mut start = DVector::zeros(4);
        start[2] = 5.0;
        let mut limits = Limits::none(2);
        limits.position = vec![Bound::between(-1.0, 1.0), Bound::between(-1.0, 1.0)];
        limits.control = vec![Bound::between(-0.1, 0.1), Bound::between(-0.1, 0.1)];
        assert_eq!(
            solve(&problem, &start, &limits).unwrap_err(),
            LqtError::Infeasible
        );
        limits.control = vec![Bound::between(1.0, -1.0), Bound::between(-0.1, 0.1)];
        assert!(matches!(
            solve(&problem, &start, &limits),
            Err(LqtError::EmptyLimit {
                what: "control",
                ..
            })
        ));
    }

    #[test]
    fn a_warm_started_resolve_matches_a_fresh_solve() {
        let (problem, start) = random_problem(14, 3, 40, 3, true);
        let mut limits = Limits::none(3);
        limits.velocity = vec![Bound::between(-2.0, 2.0); 3];
        let mut tracker = QpTracker::new(&problem, &start, &limits).unwrap();
        let first = tracker.solve().unwrap();
        let cold_iterations = tracker.iterations;
        let mut moved = start.clone();
        moved[0] += 0.01;
        let warm = tracker.resolve(&moved).unwrap();
        let fresh = solve(&problem, &moved, &limits).unwrap();
        assert!((&warm.states - &fresh.states).amax() < 1e-5);
        assert!(
            tracker.iterations <= cold_iterations,
            "warm {} cold {}",
            tracker.iterations,
            cold_iterations
        );
        let _ = first;
    }

    /// Which limit a QP solution holds at a bound: +1 at the upper end, -1 at the lower, 0
    /// strictly inside.
    fn side(value: f64, (min, max): (f64, f64)) -> f64 {
        if (value - max).abs() < 1e-7 {
            1.0
        } else if (value - min).abs() < 1e-7 {
            -1.0
        } else {
            0.0
        }
    }

    /// Independent of OSQP: the controls that minimise Eq. 17 with the QP's active limits
    /// held as equalities, by the lifted form `x = S_x x_1 + S_u u` and one dense KKT solve,
    /// and the multipliers' signs, which make that point the optimum of the inequalities.
    #[test]
    fn the_qp_optimum_is_the_exact_optimum_of_its_active_limits() {
        let (n, horizon) = (2, 14);
        let (problem, start) = random_problem(21, n, horizon, 2, true);
        let (free, _) = riccati::solve(&problem, &start).unwrap();
        let fastest = free.states.rows(n, n).amax();
        let hardest = free.controls.amax();
        let mut limits = Limits::none(n);
        limits.velocity = vec![Bound::between(-0.7 * fastest, 0.7 * fastest); n];
        limits.control = vec![Bound::between(-0.5 * hardest, 0.5 * hardest); n];
        let mut start = start;
        for i in n..2 * n {
            start[i] = start[i].clamp(-0.7 * fastest, 0.7 * fastest);
        }
        let constrained = solve(&problem, &start, &limits).unwrap();

        let (a, b, dim) = (problem.system.a(), problem.system.b(), 2 * n);
        let controls = n * (horizon - 1);
        let mut s_x = DMatrix::zeros(dim * horizon, dim);
        let mut s_u = DMatrix::zeros(dim * horizon, controls);
        let mut power = DMatrix::identity(dim, dim);
        for t in 0..horizon {
            s_x.view_mut((t * dim, 0), (dim, dim)).copy_from(&power);
            power = &a * power;
        }
        for t in 1..horizon {
            let mut block = b.clone();
            for s in (0..t).rev() {
                s_u.view_mut((t * dim, s * n), (dim, n)).copy_from(&block);
                block = &a * block;
            }
        }
        let mut hessian = DMatrix::zeros(controls, controls);
        let mut gradient = DVector::zeros(controls);
        let free_states = &s_x * &start;
        for t in 0..horizon {
            let rows = s_u.rows(t * dim, dim);
            let q = problem.reference.precision(t);
            hessian += rows.transpose() * q * rows;
            let error = problem.reference.mean(t) - free_states.rows(t * dim, dim);
            gradient += rows.transpose() * q * error;
        }
        for s in 0..horizon - 1 {
            let mut block = hessian.view_mut((s * n, s * n), (n, n));
            block += &problem.control_weight;
        }
        // The active limits as rows `c u = d`, with the side each holds.
        let mut active: Vec<(DVector<f64>, f64, f64)> = Vec::new();
        for t in 1..horizon {
            for k in 0..dim {
                let bounds = if k < n {
                    limits.position[k].pair()
                } else {
                    limits.velocity[k - n].pair()
                };
                let side = side(constrained.states[(k, t)], bounds);
                if side != 0.0 {
                    let row = s_u.row(t * dim + k).transpose();
                    let bound = if side > 0.0 { bounds.1 } else { bounds.0 };
                    active.push((row, bound - free_states[t * dim + k], side));
                }
            }
        }
        for s in 0..horizon - 1 {
            for i in 0..n {
                let side = side(constrained.controls[(i, s)], limits.control[i].pair());
                if side != 0.0 {
                    let mut row = DVector::zeros(controls);
                    row[s * n + i] = 1.0;
                    let bound = if side > 0.0 {
                        limits.control[i].pair().1
                    } else {
                        limits.control[i].pair().0
                    };
                    active.push((row, bound, side));
                }
            }
        }
        assert!(active.len() >= 2, "limits bind: {}", active.len());
        // [2H, C^T; C, 0] [u; lambda] = [2g; d]: stationarity 2 (H u - g) + C^T lambda = 0.
        let size = controls + active.len();
        let mut kkt = DMatrix::zeros(size, size);
        let mut right = DVector::zeros(size);
        kkt.view_mut((0, 0), (controls, controls))
            .copy_from(&(&hessian * 2.0));
        right.rows_mut(0, controls).copy_from(&(&gradient * 2.0));
        for (j, (row, bound, _)) in active.iter().enumerate() {
            kkt.view_mut((controls + j, 0), (1, controls))
                .copy_from(&row.transpose());
            kkt.view_mut((0, controls + j), (controls, 1))
                .copy_from(row);
            right[controls + j] = *bound;
        }
        let exact = kkt.lu().solve(&right).unwrap();
        let expected = DMatrix::from_column_slice(n, horizon - 1, &exact.as_slice()[..controls]);
        assert!(
            relative(&constrained.controls, &expected) < 1e-6,
            "{}",
            relative(&constrained.controls, &expected)
        );
        // An upper limit pushes back with lambda >= 0, a lower one with lambda <= 0.
        let scale = exact.rows(controls, active.len()).amax();
        for (j, (_, _, side)) in active.iter().enumerate() {
            assert!(
                side * exact[controls + j] >= -1e-6 * scale,
                "limit {j} pulls"
            );
        }
        assert!(constrained.cost >= free.cost);
    }
}
