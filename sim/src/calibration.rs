//! The phases of a valve demonstration, found without labels, so that the recordings and the
//! teacher's demonstrations can be measured alike (EXPERIMENTS.md, "The recordings against
//! the teacher"; `sim/calibration/measure_valve.py` is the same measurement in NumPy, and the
//! tests hold the two to the same numbers).
//!
//! The tool's speed is the norm of its velocity by central differences (one-sided at the
//! ends), averaged over three rows (the ends repeated). A pause is a run of at least
//! [`MIN_PAUSE`] rows slower than [`PAUSE_SPEED`]. The phases: the pause at the first row
//! (REST0) and at the last (REST1); the first other pause within [`NEAR`] of the handle at the
//! start (GRASP) and the last within it of the handle at the goal (HOLD); and the motion
//! between them: GO (reach and approach), TURN, RETREAT (release and return).

use std::ops::Range;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use taskc_runtime::quat;

use taskc_runtime::data::CsvTable;

use crate::arm::Pose;

/// Slower than this (m/s) is a pause: 10 % of a demonstration's peak speed loses the slow
/// turns of three of the eight recordings in the holds around them.
pub const PAUSE_SPEED: f64 = 0.015;
/// Rows a pause lasts at least (0.3 s at the recordings' 0.1 s).
pub const MIN_PAUSE: usize = 3;
/// A pause this close to a handle (m) is the grasp or the hold.
pub const NEAR: f64 = 0.03;

/// The seven phases in order.
pub const PHASES: [&str; 7] = ["REST0", "GO", "GRASP", "TURN", "HOLD", "RETREAT", "REST1"];

/// The tool's speed at every row, rows `dt` seconds apart.
pub fn speed(positions: &[Vector3<f64>], dt: f64) -> Vec<f64> {
    let axis = |k: usize| -> Vec<f64> {
        let series: Vec<f64> = positions.iter().map(|p| p[k]).collect();
        taskc_runtime::data::differentiate(&series, dt)
    };
    let (x, y, z) = (axis(0), axis(1), axis(2));
    let raw: Vec<f64> = (0..positions.len())
        .map(|t| (x[t] * x[t] + y[t] * y[t] + z[t] * z[t]).sqrt())
        .collect();
    let n = raw.len();
    (0..n)
        .map(|t| {
            let before = raw[t.saturating_sub(1)];
            let after = raw[(t + 1).min(n - 1)];
            (before + raw[t] + after) / 3.0
        })
        .collect()
}

/// The pauses of `speed`: the rows of each run of at least [`MIN_PAUSE`] rows below
/// [`PAUSE_SPEED`], in order.
pub fn pauses(speed: &[f64]) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut t = 0;
    while t < speed.len() {
        if speed[t] < PAUSE_SPEED {
            let start = t;
            while t < speed.len() && speed[t] < PAUSE_SPEED {
                t += 1;
            }
            if t - start >= MIN_PAUSE {
                out.push(start..t);
            }
        } else {
            t += 1;
        }
    }
    out
}

/// The rows of each of the seven [`PHASES`] of a demonstration (a rest it does not make is
/// empty), or `None` when no grasp and hold apart from each other can be told.
pub fn phases(
    positions: &[Vector3<f64>],
    start_handle: &Vector3<f64>,
    goal_handle: &Vector3<f64>,
    dt: f64,
) -> Option<[Range<usize>; 7]> {
    let n = positions.len();
    let found = pauses(&speed(positions, dt));
    let closest = |rows: &Range<usize>, handle: &Vector3<f64>| {
        positions[rows.clone()]
            .iter()
            .map(|p| (p - handle).norm())
            .fold(f64::INFINITY, f64::min)
    };
    let rest0 = found.iter().find(|r| r.start == 0).cloned().unwrap_or(0..0);
    let rest1 = found.iter().find(|r| r.end == n).cloned().unwrap_or(n..n);
    let middle: Vec<&Range<usize>> = found
        .iter()
        .filter(|&r| *r != rest0 && *r != rest1)
        .collect();
    let grasp = (*middle.iter().find(|r| closest(r, start_handle) < NEAR)?).clone();
    let hold = (*middle
        .iter()
        .rev()
        .find(|r| closest(r, goal_handle) < NEAR)?)
    .clone();
    if hold.start < grasp.end {
        return None;
    }
    Some([
        rest0.clone(),
        rest0.end..grasp.start,
        grasp.clone(),
        grasp.end..hold.start,
        hold.clone(),
        hold.end..rest1.start,
        rest1,
    ])
}

