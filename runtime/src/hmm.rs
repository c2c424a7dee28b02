//! The task-parameterized semi-tied hidden Markov model, trained by Baum-Welch
//! (Sec. III-A): the components of the TP semi-tied GMM are the states' emissions (the
//! product over frames of Eq. 12), each demonstration is one sequence, and the M-step of the
//! mixture is reused as it is, fed with the states' posteriors instead of mixture
//! responsibilities.
//!
//! Forward-backward runs in scaled form: at every step the emissions are divided by their
//! largest value (kept in the log domain) and the forward variable by its sum, so nothing
//! underflows however long a demonstration is. Nothing spans two demonstrations.

use std::time::Instant;

use nalgebra::{DMatrix, DMatrixView};

use crate::em::{self, Extrapolate, Measured, Step, Termination, TrainingReport};
use crate::error::TrainError;
use crate::gmm::extrapolate::{Cursor, normalised_exp};
use crate::gmm::{Evaluator, TpGmm, initial_model, m_step};
use crate::observations::Observations;
use crate::plan::{EmSettings, Topology};

/// A trained HMM: emissions, initial state probabilities and transitions.
#[derive(Clone, Debug, PartialEq)]
pub struct Hmm {
    pub emissions: TpGmm,
    pub initial: Vec<f64>,
    /// `a_ij`, row i to column j; rows sum to 1.
    pub transitions: DMatrix<f64>,
}

/// The HMM's coordinates for EM's extrapolation ([`crate::em::squarem`]): the emissions,
/// then the logs of the initial probabilities and transitions. A probability that is zero
/// (the structure of a left-right model) stays zero.
impl Extrapolate for Hmm {
    fn coordinates(&self) -> Option<Vec<f64>> {
        let mut out = self.emissions.coordinates()?;
        let logs = |p: &f64| p.max(f64::MIN_POSITIVE).ln();
        out.extend(self.initial.iter().map(logs));
        out.extend(self.transitions.iter().map(logs));
        Some(out)
    }

    fn at(&self, coordinates: &[f64]) -> Option<Hmm> {
        let mut cursor = Cursor(coordinates);
        let emissions = self.emissions.read(&mut cursor)?;
        let initial = with_zeros_of(&self.initial, cursor.take(self.initial.len())?)?;
        let k = self.transitions.nrows();
        let logs = cursor.take(k * k)?;
        let mut transitions = DMatrix::zeros(k, k);
        for i in 0..k {
            let shape: Vec<f64> = self.transitions.row(i).iter().copied().collect();
            let row: Vec<f64> = (0..k).map(|j| logs[j * k + i]).collect();
            let probabilities = with_zeros_of(&shape, &row)?;
            transitions.row_mut(i).copy_from_slice(&probabilities);
        }
        cursor.0.is_empty().then_some(Hmm {
            emissions,
            initial,
            transitions,
        })
    }
}

/// Probabilities from their logs where `shape` is positive, zero where it is zero.
fn with_zeros_of(shape: &[f64], logs: &[f64]) -> Option<Vec<f64>> {
    let positive: Vec<f64> = shape
        .iter()
        .zip(logs)
        .filter(|(p, _)| **p > 0.0)
        .map(|(_, log)| *log)
        .collect();
    let mut values = normalised_exp(&positive)?.into_iter();
    Some(
        shape
            .iter()
            .map(|&p| {
                if p > 0.0 {
                    values.next().unwrap_or(0.0)
                } else {
                    0.0
                }
            })
            .collect(),
    )
}

/// The initial state probabilities and transitions of a topology for K states and
/// demonstrations of mean length `mean_length`.
pub fn initial_structure(
    topology: Topology,
    k: usize,
    mean_length: f64,
) -> (Vec<f64>, DMatrix<f64>) {
    match topology {
        Topology::LeftRight => {
            let step = (k as f64 / mean_length.max(1.0)).min(1.0);
            let transitions = DMatrix::from_fn(k, k, |i, j| match (i, j) {
                _ if i == k - 1 && j == k - 1 => 1.0,
                _ if i == j => 1.0 - step,
                _ if j == i + 1 => step,
                _ => 0.0,
            });
            let initial = (0..k).map(|i| if i == 0 { 1.0 } else { 0.0 }).collect();
            (initial, transitions)
        }
        Topology::Ergodic => (
            vec![1.0 / k as f64; k],
            DMatrix::from_element(k, k, 1.0 / k as f64),
        ),
    }
}

