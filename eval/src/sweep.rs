//! Model selection over the number of components K and the tying factor alpha (Sec. IV-A,
//! Fig. 3; Sec. IV-B points to BIC): every combination trained on the training
//! demonstrations, both splits reproduced, and the measures that choose between them.
//!
//! Combinations run on `jobs` threads, each training on one core; a combination's result
//! depends only on the plan and the combination, so the rows are bit-identical whatever the
//! number of jobs, except the seconds.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;

use taskc_runtime::metrics;
use taskc_runtime::plan::{Demonstrations, Program, Role, TrainingPlan};
use taskc_runtime::skill::Skill;

use crate::table::{EvalError, train_and_measure};

/// One (K, alpha) of a sweep, measured.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SweepRow {
    pub k: usize,
    pub alpha: f64,
    pub train_mse: f64,
    pub test_mse: f64,
    /// Covariance parameters, counted from the trained model's arrays (Sec. II-D).
    pub cov_params: usize,
    /// Every free parameter of the mixture: K - 1 priors, the means, the covariances. BIC
    /// charges for these.
    pub parameters: usize,
    /// The mixture's log-likelihood per training datapoint after its last EM iteration.
    pub log_likelihood: f64,
    /// `-2 ln L + parameters ln N` over the N training datapoints (lower is better).
    pub bic: f64,
    /// EM iterations of the mixture and of Baum-Welch together.
    pub iterations: usize,
    /// Why the mixture's EM stopped: `converged`, `decreased`, `max_iterations`.
    pub termination: String,
    /// Training time; the only field that differs between runs.
    pub seconds: f64,
    /// The mean magnitude of the off-diagonal entries of Eq. 11's `M_c`, per frame.
    pub correlation: Vec<f64>,
}

/// A combination and what it gave.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepEntry {
    pub k: usize,
    pub alpha: f64,
    pub result: Result<SweepRow, EvalError>,
}

/// Every combination of `ks` and `alphas`, K first, on `jobs` threads (at least one).
/// `progress` hears of every entry as it completes, from the calling thread; the entries
/// come back in the order of the combinations.
pub fn sweep(
    plan: &TrainingPlan,
    program: &Program,
    demonstrations: &Demonstrations,
    ks: &[usize],
    alphas: &[f64],
    jobs: usize,
    progress: &mut dyn FnMut(&SweepEntry),
) -> Vec<SweepEntry> {
    let combinations: Vec<(usize, f64)> = ks
        .iter()
        .flat_map(|&k| alphas.iter().map(move |&alpha| (k, alpha)))
        .collect();
    let next = AtomicUsize::new(0);
    let mut slots: Vec<Option<SweepEntry>> = vec![None; combinations.len()];
    std::thread::scope(|scope| {
        let (sender, receiver) = mpsc::channel();
        for _ in 0..jobs.clamp(1, combinations.len().max(1)) {
            let sender = sender.clone();
            let (next, combinations) = (&next, &combinations);
            scope.spawn(move || {
                loop {
                    let index = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(k, alpha)) = combinations.get(index) else {
                        break;
                    };
                    let result = measure(plan, program, demonstrations, k, alpha);
                    if sender
                        .send((index, SweepEntry { k, alpha, result }))
                        .is_err()
                    {
                        break;
                    }
                }
            });
        }
        drop(sender);
        for (index, entry) in receiver {
            progress(&entry);
            slots[index] = Some(entry);
        }
    });
    slots.into_iter().flatten().collect()
}

/// One combination: the plan with K components, trained with `alpha` and measured.
pub fn measure(
    plan: &TrainingPlan,
    program: &Program,
    demonstrations: &Demonstrations,
    k: usize,
    alpha: f64,
) -> Result<SweepRow, EvalError> {
    let mut plan = plan.clone();
    plan.model.em.k = k;
    let measured = train_and_measure(&plan, program, demonstrations, alpha)?;
    let points: usize = plan
        .with_role(demonstrations, Role::Train)?
        .iter()
        .map(|(_, demo)| demo.trajectory.ncols())
        .sum();
    let model = measured.skill.model.emissions();
    let parameters = metrics::model_parameters(model.frames.len(), k, model.dim(), alpha);
    let report = &measured.skill.mixture_report;
    let log_likelihood = report.log_likelihood.last().copied().unwrap_or(f64::NAN);
    Ok(SweepRow {
        k,
        alpha,
        train_mse: measured.train_mse,
        test_mse: measured.test_mse,
        cov_params: metrics::stored_covariance_parameters(model),
        parameters,
        log_likelihood,
        bic: metrics::bic(log_likelihood * points as f64, points, parameters),
        iterations: measured.iterations(),
        termination: report.termination.name().to_string(),
        seconds: measured.train_seconds,
        correlation: correlations(&measured.skill)
            .iter()
            .map(metrics::mean_off_diagonal)
            .collect(),
    })
}

/// Eq. 11's `M_c` of every frame of a skill's mixture.
pub fn correlations(skill: &Skill) -> Vec<nalgebra::DMatrix<f64>> {
    skill
        .model
        .emissions()
        .frames
        .iter()
        .map(|frame| metrics::correlation_matrix(&frame.covariances))
        .collect()
}

/// The index of the entry with the least finite `key` among those that succeeded: the
/// BIC-best row with `|row| row.bic`, the test-best with `|row| row.test_mse`.
pub fn best(entries: &[SweepEntry], key: impl Fn(&SweepRow) -> f64) -> Option<usize> {
    entries
        .iter()
        .enumerate()
        .filter_map(|(index, entry)| {
            let value = key(entry.result.as_ref().ok()?);
            value.is_finite().then_some((index, value))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(index, _)| index)
}
