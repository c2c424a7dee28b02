//! The controller that reproduces the skill: LQT's horizon, weights, solver and box limits.
//! The LQT solvers read these types as they are.

use serde::{Deserialize, Serialize};

use crate::error::PlanError;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Solver {
    /// The backward Riccati recursion of Eq. 19 (unconstrained).
    Riccati,
    /// The batch least-squares solution over the whole horizon (unconstrained).
    Batch,
    /// The batch problem with the box limits, through OSQP.
    Qp,
}

impl Solver {
    pub const ALL: [Solver; 3] = [Solver::Riccati, Solver::Batch, Solver::Qp];

    /// The name a task file uses.
    pub fn name(self) -> &'static str {
        match self {
            Solver::Riccati => "riccati",
            Solver::Batch => "batch",
            Solver::Qp => "qp",
        }
    }
}

/// How a reproduction is made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reproduce {
    /// LQT tracking the state sequence the temporal model plans (Eqs. 15-19).
    #[default]
    Lqt,
    /// Gaussian mixture regression of the outputs on the inputs, after the product of
    /// Gaussians over the frames; no controller.
    Gmr,
    /// LQT tracking the regression's Gaussian at every step.
    GmrLqt,
}

impl Reproduce {
    /// The name a task file uses.
    pub fn name(self) -> &'static str {
        match self {
            Reproduce::Lqt => "lqt",
            Reproduce::Gmr => "gmr",
            Reproduce::GmrLqt => "gmr_lqt",
        }
    }

    /// Whether the reproduction regresses on the task's inputs.
    pub fn regresses(self) -> bool {
        self != Reproduce::Lqt
    }
}

/// One bound; `None` is no bound on that side.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bound {
    pub min: Option<f64>,
    pub max: Option<f64>,
}

impl Bound {
    pub const FREE: Bound = Bound {
        min: None,
        max: None,
    };

    /// `min <= x <= max`; an infinite side is no bound.
    pub fn between(min: f64, max: f64) -> Bound {
        let finite = |value: f64| (!value.is_infinite()).then_some(value);
        Bound {
            min: finite(min),
            max: finite(max),
        }
    }

    /// The bound as `(min, max)`, infinite where there is none.
    pub fn pair(self) -> (f64, f64) {
        (
            self.min.unwrap_or(f64::NEG_INFINITY),
            self.max.unwrap_or(f64::INFINITY),
        )
    }
}

/// Box limits per coordinate of the layout's values (n coordinates each), SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    pub position: Vec<Bound>,
    pub velocity: Vec<Bound>,
    pub control: Vec<Bound>,
}

impl Limits {
    /// No limit on any of `n` coordinates.
    pub fn none(n: usize) -> Limits {
        Limits {
            position: vec![Bound::FREE; n],
            velocity: vec![Bound::FREE; n],
            control: vec![Bound::FREE; n],
        }
    }

    pub fn is_empty(&self) -> bool {
        self.kinds()
            .iter()
            .all(|(_, bounds)| bounds.iter().all(|b| *b == Bound::FREE))
    }

    /// The three kinds of limit with their names.
    pub fn kinds(&self) -> [(&'static str, &[Bound]); 3] {
        [
            ("position", &self.position),
            ("velocity", &self.velocity),
            ("control", &self.control),
        ]
    }
}

/// The controller that reproduces the skill.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerPlan {
    /// Steps.
    pub horizon: usize,
    /// The diagonal of R, one weight per coordinate of the layout's values.
    pub control_weight: Vec<f64>,
    /// lambda in `Q_t = (Sigma^_t + lambda I)^-1`.
    pub q_reg: f64,
    pub solver: Solver,
    pub limits: Limits,
    #[serde(default)]
    pub reproduce: Reproduce,
}

/// How many time steps the default control weight gives the controller to close a gap of
/// one standard deviation of the data: see [`ControllerPlan::default_control_weight`].
pub const DEFAULT_RESPONSE_STEPS: f64 = 10.0;

impl ControllerPlan {
    /// The control weight a task gets when it names none: `r = (10 dt)^4 / s^2`, where `s^2`
    /// is the mean variance of the training demonstrations' reproduced coordinates.
    ///
    /// For a double integrator with the position weight `q` and the control weight `r`, LQ
    /// control closes a gap at the natural frequency `(q / r)^(1/4)`. With `q = 1 / s^2`,
    /// the precision of a datapoint's spread, this rule sets that frequency to one over ten
    /// time steps: fast enough to follow a motion of a few hundred steps, slow enough not to
    /// jump between the plan's piecewise-constant targets. The valve's `r = 9` at 10 Hz and
    /// PbDlib's `r` of 1e-2 to 1e-4 at 100 Hz are of this form. The weight is kept within
    /// `[1e-12, 1e12]`, so that a demonstration that does not move gives a finite one.
    pub fn default_control_weight(dt: f64, variance: f64) -> f64 {
        let response = DEFAULT_RESPONSE_STEPS * dt;
        (response.powi(4) / variance).clamp(1e-12, 1e12)
    }

