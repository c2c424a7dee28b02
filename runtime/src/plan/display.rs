//! How `taskc compile` prints the plans as text.

use std::fmt;

use crate::layout::{Layout, Space};
use crate::plan::{
    Acceleration, BasisUpdate, Bound, FramePlan, FrameSource, Program, Reproduce, Role, ScenePlan,
    Temporal, TrainingPlan,
};

fn space_text(space: Space) -> String {
    match space {
        Space::Euclidean(n) => format!("R{n}"),
        Space::Quaternion => "quat".to_string(),
    }
}

impl fmt::Display for TrainingPlan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "training plan for task `{}` (format {})",
            self.spec.task, self.spec.version
        )?;
        writeln!(f, "  dt: {} s", self.spec.dt)?;
        let blocks: Vec<String> = self
            .spec
            .layout
            .blocks()
            .iter()
            .map(|block| format!("{}: {}", block.name, space_text(block.space)))
            .collect();
        writeln!(
            f,
            "  state: {} with derivative order {} (D = {})",
            blocks.join(", "),
            self.spec.layout.derivatives(),
            self.spec.layout.dim()
        )?;
        for (block, (values, rates)) in self.spec.layout.blocks().iter().zip(
            self.spec
                .columns
                .values
                .iter()
                .zip(&self.spec.columns.rates),
        ) {
            // Without derivatives in the state there are no rates to read or compute.
            let rates = match rates {
                _ if self.spec.layout.derivatives() == 0 => String::new(),
                Some(rates) => format!("; rates {}", rates.join(", ")),
                None => "; rates computed by central differences".to_string(),
            };
            let input = self.spec.inputs.contains(&block.name);
            if input && values.is_empty() {
                writeln!(f, "    {}: input, a clock (row k is k dt)", block.name)?;
                continue;
            }
            writeln!(
                f,
                "    {}: {}columns {}{rates}",
                block.name,
                if input { "input, " } else { "" },
                values.join(", "),
            )?;
        }
        writeln!(f, "  frames: {}", self.spec.frames.len())?;
        for frame in &self.spec.frames {
            writeln!(f, "{}", frame_line(frame, &self.spec.layout))?;
        }
        writeln!(
            f,
            "  demonstrations: {} ({} train, {} test)",
            self.demonstrations.len(),
            self.numbers(Role::Train).len(),
            self.numbers(Role::Test).len()
        )?;
        for demo in &self.demonstrations {
            let role = demo.role.name();
            writeln!(
                f,
                "    {:>3} {:<5} {} rows  {}",
                demo.number,
                role,
                demo.rows,
                demo.path.display()
            )?;
        }
        let m = &self.model;
        let em = &m.em;
        writeln!(
            f,
            "  model: K = {}, alpha = {}, init {} (seed {}), cov_reg {:e}",
            em.k,
            em.alpha,
            em.init.name(),
            em.seed,
            em.cov_reg
        )?;
        writeln!(
            f,
            "    EM: {} to {} iterations, tolerance {:e}{}; B = {} I, {} per iteration",
            em.min_iter,
            em.max_iter,
            em.tol,
            match em.acceleration {
                Acceleration::None => "",
                Acceleration::Squarem => ", SQUAREM near the optimum",
            },
            em.b0,
            match em.update {
                BasisUpdate::Rows => format!("{} sweep(s) over its rows", em.sweeps),
                BasisUpdate::Newton => format!("{} quasi-Newton step(s)", em.sweeps),
            }
        )?;
        let d_max = m
            .d_max
            .map_or("from the durations".to_string(), |d| format!("{d} steps"));
        match self.spec.temporal {
            Temporal::Hsmm => write!(
                f,
                "    HSMM: {}, d_max {}, duration floor {} steps",
                m.topology.name(),
                d_max,
                m.duration_floor
            ),
            Temporal::Hmm => write!(f, "    HMM: {}, no durations", m.topology.name()),
            Temporal::None => write!(f, "    no temporal model: the mixture is the model"),
        }
    }
}

