//! The model file: a trained skill as versioned JSON, every matrix as a list of rows.
//!
//! Numbers are written in the shortest form that reads back to the same `f64`, so a model
//! written and read again reproduces bit for bit. The README documents every field.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::em::{Termination, TrainingReport};
use crate::gmm::{FrameGaussians, SemiTied, TpGmm};
use crate::hmm::Hmm;
use crate::hsmm::{Duration, Hsmm};
use crate::layout::Layout;
use crate::metrics;
use crate::plan::Temporal;
use crate::skill::{Learned, Skill};

/// The `format` field of every model file.
pub const MODEL_FORMAT: &str = "taskc-model";
/// The version this build writes and reads.
pub const MODEL_VERSION: u32 = 1;
/// The longest duration a model file may ask the planner to consider, as a task file may
/// (the bound of [`crate::hsmm::d_max_limit`]).
use crate::caps::{MAX_COMPONENTS, MAX_D_MAX};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelFile {
    pub format: String,
    pub version: u32,
    pub task: String,
    pub layout: Layout,
    /// Names of the task frames, in order.
    pub frames: Vec<String>,
    /// Which temporal model the file holds: the chain fields below are empty for `none`,
    /// and the HSMM's (`transitions`, `durations`, `d_max`) for `hmm` too.
    #[serde(default)]
    pub temporal: Temporal,
    pub alpha: f64,
    /// `pi_i`.
    pub priors: Vec<f64>,
    /// The components seen from each frame, in frame order.
    pub components: Vec<FrameComponents>,
    /// The HMM's initial state probabilities.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub initial: Vec<f64>,
    /// The HMM's transitions, self-transitions included (row i to column j).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hmm_transitions: Vec<Vec<f64>>,
    /// The HSMM's transitions, without self-transitions.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub transitions: Vec<Vec<f64>>,
    /// Steps.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub durations: Vec<Duration>,
    /// Steps; 0 without durations.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub d_max: usize,
    pub training: TrainingSummary,
}

fn is_zero(value: &usize) -> bool {
    *value == 0
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameComponents {
    pub frame: String,
    /// `mu_i^(j)`, one row per component.
    pub means: Vec<Vec<f64>>,
    /// `Sigma_i^(j)` (Eq. 10), one D x D matrix per component.
    pub covariances: Vec<Vec<Vec<f64>>>,
    /// Present when alpha > 0.
    pub semi_tied: Option<SemiTiedFactors>,
    /// What reproductions add to each covariance (`model.spread`; `crate::spread`), one D x
    /// D matrix per component; absent without a spread.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub spread: Vec<Vec<Vec<f64>>>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SemiTiedFactors {
    /// `H`: the shared directions, as columns.
    pub h: Vec<Vec<f64>>,
    /// `B`, the inverse of `H` as training left it (kept so that evaluation is exact).
    pub b: Vec<Vec<f64>>,
    /// `diag(Sigma_i^(diag))` of Eq. 9, one row per component.
    pub diagonals: Vec<Vec<f64>>,
    pub log_abs_det_b: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingSummary {
    /// Free covariance parameters (Table I).
    pub cov_params: usize,
    /// Free parameters of the mixture: priors, means, covariances.
    pub parameters: usize,
    pub mixture: ReportFile,
    /// Baum-Welch's report; absent for `temporal = none`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hsmm: Option<ReportFile>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReportFile {
    pub iterations: usize,
    /// `converged` (the objective changed by less than the tolerance), `decreased` (it fell
    /// by the tolerance or more), `max_iterations`, or `lost_support` (Baum-Welch stopped
    /// before a state would have lost all its data).
    pub termination: String,
    /// The objective's change in the last iteration, for `converged` (negative when it fell
    /// within the tolerance) and `decreased` (negative).
    pub change: Option<f64>,
    /// The state (1-based) that would have lost its data, for `lost_support`.
    pub component: Option<usize>,
    /// Average log-likelihood per datapoint after each iteration.
    pub log_likelihood: Vec<f64>,
    /// The same plus the regulariser's log-prior: what EM increases.
    pub objective: Vec<f64>,
    pub seconds: f64,
}

#[derive(Clone, Debug, PartialEq, Error)]
pub enum ModelFileError {
    #[error("this is not a taskc model file: {0}")]
    Parse(String),
    #[error("the file's format is `{0}`, not `{MODEL_FORMAT}`")]
    Format(String),
    #[error(
        "the model file has version {0}, and this taskc reads version {MODEL_VERSION}: retrain with `taskc train`"
    )]
    Version(u32),
    #[error("the model file is inconsistent: {0}")]
    Shape(String),
    #[error("the model was trained for {0}: train it again for this task")]
    Mismatch(String),
}

/// A model file is checked as `taskc run` reads it; training that gives a model which fails
/// the checks (a covariance that lost positive definiteness in the last bits, a duration
/// beyond the cap) is stopped with this code before the file is written.
impl crate::error::Coded for ModelFileError {
    fn code(&self) -> &'static str {
        "E0313"
    }

    fn subject(&self) -> crate::error::Subject {
        crate::error::Subject::section("model")
    }
}

fn rows(matrix: &DMatrix<f64>) -> Vec<Vec<f64>> {
    matrix
        .row_iter()
        .map(|row| row.iter().copied().collect())
        .collect()
}

fn matrix(
    rows: &[Vec<f64>],
    shape: (usize, usize),
    what: &str,
) -> Result<DMatrix<f64>, ModelFileError> {
    if rows.len() != shape.0 || rows.iter().any(|row| row.len() != shape.1) {
        return Err(ModelFileError::Shape(format!(
            "{what} must be {} x {}",
            shape.0, shape.1
        )));
    }
    Ok(DMatrix::from_fn(shape.0, shape.1, |i, j| rows[i][j]))
}

fn vector(values: &[f64], len: usize, what: &str) -> Result<DVector<f64>, ModelFileError> {
    if values.len() != len {
        return Err(ModelFileError::Shape(format!(
            "{what} must have {len} values"
        )));
    }
    Ok(DVector::from_column_slice(values))
}

