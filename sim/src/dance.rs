//! A stand-in for the paper's whole-body recording: a dancing humanoid skeleton.
//!
//! The paper (Tanwani & Calinon, RA-L 2016, Sec. IV-A) learns a "chicken dance" from the CMU
//! motion-capture database: time plus the 3-D positions of 31 joints (D = 94), about 500
//! datapoints, performed by two subjects. That recording is not bundled, so this module
//! generates data with the properties the experiment relies on:
//!
//! - **the same layout**: the 31 joints of the CMU ASF skeleton, in its order, so that a task
//!   file written for the recording reads this data unchanged;
//! - **rigid bodies**: positions come from forward kinematics down the skeleton, so every bone
//!   keeps its length at every step, as a marker-based recording does;
//! - **few degrees of freedom in many coordinates**: every joint angle is a fixed linear mix of
//!   a few latent oscillators (synergies), so the 93 position coordinates move in a
//!   low-dimensional subspace. That shared structure is what the semi-tied model exploits: its
//!   components share one basis of directions and differ only in their scales along it;
//! - **two subjects, one dance**: the subjects differ in bone lengths and a little in timing
//!   but perform the same choreography from the same seed, so their recordings correlate.
//!
//! Plain random mixtures of oscillators ([`taskc_runtime::synthetic::latent_motion`]) have the low
//! dimension but not the geometry: nothing keeps a hand at arm's length from its shoulder.
//!
//! # Conventions
//!
//! World frame: x forward, y to the subject's left, z up, metres, ground at z = 0. The position
//! of a joint is the far end of its bone (the `lhumerus` position is the left elbow); the
//! root's is the centre of the pelvis. A joint's rotation turns its own bone, and everything
//! below it, about the near end of the bone: its world rotation is its parent's times its own
//! local rotation, `Rz(yaw) Ry(pitch) Rx(roll)`. With bones pointing down, a positive roll
//! swings a bone towards +y (left), a positive pitch swings it backwards (-x).
//!
//! # The dance
//!
//! Five synergies `s_k(τ) = sin(2π f_k τ + φ_k)`, with frequencies between 0.5 and 2 Hz and
//! phases drawn from a `ChaCha8Rng` seeded with the seed, drive five choreographed moves:
//! flapping wings (elbows out and in), the tail wiggle (hips sway), knee bends (with the root
//! bobbing), the beak (wrists and fingers), and the chicken's head bob. Each move's activation is
//! a mix of all five synergies, led by its own (mixing weights drawn from the same generator,
//! normalised so that an activation stays within [-1, 1]); each joint angle is a constant dance
//! posture (hands tucked at the shoulders, knees a little bent) plus the sum of the moves'
//! activations times their amounts, a few tenths of a radian. Millimetre noise is added last.

use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, Rotation3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

/// Number of joints of the skeleton.
pub const JOINTS: usize = 31;

/// Rows of a dance: time, then x, y, z of every joint (D = 94, as in the paper).
pub const ROWS: usize = 1 + 3 * JOINTS;

/// The most steps a dance may have. The dance lasts about 11 s whatever the number of steps,
/// so this is a sampling rate of 9 kHz, far above any capture system's, and a 75 MB matrix.
pub const MAX_STEPS: usize = 100_000;

/// Duration of the dance at the reference tempo, in seconds (the paper's recording: about 500
/// datapoints over about 11 s).
pub const DURATION: f64 = 11.0;

/// Number of latent oscillators.
pub const SYNERGIES: usize = 5;

/// Standard deviation of the noise [`dance`] adds to every coordinate, in metres.
pub const NOISE: f64 = 1e-3;

/// Which subject measurement scales a bone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    /// The root has no bone.
    Root,
    Legs,
    /// Spine, neck, head and clavicles.
    Torso,
    /// Upper arms, forearms and hands.
    Arms,
}