/// The results of forward-backward over every demonstration.
struct Posteriors {
    /// `gamma_t(i)`, K x N.
    states: DMatrix<f64>,
    /// `sum_t xi_t(i, j)` over all demonstrations.
    transitions: DMatrix<f64>,
    /// `sum_n gamma_1(i)` over the demonstrations.
    starts: Vec<f64>,
    log_likelihood: f64,
}

impl Posteriors {
    fn zeros(k: usize, n: usize) -> Posteriors {
        Posteriors {
            states: DMatrix::zeros(k, n),
            transitions: DMatrix::zeros(k, k),
            starts: vec![0.0; k],
            log_likelihood: 0.0,
        }
    }

    /// Adds the first step of the demonstration starting at `offset` to the start counts.
    fn count_starts(&mut self, offset: usize) {
        for (start, value) in self
            .starts
            .iter_mut()
            .zip(self.states.column(offset).iter())
        {
            *start += value;
        }
    }
}

/// One demonstration's scaled forward pass: emissions scaled per step,
/// `e_t(i) = exp(ln e_t(i) - max_i ln e_t(i))`, the normalised forward variables, their
/// scales and the demonstration's log-likelihood.
struct Forward {
    emissions: DMatrix<f64>,
    alpha: DMatrix<f64>,
    scales: Vec<f64>,
    log_likelihood: f64,
}

fn forward(log_emissions: DMatrixView<'_, f64>, initial: &[f64], links: &Links) -> Option<Forward> {
    let (k, length) = log_emissions.shape();
    let mut emissions = DMatrix::zeros(k, length);
    let mut shifts = vec![0.0; length];
    for (t, scaled) in emissions.as_mut_slice().chunks_exact_mut(k).enumerate() {
        let column = log_emissions.column(t);
        let max = column.max();
        if !max.is_finite() {
            return None;
        }
        shifts[t] = max;
        for (value, log) in scaled.iter_mut().zip(column.iter()) {
            *value = exp_or_zero(log - max);
        }
    }
    let mut alpha = DMatrix::zeros(k, length);
    let mut scales = vec![0.0; length];
    let mut log_likelihood = 0.0;
    for t in 0..length {
        let (before, now) = alpha.as_mut_slice().split_at_mut(t * k);
        let now = &mut now[..k];
        let previous = before.get(before.len().saturating_sub(k)..).unwrap_or(&[]);
        let emitted = &emissions.as_slice()[t * k..(t + 1) * k];
        for j in 0..k {
            let incoming = if t == 0 {
                initial[j]
            } else {
                links.into[j].iter().map(|&(i, a)| previous[i] * a).sum()
            };
            now[j] = incoming * emitted[j];
        }
        let scale: f64 = now.iter().sum();
        if !(scale > 0.0 && scale.is_finite()) {
            return None;
        }
        scales[t] = scale;
        now.iter_mut().for_each(|value| *value /= scale);
        log_likelihood += scale.ln() + shifts[t];
    }
    Some(Forward {
        emissions,
        alpha,
        scales,
        log_likelihood,
    })
}

/// `e^x`, with 0 for an `x` so negative that the result is 0 anyway: the exponential's
/// underflow path is slow, and a far less likely state's emission takes it at every step.
fn exp_or_zero(x: f64) -> f64 {
    // Below -745.14, e^x is less than half the smallest subnormal and rounds to 0.
    if x < -745.2 { 0.0 } else { x.exp() }
}

/// The transitions that can happen, `a_ij != 0`, into each state and out of each: a
/// left-right chain allows two of K per state, and the passes skip the others. Skipping
/// a zero term leaves every sum as it was, bit for bit.
struct Links {
    /// `into[j]`: `(i, a_ij)` in increasing `i`.
    into: Vec<Vec<(usize, f64)>>,
    /// `out_of[i]`: `(j, a_ij)` in increasing `j`.
    out_of: Vec<Vec<(usize, f64)>>,
}

