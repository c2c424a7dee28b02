//! The explicit-duration hidden semi-Markov model (Sec. III-A): the trained HMM's emissions
//! and transitions, with each state's self-transition replaced by a Gaussian model of how
//! long the state lasts, and the forward variable that plans a reproduction (Eqs. 15-16).
//!
//! # The forward variable, as occupancy
//!
//! Read literally, Eq. 15 sums over the durations of segments that *end* at t: its
//! `alpha_t,i` is the probability that a segment of state i finishes at t, and its argmax
//! switches to the next state about half a duration early. What a reproduction needs is the
//! probability of *being* in state i at t. The recursion here carries, for every state, the
//! mass of each remaining duration d (the steps left in the current segment, now included,
//! 1..d_max), as PbDlib's time-shifted forward variable does:
//!
//! ```text
//! r_1(i, d)   = pi_i p_i(d) e_1(i)
//! r_t+1(i, d) = (r_t(i, d + 1) + s_t+1(i) p_i(d)) e_t+1(i),   s_t+1(j) = sum_i r_t(i, 1) a_ij
//! ```
//!
//! where `p_i` is the duration distribution over 1..d_max, `r_t(i, 1)` is the mass of state
//! i's segments that end at t (the literal `alpha_t,i` of Eq. 15), `s_t+1(j)` the mass of
//! segments of j that start at t + 1, and `e_t(i)` the emission (1 when planning ahead).
//! A segment of duration d weighs `p_i(d)` exactly, as in Eq. 15, and the occupancy is
//! `h_t(i) = sum_d r_t(i, d)`, which is what Eq. 16's argmax runs over here. The remaining
//! durations of a state live in a ring buffer, so moving every segment one step on costs
//! nothing; a step costs O(K^2) for the transitions plus O(d_max) for each state a segment
//! starts in, and an observed step O(K d_max) to weigh and rescale. Without observations no
//! mass is lost and nothing needs rescaling.
//!
//! To tell how long the current state has lasted when the robot takes over, the forward
//! variable can also carry the mass-weighted elapsed time of every entry.
//!
//! A state with no outgoing transition (the last of a left-right model) starts a new segment
//! of itself when one ends: it lasts until the horizon.

use nalgebra::{DMatrix, DMatrixView, DVector};

use crate::caps::{MAX_D_MAX, MAX_PLANNING_VALUES, MAX_PLANNING_WORK};
use crate::error::TrainError;
use crate::frames::align_point;
use crate::gaussian::{Gaussian, LN_2PI};
use crate::hmm::Hmm;
use crate::layout::Layout;
use crate::observations::Observations;

/// A state's duration model `N(d | mean, std^2)`, in steps.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Duration {
    pub mean: f64,
    pub std: f64,
}

/// An explicit-duration HSMM: the HMM's emissions and initial probabilities, transitions
/// without self-transitions (rows renormalised), and durations.
#[derive(Clone, Debug, PartialEq)]
pub struct Hsmm {
    pub hmm: Hmm,
    /// `a_ij` for i != j, rows summing to 1; a row of zeros for a state never left.
    pub transitions: DMatrix<f64>,
    pub durations: Vec<Duration>,
    pub d_max: usize,
}

/// The run lengths of each label in `labels` (one label sequence per demonstration, cut by
/// `lengths`): a run ends where the label changes or the demonstration ends, so no run spans
/// two demonstrations.
pub fn run_lengths(labels: &[usize], lengths: &[usize], k: usize) -> Vec<Vec<usize>> {
    let mut runs = vec![Vec::new(); k];
    let mut offset = 0;
    for &length in lengths {
        let sequence = &labels[offset..offset + length];
        let mut start = 0;
        for t in 1..=length {
            if t == length || sequence[t] != sequence[start] {
                runs[sequence[start]].push(t - start);
                start = t;
            }
        }
        offset += length;
    }
    runs
}

/// A Gaussian fitted to each state's run lengths: their mean and sample standard deviation
/// plus `floor`. A state that never occurs gets the expected duration of its HMM
/// self-transition, `1 / (1 - a_ii)`, and the floor as deviation.
pub fn fit_durations(runs: &[Vec<usize>], self_transitions: &[f64], floor: f64) -> Vec<Duration> {
    runs.iter()
        .zip(self_transitions)
        .map(|(runs, &a_ii)| {
            if runs.is_empty() {
                let mean = if a_ii < 1.0 { 1.0 / (1.0 - a_ii) } else { 1.0 };
                return Duration { mean, std: floor };
            }
            let n = runs.len() as f64;
            let mean = runs.iter().sum::<usize>() as f64 / n;
            let variance = if runs.len() > 1 {
                runs.iter().map(|&r| (r as f64 - mean).powi(2)).sum::<f64>() / (n - 1.0)
            } else {
                0.0
            };
            Duration {
                mean,
                std: variance.sqrt() + floor,
            }
        })
        .collect()
}

/// The largest `d_max` a model trained on demonstrations whose longest has `longest_demo`
/// steps may have: no state can last longer than a whole demonstration, and none longer than
/// [`MAX_D_MAX`]; at least 1. This one bound holds for a `d_max` a task file writes (the
/// compiler's E0209) and for the default that training takes from the durations
/// ([`default_d_max`]), so that every model training writes is one that `run` reads.
pub fn d_max_limit(longest_demo: usize) -> usize {
    longest_demo.clamp(1, MAX_D_MAX)
}

/// The default longest duration: twice the longest mean duration, and at least every
/// state's mean plus three deviations, so that the duration models are not cut short; then
/// at most `limit` ([`d_max_limit`] of the longest training demonstration), since a large
/// `duration_floor` would otherwise ask for durations no demonstration shows, and at least 1.
pub fn default_d_max(durations: &[Duration], limit: usize) -> usize {
    let longest = durations.iter().map(|d| 2.0 * d.mean).fold(1.0, f64::max);
    let tails = durations
        .iter()
        .map(|d| d.mean + 3.0 * d.std)
        .fold(1.0, f64::max);
    // `as` saturates, so a huge (or infinite) tail lands on the limit too.
    (longest.max(tails).ceil() as usize).clamp(1, limit.max(1))
}

