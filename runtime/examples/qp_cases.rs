//! Times the QP-constrained LQT on a set of problems at the valve size, T = 200 and 7
//! coordinates, and prints OSQP's iterations (development aid):
//! `cargo run --release -p taskc-runtime --features qp --example qp_cases`.
//!
//! The first case is the benchmark's reference with its limits; the others are random
//! precisions visited in turn, with velocity limits at 60 % and position limits at 80 % of
//! what the unconstrained motion reaches, which bind for much of the horizon.

#[path = "../tests/common/tracking.rs"]
mod tracking;

use tracking::{random_spd, tracking};

use std::time::Instant;

use nalgebra::DVector;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use taskc_runtime::lqt::qp::QpTracker;
use taskc_runtime::lqt::{Bound, Limits, Reference, Solution, Tracking, riccati};

const COORDINATES: usize = 7;
const HORIZON: usize = 200;

fn random(seed: u64) -> Tracking {
    let (n, targets) = (COORDINATES, 7);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut reference = Reference {
        means: Vec::new(),
        precisions: Vec::new(),
        sequence: (0..HORIZON).map(|t| t * targets / HORIZON).collect(),
    };
    for _ in 0..targets {
        reference.precisions.push(random_spd(2 * n, &mut rng, 10.0));
        let mean = DVector::from_fn(2 * n, |_, _| rng.random_range(-1.0..1.0));
        reference.means.push(mean);
    }
    let control_weight = random_spd(n, &mut rng, 0.1);
    tracking(reference, control_weight)
}

/// Limits that bind on the unconstrained motion `free`.
fn limits(free: &Solution, benchmark: bool) -> Limits {
    let n = COORDINATES;
    let fastest = free.states.rows(n, n).amax();
    let farthest = free.states.rows(0, n).amax();
    let mut limits = Limits::none(n);
    limits.velocity = vec![Bound::between(-0.6 * fastest, 0.6 * fastest); n];
    limits.position = if benchmark {
        vec![Bound::between(-0.45, 0.45); n]
    } else {
        vec![Bound::between(-0.8 * farthest, 0.8 * farthest); n]
    };
    limits
}

fn main() {
    let start = DVector::zeros(2 * COORDINATES);
    let cases = std::iter::once((tracking::valve_like().0, true))
        .chain((1..8).map(|seed| (random(seed), false)));
    let mut total = 0.0;
    for (index, (problem, benchmark)) in cases.enumerate() {
        let (free, _) = riccati::solve(&problem, &start).unwrap();
        let limits = limits(&free, benchmark);
        let mut best = f64::INFINITY;
        let mut report = String::new();
        for _ in 0..5 {
            let started = Instant::now();
            let mut tracker = QpTracker::new(&problem, &start, &limits).unwrap();
            report = match tracker.solve() {
                Ok(solution) => format!(
                    "{} iterations, cost {:.4} x the unconstrained",
                    tracker.iterations,
                    solution.cost / free.cost
                ),
                Err(error) => format!("error: {error}"),
            };
            best = best.min(started.elapsed().as_secs_f64() * 1e3);
        }
        total += best;
        println!("case {index}: {best:6.2} ms, {report}");
    }
    println!("all cases: {total:.2} ms");
}
