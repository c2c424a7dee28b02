//! `model`: the components adapted to a situation by the product of Gaussians (Eq. 14),
//! with the training demonstrations in world coordinates and the frames' axes (Figs. 2, 5).

use taskc_runtime::gaussian::Gaussian;

use super::frames::{contours, view};
use super::{Scene, Situation, path};
use crate::PlotError;
use crate::canvas::{self, Chart};

pub fn draw(
    scene: &Scene,
    situation: &Situation,
    adapted: &[Gaussian],
) -> Result<String, PlotError> {
    let names = scene.dim_names();
    canvas::svg((620, 560), |root| {
        let paths: Vec<Vec<(f64, f64)>> = scene
            .training
            .iter()
            .map(|demo| path(&demo.trajectory, scene.dims))
            .collect();
        let caption = format!("components adapted to {}", situation.label);
        let mut chart = view(root, &caption, &paths, adapted, scene.dims, &names)?;
        for demo in paths.iter().cloned() {
            canvas::curve(&mut chart, demo, crate::style::Role::Demonstration)?;
        }
        contours(&mut chart, adapted, scene.dims)?;
        frames(&mut chart, scene, situation)?;
        canvas::legend(&mut chart)?;
        Ok(())
    })
}

/// Every frame of the situation drawn as its axes in the view: the origin `b` and the
/// columns of `A` at the view's coordinates, a tenth of the view long.
pub(crate) fn frames(
    chart: &mut Chart,
    scene: &Scene,
    situation: &Situation,
) -> Result<(), PlotError> {
    let layout = &scene.spec.layout;
    let [i, j] = scene.dims;
    let (x, y) = (chart.x_range(), chart.y_range());
    let length = 0.1 * (x.end - x.start).min(y.end - y.start);
    for (name, frame) in &situation.frames {
        if frame.is_identity(layout) {
            continue;
        }
        let a = frame.a_matrix(layout);
        let b = frame.b_vector(layout);
        let axes = [(a[(i, i)], a[(j, i)]), (a[(i, j)], a[(j, j)])];
        canvas::frame_axes(chart, (b[i], b[j]), axes, length, name)?;
    }
    Ok(())
}