/// The HMM's transitions without self-transitions, rows renormalised.
pub fn without_self_transitions(transitions: &DMatrix<f64>) -> DMatrix<f64> {
    let mut out = transitions.clone();
    for (i, mut row) in out.row_iter_mut().enumerate() {
        row[i] = 0.0;
        let total = row.sum();
        if total > 0.0 {
            row /= total;
        }
    }
    out
}

impl Hsmm {
    /// The HSMM of a trained HMM: durations from the Viterbi paths of the training
    /// demonstrations, `d_max` as given or [`default_d_max`]. Either way `d_max` is at most
    /// [`d_max_limit`] of the longest training demonstration: the default is clamped to it,
    /// and a given value above it (or 0) is refused with [`TrainError::DMax`].
    ///
    /// [`TrainError::DMax`]: crate::error::TrainError::DMax
    pub fn from_hmm(
        hmm: Hmm,
        data: &Observations,
        duration_floor: f64,
        d_max: Option<usize>,
    ) -> Result<Hsmm, crate::error::TrainError> {
        let labels = crate::hmm::labels(&hmm, data)?;
        let k = hmm.initial.len();
        let runs = run_lengths(&labels, data.lengths(), k);
        let self_transitions: Vec<f64> = (0..k).map(|i| hmm.transitions[(i, i)]).collect();
        let durations = fit_durations(&runs, &self_transitions, duration_floor);
        let longest = data.lengths().iter().copied().max().unwrap_or(0);
        let limit = d_max_limit(longest);
        let d_max = match d_max {
            None => default_d_max(&durations, limit),
            Some(d_max) if (1..=limit).contains(&d_max) => d_max,
            Some(d_max) => {
                return Err(crate::error::TrainError::DMax {
                    d_max,
                    longest,
                    limit,
                });
            }
        };
        let transitions = without_self_transitions(&hmm.transitions);
        Ok(Hsmm {
            hmm,
            transitions,
            durations,
            d_max,
        })
    }

    pub fn states(&self) -> usize {
        self.durations.len()
    }

    /// The duration distribution of each state over 1..d_max: the Gaussian evaluated at
    /// each whole duration and normalised. All of it goes to d_max when the Gaussian lies
    /// entirely beyond.
    pub fn duration_probabilities(&self) -> Vec<Vec<f64>> {
        self.durations
            .iter()
            .map(|duration| {
                let std = duration.std.max(1e-6);
                let logs: Vec<f64> = (1..=self.d_max)
                    .map(|d| {
                        -0.5 * ((d as f64 - duration.mean) / std).powi(2) - std.ln() - 0.5 * LN_2PI
                    })
                    .collect();
                let max = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let values: Vec<f64> = logs.iter().map(|l| (l - max).exp()).collect();
                let total: f64 = values.iter().sum();
                values.iter().map(|v| v / total).collect()
            })
            .collect()
    }
}

/// A plan too large to compute, with its numbers.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PlanningError {
    #[error(
        "planning {horizon} steps with K = {states} states and d_max = {d_max} steps takes K x d_max x horizon = {work} units of work, more than taskc's {MAX_PLANNING_WORK} (about a second): shorten the horizon, or train again with a smaller `d_max` or fewer components"
    )]
    Work {
        states: usize,
        d_max: usize,
        horizon: usize,
        work: u64,
    },
    #[error(
        "planning {horizon} steps with K = {states} states and d_max = {d_max} steps holds 3 K d_max + K horizon = {values} values, more than taskc's {MAX_PLANNING_VALUES} (128 MiB): train again with a smaller `d_max` or fewer components, or shorten the horizon"
    )]
    Memory {
        states: usize,
        d_max: usize,
        horizon: usize,
        values: u64,
    },
}

/// Whether planning `horizon` steps with an HSMM of `states` states and `d_max` stays
/// within [`MAX_PLANNING_WORK`] and [`MAX_PLANNING_VALUES`]; `run` and `eval` ask before
/// they plan, since a model file may hold up to 1000 states and d_max = 100,000.
pub fn check_planning_work(
    states: usize,
    d_max: usize,
    horizon: usize,
) -> Result<(), PlanningError> {
    let (k, d, t) = (states as u64, d_max as u64, horizon as u64);
    let work = k.saturating_mul(d).saturating_mul(t);
    if work > MAX_PLANNING_WORK {
        return Err(PlanningError::Work {
            states,
            d_max,
            horizon,
            work,
        });
    }
    let values = k
        .saturating_mul(d)
        .saturating_mul(3)
        .saturating_add(k.saturating_mul(t));
    if values > MAX_PLANNING_VALUES {
        return Err(PlanningError::Memory {
            states,
            d_max,
            horizon,
            values,
        });
    }
    Ok(())
}

impl Hsmm {
    /// [`check_planning_work`] for this HSMM.
    pub fn check_planning(&self, horizon: usize) -> Result<(), PlanningError> {
        check_planning_work(self.states(), self.d_max, horizon)
    }
}

/// The forward variable of an HSMM, advanced one step at a time: the planning state of a
/// control loop, which may take an observation at any step.
#[derive(Clone, Debug)]
pub struct Forward {
    k: usize,
    d_max: usize,
    /// `p_i(d)` at `i * d_max + d - 1`.
    durations: Vec<f64>,
    transitions: DMatrix<f64>,
    initial: Vec<f64>,
    /// `r_t(i, d)` in a ring per state: entry `i * d_max + (head[i] + d - 1) % d_max`.
    mass: Vec<f64>,
    head: Vec<usize>,
    /// Mass-weighted elapsed steps of every entry, laid out like `mass`, when tracked.
    elapsed: Option<Vec<f64>>,
    /// `h_t(i)`, normalised.
    occupancy: Vec<f64>,
    /// Scratch: the mass of each state's segments that end, and that start.
    ended: Vec<f64>,
    started: Vec<f64>,
    steps: usize,
    /// `ln` of the product of the scale factors: the log-likelihood of what was observed.
    log_scale: f64,
}

