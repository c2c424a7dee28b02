//! Replanning at every step, as a robot's control loop does: the state is observed, the
//! plan is made again from the motion so far (as `run --takeover` does) and its first
//! control applied. A fresh [`super::reproduce`] per step would adapt the components to
//! the frames and run the forward variable over every observed step again; the
//! [`Replanner`] adapts once and advances one forward variable by each observation, and
//! each plan continues a copy of it. The plans are those of `reproduce` with the same
//! observations.

use nalgebra::DVector;

use super::{
    Adapted, Learned, Reproduction, RunError, Situation, aligned_to, check_situation, reproduce,
    track_planned,
};
use crate::frames::FramePoses;
use crate::hsmm::{self, Forward};
use crate::plan::Program;
use crate::plan::Reproduce;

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
    /// The components at the frames' first poses, factored, which weigh the observations.
    emissions: hsmm::Emissions,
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
        Replanner::start(program, model, situation, horizon).map(|(replanner, _)| replanner)
    }

    /// A replanner, and the plan of its situation as it is (which checks it).
    pub fn start(
        program: &'a Program,
        model: &'a Learned,
        situation: Situation,
        horizon: usize,
    ) -> Result<(Replanner<'a>, Reproduction), RunError> {
        let incremental = match (model, program.controller.reproduce) {
            (Learned::Hsmm(hsmm), Reproduce::Lqt) => {
                check_situation(program, model, &situation, horizon)?;
                let adapted =
                    Adapted::new(model.emissions(), &program.spec.layout, &situation, horizon)?;
                let mut incremental = Incremental {
                    forward: Forward::new(hsmm),
                    emissions: hsmm::Emissions::new(adapted.at(0)),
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
        let replanner = Replanner {
            program,
            model,
            situation,
            horizon,
            incremental,
        };
        // The first plan: `reproduce`'s, which also checks what the replanner does not use.
        let first = replanner.plan()?;
        Ok((replanner, first))
    }

    /// The horizon planned over.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// The situation so far: the frames and the observed motion.
    pub fn situation(&self) -> &Situation {
        &self.situation
    }

    /// New frames' poses (one per step of the horizon for frames that move), for the plans
    /// from now on; returns the poses they replace. The forward variable over the steps
    /// observed so far weighs them by the frames' first poses; while those stay, it is kept,
    /// and only the components are adapted again. New first poses start the replanner
    /// afresh. On an error nothing changes.
    pub fn set_frames(&mut self, frames: Vec<FramePoses>) -> Result<Vec<FramePoses>, RunError> {
        let same_start = frames.len() == self.situation.frames.len()
            && frames
                .iter()
                .zip(&self.situation.frames)
                .all(|(new, old)| new.at(0) == old.at(0));
        let old = std::mem::replace(&mut self.situation.frames, frames);
        let changed = match (&mut self.incremental, same_start) {
            (Some(incremental), true) => {
                let layout = &self.program.spec.layout;
                Adapted::new(
                    self.model.emissions(),
                    layout,
                    &self.situation,
                    self.horizon,
                )
                .map(|adapted| {
                    incremental.emissions = hsmm::Emissions::new(adapted.at(0));
                    incremental.adapted = adapted;
                })
            }
            _ => {
                let situation = self.situation.clone();
                Replanner::new(self.program, self.model, situation, self.horizon)
                    .map(|replanner| *self = replanner)
            }
        };
        match changed {
            Ok(()) => Ok(old),
            Err(error) => {
                self.situation.frames = old;
                Err(error)
            }
        }
    }

    /// The steps observed so far.
    pub fn observed(&self) -> usize {
        self.situation.observed.len()
    }

    /// Takes the next observed state (the layout's values and rates).
    pub fn observe(&mut self, state: DVector<f64>) -> Result<(), RunError> {
        super::check_state(&self.program.spec.layout, &state, self.observed())?;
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

    /// The rescaled forward variable at the last observed step (it sums to 1): the phase
    /// the motion so far is in.
    pub fn shares(&self) -> Result<Vec<f64>, RunError> {
        let Some(incremental) = &self.incremental else {
            let plan = self.plan()?.plan.shares();
            return Ok(plan.column(self.observed() - 1).iter().copied().collect());
        };
        // As `StatePlan::shares` rescales a plan's occupancy.
        let last = incremental.occupancy.last().map_or(&[][..], Vec::as_slice);
        let kept: Vec<f64> = last
            .iter()
            .map(|&h| if h.is_finite() && h > 0.0 { h } else { 0.0 })
            .collect();
        let total: f64 = kept.iter().sum();
        Ok(if total > 0.0 {
            kept.iter().map(|h| h / total).collect()
        } else {
            kept
        })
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
        let emissions = self.emissions.log_emissions_in(layout, point);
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
            steps: self.steps.clone(),
            current: current.to_vec(),
        }
    }
}