/// One bone of the skeleton: it starts at its parent's position and ends at its joint's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bone {
    pub name: &'static str,
    /// Index of the parent joint in [`SKELETON`]; always before this one. `None` for the root.
    pub parent: Option<usize>,
    /// Unit direction of the bone in its parent's frame, in the rest pose.
    pub direction: [f64; 3],
    /// Length in metres, before the subject's scale.
    pub length: f64,
    pub group: Group,
}

const fn bone(
    name: &'static str,
    parent: usize,
    direction: [f64; 3],
    length: f64,
    group: Group,
) -> Bone {
    Bone {
        name,
        parent: Some(parent),
        direction,
        length,
        group,
    }
}

const ROOT: usize = 0;
const LHIPJOINT: usize = 1;
const LFEMUR: usize = 2;
const LTIBIA: usize = 3;
const LFOOT: usize = 4;
const RHIPJOINT: usize = 6;
const RFEMUR: usize = 7;
const RTIBIA: usize = 8;
const RFOOT: usize = 9;
const LOWERBACK: usize = 11;
const UPPERBACK: usize = 12;
const THORAX: usize = 13;
const LOWERNECK: usize = 14;
const UPPERNECK: usize = 15;
const HEAD: usize = 16;
const LCLAVICLE: usize = 17;
const LHUMERUS: usize = 18;
const LRADIUS: usize = 19;
const LWRIST: usize = 20;
const LHAND: usize = 21;
const LFINGERS: usize = 22;
const LTHUMB: usize = 23;
const RCLAVICLE: usize = 24;
const RHUMERUS: usize = 25;
const RRADIUS: usize = 26;
const RWRIST: usize = 27;
const RHAND: usize = 28;
const RFINGERS: usize = 29;
const RTHUMB: usize = 30;

/// The 31 joints of the CMU ASF skeleton, in its order, in the rest pose (standing, arms
/// down). The lengths are our own, for a person of about 1.75 m: hip centres 18 cm apart, leg
/// 0.93 m from hip to ankle, ankle 8 cm above the ground, shoulders 36 cm apart, upper arm
/// 30 cm, forearm 25 cm. With unit scales the pelvis stands 1 m above the ground.
pub const SKELETON: [Bone; JOINTS] = [
    Bone {
        name: "root",
        parent: None,
        direction: [0.0, 0.0, 0.0],
        length: 0.0,
        group: Group::Root,
    },
    bone("lhipjoint", ROOT, [0.0, 0.8, -0.6], 0.11, Group::Legs),
    bone("lfemur", LHIPJOINT, [0.0, 0.0, -1.0], 0.43, Group::Legs),
    bone("ltibia", LFEMUR, [0.0, 0.0, -1.0], 0.42, Group::Legs),
    bone("lfoot", LTIBIA, [0.8, 0.0, -0.6], 0.14, Group::Legs),
    bone("ltoes", LFOOT, [1.0, 0.0, 0.0], 0.05, Group::Legs),
    bone("rhipjoint", ROOT, [0.0, -0.8, -0.6], 0.11, Group::Legs),
    bone("rfemur", RHIPJOINT, [0.0, 0.0, -1.0], 0.43, Group::Legs),
    bone("rtibia", RFEMUR, [0.0, 0.0, -1.0], 0.42, Group::Legs),
    bone("rfoot", RTIBIA, [0.8, 0.0, -0.6], 0.14, Group::Legs),
    bone("rtoes", RFOOT, [1.0, 0.0, 0.0], 0.05, Group::Legs),
    bone("lowerback", ROOT, [0.0, 0.0, 1.0], 0.12, Group::Torso),
    bone("upperback", LOWERBACK, [0.0, 0.0, 1.0], 0.12, Group::Torso),
    bone("thorax", UPPERBACK, [0.0, 0.0, 1.0], 0.12, Group::Torso),
    bone("lowerneck", THORAX, [0.0, 0.0, 1.0], 0.08, Group::Torso),
    bone("upperneck", LOWERNECK, [0.0, 0.0, 1.0], 0.07, Group::Torso),
    bone("head", UPPERNECK, [0.0, 0.0, 1.0], 0.12, Group::Torso),
    bone("lclavicle", THORAX, [0.0, 0.96, 0.28], 0.19, Group::Torso),
    bone("lhumerus", LCLAVICLE, [0.0, 0.0, -1.0], 0.30, Group::Arms),
    bone("lradius", LHUMERUS, [0.0, 0.0, -1.0], 0.25, Group::Arms),
    bone("lwrist", LRADIUS, [0.0, 0.0, -1.0], 0.03, Group::Arms),
    bone("lhand", LWRIST, [0.0, 0.0, -1.0], 0.08, Group::Arms),
    bone("lfingers", LHAND, [0.0, 0.0, -1.0], 0.06, Group::Arms),
    bone("lthumb", LWRIST, [0.6, 0.0, -0.8], 0.05, Group::Arms),
    bone("rclavicle", THORAX, [0.0, -0.96, 0.28], 0.19, Group::Torso),
    bone("rhumerus", RCLAVICLE, [0.0, 0.0, -1.0], 0.30, Group::Arms),
    bone("rradius", RHUMERUS, [0.0, 0.0, -1.0], 0.25, Group::Arms),
    bone("rwrist", RRADIUS, [0.0, 0.0, -1.0], 0.03, Group::Arms),
    bone("rhand", RWRIST, [0.0, 0.0, -1.0], 0.08, Group::Arms),
    bone("rfingers", RHAND, [0.0, 0.0, -1.0], 0.06, Group::Arms),
    bone("rthumb", RWRIST, [0.6, 0.0, -0.8], 0.05, Group::Arms),
];

