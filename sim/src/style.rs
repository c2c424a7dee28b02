//! How a teacher varies its demonstrations: the scripted teacher (a few per cent of timing
//! and two millimetres at the grasp, nearly noise-free) and the human-like one, whose
//! statistics were measured on the paper's kinesthetic valve recordings
//! (`data/baxter_valve`; EXPERIMENTS.md, "The recordings against the teacher").
//!
//! The human-like teacher draws each phase's duration from a log-normal law (durations are
//! positive and their spread grows with them), offsets the grasp from the handle by the
//! recordings' bias and spread in the handle's frame, scatters the via points the hand
//! passes, sometimes stops within the turn and between moves, and records with the
//! recordings' jitter.

use nalgebra::{UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, LogNormal, Normal};

use taskc_runtime::quat;

use crate::arm::Pose;

/// Which teacher demonstrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Teacher {
    /// The recordings' statistics ([`HUMAN`]).
    #[default]
    Human,
    /// Timing within ±15 %, the grasp within ±2 mm and ±2 deg, no noise: the near
    /// noise-free teacher of the first simulated experiments.
    Scripted,
}

/// The scripted teacher's timing spread (fraction of nominal), and its grasp noise (mm and
/// deg per axis, uniform).
pub const SCRIPTED_TIMING: f64 = 0.15;
pub const SCRIPTED_MILLIMETRES: f64 = 2.0;
pub const SCRIPTED_DEGREES: f64 = 2.0;

/// A positive quantity's mean and coefficient of variation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    pub mean: f64,
    pub cv: f64,
}

/// The human-like teacher's statistics. Durations are in seconds of the executed motion;
/// the turn's is a factor of its nominal duration ([`Human::turn_seconds`]), so that a longer
/// turn takes longer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Human {
    pub rest_start: Spread,
    /// The reach and the approach together.
    pub go: Spread,
    /// The stay on the handle before turning it.
    pub grasp: Spread,
    pub turn: Spread,
    /// The turn's nominal duration: seconds, and seconds per half turn.
    pub turn_seconds: [f64; 2],
    /// The stay on the handle after turning it.
    pub hold: Spread,
    /// The release and the return together.
    pub retreat: Spread,
    pub rest_end: Spread,
    /// The grasp point's mean offset from the handle in the handle's frame (m), its
    /// standard deviation per axis (m), the orientation's mean rotation vector and its
    /// standard deviation per axis (rad).
    pub grasp_bias: [f64; 3],
    pub grasp_spread: [f64; 3],
    pub grasp_tilt: [f64; 3],
    pub grasp_turn: f64,
    /// The standard deviation per axis of the via points the hand passes (m).
    pub via: f64,
    /// How often the hand stops between the reach and the approach, within the turn, and
    /// between the release and the return; how long a stop within the turn lasts (s,
    /// uniform between the two).
    pub stop_go: f64,
    pub stop_turn: f64,
    pub stop_retreat: f64,
    pub turn_stop_seconds: [f64; 2],
    /// The recording's noise per axis: position (m) and orientation (rad) while the teacher
    /// holds the arm, and the fraction of it in the rests before and after.
    pub jitter_position: f64,
    pub jitter_rotation: f64,
    pub jitter_at_rest: f64,
}

/// A grasp further than this from the handle (m) is drawn again: a person who misses the
/// handle by more does not count it as a demonstration (the scene grasps within 2 cm).
pub const MAX_GRASP_OFFSET: f64 = 0.015;

/// The human-like teacher, calibrated on `data/baxter_valve` so that the label-free
/// measurement of its demonstrations gives the recordings' numbers (EXPERIMENTS.md shows
/// both side by side). The durations of the rests, the grasp and the hold are shorter than
/// the measured phases, which also take in the slow ends of the moves around them.
pub const HUMAN: Human = Human {
    rest_start: Spread {
        mean: 1.05,
        cv: 0.15,
    },
    go: Spread {
        mean: 5.85,
        cv: 0.26,
    },
    grasp: Spread {
        mean: 0.42,
        cv: 1.1,
    },
    turn: Spread {
        mean: 1.0,
        cv: 0.12,
    },
    turn_seconds: [2.0, 6.85],
    hold: Spread {
        mean: 0.37,
        cv: 0.2,
    },
    retreat: Spread {
        mean: 4.85,
        cv: 0.05,
    },
    rest_end: Spread {
        mean: 1.45,
        cv: 0.34,
    },
    grasp_bias: [0.0011, -0.0051, 0.0007],
    grasp_spread: [0.0064, 0.0030, 0.0029],
    grasp_tilt: [0.028, -0.018, 0.034],
    grasp_turn: 0.025,
    via: 0.012,
    stop_go: 0.125,
    stop_turn: 0.375,
    stop_retreat: 0.5,
    turn_stop_seconds: [0.2, 0.7],
    jitter_position: 0.00051,
    jitter_rotation: 0.00105,
    jitter_at_rest: 0.75,
};

