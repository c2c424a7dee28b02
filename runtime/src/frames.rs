//! Task frames (Sec. III, Eq. 20): the affine map `(A, b)` a frame applies to a state
//! layout, and data seen from a frame, `A^-1 (xi - b)`.
//!
//! A frame has a kind, which says what it can act on, and acts on a set of blocks (by
//! default every block its kind can act on); every other block passes through with
//! `A = I`, `b = 0`:
//! - `pose` (a position and a unit quaternion): the rotation matrix R on `R3` blocks and the
//!   quaternion left-multiplication matrix E on quaternion blocks;
//! - `pose2` (a planar position and an angle): the 2-D rotation on `R2` blocks;
//! - `affine` (any invertible A and b): over the concatenation of the `Rn` blocks it acts
//!   on, scale and reflection included.
//!
//! `b` applies to values, never to rates: a derivative row gets A without b (Eq. 20). For
//! the pose kinds R and E are orthogonal, so `A^-1 = A^T`, which is what `to_local` applies
//! block by block; an affine frame keeps its inverse.

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, Matrix4, Vector2, Vector3, Vector4};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::layout::{Layout, Segment, Space};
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

#[derive(Clone, Debug, PartialEq, Error)]
pub enum FrameError {
    #[error("the frame quaternion [{0}, {1}, {2}, {3}] has norm {4:.6}, not 1: normalise it")]
    NotUnit(f64, f64, f64, f64, f64),
    #[error("the frame pose contains a value that is not finite")]
    NonFinite,
    #[error(
        "an affine frame needs a square A with b of its size, not A {rows} x {cols} and b of {offsets}"
    )]
    AffineShape {
        rows: usize,
        cols: usize,
        offsets: usize,
    },
    #[error("A is not invertible: {}", if condition.is_finite() { format!("its condition number is {condition:.3e}, above {:.0e}", crate::caps::MAX_CONDITION) } else { "it is singular".to_string() })]
    Singular { condition: f64 },
    #[error("a {} frame acts on {}, not on block `{block}` ({})", kind.name(), kind.acts_on_what(), String::from(*space))]
    CannotActOn {
        kind: FrameKind,
        block: String,
        space: Space,
    },
    #[error("the frame acts on no block: a {} frame acts on {}, and the state has none", kind.name(), kind.acts_on_what())]
    ActsOnNothing { kind: FrameKind },
    #[error("the frame acts on block {0}, which the layout does not have")]
    NoSuchBlock(usize),
    #[error(
        "the affine frame's A is {dim} x {dim}, but the blocks it acts on have {expected} values"
    )]
    AffineSize { dim: usize, expected: usize },
}

/// What a frame can be: which blocks it can act on, and which columns give it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameKind {
    /// A position and a unit quaternion: acts on `R3` and quaternion blocks.
    #[default]
    Pose,
    /// A planar position and an angle in radians: acts on `R2` blocks.
    Pose2,
    /// Any invertible `A` and `b` over the concatenation of the `Rn` blocks it acts on.
    Affine,
}

impl FrameKind {
    pub const ALL: [FrameKind; 3] = [FrameKind::Pose, FrameKind::Pose2, FrameKind::Affine];

    pub fn name(self) -> &'static str {
        match self {
            FrameKind::Pose => "pose",
            FrameKind::Pose2 => "pose2",
            FrameKind::Affine => "affine",
        }
    }

    /// Whether a frame of this kind can act on a block of `space`.
    pub fn can_act_on(self, space: Space) -> bool {
        match self {
            FrameKind::Pose => matches!(space, Space::Euclidean(3) | Space::Quaternion),
            FrameKind::Pose2 => space == Space::Euclidean(2),
            FrameKind::Affine => matches!(space, Space::Euclidean(_)),
        }
    }

    /// The spaces this kind acts on, as a user reads them.
    pub fn acts_on_what(self) -> &'static str {
        match self {
            FrameKind::Pose => "R3 and quat blocks",
            FrameKind::Pose2 => "R2 blocks",
            FrameKind::Affine => "Rn blocks",
        }
    }

    /// The kind that acts on a block of `space`, for a suggestion.
    pub fn for_space(space: Space) -> FrameKind {
        match space {
            Space::Euclidean(3) | Space::Quaternion => FrameKind::Pose,
            Space::Euclidean(2) => FrameKind::Pose2,
            Space::Euclidean(_) => FrameKind::Affine,
        }
    }

    /// The columns that give a frame of this kind with column prefix `prefix`, over `dim`
    /// coordinates (used by `affine` only): `pose` has 7, `pose2` 3, `affine` `d + d^2`.
    pub fn columns(self, prefix: &str, dim: usize) -> Vec<String> {
        match self {
            FrameKind::Pose => ["p.x", "p.y", "p.z", "q.w", "q.x", "q.y", "q.z"]
                .iter()
                .map(|suffix| format!("{prefix}.{suffix}"))
                .collect(),
            FrameKind::Pose2 => ["p.x", "p.y", "theta"]
                .iter()
                .map(|suffix| format!("{prefix}.{suffix}"))
                .collect(),
            FrameKind::Affine => {
                let offsets = (1..=dim).map(|i| format!("{prefix}.b.{i}"));
                let matrix =
                    (1..=dim).flat_map(|r| (1..=dim).map(move |c| format!("{prefix}.A.{r}.{c}")));
                offsets.chain(matrix).collect()
            }
        }
    }
}

