//! Task frames (Sec. III, Eq. 20): a pose turned into `A` and `b` for a state layout, and
//! data seen from a frame, `A^-1 (xi - b)`.
//!
//! `A` is block diagonal: the rotation matrix R on every `R3` block and on its derivative,
//! the quaternion left-multiplication matrix E on every quaternion block and on its
//! derivative, the identity on any other block. `b` holds the frame's origin on every `R3`
//! value block and zero elsewhere: offsets apply to positions, never to rates or
//! orientations. For a unit quaternion both R and E are orthogonal, so `A^-1 = A^T`, which
//! is what `to_local` applies, block by block.

use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::FrameError;
use crate::layout::{Layout, Space};
use crate::quat::{self, Quat};

/// A position in metres and an orientation as a unit quaternion (w, x, y, z). The fields
/// are private so that every pose is finite with a unit quaternion: [`Pose::new`] and
/// deserialisation check it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "PoseFields", into = "PoseFields")]
pub struct Pose {
    position: [f64; 3],
    quat: Quat,
}

/// A pose as it is written, before it is checked.
#[derive(Clone, Copy, Serialize, Deserialize)]
struct PoseFields {
    position: [f64; 3],
    quat: Quat,
}

impl TryFrom<PoseFields> for Pose {
    type Error = FrameError;

    fn try_from(fields: PoseFields) -> Result<Pose, FrameError> {
        Pose::new(fields.position, fields.quat)
    }
}

impl From<Pose> for PoseFields {
    fn from(pose: Pose) -> PoseFields {
        PoseFields {
            position: pose.position,
            quat: pose.quat,
        }
    }
}

impl Pose {
    pub const IDENTITY: Pose = Pose {
        position: [0.0; 3],
        quat: quat::IDENTITY,
    };

    /// A pose whose quaternion is normalised; one that is far from unit is an error.
    pub fn new(position: [f64; 3], quat: Quat) -> Result<Pose, FrameError> {
        if position.iter().chain(&quat).any(|value| !value.is_finite()) {
            return Err(FrameError::NonFinite);
        }
        let norm = quat::norm(quat);
        if (norm - 1.0).abs() > quat::UNIT_TOLERANCE {
            return Err(FrameError::NotUnit(
                quat[0], quat[1], quat[2], quat[3], norm,
            ));
        }
        Ok(Pose {
            position,
            quat: quat::normalize(quat),
        })
    }

    pub fn position(&self) -> [f64; 3] {
        self.position
    }

    pub fn quat(&self) -> Quat {
        self.quat
    }

    /// Interpolates positions linearly and orientations along the shorter arc.
    pub fn interpolate(&self, other: &Pose, t: f64) -> Pose {
        let position =
            [0, 1, 2].map(|i| self.position[i] + t * (other.position[i] - self.position[i]));
        Pose {
            position,
            quat: quat::slerp(self.quat, other.quat, t),
        }
    }
}

/// A frame ready to transform datapoints of any layout.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub pose: Pose,
    rotation: Matrix3<f64>,
    quat_matrix: Matrix4<f64>,
}

impl Frame {
    pub fn new(pose: Pose) -> Frame {
        Frame {
            rotation: quat::rotation_matrix(pose.quat),
            quat_matrix: quat::left_matrix(pose.quat),
            pose,
        }
    }

    pub fn identity() -> Frame {
        Frame::new(Pose::IDENTITY)
    }

    /// `A` of Eq. 20 for `layout`.
    pub fn a_matrix(&self, layout: &Layout) -> DMatrix<f64> {
        let dim = layout.dim();
        let mut a = DMatrix::identity(dim, dim);
        for segment in layout.segments() {
            let o = segment.offset;
            match segment.space {
                Space::Euclidean(3) => a.view_mut((o, o), (3, 3)).copy_from(&self.rotation),
                Space::Quaternion => a.view_mut((o, o), (4, 4)).copy_from(&self.quat_matrix),
                Space::Euclidean(_) => {}
            }
        }
        a
    }

    /// `b` of Eq. 20 for `layout`.
    pub fn b_vector(&self, layout: &Layout) -> DVector<f64> {
        let mut b = DVector::zeros(layout.dim());
        for segment in layout.segments() {
            if segment.space == Space::Euclidean(3) && segment.order == 0 {
                b.rows_mut(segment.offset, 3)
                    .copy_from_slice(&self.pose.position);
            }
        }
        b
    }

