//! Adapting a task-parameterized model to new frames (Eqs. 13-14): each component's Gaussians
//! in the P frames are mapped into the world by the new frames, `N(A_j mu_i^(j) + b_j,
//! A_j Sigma_i^(j) A_j^T)`, and multiplied.
//!
//! The product is formed two Gaussians at a time, each step with one Cholesky solve and no
//! explicit inverse: for `N(a, A) N(b, B)`, with `S = A + B`,
//! `Sigma = A S^-1 B = A - A S^-1 A` and `mu = a + A S^-1 (b - a)`. This equals Eq. 14's
//! `(sum_j Sigma_j^-1)^-1` form and stays accurate when one frame is far more precise than
//! another, which is the usual case (a frame that the task must reach exactly).

use nalgebra::DMatrix;

use crate::frames::Frame;
use crate::gaussian::{Factor, Gaussian, symmetrize};
use crate::gmm::TpGmm;
use crate::layout::Layout;

/// The product's covariance lost positive definiteness (the frames' covariances are not
/// valid covariances).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the product of Gaussians of component {component} is not positive definite")]
pub struct PogError {
    pub component: usize,
}

impl crate::error::Coded for PogError {
    fn code(&self) -> &'static str {
        "E0407"
    }

    fn subject(&self) -> crate::error::Subject {
        crate::error::Subject::section("frame")
    }
}

/// Component i of frame j seen in the world through `frame`: `N(A mu + b, A Sigma A^T)`.
pub fn transformed(
    model: &TpGmm,
    layout: &Layout,
    component: usize,
    j: usize,
    frame: &Frame,
) -> Gaussian {
    transformed_by(
        model,
        layout,
        component,
        j,
        frame,
        &FrameMatrix::of(frame, layout),
    )
}

/// A frame's dense `A` for a layout, built once for all the components it maps; `None` when
/// it is the identity, whose covariances need no product (a whole-body model of K = 75,
/// D = 94 would spend 15 ms on `I Sigma I`).
struct FrameMatrix(Option<DMatrix<f64>>);

impl FrameMatrix {
    fn of(frame: &Frame, layout: &Layout) -> FrameMatrix {
        let a = frame.a_matrix(layout);
        FrameMatrix((!a.is_identity(0.0)).then_some(a))
    }
}

fn transformed_by(
    model: &TpGmm,
    layout: &Layout,
    component: usize,
    j: usize,
    frame: &Frame,
    a: &FrameMatrix,
) -> Gaussian {
    let local = &model.frames[j];
    let mut mean = local.means[component].clone();
    frame.to_global(
        layout,
        local.means[component].as_slice(),
        mean.as_mut_slice(),
    );
    // A model trained with a spread widens each frame's view, at reproduction only. A
    // model's covariances and spreads are exactly symmetric (training and the model file
    // make them so), and so is their product with a matrix on both sides once symmetrised.
    let widened;
    let local_covariance = match local.spread.get(component) {
        Some(spread) => {
            widened = &local.covariances[component] + spread;
            &widened
        }
        None => &local.covariances[component],
    };
    let covariance = match &a.0 {
        Some(a) => symmetrize(a * local_covariance * a.transpose()),
        None => local_covariance.clone(),
    };
    Gaussian::new(mean, covariance)
}

/// `N(a) N(b)`, normalised, by one Cholesky solve.
pub fn product(a: &Gaussian, b: &Gaussian) -> Option<Gaussian> {
    let sum = Factor::new(&a.covariance + &b.covariance)?;
    // S^-1 A, so that A S^-1 = (S^-1 A)^T.
    let gain_t = sum.solve_matrix(&a.covariance);
    let gain = gain_t.transpose();
    let mean = &a.mean + &gain * (&b.mean - &a.mean);
    let covariance = symmetrize(&a.covariance - &gain * &a.covariance);
    Some(Gaussian::new(mean, covariance))
}