    /// The defaults for a layout with `coordinates` values and a horizon: R = 9 I (the
    /// paper's setting), lambda = 2e-3 (the author's code), the Riccati solver, no limits.
    pub fn new(coordinates: usize, horizon: usize) -> ControllerPlan {
        ControllerPlan {
            horizon,
            control_weight: vec![9.0; coordinates],
            q_reg: 2e-3,
            solver: Solver::Riccati,
            limits: Limits::none(coordinates),
            reproduce: Reproduce::Lqt,
        }
    }

    /// The settings fit a layout of `n` value coordinates and are in range.
    pub fn check(&self, n: usize) -> Result<(), PlanError> {
        if !(2..=crate::caps::MAX_STEPS).contains(&self.horizon) {
            return Err(PlanError::Horizon(self.horizon));
        }
        if self.control_weight.len() != n {
            return Err(PlanError::Coordinates {
                what: "control_weight",
                found: self.control_weight.len(),
                expected: n,
            });
        }
        if let Some(&weight) = self
            .control_weight
            .iter()
            .find(|w| !(w.is_finite() && **w > 0.0))
        {
            return Err(PlanError::ControlWeight(weight));
        }
        if !(self.q_reg.is_finite() && self.q_reg >= 0.0) {
            return Err(PlanError::QReg(self.q_reg));
        }
        for (what, bounds) in self.limits.kinds() {
            if bounds.len() != n {
                return Err(PlanError::Coordinates {
                    what,
                    found: bounds.len(),
                    expected: n,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gaussian::Gaussian;
    use crate::lqt::{DoubleIntegrator, Reference, Tracking, riccati};
    use nalgebra::{DMatrix, DVector};

    /// The motion, in units of `s`, of one coordinate that starts `s` away from a target of
    /// variance `s^2` and is steered there with the default control weight.
    fn response(dt: f64, s: f64) -> Vec<f64> {
        let target = Gaussian {
            mean: DVector::zeros(1),
            covariance: DMatrix::from_element(1, 1, s * s),
        };
        let problem = Tracking {
            system: DoubleIntegrator { coordinates: 1, dt },
            reference: Reference::from_gaussians(&[target], vec![0; 300], 0.0, 1).unwrap(),
            control_weight: DMatrix::from_element(
                1,
                1,
                ControllerPlan::default_control_weight(dt, s * s),
            ),
        };
        let start = DVector::from_column_slice(&[s, 0.0]);
        let (solution, _) = riccati::solve(&problem, &start).unwrap();
        solution.states.row(0).iter().map(|x| x / s).collect()
    }

    #[test]
    fn the_default_control_weight_closes_a_gap_of_one_spread_in_about_ten_steps() {
        // In units of steps and of s the problem is the same for every dt and s: x = s x',
        // u = s / dt^2 u' turn the cost into x'^2 + 10^4 u'^2 and the dynamics into dt = 1.
        let valve = response(0.1, 1.0 / 3.0);
        let letters = response(0.01, 0.02);
        for (a, b) in valve.iter().zip(&letters) {
            assert!((a - b).abs() < 1e-9, "{a} against {b}");
        }
        let half = valve.iter().position(|x| *x < 0.5).unwrap();
        assert!(
            (5..=20).contains(&half),
            "half the gap closed after {half} steps"
        );
        // LQ control of a double integrator is damped by zeta = 1 / sqrt(2): an overshoot of
        // exp(-pi zeta / sqrt(1 - zeta^2)) = exp(-pi) = 4.3 % in continuous time.
        let overshoot = -valve.iter().copied().fold(f64::INFINITY, f64::min);
        assert!((0.03..0.06).contains(&overshoot), "overshoot {overshoot}");
    }

    #[test]
    fn the_default_control_weight_is_finite_for_data_that_does_not_move() {
        assert_eq!(ControllerPlan::default_control_weight(0.1, 0.0), 1e12);
        assert_eq!(ControllerPlan::default_control_weight(0.1, 1e30), 1e-12);
        assert!((ControllerPlan::default_control_weight(0.1, 1.0 / 9.0) - 9.0).abs() < 1e-12);
    }
}
