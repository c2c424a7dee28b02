//! SQUAREM, the squared extrapolation of Varadhan & Roland (Scand. J. Statist. 35, 2008),
//! with a monotone safeguard: EM's path to the same optimum in fewer steps.
//!
//! From a model `x0`, two plain EM steps give `x1 = F(x0)` and `x2 = F(x1)`. With
//! `r = x1 - x0` and `v = x2 - 2 x1 + x0`, the scheme S3 steps to
//! `x0 + 2 s r + s^2 v` with `s = |r| / |v|`, clamped to `[1, max_step]`; `s = 1` is `x2`
//! itself. Where EM crawls along a ridge, `r` and `v` point along it and `s` is large, so
//! one extrapolation covers many plain steps. The extrapolated model is kept only when its
//! objective is at least that of `x1`; otherwise EM goes on from `x2`, which plain EM
//! guarantees is no worse. Either way the objective never falls (beyond what an M-step
//! that only approximately maximises may lose), and the next cycle's first M-step is the
//! stabilising EM step the authors advise after an extrapolation.
//!
//! The longest step starts at 1 and grows four-fold each time a step reaches it, and
//! shrinks four-fold (not below 1) each time an extrapolation is refused: the authors'
//! defaults (`step.max0 = 1`, `mstep = 4`).
//!
//! Extrapolation waits until EM is near an optimum ([`NEAR`]); until then the path is
//! plain EM's, bit for bit. The stopping rule is [`convergence`] on the trace of kept
//! models, tested after every M-step as well as after every extrapolation, so a tolerance
//! means what it means for plain EM. The iterations reported are the M-steps.

use super::{Extrapolate, Measured, Step, Termination, Trace, convergence};
use crate::error::TrainError;
use crate::plan::EmSettings;

/// EM extrapolates only once a plain step raises the objective by less than this per
/// datapoint. Far from an optimum EM's path bends, and a step along its chord can leave for
/// another optimum: on the valve demonstrations (alpha = 1) SQUAREM from the first
/// iteration ends at an objective 0.85 higher than plain EM's. Gated at 1e-2 it converges
/// to plain EM's own optimum on the valve (alpha 0 and 1), the pick-and-place and the
/// simulated valve demonstrations (EXPERIMENTS.md).
const NEAR: f64 = 1e-2;

/// The longest extrapolation step at the start.
const FIRST_MAX_STEP: f64 = 1.0;

/// How much the longest step grows when a step reaches it, and shrinks when an
/// extrapolation is refused.
const STEP_FACTOR: f64 = 4.0;

/// EM accelerated by SQUAREM; the arguments are those of [`super::run`].
pub(super) fn run<M: Extrapolate, P>(
    settings: &EmSettings,
    start: M,
    mut expect: impl FnMut(&M, usize) -> Result<Measured<P>, TrainError>,
    mut maximise: impl FnMut(&M, P, usize) -> Result<Step<M>, TrainError>,
    on_iteration: &mut dyn FnMut(usize, f64),
) -> Result<(M, Trace), TrainError> {
    let mut trace = Trace::default();
    let mut current = start;
    let mut measured = expect(&current, 0)?;
    trace.record(&measured, on_iteration);
    let mut max_step = FIRST_MAX_STEP;
    loop {
        if let Some(converged) = convergence(&trace.objective, trace.iterations, settings) {
            trace.termination = converged;
            break;
        }
        if trace.iterations == settings.max_iter {
            break;
        }
        let start_objective = measured.objective;
        let first = match maximise(&current, measured.posterior, trace.iterations + 1)? {
            Step::Next(first) => first,
            Step::Stop(reason) => {
                trace.termination = reason;
                break;
            }
        };
        trace.iterations += 1;
        let first_measured = expect(&first, trace.iterations)?;
        trace.record(&first_measured, on_iteration);
        let first_objective = first_measured.objective;
        // The plain step's own stopping rule holds between extrapolations too.
        let stop = convergence(&trace.objective, trace.iterations, settings);
        if stop.is_some() || trace.iterations == settings.max_iter {
            trace.termination = stop.unwrap_or(Termination::MaxIterations);
            current = first;
            break;
        }
        let second = match maximise(&first, first_measured.posterior, trace.iterations + 1)? {
            Step::Next(second) => second,
            Step::Stop(reason) => {
                trace.termination = reason;
                current = first;
                break;
            }
        };
        trace.iterations += 1;
        let near = first_objective - start_objective < NEAR;
        // A model the E-step cannot measure, or one no better than `first`, is refused.
        let accepted = near
            .then(|| extrapolate(&current, &first, &second, &mut max_step))
            .flatten()
            .and_then(|trial| match expect(&trial, trace.iterations) {
                Ok(trial_measured) if trial_measured.objective >= first_objective => {
                    Some((trial, trial_measured))
                }
                _ => {
                    max_step = (max_step / STEP_FACTOR).max(FIRST_MAX_STEP);
                    None
                }
            });
        (current, measured) = match accepted {
            Some(pair) => pair,
            None => {
                let second_measured = expect(&second, trace.iterations)?;
                (second, second_measured)
            }
        };
        trace.record(&measured, on_iteration);
    }
    Ok((current, trace))
}

