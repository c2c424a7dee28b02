//! One episode of a served skill: the frames, the motion so far by step, and the plan whose
//! commands the client gets.
//!
//! Steps count from 0, the state of `start`. A `state` message at step n asks for the
//! command of step n; it may repeat the last observed step (the start's, or the operator's
//! last after a takeover) and otherwise must come later than the last command. A later step
//! than the next one means the server saw no state for a while: the motion is planned again
//! from the state the client is in, the missing steps taken as held at the last state, and
//! the horizon grows by the steps missed, so the skill keeps the time it had left. Frames
//! that move plan the motion again from the current step, the components adapted to the
//! frames' poses before and after the move. An operator's steps (`observe`) advance the
//! forward variable incrementally ([`Replanner`]), and `takeover` plans the rest from them,
//! as `taskc run --takeover` does.

use nalgebra::{DMatrix, DVector};
use taskc_runtime::frames::{Frame, FramePoses};
use taskc_runtime::plan::Solver;
use taskc_runtime::skill::{self, Replanner, Reproduction, Situation};

use crate::frames::frames_from;
use crate::protocol::{
    ErrorReply, FramesMessage, GainsReply, Observe, PROTOCOL, Reply, Start, State,
};
use crate::session::Service;

/// An open episode.
pub struct Episode<'a> {
    service: &'a Service,
    /// The frames' values as the client last gave them.
    given: FramesMessage,
    /// The frames' poses from each step on at which they changed, the first at step 0.
    poses: Vec<(usize, Vec<Frame>)>,
    /// The frames and the motion so far, and the forward variable over it.
    replanner: Replanner<'a>,
    plan: Reproduction,
    shares: DMatrix<f64>,
    /// The first step a `state` message may ask a command for.
    next: usize,
    /// An operator drives (`observe`) until `takeover`.
    operator: bool,
    send_gains: bool,
}

impl<'a> Episode<'a> {
    /// Opens an episode, or says why the message cannot.
    pub fn start(service: &'a Service, start: Start) -> Result<(Episode<'a>, Reply), ErrorReply> {
        let program = &service.program;
        let frames = frames_from(&program.spec, &start.frames)?;
        let horizon = start.horizon.unwrap_or(program.controller.horizon);
        service
            .check_horizon(horizon)
            .map_err(|message| ErrorReply::new("E0710", message))?;
        let poses = vec![(0, frames)];
        let motion = vec![DVector::from_vec(start.state)];
        let (replanner, plan) = replanner(service, &motion, horizon, &poses)?;
        let episode = Episode {
            service,
            given: start.frames,
            poses,
            replanner,
            shares: plan.plan.shares(),
            plan,
            next: 0,
            operator: false,
            send_gains: start.gains,
        };
        let reply = Reply::Started {
            protocol: PROTOCOL,
            task: program.spec.task.clone(),
            horizon,
            dt: program.spec.dt,
            state_dim: program.spec.layout.dim(),
            command_dim: program.spec.layout.value_dim() - program.spec.input_coordinates().0.len(),
            feedback: episode.feedback(),
            state: episode.state_at(0),
            h: episode.h_at(0),
        };
        Ok((episode, reply))
    }

    /// The steps observed so far.
    pub fn steps(&self) -> usize {
        self.replanner.observed()
    }

    fn horizon(&self) -> usize {
        self.replanner.horizon()
    }

