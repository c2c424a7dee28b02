//! `taskc`: check, format and compile robot manipulation task files; train skills from
//! their demonstrations and reproduce them.

#![forbid(unsafe_code)]

mod check_cmd;
mod compile_cmd;
mod eval_cmd;
mod fmt_cmd;
mod output;
mod pipeline;
mod plot_cmd;
mod progress;
mod run_cmd;
mod serve_cmd;
mod sim_client;
mod sim_cmd;
mod sweep_cmd;
mod train_cmd;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

#[derive(Parser)]
#[command(
    name = "taskc",
    version,
    about = "Learn robot manipulation skills from demonstrations (task-parameterized semi-tied HSMM + LQT)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// When to colour diagnostics: on a terminal (`auto`, unless NO_COLOR is set), always
    /// or never.
    #[arg(long, global = true, value_enum, default_value_t = output::Color::Auto)]
    color: output::Color,
}

#[derive(Subcommand)]
enum Command {
    /// Check task files: exit 0 when every file is clean, 1 on any error.
    Check {
        /// `.task` or `.toml` files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// `text` for people, `json` for editors (one JSON object per diagnostic and line).
        #[arg(long, value_enum, default_value_t = output::Format::Text)]
        format: output::Format,
    },
    /// Print a task file in canonical form, in either syntax.
    Fmt(fmt_cmd::Options),
    /// Lower a task and its demonstrations to the training plan and reproduction program.
    Compile {
        task: PathBuf,
        /// `text` for people, `json` for programs (diagnostics as JSON lines).
        #[arg(long, value_enum, default_value_t = output::Format::Text)]
        format: output::Format,
        /// Write to this file (atomically) instead of standard output.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Train the task's skill on its training demonstrations and write the model file.
    Train(train_cmd::Options),
    /// Reproduce the skill in a situation and write the trajectory (CSV, standard output by default).
    Run(run_cmd::Options),
    /// Serve the skill to a robot's control loop: JSON lines over standard input and output
    /// or TCP, a command back for every state (docs/serve.md).
    Serve(serve_cmd::Options),
    /// Table I: train for each tying factor and report train and test MSE.
    Eval {
        task: PathBuf,
        /// Tying factors, separated by commas or spaces (`0,0.5,1` or "0 0.5 1").
        #[arg(long, default_value = "0,0.5,1", allow_hyphen_values = true)]
        alphas: String,
        /// For a task with a scene: run the skill in N random situations inside the
        /// demonstrated range and N beyond it, and report the success rates.
        #[arg(long, value_name = "N", default_value_t = 0)]
        trials: usize,
        /// With --trials N: also N takeover trials, in which the teacher demonstrates an
        /// unseen situation up to a random step and the skill recognises the phase and
        /// finishes; reports their success rate and how often the phase was recognised.
        #[arg(long, requires = "trials")]
        takeover: bool,
        /// Also report Eq. 11's correlation between the components of every frame: its mean
        /// off-diagonal magnitude, and with `--format json` the matrix.
        #[arg(long)]
        correlation: bool,
        /// `text` (a table; `table` is accepted too) or `json`.
        #[arg(long, value_enum, default_value_t = output::Format::Text)]
        format: output::Format,
    },
    /// Model selection: train every K and alpha, reproduce both splits, and report the
    /// errors, BIC and the correlation of the components, marking the best rows.
    Sweep(sweep_cmd::Options),
    /// Draw the task's figures as SVG files: the components in each frame, adapted to a
    /// situation, the reproduction, the forward variable, the durations, the correlation of
    /// Eq. 11, a sweep, Table I.
    Plot(plot_cmd::Options),
    /// One self-contained HTML page: the task's summary, Table I or a sweep when given,
    /// and every figure.
    Report(plot_cmd::ReportOptions),
    /// The bundled simulator: demonstrations by its teacher, whole-body motion.
    Sim {
        #[command(subcommand)]
        command: SimCommand,
    },
    /// Print the JSON Schema of the TOML form, for taplo and editors.
    Schema {
        /// Write to this file (atomically) instead of standard output.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
enum SimCommand {
    /// Write demonstrations of a scene by the scripted teacher (demo_1.csv, ...) into DIR.
    Demos(sim_cmd::DemosOptions),
    /// Write the whole-body motion of two subjects dancing (time + 31 joints x 3, D = 94)
    /// into DIR as subject_1.csv and subject_2.csv.
    Dance(sim_cmd::DanceOptions),
    /// Run the task's scene with the simulated arm as a client of `taskc serve`, the loop
    /// closed through the server, and print the scene's success report.
    Client(sim_client::ClientOptions),
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum SyntaxArg {
    Task,
    Toml,
}

/// Diagnostics are printed where they arise; a message is printed here, once: on standard
/// error, or with `--format json` as a JSON line on standard output.
fn pipeline_result(
    result: Result<(), pipeline::Failure>,
    format: output::Format,
) -> Result<ExitCode, String> {
    match result {
        Ok(()) => Ok(ExitCode::SUCCESS),
        Err(pipeline::Failure::Reported) => Ok(ExitCode::from(1)),
        Err(pipeline::Failure::Message(message)) if format == output::Format::Json => {
            output::print_json_error(&message, None);
            Ok(ExitCode::from(1))
        }
        Err(pipeline::Failure::Message(message)) => Err(message),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    output::set_color(cli.color);
    let result = match cli.command {
        Command::Check { files, format } => check_cmd::run(&files, format),
        Command::Fmt(options) => fmt_cmd::run(options),
        Command::Compile {
            task,
            format,
            output,
        } => pipeline_result(compile_cmd::run(&task, format, output.as_deref()), format),
        Command::Train(options) => pipeline_result(train_cmd::run(&options), options.format),
        Command::Run(options) => pipeline_result(run_cmd::run(&options), options.format),
        Command::Serve(options) => pipeline_result(serve_cmd::run(&options), output::Format::Text),
        Command::Plot(options) => pipeline_result(plot_cmd::plot(&options), options.format),
        Command::Report(options) => pipeline_result(plot_cmd::report(&options), options.format),
        Command::Sim {
            command: SimCommand::Demos(options),
        } => pipeline_result(sim_cmd::demos(&options), options.format),
        Command::Sim {
            command: SimCommand::Dance(options),
        } => pipeline_result(sim_cmd::dance(&options), options.format),
        Command::Sim {
            command: SimCommand::Client(options),
        } => pipeline_result(sim_client::run(&options), options.format),
        Command::Eval {
            task,
            alphas,
            trials,
            takeover,
            correlation,
            format,
        } => pipeline_result(
            eval_cmd::run(
                &task,
                &alphas,
                taskc_eval::Trials {
                    count: trials,
                    takeover,
                },
                correlation,
                format,
            ),
            format,
        ),
        Command::Sweep(options) => pipeline_result(sweep_cmd::run(&options), options.diagnostics()),
        Command::Schema { output } => {
            let text =
                serde_json::to_string_pretty(&taskc_lang::json_schema()).unwrap_or_default() + "\n";
            output::emit(output.as_deref(), &text)
        }
    };
    match result {
        Ok(code) => code,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(1)
        }
    }
}