impl ReportFile {
    fn from_report(report: &TrainingReport) -> ReportFile {
        let (change, component) = match report.termination {
            Termination::Converged { change } | Termination::Decreased { change } => {
                (Some(change), None)
            }
            Termination::MaxIterations => (None, None),
            Termination::LostSupport { component } => (None, Some(component)),
        };
        ReportFile {
            iterations: report.iterations,
            termination: report.termination.name().to_string(),
            change,
            component,
            log_likelihood: report.log_likelihood.clone(),
            objective: report.objective.clone(),
            seconds: report.seconds,
        }
    }

    fn to_report(&self) -> Result<TrainingReport, ModelFileError> {
        let termination = match (self.termination.as_str(), self.change, self.component) {
            ("converged", Some(change), None) => Termination::Converged { change },
            ("decreased", Some(change), None) if change < 0.0 => Termination::Decreased { change },
            ("max_iterations", None, None) => Termination::MaxIterations,
            ("lost_support", None, Some(component)) => Termination::LostSupport { component },
            _ => {
                return Err(ModelFileError::Shape(format!(
                    "termination `{}` does not fit its fields: `converged` comes with `change`, `decreased` with a negative `change`, `lost_support` with `component`, `max_iterations` with neither",
                    self.termination
                )));
            }
        };
        Ok(TrainingReport {
            log_likelihood: self.log_likelihood.clone(),
            objective: self.objective.clone(),
            iterations: self.iterations,
            termination,
            seconds: self.seconds,
        })
    }
}

