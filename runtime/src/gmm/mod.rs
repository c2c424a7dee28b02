//! The task-parameterized semi-tied Gaussian mixture model (Secs. II and III): EM for a
//! mixture whose covariances follow Eq. 10 with tying factor alpha, every component seen
//! from P frames, responsibilities from the product over frames (Eq. 12).
//!
//! With one frame this is the plain (semi-tied) GMM of Alg. 1.

pub mod estep;
pub(crate) mod extrapolate;
pub mod mstep;
pub mod semi_tied;

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use crate::em::{self, Measured, Step, TrainingReport};
use crate::error::TrainError;
use crate::kmeans::{kbins, kmeans};
use crate::observations::Observations;
use crate::plan::{EmSettings, Init};
pub use estep::{Evaluator, responsibilities};
pub use mstep::m_step;
pub use semi_tied::SemiTied;

/// One frame's view of the components.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameGaussians {
    pub means: Vec<DVector<f64>>,
    /// `Sigma_i^(j)` of Eq. 10.
    pub covariances: Vec<DMatrix<f64>>,
    /// `B`, `H` and the diagonal factors, when alpha > 0.
    pub semi_tied: Option<SemiTied>,
    /// What reproductions add to each covariance ([`crate::spread`]): one D x D matrix per
    /// component, or none.
    pub spread: Vec<DMatrix<f64>>,
}

/// A trained model: priors and, for every frame, the components' Gaussians.
#[derive(Clone, Debug, PartialEq)]
pub struct TpGmm {
    pub alpha: f64,
    pub priors: Vec<f64>,
    pub frames: Vec<FrameGaussians>,
}

impl TpGmm {
    pub fn components(&self) -> usize {
        self.priors.len()
    }

    pub fn dim(&self) -> usize {
        self.frames[0].means[0].len()
    }

    /// Fills in the covariances of a fully tied model, `H diag_i H^T`, which training
    /// leaves out while it iterates.
    pub fn compose_covariances(&mut self) {
        for frame in &mut self.frames {
            if frame.covariances.is_empty()
                && let Some(semi_tied) = &frame.semi_tied
            {
                frame.covariances = (0..self.priors.len())
                    .map(|i| semi_tied.covariance(i))
                    .collect();
            }
        }
    }

    /// The total log-likelihood `sum_t ln sum_i pi_i prod_j N(xi_t^(j) | ...)` of `data`.
    pub fn log_likelihood(&self, data: &Observations) -> Result<f64, TrainError> {
        self.responsibilities(data).map(|(_, total)| total)
    }

    /// The responsibilities of Eq. 12 (K x N) of every datapoint of `data`, without the
    /// regulariser's penalty, and the total log-likelihood.
    pub fn responsibilities(&self, data: &Observations) -> Result<(DMatrix<f64>, f64), TrainError> {
        let evaluator = Evaluator::new(self, false)?;
        let log_priors: Vec<f64> = self.priors.iter().map(|p| p.ln()).collect();
        estep::responsibilities(&evaluator.log_joint(data, &log_priors))
            .map_err(|_| TrainError::NonFiniteLikelihood { iteration: 0 })
    }
}

impl TpGmm {
    /// The same model with its components renumbered: new component `i` is old
    /// `order[i]`.
    pub fn reordered(&self, order: &[usize]) -> TpGmm {
        TpGmm {
            alpha: self.alpha,
            priors: order.iter().map(|&i| self.priors[i]).collect(),
            frames: self
                .frames
                .iter()
                .map(|frame| FrameGaussians {
                    means: order.iter().map(|&i| frame.means[i].clone()).collect(),
                    covariances: if frame.covariances.is_empty() {
                        Vec::new()
                    } else {
                        order
                            .iter()
                            .map(|&i| frame.covariances[i].clone())
                            .collect()
                    },
                    semi_tied: frame.semi_tied.as_ref().map(|tied| SemiTied {
                        b: tied.b.clone(),
                        h: tied.h.clone(),
                        diagonals: order.iter().map(|&i| tied.diagonals[i].clone()).collect(),
                        log_abs_det_b: tied.log_abs_det_b,
                    }),
                    spread: if frame.spread.is_empty() {
                        Vec::new()
                    } else {
                        order.iter().map(|&i| frame.spread[i].clone()).collect()
                    },
                })
                .collect(),
        }
    }