impl Forward {
    /// A forward variable before its first step.
    pub fn new(hsmm: &Hsmm) -> Forward {
        let (k, d_max) = (hsmm.states(), hsmm.d_max);
        let mut transitions = hsmm.transitions.clone();
        for i in 0..k {
            if transitions.row(i).sum() == 0.0 {
                transitions[(i, i)] = 1.0;
            }
        }
        Forward {
            k,
            d_max,
            durations: hsmm.duration_probabilities().concat(),
            transitions,
            initial: hsmm.hmm.initial.clone(),
            mass: vec![0.0; k * d_max],
            head: vec![0; k],
            elapsed: None,
            occupancy: vec![0.0; k],
            ended: vec![0.0; k],
            started: vec![0.0; k],
            steps: 0,
            log_scale: 0.0,
        }
    }

    /// A forward variable that also tells how long the current state has lasted.
    pub fn with_elapsed(hsmm: &Hsmm) -> Forward {
        let mut forward = Forward::new(hsmm);
        forward.elapsed = Some(vec![0.0; forward.mass.len()]);
        forward
    }

    /// One step with the log emission densities of the step's observation, or with none
    /// (`None`: the plan ahead, Eq. 15 with `N(xi_t | ...) = 1`).
    pub fn step(&mut self, log_emissions: Option<&[f64]>) {
        let (k, d_max) = (self.k, self.d_max);
        if self.steps == 0 {
            self.started.copy_from_slice(&self.initial);
        } else {
            // Every segment moves one step on; those with one step left end now.
            for i in 0..k {
                let slot = i * d_max + self.head[i];
                self.ended[i] = self.mass[slot];
                self.mass[slot] = 0.0;
                self.head[i] = (self.head[i] + 1) % d_max;
                if let Some(elapsed) = &mut self.elapsed {
                    elapsed[slot] = 0.0;
                    // Every remaining entry is one step older.
                    for (age, mass) in elapsed[i * d_max..(i + 1) * d_max]
                        .iter_mut()
                        .zip(&self.mass[i * d_max..(i + 1) * d_max])
                    {
                        *age += mass;
                    }
                }
            }
            for j in 0..k {
                self.started[j] = (0..k)
                    .map(|i| self.ended[i] * self.transitions[(i, j)])
                    .sum();
            }
        }
        for i in 0..k {
            let start = self.started[i];
            if start > 0.0 {
                self.inject(i, start);
            }
            self.occupancy[i] += start - if self.steps == 0 { 0.0 } else { self.ended[i] };
        }
        if let Some(log_emissions) = log_emissions {
            self.weigh(log_emissions);
        }
        self.steps += 1;
    }

    /// Adds `start p_i(d)` at every remaining duration d of state i (and elapsed time 1).
    fn inject(&mut self, i: usize, start: f64) {
        let d_max = self.d_max;
        let head = self.head[i];
        let ring = &mut self.mass[i * d_max..(i + 1) * d_max];
        let p = &self.durations[i * d_max..(i + 1) * d_max];
        // Remaining duration d sits at (head + d - 1) % d_max: two contiguous runs.
        let (first, second) = p.split_at(d_max - head);
        axpy(&mut ring[head..], first, start);
        axpy(&mut ring[..head], second, start);
        if let Some(elapsed) = &mut self.elapsed {
            let ages = &mut elapsed[i * d_max..(i + 1) * d_max];
            axpy(&mut ages[head..], first, start);
            axpy(&mut ages[..head], second, start);
        }
    }

    /// Multiplies each state's mass by its emission, and rescales everything to sum to 1.
    fn weigh(&mut self, log_emissions: &[f64]) {
        let d_max = self.d_max;
        let max = log_emissions
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let weights: Vec<f64> = log_emissions
            .iter()
            .map(|value| (value - max).exp())
            .collect();
        let total: f64 = self
            .occupancy
            .iter()
            .zip(&weights)
            .map(|(occupancy, weight)| occupancy * weight)
            .sum();
        if !(total > 0.0 && total.is_finite()) {
            // No state the forward variable can be in explains the observation: its
            // likelihood is zero (to double precision), and the plan goes on unweighted.
            self.log_scale = f64::NEG_INFINITY;
            return;
        }
        self.log_scale += max + total.ln();
        for i in 0..self.k {
            let factor = weights[i] / total;
            self.mass[i * d_max..(i + 1) * d_max]
                .iter_mut()
                .for_each(|v| *v *= factor);
            if let Some(elapsed) = &mut self.elapsed {
                elapsed[i * d_max..(i + 1) * d_max]
                    .iter_mut()
                    .for_each(|v| *v *= factor);
            }
            self.occupancy[i] = sum(&self.mass[i * d_max..(i + 1) * d_max]);
        }
    }

    /// Steps taken so far.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// `h_t(i)`: the probability of being in each state now (sums to 1).
    pub fn occupancy(&self) -> &[f64] {
        &self.occupancy
    }

    /// The probability that the current segment of each state ends now: the literal
    /// `alpha_t,i` of Eq. 15.
    pub fn segment_ends(&self) -> Vec<f64> {
        (0..self.k)
            .map(|i| self.mass[i * self.d_max + self.head[i]])
            .collect()
    }

    /// The most likely current state and the expected time it has lasted (steps), when the
    /// forward variable tracks elapsed time ([`Forward::with_elapsed`]).
    pub fn current(&self) -> (usize, Option<f64>) {
        let state = argmax(&self.occupancy);
        let lasted = self.elapsed.as_ref().map(|elapsed| {
            let range = state * self.d_max..(state + 1) * self.d_max;
            sum(&elapsed[range]) / self.occupancy[state]
        });
        (state, lasted)
    }