impl ModelFile {
    /// The file of a trained skill; `frames` names the model's frames in order.
    pub fn from_skill(task: &str, layout: &Layout, frames: &[String], skill: &Skill) -> ModelFile {
        let model = skill.model.emissions();
        let components = model
            .frames
            .iter()
            .zip(frames)
            .map(|(gaussians, name)| FrameComponents {
                frame: name.clone(),
                means: gaussians
                    .means
                    .iter()
                    .map(|mean| mean.iter().copied().collect())
                    .collect(),
                covariances: gaussians.covariances.iter().map(rows).collect(),
                spread: gaussians.spread.iter().map(rows).collect(),
                semi_tied: gaussians.semi_tied.as_ref().map(|tied| SemiTiedFactors {
                    h: rows(&tied.h),
                    b: rows(&tied.b),
                    diagonals: tied
                        .diagonals
                        .iter()
                        .map(|d| d.iter().copied().collect())
                        .collect(),
                    log_abs_det_b: tied.log_abs_det_b,
                }),
            })
            .collect();
        let (p, k, d) = (model.frames.len(), model.components(), model.dim());
        let hmm = skill.model.hmm();
        let hsmm = skill.model.hsmm();
        ModelFile {
            format: MODEL_FORMAT.to_string(),
            version: MODEL_VERSION,
            task: task.to_string(),
            layout: layout.clone(),
            frames: frames.to_vec(),
            temporal: skill.model.temporal(),
            alpha: model.alpha,
            priors: model.priors.clone(),
            components,
            initial: hmm.map(|hmm| hmm.initial.clone()).unwrap_or_default(),
            hmm_transitions: hmm.map(|hmm| rows(&hmm.transitions)).unwrap_or_default(),
            transitions: hsmm.map(|hsmm| rows(&hsmm.transitions)).unwrap_or_default(),
            durations: hsmm.map(|hsmm| hsmm.durations.clone()).unwrap_or_default(),
            d_max: hsmm.map_or(0, |hsmm| hsmm.d_max),
            training: TrainingSummary {
                cov_params: metrics::covariance_parameters(p, k, d, model.alpha),
                parameters: metrics::model_parameters(p, k, d, model.alpha),
                mixture: ReportFile::from_report(&skill.mixture_report),
                hsmm: skill.hmm_report.as_ref().map(ReportFile::from_report),
            },
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a model file is plain data") + "\n"
    }

    /// Parses a model file of this format and version; [`ModelFile::to_skill`] checks its
    /// contents. A key that appears twice in one object, at any depth, is refused: a JSON
    /// reader keeps one of the two silently, so the file would not say what it seems to.
    pub fn from_json(text: &str) -> Result<ModelFile, ModelFileError> {
        let value = parse_without_repeated_keys(text)?;
        match value.get("format").and_then(|format| format.as_str()) {
            Some(MODEL_FORMAT) => {}
            Some(other) => return Err(ModelFileError::Format(other.to_string())),
            None => {
                return Err(ModelFileError::Parse(
                    "it has no `format` field".to_string(),
                ));
            }
        }
        match value.get("version").and_then(|version| version.as_u64()) {
            Some(version) if version == u64::from(MODEL_VERSION) => {}
            Some(version) => {
                return Err(ModelFileError::Version(
                    u32::try_from(version).unwrap_or(u32::MAX),
                ));
            }
            None => {
                return Err(ModelFileError::Parse(
                    "it has no `version` field that is a whole number".to_string(),
                ));
            }
        }
        serde_json::from_value(value).map_err(|error| ModelFileError::Parse(error.to_string()))
    }

    /// Checks that the model was trained for this task (by name), this layout and these
    /// frames.
    pub fn check_against(
        &self,
        task: &str,
        layout: &Layout,
        frames: &[String],
    ) -> Result<(), ModelFileError> {
        if self.task != task {
            return Err(ModelFileError::Mismatch(format!(
                "the task `{}`, not `{task}`",
                self.task
            )));
        }
        if &self.layout != layout {
            return Err(ModelFileError::Mismatch(format!(
                "another state layout (D = {})",
                self.layout.dim()
            )));
        }
        if self.frames != frames {
            return Err(ModelFileError::Mismatch(format!(
                "the frames {}",
                self.frames.join(", ")
            )));
        }
        Ok(())
    }

    /// Every check a model file gets before it is used, the one `run` and `eval` make on a
    /// file they read and `train` can make on the model it is about to write: that it
    /// belongs to this task ([`ModelFile::check_against`]) and that its contents are what
    /// training produces ([`ModelFile::to_skill`]). Returns the skill.
    pub fn validate(
        &self,
        task: &str,
        layout: &Layout,
        frames: &[String],
    ) -> Result<Skill, ModelFileError> {
        self.check_against(task, layout, frames)?;
        self.to_skill()
    }

    /// Reads the text of a model file for this task: [`ModelFile::from_json`], then
    /// [`ModelFile::validate`].
    pub fn read(
        text: &str,
        task: &str,
        layout: &Layout,
        frames: &[String],
    ) -> Result<Skill, ModelFileError> {
        ModelFile::from_json(text)?.validate(task, layout, frames)
    }

    /// The skill the file describes, after checking every shape against the layout and every
    /// value against what training can produce, so that a damaged file is refused here
    /// rather than misleading a reproduction.
    pub fn to_skill(&self) -> Result<Skill, ModelFileError> {
        let (k, d) = (self.priors.len(), self.layout.dim());
        if k > MAX_COMPONENTS {
            return Err(ModelFileError::Shape(format!(
                "the model has {k} components, more than {MAX_COMPONENTS}"
            )));
        }
        if self
            .components
            .iter()
            .zip(&self.frames)
            .any(|(components, name)| components.frame != *name)
        {
            return Err(ModelFileError::Shape(
                "the components' frames are not the `frames` in order".to_string(),
            ));
        }
        check_values(self)?;
        if k == 0 {
            return Err(ModelFileError::Shape(
                "the model has no components".to_string(),
            ));
        }
        if self.components.len() != self.frames.len() || self.frames.is_empty() {
            return Err(ModelFileError::Shape(
                "there must be one set of components per frame".to_string(),
            ));
        }
        let frames = self
            .components
            .iter()
            .map(|frame| frame_gaussians(frame, k, d))
            .collect::<Result<_, _>>()?;
        let emissions = TpGmm {
            alpha: self.alpha,
            priors: self.priors.clone(),
            frames,
        };
        let mixture_report = self.training.mixture.to_report()?;
        let hmm_report = self
            .training
            .hsmm
            .as_ref()
            .map(ReportFile::to_report)
            .transpose()?;
        if (self.temporal == Temporal::None) != hmm_report.is_none() {
            return Err(ModelFileError::Shape(
                "`training.hsmm` is there exactly when the temporal model is".to_string(),
            ));
        }
        let model = match self.temporal {
            Temporal::None => {
                self.check_no_chain()?;
                Learned::Mixture(emissions)
            }
            Temporal::Hmm => {
                if !self.transitions.is_empty() || !self.durations.is_empty() || self.d_max != 0 {
                    return Err(ModelFileError::Shape(
                        "an HMM has no `transitions`, `durations` or `d_max`".to_string(),
                    ));
                }
                Learned::Hmm(self.hmm(emissions, k)?)
            }
            Temporal::Hsmm => {
                if self.durations.len() != k {
                    return Err(ModelFileError::Shape(format!(
                        "`durations` must have {k} entries"
                    )));
                }
                if self.d_max == 0 || self.d_max > MAX_D_MAX {
                    return Err(ModelFileError::Shape(format!(
                        "`d_max` must be 1 to {MAX_D_MAX} steps"
                    )));
                }
                Learned::Hsmm(Hsmm {
                    hmm: self.hmm(emissions, k)?,
                    transitions: matrix(&self.transitions, (k, k), "`transitions`")?,
                    durations: self.durations.clone(),
                    d_max: self.d_max,
                })
            }
        };
        Ok(Skill {
            model,
            mixture_report,
            hmm_report,
        })
    }

    /// The HMM over `emissions` from `initial` and `hmm_transitions`.
    fn hmm(&self, emissions: TpGmm, k: usize) -> Result<Hmm, ModelFileError> {
        if self.initial.len() != k {
            return Err(ModelFileError::Shape(format!(
                "`initial` must have {k} entries"
            )));
        }
        Ok(Hmm {
            emissions,
            initial: self.initial.clone(),
            transitions: matrix(&self.hmm_transitions, (k, k), "`hmm_transitions`")?,
        })
    }

    /// A mixture without a temporal model has no chain fields.
    fn check_no_chain(&self) -> Result<(), ModelFileError> {
        let chain = !self.initial.is_empty()
            || !self.hmm_transitions.is_empty()
            || !self.transitions.is_empty()
            || !self.durations.is_empty()
            || self.d_max != 0;
        if chain {
            return Err(ModelFileError::Shape(
                "a model with `temporal = none` has no `initial`, transitions, durations or `d_max`"
                    .to_string(),
            ));
        }
        Ok(())
    }
}

fn frame_gaussians(
    frame: &FrameComponents,
    k: usize,
    d: usize,
) -> Result<FrameGaussians, ModelFileError> {
    let what = |field: &str| format!("`{field}` of frame `{}`", frame.frame);
    if frame.means.len() != k || frame.covariances.len() != k {
        return Err(ModelFileError::Shape(format!(
            "{} and {} must have {k} components",
            what("means"),
            what("covariances")
        )));
    }
    let means = frame
        .means
        .iter()
        .map(|mean| vector(mean, d, &what("means")))
        .collect::<Result<_, _>>()?;
    // Validation let them be symmetric within `SYMMETRY_TOLERANCE`; they are made exactly
    // symmetric, as training leaves them (for those the mean of two equal entries is the
    // entry), so that no later step needs to.
    let covariances = frame
        .covariances
        .iter()
        .map(|c| matrix(c, (d, d), &what("covariances")).map(crate::gaussian::symmetrize))
        .collect::<Result<_, _>>()?;
    if !frame.spread.is_empty() && frame.spread.len() != k {
        return Err(ModelFileError::Shape(format!(
            "{} must have {k} components, or be left out",
            what("spread")
        )));
    }
    let spread = frame
        .spread
        .iter()
        .map(|c| matrix(c, (d, d), &what("spread")).map(crate::gaussian::symmetrize))
        .collect::<Result<_, _>>()?;
    let semi_tied = match &frame.semi_tied {
        None => None,
        Some(tied) => {
            if tied.diagonals.len() != k {
                return Err(ModelFileError::Shape(format!(
                    "{} must have {k} components",
                    what("diagonals")
                )));
            }
            let tied = SemiTied {
                h: matrix(&tied.h, (d, d), &what("h"))?,
                b: matrix(&tied.b, (d, d), &what("b"))?,
                diagonals: tied
                    .diagonals
                    .iter()
                    .map(|v| vector(v, d, &what("diagonals")))
                    .collect::<Result<_, _>>()?,
                log_abs_det_b: tied.log_abs_det_b,
            };
            check_semi_tied(&tied, &frame.frame)?;
            Some(tied)
        }
    };
    Ok(FrameGaussians {
        means,
        covariances,
        semi_tied,
        spread,
    })
}

/// Probabilities, durations and Gaussians as training leaves them.
fn check_values(file: &ModelFile) -> Result<(), ModelFileError> {
    let bad = |what: &str| Err(ModelFileError::Shape(what.to_string()));
    check_alpha(file)?;
    if !is_distribution(&file.priors) {
        return bad("`priors` must be non-negative and sum to 1");
    }
    if file.temporal != Temporal::None && !is_distribution(&file.initial) {
        return bad("`initial` must be non-negative and sum to 1");
    }
    if !file.hmm_transitions.iter().all(|row| is_distribution(row)) {
        return bad("every row of `hmm_transitions` must be non-negative and sum to 1");
    }
    let unused = |row: &Vec<f64>| row.iter().all(|&p| p == 0.0);
    if !file
        .transitions
        .iter()
        .all(|row| is_distribution(row) || unused(row))
    {
        return bad(
            "every row of `transitions` must be non-negative and sum to 1 (or be all zero for a last state)",
        );
    }
    check_no_self_transitions(&file.transitions)?;
    if !file
        .durations
        .iter()
        .all(|d| d.mean.is_finite() && d.mean > 0.0 && d.std.is_finite() && d.std >= 0.0)
    {
        return bad("every duration needs a positive `mean` and a non-negative `std`");
    }
    for frame in &file.components {
        let finite = |rows: &[Vec<f64>]| {
            rows.iter()
                .flatten()
                .all(|v| v.is_finite() && v.abs() < 1e100)
        };
        if !finite(&frame.means)
            || !frame.covariances.iter().all(|c| finite(c))
            || !frame.spread.iter().all(|c| finite(c))
        {
            return Err(ModelFileError::Shape(format!(
                "the means, covariances and spread of frame `{}` must be finite",
                frame.frame
            )));
        }
        for (i, covariance) in frame.covariances.iter().enumerate() {
            let n = covariance.len();
            if covariance.iter().any(|row| row.len() != n) {
                continue; // reported as a shape error by the caller
            }
            let matrix = DMatrix::from_fn(n, n, |r, c| covariance[r][c]);
            // Before positive definiteness: a factorisation reads one triangle only, so an
            // asymmetric matrix would pass it and be misread later.
            check_symmetric(&matrix, i, &frame.frame)?;
            if crate::gaussian::Factor::new(matrix.clone()).is_none() {
                return Err(ModelFileError::Shape(format!(
                    "the covariance of component {} in frame `{}` is not positive definite",
                    i + 1,
                    frame.frame
                )));
            }
            // What a reproduction multiplies is the covariance widened by the spread.
            if let Some(spread) = frame
                .spread
                .get(i)
                .filter(|s| s.len() == n && s.iter().all(|row| row.len() == n))
            {
                let spread = DMatrix::from_fn(n, n, |r, c| spread[r][c]);
                check_symmetric(&spread, i, &frame.frame)?;
                if crate::gaussian::Factor::new(matrix + spread).is_none() {
                    return Err(ModelFileError::Shape(format!(
                        "the covariance of component {} in frame `{}` widened by its spread is not positive definite",
                        i + 1,
                        frame.frame
                    )));
                }
            }
        }
    }
    Ok(())
}

fn is_distribution(values: &[f64]) -> bool {
    values.iter().all(|&p| p.is_finite() && p >= 0.0)
        && (values.iter().sum::<f64>() - 1.0).abs() < 1e-6
}

/// The tying factor lies in [0, 1] (Eq. 10), and the semi-tied factors are there exactly
/// when it is above 0: training fits them then, in every frame, and only then.
fn check_alpha(file: &ModelFile) -> Result<(), ModelFileError> {
    let alpha = file.alpha;
    if !crate::plan::ALPHA_RANGE.contains(&alpha) {
        return Err(ModelFileError::Shape(format!(
            "`alpha` is {alpha}, outside [0, 1]: the tying factor of Eq. 10 lies in [0, 1]"
        )));
    }
    for frame in &file.components {
        match (&frame.semi_tied, alpha > 0.0) {
            (None, true) => {
                return Err(ModelFileError::Shape(format!(
                    "`alpha` is {alpha}, but frame `{}` has no `semi_tied` block: with alpha above 0 every frame has one",
                    frame.frame
                )));
            }
            (Some(_), false) => {
                return Err(ModelFileError::Shape(format!(
                    "`alpha` is 0, but frame `{}` has a `semi_tied` block: a model with alpha = 0 has none",
                    frame.frame
                )));
            }
            _ => {}
        }
    }
    Ok(())
}

/// The HSMM's transitions leave the time spent in a state to the durations, so training
/// zeroes their diagonal ([`crate::hsmm::without_self_transitions`]); a self-transition
/// here would make the planner count that time twice.
fn check_no_self_transitions(transitions: &[Vec<f64>]) -> Result<(), ModelFileError> {
    match transitions
        .iter()
        .enumerate()
        .find(|(i, row)| row.get(*i).is_some_and(|&p| p != 0.0))
    {
        Some((i, row)) => Err(ModelFileError::Shape(format!(
            "`transitions` has the self-transition {} in row {} (state {}): the HSMM's durations replace self-transitions, so its diagonal must be 0",
            row[i],
            i + 1,
            i + 1
        ))),
        None => Ok(()),
    }
}

/// How far apart `Sigma_rc` and `Sigma_cr` may be, relative to `sqrt(Sigma_rr Sigma_cc)`.
/// Training symmetrises every covariance it writes exactly (`gaussian::symmetrize`), and a
/// covariance `H diag H^T` computed without it differs from its transpose by at most
/// `2 D eps sqrt(Sigma_rr Sigma_cc)` (Cauchy-Schwarz on the rounding of each sum), under
/// 5e-13 for D up to the layout's 1024 coordinates: 1e-9 is far above both, and far below
/// any edit that means something.
pub const SYMMETRY_TOLERANCE: f64 = 1e-9;

fn check_symmetric(matrix: &DMatrix<f64>, i: usize, frame: &str) -> Result<(), ModelFileError> {
    let n = matrix.nrows();
    for c in 0..n {
        for r in c + 1..n {
            let (lower, upper) = (matrix[(r, c)], matrix[(c, r)]);
            let scale = (matrix[(r, r)] * matrix[(c, c)]).abs().sqrt();
            if !within((lower - upper).abs(), SYMMETRY_TOLERANCE * scale) {
                return Err(ModelFileError::Shape(format!(
                    "the covariance of component {} in frame `{frame}` is not symmetric: entry ({}, {}) is {lower} but ({}, {}) is {upper}",
                    i + 1,
                    r + 1,
                    c + 1,
                    c + 1,
                    r + 1
                )));
            }
        }
    }
    Ok(())
}

/// How far `H B` and `B H` may be from the identity, entry by entry, relative to the same
/// product of absolute values, `(|H| |B|)_rc`: a scale-free measure, since with coordinates
/// in different units the entries of `H` and `B` differ by orders of magnitude. Training
/// keeps `H = B^-1` through rank-one updates from a fresh LU inverse, and the valve models
/// (alpha 0.5 and 1, both frames, B conditioned about 50) come out within 2e-15 of this
/// measure: rounding of order `D eps` times the conditioning. 1e-7 leaves room for bases a
/// hundred million times worse conditioned, while `H` and `B` from two different models, or
/// an entry edited by a hundred-thousandth, are off by far more.
pub const INVERSE_TOLERANCE: f64 = 1e-7;

/// How far `log_abs_det_b` may be from `ln |det B|` computed afresh by LU. Training keeps it
/// through the matrix determinant lemma, exact to rounding (within 1e-14 on the valve
/// models); 1e-6 is a relative error of a millionth in the determinant, which shifts every
/// log-density by as much.
pub const LOG_DET_TOLERANCE: f64 = 1e-6;

/// The semi-tied factors as training leaves them: finite, positive diagonal factors,
/// `H` and `B` inverses of each other, and `ln |det B|` that of `B`.
fn check_semi_tied(tied: &SemiTied, frame: &str) -> Result<(), ModelFileError> {
    for (i, diagonal) in tied.diagonals.iter().enumerate() {
        if let Some((c, value)) = diagonal
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v > 0.0))
        {
            return Err(ModelFileError::Shape(format!(
                "`diagonals` of component {} in frame `{frame}` must be finite and positive, but coordinate {} is {value}",
                i + 1,
                c + 1
            )));
        }
    }
    let finite = |m: &DMatrix<f64>| m.iter().all(|v| v.is_finite() && v.abs() < 1e100);
    if !finite(&tied.h) || !finite(&tied.b) {
        return Err(ModelFileError::Shape(format!(
            "`h` and `b` of frame `{frame}` must be finite"
        )));
    }
    for (product, name) in [(&tied.h, &tied.b), (&tied.b, &tied.h)]
        .into_iter()
        .zip(["H B", "B H"])
    {
        if let Some((r, c, value)) = off_identity(product.0, product.1) {
            return Err(ModelFileError::Shape(format!(
                "`h` and `b` of frame `{frame}` are not inverses of each other: entry ({}, {}) of {name} is {value}, not {}",
                r + 1,
                c + 1,
                if r == c { 1 } else { 0 }
            )));
        }
    }
    let log_det = log_abs_det(&tied.b);
    if !within((tied.log_abs_det_b - log_det).abs(), LOG_DET_TOLERANCE) {
        return Err(ModelFileError::Shape(format!(
            "`log_abs_det_b` of frame `{frame}` is {}, but ln |det B| is {log_det}",
            tied.log_abs_det_b
        )));
    }
    Ok(())
}