/// The index of a joint in [`SKELETON`] (and in the data: its x is row `1 + 3 * index`).
pub fn joint_index(name: &str) -> Option<usize> {
    SKELETON.iter().position(|bone| bone.name == name)
}

/// A performer: body proportions and timing.
#[derive(Debug, Clone, PartialEq)]
pub struct Subject {
    /// Also chooses the subject's own stream of noise, so that two subjects dancing from the
    /// same seed perform the same dance with independent noise.
    pub name: String,
    /// Scale of the leg bones (and of the root's height and sway).
    pub legs: f64,
    /// Scale of the spine, neck, head and clavicles.
    pub torso: f64,
    /// Scale of the upper arms, forearms and hands.
    pub arms: f64,
    /// Speed relative to the reference performance: at tempo 1.1 the dance is 10 % faster and
    /// lasts `DURATION / 1.1` seconds.
    pub tempo: f64,
    /// How far the subject is ahead of the reference performance in the middle of the dance,
    /// in seconds of the reference (negative: behind). Start and end stay in step.
    pub lead: f64,
}

/// Accepted range of the body scales and the tempo.
const SCALE_RANGE: (f64, f64) = (0.5, 2.0);

/// Largest accepted |lead|, in seconds; the warp of time stays monotone up to `DURATION / π`.
const MAX_LEAD: f64 = 1.0;

impl Subject {
    /// A tall subject (about 1.82 m), at a slightly slow tempo.
    pub fn first() -> Subject {
        Subject {
            name: "first".to_string(),
            legs: 1.06,
            torso: 1.04,
            arms: 1.02,
            tempo: 0.96,
            lead: 0.03,
        }
    }

    /// A shorter subject (about 1.63 m) whose arms are long for their height, a little faster.
    pub fn second() -> Subject {
        Subject {
            name: "second".to_string(),
            legs: 0.92,
            torso: 0.94,
            arms: 0.99,
            tempo: 1.06,
            lead: -0.03,
        }
    }

    /// The scale of a group of bones (1 for the root).
    pub fn scale(&self, group: Group) -> f64 {
        match group {
            Group::Root => 1.0,
            Group::Legs => self.legs,
            Group::Torso => self.torso,
            Group::Arms => self.arms,
        }
    }