    /// `ln` of the likelihood of the observations seen so far, up to the emissions' shared
    /// scale.
    pub fn log_scale(&self) -> f64 {
        self.log_scale
    }
}

/// The log-likelihood `ln p(xi_1..T)` of every demonstration of `data` under the HSMM: the
/// explicit-duration forward recursion of Eq. 15 weighed by each step's emissions, the sum
/// of its log scale factors. A demonstration's last segment may go on past its end (it is
/// censored, not ended there). `-inf` when no segmentation the durations and transitions
/// allow explains the data (to double precision).
pub fn log_likelihood(hsmm: &Hsmm, data: &Observations) -> Result<f64, TrainError> {
    let evaluator = crate::gmm::Evaluator::new(&hsmm.hmm.emissions, false)?;
    let log_emissions = evaluator.log_densities(data);
    let mut total = 0.0;
    let mut offset = 0;
    for &length in data.lengths() {
        total += sequence_log_likelihood(hsmm, log_emissions.columns(offset, length));
        offset += length;
    }
    Ok(total)
}

/// `ln p(xi_1..T)` of one sequence, from its log emissions (K x T).
fn sequence_log_likelihood(hsmm: &Hsmm, log_emissions: DMatrixView<'_, f64>) -> f64 {
    let mut forward = Forward::new(hsmm);
    let mut column = vec![0.0; log_emissions.nrows()];
    for emissions in log_emissions.column_iter() {
        column
            .iter_mut()
            .zip(emissions.iter())
            .for_each(|(c, e)| *c = *e);
        forward.step(Some(&column));
    }
    forward.log_scale()
}

/// `target += scale source`.
fn axpy(target: &mut [f64], source: &[f64], scale: f64) {
    for (t, s) in target.iter_mut().zip(source) {
        *t += scale * s;
    }
}

/// Sums with four partial sums, so that the additions do not wait on each other.
#[inline(always)]
fn sum(values: &[f64]) -> f64 {
    let (mut a, mut b, mut c, mut d) = (0.0, 0.0, 0.0, 0.0);
    let chunks = values.chunks_exact(4);
    let rest = chunks.remainder();
    for chunk in chunks {
        a += chunk[0];
        b += chunk[1];
        c += chunk[2];
        d += chunk[3];
    }
    (a + b) + (c + d) + rest.iter().sum::<f64>()
}

/// The index of the largest value; the first one on a tie.
pub fn argmax(values: &[f64]) -> usize {
    (0..values.len()).fold(0, |best, i| if values[i] > values[best] { i } else { best })
}

/// A plan: the state sequence of Eq. 16 and the occupancy at every step (K x T).
#[derive(Clone, Debug, PartialEq)]
pub struct StatePlan {
    pub states: Vec<usize>,
    pub occupancy: DMatrix<f64>,
}

impl StatePlan {
    /// The occupancy rescaled to sum to one at every step: Eq. 15's rescaled forward
    /// variable `h_t,i` (the GMR's responsibilities for `temporal = none`). A step with no
    /// finite positive mass (which the planners never give) is all zeros.
    pub fn shares(&self) -> DMatrix<f64> {
        let mut shares = self
            .occupancy
            .map(|v| if v.is_finite() && v > 0.0 { v } else { 0.0 });
        for mut column in shares.column_iter_mut() {
            let total: f64 = column.iter().sum();
            if total > 0.0 {
                column /= total;
            }
        }
        shares
    }

    /// The step-wise reference `(mu^_t, Sigma^_t)` of Eq. 16 from the adapted components.
    pub fn reference(&self, components: &[Gaussian]) -> Vec<Gaussian> {
        self.states
            .iter()
            .map(|&state| components[state].clone())
            .collect()
    }
}

/// `ln N(x | mu~_i, Sigma~_i)` for every adapted component.
pub fn log_emissions(components: &[Gaussian], x: &DVector<f64>) -> Vec<f64> {
    components
        .iter()
        .map(|component| component.log_density(x).unwrap_or(f64::NEG_INFINITY))
        .collect()
}

/// [`log_emissions`] with `x`'s quaternions in the hemisphere of each component's mean: a
/// recorded orientation and its negation are the same, and the density is that of the
/// representative nearest the component, whichever hemisphere `x` was recorded in. So the
/// emissions of a step do not depend on a reference orientation, and a forward variable
/// can take them as they come (`skill::Replanner`).
pub fn log_emissions_in(layout: &Layout, components: &[Gaussian], x: &DVector<f64>) -> Vec<f64> {
    if layout.quaternions().next().is_none() {
        return log_emissions(components, x);
    }
    Emissions::new(components).log_emissions_in(layout, x)
}

/// Adapted components factored once, for the emissions of many steps: what
/// [`log_emissions_in`] computes, without a Cholesky factorisation per step and component.
#[derive(Clone, Debug)]
pub struct Emissions {
    means: Vec<DVector<f64>>,
    factors: Vec<Option<crate::gaussian::Factor>>,
}

impl Emissions {
    pub fn new(components: &[Gaussian]) -> Emissions {
        Emissions {
            means: components.iter().map(|c| c.mean.clone()).collect(),
            factors: components
                .iter()
                .map(|c| crate::gaussian::Factor::new(c.covariance.clone()))
                .collect(),
        }
    }

    /// [`log_emissions_in`] of `x`.
    pub fn log_emissions_in(&self, layout: &Layout, x: &DVector<f64>) -> Vec<f64> {
        let aligns = layout.quaternions().next().is_some();
        self.means
            .iter()
            .zip(&self.factors)
            .map(|(mean, factor)| {
                let Some(factor) = factor else {
                    return f64::NEG_INFINITY;
                };
                if !aligns {
                    return factor.log_density(mean, x);
                }
                let mut near = x.clone();
                align_point(layout, near.as_mut_slice(), mean.as_slice());
                factor.log_density(mean, &near)
            })
            .collect()
    }
}

