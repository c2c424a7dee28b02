//! Tool paths made of minimum-jerk segments, and their resampling.
//!
//! A demonstrator's hand moves between via points with a bell-shaped speed profile; the
//! minimum-jerk profile `s(τ) = 10 τ³ - 15 τ⁴ + 6 τ⁵` is the classic model of it (zero
//! velocity and acceleration at both ends of a segment). A segment maps its progress
//! `s ∈ [0, 1]` to a pose, so that a straight line and an arc about the valve's axis are
//! timed alike.

use nalgebra::Vector3;

use taskc_runtime::quat;

use crate::arm::{Joints, Pose};

/// One move of a scripted demonstration.
pub enum Move {
    /// To this configuration on a straight line in joint space, in this many seconds.
    Joints(Joints, f64),
    /// Along a tool path, tracked by the arm's differential inverse kinematics.
    Path(Segment),
    /// Through these configurations in turn on straight lines in joint space, in this many
    /// seconds, without stopping at the ones between: one minimum-jerk progress over the
    /// whole joint-space length, as a person's hand flows through a via point.
    Via(Vec<Joints>, f64),
}

/// A move with the teacher's phase it belongs to (an index into the scene's phase names).
pub struct Step {
    pub phase: usize,
    pub motion: Move,
}

impl Step {
    pub fn new(phase: usize, motion: Move) -> Step {
        Step { phase, motion }
    }
}

/// The minimum-jerk progress at normalised time `tau` (clamped to [0, 1]).
pub fn min_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// One stretch of a path: the pose at each progress `s ∈ [0, 1]`, covered in `duration`
/// seconds with minimum-jerk timing.
pub struct Segment {
    pub duration: f64,
    pub at: Box<dyn Fn(f64) -> Pose>,
}

impl Segment {
    /// A straight line in position with slerp in orientation.
    pub fn line(from: Pose, to: Pose, duration: f64) -> Segment {
        Segment {
            duration,
            at: Box::new(move |s| interpolate(&from, &to, s)),
        }
    }

    /// Through `poses` in turn, straight in position with slerp in orientation between
    /// neighbours, the progress spread by distance so that the tool does not stop at the
    /// poses between (a single pose stays there).
    pub fn polyline(poses: Vec<Pose>, duration: f64) -> Segment {
        let lengths = cumulative(&poses, |a, b| (a.position - b.position).norm());
        Segment {
            duration,
            at: Box::new(move |s| {
                let (i, fraction) = locate(&lengths, s);
                interpolate(&poses[i], &poses[(i + 1).min(poses.len() - 1)], fraction)
            }),
        }
    }

    /// Staying at `pose` for `duration` seconds.
    pub fn hold(pose: Pose, duration: f64) -> Segment {
        Segment {
            duration,
            at: Box::new(move |_| pose),
        }
    }
}

/// The distance from the first point along the polyline to each point (the first 0),
/// `distance` measuring each piece.
pub fn cumulative<T>(points: &[T], distance: impl Fn(&T, &T) -> f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(points.len());
    let mut total = 0.0;
    for (k, point) in points.iter().enumerate() {
        if k > 0 {
            total += distance(&points[k - 1], point);
        }
        out.push(total);
    }
    out
}

/// Where progress `s` in [0, 1] of a polyline with these [`cumulative`] lengths falls: the
/// piece's first point and the fraction of the piece covered. A polyline of no length stays
/// at its first point.
pub fn locate(lengths: &[f64], s: f64) -> (usize, f64) {
    let total = lengths.last().copied().unwrap_or(0.0);
    if lengths.len() < 2 || total <= 0.0 {
        return (0, 0.0);
    }
    let at = s.clamp(0.0, 1.0) * total;
    let i = lengths[1..]
        .iter()
        .position(|&end| at <= end)
        .unwrap_or(lengths.len() - 2);
    let piece = lengths[i + 1] - lengths[i];
    let fraction = if piece > 0.0 {
        (at - lengths[i]) / piece
    } else {
        1.0
    };
    (i, fraction.clamp(0.0, 1.0))
}

/// `a` to `b` at fraction `s`: positions linearly, orientations along the shorter arc.
pub fn interpolate(a: &Pose, b: &Pose, s: f64) -> Pose {
    Pose {
        position: a.position.lerp(&b.position, s),
        orientation: quat::slerp(a.orientation, b.orientation, s),
    }
}

/// The poses of a path every `dt` seconds from its start to its end (both included).
pub fn sample(segments: &[Segment], dt: f64) -> Vec<Pose> {
    let total: f64 = segments.iter().map(|s| s.duration).sum();
    let steps = (total / dt).round().max(1.0) as usize;
    (0..=steps)
        .map(|k| pose_at(segments, total * k as f64 / steps as f64))
        .collect()
}

/// The pose at time `t` along the segments.
fn pose_at(segments: &[Segment], t: f64) -> Pose {
    let mut start = 0.0;
    for (i, segment) in segments.iter().enumerate() {
        if t <= start + segment.duration || i + 1 == segments.len() {
            let tau = if segment.duration > 0.0 {
                (t - start) / segment.duration
            } else {
                1.0
            };
            return (segment.at)(min_jerk(tau));
        }
        start += segment.duration;
    }
    Pose {
        position: Vector3::zeros(),
        orientation: quat::IDENTITY,
    }
}

/// `steps` poses evenly spread over `poses` (interpolated between neighbours), so that a
/// demonstration of any duration becomes the task's number of rows.
pub fn resample(poses: &[Pose], steps: usize) -> Vec<Pose> {
    resample_with(poses, steps, interpolate)
}

/// `steps` configurations evenly spread over `joints`, interpolated linearly like
/// [`resample`].
pub fn resample_joints(joints: &[Joints], steps: usize) -> Vec<Joints> {
    resample_with(joints, steps, |a, b, s| a.lerp(b, s))
}

/// `steps` labels evenly spread over `labels` like [`resample`]'s poses, each the label of
/// the nearer of its two neighbours.
pub fn resample_labels(labels: &[usize], steps: usize) -> Vec<usize> {
    resample_with(labels, steps, |a, b, s| if s < 0.5 { *a } else { *b })
}

/// `steps` samples evenly spread over `samples`, each between its two neighbours by
/// `between(a, b, fraction)`.
fn resample_with<T: Copy>(
    samples: &[T],
    steps: usize,
    between: impl Fn(&T, &T, f64) -> T,
) -> Vec<T> {
    if samples.len() < 2 || steps < 2 {
        return samples.iter().copied().take(steps).collect();
    }
    let last = (samples.len() - 1) as f64;
    (0..steps)
        .map(|k| {
            let at = last * k as f64 / (steps - 1) as f64;
            let i = (at.floor() as usize).min(samples.len() - 2);
            between(&samples[i], &samples[i + 1], at - i as f64)
        })
        .collect()
}

/// The quaternions made sign-continuous along the path (each on the hemisphere of the one
/// before), so that finite differences of the coefficients are rates, not jumps.
pub fn continuous(poses: &mut [Pose]) {
    for k in 1..poses.len() {
        if quat::dot(poses[k - 1].orientation, poses[k].orientation) < 0.0 {
            poses[k].orientation = poses[k].orientation.map(|c| -c);
        }
    }
}
