//! `correlation`: Eq. 11's `M_c` of each frame as a grey heat map (black 1, white -1; a
//! constant covariance's undefined row and column left white), one map per model and
//! frame, side by side, with the mean off-diagonal magnitude in each caption (Fig. 4).

use plotters::prelude::*;
use taskc_runtime::gmm::TpGmm;
use taskc_runtime::metrics::{correlation_matrix, mean_off_diagonal};

use crate::PlotError;
use crate::canvas;
use crate::style::{FONT, heat};

/// Cells of the grey scale beside the maps.
pub const SCALE_CELLS: usize = 10;

pub fn draw(models: &[(String, &TpGmm)], frame_names: &[String]) -> Result<String, PlotError> {
    let maps: Vec<(String, nalgebra::DMatrix<f64>)> = models
        .iter()
        .flat_map(|(label, model)| {
            model.frames.iter().enumerate().map(move |(j, frame)| {
                let name = frame_names
                    .get(j)
                    .cloned()
                    .unwrap_or_else(|| (j + 1).to_string());
                (
                    format!("{label}, frame `{name}`"),
                    correlation_matrix(&frame.covariances),
                )
            })
        })
        .collect();
    if maps.is_empty() {
        return Err(PlotError::Empty {
            figure: "correlation",
            why: "no model to draw".to_string(),
        });
    }
    let ((rows, columns), (width, height)) = canvas::grid(maps.len(), 3, (380, 380));
    canvas::svg((width + 90, height), |root| {
        let (maps_area, scale_area) = root.split_horizontally(width);
        let areas = maps_area.split_evenly((rows, columns));
        for ((caption, matrix), area) in maps.iter().zip(&areas) {
            let k = matrix.nrows();
            let caption = format!("{caption}: mean |M_c| {:.3}", mean_off_diagonal(matrix));
            let mut chart = ChartBuilder::on(area)
                .caption(caption, (FONT, 13))
                .margin(8)
                .x_label_area_size(28)
                .y_label_area_size(32)
                .build_cartesian_2d(0.5..k as f64 + 0.5, k as f64 + 0.5..0.5)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("component")
                .y_desc("component")
                .label_style((FONT, 10))
                .x_labels(k.min(10))
                .y_labels(k.min(10))
                .x_label_formatter(&|v| format!("{v:.0}"))
                .y_label_formatter(&|v| format!("{v:.0}"))
                .draw()?;
            chart.draw_series(
                (0..k)
                    .flat_map(|i| (0..k).map(move |j| (i, j)))
                    .map(|(i, j)| {
                        let (x, y) = ((j + 1) as f64, (i + 1) as f64);
                        Rectangle::new(
                            [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                            heat(matrix[(i, j)]).filled(),
                        )
                    }),
            )?;
        }
        scale(&scale_area)
    })
}

/// The grey scale: [`SCALE_CELLS`] cells from 1 (top) to -1, labelled at the ends and 0.
fn scale(area: &canvas::Area) -> Result<(), PlotError> {
    let (_, height) = area.dim_in_pixel();
    let top = 40;
    let cell = ((height as i32 - 2 * top) / SCALE_CELLS as i32).max(4);
    for n in 0..SCALE_CELLS {
        let value = 1.0 - 2.0 * (n as f64 + 0.5) / SCALE_CELLS as f64;
        let y = top + n as i32 * cell;
        area.draw(&Rectangle::new(
            [(10, y), (30, y + cell)],
            heat(value).filled(),
        ))?;
    }
    let style = TextStyle::from((FONT, 11).into_font());
    let bottom = top + SCALE_CELLS as i32 * cell;
    area.draw(&Text::new("1", (36, top), style.clone()))?;
    area.draw(&Text::new("0", (36, (top + bottom) / 2), style.clone()))?;
    area.draw(&Text::new("-1", (36, bottom - 10), style))?;
    Ok(())
}