/// Plans `horizon` steps from the observations `observed` (at least the current state):
/// the forward variable takes their emissions, then runs on transitions and durations alone
/// (Eqs. 15-16). With one observation this is the paper's reproduction from `xi_1`; with a
/// partial trajectory it is a takeover: the current state and how long it has lasted come
/// from the operator's motion, and the rest of the plan follows. `horizon` counts every
/// step, the observed ones included.
pub fn plan(
    layout: &Layout,
    hsmm: &Hsmm,
    components: &[Gaussian],
    observed: &[DVector<f64>],
    horizon: usize,
) -> StatePlan {
    let mut forward = Forward::new(hsmm);
    let so_far: Vec<Vec<f64>> = observed
        .iter()
        .take(horizon)
        .map(|x| {
            forward.step(Some(&log_emissions_in(layout, components, x)));
            forward.occupancy().to_vec()
        })
        .collect();
    plan_ahead(forward, &so_far, horizon)
}

/// The plan over `horizon` steps of a forward variable that has taken the steps whose
/// occupancies are `so_far` (one per step): those steps as they were, then the forward
/// variable continued without observations (Eq. 15). A control loop keeps the forward
/// variable of the motion so far and plans from a copy of it (`skill::Replanner`).
pub fn plan_ahead(mut forward: Forward, so_far: &[Vec<f64>], horizon: usize) -> StatePlan {
    let mut occupancy = DMatrix::zeros(forward.k, horizon);
    let mut states = Vec::with_capacity(horizon);
    for t in 0..horizon {
        if t >= so_far.len() {
            forward.step(None);
        }
        let h = so_far.get(t).map_or(forward.occupancy(), Vec::as_slice);
        states.push(argmax(h));
        occupancy.column_mut(t).copy_from_slice(h);
    }
    StatePlan { states, occupancy }
}

/// Plans `horizon` steps with the HMM forward variable, without durations (`temporal =
/// hmm`): `alpha_1 = pi . e_1`, `alpha_t = (alpha_{t-1}^T A) . e_t` with the emissions `e_t`
/// of the observed steps and none after, normalised at every step; the plan is the most
/// probable state of each step. Self-transitions give each state a geometric duration.
pub fn plan_hmm(
    layout: &Layout,
    hmm: &Hmm,
    components: &[Gaussian],
    observed: &[DVector<f64>],
    horizon: usize,
) -> StatePlan {
    let k = hmm.initial.len();
    let mut occupancy = DMatrix::zeros(k, horizon);
    let mut states = Vec::with_capacity(horizon);
    let mut alpha = hmm.initial.clone();
    for t in 0..horizon {
        if t > 0 {
            alpha = (0..k)
                .map(|j| (0..k).map(|i| alpha[i] * hmm.transitions[(i, j)]).sum())
                .collect();
        }
        let predicted = alpha.clone();
        if let Some(x) = observed.get(t) {
            let emissions = log_emissions_in(layout, components, x);
            let top = emissions.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if top.is_finite() {
                for (a, e) in alpha.iter_mut().zip(&emissions) {
                    *a *= (e - top).exp();
                }
            }
        }
        let total: f64 = alpha.iter().sum();
        // An observation no state explains leaves the prediction as it was.
        if !(total > 0.0 && total.is_finite()) {
            alpha = predicted;
        }
        let total: f64 = alpha.iter().sum();
        alpha.iter_mut().for_each(|a| *a /= total);
        states.push(argmax(&alpha));
        occupancy.column_mut(t).copy_from_slice(&alpha);
    }
    StatePlan { states, occupancy }
}

/// The planning part of [`plan`] from given emission log-likelihoods (one slice per
/// observed step), for tests and for callers who evaluate emissions themselves.
pub fn plan_from_emissions(hsmm: &Hsmm, observed: &[Vec<f64>], horizon: usize) -> StatePlan {
    let mut forward = Forward::new(hsmm);
    let mut occupancy = DMatrix::zeros(hsmm.states(), horizon);
    let mut states = Vec::with_capacity(horizon);
    for t in 0..horizon {
        forward.step(observed.get(t).map(Vec::as_slice));
        let h = forward.occupancy();
        states.push(argmax(h));
        occupancy.column_mut(t).copy_from_slice(h);
    }
    StatePlan { states, occupancy }
}