    /// The command for the state at `message.step`.
    pub fn state(&mut self, message: State) -> Result<Reply, ErrorReply> {
        if self.operator {
            return Err(ErrorReply::new(
                "E0705",
                "an operator is driving (`observe`): send `takeover` to hand over before asking for commands",
            ));
        }
        let step = message.step;
        let observed = self.steps();
        let first = self.next.max(observed - 1);
        if step < first {
            return Err(ErrorReply::new(
                "E0705",
                format!(
                    "step {step} comes too late: the next command is for step {first} or later"
                ),
            ));
        }
        let state = DVector::from_vec(message.state);
        skill::check_state(&self.service.program.spec.layout, &state, step).map_err(coded)?;
        if step + 1 >= self.horizon() {
            let last = self.horizon().saturating_sub(2);
            return Err(coded(skill::RunError::Step { step, first, last }));
        }
        let moved = match &message.frames {
            Some(frames) => self.moved_frames(frames)?,
            None => None,
        };
        let missed = step.saturating_sub(observed);
        let replanned = if missed > 0 {
            self.resume(step, &state, missed, moved)?;
            Some("resumed")
        } else {
            if step == observed {
                self.replanner.observe(state.clone()).map_err(coded)?;
            }
            match moved {
                Some(moved) => {
                    self.move_frames(step, moved)?;
                    Some("frames")
                }
                None => None,
            }
        };
        self.next = step + 1;
        self.command(step, &state, replanned, missed)
    }

    /// An operator's step: the forward variable advances.
    pub fn observe(&mut self, message: Observe) -> Result<Reply, ErrorReply> {
        let step = self.steps();
        let state = DVector::from_vec(message.state);
        self.replanner.observe(state).map_err(coded)?;
        self.operator = true;
        let h = self.replanner.shares().map_err(coded)?;
        Ok(Reply::Observed {
            step,
            state: taskc_runtime::hsmm::argmax(&h) + 1,
            h,
        })
    }

    /// The rest planned from the motion so far.
    pub fn takeover(&mut self) -> Result<Reply, ErrorReply> {
        let plan = self.replanner.plan().map_err(coded)?;
        self.operator = false;
        self.adopt(plan);
        let step = self.steps() - 1;
        self.next = step;
        Ok(Reply::Planned {
            step,
            horizon: self.horizon(),
            state: self.state_at(step),
            h: self.h_at(step),
        })
    }

    /// The frames of a `state` message merged into the given ones, when they differ.
    fn moved_frames(
        &self,
        frames: &FramesMessage,
    ) -> Result<Option<(FramesMessage, Vec<Frame>)>, ErrorReply> {
        let mut given = self.given.clone();
        for (name, values) in frames {
            given.insert(name.clone(), values.clone());
        }
        if given == self.given {
            return Ok(None);
        }
        let poses = frames_from(&self.service.program.spec, &given)?;
        Ok(Some((given, poses)))
    }

    /// Frames that moved at `step`: the components are adapted to them from this step on
    /// and the rest is planned again; the episode changes only if the plan succeeds.
    fn move_frames(
        &mut self,
        step: usize,
        (given, frames): (FramesMessage, Vec<Frame>),
    ) -> Result<(), ErrorReply> {
        // Changes from this step on (at most the last: steps only grow) are replaced, and
        // put back if the plan fails.
        let kept = self.poses.partition_point(|(from, _)| *from < step);
        let replaced = self.poses.split_off(kept);
        self.poses.push((step, frames));
        let horizon = self.horizon();
        let planned = self
            .replanner
            .set_frames(situation(&[], horizon, &self.poses).frames)
            .and_then(|old| match self.replanner.plan() {
                Ok(plan) => Ok(plan),
                Err(error) => {
                    let _ = self.replanner.set_frames(old);
                    Err(error)
                }
            });
        match planned {
            Ok(plan) => {
                self.given = given;
                self.adopt(plan);
                Ok(())
            }
            Err(error) => {
                self.poses.pop();
                self.poses.extend(replaced);
                debug_assert!(!self.poses.is_empty());
                Err(coded(error))
            }
        }
    }