    /// Each component's mean phase in the demonstrations of `data` (0 at a
    /// demonstration's first step, 1 at its last), weighted by the responsibilities.
    pub fn mean_phases(&self, data: &Observations) -> Result<Vec<f64>, TrainError> {
        let (gamma, _) = self.responsibilities(data)?;
        let mut phases = Vec::with_capacity(data.points());
        for &length in data.lengths() {
            let last = (length.max(2) - 1) as f64;
            phases.extend((0..length).map(|t| t as f64 / last));
        }
        Ok((0..self.components())
            .map(|i| {
                let row = gamma.row(i);
                let weight: f64 = row.iter().sum();
                let phase: f64 = row.iter().zip(&phases).map(|(g, p)| g * p).sum();
                if weight > 0.0 { phase / weight } else { 0.0 }
            })
            .collect())
    }

    /// The components numbered in the order they are visited in the demonstrations (by
    /// mean phase), which a left-right HSMM needs: k-means numbers them arbitrarily.
    pub fn in_time_order(&self, data: &Observations) -> Result<TpGmm, TrainError> {
        let phases = self.mean_phases(data)?;
        let mut order: Vec<usize> = (0..self.components()).collect();
        order.sort_by(|&a, &b| phases[a].total_cmp(&phases[b]).then(a.cmp(&b)));
        Ok(self.reordered(&order))
    }
}

/// The log-likelihood and the objective (the log-likelihood with the regulariser's penalty
/// in every datapoint's density) of a model, each per datapoint, with the
/// responsibilities of the objective.
#[derive(Clone, Debug)]
pub struct Expectation {
    pub responsibilities: DMatrix<f64>,
    pub log_likelihood: f64,
    pub objective: f64,
}

/// The E-step of Alg. 1 line 3, with Eq. 12 over the frames.
pub fn expectation(
    data: &Observations,
    model: &TpGmm,
    settings: &EmSettings,
    iteration: usize,
) -> Result<Expectation, TrainError> {
    expectation_factored(data, model, None, settings, iteration)
}

/// [`expectation`] of a model whose covariances the M-step gave as `factors`, if any.
fn expectation_factored(
    data: &Observations,
    model: &TpGmm,
    factors: Option<&mstep::Factors>,
    settings: &EmSettings,
    iteration: usize,
) -> Result<Expectation, TrainError> {
    let n = data.points() as f64;
    let evaluator = match factors {
        Some(factors) => Evaluator::with_factors(model, factors, settings.parallel),
        None => Evaluator::new(model, settings.parallel),
    }
    .map_err(|error| with_regulariser(error, settings))?;
    // The regulariser's penalty enters every datapoint's joint density with a component,
    // so the responsibilities are those of the penalised objective EM increases.
    let penalties = evaluator.penalties(settings.cov_reg);
    let log_priors: Vec<f64> = model
        .priors
        .iter()
        .zip(&penalties)
        .map(|(p, penalty)| p.ln() + penalty)
        .collect();
    let joint = evaluator.log_joint(data, &log_priors);
    let (responsibilities, penalised) = estep::responsibilities(&joint)
        .map_err(|_| TrainError::NonFiniteLikelihood { iteration })?;
    let total = estep::without_penalties(&responsibilities, penalised, &penalties);
    Ok(Expectation {
        responsibilities,
        log_likelihood: total / n,
        objective: penalised / n,
    })
}