impl crate::error::Coded for PlanningError {
    fn code(&self) -> &'static str {
        match self {
            PlanningError::Work { .. } => "E0405",
            PlanningError::Memory { .. } => "E0406",
        }
    }

    fn subject(&self) -> crate::error::Subject {
        crate::error::Subject::key("controller", "horizon")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gmm::TpGmm;

    /// Shares do not change when a step's occupancy is scaled (the rescaling of Eq. 15), sum
    /// to one, keep the argmax, and leave a step without mass empty.
    #[test]
    fn shares_are_the_occupancy_rescaled_per_step() {
        let occupancy = DMatrix::from_column_slice(
            3,
            3,
            &[1.0, 3.0, 0.0, 2e-300, 6e-300, 2e-300, 0.0, 0.0, 0.0],
        );
        let plan = StatePlan {
            states: vec![1, 1, 0],
            occupancy: occupancy.clone(),
        };
        let shares = plan.shares();
        assert_eq!(shares.column(0).as_slice(), &[0.25, 0.75, 0.0]);
        assert!((shares[(1, 1)] - 0.6).abs() < 1e-15);
        assert_eq!(shares.column(2).as_slice(), &[0.0, 0.0, 0.0]);
        let scaled = StatePlan {
            states: plan.states.clone(),
            occupancy: &occupancy * 7.5,
        };
        assert!((scaled.shares() - &shares).amax() < 1e-15);
        for t in 0..2 {
            assert!((shares.column(t).sum() - 1.0).abs() < 1e-15);
            assert_eq!(argmax(shares.column(t).as_slice()), plan.states[t]);
        }
    }

    /// An HSMM of K states on a chain (or with the given transitions), with these
    /// durations; the emissions are unused by the planner.
    pub fn chain(
        durations: &[(f64, f64)],
        d_max: usize,
        transitions: Option<DMatrix<f64>>,
    ) -> Hsmm {
        let k = durations.len();
        let transitions = transitions
            .unwrap_or_else(|| DMatrix::from_fn(k, k, |i, j| if j == i + 1 { 1.0 } else { 0.0 }));
        let mut initial = vec![0.0; k];
        initial[0] = 1.0;
        Hsmm {
            hmm: Hmm {
                emissions: TpGmm {
                    alpha: 0.0,
                    priors: vec![1.0 / k as f64; k],
                    frames: vec![],
                },
                initial,
                transitions: transitions.clone(),
            },
            transitions,
            durations: durations
                .iter()
                .map(|&(mean, std)| Duration { mean, std })
                .collect(),
            d_max,
        }
    }

    #[test]
    fn run_lengths_are_counted_per_demonstration() {
        let labels = [0, 0, 1, 1, 1, 2, 2, 2, 2, 0, 1];
        // Demonstrations of 5, 4 and 2 points: [0 0 1 1 1], [2 2 2 2], [0 1].
        assert_eq!(
            run_lengths(&labels, &[5, 4, 2], 3),
            vec![vec![2, 1], vec![3, 1], vec![4]]
        );
        // One run of state 2 would be 4 long across the boundary at 5 if runs were merged.
        assert_eq!(run_lengths(&[2, 2, 2, 2], &[2, 2], 3)[2], vec![2, 2]);
    }

    #[test]
    fn durations_have_mean_std_and_floor() {
        let durations = fit_durations(&[vec![10, 12, 14], vec![], vec![5]], &[0.9, 0.75, 0.5], 0.5);
        assert_eq!(
            durations[0],
            Duration {
                mean: 12.0,
                std: 2.0 + 0.5
            }
        );
        assert_eq!(
            durations[1],
            Duration {
                mean: 4.0,
                std: 0.5
            }
        );
        assert_eq!(
            durations[2],
            Duration {
                mean: 5.0,
                std: 0.5
            }
        );
        assert_eq!(default_d_max(&durations, 1000), 24);
    }

    #[test]
    fn d_max_is_bounded_by_the_longest_demonstration_and_the_maximum() {
        assert_eq!(d_max_limit(0), 1);
        assert_eq!(d_max_limit(40), 40);
        assert_eq!(d_max_limit(MAX_D_MAX), MAX_D_MAX);
        assert_eq!(d_max_limit(MAX_D_MAX + 1), MAX_D_MAX);
        // `duration_floor = 100000 steps` made the default 300,087 (mean + 3 std).
        let wide = [Duration {
            mean: 87.0,
            std: 100_000.0,
        }];
        assert_eq!(default_d_max(&wide, usize::MAX), 300_087);
        assert_eq!(default_d_max(&wide, d_max_limit(200)), 200);
        assert_eq!(default_d_max(&wide, d_max_limit(10_000_000)), MAX_D_MAX);
        let infinite = [Duration {
            mean: 5.0,
            std: f64::INFINITY,
        }];
        assert_eq!(default_d_max(&infinite, 40), 40);
        assert_eq!(default_d_max(&infinite, 0), 1);
    }

    #[test]
    fn the_planning_work_is_capped_with_its_numbers() {
        // The bundled tasks, and the largest plan under each cap.
        check_planning_work(7, 200, 200).unwrap();
        check_planning_work(1000, 200, 1000).unwrap();
        check_planning_work(1, 1, 1 << 23).unwrap();
        assert_eq!(
            check_planning_work(1000, 100_000, 200),
            Err(PlanningError::Work {
                states: 1000,
                d_max: 100_000,
                horizon: 200,
                work: 20_000_000_000
            })
        );
        check_planning_work(1000, 1000, 200).unwrap();
        assert!(matches!(
            check_planning_work(1000, 1000, 201),
            Err(PlanningError::Work {
                work: 201_000_000,
                ..
            })
        ));
        // Few steps, but too much to hold: 3 K d_max + K horizon values.
        assert_eq!(
            check_planning_work(1000, 10_000, 2),
            Err(PlanningError::Memory {
                states: 1000,
                d_max: 10_000,
                horizon: 2,
                values: 30_002_000
            })
        );
        assert!(check_planning_work(1, 1, (1 << 24) + 1).is_err());
        assert!(check_planning_work(usize::MAX, usize::MAX, usize::MAX).is_err());
        let message = check_planning_work(1000, 100_000, 200)
            .unwrap_err()
            .to_string();
        assert!(message.contains("K = 1000") && message.contains("d_max = 100000"));
        assert!(message.contains("shorten the horizon"), "{message}");
        let hsmm = chain(&[(5.0, 1.0), (5.0, 1.0)], 20, None);
        assert_eq!(hsmm.check_planning(200), Ok(()));
    }

    #[test]
    fn self_transitions_are_removed_and_rows_renormalised() {
        let a = DMatrix::from_row_slice(3, 3, &[0.8, 0.1, 0.1, 0.0, 0.9, 0.1, 0.0, 0.0, 1.0]);
        let b = without_self_transitions(&a);
        assert_eq!(
            b.row(0).iter().copied().collect::<Vec<_>>(),
            [0.0, 0.5, 0.5]
        );
        assert_eq!(
            b.row(1).iter().copied().collect::<Vec<_>>(),
            [0.0, 0.0, 1.0]
        );
        assert_eq!(
            b.row(2).iter().copied().collect::<Vec<_>>(),
            [0.0, 0.0, 0.0]
        );
    }

    #[test]
    fn columns_sum_to_one_and_left_right_plans_never_go_back() {
        let hsmm = chain(
            &[(20.0, 4.0), (30.0, 6.0), (10.0, 2.0), (25.0, 5.0)],
            60,
            None,
        );
        let plan = plan_from_emissions(&hsmm, &[], 200);
        for column in plan.occupancy.column_iter() {
            assert!((column.sum() - 1.0).abs() < 1e-12);
        }
        assert!(
            plan.states.windows(2).all(|pair| pair[1] >= pair[0]),
            "{:?}",
            plan.states
        );
    }

    #[test]
    fn with_tiny_deviations_each_state_lasts_its_mean() {
        let means = [12.0, 7.0, 20.0, 9.0];
        let hsmm = chain(&means.map(|m| (m, 0.05)), 40, None);
        let plan = plan_from_emissions(&hsmm, &[], 60);
        let runs = run_lengths(&plan.states, &[60], 4);
        for (state, mean) in means.iter().enumerate().take(3) {
            assert_eq!(runs[state].len(), 1, "{:?}", plan.states);
            assert!(
                (runs[state][0] as f64 - mean).abs() <= 1.0,
                "state {state}: {:?}",
                runs[state]
            );
        }
    }

    /// Every way to cover steps 1..T with segments (state, duration <= d_max), the last one
    /// possibly running past T, weighed by initial, transition, duration and emission
    /// probabilities: the occupancy of each state at each step, unnormalised.
    fn brute_force(hsmm: &Hsmm, emissions: &[Vec<f64>], horizon: usize) -> DMatrix<f64> {
        let mut transitions = hsmm.transitions.clone();
        for i in 0..hsmm.states() {
            if transitions.row(i).sum() == 0.0 {
                transitions[(i, i)] = 1.0;
            }
        }
        let mut enumeration = Enumeration {
            hsmm,
            p: hsmm.duration_probabilities(),
            transitions,
            emissions,
            horizon,
            occupancy: DMatrix::zeros(hsmm.states(), horizon),
        };
        enumeration.extend(&mut Vec::new(), 0, 1.0);
        enumeration.occupancy
    }

    struct Enumeration<'a> {
        hsmm: &'a Hsmm,
        p: Vec<Vec<f64>>,
        transitions: DMatrix<f64>,
        emissions: &'a [Vec<f64>],
        horizon: usize,
        occupancy: DMatrix<f64>,
    }

    impl Enumeration<'_> {
        /// Every continuation of `segments` (state, duration), which cover `covered` steps
        /// with probability `weight`.
        fn extend(&mut self, segments: &mut Vec<(usize, usize)>, covered: usize, weight: f64) {
            if covered >= self.horizon {
                let mut t = 0;
                for &(state, duration) in segments.iter() {
                    for _ in 0..duration {
                        if t < self.horizon {
                            self.occupancy[(state, t)] += weight;
                        }
                        t += 1;
                    }
                }
                return;
            }
            for state in 0..self.hsmm.states() {
                let entry = match segments.last() {
                    None => self.hsmm.hmm.initial[state],
                    Some(&(previous, _)) => self.transitions[(previous, state)],
                };
                if entry == 0.0 {
                    continue;
                }
                for duration in 1..=self.hsmm.d_max {
                    let mut w = weight * entry * self.p[state][duration - 1];
                    for t in covered..(covered + duration).min(self.horizon) {
                        if let Some(e) = self.emissions.get(t) {
                            w *= e[state].exp();
                        }
                    }
                    if w == 0.0 {
                        continue;
                    }
                    segments.push((state, duration));
                    self.extend(segments, covered + duration, w);
                    segments.pop();
                }
            }
        }
    }

    /// Three small HSMMs the brute force can enumerate: a two-state chain, an ergodic
    /// three-state model, and a three-state chain with d_max = 2, each starting anywhere.
    fn enumerable() -> [Hsmm; 3] {
        let ergodic = DMatrix::from_row_slice(3, 3, &[0.0, 0.7, 0.3, 0.4, 0.0, 0.6, 0.5, 0.5, 0.0]);
        let mut cases = [
            chain(&[(1.5, 0.8), (2.0, 1.0)], 3, None),
            chain(&[(2.0, 0.7), (1.2, 0.5), (2.5, 1.5)], 3, Some(ergodic)),
            chain(&[(1.0, 2.0), (3.0, 0.9), (2.0, 0.3)], 2, None),
        ];
        for hsmm in &mut cases {
            hsmm.hmm.initial = match hsmm.states() {
                2 => vec![0.5, 0.5],
                _ => vec![0.2, 0.5, 0.3],
            };
        }
        cases
    }

    #[test]
    fn the_forward_variable_equals_the_sum_over_all_segmentations() {
        for (index, (hsmm, horizon)) in enumerable().into_iter().zip([6, 6, 5]).enumerate() {
            // Observations at the first steps only (a takeover), then none.
            let emissions: Vec<Vec<f64>> = (0..3)
                .map(|t| {
                    (0..hsmm.states())
                        .map(|i| -(((i + 2 * t) % 3) as f64))
                        .collect()
                })
                .collect();
            for observed in [1, 3] {
                let plan = plan_from_emissions(&hsmm, &emissions[..observed], horizon);
                for t in 0..horizon {
                    // The forward variable filters: at t it has seen the observations up to t.
                    let expected = brute_force(&hsmm, &emissions[..observed.min(t + 1)], horizon);
                    let total = expected.column(t).sum();
                    for i in 0..hsmm.states() {
                        let want = expected[(i, t)] / total;
                        assert!(
                            (plan.occupancy[(i, t)] - want).abs() < 1e-12,
                            "case {index}, observed {observed}, t {t}, state {i}"
                        );
                    }
                }
            }
        }
    }

    /// The likelihood of a fully observed sequence is the sum over every segmentation of
    /// its weight (the brute force's occupancy at the last step, summed over the states);
    /// an observation no reachable state explains gives `-inf`.
    #[test]
    fn the_sequence_likelihood_is_the_sum_over_all_segmentations() {
        for (index, (hsmm, steps)) in enumerable().into_iter().zip([6, 5, 5]).enumerate() {
            let k = hsmm.states();
            let emissions: Vec<Vec<f64>> = (0..steps)
                .map(|t| {
                    (0..k)
                        .map(|i| -(((i + 2 * t) % 3) as f64) - 0.25 * t as f64)
                        .collect()
                })
                .collect();
            let matrix = DMatrix::from_fn(k, steps, |i, t| emissions[t][i]);
            let expected = brute_force(&hsmm, &emissions, steps)
                .column(steps - 1)
                .sum()
                .ln();
            let found = sequence_log_likelihood(&hsmm, matrix.columns(0, steps));
            assert!(
                (found - expected).abs() < 1e-12,
                "case {index}: {found} vs {expected}"
            );
        }
        // A chain that starts in state 0, shown an observation only state 1 explains.
        let hsmm = chain(&[(3.0, 0.5), (3.0, 0.5)], 4, None);
        let impossible = DMatrix::from_row_slice(2, 1, &[f64::NEG_INFINITY, 0.0]);
        assert_eq!(
            sequence_log_likelihood(&hsmm, impossible.columns(0, 1)),
            f64::NEG_INFINITY
        );
    }

    #[test]
    fn a_takeover_in_the_middle_of_a_state_continues_from_it() {
        let hsmm = chain(
            &[(20.0, 1.0), (20.0, 1.0), (20.0, 1.0), (20.0, 1.0)],
            40,
            None,
        );
        // The operator has been in state 0 for 20 steps and in state 1 for 10.
        let observed: Vec<Vec<f64>> = (0..30)
            .map(|t| {
                let state = if t < 20 { 0 } else { 1 };
                (0..4)
                    .map(|i| if i == state { 0.0 } else { -50.0 })
                    .collect()
            })
            .collect();
        let mut forward = Forward::with_elapsed(&hsmm);
        for emissions in &observed {
            forward.step(Some(emissions));
        }
        let (state, lasted) = forward.current();
        assert_eq!(state, 1);
        assert!(
            (lasted.unwrap() - 10.0).abs() < 0.5,
            "in state 1 for 10 steps: {lasted:?}"
        );
        let plan = plan_from_emissions(&hsmm, &observed, 80);
        let runs = run_lengths(&plan.states[30..], &[50], 4);
        // The rest of state 1 (about 10 steps), then states 2 and 3 in order.
        assert!(
            (runs[1][0] as i64 - 10).abs() <= 1,
            "{:?}",
            &plan.states[30..]
        );
        assert!((runs[2][0] as i64 - 20).abs() <= 1);
        assert!(plan.states[30..].windows(2).all(|pair| pair[1] >= pair[0]));
        assert_eq!(runs[0].len(), 0, "the plan does not go back to state 0");
    }
}