/// Whether `distance` is at most `bound`; false when either is NaN, so that a value that is
/// not a number fails the check it is in.
fn within(distance: f64, bound: f64) -> bool {
    matches!(
        distance.partial_cmp(&bound),
        Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
    )
}

/// The first entry of `left right` that is further from the identity than
/// [`INVERSE_TOLERANCE`] allows, with its value.
fn off_identity(left: &DMatrix<f64>, right: &DMatrix<f64>) -> Option<(usize, usize, f64)> {
    let product = left * right;
    let scale = left.abs() * right.abs();
    let n = product.nrows();
    (0..n)
        .flat_map(|c| (0..n).map(move |r| (r, c)))
        .find(|&(r, c)| {
            let identity = if r == c { 1.0 } else { 0.0 };
            !within(
                (product[(r, c)] - identity).abs(),
                INVERSE_TOLERANCE * scale[(r, c)],
            )
        })
        .map(|(r, c)| (r, c, product[(r, c)]))
}

/// `ln |det m|` from the pivots of an LU factorisation, which cannot overflow as the
/// determinant itself may for large D.
fn log_abs_det(m: &DMatrix<f64>) -> f64 {
    m.clone()
        .lu()
        .u()
        .diagonal()
        .iter()
        .map(|u| u.abs().ln())
        .sum()
}