impl Links {
    fn of(transitions: &DMatrix<f64>) -> Links {
        let k = transitions.nrows();
        let nonzero =
            |i: usize, j: usize| (transitions[(i, j)] != 0.0).then(|| transitions[(i, j)]);
        Links {
            into: (0..k)
                .map(|j| {
                    (0..k)
                        .filter_map(|i| nonzero(i, j).map(|a| (i, a)))
                        .collect()
                })
                .collect(),
            out_of: (0..k)
                .map(|i| {
                    (0..k)
                        .filter_map(|j| nonzero(i, j).map(|a| (j, a)))
                        .collect()
                })
                .collect(),
        }
    }
}

/// The log emissions (K x N) of every demonstration, their lengths, and the chain's
/// initial and transition probabilities: what the forward-backward passes and Viterbi read.
#[derive(Clone, Copy)]
pub struct Chain<'a> {
    pub log_emissions: &'a DMatrix<f64>,
    pub lengths: &'a [usize],
    pub initial: &'a [f64],
    pub transitions: &'a DMatrix<f64>,
}

impl<'a> Chain<'a> {
    fn of(model: &'a Hmm, data: &'a Observations, log_emissions: &'a DMatrix<f64>) -> Chain<'a> {
        Chain {
            log_emissions,
            lengths: data.lengths(),
            initial: &model.initial,
            transitions: &model.transitions,
        }
    }
}

/// The log-likelihood of every demonstration together, from the scaled forward pass alone.
fn forward_log_likelihood(chain: &Chain<'_>) -> Option<f64> {
    let links = Links::of(chain.transitions);
    let mut total = 0.0;
    let mut offset = 0;
    for &length in chain.lengths {
        let part = chain.log_emissions.columns(offset, length);
        total += forward(part, chain.initial, &links)?.log_likelihood;
        offset += length;
    }
    Some(total)
}

/// The log-likelihood `ln p(xi_1..T)` of every demonstration of `data` together under
/// `model`: the forward pass of Eq. 11's HMM (scaled, with the log-domain pass behind it
/// where the scaled one underflows); `-inf` when no state sequence the transitions allow
/// explains the data.
pub fn log_likelihood(model: &Hmm, data: &Observations) -> Result<f64, TrainError> {
    let evaluator = Evaluator::new(&model.emissions, false)?;
    let log_emissions = evaluator.log_densities(data);
    let chain = Chain::of(model, data, &log_emissions);
    Ok(forward_log_likelihood(&chain)
        .or_else(|| forward_backward_log(&chain).map(|posteriors| posteriors.log_likelihood))
        .unwrap_or(f64::NEG_INFINITY))
}

/// Scaled forward-backward on the log emissions (K x N) of every demonstration.
fn forward_backward(chain: &Chain<'_>) -> Option<Posteriors> {
    let (k, n) = chain.log_emissions.shape();
    let links = Links::of(chain.transitions);
    let mut out = Posteriors::zeros(k, n);
    let mut offset = 0;
    for &length in chain.lengths {
        let Forward {
            emissions,
            alpha,
            scales,
            log_likelihood: part,
        } = forward(
            chain.log_emissions.columns(offset, length),
            chain.initial,
            &links,
        )?;
        out.log_likelihood += part;
        let beta = backward(&emissions, &scales, &links);
        let (alpha, beta, emissions) = (alpha.as_slice(), beta.as_slice(), emissions.as_slice());
        let states = &mut out.states.as_mut_slice()[offset * k..(offset + length) * k];
        for (t, column) in states.chunks_exact_mut(k).enumerate() {
            for (i, value) in column.iter_mut().enumerate() {
                *value = alpha[t * k + i] * beta[t * k + i];
            }
            let total: f64 = column.iter().sum();
            column.iter_mut().for_each(|value| *value /= total);
        }
        for t in 0..length.saturating_sub(1) {
            let next = (t + 1) * k;
            for (i, row) in links.out_of.iter().enumerate() {
                for &(j, a) in row {
                    out.transitions[(i, j)] +=
                        alpha[t * k + i] * a * emissions[next + j] * beta[next + j] / scales[t + 1];
                }
            }
        }
        out.count_starts(offset);
        offset += length;
    }
    Some(out)
}

/// The scaled backward variables of one demonstration (K x T), from its scaled emissions
/// and the forward pass's scales.
fn backward(emissions: &DMatrix<f64>, scales: &[f64], links: &Links) -> DMatrix<f64> {
    let (k, length) = emissions.shape();
    let emissions = emissions.as_slice();
    let mut beta = DMatrix::from_element(k, length, 1.0);
    let values = beta.as_mut_slice();
    for t in (0..length.saturating_sub(1)).rev() {
        let next = (t + 1) * k;
        for i in 0..k {
            let value: f64 = links.out_of[i]
                .iter()
                .map(|&(j, a)| a * emissions[next + j] * values[next + j])
                .sum();
            values[t * k + i] = value / scales[t + 1];
        }
    }
    beta
}

/// Forward-backward in the log domain. It is slower than the scaled recursion but cannot
/// underflow: it is the fallback when the states the topology allows at a step are all
/// far less likely than one it forbids (a left-right HMM over a mixture visited out of
/// order), and the independent form the scaled recursion is tested against.
fn forward_backward_log(chain: &Chain<'_>) -> Option<Posteriors> {
    let (k, n) = chain.log_emissions.shape();
    let log_a = chain.transitions.map(f64::ln);
    let mut out = Posteriors::zeros(k, n);
    let mut offset = 0;
    for &length in chain.lengths {
        let e = |i: usize, t: usize| chain.log_emissions[(i, offset + t)];
        let mut alpha = DMatrix::from_element(k, length, f64::NEG_INFINITY);
        for t in 0..length {
            for j in 0..k {
                let incoming = if t == 0 {
                    chain.initial[j].ln()
                } else {
                    log_sum_exp((0..k).map(|i| alpha[(i, t - 1)] + log_a[(i, j)]))
                };
                alpha[(j, t)] = incoming + e(j, t);
            }
        }
        let mut beta = DMatrix::zeros(k, length);
        for t in (0..length.saturating_sub(1)).rev() {
            for i in 0..k {
                beta[(i, t)] =
                    log_sum_exp((0..k).map(|j| log_a[(i, j)] + e(j, t + 1) + beta[(j, t + 1)]));
            }
        }
        let total = log_sum_exp(alpha.column(length - 1).iter().copied());
        if !total.is_finite() {
            return None;
        }
        out.log_likelihood += total;
        for t in 0..length {
            for i in 0..k {
                out.states[(i, offset + t)] = (alpha[(i, t)] + beta[(i, t)] - total).exp();
            }
            if t + 1 < length {
                for i in 0..k {
                    for j in 0..k {
                        out.transitions[(i, j)] +=
                            (alpha[(i, t)] + log_a[(i, j)] + e(j, t + 1) + beta[(j, t + 1)]
                                - total)
                                .exp();
                    }
                }
            }
        }
        out.count_starts(offset);
        offset += length;
    }
    Some(out)
}

/// `ln sum exp(values)`, `-inf` for no mass.
fn log_sum_exp(values: impl Iterator<Item = f64> + Clone) -> f64 {
    let max = values.clone().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        return max;
    }
    max + values.map(|value| (value - max).exp()).sum::<f64>().ln()
}

