//! `table`: Table I's train and test MSE per alpha, from `taskc eval`'s rows, beside the
//! paper's when the task is one of the paper's.

use crate::PlotError;
use crate::canvas;
use crate::geometry::span;
use crate::style::Role;

/// Train and test MSE at one tying factor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableRow {
    pub alpha: f64,
    pub train_mse: f64,
    pub test_mse: f64,
}

pub fn draw(rows: &[TableRow], paper: &[TableRow]) -> Result<String, PlotError> {
    let alphas = span(rows.iter().chain(paper).map(|r| r.alpha));
    let mse = span(
        rows.iter()
            .chain(paper)
            .flat_map(|r| [r.train_mse, r.test_mse])
            .chain([0.0]),
    );
    let (Some(alphas), Some(mse)) = (alphas, mse) else {
        return Err(PlotError::Empty {
            figure: "table",
            why: "the evaluation has no row".to_string(),
        });
    };
    let mut series: Vec<(String, Vec<(f64, f64)>)> = vec![
        (
            "taskc train".to_string(),
            rows.iter().map(|r| (r.alpha, r.train_mse)).collect(),
        ),
        (
            "taskc test".to_string(),
            rows.iter().map(|r| (r.alpha, r.test_mse)).collect(),
        ),
    ];
    if !paper.is_empty() {
        series.push((
            "paper train".to_string(),
            paper.iter().map(|r| (r.alpha, r.train_mse)).collect(),
        ));
        series.push((
            "paper test".to_string(),
            paper.iter().map(|r| (r.alpha, r.test_mse)).collect(),
        ));
    }
    canvas::svg((640, 460), |root| {
        let mut chart = canvas::chart(root, "Table I: MSE per alpha", alphas, mse, "alpha", "MSE")?;
        for (n, (label, points)) in series.iter().enumerate() {
            canvas::labelled_curve(&mut chart, points.clone(), Role::Series(n), label)?;
            canvas::markers(&mut chart, points, n)?;
        }
        canvas::legend(&mut chart)
    })
}
