//! How far a reproduction may go beyond the demonstrated situations (`model.spread`).
//!
//! A frame constrains a state when the state sits at the same place in that frame in every
//! demonstration; a frame whose view of the state moves from one demonstration to the next
//! only records the situations that happened to be shown. With a few demonstrations the
//! second kind still has narrow directions (four grasps on an arc of the valve are 17 mm wide
//! across it, seen from the goal handle), and outside the demonstrated range the product of
//! Gaussians (Eq. 13) pulls the state towards that frame's mean: 35 mm off the handle at
//! 22.5 deg where the training angles span 45 to 180 deg (EXPERIMENTS.md).
//!
//! The remedy widens each frame's Gaussian of each state, at reproduction only, by `spread`
//! times the scatter of the state's per-demonstration means in that frame:
//! `Sigma_i^(j) + s B_i^(j)`, with `B_i^(j) = sum_n w_n (m_n - m)(m_n - m)^T`, `m_n` the
//! responsibility-weighted mean of demonstration n's points in the frame, `w_n` its share of
//! the state's responsibility and `m` the state's mean. A direction the demonstrations agree
//! in keeps its precision; one they disagree in loses it as `s` grows. The trained
//! covariances (and so the emissions, the likelihoods and Table I's training) are left as
//! they are; the model file stores what is added beside them.
//!
//! `B` alone has two blind spots, which a person's demonstrations expose. It has at most
//! N - 1 directions for N demonstrations, so a frame keeps the precision of its within-state
//! scatter in every direction the few demonstrations happened not to span: four grasps on an
//! arc span a flat piece of the positions and orientations, and a grasp beyond the arc
//! leaves it. And it widens the one frame that does hold a state by that frame's own
//! scatter, which for a person is the hand's variability (7 mm at the valve's handle), not
//! the situations'. So the frames of each state are also weighed against each other in the
//! world's coordinates ([`relevance`]): a frame that predicts where the demonstrations put
//! the state no better than another frame in any direction is redundant, and its whole
//! Gaussian is scaled by how much worse it predicts; the frame that all others are
//! redundant to is widened only by its share of the scatter.

use nalgebra::{DMatrix, DVector};

use crate::error::TrainError;
use crate::gmm::TpGmm;
use crate::layout::Layout;
use crate::observations::{Demonstration, Observations};

mod relevance;

pub use relevance::{Standing, prediction_errors, relevance};

/// `B_i^(j)` of every frame j (outer) and component i (inner), D x D: the scatter of the
/// component's per-demonstration means ([`scatter_of_means`]) under `responsibilities`
/// (K x N, Eq. 12).
fn scatters_of_means(
    data: &Observations,
    responsibilities: &DMatrix<f64>,
) -> Vec<Vec<DMatrix<f64>>> {
    data.frames()
        .iter()
        .map(|points| {
            (0..responsibilities.nrows())
                .map(|i| scatter_of_means(points, responsibilities.row(i).iter(), data.lengths()))
                .collect()
        })
        .collect()
}

/// `sum_n w_n (m_n - m)(m_n - m)^T` for the points (D x N, demonstrations of `lengths` one
/// after the other) weighted by `weights` (N): `m_n` each demonstration's weighted mean, `w_n`
/// its share of the total weight, `m` the weighted mean of all. Zero with one demonstration
/// or none that carries weight.
pub fn scatter_of_means<'a>(
    points: &DMatrix<f64>,
    weights: impl Iterator<Item = &'a f64>,
    lengths: &[usize],
) -> DMatrix<f64> {
    let d = points.nrows();
    let weights: Vec<f64> = weights.copied().collect();
    let mut means = Vec::with_capacity(lengths.len());
    let mut offset = 0;
    for &length in lengths {
        let mass: f64 = weights[offset..offset + length].iter().sum();
        if mass > 0.0 {
            let mut mean = DVector::zeros(d);
            for (t, &weight) in weights[offset..offset + length].iter().enumerate() {
                mean.axpy(weight, &points.column(offset + t), 1.0);
            }
            means.push((mass, mean / mass));
        }
        offset += length;
    }
    let total: f64 = means.iter().map(|(mass, _)| mass).sum();
    let mut scatter = DMatrix::zeros(d, d);
    if total <= 0.0 {
        return scatter;
    }
    let grand = means.iter().fold(DVector::zeros(d), |sum, (mass, mean)| {
        sum + mean * (*mass / total)
    });
    for (mass, mean) in &means {
        let deviation = mean - &grand;
        scatter.ger(*mass / total, &deviation, &deviation, 1.0);
    }
    crate::gaussian::symmetrize(scatter)
}