/// Where a value sits in the JSON text: the key or index that leads to it from its parent.
#[derive(Clone, Copy)]
enum Step<'a> {
    Root,
    Key(&'a str),
    Index(usize),
}

/// A value's place in the document, as a chain to the root, rendered only for a message.
#[derive(Clone, Copy)]
struct Place<'a> {
    step: Step<'a>,
    parent: Option<&'a Place<'a>>,
}

impl Place<'_> {
    /// `components[1].semi_tied`, or `the top level` for the root.
    fn describe(&self) -> String {
        let mut steps = Vec::new();
        let mut place = Some(self);
        while let Some(current) = place {
            steps.push(current.step);
            place = current.parent;
        }
        let mut path = String::new();
        for step in steps.iter().rev() {
            match step {
                Step::Root => {}
                Step::Key(key) if path.is_empty() => path.push_str(key),
                Step::Key(key) => path.push_str(&format!(".{key}")),
                Step::Index(index) => path.push_str(&format!("[{index}]")),
            }
        }
        if path.is_empty() {
            "the top level".to_string()
        } else {
            format!("`{path}`")
        }
    }
}

/// Parses JSON as `serde_json::Value` does, but refuses an object that repeats a key: with
/// `preserve_order` serde_json keeps one of the two silently.
fn parse_without_repeated_keys(text: &str) -> Result<serde_json::Value, ModelFileError> {
    use serde::de::DeserializeSeed;
    let mut deserializer = serde_json::Deserializer::from_str(text);
    let root = Place {
        step: Step::Root,
        parent: None,
    };
    Node(root)
        .deserialize(&mut deserializer)
        .and_then(|value| deserializer.end().map(|()| value))
        .map_err(|error| ModelFileError::Parse(error.to_string()))
}

