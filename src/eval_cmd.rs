//! `taskc eval TASK [--alphas 0,0.5,1] [--trials N [--takeover]] [--format text|json]`: Table I
//! of the paper, and with a scene the success rates of the skill in unseen situations and of
//! takeovers.

use std::path::Path;

use serde_json::json;
use taskc_eval::{EvalError, EvalRow, Trials};
use taskc_runtime::Coded;

use crate::output::{Format, stdout, table_number};
use crate::pipeline::{Failure, lower};

/// The most trials `--trials` runs per side of the range and alpha.
const MAX_TRIALS: usize = 100_000;

/// `--alphas` as written: numbers separated by commas or spaces (`0,0.5,1`, `"0 1"`).
pub fn parse_alphas(text: &str) -> Result<Vec<f64>, String> {
    let alphas: Vec<f64> = text
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|part| !part.is_empty())
        .map(|part| {
            part.parse::<f64>().map_err(|_| {
                format!("--alphas: `{part}` is not a number; write tying factors such as 0,0.5,1")
            })
        })
        .collect::<Result<_, _>>()?;
    if alphas.is_empty() {
        return Err("--alphas names no tying factor; write for example 0,0.5,1".to_string());
    }
    if let Some(alpha) = alphas
        .iter()
        .find(|alpha| !taskc_runtime::plan::ALPHA_RANGE.contains(*alpha))
    {
        return Err(format!(
            "--alphas has {alpha}, but a tying factor is between 0 and 1"
        ));
    }
    Ok(alphas)
}

pub fn run(
    task: &Path,
    alphas: &str,
    trials: Trials,
    correlation: bool,
    format: Format,
) -> Result<(), Failure> {
    if trials.count > MAX_TRIALS {
        return Err(format!(
            "--trials is {}, but at most {MAX_TRIALS} are run",
            trials.count
        )
        .into());
    }
    if trials.takeover && trials.count == 0 {
        return Err(
            "--takeover runs takeover trials: give their number with --trials N"
                .to_string()
                .into(),
        );
    }
    let alphas = parse_alphas(alphas)?;
    let compiled = lower(task, format)?;
    let lowered = &compiled.lowered;
    if trials.count > 0 && lowered.program.scene.is_none() {
        return Err(format!(
            "--trials runs the skill in the task's scene, but task `{}` has none; add one, e.g. `scene {{ valve {{ initial_angle = 90 deg }} }}`",
            lowered.plan.spec.task
        )
        .into());
    }
    let bar = crate::progress::Bar::new(alphas.len() as u64 * (1 + trials.steps() as u64));
    let rows = taskc_eval::evaluate_with(
        &lowered.plan,
        &lowered.program,
        &lowered.demonstrations,
        &alphas,
        trials,
        &mut |message: &str| bar.advance(message),
    );
    bar.finish();
    let text = match format {
        Format::Json => {
            let frames = lowered.plan.spec.frame_names();
            let rows: Vec<serde_json::Value> = rows
                .iter()
                .map(|row| json_row(row, correlation.then_some(frames.as_slice())))
                .collect();
            let value = json!({ "task": lowered.plan.spec.task, "rows": rows });
            serde_json::to_string_pretty(&value).expect("rows are plain data") + "\n"
        }
        Format::Text if correlation => {
            table(&lowered.plan.spec.task, &rows)
                + &correlation_table(&lowered.plan.spec.frame_names(), &rows)
        }
        Format::Text => table(&lowered.plan.spec.task, &rows),
    };
    stdout(&text);
    let failed: Vec<String> = rows
        .iter()
        .filter(|(_, row)| row.is_err())
        .map(|(alpha, _)| alpha.to_string())
        .collect();
    if failed.is_empty() {
        return Ok(());
    }
    // The rows already say why, in the report; the located diagnostics and the summary go
    // to standard error so that a JSON report stays one document.
    if format == Format::Text {
        for (_, row) in &rows {
            if let Err(error) = row {
                compiled.fail(error, format);
            }
        }
    }
    eprintln!("error: evaluation failed for alpha {}", failed.join(", "));
    Err(Failure::Reported)
}