    /// The datapoint `global` seen from this frame: `A^T (global - b)`.
    pub fn to_local(&self, layout: &Layout, global: &[f64], local: &mut [f64]) {
        local.copy_from_slice(global);
        for segment in layout.segments() {
            let o = segment.offset;
            match segment.space {
                Space::Euclidean(3) => {
                    let mut v = Vector3::new(global[o], global[o + 1], global[o + 2]);
                    if segment.order == 0 {
                        v -= Vector3::from(self.pose.position);
                    }
                    let seen = self.rotation.transpose() * v;
                    local[o..o + 3].copy_from_slice(seen.as_slice());
                }
                Space::Quaternion => {
                    let q = nalgebra::Vector4::new(
                        global[o],
                        global[o + 1],
                        global[o + 2],
                        global[o + 3],
                    );
                    let seen = self.quat_matrix.transpose() * q;
                    local[o..o + 4].copy_from_slice(seen.as_slice());
                }
                Space::Euclidean(_) => {}
            }
        }
    }

    /// The inverse of `to_local`: `A local + b`.
    pub fn to_global(&self, layout: &Layout, local: &[f64], global: &mut [f64]) {
        global.copy_from_slice(local);
        for segment in layout.segments() {
            let o = segment.offset;
            match segment.space {
                Space::Euclidean(3) => {
                    let mut v = self.rotation * Vector3::new(local[o], local[o + 1], local[o + 2]);
                    if segment.order == 0 {
                        v += Vector3::from(self.pose.position);
                    }
                    global[o..o + 3].copy_from_slice(v.as_slice());
                }
                Space::Quaternion => {
                    let q =
                        nalgebra::Vector4::new(local[o], local[o + 1], local[o + 2], local[o + 3]);
                    let moved = self.quat_matrix * q;
                    global[o..o + 4].copy_from_slice(moved.as_slice());
                }
                Space::Euclidean(_) => {}
            }
        }
    }
}

/// A frame's poses over one demonstration: one pose, or one per row (footnote 2).
// The constant case is the common one; boxing it would cost an allocation per
// demonstration to save a few hundred bytes.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum FramePoses {
    Constant(Frame),
    Varying(Vec<Frame>),
}

impl FramePoses {
    pub fn at(&self, row: usize) -> &Frame {
        match self {
            FramePoses::Constant(frame) => frame,
            FramePoses::Varying(frames) => &frames[row.min(frames.len().saturating_sub(1))],
        }
    }
}

/// A trajectory (D x T, one column per time step) seen from a frame.
pub fn observe(layout: &Layout, trajectory: &DMatrix<f64>, frame: &FramePoses) -> DMatrix<f64> {
    let mut local = DMatrix::zeros(trajectory.nrows(), trajectory.ncols());
    for (t, (column, mut out)) in trajectory
        .column_iter()
        .zip(local.column_iter_mut())
        .enumerate()
    {
        frame
            .at(t)
            .to_local(layout, column.as_slice(), out.as_mut_slice());
    }
    local
}

/// Brings the quaternions of a set of trajectories into one hemisphere, so that `q` and
/// `-q`, which are the same orientation, do not look like opposite data to a Gaussian.
///
/// Each trajectory is first made continuous (a sample is negated, with its rate, when it
/// points away from the previous one); then each whole trajectory is negated if its mean
/// quaternion points away from the first trajectory's. Continuity matters more than a
/// fixed reference: a turn of more than 180 degrees stays one smooth curve.
pub fn align_hemispheres(layout: &Layout, trajectories: &mut [DMatrix<f64>]) {
    for segment in layout.quaternions() {
        let rate = layout.rate_offset(segment);
        let read = |m: &DMatrix<f64>, t: usize| -> Quat {
            [0, 1, 2, 3].map(|i| m[(segment.offset + i, t)])
        };
        let negate = |m: &mut DMatrix<f64>, t: usize| {
            for i in 0..4 {
                m[(segment.offset + i, t)] = -m[(segment.offset + i, t)];
                if let Some(rate) = rate {
                    m[(rate + i, t)] = -m[(rate + i, t)];
                }
            }
        };
        let mut reference: Option<Quat> = None;
        for trajectory in trajectories.iter_mut() {
            for t in 1..trajectory.ncols() {
                if quat::dot(read(trajectory, t), read(trajectory, t - 1)) < 0.0 {
                    negate(trajectory, t);
                }
            }
            let mut mean = [0.0; 4];
            for t in 0..trajectory.ncols() {
                let q = read(trajectory, t);
                for i in 0..4 {
                    mean[i] += q[i];
                }
            }
            match reference {
                None => reference = Some(mean),
                Some(reference) if quat::dot(mean, reference) < 0.0 => {
                    for t in 0..trajectory.ncols() {
                        negate(trajectory, t);
                    }
                }
                Some(_) => {}
            }
        }
    }
}

