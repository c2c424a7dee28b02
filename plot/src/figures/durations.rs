//! `durations`: the states as a chain, each transition of probability at least
//! [`MIN_TRANSITION`] an arrow, and each state's duration distribution below it (Fig. 7
//! left): the HSMM's `N(d | mu_i, sigma_i^2)` over 1..d_max steps, or for an HMM the
//! geometric distribution its self-transition implies.

use plotters::prelude::*;
use taskc_runtime::skill::Learned;

use crate::PlotError;
use crate::canvas;
use crate::geometry::normal_density;
use crate::style::{FONT, Role};

/// Transitions drawn as arrows.
pub const MIN_TRANSITION: f64 = 0.05;

/// The distributions of every state over durations of 1..=`longest` steps.
pub fn distributions(model: &Learned) -> Result<(Vec<Vec<f64>>, usize), PlotError> {
    match model {
        Learned::Hsmm(hsmm) => {
            let longest = hsmm.d_max.max(1);
            let rows = hsmm
                .durations
                .iter()
                .map(|d| {
                    let std = d.std.max(1e-9);
                    (1..=longest)
                        .map(|n| normal_density(n as f64, d.mean, std))
                        .collect()
                })
                .collect();
            Ok((rows, longest))
        }
        Learned::Hmm(hmm) => {
            let k = hmm.initial.len();
            // Geometric durations reach far; show them up to where the longest-lived state
            // keeps 1 % of its mass.
            let stay = (0..k)
                .map(|i| hmm.transitions[(i, i)].clamp(0.0, 1.0 - 1e-9))
                .fold(0.0, f64::max);
            let longest = ((0.01f64).ln() / stay.max(1e-9).ln()).ceil().clamp(2.0, 1000.0) as usize;
            let rows = (0..k)
                .map(|i| {
                    let a = hmm.transitions[(i, i)].clamp(0.0, 1.0);
                    (1..=longest)
                        .map(|d| a.powi(d as i32 - 1) * (1.0 - a))
                        .collect()
                })
                .collect();
            Ok((rows, longest))
        }
        Learned::Mixture(_) => Err(PlotError::NotApplicable {
            figure: "durations",
            why: "the task has `temporal = none`: a mixture has no states in sequence and no durations; use `temporal = hsmm` or `hmm`".to_string(),
        }),
    }
}

/// The transitions between distinct states, row to column (the HSMM's, or the HMM's off
/// the diagonal).
fn transitions(model: &Learned) -> Option<nalgebra::DMatrix<f64>> {
    match model {
        Learned::Hsmm(hsmm) => Some(hsmm.transitions.clone()),
        Learned::Hmm(hmm) => {
            let mut a = hmm.transitions.clone();
            a.fill_diagonal(0.0);
            Some(a)
        }
        Learned::Mixture(_) => None,
    }
}

pub fn draw(model: &Learned, dt: f64) -> Result<String, PlotError> {
    let (rows, longest) = distributions(model)?;
    let transitions = transitions(model).unwrap_or_default();
    let k = rows.len();
    let columns = if k <= 8 { k.max(1) } else { 6 };
    let ((grid_rows, grid_columns), (width, height)) = canvas::grid(k, columns, (230, 200));
    canvas::svg((width.max(600), height + 140), |root| {
        let (top, bottom) = root.split_vertically(140);
        chain(&top, k, &transitions)?;
        let panels = bottom.split_evenly((grid_rows, grid_columns));
        for (i, (row, area)) in rows.iter().zip(&panels).enumerate() {
            let peak = row.iter().copied().fold(0.0, f64::max);
            let top = if peak > 0.0 && peak.is_finite() {
                peak * 1.1
            } else {
                1.0
            };
            let mut chart = canvas::chart(
                area,
                &format!("state {}", i + 1),
                0.0..longest as f64 * dt,
                0.0..top,
                "duration [s]",
                "p",
            )?;
            let points = row
                .iter()
                .enumerate()
                .map(|(d, p)| ((d + 1) as f64 * dt, *p))
                .collect();
            canvas::curve(&mut chart, points, Role::Plan)?;
        }
        Ok(())
    })
}

/// The states as numbered circles in a row, with an arrow for every transition worth
/// drawing: straight between neighbours, bowed over the row otherwise.
fn chain(
    area: &canvas::Area,
    k: usize,
    transitions: &nalgebra::DMatrix<f64>,
) -> Result<(), PlotError> {
    let (width, _) = area.dim_in_pixel();
    let step = (width as f64 - 60.0) / k.max(1) as f64;
    let centre = |i: usize| (30 + (step * (i as f64 + 0.5)) as i32, 90);
    let radius = (step * 0.3).clamp(6.0, 18.0) as i32;
    let line = Role::Plan.style();
    for i in 0..k {
        for j in 0..k {
            let p = transitions.get((i, j)).copied().unwrap_or(0.0);
            if i == j || p.is_nan() || p < MIN_TRANSITION {
                continue;
            }
            let (a, b) = (centre(i), centre(j));
            if j == i + 1 {
                area.draw(&PathElement::new(
                    vec![(a.0 + radius, a.1), (b.0 - radius, b.1)],
                    line,
                ))?;
                area.draw(&PathElement::new(
                    vec![
                        (b.0 - radius - 6, b.1 - 4),
                        (b.0 - radius, b.1),
                        (b.0 - radius - 6, b.1 + 4),
                    ],
                    line,
                ))?;
            } else {
                let lift = 24 + 6 * (j as i32 - i as i32).abs().min(8);
                area.draw(&PathElement::new(
                    vec![
                        (a.0, a.1 - radius),
                        (a.0, a.1 - radius - lift),
                        (b.0, b.1 - radius - lift),
                        (b.0, b.1 - radius),
                    ],
                    ShapeStyle::from(Role::TwoSigma.color()).stroke_width(1),
                ))?;
            }
        }
    }
    for i in 0..k {
        let (x, y) = centre(i);
        area.draw(&Circle::new((x, y), radius, WHITE.filled()))?;
        area.draw(&Circle::new((x, y), radius, line))?;
        let style =
            TextStyle::from((FONT, 12).into_font()).pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            ));
        area.draw(&Text::new((i + 1).to_string(), (x, y), style))?;
    }
    Ok(())
}