#[cfg(test)]
mod hmm_plan_tests {
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::gmm::TpGmm;

    /// A recorded orientation and its negation have the same emissions: each taken in the
    /// hemisphere of the component's mean, which near the mean is the plain density.
    #[test]
    fn an_orientation_and_its_negation_are_equally_likely() {
        let block = |name: &str, space| crate::layout::Block {
            name: name.into(),
            space,
        };
        let layout = Layout::new(
            vec![
                block("position", crate::layout::Space::Euclidean(3)),
                block("orientation", crate::layout::Space::Quaternion),
            ],
            1,
        )
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let components: Vec<Gaussian> = (0..3)
            .map(|_| {
                let mut mean = DVector::from_fn(14, |_, _| rng.random_range(-1.0..1.0));
                let q = crate::quat::normalize(std::array::from_fn(|r| mean[3 + r]));
                mean.rows_mut(3, 4).copy_from_slice(&q);
                Gaussian::new(mean, crate::gaussian::tests::random_spd(14, &mut rng))
            })
            .collect();
        let x = components[1].mean.clone() + DVector::from_element(14, 0.05);
        let mut negated = x.clone();
        for r in (3..7).chain(10..14) {
            negated[r] = -negated[r];
        }
        let near = log_emissions_in(&layout, &components, &x);
        assert_eq!(near, log_emissions_in(&layout, &components, &negated));
        // Near the component it is the plain density; the negation's plain density is not.
        assert_eq!(near[1], log_emissions(&components, &x)[1]);
        assert!(log_emissions(&components, &negated)[1] < near[1] - 1.0);
    }

