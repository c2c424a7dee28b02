//! The task-parameterized semi-tied Gaussian mixture model (Secs. II and III): EM for a
//! mixture whose covariances follow Eq. 10 with tying factor alpha, every component seen
//! from P frames, responsibilities from the product over frames (Eq. 12).
//!
//! With one frame this is the plain (semi-tied) GMM of Alg. 1.

pub mod estep;
pub mod mstep;
pub mod semi_tied;

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use crate::error::{SettingsError, TrainError};
use crate::kmeans::{kbins, kmeans};
use crate::observations::Observations;
pub use estep::{Evaluator, responsibilities};
pub use mstep::m_step;
pub use semi_tied::SemiTied;

/// How the first responsibilities are found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Init {
    /// Seeded k-means++ and Lloyd iterations on the datapoints seen from all frames.
    KMeans,
    /// Every demonstration cut into K bins of equal duration.
    KBins,
}

/// Settings of EM, with the defaults of [`EmSettings::new`].
#[derive(Clone, Debug, PartialEq)]
pub struct EmSettings {
    /// Number of components K.
    pub k: usize,
    /// Tying factor of Eq. 10.
    pub alpha: f64,
    pub init: Init,
    pub seed: u64,
    /// Covariance regulariser (see [`mstep`]).
    pub cov_reg: f64,
    /// Iterations always run before convergence is tested.
    pub min_iter: usize,
    pub max_iter: usize,
    /// EM stops when the objective per datapoint rises by less than this.
    pub tol: f64,
    /// B starts at `b0 I`.
    pub b0: f64,
    /// Row-by-row sweeps over B per EM iteration.
    pub sweeps: usize,
    /// Spread the E-step and the M-step over the rayon pool. The results are bit-identical
    /// to a sequential run. It pays at the whole-body size (K = 75, D = 94: 9.5 -> 5.7 ms
    /// per iteration on 2 cores); at the valve size (K = 7, D = 14, two frames) handing the
    /// frames to the pool costs more than it saves (0.16 -> 0.22 ms).
    pub parallel: bool,
}

impl EmSettings {
    /// The defaults: semi-tied (alpha = 1), k-means seeded with 0, the author's EM limits
    /// (5 to 100 iterations, tolerance 1e-4 on the average log-likelihood), regulariser 1e-5,
    /// B = 0.1 I and one sweep per iteration as in the paper's code.
    pub fn new(k: usize) -> EmSettings {
        EmSettings {
            k,
            alpha: 1.0,
            init: Init::KMeans,
            seed: 0,
            cov_reg: 1e-5,
            min_iter: 5,
            max_iter: 100,
            tol: 1e-4,
            b0: 0.1,
            sweeps: 1,
            parallel: false,
        }
    }

    pub fn validate(&self) -> Result<(), SettingsError> {
        if self.k == 0 {
            return Err(SettingsError::NoComponents);
        }
        if !(0.0..=1.0).contains(&self.alpha) {
            return Err(SettingsError::Alpha(self.alpha));
        }
        if !(self.cov_reg >= 0.0 && self.cov_reg.is_finite()) {
            return Err(SettingsError::Regulariser(self.cov_reg));
        }
        if !(self.b0 > 0.0 && self.b0.is_finite()) {
            return Err(SettingsError::InitialScale(self.b0));
        }
        if self.sweeps == 0 {
            return Err(SettingsError::Sweeps);
        }
        if self.tol.is_nan() || self.tol <= 0.0 {
            return Err(SettingsError::Tolerance(self.tol));
        }
        if self.max_iter == 0 || self.max_iter < self.min_iter {
            return Err(SettingsError::Iterations {
                min: self.min_iter,
                max: self.max_iter,
            });
        }
        Ok(())
    }
}

