//! `taskc run TASK --model MODEL (--demo N | --frames FILE [--hold-last]) [--start FILE]
//! [--takeover STEPS] [--solver riccati|batch|qp] [--horizon DURATION] [-o TRAJ]
//! [--gains FILE] [--states FILE] [--format text|json]`, and `taskc run TASK --sim [--initial-angle DEG]`:
//! the same in the task's simulator scene.

use std::path::{Path, PathBuf};

use serde_json::json;
use taskc_compiler::Lowered;
use taskc_compiler::lower::settings::reproduction_horizon_problem;
use taskc_runtime::data::{CsvTable, frames_of, states_of};
use taskc_runtime::frames::FramePoses;
use taskc_runtime::plan::{Program, Reproduce, Solver};
use taskc_runtime::skill::{self, Reproduction, Situation};
use taskc_runtime::{Coded, trajectory};
use taskc_sim::scene::Scene;

use crate::output::{Format, emit, seconds, stdout};
use crate::pipeline::{Compiled, Failure, check_outputs, default_model_path, lower, read_model};

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SolverArg {
    Riccati,
    Batch,
    Qp,
}

impl SolverArg {
    pub fn solver(self) -> Solver {
        match self {
            SolverArg::Riccati => Solver::Riccati,
            SolverArg::Batch => Solver::Batch,
            SolverArg::Qp => Solver::Qp,
        }
    }
}

