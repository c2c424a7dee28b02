//! How `taskc compile` prints the plans as text.

use std::fmt;

use crate::layout::Space;
use crate::plan::{Bound, FrameSource, Program, Role, ScenePlan, TrainingPlan};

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
            writeln!(
                f,
                "    {}: columns {}{rates}",
                block.name,
                values.join(", "),
            )?;
        }
        writeln!(f, "  frames: {}", self.spec.frames.len())?;
        for frame in &self.spec.frames {
            let source = match &frame.source {
                FrameSource::Columns { prefix, varying } => {
                    format!(
                        "columns {prefix}.p.x .. {prefix}.q.z{}",
                        if *varying { ", varying per row" } else { "" }
                    )
                }
                FrameSource::Pose { pose } => {
                    format!("constant pose {:?} {:?}", pose.position(), pose.quat())
                }
                FrameSource::Identity => "identity".to_string(),
            };
            writeln!(f, "    {}: {}", frame.name, source)?;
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
            "    EM: {} to {} iterations, tolerance {:e}; B = {} I, {} sweep(s) per iteration",
            em.min_iter, em.max_iter, em.tol, em.b0, em.sweeps
        )?;
        let d_max = m
            .d_max
            .map_or("from the durations".to_string(), |d| format!("{d} steps"));
        write!(
            f,
            "    HSMM: {}, d_max {}, duration floor {} steps",
            m.topology.name(),
            d_max,
            m.duration_floor
        )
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
        writeln!(
            f,
            "  controller: {} LQT over {} steps of {} s",
            c.solver.name(),
            c.horizon,
            self.spec.dt
        )?;
        writeln!(
            f,
            "    R = diag({}), Q_t = (Sigma_t + {:e} I)^-1",
            c.control_weight
                .iter()
                .map(f64::to_string)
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