    fn validate(&self) -> Result<(), DanceError> {
        let measures = [
            ("legs", self.legs),
            ("torso", self.torso),
            ("arms", self.arms),
            ("tempo", self.tempo),
        ];
        for (what, value) in measures {
            if !(SCALE_RANGE.0..=SCALE_RANGE.1).contains(&value) {
                return Err(DanceError::Measure {
                    subject: self.name.clone(),
                    what,
                    value,
                });
            }
        }
        if !(-MAX_LEAD..=MAX_LEAD).contains(&self.lead) {
            return Err(DanceError::Lead {
                subject: self.name.clone(),
                value: self.lead,
            });
        }
        Ok(())
    }
}

/// The most takes [`Subject::take`] gives a subject.
pub const MAX_TAKES: usize = 20;

/// How much a take's timing differs from the next (seconds of lead in the middle of the
/// dance): a person repeating a dance keeps its moves but not its timing, by a tenth of a
/// second or so.
pub const TAKE_LEAD: f64 = 0.1;

impl Subject {
    /// The subject's `take`-th performance (1-based) of the same dance: take 1 is the subject
    /// itself; take n has its own noise (its name differs) and is ahead of or behind take 1
    /// by `TAKE_LEAD` times `1, -1, 2, -2, ...` in the middle of the dance. Start, end, body
    /// and tempo stay those of the subject, so every take has the same time stamps.
    pub fn take(&self, take: usize) -> Result<Subject, DanceError> {
        if !(1..=MAX_TAKES).contains(&take) {
            return Err(DanceError::Take(take));
        }
        if take == 1 {
            return Ok(self.clone());
        }
        let step = (take / 2) as f64;
        let sign = if take.is_multiple_of(2) { 1.0 } else { -1.0 };
        let subject = Subject {
            name: format!("{} take {take}", self.name),
            lead: self.lead + sign * step * TAKE_LEAD,
            ..self.clone()
        };
        subject.validate()?;
        Ok(subject)
    }
}

/// The two subjects of the paper's recording: [`Subject::first`] and [`Subject::second`].
pub fn subjects() -> [Subject; 2] {
    [Subject::first(), Subject::second()]
}

/// Why no dance was generated or written.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DanceError {
    /// `dance(&Subject::first(), 1, 0)`
    #[error("a dance needs at least 2 steps, not {0}")]
    TooFewSteps(usize),
    /// `dance(&Subject::first(), 200_000, 0)`
    #[error("a dance may have at most {MAX_STEPS} steps, not {0}: it lasts about 11 s anyway")]
    TooManySteps(usize),
    /// A subject with `legs: 0.0` or `tempo: f64::NAN`.
    #[error(
        "subject `{subject}`: {what} must be a number from {} to {}, not {value}",
        SCALE_RANGE.0,
        SCALE_RANGE.1
    )]
    Measure {
        subject: String,
        what: &'static str,
        value: f64,
    },
    /// A subject with `lead: 5.0`.
    #[error("subject `{subject}`: the lead must be at most {MAX_LEAD} s either way, not {value}")]
    Lead { subject: String, value: f64 },
    /// `Subject::first().take(0)`
    #[error("a take is numbered from 1 to {MAX_TAKES}, not {0}")]
    Take(usize),
    /// `to_csv_rounded(&data, 0)`
    #[error("a dance is written with 1 to 17 decimals, not {0}")]
    Decimals(usize),
    /// `write_csv` of a matrix with 3 rows.
    #[error("a dance has {ROWS} rows (time, then x, y, z of {JOINTS} joints), not {0}")]
    Rows(usize),
    /// `write_csv` of a matrix holding a NaN.
    #[error("the value in row {row}, step {step} is not finite; it would not read back as data")]
    NotFinite { row: usize, step: usize },
    /// `write_csv` into a directory that does not exist.
    #[error("cannot write {}: {reason}", path.display())]
    Unwritable { path: PathBuf, reason: String },
}