impl fmt::Display for Program {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let c = &self.controller;
        writeln!(
            f,
            "reproduction program for task `{}` (format {})",
            self.spec.task, self.spec.version
        )?;
        if let Some(ScenePlan::Valve {
            center,
            axis,
            radius,
            initial_angle,
            goal_angle,
            seed,
        }) = &self.scene
        {
            writeln!(
                f,
                "  scene: valve at {center:?} m, axis {axis:?}, radius {radius} m, from {} to {} deg, seed {seed}",
                initial_angle.to_degrees(),
                goal_angle.to_degrees()
            )?;
        }
        if let Some(ScenePlan::PickPlace {
            object,
            object_yaw,
            obstacle,
            obstacle_size,
            target,
            seed,
        }) = &self.scene
        {
            writeln!(
                f,
                "  scene: pick_place, object at {object:?} m turned {} deg, obstacle top {obstacle:?} m size {obstacle_size:?} m, target {target:?} m, seed {seed}",
                object_yaw.to_degrees()
            )?;
        }
        let inputs = self.spec.inputs.join(", ");
        match c.reproduce {
            Reproduce::Gmr => {
                return write!(
                    f,
                    "  reproduction: Gaussian mixture regression on {inputs} over {} steps of {} s, no controller",
                    c.horizon, self.spec.dt
                );
            }
            Reproduce::GmrLqt => writeln!(
                f,
                "  reproduction: {} LQT tracking the regression on {inputs} over {} steps of {} s",
                c.solver.name(),
                c.horizon,
                self.spec.dt
            )?,
            Reproduce::Lqt => writeln!(
                f,
                "  controller: {} LQT over {} steps of {} s",
                c.solver.name(),
                c.horizon,
                self.spec.dt
            )?,
        }
        writeln!(
            f,
            "    R = diag({}), Q_t = (Sigma_t + {:e} I)^-1",
            c.control_weight
                .iter()
                .map(|&weight| compact(weight))
                .collect::<Vec<_>>()
                .join(", "),
            c.q_reg
        )?;
        if c.limits.is_empty() {
            write!(f, "    limits: none")
        } else {
            let show = |bounds: &[Bound]| -> String {
                bounds
                    .iter()
                    .map(|b| {
                        format!(
                            "[{}, {}]",
                            b.min.map_or("-inf".into(), |v| v.to_string()),
                            b.max.map_or("inf".into(), |v| v.to_string())
                        )
                    })
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            writeln!(f, "    limits on positions: {}", show(&c.limits.position))?;
            writeln!(f, "    limits on velocities: {}", show(&c.limits.velocity))?;
            write!(f, "    limits on controls: {}", show(&c.limits.control))
        }
    }
}

/// A frame as `compile` prints it: its kind and value, the blocks it acts on and those that
/// pass through it unchanged.
fn frame_line(frame: &FramePlan, layout: &Layout) -> String {
    let kind = frame.kind;
    let source = match &frame.source {
        FrameSource::Columns { varying, .. } => {
            let columns = frame.columns(layout).unwrap_or_default();
            let span = match (columns.first(), columns.last()) {
                (Some(first), Some(last)) => format!("{first} .. {last}"),
                _ => String::new(),
            };
            format!(
                "{} columns {span}{}",
                columns.len(),
                if *varying { ", varying per row" } else { "" }
            )
        }
        FrameSource::Pose { pose } => {
            format!("constant pose {:?} {:?}", pose.position(), pose.quat())
        }
        FrameSource::Pose2 { position, theta } => {
            format!("constant planar pose {position:?}, theta {theta} rad")
        }
        FrameSource::Affine { a, b } => format!("constant A {a:?}, b {b:?}"),
        FrameSource::Identity => return format!("    {}: identity", frame.name),
    };
    let acted = match frame.block_indices(layout) {
        Ok(Some(list)) => list,
        _ => (0..layout.blocks().len())
            .filter(|&i| kind.can_act_on(layout.blocks()[i].space))
            .collect(),
    };
    let names = |pick: &dyn Fn(usize) -> bool| -> Vec<&str> {
        layout
            .blocks()
            .iter()
            .enumerate()
            .filter(|(i, _)| pick(*i))
            .map(|(_, block)| block.name.as_str())
            .collect()
    };
    let acts = names(&|i| acted.contains(&i));
    let passes = names(&|i| !acted.contains(&i));
    let through = if passes.is_empty() {
        String::new()
    } else {
        let verb = if passes.len() == 1 { "passes" } else { "pass" };
        format!("; {} {verb} through (A = I, b = 0)", passes.join(", "))
    };
    format!(
        "    {} ({}): {source}; acts on {}{through}",
        frame.name,
        kind.name(),
        acts.join(", ")
    )
}

/// A number as written when that is short (`9`, `0.1`), else in four significant digits: a
/// computed default weight would otherwise print all seventeen.
fn compact(value: f64) -> String {
    let written = value.to_string();
    if written.len() <= 8 {
        written
    } else {
        format!("{value:.3e}")
    }
}
