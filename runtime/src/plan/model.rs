//! The model to learn: EM and semi-tied settings, initialisation, the HSMM's topology and
//! durations. These are the runtime's own types: the mixture's EM, Baum-Welch and the HSMM
//! read them as they are, and the compiler's checked task holds them.

use serde::{Deserialize, Serialize};

use crate::error::SettingsError;

/// How the first responsibilities are found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Init {
    /// Seeded k-means++ and Lloyd iterations on the datapoints seen from all frames.
    #[serde(rename = "kmeans")]
    KMeans,
    /// Every demonstration cut into K bins of equal duration.
    #[serde(rename = "kbins")]
    KBins,
}

impl Init {
    /// The name a task file uses.
    pub fn name(self) -> &'static str {
        match self {
            Init::KMeans => "kmeans",
            Init::KBins => "kbins",
        }
    }
}

/// Which transitions the HMM and HSMM allow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Topology {
    /// Start in state 1 and move forward one state at a time: `a_ii = 1 - K/T`,
    /// `a_i,i+1 = K/T` at first (T the mean demonstration length), the last state
    /// absorbing. Baum-Welch keeps the zeros, so the structure stays left-right.
    LeftRight,
    /// Any state to any state, starting anywhere.
    Ergodic,
}

impl Topology {
    /// The name a task file uses.
    pub fn name(self) -> &'static str {
        match self {
            Topology::LeftRight => "left_right",
            Topology::Ergodic => "ergodic",
        }
    }
}

/// The temporal model over the mixture's components: what orders them in time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Temporal {
    /// The HSMM of Sec. III-B: Baum-Welch, then explicit durations; reproductions plan the
    /// state sequence with its forward variable (Eqs. 15-16).
    #[default]
    Hsmm,
    /// The HMM after Baum-Welch, without durations; reproductions plan with the HMM forward
    /// variable (self-transitions give geometric durations).
    Hmm,
    /// No temporal model: the TP semi-tied GMM itself, reproduced by regression on inputs.
    None,
}

impl Temporal {
    /// The name a task file uses.
    pub fn name(self) -> &'static str {
        match self {
            Temporal::Hsmm => "hsmm",
            Temporal::Hmm => "hmm",
            Temporal::None => "none",
        }
    }
}

/// How each EM iteration moves the semi-tied basis B (Alg. 1, lines 6-13): both maximise
/// the same auxiliary function, so they share its optimum but not the path to it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BasisUpdate {
    /// Row by row in closed form (Eqs. 5-7), as the paper and its code do: `sweeps` sweeps
    /// per iteration.
    #[default]
    Rows,
    /// All of B at once by quasi-Newton steps ([`crate::gmm::semi_tied::newton`]): `sweeps`
    /// steps per iteration. Where the rows creep (many dimensions, few datapoints per
    /// component: the whole-body model) EM needs far fewer iterations.
    Newton,
}

impl BasisUpdate {
    /// The name a task file uses.
    pub fn name(self) -> &'static str {
        match self {
            BasisUpdate::Rows => "rows",
            BasisUpdate::Newton => "newton",
        }
    }

    /// Sweeps (or steps) per EM iteration when the task does not say: one sweep, as in the
    /// paper's code; five quasi-Newton steps, the fewest that took the whole-body model to
    /// convergence in the least time (EXPERIMENTS.md).
    pub fn default_sweeps(self) -> usize {
        match self {
            BasisUpdate::Rows => 1,
            BasisUpdate::Newton => 5,
        }
    }
}

/// How EM moves from one model to the next. Both climb the same objective to the same
/// optimum; they differ in how many E- and M-steps it takes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Acceleration {
    /// One M-step after each E-step, as the paper and its code do.
    #[default]
    None,
    /// SQUAREM (Varadhan & Roland 2008): after every two M-steps, a step along the squared
    /// extrapolation of their path, kept only when it raises the objective (see
    /// [`crate::em::squarem`]).
    Squarem,
}

impl Acceleration {
    /// The name a task file uses.
    pub fn name(self) -> &'static str {
        match self {
            Acceleration::None => "none",
            Acceleration::Squarem => "squarem",
        }
    }
}

/// The range of the tying factor alpha of Eq. 10, the one place it is written.
pub const ALPHA_RANGE: std::ops::RangeInclusive<f64> = 0.0..=1.0;

