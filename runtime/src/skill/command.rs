//! One step of a reproduction in a robot's control loop: the robot reports its state at a
//! step, and the controller answers with the control of Eq. 18 for that state and the state
//! the control leads to. With the Riccati solver's gains this is feedback: a robot that
//! strays from the planned motion is pulled back to it, and a robot that follows it gets
//! exactly the controls of the reproduction.

use nalgebra::{DMatrix, DVector};

use super::{Outputs, Reproduction, RunError, check_state};
use crate::frames::align_point;
use crate::lqt::DoubleIntegrator;
use crate::plan::Program;

/// The controller's answer at one step.
#[derive(Clone, Debug, PartialEq)]
pub struct Command {
    /// The control `u_t` of Eq. 18 for the reported state: the accelerations of the
    /// controlled coordinates. `None` without feedback gains (the batch and QP solvers, and
    /// reproductions by regression), whose motion is followed open loop.
    pub control: Option<DVector<f64>>,
    /// The state the control leads to, `A x + B u` with its quaternions brought back to
    /// unit norm, as a datapoint of the layout (rates included when it has them). Without
    /// gains, the planned state of the next step.
    pub next: DVector<f64>,
}

impl Reproduction {
    /// The steps a command can be asked for: from the last observed step to the one
    /// before the last.
    pub fn commanded_steps(&self) -> std::ops::Range<usize> {
        self.observed - 1..self.states.ncols().saturating_sub(1)
    }

    /// The command at `step` for the reported `state` (a datapoint of the layout). Its
    /// quaternions may be in either hemisphere: they are brought to the plan's first.
    pub fn command(
        &self,
        program: &Program,
        step: usize,
        state: &DVector<f64>,
    ) -> Result<Command, RunError> {
        let layout = &program.spec.layout;
        check_state(layout, state, step)?;
        let steps = self.commanded_steps();
        if !steps.contains(&step) {
            return Err(RunError::Step {
                step,
                first: steps.start,
                last: steps.end.saturating_sub(1),
            });
        }
        let dim = layout.dim();
        let planned_next = self.states.column(step + 1).rows(0, dim).into_owned();
        let Some(gains) = self.gains.get(step - steps.start) else {
            return Ok(Command {
                control: None,
                next: planned_next,
            });
        };
        let mut point = state.clone();
        let planned = self.states.column(step).rows(0, dim).into_owned();
        align_point(layout, point.as_mut_slice(), planned.as_slice());
        let outputs = Outputs::of(program);
        let x = outputs.lqt_state(layout, &point);
        let control = gains.control(&x, &self.targets[step - steps.start]);
        let system = DoubleIntegrator {
            coordinates: outputs.coordinates.len(),
            dt: program.spec.dt,
        };
        let mut moved =
            DMatrix::from_column_slice(x.len(), 1, system.step(&x, &control).as_slice());
        crate::lqt::renormalise_quaternions(&outputs.layout, &mut moved);
        let mut next = self.states.column(step + 1).into_owned();
        let n = layout.value_dim();
        let m = outputs.coordinates.len();
        for (k, &i) in outputs.coordinates.iter().enumerate() {
            next[i] = moved[k];
            next[n + i] = moved[m + k];
        }
        Ok(Command {
            control: Some(control),
            next: next.rows(0, dim).into_owned(),
        })
    }
}