/// The whole-body dance of `subject`, deterministic from `seed`: [`ROWS`] x `steps`, row 0
/// the time in seconds from 0 to `DURATION / tempo`, then the x, y, z of every joint in the
/// order of [`SKELETON`], in metres, with [`NOISE`] (1 mm) of noise on every coordinate.
///
/// The same seed gives every subject the same dance; see [`dance_exact`] for the motion
/// without noise.
pub fn dance(subject: &Subject, steps: usize, seed: u64) -> Result<DMatrix<f64>, DanceError> {
    let mut data = dance_exact(subject, steps, seed)?;
    add_noise(&mut data, &mut noise_generator(subject, seed));
    Ok(data)
}

/// [`dance`] without the noise: the exact forward kinematics, in which the distance between
/// every joint and its parent is the subject's scaled bone length to rounding error. Adding
/// the noise to it gives [`dance`] bit for bit.
pub fn dance_exact(subject: &Subject, steps: usize, seed: u64) -> Result<DMatrix<f64>, DanceError> {
    check_steps(steps)?;
    subject.validate()?;
    let choreography = Choreography::draw(&mut ChaCha8Rng::seed_from_u64(seed));
    let lengths = scaled_lengths(subject);
    let height = standing_height(&lengths);
    let mut data = DMatrix::zeros(ROWS, steps);
    for step in 0..steps {
        let progress = step as f64 / (steps - 1) as f64;
        data[(0, step)] = DURATION * progress / subject.tempo;
        let dance_time =
            DURATION * progress + subject.lead * (std::f64::consts::PI * progress).sin();
        let pose = choreography.pose(dance_time, subject.legs);
        let positions = forward_kinematics(&pose, &lengths, height);
        for (joint, position) in positions.iter().enumerate() {
            for axis in 0..3 {
                data[(1 + 3 * joint + axis, step)] = position[axis];
            }
        }
    }
    Ok(data)
}

fn check_steps(steps: usize) -> Result<(), DanceError> {
    if steps < 2 {
        return Err(DanceError::TooFewSteps(steps));
    }
    if steps > MAX_STEPS {
        return Err(DanceError::TooManySteps(steps));
    }
    Ok(())
}

/// The column names of a dance: `t`, then `<joint>.x`, `<joint>.y`, `<joint>.z`.
pub fn column_names() -> Vec<String> {
    let mut names = vec!["t".to_string()];
    for bone in &SKELETON {
        for axis in ["x", "y", "z"] {
            names.push(format!("{}.{axis}", bone.name));
        }
    }
    names
}

/// Writes a dance as CSV (see [`taskc_runtime::output::write`]): the header of
/// [`column_names`], then one row per step. Values are written in Rust's shortest form that
/// reads back to the same `f64`, so reading the file gives the matrix bit for bit.
pub fn write_csv(path: &Path, data: &DMatrix<f64>) -> Result<(), DanceError> {
    let text = to_csv(data)?;
    taskc_runtime::output::write(path, text.as_bytes()).map_err(|error| DanceError::Unwritable {
        path: path.to_path_buf(),
        reason: error.reason,
    })
}

/// A dance as the text [`write_csv`] writes.
pub fn to_csv(data: &DMatrix<f64>) -> Result<String, DanceError> {
    write_text(data, &|value, text| text.push_str(&value.to_string()))
}

/// [`to_csv`] with every value rounded to `decimals` places (1 to 17): 4 places are a tenth
/// of a millimetre, a tenth of the noise, and make the file less than half as long.
pub fn to_csv_rounded(data: &DMatrix<f64>, decimals: usize) -> Result<String, DanceError> {
    if !(1..=17).contains(&decimals) {
        return Err(DanceError::Decimals(decimals));
    }
    write_text(data, &|value, text| {
        let written = format!("{value:.decimals$}");
        // `-0.0000` reads back as 0; writing it so keeps one spelling per value.
        if written
            .trim_start_matches('-')
            .bytes()
            .all(|b| b == b'0' || b == b'.')
        {
            text.push_str(&written.replace('-', ""));
        } else {
            text.push_str(&written);
        }
    })
}

