//! Demonstration files written by the simulator's teacher, in the project's format: one CSV
//! per demonstration, the tool's pose and its rates, every task frame's pose as columns
//! repeated on each row (the layout of the bundled valve recordings), then the arm's joint
//! angles and velocities (named as in Baxter's logs), for tasks learned in joint space.

use std::fmt::Write as _;

use crate::arm::{JOINT_NAMES, Joints, Pose};
use crate::path;

/// The pose columns of the tool, then their rates.
pub const POSE_COLUMNS: [&str; 7] = ["x", "y", "z", "qw", "qx", "qy", "qz"];
pub const RATE_COLUMNS: [&str; 7] = ["dx", "dy", "dz", "dqw", "dqx", "dqy", "dqz"];

/// A named frame pose, written as `NAME.p.x .. NAME.q.z`.
#[derive(Debug, Clone, PartialEq)]
pub struct FramePose {
    pub name: String,
    pub pose: Pose,
}

/// The header of a demonstration with these frames.
pub fn header(frames: &[FramePose]) -> Vec<String> {
    let mut names = vec!["t".to_string()];
    names.extend(
        POSE_COLUMNS
            .iter()
            .chain(&RATE_COLUMNS)
            .map(|c| c.to_string()),
    );
    for frame in frames {
        for part in ["p.x", "p.y", "p.z", "q.w", "q.x", "q.y", "q.z"] {
            names.push(format!("{}.{part}", frame.name));
        }
    }
    names.extend(JOINT_NAMES.iter().map(|j| j.to_string()));
    names.extend(JOINT_NAMES.iter().map(|j| format!("d{j}")));
    names
}

/// The rows of a demonstration sampled every `dt` seconds, under [`header`]: time from 0,
/// the poses with sign-continuous quaternions, their rates by central differences
/// (one-sided at the ends), the frames, and the joints (one configuration per pose) with
/// their rates.
pub fn to_rows(poses: &[Pose], joints: &[Joints], dt: f64, frames: &[FramePose]) -> Vec<Vec<f64>> {
    let mut poses = poses.to_vec();
    path::continuous(&mut poses);
    let values: Vec<[f64; 7]> = poses.iter().map(values_of).collect();
    let angles: Vec<[f64; 7]> = joints
        .iter()
        .map(|q| std::array::from_fn(|i| q[i]))
        .collect();
    let (rates, angle_rates) = (rates_of(&values, dt), rates_of(&angles, dt));
    values
        .iter()
        .enumerate()
        .map(|(k, row)| {
            let mut out = vec![k as f64 * dt];
            out.extend(row.iter().chain(&rates[k]));
            for frame in frames {
                out.extend(values_of(&frame.pose));
            }
            if let (Some(angle), Some(rate)) = (angles.get(k), angle_rates.get(k)) {
                out.extend(angle.iter().chain(rate));
            }
            out
        })
        .collect()
}

/// The CSV text of [`to_rows`]: numbers in Rust's shortest round-trip form, so that reading
/// the text gives the rows back exactly.
pub fn to_csv(poses: &[Pose], joints: &[Joints], dt: f64, frames: &[FramePose]) -> String {
    let mut text = header(frames).join(",");
    text.push('\n');
    for row in to_rows(poses, joints, dt, frames) {
        for (i, value) in row.iter().enumerate() {
            let _ = write!(text, "{}{value}", if i == 0 { "" } else { "," });
        }
        text.push('\n');
    }
    text
}

fn values_of(pose: &Pose) -> [f64; 7] {
    let p = pose.position;
    let [w, x, y, z] = pose.orientation;
    [p.x, p.y, p.z, w, x, y, z]
}

/// The rates of every column of `values` by [`taskc_runtime::data::differentiate`], row by row.
fn rates_of(values: &[[f64; 7]], dt: f64) -> Vec<[f64; 7]> {
    let columns: Vec<Vec<f64>> = (0..7)
        .map(|i| {
            let series: Vec<f64> = values.iter().map(|row| row[i]).collect();
            taskc_runtime::data::differentiate(&series, dt)
        })
        .collect();
    (0..values.len())
        .map(|k| std::array::from_fn(|i| columns[i][k]))
        .collect()
}
