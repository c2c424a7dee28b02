//! `states`: the rescaled forward variable `h_t,i` over time as stacked areas, each state's
//! band numbered where it is largest, and the planned state sequence below (Eqs. 15-16,
//! Fig. 7 right).

use plotters::prelude::*;
use taskc_runtime::hsmm::StatePlan;

use crate::PlotError;
use crate::canvas;
use crate::style::{Role, band};

/// A band is numbered when it holds at least this share somewhere.
const LABEL_SHARE: f64 = 0.15;

pub fn draw(plan: &StatePlan, dt: f64, label: &str) -> Result<String, PlotError> {
    let (k, steps) = plan.occupancy.shape();
    if k == 0 || steps == 0 {
        return Err(PlotError::Empty {
            figure: "states",
            why: "the plan has no step".to_string(),
        });
    }
    let shares = plan.shares();
    let end = (steps.max(2) - 1) as f64 * dt;
    canvas::svg((760, 560), |root| {
        let (top, bottom) = root.split_vertically(360);
        let mut chart = canvas::chart(
            &top,
            &format!("forward variable h, {label}"),
            0.0..end,
            0.0..1.0,
            "t [s]",
            "h",
        )?;
        let time = |t: usize| t as f64 * dt;
        let mut below = vec![0.0; steps];
        for i in 0..k {
            let above: Vec<f64> = (0..steps).map(|t| below[t] + shares[(i, t)]).collect();
            let mut outline: Vec<(f64, f64)> = (0..steps).map(|t| (time(t), above[t])).collect();
            outline.extend((0..steps).rev().map(|t| (time(t), below[t])));
            chart.draw_series(std::iter::once(Polygon::new(outline, band(i).filled())))?;
            let peak = (0..steps)
                .max_by(|&a, &b| shares[(i, a)].total_cmp(&shares[(i, b)]))
                .unwrap_or(0);
            if shares[(i, peak)] >= LABEL_SHARE {
                let middle = (below[peak] + above[peak]) / 2.0;
                canvas::label(&mut chart, (time(peak), middle), &(i + 1).to_string())?;
            }
            below = above;
        }
        let mut chart = canvas::chart(
            &bottom,
            "planned state",
            0.0..end,
            0.5..k as f64 + 0.5,
            "t [s]",
            "state",
        )?;
        let mut sequence = Vec::with_capacity(2 * steps);
        for (t, &state) in plan.states.iter().enumerate() {
            let level = (state + 1) as f64;
            sequence.push((time(t), level));
            sequence.push((time(t + 1).min(end), level));
        }
        canvas::curve(&mut chart, sequence, Role::Plan)?;
        Ok(())
    })
}