/// The arguments of `taskc run`.
#[derive(clap::Args)]
#[command(group = clap::ArgGroup::new("situation").required(true).args(["demo", "frames", "sim"]))]
pub struct Options {
    pub task: PathBuf,
    /// The model file; default `<task stem>.model.json` in the current folder.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Reproduce in the situation of demonstration N (its frames and first state).
    #[arg(long, conflicts_with_all = ["frames", "sim"])]
    pub demo: Option<usize>,
    /// A CSV of the frames' pose columns: one row, or one per step for varying frames.
    #[arg(long)]
    pub frames: Option<PathBuf>,
    /// A CSV of state columns: the motion so far, one row per step (one row: the start state).
    #[arg(long)]
    pub start: Option<PathBuf>,
    /// Feed the first STEPS rows of --demo N as the operator's motion and plan the rest.
    #[arg(long, value_name = "STEPS")]
    pub takeover: Option<usize>,
    /// The controller to use instead of the task's.
    #[arg(long, value_enum)]
    pub solver: Option<SolverArg>,
    /// Steps to reproduce (`200`, `200 steps`, `20 s`); default the demonstration's length
    /// with --demo, else the task's horizon.
    #[arg(long, value_name = "DURATION")]
    pub horizon: Option<String>,
    /// Write the trajectory to this file (atomically) instead of standard output.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also write the controller's time-varying gains (JSON; Riccati solver).
    #[arg(long, value_name = "FILE")]
    pub gains: Option<PathBuf>,
    /// Also write the plan per step as CSV: `t`, the planned `state`, and the rescaled
    /// forward variable `h.1` ... `h.K` (each row sums to 1).
    #[arg(long, value_name = "FILE")]
    pub states: Option<PathBuf>,
    /// Run in the task's simulator scene: its frames, the arm at home; execute the motion
    /// with the simulated arm and print the scene's success report (exit 1 on failure).
    #[arg(long, conflicts_with_all = ["frames", "start", "takeover"])]
    pub sim: bool,
    /// With --sim: the valve's initial angle instead of the scene's (degrees).
    // `requires = "sim"` would not hold: clap counts the flag's default as given, so
    // `run` checks it.
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub initial_angle: Option<f64>,
    /// With --frames: a file with fewer rows than the horizon holds its last pose
    /// (without it, that is an error).
    #[arg(long, requires = "frames")]
    pub hold_last: bool,
    /// The report's format: a line on standard error, or JSON.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

pub fn run(options: &Options) -> Result<(), Failure> {
    if options.initial_angle.is_some() && !options.sim {
        return Err(
            "--initial-angle sets the valve's angle in the simulator: it needs --sim"
                .to_string()
                .into(),
        );
    }
    let compiled = lower(&options.task, options.format)?;
    let lowered = &compiled.lowered;
    let mut program = lowered.program.clone();
    if let Some(solver) = options.solver {
        program.controller.solver = solver.solver();
    }
    if options.gains.is_some() && program.controller.solver != Solver::Riccati {
        return Err("--gains needs the Riccati solver: the batch and QP solvers give a motion, not feedback gains".to_string().into());
    }
    let model_path = options
        .model
        .clone()
        .unwrap_or_else(|| default_model_path(&options.task));
    check_run_outputs(options, &compiled.inputs, &model_path)?;
    let skill = read_model(&model_path, lowered)?;
    let requested = match &options.horizon {
        Some(text) => Some(
            taskc_compiler::units::parse_steps(text, program.spec.dt)
                .map_err(|error| format!("--horizon: {error}"))?,
        ),
        None => None,
    };
    if options.sim {
        return run_in_scene(options, &compiled, &program, &skill.model, requested);
    }
    let (situation, demo_length) = situation(options, &compiled, &program, &skill.model)?;
    let horizon = requested
        .or(demo_length)
        .unwrap_or(program.controller.horizon);
    check_horizon(horizon, lowered, &program)?;
    check_frames_cover(&situation, horizon, options)?;
    let reproduction =
        skill::reproduce(&program, &skill.model, &situation, horizon).map_err(|error| {
            fail(
                &compiled,
                &error,
                options,
                requested.or(demo_length).is_some(),
            )
        })?;
    if let Some(path) = &options.gains {
        emit(Some(path), &trajectory::gains_json(&program, &reproduction))?;
    }
    if let Some(path) = &options.states {
        emit(Some(path), &trajectory::states_csv(&program, &reproduction))?;
    }
    emit(
        options.output.as_deref(),
        &trajectory::to_csv(&program, &reproduction),
    )?;
    report(options, lowered, &program, &reproduction);
    Ok(())
}

/// The trajectory and the gains must go to two places, neither of them a file the run
/// reads.
fn check_run_outputs(options: &Options, inputs: &[PathBuf], model: &Path) -> Result<(), Failure> {
    let mut read: Vec<PathBuf> = inputs.to_vec();
    read.push(model.to_path_buf());
    read.extend(options.frames.clone());
    read.extend(options.start.clone());
    let mut outputs: Vec<(&str, &Path)> = Vec::new();
    if let Some(path) = &options.output {
        outputs.push(("-o", path));
    }
    if let Some(path) = &options.gains {
        outputs.push(("--gains", path));
    }
    if let Some(path) = &options.states {
        outputs.push(("--states", path));
    }
    check_outputs(&read, &outputs)
}

/// A runtime error, located on the task file unless the setting it is about was given on
/// the command line (`--solver`), or the horizon was not the task's (`--horizon`, or the
/// length of `--demo N`).
fn fail(compiled: &Compiled, error: &dyn Coded, options: &Options, other_horizon: bool) -> Failure {
    let flag = match error.subject().key {
        Some("solver") if options.solver.is_some() => Some("--solver"),
        Some("horizon") if other_horizon => Some(match options.horizon {
            Some(_) => "--horizon",
            None => "--demo (its length is the horizon)",
        }),
        _ => None,
    };
    match flag {
        Some(flag) => compiled.fail_flag(error, flag, options.format),
        None => compiled.fail(error, options.format),
    }
}

/// A frames file with one row per step must cover the horizon, unless `--hold-last` says
/// to hold its last pose.
fn check_frames_cover(
    situation: &Situation,
    horizon: usize,
    options: &Options,
) -> Result<(), Failure> {
    if options.hold_last || options.frames.is_none() {
        return Ok(());
    }
    let shortest = situation
        .frames
        .iter()
        .filter_map(|poses| match poses {
            FramePoses::Varying(frames) => Some(frames.len()),
            FramePoses::Constant(_) => None,
        })
        .min();
    match shortest {
        Some(rows) if rows < horizon => Err(format!(
            "--frames has {rows} rows for the varying frames, and the horizon is {horizon} steps: give one row per step, shorten the horizon, or add --hold-last to hold the last pose"
        )
        .into()),
        _ => Ok(()),
    }
}

/// `--sim`: the skill reproduced in the task's scene, executed by the simulated arm and
/// checked; the report goes to standard output, and a failed check exits 1.
fn run_in_scene(
    options: &Options,
    compiled: &Compiled,
    program: &Program,
    model: &taskc_runtime::skill::Learned,
    requested: Option<usize>,
) -> Result<(), Failure> {
    let lowered = &compiled.lowered;
    let Some(plan) = &program.scene else {
        return Err(format!(
            "--sim: task `{}` has no scene; add one, e.g. `scene {{ valve {{ initial_angle = 90 deg }} }}`",
            program.spec.task
        )
        .into());
    };
    let mut scene = Scene::from_plan(plan);
    if let Some(degrees) = options.initial_angle {
        scene = scene
            .with_initial_angle(degrees)
            .map_err(|error| Failure::Message(error.message("--initial-angle")))?;
    }
    let horizon = requested.unwrap_or(program.controller.horizon);
    check_horizon(horizon, lowered, program)?;
    let arm = taskc_sim::Arm::baxter_right();
    let run = taskc_eval::run_scene(program, model, &scene, &arm, horizon)
        .map_err(|error| fail(compiled, &error, options, requested.is_some()))?;
    if let Some(path) = &options.gains {
        emit(
            Some(path),
            &trajectory::gains_json(program, &run.reproduction),
        )?;
    }
    if let Some(path) = &options.states {
        emit(
            Some(path),
            &trajectory::states_csv(program, &run.reproduction),
        )?;
    }
    if let Some(path) = &options.output {
        emit(Some(path), &trajectory::to_csv(program, &run.reproduction))?;
    }
    match options.format {
        Format::Text => stdout(&format!(
            "{}, {horizon} steps executed by the simulated arm:\n{}\n",
            scene.describe(),
            run.report
        )),
        Format::Json => stdout(&scene_json(&scene, horizon, &run.report)),
    }
    if run.report.success() {
        return Ok(());
    }
    // The report already says which criteria failed; the summary goes to standard error so
    // that a JSON report stays one document.
    eprintln!(
        "error: the skill failed the scene's check: {}",
        run.report.failed().join(", ")
    );
    Err(Failure::Reported)
}

/// The checks of the task's horizon, for the horizon and solver of this run.
fn check_horizon(horizon: usize, lowered: &Lowered, program: &Program) -> Result<(), Failure> {
    match reproduction_horizon_problem(horizon, lowered, program) {
        None => Ok(()),
        Some(problem) => Err(problem.message().into()),
    }
}

/// The frames and the observed motion to reproduce from, and the length of the
/// demonstration they come from, if any.
fn situation(
    options: &Options,
    compiled: &Compiled,
    program: &Program,
    model: &taskc_runtime::skill::Learned,
) -> Result<(Situation, Option<usize>), Failure> {
    let lowered = &compiled.lowered;
    if options.takeover.is_some() && (options.demo.is_none() || options.start.is_some()) {
        return Err("--takeover STEPS takes the first steps of --demo N; with --start, the start file's rows are the motion so far".to_string().into());
    }
    let read =
        |path: &Path| CsvTable::read(path).map_err(|error| Failure::Message(error.to_string()));
    let (frames, demo) = match (options.demo, &options.frames) {
        (Some(number), None) => {
            let count = lowered.demonstrations.len();
            let demo = lowered.demonstrations.get(&number).ok_or_else(|| {
                format!("--demo {number}: the task has demonstrations 1 to {count}")
            })?;
            (demo.frames.clone(), Some(demo))
        }
        (None, Some(path)) => (
            frames_of(&read(path)?, &program.spec).map_err(|error| error.to_string())?,
            None,
        ),
        _ => {
            return Err("give the situation: --demo N, --frames FILE, or --sim"
                .to_string()
                .into());
        }
    };
    let observed = match (&options.start, demo) {
        (Some(path), _) => {
            states_of(&read(path)?, &program.spec).map_err(|error| error.to_string())?
        }
        (None, Some(demo)) => {
            let steps = options.takeover.unwrap_or(1);
            let length = demo.trajectory.ncols();
            if steps == 0 || steps >= length {
                return Err(format!("--takeover {steps}: the operator's motion must be 1 to {} steps of the demonstration's {length}", length - 1).into());
            }
            (0..steps)
                .map(|t| demo.trajectory.column(t).into_owned())
                .collect()
        }
        (None, None) => {
            vec![
                skill::default_start(program, model, &frames)
                    .map_err(|error| compiled.fail(&error, options.format))?,
            ]
        }
    };
    Ok((
        Situation { frames, observed },
        demo.map(|demo| demo.trajectory.ncols()),
    ))
}

/// The scene's report as JSON: the scene, the steps, and every criterion.
fn scene_json(scene: &Scene, horizon: usize, report: &taskc_sim::report::Report) -> String {
    serde_json::to_string_pretty(&report.summary(scene.describe(), horizon))
        .expect("a report is plain data")
        + "\n"
}

/// What was reproduced, and how far it is from the demonstration: one line on standard
/// error, or with `--format json` a JSON object on standard output (unless the trajectory
/// itself goes there).
fn report(options: &Options, lowered: &Lowered, program: &Program, reproduction: &Reproduction) {
    let steps = reproduction.states.ncols();
    let mse = options
        .demo
        .and_then(|number| lowered.demonstrations.get(&number))
        .map(|demo| taskc_eval::table::mse(&program.spec, demo, reproduction));
    match options.format {
        Format::Text => {
            let how = match program.controller.reproduce {
                Reproduce::Gmr => "by Gaussian mixture regression".to_string(),
                Reproduce::GmrLqt => format!(
                    "with the {} LQT tracking the regression",
                    program.controller.solver.name()
                ),
                Reproduce::Lqt => format!("with the {} LQT", program.controller.solver.name()),
            };
            let mut line = format!(
                "reproduced {steps} steps ({}) {how}",
                seconds(steps as f64 * program.spec.dt),
            );
            if let (Some(number), Some(mse)) = (options.demo, mse) {
                line += &format!("; MSE against demonstration {number}: {mse:.5}");
            }
            eprintln!("{line}");
        }
        Format::Json => {
            let value = json!({
                "task": program.spec.task,
                "steps": steps,
                "seconds": steps as f64 * program.spec.dt,
                "solver": program.controller.solver.name(),
                "reproduce": program.controller.reproduce.name(),
                "observed": reproduction.observed,
                "demo": options.demo,
                "mse": mse,
                "output": options.output.as_ref().map(|path| path.display().to_string()),
                "gains": options.gains.as_ref().map(|path| path.display().to_string()),
            });
            let text = serde_json::to_string_pretty(&value).expect("a report is plain data");
            // Standard output holds the trajectory when no file is given: the report goes
            // to standard error then, so the CSV stays readable.
            if options
                .output
                .as_deref()
                .is_some_and(|path| !taskc_runtime::output::is_stdout(path))
            {
                stdout(&(text + "\n"));
            } else {
                eprintln!("{text}");
            }
        }
    }
}
