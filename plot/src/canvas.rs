//! The drawing helpers every figure shares: an SVG document, a chart with labelled axes,
//! curves, contours, frames' axes and legends in a role's style.

use std::ops::Range;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::PlotError;
use crate::style::{FONT, Role};

pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
pub type Chart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(error: DrawingAreaErrorKind<E>) -> PlotError {
        PlotError::Draw(error.to_string())
    }
}

/// An SVG document of `size` pixels on a white ground, drawn by `draw`.
pub fn svg(
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> Result<(), PlotError>,
) -> Result<String, PlotError> {
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    Ok(text)
}

/// The grid of panels for `count` panels, at most `columns` a row, each `cell` pixels.
pub fn grid(count: usize, columns: usize, cell: (u32, u32)) -> ((usize, usize), (u32, u32)) {
    let columns = columns.clamp(1, count.max(1));
    let rows = count.max(1).div_ceil(columns);
    (
        (rows, columns),
        (cell.0 * columns as u32, cell.1 * rows as u32),
    )
}

/// A chart on `area` with a caption, the given ranges and axis descriptions.
pub fn chart<'a, 'b>(
    area: &'a Area<'b>,
    caption: &str,
    x: Range<f64>,
    y: Range<f64>,
    x_desc: &str,
    y_desc: &str,
) -> Result<Chart<'a, 'b>, PlotError> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 15))
        .margin(8)
        .x_label_area_size(34)
        .y_label_area_size(52)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 11))
        .axis_desc_style((FONT, 12))
        .x_labels(6)
        .y_labels(6)
        .draw()?;
    Ok(chart)
}

/// The points with both coordinates finite: plotters cannot place the others.
fn finite(points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    points
        .into_iter()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect()
}

/// A curve through `points` in `role`'s style.
pub fn curve(chart: &mut Chart, points: Vec<(f64, f64)>, role: Role) -> Result<(), PlotError> {
    let points = finite(points);
    if points.len() >= 2 {
        chart.draw_series(std::iter::once(PathElement::new(points, role.style())))?;
    }
    Ok(())
}

/// A labelled curve: the same, with a legend entry (drawn as a short line of its style).
pub fn labelled_curve(
    chart: &mut Chart,
    points: Vec<(f64, f64)>,
    role: Role,
    label: &str,
) -> Result<(), PlotError> {
    let points = finite(points);
    let style = role.style();
    chart
        .draw_series(std::iter::once(PathElement::new(points, style)))?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
    Ok(())
}

/// A legend entry with nothing drawn in the chart (for roles drawn as many curves).
pub fn legend_entry(chart: &mut Chart, role: Role, label: &str) -> Result<(), PlotError> {
    let style = role.style();
    chart
        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
    Ok(())
}

/// The legend box, in the upper right corner.
pub fn legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>) -> Result<(), PlotError> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(120, 120, 120))
        .label_font((FONT, 11))
        .draw()?;
    Ok(())
}

/// Markers of the n-th series (circle, triangle, square, cross in turn) at `points`.
pub fn markers(chart: &mut Chart, points: &[(f64, f64)], n: usize) -> Result<(), PlotError> {
    let style = Role::Series(n).style().filled();
    let finite = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    match n % crate::style::SERIES {
        0 => {
            chart.draw_series(finite.map(|p| Circle::new(p, 4, style)))?;
        }
        1 => {
            chart.draw_series(finite.map(|p| TriangleMarker::new(p, 5, style)))?;
        }
        2 => {
            chart.draw_series(finite.map(|p| {
                EmptyElement::at(p) + plotters::element::Rectangle::new([(-4, -4), (4, 4)], style)
            }))?;
        }
        _ => {
            chart.draw_series(finite.map(|p| Cross::new(p, 4, Role::Series(n).style())))?;
        }
    }
    Ok(())
}

/// Text at a point of the chart, centred.
pub fn label(chart: &mut Chart, at: (f64, f64), text: &str) -> Result<(), PlotError> {
    if at.0.is_finite() && at.1.is_finite() {
        let style = TextStyle::from((FONT, 12).into_font()).color(&BLACK).pos(
            plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            ),
        );
        chart.draw_series(std::iter::once(Text::new(text.to_string(), at, style)))?;
    }
    Ok(())
}

/// A frame's axes in a 2-D view: from its origin `origin` along `axes` (two directions in
/// the view's coordinates), each `length` long, and the frame's name beside the origin.
pub fn frame_axes(
    chart: &mut Chart,
    origin: (f64, f64),
    axes: [(f64, f64); 2],
    length: f64,
    name: &str,
) -> Result<(), PlotError> {
    for (n, (dx, dy)) in axes.into_iter().enumerate() {
        let norm = (dx * dx + dy * dy).sqrt();
        if norm.is_nan() || norm <= 1e-12 || !norm.is_finite() {
            continue;
        }
        let tip = (origin.0 + length * dx / norm, origin.1 + length * dy / norm);
        curve(chart, vec![origin, tip], Role::Axis)?;
        label(chart, tip, ["1", "2"][n])?;
    }
    let style = TextStyle::from((FONT, 12).into_font()).color(&BLACK);
    if origin.0.is_finite() && origin.1.is_finite() {
        chart.draw_series(std::iter::once(Text::new(name.to_string(), origin, style)))?;
    }
    Ok(())
}
