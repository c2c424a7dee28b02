//! Which frames hold a state: how well each frame predicts where the demonstrations put the
//! state, compared between the frames in the world's coordinates.
//!
//! Frame j predicts that demonstration n passes through state i at `A_t m + b_t`, the
//! state's local mean `m = mu_i^(j)` seen through the frame's pose at each step t (Eq. 13's
//! map); the demonstration's points `A_t x_t + b_t` (`x_t` the point seen from the frame)
//! miss that by `A_t (x_t - m)`. The
//! responsibility-weighted mean of that miss over demonstration n is its error `e_n`, and
//! the frame's prediction error of the state is `G = sum_n w_n e_n e_n^T`, `w_n` the
//! demonstration's share of the state's responsibility. Unlike the scatter `B` in the
//! frame's own coordinates, all frames' `G` of a state are in the same coordinates, so they
//! can be compared direction by direction.
//!
//! Only the Euclidean values (positions) that a frame acts on are compared: an error in a
//! quaternion and one in a position are not commensurable, a position is what a task's
//! contacts are judged by, and a block no frame acts on (a time input) looks the same from
//! every frame.
//! Each Euclidean block is measured in units of its spread over the training data, so that
//! blocks in different units weigh alike; within a block the units are kept, so the
//! comparison does not depend on how the world's axes are turned.

use nalgebra::{DMatrix, DVector};

use crate::frames::Frame;
use crate::gmm::TpGmm;
use crate::layout::{Layout, Space};
use crate::observations::{Demonstration, Observations};

/// A frame is redundant to another when its prediction error is at least this share of the
/// other's in every direction (the smallest generalized eigenvalue of the pair): it knows
/// nothing about the state that the other does not know as well. At the valve's grasp the
/// goal handle is worse than the start handle by 0.41 or more in every direction; at the
/// pick-and-place's put-down the object frame is better than the box's by 0.006 in one, the
/// height of the object on the table, which only it knows (EXPERIMENTS.md: 0.05 to 0.3 give
/// the same success rates on both scenes).
pub const REDUNDANT: f64 = 0.2;

/// Directions in which both frames predict (almost) perfectly are compared against this
/// share of their mean prediction error per coordinate, so that a tie at zero does not make
/// either frame better by rounding.
const FLOOR: f64 = 1e-3;

/// A frame's standing in a state, with `ratio` the trace of its prediction error over that
/// of the best other frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Standing {
    /// The frame knows something about the state that no other frame knows as well.
    Shared,
    /// Every other frame is redundant to this one: it alone holds the state.
    Sole { ratio: f64 },
    /// Another frame predicts the state at least as well in every direction.
    Redundant { ratio: f64 },
}

/// The prediction error `G` of every frame (outer) and component (inner) of `model` over
/// the `demonstrations` that `data` was made of (in its order), with `responsibilities`
/// (K x N) weighing their points: E x E for the E Euclidean value coordinates the frames act
/// on, each block in units of its spread. Empty (0 x 0) when there are none.
pub fn prediction_errors(
    data: &Observations,
    demonstrations: &[Demonstration],
    layout: &Layout,
    model: &TpGmm,
    responsibilities: &DMatrix<f64>,
) -> Vec<Vec<DMatrix<f64>>> {
    let coordinates = Coordinates::of(layout, demonstrations);
    (0..data.frame_count())
        .map(|j| {
            (0..model.components())
                .map(|i| {
                    let mean = &model.frames[j].means[i];
                    let errors = demonstration_errors(
                        data,
                        demonstrations,
                        layout,
                        j,
                        mean,
                        responsibilities.row(i).iter(),
                    );
                    second_moment(&errors, &coordinates)
                })
                .collect()
        })
        .collect()
}

/// The Euclidean value coordinates of a layout and the scale of each.
struct Coordinates {
    indices: Vec<usize>,
    scales: Vec<f64>,
}