/// The value of a frame at one moment, before it is given a layout.
#[derive(Clone, Debug, PartialEq)]
pub enum Transform {
    Pose(Pose),
    /// A planar position and a counter-clockwise angle in radians.
    Pose2 {
        position: [f64; 2],
        theta: f64,
    },
    /// `A` (d x d, invertible) and `b` (d) over the concatenated values of the blocks acted on.
    Affine {
        a: DMatrix<f64>,
        b: DVector<f64>,
        inverse: DMatrix<f64>,
    },
}

impl Transform {
    pub fn kind(&self) -> FrameKind {
        match self {
            Transform::Pose(_) => FrameKind::Pose,
            Transform::Pose2 { .. } => FrameKind::Pose2,
            Transform::Affine { .. } => FrameKind::Affine,
        }
    }

    /// A planar pose; its values must be finite.
    pub fn pose2(position: [f64; 2], theta: f64) -> Result<Transform, FrameError> {
        if position.iter().any(|v| !v.is_finite()) || !theta.is_finite() {
            return Err(FrameError::NonFinite);
        }
        Ok(Transform::Pose2 { position, theta })
    }

    /// An affine map `x -> A x + b`: `A` square with `b`'s length, finite, and invertible
    /// with a condition number of at most [`crate::caps::MAX_CONDITION`].
    pub fn affine(a: DMatrix<f64>, b: DVector<f64>) -> Result<Transform, FrameError> {
        if !a.is_square() || a.nrows() != b.len() || b.is_empty() {
            return Err(FrameError::AffineShape {
                rows: a.nrows(),
                cols: a.ncols(),
                offsets: b.len(),
            });
        }
        if a.iter().chain(b.iter()).any(|v| !v.is_finite()) {
            return Err(FrameError::NonFinite);
        }
        let condition = condition_number(&a);
        if condition.is_nan() || condition > crate::caps::MAX_CONDITION {
            return Err(FrameError::Singular { condition });
        }
        let inverse = a.clone().try_inverse().ok_or(FrameError::Singular {
            condition: f64::INFINITY,
        })?;
        Ok(Transform::Affine { a, b, inverse })
    }
}

/// The 2-norm condition number `s_max / s_min` of a square matrix (infinite when singular).
pub fn condition_number(a: &DMatrix<f64>) -> f64 {
    let singular = a.clone().singular_values();
    let max = singular.max();
    let min = singular.min();
    if min > 0.0 { max / min } else { f64::INFINITY }
}

/// A frame ready to transform datapoints of a layout: its transform and the blocks it acts
/// on (`None`: every block its kind can act on).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    transform: Transform,
    /// Shared: a frame is copied once per step of a moving frame's poses, and the copies
    /// should not each allocate.
    acts_on: Option<Arc<[usize]>>,
    rotation: Matrix3<f64>,
    quat_matrix: Matrix4<f64>,
    rotation2: Matrix2<f64>,
}

impl Frame {
    /// A pose frame acting on every `R3` and quaternion block.
    pub fn new(pose: Pose) -> Frame {
        Frame::with(Transform::Pose(pose), None)
    }

    /// A frame of any transform, acting on the blocks `acts_on` (indices into the layout's
    /// blocks) or, with `None`, on every block its kind can act on. [`Frame::check`] says
    /// whether it fits a layout.
    pub fn with(transform: Transform, acts_on: Option<Vec<usize>>) -> Frame {
        let (rotation, quat_matrix) = match &transform {
            Transform::Pose(pose) => (
                quat::rotation_matrix(pose.quat),
                quat::left_matrix(pose.quat),
            ),
            _ => (Matrix3::identity(), Matrix4::identity()),
        };
        let rotation2 = match &transform {
            Transform::Pose2 { theta, .. } => {
                Matrix2::new(theta.cos(), -theta.sin(), theta.sin(), theta.cos())
            }
            _ => Matrix2::identity(),
        };
        Frame {
            transform,
            acts_on: acts_on.map(Arc::from),
            rotation,
            quat_matrix,
            rotation2,
        }
    }