/// A valve demonstration as the measurement sees it: the tool's poses and the two handles'
/// poses (the task frames), rows `dt` seconds apart.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub poses: Vec<Pose>,
    pub start_handle: Pose,
    pub goal_handle: Pose,
    pub dt: f64,
}

impl Recording {
    /// A demonstration file with the valve's columns (`x, y, z`, `qw .. qz`, the frames
    /// `valve_start.*` and `valve_goal.*`), the handles read from its first row.
    pub fn from_table(table: &CsvTable, dt: f64) -> Option<Recording> {
        // The seven columns of a pose: the position's, then the quaternion's (w first).
        let columns = |position: &str, orientation: &str| -> Option<Vec<usize>> {
            let p = ["x", "y", "z"].map(|axis| format!("{position}{axis}"));
            let q = ["w", "x", "y", "z"].map(|axis| format!("{orientation}{axis}"));
            p.iter()
                .chain(&q)
                .map(|name| table.column_index(name).ok())
                .collect()
        };
        let (tool, start, goal) = (
            columns("", "q")?,
            columns("valve_start.p.", "valve_start.q.")?,
            columns("valve_goal.p.", "valve_goal.q.")?,
        );
        let pose = |row: &[f64], at: &[usize]| Pose {
            position: Vector3::new(row[at[0]], row[at[1]], row[at[2]]),
            orientation: quat::normalize([row[at[3]], row[at[4]], row[at[5]], row[at[6]]]),
        };
        let first = table.rows.first()?;
        Some(Recording {
            poses: table.rows.iter().map(|row| pose(row, &tool)).collect(),
            start_handle: pose(first, &start),
            goal_handle: pose(first, &goal),
            dt,
        })
    }
}

/// What one demonstration shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// Seconds in each of the seven [`PHASES`].
    pub durations: [f64; 7],
    /// The mean tool position during GRASP in the start handle's frame, and during HOLD in
    /// the goal handle's (m).
    pub grasp: Vector3<f64>,
    pub hold: Vector3<f64>,
    /// The mean rotation vector of the tool's orientation during GRASP in the start
    /// handle's frame (rad).
    pub grasp_rotation: Vector3<f64>,
    /// Pauses inside GO, TURN and RETREAT.
    pub stops: [usize; 3],
    /// The jitter: the root mean square of the residual of a 5-point quadratic
    /// Savitzky-Golay smoother over the GRASP and HOLD rows (m), and of the orientation's
    /// residual angle (rad).
    pub tremor: f64,
    pub tremor_angle: f64,
}

/// The measurement of `recording`, or `None` when its grasp and hold cannot be told apart.
pub fn measure(recording: &Recording) -> Option<Measurement> {
    let positions: Vec<Vector3<f64>> = recording.poses.iter().map(|p| p.position).collect();
    let found = phases(
        &positions,
        &recording.start_handle.position,
        &recording.goal_handle.position,
        recording.dt,
    )?;
    let all = pauses(&speed(&positions, recording.dt));
    let inside = |phase: &Range<usize>| {
        all.iter()
            .filter(|pause| phase.start <= pause.start && pause.end <= phase.end)
            .count()
    };
    let held: Vec<usize> = found[2].clone().chain(found[4].clone()).collect();
    let (tremor, tremor_angle) = tremor(&recording.poses, &held);
    Some(Measurement {
        durations: found.clone().map(|phase| phase.len() as f64 * recording.dt),
        grasp: mean_position_in(&recording.poses[found[2].clone()], &recording.start_handle),
        hold: mean_position_in(&recording.poses[found[4].clone()], &recording.goal_handle),
        grasp_rotation: mean_rotation_in(
            &recording.poses[found[2].clone()],
            &recording.start_handle,
        ),
        stops: [inside(&found[1]), inside(&found[3]), inside(&found[5])],
        tremor,
        tremor_angle,
    })
}