impl Coordinates {
    fn of(layout: &Layout, demonstrations: &[Demonstration]) -> Coordinates {
        let acted: Vec<usize> = demonstrations
            .first()
            .map(|demo| {
                demo.frames
                    .iter()
                    .flat_map(|frames| frames.at(0).blocks_acted_on(layout))
                    .collect()
            })
            .unwrap_or_default();
        let mut indices = Vec::new();
        let mut scales = Vec::new();
        for segment in layout.segments() {
            let Space::Euclidean(n) = segment.space else {
                continue;
            };
            if segment.order != 0 || !acted.contains(&segment.block) {
                continue;
            }
            let block: Vec<usize> = (segment.offset..segment.offset + n).collect();
            let scale = spread_of(&block, demonstrations);
            scales.extend(std::iter::repeat_n(scale, n));
            indices.extend(block);
        }
        Coordinates { indices, scales }
    }
}

/// The root mean variance of `rows` over every point of the demonstrations; 1 when they do
/// not vary (or there are none), so that a block that never moves is measured as it is.
fn spread_of(rows: &[usize], demonstrations: &[Demonstration]) -> f64 {
    let variances: Vec<f64> = rows
        .iter()
        .filter_map(|&row| {
            let values: Vec<f64> = demonstrations
                .iter()
                .flat_map(|demo| {
                    (0..demo.trajectory.ncols()).map(move |t| demo.trajectory[(row, t)])
                })
                .collect();
            let n = values.len() as f64;
            let mean = values.iter().sum::<f64>() / n;
            (!values.is_empty()).then(|| values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n)
        })
        .collect();
    let scale = (variances.iter().sum::<f64>() / variances.len().max(1) as f64).sqrt();
    if scale.is_finite() && scale > 0.0 {
        scale
    } else {
        1.0
    }
}

/// Each demonstration's responsibility mass and its mean miss `A_t (x_t - m)` in the world,
/// for frame `j` and the state's local mean `m`; demonstrations without mass are left out.
fn demonstration_errors<'a>(
    data: &Observations,
    demonstrations: &[Demonstration],
    layout: &Layout,
    j: usize,
    mean: &DVector<f64>,
    weights: impl Iterator<Item = &'a f64>,
) -> Vec<(f64, DVector<f64>)> {
    let points = data.frame(j);
    let weights: Vec<f64> = weights.copied().collect();
    let mut errors = Vec::with_capacity(demonstrations.len());
    let mut offset = 0;
    for (demo, &length) in demonstrations.iter().zip(data.lengths()) {
        let frames = &demo.frames[j.min(demo.frames.len().saturating_sub(1))];
        let mut mass = 0.0;
        let mut miss = DVector::zeros(mean.len());
        for t in 0..length {
            let weight = weights[offset + t];
            if weight > 0.0 {
                let local = points.column(offset + t) - mean;
                miss.axpy(weight, &linear_to_global(frames.at(t), layout, &local), 1.0);
                mass += weight;
            }
        }
        if mass > 0.0 {
            errors.push((mass, miss / mass));
        }
        offset += length;
    }
    errors
}

/// `A v`: the frame's map of a difference of datapoints to the world, without its offset.
fn linear_to_global(frame: &Frame, layout: &Layout, v: &DVector<f64>) -> DVector<f64> {
    let mut moved = DVector::zeros(v.len());
    let mut origin = DVector::zeros(v.len());
    frame.to_global(layout, v.as_slice(), moved.as_mut_slice());
    frame.to_global(layout, &vec![0.0; v.len()], origin.as_mut_slice());
    moved - origin
}

/// `sum_n w_n e_n e_n^T` over the chosen coordinates, scaled.
fn second_moment(errors: &[(f64, DVector<f64>)], coordinates: &Coordinates) -> DMatrix<f64> {
    let e = coordinates.indices.len();
    let total: f64 = errors.iter().map(|(mass, _)| mass).sum();
    let mut moment = DMatrix::zeros(e, e);
    if total <= 0.0 {
        return moment;
    }
    for (mass, miss) in errors {
        let picked = DVector::from_fn(e, |r, _| {
            miss[coordinates.indices[r]] / coordinates.scales[r]
        });
        moment.ger(mass / total, &picked, &picked, 1.0);
    }
    crate::gaussian::symmetrize(moment)
}

