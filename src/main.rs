//! `taskc`: check, format and compile robot manipulation task files.

mod check_cmd;
mod fmt_cmd;
mod output;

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
}

#[derive(Subcommand)]
enum Command {
    /// Check task files: exit 0 when every file is clean, 1 on any error.
    Check {
        /// `.task` or `.toml` files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// `text` for people, `json` for editors (one JSON object per diagnostic and line).
        #[arg(long, value_enum, default_value_t = DiagnosticFormat::Text)]
        format: DiagnosticFormat,
    },
    /// Print a task file in canonical form, in either syntax.
    Fmt {
        file: PathBuf,
        /// The syntax to write; default the file's own.
        #[arg(long, value_enum)]
        to: Option<SyntaxArg>,
        /// Only check that the file is formatted: exit 1 if it is not.
        #[arg(long, conflicts_with_all = ["output", "in_place"])]
        check: bool,
        /// Write to this file (atomically) instead of standard output.
        #[arg(short, long, conflicts_with = "in_place")]
        output: Option<PathBuf>,
        /// Rewrite the file itself (atomically).
        #[arg(short, long)]
        in_place: bool,
    },
    /// Print the JSON Schema of the TOML form, for taplo and editors.
    Schema {
        /// Write to this file (atomically) instead of standard output.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum DiagnosticFormat {
    Text,
    Json,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum SyntaxArg {
    Task,
    Toml,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Check { files, format } => check_cmd::run(&files, format),
        Command::Fmt {
            file,
            to,
            check,
            output,
            in_place,
        } => fmt_cmd::run(fmt_cmd::Options {
            file,
            to,
            check,
            output,
            in_place,
        }),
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
