//! `taskc sim client TASK --connect ADDR:PORT [--token-file F] [--loss STEP:STEPS]
//! [--move STEP:DX,DY,DZ] [--initial-angle DEG] [--format text|json]`: the simulated arm in
//! the task's scene as a client of `taskc serve`, closing the loop through the server; the
//! scene's success report, and exit 1 on failure.

use std::path::PathBuf;

use serde_json::{Value, json};
use taskc_eval::closed_loop::{Perturbation, closed_loop};
use taskc_sim::scene::Scene;

use crate::output::{Format, stdout};
use crate::pipeline::{Failure, lower};

#[derive(clap::Args)]
pub struct ClientOptions {
    pub task: PathBuf,
    /// The server: `taskc serve TASK --listen ...`.
    #[arg(long, value_name = "ADDR:PORT")]
    pub connect: String,
    /// The file with the server's token, sent in `start`.
    #[arg(long, value_name = "FILE")]
    pub token_file: Option<PathBuf>,
    /// A communication loss: from step STEP, send no state for STEPS steps (the arm holds).
    #[arg(long, value_name = "STEP:STEPS")]
    pub loss: Option<String>,
    /// Move the pick-and-place object by DX,DY,DZ metres at step STEP, and send its frames.
    #[arg(
        long = "move",
        value_name = "STEP:DX,DY,DZ",
        allow_hyphen_values = true
    )]
    pub moved: Option<String>,
    /// The valve's initial angle instead of the scene's (degrees).
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub initial_angle: Option<f64>,
    /// The report: text, or JSON.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

pub fn run(options: &ClientOptions) -> Result<(), Failure> {
    let compiled = lower(&options.task, options.format)?;
    let program = &compiled.lowered.program;
    let Some(plan) = &program.scene else {
        return Err(format!("task `{}` has no scene to simulate", program.spec.task).into());
    };
    let mut scene = Scene::from_plan(plan);
    if let Some(degrees) = options.initial_angle {
        scene = scene
            .with_initial_angle(degrees)
            .map_err(|error| Failure::Message(error.message("--initial-angle")))?;
    }
    let perturbation = Perturbation {
        loss: options.loss.as_deref().map(parse_loss).transpose()?,
        moved: match options.moved.as_deref() {
            Some(text) => Some(parse_move(text, &scene)?),
            None => None,
        },
    };
    let token = match &options.token_file {
        Some(path) => Some(
            taskc_runtime::input::read_text(path, 4096)
                .map_err(|error| format!("--token-file {}: {error}", path.display()))?
                .trim()
                .to_string(),
        ),
        None => None,
    };
    let mut client = taskc_serve::client::connect(&options.connect)
        .map_err(|error| format!("--connect {}: {error}", options.connect))?;
    let mut send = |message: &Value| -> Result<Value, String> {
        let mut message = message.clone();
        if let (Some(token), "start") = (&token, message["type"].as_str().unwrap_or("")) {
            message["token"] = json!(token);
        }
        client
            .send(&message)
            .map_err(|error| format!("the server: {error}"))
    };
    let arm = taskc_sim::Arm::baxter_right();
    let outcome = closed_loop(program, &scene, &arm, &perturbation, &mut send)?;
    let steps = outcome.commands;
    match options.format {
        Format::Text => stdout(&format!(
            "{}, {steps} steps commanded by the server{}:\n{}\n",
            outcome.scene.describe(),
            replans(&outcome.replanned),
            outcome.report
        )),
        Format::Json => {
            let mut summary =
                serde_json::to_value(outcome.report.summary(outcome.scene.describe(), steps))
                    .expect("a report is plain data");
            summary["replanned"] = json!(outcome.replanned);
            stdout(&(serde_json::to_string_pretty(&summary).expect("plain data") + "\n"));
        }
    }
    if outcome.report.success() {
        return Ok(());
    }
    eprintln!(
        "error: the skill failed the scene's check: {}",
        outcome.report.failed().join(", ")
    );
    Err(Failure::Reported)
}

fn replans(replanned: &[(usize, String)]) -> String {
    if replanned.is_empty() {
        return String::new();
    }
    let each: Vec<String> = replanned
        .iter()
        .map(|(step, why)| format!("{why} at step {step}"))
        .collect();
    format!(" (replanned: {})", each.join(", "))
}

fn parse_loss(text: &str) -> Result<(usize, usize), Failure> {
    let bad = || Failure::from(format!("--loss {text}: give STEP:STEPS, e.g. 60:15"));
    let (step, steps) = text.split_once(':').ok_or_else(bad)?;
    Ok((
        step.trim().parse().map_err(|_| bad())?,
        steps.trim().parse().map_err(|_| bad())?,
    ))
}

fn parse_move(text: &str, scene: &Scene) -> Result<(usize, Scene), Failure> {
    let bad = || {
        Failure::from(format!(
            "--move {text}: give STEP:DX,DY,DZ in metres, e.g. 20:0.04,-0.03,0"
        ))
    };
    let (step, offset) = text.split_once(':').ok_or_else(bad)?;
    let offset: Vec<f64> = offset
        .split(',')
        .map(|value| value.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    let [dx, dy, dz] = offset[..] else {
        return Err(bad());
    };
    if !(dx.is_finite() && dy.is_finite() && dz.is_finite())
        || dx.abs().max(dy.abs()).max(dz.abs()) > 1.0
    {
        return Err(
            format!("--move {text}: each offset is a finite number of metres, at most 1").into(),
        );
    }
    let Scene::PickPlace(pick_place) = scene else {
        return Err(
            "--move moves the pick-and-place object; this task's scene is the valve"
                .to_string()
                .into(),
        );
    };
    Ok((
        step.trim().parse().map_err(|_| bad())?,
        Scene::PickPlace(pick_place.with_object([dx, dy, dz])),
    ))
}