/// Every component adapted to `frames` (one per model frame, in order): the Gaussians
/// `N(mu~_i, Sigma~_i)` of Eq. 14.
pub fn adapt(model: &TpGmm, layout: &Layout, frames: &[Frame]) -> Result<Vec<Gaussian>, PogError> {
    let matrices: Vec<FrameMatrix> = frames.iter().map(|f| FrameMatrix::of(f, layout)).collect();
    (0..model.components())
        .map(|i| {
            let mut gaussians = frames
                .iter()
                .zip(&matrices)
                .enumerate()
                .map(|(j, (frame, a))| transformed_by(model, layout, i, j, frame, a));
            let first = gaussians.next().ok_or(PogError { component: i + 1 })?;
            gaussians.try_fold(first, |acc, next| {
                product(&acc, &next).ok_or(PogError { component: i + 1 })
            })
        })
        .collect()
}

/// The precision form of Eq. 14, with explicit inverses: the independent reference that
/// the tests hold [`product`] to.
pub fn product_by_precisions(gaussians: &[Gaussian]) -> Option<Gaussian> {
    let dim = gaussians.first()?.mean.len();
    let mut precision = DMatrix::zeros(dim, dim);
    let mut information = nalgebra::DVector::zeros(dim);
    for gaussian in gaussians {
        let inverse = gaussian.covariance.clone().try_inverse()?;
        information += &inverse * &gaussian.mean;
        precision += inverse;
    }
    let covariance = precision.try_inverse()?;
    Some(Gaussian::new(
        &covariance * information,
        symmetrize(covariance),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::Pose;
    use crate::gaussian::tests::random_spd;
    use crate::gmm::FrameGaussians;
    use crate::layout::{Block, Space};
    use crate::quat;
    use nalgebra::DVector;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn layout() -> Layout {
        Layout::new(
            vec![
                Block {
                    name: "p".into(),
                    space: Space::Euclidean(3),
                },
                Block {
                    name: "q".into(),
                    space: Space::Quaternion,
                },
            ],
            1,
        )
        .unwrap()
    }

    fn random_model(rng: &mut ChaCha8Rng, frames: usize) -> TpGmm {
        let frames = (0..frames)
            .map(|_| FrameGaussians {
                means: (0..2)
                    .map(|_| DVector::from_fn(14, |_, _| rng.random_range(-1.0..1.0)))
                    .collect(),
                covariances: (0..2).map(|_| random_spd(14, rng) * 0.1).collect(),
                semi_tied: None,
                spread: Vec::new(),
            })
            .collect();
        TpGmm {
            alpha: 0.0,
            priors: vec![0.5, 0.5],
            frames,
        }
    }

    fn random_frame(rng: &mut ChaCha8Rng) -> Frame {
        let q = quat::normalize([0, 1, 2, 3].map(|_| rng.random_range(-1.0..1.0)));
        Frame::new(Pose::new([0, 1, 2].map(|_| rng.random_range(-1.0..1.0)), q).unwrap())
    }

    /// `gaussian` is the product of `parts` by the precision form, to 1e-9.
    fn assert_is_product(gaussian: &Gaussian, parts: &[Gaussian]) {
        let expected = product_by_precisions(parts).unwrap();
        assert!((&gaussian.mean - &expected.mean).amax() < 1e-9);
        assert!(
            (&gaussian.covariance - &expected.covariance).amax()
                < 1e-9 * expected.covariance.amax()
        );
    }

    #[test]
    fn one_frame_gives_that_frames_transformed_gaussian() {
        let mut rng = ChaCha8Rng::seed_from_u64(20);
        let model = random_model(&mut rng, 1);
        let frame = random_frame(&mut rng);
        let adapted = adapt(&model, &layout(), std::slice::from_ref(&frame)).unwrap();
        let a = frame.a_matrix(&layout());
        let b = frame.b_vector(&layout());
        for (i, gaussian) in adapted.iter().enumerate() {
            let mean = &a * &model.frames[0].means[i] + &b;
            let covariance = &a * &model.frames[0].covariances[i] * a.transpose();
            assert!((&gaussian.mean - mean).amax() < 1e-12);
            assert!((&gaussian.covariance - covariance).amax() < 1e-12);
        }
    }

    #[test]
    fn two_frames_give_the_closed_form_product() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let model = random_model(&mut rng, 2);
        let frames = [random_frame(&mut rng), random_frame(&mut rng)];
        let adapted = adapt(&model, &layout(), &frames).unwrap();
        for (i, gaussian) in adapted.iter().enumerate() {
            let parts: Vec<Gaussian> = (0..2)
                .map(|j| transformed(&model, &layout(), i, j, &frames[j]))
                .collect();
            assert_is_product(gaussian, &parts);
        }
    }

    /// A spread widens each frame's covariance before the frame maps it, by hand through
    /// the precision form; a frame widened without bound leaves the other's Gaussian.
    #[test]
    fn a_spread_widens_each_frames_view_before_the_product() {
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let plain = random_model(&mut rng, 2);
        let mut widened = plain.clone();
        for frame in &mut widened.frames {
            frame.spread = (0..2).map(|_| random_spd(14, &mut rng) * 0.05).collect();
        }
        let frames = [random_frame(&mut rng), random_frame(&mut rng)];
        let adapted = adapt(&widened, &layout(), &frames).unwrap();
        for (i, gaussian) in adapted.iter().enumerate() {
            let parts: Vec<Gaussian> = (0..2)
                .map(|j| {
                    let a = frames[j].a_matrix(&layout());
                    let local = &widened.frames[j];
                    let seen = transformed(&plain, &layout(), i, j, &frames[j]);
                    let covariance =
                        &a * (&local.covariances[i] + &local.spread[i]) * a.transpose();
                    Gaussian::new(seen.mean, symmetrize(covariance))
                })
                .collect();
            assert_is_product(gaussian, &parts);
        }
        let mut vanishing = plain.clone();
        vanishing.frames[1].spread = (0..2).map(|_| DMatrix::identity(14, 14) * 1e9).collect();
        let only_first = adapt(&vanishing, &layout(), &frames).unwrap();
        for (i, gaussian) in only_first.iter().enumerate() {
            let first = transformed(&plain, &layout(), i, 0, &frames[0]);
            assert!((&gaussian.mean - &first.mean).amax() < 1e-6);
        }
    }

    #[test]
    fn moving_every_frame_moves_the_product_with_them() {
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let model = random_model(&mut rng, 2);
        let frames = [random_frame(&mut rng), random_frame(&mut rng)];
        let motion = random_frame(&mut rng);
        // Compose each frame with the same rigid motion: p' = R_m p + t_m, q' = q_m q.
        let moved: Vec<Frame> = frames
            .iter()
            .map(|frame| {
                let position = (quat::rotation_matrix(motion.pose().unwrap().quat())
                    * nalgebra::Vector3::from(frame.pose().unwrap().position())
                    + nalgebra::Vector3::from(motion.pose().unwrap().position()))
                .into();
                Frame::new(
                    Pose::new(
                        position,
                        quat::multiply(motion.pose().unwrap().quat(), frame.pose().unwrap().quat()),
                    )
                    .unwrap(),
                )
            })
            .collect();
        let before = adapt(&model, &layout(), &frames).unwrap();
        let after = adapt(&model, &layout(), &moved).unwrap();
        let a = motion.a_matrix(&layout());
        let b = motion.b_vector(&layout());
        for (original, moved) in before.iter().zip(&after) {
            assert!((&moved.mean - (&a * &original.mean + &b)).amax() < 1e-9);
            assert!((&moved.covariance - &a * &original.covariance * a.transpose()).amax() < 1e-9);
        }
    }
}