/// Settings of EM (the mixture's and Baum-Welch's), with the defaults of [`EmSettings::new`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EmSettings {
    /// Number of components K.
    pub k: usize,
    /// Tying factor of Eq. 10.
    pub alpha: f64,
    pub init: Init,
    pub seed: u64,
    /// Covariance regulariser (see [`crate::gmm::mstep`]).
    pub cov_reg: f64,
    /// Iterations always run before convergence is tested.
    pub min_iter: usize,
    pub max_iter: usize,
    /// EM stops when the objective per datapoint rises by less than this.
    pub tol: f64,
    /// B starts at `b0 I`.
    pub b0: f64,
    /// How B moves in each EM iteration.
    #[serde(default)]
    pub update: BasisUpdate,
    /// Row-by-row sweeps over B (or quasi-Newton steps) per EM iteration.
    pub sweeps: usize,
    /// How EM moves between models.
    #[serde(default)]
    pub acceleration: Acceleration,
    /// Spread the E-step and the M-step over the rayon pool. The results are bit-identical
    /// to a sequential run, so this is how training runs, not what it learns, and no plan
    /// carries it. It pays at the whole-body size (K = 75, D = 94: 9.5 -> 5.7 ms per
    /// iteration on 2 cores); at the valve size (K = 7, D = 14, two frames) handing the
    /// frames to the pool costs more than it saves (0.16 -> 0.22 ms).
    #[serde(skip)]
    pub parallel: bool,
}

impl EmSettings {
    /// The defaults: semi-tied (alpha = 1), k-means seeded with 0, the author's EM limits
    /// (5 to 100 iterations, tolerance 1e-4 on the average log-likelihood), regulariser 1e-5,
    /// B = 0.1 I and one sweep per iteration as in the paper's code.
    pub fn new(k: usize) -> EmSettings {
        EmSettings {
            k,
            alpha: 1.0,
            init: Init::KMeans,
            seed: 0,
            cov_reg: 1e-5,
            min_iter: 5,
            max_iter: 100,
            tol: 1e-4,
            b0: 0.1,
            update: BasisUpdate::Rows,
            sweeps: BasisUpdate::Rows.default_sweeps(),
            acceleration: Acceleration::None,
            parallel: false,
        }
    }

    /// Every setting in its range, the one place the ranges are checked at run time (the
    /// compiler checks a task file's values against the same numbers first, to locate them).
    pub fn validate(&self) -> Result<(), SettingsError> {
        if self.k == 0 {
            return Err(SettingsError::NoComponents);
        }
        if self.k > crate::caps::MAX_COMPONENTS {
            return Err(SettingsError::TooManyComponents(self.k));
        }
        if !ALPHA_RANGE.contains(&self.alpha) {
            return Err(SettingsError::Alpha(self.alpha));
        }
        if !(self.cov_reg >= 0.0 && self.cov_reg.is_finite()) {
            return Err(SettingsError::Regulariser(self.cov_reg));
        }
        if !(self.b0 > 0.0 && self.b0.is_finite()) {
            return Err(SettingsError::InitialScale(self.b0));
        }
        if self.sweeps == 0 {
            return Err(SettingsError::Sweeps);
        }
        if self.tol.is_nan() || self.tol <= 0.0 {
            return Err(SettingsError::Tolerance(self.tol));
        }
        if self.max_iter == 0
            || self.max_iter < self.min_iter
            || self.max_iter > crate::caps::MAX_ITERATIONS
        {
            return Err(SettingsError::Iterations {
                min: self.min_iter,
                max: self.max_iter,
            });
        }
        Ok(())
    }
}

/// The model to learn, with every setting explicit: EM's settings, then the HSMM's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelPlan {
    #[serde(flatten)]
    pub em: EmSettings,
    pub topology: Topology,
    /// Steps; `None`: [`crate::hsmm::default_d_max`] of the fitted durations.
    pub d_max: Option<usize>,
    /// Steps added to every duration's standard deviation.
    pub duration_floor: f64,
    /// How much each frame's Gaussians widen at reproduction by the scatter of their
    /// state's per-demonstration means ([`crate::spread`]); 0 (the default) leaves them as
    /// trained.
    #[serde(default)]
    pub spread: f64,
}

impl ModelPlan {
    /// The defaults for K components: the EM defaults of [`EmSettings::new`], a left-right
    /// topology started from k-bins ([`ModelPlan::default_init`]), durations from the data
    /// with a floor of one step.
    pub fn new(k: usize) -> ModelPlan {
        let topology = Topology::LeftRight;
        let mut em = EmSettings::new(k);
        em.init = ModelPlan::default_init(topology);
        ModelPlan {
            em,
            topology,
            d_max: None,
            duration_floor: 1.0,
            spread: 0.0,
        }
    }

    /// The initialisation a plan that names none starts from: k-bins for a left-right
    /// model, whose states follow each other in time as the bins do (on a new 3-D reaching
    /// task, k-means reached a test MSE of 0.0219 where k-bins reached 0.0019), and k-means
    /// for an ergodic one, whose states need not.
    pub fn default_init(topology: Topology) -> Init {
        match topology {
            Topology::LeftRight => Init::KBins,
            Topology::Ergodic => Init::KMeans,
        }
    }

    pub fn check(&self) -> Result<(), SettingsError> {
        self.em.validate()?;
        if !(self.duration_floor >= 0.0 && self.duration_floor.is_finite()) {
            return Err(SettingsError::DurationFloor(self.duration_floor));
        }
        if !(self.spread >= 0.0 && self.spread <= crate::caps::MAX_SPREAD) {
            return Err(SettingsError::Spread(self.spread));
        }
        Ok(())
    }
}