fn write_text(
    data: &DMatrix<f64>,
    write_value: &dyn Fn(f64, &mut String),
) -> Result<String, DanceError> {
    if data.nrows() != ROWS {
        return Err(DanceError::Rows(data.nrows()));
    }
    let mut text = column_names().join(",");
    text.push('\n');
    for step in 0..data.ncols() {
        for row in 0..ROWS {
            let value = data[(row, step)];
            if !value.is_finite() {
                return Err(DanceError::NotFinite { row, step });
            }
            if row > 0 {
                text.push(',');
            }
            write_value(value, &mut text);
        }
        text.push('\n');
    }
    Ok(text)
}

/// What a choreographed move turns: a joint's Euler angle (radians) or the root's position
/// (metres, scaled by the subject's legs).
#[derive(Debug, Clone, Copy)]
enum Axis {
    Roll,
    Pitch,
    Yaw,
    /// The root's position to the left.
    Side,
    /// The root's position upwards.
    Up,
}

/// `amount` of `axis` of `joint`.
#[derive(Debug, Clone, Copy)]
struct Target {
    joint: usize,
    axis: Axis,
    amount: f64,
}

const fn target(joint: usize, axis: Axis, amount: f64) -> Target {
    Target {
        joint,
        axis,
        amount,
    }
}

/// A choreographed move: the joint axes it turns at full activation, and the synergy that
/// leads its activation.
struct Move {
    lead: usize,
    targets: &'static [Target],
}

/// The constant dance posture about the rest pose: knees a little bent with the feet flat,
/// elbows out and bent so that the hands are tucked in front of the shoulders.
const POSTURE: &[Target] = &[
    target(LFEMUR, Axis::Pitch, -0.2),
    target(RFEMUR, Axis::Pitch, -0.2),
    target(LTIBIA, Axis::Pitch, 0.4),
    target(RTIBIA, Axis::Pitch, 0.4),
    target(LFOOT, Axis::Pitch, -0.2),
    target(RFOOT, Axis::Pitch, -0.2),
    target(LHUMERUS, Axis::Roll, 0.35),
    target(RHUMERUS, Axis::Roll, -0.35),
    target(LHUMERUS, Axis::Pitch, 0.2),
    target(RHUMERUS, Axis::Pitch, 0.2),
    target(LRADIUS, Axis::Pitch, -2.3),
    target(RRADIUS, Axis::Pitch, -2.3),
    target(LWRIST, Axis::Pitch, -0.4),
    target(RWRIST, Axis::Pitch, -0.4),
];