/// The random draws of one demonstration, from its own stream.
pub struct Draw {
    rng: ChaCha8Rng,
}

impl Draw {
    pub fn new(seed: u64) -> Draw {
        Draw {
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// A log-normal draw with this mean and coefficient of variation (the mean itself when
    /// the spread is 0).
    pub fn duration(&mut self, spread: &Spread) -> f64 {
        match LogNormal::from_mean_cv(spread.mean, spread.cv) {
            Ok(law) if spread.cv > 0.0 => law.sample(&mut self.rng),
            _ => spread.mean,
        }
    }

    /// A normal draw of mean 0.
    pub fn normal(&mut self, deviation: f64) -> f64 {
        match Normal::new(0.0, deviation) {
            Ok(law) if deviation > 0.0 => law.sample(&mut self.rng),
            _ => 0.0,
        }
    }

    /// Three independent normal draws of mean 0.
    pub fn normal3(&mut self, deviation: f64) -> Vector3<f64> {
        Vector3::from_fn(|_, _| self.normal(deviation))
    }

    pub fn chance(&mut self, probability: f64) -> bool {
        self.rng.random_bool(probability.clamp(0.0, 1.0))
    }

    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        if high > low {
            self.rng.random_range(low..high)
        } else {
            low
        }
    }

    pub fn uniform_of(&mut self, range: [f64; 2]) -> f64 {
        self.uniform(range[0], range[1])
    }

    /// The grasp's offset (m) and rotation vector (rad) in the handle's frame: the bias plus
    /// a normal spread per axis, drawn again while further than [`MAX_GRASP_OFFSET`].
    pub fn grasp(&mut self, human: &Human) -> (Vector3<f64>, Vector3<f64>) {
        let bias = Vector3::from(human.grasp_bias);
        let position = loop {
            let spread = Vector3::from_fn(|i, _| self.normal(human.grasp_spread[i]));
            let offset = bias + spread;
            if offset.norm() <= MAX_GRASP_OFFSET {
                break offset;
            }
        };
        let rotation = Vector3::from(human.grasp_tilt) + self.normal3(human.grasp_turn);
        (position, rotation)
    }
}

/// The noise a recording adds to every row's pose: independent normal draws per axis of
/// the position and of a small rotation, from the stream `seed`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jitter {
    pub position: f64,
    pub rotation: f64,
    /// The fraction of it in the rests.
    pub at_rest: f64,
    pub seed: u64,
}

impl Jitter {
    pub fn none() -> Jitter {
        Jitter {
            position: 0.0,
            rotation: 0.0,
            at_rest: 1.0,
            seed: 0,
        }
    }

    /// The human-like teacher's, its stream apart from the demonstration's other draws.
    pub fn human(seed: u64, human: &Human) -> Jitter {
        Jitter {
            position: human.jitter_position,
            rotation: human.jitter_rotation,
            at_rest: human.jitter_at_rest,
            seed: seed ^ 0x6a17_7e42_0bad_cafe,
        }
    }

    /// `poses` with the noise added, less where `resting` (unchanged when there is none).
    /// The recordings are quieter in their rests (0.47 mm against 0.63 mm in the holds):
    /// nobody holds the arm there.
    pub fn apply(&self, poses: &mut [Pose], resting: &[bool]) {
        if self.position == 0.0 && self.rotation == 0.0 {
            return;
        }
        let mut draw = Draw::new(self.seed);
        for (k, pose) in poses.iter_mut().enumerate() {
            let scale = if resting.get(k).copied().unwrap_or(false) {
                self.at_rest
            } else {
                1.0
            };
            pose.position += draw.normal3(self.position * scale);
            let turn = UnitQuaternion::from_scaled_axis(draw.normal3(self.rotation * scale));
            pose.orientation = quat::multiply(pose.orientation, quat::from_unit(&turn));
        }
    }
}