/// The model of scheme S3 from `start` and its two EM steps, or `None` when the step
/// length is 1 (the extrapolation is `second` itself) or a model's coordinates are not at
/// hand. Lengthens `max_step` when the step reaches it.
fn extrapolate<M: Extrapolate>(start: &M, first: &M, second: &M, max_step: &mut f64) -> Option<M> {
    let x0 = start.coordinates()?;
    let x1 = first.coordinates()?;
    let x2 = second.coordinates()?;
    if x0.len() != x1.len() || x1.len() != x2.len() {
        return None;
    }
    let r: Vec<f64> = x1.iter().zip(&x0).map(|(a, b)| a - b).collect();
    let v: Vec<f64> = x2
        .iter()
        .zip(&x1)
        .zip(&x0)
        .map(|((c, b), a)| c - 2.0 * b + a)
        .collect();
    let squared = |values: &[f64]| values.iter().map(|value| value * value).sum::<f64>();
    let step = (squared(&r) / squared(&v)).sqrt();
    if !step.is_finite() {
        return None;
    }
    let step = step.clamp(FIRST_MAX_STEP, *max_step);
    if step == *max_step {
        *max_step *= STEP_FACTOR;
    }
    if step <= 1.0 {
        return None;
    }
    let point: Vec<f64> = x0
        .iter()
        .zip(r.iter().zip(&v))
        .map(|(x, (r, v))| x + 2.0 * step * r + step * step * v)
        .collect();
    second.at(&point)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::Acceleration;

    /// A point in the plane; every point is a valid model.
    #[derive(Clone, Debug, PartialEq)]
    struct Point(Vec<f64>);

    impl Extrapolate for Point {
        fn coordinates(&self) -> Option<Vec<f64>> {
            Some(self.0.clone())
        }

        fn at(&self, coordinates: &[f64]) -> Option<Point> {
            Some(Point(coordinates.to_vec()))
        }
    }

    /// EM-like iteration on the concave quadratic `-(x^2 + 100 y^2) / 2`: the map
    /// contracts x by 0.99 and y by 0.2 a step, so plain iteration crawls along x.
    fn settings(acceleration: Acceleration) -> EmSettings {
        let mut settings = EmSettings::new(1);
        settings.tol = 1e-12;
        settings.max_iter = 20_000;
        settings.acceleration = acceleration;
        settings
    }

    fn objective(point: &Point) -> f64 {
        -(point.0[0].powi(2) + 100.0 * point.0[1].powi(2)) / 2.0
    }

    fn solve(acceleration: Acceleration) -> (Point, Trace) {
        let settings = settings(acceleration);
        let start = Point(vec![1.0, 1.0]);
        let expect = |point: &Point, _| {
            Ok(Measured {
                posterior: (),
                log_likelihood: objective(point),
                objective: objective(point),
            })
        };
        let maximise = |point: &Point, _: (), _| {
            Ok(Step::Next(Point(vec![0.99 * point.0[0], 0.2 * point.0[1]])))
        };
        match acceleration {
            Acceleration::None => {
                super::super::plain(&settings, start, expect, maximise, &mut |_, _| {})
            }
            Acceleration::Squarem => run(&settings, start, expect, maximise, &mut |_, _| {}),
        }
        .unwrap()
    }

    #[test]
    fn squarem_reaches_the_optimum_of_plain_iteration_in_far_fewer_steps() {
        let (plain, plain_trace) = solve(Acceleration::None);
        let (fast, fast_trace) = solve(Acceleration::Squarem);
        assert!(objective(&plain).abs() < 1e-9, "{plain:?}");
        assert!(objective(&fast).abs() < 1e-9, "{fast:?}");
        assert!(
            fast_trace.iterations * 10 < plain_trace.iterations,
            "{} against {}",
            fast_trace.iterations,
            plain_trace.iterations
        );
        // The monotone safeguard: the objective of the kept models never falls.
        for pair in fast_trace.objective.windows(2) {
            assert!(pair[1] >= pair[0], "{pair:?}");
        }
    }

    #[test]
    fn an_extrapolation_that_names_no_model_falls_back_to_the_plain_step() {
        /// Like `Point`, but no extrapolated point is valid.
        #[derive(Clone, Debug, PartialEq)]
        struct Rigid(Point);
        impl Extrapolate for Rigid {
            fn coordinates(&self) -> Option<Vec<f64>> {
                self.0.coordinates()
            }
            fn at(&self, _: &[f64]) -> Option<Rigid> {
                None
            }
        }
        let mut settings = settings(Acceleration::Squarem);
        settings.max_iter = 6;
        let (model, trace) = run(
            &settings,
            Rigid(Point(vec![1.0, 1.0])),
            |rigid: &Rigid, _| {
                let value = objective(&rigid.0);
                Ok(Measured {
                    posterior: (),
                    log_likelihood: value,
                    objective: value,
                })
            },
            |rigid: &Rigid, _: (), _| {
                Ok(Step::Next(Rigid(Point(vec![
                    0.5 * rigid.0.0[0],
                    0.5 * rigid.0.0[1],
                ]))))
            },
            &mut |_, _| {},
        )
        .unwrap();
        // Six plain steps of halving, as plain EM would take them.
        assert_eq!(model.0, Point(vec![0.5f64.powi(6), 0.5f64.powi(6)]));
        assert_eq!(trace.iterations, 6);
        assert_eq!(trace.termination, Termination::MaxIterations);
    }
}
