//! A mixture's free parameters as the coordinates EM extrapolates
//! ([`crate::em::squarem`]): log priors, then every frame's means, covariances and, for a
//! semi-tied frame, the basis B and the log diagonal factors.
//!
//! A blend of semi-tied and sample covariances (0 < alpha < 1, Eq. 10) has no coordinates:
//! its M-step maximises no objective that the E-step measures (the objective can fall from
//! one iteration to the next, see [`crate::em::Termination::Decreased`]), so there is no
//! monotone path to extrapolate along, and EM takes plain steps.
//!
//! Logs keep the priors and the variances positive along any extrapolation. A basis that
//! extrapolation makes singular or turns to a negative determinant is refused here (the
//! row update keeps `|B| > 0`, see [`super::semi_tied`]); a covariance it makes indefinite
//! is refused by the E-step's factorisation. EM then keeps its plain step.

use nalgebra::{DMatrix, DVector};

use super::mstep::Factors;
use super::semi_tied::SemiTied;
use super::{FrameGaussians, TpGmm};
use crate::em::Extrapolate;

/// A model during training with the factors of its covariances, if the M-step gave them.
/// Factors are datapoints, not parameters, so such a model is not extrapolated.
impl Extrapolate for (TpGmm, Option<Factors>) {
    fn coordinates(&self) -> Option<Vec<f64>> {
        match &self.1 {
            Some(_) => None,
            None => self.0.coordinates(),
        }
    }

    fn at(&self, coordinates: &[f64]) -> Option<Self> {
        let mut cursor = Cursor(coordinates);
        let model = self.0.read(&mut cursor)?;
        cursor.0.is_empty().then_some((model, None))
    }
}

impl TpGmm {
    /// The coordinates of every free parameter, in the order [`TpGmm::read`] takes them,
    /// or `None` for a blend.
    pub(crate) fn coordinates(&self) -> Option<Vec<f64>> {
        if self.alpha > 0.0 && self.alpha < 1.0 {
            return None;
        }
        let mut out: Vec<f64> = self
            .priors
            .iter()
            .map(|prior| prior.max(f64::MIN_POSITIVE).ln())
            .collect();
        for frame in &self.frames {
            for mean in &frame.means {
                out.extend(mean.iter());
            }
            for covariance in &frame.covariances {
                out.extend(covariance.iter());
            }
            if let Some(tied) = &frame.semi_tied {
                out.extend(tied.b.iter());
                for diagonal in &tied.diagonals {
                    out.extend(diagonal.iter().map(|value| value.ln()));
                }
            }
        }
        Some(out)
    }

    /// The model shaped like `self` at the coordinates at the front of `cursor`, or `None`
    /// when they name no valid model.
    pub(crate) fn read(&self, cursor: &mut Cursor<'_>) -> Option<TpGmm> {
        let priors = normalised_exp(cursor.take(self.priors.len())?)?;
        let dim = self.dim();
        let mut frames = Vec::with_capacity(self.frames.len());
        for frame in &self.frames {
            let means = (0..frame.means.len())
                .map(|_| cursor.take(dim).map(DVector::from_column_slice))
                .collect::<Option<Vec<_>>>()?;
            let covariances = (0..frame.covariances.len())
                .map(|_| {
                    cursor
                        .take(dim * dim)
                        .map(|values| DMatrix::from_column_slice(dim, dim, values))
                })
                .collect::<Option<Vec<_>>>()?;
            let semi_tied = match &frame.semi_tied {
                Some(tied) => Some(read_semi_tied(tied, cursor)?),
                None => None,
            };
            frames.push(FrameGaussians {
                means,
                covariances,
                semi_tied,
                spread: frame.spread.clone(),
            });
        }
        Some(TpGmm {
            alpha: self.alpha,
            priors,
            frames,
        })
    }
}

/// The coordinates not yet read.
pub(crate) struct Cursor<'a>(pub(crate) &'a [f64]);

impl<'a> Cursor<'a> {
    /// The next `count` coordinates, or `None` when fewer are left or one is not finite.
    pub(crate) fn take(&mut self, count: usize) -> Option<&'a [f64]> {
        if count > self.0.len() {
            return None;
        }
        let (taken, rest) = self.0.split_at(count);
        self.0 = rest;
        taken.iter().all(|value| value.is_finite()).then_some(taken)
    }
}

/// Probabilities from their logs, scaled to sum to one; `None` when one vanishes.
pub(crate) fn normalised_exp(logs: &[f64]) -> Option<Vec<f64>> {
    let top = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let values: Vec<f64> = logs.iter().map(|log| (log - top).exp()).collect();
    let total: f64 = values.iter().sum();
    let out: Vec<f64> = values.iter().map(|value| value / total).collect();
    out.iter().all(|&p| p > 0.0 && p.is_finite()).then_some(out)
}