/// Posteriors below `e^-MARGIN` of a step's largest are set to zero, as in the mixture, so
/// that the shared M-step can skip them.
fn sparsify(states: &mut DMatrix<f64>) {
    let cutoff = (-crate::gmm::estep::MARGIN).exp();
    for mut column in states.column_iter_mut() {
        let max = column.max();
        for value in column.iter_mut() {
            if *value < max * cutoff {
                *value = 0.0;
            }
        }
    }
}

/// The HMM before Baum-Welch: emissions from the mixture initialisation of `settings`
/// (k-means or k-bins), initial probabilities and transitions from the topology.
pub fn initial_hmm(
    data: &Observations,
    settings: &EmSettings,
    topology: Topology,
) -> Result<Hmm, TrainError> {
    hmm_from(data, initial_model(data, settings)?, topology)
}

/// Wraps already-initialised emissions (for example a trained mixture) into an HMM whose
/// initial and transition structure follow `topology`, with expected state durations taken
/// from the mean demonstration length. A left-right HMM first renumbers the components in
/// the order the demonstrations visit them.
pub fn hmm_from(
    data: &Observations,
    emissions: TpGmm,
    topology: Topology,
) -> Result<Hmm, TrainError> {
    let emissions = match topology {
        Topology::LeftRight => emissions.in_time_order(data)?,
        Topology::Ergodic => emissions,
    };
    let k = emissions.components();
    let mean_length = data.points() as f64 / data.lengths().len() as f64;
    let (initial, transitions) = initial_structure(topology, k, mean_length);
    Ok(Hmm {
        emissions,
        initial,
        transitions,
    })
}

