//! EM accelerated by SQUAREM (`model.em.acceleration = squarem`) on the paper's valve
//! demonstrations: the optimum of plain EM, in fewer iterations.

use std::path::Path;

use taskc_compiler::{FsLoader, Lowered, compile_path};
use taskc_runtime::em::TrainingReport;
use taskc_runtime::plan::Acceleration;
use taskc_runtime::skill;

fn valve() -> Lowered {
    compile_path(Path::new("tasks/valve.task"), &FsLoader)
        .expect("bundled task")
        .lowered
        .expect("the task lowers")
}

/// The reports of the mixture's EM and of Baum-Welch, trained at `alpha` with the task's
/// settings but `acceleration` and, when given, the tolerance and iteration limit.
fn reports(
    alpha: f64,
    acceleration: Acceleration,
    limits: Option<(f64, usize)>,
) -> (TrainingReport, TrainingReport) {
    let mut lowered = valve();
    let em = &mut lowered.plan.model.em;
    em.acceleration = acceleration;
    if let Some((tol, max_iter)) = limits {
        (em.tol, em.max_iter) = (tol, max_iter);
    }
    let skill = skill::train(&lowered.plan, &lowered.demonstrations, Some(alpha)).unwrap();
    (skill.mixture_report, skill.hmm_report.unwrap())
}

fn last(values: &[f64]) -> f64 {
    *values.last().unwrap()
}

/// Run to convergence (tolerance 1e-11), both reach the same optimum: the log-likelihood
/// per datapoint of the mixture and of the HSMM's HMM to 1e-6, as the issue asks. SQUAREM
/// takes less than two thirds of the M-steps (0.61 to 0.28 of them measured), and its kept
/// models never lose objective.
#[test]
fn squarem_reaches_the_optimum_of_plain_em_in_fewer_iterations() {
    for alpha in [0.0, 1.0] {
        let (plain_mixture, plain_hmm) = reports(alpha, Acceleration::None, Some((1e-11, 2000)));
        let (fast_mixture, fast_hmm) = reports(alpha, Acceleration::Squarem, Some((1e-11, 2000)));
        for (plain, fast) in [(&plain_mixture, &fast_mixture), (&plain_hmm, &fast_hmm)] {
            assert_eq!(plain.termination.name(), "converged", "{alpha}");
            assert_eq!(fast.termination.name(), "converged", "{alpha}");
            let gap = (last(&plain.log_likelihood) - last(&fast.log_likelihood)).abs();
            assert!(gap < 1e-6, "alpha {alpha}: {gap}");
            assert!(
                3 * fast.iterations < 2 * plain.iterations,
                "alpha {alpha}: {} against {}",
                fast.iterations,
                plain.iterations
            );
            for pair in fast.objective.windows(2) {
                assert!(pair[1] >= pair[0] - 1e-12, "alpha {alpha}: {pair:?}");
            }
        }
    }
}

/// At the task's own tolerance (1e-5), SQUAREM stops nearer the optimum than plain EM
/// does, in fewer iterations.
#[test]
fn at_the_tasks_tolerance_squarem_stops_nearer_the_optimum_sooner() {
    let (plain_mixture, plain_hmm) = reports(1.0, Acceleration::None, None);
    let (fast_mixture, fast_hmm) = reports(1.0, Acceleration::Squarem, None);
    for (plain, fast) in [(&plain_mixture, &fast_mixture), (&plain_hmm, &fast_hmm)] {
        assert!(last(&fast.objective) > last(&plain.objective));
        assert!(fast.iterations < plain.iterations);
    }
}

/// A blend (0 < alpha < 1) has no objective its M-step maximises, so it is never
/// extrapolated: SQUAREM trains exactly what plain EM trains.
#[test]
fn a_blend_takes_the_plain_path() {
    let plain = reports(0.5, Acceleration::None, None);
    let fast = reports(0.5, Acceleration::Squarem, None);
    assert_eq!(plain.0.objective, fast.0.objective);
    assert_eq!(plain.1.objective, fast.1.objective);
}
