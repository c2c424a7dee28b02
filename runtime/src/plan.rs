//! What a compiled task executes: the training plan (data, layout, frames, model settings)
//! and the reproduction program (controller). Both are plain, versioned serde types: the
//! compiler writes them from a task file, a Rust user can build them by hand, and
//! `taskc compile --format json` prints them.
//!
//! Defaults live here, in [`ModelPlan::new`] and [`ControllerPlan::new`], and nowhere else.

use std::fmt;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::frames::Pose;
use crate::gmm::{EmSettings, Init};
use crate::hmm::Topology;
use crate::layout::{Layout, Space};

/// The version of the plan format; a plan of another version is refused.
pub const FORMAT_VERSION: u32 = 1;

/// Whether a demonstration trains the model, tests it, or is left out (a task that lists
/// `train` and `test` and not every file).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    Train,
    Test,
    Unused,
}

/// One demonstration file, numbered from 1 in the sorted order of the task's pattern.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemoFile {
    pub number: usize,
    pub path: PathBuf,
    pub role: Role,
    /// Rows of the file (time steps).
    pub rows: usize,
}

/// Where a frame's pose comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "from")]
pub enum FrameSource {
    /// The columns `PREFIX.p.x` .. `PREFIX.q.z` of every demonstration.
    Columns {
        prefix: String,
        varying: bool,
    },
    Pose {
        pose: Pose,
    },
    Identity,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FramePlan {
    pub name: String,
    #[serde(flatten)]
    pub source: FrameSource,
}

/// The demonstration columns of each block, in layout order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Columns {
    pub values: Vec<Vec<String>>,
    /// `None`: the rates are computed by central differences.
    pub rates: Vec<Option<Vec<String>>>,
}

/// The model to learn, with every setting explicit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelPlan {
    pub k: usize,
    pub alpha: f64,
    pub init: InitPlan,
    pub seed: u64,
    pub cov_reg: f64,
    pub min_iter: usize,
    pub max_iter: usize,
    pub tol: f64,
    pub b0: f64,
    pub sweeps: usize,
    pub topology: TopologyPlan,
    /// Steps; `None`: [`crate::hsmm::default_d_max`] of the fitted durations.
    pub d_max: Option<usize>,
    /// Steps added to every duration's standard deviation.
    pub duration_floor: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitPlan {
    Kmeans,
    Kbins,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TopologyPlan {
    LeftRight,
    Ergodic,
}

impl InitPlan {
    /// The name a task file uses.
    pub fn name(self) -> &'static str {
        match self {
            InitPlan::Kmeans => "kmeans",
            InitPlan::Kbins => "kbins",
        }
    }
}

impl TopologyPlan {
    /// The name a task file uses.
    pub fn name(self) -> &'static str {
        match self {
            TopologyPlan::LeftRight => "left_right",
            TopologyPlan::Ergodic => "ergodic",
        }
    }
}

impl ModelPlan {
    /// The defaults for K components: the EM defaults of [`EmSettings::new`], a left-right
    /// topology, durations from the data with a floor of one step.
    pub fn new(k: usize) -> ModelPlan {
        let em = EmSettings::new(k);
        ModelPlan {
            k,
            alpha: em.alpha,
            init: InitPlan::Kmeans,
            seed: em.seed,
            cov_reg: em.cov_reg,
            min_iter: em.min_iter,
            max_iter: em.max_iter,
            tol: em.tol,
            b0: em.b0,
            sweeps: em.sweeps,
            topology: TopologyPlan::LeftRight,
            d_max: None,
            duration_floor: 1.0,
        }
    }

    pub fn em_settings(&self) -> EmSettings {
        EmSettings {
            k: self.k,
            alpha: self.alpha,
            init: match self.init {
                InitPlan::Kmeans => Init::KMeans,
                InitPlan::Kbins => Init::KBins,
            },
            seed: self.seed,
            cov_reg: self.cov_reg,
            min_iter: self.min_iter,
            max_iter: self.max_iter,
            tol: self.tol,
            b0: self.b0,
            sweeps: self.sweeps,
            parallel: false,
        }
    }

    pub fn topology(&self) -> Topology {
        match self.topology {
            TopologyPlan::LeftRight => Topology::LeftRight,
            TopologyPlan::Ergodic => Topology::Ergodic,
        }
    }
}

/// Everything training needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingPlan {
    pub version: u32,
    pub task: String,
    /// Seconds.
    pub dt: f64,
    pub layout: Layout,
    pub frames: Vec<FramePlan>,
    pub columns: Columns,
    pub demonstrations: Vec<DemoFile>,
    pub model: ModelPlan,
}

impl TrainingPlan {
    pub fn numbers(&self, role: Role) -> Vec<usize> {
        self.demonstrations
            .iter()
            .filter(|demo| demo.role == role)
            .map(|demo| demo.number)
            .collect()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Solver {
    Riccati,
    Batch,
    Qp,
}

/// One bound; `None` is no bound on that side.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bound {
    pub min: Option<f64>,
    pub max: Option<f64>,
}

impl Solver {
    /// The name a task file uses.
    pub fn name(self) -> &'static str {
        match self {
            Solver::Riccati => "riccati",
            Solver::Batch => "batch",
            Solver::Qp => "qp",
        }
    }
}