/// The E-step of Baum-Welch: posteriors of `model`, with its log-likelihood and objective
/// per datapoint.
fn expectation(
    data: &Observations,
    model: &Hmm,
    settings: &EmSettings,
    iteration: usize,
) -> Result<(Posteriors, f64, f64), TrainError> {
    let n = data.points() as f64;
    let evaluator = Evaluator::new(&model.emissions, settings.parallel)
        .map_err(|error| crate::gmm::with_regulariser(error, settings))?;
    let mut log_emissions = evaluator.log_densities(data);
    let unpenalised = settings.cov_reg > 0.0;
    let log_likelihood = if unpenalised {
        forward_log_likelihood(&Chain::of(model, data, &log_emissions))
            .or_else(|| {
                forward_backward_log(&Chain::of(model, data, &log_emissions))
                    .map(|posteriors| posteriors.log_likelihood)
            })
            .ok_or(TrainError::NonFiniteLikelihood { iteration })?
    } else {
        f64::NAN
    };
    // As in the mixture, the regulariser's penalty enters every emission.
    for (i, penalty) in evaluator.penalties(settings.cov_reg).iter().enumerate() {
        log_emissions.row_mut(i).add_scalar_mut(*penalty);
    }
    let chained = Chain::of(model, data, &log_emissions);
    let posteriors = forward_backward(&chained)
        .or_else(|| forward_backward_log(&chained))
        .ok_or(TrainError::NonFiniteLikelihood { iteration })?;
    let objective = posteriors.log_likelihood / n;
    let log_likelihood = if unpenalised {
        log_likelihood / n
    } else {
        objective
    };
    Ok((posteriors, log_likelihood, objective))
}

/// The M-step of Baum-Welch: initial probabilities, transitions, and the emissions through
/// the mixture's M-step.
fn maximisation(
    data: &Observations,
    model: &Hmm,
    posteriors: Posteriors,
    settings: &EmSettings,
    iteration: usize,
) -> Result<Hmm, TrainError> {
    let Posteriors {
        mut states,
        transitions: counts,
        starts,
        ..
    } = posteriors;
    let sequences = data.lengths().len() as f64;
    let initial = starts.iter().map(|s| s / sequences).collect();
    let transitions = normalise_rows(&counts, &model.transitions);
    sparsify(&mut states);
    let emissions = m_step(data, &states, settings, Some(&model.emissions), iteration)?;
    Ok(Hmm {
        emissions,
        initial,
        transitions,
    })
}

/// One Baum-Welch iteration from `model`; returns the new model and the old one's objective.
pub fn iteration(
    data: &Observations,
    model: &Hmm,
    settings: &EmSettings,
    iteration: usize,
) -> Result<(Hmm, f64), TrainError> {
    let (posteriors, _, objective) = expectation(data, model, settings, iteration)?;
    Ok((
        maximisation(data, model, posteriors, settings, iteration + 1)?,
        objective,
    ))
}

/// Trains an HMM with Baum-Welch from [`initial_hmm`]. Stops like the mixture: when the
/// objective per datapoint rises by less than `tol` after `min_iter` iterations, or after
/// `max_iter`.
pub fn train(
    data: &Observations,
    settings: &EmSettings,
    topology: Topology,
) -> Result<(Hmm, TrainingReport), TrainError> {
    train_from(data, settings, initial_hmm(data, settings, topology)?)
}

/// Baum-Welch from a given starting model, for example an HMM wrapped around a trained
/// mixture; see [`train`].
pub fn train_from(
    data: &Observations,
    settings: &EmSettings,
    start: Hmm,
) -> Result<(Hmm, TrainingReport), TrainError> {
    train_from_reporting(data, settings, start, &mut |_, _| {})
}