/// One EM iteration from `model`: its E-step, then the M-step (Alg. 1 lines 3-14). Returns
/// the new model and the expectation of the old one.
pub fn em_iteration(
    data: &Observations,
    model: &TpGmm,
    settings: &EmSettings,
    iteration: usize,
) -> Result<(TpGmm, Expectation), TrainError> {
    let expectation = expectation(data, model, settings, iteration)?;
    let next = mstep::m_step(
        data,
        &expectation.responsibilities,
        settings,
        Some(model),
        iteration + 1,
    )?;
    Ok((next, expectation))
}

/// The model after the initialisation: the M-step of hard responsibilities from k-means or
/// k-bins, with B starting at `b0 I`.
pub fn initial_model(data: &Observations, settings: &EmSettings) -> Result<TpGmm, TrainError> {
    let (mut model, factors) = initial_factored(data, settings)?;
    if let Some(factors) = &factors {
        mstep::compose_from_factors(&mut model, factors);
    }
    Ok(model)
}

/// [`initial_model`], with its covariances as factors when the M-step gives them so (see
/// [`mstep::m_step_factored`]).
fn initial_factored(
    data: &Observations,
    settings: &EmSettings,
) -> Result<(TpGmm, Option<mstep::Factors>), TrainError> {
    settings.validate()?;
    let (k, n) = (settings.k, data.points());
    if n < k {
        return Err(TrainError::TooFewPoints { k, points: n });
    }
    let labels = initial_labels(data, settings)?;
    let gamma = DMatrix::from_fn(k, n, |i, t| if labels[t] == i { 1.0 } else { 0.0 });
    mstep::m_step_factored(data, &gamma, settings, None, 0)
}

/// Trains a model on `data` (Alg. 1 over P frames): EM from the initialisation until the
/// objective per datapoint rises by less than `tol` (after `min_iter` iterations) or
/// `max_iter` iterations have run. The model returned is the one whose log-likelihood was
/// last measured.
pub fn train(
    data: &Observations,
    settings: &EmSettings,
) -> Result<(TpGmm, TrainingReport), TrainError> {
    train_reporting(data, settings, &mut |_, _| {})
}

/// [`train`], telling `on_iteration` the iteration and the objective per datapoint after
/// each E-step, for a progress bar.
pub fn train_reporting(
    data: &Observations,
    settings: &EmSettings,
    on_iteration: &mut dyn FnMut(usize, f64),
) -> Result<(TpGmm, TrainingReport), TrainError> {
    let started = Instant::now();
    // Each model travels with the factors of its covariances, when its M-step gave them.
    let start = initial_factored(data, settings)?;
    let ((mut model, factors), report) = em::run(
        settings,
        start,
        started,
        |(model, factors), iteration| {
            let measured =
                expectation_factored(data, model, factors.as_ref(), settings, iteration)?;
            Ok(Measured {
                log_likelihood: measured.log_likelihood,
                objective: measured.objective,
                posterior: measured.responsibilities,
            })
        },
        |(model, _), responsibilities, iteration| {
            mstep::m_step_factored(data, &responsibilities, settings, Some(model), iteration)
                .map(Step::Next)
        },
        on_iteration,
    )?;
    match &factors {
        Some(factors) => mstep::compose_from_factors(&mut model, factors),
        None => model.compose_covariances(),
    }
    Ok((model, report))
}

fn initial_labels(data: &Observations, settings: &EmSettings) -> Result<Vec<usize>, TrainError> {
    match settings.init {
        Init::KMeans => Ok(kmeans(&data.stacked(), settings.k, settings.seed, 100).labels),
        Init::KBins => {
            if let Some(&length) = data.lengths().iter().find(|&&length| length < settings.k) {
                return Err(TrainError::ShortDemonstration {
                    length,
                    k: settings.k,
                });
            }
            Ok(kbins(data.lengths(), settings.k))
        }
    }
}

/// A covariance error of the E-step with the regulariser that was added, for its message.
pub(crate) fn with_regulariser(error: TrainError, settings: &EmSettings) -> TrainError {
    match error {
        TrainError::NotPositiveDefinite {
            component, frame, ..
        } => TrainError::NotPositiveDefinite {
            component,
            frame,
            cov_reg: settings.cov_reg,
        },
        other => other,
    }
}