/// The standing of each frame in a state from the frames' prediction errors `G` (one per
/// frame, all E x E in the same coordinates).
pub fn relevance(errors: &[&DMatrix<f64>]) -> Vec<Standing> {
    let frames = errors.len();
    if frames < 2 || errors[0].nrows() == 0 {
        return vec![Standing::Shared; frames];
    }
    let traces: Vec<f64> = errors.iter().map(|g| g.trace()).collect();
    let best_other = |j: usize| {
        (0..frames)
            .filter(|&k| k != j)
            .min_by(|&a, &b| traces[a].total_cmp(&traces[b]))
            .expect("two frames or more")
    };
    let redundant: Vec<bool> = (0..frames)
        .map(|j| worse_everywhere(errors[j], errors[best_other(j)]))
        .collect();
    (0..frames)
        .map(|j| {
            let ratio = floored_ratio(traces[j], traces[best_other(j)]);
            if redundant[j] {
                Standing::Redundant { ratio }
            } else if (0..frames).filter(|&k| k != j).all(|k| redundant[k]) {
                Standing::Sole { ratio }
            } else {
                Standing::Shared
            }
        })
        .collect()
}

/// `a / b` for two traces of E x E errors, each with the floor of [`worse_everywhere`]
/// added, so that a frame that predicts perfectly makes the other's ratio large but finite
/// (about `2 / FLOOR`), never infinite; 1 for two perfect frames.
fn floored_ratio(a: f64, b: f64) -> f64 {
    let floor = FLOOR * (a + b) / 2.0;
    if floor > 0.0 && floor.is_finite() {
        (a + floor) / (b + floor)
    } else {
        1.0
    }
}

/// Whether `g` is at least [`REDUNDANT`] times `other` in every direction: the smallest
/// eigenvalue of `L^-1 g L^-T`, `L L^T = other`, both floored. Frames that both predict
/// perfectly, or errors that are not finite, are no evidence either way.
fn worse_everywhere(g: &DMatrix<f64>, other: &DMatrix<f64>) -> bool {
    let e = g.nrows();
    let floor = FLOOR * (g.trace() + other.trace()) / (2 * e) as f64;
    if !(floor > 0.0 && floor.is_finite()) {
        return false;
    }
    let identity = DMatrix::<f64>::identity(e, e) * floor;
    let Some(factor) = (other + &identity).cholesky() else {
        return false;
    };
    let l = factor.l();
    let Some(inverse) = l.try_inverse() else {
        return false;
    };
    let whitened = crate::gaussian::symmetrize(&inverse * (g + &identity) * inverse.transpose());
    whitened.symmetric_eigenvalues().min() >= REDUNDANT
}

#[cfg(test)]
mod tests {
    use nalgebra::{Rotation3, Vector3};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::frames::{FramePoses, Pose};
    use crate::gmm::FrameGaussians;
    use crate::layout::Block;
    use crate::quat;

    fn layout() -> Layout {
        let block = |name: &str, space| Block {
            name: name.into(),
            space,
        };
        Layout::new(
            vec![
                block("position", Space::Euclidean(3)),
                block("orientation", Space::Quaternion),
            ],
            1,
        )
        .unwrap()
    }

    fn random_frame(rng: &mut ChaCha8Rng) -> Frame {
        let q = quat::normalize(std::array::from_fn(|_| rng.random_range(-1.0..1.0)));
        let p = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        Frame::new(Pose::new(p, q).unwrap())
    }

