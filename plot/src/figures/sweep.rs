//! `sweep`: from `taskc sweep`'s rows, train and test MSE against K for each alpha, and the
//! covariance parameters in log10 (Fig. 3, bottom right). Train is a solid line with filled
//! markers, test the same series' markers on a thinner line; alphas differ in grey and
//! marker shape.

use crate::PlotError;
use crate::canvas;
use crate::geometry::span;
use crate::style::Role;

/// One trained combination of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPoint {
    pub k: usize,
    pub alpha: f64,
    pub train_mse: f64,
    pub test_mse: Option<f64>,
    pub cov_params: usize,
}

/// The sweep's alphas in the order they first appear, each with its points by K.
pub fn series(points: &[SweepPoint]) -> Vec<(f64, Vec<&SweepPoint>)> {
    let mut out: Vec<(f64, Vec<&SweepPoint>)> = Vec::new();
    for point in points {
        match out.iter_mut().find(|(alpha, _)| *alpha == point.alpha) {
            Some((_, list)) => list.push(point),
            None => out.push((point.alpha, vec![point])),
        }
    }
    for (_, list) in &mut out {
        list.sort_by_key(|p| p.k);
    }
    out
}

pub fn draw(points: &[SweepPoint]) -> Result<String, PlotError> {
    let series = series(points);
    let ks = span(points.iter().map(|p| p.k as f64));
    let mse = span(
        points
            .iter()
            .flat_map(|p| [Some(p.train_mse), p.test_mse])
            .flatten(),
    );
    let params = span(points.iter().map(|p| (p.cov_params.max(1) as f64).log10()));
    let (Some(ks), Some(mse), Some(params)) = (ks, mse, params) else {
        return Err(PlotError::Empty {
            figure: "sweep",
            why: "the sweep has no trained row".to_string(),
        });
    };
    canvas::svg((1000, 440), |root| {
        let (left, right) = root.split_horizontally(560);
        let mut chart = canvas::chart(&left, "MSE against K", ks.clone(), mse, "K", "MSE")?;
        for (n, (alpha, list)) in series.iter().enumerate() {
            let train: Vec<(f64, f64)> = list.iter().map(|p| (p.k as f64, p.train_mse)).collect();
            let test: Vec<(f64, f64)> = list
                .iter()
                .filter_map(|p| p.test_mse.map(|m| (p.k as f64, m)))
                .collect();
            canvas::labelled_curve(
                &mut chart,
                train.clone(),
                Role::Series(n),
                &format!("train, alpha = {alpha}"),
            )?;
            canvas::markers(&mut chart, &train, n)?;
            if !test.is_empty() {
                canvas::labelled_curve(
                    &mut chart,
                    test.clone(),
                    Role::Series(n),
                    &format!("test, alpha = {alpha}"),
                )?;
                canvas::markers(&mut chart, &test, n)?;
            }
        }
        canvas::legend(&mut chart)?;
        let mut chart = canvas::chart(
            &right,
            "covariance parameters",
            ks,
            params,
            "K",
            "log10 parameters",
        )?;
        for (n, (alpha, list)) in series.iter().enumerate() {
            let counts: Vec<(f64, f64)> = list
                .iter()
                .map(|p| (p.k as f64, (p.cov_params.max(1) as f64).log10()))
                .collect();
            canvas::labelled_curve(
                &mut chart,
                counts.clone(),
                Role::Series(n),
                &format!("alpha = {alpha}"),
            )?;
            canvas::markers(&mut chart, &counts, n)?;
        }
        canvas::legend(&mut chart)
    })
}