/// A JSON value at a place, deserialised with the place known for messages.
struct Node<'p>(Place<'p>);

impl<'de> serde::de::DeserializeSeed<'de> for Node<'_> {
    type Value = serde_json::Value;

    fn deserialize<D: serde::Deserializer<'de>>(
        self,
        deserializer: D,
    ) -> Result<Self::Value, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> serde::de::Visitor<'de> for Node<'_> {
    type Value = serde_json::Value;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_bool<E>(self, value: bool) -> Result<Self::Value, E> {
        Ok(value.into())
    }

    fn visit_i64<E>(self, value: i64) -> Result<Self::Value, E> {
        Ok(value.into())
    }

    fn visit_u64<E>(self, value: u64) -> Result<Self::Value, E> {
        Ok(value.into())
    }

    fn visit_f64<E>(self, value: f64) -> Result<Self::Value, E> {
        // JSON has no text for NaN or infinities, so every parsed float is a number.
        Ok(serde_json::Number::from_f64(value).map_or(serde_json::Value::Null, Into::into))
    }

    fn visit_str<E>(self, value: &str) -> Result<Self::Value, E> {
        Ok(value.into())
    }

    fn visit_string<E>(self, value: String) -> Result<Self::Value, E> {
        Ok(value.into())
    }

    fn visit_unit<E>(self) -> Result<Self::Value, E> {
        Ok(serde_json::Value::Null)
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(
        self,
        mut access: A,
    ) -> Result<Self::Value, A::Error> {
        let mut values = Vec::new();
        loop {
            let place = Place {
                step: Step::Index(values.len()),
                parent: Some(&self.0),
            };
            match access.next_element_seed(Node(place))? {
                Some(value) => values.push(value),
                None => return Ok(serde_json::Value::Array(values)),
            }
        }
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(
        self,
        mut access: A,
    ) -> Result<Self::Value, A::Error> {
        let mut map = serde_json::Map::new();
        while let Some(key) = access.next_key::<String>()? {
            if map.contains_key(&key) {
                return Err(serde::de::Error::custom(format!(
                    "the key `{key}` appears twice in {}",
                    self.0.describe()
                )));
            }
            let place = Place {
                step: Step::Key(&key),
                parent: Some(&self.0),
            };
            let value = access.next_value_seed(Node(place))?;
            map.insert(key, value);
        }
        Ok(serde_json::Value::Object(map))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmm;
    use crate::layout::{Block, Space};
    use crate::observations::Observations;
    use crate::plan::{EmSettings, Init, Topology};

    const TASK: &str = "synthetic";

    fn layout() -> Layout {
        let block = Block {
            name: "p".to_string(),
            space: Space::Euclidean(3),
        };
        Layout::new(vec![block], 0).unwrap()
    }

    fn frames() -> Vec<String> {
        vec!["start".to_string(), "goal".to_string()]
    }

    /// Three demonstrations of 40 points in D = 3 (time and two mixed oscillators), seen
    /// from two frames: the second a rotated and shifted copy of the first.
    fn data() -> Observations {
        let parts: Vec<DMatrix<f64>> = (1..=3)
            .map(|seed| crate::synthetic::latent_motion(40, 3, 2, seed))
            .collect();
        let first = crate::observations::concatenate(&parts);
        let (c, s) = (0.6, 0.8);
        let second = DMatrix::from_fn(3, first.ncols(), |r, t| match r {
            0 => first[(0, t)] - 1.0,
            1 => c * first[(1, t)] - s * first[(2, t)] + 0.5,
            _ => s * first[(1, t)] + c * first[(2, t)] - 0.2,
        });
        Observations::new(vec![first, second], vec![40, 40, 40]).unwrap()
    }

    /// The model file of a skill trained with the runtime's own stages, as `train` does.
    fn trained(alpha: f64) -> ModelFile {
        let data = data();
        let mut settings = EmSettings::new(3);
        settings.alpha = alpha;
        settings.init = Init::KBins;
        settings.cov_reg = 1e-3;
        let (mixture, mixture_report) = crate::gmm::train(&data, &settings).unwrap();
        let start = hmm::hmm_from(&data, mixture, Topology::LeftRight).unwrap();
        let (trained, hmm_report) = hmm::train_from(&data, &settings, start).unwrap();
        let hsmm = Hsmm::from_hmm(trained, &data, 1.0, None).unwrap();
        let skill = Skill {
            model: Learned::Hsmm(hsmm),
            mixture_report,
            hmm_report: Some(hmm_report),
        };
        ModelFile::from_skill(TASK, &layout(), &frames(), &skill)
    }

    /// The error of reading `file` back for the task, as `run` does.
    fn refusal(file: &ModelFile) -> ModelFileError {
        ModelFile::read(&file.to_json(), TASK, &layout(), &frames()).unwrap_err()
    }

    /// The error of reading `good` damaged by `damage`, which must be a content error
    /// whose message contains every one of `parts`.
    fn refused_with(good: &ModelFile, damage: impl FnOnce(&mut ModelFile), parts: &[&str]) {
        let mut file = good.clone();
        damage(&mut file);
        let error = refusal(&file);
        assert!(matches!(error, ModelFileError::Shape(_)), "{error}");
        let message = error.to_string();
        for part in parts {
            assert!(message.contains(part), "`{part}` not in: {message}");
        }
    }

    #[test]
    fn trained_models_pass_every_check_and_read_back_exactly() {
        for alpha in [0.0, 0.5, 1.0] {
            let file = trained(alpha);
            let skill = ModelFile::read(&file.to_json(), TASK, &layout(), &frames()).unwrap();
            assert_eq!(skill, file.validate(TASK, &layout(), &frames()).unwrap());
            assert_eq!(
                ModelFile::from_skill(TASK, &layout(), &frames(), &skill),
                file
            );
        }
    }

    /// A spread travels through the file and back; a file without one has none, and one
    /// that would make a widened covariance indefinite is refused.
    #[test]
    fn a_spread_reads_back_exactly_and_is_checked() {
        let plain = trained(1.0);
        assert!(!plain.to_json().contains("\"spread\""));
        let mut skill = plain.validate(TASK, &layout(), &frames()).unwrap();
        let Learned::Hsmm(hsmm) = &mut skill.model else {
            unreachable!("trained as an HSMM")
        };
        // The frames' maps only orient the frames' prediction errors; identity frames do.
        let identity = crate::frames::FramePoses::Constant(crate::frames::Frame::identity());
        let demonstrations: Vec<_> = (1..=3)
            .map(|seed| crate::observations::Demonstration {
                trajectory: crate::synthetic::latent_motion(40, 3, 2, seed),
                frames: vec![identity.clone(), identity.clone()],
            })
            .collect();
        crate::spread::widen(
            &mut hsmm.hmm.emissions,
            &data(),
            &demonstrations,
            &layout(),
            30.0,
        )
        .unwrap();
        assert!(hsmm.hmm.emissions.frames[0].spread[0].amax() > 0.0);
        let widened = ModelFile::from_skill(TASK, &layout(), &frames(), &skill);
        let read = ModelFile::read(&widened.to_json(), TASK, &layout(), &frames()).unwrap();
        assert_eq!(read, skill);
        refused_with(
            &widened,
            |file| {
                for (r, row) in file.components[0].spread[1].iter_mut().enumerate() {
                    row[r] -= 1e6;
                }
            },
            &["widened by its spread"],
        );
    }

    /// The text of `file` with `insert` written just before the `n`th (0-based)
    /// occurrence of `key`.
    fn with_text_before(file: &ModelFile, key: &str, n: usize, insert: &str) -> String {
        let text = file.to_json();
        let at = text.match_indices(key).nth(n).expect("the key occurs").0;
        format!("{}{insert}{}", &text[..at], &text[at..])
    }

    #[test]
    fn a_repeated_key_is_refused_with_its_place() {
        let good = trained(1.0);
        let cases = [
            (
                "\"alpha\"",
                0,
                "\"alpha\": 0.25, ",
                "`alpha` appears twice in the top level",
            ),
            (
                "\"log_abs_det_b\"",
                1,
                "\"log_abs_det_b\": 0.0, ",
                "`log_abs_det_b` appears twice in `components[1].semi_tied`",
            ),
            (
                "\"std\"",
                2,
                "\"std\": 3.0, ",
                "`std` appears twice in `durations[2]`",
            ),
            (
                "\"change\"",
                0,
                "\"change\": 1.0, ",
                "`change` appears twice in `training.mixture`",
            ),
        ];
        for (key, n, insert, expected) in cases {
            let text = with_text_before(&good, key, n, insert);
            let error = ModelFile::from_json(&text).unwrap_err();
            assert!(
                matches!(&error, ModelFileError::Parse(message) if message.contains(expected)),
                "{error}"
            );
        }
        // The same key in two objects is no repeat; without one, the value is serde_json's.
        let text = good.to_json();
        assert_eq!(
            parse_without_repeated_keys(&text).unwrap(),
            serde_json::from_str::<serde_json::Value>(&text).unwrap()
        );
        assert_eq!(ModelFile::from_json(&text).unwrap(), good);
        let nested = "[{\"a\": 1, \"b\": {\"a\": 2}}, {\"a\": [1, {\"c\": 1, \"c\": 2}]}]";
        let error = parse_without_repeated_keys(nested).unwrap_err().to_string();
        assert!(error.contains("`c` appears twice in `[1].a[1]`"), "{error}");
    }

    #[test]
    fn a_model_for_another_task_is_refused() {
        let file = trained(0.0);
        let error = ModelFile::read(&file.to_json(), "valve", &layout(), &frames()).unwrap_err();
        assert_eq!(
            error.to_string(),
            "the model was trained for the task `synthetic`, not `valve`: train it again for this task"
        );
    }

    #[test]
    fn self_transitions_in_the_hsmm_are_refused() {
        let good = trained(0.0);
        // Left-right: state 1 goes on to state 2. Keep the row a distribution.
        assert_eq!(good.transitions[0], [0.0, 1.0, 0.0]);
        refused_with(
            &good,
            |file| file.transitions[0] = vec![0.5, 0.5, 0.0],
            &["`transitions`", "self-transition 0.5 in row 1"],
        );
        refused_with(
            &good,
            |file| file.transitions[2] = vec![0.0, 0.0, 1.0],
            &["self-transition 1 in row 3"],
        );
    }

    #[test]
    fn alpha_outside_zero_to_one_is_refused() {
        let good = trained(0.5);
        for alpha in [2.0, -1.0, 1.0 + 1e-12] {
            refused_with(
                &good,
                |file| file.alpha = alpha,
                &[&format!("`alpha` is {alpha}, outside [0, 1]")],
            );
        }
    }

    #[test]
    fn the_semi_tied_blocks_must_match_alpha() {
        let tied = trained(1.0);
        refused_with(
            &tied,
            |file| file.components[1].semi_tied = None,
            &["`alpha` is 1", "frame `goal` has no `semi_tied` block"],
        );
        refused_with(
            &tied,
            |file| file.alpha = 0.0,
            &["`alpha` is 0", "frame `start` has a `semi_tied` block"],
        );
        let full = trained(0.0);
        let block = tied.components[0].semi_tied.clone();
        refused_with(
            &full,
            |file| file.components[0].semi_tied = block,
            &["frame `start` has a `semi_tied` block"],
        );
    }

    #[test]
    fn semi_tied_diagonals_must_be_finite_and_positive() {
        let good = trained(1.0);
        for value in [0.0, -1e-3] {
            refused_with(
                &good,
                |file| file.components[1].semi_tied.as_mut().unwrap().diagonals[2][1] = value,
                &[
                    "`diagonals` of component 3 in frame `goal`",
                    &format!("coordinate 2 is {value}"),
                ],
            );
        }
        refused_with(
            &good,
            |file| {
                let tied = file.components[0].semi_tied.as_mut().unwrap();
                tied.diagonals.iter_mut().flatten().for_each(|v| *v = 0.0);
            },
            &["component 1 in frame `start` must be finite and positive"],
        );
    }

    /// `H B` and `B H` against the identity, measured as the check does and, independently,
    /// as the distance of H from a fresh inverse of B relative to its size.
    #[test]
    fn h_and_b_must_be_inverses() {
        for alpha in [0.5, 1.0] {
            let good = trained(alpha);
            for frame in &good.components {
                let tied = frame.semi_tied.as_ref().unwrap();
                let (h, b) = (
                    matrix(&tied.h, (3, 3), "h").unwrap(),
                    matrix(&tied.b, (3, 3), "b").unwrap(),
                );
                assert_eq!(off_identity(&h, &b), None);
                assert_eq!(off_identity(&b, &h), None);
                let inverse = b.clone().try_inverse().unwrap();
                assert!((&h - &inverse).amax() < 1e-10 * inverse.amax());
            }
        }
        let good = trained(1.0);
        fn h(file: &mut ModelFile) -> &mut Vec<Vec<f64>> {
            &mut file.components[0].semi_tied.as_mut().unwrap().h
        }
        // Rounding-sized differences pass; a change of a hundred-thousandth does not.
        let mut close = good.clone();
        h(&mut close)[0][1] *= 1.0 + 1e-14;
        close.validate(TASK, &layout(), &frames()).unwrap();
        refused_with(
            &good,
            |file| h(file)[0][1] *= 1.0 + 1e-5,
            &["`h` and `b` of frame `start` are not inverses", "of H B is"],
        );
        // The B of another frame (with its own determinant, so that only this check fails).
        refused_with(
            &good,
            |file| {
                let other = file.components[1].semi_tied.clone().unwrap();
                let tied = file.components[0].semi_tied.as_mut().unwrap();
                tied.b = other.b;
                tied.log_abs_det_b = other.log_abs_det_b;
            },
            &["frame `start` are not inverses of each other"],
        );
    }

    #[test]
    fn log_abs_det_b_must_be_that_of_b() {
        let good = trained(1.0);
        for frame in &good.components {
            let tied = frame.semi_tied.as_ref().unwrap();
            let (h, b) = (
                matrix(&tied.h, (3, 3), "h").unwrap(),
                matrix(&tied.b, (3, 3), "b").unwrap(),
            );
            // Three ways: the pivots of B, minus those of H, and the determinant itself.
            let pivots = log_abs_det(&b);
            assert!((pivots + log_abs_det(&h)).abs() < 1e-10);
            assert!((pivots - b.determinant().abs().ln()).abs() < 1e-10);
            assert!((tied.log_abs_det_b - pivots).abs() < 1e-10);
        }
        refused_with(
            &good,
            |file| file.components[1].semi_tied.as_mut().unwrap().log_abs_det_b += 0.01,
            &["`log_abs_det_b` of frame `goal` is", "but ln |det B| is"],
        );
    }

    #[test]
    fn asymmetric_covariances_are_refused_as_such() {
        for alpha in [0.0, 1.0] {
            let good = trained(alpha);
            // Training writes them exactly symmetric: the check and the transpose agree.
            for frame in &good.components {
                for (i, covariance) in frame.covariances.iter().enumerate() {
                    let m = matrix(covariance, (3, 3), "covariance").unwrap();
                    assert_eq!(m, m.transpose());
                    check_symmetric(&m, i, &frame.frame).unwrap();
                }
            }
            let scale = {
                let c = &good.components[1].covariances[1];
                (c[0][0] * c[2][2]).sqrt()
            };
            refused_with(
                &good,
                |file| file.components[1].covariances[1][0][2] += 1e-6 * scale,
                &[
                    "the covariance of component 2 in frame `goal` is not symmetric",
                    "entry (3, 1) is",
                ],
            );
            let mut close = good.clone();
            close.components[1].covariances[1][0][2] += 1e-12 * scale;
            close.validate(TASK, &layout(), &frames()).unwrap();
            // Read, it is made exactly symmetric, half way between the two entries.
            let read = frame_gaussians(&close.components[1], 3, 3).unwrap();
            let c = &read.covariances[1];
            assert_eq!(c, &c.transpose());
            let edited = close.components[1].covariances[1][0][2];
            let original = good.components[1].covariances[1][2][0];
            assert_eq!(c[(2, 0)], (original + edited) * 0.5);
        }
    }

    #[test]
    fn d_max_is_read_up_to_the_limit_training_obeys() {
        let good = trained(0.0);
        let mut longest = good.clone();
        longest.d_max = MAX_D_MAX;
        longest.validate(TASK, &layout(), &frames()).unwrap();
        for d_max in [0, MAX_D_MAX + 1] {
            refused_with(
                &good,
                |file| file.d_max = d_max,
                &["`d_max` must be 1 to 100000"],
            );
        }
    }

    #[test]
    fn a_decrease_is_written_and_read_as_such() {
        let mut good = trained(0.0);
        good.training.hsmm.as_mut().unwrap().termination = "decreased".to_string();
        good.training.hsmm.as_mut().unwrap().change = Some(-2e-3);
        let skill = good.validate(TASK, &layout(), &frames()).unwrap();
        assert_eq!(
            skill.hmm_report.as_ref().unwrap().termination,
            Termination::Decreased { change: -2e-3 }
        );
        assert_eq!(
            Some(ReportFile::from_report(skill.hmm_report.as_ref().unwrap())),
            good.training.hsmm
        );
        // A rise is no decrease; a fall within the tolerance stays `converged`, as before.
        refused_with(
            &good,
            |file| file.training.hsmm.as_mut().unwrap().change = Some(1e-3),
            &["termination `decreased` does not fit its fields"],
        );
        good.training.hsmm.as_mut().unwrap().termination = "converged".to_string();
        good.training.hsmm.as_mut().unwrap().change = Some(-1.89e-5);
        let skill = good.validate(TASK, &layout(), &frames()).unwrap();
        assert_eq!(
            skill.hmm_report.as_ref().unwrap().termination,
            Termination::Converged { change: -1.89e-5 }
        );
    }
}