    /// With one observed step, the HMM plan's occupancy is the normalised
    /// `(pi . e_1)^T A^(t-1)`: the closed form by matrix powers against the step-by-step
    /// recursion.
    #[test]
    fn the_hmm_plan_is_the_forward_variable_by_matrix_powers() {
        let transitions =
            DMatrix::from_row_slice(3, 3, &[0.8, 0.2, 0.0, 0.0, 0.7, 0.3, 0.0, 0.0, 1.0]);
        let hmm = Hmm {
            emissions: TpGmm {
                alpha: 0.0,
                priors: vec![1.0 / 3.0; 3],
                frames: Vec::new(),
            },
            initial: vec![0.5, 0.3, 0.2],
            transitions: transitions.clone(),
        };
        let components: Vec<Gaussian> = (0..3)
            .map(|i| Gaussian::new(DVector::from_element(1, i as f64), DMatrix::identity(1, 1)))
            .collect();
        let x = DVector::from_element(1, 0.4);
        let layout = Layout::new(
            vec![crate::layout::Block {
                name: "x".into(),
                space: crate::layout::Space::Euclidean(1),
            }],
            0,
        )
        .unwrap();
        let plan = plan_hmm(&layout, &hmm, &components, std::slice::from_ref(&x), 12);
        let first: Vec<f64> = (0..3)
            .map(|i| hmm.initial[i] * components[i].log_density(&x).unwrap().exp())
            .collect();
        let mut power = DMatrix::identity(3, 3);
        for t in 0..12 {
            let row = nalgebra::RowDVector::from_vec(first.clone()) * &power;
            let total: f64 = row.iter().sum();
            for i in 0..3 {
                assert!((plan.occupancy[(i, t)] - row[i] / total).abs() < 1e-12);
            }
            assert_eq!(
                plan.states[t],
                argmax(&(row / total).iter().copied().collect::<Vec<_>>())
            );
            power *= &transitions;
        }
        // The absorbing last state wins in the end.
        assert_eq!(plan.states[11], 2);
    }
}