    fn random_trajectory(length: usize, rng: &mut ChaCha8Rng) -> DMatrix<f64> {
        let mut trajectory = DMatrix::from_fn(14, length, |_, _| rng.random_range(-1.0..1.0));
        for t in 0..length {
            let q = quat::normalize(std::array::from_fn(|r| trajectory[(3 + r, t)]));
            for (r, value) in q.iter().enumerate() {
                trajectory[(3 + r, t)] = *value;
            }
        }
        trajectory
    }

    /// Three demonstrations seen from a frame constant over each and one that moves at
    /// every step, with two components of random means.
    fn situation(rng: &mut ChaCha8Rng) -> (Vec<Demonstration>, Observations, TpGmm) {
        let lengths = [5, 7, 4];
        let demonstrations: Vec<Demonstration> = lengths
            .iter()
            .map(|&length| Demonstration {
                trajectory: random_trajectory(length, rng),
                frames: vec![
                    FramePoses::Constant(random_frame(rng)),
                    FramePoses::Varying((0..length).map(|_| random_frame(rng)).collect()),
                ],
            })
            .collect();
        let data = Observations::from_demonstrations(&layout(), &demonstrations).unwrap();
        let frame = |rng: &mut ChaCha8Rng| FrameGaussians {
            means: (0..2)
                .map(|_| DVector::from_fn(14, |_, _| rng.random_range(-1.0..1.0)))
                .collect(),
            covariances: vec![DMatrix::identity(14, 14); 2],
            semi_tied: None,
            spread: Vec::new(),
        };
        let model = TpGmm {
            alpha: 0.0,
            priors: vec![0.5, 0.5],
            frames: vec![frame(rng), frame(rng)],
        };
        (demonstrations, data, model)
    }

    /// The root mean variance of the positions over every point, by hand.
    fn position_scale(demonstrations: &[Demonstration]) -> f64 {
        let points: Vec<Vector3<f64>> = demonstrations
            .iter()
            .flat_map(|demo| {
                (0..demo.trajectory.ncols())
                    .map(|t| demo.trajectory.fixed_view::<3, 1>(0, t).into_owned())
                    .collect::<Vec<_>>()
            })
            .collect();
        let n = points.len() as f64;
        let mean = points.iter().sum::<Vector3<f64>>() / n;
        let variance: f64 = points
            .iter()
            .map(|p| (p - mean).norm_squared())
            .sum::<f64>()
            / n;
        (variance / 3.0).sqrt()
    }