impl Bound {
    pub const FREE: Bound = Bound {
        min: None,
        max: None,
    };

    pub fn pair(self) -> (f64, f64) {
        (
            self.min.unwrap_or(f64::NEG_INFINITY),
            self.max.unwrap_or(f64::INFINITY),
        )
    }
}

/// Box limits per coordinate of the layout's values (n coordinates each), SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LimitsPlan {
    pub position: Vec<Bound>,
    pub velocity: Vec<Bound>,
    pub control: Vec<Bound>,
}

impl LimitsPlan {
    pub fn none(n: usize) -> LimitsPlan {
        LimitsPlan {
            position: vec![Bound::FREE; n],
            velocity: vec![Bound::FREE; n],
            control: vec![Bound::FREE; n],
        }
    }

    pub fn is_empty(&self) -> bool {
        [&self.position, &self.velocity, &self.control]
            .iter()
            .all(|bounds| bounds.iter().all(|b| *b == Bound::FREE))
    }

    pub fn limits(&self) -> crate::lqt::Limits {
        let pairs = |bounds: &[Bound]| bounds.iter().map(|b| b.pair()).collect();
        crate::lqt::Limits {
            position: pairs(&self.position),
            velocity: pairs(&self.velocity),
            control: pairs(&self.control),
        }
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
    pub limits: LimitsPlan,
}

impl ControllerPlan {
    /// The defaults for a layout with `coordinates` values and a horizon: R = 9 I (the
    /// paper's setting), lambda = 2e-3 (the author's code), the Riccati solver, no limits.
    pub fn new(coordinates: usize, horizon: usize) -> ControllerPlan {
        ControllerPlan {
            horizon,
            control_weight: vec![9.0; coordinates],
            q_reg: 2e-3,
            solver: Solver::Riccati,
            limits: LimitsPlan::none(coordinates),
        }
    }
}

/// Everything a reproduction needs besides the trained model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Program {
    pub version: u32,
    pub task: String,
    pub dt: f64,
    pub layout: Layout,
    pub frames: Vec<FramePlan>,
    pub columns: Columns,
    pub controller: ControllerPlan,
    /// The simulator scene the skill can be executed in, when the task has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene: Option<ScenePlan>,
}

/// A scene of the bundled simulator with every parameter settled (metres, radians).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ScenePlan {
    /// The valve of Sec. IV-B (see `sim::valve`).
    Valve {
        center: [f64; 3],
        axis: [f64; 3],
        radius: f64,
        initial_angle: f64,
        goal_angle: f64,
        /// Seed of the random situations of `taskc eval --trials`.
        seed: u64,
    },
    /// The pick-and-place over an obstacle of Sec. IV-C (see `sim::pick_place`).
    PickPlace {
        object: [f64; 3],
        object_yaw: f64,
        /// The centre of the obstacle box's top face, and its size.
        obstacle: [f64; 3],
        obstacle_size: [f64; 3],
        target: [f64; 3],
        seed: u64,
    },
}

impl ScenePlan {
    /// Seed of the random situations of `taskc eval --trials`.
    pub fn seed(&self) -> u64 {
        match self {
            ScenePlan::Valve { seed, .. } | ScenePlan::PickPlace { seed, .. } => *seed,
        }
    }
}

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
            self.task, self.version
        )?;
        writeln!(f, "  dt: {} s", self.dt)?;
        let blocks: Vec<String> = self
            .layout
            .blocks()
            .iter()
            .map(|block| format!("{}: {}", block.name, space_text(block.space)))
            .collect();
        writeln!(
            f,
            "  state: {} with derivative order {} (D = {})",
            blocks.join(", "),
            self.layout.derivatives(),
            self.layout.dim()
        )?;
        for (block, (values, rates)) in self
            .layout
            .blocks()
            .iter()
            .zip(self.columns.values.iter().zip(&self.columns.rates))
        {
            // Without derivatives in the state there are no rates to read or compute.
            let rates = match rates {
                _ if self.layout.derivatives() == 0 => String::new(),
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
        writeln!(f, "  frames: {}", self.frames.len())?;
        for frame in &self.frames {
            let source = match &frame.source {
                FrameSource::Columns { prefix, varying } => {
                    format!(
                        "columns {prefix}.p.x .. {prefix}.q.z{}",
                        if *varying { ", varying per row" } else { "" }
                    )
                }
                FrameSource::Pose { pose } => {
                    format!("constant pose {:?} {:?}", pose.position, pose.quat)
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
            let role = match demo.role {
                Role::Train => "train",
                Role::Test => "test",
                Role::Unused => "unused",
            };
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
        writeln!(
            f,
            "  model: K = {}, alpha = {}, init {} (seed {}), cov_reg {:e}",
            m.k,
            m.alpha,
            m.init.name(),
            m.seed,
            m.cov_reg
        )?;
        writeln!(
            f,
            "    EM: {} to {} iterations, tolerance {:e}; B = {} I, {} sweep(s) per iteration",
            m.min_iter, m.max_iter, m.tol, m.b0, m.sweeps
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
            self.task, self.version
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
            self.dt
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