/// The statistics of a set of demonstrations, as EXPERIMENTS.md tabulates them.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Each phase's duration over the demonstrations (s): mean and standard deviation.
    pub durations: [(f64, f64); 7],
    /// The TURN's duration against the turn's angle: `a + b angle` (s, s per rad), and the
    /// residuals' standard deviation (s).
    pub turn_fit: (f64, f64, f64),
    /// The grasp's and the hold's mean offset from their handles (m), and their spread:
    /// the root of the summed variances per axis (m).
    pub grasp_bias: Vector3<f64>,
    pub grasp_spread: f64,
    pub hold_bias: Vector3<f64>,
    pub hold_spread: f64,
    /// The grasp orientation's spread: the root mean square deviation of its rotation
    /// vector from their mean (rad).
    pub grasp_turn: f64,
    /// The share of demonstrations with a pause inside GO, TURN and RETREAT.
    pub stopping: [f64; 3],
    /// The mean jitter in the holds (m, rad).
    pub tremor: f64,
    pub tremor_angle: f64,
}

impl Summary {
    /// The statistics of `measured`, demonstration i turning the wheel by `turns[i]` (rad).
    pub fn of(measured: &[Measurement], turns: &[f64]) -> Summary {
        let n = measured.len().max(1) as f64;
        let mean_std = |values: Vec<f64>| {
            let mean = values.iter().sum::<f64>() / n;
            let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
            (mean, var.sqrt())
        };
        let vectors = |pick: &dyn Fn(&Measurement) -> Vector3<f64>| {
            let mean: Vector3<f64> = measured.iter().map(pick).sum::<Vector3<f64>>() / n;
            let var: f64 = measured
                .iter()
                .map(|m| (pick(m) - mean).norm_squared())
                .sum::<f64>()
                / n;
            (mean, var.sqrt())
        };
        let durations =
            std::array::from_fn(|p| mean_std(measured.iter().map(|m| m.durations[p]).collect()));
        let (grasp_bias, grasp_spread) = vectors(&|m| m.grasp);
        let (hold_bias, hold_spread) = vectors(&|m| m.hold);
        let (_, grasp_turn) = vectors(&|m| m.grasp_rotation);
        let turn: Vec<f64> = measured.iter().map(|m| m.durations[3]).collect();
        Summary {
            durations,
            turn_fit: line_fit(turns, &turn),
            grasp_bias,
            grasp_spread,
            hold_bias,
            hold_spread,
            grasp_turn,
            stopping: std::array::from_fn(|k| {
                measured.iter().filter(|m| m.stops[k] > 0).count() as f64 / n
            }),
            tremor: measured.iter().map(|m| m.tremor).sum::<f64>() / n,
            tremor_angle: measured.iter().map(|m| m.tremor_angle).sum::<f64>() / n,
        }
    }
}

/// The least-squares line `y = a + b x` and the residuals' standard deviation.
pub fn line_fit(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len().min(y.len()).max(1) as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let a = my - b * mx;
    let residual = x
        .iter()
        .zip(y)
        .map(|(xi, yi)| (yi - a - b * xi).powi(2))
        .sum::<f64>()
        / n;
    (a, b, residual.sqrt())
}

/// The mean position of `poses` seen from `frame` (in its axes, m); zero for none.
pub fn mean_position_in<'a>(
    poses: impl IntoIterator<Item = &'a Pose>,
    frame: &Pose,
) -> Vector3<f64> {
    let rotation = quat::rotation_matrix(frame.orientation).transpose();
    mean(
        poses
            .into_iter()
            .map(|pose| rotation * (pose.position - frame.position)),
    )
}

/// The mean rotation vector taking `frame`'s orientation to each of `poses`' (in `frame`,
/// rad); zero for none.
pub fn mean_rotation_in<'a>(
    poses: impl IntoIterator<Item = &'a Pose>,
    frame: &Pose,
) -> Vector3<f64> {
    mean(poses.into_iter().map(|pose| relative_rotation(frame, pose)))
}