/// The five moves of the chicken dance, each led by its own synergy.
const MOVES: [Move; SYNERGIES] = [
    // Wings: the elbows flap out and in, the elbows open a little as they rise.
    Move {
        lead: 0,
        targets: &[
            target(LHUMERUS, Axis::Roll, 0.35),
            target(RHUMERUS, Axis::Roll, -0.35),
            target(LCLAVICLE, Axis::Roll, 0.05),
            target(RCLAVICLE, Axis::Roll, -0.05),
            target(LRADIUS, Axis::Pitch, 0.15),
            target(RRADIUS, Axis::Pitch, 0.15),
        ],
    },
    // Tail feathers: the pelvis rolls and turns, the root sways, the spine and thighs
    // compensate so that the chest and the feet stay roughly in place.
    Move {
        lead: 1,
        targets: &[
            target(ROOT, Axis::Roll, 0.10),
            target(ROOT, Axis::Yaw, 0.12),
            target(ROOT, Axis::Side, 0.03),
            target(LOWERBACK, Axis::Roll, -0.06),
            target(UPPERBACK, Axis::Roll, -0.03),
            target(LFEMUR, Axis::Roll, -0.08),
            target(RFEMUR, Axis::Roll, -0.08),
        ],
    },
    // Knee bends: thighs forward, shins back, feet kept flat, the root bobs and the trunk
    // leans forward a little.
    Move {
        lead: 2,
        targets: &[
            target(LFEMUR, Axis::Pitch, -0.15),
            target(RFEMUR, Axis::Pitch, -0.15),
            target(LTIBIA, Axis::Pitch, 0.3),
            target(RTIBIA, Axis::Pitch, 0.3),
            target(LFOOT, Axis::Pitch, -0.15),
            target(RFOOT, Axis::Pitch, -0.15),
            target(ROOT, Axis::Up, -0.025),
            target(LOWERBACK, Axis::Pitch, 0.1),
        ],
    },
    // The beak: wrists and fingers snap, thumbs against them, forearms twist.
    Move {
        lead: 3,
        targets: &[
            target(LWRIST, Axis::Pitch, 0.3),
            target(RWRIST, Axis::Pitch, 0.3),
            target(LHAND, Axis::Pitch, 0.2),
            target(RHAND, Axis::Pitch, 0.2),
            target(LFINGERS, Axis::Pitch, 0.4),
            target(RFINGERS, Axis::Pitch, 0.4),
            target(LTHUMB, Axis::Pitch, -0.3),
            target(RTHUMB, Axis::Pitch, -0.3),
            target(LRADIUS, Axis::Yaw, 0.2),
            target(RRADIUS, Axis::Yaw, -0.2),
        ],
    },
    // The chicken's head bob, with a little of the chest.
    Move {
        lead: 4,
        targets: &[
            target(LOWERNECK, Axis::Pitch, 0.12),
            target(UPPERNECK, Axis::Pitch, 0.08),
            target(HEAD, Axis::Pitch, 0.06),
            target(UPPERBACK, Axis::Pitch, 0.04),
            target(THORAX, Axis::Yaw, 0.05),
        ],
    },
];

/// The joint angles and root offset at one instant.
struct Pose {
    /// Roll, pitch and yaw of every joint.
    angles: [[f64; 3]; JOINTS],
    /// The root's offset from its standing position, in metres.
    root_offset: Vector3<f64>,
}

impl Pose {
    fn posture() -> Pose {
        let mut pose = Pose {
            angles: [[0.0; 3]; JOINTS],
            root_offset: Vector3::zeros(),
        };
        for target in POSTURE {
            pose.apply(target, 1.0, 1.0);
        }
        pose
    }

    /// Adds `activation` times the target's amount; root translations are scaled by `legs`.
    fn apply(&mut self, target: &Target, activation: f64, legs: f64) {
        let amount = activation * target.amount;
        let angles = &mut self.angles[target.joint];
        match target.axis {
            Axis::Roll => angles[0] += amount,
            Axis::Pitch => angles[1] += amount,
            Axis::Yaw => angles[2] += amount,
            Axis::Side => self.root_offset.y += amount * legs,
            Axis::Up => self.root_offset.z += amount * legs,
        }
    }
}

/// One latent oscillator, `sin(2π frequency τ + phase)`.
#[derive(Debug, Clone, Copy)]
struct Synergy {
    frequency: f64,
    phase: f64,
}

/// Everything the seed decides: the synergies and how each move mixes them.
struct Choreography {
    synergies: [Synergy; SYNERGIES],
    /// `weights[move][synergy]`, absolute values summing to 1.
    weights: [[f64; SYNERGIES]; SYNERGIES],
}

impl Choreography {
    fn draw(rng: &mut ChaCha8Rng) -> Choreography {
        let synergies = std::array::from_fn(|_| Synergy {
            frequency: rng.random_range(0.5..2.0),
            phase: rng.random_range(0.0..std::f64::consts::TAU),
        });
        let weights = std::array::from_fn(|index| mixing_weights(rng, MOVES[index].lead));
        Choreography { synergies, weights }
    }

