//! The simulator scene a program can be executed in. The simulator (`taskc-sim`) owns what
//! a scene does and its defaults; the plan only carries the settled parameters.

use serde::{Deserialize, Serialize};

/// A scene of the bundled simulator with every parameter settled (metres, radians).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ScenePlan {
    /// The valve of Sec. IV-B.
    Valve {
        center: [f64; 3],
        axis: [f64; 3],
        radius: f64,
        initial_angle: f64,
        goal_angle: f64,
        /// Seed of the random situations of `taskc eval --trials`.
        seed: u64,
    },
    /// The pick-and-place over an obstacle of Sec. IV-C.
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