/// Negates the quaternion blocks of a Gaussian over a layout's datapoints, and their rates,
/// where its mean points away from `reference` (a datapoint of the same layout): `q` and
/// `-q` are one orientation, and Gaussians compared or multiplied must agree on the sign.
/// The covariance's rows and columns of a negated block change sign with it.
pub fn align_gaussian(
    layout: &Layout,
    mean: &mut nalgebra::DVector<f64>,
    covariance: &mut DMatrix<f64>,
    reference: &[f64],
) {
    for segment in layout.quaternions() {
        let o = segment.offset;
        let dot: f64 = (0..4).map(|i| mean[o + i] * reference[o + i]).sum();
        if dot >= 0.0 {
            continue;
        }
        let mut flipped: Vec<usize> = (o..o + 4).collect();
        if let Some(rate) = layout.rate_offset(segment)
            && rate + 4 <= mean.len()
        {
            flipped.extend(rate..rate + 4);
        }
        for &i in &flipped {
            mean[i] = -mean[i];
            let mut row = covariance.row_mut(i);
            row.neg_mut();
            let mut column = covariance.column_mut(i);
            column.neg_mut();
        }
    }
}

/// Negates the quaternion blocks of a datapoint (and their rates) where they point away from
/// those of `reference`.
pub fn align_point(layout: &Layout, point: &mut [f64], reference: &[f64]) {
    for segment in layout.quaternions() {
        let o = segment.offset;
        let dot: f64 = (0..4).map(|i| point[o + i] * reference[o + i]).sum();
        if dot < 0.0 {
            for i in 0..4 {
                point[o + i] = -point[o + i];
            }
            if let Some(rate) = layout.rate_offset(segment)
                && rate + 4 <= point.len()
            {
                for i in 0..4 {
                    point[rate + i] = -point[rate + i];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::Block;
    use proptest::prelude::*;

    fn valve() -> Layout {
        Layout::new(
            vec![
                Block {
                    name: "position".into(),
                    space: Space::Euclidean(3),
                },
                Block {
                    name: "orientation".into(),
                    space: Space::Quaternion,
                },
            ],
            1,
        )
        .unwrap()
    }

    fn pose() -> impl Strategy<Value = Pose> {
        (
            proptest::array::uniform3(-2.0..2.0f64),
            proptest::array::uniform4(-1.0..1.0f64)
                .prop_filter("not near zero", |q| quat::norm(*q) > 0.1),
        )
            .prop_map(|(position, q)| Pose::new(position, quat::normalize(q)).unwrap())
    }

    fn point() -> impl Strategy<Value = Vec<f64>> {
        proptest::collection::vec(-2.0..2.0f64, 14)
    }

    proptest! {
        #[test]
        fn a_is_orthogonal_and_to_local_is_its_inverse(pose in pose(), x in point()) {
            let layout = valve();
            let frame = Frame::new(pose);
            let a = frame.a_matrix(&layout);
            prop_assert!((a.transpose() * &a - DMatrix::identity(14, 14)).norm() < 1e-12);
            let b = frame.b_vector(&layout);
            let mut local = vec![0.0; 14];
            frame.to_local(&layout, &x, &mut local);
            // The block-wise transform equals the dense A^-1 (x - b) of Eq. 20.
            let dense = a.clone().lu().solve(&(DVector::from_vec(x.clone()) - &b)).unwrap();
            for i in 0..14 {
                prop_assert!((local[i] - dense[i]).abs() < 1e-12);
            }
            let mut back = vec![0.0; 14];
            frame.to_global(&layout, &local, &mut back);
            for i in 0..14 {
                prop_assert!((back[i] - x[i]).abs() < 1e-12);
            }
        }

        #[test]
        fn a_quaternion_seen_from_a_frame_is_the_product_with_its_conjugate(pose in pose(), q in proptest::array::uniform4(-1.0..1.0f64)) {
            let layout = valve();
            let frame = Frame::new(pose);
            let mut x = vec![0.0; 14];
            x[3..7].copy_from_slice(&q);
            let mut local = vec![0.0; 14];
            frame.to_local(&layout, &x, &mut local);
            let expected = quat::multiply(quat::conjugate(pose.quat), q);
            for i in 0..4 {
                prop_assert!((local[3 + i] - expected[i]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn offsets_apply_to_positions_only() {
        let layout = valve();
        let frame = Frame::new(Pose::new([1.0, 2.0, 3.0], quat::IDENTITY).unwrap());
        let b = frame.b_vector(&layout);
        assert_eq!(
            b.as_slice(),
            [
                1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
            ]
        );
        let mut local = vec![0.0; 14];
        let x: Vec<f64> = (0..14).map(|i| i as f64).collect();
        frame.to_local(&layout, &x, &mut local);
        assert_eq!(&local[..3], &[-1.0, -1.0, -1.0]);
        assert_eq!(&local[7..10], &x[7..10], "rates are not offset");
    }

    #[test]
    fn hemispheres_are_made_continuous_and_common() {
        let layout = valve();
        let mut first = DMatrix::zeros(14, 3);
        let mut second = DMatrix::zeros(14, 3);
        for t in 0..3 {
            first[(3, t)] = 1.0;
            second[(3, t)] = -1.0;
            second[(10, t)] = 0.5;
        }
        // A sign flip in the middle of the first trajectory.
        first[(3, 1)] = -1.0;
        let mut all = [first, second];
        align_hemispheres(&layout, &mut all);
        for t in 0..3 {
            assert_eq!(all[0][(3, t)], 1.0);
            assert_eq!(all[1][(3, t)], 1.0);
            assert_eq!(all[1][(10, t)], -0.5, "the rate flips with its quaternion");
        }
    }

    #[test]
    fn a_varying_frame_is_applied_row_by_row() {
        let layout = valve();
        let poses: Vec<Frame> = (0..3)
            .map(|t| Frame::new(Pose::new([t as f64, 0.0, 0.0], quat::IDENTITY).unwrap()))
            .collect();
        let mut trajectory = DMatrix::zeros(14, 3);
        for t in 0..3 {
            trajectory[(0, t)] = 10.0;
            trajectory[(3, t)] = 1.0;
        }
        let local = observe(&layout, &trajectory, &FramePoses::Varying(poses));
        assert_eq!(
            [local[(0, 0)], local[(0, 1)], local[(0, 2)]],
            [10.0, 9.0, 8.0]
        );
    }

    #[test]
    fn a_negated_gaussian_is_the_same_distribution_of_orientations() {
        let layout = valve();
        let mean = nalgebra::DVector::from_fn(14, |i, _| i as f64 * 0.1 - 0.3);
        let covariance = DMatrix::from_fn(
            14,
            14,
            |r, c| if r == c { 1.0 } else { 0.01 * (r + c) as f64 },
        );
        let (mut m, mut s) = (mean.clone(), covariance.clone());
        let reference: Vec<f64> = (0..14).map(|i| -mean[i]).collect();
        align_gaussian(&layout, &mut m, &mut s, &reference);
        // The quaternion and its rate flipped; the positions did not.
        assert_eq!(m[3], -mean[3]);
        assert_eq!(m[10], -mean[10]);
        assert_eq!(m[0], mean[0]);
        // The density of a point equals that of the point with its quaternion negated.
        let x = nalgebra::DVector::from_fn(14, |i, _| 0.05 * i as f64);
        let mut negated = x.clone();
        for i in (3..7).chain(10..14) {
            negated[i] = -negated[i];
        }
        let a = crate::gaussian::Gaussian::new(mean, covariance)
            .log_density(&x)
            .unwrap();
        let b = crate::gaussian::Gaussian::new(m, s)
            .log_density(&negated)
            .unwrap();
        assert!((a - b).abs() < 1e-12);
    }

    #[test]
    fn poses_far_from_unit_are_refused() {
        assert!(matches!(
            Pose::new([0.0; 3], [1.0, 1.0, 0.0, 0.0]),
            Err(FrameError::NotUnit(..))
        ));
        assert!(Pose::new([f64::NAN, 0.0, 0.0], quat::IDENTITY).is_err());
    }
}