    /// The prediction error is `sum_n w_n e_n e_n^T` with `e_n` the weighted mean of
    /// `A_t (x_t - m)` over demonstration n, `A_t` the frame's dense matrix at step t: the
    /// same numbers by the frames' matrices of Eq. 20 instead of their maps.
    #[test]
    fn the_prediction_error_is_that_of_the_frames_matrices() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (demonstrations, data, model) = situation(&mut rng);
        let responsibilities =
            DMatrix::from_fn(2, data.points(), |_, _| rng.random_range(0.0..1.0));
        let errors =
            prediction_errors(&data, &demonstrations, &layout(), &model, &responsibilities);
        let scale = position_scale(&demonstrations);
        for (j, per_frame) in errors.iter().enumerate() {
            for (i, error) in per_frame.iter().enumerate() {
                let mut expected = DMatrix::zeros(3, 3);
                let mut parts = Vec::new();
                let mut offset = 0;
                for demo in &demonstrations {
                    let (mut mass, mut miss) = (0.0, DVector::zeros(14));
                    for t in 0..demo.trajectory.ncols() {
                        let weight = responsibilities[(i, offset + t)];
                        let a = demo.frames[j].at(t).a_matrix(&layout());
                        let local = data.frame(j).column(offset + t) - &model.frames[j].means[i];
                        miss += a * local * weight;
                        mass += weight;
                    }
                    parts.push((mass, miss.rows(0, 3) / (mass * scale)));
                    offset += demo.trajectory.ncols();
                }
                let total: f64 = parts.iter().map(|(mass, _)| mass).sum();
                for (mass, e) in &parts {
                    expected += e * e.transpose() * (mass / total);
                }
                let error = (error - &expected).amax();
                assert!(error < 1e-12, "frame {j} component {i}: {error}");
            }
        }
    }

    /// A block no frame acts on (a time input) is left out of the comparison; the positions
    /// the frames act on are in.
    #[test]
    fn only_the_blocks_the_frames_act_on_are_compared() {
        let block = |name: &str, n| Block {
            name: name.into(),
            space: Space::Euclidean(n),
        };
        let layout = Layout::new(vec![block("time", 1), block("position", 3)], 0).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let frame = |rng: &mut ChaCha8Rng| {
            let pose = random_frame(rng).pose().unwrap();
            FramePoses::Constant(Frame::with(
                crate::frames::Transform::Pose(pose),
                Some(vec![1]),
            ))
        };
        let demonstrations: Vec<Demonstration> = (0..3)
            .map(|_| Demonstration {
                trajectory: DMatrix::from_fn(4, 6, |_, _| rng.random_range(-1.0..1.0)),
                frames: vec![frame(&mut rng), frame(&mut rng)],
            })
            .collect();
        let data = Observations::from_demonstrations(&layout, &demonstrations).unwrap();
        let model = TpGmm {
            alpha: 0.0,
            priors: vec![1.0],
            frames: (0..2)
                .map(|_| FrameGaussians {
                    means: vec![DVector::zeros(4)],
                    covariances: vec![DMatrix::identity(4, 4)],
                    semi_tied: None,
                    spread: Vec::new(),
                })
                .collect(),
        };
        let ones = DMatrix::from_element(1, data.points(), 1.0);
        let errors = prediction_errors(&data, &demonstrations, &layout, &model, &ones);
        assert_eq!(errors[0][0].shape(), (3, 3));
        assert!(errors[0][0].trace() > 0.0);
    }

    /// A layout without a Euclidean block has nothing to compare: every frame shares.
    #[test]
    fn orientations_alone_are_not_compared() {
        let empty = DMatrix::<f64>::zeros(0, 0);
        assert_eq!(relevance(&[&empty, &empty]), vec![Standing::Shared; 2]);
    }

    /// One frame, or frames that both predict perfectly, give no evidence.
    #[test]
    fn a_lone_frame_and_a_tie_at_zero_share() {
        let g = DMatrix::<f64>::identity(3, 3);
        assert_eq!(relevance(&[&g]), vec![Standing::Shared]);
        let zero = DMatrix::<f64>::zeros(3, 3);
        assert_eq!(relevance(&[&zero, &zero]), vec![Standing::Shared; 2]);
    }

    /// A frame a hundred times worse in every direction is redundant by that ratio, and the
    /// other holds the state alone.
    #[test]
    fn a_frame_worse_everywhere_is_redundant() {
        let good = DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 2.0, 3.0])) * 1e-4;
        let bad = &good * 100.0;
        let standings = relevance(&[&good, &bad]);
        let Standing::Sole { ratio: sole } = standings[0] else {
            panic!("{standings:?}")
        };
        let Standing::Redundant { ratio } = standings[1] else {
            panic!("{standings:?}")
        };
        // The traces 6e-4 and 6e-2, each with the floor 1e-3 of their mean added.
        let floor = 1e-3 * (6e-4 + 6e-2) / 2.0;
        let expected = (6e-2 + floor) / (6e-4 + floor);
        assert!((ratio - expected).abs() < 1e-9 && (sole - 1.0 / expected).abs() < 1e-12);
    }

    /// Against a frame that predicts a state perfectly the other is redundant by a large
    /// but finite ratio, and the perfect frame's own widening is not zero by a division.
    #[test]
    fn a_perfect_frame_leaves_finite_ratios() {
        let perfect = DMatrix::<f64>::zeros(3, 3);
        let scattered = DMatrix::<f64>::identity(3, 3) * 1e-4;
        let standings = relevance(&[&perfect, &scattered]);
        let Standing::Redundant { ratio } = standings[1] else {
            panic!("{standings:?}")
        };
        let Standing::Sole { ratio: sole } = standings[0] else {
            panic!("{standings:?}")
        };
        assert!(ratio.is_finite() && (ratio - (1.0 + 5e-4) / 5e-4).abs() < 1e-6);
        assert!(sole > 0.0 && (sole * ratio - 1.0).abs() < 1e-12);
    }

    /// Frames that each know one direction better (the object frame the height of a
    /// put-down object, the box's frame where it goes) both keep what they know.
    #[test]
    fn frames_that_know_different_directions_share() {
        let object = DMatrix::from_diagonal(&DVector::from_vec(vec![4.0, 4.0, 1e-4]));
        let box_frame = DMatrix::from_diagonal(&DVector::from_vec(vec![1e-2, 1e-2, 1.0]));
        assert_eq!(relevance(&[&object, &box_frame]), vec![Standing::Shared; 2]);
    }

    /// Of three frames, the two worse everywhere than the first are redundant to it.
    #[test]
    fn two_redundant_frames_leave_one_sole() {
        let best = DMatrix::<f64>::identity(2, 2);
        let (worse, worst) = (&best * 10.0, &best * 50.0);
        let standings = relevance(&[&worst, &best, &worse]);
        let floored = |a: f64, b: f64| (a + 1e-3 * (a + b) / 2.0) / (b + 1e-3 * (a + b) / 2.0);
        let near = |x: f64, y: f64| (x - y).abs() < 1e-12 * y.max(1.0);
        let Standing::Redundant { ratio } = standings[0] else {
            panic!("{standings:?}")
        };
        assert!(near(ratio, floored(100.0, 2.0)), "{ratio}");
        let Standing::Sole { ratio } = standings[1] else {
            panic!("{standings:?}")
        };
        assert!(near(ratio, floored(2.0, 20.0)), "{ratio}");
        let Standing::Redundant { ratio } = standings[2] else {
            panic!("{standings:?}")
        };
        assert!(near(ratio, floored(20.0, 2.0)), "{ratio}");
    }

    /// The standings do not depend on how the world's axes are turned or on the unit of
    /// length: the errors turned and scaled together stand as before.
    #[test]
    fn standings_do_not_depend_on_the_axes_or_the_unit() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let rotation = Rotation3::from_scaled_axis(Vector3::new(0.3, -1.1, 0.7));
        let r = DMatrix::from_fn(3, 3, |a, b| rotation[(a, b)]);
        let mut redundant = 0;
        for _ in 0..50 {
            let errors: Vec<DMatrix<f64>> = (0..3)
                .map(|_| {
                    let m = DMatrix::from_fn(3, 3, |_, _| rng.random_range(-1.0..1.0));
                    &m * m.transpose() * rng.random_range(0.01..10.0)
                })
                .collect();
            let turned: Vec<DMatrix<f64>> = errors
                .iter()
                .map(|g| &r * g * r.transpose() * 1e6)
                .collect();
            let before = relevance(&errors.iter().collect::<Vec<_>>());
            let after = relevance(&turned.iter().collect::<Vec<_>>());
            for (a, b) in before.iter().zip(&after) {
                match (a, b) {
                    (Standing::Shared, Standing::Shared) => {}
                    (Standing::Sole { ratio: x }, Standing::Sole { ratio: y })
                    | (Standing::Redundant { ratio: x }, Standing::Redundant { ratio: y }) => {
                        assert!((x - y).abs() < 1e-9 * x.abs().max(1.0), "{x} vs {y}")
                    }
                    _ => panic!("{before:?} vs {after:?}"),
                }
                redundant += usize::from(matches!(a, Standing::Redundant { .. }));
            }
        }
        // The draws exercise both outcomes.
        assert!(
            (10..140).contains(&redundant),
            "{redundant} of 150 redundant"
        );
    }
}
