//! `reproduction`: the demonstrations and the reproduction of a situation, each position
//! coordinate against time, each quaternion block as its angle to the final orientation,
//! and a 2-D view of two coordinates with the frames drawn as axes (Figs. 5, 8).

use nalgebra::DMatrix;
use taskc_runtime::layout::Space;
use taskc_runtime::observations::Demonstration;

use super::{Scene, Situation, path, plotted_coordinates};
use crate::PlotError;
use crate::canvas;
use crate::geometry::{angle_between, span};
use crate::style::Role;

/// With more coordinates than this, only the 2-D view's two get a panel against time.
pub const MAX_TIME_PANELS: usize = 9;

/// A panel against time: one coordinate, or a quaternion block's angle.
enum Panel {
    Coordinate(usize),
    Angle { offset: usize, name: String },
}

pub fn draw(scene: &Scene, situation: &Situation) -> Result<String, PlotError> {
    let panels = panels(scene);
    let ((rows, columns), size) = canvas::grid(panels.len() + 1, 3, (420, 320));
    let names = scene.value_names();
    let reproduced = &situation.reproduction.states;
    canvas::svg(size, |root| {
        let areas = root.split_evenly((rows, columns));
        for (panel, area) in panels.iter().zip(&areas) {
            let (caption, series) = match panel {
                Panel::Coordinate(d) => (
                    names[*d].clone(),
                    curves(scene, situation, |m: &DMatrix<f64>, t| m[(*d, t)]),
                ),
                Panel::Angle { offset, name } => (
                    format!("{name}: angle to the final orientation [deg]"),
                    curves(scene, situation, |m: &DMatrix<f64>, t| {
                        let last = m.ncols() - 1;
                        let q =
                            |c: usize| -> Vec<f64> { (0..4).map(|r| m[(offset + r, c)]).collect() };
                        angle_between(&q(t), &q(last))
                    }),
                ),
            };
            time_panel(area, &caption, series)?;
        }
        let view = &areas[panels.len()];
        let mut paths: Vec<(Role, Vec<(f64, f64)>)> = scene
            .training
            .iter()
            .map(|demo| (Role::Demonstration, path(&demo.trajectory, scene.dims)))
            .collect();
        if let Some(demo) = situation.demonstration {
            paths.push((Role::Target, path(&demo.trajectory, scene.dims)));
        }
        paths.push((Role::Reproduction, path(reproduced, scene.dims)));
        let (Some(x), Some(y)) = (
            span(paths.iter().flat_map(|(_, p)| p.iter().map(|q| q.0))),
            span(paths.iter().flat_map(|(_, p)| p.iter().map(|q| q.1))),
        ) else {
            return Err(empty());
        };
        let [a, b] = scene.dims.map(|d| names[d].clone());
        let mut chart = canvas::chart(
            view,
            &format!("{} in the plane", situation.label),
            x,
            y,
            &a,
            &b,
        )?;
        legend_entries(&mut chart, situation.demonstration.is_some())?;
        for (role, points) in paths {
            canvas::curve(&mut chart, points, role)?;
        }
        super::model::frames(&mut chart, scene, situation)?;
        canvas::legend(&mut chart)?;
        Ok(())
    })
}

/// The panels against time: every position coordinate when there are few, else the 2-D
/// view's two; then one per quaternion block.
fn panels(scene: &Scene) -> Vec<Panel> {
    let coordinates = plotted_coordinates(scene.spec);
    let mut panels: Vec<Panel> = if coordinates.len() <= MAX_TIME_PANELS {
        coordinates.into_iter().map(Panel::Coordinate).collect()
    } else {
        scene.dims.into_iter().map(Panel::Coordinate).collect()
    };
    let mut offset = 0;
    for block in scene.spec.layout.blocks() {
        if block.space == Space::Quaternion {
            panels.push(Panel::Angle {
                offset,
                name: block.name.clone(),
            });
        }
        offset += block.space.dim();
    }
    panels
}

/// The series of a panel: each training demonstration, the situation's own, and the
/// reproduction, as (role, points against time).
fn curves(
    scene: &Scene,
    situation: &Situation,
    value: impl Fn(&DMatrix<f64>, usize) -> f64,
) -> Vec<(Role, Vec<(f64, f64)>)> {
    let dt = scene.spec.dt;
    let series = |m: &DMatrix<f64>| -> Vec<(f64, f64)> {
        (0..m.ncols())
            .map(|t| (t as f64 * dt, value(m, t)))
            .collect()
    };
    let mut out: Vec<(Role, Vec<(f64, f64)>)> = scene
        .training
        .iter()
        .map(|demo: &&Demonstration| (Role::Demonstration, series(&demo.trajectory)))
        .collect();
    if let Some(demo) = situation.demonstration {
        out.push((Role::Target, series(&demo.trajectory)));
    }
    out.push((Role::Reproduction, series(&situation.reproduction.states)));
    out
}

fn time_panel(
    area: &canvas::Area,
    caption: &str,
    series: Vec<(Role, Vec<(f64, f64)>)>,
) -> Result<(), PlotError> {
    let (Some(x), Some(y)) = (
        span(series.iter().flat_map(|(_, p)| p.iter().map(|q| q.0))),
        span(series.iter().flat_map(|(_, p)| p.iter().map(|q| q.1))),
    ) else {
        return Err(empty());
    };
    let mut chart = canvas::chart(area, caption, x, y, "t [s]", "")?;
    for (role, points) in series {
        canvas::curve(&mut chart, points, role)?;
    }
    Ok(())
}

fn legend_entries(chart: &mut canvas::Chart, target: bool) -> Result<(), PlotError> {
    canvas::legend_entry(chart, Role::Demonstration, "demonstrations")?;
    if target {
        canvas::legend_entry(chart, Role::Target, "the situation's demonstration")?;
    }
    canvas::legend_entry(chart, Role::Reproduction, "reproduction")?;
    Ok(())
}

fn empty() -> PlotError {
    PlotError::Empty {
        figure: "reproduction",
        why: "no finite coordinate to draw".to_string(),
    }
}