    pub fn identity() -> Frame {
        Frame::new(Pose::IDENTITY)
    }

    pub fn transform(&self) -> &Transform {
        &self.transform
    }

    pub fn kind(&self) -> FrameKind {
        self.transform.kind()
    }

    /// The pose of a pose frame.
    pub fn pose(&self) -> Option<Pose> {
        match &self.transform {
            Transform::Pose(pose) => Some(*pose),
            _ => None,
        }
    }

    /// Whether the frame acts on block `block` of `layout`.
    fn acts(&self, layout: &Layout, block: usize) -> bool {
        match &self.acts_on {
            Some(list) => list.contains(&block),
            None => self.kind().can_act_on(layout.blocks()[block].space),
        }
    }

    /// The blocks of `layout` the frame acts on, in layout order.
    pub fn blocks_acted_on(&self, layout: &Layout) -> Vec<usize> {
        (0..layout.blocks().len())
            .filter(|&block| self.acts(layout, block))
            .collect()
    }

    /// The frame fits `layout`: it acts on at least one block, on no block its kind cannot
    /// act on, and an affine frame's `A` has the size of the values it acts on.
    pub fn check(&self, layout: &Layout) -> Result<(), FrameError> {
        let blocks = layout.blocks();
        if let Some(list) = &self.acts_on {
            if let Some(&index) = list.iter().find(|&&index| index >= blocks.len()) {
                return Err(FrameError::NoSuchBlock(index));
            }
            if let Some(&index) = list
                .iter()
                .find(|&&index| !self.kind().can_act_on(blocks[index].space))
            {
                return Err(FrameError::CannotActOn {
                    kind: self.kind(),
                    block: blocks[index].name.clone(),
                    space: blocks[index].space,
                });
            }
        }
        let acted = self.blocks_acted_on(layout);
        if acted.is_empty() {
            return Err(FrameError::ActsOnNothing { kind: self.kind() });
        }
        if let Transform::Affine { b, .. } = &self.transform {
            let dim: usize = acted.iter().map(|&i| blocks[i].space.dim()).sum();
            if dim != b.len() {
                return Err(FrameError::AffineSize {
                    dim: b.len(),
                    expected: dim,
                });
            }
        }
        Ok(())
    }

    /// The coordinates of the acted-on blocks' values (`order` 0) or rates (1), in order.
    fn coordinates(&self, layout: &Layout, order: usize) -> Vec<usize> {
        layout
            .segments()
            .into_iter()
            .filter(|segment| segment.order == order && self.acts(layout, segment.block))
            .flat_map(|segment| segment.offset..segment.offset + segment.space.dim())
            .collect()
    }

    /// Whether the frame maps every datapoint of `layout` to itself: `A` is exactly the
    /// identity and `b` exactly zero, so that `A x + b` is `x` to the bit.
    pub fn is_identity(&self, layout: &Layout) -> bool {
        let zero = vec![0.0; layout.dim()];
        let mut offset = vec![f64::NAN; layout.dim()];
        self.to_global(layout, &zero, &mut offset);
        offset.iter().all(|b| *b == 0.0) && self.a_matrix(layout).is_identity(0.0)
    }

    /// `A` of Eq. 20 for `layout`.
    pub fn a_matrix(&self, layout: &Layout) -> DMatrix<f64> {
        let dim = layout.dim();
        let mut a = DMatrix::identity(dim, dim);
        if let Transform::Affine { a: map, .. } = &self.transform {
            for order in 0..=layout.derivatives() {
                let at = self.coordinates(layout, order);
                for (r, &row) in at.iter().enumerate() {
                    for (c, &column) in at.iter().enumerate() {
                        a[(row, column)] = map[(r, c)];
                    }
                }
            }
            return a;
        }
        for segment in self.segments(layout) {
            let o = segment.offset;
            match segment.space {
                Space::Euclidean(3) => a.view_mut((o, o), (3, 3)).copy_from(&self.rotation),
                Space::Euclidean(2) => a.view_mut((o, o), (2, 2)).copy_from(&self.rotation2),
                Space::Quaternion => a.view_mut((o, o), (4, 4)).copy_from(&self.quat_matrix),
                Space::Euclidean(_) => {}
            }
        }
        a
    }

