//! `taskc train TASK [--alpha A] [-o MODEL] [--format text|json]`

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde_json::json;
use taskc_runtime::model_file::{ModelFile, ReportFile};
use taskc_runtime::skill;

use crate::output::{Format, emit, stdout};
use crate::pipeline::{Failure, check_outputs, default_model_path, lower};

#[derive(clap::Args)]
pub struct Options {
    pub task: PathBuf,
    /// Tying factor to use instead of the task's, between 0 and 1.
    #[arg(long, allow_negative_numbers = true)]
    pub alpha: Option<f64>,
    /// The model file; default `<task stem>.model.json` in the current folder.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// The report's format (diagnostics as JSON lines with `json`).
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

pub fn run(options: &Options) -> Result<(), Failure> {
    if let Some(alpha) = options.alpha
        && !taskc_runtime::plan::ALPHA_RANGE.contains(&alpha)
    {
        return Err(
            format!("--alpha is {alpha}, but the tying factor must be between 0 and 1").into(),
        );
    }
    let compiled = lower(&options.task, options.format)?;
    let lowered = &compiled.lowered;
    let path = options
        .output
        .clone()
        .unwrap_or_else(|| default_model_path(&options.task));
    check_outputs(&compiled.inputs, &[("-o", &path)])?;
    let started = Instant::now();
    let spinner = progress_spinner();
    let mut progress = |stage: &str, iterations: usize, objective: f64| {
        if let Some(bar) = &spinner {
            bar.set_message(format!(
                "{stage}: {iterations} iterations, objective {objective:.4}"
            ));
            bar.tick();
        }
    };
    let trained = skill::train_with(
        &lowered.plan,
        &lowered.demonstrations,
        options.alpha,
        &mut progress,
    );
    if let Some(bar) = spinner {
        bar.finish_and_clear();
    }
    let trained = trained.map_err(|error| compiled.fail(&error, options.format))?;
    let seconds = started.elapsed().as_secs_f64();
    let file = ModelFile::from_skill(
        &lowered.plan.spec.task,
        &lowered.plan.spec.layout,
        &lowered.plan.spec.frame_names(),
        &trained,
    );
    let text = file.to_json();
    // The model is checked as `taskc run` will read it, before it is written: a model that
    // run would refuse is never written.
    crate::pipeline::check_model_text(&text, lowered)
        .map_err(|error| compiled.fail(&error, options.format))?;
    emit(Some(&path), &text)?;
    let report = match options.format {
        Format::Text => text_report(&file, lowered, seconds, &path),
        Format::Json => {
            let value = json!({
                "task": file.task,
                "model": path.display().to_string(),
                "k": file.priors.len(),
                "temporal": file.temporal,
                "alpha": file.alpha,
                "cov_params": file.training.cov_params,
                "parameters": file.training.parameters,
                "mixture": file.training.mixture,
                "hsmm": file.training.hsmm,
                "seconds": seconds,
            });
            serde_json::to_string_pretty(&value).expect("a report is plain data") + "\n"
        }
    };
    stdout(&report);
    Ok(())
}

/// A spinner on a terminal, none when standard error is piped.
fn progress_spinner() -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_message("training the mixture");
    bar.enable_steady_tick(std::time::Duration::from_millis(100));
    Some(bar)
}

fn stage(name: &str, report: &ReportFile) -> String {
    // The reason as the trace has it: a change below the tolerance may be a small fall.
    let termination = match (report.termination.as_str(), report.change, report.component) {
        ("converged", Some(change), _) if change >= 0.0 => {
            format!("converged (last rise {change:.2e})")
        }
        ("converged", Some(change), _) => {
            format!("converged (last change {change:.2e}, a fall within the tolerance)")
        }
        ("decreased", Some(change), _) => format!(
            "stopped: the objective fell by {:.2e} in the last iteration",
            -change
        ),
        (_, _, Some(state)) => format!("stopped before state {state} lost all its data"),
        _ => "stopped at max_iter".to_string(),
    };
    let last = |values: &[f64]| {
        values
            .last()
            .map_or("-".to_string(), |value| format!("{value:.4}"))
    };
    format!(
        "  {name}: {} iterations, {termination}, log-likelihood per datapoint {}, {:.3} s\n",
        report.iterations,
        last(&report.log_likelihood),
        report.seconds
    )
}

fn text_report(
    file: &ModelFile,
    lowered: &taskc_compiler::Lowered,
    seconds: f64,
    path: &Path,
) -> String {
    let training = lowered.plan.numbers(taskc_runtime::plan::Role::Train);
    let points: usize = lowered
        .plan
        .demonstrations
        .iter()
        .filter(|demo| training.contains(&demo.number))
        .map(|demo| demo.rows)
        .sum();
    let mut out = format!(
        "trained `{}`: K = {}, alpha = {}, D = {}, {} frames, on demonstrations {:?} ({points} datapoints)\n",
        file.task,
        file.priors.len(),
        file.alpha,
        file.layout.dim(),
        file.frames.len(),
        training
    );
    out += &stage("mixture (EM)", &file.training.mixture);
    if let Some(report) = &file.training.hsmm {
        let stage_name = match file.temporal {
            taskc_runtime::plan::Temporal::Hmm => "HMM (Baum-Welch)",
            _ => "HSMM (Baum-Welch)",
        };
        out += &stage(stage_name, report);
    }
    if !file.durations.is_empty() {
        let durations: Vec<String> = file
            .durations
            .iter()
            .map(|d| format!("{:.1}±{:.1}", d.mean, d.std))
            .collect();
        out += &format!(
            "  durations (steps): {}; d_max {}\n",
            durations.join(", "),
            file.d_max
        );
    }
    out += &format!(
        "  parameters: {} covariance, {} in all\n  {seconds:.3} s in all\nwrote {}\n",
        file.training.cov_params,
        file.training.parameters,
        path.display()
    );
    out
}