    /// The state at `step` after `missed` steps without one: the missing steps held at
    /// the last state, the horizon longer by them, and the rest planned again from here.
    fn resume(
        &mut self,
        step: usize,
        state: &DVector<f64>,
        missed: usize,
        moved: Option<(FramesMessage, Vec<Frame>)>,
    ) -> Result<(), ErrorReply> {
        let mut motion = self.replanner.situation().observed.clone();
        let held = motion.last().cloned().unwrap_or_else(|| state.clone());
        motion.resize(step, held);
        motion.push(state.clone());
        let mut horizon = self.horizon();
        if self.service.check_horizon(horizon + missed).is_ok() {
            horizon += missed;
        }
        let mut poses = self.poses.clone();
        if let Some((_, frames)) = &moved {
            poses.retain(|(from, _)| *from < step);
            poses.push((step, frames.clone()));
        }
        let (replanner, plan) = replanner(self.service, &motion, horizon, &poses)?;
        self.replanner = replanner;
        self.poses = poses;
        if let Some((given, _)) = moved {
            self.given = given;
        }
        self.adopt(plan);
        Ok(())
    }

    fn adopt(&mut self, plan: Reproduction) {
        self.shares = plan.plan.shares();
        self.plan = plan;
    }

    fn feedback(&self) -> bool {
        self.service.program.controller.solver == Solver::Riccati && !self.plan.gains.is_empty()
    }

    fn command(
        &self,
        step: usize,
        state: &DVector<f64>,
        replanned: Option<&'static str>,
        missed: usize,
    ) -> Result<Reply, ErrorReply> {
        let program = &self.service.program;
        let command = self.plan.command(program, step, state).map_err(coded)?;
        let first = self.plan.commanded_steps().start;
        let gains = match self.send_gains {
            true => self.plan.gains.get(step - first).map(|gains| GainsReply {
                target: self.plan.targets[step - first].iter().copied().collect(),
                stiffness: rows(&gains.stiffness),
                damping: rows(&gains.damping),
                feedforward: gains.feedforward.iter().copied().collect(),
            }),
            false => None,
        };
        Ok(Reply::Command {
            step,
            reference: command.next.iter().copied().collect(),
            command: command.control.map(|u| u.iter().copied().collect()),
            gains,
            state: self.state_at(step),
            h: self.h_at(step),
            replanned,
            horizon: (missed > 0).then_some(self.horizon()),
        })
    }

    /// The planned state at `step`, 1-based as in a trajectory file.
    fn state_at(&self, step: usize) -> usize {
        self.plan.plan.states.get(step).map_or(0, |state| state + 1)
    }

    fn h_at(&self, step: usize) -> Vec<f64> {
        if step >= self.shares.ncols() {
            return Vec::new();
        }
        self.shares.column(step).iter().copied().collect()
    }
}

fn rows(matrix: &DMatrix<f64>) -> Vec<Vec<f64>> {
    matrix
        .row_iter()
        .map(|row| row.iter().copied().collect())
        .collect()
}

/// A replanner of `motion` under the frames' `poses` over `horizon` steps, and its plan.
fn replanner<'a>(
    service: &'a Service,
    motion: &[DVector<f64>],
    horizon: usize,
    poses: &[(usize, Vec<Frame>)],
) -> Result<(Replanner<'a>, Reproduction), ErrorReply> {
    let situation = situation(motion, horizon, poses);
    Replanner::start(&service.program, &service.model, situation, horizon).map_err(coded)
}

fn coded(error: skill::RunError) -> ErrorReply {
    ErrorReply::coded(&error)
}

/// The situation of `motion` under the frames' `poses` over `horizon` steps: constant
/// frames until one moves, then each frame's pose step by step.
fn situation(motion: &[DVector<f64>], horizon: usize, poses: &[(usize, Vec<Frame>)]) -> Situation {
    let pose_at = |i: usize, t: usize| -> Frame {
        let (_, frames) = poses
            .iter()
            .rev()
            .find(|(from, _)| *from <= t)
            .unwrap_or(&poses[0]);
        frames[i].clone()
    };
    let count = poses[0].1.len();
    let frames = match poses {
        [(_, frames)] => frames.iter().cloned().map(FramePoses::Constant).collect(),
        _ => (0..count)
            .map(|i| FramePoses::Varying((0..horizon).map(|t| pose_at(i, t)).collect()))
            .collect(),
    };
    Situation {
        frames,
        observed: motion.to_vec(),
    }
}