/// Sets `model`'s spread to `spread` times the scatter of its per-demonstration means in
/// `data` ([`scatters_of_means`]), weighed between the frames by how well each predicts
/// the `demonstrations` (the training ones, in `data`'s order; [`relevance`]); with
/// `spread = 0` it has none.
pub fn widen(
    model: &mut TpGmm,
    data: &Observations,
    demonstrations: &[Demonstration],
    layout: &Layout,
    spread: f64,
) -> Result<(), TrainError> {
    if spread == 0.0 {
        for frame in &mut model.frames {
            frame.spread.clear();
        }
        return Ok(());
    }
    let (responsibilities, _) = model.responsibilities(data)?;
    let scatters = scatters_of_means(data, &responsibilities);
    let errors = prediction_errors(data, demonstrations, layout, model, &responsibilities);
    let standings: Vec<Vec<Standing>> = (0..model.components())
        .map(|i| relevance(&errors.iter().map(|per| &per[i]).collect::<Vec<_>>()))
        .collect();
    for (j, (frame, scatter)) in model.frames.iter_mut().zip(scatters).enumerate() {
        frame.spread = scatter
            .into_iter()
            .enumerate()
            .map(|(i, b)| widening(&frame.covariances[i], b, spread, standings[i][j]))
            .collect();
    }
    Ok(())
}

/// What reproductions add to a frame's covariance `sigma` of a state with scatter `b`:
/// `s B` for a frame that shares the state with others; `s r B` for the frame all others
/// are redundant to, `r < 1` its prediction error's share of the next best frame's (the
/// scatter of the one frame that holds a state is the teacher's, not the situations'); and
/// for a redundant frame its widened Gaussian scaled by how much worse it predicts,
/// `r (Sigma + s B) - Sigma`.
fn widening(
    sigma: &DMatrix<f64>,
    scatter: DMatrix<f64>,
    spread: f64,
    standing: Standing,
) -> DMatrix<f64> {
    match standing {
        Standing::Shared => scatter * spread,
        Standing::Sole { ratio } => scatter * (spread * ratio.min(1.0)),
        Standing::Redundant { ratio } => {
            let ratio = ratio.max(1.0);
            crate::gaussian::symmetrize(sigma * (ratio - 1.0) + scatter * (spread * ratio))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two demonstrations of two points each, one of weight 3 and one of weight 1 overall:
    /// the scatter of their means about the weighted grand mean, by hand.
    #[test]
    fn the_scatter_is_that_of_the_weighted_means() {
        let points = DMatrix::from_column_slice(2, 4, &[0.0, 0.0, 2.0, 0.0, 10.0, 4.0, 10.0, 4.0]);
        let weights = [1.0, 2.0, 0.5, 0.5];
        let scatter = scatter_of_means(&points, weights.iter(), &[2, 2]);
        // Means: (4/3, 0) with mass 3 and (10, 4) with mass 1; grand mean (3.5, 1).
        let a = DVector::from_vec(vec![4.0 / 3.0 - 3.5, -1.0]);
        let b = DVector::from_vec(vec![10.0 - 3.5, 3.0]);
        let expected = &a * a.transpose() * 0.75 + &b * b.transpose() * 0.25;
        assert!((scatter - expected).amax() < 1e-12);
    }

    /// A shared frame is widened by `s B`, the sole one by its share of it, and a
    /// redundant one's widened Gaussian is scaled by its ratio (never narrowed).
    #[test]
    fn each_standing_widens_as_documented() {
        let sigma = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
        let b = DMatrix::from_row_slice(2, 2, &[0.3, -0.1, -0.1, 0.2]);
        let close = |a: DMatrix<f64>, e: DMatrix<f64>| assert!((a - e).amax() < 1e-12);
        close(
            widening(&sigma, b.clone(), 30.0, Standing::Shared),
            &b * 30.0,
        );
        let sole = Standing::Sole { ratio: 0.01 };
        close(widening(&sigma, b.clone(), 30.0, sole), &b * 0.3);
        let redundant = Standing::Redundant { ratio: 40.0 };
        let widened = widening(&sigma, b.clone(), 30.0, redundant) + &sigma;
        close(widened, (&sigma + &b * 30.0) * 40.0);
        let better = Standing::Redundant { ratio: 0.5 };
        close(widening(&sigma, b.clone(), 30.0, better), &b * 30.0);
    }

    /// Demonstrations that agree leave nothing to widen; a single one neither.
    #[test]
    fn agreeing_demonstrations_have_no_scatter() {
        let points = DMatrix::from_column_slice(2, 4, &[1.0, 2.0, 3.0, 4.0, 1.0, 2.0, 3.0, 4.0]);
        let weights = [1.0; 4];
        assert_eq!(
            scatter_of_means(&points, weights.iter(), &[2, 2]),
            DMatrix::zeros(2, 2)
        );
        let lone = scatter_of_means(&points, weights.iter(), &[4]);
        assert_eq!(lone, DMatrix::zeros(2, 2));
        let none = scatter_of_means(&points, [0.0; 4].iter(), &[2, 2]);
        assert_eq!(none, DMatrix::zeros(2, 2));
    }
}
