//! `frames`: for each frame, the training demonstrations in that frame's coordinates and
//! the components as 1- and 2-sigma contours of two coordinates, numbered by state (Fig. 6).

use taskc_runtime::frames::observe;
use taskc_runtime::gaussian::Gaussian;
use taskc_runtime::gmm::TpGmm;

use super::{Scene, path};
use crate::PlotError;
use crate::canvas::{self, Chart};
use crate::geometry::{block, ellipse, pick, span};
use crate::style::Role;

/// Points on each contour.
pub const CONTOUR_POINTS: usize = 64;

pub fn draw(scene: &Scene, model: &TpGmm) -> Result<String, PlotError> {
    let layout = &scene.spec.layout;
    let names = scene.dim_names();
    let count = model.frames.len();
    let ((rows, columns), size) = canvas::grid(count, 3, (440, 400));
    canvas::svg(size, |root| {
        let panels = root.split_evenly((rows, columns));
        for (j, (frame, area)) in model.frames.iter().zip(&panels).enumerate() {
            let local: Vec<Vec<(f64, f64)>> = scene
                .training
                .iter()
                .map(|demo| {
                    path(
                        &observe(layout, &demo.trajectory, &demo.frames[j]),
                        scene.dims,
                    )
                })
                .collect();
            let components: Vec<Gaussian> = frame
                .means
                .iter()
                .zip(&frame.covariances)
                .map(|(mean, covariance)| Gaussian::new(mean.clone(), covariance.clone()))
                .collect();
            let name = scene
                .spec
                .frames
                .get(j)
                .map_or_else(|| format!("{}", j + 1), |f| f.name.clone());
            let mut chart = view(
                area,
                &format!("frame `{name}`"),
                &local,
                &components,
                scene.dims,
                &names,
            )?;
            for demo in local {
                canvas::curve(&mut chart, demo, Role::Demonstration)?;
            }
            contours(&mut chart, &components, scene.dims)?;
            canvas::legend(&mut chart)?;
        }
        Ok(())
    })
}

/// A 2-D view fitting the paths and the components' 2-sigma contours, with the legend's
/// entries for the three roles.
pub(crate) fn view<'a, 'b>(
    area: &'a canvas::Area<'b>,
    caption: &str,
    paths: &[Vec<(f64, f64)>],
    components: &[Gaussian],
    dims: [usize; 2],
    names: &[String; 2],
) -> Result<Chart<'a, 'b>, PlotError> {
    let mut xs: Vec<f64> = paths.iter().flatten().map(|p| p.0).collect();
    let mut ys: Vec<f64> = paths.iter().flatten().map(|p| p.1).collect();
    for component in components {
        if let Some(contour) = contour(component, dims, 2.0) {
            xs.extend(contour.iter().map(|p| p.0));
            ys.extend(contour.iter().map(|p| p.1));
        }
    }
    let (Some(x), Some(y)) = (span(xs), span(ys)) else {
        return Err(PlotError::Empty {
            figure: "frames",
            why: "no finite coordinate to draw".to_string(),
        });
    };
    let mut chart = canvas::chart(area, caption, x, y, &names[0], &names[1])?;
    canvas::legend_entry(&mut chart, Role::Demonstration, "demonstrations")?;
    canvas::legend_entry(&mut chart, Role::OneSigma, "1 sigma")?;
    canvas::legend_entry(&mut chart, Role::TwoSigma, "2 sigma")?;
    Ok(chart)
}

fn contour(component: &Gaussian, dims: [usize; 2], sigmas: f64) -> Option<Vec<(f64, f64)>> {
    ellipse(
        pick(&component.mean, dims),
        block(&component.covariance, dims),
        sigmas,
        CONTOUR_POINTS,
    )
}

/// Each component's 2- and 1-sigma contours and its number (1-based) at its mean.
pub(crate) fn contours(
    chart: &mut Chart,
    components: &[Gaussian],
    dims: [usize; 2],
) -> Result<(), PlotError> {
    for (i, component) in components.iter().enumerate() {
        for (sigmas, role) in [(2.0, Role::TwoSigma), (1.0, Role::OneSigma)] {
            if let Some(points) = contour(component, dims, sigmas) {
                canvas::curve(chart, points, role)?;
            }
        }
        let [x, y] = pick(&component.mean, dims);
        canvas::label(chart, (x, y), &(i + 1).to_string())?;
    }
    Ok(())
}