/// [`train_from`], telling `on_iteration` the iteration and the objective per datapoint
/// after each E-step, for a progress bar.
pub fn train_from_reporting(
    data: &Observations,
    settings: &EmSettings,
    start: Hmm,
    on_iteration: &mut dyn FnMut(usize, f64),
) -> Result<(Hmm, TrainingReport), TrainError> {
    let (mut model, report) = em::run(
        settings,
        start,
        Instant::now(),
        |model, iteration| {
            let (posterior, log_likelihood, objective) =
                expectation(data, model, settings, iteration)?;
            Ok(Measured {
                posterior,
                log_likelihood,
                objective,
            })
        },
        // A state the data stop visiting has nothing to re-estimate from: Baum-Welch stops
        // with the last model in which every state was used, and says so.
        |model, posterior, iteration| match maximisation(
            data, model, posterior, settings, iteration,
        ) {
            Ok(next) => Ok(Step::Next(next)),
            Err(TrainError::EmptyComponent { component, .. }) => {
                Ok(Step::Stop(Termination::LostSupport { component }))
            }
            Err(error) => Err(error),
        },
        on_iteration,
    )?;
    model.emissions.compose_covariances();
    Ok((model, report))
}

/// Expected transition counts made into probabilities; a state never left keeps its row.
fn normalise_rows(counts: &DMatrix<f64>, previous: &DMatrix<f64>) -> DMatrix<f64> {
    let mut out = counts.clone();
    for (i, mut row) in out.row_iter_mut().enumerate() {
        let total = row.sum();
        if total > 0.0 {
            row /= total;
        } else {
            row.copy_from(&previous.row(i));
        }
    }
    out
}

/// The most likely state of every datapoint of `data` under `model`: [`viterbi`] on the
/// model's emissions.
pub fn labels(model: &Hmm, data: &Observations) -> Result<Vec<usize>, TrainError> {
    let log_emissions = Evaluator::new(&model.emissions, false)?.log_densities(data);
    Ok(viterbi(&Chain::of(model, data, &log_emissions)))
}