    fn pose(&self, dance_time: f64, legs: f64) -> Pose {
        let signals: [f64; SYNERGIES] = std::array::from_fn(|k| {
            let synergy = self.synergies[k];
            (std::f64::consts::TAU * synergy.frequency * dance_time + synergy.phase).sin()
        });
        let mut pose = Pose::posture();
        for (dance_move, weights) in MOVES.iter().zip(&self.weights) {
            let activation: f64 = weights.iter().zip(&signals).map(|(w, s)| w * s).sum();
            for target in dance_move.targets {
                pose.apply(target, activation, legs);
            }
        }
        pose
    }
}

/// A move's mix: its lead synergy weighs 0.75 to 1, the others -0.2 to 0.2, then all are
/// divided by the sum of their absolute values so that the activation stays within [-1, 1].
fn mixing_weights(rng: &mut ChaCha8Rng, lead: usize) -> [f64; SYNERGIES] {
    let mut weights: [f64; SYNERGIES] = std::array::from_fn(|k| {
        if k == lead {
            rng.random_range(0.75..1.0)
        } else {
            rng.random_range(-0.2..0.2)
        }
    });
    let total: f64 = weights.iter().map(|w| w.abs()).sum();
    for weight in &mut weights {
        *weight /= total;
    }
    weights
}

fn scaled_lengths(subject: &Subject) -> [f64; JOINTS] {
    std::array::from_fn(|joint| SKELETON[joint].length * subject.scale(SKELETON[joint].group))
}

/// The height of the root that puts the lowest joint of the dance posture on the ground.
fn standing_height(lengths: &[f64; JOINTS]) -> f64 {
    let positions = forward_kinematics(&Pose::posture(), lengths, 0.0);
    let lowest = positions
        .iter()
        .map(|position| position.z)
        .fold(f64::INFINITY, f64::min);
    -lowest
}

/// World positions of all joints, down the tree from the root at `height` plus its offset.
fn forward_kinematics(pose: &Pose, lengths: &[f64; JOINTS], height: f64) -> [Vector3<f64>; JOINTS] {
    let mut rotations = [Rotation3::identity(); JOINTS];
    let mut positions = [Vector3::zeros(); JOINTS];
    for (joint, bone) in SKELETON.iter().enumerate() {
        let [roll, pitch, yaw] = pose.angles[joint];
        let local = Rotation3::from_euler_angles(roll, pitch, yaw);
        match bone.parent {
            None => {
                rotations[joint] = local;
                positions[joint] = Vector3::new(0.0, 0.0, height) + pose.root_offset;
            }
            Some(parent) => {
                rotations[joint] = rotations[parent] * local;
                let direction = Vector3::from(bone.direction);
                positions[joint] =
                    positions[parent] + rotations[joint] * (direction * lengths[joint]);
            }
        }
    }
    positions
}

/// The subject's noise generator: the seed's generator on a stream of its own, chosen by the
/// subject's name (stream 0 draws the choreography).
fn noise_generator(subject: &Subject, seed: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(name_hash(&subject.name).max(1));
    rng
}

/// FNV-1a: a fixed hash, so that the noise does not change between runs or Rust versions.
fn name_hash(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |hash, byte| {
        (hash ^ u64::from(byte)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Adds noise of standard deviation [`NOISE`] to every position coordinate (not to time). Each
/// draw is the sum of four uniforms, scaled to unit variance: near-Gaussian but bounded by
/// ±2√3 standard deviations (3.5 mm), so that no outlier is far from its bone.
fn add_noise(data: &mut DMatrix<f64>, rng: &mut ChaCha8Rng) {
    let scale = NOISE * 0.5 * 3f64.sqrt();
    for step in 0..data.ncols() {
        for row in 1..data.nrows() {
            let sum: f64 = (0..4).map(|_| rng.random_range(-1.0..1.0)).sum();
            data[(row, step)] += sum * scale;
        }
    }
}