    /// `b` of Eq. 20 for `layout`.
    pub fn b_vector(&self, layout: &Layout) -> DVector<f64> {
        let mut b = DVector::zeros(layout.dim());
        match &self.transform {
            Transform::Affine { b: offset, .. } => {
                for (i, at) in self.coordinates(layout, 0).into_iter().enumerate() {
                    b[at] = offset[i];
                }
            }
            Transform::Pose(pose) => {
                for segment in self.segments(layout) {
                    if segment.space == Space::Euclidean(3) && segment.order == 0 {
                        b.rows_mut(segment.offset, 3)
                            .copy_from_slice(&pose.position);
                    }
                }
            }
            Transform::Pose2 { position, .. } => {
                for segment in self.segments(layout) {
                    if segment.space == Space::Euclidean(2) && segment.order == 0 {
                        b.rows_mut(segment.offset, 2).copy_from_slice(position);
                    }
                }
            }
        }
        b
    }

    /// The segments of the blocks the frame acts on.
    fn segments(&self, layout: &Layout) -> Vec<Segment> {
        layout
            .segments()
            .into_iter()
            .filter(|segment| self.acts(layout, segment.block))
            .collect()
    }

    /// The datapoint `global` seen from this frame: `A^-1 (global - b)`.
    pub fn to_local(&self, layout: &Layout, global: &[f64], local: &mut [f64]) {
        local.copy_from_slice(global);
        match &self.transform {
            Transform::Affine { b, inverse, .. } => {
                self.apply_affine(layout, inverse, b, -1.0, global, local)
            }
            Transform::Pose(pose) => {
                for segment in self.segments(layout) {
                    let o = segment.offset;
                    match segment.space {
                        Space::Euclidean(3) => {
                            let mut v = Vector3::new(global[o], global[o + 1], global[o + 2]);
                            if segment.order == 0 {
                                v -= Vector3::from(pose.position);
                            }
                            let seen = self.rotation.transpose() * v;
                            local[o..o + 3].copy_from_slice(seen.as_slice());
                        }
                        Space::Quaternion => {
                            let q = Vector4::new(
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
            Transform::Pose2 { position, .. } => {
                for segment in self.segments(layout) {
                    let o = segment.offset;
                    if segment.space != Space::Euclidean(2) {
                        continue;
                    }
                    let mut v = Vector2::new(global[o], global[o + 1]);
                    if segment.order == 0 {
                        v -= Vector2::from(*position);
                    }
                    let seen = self.rotation2.transpose() * v;
                    local[o..o + 2].copy_from_slice(seen.as_slice());
                }
            }
        }
    }

    /// The inverse of `to_local`: `A local + b`.
    pub fn to_global(&self, layout: &Layout, local: &[f64], global: &mut [f64]) {
        global.copy_from_slice(local);
        match &self.transform {
            Transform::Affine { a, b, .. } => self.apply_affine(layout, a, b, 1.0, local, global),
            Transform::Pose(pose) => {
                for segment in self.segments(layout) {
                    let o = segment.offset;
                    match segment.space {
                        Space::Euclidean(3) => {
                            let mut v =
                                self.rotation * Vector3::new(local[o], local[o + 1], local[o + 2]);
                            if segment.order == 0 {
                                v += Vector3::from(pose.position);
                            }
                            global[o..o + 3].copy_from_slice(v.as_slice());
                        }
                        Space::Quaternion => {
                            let q =
                                Vector4::new(local[o], local[o + 1], local[o + 2], local[o + 3]);
                            let moved = self.quat_matrix * q;
                            global[o..o + 4].copy_from_slice(moved.as_slice());
                        }
                        Space::Euclidean(_) => {}
                    }
                }
            }
            Transform::Pose2 { position, .. } => {
                for segment in self.segments(layout) {
                    let o = segment.offset;
                    if segment.space != Space::Euclidean(2) {
                        continue;
                    }
                    let mut v = self.rotation2 * Vector2::new(local[o], local[o + 1]);
                    if segment.order == 0 {
                        v += Vector2::from(*position);
                    }
                    global[o..o + 2].copy_from_slice(v.as_slice());
                }
            }
        }
    }

    /// `to = matrix (from + sign_in b)` on the values and `matrix from` on the rates, for the
    /// local view (`sign = -1`, the inverse, `b` subtracted first) or the global one
    /// (`sign = 1`, `A`, `b` added after).
    fn apply_affine(
        &self,
        layout: &Layout,
        matrix: &DMatrix<f64>,
        b: &DVector<f64>,
        sign: f64,
        from: &[f64],
        to: &mut [f64],
    ) {
        for order in 0..=layout.derivatives() {
            let at = self.coordinates(layout, order);
            let mut x = DVector::from_iterator(at.len(), at.iter().map(|&i| from[i]));
            if order == 0 && sign < 0.0 {
                x -= b;
            }
            let mut y = matrix * x;
            if order == 0 && sign > 0.0 {
                y += b;
            }
            for (i, &index) in at.iter().enumerate() {
                to[index] = y[i];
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

    fn planar_and_orientation() -> Layout {
        Layout::new(
            vec![
                Block {
                    name: "p".into(),
                    space: Space::Euclidean(2),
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

    proptest! {
        #[test]
        fn an_affine_frame_is_its_dense_a_and_b_and_passes_the_rest_through(
            m in proptest::array::uniform4(-2.0..2.0f64),
            b in proptest::array::uniform2(-2.0..2.0f64),
            x in proptest::collection::vec(-2.0..2.0f64, 12),
        ) {
            let a = DMatrix::from_row_slice(2, 2, &m);
            prop_assume!(a.determinant().abs() > 0.1);
            let layout = planar_and_orientation();
            let frame = Frame::with(
                Transform::affine(a.clone(), DVector::from_column_slice(&b)).unwrap(),
                None,
            );
            prop_assert_eq!(frame.blocks_acted_on(&layout), vec![0]);
            let dense_a = frame.a_matrix(&layout);
            let dense_b = frame.b_vector(&layout);
            // A on the values and on the rates, b on the values only, I elsewhere.
            prop_assert_eq!(dense_a.view((6, 6), (2, 2)).into_owned(), a);
            prop_assert_eq!(dense_b[6], 0.0);
            prop_assert_eq!(dense_a.view((2, 2), (4, 4)).into_owned(), DMatrix::identity(4, 4));
            let mut local = vec![0.0; 12];
            frame.to_local(&layout, &x, &mut local);
            let solved = dense_a.lu().solve(&(DVector::from_vec(x.clone()) - &dense_b)).unwrap();
            let mut back = vec![0.0; 12];
            frame.to_global(&layout, &local, &mut back);
            for i in 0..12 {
                prop_assert!((local[i] - solved[i]).abs() < 1e-9);
                prop_assert!((back[i] - x[i]).abs() < 1e-9);
            }
        }
    }

    proptest! {
        #[test]
        fn an_affine_frame_with_a_poses_rotation_and_origin_is_that_pose_on_its_positions(
            pose in pose(),
            x in point(),
        ) {
            // The pose frame acting on the position block only, against an affine frame
            // written from the pose's rotation matrix and origin: two code paths, one map.
            let layout = valve();
            let rotation = quat::rotation_matrix(pose.quat);
            let a = DMatrix::from_fn(3, 3, |i, j| rotation[(i, j)]);
            let b = DVector::from_column_slice(&pose.position);
            let affine = Frame::with(Transform::affine(a, b).unwrap(), None);
            let posed = Frame::with(Transform::Pose(pose), Some(vec![0]));
            let (mut from_affine, mut from_pose) = (vec![0.0; 14], vec![0.0; 14]);
            affine.to_local(&layout, &x, &mut from_affine);
            posed.to_local(&layout, &x, &mut from_pose);
            for i in 0..14 {
                prop_assert!((from_affine[i] - from_pose[i]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn frames_that_do_not_fit_a_layout_are_refused() {
        let layout = planar_and_orientation();
        let pose_on_planar = Frame::with(Transform::Pose(Pose::IDENTITY), Some(vec![0]));
        assert!(matches!(
            pose_on_planar.check(&layout),
            Err(FrameError::CannotActOn { .. })
        ));
        let planar = Frame::with(Transform::pose2([0.0; 2], 0.5).unwrap(), None);
        assert_eq!(planar.check(&layout), Ok(()));
        let three = Transform::affine(DMatrix::identity(3, 3), DVector::zeros(3)).unwrap();
        assert!(matches!(
            Frame::with(three, None).check(&layout),
            Err(FrameError::AffineSize {
                dim: 3,
                expected: 2
            })
        ));
        let singular = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        assert!(matches!(
            Transform::affine(singular, DVector::zeros(2)),
            Err(FrameError::Singular { .. })
        ));
        // The condition number is the ratio of the singular values: 1e6 for diag(1, 1e-6).
        let skewed = DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 1e-6]));
        assert!((condition_number(&skewed) - 1e6).abs() < 1e-3);
        let orientation_only = Frame::with(Transform::pose2([0.0; 2], 0.0).unwrap(), Some(vec![]));
        assert!(matches!(
            orientation_only.check(&layout),
            Err(FrameError::ActsOnNothing { .. })
        ));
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
