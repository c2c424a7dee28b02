//! Replanning at every step, as a robot's control loop does: the state is observed, the
//! plan is made again from the motion so far (as `run --takeover` does) and its first
//! control applied. A fresh [`super::reproduce`] per step would adapt the components to
//! the frames and run the forward variable over every observed step again; the
//! [`Replanner`] adapts once and advances one forward variable by each observation, and
//! each plan continues a copy of it. The plans are those of `reproduce` with the same
//! observations.

use nalgebra::DVector;

use super::{
    Adapted, Learned, Reproduction, RunError, Situation, aligned_to, reproduce, track_planned,
};
use crate::hsmm::{self, Forward};
use crate::plan::Program;

/// A skill's reproduction in one situation, replanned after every observed state.
pub struct Replanner<'a> {
    program: &'a Program,
    model: &'a Learned,
    situation: Situation,
    horizon: usize,
    /// With an HSMM: the components adapted once and the forward variable so far.
    incremental: Option<Incremental>,
}

/// The forward variable over the observed steps and its occupancy at each.
struct Incremental {
    adapted: Adapted,
    forward: Forward,
    occupancy: Vec<Vec<f64>>,
}

impl<'a> Replanner<'a> {
    /// A replanner for `situation` (its frames and the motion so far, at least the start)
    /// over `horizon` steps. The checks are those of [`reproduce`].
    pub fn new(
        program: &'a Program,
        model: &'a Learned,
        situation: Situation,
        horizon: usize,
    ) -> Result<Replanner<'a>, RunError> {
        // The first plan checks the program, the model, the frames and the states.
        reproduce(program, model, &situation, horizon)?;
        let incremental = match model {
            Learned::Hsmm(hsmm) => {
                let adapted =
                    Adapted::new(model.emissions(), &program.spec.layout, &situation, horizon)?;
                let mut incremental = Incremental {
                    forward: Forward::new(hsmm),
                    adapted,
                    occupancy: Vec::new(),
                };
                for point in &situation.observed {
                    incremental.observe(&program.spec.layout, point);
                }
                Some(incremental)
            }
            _ => None,
        };
        Ok(Replanner {
            program,
            model,
            situation,
            horizon,
            incremental,
        })
    }

    /// The steps observed so far.
    pub fn observed(&self) -> usize {
        self.situation.observed.len()
    }

    /// Takes the next observed state (the layout's values and rates).
    pub fn observe(&mut self, state: DVector<f64>) -> Result<(), RunError> {
        let dim = self.program.spec.layout.dim();
        if state.len() != dim {
            return Err(RunError::State {
                expected: dim,
                found: state.len(),
            });
        }
        if self.observed() + 1 >= self.horizon {
            return Err(RunError::Horizon {
                horizon: self.horizon,
                observed: self.observed() + 1,
            });
        }
        if let Some(incremental) = &mut self.incremental {
            incremental.observe(&self.program.spec.layout, &state);
        }
        self.situation.observed.push(state);
        Ok(())
    }

    /// The plan from the motion so far and its tracking: what [`reproduce`] gives for the
    /// same situation.
    pub fn plan(&self) -> Result<Reproduction, RunError> {
        let Some(incremental) = &self.incremental else {
            return reproduce(self.program, self.model, &self.situation, self.horizon);
        };
        let layout = &self.program.spec.layout;
        let current = self.situation.observed[self.observed() - 1].as_slice();
        let adapted = incremental.adapted.aligned_to(layout, current);
        let plan = hsmm::plan_ahead(
            incremental.forward.clone(),
            &incremental.occupancy,
            self.horizon,
        );
        let aligned = aligned_to(layout, &self.situation.observed, current);
        track_planned(self.program, &adapted, plan, &aligned, self.horizon)
    }
}

impl Incremental {
    /// One observed step of the forward variable. The emissions do not depend on the
    /// hemisphere of the point or of the components (`hsmm::log_emissions_in`); as
    /// `reproduce` plans, the observed steps are weighed by the components at the frames'
    /// first poses.
    fn observe(&mut self, layout: &crate::layout::Layout, point: &DVector<f64>) {
        let emissions = hsmm::log_emissions_in(layout, self.adapted.at(0), point);
        self.forward.step(Some(&emissions));
        self.occupancy.push(self.forward.occupancy().to_vec());
    }
}

impl Adapted {
    /// The same components brought to the hemisphere of `current`'s quaternions.
    fn aligned_to(&self, layout: &crate::layout::Layout, current: &[f64]) -> Adapted {
        let mut sets = self.sets.clone();
        super::align_sets(&mut sets, layout, current);
        Adapted {
            sets,
            constant: self.constant,
            current: current.to_vec(),
        }
    }
}