/// The most likely state sequence of each demonstration (Viterbi, in the log domain), one
/// label per datapoint.
pub fn viterbi(chain: &Chain<'_>) -> Vec<usize> {
    let k = chain.log_emissions.nrows();
    let log_transitions = chain.transitions.map(f64::ln);
    let mut labels = Vec::with_capacity(chain.log_emissions.ncols());
    let mut offset = 0;
    for &length in chain.lengths {
        let mut delta: Vec<f64> = (0..k)
            .map(|i| chain.initial[i].ln() + chain.log_emissions[(i, offset)])
            .collect();
        let mut back = vec![vec![0usize; k]; length];
        for (t, back_t) in back.iter_mut().enumerate().skip(1) {
            let next: Vec<(f64, usize)> = (0..k)
                .map(|j| {
                    let (best, from) = (0..k)
                        .map(|i| (delta[i] + log_transitions[(i, j)], i))
                        .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a });
                    (best + chain.log_emissions[(j, offset + t)], from)
                })
                .collect();
            for (j, (value, from)) in next.into_iter().enumerate() {
                delta[j] = value;
                back_t[j] = from;
            }
        }
        let mut state = (0..k).fold(0, |best, i| if delta[i] > delta[best] { i } else { best });
        let mut path = vec![0; length];
        for t in (0..length).rev() {
            path[t] = state;
            state = back[t][state];
        }
        labels.extend(path);
        offset += length;
    }
    labels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn left_right_structure() {
        let (initial, transitions) = initial_structure(Topology::LeftRight, 3, 30.0);
        assert_eq!(initial, [1.0, 0.0, 0.0]);
        assert_eq!(
            transitions.row(0).iter().copied().collect::<Vec<_>>(),
            [0.9, 0.1, 0.0]
        );
        assert_eq!(
            transitions.row(2).iter().copied().collect::<Vec<_>>(),
            [0.0, 0.0, 1.0]
        );
        let (initial, transitions) = initial_structure(Topology::Ergodic, 4, 30.0);
        assert_eq!(initial, [0.25; 4]);
        assert!(transitions.iter().all(|v| *v == 0.25));
    }

    /// Forward-backward against the sum over every state path, on a tiny model.
    #[test]
    fn log_domain_forward_backward_equals_the_scaled_one() {
        let k = 4;
        let lengths = [6, 9];
        let log_emissions =
            DMatrix::from_fn(k, 15, |i, t| -(((i * 5 + t * 7) % 11) as f64) * 0.9 - 3.0);
        let (initial, transitions) = initial_structure(Topology::LeftRight, k, 4.0);
        let scaled = forward_backward(&Chain {
            log_emissions: &log_emissions,
            lengths: &lengths,
            initial: &initial,
            transitions: &transitions,
        })
        .unwrap();
        let logged = forward_backward_log(&Chain {
            log_emissions: &log_emissions,
            lengths: &lengths,
            initial: &initial,
            transitions: &transitions,
        })
        .unwrap();
        assert!((scaled.log_likelihood - logged.log_likelihood).abs() < 1e-10);
        let forward_only = forward_log_likelihood(&Chain {
            log_emissions: &log_emissions,
            lengths: &lengths,
            initial: &initial,
            transitions: &transitions,
        })
        .unwrap();
        assert_eq!(forward_only, scaled.log_likelihood);
        assert!((&scaled.states - &logged.states).amax() < 1e-12);
        assert!((&scaled.transitions - &logged.transitions).amax() < 1e-10);
    }

    #[test]
    fn log_domain_forward_backward_survives_what_underflows_the_scaled_one() {
        // A left-right model over states the data visit last-first: at every step the
        // allowed states are e^-2000 below a forbidden one.
        let k = 3;
        let log_emissions =
            DMatrix::from_fn(k, 6, |i, t| if i == 2 - t / 2 { 0.0 } else { -2000.0 });
        let (initial, transitions) = initial_structure(Topology::LeftRight, k, 2.0);
        assert!(
            forward_backward(&Chain {
                log_emissions: &log_emissions,
                lengths: &[6],
                initial: &initial,
                transitions: &transitions
            })
            .is_none()
        );
        let logged = forward_backward_log(&Chain {
            log_emissions: &log_emissions,
            lengths: &[6],
            initial: &initial,
            transitions: &transitions,
        })
        .unwrap();
        assert!(logged.log_likelihood.is_finite());
        for column in logged.states.column_iter() {
            assert!((column.sum() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn forward_backward_equals_brute_force_over_paths() {
        let k = 3;
        let length = 5;
        let log_emissions =
            DMatrix::from_fn(k, length, |i, t| -(((i * 7 + t * 3) % 5) as f64) * 0.7);
        let initial = [0.5, 0.3, 0.2];
        let transitions =
            DMatrix::from_row_slice(3, 3, &[0.6, 0.3, 0.1, 0.2, 0.5, 0.3, 0.1, 0.2, 0.7]);
        let posteriors = forward_backward(&Chain {
            log_emissions: &log_emissions,
            lengths: &[length],
            initial: &initial,
            transitions: &transitions,
        })
        .unwrap();
        let mut total = 0.0;
        let mut occupancy = DMatrix::zeros(k, length);
        for path in 0..k.pow(length as u32) {
            let states: Vec<usize> = (0..length).map(|t| path / k.pow(t as u32) % k).collect();
            let mut p = initial[states[0]] * log_emissions[(states[0], 0)].exp();
            for t in 1..length {
                p *= transitions[(states[t - 1], states[t])] * log_emissions[(states[t], t)].exp();
            }
            total += p;
            for (t, &state) in states.iter().enumerate() {
                occupancy[(state, t)] += p;
            }
        }
        assert!((posteriors.log_likelihood - total.ln()).abs() < 1e-12);
        assert!((posteriors.states - occupancy / total).amax() < 1e-12);
    }

    #[test]
    fn viterbi_finds_the_best_path() {
        // Emissions favour state 0 then state 1; a left-right chain allows 0 -> 1 only.
        let log_emissions =
            DMatrix::from_row_slice(2, 4, &[0.0, 0.0, -5.0, -5.0, -5.0, -5.0, 0.0, 0.0]);
        let transitions = DMatrix::from_row_slice(2, 2, &[0.5, 0.5, 0.0, 1.0]);
        assert_eq!(
            viterbi(&Chain {
                log_emissions: &log_emissions,
                lengths: &[4],
                initial: &[1.0, 0.0],
                transitions: &transitions
            }),
            [0, 0, 1, 1]
        );
        // Two demonstrations are decoded separately.
        let twice = DMatrix::from_fn(2, 8, |i, t| log_emissions[(i, t % 4)]);
        assert_eq!(
            viterbi(&Chain {
                log_emissions: &twice,
                lengths: &[4, 4],
                initial: &[1.0, 0.0],
                transitions: &transitions
            }),
            [0, 0, 1, 1, 0, 0, 1, 1]
        );
    }
}