fn mean(vectors: impl Iterator<Item = Vector3<f64>>) -> Vector3<f64> {
    let (sum, count) = vectors.fold((Vector3::zeros(), 0usize), |(sum, n), v| (sum + v, n + 1));
    sum / count.max(1) as f64
}

/// The rotation vector taking `frame`'s orientation to `pose`'s, in `frame` (rad).
fn relative_rotation(frame: &Pose, pose: &Pose) -> Vector3<f64> {
    let relative = quat::multiply(quat::conjugate(frame.orientation), pose.orientation);
    let [w, x, y, z] = if relative[0] < 0.0 {
        relative.map(|c| -c)
    } else {
        relative
    };
    UnitQuaternion::new_normalize(Quaternion::new(w, x, y, z)).scaled_axis()
}

/// The 5-point quadratic Savitzky-Golay smoother's weights.
const SG5: [f64; 5] = [
    -3.0 / 35.0,
    12.0 / 35.0,
    17.0 / 35.0,
    12.0 / 35.0,
    -3.0 / 35.0,
];

/// The root mean square residual of [`SG5`] at `rows` (those with two rows on either
/// side): of the position (m) and of the orientation's angle (rad).
pub fn tremor(poses: &[Pose], rows: &[usize]) -> (f64, f64) {
    let mut continuous = poses.to_vec();
    crate::path::continuous(&mut continuous);
    let (mut position, mut angle, mut count) = (0.0, 0.0, 0usize);
    for &t in rows.iter().filter(|&&t| t >= 2 && t + 2 < poses.len()) {
        let window = &continuous[t - 2..=t + 2];
        let smooth: Vector3<f64> = window
            .iter()
            .zip(SG5)
            .map(|(pose, weight)| pose.position * weight)
            .sum();
        let mut q = [0.0; 4];
        for (pose, weight) in window.iter().zip(SG5) {
            for (c, value) in q.iter_mut().zip(pose.orientation) {
                *c += weight * value;
            }
        }
        position += (continuous[t].position - smooth).norm_squared();
        angle += quat::angle_between(continuous[t].orientation, quat::normalize(q)).powi(2);
        count += 1;
    }
    let n = count.max(1) as f64;
    ((position / n).sqrt(), (angle / n).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pause needs three slow rows in a row; two are not one.
    #[test]
    fn a_pause_is_three_slow_rows_or_more() {
        let slow = 0.001;
        let fast = 0.5;
        let speed = [
            slow, slow, slow, fast, slow, slow, fast, slow, slow, slow, slow,
        ];
        assert_eq!(pauses(&speed), vec![0..3, 7..11]);
    }

    /// A still start, a move to the first handle, a stop there, a move to the second, a stop
    /// there and a move away: the seven phases, the rests included.
    #[test]
    fn a_scripted_path_has_its_seven_phases() {
        let a = Vector3::new(1.0, 0.0, 0.0);
        let b = Vector3::new(1.0, 0.5, 0.0);
        let home = Vector3::zeros();
        let mut path = Vec::new();
        let mut go = |from: Vector3<f64>, to: Vector3<f64>, steps: usize| {
            for k in 0..steps {
                let s = k as f64 / steps as f64;
                path.push(from + (to - from) * s);
            }
        };
        go(home, home, 10);
        go(home, a, 20);
        go(a, a, 10);
        go(a, b, 20);
        go(b, b, 10);
        go(b, home, 20);
        go(home, home, 10);
        let found = phases(&path, &a, &b, 0.1).expect("the phases are told apart");
        let lengths: Vec<usize> = found.iter().map(|phase| phase.len()).collect();
        assert_eq!(lengths.iter().sum::<usize>(), path.len());
        // Central differences and the three-row average each spread a move's speed over
        // one more row on either side: a pause loses up to two rows at each end.
        for (length, nominal) in lengths.iter().zip([10, 20, 10, 20, 10, 20, 10]) {
            assert!(length.abs_diff(nominal) <= 3, "{lengths:?}");
        }
    }
}
