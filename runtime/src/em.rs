//! The one EM driver, shared by the mixture's EM (Alg. 1) and Baum-Welch (Sec. III-A):
//! measure the model (E-step), stop by the rule of [`convergence`] or at `max_iter`, else
//! re-estimate (M-step) and go on. Each caller supplies its E-step and M-step; the driver
//! keeps the trace and says why it stopped, as argmin's solvers report a termination
//! reason. The driver either takes one M-step per E-step or accelerates with
//! [`squarem`], as the settings say.

pub mod squarem;

use std::time::Instant;

use crate::error::TrainError;
use crate::plan::{Acceleration, EmSettings};

/// A model whose free parameters EM may extrapolate ([`squarem`]): the parameters as
/// coordinates of a vector space, chosen so that points near EM's path are valid models
/// (log priors, log variances).
pub trait Extrapolate: Sized {
    /// The coordinates, or `None` when this model cannot be extrapolated; EM then takes
    /// plain steps from it.
    fn coordinates(&self) -> Option<Vec<f64>>;

    /// The model at `coordinates`, shaped like `self` in all else, or `None` when they
    /// name no valid model (a singular basis, a prior that vanished).
    fn at(&self, coordinates: &[f64]) -> Option<Self>;
}

/// What an E-step measured: the posterior the M-step needs, and the model's log-likelihood
/// and objective per datapoint.
pub struct Measured<P> {
    pub posterior: P,
    pub log_likelihood: f64,
    pub objective: f64,
}

/// What an M-step gives: the next model, or a reason to stop with the current one.
pub enum Step<M> {
    Next(M),
    Stop(Termination),
}

/// Whether EM stops after `iterations` iterations, once `min_iter` have run: `Converged`
/// when the objective per datapoint changed by less than the tolerance in the last one
/// (either way), `Decreased` when it fell by the tolerance or more. Both stop training, as
/// any change below the tolerance always has; they differ only in what the report says.
/// This is the stopping rule of the mixture's EM and of Baum-Welch alike.
pub fn convergence(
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

impl Termination {
    /// The name the model file and the reports use.
    pub fn name(&self) -> &'static str {
        match self {
            Termination::Converged { .. } => "converged",
            Termination::Decreased { .. } => "decreased",
            Termination::MaxIterations => "max_iterations",
            Termination::LostSupport { .. } => "lost_support",
        }
    }
}

/// What training did.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingReport {
    /// Average log-likelihood per datapoint of each model EM kept, starting with the
    /// initialisation: one after each M-step with plain steps; with SQUAREM, one after each
    /// cycle's first M-step and one for the model the cycle ends with (its extrapolation,
    /// or its second M-step).
    pub log_likelihood: Vec<f64>,
    /// The same with the regulariser's penalty (see [`crate::gmm::mstep`]): what EM increases.
    pub objective: Vec<f64>,
    /// EM iterations (M-steps after the initial one).
    pub iterations: usize,
    pub termination: Termination,
    pub seconds: f64,
}

/// EM from `start` (built since `started`): `expect` measures a model at an iteration,
/// `maximise` re-estimates it from the posterior for the next iteration; `on_iteration`
/// hears each measured objective. The model returned is the one last measured.
pub fn run<M: Extrapolate, P>(
    settings: &EmSettings,
    start: M,
    started: Instant,
    expect: impl FnMut(&M, usize) -> Result<Measured<P>, TrainError>,
    maximise: impl FnMut(&M, P, usize) -> Result<Step<M>, TrainError>,
    on_iteration: &mut dyn FnMut(usize, f64),
) -> Result<(M, TrainingReport), TrainError> {
    let (model, trace) = match settings.acceleration {
        Acceleration::None => plain(settings, start, expect, maximise, on_iteration)?,
        Acceleration::Squarem => squarem::run(settings, start, expect, maximise, on_iteration)?,
    };
    Ok((model, trace.report(started)))
}

/// EM with one M-step after each E-step (Alg. 1).
fn plain<M, P>(
    settings: &EmSettings,
    start: M,
    mut expect: impl FnMut(&M, usize) -> Result<Measured<P>, TrainError>,
    mut maximise: impl FnMut(&M, P, usize) -> Result<Step<M>, TrainError>,
    on_iteration: &mut dyn FnMut(usize, f64),
) -> Result<(M, Trace), TrainError> {
    let mut model = start;
    let mut trace = Trace::default();
    loop {
        let measured = expect(&model, trace.iterations)?;
        trace.record(&measured, on_iteration);
        if let Some(converged) = convergence(&trace.objective, trace.iterations, settings) {
            trace.termination = converged;
            break;
        }
        if trace.iterations == settings.max_iter {
            break;
        }
        match maximise(&model, measured.posterior, trace.iterations + 1)? {
            Step::Next(next) => model = next,
            Step::Stop(reason) => {
                trace.termination = reason;
                break;
            }
        }
        trace.iterations += 1;
    }
    Ok((model, trace))
}

/// What EM has done so far: the measurements of the models it kept, its M-steps, and why
/// it stopped (`MaxIterations` until it stops for another reason).
struct Trace {
    log_likelihood: Vec<f64>,
    objective: Vec<f64>,
    iterations: usize,
    termination: Termination,
}

impl Default for Trace {
    fn default() -> Trace {
        Trace {
            log_likelihood: Vec::new(),
            objective: Vec::new(),
            iterations: 0,
            termination: Termination::MaxIterations,
        }
    }
}

impl Trace {
    fn record<P>(&mut self, measured: &Measured<P>, on_iteration: &mut dyn FnMut(usize, f64)) {
        self.log_likelihood.push(measured.log_likelihood);
        self.objective.push(measured.objective);
        on_iteration(self.iterations, measured.objective);
    }

    fn report(self, started: Instant) -> TrainingReport {
        TrainingReport {
            log_likelihood: self.log_likelihood,
            objective: self.objective,
            iterations: self.iterations,
            termination: self.termination,
            seconds: started.elapsed().as_secs_f64(),
        }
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