/// One frame's view of the components.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameGaussians {
    pub means: Vec<DVector<f64>>,
    /// `Sigma_i^(j)` of Eq. 10.
    pub covariances: Vec<DMatrix<f64>>,
    /// `B`, `H` and the diagonal factors, when alpha > 0.
    pub semi_tied: Option<SemiTied>,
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
        let evaluator = Evaluator::new(self, false)?;
        let log_priors: Vec<f64> = self.priors.iter().map(|p| p.ln()).collect();
        let joint = evaluator.log_joint(data, &log_priors);
        estep::responsibilities(&joint)
            .map(|(_, total)| total)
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
                })
                .collect(),
        }
    }

    /// Each component's mean phase in the demonstrations of `data` (0 at a
    /// demonstration's first step, 1 at its last), weighted by the responsibilities.
    pub fn mean_phases(&self, data: &Observations) -> Result<Vec<f64>, TrainError> {
        let evaluator = Evaluator::new(self, false)?;
        let log_priors: Vec<f64> = self.priors.iter().map(|p| p.ln()).collect();
        let (gamma, _) = estep::responsibilities(&evaluator.log_joint(data, &log_priors))
            .map_err(|_| TrainError::NonFiniteLikelihood { iteration: 0 })?;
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

/// Whether EM stops after `iterations` iterations, once `min_iter` have run: `Converged`
/// when the objective per datapoint changed by less than the tolerance in the last one
/// (either way), `Decreased` when it fell by the tolerance or more. Both stop training, as
/// any change below the tolerance always has; they differ only in what the report says.
/// This is the stopping rule of the mixture's EM and of Baum-Welch alike.
pub(crate) fn convergence(
    objective: &[f64],
    iterations: usize,
    settings: &EmSettings,
) -> Option<Termination> {
    match objective {
        [.., before, last] if iterations >= settings.min_iter => {
            let change = last - before;
            if change.abs() < settings.tol {
                Some(Termination::Converged { change })
            } else if change < 0.0 {
                Some(Termination::Decreased { change })
            } else {
                None
            }
        }
        _ => None,
    }
}

/// Why EM stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Termination {
    /// The objective per datapoint changed by less than the tolerance in the last
    /// iteration. `change` is that change, and may be negative: a fall smaller than the
    /// tolerance, from rounding, or from an M-step that only approximately maximises (the
    /// sweeps over B).
    Converged {
        change: f64,
    },
    /// The objective per datapoint fell by the tolerance or more in the last iteration
    /// (`change` is negative): exact EM cannot do that, so the model has reached the limit
    /// of its arithmetic; training stopped with the model last measured.
    Decreased {
        change: f64,
    },
    MaxIterations,
    /// Baum-Welch only: re-estimating would leave this state (1-based) without data, so
    /// training kept the model before that step.
    LostSupport {
        component: usize,
    },
}

/// What training did.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingReport {
    /// Average log-likelihood per datapoint of the parameters after each M-step, starting
    /// with those of the initialisation.
    pub log_likelihood: Vec<f64>,
    /// The same with the regulariser's penalty (see [`mstep`]): what EM increases.
    pub objective: Vec<f64>,
    /// EM iterations (M-steps after the initial one).
    pub iterations: usize,
    pub termination: Termination,
    pub seconds: f64,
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
    let n = data.points() as f64;
    let evaluator = Evaluator::new(model, settings.parallel)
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
    settings.validate()?;
    let (k, n) = (settings.k, data.points());
    if n < k {
        return Err(TrainError::TooFewPoints { k, points: n });
    }
    let labels = initial_labels(data, settings)?;
    let gamma = DMatrix::from_fn(k, n, |i, t| if labels[t] == i { 1.0 } else { 0.0 });
    mstep::m_step(data, &gamma, settings, None, 0)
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
    let mut model = initial_model(data, settings)?;
    let mut log_likelihood = Vec::new();
    let mut objective = Vec::new();
    let mut termination = Termination::MaxIterations;
    let mut iterations = 0;
    loop {
        let measured = expectation(data, &model, settings, iterations)?;
        log_likelihood.push(measured.log_likelihood);
        objective.push(measured.objective);
        on_iteration(iterations, measured.objective);
        if let Some(converged) = convergence(&objective, iterations, settings) {
            termination = converged;
            break;
        }
        if iterations == settings.max_iter {
            break;
        }
        iterations += 1;
        model = mstep::m_step(
            data,
            &measured.responsibilities,
            settings,
            Some(&model),
            iterations,
        )?;
    }
    model.compose_covariances();
    let report = TrainingReport {
        log_likelihood,
        objective,
        iterations,
        termination,
        seconds: started.elapsed().as_secs_f64(),
    };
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

fn with_regulariser(error: TrainError, settings: &EmSettings) -> TrainError {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn after(objective: &[f64]) -> Option<Termination> {
        let settings = EmSettings::new(2);
        convergence(objective, settings.min_iter, &settings)
    }

    #[test]
    fn the_reason_to_stop_says_which_way_the_objective_went() {
        // A rise below the tolerance (1e-4), and a fall below it: both converged, with the
        // sign kept, as in the trace.
        assert_eq!(
            after(&[-2.0, -1.0, -1.0 + 5e-5]),
            Some(Termination::Converged {
                change: (-1.0 + 5e-5) - -1.0
            })
        );
        assert_eq!(
            after(&[-1.0, -1.0 - 1.89e-5]),
            Some(Termination::Converged {
                change: (-1.0 - 1.89e-5) - -1.0
            })
        );
        // A fall of the tolerance or more is not convergence; EM still stops.
        assert_eq!(
            after(&[-1.0, -1.5]),
            Some(Termination::Decreased { change: -0.5 })
        );
        assert_eq!(
            after(&[-1.0, -1.0 - 2e-4]),
            Some(Termination::Decreased {
                change: (-1.0 - 2e-4) - -1.0
            })
        );
        // A rise of the tolerance or more goes on; so does anything before min_iter.
        assert_eq!(after(&[-1.0, -0.5]), None);
        let settings = EmSettings::new(2);
        assert_eq!(
            convergence(&[-1.0, -1.5], settings.min_iter - 1, &settings),
            None
        );
        // The stopping rule is the old one: stop exactly when the change is below tol.
        for change in [-1.0, -1e-4, -5e-5, 0.0, 5e-5, 1e-4, 1.0] {
            let stops = after(&[0.0, change]).is_some();
            assert_eq!(stops, change < settings.tol, "{change}");
        }
    }
}