/// A frame's basis and diagonal factors from the coordinates, with `H = B^-1` and
/// `ln |det B|` computed afresh.
fn read_semi_tied(shape: &SemiTied, cursor: &mut Cursor<'_>) -> Option<SemiTied> {
    let dim = shape.b.nrows();
    let b = DMatrix::from_column_slice(dim, dim, cursor.take(dim * dim)?);
    let diagonals = (0..shape.diagonals.len())
        .map(|_| {
            cursor
                .take(dim)
                .map(|logs| DVector::from_iterator(dim, logs.iter().map(|log| log.exp())))
        })
        .collect::<Option<Vec<_>>>()?;
    if diagonals.iter().flatten().any(|value| !value.is_normal()) {
        return None;
    }
    let lu = b.clone().lu();
    let diagonal = lu.u().diagonal();
    let sign = lu.p().determinant::<f64>() * diagonal.iter().map(|u| u.signum()).product::<f64>();
    if sign < 0.0 || diagonal.iter().any(|&u| u == 0.0) {
        return None;
    }
    let log_abs_det_b = diagonal.iter().map(|u| u.abs().ln()).sum();
    let h = lu.try_inverse()?;
    Some(SemiTied {
        b,
        h,
        diagonals,
        log_abs_det_b,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> TpGmm {
        let b: DMatrix<f64> = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, -0.3, 1.5]);
        let h = b.clone().try_inverse().unwrap();
        let log_abs_det_b = f64::ln(b.determinant().abs());
        TpGmm {
            alpha: 0.5,
            priors: vec![0.25, 0.75],
            frames: vec![FrameGaussians {
                means: vec![
                    DVector::from_vec(vec![1.0, 2.0]),
                    DVector::from_vec(vec![-1.0, 0.5]),
                ],
                covariances: vec![
                    DMatrix::from_row_slice(2, 2, &[2.0, 0.3, 0.3, 1.0]),
                    DMatrix::from_row_slice(2, 2, &[1.0, -0.2, -0.2, 0.5]),
                ],
                semi_tied: Some(SemiTied {
                    b,
                    h,
                    diagonals: vec![
                        DVector::from_vec(vec![0.5, 2.0]),
                        DVector::from_vec(vec![1.0, 3.0]),
                    ],
                    log_abs_det_b,
                }),
                spread: Vec::new(),
            }],
        }
    }

    #[test]
    fn a_model_read_back_from_its_coordinates_is_itself() {
        let model = model();
        let blend_coordinates = model.coordinates();
        assert!(blend_coordinates.is_none(), "a blend is never extrapolated");
        let model = TpGmm {
            alpha: 1.0,
            ..model
        };
        let coordinates = model.coordinates().unwrap();
        // Two priors, two means, two covariances, B and two diagonals.
        assert_eq!(coordinates.len(), 2 + 4 + 8 + 4 + 4);
        let back = model.read(&mut Cursor(&coordinates)).unwrap();
        assert!((back.priors[0] - 0.25).abs() < 1e-15);
        assert_eq!(back.frames[0].means, model.frames[0].means);
        assert_eq!(back.frames[0].covariances, model.frames[0].covariances);
        let (tied, read) = (
            model.frames[0].semi_tied.as_ref().unwrap(),
            back.frames[0].semi_tied.as_ref().unwrap(),
        );
        assert_eq!(read.b, tied.b);
        assert!((&read.h - &tied.h).amax() < 1e-15);
        assert!((read.log_abs_det_b - tied.log_abs_det_b).abs() < 1e-14);
        for (a, b) in read.diagonals.iter().zip(&tied.diagonals) {
            assert!((a - b).amax() < 1e-14);
        }
    }

    #[test]
    fn coordinates_that_name_no_model_are_refused() {
        let model = TpGmm {
            alpha: 1.0,
            ..model()
        };
        let coordinates = model.coordinates().unwrap();
        // B with a negative determinant: its first row negated (entries 0 and 2 of the
        // column-major block after priors, means and covariances).
        let mut flipped = coordinates.clone();
        for index in [14, 16] {
            flipped[index] = -flipped[index];
        }
        assert!(model.read(&mut Cursor(&flipped)).is_none());
        // A singular B.
        let mut singular = coordinates.clone();
        singular[14..18].copy_from_slice(&[1.0, 2.0, 2.0, 4.0]);
        assert!(model.read(&mut Cursor(&singular)).is_none());
        // A prior extrapolated out of existence, a coordinate not finite, too few.
        let mut vanished = coordinates.clone();
        vanished[0] = -1e4;
        assert!(model.read(&mut Cursor(&vanished)).is_none());
        let mut infinite = coordinates.clone();
        infinite[5] = f64::INFINITY;
        assert!(model.read(&mut Cursor(&infinite)).is_none());
        assert!(model.read(&mut Cursor(&coordinates[..10])).is_none());
        // Factored models are never extrapolated.
        assert!((model, Some(Vec::new())).coordinates().is_none());
    }
}
