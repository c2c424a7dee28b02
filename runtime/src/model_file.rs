//! The model file: a trained skill as versioned JSON, every matrix as a list of rows.
//!
//! Numbers are written in the shortest form that reads back to the same `f64`, so a model
//! written and read again reproduces bit for bit. The README documents every field.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::gmm::{FrameGaussians, SemiTied, Termination, TpGmm, TrainingReport};
use crate::hmm::Hmm;
use crate::hsmm::{Duration, Hsmm};
use crate::layout::Layout;
use crate::metrics;
use crate::skill::Skill;

/// The `format` field of every model file.
pub const MODEL_FORMAT: &str = "taskc-model";
/// The version this build writes and reads.
pub const MODEL_VERSION: u32 = 1;
/// The longest duration a model file may ask the planner to consider, as a task file may.
pub const MAX_D_MAX: usize = 100_000;
/// The most components a model file may have, as a task file may.
pub const MAX_COMPONENTS: usize = 1000;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelFile {
    pub format: String,
    pub version: u32,
    pub task: String,
    pub layout: Layout,
    /// Names of the task frames, in order.
    pub frames: Vec<String>,
    pub alpha: f64,
    /// `pi_i`.
    pub priors: Vec<f64>,
    /// The components seen from each frame, in frame order.
    pub components: Vec<FrameComponents>,
    /// The HMM's initial state probabilities.
    pub initial: Vec<f64>,
    /// The HMM's transitions, self-transitions included (row i to column j).
    pub hmm_transitions: Vec<Vec<f64>>,
    /// The HSMM's transitions, without self-transitions.
    pub transitions: Vec<Vec<f64>>,
    /// Steps.
    pub durations: Vec<Duration>,
    /// Steps.
    pub d_max: usize,
    pub training: TrainingSummary,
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
    pub hsmm: ReportFile,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReportFile {
    pub iterations: usize,
    /// `converged`, `max_iterations`, or `lost_support` (Baum-Welch stopped before a state
    /// would have lost all its data).
    pub termination: String,
    /// The last rise of the objective, when converged.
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
        let (termination, change, component) = match report.termination {
            Termination::Converged { change } => ("converged", Some(change), None),
            Termination::MaxIterations => ("max_iterations", None, None),
            Termination::LostSupport { component } => ("lost_support", None, Some(component)),
        };
        ReportFile {
            iterations: report.iterations,
            termination: termination.to_string(),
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
            ("max_iterations", None, None) => Termination::MaxIterations,
            ("lost_support", None, Some(component)) => Termination::LostSupport { component },
            _ => {
                return Err(ModelFileError::Shape(format!(
                    "termination `{}` does not fit its fields: `converged` comes with `change`, `lost_support` with `component`, `max_iterations` with neither",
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
        let hsmm = &skill.hsmm;
        let model = &hsmm.hmm.emissions;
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
        ModelFile {
            format: MODEL_FORMAT.to_string(),
            version: MODEL_VERSION,
            task: task.to_string(),
            layout: layout.clone(),
            frames: frames.to_vec(),
            alpha: model.alpha,
            priors: model.priors.clone(),
            components,
            initial: hsmm.hmm.initial.clone(),
            hmm_transitions: rows(&hsmm.hmm.transitions),
            transitions: rows(&hsmm.transitions),
            durations: hsmm.durations.clone(),
            d_max: hsmm.d_max,
            training: TrainingSummary {
                cov_params: metrics::covariance_parameters(p, k, d, model.alpha),
                parameters: metrics::model_parameters(p, k, d, model.alpha),
                mixture: ReportFile::from_report(&skill.mixture_report),
                hsmm: ReportFile::from_report(&skill.hmm_report),
            },
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a model file is plain data") + "\n"
    }

    /// Parses a model file of this format and version; [`ModelFile::to_skill`] checks its
    /// contents.
    pub fn from_json(text: &str) -> Result<ModelFile, ModelFileError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|error| ModelFileError::Parse(error.to_string()))?;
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

    /// Checks that the model was trained for this layout and these frames.
    pub fn check_against(&self, layout: &Layout, frames: &[String]) -> Result<(), ModelFileError> {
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
        if self.initial.len() != k || self.durations.len() != k {
            return Err(ModelFileError::Shape(format!(
                "`initial` and `durations` must have {k} entries"
            )));
        }
        let hmm = Hmm {
            emissions,
            initial: self.initial.clone(),
            transitions: matrix(&self.hmm_transitions, (k, k), "`hmm_transitions`")?,
        };
        let hsmm = Hsmm {
            hmm,
            transitions: matrix(&self.transitions, (k, k), "`transitions`")?,
            durations: self.durations.clone(),
            d_max: self.d_max,
        };
        if self.d_max == 0 || self.d_max > MAX_D_MAX {
            return Err(ModelFileError::Shape(format!(
                "`d_max` must be 1 to {MAX_D_MAX} steps"
            )));
        }
        Ok(Skill {
            hsmm,
            mixture_report: self.training.mixture.to_report()?,
            hmm_report: self.training.hsmm.to_report()?,
        })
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
    let covariances = frame
        .covariances
        .iter()
        .map(|c| matrix(c, (d, d), &what("covariances")))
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
            Some(SemiTied {
                h: matrix(&tied.h, (d, d), &what("h"))?,
                b: matrix(&tied.b, (d, d), &what("b"))?,
                diagonals: tied
                    .diagonals
                    .iter()
                    .map(|v| vector(v, d, &what("diagonals")))
                    .collect::<Result<_, _>>()?,
                log_abs_det_b: tied.log_abs_det_b,
            })
        }
    };
    Ok(FrameGaussians {
        means,
        covariances,
        semi_tied,
    })
}

/// Probabilities, durations and Gaussians as training leaves them.
fn check_values(file: &ModelFile) -> Result<(), ModelFileError> {
    let bad = |what: &str| Err(ModelFileError::Shape(what.to_string()));
    if !is_distribution(&file.priors) {
        return bad("`priors` must be non-negative and sum to 1");
    }
    if !is_distribution(&file.initial) {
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
        if !finite(&frame.means) || !frame.covariances.iter().all(|c| finite(c)) {
            return Err(ModelFileError::Shape(format!(
                "the means and covariances of frame `{}` must be finite",
                frame.frame
            )));
        }
        for (i, covariance) in frame.covariances.iter().enumerate() {
            let n = covariance.len();
            if covariance.iter().any(|row| row.len() != n) {
                continue; // reported as a shape error by the caller
            }
            let matrix = DMatrix::from_fn(n, n, |r, c| covariance[r][c]);
            if crate::gaussian::Factor::new(matrix).is_none() {
                return Err(ModelFileError::Shape(format!(
                    "the covariance of component {} in frame `{}` is not positive definite",
                    i + 1,
                    frame.frame
                )));
            }
        }
    }
    Ok(())
}

fn is_distribution(values: &[f64]) -> bool {
    values.iter().all(|&p| p.is_finite() && p >= 0.0)
        && (values.iter().sum::<f64>() - 1.0).abs() < 1e-6
}
