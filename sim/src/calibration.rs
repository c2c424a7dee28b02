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

use nalgebra::Vector3;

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