/// A row as JSON: the measurements, or the tying factor and its error; with the frames'
/// names, Eq. 11's matrix of each frame too.
fn json_row(
    (alpha, row): &(f64, Result<EvalRow, EvalError>),
    frames: Option<&[String]>,
) -> serde_json::Value {
    match row {
        Ok(row) => {
            let mut value = serde_json::to_value(row).expect("rows are plain data");
            if let Some(frames) = frames {
                let matrices: Vec<serde_json::Value> = frames
                    .iter()
                    .zip(&row.correlation)
                    .map(|(frame, matrix)| {
                        let rows: Vec<Vec<f64>> = matrix
                            .row_iter()
                            .map(|r| r.iter().copied().collect())
                            .collect();
                        json!({
                            "frame": frame,
                            "mean_off_diagonal": taskc_runtime::metrics::mean_off_diagonal(matrix),
                            "matrix": rows,
                        })
                    })
                    .collect();
                value["correlation"] = json!(matrices);
            }
            value
        }
        Err(error) => json!({ "alpha": alpha, "code": error.code(), "error": error.to_string() }),
    }
}

fn table(task: &str, rows: &[(f64, Result<EvalRow, EvalError>)]) -> String {
    let paper = taskc_eval::table::paper_table(task);
    let mut out = format!(
        "task `{task}`: train on the train split, reproduce every demonstration from its frames and first state\n\n"
    );
    let trials = rows
        .iter()
        .any(|(_, row)| row.as_ref().is_ok_and(|row| row.success_inside.is_some()));
    let takeover = rows
        .iter()
        .any(|(_, row)| row.as_ref().is_ok_and(|row| row.success_takeover.is_some()));
    out += "alpha   train MSE   test MSE   cov. params   train s   iterations";
    if trials {
        out += "   success inside   beyond";
    }
    if takeover {
        out += "   takeover   phase (path's)   hindsight";
    }
    if !paper.is_empty() {
        out += "  |  paper: train MSE   test MSE   cov. params   train s";
    }
    out += "\n";
    for (alpha, row) in rows {
        let row = match row {
            Ok(row) => row,
            Err(error) => {
                out += &format!("{alpha:<5}   failed: [{}] {error}\n", error.code());
                continue;
            }
        };
        out += &format!(
            "{:<5}   {}   {}   {:>11}   {:>7.3}   {:>10}",
            row.alpha,
            table_number(row.train_mse, 9, 4),
            table_number(row.test_mse, 8, 4),
            row.cov_params,
            row.train_seconds,
            row.iterations
        );
        if let (Some(inside), Some(beyond)) = (row.success_inside, row.success_beyond) {
            out += &format!("   {:>13.0}%   {:>5.0}%", inside * 100.0, beyond * 100.0);
        }
        if let (Some(success), Some(phase), Some(most), Some(hindsight)) = (
            row.success_takeover,
            row.takeover_recognition,
            row.takeover_segmentation,
            row.takeover_hindsight,
        ) {
            out += &format!(
                "   {:>7.0}%   {:>4.0}% ({:>3.0}%)   {:>11.0}%",
                success * 100.0,
                phase * 100.0,
                most * 100.0,
                hindsight * 100.0
            );
        }
        if let Some(paper) = paper.iter().find(|paper| paper.alpha == row.alpha) {
            out += &format!(
                "  |  {:>16.4}   {:>8.4}   {:>11}   {:>7.2}",
                paper.train_mse, paper.test_mse, paper.cov_params, paper.train_seconds
            );
        }
        out += "\n";
    }
    if !paper.is_empty() {
        out += "\npaper: Tanwani & Calinon, RA-L 2016, Table I (MATLAB, their machine)\n";
    }
    out
}

/// The mean off-diagonal magnitude of Eq. 11's `M_c`, per alpha and frame (Fig. 4 in one
/// number: how alike the components' covariances are).
fn correlation_table(frames: &[String], rows: &[(f64, Result<EvalRow, EvalError>)]) -> String {
    let mut out = String::from(
        "
correlation between components (Eq. 11), mean |M_c| off the diagonal:
",
    );
    out += "alpha";
    for frame in frames {
        out += &format!("   {frame:>12}");
    }
    out += "
";
    for (alpha, row) in rows {
        let Ok(row) = row else { continue };
        out += &format!("{alpha:<5}");
        for matrix in &row.correlation {
            let mean = taskc_runtime::metrics::mean_off_diagonal(matrix);
            out += &format!("   {}", table_number(mean, 12, 4));
        }
        out += "
";
    }
    out
}
